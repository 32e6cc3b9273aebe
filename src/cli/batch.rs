//! `twinmorph batch PARTS.csv -o OUT`: a series of morphs, run here N at a time or as a SLURM
//! array job (`--slurm [--submit [--wait]]`), then `OUT/summary.csv`, `summary.json` and the
//! series statistics (`--collect OUT` makes them from whatever has finished).

use super::{CliError, Outcome};
use crate::batch::parts::{morph_args, parse_parts, BatchDefaults, Part};
use crate::batch::sbatch::{sbatch_script, SlurmOptions};
use crate::batch::summary::{mean_and_sigma, summary_csv, summary_row, PartOutcome, SummaryRow};
use anyhow::anyhow;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct BatchArgs {
    /// The parts: CSV with columns name,model,scan and optional params, measured (blank-separated
    /// element sets), solver, align, abaqus_mp_mode, abaqus_memory. Paths are relative to the CSV.
    pub parts: Option<PathBuf>,
    /// Output directory: OUT/NAME per part, OUT/summary.csv, summary.json, series.vtu.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Morphs run at a time here; each gets (cores / N) threads.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Solver of the rows that name none (default: auto).
    #[arg(long)]
    pub solver: Option<String>,
    /// Abaqus `mp_mode` (threads or mpi) of the rows that name none.
    #[arg(long)]
    pub abaqus_mp_mode: Option<String>,
    /// Abaqus `memory` (e.g. "90%" or "16 gb") of the rows that name none.
    #[arg(long)]
    pub abaqus_memory: Option<String>,
    /// Write OUT/twinmorph.sbatch, a SLURM array job with one task per part, instead of running.
    #[arg(long)]
    pub slurm: bool,
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// Time limit per task (sbatch --time, e.g. 02:00:00).
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
    /// Cores per task; each morph runs with this many threads.
    #[arg(long, requires = "slurm", default_value_t = 1)]
    pub cpus_per_task: usize,
    #[arg(long, requires = "slurm")]
    pub mem: Option<String>,
    /// A file whose `#SBATCH` lines and setup commands (e.g. `module load abaqus`) go into the script.
    #[arg(long, requires = "slurm")]
    pub sbatch_template: Option<PathBuf>,
    /// Submit the script with sbatch.
    #[arg(long, requires = "slurm")]
    pub submit: bool,
    /// Wait for the submitted job to end, then write the summary.
    #[arg(long, requires = "submit")]
    pub wait: bool,
    /// Build the summary of an earlier batch's OUT from the parts that have finished.
    #[arg(long, value_name = "OUT", conflicts_with_all = ["parts", "output", "slurm"])]
    pub collect: Option<PathBuf>,
}

const PARTS_JSON: &str = "parts.json";

fn input(e: impl std::fmt::Display) -> CliError {
    CliError::Input(anyhow!("{e}"))
}

fn output(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::Output(anyhow!("{}: {e}", path.display()))
}

pub fn run(args: BatchArgs) -> Result<Outcome, CliError> {
    if let Some(out) = &args.collect {
        let parts = read_parts_json(out)?;
        return summarize(&parts, out, &[]);
    }
    let csv = args.parts.as_deref().ok_or_else(|| CliError::Usage(anyhow!("give PARTS.csv (or --collect OUT)")))?;
    let out = args.output.as_deref().ok_or_else(|| CliError::Usage(anyhow!("give the output directory with -o OUT")))?;
    if args.jobs == 0 {
        return Err(CliError::Usage(anyhow!("--jobs must be at least 1")));
    }
    if args.submit && twinmorph_solver_api::launcher::find_program("sbatch", std::env::var_os("PATH").as_deref()).is_none() {
        return Err(CliError::Usage(anyhow!("--submit: sbatch is not on PATH (write the script alone with --slurm)")));
    }
    let parts = read_parts(csv)?;
    std::fs::create_dir_all(out.join("logs")).map_err(|e| output(out, e))?;
    std::fs::create_dir_all(out.join("status")).map_err(|e| output(out, e))?;
    let out = std::fs::canonicalize(out).map_err(|e| output(out, e))?;
    let _lock = crate::outdir::OutputLock::acquire(&out).map_err(|e| CliError::Output(anyhow!("{e}")))?;
    let json = serde_json::to_vec_pretty(&parts).unwrap_or_default();
    crate::atomic::write_atomic(&out.join(PARTS_JSON), &json).map_err(|e| output(&out.join(PARTS_JSON), e))?;
    let defaults = BatchDefaults {
        solver: args.solver.clone(),
        abaqus_mp_mode: args.abaqus_mp_mode.clone(),
        abaqus_memory: args.abaqus_memory.clone(),
    };
    if args.slurm {
        return slurm(&args, &parts, &out, &defaults);
    }
    let threads = (super::limits::available_cores() / args.jobs).max(1);
    let (measured, interrupted) = run_local(&parts, &out, args.jobs, threads, &defaults)?;
    let outcome = summarize(&parts, &out, &measured)?;
    if interrupted {
        return Err(CliError::Interrupted(
            "batch interrupted: the parts that ran were stopped and keep their checkpoints; rerun the same command to continue".into(),
        ));
    }
    Ok(outcome)
}

