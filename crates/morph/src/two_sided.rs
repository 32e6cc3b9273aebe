//! The two-sided fit: tangential steps of the nodes where the model's facets turn (bends,
//! fillets), one damped Gauss–Newton step each on the scan points' distances to those facets.

use twinmorph_geom::normals::triangle_normal;
use twinmorph_geom::vec::{cross, dot, norm, sub};
use twinmorph_geom::Hit;

/// A node takes a step when one of its facets turns from its normal by more than this (degrees):
/// on flat and gently curved sheet the facets lie in the tangent plane, which scan points
/// cannot pull along.
pub const MIN_TURN: f64 = 5.0;

/// … and none of them by more than this (degrees): a facet turned further spans over 60° of
/// the surface, a feature the mesh does not resolve, and moving nodes into it remeshes it
/// (generated bead panel at h 8: scan-to-model max 2.12 mm with it at 90°, 2.06 without the fit,
/// 2.06 at 30°; a hat rail with 2 elements per 90° bend turns 22.5°).
pub const MAX_TURN: f64 = 30.0;

/// Levenberg damping, relative to the node's weight: a facet turned by less than
/// asin(√0.01) ≈ 6° from the node normal gives at most half its Gauss–Newton step.
pub const DAMPING: f64 = 0.01;

/// The tether that holds each node near where the fit began, relative to the node's weight: the
/// squared distances alone keep drawing nodes off the flat into a bend (more facets share the
/// turn), a drift without end; with it the steps die out.
pub const TETHER: f64 = 0.05;

/// A node takes no step unless the scan points on its facets weigh this much (the sum of
/// their barycentric weights, one point's worth): a point near a facet's far corner levers it.
pub const MIN_WEIGHT: f64 = 1.0;

/// A step is at most this share of the node's mean edge: the fit is a last refinement.
pub const MAX_STEP: f64 = 0.1;

/// A scan point farther from its facet than this many times the facet's own chord error does
/// not pull: no chord of the bend the facet spans (a feature finer than the mesh, a gap, a
/// spike). A facet of length L whose node normals differ by φ spans an arc of sagitta ≈ Lφ/8.
pub const MAX_CHORD_ERRORS: f64 = 2.0;

/// A perimeter node within this share of its mean edge of its registered target may slide
/// along the outline in the two-sided fit.
pub const REACHED_SHARE: f64 = 0.1;

/// An outline that turns by more than this (degrees) at a node has a corner there, or a fold's
/// end: the node stays where it is in the two-sided fit.
pub const FOLD_TURN: f64 = 60.0;

/// The two-sided fit leaves alone the nodes within this many element rows of one that nothing
/// holds (uncovered, or a perimeter without its vector): the FE fill of an unmeasured region
/// follows the in-plane hold of the nodes around it (a bead panel with holes and a crop: RMS
/// against the clean scan 0.092 mm at 1 row, 0.028 at 2, 0.017 at 5; 0.019 without the fit).
pub const FREE_ROWS: usize = 5;

/// The model the steps are taken on.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    pub coords: &'a [[f64; 3]],
    /// Its triangles (quads split in two).
    pub tris: &'a [[u32; 3]],
    /// Unit node normals and mean edge lengths around each node.
    pub normals: &'a [[f64; 3]],
    pub mean_edge: &'a [f64],
    /// Where each node was when the fit began (empty: no tether yet).
    pub anchor: &'a [[f64; 3]],
}

/// The nodes one of whose facets turns from the node normal by more than [`MIN_TURN`], none
/// by more than [`MAX_TURN`].
pub fn turning_nodes(coords: &[[f64; 3]], tris: &[[u32; 3]], normals: &[[f64; 3]]) -> Vec<bool> {
    let mut turn = vec![0.0f64; coords.len()];
    for t in tris {
        let Some(fnrm) = facet_normal(coords, t) else { continue };
        for &v in t {
            let a = dot(fnrm, normals[v as usize]).abs().min(1.0).acos().to_degrees();
            turn[v as usize] = turn[v as usize].max(a);
        }
    }
    turn.into_iter().map(|a| a > MIN_TURN && a <= MAX_TURN).collect()
}

