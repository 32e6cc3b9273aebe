//! Fused CPD E-step: P1 = P·1, Pt1 = Pᵀ·1 and PX = P·X in one pass, never storing the M×N posterior.
//! Parallel over fixed blocks of target points with one accumulator each (O(64·M) memory at most).

use rayon::prelude::*;

/// Sufficient statistics of the posterior P (M source × N target).
pub(crate) struct Posterior {
    pub p1: Vec<f64>,
    pub pt1: Vec<f64>,
    pub px: Vec<[f64; 3]>,
    pub np: f64,
}

struct Acc {
    p1: Vec<f64>,
    px: [Vec<f64>; 3],
    scratch: Vec<f64>,
}

impl Acc {
    fn new(m: usize) -> Self {
        Acc { p1: vec![0.0; m], px: [vec![0.0; m], vec![0.0; m], vec![0.0; m]], scratch: vec![0.0; m] }
    }
    fn merge(mut self, o: Acc) -> Acc {
        for (a, b) in self.p1.iter_mut().zip(&o.p1) {
            *a += b;
        }
        for k in 0..3 {
            for (a, b) in self.px[k].iter_mut().zip(&o.px[k]) {
                *a += b;
            }
        }
        self
    }
}

/// Posterior statistics exactly as pycpd's `expectation` computes them (including its
/// `den == 0 → eps` guard before adding the uniform-component constant `c`).
pub(crate) fn expectation(x: &[[f64; 3]], ty: &[[f64; 3]], sigma2: f64, w: f64) -> Posterior {
    let (n, m) = (x.len(), ty.len());
    let d = 3.0;
    let c = (2.0 * std::f64::consts::PI * sigma2).powf(d / 2.0) * w / (1.0 - w) * m as f64 / n as f64;
    let inv = 1.0 / (2.0 * sigma2);
    let tx: Vec<f64> = ty.iter().map(|p| p[0]).collect();
    let tyy: Vec<f64> = ty.iter().map(|p| p[1]).collect();
    let tz: Vec<f64> = ty.iter().map(|p| p[2]).collect();
    let mut pt1 = vec![0.0; n];
    // Blocks depend on n only, and their sums are merged in order: the result is the same
    // bits whatever the thread count or work stealing (rayon's fold/reduce split adaptively).
    let blocks = (n / 256).clamp(1, 64);
    let block_len = n.div_ceil(blocks).max(1);
    let partial: Vec<Acc> = pt1
        .par_chunks_mut(block_len)
        .zip(x.par_chunks(block_len))
        .map(|(pt, xs)| {
            let mut acc = Acc::new(m);
            for (ptn, xn) in pt.iter_mut().zip(xs) {
                let Acc { p1, px, scratch } = &mut acc;
                // no reductions inside these loops, so they vectorise (strict FP order)
                let (x0, x1, x2) = (xn[0], xn[1], xn[2]);
                for (((e, a), b), cz) in scratch.iter_mut().zip(&tx).zip(&tyy).zip(&tz) {
                    let (dx, dy, dz) = (x0 - a, x1 - b, x2 - cz);
                    *e = fast_exp(-(dx * dx + dy * dy + dz * dz) * inv);
                }
                let mut sum = lane_sum(scratch);
                if sum < 1e-300 {
                    // everything (nearly) underflowed: redo with libm so subnormals count as in pycpd
                    for j in 0..m {
                        let d2 = (xn[0] - tx[j]).powi(2) + (xn[1] - tyy[j]).powi(2) + (xn[2] - tz[j]).powi(2);
                        scratch[j] = (-d2 * inv).exp();
                    }
                    sum = lane_sum(scratch);
                }
                let den = if sum == 0.0 { f64::EPSILON } else { sum } + c;
                let inv_den = 1.0 / den;
                let [px0, px1, px2] = px;
                for ((((e, q1), q0), qy), qz) in
                    scratch.iter().zip(p1.iter_mut()).zip(px0.iter_mut()).zip(px1.iter_mut()).zip(px2.iter_mut())
                {
                    let p = e * inv_den;
                    *q1 += p;
                    *q0 += p * x0;
                    *qy += p * x1;
                    *qz += p * x2;
                }
                *ptn = sum * inv_den;
            }
            acc
        })
        .collect();
    let acc = partial.into_iter().reduce(Acc::merge).unwrap_or_else(|| Acc::new(m));
    let px = (0..m).map(|j| [acc.px[0][j], acc.px[1][j], acc.px[2][j]]).collect();
    let np = acc.p1.iter().sum();
    Posterior { p1: acc.p1, pt1, px, np }
}

/// Sum with four independent accumulators (vectorisable).
#[inline]
fn lane_sum(v: &[f64]) -> f64 {
    let mut a = [0.0; 4];
    let mut it = v.chunks_exact(4);
    for c in &mut it {
        for k in 0..4 {
            a[k] += c[k];
        }
    }
    (a[0] + a[1]) + (a[2] + a[3]) + it.remainder().iter().sum::<f64>()
}

