//! `twinmorph compare` end to end on the bundled bead panel (deck + scan moved by a known
//! smooth field, ≤ ≈ 3 mm): exit codes, JSON report, VTU output, units check and bad input.

use std::path::{Path, PathBuf};
use std::process::Command;
use twinmorph_geom::read_scan;

fn deck_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("decks/bead_panel")
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_twinmorph")).arg("compare").args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

/// Binary STL of a triangle list (for scaled / broken copies of the sample scan).
fn write_stl(path: &Path, tris: &[[[f64; 3]; 3]]) {
    let mut b = vec![0u8; 80];
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0u8; 12]);
        for p in t {
            for c in p {
                b.extend((*c as f32).to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    std::fs::write(path, b).unwrap();
}

fn json(s: &str) -> serde_json::Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("{e}: {s}"))
}

#[test]
fn bead_panel_report_and_vtu() {
    let d = tempfile::tempdir().unwrap();
    let vtu = d.path().join("out.vtu");
    let model = deck_dir().join("model.inp");
    let scan = deck_dir().join("scan.stl");
    let (code, out, err) = run(&[model.to_str().unwrap(), scan.to_str().unwrap(), "--json", "--vtu", vtu.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let r = json(&out);
    let dist = &r["distance"];
    let nodes = dist["nodes"].as_u64().unwrap();
    let covered = dist["covered"].as_u64().unwrap();
    assert_eq!(r["shell_elements"], 1248);
    // only perimeter nodes may land on the scan outline
    let perimeter_nodes: u64 = r["model_perimeters"].as_array().unwrap().iter().map(|p| p["nodes"].as_u64().unwrap()).sum();
    assert!(covered >= nodes - perimeter_nodes && covered < nodes, "{covered} of {nodes}");
    // the scan is the part moved by up to ≈ 3 mm: distances are within that and far from 0
    let max = dist["max"].as_f64().unwrap();
    assert!(max > 0.5 && max < 3.5, "{max}");
    assert!(dist["rms"].as_f64().unwrap() <= max && dist["p99"].as_f64().unwrap() <= max);
    assert_eq!(r["quality"]["failing"], 0);
    // outline and hole on both sides, matching lengths
    let (mp, sp) = (r["model_perimeters"].as_array().unwrap(), r["scan_perimeters"].as_array().unwrap());
    assert_eq!((mp.len(), sp.len()), (2, 2));
    for (m, s) in mp.iter().zip(sp) {
        let (lm, ls) = (m["length"].as_f64().unwrap(), s["length"].as_f64().unwrap());
        assert!((lm - ls).abs() < 0.01 * lm, "{lm} vs {ls}");
    }
    // VTU: header counts and the appended block sizes agree with the report
    let bytes = std::fs::read(&vtu).unwrap();
    let start = bytes.windows(2).position(|w| w == b"\n_").unwrap() + 2;
    let head = std::str::from_utf8(&bytes[..start]).unwrap();
    assert!(head.contains(&format!("NumberOfPoints=\"{}\" NumberOfCells=\"1248\"", r["distance"]["nodes"])));
    for name in ["distance", "signed_distance", "normal", "covered", "quality_flags", "connectivity", "offsets", "types"] {
        assert!(head.contains(&format!("Name=\"{name}\"")), "{name}");
    }
    let offsets: Vec<usize> = head.split("offset=\"").skip(1).map(|s| s.split('"').next().unwrap().parse().unwrap()).collect();
    let sizes: Vec<u64> = offsets.iter().map(|&o| u64::from_le_bytes(bytes[start + o..start + o + 8].try_into().unwrap())).collect();
    assert_eq!(sizes[0], nodes * 8);
    assert_eq!(sizes[2], nodes * 24);
    assert_eq!(sizes[3], nodes);
    assert_eq!(sizes[4], 1248);
    // covered flags in the file match the report
    let cov = &bytes[start + offsets[3] + 8..start + offsets[3] + 8 + nodes as usize];
    assert_eq!(cov.iter().map(|&c| c as u64).sum::<u64>(), covered);

    let (code, text, _) = run(&[model.to_str().unwrap(), scan.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(text.contains("scan perimeters: 2"), "{text}");
}

#[test]
fn scan_in_metres_is_a_unit_mismatch_unless_scaled() {
    let d = tempfile::tempdir().unwrap();
    let s = read_scan(&deck_dir().join("scan.stl")).unwrap();
    let tris: Vec<[[f64; 3]; 3]> = (0..s.mesh.faces.len()).map(|t| s.mesh.triangle(t).map(|p| p.map(|c| c / 1000.0))).collect();
    let metres = d.path().join("scan_m.stl");
    write_stl(&metres, &tris);
    let model = deck_dir().join("model.inp");
    let (code, _, err) = run(&[model.to_str().unwrap(), metres.to_str().unwrap()]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("unit mismatch?") && err.contains("scan_m.stl"), "{err}");
    let (code, out, err) = run(&[model.to_str().unwrap(), metres.to_str().unwrap(), "--scan-scale", "1000", "--json"]);
    assert_eq!(code, 0, "{err}");
    let (_, reference, _) = run(&[model.to_str().unwrap(), deck_dir().join("scan.stl").to_str().unwrap(), "--json"]);
    let (a, b) = (json(&out), json(&reference));
    assert_eq!(a["distance"]["covered"], b["distance"]["covered"]);
    // f32 storage of metres loses ~1e-4 mm after scaling back
    assert!((a["distance"]["max"].as_f64().unwrap() - b["distance"]["max"].as_f64().unwrap()).abs() < 1e-3);
}

#[test]
fn bad_arguments_and_inputs_have_exit_codes() {
    let d = tempfile::tempdir().unwrap();
    let model = deck_dir().join("model.inp");
    let scan = deck_dir().join("scan.stl");
    let (code, _, err) = run(&[model.to_str().unwrap(), scan.to_str().unwrap(), "--cover", "-1"]);
    assert_eq!(code, 2, "{err}");
    let (code, _, _) = run(&[model.to_str().unwrap(), scan.to_str().unwrap(), "--scan-scale", "0"]);
    assert_eq!(code, 2);
    let mut bytes = std::fs::read(&scan).unwrap();
    bytes.truncate(bytes.len() - 7);
    let cut = d.path().join("cut.stl");
    std::fs::write(&cut, bytes).unwrap();
    let (code, _, err) = run(&[model.to_str().unwrap(), cut.to_str().unwrap()]);
    assert_eq!(code, 3);
    assert!(err.contains("cut.stl") && err.contains("truncated"), "{err}");
    let (code, _, err) = run(&[d.path().join("missing.inp").to_str().unwrap(), scan.to_str().unwrap()]);
    assert_eq!(code, 3, "{err}");
}

/// Scan-to-model: its figures in the report, and the scan's VTU carrying the per-vertex field,
/// whose largest finite value is the reported max.
#[test]
fn scan_to_model_figures_and_scan_vtu_agree() {
    let d = tempfile::tempdir().unwrap();
    let vtu = d.path().join("scan.vtu");
    let model = deck_dir().join("model.inp");
    let scan = deck_dir().join("scan.stl");
    let (code, out, err) = run(&[model.to_str().unwrap(), scan.to_str().unwrap(), "--json", "--scan-vtu", vtu.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let t = &json(&out)["scan_to_model"];
    let max = t["over_model"]["max"].as_f64().unwrap();
    assert!(max > 0.5, "the nominal panel is millimetres off its scan: {max}");
    let peak_region = t["peak"].as_str().unwrap();
    assert!(["interior", "outline", "corner"].contains(&peak_region), "{peak_region}");
    let by_region = ["interior_max", "outline_max", "corner_max"].map(|k| t[k].as_f64().unwrap());
    assert_eq!(by_region.iter().copied().fold(0.0, f64::max), max);
    let bytes = std::fs::read(&vtu).unwrap();
    let start = bytes.windows(2).position(|w| w == b"\n_").unwrap() + 2;
    let head = std::str::from_utf8(&bytes[..start]).unwrap();
    assert!(head.contains("Name=\"scan_to_model\"") && head.contains("Name=\"region\""), "{head}");
    let s = read_scan(&scan).unwrap();
    let offsets: Vec<usize> = head.split("offset=\"").skip(1).map(|s| s.split('"').next().unwrap().parse().unwrap()).collect();
    let n = s.mesh.vertices.len();
    let field = &bytes[start + offsets[0] + 8..start + offsets[0] + 8 + 8 * n];
    let values: Vec<f64> = field.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
    let file_max = values.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
    assert_eq!(file_max, max);
    assert_eq!(values.iter().filter(|v| v.is_nan()).count() as u64, t["beyond_outline"].as_u64().unwrap());
}
