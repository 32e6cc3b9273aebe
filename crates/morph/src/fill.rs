//! The fitted fill: in a hole of the scan over curved sheet, the offsets from the nominal
//! surface are predicted by a smooth field fitted to those of the covered nodes around it.

use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;
use twinmorph_geom::vec::{dist, dot, sub};

/// The fit's radius: at least this many element sizes …
pub const RADIUS_ELEMENTS: f64 = 3.0;
/// … and this many times the distance to the nearest sample (wider in a wider hole).
pub const RADIUS_NEAREST: f64 = 3.0;
/// A node farther than this many element sizes from every covered node keeps the FE fill.
pub const REACH_ELEMENTS: f64 = 8.0;
/// Where no sample's normal turns more than this (degrees) from the node's, the sheet is flat
/// there and keeps the FE fill: a flat shell fills a hole as a plate bends, close to a smooth
/// field; a curved one (bends, beads) couples bending and stretching and fills it stiffly.
pub const FLAT_TURN: f64 = 10.0;
/// The fill interpolates, never extrapolates: a node whose samples' weighted centroid lies
/// farther from it than this share of the radius has them on one side (a cropped band), and
/// keeps the FE fill.
pub const ONE_SIDED_SHARE: f64 = 0.25;
/// The sides are judged within this many radii.
pub const SIDES_SCALE: f64 = 2.0;
/// Fewer covered nodes than this within the radius: no fit.
pub const MIN_SAMPLES: usize = 12;
/// Ridge on the field's coefficients, relative to the mean diagonal of the normal equations:
/// where the normals do not say a tangential component, it stays near zero.
pub const RIDGE: f64 = 1e-4;
/// The constant terms are barely held: a constant offset is what the fit is for.
const CONSTANT_RIDGE: f64 = 0.01;
/// Terms of the quadratic in three coordinates, per component of the field.
const TERMS: usize = 10;

/// A covered node: its nominal position and normal, and the scan's offset along that normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub at: [f64; 3],
    pub normal: [f64; 3],
    pub offset: f64,
}

/// The offset along `normal` at each query `(at, normal)`, from a vector field f (a weighted
/// local quadratic per component) fitted so that `n · f = offset` at the samples around, on a
/// mesh of element size `h`. `None` where the nearest sample is beyond [`REACH_ELEMENTS`], too
/// few lie near, or they lie on one side.
pub fn predicted_offsets(samples: &[Sample], queries: &[([f64; 3], [f64; 3])], h: f64) -> Vec<Option<f64>> {
    let grid = Grid::new(samples.iter().map(|s| s.at), RADIUS_ELEMENTS * h);
    queries
        .iter()
        .map(|&(at, normal)| {
            let closest = grid.within(at, REACH_ELEMENTS * h).map(|k| dist(samples[k].at, at)).fold(f64::INFINITY, f64::min);
            if !closest.is_finite() {
                return None;
            }
            let radius = (RADIUS_ELEMENTS * h).max(RADIUS_NEAREST * closest);
            // sides are judged wider than the fit: a node by a hole's rim has the hole on one side
            let around: Vec<&Sample> = grid.within(at, SIDES_SCALE * radius).map(|k| &samples[k]).collect();
            let near: Vec<&Sample> = around.iter().copied().filter(|s| dist(s.at, at) < radius).collect();
            let flat = near.iter().all(|s| dot(s.normal, normal).abs() >= FLAT_TURN.to_radians().cos());
            if flat || near.len() < MIN_SAMPLES || one_sided(at, &around, SIDES_SCALE * radius) {
                return None;
            }
            let f = fitted_field(at, &near, radius)?;
            Some(dot(f, normal))
        })
        .collect()
}

/// The samples' weighted centroid lies off `at` by more than [`ONE_SIDED_SHARE`] of the radius.
fn one_sided(at: [f64; 3], near: &[&Sample], radius: f64) -> bool {
    let (mut sum, mut total) = ([0.0; 3], 0.0);
    for s in near {
        let w = weight(s.at, at, radius);
        total += w;
        sum = std::array::from_fn(|k| sum[k] + w * (s.at[k] - at[k]));
    }
    total <= 0.0 || twinmorph_geom::vec::norm(sum) > ONE_SIDED_SHARE * radius * total
}

/// The fit's weight of a sample at `x`: smooth, and zero at the radius.
fn weight(x: [f64; 3], centre: [f64; 3], radius: f64) -> f64 {
    let r2 = sub(x, centre).iter().map(|c| c * c).sum::<f64>() / (radius * radius);
    (1.0 - r2).max(0.0).powi(2)
}

/// The quadratic's terms at `x`, in coordinates about `centre` scaled by `radius`.
fn terms(x: [f64; 3], centre: [f64; 3], radius: f64) -> [f64; TERMS] {
    let d = sub(x, centre).map(|c| c / radius);
    [1.0, d[0], d[1], d[2], d[0] * d[0], d[1] * d[1], d[2] * d[2], d[0] * d[1], d[0] * d[2], d[1] * d[2]]
}

