//! Command-line definitions and dispatch. Each subcommand lives in its own file with its
//! argument struct and a `run` function; this file only wires them together.

pub mod dialect;
mod exit;
pub mod limits;

pub use exit::{CliError, Outcome};

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "twinmorph", version, about = "Morph a shell FE model onto a 3D scan of the part")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Read a deck and print a summary of what it contains.
    Check(check::CheckArgs),
    /// Deck utilities (round trip).
    #[command(subcommand)]
    Deck(check::DeckCommand),
    /// Write a generated verification case (nominal deck + scan made by a known field).
    Generate(generate::GenerateArgs),
    /// Compare a model with a scan: distances, element quality, perimeters (text, JSON, VTU).
    Compare(compare::CompareArgs),
    /// Solve a deck's static step(s) with the built-in shell solver and write DECK.dat.
    Solve(solve::SolveArgs),
    /// Morph the model onto the scan (Algorithm 1); writes OUT/morphed.inp, report.json, VTUs.
    Morph(morph::MorphArgs),
    /// Move a scan into the model's frame by a robust rigid best fit; writes the moved scan.
    Align(align::AlignArgs),
    /// List the solvers this machine has: usable or why not, version, launcher.
    Solvers(solvers::SolversArgs),
    /// Morph a series of parts (PARTS.csv) here or as a SLURM array job; writes a summary.
    Batch(batch::BatchArgs),
}

pub mod align;
pub mod batch;
mod ccx_text;
pub mod check;
pub mod compare;
pub mod generate;
pub mod morph;
pub mod solve;
pub mod solvers;

/// Logs go to stderr, filtered by `RUST_LOG` (default: warnings).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
}

pub fn run(cli: Cli) -> Result<Outcome, CliError> {
    match cli.command {
        Command::Check(args) => check::run_check(args),
        Command::Deck(cmd) => check::run_deck(cmd),
        Command::Generate(args) => generate::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Solve(args) => solve::run(args),
        Command::Morph(args) => morph::run(args),
        Command::Align(args) => align::run(args),
        Command::Solvers(args) => solvers::run(args),
        Command::Batch(args) => batch::run(args),
    }
}
