//! The solid reference for spot welds (issue 20): fine C3D20R models in ccx of lap joints and of
//! one clamped weld stub, beside the shell + B31 models of both solvers. Needs `ccx`; minutes.
//!
//! `cargo run --release -p twinmorph-builtin --example weld_reference [quick]`

#[path = "../tests/common/lap_joint.rs"]
mod lap_joint;

use lap_joint::{joints, steps, Joint, Pull, DELTA, POISSON, YOUNG};
use std::collections::HashMap;
use std::fmt::Write;
use std::path::Path;
use std::process::Command;
use twinmorph_solver_api::{ElementFamily, FeModel, Property};

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let dir = tempfile::tempdir().expect("temporary directory");
    println!("Lap joints, stiffness in N/mm (shell columns: against the finer solid; h = the shells' size)\n");
    println!("| joint | load | solid (medium) | solid (fine) | built-in h = nugget | built-in h = nugget/2 | built-in h = nugget/4 | ccx S4 h = nugget/2 |");
    println!("|---|---|---|---|---|---|---|---|");
    for joint in joints() {
        for pull in [Pull::Shear, Pull::Peel] {
            let h = joint.nugget / 4.0;
            let medium = solid_lap(dir.path(), &joint, h, 2, pull);
            let fine = if quick { f64::NAN } else { solid_lap(dir.path(), &joint, h / 2.0, 4, pull) };
            let b1 = joint.builtin_stiffness(joint.nugget, pull);
            let b2 = joint.builtin_stiffness(joint.nugget / 2.0, pull);
            let b4 = joint.builtin_stiffness(joint.nugget / 4.0, pull);
            let c2 = ccx_shell(dir.path(), &joint, joint.nugget / 2.0, pull);
            let reference = if quick { medium } else { fine };
            let r = |k: f64| format!("{} ({:+.1} %)", sig(k), 100.0 * (k / reference - 1.0));
            println!("| {} | {pull:?} | {} | {} | {} | {} | {} | {} |", joint.name, sig(medium), sig(fine), r(b1), r(b2), r(b4), r(c2));
        }
    }
    stub(dir.path(), if quick { 10 } else { 20 });
}

/// Five significant digits.
fn sig(k: f64) -> String {
    let decimals = (4 - k.abs().log10().floor() as i32).max(0) as usize;
    format!("{k:.decimals$}")
}

/// Two stacked C3D20R sheets (`nz` layers each, in-plane size h) that share their interface
/// nodes inside the nuggets; the stiffness of `pull`, N/mm.
fn solid_lap(dir: &Path, joint: &Joint, h: f64, nz: usize, pull: Pull) -> f64 {
    let mut nodes = Nodes::default();
    let mut els = Vec::new();
    let (nx, ny) = (2 * steps(joint.length, h), 2 * steps(joint.width, h));
    for k in 0..2 {
        let (x0, _) = joint.span(k);
        let z0 = if k == 0 { 0.0 } else { joint.t[0] };
        let at = |i: usize, j: usize, l: usize| -> [f64; 3] {
            [x0 + 0.5 * h * i as f64, 0.5 * h * j as f64, z0 + joint.t[k] * l as f64 / (2 * nz) as f64]
        };
        let joined = |p: [f64; 3]| {
            (p[2] - joint.t[0]).abs() < 1e-9
                && (p[0] - joint.weld_x()).abs() <= 0.5 * joint.nugget + 1e-9
                && joint.welds_y.iter().any(|y| (p[1] - y).abs() <= 0.5 * joint.nugget + 1e-9)
        };
        for (i, j, l) in bricks(nx, ny, 2 * nz) {
            els.push(brick20(i, j, l).map(|(a, b, c)| {
                let p = at(a, b, c);
                nodes.id(p, if joined(p) { 2 } else { k })
            }));
        }
    }
    let end = joint.span(1).1;
    let fixed: Vec<usize> = nodes.select(|p| p[0].abs() < 1e-9);
    let pulled: Vec<usize> = nodes.select(|p| (p[0] - end).abs() < 1e-9);
    let mut deck = nodes.deck();
    write_bricks(&mut deck, &els);
    nset(&mut deck, "FIX", &fixed);
    nset(&mut deck, "PULL", &pulled);
    let d = pull.dof() + 1;
    let others: String = (1..=3).filter(|&c| c != d).map(|c| format!("PULL,{c},{c}\n")).collect();
    let _ = write!(
        deck,
        "*MATERIAL,NAME=ST\n*ELASTIC\n{YOUNG},{POISSON}\n*SOLID SECTION,ELSET=EB,MATERIAL=ST\n\
         *BOUNDARY\nFIX,1,3\n{others}PULL,{d},{d},{DELTA}\n*STEP\n*STATIC\n*NODE PRINT,NSET=PULL,TOTALS=ONLY\nRF\n*END STEP\n"
    );
    let dat = run_ccx(dir, "lap", &deck);
    total_force(&dat, pull.dof()) / DELTA
}

