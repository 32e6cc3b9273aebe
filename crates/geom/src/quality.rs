//! Element quality per Table 4 of the paper (ABAQUS "verify mesh" defaults) for 3- and 4-node
//! shells, and detection of elements inverted relative to a reference configuration.

use crate::normals::face_normal;
use crate::vec::{angle, cross, dist, dot, norm, sub, V3};

/// Limits of the checks; [`Default`] is Table 4. The metric definitions follow Abaqus/CAE's
/// "Verify Mesh" (shape factor against the equilateral triangle of equal circumradius, aspect
/// ratio = longest / shortest edge).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QualityLimits {
    /// Triangle fails if its shape factor is below this (0.01).
    pub tri_shape_factor_min: f64,
    /// Triangle fails if a corner angle is below this, degrees (5).
    pub tri_angle_min_deg: f64,
    /// Triangle fails if a corner angle is above this, degrees (170).
    pub tri_angle_max_deg: f64,
    /// Quad fails if a corner angle is below this, degrees (10).
    pub quad_angle_min_deg: f64,
    /// Quad fails if a corner angle is above this, degrees (160).
    pub quad_angle_max_deg: f64,
    /// Element fails if its aspect ratio is above this (10).
    pub aspect_ratio_max: f64,
    /// Element fails if an edge is shorter than this, model length units (0.01 mm).
    pub edge_min: f64,
}

impl Default for QualityLimits {
    fn default() -> Self {
        QualityLimits {
            tri_shape_factor_min: 0.01,
            tri_angle_min_deg: 5.0,
            tri_angle_max_deg: 170.0,
            quad_angle_min_deg: 10.0,
            quad_angle_max_deg: 160.0,
            aspect_ratio_max: 10.0,
            edge_min: 0.01,
        }
    }
}

/// The metrics of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementQuality {
    /// Triangles only. Shape factor = A / A_opt, where A_opt = (3√3/4)·R² is the area of the
    /// equilateral triangle with the same circumradius R = abc / (4A); equivalently
    /// `64·A³ / (3√3·a²·b²·c²)`. 1 for an equilateral triangle, 0 for a degenerate one.
    pub shape_factor: Option<f64>,
    /// Smallest corner angle, degrees. Corner angle = `atan2(|e1×e2|, e1·e2)` between the two
    /// edges leaving the corner (in 3-D, so a warped quad is measured on its own corners).
    pub min_angle_deg: f64,
    /// Largest corner angle, degrees (same definition).
    pub max_angle_deg: f64,
    /// Aspect ratio = longest edge / shortest edge (ABAQUS' definition; ∞ for a zero edge).
    pub aspect_ratio: f64,
    /// Shortest edge length.
    pub min_edge: f64,
}

/// Bit flags of failed criteria.
pub mod fail {
    pub const SHAPE_FACTOR: u8 = 1;
    pub const ANGLE_SMALL: u8 = 2;
    pub const ANGLE_LARGE: u8 = 4;
    pub const ASPECT_RATIO: u8 = 8;
    pub const SHORT_EDGE: u8 = 16;
    /// Names in bit order, for reports.
    pub const NAMES: [&str; 5] = ["shape_factor", "angle_small", "angle_large", "aspect_ratio", "short_edge"];
}

/// Metrics of a triangle or quad (`None` for other node counts).
pub fn element_quality(coords: &[V3], nodes: &[u32]) -> Option<ElementQuality> {
    let k = nodes.len();
    if k != 3 && k != 4 {
        return None;
    }
    let p: Vec<V3> = nodes.iter().map(|&i| coords[i as usize]).collect();
    let edges: Vec<f64> = (0..k).map(|i| dist(p[i], p[(i + 1) % k])).collect();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for &e in &edges {
        lo = lo.min(e);
        hi = hi.max(e);
    }
    let (mut amin, mut amax) = (f64::INFINITY, 0.0f64);
    for i in 0..k {
        let a = angle(sub(p[(i + 1) % k], p[i]), sub(p[(i + k - 1) % k], p[i])).to_degrees();
        amin = amin.min(a);
        amax = amax.max(a);
    }
    let shape_factor = (k == 3).then(|| {
        let area = 0.5 * norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
        let prod = edges[0] * edges[0] * edges[1] * edges[1] * edges[2] * edges[2];
        if prod > 0.0 {
            64.0 * area.powi(3) / (3.0 * 3f64.sqrt() * prod)
        } else {
            0.0
        }
    });
    Some(ElementQuality {
        shape_factor,
        min_angle_deg: amin,
        max_angle_deg: amax,
        aspect_ratio: if lo > 0.0 { hi / lo } else { f64::INFINITY },
        min_edge: lo,
    })
}

