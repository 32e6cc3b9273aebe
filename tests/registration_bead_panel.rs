//! Perimeter registration on the bundled sample part (decks/bead_panel is this generated
//! case): the perimeter nodes' registered targets against the known field that made the
//! scan, tangential component included (issue "perimeter registration", must-show).

use twinmorph::cases::{self, CaseKind, ScanVariant};
use twinmorph::morph::{mesh_info, params::PerimeterParams, perimeters};

#[test]
fn bead_panel_perimeter_targets_against_the_known_field() {
    let case = cases::generate(CaseKind::BeadPanel, 5.0, ScanVariant::default());
    // The bundled deck is exactly this case.
    let bundled = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/decks/bead_panel/model.inp")).unwrap();
    assert_eq!(bundled, case.deck, "decks/bead_panel/model.inp is no longer the generated case");
    let model = case.fe_model();
    let faces: Vec<Vec<u32>> = case.parts[0].mesh.faces.clone();
    let h = mesh_info::median_edge(&model.coords, &faces);
    let reg = perimeters::register(&model.coords, &faces, &case.scan_coords, &case.scan_tris, h, &PerimeterParams::default());
    assert_eq!(reg.summary.matched, 2, "{:?}", reg.summary.details);
    let truth = case.target_coords(0);
    let mut err: Vec<f64> = Vec::new();
    let mut tangential: Vec<f64> = Vec::new();
    let on_perimeter = mesh_info::boundary_nodes(&model.coords, &faces);
    for &(i, t) in &reg.targets {
        assert!(on_perimeter[i as usize]);
        let x = truth[i as usize];
        let d = [t[0] - x[0], t[1] - x[1], t[2] - x[2]];
        err.push((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
        tangential.push(d[0].hypot(d[1]));
    }
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let moved: Vec<f64> = reg
        .targets
        .iter()
        .map(|&(i, _)| {
            let (a, b) = (model.coords[i as usize], truth[i as usize]);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        })
        .collect();
    eprintln!(
        "bead panel perimeters: {} nodes; known displacement RMS {:.3} max {:.3} mm; target error RMS {:.4} max {:.4} mm (in-plane part RMS {:.4} max {:.4})",
        err.len(),
        rms(&moved),
        max(&moved),
        rms(&err),
        max(&err),
        rms(&tangential),
        max(&tangential)
    );
    assert_eq!(err.len(), 224);
    // Measured 0.041 mm RMS / 0.139 mm max (known displacement 1.38 mm RMS); bounds at 2×.
    assert!(rms(&err) <= 0.08, "registration error RMS {:.3} mm", rms(&err));
    assert!(max(&err) <= 0.28, "registration error max {:.3} mm", max(&err));
}