/// The same shell + B31 model as the built-in solver's, in ccx (S4 → C3D8I, B31 → C3D8I).
fn ccx_shell(dir: &Path, joint: &Joint, h: f64, pull: Pull) -> f64 {
    let (m, fixed, pulled) = joint.shell(h);
    let mut deck = String::from("*NODE\n");
    for (i, c) in m.coords.iter().enumerate() {
        let _ = writeln!(deck, "{},{},{},{}", i + 1, c[0], c[1], c[2]);
    }
    for (k, p) in m.properties.iter().enumerate() {
        let (ty, set) = match p {
            Property::Shell { elset, .. } => ("S4", elset.clone()),
            _ => ("B31", "WELDS".to_string()),
        };
        let _ = writeln!(deck, "*ELEMENT,TYPE={ty},ELSET={set}");
        for e in m.elements.iter().filter(|e| e.property == Some(k as u32)) {
            let ns: Vec<String> = e.nodes.iter().map(|n| (n + 1).to_string()).collect();
            let _ = writeln!(deck, "{},{}", e.id, ns.join(","));
        }
    }
    nset(&mut deck, "FIX", &fixed.iter().map(|&n| n as usize + 1).collect::<Vec<_>>());
    nset(&mut deck, "PULL", &pulled.iter().map(|&n| n as usize + 1).collect::<Vec<_>>());
    let _ = write!(deck, "*MATERIAL,NAME=ST\n*ELASTIC\n{YOUNG},{POISSON}\n");
    for (k, t) in joint.t.iter().enumerate() {
        let _ = write!(deck, "*SHELL SECTION,ELSET=SHEET{k},MATERIAL=ST\n{t}\n");
    }
    let a = joint.nugget;
    let d = pull.dof() + 1;
    let others: String = (1..=6).filter(|&c| c != d).map(|c| format!("PULL,{c},{c}\n")).collect();
    let _ = write!(
        deck,
        "*BEAM SECTION,ELSET=WELDS,MATERIAL=ST,SECTION=RECT\n{a},{a}\n1,0,0\n*BOUNDARY\nFIX,1,6\n{others}PULL,{d},{d},{DELTA}\n\
         *STEP\n*STATIC\n*NODE PRINT,NSET=PULL,TOTALS=ONLY\nRF\n*END STEP\n"
    );
    total_force(&run_ccx(dir, "shell", &deck), pull.dof()) / DELTA
}

/// One weld as a clamped stub: a solid block whose top face is held rigid by equations to a
/// reference node, against the B31 in both solvers and Timoshenko's formulas.
fn stub(dir: &Path, n: usize) {
    let (a, len): (f64, f64) = (5.0, 1.5);
    println!("\nclamped stub {a} × {a} × {len} (C3D20R {n}×{n}×{}), tip motion per 1000 N or N·mm:", 3 * n / 5);
    println!("| load | solid | Timoshenko (κ 5/6) | built-in B31 | ccx B31 |");
    println!("|---|---|---|---|---|");
    let g = YOUNG / (2.0 * (1.0 + POISSON));
    let (area, inertia) = (a * a, a.powi(4) / 12.0);
    let torsion = 0.1406 * a.powi(4);
    let analytic = [
        1000.0 * len.powi(3) / (3.0 * YOUNG * inertia) + 1000.0 * len / (5.0 / 6.0 * g * area),
        1000.0 * len / (YOUNG * area),
        1000.0 * len / (g * torsion),
        1000.0 * len / (YOUNG * inertia),
    ];
    for (k, load) in ["transverse force", "axial force", "torque", "bending moment"].iter().enumerate() {
        let solid = solid_stub(dir, a, len, n, k);
        let beam = |tip: f64| format!("{tip:.4e} ({:+.1} %)", 100.0 * (tip / solid - 1.0));
        let builtin = builtin_stub(a, len, k);
        // ccx prints no rotations for its expanded beams
        let ccx = if STUB_DOFS[k] < 3 { beam(ccx_stub(dir, a, len, k)) } else { "—".into() };
        println!("| {load} | {solid:.4e} | {} | {} | {ccx} |", beam(analytic[k]), beam(builtin));
    }
}

