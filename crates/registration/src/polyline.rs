//! Perimeters as polylines (`&[[f64;3]]` + closed flag): arc length, centroid, resampling, distances.
//! Small, allocation-light helpers shared by matching, CPD set-up and the slip fix.

use crate::error::{RegError, Side};
use rayon::prelude::*;
use twinmorph_geom::vec::{cross, dist, dot, lerp, norm, sub};

/// A perimeter: points in order along the curve; `closed` joins the last point to the first.
#[derive(Debug, Clone, Copy)]
pub struct Polyline<'a> {
    pub points: &'a [[f64; 3]],
    pub closed: bool,
}

impl<'a> Polyline<'a> {
    pub fn new(points: &'a [[f64; 3]], closed: bool) -> Self {
        Self { points, closed }
    }
    /// Number of segments (elements).
    pub fn n_segments(&self) -> usize {
        let n = self.points.len();
        if n < 2 {
            0
        } else if self.closed {
            n
        } else {
            n - 1
        }
    }
    /// Segment `e` as (start, end) points.
    pub fn segment(&self, e: usize) -> ([f64; 3], [f64; 3]) {
        let n = self.points.len();
        (self.points[e], self.points[(e + 1) % n])
    }
    /// Segment lengths.
    pub fn segment_lengths(&self) -> Vec<f64> {
        (0..self.n_segments())
            .map(|e| {
                let (a, b) = self.segment(e);
                dist(a, b)
            })
            .collect()
    }
    /// Total arc length.
    pub fn length(&self) -> f64 {
        self.segment_lengths().iter().sum()
    }
    /// Cumulative arc length at each point (first is 0).
    pub fn cumulative(&self) -> Vec<f64> {
        let mut s = Vec::with_capacity(self.points.len());
        let mut acc = 0.0;
        for i in 0..self.points.len() {
            s.push(acc);
            if i + 1 < self.points.len() {
                acc += dist(self.points[i], self.points[i + 1]);
            }
        }
        s
    }
    /// Characteristic length: arc length after Taubin λ|μ smoothing (5 passes, λ = 0.5,
    /// μ = −0.51), which removes the zig-zag of scan-mesh boundary edges (it inflates the raw
    /// length by 10–30 %) and leaves smooth curves alone (coarse circles: 0 % at 24 nodes,
    /// −1.6 % at 12).
    pub fn characteristic_length(&self) -> f64 {
        let n = self.points.len();
        if n < 3 {
            return self.length();
        }
        let mut p = self.points.to_vec();
        let mut q = p.clone();
        for _ in 0..5 {
            for f in [0.5, -0.51] {
                for i in 0..n {
                    if !self.closed && (i == 0 || i + 1 == n) {
                        q[i] = p[i];
                        continue;
                    }
                    let (a, b) = (p[(i + n - 1) % n], p[(i + 1) % n]);
                    q[i] = std::array::from_fn(|k| p[i][k] + f * (0.5 * (a[k] + b[k]) - p[i][k]));
                }
                std::mem::swap(&mut p, &mut q);
            }
        }
        Polyline::new(&p, self.closed).length()
    }
    /// Centre of mass of the curve (length-weighted segment midpoints), i.e. the centroid of a
    /// dense equidistant re-sampling, independent of how the curve is meshed.
    pub fn centroid(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        let mut total = 0.0;
        for e in 0..self.n_segments() {
            let (a, b) = self.segment(e);
            let l = dist(a, b);
            for k in 0..3 {
                c[k] += l * 0.5 * (a[k] + b[k]);
            }
            total += l;
        }
        if total > 0.0 {
            c.map(|v| v / total)
        } else {
            mean(self.points)
        }
    }
    /// Point at arc length `s` (wrapped for closed curves, clamped for open ones), given `cum`
    /// from [`Polyline::cumulative`] and the total `length`. NaN for an empty polyline.
    pub fn eval(&self, cum: &[f64], length: f64, s: f64) -> [f64; 3] {
        let n = self.points.len();
        if n == 0 || cum.len() != n {
            return [f64::NAN; 3];
        }
        if n == 1 || !(length > 0.0) {
            return self.points[0];
        }
        let s = if self.closed { s.rem_euclid(length) } else { s.clamp(0.0, length) };
        // index of the segment containing s
        let i = match cum.binary_search_by(|v| v.partial_cmp(&s).unwrap_or(std::cmp::Ordering::Less)) {
            Ok(i) => i,
            Err(i) => i.saturating_sub(1),
        };
        let i = i.min(self.n_segments().saturating_sub(1));
        let a = self.points[i];
        let b = self.points[(i + 1) % n];
        let seg_end = if i + 1 < n { cum[i + 1] } else { length };
        let l = seg_end - cum[i];
        let t = if l > 0.0 { ((s - cum[i]) / l).clamp(0.0, 1.0) } else { 0.0 };
        lerp(a, b, t)
    }
    /// Equidistant re-sampling by arc length with `n` points (closed: no repeated end point).
    pub fn resample(&self, n: usize) -> Vec<[f64; 3]> {
        let cum = self.cumulative();
        let len = self.length();
        if n == 0 || self.points.is_empty() {
            return Vec::new();
        }
        let step = if self.closed {
            len / n as f64
        } else if n > 1 {
            len / (n - 1) as f64
        } else {
            0.0
        };
        (0..n).map(|i| self.eval(&cum, len, i as f64 * step)).collect()
    }
    /// Distance from `p` to the nearest point of the curve.
    pub fn distance_to(&self, p: [f64; 3]) -> f64 {
        if self.points.len() == 1 {
            return dist(p, self.points[0]);
        }
        (0..self.n_segments())
            .map(|e| {
                let (a, b) = self.segment(e);
                dist_point_segment(p, a, b)
            })
            .fold(f64::INFINITY, f64::min)
    }
    /// The nearest point of the curve to `p`.
    pub fn closest_point(&self, p: [f64; 3]) -> [f64; 3] {
        let mut best = (f64::INFINITY, self.points.first().copied().unwrap_or(p));
        for e in 0..self.n_segments() {
            let (a, b) = self.segment(e);
            let (q, _) = twinmorph_geom::closest::tri::closest_on_segment(p, a, b);
            let d = dist(p, q);
            if d < best.0 {
                best = (d, q);
            }
        }
        best.1
    }
    /// The parameter, in the table `cum` of [`Polyline::eval`] (of total `length`), of the
    /// nearest point of the curve to `p`.
    pub fn closest_param(&self, cum: &[f64], length: f64, p: [f64; 3]) -> f64 {
        let mut best = (f64::INFINITY, 0.0);
        for e in 0..self.n_segments() {
            let (a, b) = self.segment(e);
            let (q, t) = twinmorph_geom::closest::tri::closest_on_segment(p, a, b);
            let d = dist(p, q);
            let end = if e + 1 < cum.len() { cum[e + 1] } else { length };
            if d < best.0 {
                best = (d, cum[e] + t * (end - cum[e]));
            }
        }
        best.1
    }
    /// Distances from many points to the curve (parallel brute force; perimeters are small).
    pub fn distances_to(&self, pts: &[[f64; 3]]) -> Vec<f64> {
        pts.par_iter().map(|&p| self.distance_to(p)).collect()
    }
    /// Unsigned turning angle (radians) at each point; 0 at the ends of open chains.
    pub fn turning_angles(&self) -> Vec<f64> {
        let n = self.points.len();
        (0..n)
            .map(|i| {
                if !self.closed && (i == 0 || i + 1 == n) || n < 3 {
                    return 0.0;
                }
                let a = self.points[(i + n - 1) % n];
                let b = self.points[i];
                let c = self.points[(i + 1) % n];
                angle_between(sub(b, a), sub(c, b))
            })
            .collect()
    }
}