/// The tangential step of every node in `take` (zero elsewhere) that lowers the squared
/// distances of `points` to the model, each point measured along its facet's normal
/// (`hits`: its closest point on the model's triangles, `None` for a point that does not pull).
pub fn tangential_steps(points: &[[f64; 3]], hits: &[Option<Hit>], model: &Inputs<'_>, take: &[bool]) -> Vec<[f64; 3]> {
    let Inputs { coords, tris, normals, mean_edge, anchor } = *model;
    let n = coords.len();
    let mut normal_eq = vec![[[0.0; 3]; 3]; n];
    let mut rhs = vec![[0.0; 3]; n];
    let mut weight = vec![0.0; n];
    let mut share = vec![0.0; n];
    for (p, hit) in points.iter().zip(hits) {
        let Some(hit) = hit else { continue };
        let t = tris[hit.tri as usize];
        let Some(fnrm) = facet_normal(coords, &t) else { continue };
        let residual = dot(sub(*p, hit.point), fnrm);
        if residual.abs() > MAX_CHORD_ERRORS * chord_error(coords, normals, &t) {
            continue;
        }
        for (&v, &b) in t.iter().zip(&hit.bary) {
            let i = v as usize;
            if !take[i] {
                continue;
            }
            let nrm = normals[i];
            let along = dot(fnrm, nrm);
            // the distance's rate of change per tangential move of node i
            let grad: [f64; 3] = std::array::from_fn(|k| b * (fnrm[k] - along * nrm[k]));
            for r in 0..3 {
                for c in 0..3 {
                    normal_eq[i][r][c] += grad[r] * grad[c];
                }
                rhs[i][r] += grad[r] * residual;
            }
            weight[i] += b * b;
            share[i] += b;
        }
    }
    (0..n)
        .map(|i| {
            if share[i] < MIN_WEIGHT {
                return [0.0; 3];
            }
            let slid = anchor.get(i).map_or([0.0; 3], |a| sub(coords[i], *a));
            let x = step(normal_eq[i], rhs[i], weight[i], normals[i], slid);
            let (len, cap) = (norm(x), MAX_STEP * mean_edge[i]);
            if len > cap {
                x.map(|c| c * cap / len)
            } else {
                x
            }
        })
        .collect()
}

/// Solve the damped normal equations of one node in its tangent plane.
fn step(mut a: [[f64; 3]; 3], mut g: [f64; 3], weight: f64, nrm: [f64; 3], slid: [f64; 3]) -> [f64; 3] {
    let along = dot(slid, nrm);
    for r in 0..3 {
        g[r] -= TETHER * weight * (slid[r] - along * nrm[r]);
        for c in 0..3 {
            // the normal direction is held stiff: the step stays in the tangent plane
            a[r][c] += weight * nrm[r] * nrm[c] + if r == c { (DAMPING + TETHER) * weight } else { 0.0 };
        }
    }
    let Some(x) = solve3(a, g) else { return [0.0; 3] };
    let along = dot(x, nrm);
    [x[0] - along * nrm[0], x[1] - along * nrm[1], x[2] - along * nrm[2]]
}

/// `a x = g` by Cramer's rule (`a` is symmetric positive definite here).
fn solve3(a: [[f64; 3]; 3], g: [f64; 3]) -> Option<[f64; 3]> {
    let det = dot(a[0], cross(a[1], a[2]));
    if !det.is_finite() || det.abs() < f64::MIN_POSITIVE {
        return None;
    }
    let col = |k: usize| [a[0][k], a[1][k], a[2][k]];
    let (c0, c1, c2) = (col(0), col(1), col(2));
    Some([dot(g, cross(c1, c2)) / det, dot(c0, cross(g, c2)) / det, dot(c0, cross(c1, g)) / det])
}

/// The sagitta of the arc a facet spans, from its longest edge and the largest angle between
/// its node normals.
fn chord_error(coords: &[[f64; 3]], normals: &[[f64; 3]], t: &[u32; 3]) -> f64 {
    let (mut length, mut turn) = (0.0f64, 0.0f64);
    for k in 0..3 {
        let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
        length = length.max(twinmorph_geom::vec::dist(coords[a], coords[b]));
        turn = turn.max(twinmorph_geom::vec::angle(normals[a], normals[b]));
    }
    length * turn / 8.0
}

fn facet_normal(coords: &[[f64; 3]], t: &[u32; 3]) -> Option<[f64; 3]> {
    triangle_normal(coords[t[0] as usize], coords[t[1] as usize], coords[t[2] as usize])
}

#[cfg(test)]
mod tests {
    use super::*;
    use twinmorph_geom::{BruteForce, ClosestPoint, QueryOptions, TriMesh};

    const R: f64 = 3.0;

    /// The true profile in x-z: a floor z = 0 (x ≤ 0), a bend of radius R about (0, R), a wall
    /// x = R (z ≥ R); `s` is the arc length from the bend's start.
    fn profile(s: f64) -> [f64; 2] {
        let arc = R * std::f64::consts::FRAC_PI_2;
        if s <= 0.0 {
            [s, 0.0]
        } else if s >= arc {
            [R, R + s - arc]
        } else {
            let t = s / R - std::f64::consts::FRAC_PI_2;
            [R * t.cos(), R + R * t.sin()]
        }
    }

    /// A bent strip, 5 rows along y, its nodes at arc lengths `along` of the profile.
    fn strip(along: &[f64]) -> (Vec<[f64; 3]>, Vec<Vec<u32>>) {
        let m = along.len() as u32;
        let coords = (0..5).flat_map(|j| along.iter().map(move |&s| profile(s)).map(move |[x, z]| [x, 2.5 * j as f64, z])).collect();
        let faces =
            (0..4).flat_map(|j| (0..m - 1).map(move |i| vec![j * m + i, j * m + i + 1, (j + 1) * m + i + 1, (j + 1) * m + i])).collect();
        (coords, faces)
    }

