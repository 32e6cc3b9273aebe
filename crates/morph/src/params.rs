//! Morph parameters (JSON, serde; unknown fields are an error), named as in the paper
//! (§3.4, Tables 1–2): ε, search distance, normal angle, classes (a)–(c) with every-n-th
//! coarsening, remove rows, relaxing stages; plus twinmorph's own additions, each documented.

use serde::{Deserialize, Serialize};

/// The initial stage's search distance (mm), which is also the coverage distance of the
/// morph's statistics and of `twinmorph compare`.
pub const DEFAULT_SEARCH_DISTANCE: f64 = 10.0;

/// Weight function applied to a matched normal distance b (Algorithm 1 line 7/21):
/// the prescribed value is `w(|b|) · b`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WeightFunction {
    /// The paper's shape (Fig. 7): w(x) = 0.5 + 0.5 / (1 + (x/s)²) — 1 for small distances,
    /// tending to 0.5 (never 0) for large ones. `scale` s in mm; `null` = the model's median
    /// element edge length ("scaled according to element size"), but not below `min_scale`.
    Paper {
        scale: Option<f64>,
        /// Floor (mm) of the element-size scale, so that a refined mesh takes the steps of a
        /// standard one: the damped distances are the smooth part of the field, which strains
        /// fine elements no more than coarse ones (README, "Weight function"). `null`: none.
        #[serde(default)]
        min_scale: Option<f64>,
    },
    /// w(x) = factor.
    Constant { factor: f64 },
    /// Piecewise-linear w over |b| in mm: `[[d0, w0], [d1, w1], …]`, d increasing; constant
    /// beyond the ends.
    Table { points: Vec<[f64; 2]> },
}

/// The default weight's floor of its element-size scale (mm): a standard sheet-metal
/// element. At the 5 mm generated parts the default is the paper's function unchanged.
pub const MIN_WEIGHT_SCALE: f64 = 5.0;

impl Default for WeightFunction {
    fn default() -> Self {
        WeightFunction::Paper { scale: None, min_scale: Some(MIN_WEIGHT_SCALE) }
    }
}

impl WeightFunction {
    /// The weight for a distance magnitude `x` (mm); `element_size` resolves `scale: null`.
    pub fn weight(&self, x: f64, element_size: f64) -> f64 {
        let x = x.abs();
        match self {
            WeightFunction::Paper { scale, min_scale } => {
                let s = scale.unwrap_or(element_size.max(min_scale.unwrap_or(0.0))).max(1e-12);
                0.5 + 0.5 / (1.0 + (x / s) * (x / s))
            }
            WeightFunction::Constant { factor } => *factor,
            WeightFunction::Table { points } => {
                if points.is_empty() {
                    return 1.0;
                }
                if x <= points[0][0] {
                    return points[0][1];
                }
                for w in points.windows(2) {
                    if x <= w[1][0] {
                        let t = (x - w[0][0]) / (w[1][0] - w[0][0]).max(1e-300);
                        return w[0][1] + t * (w[1][1] - w[0][1]);
                    }
                }
                points[points.len() - 1][1]
            }
        }
    }
}

/// How every n-th node of a class is chosen (§3.3 "Coarsening matched distances").
///
/// The default is `Literal`: on the generated parts it measured better (RMS after two
/// iterations 0.0106 vs 0.0171 mm on the bead panel, 0.026 vs 0.062 on the hat rail, 0.0013
/// vs 0.0017 on the bracket; `tests/morph_cases.rs`), because the even spacing below places
/// fewer BCs (~1/1.8n of the class instead of 1/n).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Coarsening {
    /// The paper, literally: every n-th node of the class list in node order.
    #[default]
    Literal,
    /// Spatially even: greedy selection (largest |b| first) keeping accepted nodes at least
    /// 0.95·√n·h apart (h = local element size), i.e. the same density 1/n on a regular
    /// mesh but without stripes or clusters from the node numbering.
    Even,
}

