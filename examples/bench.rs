//! Benchmark driver for `scripts/bench` (one measurement per process, so that the peak RSS
//! read from /proc belongs to that measurement alone). Prints one JSON object per run.
//!
//! ```text
//! bench solve  ELEMENTS builtin|calculix U_OUT   one morph load case on a curved S4R plate
//! bench compare U_A U_B                          max |Δu| / max |u| of two solve outputs
//! bench morph  ELEMENTS builtin|calculix OUTDIR  a whole morph of a generated bead panel
//! bench html   ELEMENTS                           the report page's maps of one field
//! ```

use std::time::Instant;
use twinmorph::cases::{self, CaseKind, ScanVariant};
use twinmorph::morph::MorphParams;
use twinmorph_solver_api::*;

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok()))
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// The docs/SOLVERS.md §3 deck: a gently curved (R = 2000 mm) S4R plate of n×n 2 mm elements,
/// tilted in space; perimeter fully prescribed (a small rigid motion), every 4th interior
/// node in each direction a normal displacement (a smooth bump).
fn plate(n: usize) -> (FeModel, String, LoadCase, Vec<[f64; 3]>) {
    let (h, r) = (2.0, 2000.0);
    let rot = |p: [f64; 3]| {
        let (a, b) = (0.3f64, 0.2f64);
        let (x, y, z) = (p[0], p[1] * a.cos() - p[2] * a.sin(), p[1] * a.sin() + p[2] * a.cos());
        [x * b.cos() + z * b.sin(), y, -x * b.sin() + z * b.cos()]
    };
    let mut m = FeModel {
        materials: vec![Material { name: "STEEL".into(), young: Some(210_000.0), poisson: Some(0.3), other_behaviours: vec![] }],
        properties: vec![Property::Shell { thickness: 1.0, material: Some(0), offset: 0.0, opaque: false, elset: "EALL".into() }],
        ..Default::default()
    };
    let span = n as f64 * h;
    let mut normals = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 * h - span / 2.0, j as f64 * h - span / 2.0);
            let z = r - (r * r - x * x).sqrt();
            m.node_ids.push((j * (n + 1) + i + 1) as i64);
            m.coords.push(rot([x, y, z]));
            let nz = [-x / r, 0.0, ((r * r - x * x).sqrt()) / r];
            normals.push(rot(nz));
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            m.elements.push(Element {
                id: (j * n + i + 1) as i64,
                type_name: "S4R".into(),
                family: ElementFamily::Shell4,
                nodes: vec![id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)],
                property: Some(0),
            });
        }
    }
    let mut load = LoadCase::default();
    for j in 0..=n {
        for i in 0..=n {
            let k = id(i, j);
            let p = m.coords[k as usize];
            let edge = i == 0 || j == 0 || i == n || j == n;
            if edge {
                let w = [0.0, 0.0, 1e-4];
                let u = [0.1 + w[1] * p[2] - w[2] * p[1], -0.05 + w[2] * p[0] - w[0] * p[2], 0.2 + w[0] * p[1] - w[1] * p[0]];
                load.prescribed.push((k, Prescribed::Vector(u)));
            } else if i % 4 == 0 && j % 4 == 0 {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                let value = 2.0 * (std::f64::consts::PI * s).sin() * (std::f64::consts::PI * t).sin();
                load.prescribed.push((k, Prescribed::Normal { normal: normals[k as usize], value }));
            }
        }
    }
    let mut deck = String::from("*NODE, NSET=NALL\n");
    for (i, c) in m.coords.iter().enumerate() {
        deck.push_str(&format!("{}, {:.10}, {:.10}, {:.10}\n", m.node_ids[i], c[0], c[1], c[2]));
    }
    deck.push_str("*ELEMENT, TYPE=S4R, ELSET=EALL\n");
    for e in &m.elements {
        let ids: Vec<String> = e.nodes.iter().map(|&v| m.node_ids[v as usize].to_string()).collect();
        deck.push_str(&format!("{}, {}\n", e.id, ids.join(", ")));
    }
    deck.push_str("*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=EALL, MATERIAL=STEEL\n1.\n");
    (m, deck, load, normals)
}

