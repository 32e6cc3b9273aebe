//! The morph loop's pure core (Algorithm 1 of the paper): parameters, the problem and its setup,
//! the per-iteration step, the reports. Slices in, values out: no files, processes or clocks.

pub mod alignment;
pub mod boundary;
pub mod compare;
pub mod fill;
pub mod mesh_info;
pub mod params;
pub mod perimeters;
pub mod presets;
pub mod problem;
pub mod quality;
pub mod report;
pub mod restraint;
pub mod scan_to_model;
pub mod setup;
pub mod sheets;
pub mod step;
pub mod two_sided;

pub use params::MorphParams;
pub use problem::{Matches, Problem, ScanOutline, MIN_COVERED_FRACTION};
pub use report::MorphReport;
pub use step::{CoverageError, IterationView, Morph, MorphState};
