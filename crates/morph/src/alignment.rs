//! Alignment of a morph: the scan's rigid best fit onto the measured surface before the loop,
//! and the 3-2-1 (RPS) move of the result into the reference frame after it.

use crate::setup;
use serde::{Deserialize, Serialize};
use twinmorph_fe::FeModel;
use twinmorph_geom::{BvhIndex, TriMesh};
use twinmorph_registration::rps::{check_rps, rps_fit, RpsError, RpsPoint};
use twinmorph_registration::{best_fit, BestFitError, BestFitParams, FitCandidate, RigidMotion};

/// One candidate pose of the best fit as reported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateReport {
    /// Row-major 4×4, scan frame → model frame.
    pub matrix: [[f64; 4]; 4],
    pub rotation_degrees: f64,
    pub translation_mm: f64,
    pub score: f64,
    pub inlier_share: f64,
}

/// `report.json`'s `alignment`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlignmentReport {
    pub method: String,
    /// Row-major 4×4, scan frame → model frame: the scan was moved by it.
    pub matrix: [[f64; 4]; 4],
    pub rotation_degrees: f64,
    pub rotation_axis: [f64; 3],
    pub translation: [f64; 3],
    /// Distances past this were ignored (mm).
    pub tolerance: f64,
    /// RMS distance of the sampled scan points to the model, as given and after the fit.
    pub rms_before: f64,
    pub rms_after: f64,
    pub inlier_rms: f64,
    pub inlier_share: f64,
    pub iterations: usize,
    /// `search` (the scan as given and 24 principal-axis starts) or `given` (--align-start).
    pub start: String,
    /// Distinct poses the fit ended at, best first.
    pub candidates: Vec<CandidateReport>,
    pub ambiguous: bool,
}

/// The measured shell surface of `model` as triangles over all its nodes.
pub fn measured_surface(model: &FeModel, measured_elements: &[bool]) -> TriMesh {
    let faces = setup::surface(model, measured_elements, 0, &[]).measured_faces(measured_elements);
    TriMesh { vertices: model.coords.clone(), faces: crate::scan_to_model::triangles(&faces) }
}

/// The scan moved into the model's frame by its best fit onto the measured surface, the
/// report, and a warning when another pose scores almost as well.
pub fn align_scan(
    model: &FeModel,
    measured_elements: &[bool],
    scan: &TriMesh,
    tolerance: f64,
    start: Option<RigidMotion>,
) -> Result<(TriMesh, AlignmentReport, Option<String>), BestFitError> {
    let surface = BvhIndex::build(&measured_surface(model, measured_elements));
    let params = BestFitParams { tolerance, ..BestFitParams::default() };
    let fit = best_fit(&surface, &BvhIndex::build(scan), start, &params)?;
    let m = fit.best.motion;
    let moved = TriMesh { vertices: scan.vertices.iter().map(|&p| m.apply(p)).collect(), faces: scan.faces.clone() };
    let report = AlignmentReport {
        method: "bestfit".into(),
        matrix: m.matrix(),
        rotation_degrees: m.angle_degrees(),
        rotation_axis: m.axis(),
        translation: m.translation,
        tolerance,
        rms_before: fit.rms_before,
        rms_after: fit.rms_after,
        inlier_rms: fit.best.inlier_rms,
        inlier_share: fit.best.inlier_share,
        iterations: fit.best.iterations,
        start: if start.is_some() { "given" } else { "search" }.into(),
        candidates: fit.candidates.iter().map(candidate).collect(),
        ambiguous: fit.ambiguous,
    };
    let warning = fit.ambiguous.then(|| {
        let (a, b) = (&fit.candidates[0], &fit.candidates[1]);
        format!(
            "the best fit is ambiguous (the part may be symmetric, or the scan too partial to fix its place): the best pose ({}) and the runner-up ({}) score {:.4} and {:.4}; the best is used. Settle it with --align-start FILE (a 4×4; report.json's alignment.candidates hold both)",
            describe(&a.motion), describe(&b.motion), a.score, b.score
        )
    });
    Ok((moved, report, warning))
}

fn candidate(c: &FitCandidate) -> CandidateReport {
    CandidateReport {
        matrix: c.motion.matrix(),
        rotation_degrees: c.motion.angle_degrees(),
        translation_mm: c.motion.translation_length(),
        score: c.score,
        inlier_share: c.inlier_share,
    }
}

