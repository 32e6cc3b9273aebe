//! One iteration's boundary conditions from the scan matches (Algorithm 1 lines 16–23):
//! angle filter, scalar product, weight, search distance, rows, classes (a)–(c), coarsening.
//! Pure: plain arrays in, a load case and a per-node "why" out.

use crate::params::{Coarsening, StageValues};
use twinmorph_fe::{LoadCase, Prescribed};
use twinmorph_geom::vec::{dot, sub};

/// The closest point on the scan for one FE node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanMatch {
    pub point: [f64; 3],
    /// Unit scan normal at the closest point (orientation arbitrary).
    pub normal: [f64; 3],
    pub distance: f64,
    /// The closest point lies on a boundary edge/vertex of the scan.
    pub on_boundary: bool,
}

/// Why a node did or did not get a boundary condition (reported per node in the VTU).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeRole {
    NotMeasured,
    PerimeterVector,
    /// Outside the scan's coverage (no match, or the match is on the scan's outline).
    Uncovered,
    FilteredSearchDistance,
    FilteredAngle,
    FilteredRows,
    /// A class member not picked by the every-n-th coarsening.
    Coarsened,
    NormalClassA,
    NormalClassB,
    NormalClassC,
    /// The nominal state (iteration 0): covered and measured, no boundary condition yet.
    Unassigned,
    /// On a sharp fold that the scan has too: moved onto the scan's fold, both sides' planes.
    FoldVector,
    /// Uncovered, held to the offset that the fitted fill predicts ([`crate::fill`]).
    Filled,
}

impl NodeRole {
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// Per-node geometry of the current FE mesh that the filters need.
#[derive(Debug, Clone, Copy)]
pub struct NodeGeometry<'a> {
    pub coords: &'a [[f64; 3]],
    /// Unit node normals.
    pub normals: &'a [[f64; 3]],
    /// Max edge length of the elements around each node (the "local mesh resolution").
    pub max_edge: &'a [f64],
    /// Mean edge length around each node (spacing of the even coarsening).
    pub mean_edge: &'a [f64],
}

/// Inputs that stay fixed within an iteration.
#[derive(Debug, Clone, Copy)]
pub struct BoundaryInputs<'a> {
    pub geometry: NodeGeometry<'a>,
    pub matches: &'a [Option<ScanMatch>],
    /// The scan's fold point of the nodes on sharp folds ([`crate::problem::Matches::folds`]).
    pub folds: &'a [Option<[f64; 3]>],
    /// Node faces the scan (belongs to a measured set).
    pub measured: &'a [bool],
    /// Nodes in the removed rows (near perimeters and the coverage outline).
    pub blocked: &'a [bool],
    /// Perimeter vector BCs (already weighted), at most one per node.
    pub perimeter: &'a [(u32, [f64; 3])],
    /// Median element edge length (resolves the weight function's `scale: null`).
    pub element_size: f64,
    /// The distance b of each node's normal BC in the last two iterations, newest first (0
    /// where it had none); empty before the second iteration.
    pub previous: &'a [[f64; 2]],
    /// Largest value (mm) a class (c) normal BC may take: set once far moves have made the
    /// fit worse, so far nodes come in by steps instead of not at all.
    pub far_step: Option<f64>,
    /// The two-sided fit's move along the scan per node (empty, or `None`, where none): added
    /// to the node's normal BC, which becomes a vector (a zero move holds it in place).
    pub tangential: &'a [Option<[f64; 3]>],
    /// The fitted fill's normal BC value per uncovered node (empty, or `None`, where none).
    pub fill: &'a [Option<f64>],
}

/// A node whose distance changed sign at each of its last two normal BCs, keeping more than
/// this share of it, oscillates about the scan (a two-cycle of a noisy patch on a flank) …
pub const OSCILLATION_SHARE: f64 = 0.5;
/// … when the distance exceeds this (mm): converged nodes may flip about the scan …
pub const OSCILLATION_MIN: f64 = 0.01;
/// … and its value is multiplied by this.
pub const OSCILLATION_DAMPING: f64 = 0.5;

