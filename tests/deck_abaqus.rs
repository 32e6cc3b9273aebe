//! The Abaqus samples: a CAE export with *Part/*Instance/*Assembly and *Tie (rivetopt), the
//! nested-include WAVES set (missing generated mesh include), nodes inside an *Instance.

mod common;

use std::path::{Path, PathBuf};
use twinmorph::deck::{Dialect, ErrorKind, LoadedDeck, ParseOptions};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/abaqus").join(rel)
}

fn abaqus() -> ParseOptions {
    ParseOptions { dialect: Dialect::Abaqus, ..Default::default() }
}

#[test]
fn cae_export_round_trips_and_flattens_instances() {
    let p = data("rivetopt/Job-1.inp");
    let d = LoadedDeck::load(&p, &abaqus()).unwrap();
    assert_eq!(d.write_files()[0].1, std::fs::read(&p).unwrap());
    assert_eq!(d.model.parts.len(), 3);
    let inst: Vec<(&str, &str)> = d.model.instances.iter().map(|i| (i.name.as_str(), i.part.as_str())).collect();
    assert_eq!(inst, vec![("POLYMER-1", "POLYMER"), ("BATTERY-1", "BATTERY"), ("CF-1", "CF"), ("CF-2", "CF")]);
    // Part node counts 214 (Polymer) + 338 (Battery) + 2 x 128 (CF), counted in the file.
    assert_eq!(d.flat.nodes.len(), 214 + 338 + 128 + 128);
    assert_eq!(d.flat.elements.iter().filter(|e| e.type_name == "S4R").count(), 210);
    assert_eq!(d.flat.elements.iter().filter(|e| e.type_name == "C3D8R").count(), 211);
    // Instance CF-2 is translated by (0, 0, 3.015): its copy of CF node 1 sits 3.015 above CF-1's.
    let (o1, o2) = (d.flat.instance_offsets[2].0, d.flat.instance_offsets[3].0);
    let z = |id: i64| d.flat.nodes[d.flat.node_index[&id]].xyz[2];
    assert!((z(o2 + 1) - z(o1 + 1) - 3.03).abs() < 1e-12, "{} {}", z(o2 + 1), z(o1 + 1));
    // Instance-qualified assembly set: `*Nset, nset=XDirSupport, instance=CF-1` = 3, 4.
    assert_eq!(d.flat.nsets["XDIRSUPPORT"], vec![o1 + 3, o1 + 4]);
    // Part sets are qualified with the instance name.
    assert_eq!(d.flat.elsets["CF-2.CF_SET"].len(), 105);
    // *Tie with blank-containing `position tolerance=`; S4R SPOS faces resolved.
    assert_eq!(d.flat.ties.len(), 6);
    let t = d.flat.ties.iter().find(|t| t.name == "CF1Poly").unwrap();
    assert_eq!(t.position_tolerance, Some(0.05));
    assert_eq!(t.master_faces.len(), 105);
    assert!(!t.slave_nodes.is_empty());
    let fe = twinmorph::fe_model::to_fe_model(&d);
    assert_eq!(fe.ties.len(), 6);
    assert_eq!(fe.node_count(), 808);
}

