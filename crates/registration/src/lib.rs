//! Perimeter matching and coherent point drift registration for twinmorph: Algorithm 1 lines
//! 10–12 and §3.3 "Matching perimeters and point set registration" of the paper; and the rigid
//! alignments of §4.3: the scan's best fit ([`best_fit`]) and 3-2-1 ([`rps::rps_fit`]).
//!
//! The crate is pure: perimeters come in as polylines ([`Polyline`]: `&[[f64; 3]]` points in
//! order plus a `closed` flag: the FE perimeter as its node coordinates, the scan perimeter as its
//! vertex loop) and results go out as values. Of the geometry crate it uses the vector module only.
//!
//! # API used by the morph loop
//!
//! ```text
//! match_perimeters(fe: &[Polyline], scan: &[Polyline], &MatchParams) -> Result<MatchReport, RegError>
//! register_perimeter(fe_points: &[[f64;3]], scan_points: &[[f64;3]], closed: bool, &RegParams)
//!     -> Result<PerimeterRegistration, RegError>
//! register_polylines(fe: Polyline, scan: Polyline, &RegParams) -> Result<PerimeterRegistration, RegError>  // own closed flags
//! register_part(fe: &[Polyline], scan: &[Polyline], &MatchParams, &RegParams) -> Result<PartRegistration, RegError>
//! PerimeterRegistration::weighted(&self, weight: impl Fn(f64) -> f64) -> Vec<[f64;3]>   // d·f(|d|), Alg. 1 l. 12
//! PerimeterRegistration::weighted_by(&self, weights: &[f64]) -> Result<Vec<[f64;3]>, RegError>
//! cpd(Model::{Rigid, Affine, NonRigid}, source: &[[f64;3]], target: &[[f64;3]], &CpdParams) -> Result<CpdOutput, RegError>
//! best_fit(model: &BvhIndex, scan: &BvhIndex, start: Option<RigidMotion>, &BestFitParams) -> Result<BestFit, BestFitError>
//! rps::rps_fit(points: &[RpsPoint], nominal: &[[f64;3]], morphed: &[[f64;3]]) -> Result<RpsFit, RpsError>
//! ```
//!
//! A [`PerimeterRegistration`] holds, per FE perimeter node in the given order, the target
//! position and the displacement `target − current` (unweighted; the weight function belongs to
//! the morph loop), and the report figures: CPD iterations per stage, final σ² (mm²), RMS and max
//! distance of the targets to the scan polyline, max element-length change |ℓ'/ℓ − 1| after the
//! slip fix and, for comparison, of CPD's own positions, and the number of slip anchors.
//!
//! # Matching ([`match_perimeters`])
//!
//! Each perimeter gets a characteristic length (arc length after light Taubin smoothing, so the
//! zig-zag of triangulated scan boundaries, +19 % raw length in the test, does not count) and its
//! curve centroid (length-weighted, i.e. the centroid of a dense equidistant re-sampling, so
//! independent of meshing). Tolerances are relative to the
//! part size (bounding-box diagonal of all FE perimeters), so the defaults need no tuning:
//! - a **full** candidate needs centroid distance ≤ `centroid_tol`·size (0.05) **and**
//!   |l_scan/l_fe − 1| ≤ `length_tol` (0.15);
//! - a shorter scan perimeter failing that rule is a **partial** candidate only if ≥ 90 %
//!   of it lies within `coverage_dist`·size (0.02) of the FE curve and it covers at least
//!   `min_coverage` (80 %) of the FE curve; otherwise it is reported ("covers only 51 %") and skipped;
//! - pairs are assigned one-to-one, best (lowest normalised cost) first; full before partial.
//!
//! Nothing is forced: every unmatched perimeter on either side is listed with its nearest
//! candidate and the numbers that failed. Holes in the measurement and noise loops fail both the
//! length and the coverage test ("length ratio 0.091 … only 0 % of the scan curve lies within …").
//!
//! # Coherent point drift ([`cpd()`])
//!
//! Myronenko & Song (2010) with the update rules and stopping tests of **pycpd 2.0.0**, which the
//! tests reproduce to ≤ 1e-9 mm on the same data file (`tests/cpd_pycpd.rs`):
//! - rigid = similarity (scale estimated, as pycpd), affine, non-rigid T(Y) = Y + G·W;
//! - outlier weight `w`, kernel width `beta`, regularisation `lambda` (pycpd's `alpha`);
//! - tolerance on |Δq| (rigid/affine objective) or |Δσ²| (non-rigid), `max_iterations`;
//! - initial σ² = Σ‖x−y‖²/(DMN) in O(M+N).
//!
//! **Normalisation.** pycpd does none: it registers the numbers it is given, so its β is in data
//! units (β = 2 on a part in mm is a 2 mm kernel, almost no coherence). [`Normalisation::Target`]
//! (the default) maps both sets by the target centroid and target RMS radius, the same map for
//! both so that shapes are untouched; `beta`, `sigma2` and `tolerance` are then in units of that
//! radius. Results are returned in data units (`CpdOutput::sigma2_data` in mm²). The pycpd
//! comparison applies the same map by hand before calling pycpd.
//!
//! **Cost.** The E-step is fused: one parallel (rayon) pass over target points computes P1, Pt1
//! and PX with per-thread accumulators; the M×N posterior is never stored (O(threads·M) memory).
//! Its exponential is a branch-free 1-ulp implementation so the loop vectorises. The non-rigid
//! M-step ([`KernelSolve`]) is dense LU (faer above M = 64, where it is already faster than
//! nalgebra) or a low-rank G ≈ QΛQᵀ from randomised subspace iteration (G never stored) with the
//! Woodbury identity, O(M·K²) per iteration; `Auto` switches to K = 60 above M = 1000.
//!
//! `scripts/bench-cpd` compares time and peak memory against pycpd on the same files, one thread
//! each, fixed iteration count. Measured on the shared 2-vCPU box (load 3–4 from other builds,
//! so wall times are inflated; CPU times are the fairer figure):
//!
//! | case | pycpd | Rust, dense G (faer LU) | Rust, low-rank G (K = 40) |
//! |---|---|---|---|
//! | M=500, N=5000, 25 it (median of 3) | 3.63 s wall, 3.56 s CPU, 168 MB | 0.42 s, 0.41 s CPU, 22 MB; Δ 2e-9 mm | 0.38 s, 0.31 s CPU, 4 MB; Δ 1e-5 mm |
//! | M=5000, N=20000, 10 it | 236.9 s wall, 170.7 s CPU, 4.6 GB | 39.0 s, 24.4 s CPU, 786 MB; Δ 4e-9 mm | 9.3 s, 6.7 s CPU, 15 MB; Δ 3e-6 mm |
//!
//! (Δ = max |Rust − pycpd| of the registered points.) Speed-up of the exact dense path: 8.6×
//! wall / 8.7× CPU at M = 500, 6.1× / 7.0× at M = 5000; the low-rank kernel: 25× at M = 5000.
//! An earlier run under heavier load gave 6.2× / 7.4× and 5.7× / 6.7× for the dense path.
//!
//! # Tangential slip ([`slip`])
//!
//! Non-rigid CPD on a curve recovers its shape but lets points slide along it: equal-weight GMM
//! centroids re-distribute to the target's density. [`register_perimeter`] therefore runs rigid,
//! then affine, then non-rigid CPD (source: the FE nodes at their own positions, never
//! re-sampled, plus interpolated edge points, see below; target: the scan re-sampled by arc length
//! at a quarter of the median FE element length), maps a dense sub-sampling of the FE polyline through
//! the composed transform (a smooth image of the FE curve, no chord error), and places the nodes
//! on it by arc length: CPD's correspondence is kept only at corner anchors (turning-weighted
//! centres of regions curving ≥ 3× the mean, ≥ 20° in total), where sliding would change the shape;
//! between anchors the FE spacing is stretched uniformly. Closed curves without corners (holes)
//! keep CPD's mean tangential offset. On the synthetic part of `tests/part_perimeters.rs` this
//! takes the rounded outline's node error from 0.57 to 0.22 mm RMS (max 1.25 → 0.47 mm) and its
//! element-length change from 6.0 % to 1.5 % (the true field's is 1.6 %); a sharp-cornered
//! rectangle ends at 0.04 mm RMS. The rigid/affine stages run on strided subsets (≤ 400 source,
//! ≤ 4000 target points) and their transform is applied to all nodes; the non-rigid stage
//! registers the FE edges sub-divided 3× (`RegParams::source_upsample`; the paper allows
//! "additional nodes on the perimeter edges … interpolated for the registration step"), since
//! with bare nodes σ cannot fall below ≈ element/√12 and CPD pulls corner nodes inward (0.20 mm
//! RMS on the rectangle). `source_upsample = 1` registers the bare nodes. Displacements are
//! always for exactly the FE nodes.
//!
//! **Partial scans.** A partial pair is registered locally: no global pre-alignment (it would
//! pull the whole FE perimeter onto the measured piece) and the non-rigid stage starts from
//! σ = the matching's coverage distance. In the slip fix only corners the scan measures anchor,
//! and each side of the unmeasured gap is carried from its own anchor with the stretch of the
//! measured intervals. Unmeasured nodes follow the smooth extrapolation of the field; their
//! `scan_distance` is large, so the morph loop can leave them free. On an 85 % open-chain scan
//! of the outline, measured nodes are 0.46 mm RMS from the known field.
//!
//! # Errors
//!
//! Bad input is a [`RegError`], never a panic: no perimeters on a side, too few points, NaN/∞
//! (with the point index), duplicate points (both indices), collinear point sets, invalid
//! parameters, singular systems. FE perimeters must be clean (any bad one fails the match); an
//! unusable scan loop is listed in `MatchReport::unmatched` with its error and skipped, since
//! measurements carry junk boundaries. Scan curves may repeat points (pinch vertices): only their
//! arc-length re-sampling is registered.
//!
//! ```
//! use twinmorph_registration::{register_perimeter, RegParams};
//! let fe: Vec<[f64; 3]> = (0..24).map(|i| {
//!     let t = i as f64 / 24.0 * std::f64::consts::TAU;
//!     [15.0 * t.cos(), 15.0 * t.sin(), 0.0]
//! }).collect();
//! let scan: Vec<[f64; 3]> = (0..200).map(|i| {
//!     let t = i as f64 / 200.0 * std::f64::consts::TAU;
//!     [15.5 * t.cos() + 1.0, 15.5 * t.sin(), 0.3]
//! }).collect();
//! let reg = register_perimeter(&fe, &scan, true, &RegParams::default()).unwrap();
//! assert_eq!(reg.displacements.len(), 24);
//! assert!(reg.rms_to_scan < 0.1);
//! let weighted = reg.weighted(|d| 1.0 / (1.0 + 0.1 * d));
//! assert!(weighted[0][0] < reg.displacements[0][0]);
//! ```

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod agreement;
pub mod bestfit;
pub mod corners;
pub mod cpd;
pub mod error;
pub mod matching;
pub mod perimeter;
pub mod polyline;
pub mod rigid;
pub mod rps;
pub mod segment_grid;
pub mod slip;

pub use agreement::{edge_agreement, Agreement};
pub use bestfit::{best_fit, BestFit, BestFitError, BestFitParams, FitCandidate};
pub use corners::{node_corners, pair_corners, pin_corners, sharp_corners, Corner, MIN_CORNER_TURN_DEG};
pub use cpd::{cpd, CpdOutput, CpdParams, KernelSolve, Model, Normalisation, Normaliser, Transform};
pub use error::{RegError, Side};
pub use matching::{match_perimeters, Candidate, MatchParams, MatchReport, Pair, PerimeterStats, Unmatched};
pub use perimeter::{
    register_part, register_perimeter, register_polylines, PartRegistration, PerimeterRegistration, PreAlign, RegParams, StageIterations,
};
pub use polyline::Polyline;
pub use rigid::{kabsch, MatrixError, RigidMotion};
pub use slip::{max_element_length_change, SlipParams};
