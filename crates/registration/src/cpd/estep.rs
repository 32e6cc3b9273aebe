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

/// Entries more than this below their row's largest exponent are left out: each is under
/// e⁻⁴⁰ ≈ 4·10⁻¹⁸ of the row's largest, far below the rounding of sums over M ≤ 10⁵ entries.
const CUTOFF: f64 = 40.0;

/// Posterior statistics as pycpd's `expectation` computes them (including its `den == 0 → eps`
/// guard before adding the uniform-component constant `c`), each row over the source points
/// whose exponent lies within [`CUTOFF`] of the row's largest once σ is small against the set.
pub(crate) fn expectation(x: &[[f64; 3]], ty: &[[f64; 3]], sigma2: f64, w: f64) -> Posterior {
    let (n, m) = (x.len(), ty.len());
    let d = 3.0;
    let c = (2.0 * std::f64::consts::PI * sigma2).powf(d / 2.0) * w / (1.0 - w) * m as f64 / n as f64;
    let inv = 1.0 / (2.0 * sigma2);
    let columns =
        Columns { x: ty.iter().map(|p| p[0]).collect(), y: ty.iter().map(|p| p[1]).collect(), z: ty.iter().map(|p| p[2]).collect() };
    // a source beyond the 27 cells around a target lies farther than √(d²min + r²) from it
    let reach2 = CUTOFF / inv;
    let grid = SourceGrid::new(ty, (2.0 * reach2).sqrt());
    let mut pt1 = vec![0.0; n];
    // Blocks depend on n only, and their sums are merged in order: the result is the same
    // bits whatever the thread count or work stealing (rayon's fold/reduce split adaptively).
    let blocks = (n / 256).clamp(1, 64);
    let block_len = n.div_ceil(blocks).max(1);
    let partial: Vec<Acc> = pt1
        .par_chunks_mut(block_len)
        .zip(x.par_chunks(block_len))
        .map(|(pt, xs)| pulp::Arch::new().dispatch(Block { pt, xs, ty, columns: &columns, grid: grid.as_ref(), reach2, inv, c }))
        .collect();
    let acc = partial.into_iter().reduce(Acc::merge).unwrap_or_else(|| Acc::new(m));
    let px = (0..m).map(|j| [acc.px[0][j], acc.px[1][j], acc.px[2][j]]).collect();
    let np = acc.p1.iter().sum();
    Posterior { p1: acc.p1, pt1, px, np }
}

/// One block of target rows, compiled for the widest vector unit found at run time.
struct Block<'a> {
    pt: &'a mut [f64],
    xs: &'a [[f64; 3]],
    ty: &'a [[f64; 3]],
    columns: &'a Columns,
    grid: Option<&'a SourceGrid>,
    reach2: f64,
    inv: f64,
    c: f64,
}

impl pulp::WithSimd for Block<'_> {
    type Output = Acc;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Acc {
        let mut acc = Acc::new(self.ty.len());
        let mut near = Vec::new();
        for (ptn, xn) in self.pt.iter_mut().zip(self.xs) {
            let local = self.grid.is_some_and(|g| g.near(*xn, self.ty, self.reach2, &mut near));
            *ptn = if local { acc.add_near(*xn, &mut near, self.inv, self.c) } else { acc.add_dense(*xn, self.columns, self.inv, self.c) };
        }
        acc
    }
}

/// The source points by coordinate, for the vectorised dense row.
struct Columns {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl Acc {
    /// One target against every source; returns its Pᵀ·1 entry.
    #[inline(always)]
    fn add_dense(&mut self, xn: [f64; 3], t: &Columns, inv: f64, c: f64) -> f64 {
        let Acc { p1, px, scratch } = self;
        // no reductions inside these loops, so they vectorise (strict FP order)
        let (x0, x1, x2) = (xn[0], xn[1], xn[2]);
        for (((e, a), b), cz) in scratch.iter_mut().zip(&t.x).zip(&t.y).zip(&t.z) {
            let (dx, dy, dz) = (x0 - a, x1 - b, x2 - cz);
            *e = fast_exp(-(dx * dx + dy * dy + dz * dz) * inv);
        }
        let mut sum = lane_sum(scratch);
        if sum < 1e-300 {
            // everything (nearly) underflowed: redo with libm so subnormals count as in pycpd
            for (j, e) in scratch.iter_mut().enumerate() {
                let d2 = (x0 - t.x[j]).powi(2) + (x1 - t.y[j]).powi(2) + (x2 - t.z[j]).powi(2);
                *e = (-d2 * inv).exp();
            }
            sum = lane_sum(scratch);
        }
        let den = if sum == 0.0 { f64::EPSILON } else { sum } + c;
        let inv_den = 1.0 / den;
        if inv_den.is_finite() {
            accumulate(scratch, p1, px, xn, |e| e * inv_den);
            sum * inv_den
        } else {
            // a subnormal sum: its reciprocal overflows, so divide (as pycpd does)
            accumulate(scratch, p1, px, xn, |e| e / den);
            sum / den
        }
    }

