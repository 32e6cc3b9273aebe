//! Constraints (*EQUATION, *MPC BEAM/TIE, *TIE), symbolic reuse across changing prescribed
//! sets, refusals of unmodelled features and mechanism detection.
#![allow(clippy::needless_range_loop, clippy::type_complexity)]

use twinmorph_builtin::case::{NodeBc, StaticCase};
use twinmorph_builtin::engine::Engine;
use twinmorph_builtin::error::BuiltinError;
use twinmorph_builtin::meshgen::{append, grid, node, regular, GridSpec};
use twinmorph_builtin::BuiltinSolver;
use twinmorph_solver_api::*;

fn plate(nx: usize, ny: usize, x0: f64) -> (FeModel, GridSpec) {
    let spec = GridSpec { nx, ny, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
    (grid(&spec, |u, v| [x0 + 10.0 * nx as f64 * u, 10.0 * ny as f64 * v, 0.0], regular), spec)
}

fn clamp_left(spec: &GridSpec) -> Vec<(u32, NodeBc)> {
    (0..=spec.ny).map(|j| (node(spec, 0, j), NodeBc { frame: None, fixed: [Some(0.0); 6] })).collect()
}

/// Two plates side by side, the second joined to the first by `join`; a tip load on the second.
fn two_plates(join: impl Fn(&mut FeModel, &GridSpec, u32)) -> Result<(Vec<[f64; 6]>, FeModel), BuiltinError> {
    let (mut m, spec) = plate(4, 2, 0.0);
    let (m2, _) = plate(4, 2, 40.0);
    let off = append(&mut m, m2, 100);
    join(&mut m, &spec, off);
    let tip: Vec<(u32, [f64; 6])> = (0..=2).map(|j| (off + node(&spec, 4, j), [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])).collect();
    let case = StaticCase { bcs: clamp_left(&spec), forces: tip };
    Engine::new(1).solve(&m, &case).map(|s| (s.u, m))
}

#[test]
fn joined_plates_equal_one_plate() {
    // reference: one 8×2 plate with the same load
    let (m, spec) = plate(8, 2, 0.0);
    let tip: Vec<(u32, [f64; 6])> = (0..=2).map(|j| (node(&spec, 8, j), [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])).collect();
    let whole = Engine::new(1).solve(&m, &StaticCase { bcs: clamp_left(&spec), forces: tip }).unwrap();
    let w_ref = whole.u[node(&spec, 8, 1) as usize][2];
    assert!(w_ref > 0.0);
    let joints: Vec<(&str, Box<dyn Fn(&mut FeModel, &GridSpec, u32)>)> = vec![
        (
            "*MPC TIE",
            Box::new(|m: &mut FeModel, s: &GridSpec, off| {
                for j in 0..=2 {
                    m.mpcs.push(Mpc::Tie { nodes: vec![node(s, 4, j), off + node(s, 0, j)] });
                }
            }),
        ),
        (
            "*MPC BEAM",
            Box::new(|m: &mut FeModel, s: &GridSpec, off| {
                for j in 0..=2 {
                    m.mpcs.push(Mpc::Beam { nodes: [node(s, 4, j), off + node(s, 0, j)] });
                }
            }),
        ),
        (
            "*EQUATION",
            Box::new(|m: &mut FeModel, s: &GridSpec, off| {
                for j in 0..=2 {
                    for d in 1..=6u8 {
                        m.equations.push(LinearConstraint { terms: vec![(off + node(s, 0, j), d, 1.0), (node(s, 4, j), d, -1.0)] });
                    }
                }
            }),
        ),
        (
            "*TIE",
            Box::new(|m: &mut FeModel, s: &GridSpec, off| {
                let faces = m.elements.iter().filter(|e| e.id < 100).map(|e| e.nodes.clone()).collect();
                m.ties.push(Tie {
                    name: "T".into(),
                    slave_nodes: (0..=2).map(|j| off + node(s, 0, j)).collect(),
                    master_faces: faces,
                    position_tolerance: None,
                    adjust: false,
                    no_rotation: false,
                });
            }),
        ),
    ];
    for (name, join) in joints {
        let (u, _) = two_plates(join).unwrap();
        let w = u[(15 + node(&GridSpec { nx: 4, ny: 2, triangles: false, young: 0.0, poisson: 0.0, thickness: 0.0 }, 4, 1)) as usize][2];
        eprintln!("{name}: tip w {w:.6e} vs single plate {w_ref:.6e}");
        assert!((w - w_ref).abs() < 1e-9 * w_ref, "{name}: {w} vs {w_ref}");
    }
    // a *TIE with NO ROTATION joins the edge as a hinge: the second plate turns about it
    let hinged = two_plates(|m: &mut FeModel, s: &GridSpec, off| {
        let faces = m.elements.iter().filter(|e| e.id < 100).map(|e| e.nodes.clone()).collect();
        let slave_nodes = (0..=2).map(|j| off + node(s, 0, j)).collect();
        m.ties.push(Tie { name: "T".into(), slave_nodes, master_faces: faces, position_tolerance: None, adjust: false, no_rotation: true });
    });
    assert!(matches!(hinged, Err(BuiltinError::Mechanism { .. })), "{:?}", hinged.map(|_| ()));
    // without a joint the second plate floats: reported as a mechanism naming its nodes
    match two_plates(|_, _, _| {}) {
        Err(BuiltinError::Mechanism { nodes, .. }) => assert!(nodes.iter().all(|&id| id > 15)),
        other => panic!("expected a mechanism, got {:?}", other.map(|_| ())),
    }
}

#[test]
fn mechanism_inside_a_held_part_is_detected() {
    // a plate held at one node only (translations): rotations about that node are free
    let (m, spec) = plate(3, 3, 0.0);
    let case = StaticCase {
        bcs: vec![(node(&spec, 0, 0), NodeBc::translation([0.0; 3])), (node(&spec, 3, 3), NodeBc::normal([0.0, 0.0, 1.0], 0.1))],
        forces: vec![],
    };
    match Engine::new(1).solve(&m, &case) {
        Err(BuiltinError::Mechanism { description, nodes }) => {
            eprintln!("{description}");
            assert!(!nodes.is_empty());
        }
        other => panic!("expected a mechanism, got {:?}", other.map(|s| s.u[5])),
    }
}

#[test]
fn symbolic_is_reused_when_the_prescribed_set_changes() {
    let (m, spec) = plate(6, 6, 0.0);
    let mut e = Engine::new(1);
    let mut bcs = clamp_left(&spec);
    bcs.push((node(&spec, 6, 6), NodeBc::normal([0.0, 0.6, 0.8], 0.5)));
    let a = e.solve(&m, &StaticCase { bcs: bcs.clone(), forces: vec![] }).unwrap();
    assert!(!a.stats.symbolic_reused);
    bcs.push((node(&spec, 3, 3), NodeBc::normal([0.0, 0.0, 1.0], -0.2)));
    bcs.push((node(&spec, 6, 0), NodeBc::translation([0.0, 0.0, 0.3])));
    let b = e.solve(&m, &StaticCase { bcs: bcs.clone(), forces: vec![] }).unwrap();
    assert!(b.stats.symbolic_reused);
    let u = b.u[node(&spec, 6, 6) as usize];
    assert!((0.6 * u[1] + 0.8 * u[2] - 0.5).abs() < 1e-12);
    assert!((b.u[node(&spec, 3, 3) as usize][2] + 0.2).abs() < 1e-12);
    // a fresh engine gives the same numbers
    let c = Engine::new(1).solve(&m, &StaticCase { bcs, forces: vec![] }).unwrap();
    for (x, y) in b.u.iter().zip(&c.u) {
        for k in 0..6 {
            assert!((x[k] - y[k]).abs() < 1e-12);
        }
    }
}

#[test]
fn unmodelled_features_are_refused_with_advice() {
    let (mut m, spec) = plate(2, 2, 0.0);
    let case = StaticCase { bcs: clamp_left(&spec), forces: vec![] };
    m.unsupported.push(UnsupportedFeature { keyword: "*CONTACT PAIR".into(), location: "a.inp:12".into(), instead: None });
    let e = Engine::new(1).solve(&m, &case).unwrap_err().to_string();
    assert!(e.contains("*CONTACT PAIR") && e.contains("a.inp:12") && e.contains("--solver calculix"), "{e}");
    m.unsupported.clear();
    m.elements[0].family = ElementFamily::Other;
    m.elements[0].type_name = "C3D8".into();
    let e = Engine::new(1).solve(&m, &case).unwrap_err().to_string();
    assert!(e.contains("C3D8") && e.contains("--solver abaqus"), "{e}");
    m.elements[0].family = ElementFamily::Shell4;
    m.properties[0] = Property::Other { keyword: "*SOLID SECTION".into(), elset: "EALL".into() };
    let e = Engine::new(1).solve(&m, &case).unwrap_err().to_string();
    assert!(e.contains("*SOLID SECTION"), "{e}");
}

#[test]
fn prescribed_dependent_dof_is_a_clear_conflict() {
    let (mut m, spec) = plate(2, 1, 0.0);
    m.equations.push(LinearConstraint { terms: vec![(node(&spec, 2, 1), 3, 1.0), (node(&spec, 2, 0), 3, -1.0)] });
    let mut bcs = clamp_left(&spec);
    bcs.push((node(&spec, 2, 1), NodeBc::normal([0.0, 0.0, 1.0], 1.0)));
    let e = Engine::new(1).solve(&m, &StaticCase { bcs, forces: vec![] }).unwrap_err();
    assert!(matches!(e, BuiltinError::Conflict { node: 6, .. }), "{e}");
}

#[test]
fn adapter_solves_in_process() {
    let (m, spec) = plate(4, 4, 0.0);
    let mut load = LoadCase::default();
    for j in 0..=4 {
        load.prescribed.push((node(&spec, 0, j), Prescribed::Vector([0.0; 3])));
        load.prescribed.push((node(&spec, 4, j), Prescribed::Vector([0.0, 0.0, 0.0])));
    }
    load.prescribed.push((node(&spec, 2, 2), Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: 1.5 }));
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build().unwrap();
    let mut s = BuiltinSolver::new();
    assert_eq!(s.id(), "builtin");
    let limits = Limits { threads: 1, ..Default::default() };
    let mut first = None;
    for _ in 0..2 {
        let job = SolveJob { name: "iter_000", model: &m, coords: &m.coords, load: &load, normals: None, limits };
        let d = rt.block_on(s.solve(&job)).unwrap();
        assert_eq!(d.u.len(), m.coords.len());
        assert!((d.u[node(&spec, 2, 2) as usize][2] - 1.5).abs() < 1e-12);
        assert!(d.u[node(&spec, 2, 1) as usize][2] > 0.1);
        first = Some(d);
    }
    assert!(s.last_stats.as_ref().unwrap().symbolic_reused);

    // The job's coordinates are the ones solved at, whatever the model's own are; a model that
    // differs in more than its coordinates is taken afresh.
    let stretched: Vec<[f64; 3]> = m.coords.iter().map(|x| [2.0 * x[0], x[1], x[2]]).collect();
    let job = SolveJob { name: "iter_001", model: &m, coords: &stretched, load: &load, normals: None, limits };
    let at_job_coords = rt.block_on(s.solve(&job)).unwrap();
    let m2 = twinmorph_solver_api::FeModel { coords: stretched.clone(), ..m.clone() };
    let mut fresh = BuiltinSolver::new();
    let job = SolveJob { name: "iter_001", model: &m2, coords: &m2.coords, load: &load, normals: None, limits };
    assert_eq!(at_job_coords, rt.block_on(fresh.solve(&job)).unwrap());
    assert_ne!(Some(&at_job_coords), first.as_ref());
    let mut thicker = m.clone();
    thicker.properties = thicker
        .properties
        .iter()
        .cloned()
        .map(|p| match p {
            twinmorph_solver_api::Property::Shell { thickness, material, offset, opaque, elset } => {
                twinmorph_solver_api::Property::Shell { thickness: 2.0 * thickness, material, offset, opaque, elset }
            }
            other => other,
        })
        .collect();
    let job = SolveJob { name: "iter_002", model: &thicker, coords: &thicker.coords, load: &load, normals: None, limits };
    let t = rt.block_on(s.solve(&job)).unwrap();
    let mut fresh = BuiltinSolver::new();
    assert_eq!(t, rt.block_on(fresh.solve(&job)).unwrap());
}

