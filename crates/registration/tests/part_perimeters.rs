//! A synthetic sheet part (rounded-rectangle outline + circular hole on a gently curved sheet),
//! scanned after a known smooth displacement field with a tangential component. Matching must
//! pair outline and hole and leave a measurement hole and a noise loop alone; registration with
//! the slip fix must give each FE perimeter node the known displacement, without bunching.

mod common;
use common::*;
use twinmorph_registration::{match_perimeters, register_part, register_perimeter, MatchParams, Polyline, RegError, RegParams, Side};

const W: f64 = 200.0;
const H: f64 = 120.0;
const R: f64 = 12.0;

fn lift(x: f64, y: f64) -> [f64; 3] {
    [x, y, 0.0008 * x * x - 0.0005 * y * y + 0.02 * x]
}

/// Rounded rectangle sampled at arc length: straight edges and corner arcs.
fn outline(spacing: f64, start_frac: f64, reverse: bool) -> Vec<[f64; 3]> {
    let (a, b) = (W / 2.0 - R, H / 2.0 - R);
    let arc = std::f64::consts::FRAC_PI_2 * R;
    let segs = [2.0 * a, arc, 2.0 * b, arc, 2.0 * a, arc, 2.0 * b, arc];
    let total: f64 = segs.iter().sum();
    let n = (total / spacing).round() as usize;
    let at = |s: f64| -> [f64; 3] {
        let mut s = s.rem_euclid(total);
        let corners =
            [(a, -b, -std::f64::consts::FRAC_PI_2), (a, b, 0.0), (-a, b, std::f64::consts::FRAC_PI_2), (-a, -b, std::f64::consts::PI)];
        let starts = [(-a, -H / 2.0, [1.0, 0.0]), (W / 2.0, -b, [0.0, 1.0]), (a, H / 2.0, [-1.0, 0.0]), (-W / 2.0, b, [0.0, -1.0])];
        for k in 0..4 {
            let l = segs[2 * k];
            if s < l {
                let (x0, y0, d) = starts[k];
                return lift(x0 + d[0] * s, y0 + d[1] * s);
            }
            s -= l;
            if s < arc {
                let (cx, cy, a0) = corners[k];
                let t = a0 + s / R;
                return lift(cx + R * t.cos(), cy + R * t.sin());
            }
            s -= arc;
        }
        lift(-a, -H / 2.0)
    };
    let mut v: Vec<[f64; 3]> = (0..n).map(|i| at((i as f64 + start_frac) * total / n as f64)).collect();
    if reverse {
        v.reverse();
    }
    v
}

fn circle(cx: f64, cy: f64, r: f64, n: usize, phase: f64) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            let t = phase + i as f64 / n as f64 * std::f64::consts::TAU;
            lift(cx + r * t.cos(), cy + r * t.sin())
        })
        .collect()
}

/// The known field (mm): smooth, with tangential components along every perimeter.
fn field(p: [f64; 3]) -> [f64; 3] {
    let (x, y) = (p[0], p[1]);
    [
        1.5 * (std::f64::consts::PI * y / 160.0).sin() + 0.008 * x + 0.6,
        1.2 * (std::f64::consts::PI * x / 220.0).cos() - 0.006 * y - 0.4,
        0.8 * (x / 90.0).sin() * (y / 70.0).cos() + 0.3,
    ]
}