#[test]
fn editing_a_shared_part_is_refused_and_a_single_instance_goes_through_its_transform() {
    let p = data("rivetopt/Job-1.inp");
    let mut d = LoadedDeck::load(&p, &abaqus()).unwrap();
    let before = d.write_files();
    let cf1 = d.flat.instance_offsets[2].0;
    let err = d.set_coordinates(&[(cf1 + 5, [1.0, 2.0, 3.0])]).unwrap_err();
    assert!(matches!(err.kind, ErrorKind::SharedPart { ref part, count: 2, .. } if part == "CF"), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("Job-1.inp:") && msg.contains("CF-1, CF-2"), "{msg}");
    assert_eq!(d.write_files(), before, "nothing changed on error");
    // Battery-1 (translation 10, 10, 0): global (52.5, 53.25, 0) is local (42.5, 43.25, 0).
    let b = d.flat.instance_offsets[1].0;
    assert_eq!(d.set_coordinates(&[(b + 1, [52.5, 53.25, 0.0])]).unwrap(), 1);
    let text = String::from_utf8(d.write_files()[0].1.clone()).unwrap();
    let old = String::from_utf8(before[0].1.clone()).unwrap();
    let changed: Vec<(&str, &str)> = old.lines().zip(text.lines()).filter(|(a, b)| a != b).collect();
    assert_eq!(changed, vec![("      1,   42.1213188,   42.1213188,           0.", "      1,         42.5,        43.25,           0.")]);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("Job-1.inp"), &text).unwrap();
    let again = LoadedDeck::load(&dir.path().join("Job-1.inp"), &abaqus()).unwrap();
    assert_eq!(again.flat.nodes[again.flat.node_index[&(b + 1)]].xyz, [52.5, 53.25, 0.0]);
}

#[test]
fn nodes_inside_an_instance_block() {
    let d = LoadedDeck::load(&data("pybaqus/quad_CPS4.inp"), &abaqus()).unwrap();
    assert_eq!(d.flat.nodes.len(), 4);
    assert_eq!(d.flat.nodes[1].xyz, [12.9, 0.2, 0.0]);
    assert_eq!(d.flat.nsets["SET_LOAD"], vec![4, 3]);
    assert_eq!(d.flat.elements[0].nodes, vec![1, 2, 4, 3]);
}

#[test]
fn waves_missing_generated_mesh_is_named() {
    let err = LoadedDeck::load(&data("waves/rectangle_compression.inp"), &abaqus()).unwrap_err();
    assert!(matches!(err.kind, ErrorKind::IncludeMissing { ref spec, .. } if spec == "rectangle_mesh.inp"));
    let msg = err.to_string();
    assert!(msg.contains("parts.inp:3:") && msg.contains("rectangle_mesh.inp"), "{msg}");
}

const MESH: &str = "*NODE\n1, 0., 0.\n2, 1., 0.\n3, 1., 1.\n4, 0., 1.\n*ELEMENT, TYPE=CPS4, ELSET=ELEMENTS\n1, 1, 2, 3, 4\n\
*NSET, NSET=NODES, GENERATE\n1, 4, 1\n*NSET, NSET=top\n3, 4\n*NSET, NSET=top_right\n3\n*NSET, NSET=bottom\n1, 2\n*NSET, NSET=bottom_left\n1\n";

#[test]
fn waves_with_a_mesh_round_trips_every_file() {
    let dir = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(data("waves")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
    }
    std::fs::write(dir.path().join("rectangle_mesh.inp"), MESH).unwrap();
    let root = dir.path().join("rectangle_compression.inp");
    let d = LoadedDeck::load(&root, &abaqus()).unwrap();
    assert_eq!(d.deck.files.len(), 8, "root + 6 includes + nested mesh");
    for (path, bytes) in d.write_files() {
        assert_eq!(bytes, std::fs::read(&path).unwrap(), "{}", path.display());
    }
    assert_eq!(d.flat.nodes.len(), 4);
    assert_eq!(d.flat.nsets["A.RECTANGLE.TOP"], vec![3, 4]);
    assert_eq!(d.flat.nsets["RECTANGLE.TOP_RIGHT"], vec![3]);
    assert_eq!(d.model.steps.len(), 1);
    // History/field output includes sit inside the step.
    assert!(d.model.steps[0].keywords.iter().filter(|k| *k == "NODEOUTPUT").count() == 2);
    assert_eq!(d.flat.materials[0].elastic, Some((100.0, 0.3)));
    // The flat deck has no step, no include and the mesh in global ids.
    let (flat, _) = d.flat_model_deck();
    let up = flat.to_ascii_uppercase();
    assert!(!up.contains("*STEP") && !up.contains("*INCLUDE") && up.contains("*MATERIAL"), "{flat}");
    let re = LoadedDeck::from_bytes(Path::new("flat.inp"), flat.as_bytes(), &ParseOptions::default()).unwrap();
    assert_eq!(re.coords(), d.coords());
    assert_eq!(re.flat.elements[0].nodes, vec![1, 2, 3, 4]);
}

