//! `twinmorph solve DECK.inp`: solve the deck's static step(s) with the built-in shell solver
//! or ccx and write a CalculiX-compatible `DECK.dat` (`*NODE PRINT` U blocks), atomically.

use super::{CliError, Outcome};
use crate::solver_choice::{describe, first_capable_read, SolverArg, SolverKind};
use anyhow::{anyhow, bail};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use twinmorph_builtin::case::{NodeBc, StaticCase};
use twinmorph_builtin::reactions::internal_forces;
use twinmorph_builtin::{dat, Engine};
use twinmorph_deck::model::steps::{Dofs, NodePrint, NodeRef, NodeTransform, StepItem, Totals};
use twinmorph_deck::model::Src;
use twinmorph_deck::LoadedDeck;
use twinmorph_solver_api::FeModel;

#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// The deck (.inp) whose *STEP(s) to solve (linear static).
    pub deck: PathBuf,
    /// Output .dat (default: the deck path with extension .dat).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Threads for assembly (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Input dialect (default: detected from the deck, and printed).
    #[arg(long, value_enum, default_value = "auto")]
    pub dialect: super::dialect::DialectArg,
    /// The solver: `builtin`, `calculix`, or `auto` (the first of the preference order that
    /// is usable and can solve the deck; solve runs no Abaqus).
    #[arg(long, value_enum, default_value = "auto")]
    pub solver: SolverArg,
    #[command(flatten)]
    pub preference: super::solvers::SolverPreference,
    /// Wall-clock limit of the ccx run, seconds (default: scaled with the model size; see
    /// README "Timeouts").
    #[arg(long, allow_hyphen_values = true)]
    pub timeout: Option<f64>,
}

/// Accumulated prescribed DOFs and loads of one step (dense node, DOF 0..6 → value).
#[derive(Debug, Clone, Default, PartialEq)]
struct StepData {
    bcs: BTreeMap<(u32, u8), f64>,
    loads: BTreeMap<(u32, u8), f64>,
    prints: Vec<NodePrint>,
    ignored: Vec<String>,
}

/// What the deck's typed step data say, resolved to dense nodes.
#[derive(Debug, Default)]
struct Steps {
    steps: Vec<StepData>,
    /// Dense node → `*TRANSFORM` frame (rows = local axes).
    frames: HashMap<u32, [[f64; 3]; 3]>,
}

struct Resolver<'a> {
    deck: &'a LoadedDeck,
    sets: HashMap<String, &'a Vec<i64>>,
}

impl Resolver<'_> {
    fn at(&self, src: Src) -> String {
        self.deck.deck.location(src.file, src.line).to_string()
    }

    fn nodes(&self, target: &NodeRef, src: Src) -> anyhow::Result<Vec<u32>> {
        let dense = |id: &i64| self.deck.flat.node_index.get(id).map(|&i| i as u32);
        match target {
            NodeRef::Id(id) => Ok(vec![dense(id).ok_or_else(|| anyhow!("{}: node {id} is not defined", self.at(src)))?]),
            NodeRef::Set(name) => {
                let set = self.sets.get(name).ok_or_else(|| anyhow!("{}: node set {name} is not defined", self.at(src)))?;
                set.iter().map(|id| dense(id).ok_or_else(|| anyhow!("{}: node {id} of set {name} is not defined", self.at(src)))).collect()
            }
            // a deck without that instance may name a set so (ccx set names may hold a dot)
            NodeRef::InstanceId(inst, label) => match self.deck.flat.instance_id(inst, *label, true) {
                Some(g) => Ok(vec![dense(&g).ok_or_else(|| anyhow!("{}: node {label} of instance {inst} is not defined", self.at(src)))?]),
                None => self.nodes(&NodeRef::Set(format!("{inst}.{label}")), src),
            },
        }
    }

    /// The local axes of a rectangular `*TRANSFORM` (rows x, y, z).
    fn frame(&self, t: &NodeTransform) -> anyhow::Result<[[f64; 3]; 3]> {
        use twinmorph_geom::vec::{cross, dot, norm, scale, sub};
        if t.kind != 'R' {
            bail!("{}: only rectangular *TRANSFORM (TYPE=R) is supported by the built-in solver; use --solver calculix", self.at(t.src));
        }
        let la = norm(t.a);
        let x = scale(t.a, 1.0 / la);
        let y0 = sub(t.b, scale(x, dot(x, t.b)));
        let ly = norm(y0);
        if !(la > 0.0 && ly > 1e-12 * la) {
            bail!("{}: *TRANSFORM vectors are zero or parallel", self.at(t.src));
        }
        let y = scale(y0, 1.0 / ly);
        Ok([x, y, cross(x, y)])
    }
}

