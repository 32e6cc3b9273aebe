//! Rigid (similarity) and affine CPD loops, transcribing pycpd 2.0.0's update rules
//! (Myronenko & Song 2010, Figs. 2–3) onto the fused posterior statistics.

use super::estep::{expectation, Posterior};
use super::{CpdParams, Run};
use crate::error::RegError;
use nalgebra::{Matrix3, Vector3};

/// The transform found, in the registration frame.
pub(crate) enum Frame {
    /// x' = B·y' + t (B = s·R for rigid).
    Linear { b: Matrix3<f64>, t: Vector3<f64> },
    /// x' = y' + G·W.
    Kernel { w: Vec<[f64; 3]> },
}

fn v(p: [f64; 3]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}

struct Moments {
    mux: Vector3<f64>,
    muy: Vector3<f64>,
    a: Matrix3<f64>,
    xpx: f64,
}

/// μx, μy, A = Σₘₙ Pₘₙ x̂ₙ ŷₘᵀ and xPx = Σₙ Pt1ₙ‖x̂ₙ‖², all from P1, Pt1, PX.
fn moments(x: &[[f64; 3]], y: &[[f64; 3]], post: &Posterior) -> Moments {
    let np = post.np;
    let mux = post.px.iter().fold(Vector3::zeros(), |a, p| a + v(*p)) / np;
    let muy = y.iter().zip(&post.p1).fold(Vector3::zeros(), |a, (p, w)| a + v(*p) * *w) / np;
    let mut a = Matrix3::zeros();
    for ((pxm, p1m), ym) in post.px.iter().zip(&post.p1).zip(y) {
        a += (v(*pxm) - mux * *p1m) * (v(*ym) - muy).transpose();
    }
    let xpx = x.iter().zip(&post.pt1).map(|(xn, w)| w * (v(*xn) - mux).norm_squared()).sum();
    Moments { mux, muy, a, xpx }
}

/// B_py = YPY⁻ᵀ·Aᵀ as pycpd, except for planar sources (flat sheet perimeters), where YPY is
/// singular: the plane's two directions are solved for and the normal is sent to the normal of
/// the image plane, scaled by the geometric mean of the in-plane stretches.
fn affine_solve(ypy: &Matrix3<f64>, a: &Matrix3<f64>) -> Result<Matrix3<f64>, RegError> {
    let eig = ypy.symmetric_eigen();
    let mu_max = eig.eigenvalues.max();
    let flat: Vec<usize> = (0..3).filter(|&k| eig.eigenvalues[k] <= 1e-12 * mu_max).collect();
    if flat.is_empty() {
        return ypy
            .transpose()
            .lu()
            .solve(&a.transpose())
            .ok_or_else(|| RegError::Numerical { stage: "affine M-step", why: "weighted source covariance is singular".into() });
    }
    if flat.len() > 1 || !(mu_max > 0.0) {
        return Err(RegError::Numerical { stage: "affine M-step", why: "source points (nearly) collinear".into() });
    }
    let v = &eig.eigenvectors;
    let (n, k1, k2) = (flat[0], (flat[0] + 1) % 3, (flat[0] + 2) % 3);
    // column-form B on the in-plane eigenvectors: B·v = A·v/μ
    let b1 = a * v.column(k1) / eig.eigenvalues[k1];
    let b2 = a * v.column(k2) / eig.eigenvalues[k2];
    let c = b1.cross(&b2);
    let cn = c.norm();
    if !(cn > 0.0) {
        return Err(RegError::Numerical { stage: "affine M-step", why: "planar source mapped onto a line".into() });
    }
    let sign = if v.column(k1).cross(&v.column(k2)).dot(&v.column(n)) >= 0.0 { 1.0 } else { -1.0 };
    let bn = c * (sign / cn.sqrt());
    let b = b1 * v.column(k1).transpose() + b2 * v.column(k2).transpose() + bn * v.column(n).transpose();
    Ok(b.transpose())
}

pub(crate) fn run(x: &[[f64; 3]], y: &[[f64; 3]], mut sigma2: f64, p: &CpdParams, affine: bool) -> Result<Run, RegError> {
    let d = 3.0;
    let mut b = Matrix3::identity();
    let mut t = Vector3::zeros();
    let mut ty = y.to_vec();
    let (mut q, mut diff, mut iterations) = (f64::INFINITY, f64::INFINITY, 0);
    while iterations < p.max_iterations && diff > p.tolerance {
        let post = expectation(x, &ty, sigma2, p.w);
        if !(post.np > 0.0) || !post.np.is_finite() {
            return Err(RegError::Numerical { stage: "cpd E-step", why: format!("sum of posteriors {}", post.np) });
        }
        let mo = moments(x, y, &post);
        let qprev = q;
        if affine {
            let mut ypy = Matrix3::zeros();
            for (ym, p1m) in y.iter().zip(&post.p1) {
                let yh = v(*ym) - mo.muy;
                ypy += yh * yh.transpose() * *p1m;
            }
            // pycpd: B_py = solve(YPYᵀ, Aᵀ), TY = Y·B_py + t, i.e. column form B = B_pyᵀ
            let b_py = affine_solve(&ypy, &mo.a)?;
            b = b_py.transpose();
            t = mo.mux - b * mo.muy;
            let tr_ab = (mo.a * b_py).trace();
            let tr_bypyb = (b_py * ypy * b_py).trace();
            q = (mo.xpx - 2.0 * tr_ab + tr_bypyb) / (2.0 * sigma2) + d * post.np / 2.0 * sigma2.ln();
            sigma2 = (mo.xpx - tr_ab) / (post.np * d);
        } else {
            let ypy: f64 = y.iter().zip(&post.p1).map(|(ym, w)| w * (v(*ym) - mo.muy).norm_squared()).sum();
            let svd = mo.a.svd(true, true);
            let (u, vt) = match (svd.u, svd.v_t) {
                (Some(u), Some(vt)) => (u, vt),
                _ => return Err(RegError::Numerical { stage: "rigid M-step", why: "SVD failed".into() }),
            };
            let c = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, (u * vt).determinant()));
            let r = u * c * vt; // column form; pycpd's R is its transpose
            let tr_ar = mo.a.component_mul(&r).sum();
            let s = tr_ar / ypy;
            b = r * s;
            t = mo.mux - b * mo.muy;
            q = (mo.xpx - 2.0 * s * tr_ar + s * s * ypy) / (2.0 * sigma2) + d * post.np / 2.0 * sigma2.ln();
            sigma2 = (mo.xpx - s * tr_ar) / (post.np * d);
        }
        diff = (q - qprev).abs();
        if sigma2 <= 0.0 {
            sigma2 = p.tolerance / 10.0;
        }
        ty = y
            .iter()
            .map(|ym| {
                let r = b * v(*ym) + t;
                [r[0], r[1], r[2]]
            })
            .collect();
        iterations += 1;
    }
    Ok(Run { ty, iterations, sigma2, frame: Frame::Linear { b, t } })
}