fn oscillates(previous: &[[f64; 2]], i: usize, b: f64) -> bool {
    let Some(&[p, pp]) = previous.get(i) else { return false };
    b * p < 0.0 && p * pp < 0.0 && b.abs() > OSCILLATION_SHARE * p.abs() && b.abs() > OSCILLATION_MIN
}

/// How far past the scan's outline (in local element sizes) a node still counts as covered,
/// held to the scan's plane there. At 2 % the row just past a crop was left to the FE fill,
/// which bent it away; at half an element the plane tilted with a bead's end (README, issue 12).
pub const OUTLINE_REACH: f64 = 0.1;

/// How far a point lies beside the outline at its match, within the plane there (0 when the
/// match is not on the outline).
pub fn outline_offset(m: &ScanMatch, x: [f64; 3]) -> f64 {
    if !m.on_boundary {
        return 0.0;
    }
    let d = sub(m.point, x);
    let dn = dot(d, m.normal);
    (dot(d, d) - dn * dn).max(0.0).sqrt()
}

/// Is a match outside the scan's coverage? Its closest point is on the scan outline and the
/// node is off to the side of it by more than [`OUTLINE_REACH`] of the local element size: the
/// scan does not reach that node (cropped border, unmeasured spot, or a perimeter node that
/// has not been moved onto the scan's outline).
pub fn is_uncovered(m: &ScanMatch, x: [f64; 3], h: f64) -> bool {
    outline_offset(m, x) > OUTLINE_REACH * h
}

/// The outcome of [`build`]: the load case plus the role of every node.
#[derive(Debug, Clone, Default)]
pub struct Boundary {
    pub load: LoadCase,
    pub roles: Vec<NodeRole>,
    /// Weighted prescribed normal value per node (0 where none).
    pub values: Vec<f64>,
    /// The distance b of each normal BC (0 where none): the next iterations' `previous`.
    pub distances: Vec<f64>,
    /// Normal BCs damped because their node oscillates about the scan.
    pub oscillating: usize,
    /// Normal BCs that carry a tangential step of the two-sided fit, and the largest step (mm).
    pub sliding: usize,
    pub max_slide: f64,
}

