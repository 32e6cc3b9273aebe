//! CPD benchmark driver for `scripts/bench-cpd`: generates the shared data files, runs the Rust
//! CPD on them (timed in-process) and compares registered points with pycpd's output.
//!
//! usage:
//!   bench_cpd gen DIR M N            write DIR/source.txt (M) and DIR/target.txt (N)
//!   bench_cpd run DIR MODEL KERNEL ITERS OUT   MODEL rigid|affine|deformable, KERNEL dense|lowrank
//!   bench_cpd compare A B            max distance between two point files
//!   bench_cpd perimeter M            time register_perimeter on an M-node closed saddle perimeter

use std::path::Path;
use twinmorph_registration::{cpd, register_perimeter, CpdParams, KernelSolve, Model, RegParams};

fn write(path: &Path, pts: &[[f64; 3]]) -> std::io::Result<()> {
    let s: String = pts.iter().map(|p| format!("{:.17e} {:.17e} {:.17e}\n", p[0], p[1], p[2])).collect();
    std::fs::write(path, s)
}

fn read(path: &Path) -> Result<Vec<[f64; 3]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|t| t.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("{}:{}: {e}", path.display(), i + 1))?;
            if v.len() != 3 {
                return Err(format!("{}:{}: expected 3 numbers", path.display(), i + 1));
            }
            Ok([v[0], v[1], v[2]])
        })
        .collect()
}

/// The reference §5 setup: closed saddle (major axis 300 mm); target smoothly deformed (waves,
/// 3 % stretch, 2° rotation, 3.6 mm shift), sampled non-uniformly, 0.3 mm noise.
fn generate(m: usize, n: usize) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let saddle = |t: f64| [150.0 * t.cos(), 90.0 * t.sin(), 24.0 * (2.0 * t).cos()];
    let tau = std::f64::consts::TAU;
    let src = (0..m).map(|i| saddle(i as f64 / m as f64 * tau)).collect();
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut unif = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let (c, s) = (2f64.to_radians().cos(), 2f64.to_radians().sin());
    let tgt = (0..n)
        .map(|i| {
            let u = i as f64 / n as f64;
            let t = (u + 0.08 * (tau * u).sin()) * tau;
            let p = saddle(t);
            let q = [1.03 * p[0] + 6.0 * (p[1] / 40.0).sin(), p[1] + 5.0 * (p[0] / 55.0).cos(), p[2] + 4.0 * (p[0] / 70.0).sin()];
            let r = [c * q[0] - s * q[1] + 3.6, s * q[0] + c * q[1], q[2]];
            let mut g = || {
                let (a, b) = (unif().max(1e-300), unif());
                0.3 * (-2.0 * a.ln()).sqrt() * (tau * b).cos()
            };
            [r[0] + g(), r[1] + g(), r[2] + g()]
        })
        .collect();
    (src, tgt)
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize| args.get(i).cloned().ok_or_else(|| "missing argument (see the module docs)".to_string());
    match arg(1)?.as_str() {
        "gen" => {
            let dir = Path::new(&args[2]).to_path_buf();
            let m: usize = arg(3)?.parse().map_err(|e| format!("M: {e}"))?;
            let n: usize = arg(4)?.parse().map_err(|e| format!("N: {e}"))?;
            let (s, t) = generate(m, n);
            write(&dir.join("source.txt"), &s).map_err(|e| e.to_string())?;
            write(&dir.join("target.txt"), &t).map_err(|e| e.to_string())?;
        }
        "run" => {
            let dir = Path::new(&args[2]).to_path_buf();
            let model = match arg(3)?.as_str() {
                "rigid" => Model::Rigid,
                "affine" => Model::Affine,
                _ => Model::NonRigid,
            };
            let kernel = if arg(4)? == "lowrank" { KernelSolve::LowRank { rank: 40 } } else { KernelSolve::Dense };
            let iters: usize = arg(5)?.parse().map_err(|e| format!("ITERS: {e}"))?;
            let src = read(&dir.join("source.txt"))?;
            let tgt = read(&dir.join("target.txt"))?;
            // tolerance 0: a fixed number of iterations, identical in pycpd
            let p = CpdParams { w: 0.1, beta: 2.0, lambda: 2.0, tolerance: 0.0, max_iterations: iters, kernel, ..CpdParams::default() };
            let t0 = std::time::Instant::now();
            let out = cpd(model, &src, &tgt, &p).map_err(|e| e.to_string())?;
            let dt = t0.elapsed().as_secs_f64();
            write(Path::new(&arg(6)?), &out.points).map_err(|e| e.to_string())?;
            println!("{} {:.6e} {dt:.4}", out.iterations, out.sigma2);
        }
        "compare" => {
            let a = read(Path::new(&arg(2)?))?;
            let b = read(Path::new(&arg(3)?))?;
            if a.len() != b.len() {
                return Err(format!("{} vs {} points", a.len(), b.len()));
            }
            let d = a
                .iter()
                .zip(&b)
                .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
                .fold(0.0, f64::max);
            println!("{d:.3e}");
        }
        "perimeter" => {
            let m: usize = arg(2)?.parse().map_err(|e| format!("M: {e}"))?;
            let (src, tgt) = generate(m, 4 * m);
            let t0 = std::time::Instant::now();
            let r = register_perimeter(&src, &tgt, true, &RegParams::default()).map_err(|e| e.to_string())?;
            println!(
                "M={m}: {:.2} s, {} target points, iterations {:?}/{}, RMS to scan {:.3} mm, element change {:.4} (raw {:.4})",
                t0.elapsed().as_secs_f64(),
                r.target_points,
                r.iterations.pre,
                r.iterations.nonrigid,
                r.rms_to_scan,
                r.max_element_length_change,
                r.raw_max_element_length_change
            );
        }
        other => return Err(format!("unknown command {other}")),
    }
    Ok(())
}
