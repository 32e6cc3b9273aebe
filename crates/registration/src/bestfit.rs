//! Robust rigid best fit of a scan onto the model surface: starts from the principal axes of
//! both surfaces (every axis order and flip), trimmed point-to-plane ICP, two-sided scores.

use crate::rigid::{exp_so3, orthonormalised, v, RigidMotion};
use nalgebra::{Matrix3, Matrix6, SymmetricEigen, Vector3, Vector6};
use twinmorph_geom::vec::{dist, V3};
use twinmorph_geom::{BvhIndex, ClosestPoint, QueryOptions, QueryOrder, TriMesh};

/// Settings of a best fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BestFitParams {
    /// Distances past this (mm) are ignored by the final fit and count as outliers in the scores.
    pub tolerance: f64,
    /// Points of each surface used by the final fit and its score (an even stride sample).
    pub sample: usize,
    /// Points used to compare the starts.
    pub coarse_sample: usize,
    pub max_iterations: usize,
    /// A runner-up scoring at least this share of the best makes the fit ambiguous.
    pub ambiguity: f64,
    /// Below this share of scan points within the tolerance the fit has no inliers.
    pub min_inlier_share: f64,
}

impl Default for BestFitParams {
    fn default() -> Self {
        BestFitParams { tolerance: 10.0, sample: 20_000, coarse_sample: 800, max_iterations: 120, ambiguity: 0.9, min_inlier_share: 0.1 }
    }
}

/// One local optimum of the fit and how well it scores.
#[derive(Debug, Clone, PartialEq)]
pub struct FitCandidate {
    /// Scan frame → model frame.
    pub motion: RigidMotion,
    /// Mean over both samples of (1 − (d / (tolerance / 4))²)₊: 1 when each surface lies on
    /// the other.
    pub score: f64,
    /// Share of scan points within the tolerance of the model.
    pub inlier_share: f64,
    /// RMS distance of the scan points within the tolerance.
    pub inlier_rms: f64,
    pub iterations: usize,
}

