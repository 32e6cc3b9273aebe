//! `twinmorph morph` end to end through the binary: outputs, the diff test (only node
//! coordinates change), exit codes of bad input, solver failure + `--resume`, and CalculiX.

mod common;

use common::{bin, ccx_available, sample};
use std::path::{Path, PathBuf};
use twinmorph_registration::RigidMotion;

/// Every line that differs is a node line of the same node with only coordinates changed.
fn assert_only_coordinates_changed(nominal: &str, morphed: &str) -> usize {
    let (a, b): (Vec<&str>, Vec<&str>) = (nominal.lines().collect(), morphed.lines().collect());
    assert_eq!(a.len(), b.len(), "line count changed");
    assert_eq!(nominal.ends_with('\n'), morphed.ends_with('\n'));
    let mut in_node_block = false;
    let mut changed = 0;
    for (x, y) in a.iter().zip(&b) {
        if x.starts_with('*') {
            in_node_block = x.to_ascii_uppercase().starts_with("*NODE") && !x.to_ascii_uppercase().starts_with("*NODE PRINT");
        }
        if x != y {
            assert!(in_node_block, "a line outside *NODE changed:\n{x}\n{y}");
            let (fx, fy): (Vec<&str>, Vec<&str>) = (x.split(',').collect(), y.split(',').collect());
            assert_eq!(fx.len(), fy.len());
            assert_eq!(fx[0], fy[0], "node id changed");
            for f in &fy[1..] {
                assert!(f.trim().parse::<f64>().is_ok(), "bad coordinate field {f:?}");
                assert!(f.trim().len() <= 20, "field longer than ccx reads: {f:?}");
            }
            changed += 1;
        }
    }
    changed
}

#[test]
fn morph_bundled_sample_writes_outputs_and_changes_only_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o =
        bin().args(["morph", "--solver", "builtin"]).arg(sample("model.inp")).arg(sample("scan.stl")).arg("-o").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let nominal = std::fs::read_to_string(sample("model.inp")).unwrap();
    let morphed = std::fs::read_to_string(out.join("morphed.inp")).unwrap();
    let changed = assert_only_coordinates_changed(&nominal, &morphed);
    assert!(changed > 1000, "only {changed} node lines changed");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let its = report["iterations"].as_array().unwrap();
    let best = &its[report["best_iteration"].as_u64().unwrap() as usize - 1];
    let max = best["after"]["max"].as_f64().unwrap();
    assert!(max <= 0.05, "max distance {max}");
    assert_eq!(report["stop"], "converged");
    let pvd = std::fs::read_to_string(out.join("morph.pvd")).unwrap();
    for it in 1..=its.len() {
        let name = format!("iterations/{it:02}.vtu");
        assert!(pvd.contains(&name), "{name} missing from morph.pvd");
        let vtu = std::fs::read(out.join(&name)).unwrap();
        assert!(vtu.starts_with(b"<?xml") && vtu.windows(15).any(|w| w == b"signed_distance"));
    }
    // The morphed deck is a valid deck whose nodes lie on the scan (compare agrees).
    let o = bin().args(["compare", "--json"]).arg(out.join("morphed.inp")).arg(sample("scan.stl")).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
}

fn write_shifted_scan(dir: &Path, dz: f64, scale: f64) -> PathBuf {
    let case = twinmorph::cases::generate(twinmorph::cases::CaseKind::BeadPanel, 5.0, Default::default());
    let coords: Vec<[f64; 3]> = case.scan_coords.iter().map(|c| [c[0] * scale, c[1] * scale, c[2] * scale + dz]).collect();
    let p = dir.join("scan.stl");
    std::fs::write(&p, twinmorph::cases::deck_out::stl_binary(&coords, &case.scan_tris)).unwrap();
    p
}

/// A morph with the built-in solver unless `args` name another (CI has ccx, which `auto` picks).
fn morph_exit(args: &[&str], model: &Path, scan: &Path, out: &Path) -> (Option<i32>, String) {
    let solver: &[&str] = if args.contains(&"--solver") { &[] } else { &["--solver", "builtin"] };
    let o = bin().arg("morph").arg(model).arg(scan).arg("-o").arg(out).args(solver).args(args).output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).to_string())
}

#[test]
fn bad_input_gives_clear_errors_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let far = write_shifted_scan(dir.path(), 500.0, 1.0);
    let (code, err) = morph_exit(&[], &sample("model.inp"), &far, &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("covers none"), "{err}");
    assert!(!out.exists(), "output written for a scan that misses the part");

    let inches = write_shifted_scan(dir.path(), 0.0, 25.4);
    let (code, err) = morph_exit(&[], &sample("model.inp"), &inches, &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("unit"), "{err}");

    let (code, err) = morph_exit(&["--measured", "NOSUCHSET"], &sample("model.inp"), &sample("scan.stl"), &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("NOSUCHSET") && err.contains("PART"), "{err}");

    let params = dir.path().join("p.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("decks/params/default.json")).unwrap())
            .unwrap();
    v["initial"]["class_b"]["n"] = 0.into();
    std::fs::write(&params, v.to_string()).unwrap();
    let (code, err) = morph_exit(&["-c", params.to_str().unwrap()], &sample("model.inp"), &sample("scan.stl"), &out);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("class_b"), "{err}");
    v["initial"]["class_b"]["n"] = 2.into();
    v["initial"]["normal_angle"] = 190.0.into();
    std::fs::write(&params, v.to_string()).unwrap();
    let (code, _) = morph_exit(&["-c", params.to_str().unwrap()], &sample("model.inp"), &sample("scan.stl"), &out);
    assert_eq!(code, Some(2));

    let beams = dir.path().join("beams.inp");
    std::fs::write(&beams, "*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n*ELEMENT, TYPE=B31, ELSET=B\n1, 1, 2\n").unwrap();
    let (code, err) = morph_exit(&[], &beams, &sample("scan.stl"), &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("no shell elements"), "{err}");
    assert!(!out.exists());

    // A deck the built-in solver would refuse is an input error before any iteration, at its
    // line: zero thickness (element line), an undefined material (section line).
    let nominal = std::fs::read_to_string(sample("model.inp")).unwrap();
    let zero_t = dir.path().join("zero_t.inp");
    std::fs::write(&zero_t, nominal.replace("MATERIAL=STEEL\n1.", "MATERIAL=STEEL\n0.")).unwrap();
    let (code, err) = morph_exit(&[], &zero_t, &sample("scan.stl"), &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("zero_t.inp:") && err.contains("thickness 0"), "{err}");
    let no_mat = dir.path().join("no_mat.inp");
    std::fs::write(&no_mat, nominal.replace("MATERIAL=STEEL\n1.", "MATERIAL=ALU\n1.")).unwrap();
    let (code, err) = morph_exit(&[], &no_mat, &sample("scan.stl"), &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("no_mat.inp:2621") && err.contains("ALU"), "{err}");
    assert!(!out.exists());
}

/// A ccx wrapper that fails on its `fail_on`-th call (counted in a file), like a killed job.
fn failing_wrapper(dir: &Path, fail_on: usize) -> PathBuf {
    let script = dir.join("ccx-wrapper");
    let counter = dir.join("calls");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\nn=$(cat '{c}' 2>/dev/null || echo 0)\nn=$((n+1))\necho $n > '{c}'\nif [ $n -eq {fail_on} ]; then echo '*ERROR: simulated crash' ; exit 9; fi\nexec ccx \"$@\"\n",
            c = counter.display()
        ),
    )
    .unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    script
}

#[test]
fn calculix_morph_solver_failure_then_resume_matches_uninterrupted_run() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let o = bin()
        .arg("morph")
        .arg(sample("model.inp"))
        .arg(sample("scan.stl"))
        .args(["--solver", "calculix", "--threads", "1", "-o"])
        .arg(&whole)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(whole.join("report.json")).unwrap()).unwrap();
    let its = report["iterations"].as_array().unwrap();
    let max = its[its.len() - 1]["after"]["max"].as_f64().unwrap();
    assert!(max <= 0.05, "ccx morph: max distance {max}");

    let split = dir.path().join("split");
    // Call 1 is the probe (`ccx -v`), call 2 the first solve: fail the second solve.
    let wrapper = failing_wrapper(dir.path(), 3);
    let run = |resume: bool| {
        let mut c = bin();
        c.arg("morph").arg(sample("model.inp")).arg(sample("scan.stl")).args(["--solver", "calculix", "--threads", "1", "-o"]).arg(&split);
        if resume {
            c.arg("--resume");
        }
        c.env("TWINMORPH_CCX", &wrapper).env("OMP_NUM_THREADS", "1").output().unwrap()
    };
    let o = run(false);
    assert_eq!(o.status.code(), Some(4), "solver failure must exit 4: {}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("iteration 2"));
    assert!(!split.join("morphed.inp").exists(), "no morphed deck after a failed run");
    assert!(split.join("checkpoint/state.json").exists(), "iteration 1 not checkpointed");
    let o = run(true);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(whole.join("morphed.inp")).unwrap(),
        std::fs::read(split.join("morphed.inp")).unwrap(),
        "resumed run differs from the uninterrupted one"
    );

    // A resume with other inputs is refused.
    let other = write_shifted_scan(dir.path(), 0.01, 1.0);
    let (code, err) = morph_exit(&["--resume", "--solver", "calculix"], &sample("model.inp"), &other, &split);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("inputs changed"), "{err}");
}