/// Checks finiteness, point count, duplicates and collinearity of a point set.
pub fn validate_points(pts: &[[f64; 3]], side: Side, need: usize) -> Result<(), RegError> {
    validate(pts, side, need, false)
}

/// As [`validate_points`] but allowing repeated points: a scan boundary loop may pass a pinch
/// vertex twice, and only its arc-length re-sampling is registered.
pub fn validate_scan_curve(pts: &[[f64; 3]]) -> Result<(), RegError> {
    validate(pts, Side::Scan, 3, true)
}

fn validate(pts: &[[f64; 3]], side: Side, need: usize, allow_duplicates: bool) -> Result<(), RegError> {
    if pts.len() < need {
        return Err(RegError::TooFewPoints { side, got: pts.len(), need });
    }
    if let Some((index, &point)) = pts.iter().enumerate().find(|(_, p)| p.iter().any(|v| !v.is_finite())) {
        return Err(RegError::NonFinite { side, index, point });
    }
    let (lo, hi) = bbox(pts);
    let diag = dist(lo, hi);
    let tol = 1e-9 * diag.max(f64::MIN_POSITIVE);
    if !(diag > 0.0) {
        return Err(RegError::DuplicatePoints { side, first: 0, second: 1, distance: 0.0 });
    }
    // duplicates: sort by x, compare within a sliding x-window of width tol
    let mut order: Vec<usize> = if allow_duplicates { Vec::new() } else { (0..pts.len()).collect() };
    order.sort_by(|&a, &b| pts[a][0].total_cmp(&pts[b][0]));
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if pts[j][0] - pts[i][0] > tol {
                break;
            }
            let d = dist(pts[i], pts[j]);
            if d <= tol {
                let (first, second) = (i.min(j), i.max(j));
                return Err(RegError::DuplicatePoints { side, first, second, distance: d });
            }
        }
    }
    let ev = covariance_eigenvalues(pts);
    let ratio = if ev[2] > 0.0 { (ev[1] / ev[2]).sqrt() } else { 0.0 };
    if ratio < 1e-9 {
        return Err(RegError::Collinear { side, ratio });
    }
    Ok(())
}

