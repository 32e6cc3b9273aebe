//! Generated first-order shell patches (S3, S4, S4R; flat, cylindrical, 90° bend) as a
//! FeModel plus the matching flat model-definition deck, and helpers to find and run ccx.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::time::Duration;
use twinmorph_solver_api::{Element, ElementFamily, FeModel, Limits, LoadCase, Material, Prescribed, Property, SolveJob};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// 100 × 60 mm plate.
    Flat,
    /// R = 200 mm, 60° × 100 mm.
    Cylinder,
    /// 20 mm leg, 90° bend of R = 3 mm over 6 elements, 20 mm leg; 20 mm wide.
    Bend,
    /// The same bend with a single element across it (45° between neighbouring element
    /// normals): ccx makes knots there unless given `*NORMAL`.
    SharpBend,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    S3,
    S4,
    S4R,
}

pub struct Patch {
    pub model: FeModel,
    pub deck: String,
    pub normals: Vec<[f64; 3]>,
    pub perimeter: Vec<u32>,
    pub interior: Vec<u32>,
    /// Grid position (i along the curve, j across) of each dense node.
    pub grid: Vec<(usize, usize)>,
    pub size: (usize, usize),
}

/// Node ids start here so that deck ids differ from dense indices.
pub const FIRST_NODE_ID: i64 = 1001;

fn rotate(x: [f64; 3], rotated: bool) -> [f64; 3] {
    if !rotated {
        return x;
    }
    // Fixed rotation (axis (1,2,3)/|..|, 40°) so that every normal has three components.
    let k = {
        let l = 14f64.sqrt();
        [1.0 / l, 2.0 / l, 3.0 / l]
    };
    let (s, c) = 40f64.to_radians().sin_cos();
    let kx = [k[1] * x[2] - k[2] * x[1], k[2] * x[0] - k[0] * x[2], k[0] * x[1] - k[1] * x[0]];
    let kd = k[0] * x[0] + k[1] * x[1] + k[2] * x[2];
    [0, 1, 2].map(|d| x[d] * c + kx[d] * s + k[d] * kd * (1.0 - c))
}

/// Point and unit normal of the reference surface at curve parameter index i (of n) and
/// across-position y, before the rigid placement.
fn surface(shape: Shape, i: usize, n: usize, y: f64) -> ([f64; 3], [f64; 3]) {
    let s = i as f64 / n as f64;
    match shape {
        Shape::Flat => ([100.0 * s, y, 0.0], [0.0, 0.0, 1.0]),
        Shape::Cylinder => {
            let th = (s - 0.5) * 60f64.to_radians();
            ([200.0 * th.sin(), y, 200.0 * th.cos()], [th.sin(), 0.0, th.cos()])
        }
        Shape::Bend => {
            // n = 16: 5 elements on leg 1, 6 on the bend, 5 on leg 2.
            let (l1, r) = (20.0, 3.0);
            if i <= 5 {
                ([l1 * i as f64 / 5.0, y, 0.0], [0.0, 0.0, 1.0])
            } else if i <= 11 {
                let phi = (i - 5) as f64 / 6.0 * std::f64::consts::FRAC_PI_2;
                ([l1 + r * phi.sin(), y, r - r * phi.cos()], [-phi.sin(), 0.0, phi.cos()])
            } else {
                ([l1 + r, y, r + 20.0 * (i - 11) as f64 / 5.0], [-1.0, 0.0, 0.0])
            }
        }
        Shape::SharpBend => {
            // n = 11: 5 elements, one chord across the bend, 5 elements. Normals at the two
            // bend nodes are the averages of their two element normals.
            let h = std::f64::consts::FRAC_1_SQRT_2;
            let avg = |a: [f64; 3], b: [f64; 3]| {
                let s = [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
                let l = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
                s.map(|c| c / l)
            };
            match i {
                0..=4 => ([4.0 * i as f64, y, 0.0], [0.0, 0.0, 1.0]),
                5 => ([20.0, y, 0.0], avg([0.0, 0.0, 1.0], [-h, 0.0, h])),
                6 => ([23.0, y, 3.0], avg([-1.0, 0.0, 0.0], [-h, 0.0, h])),
                _ => ([23.0, y, 3.0 + 4.0 * (i - 6) as f64], [-1.0, 0.0, 0.0]),
            }
        }
    }
}

pub fn patch(shape: Shape, kind: Kind, rotated: bool) -> Patch {
    let (nu, nv) = match shape {
        Shape::Flat => (10, 6),
        Shape::Cylinder => (10, 8),
        Shape::Bend => (16, 4),
        Shape::SharpBend => (11, 4),
    };
    let width = if matches!(shape, Shape::Bend | Shape::SharpBend) {
        20.0
    } else if shape == Shape::Cylinder {
        100.0
    } else {
        60.0
    };
    let offset = [12.0, -7.0, 30.0];
    let mut m = FeModel::default();
    let mut normals = Vec::new();
    let mut grid = Vec::new();
    let (mut perimeter, mut interior) = (Vec::new(), Vec::new());
    for j in 0..=nv {
        for i in 0..=nu {
            let (x, n) = surface(shape, i, nu, width * j as f64 / nv as f64);
            let x = rotate(x, rotated);
            let k = m.coords.len() as u32;
            m.node_ids.push(FIRST_NODE_ID + k as i64);
            m.coords.push([x[0] + offset[0], x[1] + offset[1], x[2] + offset[2]]);
            normals.push(rotate(n, rotated));
            grid.push((i, j));
            if i == 0 || j == 0 || i == nu || j == nv {
                perimeter.push(k);
            } else {
                interior.push(k);
            }
        }
    }
    let (type_name, family) = match kind {
        Kind::S3 => ("S3", ElementFamily::Shell3),
        Kind::S4 => ("S4", ElementFamily::Shell4),
        Kind::S4R => ("S4R", ElementFamily::Shell4),
    };
    let node = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    for j in 0..nv {
        for i in 0..nu {
            let q = [node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)];
            let conns: Vec<Vec<u32>> =
                if kind == Kind::S3 { vec![vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]] } else { vec![q.to_vec()] };
            for nodes in conns {
                m.elements.push(Element { id: m.elements.len() as i64 + 1, type_name: type_name.into(), family, nodes, property: Some(0) });
            }
        }
    }
    m.materials.push(Material { name: "STEEL".into(), young: Some(210000.0), poisson: Some(0.3), other_behaviours: vec![] });
    m.properties.push(Property::Shell { thickness: 1.0, material: Some(0), offset: 0.0, opaque: false, elset: "EALL".into() });
    let deck = model_deck(&m, type_name);
    Patch { model: m, deck, normals, perimeter, interior, grid, size: (nu, nv) }
}