fn moved(pts: &[[f64; 3]]) -> Vec<[f64; 3]> {
    pts.iter()
        .map(|p| {
            let d = field(*p);
            [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
        })
        .collect()
}

#[test]
fn part_outline_and_hole_get_the_known_displacements() {
    let mut rng = Rng(21);
    // FE: 4 mm outline elements, 24-node hole (r = 15)
    let fe_outline = outline(4.0, 0.0, false);
    let fe_hole = circle(50.0, 20.0, 15.0, 24, 0.1);
    // scan: the moved part, densely and differently sampled, reversed, noisy; plus a hole in the
    // measurement (r = 9 loop in the sheet) and a 3 mm noise loop
    let scan_outline = noisy(&moved(&outline(0.7, 0.37, true)), 0.03, &mut rng);
    let scan_hole = noisy(&moved(&circle(50.0, 20.0, 15.0, 200, 1.3)), 0.03, &mut rng);
    let meas_hole = moved(&circle(-45.0, -15.0, 9.0, 60, 0.0));
    let noise_loop = moved(&circle(20.0, -40.0, 0.5, 8, 0.0));
    let fe = [Polyline::new(&fe_outline, true), Polyline::new(&fe_hole, true)];
    let scan = [
        Polyline::new(&meas_hole, true),
        Polyline::new(&scan_hole, true),
        Polyline::new(&noise_loop, true),
        Polyline::new(&scan_outline, true),
    ];
    let part = register_part(&fe, &scan, &MatchParams::default(), &RegParams::default()).unwrap();
    let m = &part.matching;
    let text = m.to_string();
    eprint!("{text}");
    // the human-readable report (golden: structure and numbers as the decision used them)
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 5);
    assert!(lines[0].starts_with("perimeter matching (part size 233.5") && lines[0].ends_with("2 pair(s), 2 unmatched"), "{}", lines[0]);
    assert!(lines[1].starts_with("  FE 0 ↔ scan 3: centroid distance ") && lines[1].ends_with("coverage 100 %"), "{}", lines[1]);
    assert!(lines[2].starts_with("  FE 1 ↔ scan 1: "), "{}", lines[2]);
    assert!(
        lines[3].starts_with("  unmatched scan (target) perimeter 0: centroid distance 47.558 (limit 11.677), length ratio 0.091"),
        "{}",
        lines[3]
    );
    assert!(lines[4].contains("perimeter 2:") && lines[4].contains("hole or noise loop"), "{}", lines[4]);
    for (pair, r) in &part.perimeters {
        eprintln!("FE {} ↔ scan {}: {}", pair.fe, pair.scan, r.as_ref().unwrap());
    }
    let pairs: Vec<(usize, usize)> = m.pairs.iter().map(|p| (p.fe, p.scan)).collect();
    assert_eq!(pairs, vec![(0, 3), (1, 1)], "matching {m:#?}");
    assert_eq!(m.unmatched.len(), 2);
    assert!(m.unmatched.iter().all(|u| u.side == Side::Scan && (u.index == 0 || u.index == 2)));

    let true_strain = |fe_pts: &[[f64; 3]]| twinmorph_registration::max_element_length_change(&Polyline::new(fe_pts, true), &moved(fe_pts));
    for ((pair, reg), (fe_pts, name, rms_bound, max_bound)) in
        part.perimeters.iter().zip([(&fe_outline, "outline", 0.25, 0.6), (&fe_hole, "hole", 0.25, 0.5)])
    {
        let reg = reg.as_ref().unwrap();
        let truth = moved(fe_pts);
        let err: Vec<f64> = reg.targets.iter().zip(&truth).map(|(a, b)| dist(*a, *b)).collect();
        let e_rms = (err.iter().map(|e| e * e).sum::<f64>() / err.len() as f64).sqrt();
        let e_max = err.iter().copied().fold(0.0, f64::max);
        let disp_max = reg.displacements.iter().map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()).fold(0.0, f64::max);
        let strain = true_strain(fe_pts);
        eprintln!(
            "{name} (FE {} ↔ scan {}): {} nodes, displacements up to {disp_max:.2} mm; node error vs known field RMS {e_rms:.3} / max {e_max:.3} mm; \
             element length change {:.4} (true field {strain:.4}, CPD without slip fix {:.4}); {} anchors; it {:?}/{}; σ² {:.2e} mm²; RMS to scan {:.3} mm",
            pair.fe, pair.scan, fe_pts.len(), reg.max_element_length_change, reg.raw_max_element_length_change, reg.anchors,
            reg.iterations.pre, reg.iterations.nonrigid, reg.sigma2, reg.rms_to_scan
        );
        // the same pair without the slip fix: CPD's own node positions
        let mut no_fix = RegParams::default();
        no_fix.slip.enabled = false;
        let scan_pts = if pair.fe == 0 { &scan_outline } else { &scan_hole };
        let raw = register_perimeter(fe_pts, scan_pts, true, &no_fix).unwrap();
        let raw_rms = rms(&raw.targets, &truth);
        eprintln!("{name}: without slip fix node error RMS {raw_rms:.3} / max {:.3} mm", max_dist(&raw.targets, &truth));
        assert!(e_rms < rms_bound && e_max < max_bound, "{name}: node error RMS {e_rms} max {e_max}");
        assert!(e_rms < raw_rms, "{name}: slip fix made it worse ({e_rms} vs {raw_rms})");
        assert!(reg.max_element_length_change < strain + 0.02, "{name}: elements bunch/stretch by {}", reg.max_element_length_change);
        assert!(reg.rms_to_scan < 0.1, "{name}: off the scan by {}", reg.rms_to_scan);
        // Algorithm 1 line 12: weighted displacement = d · f(|d|)
        let w = reg.weighted(|a| 1.0 / (1.0 + a));
        for (wd, d) in w.iter().zip(&reg.displacements) {
            let a = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!((wd[0] - d[0] / (1.0 + a)).abs() < 1e-12);
        }
        assert!(matches!(reg.weighted_by(&[1.0]), Err(RegError::WeightCount { got: 1, .. })));
    }
}