/// PARTS.csv read, every path made absolute and checked (tasks may run on other hosts).
fn read_parts(csv: &Path) -> Result<Vec<Part>, CliError> {
    let text = std::fs::read_to_string(csv).map_err(|e| input(format!("cannot read {}: {e}", csv.display())))?;
    let mut parts = parse_parts(&text, csv).map_err(input)?;
    for p in &mut parts {
        let line = p.line;
        let at = |what: &str, path: &Path, e: std::io::Error| {
            input(format!("{}:{line}: {what} {} does not exist ({e})", csv.display(), path.display()))
        };
        p.model = std::fs::canonicalize(&p.model).map_err(|e| at("model", &p.model, e))?;
        p.scan = std::fs::canonicalize(&p.scan).map_err(|e| at("scan", &p.scan, e))?;
        if let Some(params) = &p.params {
            p.params = Some(std::fs::canonicalize(params).map_err(|e| at("params", params, e))?);
        }
    }
    Ok(parts)
}

fn read_parts_json(out: &Path) -> Result<Vec<Part>, CliError> {
    let path = out.join(PARTS_JSON);
    let text = std::fs::read_to_string(&path).map_err(|e| input(format!("{}: not a batch output ({e})", path.display())))?;
    serde_json::from_str(&text).map_err(|e| input(format!("{}: {e}", path.display())))
}

struct Running {
    index: usize,
    child: Child,
    started: Instant,
}

/// Run the parts here, `jobs` at a time, each morph in a process group of its own with its
/// log in OUT/logs/NAME.log. SIGINT/SIGTERM stop the running morphs (they checkpoint) and
/// start no more. Returns the wall time of each part that ran, and whether it was stopped.
fn run_local(
    parts: &[Part],
    out: &Path,
    jobs: usize,
    threads: usize,
    defaults: &BatchDefaults,
) -> Result<(Vec<(usize, f64)>, bool), CliError> {
    let exe = std::env::current_exe().map_err(|e| CliError::Output(anyhow!("cannot find the twinmorph binary: {e}")))?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| CliError::Output(anyhow!("cannot start the runtime: {e}")))?;
    rt.block_on(async { twinmorph_solver_api::forward_termination_signals() })
        .map_err(|e| CliError::Output(anyhow!("cannot watch signals: {e}")))?;
    let cancel = twinmorph_solver_api::CancelToken::global().clone();
    let (mut next, mut running, mut wall, mut stopped) = (0, Vec::<Running>::new(), Vec::new(), false);
    loop {
        while running.len() < jobs && next < parts.len() && !cancel.is_cancelled() {
            running.push(start_part(&exe, &parts[next], next, out, threads, defaults)?);
            next += 1;
        }
        if running.is_empty() {
            break;
        }
        if cancel.is_cancelled() && !stopped {
            stopped = true;
            for r in &running {
                twinmorph_solver_api::runner::terminate_group(r.child.id());
            }
        }
        std::thread::sleep(Duration::from_millis(50));
        let mut k = 0;
        while k < running.len() {
            match running[k].child.try_wait() {
                Ok(Some(status)) => {
                    let r = running.swap_remove(k);
                    let code = status.code().unwrap_or(128 + std::os::unix::process::ExitStatusExt::signal(&status).unwrap_or(0));
                    write_status(out, &parts[r.index].name, code)?;
                    wall.push((r.index, r.started.elapsed().as_secs_f64()));
                }
                _ => k += 1,
            }
        }
    }
    Ok((wall, cancel.is_cancelled()))
}

