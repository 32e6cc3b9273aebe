//! Registration of one matched perimeter pair (pre-alignment, non-rigid CPD, slip fix) and of all
//! matched pairs of a part; per-node displacement vectors for the morph loop (Algorithm 1 l. 11–12).

use crate::cpd::{cpd, CpdParams, Model, Normaliser, Transform};
use crate::error::{RegError, Side};
use crate::matching::{match_perimeters, MatchParams, MatchReport, Pair};
use crate::polyline::{validate_points, validate_scan_curve, Polyline};
use crate::slip::{max_element_length_change, reparametrise, SlipParams};
use rayon::prelude::*;
use twinmorph_geom::vec::sub;

/// Global alignment run before the non-rigid stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PreAlign {
    None,
    Rigid,
    Affine,
    RigidThenAffine,
}

/// Parameters of [`register_perimeter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegParams {
    pub pre_align: PreAlign,
    /// CPD parameters of the rigid/affine stages.
    pub pre: CpdParams,
    /// CPD parameters of the non-rigid stage (β in units of the target RMS radius by default).
    pub nonrigid: CpdParams,
    /// Spacing of the arc-length re-sampling of the scan perimeter; `None` = median FE element / 4.
    pub target_spacing: Option<f64>,
    /// Bounds on the number of target points: at least `4·M`, at most this.
    pub max_target_points: usize,
    /// The rigid/affine stages (few parameters) run on evenly strided subsets of at most this
    /// many source / target points; their transform is then applied to all nodes.
    pub pre_max_points: (usize, usize),
    /// The non-rigid stage registers the FE polyline subdivided into this many points per
    /// element (paper §3.3: "additional nodes on the perimeter edges … could be interpolated").
    /// With the bare nodes σ cannot drop below ≈ element length/√12 and CPD pulls corner nodes
    /// inward by about σ/2. Measured (tests/part_perimeters.rs), node error RMS for 1/2/3/4 sub-points:
    /// sharp rectangle 0.20/0.15/0.04/0.07 mm, rounded outline 0.21/0.19/0.22/0.27 mm; 3 is the default.
    pub source_upsample: usize,
    pub slip: SlipParams,
    /// Start the non-rigid stage at this σ (data units) instead of pycpd's global estimate, and
    /// skip the pre-alignment: used for partial scan perimeters, where a global fit would pull
    /// the whole FE perimeter onto the measured piece. Uncovered nodes then follow the coherent
    /// (smooth) extrapolation of the field.
    pub local_sigma: Option<f64>,
}

impl Default for RegParams {
    fn default() -> Self {
        let base = CpdParams { w: 0.1, tolerance: 1e-6, max_iterations: 100, ..CpdParams::default() };
        RegParams {
            pre_align: PreAlign::RigidThenAffine,
            pre: base,
            nonrigid: CpdParams { beta: 1.5, lambda: 2.0, max_iterations: 150, ..base },
            target_spacing: None,
            max_target_points: 20_000,
            pre_max_points: (400, 4000),
            source_upsample: 3,
            slip: SlipParams::default(),
            local_sigma: None,
        }
    }
}

/// Iteration counts of the stages.
#[derive(Debug, Clone, PartialEq)]
pub struct StageIterations {
    pub pre: Vec<(Model, usize)>,
    pub nonrigid: usize,
}

/// Registered targets of one FE perimeter and the figures of the registration.
#[derive(Debug, Clone)]
pub struct PerimeterRegistration {
    /// Target position of every FE perimeter node (same order).
    pub targets: Vec<[f64; 3]>,
    /// target − current, unweighted.
    pub displacements: Vec<[f64; 3]>,
    pub iterations: StageIterations,
    /// Final σ² of the non-rigid stage, data units².
    pub sigma2: f64,
    /// Distance of each node's target to the scan polyline (large where a partial scan does not
    /// cover the FE perimeter: the morph loop may leave those nodes unconstrained).
    pub scan_distance: Vec<f64>,
    /// RMS and max distance of the targets to the scan polyline.
    pub rms_to_scan: f64,
    pub max_to_scan: f64,
    /// max |ℓ'/ℓ − 1| over the perimeter elements, after the slip fix.
    pub max_element_length_change: f64,
    /// The same for CPD's own node positions (without slip fix), for comparison.
    pub raw_max_element_length_change: f64,
    /// Every FE perimeter node after the rigid pre-step only (same order; the nodes as given
    /// when there is none): the curve with its pose taken out but its size and shape kept.
    pub rigid_aligned: Vec<[f64; 3]>,
    /// Corner anchors used by the slip fix.
    pub anchors: usize,
    pub target_points: usize,
}

