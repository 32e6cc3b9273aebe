//! The typed view of a deck, scope by scope as written (top level, `*Part`, `*Instance`,
//! `*Assembly`), with ids local to their scope. [`crate::flat`] turns it into global ids.

mod build;
mod couplings;
pub mod elements;
mod records;
pub mod steps;

pub use build::build_model;
pub use elements::{expected_nodes, is_typed};

use crate::transform::Transform;
use std::collections::BTreeMap;

/// Where something is defined: file index in [`crate::Deck::files`] and 0-based line index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Src {
    pub file: usize,
    pub line: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NodeDef {
    pub id: i64,
    pub xyz: [f64; 3],
    pub src: Src,
    /// Coordinate fields written (2 for `id, x, y`).
    pub coord_fields: usize,
    /// Made by `*NGEN`/`*NFILL` (`src` is that data line): no line of its own holds it.
    pub generated: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ElementDef {
    pub id: i64,
    /// Upper-cased type name.
    pub type_name: String,
    pub nodes: Vec<i64>,
    /// Nodes written as `INSTANCE.LABEL` (assembly-level elements): (position in `nodes`,
    /// upper-cased instance); `nodes` holds the instance's own label there.
    pub instance_nodes: Vec<(usize, String)>,
    pub src: Src,
}

/// One member of a set's data: an id or the name of another set.
#[derive(Debug, Clone, PartialEq)]
pub enum SetItem {
    Id(i64),
    Name(String),
    /// `INSTANCE.LABEL` at the assembly level: the upper-cased instance and its own label.
    InstanceId(String, i64),
}

#[derive(Debug, Clone, PartialEq)]
pub struct SetDef {
    /// Upper-cased name.
    pub name: String,
    /// `INSTANCE=` (assembly-level sets of instance ids), upper-cased.
    pub instance: Option<String>,
    pub items: Vec<SetItem>,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub enum SectionKind {
    Shell {
        thickness: Option<f64>,
        offset: f64,
        composite: bool,
    },
    Beam {
        section: String,
        dims: Vec<f64>,
        direction: Option<[f64; 3]>,
        general: bool,
        /// A `*BEAM GENERAL SECTION`'s own elastic constants (E, G), its third data line.
        elastic: Option<(f64, f64)>,
    },
    /// `*SPRING`: the coupled DOFs as written (none for `SPRINGA`) and the linear stiffness.
    Spring {
        dofs: Vec<u8>,
        stiffness: f64,
    },
    /// `*CONNECTOR SECTION`: its connection types (`BEAM`, `JOIN` …), upper-cased.
    Connector {
        types: Vec<String>,
    },
    /// `*SOLID SECTION`, `*MEMBRANE SECTION` …: the keyword name.
    Other(String),
}

#[derive(Debug, Clone, PartialEq)]
pub struct SectionDef {
    pub kind: SectionKind,
    /// Upper-cased elset name.
    pub elset: String,
    /// Material name as written.
    pub material: Option<String>,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MaterialDef {
    pub name: String,
    /// Isotropic `*ELASTIC` (first data line): E, ν.
    pub elastic: Option<(f64, f64)>,
    pub density: Option<f64>,
    /// Other behaviour keywords (`PLASTIC`, `ELASTIC,TYPE=LAMINA` …).
    pub other: Vec<String>,
    pub src: Src,
}

/// A node reference in constraints: an id, or `Instance.id` in an assembly.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeRef {
    pub instance: Option<String>,
    pub id: i64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct EquationDef {
    pub terms: Vec<(NodeRef, u8, f64)>,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MpcDef {
    /// Upper-cased MPC type (`BEAM`, `TIE`, `PLANE` …).
    pub kind: String,
    pub nodes: Vec<NodeRef>,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NormalDef {
    pub element: i64,
    pub node: i64,
    pub n: [f64; 3],
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceDef {
    pub name: String,
    /// `TYPE=NODE` surfaces list nodes/nsets, element surfaces elements/elsets with a face label.
    pub node_based: bool,
    /// (element/elset or node/nset, face label upper-cased or empty).
    pub items: Vec<(SetItem, String)>,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TieDef {
    pub name: String,
    /// (slave surface, master surface) names as written.
    pub pairs: Vec<(String, String)>,
    pub position_tolerance: Option<f64>,
    pub adjust: bool,
    /// `NO ROTATION`: the slaves' rotations stay free (Abaqus ties them by default).
    pub no_rotation: bool,
    pub src: Src,
}

/// How a [`CouplingDef`] ties its members to the reference node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CouplingKind {
    /// `*COUPLING` + `*KINEMATIC`: the members follow the reference node rigidly.
    Kinematic,
    /// `*COUPLING` + `*DISTRIBUTING`: the reference node follows the members' weighted mean.
    Distributing,
    /// `*RIGID BODY`: like kinematic, over an element or node set.
    RigidBody,
}

/// What a coupling or rigid body ties to its reference node.
#[derive(Debug, Clone, PartialEq)]
pub enum CouplingMembers {
    Surface(String),
    /// A node set; `pinned` members (`PIN NSET=`) follow in translation only.
    Nodes {
        nset: String,
        pinned: bool,
    },
    Elements(String),
    /// `ANALYTICAL SURFACE=`: no nodes.
    Analytical(String),
}

/// `*COUPLING` (with its `*KINEMATIC`/`*DISTRIBUTING` option) or `*RIGID BODY`.
#[derive(Debug, Clone, PartialEq)]
pub struct CouplingDef {
    pub kind: CouplingKind,
    pub name: String,
    /// `REF NODE=`: a node id or the name of a one-node set (`None`: ccx makes one).
    pub reference: Option<SetItem>,
    /// `ROT NODE=` of a CalculiX `*RIGID BODY`: its translations are the body's rotations.
    pub rotation_node: Option<SetItem>,
    pub members: Vec<CouplingMembers>,
    /// Coupled DOFs 1..=6 from the option's data lines (empty: all six).
    pub dofs: Vec<u8>,
    /// `*DISTRIBUTING, WEIGHTING METHOD=` other than `UNIFORM`, as written.
    pub weighting: Option<String>,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NodalThicknessDef {
    pub item: SetItem,
    pub thickness: f64,
    pub src: Src,
}

/// Everything defined in one scope, ids local to it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub nodes: Vec<NodeDef>,
    pub elements: Vec<ElementDef>,
    pub nsets: Vec<SetDef>,
    pub elsets: Vec<SetDef>,
    pub sections: Vec<SectionDef>,
    pub surfaces: Vec<SurfaceDef>,
    pub normals: Vec<NormalDef>,
    pub equations: Vec<EquationDef>,
    pub mpcs: Vec<MpcDef>,
    pub ties: Vec<TieDef>,
    pub couplings: Vec<CouplingDef>,
    pub nodal_thickness: Vec<NodalThicknessDef>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct PartDef {
    pub name: String,
    pub mesh: Mesh,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct InstanceDef {
    /// Upper-cased instance name (Abaqus names are case-insensitive).
    pub name: String,
    /// Upper-cased part name.
    pub part: String,
    pub transform: Transform,
    /// Nodes, elements and sets written inside the `*Instance` block itself.
    pub mesh: Mesh,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct StepDef {
    pub name: Option<String>,
    pub src: Src,
    /// Keywords inside the step, in order (upper-cased, blanks removed).
    pub keywords: Vec<String>,
    /// Where each of [`Self::keywords`] stands.
    pub keyword_sites: Vec<Src>,
    /// `NLGEOM=YES` on `*STEP`.
    pub nlgeom: bool,
    /// Its `*BOUNDARY`, `*CLOAD` and `*NODE PRINT` blocks, in order.
    pub items: Vec<steps::StepItem>,
}

/// The typed model as written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Model {
    /// Top-level and `*Assembly`-level definitions.
    pub top: Mesh,
    pub parts: Vec<PartDef>,
    pub instances: Vec<InstanceDef>,
    pub assembly: Option<String>,
    pub materials: Vec<MaterialDef>,
    pub steps: Vec<StepDef>,
    /// `*BOUNDARY`/`*CLOAD` of the model definition (before and between steps).
    pub initial: Vec<steps::StepItem>,
    /// `*TRANSFORM` blocks (model definition).
    pub transforms: Vec<steps::NodeTransform>,
    /// Every keyword (outside includes' `*INCLUDE` lines) by count.
    pub keyword_counts: BTreeMap<String, usize>,
    /// Keywords the typed view does not interpret, by count.
    pub unmodelled: BTreeMap<String, usize>,
    /// Element types without a known node count, by element count.
    pub unknown_element_types: BTreeMap<String, usize>,
    /// First `file:line` of each unmodelled model-definition keyword (outside steps).
    pub unmodelled_sites: BTreeMap<String, Src>,
    /// Non-fatal findings while building (redefined node or element labels …).
    pub warnings: Vec<crate::error::Warning>,
    /// Human name of every keyword (`SOLIDSECTION` → `SOLID SECTION`), as first written.
    pub keyword_names: BTreeMap<String, String>,
}

impl Model {
    pub fn part(&self, name: &str) -> Option<&PartDef> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// The human name of keyword `name` (upper-cased, blanks removed, as in
    /// [`Self::keyword_counts`], [`Self::unmodelled`] and [`SectionKind::Other`]): the name
    /// as first written, upper-cased with blank runs collapsed (`SOLID SECTION`); `name`
    /// itself for a keyword the deck does not have.
    pub fn keyword_name(&self, name: &str) -> String {
        self.keyword_names.get(name).cloned().unwrap_or_else(|| name.to_string())
    }
}
