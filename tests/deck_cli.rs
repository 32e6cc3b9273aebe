//! `twinmorph check` and `twinmorph deck roundtrip` as a user runs them: exit codes, text and
//! JSON summaries, include files written next to the output.

use std::path::Path;
use std::process::{Command, Output};

fn twinmorph(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_twinmorph")).args(args).current_dir(cwd).output().unwrap()
}

const ROOT: &str = "*HEADING\nplate\n*INCLUDE, INPUT=mesh/plate.inp\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n\
*SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL\n1.\n*FOO, BAR=1\n*STEP\n*STATIC\n*BOUNDARY\n1, 1, 3\n*END STEP\n";
const MESH: &str =
    "*NODE\r\n1, 0., 0., 0.\r\n2, 1., 0., 0.\r\n3, 1., 1., 0.\r\n4, 0., 1., 0.\r\n*ELEMENT, TYPE=S4R, ELSET=PLATE\r\n1, 1, 2, 3, 4";

fn model(dir: &Path) {
    std::fs::create_dir_all(dir.join("in/mesh")).unwrap();
    std::fs::write(dir.join("in/m.inp"), ROOT).unwrap();
    std::fs::write(dir.join("in/mesh/plate.inp"), MESH).unwrap();
}

#[test]
fn check_prints_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    model(dir.path());
    let o = twinmorph(&["check", "in/m.inp"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8(o.stdout).unwrap();
    for want in [
        "nodes: 4",
        "elements: 1 (S4R 1)",
        "sections: SHELL SECTION 1",
        "materials: STEEL",
        "includes: in/mesh/plate.inp",
        "steps: 1",
        "FOO 1",
    ] {
        assert!(out.contains(want), "missing {want:?} in\n{out}");
    }
    let o = twinmorph(&["check", "--json", "in/m.inp"], dir.path());
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["nodes"], 4);
    assert_eq!(v["elements_by_type"]["S4R"], 1);
    assert!(v["opaque_element_types"].as_object().unwrap().is_empty());
    assert_eq!(v["unknown_keywords"]["FOO"], 1);
    assert!(v["unknown_keywords"].get("BOUNDARY").is_none(), "*BOUNDARY is read as step data");
    assert_eq!(v["includes"][0], "in/mesh/plate.inp");
}

#[test]
fn roundtrip_writes_root_and_includes_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    model(dir.path());
    let o = twinmorph(&["deck", "roundtrip", "in/m.inp", "-o", "out/copy.inp"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(dir.path().join("out/copy.inp")).unwrap(), ROOT);
    assert_eq!(std::fs::read_to_string(dir.path().join("out/mesh/plate.inp")).unwrap(), MESH);
}

#[test]
fn usage_and_input_errors_have_their_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    model(dir.path());
    assert_eq!(twinmorph(&["check"], dir.path()).status.code(), Some(2));
    assert_eq!(twinmorph(&["deck", "roundtrip", "in/m.inp"], dir.path()).status.code(), Some(2));
    let o = twinmorph(&["deck", "roundtrip", "in/m.inp", "-o", "in"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    let o = twinmorph(&["check", "in/missing.inp"], dir.path());
    assert_eq!(o.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.inp"));
    let o = twinmorph(&["check", "in"], dir.path());
    assert_eq!(o.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is a directory"));
}

#[test]
fn include_outside_needs_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    model(dir.path());
    std::fs::write(dir.path().join("in/m2.inp"), "*INCLUDE, INPUT=../shared.inp\n").unwrap();
    std::fs::write(dir.path().join("shared.inp"), MESH).unwrap();
    let o = twinmorph(&["deck", "roundtrip", "in/m2.inp", "-o", "out/m2.inp"], dir.path());
    assert_eq!(o.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--allow-include-outside"));
    assert!(!dir.path().join("out").exists());
    let o = twinmorph(&["deck", "roundtrip", "--allow-include-outside", "in/m2.inp", "-o", "out/m2.inp"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("outside the deck's directory; not written"));
    assert!(!dir.path().join("shared.inp.tmp").exists());
}

#[test]
fn roundtrip_flatten_writes_one_deck_with_the_steps() {
    let dir = tempfile::tempdir().unwrap();
    model(dir.path());
    let o = twinmorph(&["deck", "roundtrip", "--flatten", "in/m.inp", "-o", "flat.inp"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let flat = std::fs::read_to_string(dir.path().join("flat.inp")).unwrap();
    assert!(!flat.contains("*INCLUDE") && flat.contains("1, 1, 2, 3, 4\n") && flat.ends_with("*BOUNDARY\n1, 1, 3\n*END STEP\n"), "{flat}");
    let o = twinmorph(&["check", "--json", "flat.inp"], dir.path());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((v["nodes"].as_u64(), v["steps"].as_array().map(|a| a.len())), (Some(4), Some(1)));
}

#[test]
fn the_dialect_is_detected_overridable_and_said() {
    let dir = tempfile::tempdir().unwrap();
    // A keyword line continued Abaqus-style: ccx would read `ELSET=PLATE` as an element.
    let deck = "*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n4, 0., 1., 0.\n*ELEMENT, TYPE=S4R,\n ELSET=PLATE\n1, 1, 2, 3, 4\n";
    std::fs::write(dir.path().join("m.inp"), deck).unwrap();
    let o = twinmorph(&["check", "--json", "m.inp"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("dialect: abaqus (line 6: a keyword line continued"));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((v["dialect"].as_str(), v["elements"].as_u64(), v["element_sets"].as_u64()), (Some("abaqus"), Some(1), Some(1)));
    let o = twinmorph(&["check", "--dialect", "calculix", "m.inp"], dir.path());
    assert!(String::from_utf8_lossy(&o.stderr).contains("dialect: calculix (--dialect calculix)"));
    // morph reads the deck as the solver that will read it.
    let o = twinmorph(&["morph", "m.inp", "no-scan.stl", "--solver", "calculix", "-o", "out"], dir.path());
    assert!(String::from_utf8_lossy(&o.stderr).contains("dialect: calculix (the solver is ccx)"), "{}", String::from_utf8_lossy(&o.stderr));
}
