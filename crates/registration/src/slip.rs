//! Tangential-slip fix: re-parametrises the registered perimeter by arc length between corner
//! anchors so FE nodes keep their relative spacing (CPD alone slides points along curves).
//!
//! Why this choice: along a smooth stretch of curve the tangential component of the motion is not
//! observable from the curve shape, and non-rigid CPD fills that gap with a density-matching bias
//! (equal-weight GMM centroids bunch where the target is dense). Where the curve turns sharply
//! (corners, tight radii) sliding would change the shape, so CPD's correspondence is trustworthy
//! there. We therefore keep CPD's correspondence only at turning-weighted corner centres and
//! stretch the FE spacing uniformly (piecewise-linear arc-length map) between them, evaluating
//! positions on a dense image of the FE curve under the registration map (smooth, no chord error).
//! Closed curves without corners keep CPD's mean tangential offset and a uniform stretch.
//! With a partial scan, corners the scan does not measure are not trusted, and an interval that
//! contains unmeasured nodes is filled from its trusted anchors outward with the stretch of the
//! fully measured intervals (a uniform stretch across the gap would shift measured nodes too).

use crate::polyline::Polyline;
use twinmorph_geom::vec::lerp;

/// Parameters of the slip fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipParams {
    pub enabled: bool,
    /// A node is in a corner region if its curvature exceeds this multiple of the mean curvature.
    pub corner_ratio: f64,
    /// A corner region anchors only if its total turning exceeds this (radians).
    pub min_corner_turn: f64,
    /// Sub-points per FE element of the dense registered curve.
    pub upsample: usize,
}

impl Default for SlipParams {
    fn default() -> Self {
        SlipParams { enabled: true, corner_ratio: 3.0, min_corner_turn: 20f64.to_radians(), upsample: 8 }
    }
}

/// A map of source points to registered positions.
pub(crate) type PointMap<'a> = dyn Fn(&[[f64; 3]]) -> Vec<[f64; 3]> + 'a;

pub(crate) struct SlipResult {
    pub positions: Vec<[f64; 3]>,
    /// Positions CPD alone gives the nodes (for comparison).
    pub raw: Vec<[f64; 3]>,
    pub anchors: usize,
}

/// Linear interpolation in a monotone table (xs ascending).
fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let i = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
    let (x0, x1) = (xs[i - 1], xs[i]);
    let t = if x1 > x0 { ((x - x0) / (x1 - x0)).clamp(0.0, 1.0) } else { 0.0 };
    ys[i - 1] + t * (ys[i] - ys[i - 1])
}

/// Turning-weighted centres (arc length on the FE curve) of its corner regions.
fn corner_anchors(fe: &Polyline, s: &[f64], total: f64, p: &SlipParams) -> Vec<f64> {
    let n = fe.points.len();
    let theta = fe.turning_angles();
    let seg = fe.segment_lengths();
    let turn: f64 = theta.iter().sum();
    if turn <= 0.0 || n < 3 {
        return Vec::new();
    }
    let mean_k = turn / total;
    let local = |i: usize| -> f64 {
        let prev = if i > 0 {
            seg[i - 1]
        } else if fe.closed {
            seg[n - 1]
        } else {
            seg[0]
        };
        let next = if i < seg.len() { seg[i] } else { prev };
        theta[i] / (0.5 * (prev + next))
    };
    let in_corner: Vec<bool> = (0..n).map(|i| theta[i] > 0.0 && local(i) >= p.corner_ratio * mean_k).collect();
    // walk the nodes starting after a non-corner node so that no region is split by the wrap
    let start = match in_corner.iter().position(|&c| !c) {
        Some(k) => k,
        None => return Vec::new(),
    };
    let mut anchors = Vec::new();
    let (mut wsum, mut ssum) = (0.0, 0.0);
    for step in 1..=n {
        let idx = start + step;
        let (i, si) = if idx >= n { (idx - n, s[idx - n] + total) } else { (idx, s[idx]) };
        if in_corner[i] {
            wsum += theta[i];
            ssum += theta[i] * si;
        }
        if (!in_corner[i] || step == n) && wsum > 0.0 {
            if wsum >= p.min_corner_turn {
                anchors.push((ssum / wsum).rem_euclid(total));
            }
            wsum = 0.0;
            ssum = 0.0;
        }
    }
    anchors.sort_by(f64::total_cmp);
    anchors
}