/// (load DOF at the tip, the tip motion read): force x → ux, force z → uz, torque → rz, moment y → ry.
const STUB_DOFS: [usize; 4] = [0, 2, 5, 4];

fn solid_stub(dir: &Path, a: f64, len: f64, n: usize, load: usize) -> f64 {
    let nz = (3 * n / 5).max(1);
    let mut nodes = Nodes::default();
    let at = |i: usize, j: usize, l: usize| {
        [a * (i as f64 / (2 * n) as f64 - 0.5), a * (j as f64 / (2 * n) as f64 - 0.5), len * l as f64 / (2 * nz) as f64]
    };
    let els: Vec<[usize; 20]> =
        bricks(2 * n, 2 * n, 2 * nz).map(|(i, j, l)| brick20(i, j, l).map(|(x, y, z)| nodes.id(at(x, y, z), 0))).collect();
    let fixed = nodes.select(|p| p[2].abs() < 1e-12);
    let top = nodes.select(|p| (p[2] - len).abs() < 1e-12);
    let (reference, turn) = (nodes.coords.len() + 1, nodes.coords.len() + 2);
    let mut deck = nodes.deck();
    let _ = write!(deck, "{reference},0,0,{len}\n{turn},0,0,{len}\n");
    write_bricks(&mut deck, &els);
    nset(&mut deck, "BOT", &fixed);
    deck.push_str("*EQUATION\n");
    for &q in &top {
        // u = u_ref + θ × d, with θ carried by the translations of node `turn`
        let p = nodes.coords[q - 1];
        let (dx, dy) = (p[0], p[1]);
        let _ = write!(deck, "3\n{q},1,1.,{reference},1,-1.,{turn},3,{dy}\n");
        let _ = write!(deck, "3\n{q},2,1.,{reference},2,-1.,{turn},3,{}\n", -dx);
        let _ = write!(deck, "4\n{q},3,1.,{reference},3,-1.,{turn},1,{},{turn},2,{dx}\n", -dy);
    }
    let dof = STUB_DOFS[load];
    let (node, c) = if dof < 3 { (reference, dof + 1) } else { (turn, dof - 2) };
    let _ = write!(
        deck,
        "*MATERIAL,NAME=ST\n*ELASTIC\n{YOUNG},{POISSON}\n*SOLID SECTION,ELSET=EB,MATERIAL=ST\n*BOUNDARY\nBOT,1,3\n\
         *STEP\n*STATIC\n*CLOAD\n{node},{c},1000.\n*NSET,NSET=TIP\n{node}\n*NODE PRINT,NSET=TIP\nU\n*END STEP\n"
    );
    node_value(&run_ccx(dir, "stub", &deck), node, c - 1)
}

fn stub_deck(a: f64, len: f64, load: usize) -> String {
    let dof = STUB_DOFS[load] + 1;
    format!(
        "*NODE\n1,0,0,0\n2,0,0,{len}\n*ELEMENT,TYPE=B31,ELSET=EW\n1,1,2\n*NSET,NSET=TIP\n2\n*MATERIAL,NAME=ST\n*ELASTIC\n{YOUNG},{POISSON}\n\
         *BEAM SECTION,ELSET=EW,MATERIAL=ST,SECTION=RECT\n{a},{a}\n1,0,0\n*BOUNDARY\n1,1,6\n*STEP\n*STATIC\n*CLOAD\n2,{dof},1000.\n\
         *NODE PRINT,NSET=TIP\nU\n*END STEP\n"
    )
}

fn builtin_stub(a: f64, len: f64, load: usize) -> f64 {
    let mut m = FeModel {
        coords: vec![[0.0; 3], [0.0, 0.0, len]],
        node_ids: vec![1, 2],
        materials: vec![twinmorph_solver_api::Material {
            name: "ST".into(),
            young: Some(YOUNG),
            poisson: Some(POISSON),
            other_behaviours: vec![],
        }],
        ..Default::default()
    };
    m.properties.push(Property::Beam {
        profile: twinmorph_solver_api::BeamProfile::Rect { a, b: a },
        material: Some(0),
        orientation: Some([1.0, 0.0, 0.0]),
        elset: "EW".into(),
    });
    m.elements.push(twinmorph_solver_api::Element {
        id: 1,
        type_name: "B31".into(),
        family: ElementFamily::Beam2,
        nodes: vec![0, 1],
        property: Some(0),
    });
    let mut f = [0.0; 6];
    f[STUB_DOFS[load]] = 1000.0;
    let case = twinmorph_builtin::StaticCase {
        bcs: vec![(0, twinmorph_builtin::NodeBc { frame: None, fixed: [Some(0.0); 6] })],
        forces: vec![(1, f)],
    };
    twinmorph_builtin::Engine::new(1).solve(&m, &case).expect("built-in stub").u[1][STUB_DOFS[load]]
}

