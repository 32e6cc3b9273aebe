//! `twinmorph align` and the alignment options of `morph`: the scan's rigid best fit onto the
//! model (`--align bestfit`, `--align-start`, `--align-tolerance`) and the 3-2-1 file (`--rps`).

use super::{CliError, Outcome};
use crate::fe_model::load_deck_and_model;
use anyhow::{anyhow, Context};
use std::path::{Path, PathBuf};
use twinmorph_morph::alignment::{align_scan, describe, AlignmentReport};
use twinmorph_registration::rps::RpsPoint;
use twinmorph_registration::RigidMotion;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum AlignChoice {
    /// The scan is already in the model's frame.
    #[default]
    None,
    /// A robust rigid best fit of the scan onto the measured surface first.
    Bestfit,
}

/// How the best fit starts and what it ignores.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FitOptions {
    /// Start of the best fit instead of the search: JSON, a row-major 4×4 (scan frame → model
    /// frame) or an object with a `matrix` (report.json's `alignment` or one of its candidates).
    #[arg(long)]
    pub align_start: Option<PathBuf>,
    /// Scan points farther than this from the model (mm) do not steer the best fit (default:
    /// the search distance, 10 mm).
    #[arg(long)]
    pub align_tolerance: Option<f64>,
}

/// The best fit's tolerance and start, checked before anything is written.
pub fn fit_settings(fit: &FitOptions, default_tolerance: f64) -> Result<(f64, Option<RigidMotion>), CliError> {
    let tolerance = fit.align_tolerance.unwrap_or(default_tolerance);
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        return Err(CliError::Usage(anyhow!("--align-tolerance must be > 0 mm, got {tolerance}")));
    }
    let start = fit.align_start.as_deref().map(read_start).transpose()?;
    Ok((tolerance, start))
}

fn read_start(path: &Path) -> Result<RigidMotion, CliError> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display())).map_err(CliError::Input)?;
    let bad = |why: String| CliError::Input(anyhow!("{}: {why}", path.display()));
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let matrix = value.get("matrix").unwrap_or(&value);
    let m: [[f64; 4]; 4] = serde_json::from_value(matrix.clone())
        .map_err(|e| bad(format!("expected a 4×4 array of numbers (or an object with a \"matrix\"): {e}")))?;
    RigidMotion::from_matrix(&m).map_err(|e| bad(e.to_string()))
}

/// The RPS points of `--rps FILE`, checked against the model.
pub fn read_rps(path: &Path, model: &twinmorph_solver_api::FeModel) -> Result<Vec<RpsPoint>, CliError> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display())).map_err(CliError::Input)?;
    twinmorph_morph::alignment::rps_points(&text, model).map_err(|e| CliError::Input(anyhow!("{}: {e}", path.display())))
}

/// The summary line of an alignment.
pub fn summary_line(a: &AlignmentReport) -> String {
    let m = RigidMotion::from_matrix(&a.matrix).unwrap_or(RigidMotion::IDENTITY);
    format!(
        "alignment: best fit {}; scan RMS {:.4} → {:.4} mm ({:.1} % within {} mm, {} iterations){}",
        describe(&m),
        a.rms_before,
        a.rms_after,
        100.0 * a.inlier_share,
        a.tolerance,
        a.iterations,
        if a.ambiguous { "; AMBIGUOUS, see the warning" } else { "" }
    )
}

#[derive(Debug, clap::Args)]
pub struct AlignArgs {
    /// The nominal FE model (.inp deck of shell elements).
    pub model: PathBuf,
    /// The scan (.stl, .ply or .obj), in its own frame.
    pub scan: PathBuf,
    /// The scan moved into the model's frame (binary STL).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Element sets that face the scan (default: all shells).
    #[arg(long, num_args = 1..)]
    pub measured: Vec<String>,
    #[command(flatten)]
    pub fit: FitOptions,
    /// Multiply the scan's coordinates by this (e.g. 25.4 for a scan in inches).
    #[arg(long)]
    pub scan_scale: Option<f64>,
    /// Print the alignment as JSON.
    #[arg(long)]
    pub json: bool,
    #[arg(long, value_enum, default_value = "auto")]
    pub dialect: super::dialect::DialectArg,
}

pub fn run(args: AlignArgs) -> Result<Outcome, CliError> {
    let (tolerance, start) = fit_settings(&args.fit, twinmorph_morph::params::DEFAULT_SEARCH_DISTANCE)?;
    let opts = super::dialect::options(args.dialect, &args.model, None, false);
    let (deck, model) = load_deck_and_model(&args.model, &opts).map_err(|e| CliError::Input(e.into()))?;
    let measured = super::morph::measured_mask(&args.model, &deck, &model, &args.measured)?;
    let scan = super::morph::read_scan(&args.scan, args.scan_scale, &model)?;
    let inputs = [args.model.clone(), args.scan.clone()];
    crate::outdir::refuse_replacing_inputs(std::slice::from_ref(&args.output), &inputs).map_err(|e| CliError::Usage(anyhow!("{e}")))?;
    let (cleaned, notes) = twinmorph_morph::setup::cleaned_scan(&scan.mesh);
    for n in notes {
        eprintln!("note: {n}");
    }
    let (_, report, warning) = align_scan(&model, &measured, &cleaned, tolerance, start)
        .map_err(|e| CliError::Input(anyhow!("{}: best fit: {e}", args.scan.display())))?;
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    // the scan as read, moved: cleaning decides nothing about the written file
    let m = RigidMotion::from_matrix(&report.matrix).unwrap_or(RigidMotion::IDENTITY);
    let vertices: Vec<[f64; 3]> = scan.mesh.vertices.iter().map(|&p| m.apply(p)).collect();
    crate::atomic::write_atomic(&args.output, &crate::cases::deck_out::stl_binary(&vertices, &scan.mesh.faces))
        .with_context(|| format!("cannot write {}", args.output.display()))
        .map_err(CliError::Output)?;
    if args.json {
        super::exit::print_stdout(&(serde_json::to_string_pretty(&report).unwrap_or_default() + "\n"))?;
    } else {
        super::exit::print_stdout(&format!("{}\nwritten: {}\n", summary_line(&report), args.output.display()))?;
    }
    Ok(Outcome::Ok)
}