/// The nodes and S4 elements of a 4 × 2 plate of 10 mm cells, ids from `node0 + 1` and
/// `elem0 + 1`, moved by `dx` in x.
fn plate(node0: usize, elem0: usize, dx: f64) -> String {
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
    s
}

/// The rows (node, ux, uy, uz) of the last displacement table of a `.dat`, read by the ccx
/// adapter's reader.
fn displacements(dat: &Path) -> Vec<(i64, [f64; 3])> {
    let text = std::fs::read_to_string(dat).unwrap_or_else(|e| panic!("{}: {e}", dat.display()));
    let blocks = twinmorph_calculix::dat::parse_dat(&text).unwrap_or_else(|e| panic!("{}: {e:?}", dat.display()));
    let table = blocks.iter().rev().find(|b| b.kind == "displacements").unwrap_or_else(|| panic!("{}: no displacements", dat.display()));
    table.rows.iter().map(|r| (r.node, [r.values[0], r.values[1], r.values[2]])).collect()
}

/// `twinmorph solve DECK --solver SOLVER` (it must succeed) and its displacements.
fn solved(deck: &Path, solver: &str) -> Vec<(i64, [f64; 3])> {
    let o = common::bin().arg("solve").arg(deck).args(["--solver", solver]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{solver} {}: {}", deck.display(), String::from_utf8_lossy(&o.stderr));
    displacements(&deck.with_extension("dat"))
}

/// The built-in solver, and ccx where it is installed.
fn solvers_here() -> Vec<&'static str> {
    if common::ccx_available() {
        vec!["builtin", "calculix"]
    } else {
        vec!["builtin"]
    }
}

/// Labels written `INSTANCE.LABEL` (assembly-level springs and sets, loads and BCs in the
/// step) name the instances' nodes: `twinmorph solve` of the part deck gives what the same
/// model written flat by hand gives, with the built-in solver and with ccx.
#[test]
fn instance_qualified_labels_solve_as_the_model_written_flat() {
    let every: Vec<String> = (1..=15).map(|n| format!("P1.{n}")).chain((1..=15).map(|n| format!("P2.{n}"))).collect();
    let parts = format!(
        "*HEADING\ntwo plates on springs\n*PART, NAME=PLATE\n{}*SHELL SECTION, ELSET=ALL0, MATERIAL=STEEL\n1.0\n*END PART\n\
*ASSEMBLY, NAME=A\n*INSTANCE, NAME=P1, PART=PLATE\n*END INSTANCE\n*INSTANCE, NAME=P2, PART=PLATE\n50., 0., 0.\n*END INSTANCE\n\
*ELEMENT, TYPE=SPRINGA, ELSET=LINKS\n1, P1.5, P2.1\n2, P1.15, p2.11\n3, P1.10, P2.6\n*SPRING, ELSET=LINKS\n\n500.\n\
*NSET, NSET=CLAMP\nP1.1, P1.6, P1.11\n*NSET, NSET=EVERY\n{}\n*END ASSEMBLY\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n",
        plate(0, 0, 0.0),
        every.join(", ")
    );
    let by_hand = format!(
        "{}{}*ELEMENT, TYPE=SPRINGA, ELSET=LINKS\n101, 5, 16\n102, 15, 26\n103, 10, 21\n*SPRING, ELSET=LINKS\n\n500.\n\
*SHELL SECTION, ELSET=ALL0, MATERIAL=STEEL\n1.0\n*SHELL SECTION, ELSET=ALL8, MATERIAL=STEEL\n1.0\n\
*NSET, NSET=CLAMP\n1, 6, 11\n*NSET, NSET=EVERY, GENERATE\n1, 30, 1\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n",
        plate(0, 0, 0.0),
        plate(15, 8, 50.0)
    );
    let step = |right_edge: &str, load: &str, tip: &str| {
        format!(
            "*STEP\n*STATIC\n*BOUNDARY\nCLAMP, 1, 6\n{right_edge}, 2, 6\n*CLOAD\n{load}, 1, 100.\n{tip}, 3, 2.\n\
*NODE PRINT, NSET=EVERY\nU\n*END STEP\n"
        )
    };
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let qualified = write("parts.inp", format!("{parts}{}", step("P2.5", "P2.15", "P2.10")));
    let flat = write("flat.inp", format!("{by_hand}{}", step("20", "30", "25")));
    for solver in solvers_here() {
        let reference = solved(&flat, solver);
        let ours = solved(&qualified, solver);
        assert_eq!(ours.len(), 30, "{solver}");
        let largest = reference.iter().map(|(_, u)| u.iter().map(|x| x * x).sum::<f64>().sqrt()).fold(0.0, f64::max);
        // the springs carry the load into the clamped plate
        assert!(reference.iter().any(|(id, u)| *id == 5 && u[0].abs() > 1e-3 * largest), "{solver}: {reference:?}");
        for ((a, u), (b, v)) in ours.iter().zip(&reference) {
            assert_eq!(a, b);
            let diff = (0..3).map(|k| (u[k] - v[k]).powi(2)).sum::<f64>().sqrt();
            assert!(diff <= 1e-9 * largest.max(1.0), "{solver} node {a}: {u:?} against {v:?}");
        }
    }
}