/// The best fit, with the distinct candidates it was chosen from (best first).
#[derive(Debug, Clone, PartialEq)]
pub struct BestFit {
    pub best: FitCandidate,
    pub candidates: Vec<FitCandidate>,
    /// RMS distance of all sampled scan points to the model before and after the fit.
    pub rms_before: f64,
    pub rms_after: f64,
    /// The runner-up scores within `ambiguity` of the best: the part may be symmetric.
    pub ambiguous: bool,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BestFitError {
    #[error("the {0} has no triangles")]
    Empty(&'static str),
    #[error("no inliers: at best {share:.1} % of the scan lies within {tolerance} mm of the model (at least {need:.0} % needed); is it a scan of this part, in its units?", share = 100.0 * .best_share, need = 100.0 * .need)]
    NoInliers { tolerance: f64, best_share: f64, need: f64 },
    #[error("invalid best-fit setting {0}")]
    Invalid(&'static str),
}

/// Fit `scan` onto `model` (both as BVHs; the model holds only the measured surface). With
/// `start`, only that start is refined (the user settles an ambiguity); otherwise the scan as
/// given and the 24 principal-axis starts are tried.
pub fn best_fit(model: &BvhIndex, scan: &BvhIndex, start: Option<RigidMotion>, p: &BestFitParams) -> Result<BestFit, BestFitError> {
    if !(p.tolerance > 0.0 && p.tolerance.is_finite()) || p.sample < 3 || p.coarse_sample < 3 {
        return Err(BestFitError::Invalid("(tolerance > 0, samples ≥ 3)"));
    }
    let (m_mesh, s_mesh) = (model.mesh(), scan.mesh());
    if m_mesh.faces.is_empty() {
        return Err(BestFitError::Empty("model surface"));
    }
    if s_mesh.faces.is_empty() {
        return Err(BestFitError::Empty("scan"));
    }
    let fine = Samples::new(m_mesh, s_mesh, p.sample);
    let coarse = Samples::new(m_mesh, s_mesh, p.coarse_sample);
    let rough = Samples::new(m_mesh, s_mesh, (p.coarse_sample / 3).max(3));
    let starts = match start {
        Some(s) => vec![s],
        None => starts(m_mesh, s_mesh),
    };
    let fit = Fit { model, scan, p, radius: fine.radius, centre: fine.centre };
    // a start the user gives is refined locally: points past 3 tolerances never steer it
    let open = if start.is_some() { 3.0 * p.tolerance } else { f64::INFINITY };
    // every start roughly, the best few on more points, the best of those on all of them
    let mut candidates: Vec<FitCandidate> = starts.iter().map(|&s| fit.refine(&rough, s, open, p.max_iterations / 4)).collect();
    for (samples, keep, iterations) in [(&coarse, 8, p.max_iterations / 2), (&fine, 4, p.max_iterations)] {
        candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
        candidates = fit.distinct(candidates).into_iter().take(keep).map(|c| fit.refine(samples, c.motion, open, iterations)).collect();
    }
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut candidates = fit.distinct(candidates);
    settle_tie(&fit, &mut candidates);
    let best = candidates[0].clone();
    if best.inlier_share < p.min_inlier_share {
        return Err(BestFitError::NoInliers { tolerance: p.tolerance, best_share: best.inlier_share, need: p.min_inlier_share });
    }
    let ambiguous = candidates.get(1).is_some_and(|c| c.score >= p.ambiguity * best.score);
    let rms_before = fit.rms(&fine, &RigidMotion::IDENTITY);
    let rms_after = fit.rms(&fine, &best.motion);
    Ok(BestFit { best, candidates, rms_before, rms_after, ambiguous })
}

/// A tie (a symmetric part, a partial scan free to slide) goes to the pose where most of the
/// model's outline meets the scan's (a real edge of the scan on the part's edge), and then to
/// the pose nearest the scan as given.
fn settle_tie(fit: &Fit<'_>, candidates: &mut Vec<FitCandidate>) {
    let top = candidates[0].score;
    let tied = candidates.iter().take_while(|c| c.score >= (1.0 - TIE) * top).count();
    if tied < 2 {
        return;
    }
    let (model_outline, scan_outline) = (outline(fit.model.mesh()), outline(fit.scan.mesh()));
    let scale = SCORE_SCALE * fit.p.tolerance;
    let shares: Vec<f64> = candidates[..tied].iter().map(|c| outline_share(&model_outline, &scan_outline, &c.motion, scale)).collect();
    let moved: Vec<f64> =
        candidates[..tied].iter().map(|c| c.motion.distance_over(&RigidMotion::IDENTITY, fit.centre, fit.radius)).collect();
    let chosen = candidates.remove(tie_choice(&shares, &moved));
    candidates.insert(0, chosen);
}

/// Below this share of the model's outline, the scan's outline meets it by accident (a crop
/// line across a flange of a turned pose), not along a real edge: a cropped L bracket at home
/// met 8 % of it turned by 179° and none in place, and the tie went to the turned pose.
const MIN_OUTLINE_SHARE: f64 = 0.25;

/// Which of the tied poses to take, from the share of the model's outline that each meets and
/// how far each moves the scan: the most outline (within 2 %, from at least
/// [`MIN_OUTLINE_SHARE`]), then the least move.
fn tie_choice(shares: &[f64], moved: &[f64]) -> usize {
    let met: Vec<f64> = shares.iter().map(|&s| if s >= MIN_OUTLINE_SHARE { s } else { 0.0 }).collect();
    let best = met.iter().copied().fold(0.0, f64::max);
    (0..met.len()).filter(|&k| met[k] >= best - 0.02).min_by(|&a, &b| moved[a].total_cmp(&moved[b])).unwrap_or(0)
}

/// A mesh's boundary edges as segments.
fn outline(mesh: &TriMesh) -> Vec<(V3, V3)> {
    let edges = twinmorph_geom::topo::EdgeTable::new(&mesh.faces).boundary_edges();
    edges.iter().map(|e| (mesh.vertices[e[0] as usize], mesh.vertices[e[1] as usize])).collect()
}

/// Share of the model's outline length within `scale` of the scan's outline (scan → model by
/// `motion`).
fn outline_share(model: &[(V3, V3)], scan: &[(V3, V3)], motion: &RigidMotion, scale: f64) -> f64 {
    use twinmorph_geom::closest::tri::closest_on_segment;
    let moved: Vec<(V3, V3)> = scan.iter().map(|&(a, b)| (motion.apply(a), motion.apply(b))).collect();
    let (mut near, mut all) = (0.0, 0.0);
    for &(a, b) in model {
        let mid = twinmorph_geom::vec::lerp(a, b, 0.5);
        let length = dist(a, b);
        all += length;
        if moved.iter().any(|&(p, q)| dist(mid, closest_on_segment(mid, p, q).0) <= scale) {
            near += length;
        }
    }
    if all > 0.0 {
        near / all
    } else {
        0.0
    }
}

/// Even stride samples of the used scan vertices and of the model vertices.
struct Samples {
    scan: Vec<V3>,
    scan_order: QueryOrder,
    model: Vec<V3>,
    model_order: QueryOrder,
    centre: V3,
    radius: f64,
}

impl Samples {
    fn new(model: &TriMesh, scan: &TriMesh, n: usize) -> Samples {
        let pick = |mesh: &TriMesh| -> Vec<V3> {
            let used: Vec<V3> = mesh.vertices.iter().zip(mesh.used_vertices()).filter(|(_, u)| *u).map(|(p, _)| *p).collect();
            let stride = used.len().div_ceil(n).max(1);
            used.into_iter().step_by(stride).collect()
        };
        let (scan, model_points) = (pick(scan), pick(model));
        let (lo, hi) = twinmorph_geom::vec::bbox(&model.vertices).unwrap_or(([0.0; 3], [0.0; 3]));
        let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
        Samples {
            scan_order: QueryOrder::morton(&scan),
            scan,
            model_order: QueryOrder::morton(&model_points),
            model: model_points,
            centre,
            radius: 0.5 * dist(lo, hi),
        }
    }
}

struct Fit<'a> {
    model: &'a BvhIndex,
    scan: &'a BvhIndex,
    p: &'a BestFitParams,
    radius: f64,
    centre: V3,
}

/// The scores count a point by (1 − (d / (this × tolerance))²)₊: fine enough that a pose
/// which misplaces a flange or a hole scores clearly lower.
const SCORE_SCALE: f64 = 0.25;

/// Scores this close (relative) are a tie.
const TIE: f64 = 1e-3;

/// Weight of the point-to-point term beside point-to-plane: it holds the motions along flat
/// surfaces that point-to-plane alone leaves free, and is small enough not to slow it.
const POINT_WEIGHT: f64 = 1e-3;

impl Fit<'_> {
    /// Trimmed point-to-plane ICP from `start`: the tolerance starts open and shrinks to
    /// three robust deviations of the distances, never below the final tolerance.
    fn refine(&self, s: &Samples, start: RigidMotion, open: f64, max_iterations: usize) -> FitCandidate {
        let mut motion = start;
        let mut tol = open;
        let mut iterations = 0;
        for _ in 0..max_iterations.max(1) {
            iterations += 1;
            let moved: Vec<V3> = s.scan.iter().map(|&x| motion.apply(x)).collect();
            let hits = self.model.closest_batch(&moved, &s.scan_order, &QueryOptions::default(), None, true);
            let mut d: Vec<f64> = hits.iter().flatten().map(|h| h.distance).collect();
            d.sort_by(f64::total_cmp);
            let median = d.get(d.len() / 2).copied().unwrap_or(0.0);
            let pairs: Vec<(V3, V3, V3)> =
                moved.iter().zip(&hits).filter_map(|(&x, h)| h.filter(|h| h.distance <= tol).map(|h| (x, h.point, h.normal))).collect();
            let Some(step) = icp_step(&pairs) else { break };
            let next = step.after(&motion);
            let change = next.distance_over(&motion, self.centre, self.radius);
            motion = next;
            let next_tol = (3.0 * 1.4826 * median).clamp(self.p.tolerance, tol);
            if change < 1e-7 * self.radius.max(1.0) && next_tol == tol {
                break;
            }
            tol = next_tol;
        }
        self.score(s, motion, iterations)
    }

    fn score(&self, s: &Samples, motion: RigidMotion, iterations: usize) -> FitCandidate {
        let tol = self.p.tolerance;
        let scale = SCORE_SCALE * tol;
        let kernel = |d: f64| (1.0 - (d / scale).powi(2)).max(0.0);
        let opts = QueryOptions { max_dist: tol };
        let moved: Vec<V3> = s.scan.iter().map(|&x| motion.apply(x)).collect();
        let to_model = self.model.closest_batch(&moved, &s.scan_order, &opts, None, true);
        let back = motion.inverse();
        let model_in_scan: Vec<V3> = s.model.iter().map(|&x| back.apply(x)).collect();
        let to_scan = self.scan.closest_batch(&model_in_scan, &s.model_order, &opts, None, true);
        let inliers: Vec<f64> = to_model.iter().flatten().map(|h| h.distance).collect();
        let sum = |hits: &[Option<twinmorph_geom::Hit>]| hits.iter().flatten().map(|h| kernel(h.distance)).sum::<f64>();
        let score = (sum(&to_model) + sum(&to_scan)) / (s.scan.len() + s.model.len()).max(1) as f64;
        let inlier_rms = if inliers.is_empty() { 0.0 } else { (inliers.iter().map(|d| d * d).sum::<f64>() / inliers.len() as f64).sqrt() };
        FitCandidate { motion, score, inlier_share: inliers.len() as f64 / s.scan.len().max(1) as f64, inlier_rms, iterations }
    }

    /// The candidates (best first) without those that ended at the same motion as a better one.
    fn distinct(&self, sorted: Vec<FitCandidate>) -> Vec<FitCandidate> {
        // poses closer than the tolerance over the part are one basin, not a symmetry
        let same = self.p.tolerance.max(0.02 * self.radius);
        let mut kept: Vec<FitCandidate> = Vec::new();
        for c in sorted {
            if !kept.iter().any(|k| k.motion.distance_over(&c.motion, self.centre, self.radius) < same) {
                kept.push(c);
            }
        }
        kept
    }

    fn rms(&self, s: &Samples, motion: &RigidMotion) -> f64 {
        let moved: Vec<V3> = s.scan.iter().map(|&x| motion.apply(x)).collect();
        let hits = self.model.closest_batch(&moved, &s.scan_order, &QueryOptions::default(), None, true);
        let d2: Vec<f64> = hits.iter().flatten().map(|h| h.distance * h.distance).collect();
        (d2.iter().sum::<f64>() / d2.len().max(1) as f64).sqrt()
    }
}

/// One linearised step of point-to-plane (plus a little point-to-point) least squares over
/// (moved scan point, model point, model normal), as a motion applied after the current one.
fn icp_step(pairs: &[(V3, V3, V3)]) -> Option<RigidMotion> {
    if pairs.len() < 6 {
        return None;
    }
    let c = pairs.iter().fold(Vector3::zeros(), |a, p| a + v(p.0)) / pairs.len() as f64;
    let (mut h, mut g) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros());
    for &(x, q, n) in pairs {
        let (p, q, n) = (v(x) - c, v(q) - c, v(n));
        let a = Vector6::new(p.cross(&n)[0], p.cross(&n)[1], p.cross(&n)[2], n[0], n[1], n[2]);
        let r = (q - p).dot(&n);
        h += a * a.transpose();
        g += a * r;
        // point-to-point rows, (q − p) ≈ ω × p + δt: in full where the offset lies along the
        // surface (past an outline or a hole's edge), a little elsewhere
        let d = q - p;
        let along = d.norm_squared() - r * r;
        let weight = POINT_WEIGHT + if d.norm_squared() > 0.0 { along.max(0.0) / d.norm_squared() } else { 0.0 };
        for k in 0..3 {
            let e = Vector3::ith(k, 1.0);
            let w = p.cross(&e);
            let row = Vector6::new(w[0], w[1], w[2], e[0], e[1], e[2]);
            h += weight * row * row.transpose();
            g += weight * row * d[k];
        }
    }
    let x = h.cholesky()?.solve(&g);
    let r = exp_so3(Vector3::new(x[0], x[1], x[2]));
    let t = c + Vector3::new(x[3], x[4], x[5]) - r * c;
    Some(RigidMotion::from_parts(&r, &t))
}