/// Flat model-definition text for a single-type shell model (what the lead's writer produces).
pub fn model_deck(m: &FeModel, type_name: &str) -> String {
    let mut s = String::from("** generated test patch\n*NODE, NSET=NALL\n");
    for (id, x) in m.node_ids.iter().zip(&m.coords) {
        s += &format!("{id}, {:.12e}, {:.12e}, {:.12e}\n", x[0], x[1], x[2]);
    }
    s += &format!("*ELEMENT, TYPE={type_name}, ELSET=EALL\n");
    for e in &m.elements {
        let ids: Vec<String> = e.nodes.iter().map(|&n| m.node_ids[n as usize].to_string()).collect();
        s += &format!("{}, {}\n", e.id, ids.join(", "));
    }
    s += "*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=EALL, MATERIAL=STEEL\n1.\n";
    s
}

/// Rigid motion t + ω × (x − x0) at x.
pub fn rigid(x: [f64; 3]) -> [f64; 3] {
    let t = [0.3, -0.2, 0.25];
    let w = [0.002, -0.003, 0.001];
    let x0 = [40.0, 20.0, 60.0];
    let r = [x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]];
    [t[0] + w[1] * r[2] - w[2] * r[1], t[1] + w[2] * r[0] - w[0] * r[2], t[2] + w[0] * r[1] - w[1] * r[0]]
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// docs/SOLVERS.md §1.1: perimeter gets the rigid motion, interior only its normal component.
pub fn rigid_load(p: &Patch) -> LoadCase {
    let mut prescribed: Vec<(u32, Prescribed)> =
        p.perimeter.iter().map(|&k| (k, Prescribed::Vector(rigid(p.model.coords[k as usize])))).collect();
    prescribed.extend(p.interior.iter().map(|&k| {
        let n = p.normals[k as usize];
        (k, Prescribed::Normal { normal: n, value: dot(n, rigid(p.model.coords[k as usize])) })
    }));
    LoadCase { prescribed }
}

/// Perimeter fixed, interior pushed along the normal by a smooth bump of height `h`.
pub fn bump_load(p: &Patch, h: f64) -> LoadCase {
    let mut prescribed: Vec<(u32, Prescribed)> = p.perimeter.iter().map(|&k| (k, Prescribed::Vector([0.0; 3]))).collect();
    prescribed.extend(p.interior.iter().map(|&k| {
        let (i, j) = p.grid[k as usize];
        let (s, t) = (i as f64 / p.size.0 as f64, j as f64 / p.size.1 as f64);
        let d = h * (std::f64::consts::PI * s).sin() * (std::f64::consts::PI * t).sin();
        (k, Prescribed::Normal { normal: p.normals[k as usize], value: d })
    }));
    LoadCase { prescribed }
}

pub fn limits(timeout: Duration) -> Limits {
    Limits { timeout, grace: Duration::from_secs(2), threads: 1 }
}

pub fn job<'a>(name: &'a str, p: &'a Patch, load: &'a LoadCase) -> SolveJob<'a> {
    SolveJob { name, model: &p.model, coords: &p.model.coords, load, normals: Some(&p.normals), limits: limits(Duration::from_secs(60)) }
}

/// The adapter running `command` with job directories `dir/NAME` and `deck` as the model definition.
pub fn solver_in(command: &Path, dir: &Path, deck: &str) -> twinmorph_calculix::CalculixSolver {
    let jobs = twinmorph_solver_api::ExternalJobs::fixed(dir, deck.to_string());
    twinmorph_calculix::CalculixSolver::with_command(vec![command.display().to_string()]).with_jobs(jobs)
}

/// The ccx executable, or `None` (with a loud message) when it is missing and CI is unset.
/// Under `CI=true` a missing ccx fails the test.
pub fn ccx() -> Option<PathBuf> {
    let found = twinmorph_solver_api::launcher::find_program("ccx", std::env::var_os("PATH").as_deref());
    if found.is_none() {
        if std::env::var("CI").map(|v| v == "true" || v == "1").unwrap_or(false) {
            panic!("CI is set but ccx is not in PATH: install calculix-ccx");
        }
        eprintln!("\n!!!!!!!! SKIPPED: ccx not found in PATH (install Debian calculix-ccx); this test did NOT run !!!!!!!!\n");
    }
    found
}

/// An executable shell script in `dir`.
pub fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}