/// Failed-criteria flags of one element's metrics (0 = passes).
pub fn failures(q: &ElementQuality, is_quad: bool, lim: &QualityLimits) -> u8 {
    let mut f = 0;
    if q.shape_factor.is_some_and(|s| s < lim.tri_shape_factor_min) {
        f |= fail::SHAPE_FACTOR;
    }
    let (amin, amax) =
        if is_quad { (lim.quad_angle_min_deg, lim.quad_angle_max_deg) } else { (lim.tri_angle_min_deg, lim.tri_angle_max_deg) };
    if q.min_angle_deg < amin {
        f |= fail::ANGLE_SMALL;
    }
    if q.max_angle_deg > amax {
        f |= fail::ANGLE_LARGE;
    }
    if q.aspect_ratio > lim.aspect_ratio_max {
        f |= fail::ASPECT_RATIO;
    }
    if q.min_edge < lim.edge_min {
        f |= fail::SHORT_EDGE;
    }
    f
}

/// Result of [`check_quality`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QualityReport {
    /// Elements checked (3- and 4-node).
    pub checked: usize,
    /// Failing elements: (element index in the input list, [`fail`] flags).
    pub failing: Vec<(u32, u8)>,
    /// Number of failing elements per criterion, in [`fail::NAMES`] order.
    pub per_criterion: [usize; 5],
}

/// Checks every 3- or 4-node element against `lim` (other node counts are skipped).
pub fn check_quality<F: AsRef<[u32]>>(coords: &[V3], elements: &[F], lim: &QualityLimits) -> QualityReport {
    let mut r = QualityReport::default();
    for (i, e) in elements.iter().enumerate() {
        let e = e.as_ref();
        let Some(q) = element_quality(coords, e) else { continue };
        r.checked += 1;
        let f = failures(&q, e.len() == 4, lim);
        if f != 0 {
            r.failing.push((i as u32, f));
            for (b, c) in r.per_criterion.iter_mut().enumerate() {
                if f & (1 << b) != 0 {
                    *c += 1;
                }
            }
        }
    }
    r
}