const REFUSED_STEP_KEYWORDS: &[&str] = &[
    "DLOAD",
    "DSLOAD",
    "TEMPERATURE",
    "DFLUX",
    "CFLUX",
    "FILM",
    "RADIATE",
    "FREQUENCY",
    "BUCKLE",
    "DYNAMIC",
    "HEATTRANSFER",
    "COUPLEDTEMPERATURE-DISPLACEMENT",
    "VISCO",
    "MODALDYNAMIC",
    "STEADYSTATEDYNAMICS",
    "CONTACTPAIR",
    "MODELCHANGE",
    "CHANGEFRICTION",
    "GRAVITY",
];

/// Adds one `*BOUNDARY`/`*CLOAD`/`*NODE PRINT` block to what a step prescribes.
fn apply(r: &Resolver<'_>, item: &StepItem, target: &mut StepData) -> anyhow::Result<()> {
    let check = |d: u8, src: Src| {
        if (1..=6).contains(&d) {
            Ok(d - 1)
        } else {
            Err(anyhow!("{}: DOF {d} is not a shell/beam DOF (1..6)", r.at(src)))
        }
    };
    match item {
        StepItem::Boundary(b) => {
            if b.op_new {
                target.bcs.clear();
            }
            for rec in &b.records {
                let dofs: Vec<u8> = match &rec.dofs {
                    Dofs::Range(first, last) => (*first..=*last).collect(),
                    Dofs::Type(name) => {
                        super::ccx_text::bc_type(name).ok_or_else(|| anyhow!("{}: unknown *BOUNDARY type {name}", r.at(rec.src)))?.to_vec()
                    }
                };
                let value = if matches!(rec.dofs, Dofs::Type(_)) { 0.0 } else { rec.value };
                for n in r.nodes(&rec.target, rec.src)? {
                    for &d in &dofs {
                        target.bcs.insert((n, check(d, rec.src)?), value);
                    }
                }
            }
        }
        StepItem::Cload(c) => {
            if c.op_new {
                target.loads.clear();
            }
            for rec in &c.records {
                let d = check(rec.dof, rec.src)?;
                for n in r.nodes(&rec.target, rec.src)? {
                    target.loads.insert((n, d), rec.value);
                }
            }
        }
        StepItem::NodePrint(p) => target.prints.push(p.clone()),
        StepItem::Unreadable(e) => return Err(anyhow!("{e}")),
    }
    Ok(())
}