fn start_part(exe: &Path, part: &Part, index: usize, out: &Path, threads: usize, defaults: &BatchDefaults) -> Result<Running, CliError> {
    use std::os::unix::process::CommandExt;
    let log_path = out.join("logs").join(format!("{}.log", part.name));
    let log = std::fs::File::create(&log_path).map_err(|e| output(&log_path, e))?;
    let err = log.try_clone().map_err(|e| output(&log_path, e))?;
    let _ = std::fs::remove_file(out.join("status").join(format!("{}.exit", part.name)));
    let child = Command::new(exe)
        .args(morph_args(part, out, threads, defaults))
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err)
        .process_group(0)
        .spawn()
        .map_err(|e| CliError::Output(anyhow!("cannot start the morph of {}: {e}", part.name)))?;
    eprintln!("batch: started {} ({threads} thread(s))", part.name);
    Ok(Running { index, child, started: Instant::now() })
}

fn write_status(out: &Path, name: &str, code: i32) -> Result<(), CliError> {
    let path = out.join("status").join(format!("{name}.exit"));
    crate::atomic::write_atomic(&path, format!("{code}\n").as_bytes()).map_err(|e| output(&path, e))
}

/// What each part left: its exit status file, report.json, and its log's error line.
fn part_outcome(part: &Part, out: &Path, wall: Option<f64>) -> PartOutcome {
    let exit_code =
        std::fs::read_to_string(out.join("status").join(format!("{}.exit", part.name))).ok().and_then(|t| t.trim().parse().ok());
    let report = std::fs::read(out.join(&part.name).join("report.json")).ok().and_then(|b| serde_json::from_slice(&b).ok());
    let log = std::fs::read_to_string(out.join("logs").join(format!("{}.log", part.name))).unwrap_or_default();
    let error = log.lines().rev().find(|l| l.starts_with("error:")).map(str::to_string);
    // A report left by an earlier, finished run of a part that has not finished again is stale.
    let report = if exit_code.is_some() { report } else { None };
    PartOutcome { name: part.name.clone(), exit_code, report, error, seconds: wall }
}

/// Write summary.csv, summary.json, summary.html and, when all parts share one model,
/// series.vtu. The exit code is 0 when every part converged, else 1.
fn summarize(parts: &[Part], out: &Path, wall: &[(usize, f64)]) -> Result<Outcome, CliError> {
    let outcomes: Vec<PartOutcome> =
        parts.iter().enumerate().map(|(i, p)| part_outcome(p, out, wall.iter().find(|w| w.0 == i).map(|w| w.1))).collect();
    let rows: Vec<SummaryRow> = outcomes.iter().map(summary_row).collect();
    let series = series_statistics(parts, &outcomes, out);
    let series_json = match &series {
        Ok((s, _)) => serde_json::to_value(s).unwrap_or_default(),
        Err(why) => serde_json::json!({ "skipped": why }),
    };
    let json = serde_json::json!({ "parts": rows, "series": series_json });
    let csv_path = out.join("summary.csv");
    crate::atomic::write_atomic(&csv_path, summary_csv(&rows).as_bytes()).map_err(|e| output(&csv_path, e))?;
    let json_path = out.join("summary.json");
    crate::atomic::write_atomic(&json_path, &serde_json::to_vec_pretty(&json).unwrap_or_default()).map_err(|e| output(&json_path, e))?;
    write_summary_html(parts, &rows, series.as_ref().ok().map(|(_, f)| f), out)?;
    let mut text = String::new();
    for r in &rows {
        let max = r.max.map(|m| format!(", max {m:.4} mm")).unwrap_or_default();
        let why = r.message.as_deref().map(|m| format!(": {m}")).unwrap_or_default();
        text.push_str(&format!("{:<24} {}{max}{why}\n", r.name, r.status));
    }
    let converged = rows.iter().filter(|r| r.status == "converged").count();
    text.push_str(&format!("{converged} of {} parts converged; {}\n", rows.len(), csv_path.display()));
    if let Err(why) = &series {
        text.push_str(&format!("series statistics: {why}\n"));
    }
    super::exit::print_stdout(&text)?;
    Ok(if converged == rows.len() { Outcome::Ok } else { Outcome::NotConverged })
}

