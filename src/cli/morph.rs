//! `twinmorph morph`: load the deck and the scan, register the perimeters, run the loop with
//! the chosen solver, write `morphed.inp`, `report.json`, the VTU series and a summary.

use super::align::{fit_settings, read_rps, AlignChoice, FitOptions};
use super::solvers::{probe, SolverPreference};
use super::{CliError, Outcome};
use crate::fe_model::load_deck_and_model;
use crate::morph::{self, MorphError, MorphParams, RunOptions};
use crate::outdir::{refuse_replacing_inputs, OutputLock, LOCK_FILE};
use crate::outputs::{write_deck_files, IterationWriter};
use crate::solver_choice::{describe, first_capable_read, SolverArg, SolverKind};
use anyhow::{anyhow, Context};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use twinmorph_deck::Dialect;
use twinmorph_geom::{BvhIndex, ReadOptions};
use twinmorph_morph::alignment::{align_scan, misalignment_hint, AlignmentReport};
use twinmorph_morph::report::{SolverChoiceReport, SolverStatus};
use twinmorph_solver_api::{ExternalJobs, Limits, Solver};

#[derive(Debug, clap::Args)]
pub struct MorphArgs {
    /// The nominal FE model (.inp deck of shell elements).
    pub model: PathBuf,
    /// The scan (.stl, .ply or .obj triangle mesh), in the model's units and frame.
    pub scan: PathBuf,
    /// Parameters (JSON; see decks/params/). Default: decks/params/default.json's values.
    #[arg(short = 'c', long = "params")]
    pub params: Option<PathBuf>,
    /// The solver (`auto`: Abaqus when licensed, else CalculiX, else built-in; see
    /// `twinmorph solvers`).
    #[arg(long, value_enum, default_value = "auto")]
    pub solver: SolverArg,
    #[command(flatten)]
    pub preference: SolverPreference,
    /// Output directory.
    #[arg(short, long, default_value = "morph-out")]
    pub output: PathBuf,
    /// Element sets that face the scan (default: all shells). Others move only by the FE solution.
    #[arg(long, num_args = 1..)]
    pub measured: Vec<String>,
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Continue after the last finished iteration of an earlier run in the same directory.
    #[arg(long)]
    pub resume: bool,
    /// Print the report as JSON on stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Multiply the scan's coordinates by this (e.g. 25.4 for a scan in inches).
    #[arg(long)]
    pub scan_scale: Option<f64>,
    /// Allow `*INCLUDE` files outside the model's directory.
    #[arg(long)]
    pub allow_include_outside: bool,
    /// Write a part/instance deck flattened when a part is used by several instances.
    #[arg(long)]
    pub flatten: bool,
    /// Wall-clock limit of one solver run, seconds (default: from the model size, 5 min to
    /// 6 h; README "Timeouts").
    #[arg(long, allow_hyphen_values = true)]
    pub timeout: Option<f64>,
    /// Threads for the solver, closest points and registration (default: the cores this
    /// process may use; at most 4× them).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also write OUT/scan_to_model.vtu: the scan (after debris and spike removal) with each
    /// vertex's distance to the morphed model and where its closest point lies (0 interior,
    /// 1 near the outline, 2 near an outline corner, 3 beside the outline).
    #[arg(long)]
    pub scan_vtu: bool,
    /// Input dialect (default: the solver's; for the built-in solver detected from the deck).
    #[arg(long, value_enum, default_value = "auto")]
    pub dialect: super::dialect::DialectArg,
    /// Move the scan into the model's frame before the morph (the deck stays in its frame).
    #[arg(long, value_enum, default_value = "none")]
    pub align: AlignChoice,
    #[command(flatten)]
    pub fit: FitOptions,
    /// 3-2-1 (RPS) points, JSON `{"points": [{"node": 1234, "fix": "z"}, …]}`: after the morph
    /// the result is moved rigidly so that these components take their nominal values;
    /// morphed.inp is then in that reference frame and morphed-model-frame.inp holds the result
    /// before the move.
    #[arg(long)]
    pub rps: Option<PathBuf>,
    /// Abaqus `mp_mode` for a site's parallel set-up: threads or mpi.
    #[arg(long)]
    pub abaqus_mp_mode: Option<String>,
    /// Abaqus `memory`, e.g. "90%" or "16 gb".
    #[arg(long)]
    pub abaqus_memory: Option<String>,
}

fn usage(e: impl std::fmt::Display) -> CliError {
    CliError::Usage(anyhow!("{e}"))
}

/// Where the run ran, when a scheduler says so (SLURM's job and array task ids).
fn run_environment() -> Option<twinmorph_morph::report::RunEnvironment> {
    let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
    let env = twinmorph_morph::report::RunEnvironment {
        slurm_job_id: var("SLURM_JOB_ID"),
        slurm_array_job_id: var("SLURM_ARRAY_JOB_ID"),
        slurm_array_task_id: var("SLURM_ARRAY_TASK_ID"),
    };
    env.slurm_job_id.is_some().then_some(env)
}