fn read_steps(deck: &LoadedDeck) -> anyhow::Result<Steps> {
    let sets: HashMap<String, &Vec<i64>> = deck.flat.nsets.iter().map(|(k, v)| (k.to_ascii_uppercase(), v)).collect();
    let r = Resolver { deck, sets };
    let model = &deck.model;
    let mut out = Steps::default();
    for t in &model.transforms {
        let frame = r.frame(t)?;
        for n in r.nodes(&NodeRef::Set(t.nset.clone()), t.src)? {
            out.frames.insert(n, frame);
        }
    }
    // a loading block without data lines (`*DLOAD, OP=NEW` to clear loads) changes nothing
    let with_data: std::collections::HashSet<(usize, usize)> =
        deck.deck.read_order().blocks.iter().filter(|b| !b.data.is_empty()).map(|b| (b.stmt.file, deck.deck.block(b.stmt).line)).collect();
    let mut base = StepData::default();
    for item in model.initial.iter().filter(|i| !matches!(i, StepItem::NodePrint(_))) {
        apply(&r, item, &mut base)?;
    }
    for step in &model.steps {
        if step.nlgeom {
            tracing::warn!("{}: NLGEOM=YES ignored, the built-in solver is linear", r.at(step.src));
        }
        let mut s = out.steps.last().cloned().unwrap_or_else(|| base.clone());
        s.prints.clear();
        s.ignored.clear();
        for (name, &src) in step.keywords.iter().zip(&step.keyword_sites) {
            let raw = deck.model.keyword_name(name);
            if REFUSED_STEP_KEYWORDS.contains(&name.as_str()) && with_data.contains(&(src.file, src.line)) {
                bail!(
                    "{}: *{raw} is not supported by the built-in solver (linear static, *BOUNDARY and *CLOAD only); use --solver calculix or --solver abaqus",
                    r.at(src)
                );
            }
            if !matches!(name.as_str(), "STATIC" | "BOUNDARY" | "CLOAD" | "NODEPRINT") {
                s.ignored.push(format!("*{raw} ({})", r.at(src)));
            }
        }
        for item in &step.items {
            apply(&r, item, &mut s)?;
        }
        out.steps.push(s);
    }
    Ok(out)
}

/// The engine's load case for a step: prescribed DOFs merged per node (in the `*TRANSFORM`
/// frame where one applies), forces rotated to global axes.
fn to_case(model: &FeModel, steps: &Steps, s: &StepData) -> anyhow::Result<StaticCase> {
    let mut bcs: BTreeMap<u32, NodeBc> = BTreeMap::new();
    for (&(n, d), &v) in &s.bcs {
        let bc = bcs.entry(n).or_default();
        if let Some(f) = steps.frames.get(&n) {
            if d >= 3 {
                bail!(
                    "node {}: rotational *BOUNDARY on a *TRANSFORMed node is not supported by the built-in solver",
                    model.node_ids[n as usize]
                );
            }
            bc.frame = Some(*f);
        }
        bc.fixed[d as usize] = Some(v);
    }
    let mut forces: BTreeMap<u32, [f64; 6]> = BTreeMap::new();
    for (&(n, d), &v) in &s.loads {
        let f = forces.entry(n).or_default();
        match (steps.frames.get(&n), d < 3) {
            (Some(r), true) => (0..3).for_each(|k| f[k] += r[d as usize][k] * v),
            (Some(_), false) => bail!("node {}: moments on a *TRANSFORMed node are not supported", model.node_ids[n as usize]),
            (None, _) => f[d as usize] += v,
        }
    }
    Ok(StaticCase { bcs: bcs.into_iter().collect(), forces: forces.into_iter().collect() })
}

pub fn run(args: SolveArgs) -> Result<Outcome, CliError> {
    let threads = super::limits::thread_count(args.threads)?;
    // a bad --timeout is a usage error whichever solver then runs
    super::limits::solve_timeout(args.timeout, 0)?;
    let candidates = candidates(&args, threads)?;
    let path = args.output.clone().unwrap_or_else(|| args.deck.with_extension("dat"));
    // each solver judges the deck as read in its own dialect (the built-in solver's: detected)
    let (chosen, tried) = first_capable_read(
        candidates,
        |reader| load(&args, &path, reader),
        |kind, l: &Loaded| match kind {
            SolverKind::Builtin => builtin_can_solve(&l.deck, &l.model).map(|_| ()).map_err(|e| format!("{e:#}")),
            SolverKind::Calculix => crate::fe_model::check_calculix_solvable(&l.deck, &l.model).map_err(|e| e.to_string()),
            _ => Ok(()),
        },
    )?;
    let Some((kind, l)) = chosen else {
        let why = tried.iter().filter_map(|s| s.skipped.as_deref().or(s.reason.as_deref())).collect::<Vec<_>>().join("; ");
        return Err(CliError::Input(anyhow!("{why}")));
    };
    eprintln!("{}\n{}", describe(kind, args.solver, &tried), l.dialect_note);
    if let Some(w) = crate::fe_model::point_weld_warning(&l.model, kind) {
        eprintln!("warning: {w}");
    }
    match kind {
        SolverKind::Calculix => solve_calculix(&l.deck, &l.model, &path, threads, args.timeout),
        _ => {
            let steps = builtin_can_solve(&l.deck, &l.model).map_err(CliError::Input)?;
            solve_builtin(&args, &l.deck, &l.model, &steps, &path, threads)
        }
    }
}