/// OFFSET = 0.5 (nodes on the top face) must equal a mid-surface shell whose nodes are joined
/// to separate top-face nodes by rigid links; `*NODAL THICKNESS` must override the section.
#[test]
fn offset_and_nodal_thickness_are_honoured() {
    let t = 2.0;
    let spec = GridSpec { nx: 4, ny: 2, triangles: false, young: 210e3, poisson: 0.3, thickness: t };
    let mut off = grid(&spec, |u, v| [40.0 * u, 20.0 * v, 0.0], regular);
    if let Property::Shell { offset, .. } = &mut off.properties[0] {
        *offset = 0.5;
    }
    let n = off.coords.len() as u32;
    let clamp: Vec<(u32, NodeBc)> = (0..=2).map(|j| (node(&spec, 0, j), NodeBc { frame: None, fixed: [Some(0.0); 6] })).collect();
    let pull: Vec<(u32, [f64; 6])> = (0..=2).map(|j| (node(&spec, 4, j), [100.0, 0.0, 0.0, 0.0, 0.0, 0.0])).collect();
    let a = Engine::new(1).solve(&off, &StaticCase { bcs: clamp.clone(), forces: pull.clone() }).unwrap();
    // reference: mid-surface mesh at z = −t/2 plus top nodes n..2n linked rigidly
    let mut linked = grid(&spec, |u, v| [40.0 * u, 20.0 * v, -t / 2.0], regular);
    let top: Vec<[f64; 3]> = off.coords.clone();
    linked.coords.extend(top);
    linked.node_ids = (1..=2 * n as i64).collect();
    for i in 0..n {
        linked.mpcs.push(Mpc::Beam { nodes: [i, i + n] });
    }
    let pull_top: Vec<(u32, [f64; 6])> = pull.iter().map(|&(i, f)| (i + n, f)).collect();
    let b = Engine::new(1).solve(&linked, &StaticCase { bcs: clamp.clone(), forces: pull_top }).unwrap();
    let w_tip = a.u[node(&spec, 4, 1) as usize][2];
    assert!(w_tip.abs() > 1e-4, "the eccentric pull must bend the plate ({w_tip})");
    for i in 0..n as usize {
        for k in 0..6 {
            assert!(
                (a.u[i][k] - b.u[i + n as usize][k]).abs() < 1e-9 * w_tip.abs(),
                "node {i} dof {k}: {} vs {}",
                a.u[i][k],
                b.u[i + n as usize][k]
            );
        }
    }
    // nodal thickness 2 with a section of 1 gives the section-2 answer
    let mut thin = grid(&GridSpec { thickness: 1.0, ..spec }, |u, v| [40.0 * u, 20.0 * v, 0.0], regular);
    thin.nodal_thickness = Some(vec![Some(t); n as usize]);
    let thick = grid(&spec, |u, v| [40.0 * u, 20.0 * v, 0.0], regular);
    let lift: Vec<(u32, [f64; 6])> = (0..=2).map(|j| (node(&spec, 4, j), [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])).collect();
    let c = Engine::new(1).solve(&thin, &StaticCase { bcs: clamp.clone(), forces: lift.clone() }).unwrap();
    let d = Engine::new(1).solve(&thick, &StaticCase { bcs: clamp, forces: lift }).unwrap();
    assert_eq!(c.u, d.u);
}