/// A *Part/*Instance deck: the morph writes part-local coordinates back through the inverse
/// instance transform, so the result equals the flat deck's morph moved by the translation.
#[test]
fn part_instance_deck_is_morphed_in_part_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let flat = std::fs::read_to_string(sample("model.inp")).unwrap();
    let (model_def, _) = flat.split_once("*STEP").unwrap();
    let mut deck = String::from("*HEADING\nbead panel as a part\n*PART, NAME=PANEL\n");
    for line in model_def.lines().skip(3) {
        if !line.starts_with("*NSET, NSET=NALL") && line != "NPART" && !line.trim().is_empty() {
            deck.push_str(line);
            deck.push('\n');
        }
    }
    deck.push_str("*END PART\n*ASSEMBLY, NAME=ASM\n*INSTANCE, NAME=PANEL-1, PART=PANEL\n10., 20., 5.\n*END INSTANCE\n*END ASSEMBLY\n");
    let model = dir.path().join("model.inp");
    std::fs::write(&model, &deck).unwrap();
    let case = twinmorph::cases::generate(twinmorph::cases::CaseKind::BeadPanel, 5.0, Default::default());
    let moved: Vec<[f64; 3]> = case.scan_coords.iter().map(|c| [c[0] + 10.0, c[1] + 20.0, c[2] + 5.0]).collect();
    let scan = dir.path().join("scan.stl");
    std::fs::write(&scan, twinmorph::cases::deck_out::stl_binary(&moved, &case.scan_tris)).unwrap();
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&[], &model, &scan, &out);
    assert_eq!(code, Some(0), "{err}");
    let morphed = std::fs::read_to_string(out.join("morphed.inp")).unwrap();
    assert_only_coordinates_changed(&deck, &morphed);
    // Part-local coordinates stay near the nominal part (not shifted by the instance offset).
    let node1: Vec<f64> = morphed.lines().nth(4).unwrap().split(',').skip(1).map(|f| f.trim().parse().unwrap()).collect();
    assert!((node1[0] - (-29.39)).abs() < 2.0 && (node1[1] - (-10.6)).abs() < 2.0 && node1[2].abs() < 4.0, "{node1:?}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["stop"], "converged");
}

/// A deck whose nodes live in an `*INCLUDE`d file: the morphed deck is written as the same
/// file set (root + include beside it), the include with only coordinates changed.
#[test]
fn included_node_file_is_written_beside_the_morphed_deck() {
    let dir = tempfile::tempdir().unwrap();
    let flat = std::fs::read_to_string(sample("model.inp")).unwrap();
    let start = flat.find("*NODE, NSET=NPART").unwrap();
    let end = flat.find("*ELEMENT").unwrap();
    std::fs::create_dir_all(dir.path().join("mesh")).unwrap();
    std::fs::write(dir.path().join("mesh/nodes.inp"), &flat[start..end]).unwrap();
    let root = format!("{}*INCLUDE, INPUT=mesh/nodes.inp\n{}", &flat[..start], &flat[end..]);
    std::fs::write(dir.path().join("model.inp"), &root).unwrap();
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&[], &dir.path().join("model.inp"), &sample("scan.stl"), &out);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("morphed.inp")).unwrap(), root, "the root file has no nodes and must not change");
    let nodes_in = std::fs::read_to_string(dir.path().join("mesh/nodes.inp")).unwrap();
    let nodes_out = std::fs::read_to_string(out.join("mesh/nodes.inp")).unwrap();
    assert!(assert_only_coordinates_changed(&nodes_in, &nodes_out) > 1000);
}

/// The bead panel with a contact pair of its two faces, a friction interaction and an
/// amplitude, its shells offset to their negative face as Abaqus spells it.
fn deck_with_contact(dir: &Path) -> PathBuf {
    let nominal = std::fs::read_to_string(sample("model.inp")).unwrap();
    let contact = "*PREPRINT, ECHO=NO, MODEL=NO, HISTORY=NO, CONTACT=NO\n*SURFACE, NAME=SA, TYPE=ELEMENT\nPART, SPOS\n*SURFACE, NAME=SB, TYPE=ELEMENT\nPART, SNEG\n\
*SURFACE INTERACTION, NAME=SI\n*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=HARD\n*FRICTION\n0.2\n\
*CONTACT PAIR, INTERACTION=SI, TYPE=SURFACE TO SURFACE\nSA, SB\n*AMPLITUDE, NAME=A1\n0., 0., 1., 1.\n";
    let p = dir.join("contact.inp");
    let offset = nominal.replacen("MATERIAL=STEEL\n", "MATERIAL=STEEL, OFFSET=SNEG\n", 1);
    std::fs::write(&p, offset.replacen("*STEP\n", &format!("{contact}*STEP\n"), 1)).unwrap();
    p
}

#[test]
fn contact_pairs_and_amplitudes_are_left_out_of_the_load_case_with_one_warning_each() {
    let dir = tempfile::tempdir().unwrap();
    let model = deck_with_contact(dir.path());
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&[], &model, &sample("scan.stl"), &out);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(err.matches("*CONTACT PAIR (x1) left out of the morph's load case").count(), 1, "{err}");
    assert!(err.contains("contact.inp:2636: *CONTACT PAIR") && err.contains("contact.inp:2638: *AMPLITUDE"), "{err}");
    let morphed = std::fs::read_to_string(out.join("morphed.inp")).unwrap();
    assert!(morphed.contains("*CONTACT PAIR, INTERACTION=SI") && morphed.contains("*AMPLITUDE, NAME=A1"));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let its = report["iterations"].as_array().unwrap();
    assert!(its[its.len() - 1]["after"]["max"].as_f64().unwrap() < 0.05);
    if !ccx_available() {
        return;
    }
    let outc = dir.path().join("outc");
    let (code, err) = morph_exit(&["--solver", "calculix", "--max-iterations", "1", "--threads", "1"], &model, &sample("scan.stl"), &outc);
    assert!(matches!(code, Some(0 | 1)), "{err}");
    let job = std::fs::read_to_string(outc.join("solver/iter_001/iter_001.inp")).unwrap();
    assert!(!job.contains("CONTACT PAIR") && !job.contains("*AMPLITUDE") && job.contains("*SURFACE INTERACTION"));
    // Abaqus' print control, which every CAE export has, would make ccx warn that it cannot read it
    assert!(!job.contains("*PREPRINT") && err.contains("*PREPRINT (x1) left out"), "{err}");
    // ccx reads a shell offset only as a number
    assert!(job.contains("MATERIAL=STEEL, OFFSET=-0.5\n") && err.contains("OFFSET=SPOS/SNEG/SMID given to ccx"), "{err}");
}

/// The bead panel with a kinematic coupling, a ccx-style rigid body, a distributing coupling,
/// a spring between the two reference nodes and a `*MPC` PIN: none of them stops a morph.
fn deck_with_couplings(dir: &Path) -> PathBuf {
    let nominal = std::fs::read_to_string(sample("model.inp")).unwrap();
    let extra = "*NODE\n900001, -29.4, -10.6, 10.\n900002, -25.4, -3.6, 10.\n900003, -25.4, -3.6, 10.\n\
*ELEMENT, TYPE=SPRINGA, ELSET=SPR\n900001, 900001, 900002\n*SPRING, ELSET=SPR\n\n100.\n\
*NSET, NSET=GRIP\n1, 2, 3\n*NSET, NSET=HOLD\n10, 11\n*SURFACE, NAME=GRIPS, TYPE=NODE\nGRIP\n\
*COUPLING, CONSTRAINT NAME=C1, REF NODE=900001, SURFACE=GRIPS\n*KINEMATIC\n1, 6\n\
*RIGID BODY, NSET=HOLD, REF NODE=900002\n*MPC\nPIN, 900002, 900003\n";
    let p = dir.join("couplings.inp");
    std::fs::write(&p, nominal.replacen("*MATERIAL", &format!("{extra}*MATERIAL"), 1)).unwrap();
    p
}