/// Eigenvalues (ascending) of the 3x3 covariance of a point set.
pub fn covariance_eigenvalues(pts: &[[f64; 3]]) -> [f64; 3] {
    let c = mean(pts);
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for p in pts {
        let d = nalgebra::Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
        m += d * d.transpose();
    }
    m /= pts.len().max(1) as f64;
    let mut ev: Vec<f64> = m.symmetric_eigenvalues().iter().copied().collect();
    ev.sort_by(f64::total_cmp);
    [ev[0], ev[1], ev[2]]
}

pub fn bbox(pts: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in pts {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

pub fn mean(pts: &[[f64; 3]]) -> [f64; 3] {
    let mut c = [0.0; 3];
    for p in pts {
        for k in 0..3 {
            c[k] += p[k];
        }
    }
    let n = pts.len().max(1) as f64;
    c.map(|v| v / n)
}

/// Angle between two vectors, robust near 0 and π (atan2 of |a×b| and a·b).
pub fn angle_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}

pub fn dist_point_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let t = if l2 > 0.0 { (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    dist(p, lerp(a, b, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Vec<[f64; 3]> {
        vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0]]
    }

    #[test]
    fn length_centroid_eval_closed_square() {
        let pts = square();
        let pl = Polyline::new(&pts, true);
        assert_eq!(pl.length(), 8.0);
        assert_eq!(pl.centroid(), [1.0, 1.0, 0.0]);
        let cum = pl.cumulative();
        assert_eq!(pl.eval(&cum, 8.0, 7.0), [0.0, 1.0, 0.0]);
        assert_eq!(pl.eval(&cum, 8.0, 9.0), [1.0, 0.0, 0.0]);
        let open = Polyline::new(&pts, false);
        assert_eq!(open.length(), 6.0);
        assert_eq!(open.resample(4), vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0]]);
        assert_eq!(pl.distance_to([1.0, 1.5, 3.0]), (0.25f64 + 9.0).sqrt());
    }

    #[test]
    fn characteristic_length_ignores_zigzag_keeps_coarse_circles() {
        let circle = |n: usize, zig: f64| -> Vec<[f64; 3]> {
            (0..n)
                .map(|i| {
                    let t = i as f64 / n as f64 * std::f64::consts::TAU;
                    let r = 15.0 + if i % 2 == 0 { zig } else { -zig };
                    [r * t.cos(), r * t.sin(), 0.0]
                })
                .collect()
        };
        let exact = std::f64::consts::TAU * 15.0;
        let coarse = circle(24, 0.0);
        let c = Polyline::new(&coarse, true);
        assert!((c.characteristic_length() / c.length() - 1.0).abs() < 2e-3);
        let zz = circle(200, 0.4);
        let z = Polyline::new(&zz, true);
        assert!(z.length() / exact > 1.1, "zig-zag inflates the raw length");
        assert!((z.characteristic_length() / exact - 1.0).abs() < 0.01, "{}", z.characteristic_length() / exact);
    }

    #[test]
    fn validation_errors_are_typed() {
        let mut pts = square();
        pts[2][1] = f64::NAN;
        assert!(matches!(validate_points(&pts, Side::Fe, 3), Err(RegError::NonFinite { index: 2, .. })));
        let mut pts = square();
        pts.push([2.0, 0.0, 0.0]);
        assert!(matches!(validate_points(&pts, Side::Scan, 3), Err(RegError::DuplicatePoints { first: 1, second: 4, .. })));
        let line: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 2.0 * i as f64, 1.0]).collect();
        assert!(matches!(validate_points(&line, Side::Fe, 3), Err(RegError::Collinear { .. })));
        assert!(matches!(validate_points(&square()[..2], Side::Fe, 3), Err(RegError::TooFewPoints { got: 2, .. })));
        assert!(validate_points(&square(), Side::Fe, 3).is_ok());
        let mut pinch = square();
        pinch.push([2.0, 0.0, 0.0]);
        assert!(validate_scan_curve(&pinch).is_ok());
    }
}
