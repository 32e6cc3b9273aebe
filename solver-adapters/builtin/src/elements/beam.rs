//! Two-node Timoshenko beam (B31 stand-in) with RECT, CIRC and GENERAL sections: 12×12
//! stiffness in global axes, local 1-axis from the section orientation (Abaqus n1).

use super::{v3, ElementError};
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};

/// Section constants in the local (n1, n2) axes: I11 = ∫x2² dA (bending about n1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSection {
    pub young: f64,
    pub poisson: f64,
    pub area: f64,
    pub i11: f64,
    pub i22: f64,
    pub i12: f64,
    pub j: f64,
    /// Shear area factor; 0 means Euler–Bernoulli (no shear flexibility).
    pub shear_factor: f64,
}

impl BeamSection {
    pub fn rect(young: f64, poisson: f64, a: f64, b: f64) -> BeamSection {
        let (long, short) = if a >= b { (a, b) } else { (b, a) };
        let r = short / long;
        let j = long * short.powi(3) * (1.0 / 3.0 - 0.21 * r * (1.0 - r.powi(4) / 12.0));
        BeamSection {
            young,
            poisson,
            area: a * b,
            i11: a * b.powi(3) / 12.0,
            i22: b * a.powi(3) / 12.0,
            i12: 0.0,
            j,
            shear_factor: 5.0 / 6.0,
        }
    }

    pub fn circ(young: f64, poisson: f64, r: f64) -> BeamSection {
        let i = std::f64::consts::PI * r.powi(4) / 4.0;
        BeamSection { young, poisson, area: std::f64::consts::PI * r * r, i11: i, i22: i, i12: 0.0, j: 2.0 * i, shear_factor: 0.9 }
    }

    /// A tube of outer radius `r` and wall `t` (a thick wall is exact, the hole a solid circle's
    /// complement); shear factor 2(1 + ν)/(4 + 3ν), Timoshenko's for a thin-walled tube.
    pub fn pipe(young: f64, poisson: f64, r: f64, t: f64) -> BeamSection {
        let ri = (r - t).max(0.0);
        let pi = std::f64::consts::PI;
        let i = pi * (r.powi(4) - ri.powi(4)) / 4.0;
        let shear_factor = 2.0 * (1.0 + poisson) / (4.0 + 3.0 * poisson);
        BeamSection { young, poisson, area: pi * (r * r - ri * ri), i11: i, i22: i, i12: 0.0, j: 2.0 * i, shear_factor }
    }
}

/// Local axes (rows t, n1, n2) for a beam from a to b with approximate n1 `orient`
/// (Abaqus default (0, 0, −1)).
pub fn axes(a: &[f64; 3], b: &[f64; 3], orient: Option<[f64; 3]>) -> Result<(Matrix3<f64>, f64), ElementError> {
    let d = v3(b) - v3(a);
    let len = d.norm();
    if len == 0.0 {
        return Err(ElementError::Degenerate("zero-length beam"));
    }
    let t = d / len;
    let mut n1 = orient.map(|o| v3(&o)).unwrap_or(Vector3::new(0.0, 0.0, -1.0));
    n1 -= t * t.dot(&n1);
    if n1.norm() < 1e-8 {
        if orient.is_some() {
            return Err(ElementError::Section("beam orientation is parallel to the beam axis".into()));
        }
        let alt = if t.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        n1 = alt - t * t.dot(&alt);
    }
    let n1 = n1.normalize();
    let n2 = t.cross(&n1);
    Ok((Matrix3::from_rows(&[t.transpose(), n1.transpose(), n2.transpose()]), len))
}