#[test]
fn couplings_rigid_bodies_springs_and_pins_morph_and_ccx_refuses_what_it_cannot_read() {
    let dir = tempfile::tempdir().unwrap();
    let model = deck_with_couplings(dir.path());
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&["--solver", "builtin"], &model, &sample("scan.stl"), &out);
    assert_eq!(code, Some(0), "{err}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let its = report["iterations"].as_array().unwrap();
    let last = &its[its.len() - 1]["after"];
    assert!(last["max"].as_f64().unwrap() < 0.01, "{last}");
    let morphed = std::fs::read_to_string(out.join("morphed.inp")).unwrap();
    assert!(morphed.contains("*COUPLING, CONSTRAINT NAME=C1") && morphed.contains("*RIGID BODY, NSET=HOLD"));
    if !ccx_available() {
        return;
    }
    // ccx 2.20 reads *KINEMATIC DOFs 1 to 3 only: refused at the line before iteration 1
    let outc = dir.path().join("outc");
    let (code, err) = morph_exit(&["--solver", "calculix"], &model, &sample("scan.stl"), &outc);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("couplings.inp:") && err.contains("*KINEMATIC couples rotations") && err.contains("--solver builtin"), "{err}");
    assert!(!outc.join("iterations").exists());
}

/// The bead panel with a plastic material and a rigid grip above it, as CAE exports grips: a
/// box corner of three 4 × 4 mm faces of 0.5 mm S4 elements, 1 mm thick with `OFFSET=0.5`, on a
/// `*RIGID BODY` whose rotations live on a `ROT NODE`. `warp` (mm) lifts and lowers the inner
/// nodes of its bottom face in a checkerboard, so that its quads are warped.
fn deck_with_rigid_grip(dir: &Path, warp: f64) -> PathBuf {
    let n = 8i64;
    let mut ids = std::collections::BTreeMap::new();
    let id = |p: [i64; 3], ids: &mut std::collections::BTreeMap<[i64; 3], i64>| {
        let next = 2001 + ids.len() as i64;
        *ids.entry(p).or_insert(next)
    };
    let mut quads = Vec::new();
    for a in 0..n {
        for b in 0..n {
            // outward normals -z, -y, -x of the cube [0, n]³ at its corner
            quads.push([[a, b, 0], [a, b + 1, 0], [a + 1, b + 1, 0], [a + 1, b, 0]]);
            quads.push([[a, 0, b], [a + 1, 0, b], [a + 1, 0, b + 1], [a, 0, b + 1]]);
            quads.push([[0, a, b], [0, a, b + 1], [0, a + 1, b + 1], [0, a + 1, b]]);
        }
    }
    let elements: Vec<String> =
        quads.iter().enumerate().map(|(k, q)| format!("{}, {}", 3001 + k, q.map(|p| id(p, &mut ids).to_string()).join(", "))).collect();
    let nodes: Vec<String> = ids
        .iter()
        .map(|(p, i)| {
            let lift = if p[2] == 0 && p[0] > 0 && p[1] > 0 { warp * if (p[0] + p[1]) % 2 == 0 { 1.0 } else { -1.0 } } else { 0.0 };
            format!("{i}, {}, {}, {}", 0.5 * p[0] as f64 - 20.0, 0.5 * p[1] as f64 - 10.0, 0.5 * p[2] as f64 + 80.0 + lift)
        })
        .collect();
    let grip = format!(
        "*NODE, NSET=GRIPN\n{}\n*NODE\n2901, -18., -8., 82.\n2902, -18., -8., 82.\n*ELEMENT, TYPE=S4, ELSET=GRIP\n{}\n\
*RIGID BODY, NSET=GRIPN, REF NODE=2901, ROT NODE=2902\n*SHELL SECTION, ELSET=GRIP, MATERIAL=STEEL, OFFSET=0.5\n1.\n",
        nodes.join("\n"),
        elements.join("\n")
    );
    let nominal = std::fs::read_to_string(sample("model.inp")).unwrap();
    let deck =
        nominal.replacen("*MATERIAL", &format!("{grip}*MATERIAL"), 1).replacen("*DENSITY", "*PLASTIC\n250., 0.\n300., 0.1\n*DENSITY", 1);
    let p = dir.join("grip.inp");
    std::fs::write(&p, deck).unwrap();
    p
}

/// Both grips morph with ccx: the plain box corner, and one whose bottom face is warped. Along
/// the averaged (or the corners' own) normals the warped face's 0.5 mm quads of a 1 mm sheet
/// would turn inside out, and ccx stops on them ("nonpositive jacobian", as on 2 grip shells
/// of the public bottle deck); they are expanded along each element's face normal now, and such
/// a grip was refused for ccx before the first iteration.
#[test]
fn a_plastic_deck_with_a_rigid_box_grip_morphs_with_ccx() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for warp in [0.0, 0.12] {
        let case = dir.path().join(format!("warp-{warp}"));
        std::fs::create_dir_all(&case).unwrap();
        let model = deck_with_rigid_grip(&case, warp);
        let out = case.join("out");
        let (code, err) = morph_exit(&["--solver", "calculix"], &model, &sample("scan.stl"), &out);
        assert_eq!(code, Some(0), "warp {warp}: {err}");
        assert!(err.contains("*PLASTIC (x1) left out"), "{err}");
        let job = std::fs::read_to_string(out.join("solver/iter_001/iter_001.inp")).unwrap();
        assert!(!job.contains("*PLASTIC") && job.contains("ROT NODE=2902"));
        let (iterations, max) = morph_figures(&json_file(&out.join("report.json")));
        assert!(iterations <= 6 && max < 0.01, "warp {warp}: {iterations} iterations, max {max}");
        // the grip stays where it was: held at its reference and rotation nodes
        let morphed = std::fs::read_to_string(out.join("morphed.inp")).unwrap();
        assert!(morphed.contains("\n2001, -20, -10, 80\n") && morphed.contains("*PLASTIC"), "{}", &morphed[..400]);
    }
}

/// A flat 160 × 80 mm plate of 16 × 8 S8R elements (mid-side nodes, no centre nodes).
fn s8r_plate(dir: &Path) -> PathBuf {
    let (nx, ny) = (16usize, 8usize);
    let (cols, rows) = (2 * nx + 1, 2 * ny + 1);
    let id = |i: usize, j: usize| 1 + i + j * cols;
    let mut deck = String::from("*NODE, NSET=NALL\n");
    for j in 0..rows {
        for i in (0..cols).filter(|i| i % 2 == 0 || j % 2 == 0) {
            deck += &format!("{}, {}, {}, 0.\n", id(i, j), 5.0 * i as f64, 5.0 * j as f64);
        }
    }
    deck += "*ELEMENT, TYPE=S8R, ELSET=PLATE\n";
    for (e, (ii, jj)) in (0..ny).flat_map(|jj| (0..nx).map(move |ii| (ii, jj))).enumerate() {
        let (i, j) = (2 * ii, 2 * jj);
        let n = [id(i, j), id(i + 2, j), id(i + 2, j + 2), id(i, j + 2), id(i + 1, j), id(i + 2, j + 1), id(i + 1, j + 2), id(i, j + 1)];
        deck += &format!("{}, {}\n", e + 1, n.map(|k| k.to_string()).join(", "));
    }
    deck += "*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL\n1.5\n";
    let p = dir.join("s8r.inp");
    std::fs::write(&p, deck).unwrap();
    p
}

/// `twinmorph generate --from-deck DECK` with `damage` into `dir/scan`: the scan's directory.
fn scan_of_deck(deck: &Path, damage: &[&str], dir: &Path) -> PathBuf {
    let scan = dir.join("scan");
    let g = bin().args(["generate", "--from-deck"]).arg(deck).args(damage).arg("-o").arg(&scan).output().unwrap();
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    scan
}

