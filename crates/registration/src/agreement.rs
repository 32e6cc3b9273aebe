//! Where an FE perimeter and its matched scan perimeter really run along each other: a robust
//! rigid pose, then the in-surface offset of every point of each curve to the other, both ways.

use crate::polyline::Polyline;
use crate::rigid::{kabsch, RigidMotion};
use crate::segment_grid::SegmentGrid;
use twinmorph_geom::vec::{dist, dot, scale, sub};

/// The two curves compared after the pose that lets the most FE curve length agree.
#[derive(Debug, Clone, PartialEq)]
pub struct Agreement {
    /// Offset of every FE node (posed) to the scan curve within the surface, i.e. without its
    /// component along the node's surface normal.
    pub fe_offsets: Vec<f64>,
    /// Share of the FE curve length whose offset is within the tolerance.
    pub fe_share: f64,
    /// Share of the scan curve length within the tolerance of the posed FE curve.
    pub scan_share: f64,
    /// Translation length and rotation angle (degrees) of the pose.
    pub pose: (f64, f64),
}

/// A pose found by plain ICP (the curves moved as a whole) is taken only when the FE curve then
/// agrees along at least this share of its length: an outline cropped all round can be brought
/// to agree along two sides by a diagonal shift, a shifted complete outline agrees everywhere.
const SHIFTED_POSE_SHARE: f64 = 0.9;

/// Compare `fe` (nodes with unit surface normals `normals`) with the scan curve. Two poses are
/// tried: trimmed ICP from where the curves are, steered only by the pairs within `tol` (a crop
/// or notch of one side leaves the rest in place), and plain ICP then trimmed ICP (a whole shift of the part), which must agree almost
/// everywhere to be taken. Offsets are measured within the surface, so a bent or sprung edge
/// (moved along the normal) still agrees.
pub fn edge_agreement(fe: &Polyline, normals: &[[f64; 3]], scan: &Polyline, tol: f64) -> Agreement {
    let scan = &SegmentGrid::new(*scan);
    let trimmed = icp(fe, normals, scan, tol, RigidMotion::IDENTITY, true);
    let shifted = icp(fe, normals, scan, tol, icp(fe, normals, scan, tol, RigidMotion::IDENTITY, false), true);
    let a = measure(fe, normals, scan, tol, &trimmed);
    let b = measure(fe, normals, scan, tol, &shifted);
    if b.fe_share >= SHIFTED_POSE_SHARE && b.fe_share > a.fe_share + 1e-9 {
        b
    } else {
        a
    }
}

/// In-surface offset of `p` (unit normal `n`) to the curve.
fn offset(curve: &SegmentGrid, p: [f64; 3], n: [f64; 3]) -> ([f64; 3], f64) {
    let q = curve.closest_point(p);
    let d = sub(q, p);
    let tangential = sub(d, scale(n, dot(d, n)));
    (q, dot(tangential, tangential).sqrt())
}

fn icp(fe: &Polyline, normals: &[[f64; 3]], scan: &SegmentGrid, tol: f64, start: RigidMotion, trim: bool) -> RigidMotion {
    let mut pose = start;
    for _ in 0..30 {
        let pairs: Vec<([f64; 3], [f64; 3], f64)> = fe
            .points
            .iter()
            .zip(normals)
            .map(|(&x, &n)| {
                let (q, off) = offset(scan, pose.apply(x), pose.rotate(n));
                (x, q, off)
            })
            .collect();
        // trimmed: only the pairs that agree already steer the pose
        let limit = if trim { tol } else { f64::INFINITY };
        let chosen: Vec<([f64; 3], [f64; 3])> = pairs.iter().filter(|p| p.2 <= limit).map(|p| (p.0, p.1)).collect();
        let Some(next) = kabsch(&chosen) else { break };
        let moved = (next.t() - pose.t()).norm() + (next.r() - pose.r()).norm() * fe.characteristic_length().max(1.0);
        pose = next;
        if moved < 1e-6 * tol {
            break;
        }
    }
    pose
}

