//! `twinmorph compare` core on a generated case: a flat S4 plate against a scan of the same
//! plate moved by a known smooth field and tessellated finer. Statistics are checked against a
//! brute-force closest-point oracle; perimeters and Table-4 failures against the construction.

use twinmorph::cli::compare::{compare, text};
use twinmorph_geom::scan::{read_scan, scan_from_soup, ReadOptions};
use twinmorph_geom::{BruteForce, ClosestPoint, QueryOptions, V3};
use twinmorph_solver_api::{Element, ElementFamily, FeModel};

/// Plate [0, 100] × [0, 60] of 5 mm S4R quads at z = 0, plus one sliver S3 far away.
fn plate() -> FeModel {
    let (nx, ny) = (21usize, 13usize);
    let mut coords = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            coords.push([i as f64 * 5.0, j as f64 * 5.0, 0.0]);
        }
    }
    let mut elements = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let a = (j * nx + i) as u32;
            elements.push(Element {
                id: elements.len() as i64 + 1,
                type_name: "S4R".into(),
                family: ElementFamily::Shell4,
                nodes: vec![a, a + 1, a + 1 + nx as u32, a + nx as u32],
                property: None,
            });
        }
    }
    let s = coords.len() as u32;
    coords.extend([[300.0, 0.0, 0.0], [310.0, 0.0, 0.0], [305.0, 0.3, 0.0]]);
    elements.push(Element {
        id: 9001,
        type_name: "S3".into(),
        family: ElementFamily::Shell3,
        nodes: vec![s, s + 1, s + 2],
        property: None,
    });
    // a beam element and its extra node are ignored by compare
    coords.push([50.0, 30.0, 40.0]);
    elements.push(Element { id: 9002, type_name: "B31".into(), family: ElementFamily::Beam2, nodes: vec![0, s + 3], property: None });
    // a collapsed S4R (last node repeated) is a well-shaped triangle
    coords.extend([[400.0, 0.0, 0.0], [410.0, 0.0, 0.0], [400.0, 10.0, 0.0]]);
    elements.push(Element {
        id: 9003,
        type_name: "S4R".into(),
        family: ElementFamily::Shell4,
        nodes: vec![s + 4, s + 5, s + 6, s + 6],
        property: None,
    });
    FeModel { node_ids: (1..=coords.len() as i64).collect(), coords, elements, ..Default::default() }
}

/// The known field: z = 0.5 sin(π x / 100) (+ 0.1 y / 60).
fn field(x: f64, y: f64) -> f64 {
    0.5 * (std::f64::consts::PI * x / 100.0).sin() + 0.1 * y / 60.0
}

/// Scan over [x0, x1] × [-5, 65] at 2.5 mm, as a triangle soup.
fn scan_soup(x0: f64, x1: f64) -> Vec<[V3; 3]> {
    let h = 2.5;
    let nx = ((x1 - x0) / h).round() as usize;
    let ny = (70.0 / h) as usize;
    let p = |i: usize, j: usize| {
        let (x, y) = (x0 + i as f64 * h, -5.0 + j as f64 * h);
        [x, y, field(x, y)]
    };
    let mut t = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            t.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
            t.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    t
}