#[test]
fn second_order_shells_morph_with_ccx_mid_side_nodes_measured_and_the_builtin_solver_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let deck = s8r_plate(dir.path());
    let scan = scan_of_deck(&deck, &[], dir.path());
    let (code, err) = morph_exit(&["--solver", "builtin"], &deck, &scan.join("scan.stl"), &dir.path().join("outb"));
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("second-order shell S8R (element 1)") && err.contains("--solver calculix"), "{err}");
    if !ccx_available() {
        return;
    }
    let out = dir.path().join("outc");
    let (code, err) = morph_exit(&["--solver", "calculix"], &deck, &scan.join("scan.stl"), &out);
    assert_eq!(code, Some(0), "{err}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        (report["nodes"].as_u64(), report["measured_nodes"].as_u64(), report["shell_elements"].as_u64()),
        (Some(433), Some(433), Some(128))
    );
    let its = report["iterations"].as_array().unwrap();
    assert!(its.len() <= 6 && its[its.len() - 1]["after"]["max"].as_f64().unwrap() < 0.01, "{report}");
    let floor: serde_json::Value = serde_json::from_slice(&std::fs::read(scan.join("floor.json")).unwrap()).unwrap();
    let floor = floor["scan_to_model"]["over_model"]["max"].as_f64().unwrap();
    assert!(report["scan_to_model"]["max"].as_f64().unwrap() <= floor + 0.02, "{report}");
}

/// An nx × ny grid of 5 mm S4 elements in z = 0 under the `*NODE` line `node`, in element
/// set `elset`; node (i, j) is 1 + i + j (nx + 1).
fn s4_grid(nx: usize, ny: usize, node: &str, elset: &str) -> String {
    let id = |i: usize, j: usize| 1 + i + j * (nx + 1);
    let mut s = format!("{node}\n");
    for j in 0..=ny {
        for i in 0..=nx {
            s += &format!("{}, {}., {}., 0.\n", id(i, j), 5 * i, 5 * j);
        }
    }
    s += &format!("*ELEMENT, TYPE=S4, ELSET={elset}\n");
    for j in 0..ny {
        for i in 0..nx {
            s += &format!("{}, {}, {}, {}, {}\n", 1 + i + j * nx, id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
        }
    }
    s
}

/// Two instances of one 8 × 8 plate part, side by side with unmerged nodes along their
/// common edge: tied there in the assembly (`NO ROTATION`, as ccx ties shells), with a spring
/// across each plate, as CAE exports tied sheets.
fn tied_plates(dir: &Path) -> PathBuf {
    let n = 8usize;
    let id = |i: usize, j: usize| 1 + i + j * (n + 1);
    let part = s4_grid(n, n, "*NODE", "ALL");
    let left: Vec<String> = (0..=n).map(|j| id(0, j).to_string()).collect();
    let deck = format!(
        "*HEADING\ntwo plates tied along an edge\n*PART, NAME=PLATE\n{part}*ELEMENT, TYPE=SPRINGA, ELSET=SPR\n1000, 1, {last}\n\
*SPRING, ELSET=SPR\n\n50.\n*NSET, NSET=LEFT\n{left}\n*SURFACE, NAME=TOP, TYPE=ELEMENT\nALL, SPOS\n\
*SHELL SECTION, ELSET=ALL, MATERIAL=STEEL\n1.0\n*END PART\n*ASSEMBLY, NAME=A\n*INSTANCE, NAME=P1, PART=PLATE\n*END INSTANCE\n\
*INSTANCE, NAME=P2, PART=PLATE\n{w}., 0., 0.\n*END INSTANCE\n*SURFACE, NAME=S2LEFT, TYPE=NODE\nP2.LEFT\n\
*TIE, NAME=SEAM, POSITION TOLERANCE=1.0, NO ROTATION\nS2LEFT, P1.TOP\n*END ASSEMBLY\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n",
        last = id(n, n),
        left = left.join(", "),
        w = 5 * n
    );
    let p = dir.join("tied.inp");
    std::fs::write(&p, deck).unwrap();
    p
}

/// A part deck tied in its assembly morphs with either solver: the seam is no outline (one
/// perimeter around both plates is matched), and ccx gets the tie and the springs on global ids.
#[test]
fn plates_tied_in_the_assembly_morph_with_either_solver_as_one_outline() {
    let dir = tempfile::tempdir().unwrap();
    let deck = tied_plates(dir.path());
    let scan = scan_of_deck(&deck, &[], dir.path());
    let floor = json_file(&scan.join("floor.json"))["scan_to_model"]["over_model"]["max"].as_f64().unwrap();
    let solvers: &[&str] = if ccx_available() { &["builtin", "calculix"] } else { &["builtin"] };
    for solver in solvers {
        let out = dir.path().join(format!("out-{solver}"));
        let (code, err) = morph_exit(&["--solver", solver, "--flatten"], &deck, &scan.join("scan.stl"), &out);
        assert_eq!(code, Some(0), "{solver}: {err}");
        let report = json_file(&out.join("report.json"));
        let p = &report["perimeters"];
        assert_eq!((p["fe_perimeters"].as_u64(), p["matched"].as_u64()), (Some(1), Some(1)), "{solver}: {p}");
        let (iterations, max) = morph_figures(&report);
        assert!(iterations <= 6 && max <= 0.01, "{solver}: {iterations} iterations, max {max}");
        assert!(report["scan_to_model"]["max"].as_f64().unwrap() <= floor + 0.02, "{solver}: {report}");
    }
    if solvers.len() == 2 {
        let job = std::fs::read_to_string(dir.path().join("out-calculix/solver/iter_001/iter_001.inp")).unwrap();
        assert!(job.contains("*TIE, NAME=SEAM") && job.contains("*SPRING, ELSET=P2.SPR"), "{job}");
    }
}

/// A strip four elements wide under a scan cropped 5 mm all round: the rows removed next to
/// its perimeter would leave it no BC (the solve failed on a free part, exit 4), and its rim
/// nodes, just past the cropped outline, kept it from converging. It converges now.
#[test]
fn a_narrow_strip_under_a_scan_cropped_all_round_converges() {
    let dir = tempfile::tempdir().unwrap();
    let mut deck = s4_grid(16, 4, "*NODE, NSET=NALL", "STRIP");
    deck += "*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=STRIP, MATERIAL=STEEL\n1.\n";
    let model = dir.path().join("strip.inp");
    std::fs::write(&model, deck).unwrap();
    let scan = scan_of_deck(&model, &["--crop-all", "5"], dir.path());
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&["--solver", "builtin"], &model, &scan.join("scan.stl"), &out);
    assert_eq!(code, Some(0), "{err}");
    let report = json_file(&out.join("report.json"));
    let (iterations, max) = morph_figures(&report);
    assert!(report["stop"] == "converged" && iterations <= 6 && max <= 0.01, "{iterations} iterations, max {max}: {}", report["stop"]);
}

/// An assembly scanned from outside, morphed with every shell measured (no `--measured`):
/// the inner rail lies behind the skin, so it takes no BCs and follows the welds. Before,
/// its nodes took the skin's scan points 1.5–30 mm away and the morph stagnated at 10 mm.
#[test]
fn an_inner_sheet_behind_the_scanned_skin_is_not_measured() {
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case");
    let g = bin().args(["generate", "assembly", "--element-size", "6", "-o"]).arg(&case).output().unwrap();
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&["--solver", "builtin"], &case.join("model.inp"), &case.join("scan.stl"), &out);
    assert_eq!(code, Some(0), "{err}");
    let report = json_file(&out.join("report.json"));
    let warned = report["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("behind another sheet"));
    assert!(warned, "{}", report["warnings"]);
    let (iterations, max) = morph_figures(&report);
    let floor = json_file(&case.join("floor.json"))["scan_to_model"]["over_model"]["max"].as_f64().unwrap();
    let stm = report["scan_to_model"]["max"].as_f64().unwrap();
    assert!(iterations <= 6 && max <= 0.01, "{iterations} iterations, node-to-scan max {max}");
    assert!(stm <= floor + 0.02, "scan-to-model {stm} against the floor {floor}");
}