/// The field's value at `centre` from the weighted least squares of the samples' offsets.
fn fitted_field(centre: [f64; 3], near: &[&Sample], radius: f64) -> Option<[f64; 3]> {
    let n = 3 * TERMS;
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut b = DVector::<f64>::zeros(n);
    for s in near {
        let w = weight(s.at, centre, radius);
        let phi = terms(s.at, centre, radius);
        let row = DVector::<f64>::from_fn(n, |j, _| s.normal[j / TERMS] * phi[j % TERMS]);
        a.ger(w, &row, &row, 1.0);
        b.axpy(w * s.offset, &row, 1.0);
    }
    let mean_diagonal = a.diagonal().sum() / n as f64;
    if mean_diagonal <= 0.0 {
        return None;
    }
    for j in 0..n {
        a[(j, j)] += RIDGE * mean_diagonal * if j % TERMS == 0 { CONSTANT_RIDGE } else { 1.0 };
    }
    let x = a.cholesky()?.solve(&b);
    Some([x[0], x[TERMS], x[2 * TERMS]])
}

/// Points hashed into cubes: a radius query looks at the cubes the radius reaches.
struct Grid {
    cell: f64,
    cubes: HashMap<[i64; 3], Vec<usize>>,
    points: Vec<[f64; 3]>,
}

impl Grid {
    fn new(points: impl Iterator<Item = [f64; 3]>, cell: f64) -> Grid {
        let mut g = Grid { cell, cubes: HashMap::new(), points: points.collect() };
        for (k, p) in g.points.iter().enumerate() {
            g.cubes.entry(cube(*p, cell)).or_default().push(k);
        }
        g
    }

    fn within(&self, p: [f64; 3], r: f64) -> impl Iterator<Item = usize> + '_ {
        let (lo, hi) = (cube(p.map(|c| c - r), self.cell), cube(p.map(|c| c + r), self.cell));
        let xs = lo[0]..=hi[0];
        let around = xs.flat_map(move |x| (lo[1]..=hi[1]).flat_map(move |y| (lo[2]..=hi[2]).map(move |z| [x, y, z])));
        around.filter_map(|c| self.cubes.get(&c)).flatten().copied().filter(move |&k| dist(self.points[k], p) < r)
    }
}

fn cube(p: [f64; 3], cell: f64) -> [i64; 3] {
    p.map(|c| (c / cell).floor() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples at spacing 1 on the sheet z = c·x² (flat for c = 0), skipping a disc of radius
    /// `hole`, offset by the field `f` along their normals.
    fn sheet(c: f64, f: impl Fn([f64; 3]) -> [f64; 3], hole: f64) -> Vec<Sample> {
        let mut s = Vec::new();
        for i in -20..=20 {
            for j in -20..=20 {
                let (x, y) = (i as f64, j as f64);
                let at = [x, y, c * x * x];
                let normal = twinmorph_geom::vec::unit_or_zero([-2.0 * c * x, 0.0, 1.0]);
                if x.hypot(y) >= hole {
                    s.push(Sample { at, normal, offset: dot(f(at), normal) });
                }
            }
        }
        s
    }

    fn field(p: [f64; 3]) -> [f64; 3] {
        [0.1 - 0.01 * p[1], 0.05 * p[2], 0.3 + 0.02 * p[0] - 0.01 * p[1] + 0.004 * p[0] * p[0] + 0.002 * p[0] * p[1]]
    }

    #[test]
    fn a_quadratic_field_is_filled_exactly_in_a_hole_of_a_curved_sheet() {
        let c = 0.03;
        let samples = sheet(c, field, 3.5);
        let queries: Vec<_> =
            [0.0, 2.0].iter().map(|&x| ([x, -1.0, c * x * x], twinmorph_geom::vec::unit_or_zero([-2.0 * c * x, 0.0, 1.0]))).collect();
        let got = predicted_offsets(&samples, &queries, 1.0);
        for ((p, n), g) in queries.iter().zip(got) {
            let (g, want) = (g.expect("a fit in the hole"), dot(field(*p), *n));
            assert!((g - want).abs() < 2e-3, "at {p:?}: {g} against {want}");
        }
    }

    #[test]
    fn a_flat_hole_a_node_far_from_every_sample_and_one_beside_them_keep_the_fe_fill() {
        let flat = sheet(0.0, field, 3.5);
        assert_eq!(predicted_offsets(&flat, &[([0.0; 3], [0.0, 0.0, 1.0])], 1.0), vec![None]);
        let curved = sheet(0.03, field, 0.0);
        let beside = [([40.0, 0.0, 48.0], [0.0, 0.0, 1.0]), ([22.0, 0.0, 14.5], [-0.8, 0.0, 0.6])];
        assert_eq!(predicted_offsets(&curved, &beside, 1.0), vec![None, None]);
    }

    /// On a bent sheet the normals turn, so the fit says the field's components, and a node in
    /// a hole of one leg gets what that field gives along its own normal.
    #[test]
    fn the_field_carries_across_a_bend() {
        let f = [0.2, 0.0, -0.5];
        let mut samples = Vec::new();
        for i in 0..12 {
            for j in -6..=6 {
                let (a, b) = (i as f64, j as f64);
                samples.push(Sample { at: [a, b, 0.0], normal: [0.0, 0.0, 1.0], offset: f[2] });
                if (a - 5.0).abs() > 2.0 || b.abs() > 2.0 {
                    samples.push(Sample { at: [0.0, b, a + 1.0], normal: [1.0, 0.0, 0.0], offset: f[0] });
                }
            }
        }
        let got = predicted_offsets(&samples, &[([0.0, 0.0, 6.0], [1.0, 0.0, 0.0])], 1.0);
        assert!((got[0].expect("a fit in the hole") - f[0]).abs() < 1e-3, "{got:?}");
    }
}