/// Abaqus parametrized input: the material, the thickness, a load and a coordinate come from
/// `*PARAMETER` definitions. `twinmorph solve` gives what the deck with the values written
/// out gives, with the built-in solver and with ccx (which does not read `*PARAMETER`).
#[test]
fn a_parametrized_deck_solves_as_the_deck_with_its_values_written_out() {
    let body = |e: &str, t: &str, f: &str, x: &str| {
        format!(
            "*NODE, NSET=NALL\n1, 0., 0., 0.\n2, 10., 0., 0.\n3, {x}, 0., 0.\n4, 0., 10., 0.\n5, 10., 10., 0.\n6, 20., 10., 0.\n\
*ELEMENT, TYPE=S4, ELSET=EALL\n1, 1, 2, 5, 4\n2, 2, 3, 6, 5\n*NSET, NSET=LEFT\n1, 4\n*MATERIAL, NAME=STEEL\n*ELASTIC\n{e}, 0.3\n\
*SHELL SECTION, ELSET=EALL, MATERIAL=STEEL\n{t}\n*STEP\n*STATIC\n*BOUNDARY\nLEFT, 1, 6\n*CLOAD\n6, 3, {f}\n3, 3, {f}\n\
*NODE PRINT, NSET=NALL\nU\n*END STEP\n"
        )
    };
    let params = "*HEADING\nplate, t < 2 mm\n*PARAMETER\nE = 210000.\nt = 1.5 ; # sheet\nF = -E*t/1e5\nL = 2*10\n";
    let dir = tempfile::tempdir().unwrap();
    let parametrized = dir.path().join("param.inp");
    std::fs::write(&parametrized, format!("{params}{}", body("<E>", "<t>", "<F>", "<L>"))).unwrap();
    let literal = dir.path().join("literal.inp");
    std::fs::write(&literal, format!("*HEADING\nplate, t < 2 mm\n{}", body("210000.", "1.5", "-3.15", "20"))).unwrap();

    let mut d = LoadedDeck::load(&parametrized, &ParseOptions::default()).unwrap();
    assert_eq!(d.deck.options.dialect, Dialect::Calculix, "the caller's dialect; the CLI detects Abaqus");
    assert_eq!(d.coords()[2], [20.0, 0.0, 0.0]);
    // a node written with a parameter is not edited; the others are, in both texts
    assert!(d
        .set_coordinates(&[(3, [20.0, 0.0, 1.0])])
        .unwrap_err()
        .to_string()
        .contains("param.inp:11: node 3 is written with a *PARAMETER value"));
    d.set_coordinates(&[(5, [10.0, 10.0, 0.5])]).unwrap();
    let written = String::from_utf8(d.write_files()[0].1.clone()).unwrap();
    assert!(written.contains("\n5, 10., 10., 0.5\n") && written.contains("\n<E>, 0.3\n") && written.contains("*PARAMETER"));
    let (flat, _) = d.flat_model_deck();
    assert!(flat.contains("\n5, 10., 10., 0.5\n") && flat.contains("\n210000.0, 0.3\n") && !flat.contains("PARAMETER"), "{flat}");

    for solver in solvers_here() {
        let (ours, reference) = (solved(&parametrized, solver), solved(&literal, solver));
        assert_eq!(ours.len(), 6, "{solver}");
        assert!(reference[2].1[2] < -1e-3, "{solver}: the load moved nothing: {reference:?}");
        assert_eq!(ours, reference, "{solver}");
    }
}

