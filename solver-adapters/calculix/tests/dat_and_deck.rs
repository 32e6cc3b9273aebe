//! Without ccx: the `.dat` reader on a real ccx 2.20 output (`tests/data/tiny.*`, a run the
//! project recorded; see tests/data/README.md), the morph step text and the invocation, by snapshot.

use std::path::Path;
use std::time::Duration;
use twinmorph_calculix::{dat, deck, invocation};
use twinmorph_solver_api::{
    Element, ElementFamily, FeModel, Launcher, LauncherSource, Limits, LinearConstraint, LoadCase, Prescribed, SolveJob,
};

#[test]
fn real_dat_blocks_and_values() {
    let text = include_str!("data/tiny.dat");
    let b = dat::parse_dat(text).unwrap();
    let summary: Vec<(&str, &str, f64, usize)> = b.iter().map(|b| (b.kind.as_str(), b.set.as_str(), b.time, b.rows.len())).collect();
    assert_eq!(
        summary,
        vec![
            ("displacements", "NALL", 1.0, 6),
            ("displacements", "NALL", 1.0, 6),
            ("forces", "LEFT", 1.0, 2),
            ("total force", "LEFT", 1.0, 1),
            ("displacements", "NALL", 2.0, 6),
        ]
    );
    // Node 5 has a *TRANSFORM: local in the first block, global (GLOBAL=YES) in the second.
    let r5 = &b[0].rows[4];
    assert_eq!((r5.node, r5.local), (5, true));
    assert_eq!(r5.values, vec![5.000000e-02, -2.417766e-03, -3.228451e-03]);
    let g5 = &b[1].rows[4];
    assert_eq!((g5.node, g5.local), (5, false));
    assert_eq!(g5.values, vec![-2.417766e-03, -3.228451e-03, 5.000000e-02]);
    assert_eq!(b[1].rows[1].values, vec![-9.138602e-03, -8.293981e-03, 2.509139e-01]);
    assert_eq!(b[3].rows[0].values, vec![1.147487e03, 1.942257e02, -1.055011e02]);
    // The deck's BCs, as ccx's own numbers show them: node 3 moved by (0.01, 0.01, 0.01) in
    // step 1 and 0.02 in step 2 (OP=MOD), node 6 by -0.02 in z.
    assert_eq!(b[1].rows[2].values, vec![0.01; 3]);
    assert_eq!(b[4].rows[2].values, vec![0.02; 3]);
    assert_eq!(b[4].rows[5].values, vec![0.0, 0.0, -0.02]);
}

fn tiny_model() -> FeModel {
    FeModel {
        node_ids: vec![10, 20, 30, 40],
        coords: vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0], [0.0, 10.0, 0.0]],
        elements: vec![Element {
            id: 7,
            type_name: "S4R".into(),
            family: ElementFamily::Shell4,
            // Clockwise seen from +z: the element normal is -z.
            nodes: vec![0, 3, 2, 1],
            property: None,
        }],
        equations: vec![LinearConstraint { terms: vec![(3, 3, 1.0), (2, 3, -1.0)] }],
        ..Default::default()
    }
}

#[test]
fn morph_step_snapshot() {
    let m = tiny_model();
    let load = LoadCase {
        prescribed: vec![
            (0, Prescribed::Vector([0.0, 0.0, 0.0])),
            (1, Prescribed::Vector([0.5, -0.25, 0.0])),
            (2, Prescribed::Normal { normal: [0.0, 0.6, 0.8], value: 0.125 }),
            // Node 40's DOF 3 is dependent in the model's *EQUATION: DOF 2 leads instead.
            (3, Prescribed::Normal { normal: [0.0, -0.6, 0.8], value: 0.0 }),
        ],
    };
    let normals = vec![[0.0, 0.0, 1.0]; 4];
    let job = SolveJob {
        name: "iter_001",
        model: &m,
        coords: &m.coords,
        load: &load,
        normals: Some(&normals),
        limits: Limits { timeout: Duration::from_secs(60), grace: Duration::from_secs(1), threads: 3 },
    };
    let text = deck::morph_step(&job, "").unwrap();
    let expected = "\
**
** ---- twinmorph morph step: everything below is generated ----
**
** dummy node: DOF 1 = 1 carries the prescribed normal displacements
*NODE
41, 0., 0., 0.
*NSET, NSET=TWINMORPH_NODES
10, 20, 30, 40,
*NORMAL
7, 10, 0., 0., -1.000000000000e0
7, 40, 0., 0., -1.000000000000e0
7, 30, 0., 0., -1.000000000000e0
7, 20, 0., 0., -1.000000000000e0
*EQUATION
3
30, 3, 8.000000000000e-1, 30, 2, 6.000000000000e-1, 41, 1, -1.250000000000e-1
2
40, 2, -6.000000000000e-1, 40, 3, 8.000000000000e-1
*STEP
*STATIC
*BOUNDARY
10, 1, 1, 0.
10, 2, 2, 0.
10, 3, 3, 0.
20, 1, 1, 5.000000000000e-1
20, 2, 2, -2.500000000000e-1
20, 3, 3, 0.
41, 1, 1, 1.
*NODE PRINT, NSET=TWINMORPH_NODES, GLOBAL=YES
U
*END STEP
";
    assert_eq!(text, expected, "\n--- got ---\n{text}");

    let launcher = Launcher { program: "/opt/bin/srun".into(), args: vec!["-n1".into(), "ccx".into()], source: LauncherSource::Configured };
    let inv = invocation(&launcher, &job, Path::new("/work/job"), "*NODE\n...").unwrap();
    assert_eq!(inv.program, Path::new("/opt/bin/srun"));
    assert_eq!(inv.args, vec!["-n1", "ccx", "-i", "iter_001"]);
    assert_eq!(inv.cwd, Path::new("/work/job"));
    assert!(inv.env.contains(&("OMP_NUM_THREADS".into(), "3".into())));
    assert_eq!(inv.files.len(), 1);
    assert_eq!(inv.files[0].0, Path::new("iter_001.inp"));
    assert!(inv.files[0].1.starts_with("*NODE\n...\n**\n") && inv.files[0].1.ends_with("*END STEP\n"));
    assert_eq!((inv.stdout_file.as_path(), inv.stderr_file.as_path()), (Path::new("iter_001.stdout"), Path::new("iter_001.stderr")));
}

#[test]
fn bad_jobs_are_refused_with_the_node_named() {
    let m = tiny_model();
    let mk = |p: Prescribed| LoadCase { prescribed: vec![(3, p)] };
    let base = |load: &LoadCase, name: &'static str| {
        let job = SolveJob { name, model: &m, coords: &m.coords, load, normals: None, limits: Limits::default() };
        deck::morph_step(&job, "").map(|_| ()).map_err(|e| e.to_string())
    };
    let zero = mk(Prescribed::Normal { normal: [0.0; 3], value: 1.0 });
    assert!(base(&zero, "j").unwrap_err().contains("node 40"));
    let nan = mk(Prescribed::Vector([f64::NAN, 0.0, 0.0]));
    assert!(base(&nan, "j").unwrap_err().contains("node 40"));
    let dep = mk(Prescribed::Vector([0.0; 3]));
    assert!(base(&dep, "j").unwrap_err().contains("dependent DOF"));
    let ok = mk(Prescribed::Normal { normal: [1.0, 0.0, 0.0], value: 1.0 });
    assert!(base(&ok, "bad name").unwrap_err().contains("file stem"));
    base(&ok, "fine_01").unwrap();
}
