//! Benchmark of the built-in solver on the morph load case: a gently curved S4R panel
//! (R = 2000 mm, 2 mm elements, placed obliquely in space) with the perimeter fully prescribed
//! and a sub-grid of interior nodes given normal-only displacements (the docs/SOLVERS.md §3 decks).
//! Two iterations per size: the second moves the nodes slightly and changes the prescribed
//! set, so it reuses the symbolic factorisation. Sizes via args (default 10k 50k 150k).

use std::time::Instant;
use twinmorph_builtin::meshgen::{grid, regular, GridSpec};
use twinmorph_builtin::Engine;
use twinmorph_builtin::StaticCase;
use twinmorph_solver_api::{LoadCase, Prescribed};

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok()))
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.trim_end_matches('k').parse::<usize>().ok()).collect();
    let sizes = if sizes.is_empty() { vec![10, 50, 150] } else { sizes };
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    println!("elements  DOF        iter  assembly  symbolic  numeric  solve   total   nnz(L)      engine MB  peak RSS MB");
    for k in sizes {
        let n = ((k * 1000) as f64).sqrt().round() as usize; // n×n S4R elements
        let spec = GridSpec { nx: n, ny: n, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
        let (len, r) = (2.0 * n as f64, 2000.0);
        let place = |p: [f64; 3]| {
            let (a, b) = (0.3f64, -0.5f64);
            let y = [p[0], a.cos() * p[1] - a.sin() * p[2], a.sin() * p[1] + a.cos() * p[2]];
            [b.cos() * y[0] + b.sin() * y[2], y[1], -b.sin() * y[0] + b.cos() * y[2]]
        };
        let map = |u: f64, v: f64| {
            let t = len * (v - 0.5) / r;
            place([len * u, r * t.sin(), r * t.cos() - r])
        };
        let mut model = grid(&spec, map, regular);
        let mut engine = Engine::new(threads);
        for iter in 0..2 {
            if iter == 1 {
                for (i, c) in model.coords.iter_mut().enumerate() {
                    c[2] += 1e-3 * ((i % 97) as f64 / 97.0);
                }
            }
            let mut lc = LoadCase::default();
            let step = if iter == 0 { 7 } else { 5 };
            for j in 0..=n {
                for i in 0..=n {
                    let id = (j * (n + 1) + i) as u32;
                    let p = model.coords[id as usize];
                    if i == 0 || j == 0 || i == n || j == n {
                        lc.prescribed.push((id, Prescribed::Vector([0.1, -0.05, 0.02 * (p[0] / len)])));
                    } else if i % step == 0 && j % step == 0 {
                        let t = len * (j as f64 / n as f64 - 0.5) / r;
                        let o = place([0.0, 0.0, 0.0]);
                        let e = place([0.0, t.sin(), t.cos()]);
                        let nrm = [e[0] - o[0], e[1] - o[1], e[2] - o[2]];
                        lc.prescribed.push((
                            id,
                            Prescribed::Normal { normal: nrm, value: 0.5 * (std::f64::consts::PI * i as f64 / n as f64).sin() },
                        ));
                    }
                }
            }
            let case = StaticCase::from_load_case(&lc);
            let t0 = Instant::now();
            let sol = match engine.solve(&model, &case) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("{k}k: {e}");
                    std::process::exit(1);
                }
            };
            let total = t0.elapsed().as_secs_f64();
            let s = &sol.stats;
            println!(
                "{:>8}  {:>9}  {:>4}  {:>8.2}  {:>8.2}  {:>7.2}  {:>5.2}  {:>6.2}  {:>10}  {:>9.0}  {:>11.0}",
                n * n,
                s.ndof,
                iter,
                s.assembly.as_secs_f64(),
                s.symbolic.as_secs_f64(),
                s.numeric.as_secs_f64(),
                s.solve.as_secs_f64(),
                total,
                s.nnz_l,
                s.bytes as f64 / 1e6,
                peak_rss_mb()
            );
        }
    }
}
