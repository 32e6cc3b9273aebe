//! Agreement with CalculiX 2.20 on morph decks the test writes itself (flat deck, the
//! *EQUATION + dummy-node idiom of docs/SOLVERS.md §1.4): a cylindrical patch and a bent sheet with
//! normal and vector BCs, two sheets joined by B31 spot welds, and a clamped plate under an
//! edge load (where ccx's S4R is far off and its S4 agrees). ccx expands S4 into C3D8I
//! and S4R into C3D8R, so agreement is to discretisation level: asserted within 2 % of the
//! largest displacement for S4 (S4R differences are printed). Skips loudly when `ccx` is
//! missing and CI is unset.
#![allow(clippy::needless_range_loop, clippy::type_complexity)]

use std::fmt::Write;
use std::path::Path;
use std::process::Command;
use twinmorph_builtin::meshgen::{append, grid, node, regular, GridSpec};
use twinmorph_builtin::{Engine, NodeBc, StaticCase};
use twinmorph_solver_api::*;

fn ccx_available() -> bool {
    let ok = Command::new("ccx").arg("-v").output().is_ok();
    if !ok {
        if std::env::var("CI").is_ok() {
            panic!("ccx not found but CI is set");
        }
        eprintln!("\n*** SKIPPED: ccx (CalculiX) not found on PATH; install calculix-ccx to run this test ***\n");
    }
    ok
}

fn e(v: f64) -> String {
    format!("{v:.10e}")
}

/// `*NODE, NSET=NALL` with every node of `m`.
fn node_block(m: &FeModel) -> String {
    let mut s = String::from("*NODE, NSET=NALL\n");
    for (i, c) in m.coords.iter().enumerate() {
        let _ = writeln!(s, "{}, {}, {}, {}", m.node_ids[i], e(c[0]), e(c[1]), e(c[2]));
    }
    s
}

/// Flat ccx deck: nodes, dummy node, elements, sections, *EQUATION for normal BCs, step.
fn ccx_deck(m: &FeModel, lc: &LoadCase, shell_type: &str) -> String {
    let mut s = node_block(m);
    let dummy = 999_001;
    let _ = writeln!(s, "*NODE\n{dummy}, 0., 0., 0.");
    let mut shells = String::new();
    let mut beams = String::new();
    for el in &m.elements {
        let ids: Vec<String> = el.nodes.iter().map(|&n| m.node_ids[n as usize].to_string()).collect();
        let line = format!("{}, {}\n", el.id, ids.join(", "));
        if el.family == ElementFamily::Beam2 {
            beams.push_str(&line)
        } else {
            shells.push_str(&line)
        }
    }
    let _ = write!(s, "*ELEMENT, TYPE={shell_type}, ELSET=ESHELL\n{shells}");
    if !beams.is_empty() {
        let _ = write!(s, "*ELEMENT, TYPE=B31, ELSET=EBEAM\n{beams}");
    }
    let (young, nu) = (m.materials[0].young.unwrap(), m.materials[0].poisson.unwrap());
    let _ = writeln!(s, "*MATERIAL, NAME=STEEL\n*ELASTIC\n{young}, {nu}");
    if let Property::Shell { thickness, .. } = &m.properties[0] {
        let _ = writeln!(s, "*SHELL SECTION, ELSET=ESHELL, MATERIAL=STEEL\n{thickness}");
    }
    if let Some(Property::Beam { profile: BeamProfile::Rect { a, b }, orientation, .. }) = m.properties.get(1) {
        // ccx 2.20 accepts CIRC only on quadratic beams, so the welds are square
        let o = orientation.unwrap_or([1.0, 0.0, 0.0]);
        let _ = writeln!(s, "*BEAM SECTION, ELSET=EBEAM, MATERIAL=STEEL, SECTION=RECT\n{a}, {b}\n{}, {}, {}", o[0], o[1], o[2]);
    }
    let mut eq = String::new();
    let mut bc = String::new();
    for &(n, p) in &lc.prescribed {
        let id = m.node_ids[n as usize];
        match p {
            Prescribed::Vector(u) => {
                for k in 0..3 {
                    let _ = writeln!(bc, "{id}, {}, {}, {}", k + 1, k + 1, e(u[k]));
                }
            }
            Prescribed::Normal { normal, value } => {
                let mut order = [0usize, 1, 2];
                order.sort_by(|&a, &b| normal[b].abs().total_cmp(&normal[a].abs()));
                let mut terms: Vec<String> = order.iter().map(|&k| format!("{id}, {}, {}", k + 1, e(normal[k]))).collect();
                if value != 0.0 {
                    terms.push(format!("{dummy}, 1, {}", e(-value)));
                }
                let _ = writeln!(eq, "{}", terms.len());
                // at most 4 terms per line in ccx: 3 terms = 9 fields, the dummy on the next line
                if terms.len() == 4 {
                    let _ = writeln!(eq, "{}\n{}", terms[..3].join(", "), terms[3]);
                } else {
                    let _ = writeln!(eq, "{}", terms.join(", "));
                }
            }
        }
    }
    if !eq.is_empty() {
        let _ = write!(s, "*EQUATION\n{eq}");
    }
    let _ = write!(s, "*STEP\n*STATIC\n*BOUNDARY\n{bc}{dummy}, 1, 1, 1.\n*NODE PRINT, NSET=NALL, GLOBAL=YES\nU\n*END STEP\n");
    s
}