/// Build the load case of one iteration.
pub fn build(inp: &BoundaryInputs<'_>, stage: &StageValues) -> Boundary {
    let n = inp.geometry.coords.len();
    let mut roles = vec![NodeRole::NotMeasured; n];
    let mut values = vec![0.0; n];
    let mut distances = vec![0.0; n];
    let mut oscillating = 0;
    let (mut sliding, mut max_slide) = (0, 0.0f64);
    let mut load = LoadCase::default();
    let mut has_vector = vec![false; n];
    for &(i, v) in inp.perimeter {
        has_vector[i as usize] = true;
        roles[i as usize] = NodeRole::PerimeterVector;
        load.prescribed.push((i, Prescribed::Vector(v)));
    }
    let cos_max = stage.normal_angle.to_radians().cos();
    // (node, b, class 0/1/2)
    let mut candidates: [Vec<(u32, f64)>; 3] = Default::default();
    let a_up = stage.class_a.upper.unwrap_or(0.0);
    let b_up = stage.class_b.upper.unwrap_or(f64::INFINITY);
    for i in 0..n {
        if has_vector[i] || !inp.measured[i] {
            continue;
        }
        let filtered = filtered_distance(inp, stage, i, cos_max);
        // a fold is no perimeter: its nodes next to one keep their fold move
        let fold = match filtered {
            Ok(_) | Err(NodeRole::FilteredRows) => fold_move(inp, i),
            Err(_) => None,
        };
        if let Some(u) = fold {
            let f = stage.weight.weight(twinmorph_geom::vec::norm(u), inp.element_size);
            roles[i] = NodeRole::FoldVector;
            load.prescribed.push((i as u32, Prescribed::Vector(u.map(|c| c * f))));
            continue;
        }
        if let (Err(NodeRole::Uncovered), Some(value)) = (filtered, inp.fill.get(i).copied().flatten()) {
            roles[i] = NodeRole::Filled;
            values[i] = value;
            load.prescribed.push((i as u32, Prescribed::Normal { normal: inp.geometry.normals[i], value }));
            continue;
        }
        let b = match filtered {
            Ok(b) => b,
            Err(role) => {
                roles[i] = role;
                continue;
            }
        };
        let class = if b.abs() <= a_up {
            0
        } else if b.abs() <= b_up {
            1
        } else {
            2
        };
        candidates[class].push((i as u32, b));
    }
    let classes = [stage.class_a, stage.class_b, stage.class_c];
    let role_of = [NodeRole::NormalClassA, NodeRole::NormalClassB, NodeRole::NormalClassC];
    for (c, list) in candidates.iter().enumerate() {
        let picked = coarsen(list, classes[c].n, stage.coarsening, &inp.geometry);
        for (k, &(i, b)) in list.iter().enumerate() {
            if !picked[k] {
                roles[i as usize] = NodeRole::Coarsened;
                continue;
            }
            let mut value = if c == 0 && stage.hold_class_a { 0.0 } else { stage.weight.weight(b, inp.element_size) * b };
            if let (2, Some(cap)) = (c, inp.far_step) {
                value = value.clamp(-cap, cap);
            }
            if oscillates(inp.previous, i as usize, b) {
                value *= OSCILLATION_DAMPING;
                oscillating += 1;
            }
            roles[i as usize] = role_of[c];
            values[i as usize] = value;
            distances[i as usize] = b;
            let normal = inp.geometry.normals[i as usize];
            match inp.tangential.get(i as usize).copied().flatten() {
                Some(t) => {
                    sliding += usize::from(t != [0.0; 3]);
                    max_slide = max_slide.max(twinmorph_geom::vec::norm(t));
                    load.prescribed.push((i, Prescribed::Vector(std::array::from_fn(|k| normal[k] * value + t[k]))));
                }
                None => load.prescribed.push((i, Prescribed::Normal { normal, value })),
            }
        }
    }
    load.prescribed.sort_by_key(|p| p.0);
    Boundary { load, roles, values, distances, oscillating, sliding, max_slide }
}

/// The matched normal distance b of measured node `i` through the filters (search distance,
/// coverage, normal angle, removed rows), or the role of the filter that drops it.
fn filtered_distance(inp: &BoundaryInputs<'_>, stage: &StageValues, i: usize, cos_max: f64) -> Result<f64, NodeRole> {
    let x = inp.geometry.coords[i];
    let nrm = inp.geometry.normals[i];
    let h = inp.geometry.max_edge[i];
    let m = inp.matches[i].ok_or(NodeRole::Uncovered)?;
    if m.distance > stage.search_distance {
        return Err(NodeRole::FilteredSearchDistance);
    }
    if is_uncovered(&m, x, inp.geometry.mean_edge[i]) {
        return Err(NodeRole::Uncovered);
    }
    let d = sub(m.point, x);
    let dn = dot(d, nrm);
    let b = if m.distance < h && !m.on_boundary {
        // High-curvature edge case (§3.3): below the local mesh resolution the scalar
        // product (and with it the normal comparison) is skipped. Not at the scan's outline:
        // there the distance has a lateral part that a normal move cannot take up, and moving
        // by all of it overshoots to the other side and back.
        dn.signum() * m.distance
    } else {
        // Lines, not vectors: the scan's triangle orientation is arbitrary.
        let cos = dot(nrm, m.normal);
        if cos.abs() < cos_max {
            return Err(NodeRole::FilteredAngle);
        }
        if m.on_boundary {
            // past the outline: along the node normal onto the scan's plane, so that the
            // lateral offset does not leak into the value where the normals differ
            dot(d, m.normal) / cos
        } else {
            dn
        }
    };
    if inp.blocked[i] {
        return Err(NodeRole::FilteredRows);
    }
    Ok(b)
}

