//! Algorithm 1 lines 10–12: extract FE and scan perimeters, match them by characteristic
//! length and centre of mass, register each pair with CPD (plus the slip fix) and return the
//! target position of every matched FE perimeter node.

use crate::params::PerimeterParams;
use crate::report::PerimeterSummary;
use twinmorph_geom::topo::EdgeTable;
use twinmorph_geom::{perimeters, Perimeter};
use twinmorph_registration::{
    edge_agreement, node_corners, pair_corners, pin_corners, register_part, sharp_corners, Agreement, CpdParams, MatchParams, Pair,
    PerimeterRegistration, Polyline, RegParams, MIN_CORNER_TURN_DEG,
};

/// Perimeters shorter than this many median element edges are noise (scan) or too small to
/// register (FE); they are reported, not matched.
const MIN_EDGES: f64 = 3.0;

pub struct Registered {
    pub targets: Vec<(u32, [f64; 3])>,
    pub summary: PerimeterSummary,
}

fn owned(coords: &[[f64; 3]], p: &[Perimeter]) -> Vec<(Vec<[f64; 3]>, bool)> {
    p.iter().map(|q| (q.points(coords), q.closed)).collect()
}

/// `measured_faces`: faces of the measured sets (their perimeters are registered).
pub fn register(
    coords: &[[f64; 3]],
    measured_faces: &[Vec<u32>],
    scan_vertices: &[[f64; 3]],
    scan_faces: &[[u32; 3]],
    element_size: f64,
    params: &PerimeterParams,
) -> Registered {
    let mut summary =
        PerimeterSummary { fe_perimeters: 0, scan_perimeters: 0, matched: 0, nodes_with_vectors: 0, details: vec![], seconds: 0.0 };
    if !params.enabled {
        summary.details.push("perimeter matching disabled".into());
        return Registered { targets: vec![], summary };
    }
    let min_len = MIN_EDGES * element_size;
    let fe: Vec<Perimeter> = perimeters(coords, &twinmorph_geom::outline_edges(coords, measured_faces))
        .into_iter()
        .filter(|p| p.nodes.len() >= 3 && p.length >= min_len)
        .collect();
    let all_scan = perimeters(scan_vertices, &EdgeTable::new(scan_faces).boundary_edges());
    let small = all_scan.iter().filter(|p| p.nodes.len() < 3 || p.length < min_len).count();
    let scan: Vec<Perimeter> = all_scan.into_iter().filter(|p| p.nodes.len() >= 3 && p.length >= min_len).collect();
    summary.fe_perimeters = fe.len();
    summary.scan_perimeters = scan.len();
    if small > 0 {
        summary.details.push(format!("{small} scan boundary loops shorter than {min_len:.2} mm ignored (holes/noise)"));
    }
    if fe.is_empty() || scan.is_empty() {
        summary.details.push("no perimeters to match on one side".into());
        return Registered { targets: vec![], summary };
    }
    let fe_pts = owned(coords, &fe);
    let scan_pts = owned(scan_vertices, &scan);
    let fe_lines: Vec<Polyline> = fe_pts.iter().map(|(p, c)| Polyline::new(p, *c)).collect();
    let scan_lines: Vec<Polyline> = scan_pts.iter().map(|(p, c)| Polyline::new(p, *c)).collect();
    let (mp, rp) = registration_params(params);
    let part = match register_part(&fe_lines, &scan_lines, &mp, &rp) {
        Ok(p) => p,
        Err(e) => {
            summary.details.push(format!("perimeter registration skipped: {e}"));
            return Registered { targets: vec![], summary };
        }
    };
    for u in &part.matching.unmatched {
        summary.details.push(format!("unmatched {:?} perimeter {}: {}", u.side, u.index, u.reason));
    }
    let normals = crate::mesh_info::node_normals(coords, measured_faces);
    let tol = agreement_tolerance(element_size);
    let mut targets = Vec::new();
    for (pair, reg) in &part.perimeters {
        let r = match reg {
            Ok(r) => r,
            Err(e) => {
                summary.details.push(format!("FE perimeter {} not registered: {e}", pair.fe));
                continue;
            }
        };
        let reach = mp.coverage_dist * part.matching.part_size;
        let fe_normals: Vec<[f64; 3]> = fe[pair.fe].nodes.iter().map(|&k| normals[k as usize]).collect();
        let agreement = edge_agreement(&fe_lines[pair.fe], &fe_normals, &scan_lines[pair.scan], tol);
        let along = runs_along(&fe[pair.fe], coords, &agreement.fe_offsets, tol, MIN_RUN_EDGES * element_size);
        let curve = Polyline::new(&scan_pts[pair.scan].0, scan_pts[pair.scan].1);
        let (placed, landmarks) = placed_on_outline(&fe_lines[pair.fe], &curve, &r.targets, &along, element_size);
        let kept = kept_targets(coords, &fe[pair.fe], &placed, reach, &along);
        summary.details.push(pair_detail(pair, (&fe[pair.fe], &scan[pair.scan]), r, (kept.len(), reach), false));
        summary.details.push(agreement_detail(pair.fe, &agreement, tol, (kept.len(), fe[pair.fe].nodes.len()), landmarks));
        if !kept.is_empty() {
            summary.matched += 1;
            targets.extend(kept);
        }
    }
    targets.sort_by_key(|t| t.0);
    targets.dedup_by_key(|t| t.0);
    summary.nodes_with_vectors = targets.len();
    Registered { targets, summary }
}