/// Registered node positions with FE arc-length spacing preserved between anchors.
/// `map` sends source points to their registered positions. `covered` (partial scans) marks the
/// nodes the scan measures: an anchor interval containing unmeasured nodes is not stretched
/// uniformly across the gap (CPD's correspondence is worst at the end of a measured stretch);
/// instead each side is carried from its own anchor with the stretch of the measured intervals.
pub(crate) fn reparametrise(fe: &Polyline, map: &PointMap, p: &SlipParams, covered: Option<&[bool]>) -> SlipResult {
    let n = fe.points.len();
    let seg = fe.segment_lengths();
    let s = fe.cumulative();
    let total: f64 = seg.iter().sum();
    let k = p.upsample.max(1).min((50_000 / n.max(1)).max(1));
    let (mut zd, mut sd) = (Vec::new(), Vec::new());
    for (e, &l) in seg.iter().enumerate() {
        let (a, b) = fe.segment(e);
        for j in 0..k {
            zd.push(lerp(a, b, j as f64 / k as f64));
            sd.push(s[e] + l * j as f64 / k as f64);
        }
    }
    if !fe.closed {
        zd.push(fe.points[n - 1]);
        sd.push(total);
    }
    let cd = map(&zd);
    let raw: Vec<[f64; 3]> = (0..n).map(|i| cd[(i * k).min(cd.len() - 1)]).collect();
    if !p.enabled {
        return SlipResult { positions: raw.clone(), raw, anchors: 0 };
    }
    let covered: Vec<bool> = match covered {
        Some(c) if c.len() == n => c.to_vec(),
        _ => vec![true; n],
    };
    let curve = Polyline::new(&cd, fe.closed);
    let td = curve.cumulative();
    let length = curve.length();
    // table s → t of CPD's own correspondence, closed with the wrap point
    let (mut st, mut tt) = (sd.clone(), td.clone());
    if fe.closed {
        st.push(total);
        tt.push(length);
    }
    let corr = |x: f64| interp(&st, &tt, x);
    let corners: Vec<(f64, f64)> = corner_anchors(fe, &s, total, p).into_iter().map(|x| (x, corr(x))).collect();
    let n_anchors = corners.len();
    // a corner anchors only where the scan measures it (node nearest to the anchor covered)
    let trusted = |x: f64| -> bool {
        let i = s.partition_point(|&v| v <= x).min(n);
        let prev = i.saturating_sub(1);
        let next = if i == n {
            if fe.closed {
                0
            } else {
                n - 1
            }
        } else {
            i
        };
        let dn = if i == n { total - x } else { s[next] - x };
        covered[if x - s[prev] <= dn { prev } else { next }]
    };
    // anchor table (xs, ys, trusted) covering every node's s
    let (mut xs, mut ys, mut ok) = (Vec::new(), Vec::new(), Vec::new());
    if !fe.closed {
        xs.push(0.0);
        ys.push(0.0);
        ok.push(covered[0]);
        for &(x, y) in corners.iter().filter(|(x, _)| *x > 0.0 && *x < total) {
            xs.push(x);
            ys.push(y);
            ok.push(trusted(x));
        }
        xs.push(total);
        ys.push(length);
        ok.push(covered[n - 1]);
    } else if corners.is_empty() {
        // no corners: mean tangential offset of the measured nodes, uniform stretch
        let r = length / total;
        let (sum, cnt) = s.iter().zip(&covered).filter(|(_, c)| **c).fold((0.0, 0usize), |(a, c), (x, _)| (a + corr(*x) - r * x, c + 1));
        let o = if cnt > 0 { sum / cnt as f64 } else { 0.0 };
        let positions = s.iter().map(|&x| curve.eval(&td, length, r * x + o)).collect();
        return SlipResult { positions, raw, anchors: 0 };
    } else {
        let (first, last) = (corners[0], corners[n_anchors - 1]);
        xs.push(last.0 - total);
        ys.push(last.1 - length);
        for &(x, y) in &corners {
            xs.push(x);
            ys.push(y);
        }
        xs.push(first.0 + total);
        ys.push(first.1 + length);
        ok = xs.iter().map(|&x| trusted(x.rem_euclid(total))).collect();
    }
    let interval = |x: f64| xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1) - 1;
    let mut gap = vec![false; xs.len() - 1];
    for i in 0..n {
        if !covered[i] {
            gap[interval(s[i])] = true;
        }
    }
    // stretch of the fully measured intervals (fallback: overall)
    let (mut dy, mut dx) = (0.0, 0.0);
    for j in 0..gap.len() {
        if !gap[j] && ok[j] && ok[j + 1] {
            dy += ys[j + 1] - ys[j];
            dx += xs[j + 1] - xs[j];
        }
    }
    let r = if dx > 0.0 { dy / dx } else { length / total };
    let phi: Vec<f64> = (0..n)
        .map(|i| {
            let x = s[i];
            let j = interval(x);
            if !gap[j] && ok[j] && ok[j + 1] {
                return interp(&xs[j..j + 2], &ys[j..j + 2], x);
            }
            let left = ys[j] + r * (x - xs[j]);
            let right = ys[j + 1] - r * (xs[j + 1] - x);
            let (lok, rok) = (ok[j], ok[j + 1]);
            if !lok && !rok {
                return corr(x);
            }
            // a trusted anchor carries the FE spacing towards the untrusted one
            if !rok {
                return left;
            }
            if !lok {
                return right;
            }
            // unmeasured stretch inside this interval
            let inside: Vec<f64> = (0..n).filter(|&q| !covered[q] && interval(s[q]) == j).map(|q| s[q]).collect();
            let (u0, u1) = (inside.iter().copied().fold(f64::INFINITY, f64::min), inside.iter().copied().fold(f64::NEG_INFINITY, f64::max));
            if x < u0 {
                left
            } else if x > u1 {
                right
            } else {
                let w = if u1 > u0 { (x - u0) / (u1 - u0) } else { 0.5 };
                (1.0 - w) * left + w * right
            }
        })
        .collect();
    let positions = phi.iter().map(|&t| curve.eval(&td, length, t)).collect();
    SlipResult { positions, raw, anchors: n_anchors }
}