/// Area-weighted centroid and principal axes of a surface (rows, largest moment first,
/// right-handed): the frame of the best fit's starts and of the report's views.
pub fn principal_axes(mesh: &TriMesh) -> ([f64; 3], [[f64; 3]; 3]) {
    let (c, e) = principal_frame(mesh);
    ([c.x, c.y, c.z], std::array::from_fn(|k| [e[(0, k)], e[(1, k)], e[(2, k)]]))
}

/// Area-weighted centroid and principal axes (columns, largest moment first, right-handed).
fn principal_frame(mesh: &TriMesh) -> (Vector3<f64>, Matrix3<f64>) {
    let (mut area, mut first, mut second) = (0.0, Vector3::zeros(), Matrix3::zeros());
    for t in 0..mesh.faces.len() {
        let [a, b, c] = mesh.triangle(t).map(v);
        let ar = mesh.area(t);
        let g = (a + b + c) / 3.0;
        area += ar;
        first += ar * g;
        second += (ar / 12.0) * (a * a.transpose() + b * b.transpose() + c * c.transpose() + 9.0 * g * g.transpose());
    }
    let centroid = first / area.max(f64::MIN_POSITIVE);
    let cov = second / area.max(f64::MIN_POSITIVE) - centroid * centroid.transpose();
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let mut e = Matrix3::from_columns(&order.map(|i| eig.eigenvectors.column(i).into_owned()));
    if e.determinant() < 0.0 {
        e.set_column(2, &(-e.column(2)));
    }
    (centroid, orthonormalised(&e))
}