pub fn stiffness(a: &[f64; 3], b: &[f64; 3], orient: Option<[f64; 3]>, sec: &BeamSection) -> Result<DMatrix<f64>, ElementError> {
    if !(sec.area > 0.0 && sec.i11 > 0.0 && sec.i22 > 0.0 && sec.j > 0.0 && sec.young > 0.0) {
        return Err(ElementError::Section(format!("non-positive beam section constants {sec:?}")));
    }
    let (mut rot, l) = axes(a, b, orient)?;
    // principal axes when I12 ≠ 0
    let (mut i11, mut i22) = (sec.i11, sec.i22);
    if sec.i12 != 0.0 {
        let phi = 0.5 * (2.0 * sec.i12).atan2(sec.i22 - sec.i11);
        let (s, c) = phi.sin_cos();
        let (n1, n2) = (rot.row(1).transpose(), rot.row(2).transpose());
        let m1 = n1 * c - n2 * s;
        let m2 = n1 * s + n2 * c;
        let mean = 0.5 * (sec.i11 + sec.i22);
        let rad = (0.25 * (sec.i11 - sec.i22).powi(2) + sec.i12 * sec.i12).sqrt();
        let i_m1 = (sec.i11 * c * c + sec.i22 * s * s + 2.0 * sec.i12 * s * c).clamp(mean - rad, mean + rad);
        i11 = i_m1;
        i22 = 2.0 * mean - i_m1;
        rot.set_row(1, &m1.transpose());
        rot.set_row(2, &m2.transpose());
    }
    let e = sec.young;
    let g = e / (2.0 * (1.0 + sec.poisson));
    let phi = |i: f64| {
        if sec.shear_factor > 0.0 {
            12.0 * e * i / (g * sec.shear_factor * sec.area * l * l)
        } else {
            0.0
        }
    };
    let mut k = SMatrix::<f64, 12, 12>::zeros();
    let ea = e * sec.area / l;
    let gj = g * sec.j / l;
    k[(0, 0)] = ea;
    k[(6, 6)] = ea;
    k[(0, 6)] = -ea;
    k[(6, 0)] = -ea;
    k[(3, 3)] = gj;
    k[(9, 9)] = gj;
    k[(3, 9)] = -gj;
    k[(9, 3)] = -gj;
    // bending in the (t, n1) plane: v along n1 with rotation about n2 → I22
    // bending in the (t, n2) plane: w along n2 with rotation about n1 → I11
    for (disp, rotd, inertia, sgn) in [(1usize, 5usize, i22, 1.0), (2, 4, i11, -1.0)] {
        let ph = phi(inertia);
        let c = e * inertia / ((1.0 + ph) * l * l * l);
        let idx = [disp, rotd, 6 + disp, 6 + rotd];
        let m = [
            [12.0, sgn * 6.0 * l, -12.0, sgn * 6.0 * l],
            [sgn * 6.0 * l, (4.0 + ph) * l * l, -sgn * 6.0 * l, (2.0 - ph) * l * l],
            [-12.0, -sgn * 6.0 * l, 12.0, -sgn * 6.0 * l],
            [sgn * 6.0 * l, (2.0 - ph) * l * l, -sgn * 6.0 * l, (4.0 + ph) * l * l],
        ];
        for r in 0..4 {
            for s in 0..4 {
                k[(idx[r], idx[s])] += c * m[r][s];
            }
        }
    }
    let mut t = SMatrix::<f64, 12, 12>::zeros();
    for blk in 0..4 {
        t.fixed_view_mut::<3, 3>(3 * blk, 3 * blk).copy_from(&rot);
    }
    let kg = t.transpose() * k * t;
    Ok(DMatrix::from_column_slice(12, 12, kg.as_slice()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elements::testutil::{assert_rigid_free, zero_modes};

    #[test]
    fn rigid_modes_free() {
        let (a, b) = ([0.0, 0.0, 0.0], [1.0, 2.0, 0.5]);
        let s = BeamSection::rect(210e3, 0.3, 2.0, 1.0);
        let k = stiffness(&a, &b, Some([0.0, 0.0, 1.0]), &s).unwrap();
        assert_rigid_free(&k, &[a, b]);
        assert_eq!(zero_modes(&k, 1e-12), 6);
    }

    /// Cantilever tip deflection P L³/(3EI) + P L/(κGA) along both section axes.
    #[test]
    fn cantilever_tip_deflection() {
        let (e, nu, l, p) = (210e3, 0.3, 100.0, 10.0);
        let s = BeamSection::rect(e, nu, 4.0, 2.0); // a along n1 = z
        let k = stiffness(&[0.0; 3], &[l, 0.0, 0.0], Some([0.0, 0.0, 1.0]), &s).unwrap();
        let kff = k.view((6, 6), (6, 6)).into_owned();
        let g = e / (2.0 * (1.0 + nu));
        for (dir, inertia) in [(2usize, s.i22), (1, s.i11)] {
            let mut f = nalgebra::DVector::zeros(6);
            f[dir] = p;
            let u = kff.clone().lu().solve(&f).unwrap();
            let want = p * l.powi(3) / (3.0 * e * inertia) + p * l / (5.0 / 6.0 * g * s.area);
            assert!((u[dir] - want).abs() < 1e-9 * want, "dir {dir}: {} vs {want}", u[dir]);
        }
    }

    /// A PIPE's constants from the annulus: r 10, t 1 (A = 19π, I = 3439π/4), and the
    /// thin-walled shear factor.
    #[test]
    fn a_pipe_is_an_annulus() {
        let s = BeamSection::pipe(210e3, 0.3, 10.0, 1.0);
        let pi = std::f64::consts::PI;
        assert!((s.area - 19.0 * pi).abs() < 1e-9 && (s.i11 - 3439.0 * pi / 4.0).abs() < 1e-9, "{s:?}");
        assert!(s.i22 == s.i11 && s.j == 2.0 * s.i11 && s.i12 == 0.0);
        assert!((s.shear_factor - 2.6 / 4.9).abs() < 1e-12);
        // a wall as thick as the radius is the solid circle
        let solid = BeamSection::pipe(210e3, 0.3, 10.0, 10.0);
        assert!((solid.i11 - BeamSection::circ(210e3, 0.3, 10.0).i11).abs() < 1e-9);
    }
}