fn load_params(args: &MorphArgs) -> Result<MorphParams, CliError> {
    let mut p = match &args.params {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read parameters {}", path.display()))
                .map_err(CliError::Input)?;
            MorphParams::parse_json(&text).map_err(|e| usage(format!("{}: {e}", path.display())))?
        }
        None => MorphParams::default(),
    };
    if let Some(n) = args.max_iterations {
        p.max_iterations = n;
    }
    if !args.measured.is_empty() {
        p.measured_sets = args.measured.clone();
    }
    p.validate().map_err(|e| match &args.params {
        Some(path) => usage(format!("{}: {e}", path.display())),
        None => usage(e),
    })?;
    let abaqus = twinmorph_abaqus::AbaqusOptions { mp_mode: args.abaqus_mp_mode.clone(), memory: args.abaqus_memory.clone() };
    abaqus.check().map_err(usage)?;
    if let Some(s) = args.scan_scale {
        if !(s > 0.0 && s.is_finite()) {
            return Err(usage(format!("--scan-scale must be > 0, got {s}")));
        }
    }
    Ok(p)
}

/// Fingerprint of the inputs by content: include paths relative to the root deck's
/// directory, so that the same files named another way (absolute, `./`) resume.
fn input_hash(args: &MorphArgs, solver: SolverKind, deck_files: &[(PathBuf, Vec<u8>)], params: &MorphParams) -> Result<String, CliError> {
    let scan = &args.scan;
    let mut h = Sha256::new();
    let root_dir = deck_files.first().and_then(|(p, _)| std::fs::canonicalize(p).ok()?.parent().map(Path::to_path_buf));
    for (k, (path, bytes)) in deck_files.iter().enumerate() {
        if k > 0 {
            let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.clone());
            let rel = root_dir.as_deref().and_then(|d| canonical.strip_prefix(d).ok()).unwrap_or(&canonical);
            h.update(rel.to_string_lossy().as_bytes());
        }
        h.update((bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    }
    let scan_bytes = std::fs::read(scan).with_context(|| format!("cannot read {}", scan.display())).map_err(CliError::Input)?;
    h.update(&scan_bytes);
    // The iteration limit is not an input of the result so far: a resume may raise it.
    let limitless = MorphParams { max_iterations: 0, ..params.clone() };
    h.update(serde_json::to_vec(&limitless).unwrap_or_default());
    h.update(format!("{solver:?}").as_bytes());
    if args.align != AlignChoice::None {
        h.update(format!("{:?} {:?}", args.align, args.fit.align_tolerance).as_bytes());
    }
    for file in args.fit.align_start.iter().chain(&args.rps) {
        h.update(std::fs::read(file).with_context(|| format!("cannot read {}", file.display())).map_err(CliError::Input)?);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

pub fn run(args: MorphArgs) -> Result<Outcome, CliError> {
    let params = load_params(&args)?;
    let threads = super::limits::thread_count(args.threads)?;
    let (solver, choice, mut deck, model) = choose_and_load(&args, threads)?;
    if let Some(e) = deck.uneditable_node().filter(|_| !(deck.has_parts() && args.flatten)) {
        return Err(CliError::Input(anyhow!("{e}")));
    }
    let measured_elements = measured_mask(&args.model, &deck, &model, &params.measured_sets)?;
    let scan = read_scan(&args.scan, args.scan_scale, &model)?;
    let align = alignment_settings(&args, &params)?;
    let rps = args.rps.as_deref().map(|p| read_rps(p, &model)).transpose()?;
    let hash = input_hash(&args, solver, &deck.write_files(), &params)?;
    let welds = crate::fe_model::point_weld_warning(&model, solver);
    if let Some(w) = &welds {
        eprintln!("warning: {w}");
    }
    let prepared = prepare_scan(&args, &model, &measured_elements, &scan.mesh, align)?;
    drop(scan);
    let limits = Limits { timeout: super::limits::solve_timeout(args.timeout, model.coords.len())?, threads, ..Limits::default() };
    let _lock = claim_output(&args, &deck)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| CliError::Output(anyhow!("cannot start the runtime: {e}")))?;
    let (mut outcome, page_fields) = rt.block_on(async {
        let _ = twinmorph_solver_api::runner::forward_termination_signals();
        let model_warnings: Vec<String> = welds.into_iter().collect();
        let job = Job {
            args: &args,
            params: &params,
            model: &model,
            measured_elements: &measured_elements,
            scan: &prepared,
            model_warnings,
            hash,
            limits,
        };
        match solver {
            SolverKind::Builtin => job.run(twinmorph_builtin::BuiltinSolver::new()).await,
            SolverKind::Calculix => {
                job.run(twinmorph_calculix::CalculixSolver::new().with_jobs(external_jobs(&args, &deck, &model, true))).await
            }
            SolverKind::Abaqus => {
                let options = twinmorph_abaqus::AbaqusOptions { mp_mode: args.abaqus_mp_mode.clone(), memory: args.abaqus_memory.clone() };
                job.run(twinmorph_abaqus::AbaqusSolver {
                    options,
                    ..twinmorph_abaqus::AbaqusSolver::new().with_jobs(external_jobs(&args, &deck, &model, false))
                })
                .await
            }
        }
    })?;
    outcome.report.solver_choice = Some(choice);
    outcome.report.environment = run_environment();
    if args.align == AlignChoice::None {
        let r = &outcome.report;
        if let Some(hint) = misalignment_hint(r.initial.covered, r.measured_nodes, r.perimeters.matched, r.perimeters.fe_perimeters) {
            eprintln!("note: {hint}");
            outcome.report.warnings.push(hint);
        }
    }
    write_decks(&args, &mut deck, &model, &mut outcome, rps.as_deref())?;
    let report = serde_json::to_vec_pretty(&outcome.report).unwrap_or_default();
    crate::atomic::write_atomic(&args.output.join("report.json"), &report)
        .with_context(|| format!("cannot write {}", args.output.join("report.json").display()))
        .map_err(CliError::Output)?;
    write_report_html(&args, &model, (&outcome, &page_fields), &prepared.mesh, &params)?;
    if args.json {
        super::exit::print_stdout(&(String::from_utf8_lossy(&report).into_owned() + "\n"))?;
    } else {
        super::exit::print_stdout(&summary(&outcome.report, &args.output))?;
    }
    if let Some(why) = &outcome.report.rejected {
        eprintln!("result rejected: {why}");
        return Ok(Outcome::Rejected);
    }
    Ok(match outcome.report.stop {
        morph::report::StopReason::Converged => Outcome::Ok,
        _ => Outcome::NotConverged,
    })
}

/// The solver of the run and the deck read the way it reads decks. Under `auto`, the first
/// solver of the order that is usable here and can model the deck; a named solver is taken
/// as it is, or refused. The choice is the run's first line.
fn choose_and_load(
    args: &MorphArgs,
    threads: usize,
) -> Result<(SolverKind, SolverChoiceReport, twinmorph_deck::LoadedDeck, twinmorph_solver_api::FeModel), CliError> {
    let (order, order_from) = args.preference.order()?;
    let wait = args.preference.licence_wait()?;
    let candidates: Vec<(SolverKind, SolverStatus)> = match args.solver.named() {
        Some(kind) => {
            let status = probe(kind, threads, wait, false);
            if status.program.is_none() && kind != SolverKind::Builtin {
                return Err(usage(format!("{} solver unavailable: {}", kind.id(), status.reason.unwrap_or_default())));
            }
            vec![(kind, SolverStatus { usable: true, ..status })]
        }
        None => order.iter().map(|&k| (k, probe(k, threads, wait, true))).collect(),
    };
    let student = candidates.iter().any(|(_, s)| s.version.as_deref().is_some_and(twinmorph_abaqus::licence::is_student_edition));
    let (chosen, tried) = first_capable_read(candidates, |reader| load_model(args, reader), |kind, l| can_model(kind, student, l))?;
    let Some((kind, l)) = chosen else {
        if let (Some(_), Some(why)) = (args.solver.named(), tried.first().and_then(|s| s.skipped.clone())) {
            return Err(CliError::Input(anyhow!("{why}")));
        }
        let why: Vec<String> =
            tried.iter().map(|s| format!("{}: {}", s.solver, s.skipped.as_deref().or(s.reason.as_deref()).unwrap_or("?"))).collect();
        return Err(CliError::Input(anyhow!("{}: no solver can morph this deck here ({})", args.model.display(), why.join("; "))));
    };
    eprintln!("{}", describe(kind, args.solver, &tried));
    for note in &l.notes {
        eprintln!("{note}");
    }
    let asked = args.solver.named().map_or("auto", SolverKind::id).to_string();
    let order = order.iter().map(|k| k.id().to_string()).collect();
    let choice = SolverChoiceReport { asked, order, order_from, chosen: kind.id().into(), candidates: tried };
    Ok((kind, choice, l.deck, l.model))
}

/// A deck read for one reader (a solver's dialect, or `None`: detected), with what to say
/// about it once the solver is chosen.
struct LoadedModel {
    deck: twinmorph_deck::LoadedDeck,
    model: twinmorph_solver_api::FeModel,
    notes: Vec<String>,
}

/// Can `kind` morph this model? Named solvers that cannot are refused with this reason.
fn can_model(kind: SolverKind, student_edition: bool, l: &LoadedModel) -> Result<(), String> {
    use twinmorph_abaqus::licence::STUDENT_NODE_LIMIT;
    match kind {
        SolverKind::Builtin => crate::fe_model::check_builtin_solvable(&l.deck, &l.model).map_err(|e| e.to_string()),
        SolverKind::Calculix => {
            crate::fe_model::check_calculix_solvable(&l.deck, &l.model).map_err(|e| e.to_string())?;
            let faces: Vec<Vec<u32>> = l.model.elements.iter().flat_map(|e| e.shell_faces()).collect();
            let normals = twinmorph_morph::mesh_info::node_normals(&l.model.coords, &faces);
            twinmorph_calculix::check_expansion(&l.model, &l.model.coords, &normals).map_err(|e| e.to_string())
        }
        SolverKind::Abaqus if student_edition && l.model.coords.len() > STUDENT_NODE_LIMIT => {
            Err(format!("the Abaqus Student Edition takes at most {STUDENT_NODE_LIMIT} nodes, the model has {}", l.model.coords.len()))
        }
        _ => Ok(()),
    }
}

/// The deck and its model in the dialect asked for, the reader's or detected; refused when
/// it holds nothing a morph can move.
fn load_model(args: &MorphArgs, reader: Option<Dialect>) -> Result<LoadedModel, CliError> {
    let (opts, dialect_note) = super::dialect::options_noted(args.dialect, &args.model, reader, args.allow_include_outside);
    let (deck, mut model) = load_deck_and_model(&args.model, &opts).map_err(|e| {
        eprintln!("{dialect_note}");
        CliError::Input(e.into())
    })?;
    let mut notes = vec![dialect_note];
    notes.extend(deck.warnings().iter().map(|w| format!("warning: {w}")));
    notes.extend(crate::fe_model::leave_out_for_morph(&deck, &mut model).iter().map(|w| format!("warning: {w}")));
    if !model.elements.iter().any(|e| e.family.is_shell()) {
        return Err(CliError::Input(anyhow!(
            "{}: the model has no shell elements (S3, S3R, S4, S4R, STRI3, S6, S8, S8R) to morph",
            args.model.display()
        )));
    }
    crate::fe_model::check_node_placement(&deck, &model).map_err(|e| CliError::Input(e.into()))?;
    Ok(LoadedModel { deck, model, notes })
}

/// The element mask of the measured sets (all elements when none are named).
pub(super) fn measured_mask(
    model_path: &Path,
    deck: &twinmorph_deck::LoadedDeck,
    model: &twinmorph_solver_api::FeModel,
    names: &[String],
) -> Result<Vec<bool>, CliError> {
    let mut measured_elements = vec![names.is_empty(); model.elements.len()];
    if names.is_empty() {
        return Ok(measured_elements);
    }
    let index: std::collections::HashMap<i64, usize> = model.elements.iter().enumerate().map(|(i, e)| (e.id, i)).collect();
    for name in names {
        let found = deck.flat.elsets.iter().find(|(k, _)| k.eq_ignore_ascii_case(name));
        let Some((_, ids)) = found else {
            let known: Vec<&str> = deck.flat.elsets.keys().map(String::as_str).collect();
            return Err(CliError::Input(anyhow!(
                "{}: measured set {name} does not exist (element sets: {})",
                model_path.display(),
                known.join(", ")
            )));
        };
        for id in ids {
            if let Some(&i) = index.get(id) {
                measured_elements[i] = true;
            }
        }
    }
    Ok(measured_elements)
}

/// `--align` with its tolerance (default: the search distance) and start.
fn alignment_settings(
    args: &MorphArgs,
    params: &MorphParams,
) -> Result<Option<(f64, Option<twinmorph_registration::RigidMotion>)>, CliError> {
    if args.align == AlignChoice::None {
        if args.fit.align_start.is_some() || args.fit.align_tolerance.is_some() {
            return Err(usage("--align-start and --align-tolerance need --align bestfit"));
        }
        return Ok(None);
    }
    fit_settings(&args.fit, params.initial.search_distance).map(Some)
}

/// Where the result before the RPS move goes: beside morphed.inp, or for a deck of several
/// files into `model-frame/` (its includes would otherwise share names with morphed.inp's).
fn model_frame_deck(out: &Path, deck: &twinmorph_deck::LoadedDeck) -> PathBuf {
    if deck.write_files().len() > 1 {
        out.join("model-frame").join("morphed.inp")
    } else {
        out.join("morphed-model-frame.inp")
    }
}

/// The scan, scaled as asked; without a scale, refused when its size says other units.
pub(super) fn read_scan(path: &Path, scale: Option<f64>, model: &twinmorph_solver_api::FeModel) -> Result<twinmorph_geom::Scan, CliError> {
    let scan = twinmorph_geom::read_scan_with(path, &ReadOptions { scale: scale.unwrap_or(1.0), ..ReadOptions::default() })
        .map_err(|e| CliError::Input(anyhow!("{e}")))?;
    if scale.is_none() {
        if let (Some(mb), Some(sb)) = (twinmorph_geom::vec::bbox(&model.coords), scan.mesh.bbox()) {
            twinmorph_geom::check_units(mb, sb).map_err(|e| CliError::Input(anyhow!("{}: {e}", path.display())))?;
        }
    }
    Ok(scan)
}

/// `morphed.inp`; under `--rps` moved into the reference frame, with the result before the move
/// beside it and the move in the report.
fn write_decks(
    args: &MorphArgs,
    deck: &mut twinmorph_deck::LoadedDeck,
    model: &twinmorph_solver_api::FeModel,
    outcome: &mut morph::MorphOutcome,
    rps: Option<&[twinmorph_registration::rps::RpsPoint]>,
) -> Result<(), CliError> {
    let root_out = args.output.join("morphed.inp");
    let Some(points) = rps else { return write_morphed_deck(args, deck, model, &outcome.coords, &root_out) };
    let (moved, report) = twinmorph_morph::alignment::rps_move(points, &model.coords, &outcome.coords)
        .map_err(|e| CliError::Input(anyhow!("{}: {e}", args.rps.as_deref().unwrap_or(Path::new("")).display())))?;
    let frame = model_frame_deck(&args.output, deck);
    write_morphed_deck(args, deck, model, &outcome.coords, &frame)?;
    outcome.report.rps = Some(report);
    write_morphed_deck(args, deck, model, &moved, &root_out)
}

/// The morphed deck: the input with only node coordinates changed (flattened on request).
fn write_morphed_deck(
    args: &MorphArgs,
    deck: &mut twinmorph_deck::LoadedDeck,
    model: &twinmorph_solver_api::FeModel,
    coords: &[[f64; 3]],
    root_out: &Path,
) -> Result<(), CliError> {
    let files = if deck.has_parts() && args.flatten {
        deck.set_flat_coordinates(&node_coords(model, coords)).map_err(|e| CliError::Input(anyhow!("{e}")))?;
        let (text, omitted) = deck.flattened_deck();
        for o in omitted {
            tracing::warn!("flattened deck: {o}");
        }
        vec![(root_out.to_path_buf(), text.into_bytes())]
    } else {
        deck.set_dense_coordinates_rounded(coords, DECK_DIGITS)
            .map_err(|e| CliError::Input(anyhow!("{e} (use --flatten to write the deck flattened)")))?;
        let (placed, skipped) = deck.files_for_output(root_out);
        for s in skipped {
            tracing::warn!(
                "include {} lies outside the model directory and was not written; its nodes are unchanged in the output",
                s.display()
            );
        }
        placed
    };
    write_deck_files(&files).with_context(|| format!("cannot write {}", root_out.display())).map_err(CliError::Output)
}

/// Every input file of the run: the deck's files, the scan and the parameter file.
fn input_files(args: &MorphArgs, deck: &twinmorph_deck::LoadedDeck) -> Vec<PathBuf> {
    let mut inputs: Vec<PathBuf> = deck.write_files().into_iter().map(|(p, _)| p).collect();
    inputs.push(args.scan.clone());
    inputs.extend(args.params.clone());
    inputs
}

/// Before anything is written: refuse outputs that would replace an input, then lock the
/// output directory for this run (released when the returned guard drops).
fn claim_output(args: &MorphArgs, deck: &twinmorph_deck::LoadedDeck) -> Result<OutputLock, CliError> {
    let out = &args.output;
    let root_out = out.join("morphed.inp");
    let mut outputs: Vec<PathBuf> = if deck.has_parts() && args.flatten {
        vec![root_out]
    } else {
        deck.files_for_output(&root_out).0.into_iter().map(|(p, _)| p).collect()
    };
    if args.rps.is_some() {
        let frame = model_frame_deck(out, deck);
        outputs.extend(deck.files_for_output(&frame).0.into_iter().map(|(p, _)| p));
    }
    outputs.extend(["report.json", "report.html", "morph.pvd", LOCK_FILE, SCAN_VTU].map(|f| out.join(f)));
    outputs.extend((0..=args.max_iterations.unwrap_or(1000).min(1000)).map(|i| out.join(format!("iterations/{i:02}.vtu"))));
    let inputs = input_files(args, deck);
    refuse_replacing_inputs(&outputs, &inputs).map_err(|e| CliError::Usage(anyhow!("{e}")))?;
    for sub in ["checkpoint", "solver", "iterations"] {
        let dir = out.join(sub);
        if let Some(inside) = inputs.iter().find(|i| is_inside(i, &dir)) {
            return Err(CliError::Usage(anyhow!(
                "refusing to use {}: it holds the input {} (choose another -o)",
                dir.display(),
                inside.display()
            )));
        }
    }
    OutputLock::acquire(out).map_err(|e| CliError::Output(anyhow!("{e}")))
}

fn is_inside(file: &Path, dir: &Path) -> bool {
    match (std::fs::canonicalize(file), std::fs::canonicalize(dir)) {
        (Ok(f), Ok(d)) => f.starts_with(d),
        _ => false,
    }
}

fn node_coords(model: &twinmorph_solver_api::FeModel, coords: &[[f64; 3]]) -> Vec<(i64, [f64; 3])> {
    model.node_ids.iter().copied().zip(coords.iter().map(|&c| deck_precision(c))).collect()
}

/// Significant digits of coordinates written into decks. ccx reads at most 20 characters
/// per field and silently truncates longer ones; 12 digits keep every field well inside that
/// and are far below any measurement's resolution (1e-9 of the value). Rounded in the frame
/// that is written (part-local for instance nodes).
const DECK_DIGITS: usize = 12;

fn deck_precision(c: [f64; 3]) -> [f64; 3] {
    c.map(|x| twinmorph_deck::edit::round_significant(x, DECK_DIGITS))
}

/// Where an external solver runs its jobs (`OUT/solver/iter_NNN`), and the flat model
/// definition it writes there: the deck's model data at the job's coordinates, rounded as
/// in the morphed deck, without what the morph leaves out; spelled as ccx reads it `for_ccx`.
fn external_jobs(
    args: &MorphArgs,
    deck: &twinmorph_deck::LoadedDeck,
    model: &twinmorph_solver_api::FeModel,
    for_ccx: bool,
) -> ExternalJobs {
    let deck = std::sync::Arc::new(deck.clone());
    let ids = model.node_ids.clone();
    let leave_out: Vec<&str> = crate::fe_model::MORPH_LEAVES_OUT.iter().chain(crate::fe_model::MODEL_LOADS).copied().collect();
    let noted = std::sync::Once::new();
    let rigid_bodies = super::ccx_text::rigid_bodies(model, true);
    let model_deck = move |coords: &[[f64; 3]]| {
        let pairs: Vec<(i64, [f64; 3])> = ids.iter().copied().zip(coords.iter().map(|&c| deck_precision(c))).collect();
        let text = deck.flat_model_deck_with(&pairs, &leave_out).map(|d| d.0).map_err(|e| e.to_string())?;
        if !for_ccx {
            return Ok(text);
        }
        let (text, notes) = super::ccx_text::for_ccx(&text);
        noted.call_once(|| notes.iter().for_each(|n| tracing::warn!("{n}")));
        Ok(super::ccx_text::rigid_bodies_for_ccx(&text, &rigid_bodies, coords))
    };
    ExternalJobs { dir: args.output.join("solver"), model_deck: std::sync::Arc::new(model_deck) }
}

struct Job<'a> {
    args: &'a MorphArgs,
    params: &'a MorphParams,
    model: &'a twinmorph_solver_api::FeModel,
    measured_elements: &'a [bool],
    scan: &'a PreparedScan,
    /// Findings on the model that the solver chosen brings (into report.json's warnings).
    model_warnings: Vec<String>,
    hash: String,
    limits: Limits,
}

impl Job<'_> {
    async fn run<S: Solver>(self, mut solver: S) -> Result<(morph::MorphOutcome, PageFields), CliError> {
        let scan = &self.scan.mesh;
        let bvh = BvhIndex::build(scan);
        let mut problem = morph::set_up(self.model, self.measured_elements, &bvh, &self.params.perimeters);
        problem.warnings.extend(self.model_warnings.iter().chain(&self.scan.warnings).cloned());
        let mut writer = IterationWriter::new(&self.args.output, problem.faces.clone());
        if self.args.resume {
            writer.adopt_existing(self.params.max_iterations);
        }
        let mut on_iteration = |v: &morph::IterationView<'_>| writer.write(v);
        let mut opts = RunOptions {
            out_dir: &self.args.output,
            resume: self.args.resume,
            input_hash: self.hash.clone(),
            on_iteration: &mut on_iteration,
            limits: self.limits,
            progress: !self.args.json,
        };
        let mut outcome =
            morph::run(&problem, self.params, &mut solver, &mut opts).await.map_err(|e| morph_error(e, self.scan.alignment.is_some()))?;
        outcome.report.alignment = self.scan.alignment.clone();
        if self.args.scan_vtu {
            write_scan_vtu(&self.args.output.join(SCAN_VTU), scan, &outcome, &problem.faces)?;
        }
        let best = outcome.report.best_iteration;
        let mut perimeter_matched = vec![false; self.model.coords.len()];
        for &(i, _) in &problem.perimeter_targets {
            perimeter_matched[i as usize] = true;
        }
        let fields = PageFields {
            faces: writer.faces().to_vec(),
            nominal: writer.signed(0).map(<[f64]>::to_vec),
            last: writer.signed(best).map(<[f64]>::to_vec),
            perimeter_matched,
            scan_distance: scan_distances(scan, &outcome, &problem.faces),
        };
        Ok((outcome, fields))
    }
}