/// exp(x) for x ≤ 0 to about 1 ulp, branch-free so the E-step loop vectorises (libm's exp does
/// not); 0 below −708 (where the result would be subnormal; the caller falls back to libm).
#[inline(always)]
pub(crate) fn fast_exp(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5·2^52: adding it rounds to an integer
    let xc = x.clamp(-708.0, 0.0);
    let t = xc * LOG2E + MAGIC;
    let n = t - MAGIC;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    // Taylor polynomial of degree 12 on |r| ≤ ln2/2 (truncation error < 2e-16 relative)
    let mut p = 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    let ni = (t.to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64);
    let scale = f64::from_bits(((ni + 1023) as u64) << 52);
    if x < -708.0 {
        0.0
    } else {
        p * scale
    }
}

/// pycpd's initial σ² = Σₘₙ‖xₙ−yₘ‖²/(D·M·N), computed in O(M+N) about the target mean.
pub(crate) fn initial_sigma2(x: &[[f64; 3]], y: &[[f64; 3]]) -> f64 {
    let c = crate::polyline::mean(x);
    let (mut sx, mut sy) = ([0.0; 3], [0.0; 3]);
    let (mut xx, mut yy) = (0.0, 0.0);
    for p in x {
        let q = twinmorph_geom::vec::sub(*p, c);
        xx += twinmorph_geom::vec::dot(q, q);
        for k in 0..3 {
            sx[k] += q[k];
        }
    }
    for p in y {
        let q = twinmorph_geom::vec::sub(*p, c);
        yy += twinmorph_geom::vec::dot(q, q);
        for k in 0..3 {
            sy[k] += q[k];
        }
    }
    let (n, m) = (x.len() as f64, y.len() as f64);
    (m * xx + n * yy - 2.0 * twinmorph_geom::vec::dot(sx, sy)) / (3.0 * m * n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force posterior with the full M×N matrix, as pycpd does it.
    fn dense(x: &[[f64; 3]], ty: &[[f64; 3]], s2: f64, w: f64) -> (Vec<f64>, Vec<f64>, Vec<[f64; 3]>) {
        let (n, m) = (x.len(), ty.len());
        let c = (2.0 * std::f64::consts::PI * s2).powf(1.5) * w / (1.0 - w) * m as f64 / n as f64;
        let mut p = vec![vec![0.0; n]; m];
        for j in 0..m {
            for i in 0..n {
                let d2: f64 = (0..3).map(|k| (x[i][k] - ty[j][k]).powi(2)).sum();
                p[j][i] = (-d2 / (2.0 * s2)).exp();
            }
        }
        for i in 0..n {
            let den: f64 = (0..m).map(|j| p[j][i]).sum::<f64>() + c;
            for row in p.iter_mut() {
                row[i] /= den;
            }
        }
        let p1 = p.iter().map(|r| r.iter().sum()).collect();
        let pt1 = (0..n).map(|i| (0..m).map(|j| p[j][i]).sum()).collect();
        let px = p
            .iter()
            .map(|r| {
                let mut a = [0.0; 3];
                for (i, v) in r.iter().enumerate() {
                    for k in 0..3 {
                        a[k] += v * x[i][k];
                    }
                }
                a
            })
            .collect();
        (p1, pt1, px)
    }

    #[test]
    fn fast_exp_is_within_two_ulp_of_libm() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -708.0 * (i as f64 / 200_000.0).powi(2);
            let (a, b) = (fast_exp(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 4.5e-16, "max relative error {worst:e}");
        assert_eq!(fast_exp(0.0), 1.0);
        assert_eq!(fast_exp(-800.0), 0.0);
    }

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn fused_matches_dense_posterior() {
        let x: Vec<[f64; 3]> = (0..157)
            .map(|i| {
                let t = i as f64 * 0.1;
                [t.cos(), t.sin(), 0.1 * t]
            })
            .collect();
        let y: Vec<[f64; 3]> = (0..41)
            .map(|i| {
                let t = i as f64 * 0.37;
                [1.1 * t.cos() + 0.05, t.sin(), 0.1 * t - 0.2]
            })
            .collect();
        for &w in &[0.0, 0.2] {
            let post = expectation(&x, &y, 0.3, w);
            let (p1, pt1, px) = dense(&x, &y, 0.3, w);
            for j in 0..y.len() {
                assert!((post.p1[j] - p1[j]).abs() < 1e-12);
                for k in 0..3 {
                    assert!((post.px[j][k] - px[j][k]).abs() < 1e-12);
                }
            }
            for i in 0..x.len() {
                assert!((post.pt1[i] - pt1[i]).abs() < 1e-12);
            }
        }
        let brute: f64 = x.iter().flat_map(|a| y.iter().map(move |b| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>())).sum::<f64>()
            / (3.0 * 157.0 * 41.0);
        assert!((initial_sigma2(&x, &y) - brute).abs() < 1e-12 * brute);
    }
}