/// max over elements of |ℓ'/ℓ − 1| between two node sets of the same polyline.
pub fn max_element_length_change(orig: &Polyline, moved: &[[f64; 3]]) -> f64 {
    let before = orig.segment_lengths();
    let after = Polyline::new(moved, orig.closed).segment_lengths();
    before.iter().zip(&after).map(|(b, a)| (a / b - 1.0).abs()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rounded square (side 40, radius 5) with non-uniform node spacing.
    fn rounded_square() -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        let (a, r) = (15.0, 5.0);
        let corners = [(a, a), (-a, a), (-a, -a), (a, -a)];
        for (k, &(cx, cy)) in corners.iter().enumerate() {
            let a0 = k as f64 * std::f64::consts::FRAC_PI_2;
            for j in 0..5 {
                let t = a0 + j as f64 / 4.0 * std::f64::consts::FRAC_PI_2;
                v.push([cx + r * t.cos(), cy + r * t.sin(), 0.0]);
            }
            // straight edge to the next corner, nodes denser at its start
            let (nx, ny) = corners[(k + 1) % 4];
            let t1 = a0 + std::f64::consts::FRAC_PI_2;
            let p0 = [cx + r * t1.cos(), cy + r * t1.sin()];
            let p1 = [nx + r * t1.cos(), ny + r * t1.sin()];
            for j in 1..8 {
                let u = (j as f64 / 8.0).powf(1.3);
                v.push([p0[0] + u * (p1[0] - p0[0]), p0[1] + u * (p1[1] - p0[1]), 0.0]);
            }
        }
        v
    }

    #[test]
    fn identity_and_rigid_maps_keep_nodes() {
        let pts = rounded_square();
        let pl = Polyline::new(&pts, true);
        let id = |z: &[[f64; 3]]| z.to_vec();
        let r = reparametrise(&pl, &id, &SlipParams::default(), None);
        assert_eq!(r.anchors, 4);
        for (a, b) in r.positions.iter().zip(&pts) {
            assert!(twinmorph_geom::vec::dist(*a, *b) < 1e-9);
        }
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let rot = |z: &[[f64; 3]]| z.iter().map(|p| [c * p[0] - s * p[1] + 2.0, s * p[0] + c * p[1], p[2] + 1.0]).collect::<Vec<_>>();
        let r = reparametrise(&pl, &rot, &SlipParams::default(), None);
        let want = rot(&pts);
        for (a, b) in r.positions.iter().zip(&want) {
            assert!(twinmorph_geom::vec::dist(*a, *b) < 1e-9);
        }
    }

    #[test]
    fn sliding_map_is_undone_between_corners() {
        // a map that keeps the curve but slides nodes along straight edges (bunching them)
        let pts = rounded_square();
        let pl = Polyline::new(&pts, true);
        let slide = |z: &[[f64; 3]]| {
            z.iter()
                .map(|p| {
                    let mut q = *p;
                    if p[1].abs() >= 19.999 && p[0].abs() < 15.0 {
                        q[0] = 15.0 * (p[0] / 15.0).powi(3).signum() * (p[0] / 15.0).abs().powf(0.7);
                    }
                    q
                })
                .collect::<Vec<_>>()
        };
        let r = reparametrise(&pl, &slide, &SlipParams::default(), None);
        let raw_change = max_element_length_change(&pl, &r.raw);
        let fixed_change = max_element_length_change(&pl, &r.positions);
        assert!(raw_change > 0.2, "the test map should bunch elements ({raw_change})");
        assert!(fixed_change < 1e-6, "slip fix left {fixed_change}");
        for (a, b) in r.positions.iter().zip(&pts) {
            assert!(twinmorph_geom::vec::dist(*a, *b) < 1e-6);
        }
    }

    #[test]
    fn corner_free_loop_keeps_mean_offset_and_open_chain_keeps_ends() {
        let circ: Vec<[f64; 3]> = (0..30)
            .map(|i| {
                let t = i as f64 / 30.0 * std::f64::consts::TAU;
                [10.0 * t.cos(), 10.0 * t.sin(), 0.0]
            })
            .collect();
        let pl = Polyline::new(&circ, true);
        let turn = |z: &[[f64; 3]]| {
            z.iter()
                .map(|p| {
                    let (c, s) = (0.05f64.cos(), 0.05f64.sin());
                    [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
                })
                .collect::<Vec<_>>()
        };
        let r = reparametrise(&pl, &turn, &SlipParams::default(), None);
        assert_eq!(r.anchors, 0);
        for (a, b) in r.positions.iter().zip(&turn(&circ)) {
            assert!(twinmorph_geom::vec::dist(*a, *b) < 1e-3);
        }
        let chain: Vec<[f64; 3]> = (0..20).map(|i| [i as f64 * (1.0 + 0.02 * i as f64), (i as f64 * 0.3).sin(), 0.0]).collect();
        let pc = Polyline::new(&chain, false);
        let stretch = |z: &[[f64; 3]]| z.iter().map(|p| [1.1 * p[0], p[1], p[2]]).collect::<Vec<_>>();
        let r = reparametrise(&pc, &stretch, &SlipParams::default(), None);
        let want = stretch(&chain);
        assert!(twinmorph_geom::vec::dist(r.positions[0], want[0]) < 1e-12);
        assert!(twinmorph_geom::vec::dist(r.positions[19], want[19]) < 1e-9);
    }
}