#[test]
fn bad_load_cases_are_errors_not_panics() {
    let (m, spec) = plate(2, 2, 0.0);
    let mut bcs = clamp_left(&spec);
    bcs.push((node(&spec, 2, 2), NodeBc::normal([0.0, 0.0, 0.0], 1.0)));
    let e = Engine::new(1).solve(&m, &StaticCase { bcs, forces: vec![] }).unwrap_err();
    assert!(matches!(e, BuiltinError::LoadCase(_)), "{e}");
    let e = Engine::new(1).solve(&m, &StaticCase { bcs: clamp_left(&spec), forces: vec![(99, [1.0; 6])] }).unwrap_err();
    assert!(matches!(e, BuiltinError::LoadCase(_)), "{e}");
    let mut twice = clamp_left(&spec);
    twice.push(twice[0]);
    let e = Engine::new(1).solve(&m, &StaticCase { bcs: twice, forces: vec![] }).unwrap_err();
    assert!(e.to_string().contains("prescribed twice"), "{e}");
}

/// A *TIE with non-matching meshes transmits a rigid motion exactly: plate B's edge nodes lie
/// inside plate A's faces; A gets a rigid motion on its perimeter, B no BC at all.
#[test]
fn tie_with_non_matching_nodes_transmits_rigid_motion() {
    let spec_a = GridSpec { nx: 4, ny: 2, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
    let mut m = grid(&spec_a, |u, v| [40.0 * u, 20.0 * v, 0.0], regular);
    let spec_b = GridSpec { nx: 3, ny: 3, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
    let b = grid(&spec_b, |u, v| [35.0 + 30.0 * u, 20.0 * v, 0.0], regular);
    let off = append(&mut m, b, 100);
    let faces = m.elements.iter().filter(|e| e.id < 100).map(|e| e.nodes.clone()).collect();
    m.ties.push(Tie {
        name: "AB".into(),
        slave_nodes: (0..=3).map(|j| off + node(&spec_b, 0, j)).collect(),
        master_faces: faces,
        position_tolerance: Some(0.01),
        adjust: false,
        no_rotation: false,
    });
    let (a, w) = ([0.3, -0.2, 0.5], [0.002, -0.003, 0.004]);
    let rigid = |x: [f64; 3]| [a[0] + w[1] * x[2] - w[2] * x[1], a[1] + w[2] * x[0] - w[0] * x[2], a[2] + w[0] * x[1] - w[1] * x[0]];
    let mut lc = LoadCase::default();
    for j in 0..=2 {
        for i in 0..=4 {
            if i == 0 || j == 0 || i == 4 || j == 2 {
                let n = node(&spec_a, i, j);
                lc.prescribed.push((n, Prescribed::Vector(rigid(m.coords[n as usize]))));
            }
        }
    }
    let sol = Engine::new(1).solve(&m, &StaticCase::from_load_case(&lc)).unwrap();
    let mut err = 0.0f64;
    for (n, u) in sol.u.iter().enumerate() {
        let r = rigid(m.coords[n]);
        for k in 0..3 {
            err = err.max((u[k] - r[k]).abs()).max((u[3 + k] - w[k]).abs() * 60.0);
        }
    }
    eprintln!("tie rigid transmission: max error {err:.2e} mm");
    assert!(err < 1e-9, "{err}");
}