/// The move of a node on a sharp FE fold onto the scan's fold, where the scan has one.
fn fold_move(inp: &BoundaryInputs<'_>, i: usize) -> Option<[f64; 3]> {
    Some(sub(inp.folds.get(i).copied().flatten()?, inp.geometry.coords[i]))
}

/// Every n-th member of a class: literally in list (node) order, or spatially even.
fn coarsen(list: &[(u32, f64)], n: usize, how: Coarsening, g: &NodeGeometry<'_>) -> Vec<bool> {
    if n <= 1 {
        return vec![true; list.len()];
    }
    match how {
        Coarsening::Literal => (0..list.len()).map(|k| k % n == 0).collect(),
        Coarsening::Even => {
            let factor = 0.95 * (n as f64).sqrt();
            let max_sp = list.iter().map(|&(i, _)| g.mean_edge[i as usize] * factor).fold(0.0, f64::max);
            if max_sp <= 0.0 {
                return vec![true; list.len()];
            }
            let mut order: Vec<usize> = (0..list.len()).collect();
            order.sort_by(|&a, &b| list[b].1.abs().total_cmp(&list[a].1.abs()).then(a.cmp(&b)));
            let cell = |p: [f64; 3]| [(p[0] / max_sp).floor() as i64, (p[1] / max_sp).floor() as i64, (p[2] / max_sp).floor() as i64];
            let mut grid: std::collections::HashMap<[i64; 3], Vec<u32>> = Default::default();
            let mut picked = vec![false; list.len()];
            for k in order {
                let i = list[k].0 as usize;
                let p = g.coords[i];
                let sp = g.mean_edge[i] * factor;
                let c = cell(p);
                let mut free = true;
                'search: for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            if let Some(v) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                                for &j in v {
                                    let q = g.coords[j as usize];
                                    let d = sub(p, q);
                                    if dot(d, d) < sp * sp {
                                        free = false;
                                        break 'search;
                                    }
                                }
                            }
                        }
                    }
                }
                if free {
                    picked[k] = true;
                    grid.entry(c).or_default().push(i as u32);
                }
            }
            picked
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::MorphParams;

    /// A flat 11×11 grid (h = 1) at z = 0, scan plane at z = dz.
    fn plate(dz: f64) -> (Vec<[f64; 3]>, Vec<Option<ScanMatch>>) {
        let mut c = vec![];
        for j in 0..11 {
            for i in 0..11 {
                c.push([i as f64, j as f64, 0.0]);
            }
        }
        let m = c
            .iter()
            .map(|p| Some(ScanMatch { point: [p[0], p[1], dz], normal: [0.0, 0.0, -1.0], distance: dz.abs(), on_boundary: false }))
            .collect();
        (c, m)
    }

    fn run(dz: f64, edit: impl Fn(&mut StageValues)) -> Boundary {
        let (c, m) = plate(dz);
        build_on(&c, &m, &[(0, [0.1, 0.0, 0.0])], edit)
    }

    /// The load case of the plate `c` with matches `m` and perimeter vectors `perimeter`.
    fn build_on(c: &[[f64; 3]], m: &[Option<ScanMatch>], perimeter: &[(u32, [f64; 3])], edit: impl Fn(&mut StageValues)) -> Boundary {
        build_sliding(c, m, perimeter, &[], &[], edit)
    }

    fn build_sliding(
        c: &[[f64; 3]],
        m: &[Option<ScanMatch>],
        perimeter: &[(u32, [f64; 3])],
        tangential: &[Option<[f64; 3]>],
        fill: &[Option<f64>],
        edit: impl Fn(&mut StageValues),
    ) -> Boundary {
        let n = c.len();
        let normals = vec![[0.0, 0.0, 1.0]; n];
        let h = vec![1.0; n];
        let inp = BoundaryInputs {
            geometry: NodeGeometry { coords: c, normals: &normals, max_edge: &h, mean_edge: &h },
            matches: m,
            folds: &vec![None; n],
            measured: &vec![true; n],
            blocked: &vec![false; n],
            perimeter,
            element_size: 1.0,
            previous: &[],
            tangential,
            fill,
            far_step: None,
        };
        let mut st = MorphParams::default().initial;
        edit(&mut st);
        build(&inp, &st)
    }

    #[test]
    fn a_sliding_node_takes_its_normal_value_and_its_move_as_one_vector_and_a_held_one_no_move() {
        let (c, m) = plate(0.02);
        let mut tangential = vec![None; c.len()];
        tangential[60] = Some([0.1, -0.05, 0.0]);
        tangential[61] = Some([0.0; 3]);
        let b = build_sliding(&c, &m, &[], &tangential, &[], |s| s.class_a.n = 1);
        let of = |i: u32| b.load.prescribed.iter().find(|p| p.0 == i).map(|p| p.1);
        let value = b.values[60];
        assert!(value > 0.0);
        assert_eq!(of(60), Some(Prescribed::Vector([0.1, -0.05, value])));
        assert_eq!(of(61), Some(Prescribed::Vector([0.0, 0.0, b.values[61]])));
        assert!(matches!(of(62), Some(Prescribed::Normal { .. })));
        assert_eq!((b.sliding, b.max_slide), (1, 0.1f64.hypot(0.05)));
    }

    #[test]
    fn an_uncovered_node_with_a_fill_value_is_held_to_it_and_one_without_stays_free() {
        let (c, mut m) = plate(0.02);
        m[5] = None;
        m[6] = None;
        let mut fill = vec![None; c.len()];
        fill[5] = Some(0.3);
        let b = build_sliding(&c, &m, &[], &[], &fill, |_| {});
        let of = |i: u32| b.load.prescribed.iter().find(|p| p.0 == i).map(|p| p.1);
        assert_eq!(b.roles[5], NodeRole::Filled);
        assert_eq!(of(5), Some(Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: 0.3 }));
        assert_eq!((b.roles[6], of(6)), (NodeRole::Uncovered, None));
    }

    #[test]
    fn a_node_that_flipped_about_the_scan_twice_gets_half_its_value() {
        let (c, m) = plate(0.5);
        let n = c.len();
        let normals = vec![[0.0, 0.0, 1.0]; n];
        let h = vec![1.0; n];
        // now +0.5 everywhere. Node 1 went +0.6, -0.55: a two-cycle. Node 2 flipped once, and
        // node 3 flipped twice but shrinks fast.
        let mut previous = vec![[0.0; 2]; n];
        previous[1] = [-0.55, 0.6];
        previous[2] = [-0.55, -0.6];
        previous[3] = [-1.2, 1.0];
        let (measured, blocked, folds) = (vec![true; n], vec![false; n], vec![None; n]);
        let inp = BoundaryInputs {
            geometry: NodeGeometry { coords: &c, normals: &normals, max_edge: &h, mean_edge: &h },
            matches: &m,
            folds: &folds,
            measured: &measured,
            blocked: &blocked,
            perimeter: &[],
            element_size: 1.0,
            previous: &previous,
            tangential: &[],
            fill: &[],
            far_step: None,
        };
        let mut st = MorphParams::default().initial;
        st.class_b.n = 1;
        let b = build(&inp, &st);
        let w = 0.5 + 0.5 / (1.0 + (0.5 / crate::params::MIN_WEIGHT_SCALE).powi(2));
        assert_eq!(b.oscillating, 1);
        assert!((b.values[1] - OSCILLATION_DAMPING * w * 0.5).abs() < 1e-12, "{}", b.values[1]);
        for i in [0, 2, 3] {
            assert!((b.values[i] - w * 0.5).abs() < 1e-12, "node {i}: {}", b.values[i]);
        }
        assert!(b.distances.iter().all(|&d| d == 0.5));
    }

    #[test]
    fn normal_values_are_weighted_scalar_products() {
        let b = run(0.5, |s| s.class_b.n = 1);
        assert_eq!(b.roles[0], NodeRole::PerimeterVector);
        let w = 0.5 + 0.5 / (1.0 + (0.5 / crate::params::MIN_WEIGHT_SCALE).powi(2));
        for &(i, p) in &b.load.prescribed[1..] {
            let Prescribed::Normal { value, normal } = p else { panic!("node {i}") };
            assert_eq!(normal, [0.0, 0.0, 1.0]);
            assert!((value - w * 0.5).abs() < 1e-12, "{value}");
        }
        assert_eq!(b.load.prescribed.len(), 121);
    }

    #[test]
    fn angle_filter_compares_lines_and_search_distance_thresholds() {
        // distance 3 > h = 1: the angle filter applies; the scan normal points down (-z),
        // which is the same line as +z, so nothing is filtered.
        let b = run(3.0, |s| s.class_c.n = 1);
        assert!(b.roles[1..].iter().all(|r| *r == NodeRole::NormalClassC));
        let b = run(12.0, |_| {});
        assert!(b.roles[1..].iter().all(|r| *r == NodeRole::FilteredSearchDistance));
    }

    #[test]
    fn literal_and_even_coarsening_keep_about_one_in_n() {
        let lit = run(0.5, |s| s.coarsening = Coarsening::Literal);
        let even = run(0.5, |s| s.coarsening = Coarsening::Even);
        let count = |b: &Boundary| b.roles.iter().filter(|r| **r == NodeRole::NormalClassB).count();
        assert_eq!(count(&lit), 60); // 120 candidates, every 2nd
        let e = count(&even);
        assert!((40..=70).contains(&e), "even picked {e}");
    }

    #[test]
    fn a_match_on_the_scan_outline_moves_by_its_normal_part_only() {
        // node 60 at the rim of a hole: its closest point lies 0.015 beside it (within the
        // outline reach) and 0.02 above; the normal BC takes up the 0.02 alone
        let (c, mut m) = plate(0.0);
        m[60] = Some(ScanMatch { point: [5.015, 5.0, 0.02], normal: [0.0, 0.0, 1.0], distance: 0.025, on_boundary: true });
        let edit = |st: &mut StageValues| {
            st.class_a = crate::params::ClassParams { upper: Some(0.05), n: 1 };
            st.hold_class_a = false;
        };
        let b = build_on(&c, &m, &[], edit);
        let w = MorphParams::default().initial.weight.weight(0.02, 1.0);
        assert!((b.values[60] - w * 0.02).abs() < 1e-12, "{}", b.values[60]);
    }

    #[test]
    fn past_the_outline_a_node_goes_onto_the_scans_plane_within_the_reach_only() {
        let edit = |st: &mut StageValues| {
            st.class_a = crate::params::ClassParams { upper: Some(0.2), n: 1 };
            st.hold_class_a = false;
        };
        // the plane at the outline tilts by 20°: the node moves along its own normal onto it,
        // not by its offset's normal component (0.02), which the lateral offset would skew
        let (c, mut m) = plate(0.0);
        let (s20, c20) = (20f64.to_radians().sin(), 20f64.to_radians().cos());
        m[60] = Some(ScanMatch { point: [5.08, 5.0, 0.02], normal: [s20, 0.0, c20], distance: 0.082, on_boundary: true });
        let b = build_on(&c, &m, &[], edit);
        let onto_plane = (0.08 * s20 + 0.02 * c20) / c20;
        let w = MorphParams::default().initial.weight.weight(onto_plane, 1.0);
        assert_eq!(b.roles[60], NodeRole::NormalClassA);
        assert!((b.values[60] - w * onto_plane).abs() < 1e-12, "{} vs {}", b.values[60], w * onto_plane);
        // beyond a tenth of an element the scan does not reach it
        m[60] = Some(ScanMatch { point: [5.15, 5.0, 0.02], normal: [0.0, 0.0, 1.0], distance: 0.151, on_boundary: true });
        assert_eq!(build_on(&c, &m, &[], edit).roles[60], NodeRole::Uncovered);
    }

    #[test]
    fn class_a_held_at_zero_only_when_asked() {
        let held = run(0.01, |s| s.hold_class_a = true);
        assert!(held.values.iter().all(|v| *v == 0.0));
        let free = run(0.01, |s| s.hold_class_a = false);
        assert!(free.values.iter().any(|v| *v > 0.009));
    }
}