/// The report line of one registered perimeter pair; `kept`: (nodes kept, their reach).
fn pair_detail(pair: &Pair, (fe, scan): (&Perimeter, &Perimeter), r: &PerimeterRegistration, kept: (usize, f64), below: bool) -> String {
    format!(
        "FE perimeter {} ({} nodes, {:.1} mm) ↔ scan perimeter {} ({:.1} mm): centroid distance {:.3} mm, length ratio {:.4}{}; CPD {} iterations, σ² {:.2e}, RMS to scan {:.4} mm, max element-length change {:.2} %; {} of {} nodes move within {:.2} mm of the perimeter's median move{}",
        pair.fe,
        fe.nodes.len(),
        fe.length,
        pair.scan,
        scan.length,
        pair.centroid_distance,
        pair.length_ratio,
        if pair.partial { " (partial)" } else { "" },
        r.iterations.nonrigid,
        r.sigma2,
        r.rms_to_scan,
        100.0 * r.max_element_length_change,
        kept.0,
        fe.nodes.len(),
        kept.1,
        if below { " — below the coverage threshold, no vector BCs" } else { "" }
    )
}

/// Matching and registration parameters from the morph's perimeter parameters.
fn registration_params(params: &PerimeterParams) -> (MatchParams, RegParams) {
    let mp = MatchParams {
        centroid_tol: params.centroid_tolerance,
        length_tol: params.length_tolerance,
        min_coverage: params.min_coverage,
        ..MatchParams::default()
    };
    let mut rp = RegParams::default();
    rp.nonrigid = CpdParams {
        w: params.cpd_w,
        beta: params.cpd_beta,
        lambda: params.cpd_lambda,
        max_iterations: params.cpd_max_iterations,
        ..rp.nonrigid
    };
    rp.pre.w = params.cpd_w;
    (mp, rp)
}

/// The registered targets snapped onto the scan's boundary curve (CPD and the slip fix place
/// them along it), with the sharp corners of the agreeing stretches pinned to the scan's own
/// corners (CPD rounds a corner off, and the snap then slides its node along an edge). Also
/// returns how many corners were pinned.
fn placed_on_outline(fe: &Polyline, curve: &Polyline, targets: &[[f64; 3]], along: &[bool], element_size: f64) -> (Vec<[f64; 3]>, usize) {
    let snapped: Vec<[f64; 3]> = targets.iter().map(|&t| curve.closest_point(t)).collect();
    let min_turn = MIN_CORNER_TURN_DEG.to_radians();
    let fe_corners: Vec<_> = node_corners(fe, min_turn).into_iter().filter(|c| along[c.index]).collect();
    if fe_corners.is_empty() {
        return (snapped, 0);
    }
    let scan_corners = sharp_corners(curve, CORNER_WINDOW * element_size, min_turn);
    let pairs = pair_corners(&fe_corners, &snapped, &scan_corners, CORNER_REACH * element_size);
    (pin_corners(fe, &snapped, curve, &pairs), pairs.len())
}