/// The scan as given, and the motions that map the scan's principal frame onto the model's
/// with any order and sign of the axes (a partial scan may swap axes of similar moment), each
/// placing the scan's centroid on the model's or, along the two main axes, an end of its
/// extent on the model's (a scan that misses one end of the part).
fn starts(model: &TriMesh, scan: &TriMesh) -> Vec<RigidMotion> {
    let (cm, em) = principal_frame(model);
    let (cs, es) = principal_frame(scan);
    let extent = |points: &mut dyn Iterator<Item = Vector3<f64>>| {
        points.fold(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]), |(lo, hi), p| {
            let q = em.transpose() * p;
            ([0, 1, 2].map(|k| lo[k].min(q[k])), [0, 1, 2].map(|k| hi[k].max(q[k])))
        })
    };
    let used = |m: &TriMesh| m.vertices.iter().zip(m.used_vertices()).filter(|(_, u)| *u).map(|(p, _)| v(*p)).collect::<Vec<_>>();
    let (model_points, scan_points) = (used(model), used(scan));
    let (model_lo, model_hi) = extent(&mut model_points.iter().copied());
    let mut out = vec![RigidMotion::IDENTITY];
    for r in axis_maps(&em, &es) {
        let t0 = cm - r * cs;
        let (lo, hi) = extent(&mut scan_points.iter().map(|&p| r * p + t0));
        let shifts = |k: usize| [0.0, model_lo[k] - lo[k], model_hi[k] - hi[k]];
        for a in shifts(0) {
            for b in shifts(1) {
                let t = t0 + em.column(0) * a + em.column(1) * b;
                out.push(RigidMotion::from_parts(&r, &t));
            }
        }
    }
    out
}

