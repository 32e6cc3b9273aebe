//! `--dialect`: which program's input rules a deck is read by. `auto` follows the solver that
//! will read the deck, else what the deck's root file shows; the choice is printed.

use std::path::Path;
use twinmorph_deck::{Dialect, DialectGuess, ParseOptions};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum DialectArg {
    /// The solver's, else detected from the deck (parts or CAE comments: Abaqus).
    #[default]
    Auto,
    /// CalculiX: a keyword line ending in `,` does not continue.
    Calculix,
    /// Abaqus: a keyword line ending in `,` continues; lines over 256 characters are errors.
    Abaqus,
}

/// The dialect to read `deck` in. `solver` is the program that will read the deck, if any.
pub fn choose(arg: DialectArg, deck: &Path, solver: Option<Dialect>) -> DialectGuess {
    let given = |dialect, reason: &str| DialectGuess { dialect, reason: reason.into() };
    match (arg, solver) {
        (DialectArg::Calculix, _) => given(Dialect::Calculix, "--dialect calculix"),
        (DialectArg::Abaqus, _) => given(Dialect::Abaqus, "--dialect abaqus"),
        (DialectArg::Auto, Some(Dialect::Calculix)) => given(Dialect::Calculix, "the solver is ccx"),
        (DialectArg::Auto, Some(Dialect::Abaqus)) => given(Dialect::Abaqus, "the solver is Abaqus"),
        (DialectArg::Auto, None) => {
            // An unreadable deck is reported by the deck reader, with its own words.
            match std::fs::metadata(deck).map(|m| m.is_file()) {
                Ok(true) => Dialect::detect(&std::fs::read(deck).unwrap_or_default()),
                _ => given(Dialect::Calculix, "default"),
            }
        }
    }
}

/// Parse options for `deck` in the chosen dialect; says which one on standard error.
pub fn options(arg: DialectArg, deck: &Path, solver: Option<Dialect>, allow_include_outside: bool) -> ParseOptions {
    let (opts, note) = options_noted(arg, deck, solver, allow_include_outside);
    eprintln!("{note}");
    opts
}

/// [`options`] with the line that says which dialect, to print later.
pub fn options_noted(arg: DialectArg, deck: &Path, solver: Option<Dialect>, allow_include_outside: bool) -> (ParseOptions, String) {
    let guess = choose(arg, deck, solver);
    let name = match guess.dialect {
        Dialect::Calculix => "calculix",
        Dialect::Abaqus => "abaqus",
    };
    let note = format!("dialect: {name} ({})", guess.reason);
    (ParseOptions { dialect: guess.dialect, allow_include_outside, ..ParseOptions::default() }, note)
}
