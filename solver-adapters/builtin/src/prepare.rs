//! From the plain-array [`FeModel`] to the element list the assembler uses: families resolved to
//! formulations, sections and materials looked up, everything unmodelled refused up front.

use crate::elements::beam::BeamSection;
use crate::elements::spring::SpringLaw;
use crate::elements::ShellSection;
use crate::error::BuiltinError;
use crate::spot_welds::{self, Candidate, Footprint, SpotWelds};
use twinmorph_solver_api::{BeamProfile, Element, ElementFamily, FeModel, Material, Property};

#[derive(Debug, Clone, PartialEq)]
pub enum ElemKind {
    Quad { nodes: [u32; 4], sec: ShellSection },
    Tri { nodes: [u32; 3], sec: ShellSection },
    Beam { nodes: [u32; 2], sec: BeamSection, orientation: Option<[f64; 3]> },
    Spring { nodes: Vec<u32>, law: SpringLaw },
}

impl ElemKind {
    pub fn nodes(&self) -> &[u32] {
        match self {
            ElemKind::Quad { nodes, .. } => nodes,
            ElemKind::Tri { nodes, .. } => nodes,
            ElemKind::Beam { nodes, .. } => nodes,
            ElemKind::Spring { nodes, .. } => nodes,
        }
    }
}

/// Elements ready for assembly, in model order, with the deck id for messages.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    pub elements: Vec<(i64, ElemKind)>,
    /// Material keywords that were ignored for the linear step (reported once).
    pub ignored_behaviours: Vec<String>,
    /// The B31 spot welds spread over their nugget (their arms are in `elements`).
    pub spot_welds: SpotWelds,
}

fn elastic(m: &Material, el: &Element) -> Result<(f64, f64), BuiltinError> {
    match (m.young, m.poisson) {
        (Some(e), Some(nu)) if e > 0.0 && nu > -1.0 && nu < 0.5 => Ok((e, nu)),
        (Some(e), None) if e > 0.0 => Ok((e, 0.0)),
        _ => Err(BuiltinError::Element {
            id: el.id,
            type_name: el.type_name.clone(),
            message: format!("material {} has no valid isotropic *ELASTIC (E > 0, −1 < ν < 0.5)", m.name),
        }),
    }
}