/// OUT/summary.html: the parts table and the series maps.
fn write_summary_html(parts: &[Part], rows: &[SummaryRow], series: Option<&SeriesFields>, out: &Path) -> Result<(), CliError> {
    let num = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_default();
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let (iterations, failures) =
                (r.iterations.map(|i| i.to_string()).unwrap_or_default(), r.quality_failures.map(|q| q.to_string()).unwrap_or_default());
            vec![
                r.name.clone(),
                r.status.clone(),
                r.exit_code.map(|c| c.to_string()).unwrap_or_default(),
                iterations,
                num(r.rms),
                num(r.max),
                num(r.p99),
                num(r.scan_to_model_max),
                failures,
                r.message.clone().unwrap_or_default(),
            ]
        })
        .collect();
    let head = ["part", "status", "exit", "iterations", "RMS mm", "max mm", "p99 mm", "scan→model max mm", "Table-4 failures", "message"];
    let table = crate::report_html::table(&head, &cells);
    let models: std::collections::BTreeSet<String> = parts.iter().map(|p| p.model.display().to_string()).collect();
    let header = vec![
        ("parts".to_string(), parts.len().to_string()),
        ("models".to_string(), models.into_iter().collect::<Vec<_>>().join(", ")),
        ("twinmorph".to_string(), env!("CARGO_PKG_VERSION").to_string()),
    ];
    let maps = series.map(|f| crate::report_html::SeriesMaps { coords: &f.coords, faces: &f.faces, mean: &f.mean, sigma: &f.sigma });
    let html = crate::report_html::series_page(&header, &table, maps).map_err(|e| CliError::Output(anyhow!("summary.html: {e}")))?;
    let path = out.join("summary.html");
    crate::atomic::write_atomic(&path, html.as_bytes()).map_err(|e| output(&path, e))
}

/// The nominal mesh and the per-node series fields, for the maps.
struct SeriesFields {
    coords: Vec<[f64; 3]>,
    faces: Vec<Vec<u32>>,
    mean: Vec<f64>,
    sigma: Vec<f64>,
}

#[derive(Debug, serde::Serialize)]
struct Series {
    parts: Vec<String>,
    nodes: usize,
    max_abs_mean_mm: f64,
    max_sigma_mm: f64,
    vtu: String,
}

/// Per node over the finished parts: mean and σ of the morphed deck's deviation from the
/// nominal model along the nominal normal, and the mean displacement; as OUT/series.vtu.
fn series_statistics(parts: &[Part], outcomes: &[PartOutcome], out: &Path) -> Result<(Series, SeriesFields), String> {
    if parts.iter().any(|p| p.model != parts[0].model) {
        return Err("the parts have different models".into());
    }
    let done: Vec<&Part> = parts
        .iter()
        .zip(outcomes)
        .filter(|(p, o)| matches!(o.exit_code, Some(0 | 1)) && out.join(&p.name).join("morphed.inp").exists())
        .map(|(p, _)| p)
        .collect();
    if done.is_empty() {
        return Err("no part has finished with a morphed deck".into());
    }
    let (opts, _) = super::dialect::options_noted(super::dialect::DialectArg::Auto, &parts[0].model, None, false);
    let (_, nominal) = crate::fe_model::load_deck_and_model(&parts[0].model, &opts).map_err(|e| e.to_string())?;
    let faces: Vec<Vec<u32>> = nominal.elements.iter().flat_map(|e| e.shell_faces()).collect();
    let normals = twinmorph_geom::normals::vertex_normals(&nominal.coords, &faces);
    let index: std::collections::HashMap<i64, usize> = nominal.node_ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    let (mut along, mut moved) = (Vec::new(), vec![[0.0; 3]; nominal.coords.len()]);
    for p in &done {
        let path = out.join(&p.name).join("morphed.inp");
        let (_, m) = crate::fe_model::load_deck_and_model(&path, &opts).map_err(|e| e.to_string())?;
        let mut field = vec![0.0; nominal.coords.len()];
        for (id, c) in m.node_ids.iter().zip(&m.coords) {
            let i = *index.get(id).ok_or_else(|| format!("{}: node {id} is not in the nominal model", path.display()))?;
            let d = twinmorph_geom::vec::sub(*c, nominal.coords[i]);
            field[i] = twinmorph_geom::vec::dot(d, normals[i]);
            (0..3).for_each(|k| moved[i][k] += d[k] / done.len() as f64);
        }
        along.push(field);
    }
    let (mean, sigma) = mean_and_sigma(&along);
    let flat: Vec<f64> = moved.iter().flatten().copied().collect();
    use twinmorph_geom::vtu::{DataArray, Values};
    let data = [
        DataArray { name: "mean_normal_deviation", components: 1, values: Values::F64(&mean) },
        DataArray { name: "sigma_normal_deviation", components: 1, values: Values::F64(&sigma) },
        DataArray { name: "mean_displacement", components: 3, values: Values::F64(&flat) },
    ];
    let mut bytes = Vec::new();
    twinmorph_geom::vtu::write_vtu(&mut bytes, &nominal.coords, &faces, &data, &[]).map_err(|e| e.to_string())?;
    let vtu = out.join("series.vtu");
    crate::atomic::write_atomic(&vtu, &bytes).map_err(|e| format!("{}: {e}", vtu.display()))?;
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let series = Series {
        parts: done.iter().map(|p| p.name.clone()).collect(),
        nodes: mean.len(),
        max_abs_mean_mm: max_abs(&mean),
        max_sigma_mm: max_abs(&sigma),
        vtu: "series.vtu".into(),
    };
    Ok((series, SeriesFields { coords: nominal.coords, faces, mean, sigma }))
}