fn solve_once<S: Solver>(solver: &mut S, m: &FeModel, load: &LoadCase, normals: &[[f64; 3]]) -> (f64, Displacements) {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let limits = Limits { threads: 2, ..Limits::default() };
    let job = SolveJob { name: "bench", model: m, coords: &m.coords, load, normals: Some(normals), limits };
    let t = Instant::now();
    let u = rt.block_on(solver.solve(&job)).unwrap_or_else(|e| panic!("{e}"));
    (t.elapsed().as_secs_f64(), u)
}

fn main() {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .try_init();
    let args: Vec<String> = std::env::args().collect();
    let cmd = args.get(1).map(String::as_str).unwrap_or("");
    match cmd {
        "solve" => {
            let elements: usize = args[2].parse().expect("ELEMENTS");
            let n = (elements as f64).sqrt().round() as usize;
            let t0 = Instant::now();
            let (m, deck, load, normals) = plate(n);
            let gen = t0.elapsed().as_secs_f64();
            let dir = tempfile::tempdir().unwrap();
            let mut split = String::new();
            let (first, second, u) = match args[3].as_str() {
                "builtin" => {
                    let mut s = twinmorph_builtin::BuiltinSolver::new();
                    let (t1, u1) = solve_once(&mut s, &m, &load, &normals);
                    // A second iteration: same topology, other values (symbolic reuse).
                    let load2 = LoadCase {
                        prescribed: load
                            .prescribed
                            .iter()
                            .map(|&(k, p)| match p {
                                Prescribed::Normal { normal, value } => (k, Prescribed::Normal { normal, value: 0.9 * value }),
                                v => (k, v),
                            })
                            .collect(),
                    };
                    let (t2, _) = solve_once(&mut s, &m, &load2, &normals);
                    if let Some(st) = &s.last_stats {
                        split = format!(
                            ",\"reuse_split_s\":{{\"assembly\":{:.3},\"numeric\":{:.3},\"solve\":{:.3}}},\"ndof\":{},\"nnz_l\":{}",
                            st.assembly.as_secs_f64(),
                            st.numeric.as_secs_f64(),
                            st.solve.as_secs_f64(),
                            st.ndof,
                            st.nnz_l
                        );
                    }
                    (t1, t2, u1)
                }
                "calculix" => {
                    let jobs = twinmorph_solver_api::ExternalJobs::fixed(dir.path(), deck.clone());
                    let mut s = twinmorph_calculix::CalculixSolver::new().with_jobs(jobs);
                    let (t1, u) = solve_once(&mut s, &m, &load, &normals);
                    (t1, f64::NAN, u)
                }
                other => panic!("unknown solver {other}"),
            };
            let bytes: Vec<u8> = u.u.iter().flat_map(|p| p.iter().flat_map(|x| x.to_le_bytes())).collect();
            std::fs::write(&args[4], bytes).unwrap();
            let max_u = u.u.iter().map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()).fold(0.0, f64::max);
            println!(
                "{{\"bench\":\"solve\",\"solver\":\"{}\",\"elements\":{},\"nodes\":{},\"bc_nodes\":{},\"generate_s\":{gen:.3},\"first_solve_s\":{first:.3},\"reuse_solve_s\":{},\"max_u_mm\":{max_u:.6},\"peak_rss_mb\":{:.1}{split}}}",
                args[3],
                m.elements.len(),
                m.coords.len(),
                load.prescribed.len(),
                if second.is_finite() { format!("{second:.3}") } else { "null".into() },
                peak_rss_mb()
            );
        }
        "compare" => {
            let read = |p: &str| -> Vec<f64> {
                std::fs::read(p).unwrap().chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
            };
            let (a, b) = (read(&args[2]), read(&args[3]));
            let max_u = a.chunks(3).map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()).fold(0.0, f64::max);
            let max_d = a
                .chunks(3)
                .zip(b.chunks(3))
                .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
                .fold(0.0, f64::max);
            println!("{{\"bench\":\"compare\",\"max_diff_mm\":{max_d:.6},\"max_u_mm\":{max_u:.6},\"relative\":{:.6}}}", max_d / max_u);
        }
        "morph" => {
            let elements: f64 = args[2].parse().expect("ELEMENTS");
            // The generated bead panel has ≈ 1.56 elements per h²/... : measured 69 840 S4R at
            // h = 0.668 mm, i.e. elements ≈ 31 150 mm² / h².
            let h = (31_150.0 / elements).sqrt();
            let t0 = Instant::now();
            let case = cases::generate(CaseKind::BeadPanel, h, ScanVariant::default());
            let gen = t0.elapsed().as_secs_f64();
            let dir = std::path::PathBuf::from(&args[4]);
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
            let params = MorphParams::default();
            let t = Instant::now();
            let out = match args[3].as_str() {
                "builtin" => rt.block_on(cases::run::morph_case(&case, &params, &mut twinmorph_builtin::BuiltinSolver::new(), &dir)),
                "calculix" => {
                    let mut solver = twinmorph_calculix::CalculixSolver::new().with_jobs(cases::run::external_jobs(&case, &dir));
                    rt.block_on(cases::run::morph_case(&case, &params, &mut solver, &dir))
                }
                other => panic!("unknown solver {other}"),
            }
            .unwrap_or_else(|e| panic!("{e}"));
            let total = t.elapsed().as_secs_f64();
            let r = &out.report;
            let best = &r.iterations[r.best_iteration.max(1) - 1];
            let sum = |f: fn(&twinmorph::morph::report::IterationRecord) -> f64| r.iterations.iter().map(f).sum::<f64>();
            println!(
                "{{\"bench\":\"morph\",\"solver\":\"{}\",\"elements\":{},\"nodes\":{},\"scan_triangles\":{},\"generate_s\":{gen:.2},\"morph_s\":{total:.2},\"iterations\":{},\"final_rms_mm\":{:.6},\"final_max_mm\":{:.6},\"closest_point_s\":{:.2},\"load_case_s\":{:.2},\"solve_s\":{:.2},\"write_s\":{:.2},\"registration_s\":{:.2},\"loop_s\":{:.2},\"peak_rss_mb\":{:.1}}}",
                args[3],
                r.shell_elements,
                r.nodes,
                case.scan_tris.len(),
                r.iterations.len(),
                best.after.rms,
                best.after.max,
                sum(|i| i.closest_point_seconds),
                sum(|i| i.load_case_seconds),
                sum(|i| i.solver_seconds),
                sum(|i| i.output_seconds),
                r.perimeters.seconds,
                r.total_seconds,
                peak_rss_mb()
            );
        }
        "html" => {
            // The report's maps for one field over a generated bead panel of ELEMENTS shells
            // (a morph's page draws two such columns).
            let elements: f64 = args[2].parse().expect("ELEMENTS");
            let case = cases::generate(CaseKind::BeadPanel, (31_150.0 / elements).sqrt(), ScanVariant::default());
            let mesh = &case.parts[0].mesh;
            let signed: Vec<f64> = mesh.coords.iter().map(|&p| case.field.displacement(p)[2]).collect();
            let t = Instant::now();
            let html = twinmorph::report_html::compare_page(&[], "", &mesh.coords, &mesh.faces, &signed).unwrap();
            let secs = t.elapsed().as_secs_f64();
            // The scan-to-model map: the scan's triangles in one view.
            use twinmorph::report_html::maps;
            let frame = maps::Frame::fit(maps::views(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])[0], &mesh.coords);
            let distance: Vec<f64> = case.scan_coords.iter().map(|&p| case.field.displacement(p)[0].abs()).collect();
            let t = Instant::now();
            let png = maps::render(&frame, &case.scan_coords, &case.scan_tris, &distance, 1.0).unwrap();
            let scan_secs = t.elapsed().as_secs_f64();
            println!(
                "{{\"bench\":\"html\",\"elements\":{},\"html_s\":{secs:.3},\"bytes\":{},\"scan_triangles\":{},\"scan_map_s\":{scan_secs:.3},\"scan_map_bytes\":{},\"peak_rss_mb\":{:.1}}}",
                mesh.faces.len(),
                html.len(),
                case.scan_tris.len(),
                png.len(),
                peak_rss_mb()
            );
        }
        _ => {
            eprintln!(
                "usage: bench solve ELEMENTS builtin|calculix U_OUT | bench compare U_A U_B | bench morph ELEMENTS builtin|calculix OUTDIR | bench html ELEMENTS"
            );
            std::process::exit(2);
        }
    }
}