impl PerimeterRegistration {
    /// Displacements scaled by `weight(|d|)` (Algorithm 1 line 12: d ← d·f(|d|)).
    pub fn weighted(&self, weight: impl Fn(f64) -> f64) -> Vec<[f64; 3]> {
        self.displacements
            .iter()
            .map(|d| {
                let f = weight(twinmorph_geom::vec::norm(*d));
                d.map(|v| v * f)
            })
            .collect()
    }
    /// Displacements scaled by per-node factors.
    pub fn weighted_by(&self, weights: &[f64]) -> Result<Vec<[f64; 3]>, RegError> {
        if weights.len() != self.displacements.len() {
            return Err(RegError::WeightCount { got: weights.len(), need: self.displacements.len() });
        }
        Ok(self.displacements.iter().zip(weights).map(|(d, w)| d.map(|v| v * w)).collect())
    }
}

/// The polyline with each element split into `k` equal parts (original points kept, in order).
fn subdivide(pl: &Polyline, k: usize) -> Vec<[f64; 3]> {
    let mut v = Vec::with_capacity(pl.points.len() * k);
    for e in 0..pl.n_segments() {
        let (a, b) = pl.segment(e);
        for j in 0..k {
            v.push(twinmorph_geom::vec::lerp(a, b, j as f64 / k as f64));
        }
    }
    if !pl.closed {
        v.push(pl.points[pl.points.len() - 1]);
    }
    v
}

