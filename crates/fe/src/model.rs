//! The flattened FE model as plain arrays: what a solver needs to build stiffness, with dense
//! 0-based node indices and the deck ids kept alongside for writing decks and messages.

/// Element families the solvers distinguish. The deck type name is kept in [`Element::type_name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ElementFamily {
    /// 3-node shell: S3, S3R, STRI3.
    Shell3,
    /// 4-node shell: S4, S4R (and S4R5-like reduced variants).
    Shell4,
    /// 6-node (second-order) shell: S6, STRI65.
    Shell6,
    /// 8-node (second-order) shell: S8, S8R, S8R5.
    Shell8,
    /// 3- or 4-node membrane: M3D3, M3D4 (in-plane stiffness only).
    Membrane,
    /// 2-node beam: B31.
    Beam2,
    /// Linear spring: SPRING1 (node to ground), SPRING2 (DOF to DOF), SPRINGA (axial).
    Spring,
    /// Connector element (CONN3D2): its `*CONNECTOR SECTION` says what it ties.
    Connector,
    /// Rigid element (R3D3, R3D4, RB3D2): no stiffness; a `*RIGID BODY` moves its nodes.
    Rigid,
    /// Anything else; kept so that a solver can refuse it with a clear message.
    Other,
}

impl ElementFamily {
    /// Family of an Abaqus/CalculiX element type name (case-insensitive).
    pub fn of(type_name: &str) -> ElementFamily {
        match type_name.to_ascii_uppercase().as_str() {
            "S3" | "S3R" | "STRI3" => ElementFamily::Shell3,
            "S4" | "S4R" | "S4R5" => ElementFamily::Shell4,
            "S6" | "STRI65" => ElementFamily::Shell6,
            "S8" | "S8R" | "S8R5" => ElementFamily::Shell8,
            "M3D3" | "M3D4" | "M3D4R" => ElementFamily::Membrane,
            "B31" => ElementFamily::Beam2,
            "SPRING1" | "SPRING2" | "SPRINGA" => ElementFamily::Spring,
            "CONN3D2" => ElementFamily::Connector,
            "R3D3" | "R3D4" | "RB3D2" => ElementFamily::Rigid,
            _ => ElementFamily::Other,
        }
    }

    pub fn is_shell(self) -> bool {
        matches!(self, ElementFamily::Shell3 | ElementFamily::Shell4 | ElementFamily::Shell6 | ElementFamily::Shell8)
    }