pub fn prepare(model: &FeModel) -> Result<Prepared, BuiltinError> {
    if let Some(u) = model.unsupported.first() {
        let what = format!("{} (at {})", u.keyword, u.location);
        return Err(match &u.instead {
            Some(instead) => BuiltinError::UnsupportedElsewhere { what, instead: instead.clone() },
            None => BuiltinError::Unsupported { what },
        });
    }
    let n = model.coords.len();
    let mut out = Vec::with_capacity(model.elements.len());
    let mut ignored: Vec<String> = Vec::new();
    let mut welds = Vec::new();
    for el in &model.elements {
        let fail = |message: String| BuiltinError::Element { id: el.id, type_name: el.type_name.clone(), message };
        if let Some(&bad) = el.nodes.iter().find(|&&i| i as usize >= n) {
            return Err(fail(format!("node index {bad} out of range")));
        }
        let prop = match el.property.and_then(|p| model.properties.get(p as usize)) {
            Some(p) => p,
            None => return Err(fail("no section covers this element".into())),
        };
        let material = |mi: &Option<u32>| -> Result<&Material, BuiltinError> {
            mi.and_then(|i| model.materials.get(i as usize)).ok_or_else(|| fail("section has no material".into()))
        };
        let kind = match (el.family, prop) {
            (ElementFamily::Shell3 | ElementFamily::Shell4, Property::Shell { thickness, material: mi, offset, opaque, elset }) => {
                if *opaque {
                    return Err(BuiltinError::Unsupported { what: format!("the composite/opaque shell section on elset {elset}") });
                }
                let m = material(mi)?;
                for b in &m.other_behaviours {
                    if !ignored.contains(b) {
                        ignored.push(b.clone());
                    }
                }
                let (young, poisson) = elastic(m, el)?;
                let mut t = *thickness;
                if let Some(nt) = &model.nodal_thickness {
                    let vals: Option<Vec<f64>> = el.nodes.iter().map(|&i| nt.get(i as usize).copied().flatten()).collect();
                    if let Some(v) = vals {
                        t = v.iter().sum::<f64>() / v.len() as f64;
                    }
                }
                if !(t > 0.0) {
                    return Err(fail(format!("non-positive shell thickness {t}")));
                }
                let sec = ShellSection { young, poisson, thickness: t, offset: *offset };
                match (el.family, el.nodes.as_slice()) {
                    (ElementFamily::Shell4, &[a, b, c, d]) => ElemKind::Quad { nodes: [a, b, c, d], sec },
                    (ElementFamily::Shell3, &[a, b, c]) => ElemKind::Tri { nodes: [a, b, c], sec },
                    _ => return Err(fail(format!("{} nodes given", el.nodes.len()))),
                }
            }
            (ElementFamily::Beam2, Property::Beam { profile, material: mi, orientation, .. }) => {
                let m = material(mi)?;
                let (young, poisson) = elastic(m, el)?;
                let sec = match profile {
                    BeamProfile::Rect { a, b } => BeamSection::rect(young, poisson, *a, *b),
                    BeamProfile::Circ { r } => BeamSection::circ(young, poisson, *r),
                    BeamProfile::Pipe { r, t } => BeamSection::pipe(young, poisson, *r, *t),
                    BeamProfile::General { area, i11, i12, i22, j } => {
                        BeamSection { young, poisson, area: *area, i11: *i11, i22: *i22, i12: *i12, j: *j, shear_factor: 0.0 }
                    }
                    BeamProfile::Other(name) => {
                        return Err(BuiltinError::Unsupported { what: format!("beam section {name} on element {}", el.id) })
                    }
                };
                if let Some(footprint) = Footprint::of(profile) {
                    welds.push(Candidate { index: out.len(), footprint });
                }
                match el.nodes.as_slice() {
                    &[a, b] => ElemKind::Beam { nodes: [a, b], sec, orientation: *orientation },
                    _ => return Err(fail(format!("{} nodes given", el.nodes.len()))),
                }
            }
            (ElementFamily::Spring, Property::Spring { dofs, stiffness, .. }) => spring(el, dofs, *stiffness)?,
            // connectors are constraints, rigid elements move with their rigid body
            (ElementFamily::Connector | ElementFamily::Rigid, _) => continue,
            (ElementFamily::Shell3 | ElementFamily::Shell4 | ElementFamily::Beam2 | ElementFamily::Spring, other) => {
                let kw = match other {
                    Property::Other { keyword, .. } => keyword.clone(),
                    _ => "a mismatched section".into(),
                };
                return Err(BuiltinError::Unsupported { what: format!("element {} ({}) with {kw}", el.id, el.type_name) });
            }
            (ElementFamily::Shell6 | ElementFamily::Shell8, _) => {
                let what = format!("the second-order shell {} (element {}): it has first-order shells only", el.type_name, el.id);
                return Err(BuiltinError::Unsupported { what });
            }
            (ElementFamily::Membrane | ElementFamily::Other, _) => {
                return Err(BuiltinError::Unsupported { what: format!("element type {} (element {})", el.type_name, el.id) })
            }
        };
        out.push((el.id, kind));
    }
    let spot_welds = spot_welds::spread(&mut out, &model.coords, &welds);
    Ok(Prepared { elements: out, ignored_behaviours: ignored, spot_welds })
}

/// A spring element: SPRINGA takes no DOFs, SPRING1 one, SPRING2 two (1..=6 in the deck).
fn spring(el: &Element, dofs: &[u8], k: f64) -> Result<ElemKind, BuiltinError> {
    let fail = |message: String| BuiltinError::Element { id: el.id, type_name: el.type_name.clone(), message };
    if !k.is_finite() {
        return Err(fail(format!("spring stiffness {k} is not finite")));
    }
    let d = |i: usize| dofs.get(i).map(|d| d - 1).filter(|d| *d < 6);
    let law = match (el.type_name.as_str(), el.nodes.len()) {
        ("SPRINGA", 2) => SpringLaw::Axial { k },
        ("SPRING2", 2) => {
            SpringLaw::Dofs { a: d(0).ok_or_else(|| fail("*SPRING names no DOFs".into()))?, b: d(1).or(d(0)).unwrap_or(0), k }
        }
        ("SPRING1", 1) => SpringLaw::Ground { a: d(0).ok_or_else(|| fail("*SPRING names no DOF".into()))?, k },
        (_, n) => return Err(fail(format!("{n} nodes given"))),
    };
    Ok(ElemKind::Spring { nodes: el.nodes.clone(), law })
}
