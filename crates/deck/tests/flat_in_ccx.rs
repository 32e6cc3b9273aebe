//! The flat model-definition deck is a deck ccx runs: an edited plate (coordinates moved,
//! mesh in an include) written flat, a step appended as the solver adapters do, run by ccx.

use std::process::Command;
use twinmorph_deck::{LoadedDeck, ParseOptions};

fn ccx_available() -> bool {
    let ok = Command::new("ccx").arg("-v").output().is_ok();
    if !ok {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("ccx not installed (apt-get install calculix-ccx)");
        }
        eprintln!("SKIPPED: ccx not installed; CI unset, so not failing");
    }
    ok
}

fn plate_mesh(n: usize) -> String {
    let mut s = String::from("*NODE, NSET=NALL\n");
    for j in 0..=n {
        for i in 0..=n {
            s.push_str(&format!("{}, {}., {}., 0.\n", j * (n + 1) + i + 1, 10 * i, 10 * j));
        }
    }
    s.push_str("*ELEMENT, TYPE=S4R, ELSET=PLATE\n");
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            s.push_str(&format!("{}, {}, {}, {}, {}\n", j * n + i + 1, a, a + 1, a + n + 2, a + n + 1));
        }
    }
    s
}

#[test]
fn flat_deck_of_an_edited_plate_runs_in_ccx() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("model");
    std::fs::create_dir_all(src.join("mesh")).unwrap();
    std::fs::write(src.join("mesh/plate.inp"), plate_mesh(4)).unwrap();
    std::fs::write(
        src.join("plate.inp"),
        "*INCLUDE, INPUT=mesh/plate.inp\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n\
         *SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL\n1.5\n*STEP\n*STATIC\n*CLOAD\n13, 3, 1.\n*END STEP\n",
    )
    .unwrap();
    let mut d = LoadedDeck::load(&src.join("plate.inp"), &ParseOptions::default()).unwrap();
    // Lift the middle node by 0.5 mm: a bump, as a morph iteration would produce.
    let moved: Vec<(i64, [f64; 3])> = vec![(13, [20.0, 20.0, 0.5])];
    d.set_coordinates(&moved).unwrap();
    let (mut flat, omitted) = d.flat_model_deck();
    assert!(omitted.is_empty());
    assert!(flat.contains("\n13, 20., 20., 0.5\n"), "{flat}");
    flat.push_str(
        "*BOUNDARY\n1, 1, 6\n5, 1, 6\n21, 1, 6\n25, 1, 6\n*STEP\n*STATIC\n*CLOAD\n13, 3, 10.\n*NODE PRINT, NSET=NALL\nU\n*END STEP\n",
    );
    let job = dir.path().join("job");
    std::fs::create_dir_all(&job).unwrap();
    std::fs::write(job.join("flat.inp"), &flat).unwrap();
    let o = Command::new("ccx").arg("flat").current_dir(&job).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && stdout.contains("Job finished") && !stdout.contains("*ERROR"), "{stdout}");
    let dat = std::fs::read_to_string(job.join("flat.dat")).unwrap();
    let w13: f64 = dat
        .lines()
        .find_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.len() == 4 && f[0] == "13").then(|| f[3].parse().unwrap())
        })
        .expect("node 13 in the .dat");
    assert!(w13 > 0.0 && w13.is_finite(), "w13 = {w13}");
}

/// The nodes and S4 elements of a 4 × 2 plate of 10 mm cells, ids from `node0 + 1` and
/// `elem0 + 1`, moved by `dx`; a SPRINGA from its first node to its last as element
/// `elem0 + 20`.
fn plate_block(node0: usize, elem0: usize, dx: f64) -> String {
    let mut s = String::from("*NODE\n");
    for j in 0..3 {
        for i in 0..5 {
            s.push_str(&format!("{}, {}, {}., 0.\n", node0 + j * 5 + i + 1, dx + 10.0 * i as f64, 10 * j));
        }
    }
    s.push_str(&format!("*ELEMENT, TYPE=S4, ELSET=ALL{elem0}\n"));
    for j in 0..2 {
        for i in 0..4 {
            let a = node0 + j * 5 + i + 1;
            s.push_str(&format!("{}, {}, {}, {}, {}\n", elem0 + j * 4 + i + 1, a, a + 1, a + 6, a + 5));
        }
    }
    s.push_str(&format!("*ELEMENT, TYPE=SPRINGA, ELSET=SPR{elem0}\n{}, {}, {}\n", elem0 + 20, node0 + 1, node0 + 15));
    s
}