    /// Corner nodes of a shell (its first 3 or 4 nodes; mid-side nodes follow).
    pub fn corners(self) -> usize {
        match self {
            ElementFamily::Shell3 | ElementFamily::Shell6 => 3,
            _ => 4,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    /// Deck element id.
    pub id: i64,
    /// Deck type name as written (upper-cased), e.g. `S4R`.
    pub type_name: String,
    pub family: ElementFamily,
    /// Dense node indices.
    pub nodes: Vec<u32>,
    /// Index into [`FeModel::properties`]; `None` when no section covers the element.
    pub property: Option<u32>,
}

impl Element {
    /// The facets of a shell over all its nodes: the element itself for S3/S4; a second-order
    /// shell split at its mid-side nodes (S6 into 4 triangles; S8 into 4 corner triangles and
    /// the quad of its mid-side nodes), all turned like the element. Empty for other elements.
    pub fn shell_faces(&self) -> Vec<Vec<u32>> {
        let n = &self.nodes;
        match (self.family, n.len()) {
            (ElementFamily::Shell3 | ElementFamily::Shell4, _) => vec![n.clone()],
            (ElementFamily::Shell6, 6) => {
                vec![vec![n[0], n[3], n[5]], vec![n[3], n[1], n[4]], vec![n[5], n[4], n[2]], vec![n[3], n[4], n[5]]]
            }
            (ElementFamily::Shell8, 8) => vec![
                vec![n[0], n[4], n[7]],
                vec![n[4], n[1], n[5]],
                vec![n[5], n[2], n[6]],
                vec![n[7], n[6], n[3]],
                vec![n[4], n[5], n[6], n[7]],
            ],
            _ => vec![],
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    /// Isotropic `*ELASTIC`: Young's modulus (model units, e.g. MPa with mm).
    pub young: Option<f64>,
    pub poisson: Option<f64>,
    /// Keywords under `*MATERIAL` other than `*ELASTIC`/`*DENSITY` (e.g. `*PLASTIC`): a linear
    /// solver may ignore them for the morph step but says so.
    pub other_behaviours: Vec<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum BeamProfile {
    /// `SECTION=RECT`: width (local 1), height (local 2).
    Rect { a: f64, b: f64 },
    /// `SECTION=CIRC`: radius.
    Circ { r: f64 },
    /// `SECTION=PIPE`: outer radius, wall thickness.
    Pipe { r: f64, t: f64 },
    /// `SECTION=GENERAL` (as `*BEAM GENERAL SECTION`): area, I11, I12, I22, J.
    General { area: f64, i11: f64, i12: f64, i22: f64, j: f64 },
    /// Other profiles, kept by name.
    Other(String),
}

#[derive(Debug, Clone, PartialEq)]
pub enum Property {
    Shell {
        thickness: f64,
        material: Option<u32>,
        /// `OFFSET` parameter as a fraction of the thickness (0 = mid-surface).
        offset: f64,
        /// Composite or otherwise not representable sections.
        opaque: bool,
        elset: String,
    },
    Beam {
        profile: BeamProfile,
        material: Option<u32>,
        /// Approximate local 1-direction (first data line after the dimensions).
        orientation: Option<[f64; 3]>,
        elset: String,
    },
    /// `*SPRING`: the DOFs it couples as written (none for SPRINGA) and its stiffness.
    Spring { dofs: Vec<u8>, stiffness: f64, elset: String },
    /// `*CONNECTOR SECTION`: its connection types (`BEAM`, `JOIN` …).
    Connector { types: Vec<String>, elset: String },
    /// A section type the solvers do not model (`*SOLID SECTION` on shells …).
    Other { keyword: String, elset: String },
}

/// One linear multi-point constraint Σ cᵢ·u(nodeᵢ, dofᵢ) = 0 (`*EQUATION`).
/// `dof` is 1..=6 as in the deck.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearConstraint {
    pub terms: Vec<(u32, u8, f64)>,
}

/// `*MPC` of a kind the built-in solver understands.
#[derive(Debug, Clone, PartialEq)]
pub enum Mpc {
    /// BEAM: rigid link between two nodes (second follows the first).
    Beam {
        nodes: [u32; 2],
    },
    /// PIN: the second node's translations equal the first's; rotations stay free.
    Pin {
        nodes: [u32; 2],
    },
    /// TIE: all DOFs of the listed nodes equal to the first.
    Tie {
        nodes: Vec<u32>,
    },
    Other {
        kind: String,
        nodes: Vec<u32>,
    },
}

/// How a [`Coupling`]'s members and its reference node move together.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CouplingKind {
    /// Members follow the reference node rigidly (`*KINEMATIC`, `*RIGID BODY`).
    Kinematic,
    /// The reference node follows the members' least-squares rigid motion (`*DISTRIBUTING`).
    Distributing,
}

/// `*COUPLING` or `*RIGID BODY` on dense node indices.
#[derive(Debug, Clone, PartialEq)]
pub struct Coupling {
    pub kind: CouplingKind,
    pub reference: u32,
    /// Members coupled in [`Self::dofs`].
    pub nodes: Vec<u32>,
    /// Members that follow in translation only (`PIN NSET`).
    pub pinned: Vec<u32>,
    /// Coupled DOFs 1..=6.
    pub dofs: Vec<u8>,
    /// A `*RIGID BODY` (rather than a `*COUPLING`).
    pub rigid_body: bool,
    /// The node whose translations carry the reference node's rotations (`ROT NODE`).
    pub rotation: Option<u32>,
    /// `file:line` of the keyword, for messages.
    pub location: String,
}

/// `*TIE` node-to-surface: slave nodes tied to master faces.
#[derive(Debug, Clone, PartialEq)]
pub struct Tie {
    pub name: String,
    pub slave_nodes: Vec<u32>,
    /// Master faces as dense node index lists (3 or 4 nodes).
    pub master_faces: Vec<Vec<u32>>,
    pub position_tolerance: Option<f64>,
    /// `ADJUST=YES` moves slaves onto the master; the morph step ignores it.
    pub adjust: bool,
    /// `NO ROTATION`: only translations are tied.
    pub no_rotation: bool,
}

/// Keywords in the model definition that change stiffness and are not part of the plain
/// arrays (contact, `*NODAL THICKNESS` on an unsupported element …). A solver that cannot
/// honour one refuses the model naming it.
#[derive(Debug, Clone, PartialEq)]
pub struct UnsupportedFeature {
    pub keyword: String,
    /// `file:line` of the first occurrence.
    pub location: String,
    /// Which solver to use instead, where ccx cannot run it either (None: ccx or Abaqus).
    pub instead: Option<String>,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct FeModel {
    /// Deck node ids, dense index → id.
    pub node_ids: Vec<i64>,
    /// Current coordinates, one per dense index.
    pub coords: Vec<[f64; 3]>,
    pub elements: Vec<Element>,
    pub properties: Vec<Property>,
    pub materials: Vec<Material>,
    pub equations: Vec<LinearConstraint>,
    pub mpcs: Vec<Mpc>,
    pub ties: Vec<Tie>,
    pub couplings: Vec<Coupling>,
    /// Per-node thickness from `*NODAL THICKNESS` (dense index → t), if present.
    pub nodal_thickness: Option<Vec<Option<f64>>>,
    pub unsupported: Vec<UnsupportedFeature>,
}

impl FeModel {
    /// Do two models agree in everything but their coordinates (the same mesh, sections,
    /// materials and constraints)? A solver that keeps a model across solves checks this.
    pub fn same_except_coords(&self, other: &FeModel) -> bool {
        let FeModel { node_ids, coords, elements, properties, materials, equations, mpcs, ties, couplings, nodal_thickness, unsupported } =
            self;
        coords.len() == other.coords.len()
            && *node_ids == other.node_ids
            && *elements == other.elements
            && *properties == other.properties
            && *materials == other.materials
            && *equations == other.equations
            && *mpcs == other.mpcs
            && *ties == other.ties
            && *couplings == other.couplings
            && *nodal_thickness == other.nodal_thickness
            && *unsupported == other.unsupported
    }

    /// Nodes whose translations a constraint makes follow other nodes (the first term of an
    /// `*EQUATION`, the second node of an `*MPC`, `*TIE` slaves, coupled members, a
    /// distributing coupling's reference, a rigid connector's second node): a solver cannot
    /// also prescribe them, so the morph gives them no BC of their own.
    pub fn follower_nodes(&self) -> Vec<bool> {
        let mut f = vec![false; self.coords.len()];
        let mut mark = |n: u32| {
            if let Some(v) = f.get_mut(n as usize) {
                *v = true;
            }
        };
        for eq in &self.equations {
            if let Some(&(n, d, _)) = eq.terms.iter().find(|t| t.2 != 0.0) {
                if d <= 3 {
                    mark(n);
                }
            }
        }
        for m in &self.mpcs {
            match m {
                Mpc::Beam { nodes } | Mpc::Pin { nodes } => mark(nodes[1]),
                Mpc::Tie { nodes } | Mpc::Other { nodes, .. } => nodes.iter().skip(1).for_each(|&n| mark(n)),
            }
        }
        self.ties.iter().flat_map(|t| &t.slave_nodes).for_each(|&n| mark(n));
        for c in &self.couplings {
            match c.kind {
                CouplingKind::Kinematic if c.dofs.iter().any(|&d| d <= 3) => c.nodes.iter().chain(&c.pinned).for_each(|&n| mark(n)),
                CouplingKind::Kinematic => {}
                CouplingKind::Distributing => mark(c.reference),
            }
        }
        for e in self.elements.iter().filter(|e| e.family == ElementFamily::Connector) {
            e.nodes.iter().skip(1).for_each(|&n| mark(n));
        }
        f
    }

    pub fn node_count(&self) -> usize {
        self.coords.len()
    }

    /// Dense index of a deck node id (linear scan is avoided: builds a map once per call site
    /// that needs many look-ups; this helper is for messages and tests).
    pub fn index_of(&self, id: i64) -> Option<u32> {
        self.node_ids.iter().position(|&n| n == id).map(|i| i as u32)
    }

    /// Which nodes some element uses (dense index → flag).
    pub fn nodes_in_elements(&self) -> Vec<bool> {
        let mut used = vec![false; self.coords.len()];
        for e in &self.elements {
            for &k in &e.nodes {
                if let Some(f) = used.get_mut(k as usize) {
                    *f = true;
                }
            }
        }
        used
    }

    /// Connected components of the node graph defined by elements, MPCs, equations and ties
    /// (dense node indices, sorted; nodes without any element form singleton components and
    /// are reported too).
    pub fn components(&self) -> Vec<Vec<u32>> {
        let n = self.coords.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        fn find(p: &mut [u32], mut i: u32) -> u32 {
            while p[i as usize] != i {
                p[i as usize] = p[p[i as usize] as usize];
                i = p[i as usize];
            }
            i
        }
        let union = |p: &mut Vec<u32>, a: u32, b: u32| {
            let (ra, rb) = (find(p, a), find(p, b));
            if ra != rb {
                p[ra as usize] = rb;
            }
        };
        let join_all = |p: &mut Vec<u32>, nodes: &[u32]| {
            for w in nodes.windows(2) {
                if (w[0] as usize) < n && (w[1] as usize) < n {
                    union(p, w[0], w[1]);
                }
            }
        };
        for e in &self.elements {
            join_all(&mut parent, &e.nodes);
        }
        for eq in &self.equations {
            let nodes: Vec<u32> = eq.terms.iter().map(|t| t.0).collect();
            join_all(&mut parent, &nodes);
        }
        for m in &self.mpcs {
            match m {
                Mpc::Beam { nodes } | Mpc::Pin { nodes } => join_all(&mut parent, nodes),
                Mpc::Tie { nodes } | Mpc::Other { nodes, .. } => join_all(&mut parent, nodes),
            }
        }
        for c in &self.couplings {
            for &m in c.nodes.iter().chain(&c.pinned) {
                join_all(&mut parent, &[c.reference, m]);
            }
        }
        for t in &self.ties {
            if let Some(&first_master) = t.master_faces.first().and_then(|f| f.first()) {
                for f in &t.master_faces {
                    join_all(&mut parent, f);
                    if let Some(&m) = f.first() {
                        join_all(&mut parent, &[first_master, m]);
                    }
                }
                for &s in &t.slave_nodes {
                    join_all(&mut parent, &[first_master, s]);
                }
            }
        }
        let mut by_root: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
        for i in 0..n as u32 {
            let r = find(&mut parent, i);
            by_root.entry(r).or_default().push(i);
        }
        let mut comps: Vec<Vec<u32>> = by_root.into_values().collect();
        comps.sort_by_key(|c| c[0]);
        comps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families() {
        assert_eq!(ElementFamily::of("s4r"), ElementFamily::Shell4);
        assert!(ElementFamily::of("S8R").is_shell() && ElementFamily::of("S6").corners() == 3);
        let s8 = Element { id: 1, type_name: "S8R".into(), family: ElementFamily::Shell8, nodes: (0..8).collect(), property: None };
        let faces = s8.shell_faces();
        assert_eq!(faces.len(), 5);
        // every node is on a facet, every edge of the element is split at its mid-side node
        assert!((0..8).all(|k| faces.iter().any(|f| f.contains(&k))));
        assert_eq!(faces[4], vec![4, 5, 6, 7]);
        assert_eq!(ElementFamily::of("STRI3"), ElementFamily::Shell3);
        assert_eq!(ElementFamily::of("C3D8"), ElementFamily::Other);
        assert!(ElementFamily::Shell3.is_shell());
        assert!(!ElementFamily::Beam2.is_shell());
    }

    #[test]
    fn components_join_through_elements_and_mpcs() {
        let el = |id, nodes: Vec<u32>| Element { id, type_name: "S3".into(), family: ElementFamily::Shell3, nodes, property: None };
        let m = FeModel {
            node_ids: (1..=7).collect(),
            coords: vec![[0.0; 3]; 7],
            elements: vec![el(1, vec![0, 1, 2]), el(2, vec![3, 4, 5])],
            mpcs: vec![],
            ..Default::default()
        };
        assert_eq!(m.components(), vec![vec![0, 1, 2], vec![3, 4, 5], vec![6]]);
        let m2 = FeModel { mpcs: vec![Mpc::Beam { nodes: [2, 3] }], ..m };
        assert_eq!(m2.components(), vec![vec![0, 1, 2, 3, 4, 5], vec![6]]);
    }
}