#[test]
fn statistics_match_brute_force_and_the_construction() {
    let model = plate();
    let scan = scan_from_soup("scan.stl".as_ref(), scan_soup(-5.0, 105.0), &ReadOptions::default()).unwrap();
    let (r, fields) = compare(&model, &scan, 5.0).unwrap();

    // oracle: brute-force distances of the plate nodes (the sliver is 195 mm away: not covered)
    let brute = BruteForce::new(&scan.mesh);
    let mut d: Vec<f64> =
        model.coords[..21 * 13].iter().map(|&p| brute.closest(p, &QueryOptions::default(), None).unwrap().distance).collect();
    d.sort_by(f64::total_cmp);
    assert_eq!(r.distance.nodes, 21 * 13 + 6);
    assert_eq!(r.distance.stats.covered, 21 * 13);
    assert!((r.distance.stats.max - d[d.len() - 1]).abs() < 1e-12);
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    assert!((r.distance.stats.rms - rms).abs() < 1e-12);
    assert!((r.distance.stats.p99 - d[(0.99 * d.len() as f64).ceil() as usize - 1]).abs() < 1e-12);
    assert_eq!(r.distance.stats.over_0_05, d.iter().filter(|&&x| x > 0.05).count());
    // the field is ≥ 0 and the plate normals are +z, so the signed distance is + the distance
    assert!((r.distance.stats.signed_mean - d.iter().sum::<f64>() / d.len() as f64).abs() < 1e-3);
    assert!(r.distance.stats.max > 0.55 && r.distance.stats.max <= 0.6 + 1e-9, "{}", r.distance.stats.max);

    // Table 4: only the sliver fails (angles and shape factor)
    assert_eq!(r.quality.checked, 20 * 12 + 2);
    assert_eq!(r.quality.failing, 1);
    assert_eq!(r.quality.elements[0].id, 9001);
    assert!(r.quality.elements[0].failed.contains(&"angle_small".to_string()));
    assert_eq!(r.quality.per_criterion["angle_small"], 1);
    assert_eq!(r.quality.per_criterion["aspect_ratio"], 0);
    assert_eq!(fields.quality.iter().filter(|&&q| q != 0).count(), 1);

    // perimeters: the plate outline (320 mm), the collapsed quad and the sliver; the scan's
    // 360 mm outline
    assert_eq!(r.model_perimeters.len(), 3);
    assert!((r.model_perimeters[1].length - (20.0 + 200f64.sqrt())).abs() < 1e-9);
    assert!((r.model_perimeters[0].length - 320.0).abs() < 1e-9);
    assert!(r.model_perimeters[0].closed);
    assert!((r.model_perimeters[0].centroid[0] - 50.0).abs() < 1e-9);
    assert_eq!(r.scan_perimeters.len(), 1);
    let scan_len = r.scan_perimeters[0].length;
    assert!(scan_len > 360.0 && scan_len < 361.0, "{scan_len}");
    assert_eq!(r.inconsistent_orientation_components, 0);

    // fields for the VTU: the beam-only node has no distance, normals are +z on the plate
    assert!(fields.distance[21 * 13 + 3].is_nan());
    // the sliver's nodes are far from the scan: a distance in the VTU, but not covered
    assert!(fields.distance[21 * 13] > 190.0 && fields.covered[21 * 13] == 0);
    assert_eq!(fields.covered.iter().map(|&c| c as usize).sum::<usize>(), 21 * 13);
    assert!(fields.normals[..21 * 13].iter().all(|n| (n[2] - 1.0).abs() < 1e-12));
    let t = text(&r);
    assert!(t.contains("element 9001: shape_factor, angle_small, angle_large"), "{t}");
    assert!(t.contains("273 of 279"), "{t}");
}

#[test]
fn nodes_beyond_a_cropped_scan_are_not_covered() {
    let model = plate();
    // the scan stops at x = 60: plate nodes with x > 60 find the scan outline or nothing
    let scan = scan_from_soup("scan.stl".as_ref(), scan_soup(-5.0, 60.0), &ReadOptions::default()).unwrap();
    let (r, fields) = compare(&model, &scan, 5.0).unwrap();
    // Nodes exactly on the crop line (x = 60) lie on the scan's edge, not beside it: covered.
    let expect = (0..21).filter(|&i| (i as f64) * 5.0 <= 60.0).count() * 13;
    assert_eq!(r.distance.stats.covered, expect);
    for j in 0..13 {
        assert_eq!(fields.covered[j * 21 + 13], 0, "x = 65 must not be covered");
        assert_eq!(fields.covered[j * 21 + 11], 1, "x = 55 must be covered");
    }
}

#[test]
fn bundled_sample_scan_reads() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("decks/bead_panel/scan.stl");
    let s = read_scan(&p).unwrap();
    assert_eq!(s.report.triangles, 9984);
    assert!(s.report.non_manifold_edges.is_empty());
    assert!(s.report.degenerate.is_empty());
}