/// Write OUT/twinmorph.sbatch; with `--submit` hand it to sbatch, with `--wait` wait for the
/// array to leave the queue and summarize.
fn slurm(args: &BatchArgs, parts: &[Part], out: &Path, defaults: &BatchDefaults) -> Result<Outcome, CliError> {
    let exe = std::env::current_exe().map_err(|e| CliError::Output(anyhow!("cannot find the twinmorph binary: {e}")))?;
    let template = match &args.sbatch_template {
        Some(p) => Some(std::fs::read_to_string(p).map_err(|e| input(format!("cannot read {}: {e}", p.display())))?),
        None => None,
    };
    if args.cpus_per_task == 0 {
        return Err(CliError::Usage(anyhow!("--cpus-per-task must be at least 1")));
    }
    let o = SlurmOptions {
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
        mem: args.mem.clone(),
        template,
    };
    let tasks: Vec<_> = parts.iter().map(|p| (p.name.clone(), morph_args(p, out, args.cpus_per_task, defaults))).collect();
    let script = out.join("twinmorph.sbatch");
    crate::atomic::write_atomic(&script, sbatch_script(&exe, &tasks, out, &o).as_bytes()).map_err(|e| output(&script, e))?;
    eprintln!("batch: wrote {} ({} array tasks)", script.display(), parts.len());
    if !args.submit {
        return Ok(Outcome::Ok);
    }
    let o = Command::new("sbatch")
        .arg("--parsable")
        .arg(&script)
        .current_dir(out)
        .output()
        .map_err(|e| CliError::Usage(anyhow!("cannot run sbatch: {e}")))?;
    let said = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let job = said.split(';').next().unwrap_or_default().to_string();
    if !o.status.success() || job.is_empty() {
        return Err(CliError::Usage(anyhow!("sbatch refused {}: {}", script.display(), String::from_utf8_lossy(&o.stderr).trim())));
    }
    crate::atomic::write_atomic(&out.join("slurm_job_id"), format!("{job}\n").as_bytes()).map_err(|e| output(out, e))?;
    eprintln!("batch: submitted job {job}");
    if !args.wait {
        return Ok(Outcome::Ok);
    }
    wait_for_job(&job)?;
    summarize(parts, out, &[])
}

/// Poll squeue until no task of `job` is queued or running (a requeued task counts).
fn wait_for_job(job: &str) -> Result<(), CliError> {
    loop {
        let o = Command::new("squeue")
            .args(["-h", "-j", job, "-o", "%i %T"])
            .output()
            .map_err(|e| CliError::Usage(anyhow!("cannot run squeue: {e}")))?;
        let listed = String::from_utf8_lossy(&o.stdout);
        // squeue refuses a job id it has forgotten: the job is over.
        if !o.status.success() || listed.trim().is_empty() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_secs(2));
    }
}