    /// One target against the sources `near` found (index, d²), the largest entry among them.
    #[inline(always)]
    fn add_near(&mut self, xn: [f64; 3], near: &mut [(u32, f64)], inv: f64, c: f64) -> f64 {
        let mut sum = 0.0;
        for (_, v) in near.iter_mut() {
            *v = fast_exp(-*v * inv);
            sum += *v;
        }
        let inv_den = 1.0 / (sum + c);
        for &(j, e) in near.iter() {
            let (j, p) = (j as usize, e * inv_den);
            self.p1[j] += p;
            for (col, x) in self.px.iter_mut().zip(xn) {
                col[j] += p * x;
            }
        }
        sum * inv_den
    }
}

/// Source points in a uniform grid whose cells are at least `cell` wide (CSR per cell).
struct SourceGrid {
    origin: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

/// A dense row's entries (`normalise`d from `scratch`) into P·1 and P·X: no reductions
/// inside, so the loop vectorises (strict FP order).
#[inline(always)]
fn accumulate(scratch: &[f64], p1: &mut [f64], px: &mut [Vec<f64>; 3], xn: [f64; 3], normalise: impl Fn(f64) -> f64) {
    let [px0, px1, px2] = px;
    for ((((e, q1), q0), qy), qz) in scratch.iter().zip(p1.iter_mut()).zip(px0.iter_mut()).zip(px1.iter_mut()).zip(px2.iter_mut()) {
        let p = normalise(*e);
        *q1 += p;
        *q0 += p * xn[0];
        *qy += p * xn[1];
        *qz += p * xn[2];
    }
}

/// Cells per source point at most.
const CELLS_PER_POINT: usize = 8;

impl SourceGrid {
    /// `None` when the points span under 4 such cells: then every row is taken whole.
    fn new(pts: &[[f64; 3]], cell: f64) -> Option<SourceGrid> {
        let (lo, hi) = crate::polyline::bbox(pts);
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        // counted in f64: with a tiny σ against a large set the count overflows any integer
        let per_axis = |cell: f64| -> [f64; 3] { std::array::from_fn(|k| ((hi[k] - lo[k]) / cell).floor() + 1.0) };
        let cells_of = |cell: f64| -> f64 { per_axis(cell).iter().product() };
        let mut cell = cell;
        if !(cell > 0.0 && extent.is_finite()) || extent < 4.0 * cell {
            return None;
        }
        while cells_of(cell) > (CELLS_PER_POINT * pts.len() + 64) as f64 {
            cell *= 1.5;
        }
        if extent < 4.0 * cell {
            return None;
        }
        let dims = per_axis(cell).map(|d| d as usize);
        let mut grid = SourceGrid { origin: lo, cell, dims, start: vec![0; dims.iter().product::<usize>() + 1], items: vec![0; pts.len()] };
        let cells: Vec<usize> = pts.iter().map(|p| grid.flat(grid.index_of(*p))).collect();
        for &c in &cells {
            grid.start[c + 1] += 1;
        }
        for c in 1..grid.start.len() {
            grid.start[c] += grid.start[c - 1];
        }
        let mut next = grid.start.clone();
        for (j, &c) in cells.iter().enumerate() {
            grid.items[next[c] as usize] = j as u32;
            next[c] += 1;
        }
        Some(grid)
    }

