//! Spot welds: a stubby B31 between two shell nodes stands for a nugget, not for a point. Each
//! end is joined to its sheet's nodes under the section by arms of the weld's own section.

use crate::elements::v3;
use crate::prepare::ElemKind;
use std::collections::VecDeque;
use twinmorph_solver_api::BeamProfile;

/// How the B31 spot welds were joined, for the solve's summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SpotWelds {
    /// Welds whose ends reach more shell nodes than their own.
    pub spread: usize,
    /// Arms added, each from a weld end to a shell node of its footprint.
    pub arms: usize,
    /// Welds left as point joints: the mesh is coarser than the nugget.
    pub point: usize,
}

/// How the built-in solver joins the model's B31 spot welds; `None` when it cannot take the
/// model at all.
pub fn of_model(model: &twinmorph_solver_api::FeModel) -> Option<SpotWelds> {
    crate::prepare::prepare(model).ok().map(|p| p.spot_welds)
}

/// A beam element that may be a spot weld: its index in the element list and its section's
/// footprint.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Candidate {
    pub index: usize,
    pub footprint: Footprint,
}

/// The section's outer radius (its corners for RECT) and its largest width.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Footprint {
    pub radius: f64,
    pub width: f64,
}

impl Footprint {
    /// GENERAL sections have no shape, so no footprint.
    pub fn of(profile: &BeamProfile) -> Option<Footprint> {
        match *profile {
            BeamProfile::Rect { a, b } => Some(Footprint { radius: 0.5 * a.hypot(b), width: a.max(b) }),
            BeamProfile::Circ { r } => Some(Footprint { radius: r, width: 2.0 * r }),
            _ => None,
        }
    }
}

/// Adds the arms of every candidate that is a spot weld: both ends on shells, and no longer
/// than its section is wide.
pub(crate) fn spread(elements: &mut Vec<(i64, ElemKind)>, coords: &[[f64; 3]], candidates: &[Candidate]) -> SpotWelds {
    if candidates.is_empty() {
        return SpotWelds::default();
    }
    let shells = ShellStar::new(elements, coords.len());
    let mut out = SpotWelds::default();
    let mut arms = Vec::new();
    for c in candidates {
        let (id, ElemKind::Beam { nodes: [a, b], sec, .. }) = &elements[c.index] else { continue };
        let (a, b) = (*a as usize, *b as usize);
        let axis = v3(&coords[b]) - v3(&coords[a]);
        let len = axis.norm();
        let spot_weld = shells.has(a) && shells.has(b) && len > 0.0 && len <= c.footprint.width;
        if !spot_weld {
            continue;
        }
        let before = arms.len();
        for end in [a, b] {
            for m in shells.within(end, c.footprint.radius, coords) {
                let arm = v3(&coords[m]) - v3(&coords[end]);
                if arm.norm() <= 1e-9 * c.footprint.radius {
                    continue; // an unmerged twin of the end node
                }
                let along = arm.dot(&axis) / (arm.norm() * len);
                let orientation = (along.abs() < 0.99).then(|| (axis / len).into());
                arms.push((*id, ElemKind::Beam { nodes: [end as u32, m as u32], sec: *sec, orientation }));
            }
        }
        if arms.len() > before {
            out.spread += 1;
            out.arms += arms.len() - before;
        } else {
            out.point += 1;
        }
    }
    elements.extend(arms);
    out
}

/// Per node, the shell elements on it.
struct ShellStar {
    star: Vec<Vec<usize>>,
    nodes: Vec<Vec<u32>>,
}

impl ShellStar {
    fn new(elements: &[(i64, ElemKind)], n: usize) -> ShellStar {
        let mut star = vec![Vec::new(); n];
        let mut nodes = Vec::new();
        for (_, e) in elements {
            if matches!(e, ElemKind::Quad { .. } | ElemKind::Tri { .. }) {
                for &v in e.nodes() {
                    star[v as usize].push(nodes.len());
                }
                nodes.push(e.nodes().to_vec());
            }
        }
        ShellStar { star, nodes }
    }