/// One distance class: nodes with |b| in (lower, upper] get a BC on every n-th node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassParams {
    /// Upper bound of |b| in mm (`null` = up to the search distance; class (c)).
    pub upper: Option<f64>,
    /// Every n-th node (n ≥ 1).
    pub n: usize,
}

/// The values a relaxing stage may change; all fields of the first stage are required.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageValues {
    /// Search distance (mm): matches farther than this are not used (§3.4).
    pub search_distance: f64,
    /// Normal angle (degrees): max angle between the node normal and the matched scan
    /// normal, compared as lines (scan orientation is arbitrary).
    pub normal_angle: f64,
    /// Element rows next to FE perimeters without normal BCs (§3.3 "remove rows").
    pub remove_rows: usize,
    /// Element rows next to the outline of the scan's coverage without normal BCs (§3.3
    /// edge cases: incomplete measurements). twinmorph's default is 0: the coverage rule already
    /// leaves out the nodes beside the outline, and removed rows widen the band that the FE
    /// solution alone must fill (generated panel cropped by 2 element sizes all round: RMS
    /// against the clean scan 0.14 mm with 2 rows, 0.041 mm with none).
    pub outline_rows: usize,
    /// Class (a): |b| ≤ upper — "already inside the target range".
    pub class_a: ClassParams,
    /// Class (b): upper(a) < |b| ≤ upper(b) — the deformation zone.
    pub class_b: ClassParams,
    /// Class (c): |b| > upper(b), below the search distance.
    pub class_c: ClassParams,
    /// The paper sets class (a) values to zero ("kept in position"). `false` prescribes
    /// their (small) weighted distance instead, so the mesh keeps converging below the
    /// class-(a) bound (twinmorph's default).
    pub hold_class_a: bool,
    pub coarsening: Coarsening,
    pub weight: WeightFunction,
    /// The two-sided fit: nodes where the facets turn (bends, fillets) also slide along the
    /// surface so that the scan's points lie on the facets ([`crate::two_sided`]).
    #[serde(default)]
    pub two_sided: bool,
    /// The fitted fill: uncovered measured nodes near the covered ones are held to the offsets
    /// that a smooth field fitted to the covered nodes predicts ([`crate::fill`]); the others
    /// are filled by the FE solution alone.
    #[serde(default)]
    pub fitted_fill: bool,
}

/// When a relaxing stage takes over (§3.4 "Relaxing parameters"). Checked after each
/// iteration on that iteration's result; once met, a stage stays in force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Condition {
    /// Max node-to-scan distance (covered measured nodes) below x mm.
    MaxDistanceBelow(f64),
    /// RMS below x mm.
    RmsBelow(f64),
    /// From iteration k on (1-based: k = 4 means the 4th iteration uses the stage).
    IterationAtLeast(usize),
    /// When the perimeter nodes have reached their registered targets (within 0.05 mm or
    /// 10 % of the largest initial perimeter displacement, whichever is larger).
    PerimetersReached,
}

/// A relaxing stage: a condition and the values it changes (others stay as they were).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    pub when: Condition,
    #[serde(default)]
    pub search_distance: Option<f64>,
    #[serde(default)]
    pub normal_angle: Option<f64>,
    #[serde(default)]
    pub remove_rows: Option<usize>,
    #[serde(default)]
    pub outline_rows: Option<usize>,
    #[serde(default)]
    pub class_a: Option<ClassParams>,
    #[serde(default)]
    pub class_b: Option<ClassParams>,
    #[serde(default)]
    pub class_c: Option<ClassParams>,
    #[serde(default)]
    pub hold_class_a: Option<bool>,
    #[serde(default)]
    pub coarsening: Option<Coarsening>,
    #[serde(default)]
    pub weight: Option<WeightFunction>,
    #[serde(default)]
    pub two_sided: Option<bool>,
    #[serde(default)]
    pub fitted_fill: Option<bool>,
}