fn run_ccx(dir: &Path, name: &str, deck: &str, n: usize) -> Vec<[f64; 3]> {
    std::fs::write(dir.join(format!("{name}.inp")), deck).unwrap();
    let out = Command::new("ccx").arg("-i").arg(name).current_dir(dir).env("OMP_NUM_THREADS", "1").output().unwrap();
    assert!(
        out.status.success(),
        "ccx failed: {}",
        String::from_utf8_lossy(&out.stdout).lines().rev().take(15).collect::<Vec<_>>().join("\n")
    );
    let dat = std::fs::read_to_string(dir.join(format!("{name}.dat"))).unwrap();
    let mut u = vec![[f64::NAN; 3]; n];
    for line in dat.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() == 4 {
            if let Ok(id) = f[0].parse::<usize>() {
                if (1..=n).contains(&id) {
                    u[id - 1] = [f[1].parse().unwrap(), f[2].parse().unwrap(), f[3].parse().unwrap()];
                }
            }
        }
    }
    assert!(u.iter().flatten().all(|v| v.is_finite()), "ccx .dat incomplete");
    u
}

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter().zip(b).map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()).fold(0.0, f64::max)
}

/// max |u_builtin − u_ccx| / max |u_ccx| against ccx S4 and S4R, and ccx S4 against its S4R.
fn compare(dir: &Path, name: &str, m: &FeModel, lc: &LoadCase) -> (f64, f64, f64) {
    let ours = Engine::new(1).solve(m, &StaticCase::from_load_case(lc)).unwrap().translations();
    let mut res = [0.0; 2];
    let mut ccx = Vec::new();
    for (k, ty) in ["S4", "S4R"].iter().enumerate() {
        let theirs = run_ccx(dir, &format!("{name}_{}", ty.to_lowercase()), &ccx_deck(m, lc, ty), m.coords.len());
        let umax = theirs.iter().map(|u| (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()).fold(0.0, f64::max);
        let diff = max_diff(&ours, &theirs);
        res[k] = diff / umax;
        eprintln!("{name}: builtin vs ccx {ty}: max |Δu| = {diff:.3e} mm = {:.3} % of max |u| {umax:.3e} mm", 100.0 * res[k]);
        ccx.push((theirs, umax));
    }
    let own = max_diff(&ccx[0].0, &ccx[1].0) / ccx[0].1;
    eprintln!("{name}: ccx S4 vs ccx S4R: {:.3} % of max |u|", 100.0 * own);
    (res[0], res[1], own)
}

fn bump(x: [f64; 3]) -> f64 {
    0.8 * (x[0] / 30.0).sin() * (x[1] / 40.0).cos()
}

#[test]
fn cylindrical_patch_and_bent_sheet_agree_with_ccx() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // cylindrical patch R = 200, 100 mm × 60°, 16×16
    let spec = GridSpec { nx: 16, ny: 16, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
    let r = 200.0;
    let arc = 60f64.to_radians();
    let m = grid(
        &spec,
        |u, v| {
            let t = arc * (v - 0.5);
            [100.0 * u, r * t.sin(), r * t.cos()]
        },
        regular,
    );
    let mut lc = LoadCase::default();
    for j in 0..=16 {
        for i in 0..=16 {
            let n = node(&spec, i, j);
            let p = m.coords[n as usize];
            let len = (p[1] * p[1] + p[2] * p[2]).sqrt();
            let nrm = [0.0, p[1] / len, p[2] / len];
            if i == 0 || j == 0 || i == 16 || j == 16 {
                lc.prescribed.push((n, Prescribed::Vector([0.05 * p[1] / 50.0, 0.02, 0.1 * bump(p)])));
            } else {
                // normals on every interior node: sparse point BCs make both solvers' coarse
                // answers mesh-dependent (point constraints on a shell converge slowly)
                lc.prescribed.push((n, Prescribed::Normal { normal: nrm, value: bump(p) }));
            }
        }
    }
    let (s4, _, _) = compare(dir.path(), "cyl", &m, &lc);
    assert!(s4 < 0.02, "cylindrical patch: {:.2} % off ccx S4", 100.0 * s4);

    // bent sheet: 30 mm flange, 90° bend R = 3 (6 elements), 30 mm flange, 40 mm wide
    let (l1, rb) = (30.0, 3.0);
    let arcl = rb * std::f64::consts::FRAC_PI_2;
    let (n1, nb) = (10usize, 6usize);
    let nx = 2 * n1 + nb;
    let prof = move |i: usize| -> ([f64; 2], [f64; 2]) {
        if i <= n1 {
            ([l1 * i as f64 / n1 as f64, 0.0], [0.0, 1.0])
        } else if i <= n1 + nb {
            let t = (arcl * (i - n1) as f64 / nb as f64) / rb;
            ([l1 + rb * t.sin(), rb - rb * t.cos()], [-t.sin(), t.cos()])
        } else {
            ([l1 + rb, rb + 30.0 * (i - n1 - nb) as f64 / n1 as f64], [-1.0, 0.0])
        }
    };
    let spec = GridSpec { nx, ny: 8, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
    let m = grid(
        &spec,
        |u, v| {
            let (p, _) = prof((u * nx as f64).round() as usize);
            [p[0], 40.0 * v, p[1]]
        },
        regular,
    );
    let mut lc = LoadCase::default();
    for j in 0..=8 {
        for i in 0..=nx {
            let n = node(&spec, i, j);
            let p = m.coords[n as usize];
            let (_, nv) = prof(i);
            if i == 0 || j == 0 || j == 8 || i == nx {
                let w = if i == nx { 0.5 } else { 0.0 };
                lc.prescribed.push((n, Prescribed::Vector([w * 0.2, 0.0, w * (p[1] / 40.0)])));
            } else {
                lc.prescribed.push((n, Prescribed::Normal { normal: [nv[0], 0.0, nv[1]], value: 0.3 * (p[1] / 40.0 * 3.0).sin() }));
            }
        }
    }
    let (s4, _, _) = compare(dir.path(), "bent", &m, &lc);
    assert!(s4 < 0.02, "bent sheet: {:.2} % off ccx S4", 100.0 * s4);
}

/// Two 60×30 flat sheets 4 mm apart, overlapping fully, two seams of 11 welds (B31, RECT
/// 4.4 × 4.4); the top sheet's interior gets dense normal BCs (a smooth field: isolated point
/// BCs make coarse shell answers mesh-dependent in both solvers), the bottom sheet's interior
/// follows only through the welds. `perimeter`: every edge node of both sheets prescribed (a
/// morph load case: each part's perimeter is matched); otherwise only the left edge held and
/// the right edge moved, the long edges free.
fn welded_sheets(perimeter: bool) -> (FeModel, LoadCase) {
    let spec = GridSpec { nx: 12, ny: 6, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
    let mut m = grid(&spec, |u, v| [60.0 * u, 30.0 * v, 0.0], regular);
    let top = grid(&spec, |u, v| [60.0 * u, 30.0 * v, 4.0], regular);
    let ne = m.elements.len() as i64;
    let off = append(&mut m, top, ne);
    m.properties.push(Property::Beam {
        profile: BeamProfile::Rect { a: 4.4, b: 4.4 },
        material: Some(0),
        orientation: Some([1.0, 0.0, 0.0]),
        elset: "EBEAM".into(),
    });
    let mut id = 10_000;
    for i in 1..12usize {
        for j in [1usize, 5] {
            let a = node(&spec, i, j);
            m.elements.push(Element {
                id,
                type_name: "B31".into(),
                family: ElementFamily::Beam2,
                nodes: vec![a, a + off],
                property: Some(1),
            });
            id += 1;
        }
    }
    let pi = std::f64::consts::PI;
    let mut lc = LoadCase::default();
    for j in 0..=6 {
        for i in 0..=12 {
            let (x, y) = (5.0 * i as f64, 5.0 * j as f64);
            let edge = i == 0 || i == 12 || (perimeter && (j == 0 || j == 6));
            if !edge {
                continue;
            }
            let u = if perimeter {
                let w = 0.5 * x / 60.0 + 0.1 * (pi * x / 60.0).sin() * (y / 30.0);
                [0.05 * x / 60.0, 0.01 * y / 30.0, w]
            } else if i == 12 {
                [0.05, 0.0, 0.5]
            } else {
                [0.0; 3]
            };
            for o in [0, off] {
                lc.prescribed.push((o + node(&spec, i, j), Prescribed::Vector(u)));
            }
        }
    }
    for j in 1..6 {
        for i in 1..12 {
            let w = 0.5 * i as f64 / 12.0 + 0.3 * (pi * i as f64 / 12.0).sin() * (j as f64 / 6.0);
            lc.prescribed.push((off + node(&spec, i, j), Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: w }));
        }
    }
    (m, lc)
}

#[test]
fn two_sheets_with_b31_welds_agree_with_ccx() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // The morph load case: measured 1.75 % against ccx S4 and 3.96 % against ccx S4R, whose
    // own answers differ by 3.3 %. The differences sit in the in-plane components at the
    // welds (the rotation a stubby B31 passes between the sheets, which each code's shell —
    // ours flat, ccx's expanded into bricks joined to the beam by knots — resists differently).
    let (m, lc) = welded_sheets(true);
    let (s4, s4r, own) = compare(dir.path(), "welds", &m, &lc);
    assert!(s4 < 0.02, "welded sheets: {:.2} % off ccx S4", 100.0 * s4);
    assert!(s4r < own + 0.02, "welded sheets: {:.2} % off ccx S4R (ccx S4 vs S4R {:.2} %)", 100.0 * s4r, 100.0 * own);
    // With free long edges ccx's S4 and S4R disagree by ~10 % themselves and its S4 in-plane
    // answer comes out in exact binary fractions (0.0703125, −0.009765625): ill-conditioned on
    // ccx's side, so this variant only bounds the difference (measured 13.5 % / 6.1 %). Our B31
    // welds agree with rigid *MPC BEAM links to 2 % (checked on a variant with a free corner:
    // 0.196 vs 0.199 mm there).
    let (m, lc) = welded_sheets(false);
    let (s4, s4r, _) = compare(dir.path(), "welds_free_edges", &m, &lc);
    assert!(s4 < 0.15 && s4r < 0.15, "welded sheets, free edges: {:.2} % / {:.2} % off ccx S4 / S4R", 100.0 * s4, 100.0 * s4r);
}

/// A clamped 55 × 35 × 3 mm steel plate with 700 N across its free edge (the data of
/// `plate3.inp` of the CalculiX examples, README "ccx's S4R"), as an `nx`×`ny` grid.
fn cantilever(nx: usize, ny: usize) -> (FeModel, StaticCase) {
    let spec = GridSpec { nx, ny, triangles: false, young: 210e3, poisson: 0.3, thickness: 3.0 };
    let m = grid(&spec, |u, v| [55.0 * u, 35.0 * v, 0.0], regular);
    let per_node = 700.0 / (ny + 1) as f64;
    let clamp = NodeBc { frame: None, fixed: [Some(0.0); 6] };
    let case = StaticCase {
        bcs: (0..=ny).map(|j| (node(&spec, 0, j), clamp)).collect(),
        forces: (0..=ny).map(|j| (node(&spec, nx, j), [0.0, 0.0, per_node, 0.0, 0.0, 0.0])).collect(),
    };
    (m, case)
}

/// The cantilever as a ccx deck with shell type `ty`.
fn cantilever_deck(m: &FeModel, case: &StaticCase, ty: &str) -> String {
    let mut s = node_block(m);
    let _ = writeln!(s, "*ELEMENT, TYPE={ty}, ELSET=EALL");
    for el in &m.elements {
        let ids: Vec<String> = el.nodes.iter().map(|&n| m.node_ids[n as usize].to_string()).collect();
        let _ = writeln!(s, "{}, {}", el.id, ids.join(", "));
    }
    let _ = writeln!(s, "*MATERIAL, NAME=EL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=EALL, MATERIAL=EL\n3.0");
    let _ = writeln!(s, "*STEP\n*STATIC\n*BOUNDARY");
    for (n, _) in &case.bcs {
        let _ = writeln!(s, "{}, 1, 6", n + 1);
    }
    let _ = writeln!(s, "*CLOAD");
    for (n, f) in &case.forces {
        let _ = writeln!(s, "{}, 3, {}", n + 1, e(f[2]));
    }
    let _ = writeln!(s, "*NODE PRINT, NSET=NALL\nU\n*END STEP");
    s
}

/// Mean deflection of the free edge (the last grid column).
fn tip(u: &[[f64; 3]], nx: usize, ny: usize) -> f64 {
    (0..=ny).map(|j| u[j * (nx + 1) + nx][2]).sum::<f64>() / (ny + 1) as f64
}

/// ccx expands S4R into one C3D8R brick through the thickness, whose single integration
/// point lies on the mid-surface: bending is one of its hourglass modes, held only by the
/// hourglass control, so the plate comes out far too soft and softer still when refined.
#[test]
fn a_cantilever_plate_matches_ccx_s4_while_ccx_s4r_hourglasses() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // beam theory with E and with E/(1 − ν²): the wide plate lies between
    let i = 35.0 * 27.0 / 12.0;
    let beam = 700.0 * 55f64.powi(3) / (3.0 * 210e3 * i);
    let strip = beam * (1.0 - 0.09);
    let mut s4r = Vec::new();
    for (nx, ny) in [(10, 6), (20, 12)] {
        let (m, case) = cantilever(nx, ny);
        let ours = tip(&Engine::new(1).solve(&m, &case).unwrap().translations(), nx, ny);
        let ccx = |ty: &str| {
            let deck = cantilever_deck(&m, &case, ty);
            tip(&run_ccx(dir.path(), &format!("plate_{nx}_{}", ty.to_lowercase()), &deck, m.coords.len()), nx, ny)
        };
        let (s4, reduced) = (ccx("S4"), ccx("S4R"));
        eprintln!("cantilever {nx}×{ny}: built-in {ours:.4} mm, ccx S4 {s4:.4}, ccx S4R {reduced:.4}, beam {beam:.4}, strip {strip:.4}");
        assert!(ours > strip && ours < beam, "built-in {ours} outside the beam bounds [{strip}, {beam}]");
        assert!((ours - s4).abs() < 0.01 * s4, "built-in {ours} against ccx S4 {s4}");
        assert!(reduced > 10.0 * s4, "ccx S4R {reduced} is no longer far too soft (S4 {s4}): README \"ccx's S4R\" needs updating");
        s4r.push(reduced);
    }
    assert!(s4r[1] > 1.5 * s4r[0], "ccx S4R does not soften with refinement: {s4r:?}");
}