fn ccx_displacements(dir: &std::path::Path, name: &str, text: &str) -> Vec<(i64, [f64; 3])> {
    std::fs::write(dir.join(format!("{name}.inp")), text).unwrap();
    let o = Command::new("ccx").arg(name).current_dir(dir).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && stdout.contains("Job finished") && !stdout.contains("*ERROR"), "{name}: {stdout}");
    let dat = std::fs::read_to_string(dir.join(format!("{name}.dat"))).unwrap();
    dat.lines()
        .filter_map(|l| {
            let f: Vec<f64> = l.split_whitespace().map(|x| x.parse().ok()).collect::<Option<_>>()?;
            (f.len() == 4).then(|| (f[0] as i64, [f[1], f[2], f[3]]))
        })
        .collect()
}

/// The same nodes, each within 1e-9 of `largest` (at least 1) of the reference.
fn assert_node_for_node(ours: &[(i64, [f64; 3])], reference: &[(i64, [f64; 3])], largest: f64) {
    assert_eq!(ours.len(), reference.len());
    for ((a, u), (b, v)) in ours.iter().zip(reference) {
        assert_eq!(a, b);
        let diff = (0..3).map(|k| (u[k] - v[k]).powi(2)).sum::<f64>().sqrt();
        assert!(diff <= 1e-9 * largest.max(1.0), "node {a}: {u:?} against {v:?}");
    }
}

/// A `*TIE` in the assembly and springs in a part reach ccx: the flat deck of two instances
/// of a plate, tied along their common edge, runs in ccx as the same model written without
/// parts does, node for node.
#[test]
fn a_tie_in_the_assembly_and_springs_in_a_part_run_in_ccx_as_without_parts() {
    if !ccx_available() {
        return;
    }
    let part = plate_block(0, 0, 0.0).replace("ALL0", "ALL").replace("SPR0", "SPR");
    let deck = format!(
        "*HEADING\ntwo tied plates\n*PART, NAME=PLATE\n{part}*SPRING, ELSET=SPR\n\n50.\n*NSET, NSET=LEFT\n1, 6, 11\n\
*SURFACE, NAME=TOP, TYPE=ELEMENT\nALL, SPOS\n*SHELL SECTION, ELSET=ALL, MATERIAL=STEEL\n1.0\n*END PART\n\
*ASSEMBLY, NAME=A\n*INSTANCE, NAME=P1, PART=PLATE\n*END INSTANCE\n*INSTANCE, NAME=P2, PART=PLATE\n40., 0., 0.\n*END INSTANCE\n\
*SURFACE, NAME=S2LEFT, TYPE=NODE\nP2.LEFT\n*TIE, NAME=SEAM, POSITION TOLERANCE=1.0\nS2LEFT, P1.TOP\n*END ASSEMBLY\n\
*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n"
    );
    let flat_parts = format!("{}{}{}", plate_block(0, 0, 0.0), plate_block(15, 20, 40.0), "");
    let by_hand = format!(
        "{flat_parts}*SPRING, ELSET=SPR0\n\n50.\n*SPRING, ELSET=SPR20\n\n50.\n\
*SHELL SECTION, ELSET=ALL0, MATERIAL=STEEL\n1.0\n*SHELL SECTION, ELSET=ALL20, MATERIAL=STEEL\n1.0\n\
*NSET, NSET=S\n16, 21, 26\n*SURFACE, NAME=S, TYPE=NODE\nS\n*SURFACE, NAME=M, TYPE=ELEMENT\nALL0, SPOS\n\
*TIE, NAME=SEAM, POSITION TOLERANCE=1.0\nS, M\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n"
    );
    let step = "*NSET, NSET=EVERY, GENERATE\n1, 30, 1\n*BOUNDARY\n1, 1, 6\n6, 1, 6\n11, 1, 6\n\
*STEP\n*STATIC\n*CLOAD\n20, 1, 100.\n30, 2, 20.\n25, 3, 1.\n*NODE PRINT, NSET=EVERY\nU\n*END STEP\n";
    let d = LoadedDeck::from_bytes(std::path::Path::new("parts.inp"), deck.as_bytes(), &ParseOptions::default()).unwrap();
    let (flat, omitted) = d.flat_model_deck();
    assert!(omitted.iter().all(|o| !o.contains("TIE") && !o.contains("SPRING")), "{omitted:?}");
    let dir = tempfile::tempdir().unwrap();
    let ours = ccx_displacements(dir.path(), "flat", &format!("{flat}{step}"));
    let reference = ccx_displacements(dir.path(), "by_hand", &format!("{by_hand}{step}"));
    assert_eq!(ours.len(), 30);
    let largest = reference.iter().map(|(_, u)| u.iter().map(|x| x * x).sum::<f64>().sqrt()).fold(0.0, f64::max);
    assert!(largest > 1e-4, "the load moved nothing: {reference:?}");
    // the seam is tied: the right plate's edge follows the left plate's
    assert!(reference.iter().any(|(id, u)| *id == 16 && u[0].abs() > 1e-6), "{reference:?}");
    assert_node_for_node(&ours, &reference, largest);
}

