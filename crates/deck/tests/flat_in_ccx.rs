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