impl Stage {
    pub fn apply(&self, v: &mut StageValues) {
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(x) = &self.$f { v.$f = x.clone(); } )* };
        }
        set!(
            search_distance,
            normal_angle,
            remove_rows,
            outline_rows,
            class_a,
            class_b,
            class_c,
            hold_class_a,
            coarsening,
            weight,
            two_sided,
            fitted_fill
        );
    }
}

/// Perimeter matching and registration (Algorithm 1 lines 10–12, §3.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerimeterParams {
    pub enabled: bool,
    /// Max |l_scan / l_fe − 1| of characteristic lengths for a match.
    pub length_tolerance: f64,
    /// Max centre-of-mass distance for a match, as a fraction of the part size (bounding-box
    /// diagonal of the FE perimeters).
    pub centroid_tolerance: f64,
    /// A shorter scan perimeter (partial scan) is matched only if it covers at least this
    /// fraction of its FE partner.
    pub min_coverage: f64,
    /// CPD outlier weight w (0 ≤ w < 1).
    pub cpd_w: f64,
    /// CPD β of the non-rigid stage, in units of the target perimeter's RMS radius (the
    /// point sets are normalised), and λ.
    pub cpd_beta: f64,
    pub cpd_lambda: f64,
    pub cpd_max_iterations: usize,
    /// Apply the weight function to the perimeter displacement vectors (Algorithm 1 line 12);
    /// `false` moves perimeters to their targets in the first iteration.
    pub weighted: bool,
    /// Large lateral shifts (paper Fig. A.20): while the perimeters still have to move more
    /// than one element size and more than twice the median node-to-scan distance, an
    /// iteration prescribes the perimeters only (interior matches would be wrong then).
    #[serde(default = "yes")]
    pub perimeters_first: bool,
}

fn yes() -> bool {
    true
}

impl Default for PerimeterParams {
    fn default() -> Self {
        PerimeterParams {
            enabled: true,
            length_tolerance: 0.15,
            centroid_tolerance: 0.05,
            min_coverage: 0.8,
            cpd_w: 0.1,
            cpd_beta: 1.5,
            cpd_lambda: 2.0,
            cpd_max_iterations: 150,
            weighted: true,
            perimeters_first: true,
        }
    }
}

/// Beyond the paper: redo an iteration with damped boundary values when it creates new
/// Table-4 failures or inverts an element.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualityGuard {
    pub enabled: bool,
    /// Factor applied to all prescribed values on each retry.
    pub damping: f64,
    pub max_retries: usize,
}

impl Default for QualityGuard {
    fn default() -> Self {
        QualityGuard { enabled: true, damping: 0.5, max_retries: 3 }
    }
}

/// All parameters of a morph. A parameter file may give only some top-level fields; the
/// others take the default's values (decks/params/default.json).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MorphParams {
    /// ε (mm): stop when the RMS (Eq. 1) over covered measured nodes is below it.
    pub epsilon: f64,
    pub max_iterations: usize,
    /// Stop when the RMS improved by less than this fraction for `patience` iterations
    /// (the best iteration is kept).
    pub min_improvement: f64,
    pub patience: usize,
    /// Element sets facing the scan (empty = every shell element).
    pub measured_sets: Vec<String>,
    pub initial: StageValues,
    pub relax: Vec<Stage>,
    pub perimeters: PerimeterParams,
    pub quality_guard: QualityGuard,
}