#[test]
fn partial_scan_perimeter_only_above_coverage() {
    let fe_outline = outline(4.0, 0.0, false);
    let full = moved(&outline(1.0, 0.0, false));
    let n = full.len();
    let fe = [Polyline::new(&fe_outline, true)];
    // 82 % of the outline present (open chain): matched as partial
    let part82: Vec<[f64; 3]> = full[..n * 82 / 100].to_vec();
    let r = match_perimeters(&fe, &[Polyline::new(&part82, false)], &MatchParams::default()).unwrap();
    assert_eq!(r.pairs.len(), 1, "{r:#?}");
    assert!(r.pairs[0].partial && r.pairs[0].coverage > 0.8);
    // 50 % present: reported and skipped, with the coverage in the reason
    let part50: Vec<[f64; 3]> = full[..n / 2].to_vec();
    let r = match_perimeters(&fe, &[Polyline::new(&part50, false)], &MatchParams::default()).unwrap();
    assert!(r.pairs.is_empty());
    eprintln!("50 % partial: {}", r.unmatched[0].reason);
    assert!(r.unmatched[0].reason.contains("partial") && r.unmatched[0].reason.contains("covers only"));
}

#[test]
fn zigzag_scan_boundary_still_matches() {
    // triangulated scans have zig-zag boundary loops: raw length +20 %, characteristic length not
    let fe_outline = outline(4.0, 0.0, false);
    let base = moved(&outline(0.7, 0.2, true));
    let zig: Vec<[f64; 3]> = base
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let o = if i % 2 == 0 { 0.25 } else { -0.25 };
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            [p[0] + o * p[0] / r, p[1] + o * p[1] / r, p[2]]
        })
        .collect();
    let fe = [Polyline::new(&fe_outline, true)];
    let scan = [Polyline::new(&zig, true)];
    let raw_ratio = scan[0].length() / fe[0].length();
    let r = match_perimeters(&fe, &scan, &MatchParams::default()).unwrap();
    eprintln!("zig-zag: raw length ratio {raw_ratio:.3}, characteristic {:.3}", r.pairs.first().map_or(f64::NAN, |p| p.length_ratio));
    assert!(raw_ratio > 1.15, "test boundary not jagged enough ({raw_ratio})");
    assert_eq!(r.pairs.len(), 1, "{r:#?}");
    assert!(!r.pairs[0].partial && (r.pairs[0].length_ratio - 1.0).abs() < 0.05);
}

#[test]
fn matching_bad_input_is_a_typed_error() {
    let fe_outline = outline(4.0, 0.0, false);
    let fe = [Polyline::new(&fe_outline, true)];
    assert!(matches!(match_perimeters(&[], &fe, &MatchParams::default()), Err(RegError::NoPerimeters { side: Side::Fe })));
    assert!(matches!(match_perimeters(&fe, &[], &MatchParams::default()), Err(RegError::NoPerimeters { side: Side::Scan })));
    let mut bad = fe_outline.clone();
    bad[4][0] = f64::INFINITY;
    // the only scan perimeter unusable: the error itself
    assert!(matches!(
        match_perimeters(&fe, &[Polyline::new(&bad, true)], &MatchParams::default()),
        Err(RegError::NonFinite { side: Side::Scan, index: 4, .. })
    ));
    // one junk scan loop among good ones: reported with its typed error, the rest still matches
    let good = moved(&outline(1.0, 0.0, false));
    let r = match_perimeters(&fe, &[Polyline::new(&bad, true), Polyline::new(&good, true)], &MatchParams::default()).unwrap();
    assert_eq!(r.pairs.len(), 1);
    assert!(matches!(r.unmatched[0].error, Some(RegError::NonFinite { index: 4, .. })), "{:?}", r.unmatched);
    // a NaN FE node is fatal
    assert!(matches!(
        match_perimeters(&[Polyline::new(&bad, true)], &[Polyline::new(&good, true)], &MatchParams::default()),
        Err(RegError::NonFinite { side: Side::Fe, index: 4, .. })
    ));
    let line: Vec<[f64; 3]> = (0..30).map(|i| [i as f64, 0.0, 0.0]).collect();
    assert!(matches!(register_perimeter(&line, &fe_outline, false, &RegParams::default()), Err(RegError::Collinear { .. })));
    let mut dup = fe_outline.clone();
    dup[10] = dup[11];
    assert!(matches!(register_perimeter(&dup, &fe_outline, true, &RegParams::default()), Err(RegError::DuplicatePoints { .. })));
}

