//! `twinmorph solve DECK.inp`: solve the deck's static step(s) with the built-in shell solver
//! and write a CalculiX-compatible `DECK.dat` (`*NODE PRINT` U blocks), atomically.

use super::{CliError, Outcome};
use anyhow::{anyhow, bail, Context};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use twinmorph_builtin::case::{NodeBc, StaticCase};
use twinmorph_builtin::reactions::internal_forces;
use twinmorph_builtin::{dat, Engine};
use twinmorph_deck::syntax::Keyword;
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
}

/// One `*NODE PRINT` request.
#[derive(Debug, Clone, PartialEq)]
struct Print {
    nset: String,
    global: bool,
    vars: Vec<String>,
    totals: Totals,
}

/// `TOTALS=` of a `*NODE PRINT`: whether RF is followed by (or replaced with) its sum.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Totals {
    No,
    Yes,
    Only,
}

/// Accumulated prescribed DOFs and loads of one step (dense node, DOF 0..6 → value).
#[derive(Debug, Clone, Default, PartialEq)]
struct StepData {
    bcs: BTreeMap<(u32, u8), f64>,
    loads: BTreeMap<(u32, u8), f64>,
    prints: Vec<Print>,
    ignored: Vec<String>,
}

/// What the keyword blocks of the deck say, resolved to dense nodes.
#[derive(Debug, Default)]
struct Steps {
    steps: Vec<StepData>,
    /// Dense node → `*TRANSFORM` frame (rows = local axes).
    frames: HashMap<u32, [[f64; 3]; 3]>,
}

struct Resolver<'a> {
    index: &'a HashMap<i64, usize>,
    sets: HashMap<String, &'a Vec<i64>>,
}

impl Resolver<'_> {
    fn nodes(&self, field: &str) -> anyhow::Result<Vec<u32>> {
        let f = field.trim();
        if let Ok(id) = f.parse::<i64>() {
            let i = self.index.get(&id).ok_or_else(|| anyhow!("node {id} is not defined"))?;
            return Ok(vec![*i as u32]);
        }
        let set = self.sets.get(&f.to_ascii_uppercase()).ok_or_else(|| anyhow!("node set {f} is not defined"))?;
        set.iter().map(|id| self.index.get(id).map(|&i| i as u32).ok_or_else(|| anyhow!("node {id} of set {f} is not defined"))).collect()
    }
}

fn fields(line: &str) -> Vec<String> {
    line.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect()
}

fn num(s: &str) -> anyhow::Result<f64> {
    s.replace(['d', 'D'], "e").parse::<f64>().map_err(|_| anyhow!("not a number: {s}"))
}

/// DOF range of a `*BOUNDARY` type name.
fn bc_type(name: &str) -> Option<&'static [u8]> {
    Some(match name.to_ascii_uppercase().as_str() {
        "ENCASTRE" => &[1, 2, 3, 4, 5, 6],
        "PINNED" => &[1, 2, 3],
        "XSYMM" => &[1, 5, 6],
        "YSYMM" => &[2, 4, 6],
        "ZSYMM" => &[3, 4, 5],
        "XASYMM" => &[2, 3, 4],
        "YASYMM" => &[1, 3, 5],
        "ZASYMM" => &[1, 2, 6],
        _ => return None,
    })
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