/// A part's element surface and instance-qualified labels reach ccx on global ids: a pressure
/// on one instance's surface and a force on the other's node, in the step as written, give
/// what the same model written without parts gives.
#[test]
fn a_part_surface_and_qualified_labels_in_the_step_run_in_ccx_as_without_parts() {
    if !ccx_available() {
        return;
    }
    let part = plate_block(0, 0, 0.0).replace("ALL0", "ALL").replace("SPR0", "SPR");
    let deck = format!(
        "*HEADING\ntwo plates\n*PART, NAME=PLATE\n{part}*SPRING, ELSET=SPR\n\n50.\n*SURFACE, NAME=TOP, TYPE=ELEMENT\nALL, SPOS\n\
*SHELL SECTION, ELSET=ALL, MATERIAL=STEEL\n1.0\n*END PART\n*ASSEMBLY, NAME=A\n*INSTANCE, NAME=P1, PART=PLATE\n*END INSTANCE\n\
*INSTANCE, NAME=P2, PART=PLATE\n40., 0., 0.\n*END INSTANCE\n*NSET, NSET=HELD\nP1.1, P1.6, P1.11, P2.1, P2.6, P2.11\n\
*NSET, NSET=EVERY, INSTANCE=P1, GENERATE\n1, 15, 1\n*NSET, NSET=EVERY, INSTANCE=P2, GENERATE\n1, 15, 1\n*END ASSEMBLY\n\
*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*STEP\n*STATIC\n*BOUNDARY\nHELD, 1, 6\n*DSLOAD\nP1.TOP, P, 0.01\n\
*CLOAD\nP2.15, 3, 2.\n*NODE PRINT, NSET=EVERY\nU\n*END STEP\n"
    );
    let by_hand = format!(
        "{}{}*SPRING, ELSET=SPR0\n\n50.\n*SPRING, ELSET=SPR20\n\n50.\n\
*SHELL SECTION, ELSET=ALL0, MATERIAL=STEEL\n1.0\n*SHELL SECTION, ELSET=ALL20, MATERIAL=STEEL\n1.0\n\
*SURFACE, NAME=T1, TYPE=ELEMENT\nALL0, SPOS\n*NSET, NSET=HELD\n1, 6, 11, 16, 21, 26\n*NSET, NSET=EVERY, GENERATE\n1, 30, 1\n\
*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*STEP\n*STATIC\n*BOUNDARY\nHELD, 1, 6\n*DSLOAD\nT1, P, 0.01\n\
*CLOAD\n30, 3, 2.\n*NODE PRINT, NSET=EVERY\nU\n*END STEP\n",
        plate_block(0, 0, 0.0),
        plate_block(15, 20, 40.0)
    );
    let d = LoadedDeck::from_bytes(std::path::Path::new("parts.inp"), deck.as_bytes(), &ParseOptions::default()).unwrap();
    let (flat, omitted) = d.flattened_deck();
    assert!(omitted.is_empty(), "{omitted:?}");
    let dir = tempfile::tempdir().unwrap();
    let ours = ccx_displacements(dir.path(), "flat", &flat);
    let reference = ccx_displacements(dir.path(), "by_hand", &by_hand);
    assert_eq!(ours.len(), 30);
    let largest = reference.iter().map(|(_, u)| u.iter().map(|x| x * x).sum::<f64>().sqrt()).fold(0.0, f64::max);
    // both loads act: the pressed plate and the pushed one move
    assert!(reference.iter().any(|(id, u)| *id == 15 && u[2].abs() > 1e-3 * largest), "{reference:?}");
    assert!(reference.iter().any(|(id, u)| *id == 30 && u[2].abs() > 1e-3 * largest), "{reference:?}");
    assert_node_for_node(&ours, &reference, largest);
}