/// "rotated 12.3° about (0.000, 0.000, 1.000), moved by (1.0, 2.0, 3.0) mm".
pub fn describe(m: &RigidMotion) -> String {
    let a = m.axis();
    let t = m.translation;
    format!(
        "rotated {:.3}° about ({:.3}, {:.3}, {:.3}), moved by ({:.3}, {:.3}, {:.3}) mm",
        m.angle_degrees(),
        a[0],
        a[1],
        a[2],
        t[0],
        t[1],
        t[2]
    )
}

/// The note for a morph without alignment whose start looks misaligned.
pub fn misalignment_hint(covered: usize, measured: usize, perimeters_matched: usize, perimeters: usize) -> Option<String> {
    let low = 2 * covered < measured;
    let unmatched = perimeters > 0 && perimeters_matched == 0;
    (low || unmatched).then(|| {
        let why = match (low, unmatched) {
            (true, true) => format!("only {covered} of {measured} measured nodes are covered at the start and no perimeter matches"),
            (true, false) => format!("only {covered} of {measured} measured nodes are covered at the start"),
            _ => "no perimeter matches".to_string(),
        };
        format!("{why}: if the scan is in its own frame, try --align bestfit")
    })
}

/// An RPS file: `{"points": [{"node": 1234, "fix": "z"}, …]}`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RpsFile {
    pub points: Vec<RpsEntry>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RpsEntry {
    pub node: i64,
    pub fix: String,
}

/// The RPS points of `text` against `model`, checked to fix every rigid mode; errors name the
/// point (1-based) and what is wrong.
pub fn rps_points(text: &str, model: &FeModel) -> Result<Vec<RpsPoint>, String> {
    let file: RpsFile = serde_json::from_str(text).map_err(|e| format!("{e}"))?;
    let index: std::collections::HashMap<i64, usize> = model.node_ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    let mut points = Vec::with_capacity(file.points.len());
    for (k, e) in file.points.iter().enumerate() {
        let Some(&node) = index.get(&e.node) else {
            return Err(format!("point {}: node {} is not in the model", k + 1, e.node));
        };
        let mut fix = [false; 3];
        for c in e.fix.chars() {
            let axis = match c.to_ascii_lowercase() {
                'x' => 0,
                'y' => 1,
                'z' => 2,
                _ => return Err(format!("point {}: fix \"{}\" may hold only x, y and z", k + 1, e.fix)),
            };
            if fix[axis] {
                return Err(format!("point {}: fix \"{}\" names {c} twice", k + 1, e.fix));
            }
            fix[axis] = true;
        }
        if !fix.contains(&true) {
            return Err(format!("point {}: fix is empty (give x, y and/or z)", k + 1));
        }
        points.push(RpsPoint { node, id: e.node, fix });
    }
    check_rps(&points, &model.coords).map_err(|e| e.to_string())?;
    Ok(points)
}

/// `report.json`'s `rps`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RpsReport {
    /// Row-major 4×4, model frame → reference frame: the written `morphed.inp` was moved by it.
    pub model_to_reference: [[f64; 4]; 4],
    pub rotation_degrees: f64,
    pub translation: [f64; 3],
    pub points: Vec<RpsResidual>,
    /// Largest |residual| over all fixed components (0 up to rounding in a 3-2-1 system).
    pub max_residual: f64,
}

/// A point's residual (moved − nominal, mm) per fixed component; `null` where free.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RpsResidual {
    pub node: i64,
    pub x: Option<f64>,
    pub y: Option<f64>,
    pub z: Option<f64>,
}

/// The morphed coordinates moved by the RPS fit, and its report.
pub fn rps_move(points: &[RpsPoint], nominal: &[[f64; 3]], morphed: &[[f64; 3]]) -> Result<(Vec<[f64; 3]>, RpsReport), RpsError> {
    let fit = rps_fit(points, nominal, morphed)?;
    let moved = morphed.iter().map(|&p| fit.motion.apply(p)).collect();
    let residuals: Vec<RpsResidual> =
        points.iter().zip(&fit.residuals).map(|(p, r)| RpsResidual { node: p.id, x: r[0], y: r[1], z: r[2] }).collect();
    let max_residual = fit.residuals.iter().flatten().flatten().fold(0.0f64, |a, r| a.max(r.abs()));
    let report = RpsReport {
        model_to_reference: fit.motion.matrix(),
        rotation_degrees: fit.motion.angle_degrees(),
        translation: fit.motion.translation,
        points: residuals,
        max_residual,
    };
    Ok((moved, report))
}
