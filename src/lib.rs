//! twinmorph: morph the nominal shell FE model of a sheet-metal part onto a 3D scan, after
//! Claus, Hamann & Hagen, "A finite-element based mesh morphing approach for surface meshes".
//!
//! The numerics live in small pure crates re-exported here; this crate holds the glue from
//! deck to plain arrays, the morph loop, the reports and the CLI.

pub use twinmorph_deck as deck;
pub use twinmorph_geom as geom;
pub use twinmorph_registration as registration;
pub use twinmorph_solver_api as solver_api;

pub mod atomic;
pub mod batch;
pub mod cases;
pub mod cli;
pub mod fe_model;
pub mod morph;
pub mod outdir;
pub mod outputs;
pub mod report_html;
pub mod solver_choice;