/// Two S4 tubes (radius 25, 500 long, 5 mm elements) crossing 1 mm apart, as in FreeCAD's
/// shell-to-shell contact test: a column along z, a beam along x over its top.
fn crossing_tubes(dir: &Path) -> PathBuf {
    let mut nodes = Vec::new();
    let mut elements = Vec::new();
    let mut tube = |at: &dyn Fn(f64, f64) -> [f64; 3]| {
        let first = nodes.len() + 1;
        for j in 0..101 {
            for i in 0..32 {
                nodes.push(at(std::f64::consts::TAU * i as f64 / 32.0, 5.0 * j as f64));
            }
        }
        for j in 0..100 {
            for i in 0..32 {
                let (a, b) = (first + 32 * j + i, first + 32 * j + (i + 1) % 32);
                elements.push([a, b, b + 32, a + 32]);
            }
        }
    };
    tube(&|t, s| [25.0 * t.cos(), 25.0 * t.sin(), s]);
    tube(&|t, s| [s - 25.0, 51.0 + 25.0 * t.cos(), 475.0 + 25.0 * t.sin()]);
    let mut deck = String::from("*NODE, NSET=NALL\n");
    for (k, p) in nodes.iter().enumerate() {
        deck += &format!("{}, {:.6}, {:.6}, {:.6}\n", k + 1, p[0], p[1], p[2]);
    }
    deck += "*ELEMENT, TYPE=S4, ELSET=TUBES\n";
    for (k, e) in elements.iter().enumerate() {
        deck += &format!("{}, {}, {}, {}, {}\n", k + 1, e[0], e[1], e[2], e[3]);
    }
    deck += "*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=TUBES, MATERIAL=STEEL\n1.5\n";
    let p = dir.join("tubes.inp");
    std::fs::write(&p, deck).unwrap();
    p
}

/// Under a 7 mm field the scans of two tubes 1 mm apart cross: near the crossing a node's
/// closest scan point lies on the other tube's scan. Matched there, the morph converged in 7
/// iterations with its nodes on the scan (0.0006 mm) but on the wrong tube (scan-to-model
/// 2.2 mm). Each sheet keeps to its own scan part now.
#[test]
fn two_tubes_crossing_closer_than_the_deviation_keep_to_their_own_scans() {
    let dir = tempfile::tempdir().unwrap();
    let deck = crossing_tubes(dir.path());
    let scan = scan_of_deck(&deck, &[], dir.path());
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&["--solver", "builtin"], &deck, &scan.join("scan.stl"), &out);
    assert_eq!(code, Some(0), "{err}");
    let report = json_file(&out.join("report.json"));
    let (iterations, max) = morph_figures(&report);
    let stm = report["scan_to_model"]["max"].as_f64().unwrap();
    assert!(iterations <= 6 && max <= 0.01, "{iterations} iterations, node-to-scan max {max}");
    // the floor is 0.006; the rest is the nodes' slide around the tubes (chords of 5 mm on r 25)
    assert!(stm <= 0.3, "scan-to-model {stm}");
    let strays = report["iterations"].as_array().unwrap().iter().map(|r| r["strays"].as_u64().unwrap()).max().unwrap();
    let said = report["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("matched on their own sheet's part"));
    assert!(strays > 0 && said, "strays {strays}: {}", report["warnings"]);
}

/// A noisy, cropped, holed and spiked bead panel in a frame of its own. On a bead flank a
/// patch of nodes flipped about the scan by ±0.22 mm each iteration, and the aligned morph
/// stagnated at a max of 0.226 mm. While a node oscillates its value is halved now.
#[test]
fn an_oscillating_patch_is_damped_and_the_aligned_morph_converges() {
    let dir = tempfile::tempdir().unwrap();
    let damage = ["--noise", "0.02", "--crop-all", "10", "--hole-count", "3", "--outliers", "0.005", "--debris", "5", "--seed", "5"];
    let (model, _, moved_scan, _) =
        part_in_own_frame(dir.path(), "bead-panel", &damage, [-3.1988, 9.5372, 32.6583], [158.632, 133.872, -68.412]);
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&["--align", "bestfit"], &model, &moved_scan, &out);
    assert_eq!(code, Some(0), "{err}");
    let report = json_file(&out.join("report.json"));
    let (iterations, max) = morph_figures(&report);
    let damped: u64 = report["iterations"].as_array().unwrap().iter().map(|it| it["oscillating"].as_u64().unwrap()).sum();
    assert!(iterations <= 8 && max <= 0.01 && damped > 0, "{iterations} iterations, max {max}, {damped} BCs damped");
}

/// The small sharp bracket with all the damage at once: 82 of its 207 nodes are covered at the
/// start, and its first iteration is rolled back. Its class (c) BCs used to be dropped for the
/// rest of the morph, which left every node more than 1 mm off for good: stagnated at 2.27 mm
/// (0.99 aligned, in its own frame). They come in by 1 mm steps now. Fitted in place (not
/// turned by 179°, see the tie rule), the aligned morph is redone once more: the free rim of
/// its small covered patch (the rows removed next to the outline) swung about, and the fit
/// got worse each iteration until the result was rejected; the rows take BCs now.
#[test]
fn far_nodes_come_in_by_steps_after_a_rolled_back_iteration() {
    let dir = tempfile::tempdir().unwrap();
    let damage = ["--noise", "0.02", "--crop-all", "10", "--hole-count", "3", "--outliers", "0.005", "--debris", "5", "--seed", "11"];
    let (model, home_scan, moved_scan, _) =
        part_in_own_frame(dir.path(), "sharp-bracket", &damage, [-14.9717, 19.1263, 21.5906], [-45.771, 160.518, 61.127]);
    for (align, scan) in [("none", &home_scan), ("bestfit", &moved_scan)] {
        let out = dir.path().join(format!("out-{align}"));
        let (code, err) = morph_exit(&["--align", align], &model, scan, &out);
        assert_eq!(code, Some(0), "--align {align}: {err}");
        let report = json_file(&out.join("report.json"));
        let (iterations, max) = morph_figures(&report);
        let rolled = report["iterations"][0]["rolled_back"].to_string();
        assert!(rolled.contains("limited to 1 mm steps"), "--align {align}: {rolled}");
        assert_eq!(align == "bestfit", rolled.contains("removed rows too"), "--align {align}: {rolled}");
        assert!(iterations <= 8 && max <= 0.01, "--align {align}: {iterations} iterations, max {max}");
    }
}

/// `--scan-vtu`: the scan with its scan-to-model field against the written model, whose
/// largest finite value is the report's scan-to-model max.
#[test]
fn scan_vtu_carries_the_reported_scan_to_model() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let o = bin()
        .arg("morph")
        .arg(sample("model.inp"))
        .arg(sample("scan.stl"))
        .arg("-o")
        .arg(&out)
        .args(["--scan-vtu", "--json", "--solver", "builtin"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let max = report["scan_to_model"]["max"].as_f64().unwrap();
    assert!(max > 0.0 && report["scan_to_model_regions"]["over_model"]["max"].as_f64() == Some(max));
    for it in report["iterations"].as_array().unwrap() {
        assert!(it["scan_to_model"]["covered"].as_u64().unwrap() > 0, "every iteration measures scan-to-model");
    }
    let bytes = std::fs::read(out.join("scan_to_model.vtu")).unwrap();
    let start = bytes.windows(2).position(|w| w == b"\n_").unwrap() + 2;
    let head = std::str::from_utf8(&bytes[..start]).unwrap();
    let points: usize = head.split("NumberOfPoints=\"").nth(1).unwrap().split('"').next().unwrap().parse().unwrap();
    let offset: usize = head.split("offset=\"").nth(1).unwrap().split('"').next().unwrap().parse().unwrap();
    assert!(head.contains("Name=\"scan_to_model\""), "{head}");
    let field = &bytes[start + offset + 8..start + offset + 8 + 8 * points];
    let file_max = field.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).filter(|v| v.is_finite()).fold(0.0, f64::max);
    assert_eq!(file_max, max);
}