/// The 24 rotations that map the scan's principal axes onto the model's.
fn axis_maps(em: &Matrix3<f64>, es: &Matrix3<f64>) -> Vec<Matrix3<f64>> {
    let mut out = Vec::with_capacity(24);
    for perm in [[0, 1, 2], [1, 2, 0], [2, 0, 1], [1, 0, 2], [0, 2, 1], [2, 1, 0]] {
        for signs in [[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]] {
            let mut p = Matrix3::from_fn(|i, j| if perm[i] == j && i < 2 { signs[i] } else { 0.0 });
            // the third axis' sign makes the map proper
            p[(2, perm[2])] = 1.0;
            if p.determinant() < 0.0 {
                p[(2, perm[2])] = -1.0;
            }
            out.push(em * p * es.transpose());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A crowned 200 × 120 plate with a bent-up flange along one short side and a round hole:
    /// no symmetry.
    fn part(nu: usize, nv: usize) -> TriMesh {
        let mut vertices = Vec::new();
        for j in 0..=nv {
            for i in 0..=nu {
                let (u, w) = (i as f64 / nu as f64, j as f64 / nv as f64);
                let x = 200.0 * u;
                let y = 120.0 * w;
                let z = 0.002 * (y - 60.0).powi(2) + if x > 170.0 { (x - 170.0) * 0.8 } else { 0.0 };
                vertices.push([x, y, z]);
            }
        }
        let mut faces = Vec::new();
        let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
        for j in 0..nv {
            for i in 0..nu {
                let centre = [200.0 * (i as f64 + 0.5) / nu as f64, 120.0 * (j as f64 + 0.5) / nv as f64];
                if (centre[0] - 50.0).hypot(centre[1] - 40.0) < 15.0 {
                    continue;
                }
                faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        TriMesh::new(vertices, faces).unwrap()
    }

    fn moved(mesh: &TriMesh, m: &RigidMotion) -> TriMesh {
        TriMesh::new(mesh.vertices.iter().map(|&p| m.apply(p)).collect(), mesh.faces.clone()).unwrap()
    }

    #[test]
    fn a_tie_goes_to_a_real_edge_then_to_the_least_move() {
        // the outline met along a real edge wins over a smaller move …
        assert_eq!(tie_choice(&[0.1, 0.8], &[1.0, 90.0]), 1);
        // … within 2 % of the most met, the least move wins …
        assert_eq!(tie_choice(&[0.79, 0.8], &[1.0, 90.0]), 0);
        // … and an accidental meeting (a crop line across a turned flange) counts for nothing
        assert_eq!(tie_choice(&[0.084, 0.0, 0.084], &[97.0, 2.3, 93.0]), 1);
    }

    #[test]
    fn a_large_motion_is_undone() {
        let model = part(40, 24);
        let motion = RigidMotion::from_rotation_vector([0.4, -0.5, 0.3], [250.0, -120.0, 90.0]);
        let scan = moved(&part(70, 43), &motion);
        let fit = best_fit(&BvhIndex::build(&model), &BvhIndex::build(&scan), None, &BestFitParams::default()).unwrap();
        let undone = fit.best.motion.after(&motion);
        let off = undone.distance_over(&RigidMotion::IDENTITY, [100.0, 60.0, 0.0], 120.0);
        assert!(undone.angle_degrees() < 0.1 && off < 0.5, "{} {off} {fit:?}", undone.angle_degrees());
        assert!(fit.rms_after < 0.3 && !fit.ambiguous, "{fit:?}");
    }

    #[test]
    fn a_scan_far_outside_the_given_start_has_no_inliers() {
        let model = part(20, 12);
        let scan = moved(&part(20, 12), &RigidMotion::from_rotation_vector([0.0; 3], [5000.0, 0.0, 0.0]));
        let e = best_fit(&BvhIndex::build(&model), &BvhIndex::build(&scan), Some(RigidMotion::IDENTITY), &BestFitParams::default());
        assert!(matches!(e, Err(BestFitError::NoInliers { .. })), "{e:?}");
    }
}