/// At most `max` points taken at an even stride (all of them if there are fewer).
fn strided(v: &[[f64; 3]], max: usize) -> Vec<[f64; 3]> {
    if v.len() <= max.max(3) {
        return v.to_vec();
    }
    let max = max.max(3);
    (0..max).map(|i| v[i * v.len() / max]).collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Registers one FE perimeter (its nodes as they are, not re-sampled) onto its scan perimeter
/// (re-sampled densely by arc length), both open or both closed.
pub fn register_perimeter(
    fe_points: &[[f64; 3]],
    scan_points: &[[f64; 3]],
    closed: bool,
    p: &RegParams,
) -> Result<PerimeterRegistration, RegError> {
    register_polylines(Polyline::new(fe_points, closed), Polyline::new(scan_points, closed), p)
}

/// As [`register_perimeter`], each curve with its own `closed` flag (a partial scan perimeter
/// of a closed FE perimeter is an open chain).
pub fn register_polylines(fe: Polyline, scan: Polyline, p: &RegParams) -> Result<PerimeterRegistration, RegError> {
    let (fe_points, scan_points) = (fe.points, scan.points);
    validate_points(fe_points, Side::Fe, 3)?;
    validate_scan_curve(scan_points)?;
    let spacing = p.target_spacing.unwrap_or_else(|| median(fe.segment_lengths()) / 4.0);
    if !(spacing > 0.0 && spacing.is_finite()) {
        return Err(RegError::InvalidParameter { name: "target_spacing", value: spacing, why: "must be positive" });
    }
    let m = fe_points.len();
    let n_target = ((scan.length() / spacing).ceil() as usize).max(4 * m).min(p.max_target_points.max(4 * m));
    let target = scan.resample(n_target);
    let models: &[Model] = match p.pre_align {
        _ if p.local_sigma.is_some() => &[],
        PreAlign::None => &[],
        PreAlign::Rigid => &[Model::Rigid],
        PreAlign::Affine => &[Model::Affine],
        PreAlign::RigidThenAffine => &[Model::Rigid, Model::Affine],
    };
    let mut cur = fe_points.to_vec();
    let mut stages: Vec<Transform> = Vec::new();
    let mut pre = Vec::new();
    let pre_target = strided(&target, p.pre_max_points.1);
    let mut rigid_aligned = fe_points.to_vec();
    for &model in models {
        let out = cpd(model, &strided(&cur, p.pre_max_points.0), &pre_target, &p.pre)?;
        pre.push((model, out.iterations));
        cur = out.transform.apply(&cur);
        stages.push(out.transform);
        if model == Model::Rigid {
            rigid_aligned.clone_from(&cur);
        }
    }
    let mut nrp = p.nonrigid;
    if let Some(sig) = p.local_sigma {
        if !(sig > 0.0 && sig.is_finite()) {
            return Err(RegError::InvalidParameter { name: "local_sigma", value: sig, why: "must be positive" });
        }
        let k = Normaliser::new(nrp.normalisation, &target).scale;
        nrp.sigma2 = Some((sig / k).powi(2));
    }
    let source = subdivide(&Polyline::new(&cur, fe.closed), p.source_upsample.max(1));
    let nr = cpd(Model::NonRigid, &source, &target, &nrp)?;
    let map = |z: &[[f64; 3]]| -> Vec<[f64; 3]> {
        let mut q = z.to_vec();
        for t in &stages {
            q = t.apply(&q);
        }
        nr.transform.apply(&q)
    };
    // partial scans: nodes farther than local_sigma from the scan are not measured
    let covered: Option<Vec<bool>> = p.local_sigma.map(|sig| scan.distances_to(fe_points).iter().map(|&d| d <= sig).collect());
    let slip = reparametrise(&fe, &map, &p.slip, covered.as_deref());
    let d = scan.distances_to(&slip.positions);
    let rms = (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
    Ok(PerimeterRegistration {
        displacements: slip.positions.iter().zip(fe_points).map(|(t, y)| sub(*t, *y)).collect(),
        max_element_length_change: max_element_length_change(&fe, &slip.positions),
        raw_max_element_length_change: max_element_length_change(&fe, &slip.raw),
        targets: slip.positions,
        iterations: StageIterations { pre, nonrigid: nr.iterations },
        sigma2: nr.sigma2_data,
        rms_to_scan: rms,
        max_to_scan: d.iter().copied().fold(0.0, f64::max),
        rigid_aligned,
        anchors: slip.anchors,
        target_points: n_target,
        scan_distance: d,
    })
}

/// Matching plus registration of every matched pair.
#[derive(Debug)]
pub struct PartRegistration {
    pub matching: MatchReport,
    /// One entry per matched pair; a failing pair does not stop the others.
    pub perimeters: Vec<(Pair, Result<PerimeterRegistration, RegError>)>,
}

/// `match_perimeters` then [`register_polylines`] for each pair; partial pairs are registered
/// locally (`local_sigma` = the matching's coverage distance).
pub fn register_part(fe: &[Polyline], scan: &[Polyline], mp: &MatchParams, rp: &RegParams) -> Result<PartRegistration, RegError> {
    let matching = match_perimeters(fe, scan, mp)?;
    // the pairs are independent: registered in parallel, collected in pair order
    let perimeters = matching
        .pairs
        .par_iter()
        .map(|pair| {
            let mut p = *rp;
            if pair.partial && p.local_sigma.is_none() {
                p.local_sigma = Some(mp.coverage_dist * matching.part_size);
            }
            let r = register_polylines(fe[pair.fe], scan[pair.scan], &p);
            (pair.clone(), r)
        })
        .collect();
    Ok(PartRegistration { matching, perimeters })
}

impl std::fmt::Display for PerimeterRegistration {
    /// The per-perimeter report as one line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pre: Vec<String> = self.iterations.pre.iter().map(|(m, i)| format!("{m:?} {i}")).collect();
        let dmax = self.displacements.iter().map(|d| twinmorph_geom::vec::norm(*d)).fold(0.0, f64::max);
        write!(
            f,
            "{} nodes, |d| ≤ {:.3}; CPD iterations {}{}non-rigid {}; σ² {:.3e}; RMS to scan {:.3} (max {:.3}); element length change {:.2} % (CPD alone {:.2} %); {} anchor(s)",
            self.targets.len(),
            dmax,
            pre.join(", "),
            if pre.is_empty() { "" } else { ", " },
            self.iterations.nonrigid,
            self.sigma2,
            self.rms_to_scan,
            self.max_to_scan,
            100.0 * self.max_element_length_change,
            100.0 * self.raw_max_element_length_change,
            self.anchors
        )
    }
}