/// Issue 12's bad input: a scan of under 10 % of the part, and a scan of debris alone over a
/// corner, end as input errors (exit 3) that say what is wrong, and write nothing; a scan
/// cropped all round is no bad input.
#[test]
fn a_scan_of_a_corner_or_of_debris_alone_is_bad_input() {
    use twinmorph::cases::{deck_out::stl_binary, generate, CaseKind, Damage, ScanVariant};
    let dir = tempfile::tempdir().unwrap();
    let case = generate(CaseKind::BeadPanel, 5.0, Default::default());
    // the triangles within 25 mm of one corner: a few per cent of the panel
    let lo = case.scan_coords.iter().fold([f64::INFINITY; 2], |m, p| [m[0].min(p[0]), m[1].min(p[1])]);
    let near =
        |t: &[u32; 3]| t.iter().all(|&v| (case.scan_coords[v as usize][0] - lo[0]).hypot(case.scan_coords[v as usize][1] - lo[1]) < 25.0);
    let corner: Vec<[u32; 3]> = case.scan_tris.iter().copied().filter(near).collect();
    let corner_scan = dir.path().join("corner.stl");
    std::fs::write(&corner_scan, stl_binary(&case.scan_coords, &corner)).unwrap();
    let (code, err) = morph_exit(&[], &sample("model.inp"), &corner_scan, &dir.path().join("out1"));
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("covers only"), "{err}");
    // small floating pieces 6 mm over that corner: debris alone
    let pieces: Vec<[u32; 3]> = corner.iter().copied().step_by(7).collect();
    let lifted: Vec<[f64; 3]> = case.scan_coords.iter().map(|p| [p[0], p[1], p[2] + 6.0]).collect();
    let debris_scan = dir.path().join("debris.stl");
    std::fs::write(&debris_scan, stl_binary(&lifted, &pieces)).unwrap();
    let (code, err) = morph_exit(&[], &sample("model.inp"), &debris_scan, &dir.path().join("out2"));
    assert_eq!(code, Some(3), "{err}");
    assert!(!dir.path().join("out1").exists() && !dir.path().join("out2").exists(), "bad input writes nothing");
    // every border cropped by 2 element sizes: a matrix cell, not bad input
    let cropped =
        generate(CaseKind::BeadPanel, 5.0, ScanVariant { damage: Damage { crop_all: 10.0, ..Default::default() }, ..Default::default() });
    let cropped_scan = dir.path().join("cropped.stl");
    std::fs::write(&cropped_scan, cropped.scan_stl()).unwrap();
    let (code, err) = morph_exit(&[], &sample("model.inp"), &cropped_scan, &dir.path().join("out3"));
    assert!(code == Some(0) || code == Some(1), "{code:?} {err}");
}

/// A generated part with its nominal deck, and its scan put into a frame of its own by the
/// rotation vector `turn` (degrees) and the move `shift` (mm); also the scan as generated.
fn part_in_own_frame(dir: &Path, kind: &str, damage: &[&str], turn: [f64; 3], shift: [f64; 3]) -> (PathBuf, PathBuf, PathBuf, PathBuf) {
    let (home, moved) = (dir.join(format!("{kind}-home")), dir.join(format!("{kind}-moved")));
    let frame = format!("{},{},{},{},{},{}", turn[0], turn[1], turn[2], shift[0], shift[1], shift[2]);
    for (out, extra) in [(&home, vec![]), (&moved, vec!["--scan-frame".to_string(), frame])] {
        let o = bin().args(["generate", kind, "-o"]).arg(out).args(damage).args(&extra).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    }
    (home.join("model.inp"), home.join("scan.stl"), moved.join("scan.stl"), moved.join("scan_frame.json"))
}

fn json_file(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

fn motion(v: &serde_json::Value) -> RigidMotion {
    RigidMotion::from_matrix(&serde_json::from_value(v.clone()).unwrap()).unwrap()
}

/// Angle (degrees) and translation (mm) between two rigid motions.
fn motion_gap(a: &RigidMotion, b: &RigidMotion) -> (f64, f64) {
    let t = (0..3).map(|k| (a.translation[k] - b.translation[k]).powi(2)).sum::<f64>().sqrt();
    (b.inverse().after(a).angle_degrees(), t)
}

/// (iterations, node-to-scan max of the best iteration) of a report.
fn morph_figures(report: &serde_json::Value) -> (usize, f64) {
    let its = report["iterations"].as_array().unwrap();
    let best = report["best_iteration"].as_u64().unwrap() as usize;
    (its.len(), its[best.max(1) - 1]["after"]["max"].as_f64().unwrap())
}

#[test]
fn align_bestfit_morphs_a_scan_in_its_own_frame_as_well_as_one_in_the_model_frame() {
    let dir = tempfile::tempdir().unwrap();
    // part, damage, rotation vector (degrees), move (mm)
    type FrameCase<'a> = (&'a str, &'a [&'a str], [f64; 3], [f64; 3]);
    let cases: [FrameCase; 7] = [
        ("bead-panel", &[], [30.0, -25.0, 20.0], [250.0, -120.0, 90.0]),
        ("assembly", &[], [-15.0, 5.0, 40.0], [-60.0, 300.0, 20.0]),
        ("bent-bracket", &[], [-20.0, 10.0, -38.0], [120.0, 280.0, -60.0]),
        ("hat-rail", &[], [0.0, 45.0, 0.0], [-300.0, 50.0, 10.0]),
        ("bead-panel", &["--crop-all", "10", "--outliers", "0.005", "--seed", "3"], [-10.0, 40.0, 5.0], [0.0, 0.0, 300.0]),
        ("bent-bracket", &["--debris", "5", "--noise", "0.02", "--seed", "2"], [0.0, 0.0, 44.0], [-200.0, -200.0, 0.0]),
        ("hat-rail", &["--hole-count", "3", "--seed", "4"], [25.0, 25.0, 25.0], [10.0, 290.0, -30.0]),
    ];
    for (k, (kind, damage, turn, shift)) in cases.iter().enumerate() {
        let case_dir = dir.path().join(k.to_string());
        std::fs::create_dir_all(&case_dir).unwrap();
        let (model, home_scan, moved_scan, frame) = part_in_own_frame(&case_dir, kind, damage, *turn, *shift);
        let (home_out, moved_out) = (case_dir.join("home-out"), case_dir.join("moved-out"));
        let morph_args: &[&str] = if *kind == "assembly" { &["--align", "bestfit", "--measured", "SKIN"] } else { &["--align", "bestfit"] };
        let (code, err) = morph_exit(morph_args, &model, &home_scan, &home_out);
        assert!(matches!(code, Some(0 | 1)), "{kind} {damage:?} at home: {err}");
        let (code, err) = morph_exit(morph_args, &model, &moved_scan, &moved_out);
        assert!(matches!(code, Some(0 | 1)), "{kind} {damage:?} moved: {err}");
        let (home, moved) = (json_file(&home_out.join("report.json")), json_file(&moved_out.join("report.json")));
        let ((home_its, home_max), (its, max)) = (morph_figures(&home), morph_figures(&moved));
        eprintln!("{kind} {damage:?}: at home {home_its} iterations, max {home_max:.5}; moved and aligned {its}, max {max:.5}");
        assert!(its.abs_diff(home_its) <= 1, "{kind} {damage:?}: {its} iterations against {home_its}");
        // issue 14's bar, but for noise, which no morph takes out
        let bar = if damage.contains(&"--noise") { home_max + 0.005 } else { 0.01 };
        assert!(max <= bar, "{kind} {damage:?}: node-to-scan max {max} against {home_max} at home");
        // the fit is the same whatever frame the scan comes in: fit(moved) ∘ motion = fit(at home)
        let fitted_home = case_dir.join("home-aligned.stl");
        let measured: &[&str] = if *kind == "assembly" { &["--measured", "SKIN"] } else { &[] };
        let o = bin().arg("align").arg(&model).arg(&home_scan).arg("-o").arg(&fitted_home).arg("--json").args(measured).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(fitted_home.exists());
        let at_home: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let frame_motion = motion(&json_file(&frame)["model_to_scan"]);
        let alignment = &moved["alignment"];
        let home_fit = motion(&at_home["matrix"]);
        let (angle, offset) = motion_gap(&motion(&alignment["matrix"]).after(&frame_motion), &home_fit);
        if alignment["ambiguous"] == true {
            // the hat rail maps onto itself turned by 180°: named, never silently guessed
            let text = moved["warnings"].to_string();
            assert!(text.contains("ambiguous") && text.contains("runner-up"), "{text}");
            let start = case_dir.join("start.json");
            std::fs::write(&start, serde_json::json!({ "matrix": home_fit.after(&frame_motion.inverse()).matrix() }).to_string()).unwrap();
            let settled = case_dir.join("settled");
            let o = bin()
                .arg("morph")
                .arg(&model)
                .arg(&moved_scan)
                .arg("-o")
                .arg(&settled)
                .args(morph_args)
                .args(["--solver", "builtin"])
                .arg("--align-start")
                .arg(&start)
                .output()
                .unwrap();
            assert!(matches!(o.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&o.stderr));
            let settled = json_file(&settled.join("report.json"));
            assert_eq!(settled["alignment"]["start"], "given");
            let (angle, offset) = motion_gap(&motion(&settled["alignment"]["matrix"]).after(&frame_motion), &home_fit);
            assert!(angle < 0.5 && offset < 1.0, "{kind}: settled fit off by {angle:.3}° / {offset:.3} mm");
            let (settled_its, settled_max) = morph_figures(&settled);
            eprintln!("  ambiguous; settled by --align-start: {settled_its} iterations, max {settled_max:.5}, fit off by {angle:.3}° / {offset:.3} mm");
            // a damaged scan's morph moves with small changes of its start (issue 12's seed
            // sensitivity), so the settled morph is held to twice the morph at home
            assert!(settled_max <= 0.01_f64.max(2.0 * home_max), "{kind} {damage:?}: settled max {settled_max}");
        } else {
            assert!(angle < 0.5 && offset < 1.0, "{kind} {damage:?}: fit off by {angle:.3}° / {offset:.3} mm");
        }
    }
}