/// The per-node fields report.html maps, kept from the run's iterations.
struct PageFields {
    faces: Vec<Vec<u32>>,
    nominal: Option<Vec<f64>>,
    last: Option<Vec<f64>>,
    perimeter_matched: Vec<bool>,
    /// Each scan vertex's distance to the morphed model (NaN beside its outline).
    scan_distance: Vec<f64>,
}

/// OUT/report.html, written atomically like report.json.
fn write_report_html(
    args: &MorphArgs,
    model: &twinmorph_solver_api::FeModel,
    (outcome, fields): (&morph::MorphOutcome, &PageFields),
    scan: &twinmorph_geom::TriMesh,
    params: &MorphParams,
) -> Result<(), CliError> {
    let r = &outcome.report;
    let solver = match r.solver_choice.as_ref().and_then(|c| c.candidates.iter().find(|s| s.solver == c.chosen)) {
        Some(s) => format!(
            "{} ({}; asked: {})",
            s.solver,
            s.version.as_deref().unwrap_or("version unknown"),
            r.solver_choice.as_ref().map_or("", |c| c.asked.as_str())
        ),
        None => r.solver.clone(),
    };
    let header = vec![
        ("model".to_string(), args.model.display().to_string()),
        ("scan".to_string(), args.scan.display().to_string()),
        ("solver".to_string(), solver),
        ("parameters".to_string(), serde_json::to_string(params).unwrap_or_default()),
        ("twinmorph".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("model size".to_string(), format!("{} nodes, {} shells, element size {:.3} mm", r.nodes, r.shell_elements, r.element_size)),
    ];
    let inputs = crate::report_html::PageInputs {
        title: "twinmorph morph report",
        header,
        report: r,
        nominal: &model.coords,
        last: &outcome.coords,
        faces: &fields.faces,
        nominal_signed: fields.nominal.as_deref(),
        last_signed: fields.last.as_deref(),
        perimeter_matched: Some(&fields.perimeter_matched),
        scan: Some(crate::report_html::ScanField { vertices: &scan.vertices, triangles: &scan.faces, distance: &fields.scan_distance }),
    };
    let html = crate::report_html::page(&inputs).map_err(|e| CliError::Output(anyhow!("report.html: {e}")))?;
    let path = args.output.join("report.html");
    crate::atomic::write_atomic(&path, html.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
        .map_err(CliError::Output)
}

/// The scan the loop morphs onto: cleaned of debris and spikes, and moved into the model's
/// frame by its best fit under `--align bestfit`.
struct PreparedScan {
    mesh: twinmorph_geom::TriMesh,
    warnings: Vec<String>,
    alignment: Option<AlignmentReport>,
}

/// Before anything is written: a best fit without inliers is bad input.
fn prepare_scan(
    args: &MorphArgs,
    model: &twinmorph_solver_api::FeModel,
    measured_elements: &[bool],
    scan: &twinmorph_geom::TriMesh,
    align: Option<(f64, Option<twinmorph_registration::RigidMotion>)>,
) -> Result<PreparedScan, CliError> {
    let (mesh, mut warnings) = morph::setup::cleaned_scan(scan);
    let Some((tolerance, start)) = align else { return Ok(PreparedScan { mesh, warnings, alignment: None }) };
    let (moved, report, warning) = align_scan(model, measured_elements, &mesh, tolerance, start)
        .map_err(|e| CliError::Input(anyhow!("{}: best fit: {e}", args.scan.display())))?;
    if let Some(w) = warning {
        eprintln!("warning: {w}");
        warnings.push(w);
    }
    Ok(PreparedScan { mesh: moved, warnings, alignment: Some(report) })
}

const SCAN_VTU: &str = "scan_to_model.vtu";

/// The scan with its scan-to-model field against the written (best) coordinates.
/// Each scan vertex's closest point on the morphed model: distance (NaN beside the outline) and region.
fn scan_results(
    scan: &twinmorph_geom::TriMesh,
    outcome: &morph::MorphOutcome,
    faces: &[Vec<u32>],
) -> Vec<morph::scan_to_model::PointToModel> {
    use morph::scan_to_model::{node_regions, per_point};
    let regions = node_regions(&outcome.coords, faces);
    per_point(&scan.vertices, &outcome.coords, faces, &regions, outcome.report.element_size)
}

fn scan_distances(scan: &twinmorph_geom::TriMesh, outcome: &morph::MorphOutcome, faces: &[Vec<u32>]) -> Vec<f64> {
    use morph::scan_to_model::PointToModel;
    scan_results(scan, outcome, faces)
        .iter()
        .map(|r| if let PointToModel::Over { distance, .. } = r { *distance } else { f64::NAN })
        .collect()
}

fn write_scan_vtu(path: &Path, scan: &twinmorph_geom::TriMesh, outcome: &morph::MorphOutcome, faces: &[Vec<u32>]) -> Result<(), CliError> {
    use morph::scan_to_model::PointToModel;
    use twinmorph_geom::vtu::{write_vtu_file, DataArray, Values};
    let results = scan_results(scan, outcome, faces);
    let distance: Vec<f64> =
        results.iter().map(|r| if let PointToModel::Over { distance, .. } = r { *distance } else { f64::NAN }).collect();
    let region: Vec<u8> = results.iter().map(|r| if let PointToModel::Over { region, .. } = r { *region as u8 } else { 3 }).collect();
    let cells: Vec<Vec<u32>> = scan.faces.iter().map(|t| t.to_vec()).collect();
    let pd = [
        DataArray { name: "scan_to_model", components: 1, values: Values::F64(&distance) },
        DataArray { name: "region", components: 1, values: Values::U8(&region) },
    ];
    write_vtu_file(path, &scan.vertices, &cells, &pd, &[]).map_err(|e| CliError::Output(anyhow!("cannot write {}: {e}", path.display())))
}

fn morph_error(e: MorphError, aligned: bool) -> CliError {
    if e.is_interrupted() {
        return CliError::Interrupted(e.to_string());
    }
    if e.is_timeout() {
        return CliError::Timeout(anyhow!("{e}"));
    }
    match e {
        MorphError::Coverage(_) if !aligned => CliError::Input(anyhow!("{e}; if the scan is in its own frame, try --align bestfit")),
        MorphError::Coverage(_) => CliError::Input(anyhow!("{e}")),
        MorphError::Checkpoint(morph::checkpoint::CheckpointError::Corrupt { .. }) => CliError::Input(anyhow!("{e}")),
        MorphError::Solver { .. } => CliError::Solver(anyhow!("{e}")),
        MorphError::Checkpoint(morph::checkpoint::CheckpointError::InputsChanged { .. }) => CliError::Usage(anyhow!("{e}")),
        other => CliError::Output(anyhow!("{other}")),
    }
}

fn summary(r: &morph::MorphReport, out: &Path) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "twinmorph morph: {} nodes, {} shells ({} measured nodes), element size {:.3} mm, solver {}",
        r.nodes, r.shell_elements, r.measured_nodes, r.element_size, r.solver
    );
    let _ = writeln!(
        s,
        "perimeters: {} FE, {} scan, {} matched, {} nodes with vector BCs",
        r.perimeters.fe_perimeters, r.perimeters.scan_perimeters, r.perimeters.matched, r.perimeters.nodes_with_vectors
    );
    let _ =
        writeln!(s, "  it  stage      RMS mm      max mm      p99 mm  covered  scan→model max  normal BCs  vector BCs  Table-4  solver s");
    let _ = writeln!(s, "   0      -  {:10.5}  {:10.5}  {:10.5}  {:7}", r.initial.rms, r.initial.max, r.initial.p99, r.initial.covered);
    for it in &r.iterations {
        let _ = writeln!(
            s,
            "  {:2}  {:5}  {:10.5}  {:10.5}  {:10.5}  {:7}  {:14.4}  {:10}  {:10}  {:7}  {:8.2}{}",
            it.iteration,
            it.stage,
            it.after.rms,
            it.after.max,
            it.after.p99,
            it.after.covered,
            it.scan_to_model.max,
            it.roles.normal_bcs(),
            it.roles.perimeter_vector,
            it.quality_failures,
            it.solver_seconds,
            if it.damped_retries > 0 { format!("  (damped ×{:.3})", it.damping_factor) } else { String::new() }
        );
    }
    if let Some(a) = &r.alignment {
        let _ = writeln!(s, "{}", super::align::summary_line(a));
    }
    let t = &r.scan_to_model_regions;
    let _ = writeln!(
        s,
        "scan-to-model (every scan vertex over the model): max {:.4} mm, p99 {:.4}, RMS {:.4}; peak {:?} (interior {:.4}, outline {:.4}, corners {:.4}); {} scan vertices beside the model's outline",
        t.over_model.max, t.over_model.p99, t.over_model.rms, t.peak, t.interior_max, t.outline_max, t.corner_max, t.beyond_outline
    );
    if let Some(p) = &r.rps {
        let _ = writeln!(
            s,
            "3-2-1: moved into the reference frame ({}); largest residual {:.2e} mm over {} points; the model-frame result is beside it",
            twinmorph_morph::alignment::describe(
                &twinmorph_registration::RigidMotion::from_matrix(&p.model_to_reference)
                    .unwrap_or(twinmorph_registration::RigidMotion::IDENTITY)
            ),
            p.max_residual,
            p.points.len()
        );
    }
    let _ = writeln!(
        s,
        "stop: {:?} after {} iterations; best iteration {} written to {}/morphed.inp ({:.2} s in all)",
        r.stop,
        r.iterations.len(),
        r.best_iteration,
        out.display(),
        r.total_seconds
    );
    s
}
