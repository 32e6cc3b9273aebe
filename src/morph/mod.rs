//! The morph loop's shell around the pure core in `twinmorph-morph`: the driver that calls the
//! solver, checkpoints, progress and cancellation. The core's modules are re-exported here.

pub mod checkpoint;
pub mod driver;

pub use driver::{run, set_up, MorphError, MorphOutcome, RunOptions};
pub use twinmorph_morph::{
    boundary, mesh_info, params, perimeters, presets, problem, quality, report, restraint, scan_to_model, setup, step,
};
pub use twinmorph_morph::{IterationView, MorphParams, MorphReport, Problem};