/// A cropped, holed L bracket at home (the bent bracket with all damage, seed 11) fits turned
/// by 179° about as well as in place. Its crop lines met 8 % of the part's outline turned and
/// none in place, and that accident settled the tie for the turned pose. It is fitted in place
/// now (the tie goes to the least move), and still named ambiguous.
#[test]
fn a_cropped_bracket_at_home_is_fitted_in_place_not_turned() {
    let dir = tempfile::tempdir().unwrap();
    let damage = ["--noise", "0.02", "--crop-all", "10", "--hole-count", "3", "--outliers", "0.005", "--debris", "5", "--seed", "11"];
    let o = bin().args(["generate", "bent-bracket", "-o"]).arg(dir.path()).args(damage).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let fitted = dir.path().join("aligned.stl");
    let o = bin()
        .arg("align")
        .arg(dir.path().join("model.inp"))
        .arg(dir.path().join("scan.stl"))
        .arg("-o")
        .arg(&fitted)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let fit: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let angle = motion(&fit["matrix"]).angle_degrees();
    assert!(angle < 5.0 && fit["ambiguous"] == true, "fitted turned by {angle:.2}°: {fit}");
}

/// Node coordinates of a deck's `*NODE` blocks by id.
fn deck_nodes(path: &Path) -> std::collections::HashMap<i64, [f64; 3]> {
    let mut nodes = std::collections::HashMap::new();
    let mut in_nodes = false;
    for line in std::fs::read_to_string(path).unwrap().lines() {
        if line.starts_with('*') {
            let k = line.to_ascii_uppercase();
            in_nodes =
                k.starts_with("*NODE") && !k.starts_with("*NODE PRINT") && !k.starts_with("*NODE FILE") && !k.starts_with("*NODE OUTPUT");
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if in_nodes && f.len() >= 4 {
            if let (Ok(id), Ok(x), Ok(y), Ok(z)) = (f[0].parse(), f[1].parse(), f[2].parse(), f[3].parse()) {
                nodes.insert(id, [x, y, z]);
            }
        }
    }
    nodes
}

/// The bundled panel's corner nodes: (−x, −y), (+x, −y), (−x, +y), and a node midway along −y.
fn panel_corners(nodes: &std::collections::HashMap<i64, [f64; 3]>) -> [i64; 4] {
    let near = |x: f64, y: f64| {
        *nodes.iter().min_by(|a, b| ((a.1[0] - x).hypot(a.1[1] - y)).total_cmp(&(b.1[0] - x).hypot(b.1[1] - y))).unwrap().0
    };
    let (lo, hi) = nodes
        .values()
        .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])]));
    [near(lo[0], lo[1]), near(hi[0], lo[1]), near(lo[0], hi[1]), near(0.5 * (lo[0] + hi[0]), lo[1])]
}

fn rps_file(dir: &Path, name: &str, points: &[(i64, &str)]) -> PathBuf {
    let p = dir.join(name);
    let points: Vec<serde_json::Value> = points.iter().map(|(n, f)| serde_json::json!({ "node": n, "fix": f })).collect();
    std::fs::write(&p, serde_json::json!({ "points": points }).to_string()).unwrap();
    p
}

#[test]
fn rps_moves_the_result_into_the_reference_frame_and_keeps_its_shape() {
    let dir = tempfile::tempdir().unwrap();
    let model = sample("model.inp");
    let nominal = deck_nodes(&model);
    let [a, b, c, _] = panel_corners(&nominal);
    let rps = rps_file(dir.path(), "rps.json", &[(a, "z"), (b, "z"), (c, "z"), (a, "xy"), (b, "y")]);
    // a scan off the nominal frame by a small rigid move, so the morph leaves it
    let case = twinmorph::cases::generate(twinmorph::cases::CaseKind::BeadPanel, 5.0, Default::default());
    let tilt = RigidMotion::from_rotation_vector([0.004, -0.006, 0.002], [0.8, -0.5, 1.5]);
    let coords: Vec<[f64; 3]> = case.scan_coords.iter().map(|&p| tilt.apply(p)).collect();
    let scan = dir.path().join("scan.stl");
    std::fs::write(&scan, twinmorph::cases::deck_out::stl_binary(&coords, &case.scan_tris)).unwrap();
    let out = dir.path().join("out");
    let o = bin()
        .arg("morph")
        .arg(&model)
        .arg(&scan)
        .arg("-o")
        .arg(&out)
        .arg("--rps")
        .arg(&rps)
        .args(["--solver", "builtin"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let (reference, model_frame) = (deck_nodes(&out.join("morphed.inp")), deck_nodes(&out.join("morphed-model-frame.inp")));
    for (id, axes) in [(a, "z"), (b, "z"), (c, "z"), (a, "xy"), (b, "y")] {
        for k in axes.chars().map(|ch| (ch as u8 - b'x') as usize) {
            let d = (reference[&id][k] - nominal[&id][k]).abs();
            assert!(d <= 1e-9, "node {id} component {k}: {d:e} mm off nominal");
        }
    }
    let moved_off = reference.iter().map(|(id, p)| twinmorph::geom::vec::dist(*p, model_frame[id])).fold(0.0, f64::max);
    assert!(moved_off > 0.5, "the RPS move is only {moved_off} mm");
    let pairs: Vec<([f64; 3], [f64; 3])> = model_frame.iter().map(|(id, p)| (*p, reference[id])).collect();
    let rigid = twinmorph_registration::kabsch(&pairs).unwrap();
    let residual = pairs.iter().map(|(p, q)| twinmorph::geom::vec::dist(rigid.apply(*p), *q)).fold(0.0, f64::max);
    assert!(residual <= 1e-9, "the shape changed by {residual:e} mm");
    let report = json_file(&out.join("report.json"));
    assert!(report["rps"]["max_residual"].as_f64().unwrap() <= 1e-9);
    assert_eq!(report["rps"]["points"].as_array().unwrap().len(), 5);
}

#[test]
fn bad_alignment_input_is_named_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let model = sample("model.inp");
    let [a, b, c, mid] = panel_corners(&deck_nodes(&model));
    let far = dir.path().join("far.json");
    std::fs::write(&far, "[[1,0,0,100000],[0,1,0,0],[0,0,1,0],[0,0,0,1]]").unwrap();
    let mirror = dir.path().join("mirror.json");
    std::fs::write(&mirror, "[[-1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]").unwrap();
    let rps = |name: &str, points: &[(i64, &str)]| rps_file(dir.path(), name, points).to_string_lossy().into_owned();
    let cases: Vec<(Vec<String>, i32, Vec<String>)> = vec![
        (
            vec!["--rps".into(), rps("missing.json", &[(a, "z"), (b, "z"), (c, "z"), (99_999_999, "xy"), (b, "y")])],
            3,
            vec!["missing.json".into(), "point 4".into(), "node 99999999 is not in the model".into()],
        ),
        (
            vec!["--rps".into(), rps("five.json", &[(a, "z"), (b, "z"), (c, "z"), (a, "xy")])],
            3,
            vec!["five.json".into(), "fix 5 components".into()],
        ),
        (
            vec!["--rps".into(), rps("collinear.json", &[(a, "z"), (b, "z"), (mid, "z"), (a, "xy"), (b, "y")])],
            3,
            vec!["collinear.json".into(), "rotation about the axis".into(), format!("z at nodes {a}, {b}, {mid}")],
        ),
        (
            vec!["--rps".into(), rps("x-twice.json", &[(a, "z"), (b, "z"), (c, "z"), (a, "x"), (b, "x"), (c, "x")])],
            3,
            vec!["x-twice.json".into(), "translation along (0.000, 1.000, 0.000)".into(), "y nowhere".into()],
        ),
        (
            vec!["--rps".into(), rps("letters.json", &[(a, "zq")])],
            3,
            vec!["letters.json".into(), "point 1".into(), "only x, y and z".into()],
        ),
        (
            vec!["--align".into(), "bestfit".into(), "--align-start".into(), far.to_string_lossy().into_owned()],
            3,
            vec!["best fit".into(), "no inliers".into(), "scan.stl".into()],
        ),
        (
            vec!["--align".into(), "bestfit".into(), "--align-start".into(), mirror.to_string_lossy().into_owned()],
            3,
            vec!["mirror.json".into(), "not a rotation".into()],
        ),
        (vec!["--align-start".into(), far.to_string_lossy().into_owned()], 2, vec!["need --align bestfit".into()]),
    ];
    // a scan in its own frame without --align: refused, and the way out is named
    let case = twinmorph::cases::generate(twinmorph::cases::CaseKind::BeadPanel, 5.0, Default::default());
    let turned = RigidMotion::from_rotation_vector([0.0, 0.0, 0.5], [200.0, 0.0, 0.0]);
    let coords: Vec<[f64; 3]> = case.scan_coords.iter().map(|&p| turned.apply(p)).collect();
    let own_frame = dir.path().join("own-frame.stl");
    std::fs::write(&own_frame, twinmorph::cases::deck_out::stl_binary(&coords, &case.scan_tris)).unwrap();
    let (got, err) = morph_exit(&[], &model, &own_frame, &dir.path().join("own"));
    assert_eq!(got, Some(3), "{err}");
    assert!(err.contains("try --align bestfit") && !dir.path().join("own").exists(), "{err}");
    for (k, (args, code, needles)) in cases.iter().enumerate() {
        let out = dir.path().join(format!("out{k}"));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (got, err) = morph_exit(&args, &model, &sample("scan.stl"), &out);
        assert_eq!(got, Some(*code), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n.as_str()), "{args:?}: {n:?} not in {err}");
        }
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

#[test]
fn an_aligned_morph_resumes_to_the_same_result_and_refuses_changed_alignment() {
    let dir = tempfile::tempdir().unwrap();
    let case = twinmorph::cases::generate(twinmorph::cases::CaseKind::BeadPanel, 5.0, Default::default());
    let turned = RigidMotion::from_rotation_vector([0.3, -0.2, 0.4], [-120.0, 80.0, 40.0]);
    let coords: Vec<[f64; 3]> = case.scan_coords.iter().map(|&p| turned.apply(p)).collect();
    let scan = dir.path().join("scan.stl");
    std::fs::write(&scan, twinmorph::cases::deck_out::stl_binary(&coords, &case.scan_tris)).unwrap();
    let model = sample("model.inp");
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    let aligned = ["--align", "bestfit", "--threads", "1"];
    assert_eq!(morph_exit(&aligned, &model, &scan, &whole).0, Some(0));
    assert_eq!(morph_exit(&[&aligned[..], &["--max-iterations", "1"]].concat(), &model, &scan, &parts).0, Some(1));
    let (code, err) = morph_exit(&[&aligned[..], &["--resume"]].concat(), &model, &scan, &parts);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(std::fs::read(whole.join("morphed.inp")).unwrap(), std::fs::read(parts.join("morphed.inp")).unwrap());
    let (code, err) = morph_exit(&[&aligned[..], &["--resume", "--align-tolerance", "5"]].concat(), &model, &scan, &parts);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("inputs changed"), "{err}");
}