impl Default for MorphParams {
    /// Table 1 "Part 2" (the paper's standard set) with twinmorph's refinements: class (a)
    /// not held at zero, a late stage with dense BCs (RMS < 0.1 mm), no removed outline rows.
    fn default() -> Self {
        MorphParams {
            epsilon: 0.002,
            max_iterations: 9,
            min_improvement: 0.02,
            patience: 2,
            measured_sets: vec![],
            initial: StageValues {
                search_distance: DEFAULT_SEARCH_DISTANCE,
                normal_angle: 30.0,
                remove_rows: 2,
                outline_rows: 0,
                class_a: ClassParams { upper: Some(0.05), n: 3 },
                class_b: ClassParams { upper: Some(1.0), n: 2 },
                class_c: ClassParams { upper: None, n: 2 },
                hold_class_a: false,
                coarsening: Coarsening::Literal,
                weight: WeightFunction::default(),
                two_sided: false,
                fitted_fill: false,
            },
            relax: vec![
                Stage {
                    when: Condition::MaxDistanceBelow(2.0),
                    remove_rows: Some(0),
                    normal_angle: Some(40.0),
                    ..Stage::empty(Condition::MaxDistanceBelow(2.0))
                },
                Stage {
                    when: Condition::RmsBelow(0.1),
                    class_a: Some(ClassParams { upper: Some(0.05), n: 1 }),
                    class_b: Some(ClassParams { upper: Some(1.0), n: 1 }),
                    two_sided: Some(true),
                    fitted_fill: Some(true),
                    ..Stage::empty(Condition::RmsBelow(0.1))
                },
            ],
            perimeters: PerimeterParams::default(),
            quality_guard: QualityGuard::default(),
        }
    }
}

impl Stage {
    pub fn empty(when: Condition) -> Stage {
        Stage {
            when,
            search_distance: None,
            normal_angle: None,
            remove_rows: None,
            outline_rows: None,
            class_a: None,
            class_b: None,
            class_c: None,
            hold_class_a: None,
            coarsening: None,
            weight: None,
            two_sided: None,
            fitted_fill: None,
        }
    }
}

/// A parameter value that is out of range, with its JSON path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter {path}: {message}")]
pub struct ParamError {
    pub path: String,
    pub message: String,
}

impl MorphParams {
    /// Parse JSON (unknown fields are an error) and validate ranges.
    pub fn from_json(text: &str) -> Result<MorphParams, String> {
        let p = MorphParams::parse_json(text)?;
        p.validate().map_err(|e| e.to_string())?;
        Ok(p)
    }