    fn scan_points() -> Vec<[f64; 3]> {
        let arc = R * std::f64::consts::FRAC_PI_2;
        let s: Vec<f64> = (0..=120).map(|k| -4.5 + (arc + 9.0) * k as f64 / 120.0).collect();
        (0..=16).flat_map(|j| s.iter().map(move |&s| profile(s)).map(move |[x, z]| [x, 2.0 + 0.375 * j as f64, z])).collect()
    }

    fn hits(points: &[[f64; 3]], coords: &[[f64; 3]], tris: &[[u32; 3]]) -> Vec<Option<Hit>> {
        let index = BruteForce::new(&TriMesh { vertices: coords.to_vec(), faces: tris.to_vec() });
        points.iter().map(|p| index.closest(*p, &QueryOptions::default(), None)).collect()
    }

    fn worst(points: &[[f64; 3]], coords: &[[f64; 3]], tris: &[[u32; 3]]) -> f64 {
        hits(points, coords, tris).iter().flatten().map(|h| h.distance).fold(0.0, f64::max)
    }

    /// The strip with its nodes at `along`, and the fit's steps on it.
    struct Stepped {
        coords: Vec<[f64; 3]>,
        steps: Vec<[f64; 3]>,
        tris: Vec<[u32; 3]>,
    }

    fn step_strip(along: &[f64], anchor: &[[f64; 3]]) -> Stepped {
        let (coords, faces) = strip(along);
        let tris = crate::scan_to_model::triangles(&faces);
        let normals = crate::mesh_info::node_normals(&coords, &faces);
        let mean_edge = crate::mesh_info::edge_lengths(&coords, &faces).1;
        let take = turning_nodes(&coords, &tris, &normals);
        let points = scan_points();
        let model = Inputs { coords: &coords, tris: &tris, normals: &normals, mean_edge: &mean_edge, anchor };
        let steps = tangential_steps(&points, &hits(&points, &coords, &tris), &model, &take);
        Stepped { coords, steps, tris }
    }

    #[test]
    fn a_flat_sheet_takes_no_step() {
        let along = [-10.0, -7.5, -5.0, -2.5, 0.0];
        let (coords, faces) = strip(&along);
        let tris = crate::scan_to_model::triangles(&faces);
        let normals = crate::mesh_info::node_normals(&coords, &faces);
        assert!(!turning_nodes(&coords, &tris, &normals).contains(&true));
        let lifted: Vec<[f64; 3]> = scan_points().iter().filter(|p| p[0] < 0.0).map(|p| [p[0], p[1], 0.3]).collect();
        let model = Inputs { coords: &coords, tris: &tris, normals: &normals, mean_edge: &[2.5; 25], anchor: &[] };
        let steps = tangential_steps(&lifted, &hits(&lifted, &coords, &tris), &model, &[true; 25]);
        assert!(steps.iter().all(|s| s.iter().all(|c| c.abs() < 1e-12)), "{steps:?}");
    }

    #[test]
    fn a_node_slid_along_a_bend_steps_back_and_the_chords_close_in() {
        let arc = R * std::f64::consts::FRAC_PI_2;
        // the bend's middle node has slid 0.3 mm toward the wall
        let slid = [-4.7, -2.35, 0.0, 0.5 * arc + 0.3, arc, arc + 2.35, arc + 4.7];
        let Stepped { coords, steps, tris } = step_strip(&slid, &[]);
        let points = scan_points();
        let before = worst(&points, &coords, &tris);
        let middle = 2 * 7 + 3;
        // the step moves the node back along the bend: its arc length falls
        let moved = add_arc(slid[3], steps[middle]);
        assert!(moved < slid[3] && moved > 0.5 * arc - 0.3, "{moved} from {}", slid[3]);
        let mut after = slid;
        after[3] = moved;
        let coords = step_strip(&after, &[]).coords;
        assert!(worst(&points, &coords, &tris) < 0.9 * before, "{} against {before}", worst(&points, &coords, &tris));
    }

    #[test]
    fn the_tether_holds_a_node_near_where_the_fit_began() {
        let arc = R * std::f64::consts::FRAC_PI_2;
        let slid = [-4.7, -2.35, 0.0, 0.5 * arc + 0.3, arc, arc + 2.35, arc + 4.7];
        let Stepped { coords, steps, .. } = step_strip(&slid, &[]);
        let free = steps[17];
        // the same node, already 1 mm from where the fit began, against the way it steps
        let mut anchor = coords.clone();
        let dir = twinmorph_geom::vec::normalize(free).unwrap();
        anchor[17] = [coords[17][0] + dir[0], coords[17][1] + dir[1], coords[17][2] + dir[2]];
        let held = step_strip(&slid, &anchor).steps[17];
        assert!(dot(held, dir) > dot(free, dir), "{held:?} against {free:?}");
    }

    /// The arc length of the profile point nearest the node at arc length `s` moved by `step`.
    fn add_arc(s: f64, step: [f64; 3]) -> f64 {
        let [x, z] = profile(s);
        let p = [x + step[0], z + step[2]];
        let t = (p[1] - R).atan2(p[0]) + std::f64::consts::FRAC_PI_2;
        R * t
    }
}