fn measure(fe: &Polyline, normals: &[[f64; 3]], scan: &SegmentGrid, tol: f64, pose: &RigidMotion) -> Agreement {
    let posed: Vec<[f64; 3]> = fe.points.iter().map(|&x| pose.apply(x)).collect();
    let posed_normals: Vec<[f64; 3]> = normals.iter().map(|&n| pose.rotate(n)).collect();
    let fe_offsets: Vec<f64> = posed.iter().zip(&posed_normals).map(|(&p, &n)| offset(scan, p, n).1).collect();
    let fe_share = length_share(&posed, fe.closed, &fe_offsets, tol);
    let posed_curve = SegmentGrid::new(Polyline::new(&posed, fe.closed));
    let scan_line = scan.line();
    let scan_offsets: Vec<f64> = scan_line
        .points
        .iter()
        .map(|&s| {
            let k = posed_curve.nearest_vertex(s);
            offset(&posed_curve, s, posed_normals[k]).1
        })
        .collect();
    let scan_share = length_share(scan_line.points, scan_line.closed, &scan_offsets, tol);
    Agreement { fe_offsets, fe_share, scan_share, pose: (pose.translation_length(), pose.angle_degrees()) }
}

/// Share of a curve's length whose points have an offset within `tol` (each segment counts by
/// the share of its two ends that do).
fn length_share(points: &[[f64; 3]], closed: bool, offsets: &[f64], tol: f64) -> f64 {
    let n = points.len();
    let segs = if closed { n } else { n.saturating_sub(1) };
    let (mut ok, mut all) = (0.0, 0.0);
    for k in 0..segs {
        let j = (k + 1) % n;
        let l = dist(points[k], points[j]);
        let within = f64::from(u8::from(offsets[k] <= tol)) + f64::from(u8::from(offsets[j] <= tol));
        ok += l * within / 2.0;
        all += l;
    }
    if all > 0.0 {
        ok / all
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100 × 60 rectangle in z = 0, 2 mm spacing, as a closed curve.
    fn rect(x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<[f64; 3]> {
        let mut p = Vec::new();
        let steps = |a: f64, b: f64| ((b - a).abs() / 2.0).round() as usize;
        for i in 0..steps(x0, x1) {
            p.push([x0 + (x1 - x0) * i as f64 / steps(x0, x1) as f64, y0, 0.0]);
        }
        for i in 0..steps(y0, y1) {
            p.push([x1, y0 + (y1 - y0) * i as f64 / steps(y0, y1) as f64, 0.0]);
        }
        for i in 0..steps(x0, x1) {
            p.push([x1 - (x1 - x0) * i as f64 / steps(x0, x1) as f64, y1, 0.0]);
        }
        for i in 0..steps(y0, y1) {
            p.push([x0, y1 - (y1 - y0) * i as f64 / steps(y0, y1) as f64, 0.0]);
        }
        p
    }

    fn agree(scan: &[[f64; 3]]) -> Agreement {
        let fe = rect(0.0, 100.0, 0.0, 60.0);
        let normals = vec![[0.0, 0.0, 1.0]; fe.len()];
        edge_agreement(&Polyline::new(&fe, true), &normals, &Polyline::new(scan, true), 2.5)
    }

    #[test]
    fn a_shifted_and_lifted_outline_agrees_everywhere() {
        let scan: Vec<[f64; 3]> = rect(8.0, 108.0, 0.0, 60.0).iter().map(|p| [p[0], p[1], 3.0 + 0.02 * p[0]]).collect();
        let a = agree(&scan);
        assert!(a.fe_share > 0.99 && a.scan_share > 0.99, "{a:?}");
    }

    #[test]
    fn an_outline_cropped_all_round_agrees_nowhere() {
        let a = agree(&rect(10.0, 90.0, 10.0, 50.0));
        assert!(a.fe_share < 0.01 && a.scan_share < 0.01, "{a:?}");
    }

    #[test]
    fn an_outline_cropped_all_round_is_not_shifted_onto_two_sides() {
        let a = agree(&rect(10.0, 90.0, 10.0, 50.0));
        assert!(a.pose.0 < 1.0, "{a:?}");
    }

    #[test]
    fn one_cropped_side_leaves_the_other_three() {
        let a = agree(&rect(0.0, 85.0, 0.0, 60.0));
        assert!(a.fe_share > 0.6 && a.fe_share < 0.85, "{a:?}");
        let fe = rect(0.0, 100.0, 0.0, 60.0);
        for (p, off) in fe.iter().zip(&a.fe_offsets) {
            if p[0] < 80.0 && p[0] > 2.0 {
                assert!(*off < 1e-6, "{p:?} {off}");
            }
        }
    }
}