    fn has(&self, v: usize) -> bool {
        !self.star[v].is_empty()
    }

    /// The nodes within `radius` of `from` that the shells connect to it inside that radius,
    /// without `from` itself: the other sheet of a weld is never reached.
    fn within(&self, from: usize, radius: f64, coords: &[[f64; 3]]) -> Vec<usize> {
        let mut seen = vec![from];
        let mut queue = VecDeque::from([from]);
        let mut found = Vec::new();
        while let Some(v) = queue.pop_front() {
            for &e in &self.star[v] {
                for &w in &self.nodes[e] {
                    let w = w as usize;
                    if seen.contains(&w) || (v3(&coords[w]) - v3(&coords[from])).norm() > radius * (1.0 + 1e-9) {
                        continue;
                    }
                    seen.push(w);
                    queue.push_back(w);
                    found.push(w);
                }
            }
        }
        found
    }
}

#[cfg(test)]
mod tests {
    use crate::meshgen::{append, grid, regular, GridSpec};
    use crate::prepare::{prepare, ElemKind};
    use twinmorph_solver_api::{BeamProfile, Element, ElementFamily, FeModel, Property};

    /// Two 4 × 4 mm sheets of 1 mm quads, 1 mm apart, joined at their centres by one B31.
    fn two_sheets(profile: BeamProfile, gap: f64) -> FeModel {
        let spec = GridSpec { nx: 4, ny: 4, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
        let mut m = grid(&spec, |u, v| [4.0 * u, 4.0 * v, 0.0], regular);
        let top = grid(&spec, |u, v| [4.0 * u, 4.0 * v, gap], regular);
        let off = append(&mut m, top, 100);
        m.properties.push(Property::Beam { profile, material: Some(0), orientation: Some([1.0, 0.0, 0.0]), elset: "W".into() });
        let centre = 2 * 5 + 2;
        m.elements.push(Element {
            id: 999,
            type_name: "B31".into(),
            family: ElementFamily::Beam2,
            nodes: vec![centre, centre + off],
            property: Some(1),
        });
        m
    }

    fn arms(m: &FeModel) -> Vec<[u32; 2]> {
        let prep = prepare(m).unwrap();
        let beams = prep.elements.iter().filter_map(|(_, e)| match e {
            ElemKind::Beam { nodes, .. } => Some(*nodes),
            _ => None,
        });
        beams.skip(1).collect()
    }

    #[test]
    fn each_end_reaches_its_own_sheet_under_the_section_only() {
        // corners of a 2 × 2 section reach 1.414 mm: the 8 nodes around each end, never the other sheet 1 mm off
        let m = two_sheets(BeamProfile::Rect { a: 2.0, b: 2.0 }, 1.0);
        let arms = arms(&m);
        assert_eq!(arms.len(), 16);
        let sheet = |n: u32| n >= 25;
        assert!(arms.iter().all(|[end, m]| sheet(*end) == sheet(*m)));
        assert_eq!(prepare(&m).unwrap().spot_welds, super::SpotWelds { spread: 1, arms: 16, point: 0 });
    }

    #[test]
    fn a_long_beam_or_a_coarse_mesh_stays_a_point_joint() {
        assert!(arms(&two_sheets(BeamProfile::Rect { a: 2.0, b: 2.0 }, 3.0)).is_empty());
        let m = two_sheets(BeamProfile::Circ { r: 0.9 }, 1.0);
        assert!(arms(&m).is_empty());
        assert_eq!(prepare(&m).unwrap().spot_welds.point, 1);
        let general = BeamProfile::General { area: 4.0, i11: 1.3, i12: 0.0, i22: 1.3, j: 2.2 };
        assert!(arms(&two_sheets(general, 1.0)).is_empty());
    }
}