/// Elements whose orientation flipped between `reference` and `current` coordinates (the morph
/// loop's guard): an element is inverted when, at any corner, the corner normal
/// `(p_next − p) × (p_prev − p)` of the current shape points against the element's reference
/// normal (Newell), i.e. their dot product is ≤ 0. Catches whole flips and folded (bow-tie)
/// quads. Degenerate reference elements are skipped.
pub fn inverted_elements<F: AsRef<[u32]>>(reference: &[V3], current: &[V3], elements: &[F]) -> Vec<u32> {
    let mut out = Vec::new();
    for (i, e) in elements.iter().enumerate() {
        let e = e.as_ref();
        let k = e.len();
        if k < 3 {
            continue;
        }
        let Some(n0) = face_normal(reference, e) else { continue };
        let bad = (0..k).any(|j| {
            let p = current[e[j] as usize];
            let c = cross(sub(current[e[(j + 1) % k] as usize], p), sub(current[e[(j + k - 1) % k] as usize], p));
            dot(c, n0) <= 0.0
        });
        if bad {
            out.push(i as u32);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilateral_and_square_pass() {
        let h = 3f64.sqrt() / 2.0;
        let c = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, h, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        let q = element_quality(&c, &[0, 1, 2]).unwrap();
        assert!((q.shape_factor.unwrap() - 1.0).abs() < 1e-12);
        assert!((q.min_angle_deg - 60.0).abs() < 1e-9 && (q.max_angle_deg - 60.0).abs() < 1e-9);
        let q = element_quality(&c, &[0, 1, 4, 3]).unwrap();
        assert_eq!(q.shape_factor, None);
        assert!((q.min_angle_deg - 90.0).abs() < 1e-9);
        assert_eq!(q.aspect_ratio, 1.0);
        let r = check_quality(&c, &[vec![0, 1, 2], vec![0, 1, 4, 3]], &QualityLimits::default());
        assert_eq!((r.checked, r.failing.len()), (2, 0));
    }

    #[test]
    fn each_criterion_fails_on_its_own_case() {
        let lim = QualityLimits::default();
        // right isoceles triangle: shape factor = 64 A³ / (3√3 a²b²c²) with legs 1: A=1/2, abc² = 1·1·2
        let c = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let q = element_quality(&c, &[0, 1, 2]).unwrap();
        assert!((q.shape_factor.unwrap() - 64.0 * 0.125 / (3.0 * 3f64.sqrt() * 2.0)).abs() < 1e-12);
        // sliver: 4° corner, large angle, low shape factor, aspect ratio > 10
        let s = vec![[0.0, 0.0, 0.0], [20.0, 0.0, 0.0], [10.0, 0.3, 0.0]];
        let q = element_quality(&s, &[0, 1, 2]).unwrap();
        let f = failures(&q, false, &lim);
        assert!(f & fail::ANGLE_SMALL != 0 && f & fail::ANGLE_LARGE != 0 && f & fail::SHAPE_FACTOR != 0);
        assert_eq!(f & fail::SHORT_EDGE, 0);
        // 15 × 1 rectangle: only aspect ratio
        let r = vec![[0.0, 0.0, 0.0], [15.0, 0.0, 0.0], [15.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(failures(&element_quality(&r, &[0, 1, 2, 3]).unwrap(), true, &lim), fail::ASPECT_RATIO);
        // rhombus with 12° corners passes quads (10°) but a 9° one fails; tiny element fails short edge
        let rh = |deg: f64| {
            let a = deg.to_radians();
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0 + a.cos(), a.sin(), 0.0], [a.cos(), a.sin(), 0.0]]
        };
        assert_eq!(failures(&element_quality(&rh(12.0), &[0, 1, 2, 3]).unwrap(), true, &lim), fail::ANGLE_LARGE);
        let f9 = failures(&element_quality(&rh(9.0), &[0, 1, 2, 3]).unwrap(), true, &lim);
        assert_eq!(f9, fail::ANGLE_SMALL | fail::ANGLE_LARGE);
        let tiny: Vec<V3> = r.iter().map(|p| [p[0] * 1e-4, p[1] * 5e-3, 0.0]).collect();
        let ft = failures(&element_quality(&tiny, &[0, 1, 2, 3]).unwrap(), true, &lim);
        assert!(ft & fail::SHORT_EDGE != 0);
        let rep = check_quality(&s, &[vec![0, 1, 2], vec![0, 1]], &lim);
        assert_eq!(rep.checked, 1);
        assert_eq!(rep.failing[0].0, 0);
        assert_eq!(rep.per_criterion[fail::ANGLE_SMALL.trailing_zeros() as usize], 1);
    }

    #[test]
    fn inversion_detects_flip_and_bowtie() {
        let r = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let els = [[0u32, 1, 2, 3]];
        assert!(inverted_elements(&r, &r, &els).is_empty());
        // slightly moved: fine
        let mut m = r.clone();
        m[2] = [1.2, 0.9, 0.3];
        assert!(inverted_elements(&r, &m, &els).is_empty());
        // mirrored: flipped
        let f: Vec<V3> = r.iter().map(|p| [p[0], -p[1], p[2]]).collect();
        assert_eq!(inverted_elements(&r, &f, &els), vec![0]);
        // node 2 pushed across the diagonal: a bow-tie / re-entrant corner
        let mut b = r.clone();
        b[2] = [0.2, 0.2, 0.0];
        assert_eq!(inverted_elements(&r, &b, &els), vec![0]);
    }
}
