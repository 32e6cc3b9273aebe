//! Errors of the built-in solver, each naming the deck entity (element id, node id) at fault,
//! and their mapping onto the solver-API [`SolveError`].

use twinmorph_solver_api::SolveError;

/// The advice appended to a "cannot model this" error that names no other solver.
pub const USE_EXTERNAL: &str = "use `--solver calculix` or `--solver abaqus` for this model";

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuiltinError {
    /// The model uses something the built-in solver does not model.
    #[error("built-in solver cannot model {what}; {USE_EXTERNAL}")]
    Unsupported { what: String },
    /// As `Unsupported`, where ccx cannot run it either: `instead` names the solver that can.
    #[error("built-in solver cannot model {what}; {instead}")]
    UnsupportedElsewhere { what: String, instead: String },
    /// Section, material or geometry data missing or invalid.
    #[error("element {id} ({type_name}): {message}")]
    Element { id: i64, type_name: String, message: String },
    #[error("constraint {what}: {message}")]
    Constraint { what: String, message: String },
    /// A node is prescribed and also eliminated by a constraint.
    #[error("node {node}: {message}")]
    Conflict { node: i64, message: String },
    /// Load case refers to a node that does not exist.
    #[error("load case: {0}")]
    LoadCase(String),
    /// Singular or near-singular stiffness: a part of the model can move without strain.
    #[error("stiffness is singular (mechanism): {description}")]
    Mechanism { description: String, nodes: Vec<i64> },
    #[error("linear algebra failure: {0}")]
    Numeric(String),
}

impl From<BuiltinError> for SolveError {
    fn from(e: BuiltinError) -> SolveError {
        match e {
            BuiltinError::Mechanism { .. } | BuiltinError::Numeric(_) => SolveError::PhysicsCheck(e.to_string()),
            other => SolveError::ModelRefused(other.to_string()),
        }
    }
}
