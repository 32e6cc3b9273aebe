//! The deck ccx reads: the model definition, checked for ccx's 20-character fields, and the
//! shared morph step of [`twinmorph_solver_api::inp_step`].

pub use twinmorph_solver_api::inp_step::*;
use twinmorph_solver_api::{SolveError, SolveJob};

/// The whole deck ccx reads: model definition + morph step.
pub fn full_deck(job: &SolveJob<'_>, model_deck: &str) -> Result<String, SolveError> {
    check_model_deck(model_deck, Some(20))?;
    let mut deck = model_deck.to_string();
    if !deck.ends_with('\n') {
        deck.push('\n');
    }
    deck.push_str(&morph_step(job, "")?);
    Ok(deck)
}