fn read_steps(deck: &LoadedDeck) -> anyhow::Result<Steps> {
    let sets: HashMap<String, &Vec<i64>> = deck.flat.nsets.iter().map(|(k, v)| (k.to_ascii_uppercase(), v)).collect();
    let r = Resolver { index: &deck.flat.node_index, sets };
    let mut out = Steps::default();
    let mut base = StepData::default();
    let mut cur: Option<StepData> = None;
    for st in deck.deck.statements() {
        let block = deck.deck.block(st);
        let file = &deck.deck.files[st.file];
        let kw: &Keyword = &block.keyword;
        let at = format!("{}:{}", file.path.display(), block.line + 1);
        let data: Vec<(String, usize)> = block.data.iter().map(|&i| (file.lines[i].as_str().to_string(), i + 1)).collect();
        let ctx = |l: usize| format!("{}:{l}", file.path.display());
        match kw.name.as_str() {
            "STEP" => {
                if kw.value("NLGEOM").is_some_and(|v| v.eq_ignore_ascii_case("YES")) {
                    tracing::warn!("{at}: NLGEOM=YES ignored, the built-in solver is linear");
                }
                let mut s = out.steps.last().cloned().unwrap_or_else(|| base.clone());
                s.prints.clear();
                s.ignored.clear();
                cur = Some(s);
            }
            "ENDSTEP" => {
                if let Some(s) = cur.take() {
                    out.steps.push(s);
                }
            }
            "TRANSFORM" => {
                let nset = kw.value("NSET").ok_or_else(|| anyhow!("{at}: *TRANSFORM without NSET"))?;
                if kw.value("TYPE").is_some_and(|t| !t.eq_ignore_ascii_case("R")) {
                    bail!("{at}: only rectangular *TRANSFORM (TYPE=R) is supported by the built-in solver; use --solver calculix");
                }
                let (line, l) = data.first().ok_or_else(|| anyhow!("{at}: *TRANSFORM without data"))?;
                let v: Vec<f64> = fields(line).iter().map(|s| num(s)).collect::<anyhow::Result<_>>().with_context(|| ctx(*l))?;
                if v.len() < 6 {
                    bail!("{}: *TRANSFORM needs a and b (6 numbers)", ctx(*l));
                }
                let a = [v[0], v[1], v[2]];
                let la = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                let x = a.map(|c| c / la);
                let d = x[0] * v[3] + x[1] * v[4] + x[2] * v[5];
                let y0 = [v[3] - d * x[0], v[4] - d * x[1], v[5] - d * x[2]];
                let ly = (y0[0] * y0[0] + y0[1] * y0[1] + y0[2] * y0[2]).sqrt();
                if !(la > 0.0 && ly > 1e-12 * la) {
                    bail!("{}: *TRANSFORM vectors are zero or parallel", ctx(*l));
                }
                let y = y0.map(|c| c / ly);
                let z = [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]];
                for n in r.nodes(nset).with_context(|| at.clone())? {
                    out.frames.insert(n, [x, y, z]);
                }
            }
            "BOUNDARY" | "CLOAD" => {
                let target = cur.as_mut().unwrap_or(&mut base);
                let is_bc = kw.name == "BOUNDARY";
                if kw.value("OP").is_some_and(|v| v.eq_ignore_ascii_case("NEW")) {
                    if is_bc {
                        target.bcs.clear()
                    } else {
                        target.loads.clear()
                    }
                }
                for (line, l) in &data {
                    let f = fields(line);
                    let nodes = r.nodes(f.first().map(String::as_str).unwrap_or("")).with_context(|| ctx(*l))?;
                    if is_bc {
                        let (dofs, value): (Vec<u8>, f64) = match f.get(1).map(|s| s.parse::<u8>()) {
                            Some(Ok(first)) => {
                                let last = match f.get(2) {
                                    Some(s) => s.parse::<u8>().with_context(|| ctx(*l))?,
                                    None => first,
                                };
                                let value = match f.get(3) {
                                    Some(s) => num(s).with_context(|| ctx(*l))?,
                                    None => 0.0,
                                };
                                ((first..=last).collect(), value)
                            }
                            _ => {
                                let name = f.get(1).map(String::as_str).unwrap_or("");
                                (bc_type(name).ok_or_else(|| anyhow!("{}: unknown *BOUNDARY type {name}", ctx(*l)))?.to_vec(), 0.0)
                            }
                        };
                        for &d in &dofs {
                            if !(1..=6).contains(&d) {
                                bail!("{}: DOF {d} is not a shell/beam DOF (1..6)", ctx(*l));
                            }
                            for &n in &nodes {
                                target.bcs.insert((n, d - 1), value);
                            }
                        }
                    } else {
                        let d: u8 = f.get(1).ok_or_else(|| anyhow!("{}: *CLOAD needs a DOF", ctx(*l)))?.parse().with_context(|| ctx(*l))?;
                        let v = num(f.get(2).map(String::as_str).unwrap_or("0")).with_context(|| ctx(*l))?;
                        if !(1..=6).contains(&d) {
                            bail!("{}: DOF {d} is not a shell/beam DOF (1..6)", ctx(*l));
                        }
                        for &n in &nodes {
                            target.loads.insert((n, d - 1), v);
                        }
                    }
                }
            }
            "NODEPRINT" => {
                if let Some(s) = cur.as_mut() {
                    let nset = kw.value("NSET").ok_or_else(|| anyhow!("{at}: *NODE PRINT without NSET"))?.to_string();
                    let global = kw.value("GLOBAL").is_some_and(|v| v.eq_ignore_ascii_case("YES"));
                    let vars = data.iter().flat_map(|(l, _)| fields(l)).map(|v| v.to_ascii_uppercase()).collect();
                    let totals = match kw.value("TOTALS").map(|v| v.to_ascii_uppercase()) {
                        None => Totals::No,
                        Some(v) if v == "NO" => Totals::No,
                        Some(v) if v == "YES" => Totals::Yes,
                        Some(v) if v == "ONLY" => Totals::Only,
                        Some(v) => bail!("{at}: TOTALS={v} (expected YES, ONLY or NO)"),
                    };
                    s.prints.push(Print { nset, global, vars, totals });
                }
            }
            name if cur.is_some() && REFUSED_STEP_KEYWORDS.contains(&name) => {
                bail!("{at}: *{} is not supported by the built-in solver (linear static, *BOUNDARY and *CLOAD only); use --solver calculix or --solver abaqus", kw.raw_name.trim());
            }
            name if cur.is_some() && name != "STATIC" => {
                if let Some(s) = cur.as_mut() {
                    s.ignored.push(format!("*{} ({at})", kw.raw_name.trim()));
                }
            }
            _ => {}
        }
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
    let (loaded, model) = crate::fe_model::load_deck_and_model(&args.deck, &super::dialect::options(args.dialect, &args.deck, None, false))
        .map_err(CliError::Input)?;
    let path = args.output.clone().unwrap_or_else(|| args.deck.with_extension("dat"));
    let inputs: Vec<PathBuf> = loaded.write_files().into_iter().map(|(p, _)| p).collect();
    crate::outdir::refuse_replacing_inputs(std::slice::from_ref(&path), &inputs).map_err(|e| CliError::Usage(anyhow!("{e}")))?;
    crate::fe_model::check_node_placement(&loaded, &model).map_err(CliError::Input)?;
    crate::fe_model::check_builtin_solvable(&loaded, &model).map_err(CliError::Input)?;
    let steps = read_steps(&loaded).map_err(CliError::Input)?;
    if steps.steps.is_empty() {
        return Err(CliError::Input(anyhow!("{}: no *STEP … *END STEP to solve", args.deck.display())));
    }
    let threads = super::limits::thread_count(args.threads)?;
    let mut engine = Engine::new(threads);
    let sets: HashMap<String, &Vec<i64>> = loaded.flat.nsets.iter().map(|(k, v)| (k.to_ascii_uppercase(), v)).collect();
    let mut out = String::new();
    for (k, s) in steps.steps.iter().enumerate() {
        for i in &s.ignored {
            eprintln!("warning: step {}: {i} ignored by the built-in solver", k + 1);
        }
        let case = to_case(&model, &steps, s).map_err(CliError::Input)?;
        let sol = engine.solve(&model, &case).map_err(|e| CliError::Solver(anyhow!("{}: step {}: {e}", args.deck.display(), k + 1)))?;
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
            Some(internal_forces(&model, &sol.u).map_err(|e| CliError::Input(anyhow!("{e}")))?)
        } else {
            None
        };
        for p in &s.prints {
            let ids = sets
                .get(&p.nset.to_ascii_uppercase())
                .ok_or_else(|| CliError::Input(anyhow!("*NODE PRINT: node set {} is not defined", p.nset)))?;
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
                    ("U", _) => dat::displacement_block(&mut out, &p.nset, time, &rows(&sol.u)),
                    ("RF", Some(f)) => {
                        let rf = rows(f);
                        if p.totals != Totals::Only {
                            dat::force_block(&mut out, &p.nset, time, &rf);
                        }
                        if p.totals != Totals::No {
                            let total = std::array::from_fn(|k| rf.iter().map(|r| r.1[k]).sum());
                            dat::force_total(&mut out, &p.nset, time, total);
                        }
                    }
                    _ => eprintln!("warning: *NODE PRINT {}: {var} is not written by the built-in solver (U and RF are)", p.nset),
                }
            }
        }
    }
    crate::atomic::write_atomic(&path, out.as_bytes()).map_err(|e| CliError::Output(anyhow!("{}: {e}", path.display())))?;
    eprintln!("wrote {}", path.display());
    Ok(Outcome::Ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 2-element S4 deck of the CalculiX reference run (reference/calculix/tiny.inp):
    /// *TRANSFORM, *EQUATION with a dummy node, two steps with OP=MOD.
    const TINY: &str = "*NODE, NSET=NALL\n1, 0., 0., 0.\n2, 10., 0., 0.\n3, 20., 0., 1.\n4, 0., 10., 0.\n5, 10., 10., 0.\n6, 20., 10., 1.\n*NODE\n100, 0., 0., 0.\n*ELEMENT, TYPE=S4, ELSET=EALL\n1, 1, 2, 5, 4\n2, 2, 3, 6, 5\n*NSET, NSET=LEFT\n1, 4\n*NSET, NSET=T5\n5\n*TRANSFORM, NSET=T5, TYPE=R\n0., 0., 1., 1., 0., 0.\n*EQUATION\n3\n2, 3, 1., 2, 1, 0.1, 100, 1, -0.25\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=EALL, MATERIAL=STEEL\n1.\n*STEP\n*STATIC\n*BOUNDARY\nLEFT, 1, 3, 0.\n3, 1, 3, 0.01\n6, 1, 1, 0.\n6, 2, 2, 0.\n6, 3, 3, -0.02\n5, 1, 1, 0.05\n100, 1, 1, 1.\n*NODE PRINT, NSET=NALL\nU\n*NODE PRINT, NSET=NALL, GLOBAL=YES\nU\n*END STEP\n*STEP\n*STATIC\n*BOUNDARY, OP=MOD\n5, 1, 1, 0.10\n3, 1, 3, 0.02\n*NODE PRINT, NSET=NALL, GLOBAL=YES\nU\n*END STEP\n";

    /// ccx 2.20's global rows for node 2 and 5 in steps 1 and 2 (reference/calculix/tiny.dat).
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
        run(SolveArgs { deck: path, output: None, threads: Some(1), dialect: Default::default() }).unwrap();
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
        run(SolveArgs { deck: deck.clone(), output: None, threads: Some(1), dialect: Default::default() }).unwrap();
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
    fn unsupported_step_content_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let deck = dir.path().join("d.inp");
        std::fs::write(&deck, TINY.replace("*STATIC\n*BOUNDARY\nLEFT", "*STATIC\n*DLOAD\nEALL, P, 1.\n*BOUNDARY\nLEFT")).unwrap();
        let e = run(SolveArgs { deck, output: None, threads: Some(1), dialect: Default::default() }).unwrap_err();
        assert_eq!(e.exit_code(), 3);
        assert!(e.to_string().contains("*DLOAD") && e.to_string().contains("--solver calculix"), "{e}");
    }
}