    fn index_of(&self, p: [f64; 3]) -> [i64; 3] {
        std::array::from_fn(|k| ((p[k] - self.origin[k]) / self.cell).floor() as i64)
    }

    fn flat(&self, i: [i64; 3]) -> usize {
        (i[0] as usize) + self.dims[0] * ((i[1] as usize) + self.dims[1] * (i[2] as usize))
    }

    /// Fills `near` with the sources within √(d²min + `reach2`) of `p` (index, d²) and returns
    /// true, or returns false when no source lies within √`reach2`.
    fn near(&self, p: [f64; 3], pts: &[[f64; 3]], reach2: f64, near: &mut Vec<(u32, f64)>) -> bool {
        near.clear();
        let i = self.index_of(p);
        let range = |k: usize| i[k].saturating_sub(1).max(0)..=i[k].saturating_add(1).min(self.dims[k] as i64 - 1);
        let mut d2min = f64::INFINITY;
        for z in range(2) {
            for y in range(1) {
                for x in range(0) {
                    let c = self.flat([x, y, z]);
                    for &j in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                        let d2 = twinmorph_geom::vec::norm2(twinmorph_geom::vec::sub(p, pts[j as usize]));
                        d2min = d2min.min(d2);
                        near.push((j, d2));
                    }
                }
            }
        }
        if !(d2min <= reach2) {
            return false;
        }
        near.retain(|&(_, d2)| d2 <= d2min + reach2);
        true
    }
}

/// Sum with four independent accumulators (vectorisable).
#[inline(always)]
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
    fn rows_taken_near_match_the_dense_posterior() {
        // a long curve and a small σ, so the grid is used; the last target lies off the curve
        let mut x: Vec<[f64; 3]> = (0..900)
            .map(|i| {
                let t = i as f64 * 0.02;
                [3.0 * t.cos(), 3.0 * t.sin(), 0.3 * t]
            })
            .collect();
        x.push([3.05, 0.01, -0.5]);
        let y: Vec<[f64; 3]> = (0..300)
            .map(|i| {
                let t = i as f64 * 0.061;
                [3.05 * t.cos(), 3.0 * t.sin() + 0.01, 0.3 * t]
            })
            .collect();
        for &(s2, w) in &[(1e-3, 0.0), (4e-3, 0.1), (2e-4, 0.0)] {
            assert!(SourceGrid::new(&y, (4.0 * CUTOFF * s2).sqrt()).is_some());
            let post = expectation(&x, &y, s2, w);
            let (p1, pt1, px) = dense(&x, &y, s2, w);
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-3);
            for (j, (&got, &want)) in post.p1.iter().zip(&p1).enumerate() {
                assert!(rel(got, want) < 1e-12, "p1[{j}] {got} against {want}");
            }
            for (got, want) in post.px.iter().zip(&px) {
                assert!(got.iter().zip(want).all(|(&a, &b)| rel(a, b) < 1e-12), "px {got:?} against {want:?}");
            }
            for (&got, &want) in post.pt1.iter().zip(&pt1) {
                assert!(rel(got, want) < 1e-12, "pt1 {got} against {want}");
            }
        }
    }

    #[test]
    fn a_vanishing_sigma_neither_overflows_the_grid_nor_changes_the_posterior() {
        // CPD converging on three points drives σ² towards zero: the grid's cell count is huge;
        // at σ² 0.1 a row's sum is subnormal and its reciprocal overflows
        let y = [[20.0, 7.0, 0.0], [10.0, 0.0, 0.0], [0.0, 7.0, 0.0]];
        let x = [[20.0, 0.0, 0.0], [30.0, 7.0, 3.0], [10.0, 14.0, 0.0]];
        let post = expectation(&x, &y, 1e-300, 0.0);
        assert!(post.p1.iter().chain(&post.pt1).all(|&p| p == 0.0), "every entry underflows: pycpd's eps guard");
        for s2 in [0.1, 30.0] {
            let post = expectation(&x, &y, s2, 0.0);
            let (p1, pt1, _) = dense(&x, &y, s2, 0.0);
            for (a, b) in post.p1.iter().zip(&p1).chain(post.pt1.iter().zip(&pt1)) {
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1e-3), "σ² {s2}: {a} against {b}");
            }
        }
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
