//! 3-2-1 (RPS) alignment: the rigid motion that gives chosen components of chosen nodes their
//! nominal values, exact for a proper 3-2-1 system and least squares beyond it.

use crate::rigid::{exp_so3, v, RigidMotion};
use nalgebra::{Matrix6, SymmetricEigen, Vector3, Vector6};
use twinmorph_geom::vec::V3;

/// One reference point: a node (dense index, and its id for messages) and the components
/// (x, y, z) it fixes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RpsPoint {
    pub node: usize,
    pub id: i64,
    pub fix: [bool; 3],
}

/// The motion into the reference frame and each point's residual per fixed component
/// (moved − nominal, mm; `None` where the component is free).
#[derive(Debug, Clone, PartialEq)]
pub struct RpsFit {
    pub motion: RigidMotion,
    pub residuals: Vec<[Option<f64>; 3]>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RpsError {
    #[error("the RPS points fix {0} components; a rigid motion has 6, so at least 6 are needed (3-2-1: z at three points, two at a second, one at a third)")]
    TooFew(usize),
    #[error("the RPS points leave a rigid motion free: {mode} ({fixed})")]
    FreeMode { mode: String, fixed: String },
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Refuse a system that cannot fix the part: fewer than 6 components, or a rigid mode that no
/// fixed component resists (collinear z-points, a direction fixed twice at one point …).
pub fn check_rps(points: &[RpsPoint], nominal: &[V3]) -> Result<(), RpsError> {
    let count: usize = points.iter().map(|p| p.fix.iter().filter(|f| **f).count()).sum();
    if count < 6 {
        return Err(RpsError::TooFew(count));
    }
    let at: Vec<V3> = points.iter().map(|p| nominal[p.node]).collect();
    let (c, scale) = centre_and_scale(&at);
    let h = normal_matrix(points, &at, c, scale);
    let eig = SymmetricEigen::new(h);
    let (k, min) = eig.eigenvalues.iter().enumerate().fold((0, f64::INFINITY), |a, (i, &l)| if l < a.1 { (i, l) } else { a });
    let max = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    if min > 1e-9 * max {
        return Ok(());
    }
    let null = eig.eigenvectors.column(k);
    let (w, t) = (Vector3::new(null[0], null[1], null[2]) / scale, Vector3::new(null[3], null[4], null[5]));
    Err(RpsError::FreeMode { mode: describe_mode(w, t, c), fixed: describe_fixed(points) })
}

/// The motion that moves `morphed` so the fixed components of the points take their `nominal`
/// values (Gauss–Newton on the rotation vector; call [`check_rps`] first).
pub fn rps_fit(points: &[RpsPoint], nominal: &[V3], morphed: &[V3]) -> Result<RpsFit, RpsError> {
    check_rps(points, nominal)?;
    let mut motion = RigidMotion::IDENTITY;
    let targets: Vec<V3> = points.iter().map(|p| nominal[p.node]).collect();
    for _ in 0..100 {
        let at: Vec<V3> = points.iter().map(|p| motion.apply(morphed[p.node])).collect();
        let (c, scale) = centre_and_scale(&at);
        let h = normal_matrix(points, &at, c, scale);
        let mut g = Vector6::zeros();
        for (p, (&x, &y)) in points.iter().zip(at.iter().zip(&targets)) {
            for k in (0..3).filter(|&k| p.fix[k]) {
                g += row(v(x) - c, k, scale) * (y[k] - x[k]);
            }
        }
        let Some(x) = h.cholesky().map(|ch| ch.solve(&g)) else { break };
        let r = exp_so3(Vector3::new(x[0], x[1], x[2]) / scale);
        let step = RigidMotion::from_parts(&r, &(c + Vector3::new(x[3], x[4], x[5]) - r * c));
        motion = step.after(&motion);
        if x.norm() < 1e-15 * scale.max(1.0) {
            break;
        }
    }
    let residuals = points
        .iter()
        .map(|p| {
            let m = motion.apply(morphed[p.node]);
            [0, 1, 2].map(|k| p.fix[k].then(|| m[k] - nominal[p.node][k]))
        })
        .collect();
    Ok(RpsFit { motion, residuals })
}

fn centre_and_scale(at: &[V3]) -> (Vector3<f64>, f64) {
    let c = at.iter().fold(Vector3::zeros(), |a, &p| a + v(p)) / at.len().max(1) as f64;
    let rms = (at.iter().map(|&p| (v(p) - c).norm_squared()).sum::<f64>() / at.len().max(1) as f64).sqrt();
    (c, if rms > 0.0 { rms } else { 1.0 })
}

/// d(component k of the moved point)/d(ω·scale, δt) at offset `p` from the centre.
fn row(p: Vector3<f64>, k: usize, scale: f64) -> Vector6<f64> {
    let w = (p / scale).cross(&Vector3::ith(k, 1.0));
    Vector6::new(w[0], w[1], w[2], 0.0, 0.0, 0.0) + Vector6::ith(3 + k, 1.0)
}

fn normal_matrix(points: &[RpsPoint], at: &[V3], c: Vector3<f64>, scale: f64) -> Matrix6<f64> {
    let mut h = Matrix6::zeros();
    for (p, &x) in points.iter().zip(at) {
        for k in (0..3).filter(|&k| p.fix[k]) {
            let r = row(v(x) - c, k, scale);
            h += r * r.transpose();
        }
    }
    h
}

fn describe_mode(w: Vector3<f64>, t: Vector3<f64>, c: Vector3<f64>) -> String {
    let translation = w.norm() < 1e-6 * t.norm().max(1e-300);
    // a null vector's sign is arbitrary: name it with its largest component positive
    let lead = if translation { t } else { w };
    let sign = if lead[lead.iamax()] < 0.0 { -1.0 } else { 1.0 };
    let (w, t) = (w * sign, t * sign);
    let c3 = |x: f64| if x.abs() < 5e-4 { 0.0 } else { x };
    let f = |a: Vector3<f64>| format!("({:.3}, {:.3}, {:.3})", c3(a[0]), c3(a[1]), c3(a[2]));
    if translation {
        return format!("translation along {}", f(t.normalize()));
    }
    let axis_point = c + w.cross(&t) / w.norm_squared();
    format!("rotation about the axis along {} through {}", f(w.normalize()), f(axis_point))
}

fn describe_fixed(points: &[RpsPoint]) -> String {
    let per_axis: Vec<String> = (0..3)
        .map(|k| {
            let ids: Vec<String> = points.iter().filter(|p| p.fix[k]).map(|p| p.id.to_string()).collect();
            if ids.is_empty() {
                format!("{} nowhere", AXES[k])
            } else {
                format!("{} at node{} {}", AXES[k], if ids.len() > 1 { "s" } else { "" }, ids.join(", "))
            }
        })
        .collect();
    format!("fixed: {}", per_axis.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(node: usize, fix: &str) -> RpsPoint {
        RpsPoint { node, id: 100 + node as i64, fix: [fix.contains('x'), fix.contains('y'), fix.contains('z')] }
    }

    fn nominal() -> Vec<V3> {
        vec![[0.0, 0.0, 0.0], [500.0, 0.0, 3.0], [0.0, 300.0, 1.0], [250.0, 150.0, 2.0], [500.0, 300.0, 0.0]]
    }

    #[test]
    fn a_3_2_1_system_is_met_exactly() {
        let nom = nominal();
        let bent: Vec<V3> = nom.iter().map(|p| [p[0] + 0.01 * p[1], p[1], p[2] + 0.001 * p[0] * p[0] / 100.0]).collect();
        let off = RigidMotion::from_rotation_vector([0.02, -0.01, 0.03], [4.0, -2.0, 7.0]);
        let morphed: Vec<V3> = bent.iter().map(|&p| off.apply(p)).collect();
        let sys = [pt(0, "z"), pt(1, "z"), pt(2, "z"), pt(0, "xy"), pt(1, "y")];
        let fit = rps_fit(&sys, &nom, &morphed).unwrap();
        for r in fit.residuals.iter().flatten().flatten() {
            assert!(r.abs() < 1e-9, "{fit:?}");
        }
        // the move is rigid: the shape before and after is the same up to a rigid motion
        let after: Vec<V3> = morphed.iter().map(|&p| fit.motion.apply(p)).collect();
        let pairs: Vec<(V3, V3)> = morphed.iter().copied().zip(after.iter().copied()).collect();
        let rigid = crate::rigid::kabsch(&pairs).unwrap();
        let residual = pairs.iter().map(|(p, q)| twinmorph_geom::vec::dist(rigid.apply(*p), *q)).fold(0.0, f64::max);
        assert!(residual <= 1e-9, "{residual:e}");
    }

    #[test]
    fn collinear_z_points_leave_a_rotation_free() {
        let nom = vec![[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 0.0, 0.0], [0.0, 50.0, 0.0]];
        let e = check_rps(&[pt(0, "z"), pt(1, "z"), pt(2, "z"), pt(0, "xy"), pt(3, "x")], &nom).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("rotation about the axis along (1.000, 0.000, 0.000)"), "{text}");
        assert!(text.contains("z at nodes 100, 101, 102"), "{text}");
    }

    #[test]
    fn x_fixed_twice_leaves_y_free() {
        let e = check_rps(&[pt(0, "z"), pt(1, "z"), pt(2, "z"), pt(0, "x"), pt(1, "x"), pt(2, "x")], &nominal()).unwrap_err();
        assert!(e.to_string().contains("translation along"), "{e}");
        assert_eq!(check_rps(&[pt(0, "xyz"), pt(1, "yz")], &nominal()), Err(RpsError::TooFew(5)));
    }
}