/// A mesh made by `*NGEN`, `*NFILL` and `*ELGEN` solves with the built-in solver as the same
/// grid written out does; ccx, which generates nothing, is refused at the line.
#[test]
fn a_generated_mesh_solves_as_written_out_and_ccx_is_refused_at_the_line() {
    let tail = "*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=E, MATERIAL=STEEL\n1.\n*NSET, NSET=EDGE\n1, 11, 21\n\
*STEP\n*STATIC\n*BOUNDARY\nEDGE, 1, 6\n*CLOAD\n25, 3, 1.\n*NODE PRINT, NSET=EVERY\nU\n*END STEP\n";
    let generated = format!(
        "*NODE\n1, 0., 0., 0.\n5, 40., 0., 0.\n*NGEN, NSET=LOW\n1, 5, 1\n*NODE\n21, 0., 20., 0.\n25, 40., 20., 0.\n\
*NGEN, NSET=HIGH\n21, 25\n*NFILL, NSET=EVERY\nLOW, HIGH, 2, 10\n*ELEMENT, TYPE=S4\n1, 1, 2, 12, 11\n*ELGEN, ELSET=E\n1, 4, 1, 1, 2, 10, 4\n{tail}"
    );
    let mut written = String::from("*NODE, NSET=EVERY\n");
    for row in 0..3 {
        for i in 0..5 {
            written.push_str(&format!("{}, {}., {}., 0.\n", 10 * row + i + 1, 10 * i, 10 * row));
        }
    }
    written.push_str("*ELEMENT, TYPE=S4, ELSET=E\n");
    for row in 0..2 {
        for i in 0..4 {
            let a = 10 * row + i + 1;
            written.push_str(&format!("{}, {a}, {}, {}, {}\n", 4 * row + i + 1, a + 1, a + 11, a + 10));
        }
    }
    written.push_str(tail);
    let dir = tempfile::tempdir().unwrap();
    let (gen_path, written_path) = (dir.path().join("gen.inp"), dir.path().join("written.inp"));
    std::fs::write(&gen_path, generated).unwrap();
    std::fs::write(&written_path, written).unwrap();
    let (ours, reference) = (solved(&gen_path, "builtin"), solved(&written_path, "builtin"));
    assert_eq!(ours.len(), 15);
    assert!(reference.iter().any(|(id, u)| *id == 25 && u[2] > 1e-4), "{reference:?}");
    assert_eq!(ours, reference);
    // a morph would have to move generated nodes, which have no line to write them on
    let out = dir.path().join("out");
    let o = common::bin()
        .arg("morph")
        .arg(&gen_path)
        .arg(common::sample("scan.stl"))
        .args(["--solver", "builtin", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("gen.inp:5: node 2 is generated (*NGEN/*NFILL), so the morphed deck cannot carry"), "{err}");
    assert!(!o.status.success() && !out.exists(), "{err}");
    if !common::ccx_available() {
        return;
    }
    let o = common::bin().arg("solve").arg(&gen_path).args(["--solver", "calculix"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("gen.inp:4: *NGEN: ccx 2.20 does not generate nodes or elements; --solver builtin models it"), "{err}");
}
