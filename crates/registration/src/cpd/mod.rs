//! Coherent point drift (Myronenko & Song 2010): rigid (similarity), affine and non-rigid,
//! with pycpd 2.0.0's update rules and stopping tests, a fused E-step and optional normalisation.
//!
//! pycpd itself does **no** normalisation: it registers the coordinates it is given, so its β is
//! in data units. [`Normalisation::Target`] maps both sets by the target centroid and target RMS
//! radius first (the same frame for both, so shapes are untouched); β, σ² and the tolerance are
//! then in units of that radius. The result is always returned in data units.

mod estep;
mod nonrigid;
mod rigid;

use crate::error::{RegError, Side};
use crate::polyline::{mean, validate_points};
use nalgebra::{Matrix3, Vector3};
use twinmorph_geom::vec::{add, dot, scale, sub};

pub use nonrigid::KernelSolve;

/// Transformation model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// Rotation, isotropic scale and translation (pycpd `RigidRegistration`, scale estimated).
    Rigid,
    /// General affine map (pycpd `AffineRegistration`).
    Affine,
    /// Coherent displacement field T(Y) = Y + G·W (pycpd `DeformableRegistration`).
    NonRigid,
}

/// Coordinate normalisation before registration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Normalisation {
    /// None, as pycpd: β, σ² and tolerance are in data units.
    None,
    /// Both sets translated by the target centroid and divided by the target RMS radius.
    Target,
}

/// CPD parameters. Defaults: pycpd's (w = 0, β = 2, λ = 2, tol = 1e-3, 100 iterations) with
/// [`Normalisation::Target`], so β = 2 means twice the target RMS radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpdParams {
    /// Outlier weight of the uniform component, in [0, 1).
    pub w: f64,
    /// Kernel width β (in normalised units unless `normalisation` is `None`).
    pub beta: f64,
    /// Regularisation λ (pycpd's `alpha`).
    pub lambda: f64,
    /// Stopping tolerance: |Δq| (rigid/affine objective) or |Δσ²| (non-rigid), as pycpd.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Initial σ² (normalised units); `None` = Σ‖x−y‖²/(DMN) as pycpd.
    pub sigma2: Option<f64>,
    pub normalisation: Normalisation,
    /// How the non-rigid M-step is solved.
    pub kernel: KernelSolve,
}

impl Default for CpdParams {
    fn default() -> Self {
        CpdParams {
            w: 0.0,
            beta: 2.0,
            lambda: 2.0,
            tolerance: 1e-3,
            max_iterations: 100,
            sigma2: None,
            normalisation: Normalisation::Target,
            kernel: KernelSolve::Auto,
        }
    }
}

impl CpdParams {
    fn validate(&self) -> Result<(), RegError> {
        let bad = |name, value, why| Err(RegError::InvalidParameter { name, value, why });
        if !(self.w >= 0.0 && self.w < 1.0) {
            return bad("w", self.w, "outlier weight must be in [0, 1)");
        }
        if !(self.beta > 0.0 && self.beta.is_finite()) {
            return bad("beta", self.beta, "kernel width must be positive");
        }
        if !(self.lambda > 0.0 && self.lambda.is_finite()) {
            return bad("lambda", self.lambda, "regularisation must be positive");
        }
        if !(self.tolerance >= 0.0) {
            return bad("tolerance", self.tolerance, "tolerance must be >= 0");
        }
        if let Some(s) = self.sigma2 {
            if !(s > 0.0 && s.is_finite()) {
                return bad("sigma2", s, "initial variance must be positive");
            }
        }
        Ok(())
    }
}

/// Affine map of coordinates into the registration frame: p' = (p − centre)/scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normaliser {
    pub centre: [f64; 3],
    pub scale: f64,
}

impl Normaliser {
    /// The map `cpd` uses for this target.
    pub fn new(kind: Normalisation, target: &[[f64; 3]]) -> Self {
        match kind {
            Normalisation::None => Normaliser { centre: [0.0; 3], scale: 1.0 },
            Normalisation::Target => {
                let c = mean(target);
                let r2 = target.iter().map(|p| dot(sub(*p, c), sub(*p, c))).sum::<f64>() / target.len() as f64;
                Normaliser { centre: c, scale: r2.sqrt() }
            }
        }
    }
    pub fn forward(&self, p: [f64; 3]) -> [f64; 3] {
        scale(sub(p, self.centre), 1.0 / self.scale)
    }
    pub fn inverse(&self, p: [f64; 3]) -> [f64; 3] {
        add(scale(p, self.scale), self.centre)
    }
}