/// The deck as one reader reads it.
struct Loaded {
    deck: LoadedDeck,
    model: FeModel,
    dialect_note: String,
}

/// Reads the deck for `reader`, refused when the output would replace an input or there is
/// no step to solve.
fn load(args: &SolveArgs, path: &std::path::Path, reader: Option<twinmorph_deck::Dialect>) -> Result<Loaded, CliError> {
    let (opts, dialect_note) = super::dialect::options_noted(args.dialect, &args.deck, reader, false);
    let (deck, model) = crate::fe_model::load_deck_and_model(&args.deck, &opts).map_err(|e| {
        eprintln!("{dialect_note}");
        CliError::Input(e.into())
    })?;
    let inputs: Vec<PathBuf> = deck.write_files().into_iter().map(|(p, _)| p).collect();
    crate::outdir::refuse_replacing_inputs(&[path.to_path_buf()], &inputs).map_err(|e| CliError::Usage(anyhow!("{e}")))?;
    crate::fe_model::check_node_placement(&deck, &model).map_err(|e| CliError::Input(e.into()))?;
    if deck.model.steps.is_empty() {
        return Err(CliError::Input(anyhow!("{}: no *STEP … *END STEP to solve", args.deck.display())));
    }
    Ok(Loaded { deck, model, dialect_note })
}

/// The solvers `solve` may use: a named one (built-in or ccx), or those of the order.
fn candidates(args: &SolveArgs, threads: usize) -> Result<Vec<(SolverKind, twinmorph_morph::report::SolverStatus)>, CliError> {
    let wait = args.preference.licence_wait()?;
    let usable_here = |k: SolverKind| (k, super::solvers::probe(k, threads, wait, true));
    match args.solver.named() {
        Some(SolverKind::Abaqus) => Err(CliError::Usage(anyhow!("twinmorph solve runs the built-in solver or ccx, not Abaqus"))),
        Some(k) => {
            let (k, s) = usable_here(k);
            match &s.reason {
                Some(why) if s.program.is_none() => Err(CliError::Usage(anyhow!("{} solver unavailable: {why}", k.id()))),
                _ => Ok(vec![(k, twinmorph_morph::report::SolverStatus { usable: true, ..s })]),
            }
        }
        None => {
            let (order, from) = args.preference.order()?;
            let order: Vec<SolverKind> = order.into_iter().filter(|&k| k != SolverKind::Abaqus).collect();
            if order.is_empty() {
                return Err(CliError::Usage(anyhow!(
                    "the solver order ({from}) names neither builtin nor calculix, the solvers of twinmorph solve"
                )));
            }
            Ok(order.into_iter().map(usable_here).collect())
        }
    }
}

/// The deck's steps as the built-in solver reads them, or why it cannot solve the deck.
fn builtin_can_solve(loaded: &LoadedDeck, model: &FeModel) -> anyhow::Result<Steps> {
    crate::fe_model::check_builtin_solvable(loaded, model)?;
    let steps = read_steps(loaded)?;
    if steps.steps.is_empty() {
        bail!("no *STEP … *END STEP the built-in solver can read");
    }
    for s in &steps.steps {
        to_case(model, &steps, s)?;
    }
    Ok(steps)
}

/// Abaqus' print control, which ccx does not read (it warns, and the adapter then takes the
/// deck as not read as written): left out of the deck ccx gets, with a warning.
const CCX_LEAVES_OUT: &[&str] = &["PREPRINT"];