    /// Parse a JSON object without validating ranges, so that command-line flags can still
    /// replace a value before [`MorphParams::validate`] runs.
    pub fn parse_json(text: &str) -> Result<MorphParams, String> {
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if !value.is_object() {
            return Err(format!("a parameter file is a JSON object ({{\"epsilon\": 0.01, …}}), not {}", json_kind(&value)));
        }
        serde_json::from_value(value).map_err(|e| e.to_string())
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        let err = |path: &str, message: String| Err(ParamError { path: path.into(), message });
        if !(self.epsilon.is_finite() && self.epsilon >= 0.0) {
            return err("epsilon", format!("must be ≥ 0 mm, got {}", self.epsilon));
        }
        if self.max_iterations == 0 || self.max_iterations > 1000 {
            return err("max_iterations", format!("must be 1..=1000, got {}", self.max_iterations));
        }
        if !(0.0..1.0).contains(&self.min_improvement) {
            return err("min_improvement", format!("must be in [0, 1), got {}", self.min_improvement));
        }
        if self.patience == 0 {
            return err("patience", "must be ≥ 1".into());
        }
        for (i, s) in self.relax.iter().enumerate() {
            if let Condition::MaxDistanceBelow(x) | Condition::RmsBelow(x) = s.when {
                if !(x.is_finite() && x > 0.0) {
                    return err(&format!("relax[{i}].when"), format!("distance must be > 0 mm, got {x}"));
                }
            }
        }
        validate_stage("initial", &self.initial)?;
        let mut v = self.initial.clone();
        for (i, s) in self.relax.iter().enumerate() {
            s.apply(&mut v);
            validate_stage(&format!("relax[{i}]"), &v)?;
        }
        let p = &self.perimeters;
        if !(0.0..1.0).contains(&p.cpd_w) {
            return err("perimeters.cpd_w", format!("must be in [0, 1), got {}", p.cpd_w));
        }
        if !(positive(p.cpd_beta) && positive(p.cpd_lambda)) {
            return err("perimeters.cpd_beta", "β and λ must be finite and > 0".into());
        }
        if !(positive(p.length_tolerance) && positive(p.centroid_tolerance) && (0.0..=1.0).contains(&p.min_coverage)) {
            return err("perimeters.length_tolerance", "tolerances must be finite and > 0, min_coverage in [0, 1]".into());
        }
        if p.cpd_max_iterations == 0 || p.cpd_max_iterations > 100_000 {
            return err("perimeters.cpd_max_iterations", format!("must be 1..=100000, got {}", p.cpd_max_iterations));
        }
        let q = &self.quality_guard;
        if !(q.damping > 0.0 && q.damping < 1.0) {
            return err("quality_guard.damping", format!("must be in (0, 1), got {}", q.damping));
        }
        if q.max_retries > 20 {
            return err("quality_guard.max_retries", format!("must be at most 20, got {}", q.max_retries));
        }
        Ok(())
    }
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn json_kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

fn validate_stage(path: &str, v: &StageValues) -> Result<(), ParamError> {
    let err = |f: &str, message: String| Err(ParamError { path: format!("{path}.{f}"), message });
    if !(v.search_distance.is_finite() && v.search_distance > 0.0) {
        return err("search_distance", format!("must be > 0 mm, got {}", v.search_distance));
    }
    if !(v.normal_angle > 0.0 && v.normal_angle <= 180.0) {
        return err("normal_angle", format!("must be in (0°, 180°], got {}", v.normal_angle));
    }
    for (name, c) in [("class_a", v.class_a), ("class_b", v.class_b), ("class_c", v.class_c)] {
        if c.n == 0 {
            return err(name, "n must be ≥ 1 (every n-th node)".into());
        }
        if let Some(u) = c.upper {
            if !(u.is_finite() && u >= 0.0) {
                return err(name, format!("upper must be ≥ 0 mm, got {u}"));
            }
        }
    }
    let (a, b) = (v.class_a.upper.unwrap_or(0.0), v.class_b.upper.unwrap_or(f64::INFINITY));
    if a > b {
        return err("class_b", format!("upper ({b}) must not be below class_a's ({a})"));
    }
    if let WeightFunction::Table { points } = &v.weight {
        let finite = points.iter().all(|p| p[0].is_finite() && positive(p[1]));
        if points.windows(2).any(|w| w[1][0] <= w[0][0]) || !finite {
            return err("weight", "table distances must increase and weights be finite and > 0".into());
        }
    }
    if let WeightFunction::Paper { scale, min_scale } = v.weight {
        if let Some(s) = scale.filter(|&s| !positive(s)) {
            return err("weight.scale", format!("must be > 0 mm (or null for the element size), got {s}"));
        }
        if let Some(s) = min_scale.filter(|&s| !(s.is_finite() && s >= 0.0)) {
            return err("weight.min_scale", format!("must be ≥ 0 mm (or null for none), got {s}"));
        }
    }
    if let WeightFunction::Constant { factor } = v.weight {
        if !(factor > 0.0 && factor <= 2.0) {
            return err("weight", format!("constant factor must be in (0, 2], got {factor}"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_parameter_file_overlays_the_default() {
        let p = MorphParams::from_json(r#"{"epsilon": 0.01, "max_iterations": 4}"#).unwrap();
        assert_eq!(p, MorphParams { epsilon: 0.01, max_iterations: 4, ..MorphParams::default() });
        assert!(MorphParams::from_json(r#"{"epsilonn": 0.01}"#).unwrap_err().contains("epsilonn"));
    }

    #[test]
    fn paper_weight_shape() {
        let w = WeightFunction::default();
        assert!((w.weight(0.0, 5.0) - 1.0).abs() < 1e-12);
        assert!((w.weight(1e6, 5.0) - 0.5).abs() < 1e-6);
        assert!((w.weight(5.0, 5.0) - 0.75).abs() < 1e-12);
        // below the floor the scale is the floor: a 0.26 mm mesh damps 1 mm as a 5 mm one does
        assert_eq!(w.weight(1.0, 0.26), w.weight(1.0, MIN_WEIGHT_SCALE));
        assert!((w.weight(10.0, 10.0) - 0.75).abs() < 1e-12, "above the floor it follows the element size");
        let literal = WeightFunction::Paper { scale: None, min_scale: None };
        assert!((literal.weight(0.26, 0.26) - 0.75).abs() < 1e-12);
        let t = WeightFunction::Table { points: vec![[0.0, 1.0], [2.0, 0.5]] };
        assert!((t.weight(1.0, 1.0) - 0.75).abs() < 1e-12);
        assert_eq!(t.weight(9.0, 1.0), 0.5);
    }

    #[test]
    fn default_round_trips_and_validates() {
        let p = MorphParams::default();
        let s = serde_json::to_string_pretty(&p).unwrap();
        assert_eq!(MorphParams::from_json(&s).unwrap(), p);
    }

    #[test]
    fn rejects_unknown_fields_and_out_of_range() {
        let mut v: serde_json::Value = serde_json::to_value(MorphParams::default()).unwrap();
        v["bogus"] = 1.into();
        assert!(MorphParams::from_json(&v.to_string()).unwrap_err().contains("bogus"));
        let mut p = MorphParams::default();
        p.initial.class_b.n = 0;
        assert!(p.validate().unwrap_err().path.contains("class_b"));
        let mut p = MorphParams::default();
        p.initial.normal_angle = 200.0;
        assert!(p.validate().unwrap_err().path.contains("normal_angle"));
        let mut p = MorphParams::default();
        p.initial.search_distance = -1.0;
        assert!(p.validate().is_err());
    }

    #[test]
    fn numbers_read_exactly_and_survive_a_round_trip() {
        // From the fuzzer: without serde_json's exact float parsing, a long decimal was read
        // one unit in the last place off, and written back differently.
        let long = "10.44444444426666666666666666666666666666666666666666666666666666666600000000000044444444444444444444440";
        let mut v: serde_json::Value = serde_json::to_value(MorphParams::default()).unwrap();
        v["initial"]["normal_angle"] = serde_json::from_str(long).unwrap();
        let p = MorphParams::parse_json(&v.to_string()).unwrap();
        assert_eq!(p.initial.normal_angle, long.parse::<f64>().unwrap());
        let again = MorphParams::parse_json(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(again, p);
    }

    #[test]
    fn refuses_non_objects_and_negative_scales() {
        for text in ["[]", "null", "3", "\"x\""] {
            assert!(MorphParams::parse_json(text).unwrap_err().contains("JSON object"), "{text}");
        }
        let e = MorphParams::from_json(r#"{"min_improvement": -0.5}"#).unwrap_err();
        assert!(e.contains("min_improvement"), "{e}");
        let mut v = serde_json::to_value(MorphParams::default()).unwrap();
        v["initial"]["weight"] = serde_json::json!({"kind": "paper", "scale": -1.0});
        let e = MorphParams::from_json(&v.to_string()).unwrap_err();
        assert!(e.contains("weight.scale"), "{e}");
        v["initial"]["weight"] = serde_json::json!({"kind": "paper", "scale": null, "min_scale": -5.0});
        let e = MorphParams::from_json(&v.to_string()).unwrap_err();
        assert!(e.contains("weight.min_scale"), "{e}");
        // a file written before the floor existed reads as the literal function
        v["initial"]["weight"] = serde_json::json!({"kind": "paper", "scale": null});
        let p = MorphParams::from_json(&v.to_string()).unwrap();
        assert_eq!(p.initial.weight, WeightFunction::Paper { scale: None, min_scale: None });
    }

    #[test]
    fn an_invalid_file_value_can_be_overridden_before_validation() {
        let mut p = MorphParams::parse_json(r#"{"max_iterations": 0}"#).unwrap();
        assert!(p.validate().is_err());
        p.max_iterations = 5;
        p.validate().unwrap();
    }
}