fn ccx_stub(dir: &Path, a: f64, len: f64, load: usize) -> f64 {
    node_value(&run_ccx(dir, "stubbeam", &stub_deck(a, len, load)), 2, STUB_DOFS[load] % 3)
}

/// Brick origins (in half steps) of an nx × ny × nz grid of half steps.
fn bricks(nx: usize, ny: usize, nz: usize) -> impl Iterator<Item = (usize, usize, usize)> {
    (0..nx / 2).flat_map(move |i| (0..ny / 2).flat_map(move |j| (0..nz / 2).map(move |l| (2 * i, 2 * j, 2 * l))))
}

/// The 20 half-step positions of the brick at (i, j, l), in C3D20 order.
fn brick20(i: usize, j: usize, l: usize) -> [(usize, usize, usize); 20] {
    let c = [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2)];
    let edges = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)];
    let mut out = [(0, 0, 0); 20];
    for (k, p) in c.iter().enumerate() {
        out[k] = (i + p.0, j + p.1, l + p.2);
    }
    for (k, (a, b)) in edges.iter().enumerate() {
        out[8 + k] = (i + (c[*a].0 + c[*b].0) / 2, j + (c[*a].1 + c[*b].1) / 2, l + (c[*a].2 + c[*b].2) / 2);
    }
    out
}

/// Nodes by position (and by sheet, so that the sheets touch without being joined).
#[derive(Default)]
struct Nodes {
    ids: HashMap<([i64; 3], usize), usize>,
    coords: Vec<[f64; 3]>,
}

impl Nodes {
    fn id(&mut self, p: [f64; 3], sheet: usize) -> usize {
        let key = (p.map(|v| (v * 1e6).round() as i64), sheet);
        let next = self.coords.len() + 1;
        *self.ids.entry(key).or_insert_with(|| {
            self.coords.push(p);
            next
        })
    }

    fn select(&self, keep: impl Fn([f64; 3]) -> bool) -> Vec<usize> {
        (1..=self.coords.len()).filter(|&q| keep(self.coords[q - 1])).collect()
    }

    fn deck(&self) -> String {
        let mut s = String::from("*NODE\n");
        for (q, p) in self.coords.iter().enumerate() {
            let _ = writeln!(s, "{},{},{},{}", q + 1, p[0], p[1], p[2]);
        }
        s
    }
}

fn write_bricks(deck: &mut String, els: &[[usize; 20]]) {
    deck.push_str("*ELEMENT,TYPE=C3D20R,ELSET=EB\n");
    for (e, el) in els.iter().enumerate() {
        let ns: Vec<String> = el.iter().map(|n| n.to_string()).collect();
        let _ = write!(deck, "{},{},\n{}\n", e + 1, ns[..15].join(","), ns[15..].join(","));
    }
}

fn nset(deck: &mut String, name: &str, ids: &[usize]) {
    let _ = writeln!(deck, "*NSET,NSET={name}");
    for chunk in ids.chunks(12) {
        let s: Vec<String> = chunk.iter().map(|n| n.to_string()).collect();
        let _ = writeln!(deck, "{}", s.join(","));
    }
}

fn run_ccx(dir: &Path, name: &str, deck: &str) -> String {
    std::fs::write(dir.join(format!("{name}.inp")), deck).expect("write deck");
    let out = Command::new("ccx").arg("-i").arg(name).current_dir(dir).output().expect("ccx on PATH");
    assert!(out.status.success(), "ccx failed on {name}: {}", String::from_utf8_lossy(&out.stdout));
    std::fs::read_to_string(dir.join(format!("{name}.dat"))).expect("ccx .dat")
}

/// Component `c` of the `total force` block of a `*NODE PRINT … TOTALS=ONLY`.
fn total_force(dat: &str, c: usize) -> f64 {
    let mut lines = dat.lines().skip_while(|l| !l.contains("total force"));
    let row = lines.nth(2).expect("a total force block");
    row.split_whitespace().nth(c).and_then(|v| v.parse().ok()).expect("a force value")
}

/// Component `c` of node `node`'s row in a `*NODE PRINT … U` block.
fn node_value(dat: &str, node: usize, c: usize) -> f64 {
    let row = dat.lines().map(|l| l.split_whitespace().collect::<Vec<_>>()).find(|p| p.len() == 4 && p[0] == node.to_string());
    row.and_then(|p| p[1 + c].parse().ok()).expect("a displacement row")
}