#[test]
fn partial_pair_is_registered_against_an_open_scan_chain() {
    // 85 % of the outline measured, as an open chain; the FE outline is closed
    let fe_outline = outline(4.0, 0.0, false);
    let full = moved(&outline(0.7, 0.0, false));
    let n = full.len();
    let part: Vec<[f64; 3]> = full[..n * 85 / 100].to_vec();
    let fe = [Polyline::new(&fe_outline, true)];
    let scan = [Polyline::new(&part, false)];
    let r = register_part(&fe, &scan, &MatchParams::default(), &RegParams::default()).unwrap();
    assert!(!r.matching.pairs.is_empty(), "{:#?}", r.matching.unmatched);
    assert!(r.matching.pairs[0].partial);
    let reg = r.perimeters[0].1.as_ref().unwrap();
    let truth = moved(&fe_outline);
    // nodes whose true image lies on the measured chain
    let chain = Polyline::new(&part, false);
    let covered: Vec<bool> = truth.iter().map(|p| chain.distance_to(*p) < 0.05).collect();
    let err: Vec<f64> = reg.targets.iter().zip(&truth).map(|(a, b)| dist(*a, *b)).collect();
    let (mut ec, mut eu) = (Vec::new(), Vec::new());
    for (e, c) in err.iter().zip(&covered) {
        if *c {
            ec.push(*e)
        } else {
            eu.push(*e)
        }
    }
    let rmsv = |v: &[f64]| (v.iter().map(|e| e * e).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let du: Vec<f64> = reg.scan_distance.iter().zip(&covered).filter(|(_, c)| !**c).map(|(d, _)| *d).collect();
    eprintln!(
        "partial (coverage {:.2}): covered nodes {} error RMS {:.3} mm; uncovered nodes {} error RMS {:.3} mm, their distance to the scan up to {:.2} mm",
        r.matching.pairs[0].coverage, ec.len(), rmsv(&ec), eu.len(), rmsv(&eu), du.iter().copied().fold(0.0, f64::max)
    );
    // measured nodes: close to the known field and on the scan; unmeasured ones are extrapolated
    assert!(rmsv(&ec) < 0.8, "covered nodes off by {} mm RMS", rmsv(&ec));
    let dc = reg.scan_distance.iter().zip(&covered).filter(|(_, c)| **c).map(|(d, _)| *d).fold(0.0, f64::max);
    assert!(dc < 0.5, "a measured node ends {dc} mm off the scan");
}

#[test]
fn sharp_cornered_outline_gets_the_known_displacements() {
    // plain rectangle: each corner is a single FE node turning 90°
    let rect = |h: f64| -> Vec<[f64; 3]> {
        let c = [[-W / 2.0, -H / 2.0], [W / 2.0, -H / 2.0], [W / 2.0, H / 2.0], [-W / 2.0, H / 2.0]];
        let mut v = Vec::new();
        for k in 0..4 {
            let (a, b) = (c[k], c[(k + 1) % 4]);
            let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let n = (l / h).round() as usize;
            for i in 0..n {
                let t = i as f64 / n as f64;
                v.push(lift(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])));
            }
        }
        v
    };
    let fe_pts = rect(4.0);
    let mut rng = Rng(4);
    let scan_pts = noisy(&moved(&rect(0.5)), 0.03, &mut rng);
    let reg = register_perimeter(&fe_pts, &scan_pts, true, &RegParams::default()).unwrap();
    let truth = moved(&fe_pts);
    let e = rms(&reg.targets, &truth);
    let emax = max_dist(&reg.targets, &truth);
    let strain = twinmorph_registration::max_element_length_change(&Polyline::new(&fe_pts, true), &truth);
    eprintln!(
        "sharp rectangle: {} anchors, node error RMS {e:.3} / max {emax:.3} mm, element change {:.4} (true {strain:.4}, raw {:.4})",
        reg.anchors, reg.max_element_length_change, reg.raw_max_element_length_change
    );
    assert_eq!(reg.anchors, 4);
    // measured 0.040 / 0.084 mm (0.20 / 0.45 without sub-sampling the FE edges for CPD)
    assert!(e < 0.1 && emax < 0.25, "sharp rectangle node error {e} / {emax}");
    assert!(reg.max_element_length_change < strain + 0.02);
}