/// An S4 tube (r 25, 120 long, 72 round) whose end rings are `*RIGID BODY`s on reference nodes
/// at their centres, with no `ROT NODE`: the morph leaves the references free.
fn tube_with_rigid_rings(dir: &Path, on_elements: bool) -> PathBuf {
    let (round, rows) = (72, 25);
    let mut deck = String::from("*NODE, NSET=NALL\n");
    for j in 0..rows {
        for i in 0..round {
            let t = std::f64::consts::TAU * i as f64 / round as f64;
            deck += &format!("{}, {:.6}, {:.6}, {:.6}\n", j * round + i + 1, 25.0 * t.cos(), 25.0 * t.sin(), 5.0 * j as f64);
        }
    }
    let (bottom, top) = (rows * round + 1, rows * round + 2);
    deck += &format!("{bottom}, 0., 0., 0.\n{top}, 0., 0., {}\n*ELEMENT, TYPE=S4, ELSET=TUBE\n", 5.0 * (rows - 1) as f64);
    for j in 0..rows - 1 {
        for i in 0..round {
            let (a, b) = (j * round + i + 1, j * round + (i + 1) % round + 1);
            deck += &format!("{}, {a}, {b}, {}, {}\n", j * round + i + 1, b + round, a + round);
        }
    }
    let ring = |j: usize| (1..=round).map(|i| (j * round + i).to_string()).collect::<Vec<_>>().join(",\n");
    if on_elements {
        // the rows of elements at each end: their nodes are the members
        deck += &format!("*ELSET, ELSET=BOTTOM\n{}\n*ELSET, ELSET=TOP\n{}\n", ring(0), ring(rows - 2));
    } else {
        deck += &format!("*NSET, NSET=BOTTOM\n{}\n*NSET, NSET=TOP\n{}\n", ring(0), ring(rows - 1));
    }
    let set = if on_elements { "ELSET" } else { "NSET" };
    deck += &format!("*RIGID BODY, {set}=BOTTOM, REF NODE={bottom}\n*RIGID BODY, {set}=TOP, REF NODE={top}\n");
    deck += "*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=TUBE, MATERIAL=STEEL\n1.5\n";
    let p = dir.join("tube.inp");
    std::fs::write(&p, deck).unwrap();
    p
}

/// Free rigid-body references make ccx's SPOOLES fill the matrix (a 401-node ring took over
/// 29 min per solve); the ccx job holds them, gives each ring a rotation node and superposes.
#[test]
fn a_tube_with_free_rigid_end_rings_morphs_with_ccx_by_superposition() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let deck = tube_with_rigid_rings(dir.path(), false);
    let scan = scan_of_deck(&deck, &[], dir.path());
    for solver in ["builtin", "calculix"] {
        let out = dir.path().join(solver);
        let (code, err) = morph_exit(&["--solver", solver], &deck, &scan.join("scan.stl"), &out);
        assert_eq!(code, Some(0), "{solver}: {err}");
        let (iterations, max) = morph_figures(&json_file(&out.join("report.json")));
        eprintln!("{solver}: {iterations} iterations, node-to-scan max {max:.4} mm");
        assert!(iterations <= 6 && max <= 0.01, "{solver}: {iterations} iterations, node-to-scan max {max}");
    }
    let job = std::fs::read_to_string(dir.path().join("calculix/solver/iter_001/iter_001.inp")).unwrap();
    let rotation_nodes = job.lines().filter(|l| l.starts_with("*RIGID BODY") && l.contains("ROT NODE=")).count();
    assert_eq!((rotation_nodes, job.matches("*BOUNDARY, OP=NEW").count()), (2, 12), "two rings held, 12 unit steps");
}

/// ccx 2.20 aborts on a `*RIGID BODY, ELSET=` of shells ("free(): invalid pointer", also on
/// the deck alone); its job writes the body on a node set of the elements' nodes. The field of
/// `generate --from-deck` bends the two rigid rows at each end, which the model cannot follow,
/// so the morph may stop short of 0.01 mm (measured 0.015, stagnated); it must not abort.
#[test]
fn a_rigid_body_on_an_element_set_of_shells_morphs_with_ccx() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let deck = tube_with_rigid_rings(dir.path(), true);
    let scan = scan_of_deck(&deck, &[], dir.path());
    let out = dir.path().join("out");
    let (code, err) = morph_exit(&["--solver", "calculix"], &deck, &scan.join("scan.stl"), &out);
    let job = std::fs::read_to_string(out.join("solver/iter_001/iter_001.inp")).unwrap();
    assert!(job.contains("*RIGID BODY, NSET=TWINMORPH_RIGID_"), "{err}");
    assert!(matches!(code, Some(0 | 1)), "{err}");
    let (iterations, max) = morph_figures(&json_file(&out.join("report.json")));
    eprintln!("rings on element sets, ccx: {iterations} iterations, node-to-scan max {max:.4} mm");
    assert!(iterations >= 4 && max <= 0.05, "{iterations} iterations, node-to-scan max {max}");
    // `solve` hands ccx the same rewrite: one end held, the other pushed along the axis
    let mut text = std::fs::read_to_string(&deck).unwrap();
    text += "*STEP\n*STATIC\n*BOUNDARY\n1801, 1, 3, 0.\n1802, 1, 2, 0.\n1802, 3, 3, 0.1\n*NODE PRINT, NSET=NALL\nU\n*END STEP\n";
    let stepped = dir.path().join("stepped.inp");
    std::fs::write(&stepped, text).unwrap();
    let o = bin().args(["solve", "--solver", "calculix"]).arg(&stepped).arg("-o").arg(dir.path().join("u.dat")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