/// The estimated transformation, applicable to any point in data units.
#[derive(Debug, Clone)]
pub enum Transform {
    /// x = s·R·y + t (data units).
    Similarity { s: f64, r: Matrix3<f64>, t: Vector3<f64> },
    /// x = B·y + t (data units).
    Affine { b: Matrix3<f64>, t: Vector3<f64> },
    /// x = y + Σⱼ G(y, yⱼ)·wⱼ in the normalised frame of `norm` (`y_src`, `w`, `beta` normalised).
    NonRigid { norm: Normaliser, y_src: Vec<[f64; 3]>, w: Vec<[f64; 3]>, beta: f64 },
}

impl Transform {
    /// Applies the transformation to arbitrary points (e.g. a dense re-sampling of the source).
    pub fn apply(&self, pts: &[[f64; 3]]) -> Vec<[f64; 3]> {
        match self {
            Transform::Similarity { s, r, t } => pts.iter().map(|p| affine_apply(&(r * *s), t, *p)).collect(),
            Transform::Affine { b, t } => pts.iter().map(|p| affine_apply(b, t, *p)).collect(),
            Transform::NonRigid { norm, y_src, w, beta } => {
                let zn: Vec<[f64; 3]> = pts.iter().map(|p| norm.forward(*p)).collect();
                let moved = nonrigid::kernel_apply(&zn, y_src, w, *beta);
                moved.into_iter().map(|p| norm.inverse(p)).collect()
            }
        }
    }
}

fn affine_apply(b: &Matrix3<f64>, t: &Vector3<f64>, p: [f64; 3]) -> [f64; 3] {
    let v = b * Vector3::new(p[0], p[1], p[2]) + t;
    [v[0], v[1], v[2]]
}

/// Result of one CPD run.
#[derive(Debug, Clone)]
pub struct CpdOutput {
    /// Registered source points T(Y), data units.
    pub points: Vec<[f64; 3]>,
    pub iterations: usize,
    /// Final σ² in the registration frame, and in data units².
    pub sigma2: f64,
    pub sigma2_data: f64,
    pub transform: Transform,
    pub normaliser: Normaliser,
}

/// Registers `source` (Y, M points) onto `target` (X, N points).
pub fn cpd(model: Model, source: &[[f64; 3]], target: &[[f64; 3]], p: &CpdParams) -> Result<CpdOutput, RegError> {
    p.validate()?;
    validate_points(source, Side::Fe, 3)?;
    validate_points(target, Side::Scan, 3)?;
    let norm = Normaliser::new(p.normalisation, target);
    if !(norm.scale > 0.0 && norm.scale.is_finite()) {
        return Err(RegError::Numerical { stage: "normalisation", why: format!("target RMS radius {}", norm.scale) });
    }
    let x: Vec<[f64; 3]> = target.iter().map(|q| norm.forward(*q)).collect();
    let y: Vec<[f64; 3]> = source.iter().map(|q| norm.forward(*q)).collect();
    let sigma2 = p.sigma2.unwrap_or_else(|| estep::initial_sigma2(&x, &y));
    let run = match model {
        Model::Rigid => rigid::run(&x, &y, sigma2, p, false)?,
        Model::Affine => rigid::run(&x, &y, sigma2, p, true)?,
        Model::NonRigid => nonrigid::run(&x, &y, sigma2, p)?,
    };
    if run.ty.iter().flatten().any(|v| !v.is_finite()) || !run.sigma2.is_finite() {
        return Err(RegError::Numerical { stage: "cpd", why: "non-finite registered points".into() });
    }
    let transform = match run.frame {
        rigid::Frame::Linear { b, t } => {
            // normalised x' = B y' + t'  →  data x = B (y − c) + k t' + c
            let c = Vector3::new(norm.centre[0], norm.centre[1], norm.centre[2]);
            let t_data = t * norm.scale + c - b * c;
            if model == Model::Rigid {
                let s = b.determinant().cbrt();
                Transform::Similarity { s, r: b / s, t: t_data }
            } else {
                Transform::Affine { b, t: t_data }
            }
        }
        rigid::Frame::Kernel { w } => Transform::NonRigid { norm, y_src: y.clone(), w, beta: p.beta },
    };
    Ok(CpdOutput {
        points: run.ty.iter().map(|q| norm.inverse(*q)).collect(),
        iterations: run.iterations,
        sigma2: run.sigma2,
        sigma2_data: run.sigma2 * norm.scale * norm.scale,
        transform,
        normaliser: norm,
    })
}

/// Outcome of a CPD loop in the registration frame.
pub(crate) struct Run {
    pub ty: Vec<[f64; 3]>,
    pub iterations: usize,
    pub sigma2: f64,
    pub frame: rigid::Frame,
}