/// Run the whole deck (includes inlined) with ccx in a scratch directory; its `.dat` becomes the output.
fn solve_calculix(
    loaded: &LoadedDeck,
    model: &FeModel,
    path: &std::path::Path,
    threads: usize,
    timeout: Option<f64>,
) -> Result<Outcome, CliError> {
    let nodes = model.coords.len();
    let files = loaded.write_files();
    let counts = &loaded.model.keyword_counts;
    let left_out: Vec<&str> = CCX_LEAVES_OUT.iter().copied().filter(|k| counts.get(*k).is_some_and(|&n| n > 0)).collect();
    let text = if files.len() == 1 && !loaded.has_parts() && !loaded.is_parametrized() && left_out.is_empty() {
        String::from_utf8_lossy(&files[0].1).into_owned()
    } else {
        for k in &left_out {
            let site = crate::fe_model::first_site(loaded, k);
            let at = site.map(|(file, line)| format!("{}: ", loaded.deck.location(file, line))).unwrap_or_default();
            let name = loaded.model.keyword_name(k);
            eprintln!("warning: {at}*{name} (x{}) left out of the deck ccx gets: ccx does not read it", counts[*k]);
        }
        let (mut text, mut omitted) = loaded.flat_model_deck_leaving_out(&left_out);
        let (steps, unresolved) = loaded.steps_text();
        text.push_str(&steps);
        omitted.extend(unresolved);
        for o in omitted {
            eprintln!("warning: {o}");
        }
        text
    };
    let (text, notes) = super::ccx_text::for_ccx(&text);
    for n in notes {
        eprintln!("note: {n}");
    }
    let text = super::ccx_text::rigid_bodies_for_ccx(&text, &super::ccx_text::rigid_bodies(model, false), &model.coords);
    let scratch = tempfile::Builder::new()
        .prefix("twinmorph-solve-")
        .tempdir()
        .map_err(|e| CliError::Output(anyhow!("cannot make a scratch directory: {e}")))?;
    let limits = twinmorph_solver_api::Limits { threads, timeout: super::limits::solve_timeout(timeout, nodes)?, ..Default::default() };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Output(anyhow!("cannot start the runtime: {e}")))?;
    let dat = rt.block_on(async {
        let _ = twinmorph_solver_api::runner::forward_termination_signals();
        twinmorph_calculix::CalculixSolver::new().run_deck(scratch.path(), "deck", text, &limits).await
    });
    let dat = dat.map_err(|e| match e {
        twinmorph_solver_api::SolveError::TimedOut { .. } => CliError::Timeout(anyhow!("ccx: {e}")),
        twinmorph_solver_api::SolveError::Interrupted => CliError::Interrupted(format!("ccx: {e}")),
        _ => CliError::Solver(anyhow!("ccx: {e}")),
    })?;
    crate::atomic::write_atomic(path, dat.as_bytes()).map_err(|e| CliError::Output(anyhow!("{}: {e}", path.display())))?;
    eprintln!("wrote {}", path.display());
    Ok(Outcome::Ok)
}