/// How far (element sizes) CPD may have slid a corner's target from the scan's corner and
/// still be pinned to it: a shallow corner (150° inside) gives CPD little to hold on to.
const CORNER_REACH: f64 = 2.0;

/// Scan corners are measured over chords of half an element either side: long enough to
/// step over the zig-zag of its boundary edges, short enough to tell two FE corners apart.
const CORNER_WINDOW: f64 = 0.5;

/// The placed targets of one FE perimeter's nodes without the nodes off the agreeing runs and
/// those that must move farther than `reach` beyond the perimeter's median move.
fn kept_targets(coords: &[[f64; 3]], fe: &Perimeter, placed: &[[f64; 3]], reach: f64, along: &[bool]) -> Vec<(u32, [f64; 3])> {
    let moves: Vec<f64> = fe.nodes.iter().zip(placed).map(|(&node, &t)| twinmorph_geom::vec::dist(coords[node as usize], t)).collect();
    let mut sorted = moves.clone();
    sorted.sort_by(f64::total_cmp);
    let typical = sorted[sorted.len() / 2];
    // A node that must move much farther than the rest of its perimeter lies where the scan's
    // border is not the part's perimeter (a cropped or unmeasured border): no vector BC there.
    // A whole perimeter shifted laterally keeps all its nodes (they all move alike).
    fe.nodes
        .iter()
        .enumerate()
        .filter(|&(k, _)| along[k] && (moves[k] - typical).abs() <= reach)
        .map(|(k, &node)| (node, placed[k]))
        .collect()
}

/// How far (mm) a stretch of FE perimeter may lie from the scan's outline, within the surface,
/// and still be taken as the same part edge: half an element. A scan outline farther inside
/// is a cropped or unmeasured border; closer, its error is below the mesh resolution.
pub fn agreement_tolerance(element_size: f64) -> f64 {
    0.5 * element_size
}

/// Runs of agreeing nodes shorter than this many element sizes are not taken: where a crop
/// line crosses the part's edge, the two curves meet for a moment without running along.
const MIN_RUN_EDGES: f64 = 3.0;

/// Which nodes of `fe` lie on a run of at least `min_len` whose offsets are all within `tol`.
fn runs_along(fe: &Perimeter, coords: &[[f64; 3]], offsets: &[f64], tol: f64, min_len: f64) -> Vec<bool> {
    let n = fe.nodes.len();
    let ok: Vec<bool> = offsets.iter().map(|&o| o <= tol).collect();
    if ok.iter().all(|&b| b) {
        return ok;
    }
    let seg = |k: usize| twinmorph_geom::vec::dist(coords[fe.nodes[k] as usize], coords[fe.nodes[(k + 1) % n] as usize]);
    let mut keep = vec![false; n];
    // start just after a failing node, so that a run is never split by the wrap-around
    let start = if fe.closed { (0..n).find(|&k| !ok[k]).map_or(0, |k| k + 1) } else { 0 };
    let mut run: Vec<usize> = Vec::new();
    let mut length = 0.0;
    for step in 0..=n {
        let k = (start + step) % n;
        let ends = step == n || !ok[k];
        if ends {
            if length >= min_len {
                run.iter().for_each(|&j| keep[j] = true);
            }
            run.clear();
            length = 0.0;
        }
        if step < n && ok[k] {
            if let Some(&prev) = run.last() {
                length += seg(prev);
            }
            run.push(k);
        }
    }
    keep
}

/// The report line of the agreement test of one perimeter.
fn agreement_detail(fe_index: usize, a: &Agreement, tol: f64, (kept, nodes): (usize, usize), landmarks: usize) -> String {
    let what = if kept == 0 {
        "refused: the scan outline does not run along it (a cropped or unmeasured border), no vector BCs".to_string()
    } else if kept < nodes {
        format!("matched in part: {kept} of {nodes} nodes get vector BCs, the rest stay free")
    } else {
        "matched whole".to_string()
    };
    format!(
        "FE perimeter {fe_index}: {:.0} % of its length runs within {tol:.2} mm of the scan outline (in the surface), {:.0} % of the scan outline's along it (pose {:.2} mm, {:.2}°); {what}{}",
        100.0 * a.fe_share,
        100.0 * a.scan_share,
        a.pose.0,
        a.pose.1,
        if landmarks > 0 { format!("; {landmarks} corners pinned to the scan's corners") } else { String::new() }
    )
}