fn solve_builtin(
    args: &SolveArgs,
    loaded: &LoadedDeck,
    model: &FeModel,
    steps: &Steps,
    path: &std::path::Path,
    threads: usize,
) -> Result<Outcome, CliError> {
    let mut engine = Engine::new(threads);
    let sets: HashMap<String, &Vec<i64>> = loaded.flat.nsets.iter().map(|(k, v)| (k.to_ascii_uppercase(), v)).collect();
    let mut out = String::new();
    for (k, s) in steps.steps.iter().enumerate() {
        for i in &s.ignored {
            eprintln!("warning: step {}: {i} ignored by the built-in solver", k + 1);
        }
        let case = to_case(model, steps, s).map_err(CliError::Input)?;
        let sol = engine.solve(model, &case).map_err(|e| CliError::Solver(anyhow!("{}: step {}: {e}", args.deck.display(), k + 1)))?;
        let st = &sol.stats;
        eprintln!(
            "step {}: {} DOF, L {} values, assembly {:.3} s, symbolic {:.3} s{}, numeric {:.3} s, solve {:.3} s, {:.1} MB",
            k + 1,
            st.ndof,
            st.nnz_l,
            st.assembly.as_secs_f64(),
            st.symbolic.as_secs_f64(),
            if st.symbolic_reused { " (reused)" } else { "" },
            st.numeric.as_secs_f64(),
            st.solve.as_secs_f64(),
            st.bytes as f64 / 1e6
        );
        let time = (k + 1) as f64; // total time with the default step period 1.0
        let forces = if s.prints.iter().any(|p| p.vars.iter().any(|v| v == "RF")) {
            Some(internal_forces(model, &sol.u).map_err(|e| CliError::Input(anyhow!("{e}")))?)
        } else {
            None
        };
        for p in &s.prints {
            let at = loaded.deck.location(p.src.file, p.src.line);
            let nset = p
                .nset
                .as_deref()
                .ok_or_else(|| CliError::Input(anyhow!("{at}: *NODE PRINT without NSET= (the built-in solver prints node sets)")))?;
            let ids = sets.get(nset).ok_or_else(|| CliError::Input(anyhow!("{at}: *NODE PRINT: node set {nset} is not defined")))?;
            let mut ids: Vec<i64> = ids.to_vec();
            ids.sort_unstable();
            ids.dedup();
            let rows = |field: &[[f64; 6]]| -> Vec<(i64, [f64; 3], bool)> {
                ids.iter()
                    .filter_map(|id| loaded.flat.node_index.get(id).map(|&i| (*id, i)))
                    .map(|(id, i)| {
                        let v = field[i];
                        match (p.global, steps.frames.get(&(i as u32))) {
                            (false, Some(r)) => (id, std::array::from_fn(|a| (0..3).map(|b| r[a][b] * v[b]).sum()), true),
                            _ => (id, [v[0], v[1], v[2]], false),
                        }
                    })
                    .collect()
            };
            for var in &p.vars {
                match (var.as_str(), &forces) {
                    ("U", _) => dat::displacement_block(&mut out, nset, time, &rows(&sol.u)),
                    ("RF", Some(f)) => {
                        let rf = rows(f);
                        if p.totals != Totals::Only {
                            dat::force_block(&mut out, nset, time, &rf);
                        }
                        if p.totals != Totals::No {
                            let total = std::array::from_fn(|k| rf.iter().map(|r| r.1[k]).sum());
                            dat::force_total(&mut out, nset, time, total);
                        }
                    }
                    _ => eprintln!("warning: *NODE PRINT {}: {var} is not written by the built-in solver (U and RF are)", nset),
                }
            }
        }
    }
    crate::atomic::write_atomic(path, out.as_bytes()).map_err(|e| CliError::Output(anyhow!("{}: {e}", path.display())))?;
    eprintln!("wrote {}", path.display());
    Ok(Outcome::Ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn builtin_args(deck: PathBuf) -> SolveArgs {
        SolveArgs {
            deck,
            output: None,
            threads: Some(1),
            dialect: Default::default(),
            solver: SolverArg::Builtin,
            preference: Default::default(),
            timeout: None,
        }
    }

    /// The 2-element S4 deck of a real CalculiX 2.20 run recorded by the project (kept in
    /// solver-adapters/calculix/tests/data/tiny.inp; here without its comment line, RF and *NODE FILE
    /// requests): *TRANSFORM, *EQUATION with a dummy node, two steps with OP=MOD.
    const TINY: &str = "*NODE, NSET=NALL\n1, 0., 0., 0.\n2, 10., 0., 0.\n3, 20., 0., 1.\n4, 0., 10., 0.\n5, 10., 10., 0.\n6, 20., 10., 1.\n*NODE\n100, 0., 0., 0.\n*ELEMENT, TYPE=S4, ELSET=EALL\n1, 1, 2, 5, 4\n2, 2, 3, 6, 5\n*NSET, NSET=LEFT\n1, 4\n*NSET, NSET=T5\n5\n*TRANSFORM, NSET=T5, TYPE=R\n0., 0., 1., 1., 0., 0.\n*EQUATION\n3\n2, 3, 1., 2, 1, 0.1, 100, 1, -0.25\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=EALL, MATERIAL=STEEL\n1.\n*STEP\n*STATIC\n*BOUNDARY\nLEFT, 1, 3, 0.\n3, 1, 3, 0.01\n6, 1, 1, 0.\n6, 2, 2, 0.\n6, 3, 3, -0.02\n5, 1, 1, 0.05\n100, 1, 1, 1.\n*NODE PRINT, NSET=NALL\nU\n*NODE PRINT, NSET=NALL, GLOBAL=YES\nU\n*END STEP\n*STEP\n*STATIC\n*BOUNDARY, OP=MOD\n5, 1, 1, 0.10\n3, 1, 3, 0.02\n*NODE PRINT, NSET=NALL, GLOBAL=YES\nU\n*END STEP\n";

    /// ccx 2.20's global rows for node 2 and 5 in steps 1 and 2 of that run
    /// (solver-adapters/calculix/tests/data/tiny.dat).
    const CCX: [(usize, i64, [f64; 3]); 4] = [
        (1, 2, [-9.138602e-3, -8.293981e-3, 2.509139e-1]),
        (1, 5, [-2.417766e-3, -3.228451e-3, 5.000000e-2]),
        (2, 2, [-6.176964e-3, -8.277937e-3, 2.506177e-1]),
        (2, 5, [-3.978355e-3, -1.226760e-3, 1.000000e-1]),
    ];

    /// (header, rows of (node, u, local flag)).
    type Block = (String, Vec<(i64, [f64; 3], bool)>);

    fn parse_blocks(dat: &str) -> Vec<Block> {
        let mut out: Vec<Block> = Vec::new();
        for line in dat.lines() {
            if line.starts_with(" displacements") {
                out.push((line.to_string(), Vec::new()));
            } else if let Some((_, rows)) = out.last_mut() {
                let f: Vec<&str> = line.split_whitespace().collect();
                if f.len() >= 4 {
                    let v = |i: usize| f[i].parse::<f64>().unwrap();
                    rows.push((f[0].parse().unwrap(), [v(1), v(2), v(3)], f.get(4) == Some(&"L")));
                }
            }
        }
        out
    }

    #[test]
    fn reaction_forces_are_printed_like_ccx_and_balance() {
        // ccx 2.20 on this deck prints, in this order: RF of LEFT, its total, U and RF of NALL
        let deck = "*NODE, NSET=NALL\n1, 0., 0., 0.\n2, 10., 0., 0.\n3, 20., 0., 1.\n4, 0., 10., 0.\n5, 10., 10., 0.\n6, 20., 10., 1.\n*ELEMENT, TYPE=S4, ELSET=EALL\n1, 1, 2, 5, 4\n2, 2, 3, 6, 5\n*NSET, NSET=LEFT\n1, 4\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=EALL, MATERIAL=STEEL\n1.\n*STEP\n*STATIC\n*BOUNDARY\nLEFT, 1, 6, 0.\n3, 1, 3, 0.01\n*CLOAD\n6, 3, 5.\n*NODE PRINT, NSET=LEFT, TOTALS=YES\nRF\n*NODE PRINT, NSET=NALL\nU, RF\n*END STEP\n";
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("strip.inp");
        std::fs::write(&path, deck).unwrap();
        run(builtin_args(path)).unwrap();
        let dat = std::fs::read_to_string(dir.path().join("strip.dat")).unwrap();
        let heads: Vec<&str> = dat.lines().filter(|l| l.contains(" for set ")).map(|l| l.split(" for set ").next().unwrap_or("")).collect();
        assert_eq!(heads, [" forces (fx,fy,fz)", " total force (fx,fy,fz)", " displacements (vx,vy,vz)", " forces (fx,fy,fz)"]);
        let num = |l: &str| -> Vec<f64> { l.split_whitespace().filter_map(|f| f.parse().ok()).collect() };
        let mut blocks: Vec<Vec<Vec<f64>>> = Vec::new();
        for l in dat.lines() {
            if l.contains(" for set ") {
                blocks.push(Vec::new());
            } else if let (Some(b), false) = (blocks.last_mut(), l.trim().is_empty()) {
                b.push(num(l));
            }
        }
        let total = &blocks[1][0];
        let rf = &blocks[3];
        assert_eq!(rf.len(), 6);
        let left: Vec<f64> = (1..4).map(|k| rf[0][k] + rf[3][k]).collect();
        for k in 0..3 {
            assert!((total[k] - left[k]).abs() < 1e-5 * total[k].abs().max(1.0), "total {total:?} vs rows {left:?}");
            // element forces are self-equilibrated: the reactions at LEFT and node 3 and the
            // load at node 6 sum to zero
            let sum: f64 = rf.iter().map(|r| r[k + 1]).sum();
            assert!(sum.abs() < 1e-4, "Σ RF[{k}] = {sum}");
        }
        assert!((rf[5][3] - 5.0).abs() < 1e-6, "the *CLOAD shows at node 6: {:?}", rf[5]);
        for free in [1, 4] {
            assert!(rf[free][1..].iter().all(|v| v.abs() < 1e-9), "free node {}: {:?}", rf[free][0], rf[free]);
        }
    }

    #[test]
    fn tiny_deck_matches_ccx_within_half_a_percent() {
        let dir = tempfile::tempdir().unwrap();
        let deck = dir.path().join("tiny.inp");
        std::fs::write(&deck, TINY).unwrap();
        run(builtin_args(deck.clone())).unwrap();
        let dat = std::fs::read_to_string(dir.path().join("tiny.dat")).unwrap();
        let blocks = parse_blocks(&dat);
        assert_eq!(blocks.len(), 3);
        assert!(blocks[0].0.ends_with("for set NALL and time  0.1000000E+01"));
        assert!(blocks[2].0.ends_with("time  0.2000000E+01"));
        // local output of the transformed node: local x = global z, prescribed 0.05 exactly
        let n5 = blocks[0].1.iter().find(|r| r.0 == 5).unwrap();
        assert!(n5.2 && n5.1[0] == 5.0e-2);
        assert_eq!(blocks[0].1.len(), 6, "the dummy node 100 is not in NALL");
        let umax = 0.2509139;
        for (step, id, want) in CCX {
            let rows = &blocks[if step == 1 { 1 } else { 2 }].1;
            let got = rows.iter().find(|r| r.0 == id).unwrap().1;
            for k in 0..3 {
                assert!((got[k] - want[k]).abs() < 5e-3 * umax, "step {step} node {id}: {got:?} vs ccx {want:?}");
            }
            if id == 2 {
                // the *EQUATION u3 + 0.1 u1 = 0.25 holds to output precision
                assert!((got[2] + 0.1 * got[0] - 0.25).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn a_bad_timeout_is_a_usage_error_with_either_solver() {
        let dir = tempfile::tempdir().unwrap();
        let deck = dir.path().join("tiny.inp");
        std::fs::write(&deck, TINY).unwrap();
        for solver in [SolverArg::Builtin, SolverArg::Calculix] {
            let e = run(SolveArgs { timeout: Some(-1.0), solver, ..builtin_args(deck.clone()) }).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{e}");
            assert!(e.to_string().contains("--timeout must be > 0"), "{e}");
        }
    }

    #[test]
    fn unsupported_step_content_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let deck = dir.path().join("d.inp");
        std::fs::write(&deck, TINY.replace("*STATIC\n*BOUNDARY\nLEFT", "*STATIC\n*DLOAD\nEALL, P, 1.\n*BOUNDARY\nLEFT")).unwrap();
        let e = run(builtin_args(deck)).unwrap_err();
        assert_eq!(e.exit_code(), 3);
        assert!(e.to_string().contains("*DLOAD") && e.to_string().contains("--solver calculix"), "{e}");
    }
}
