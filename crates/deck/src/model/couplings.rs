//! `*COUPLING` with `*KINEMATIC`/`*DISTRIBUTING`, `*RIGID BODY`, `*SPRING` and
//! `*CONNECTOR SECTION`: what ties nodes together beyond elements, as written.

use super::records::{err, int, real, Rec};
use super::{CouplingDef, CouplingKind, CouplingMembers, SectionDef, SectionKind, SetItem, Src};
use crate::error::{DeckError, ErrorKind};
use crate::lex;
use crate::syntax::Keyword;
use crate::Deck;

fn set_item(v: &str) -> SetItem {
    match lex::parse_int(v.trim()) {
        Ok(i) => SetItem::Id(i),
        Err(_) => SetItem::Name(lex::squeeze(v).to_ascii_uppercase()),
    }
}

fn upper(kw: &Keyword, p: &str) -> Option<String> {
    kw.value(p).map(|v| lex::squeeze(v).to_ascii_uppercase())
}

/// `*COUPLING`: its kind comes from the option keyword that follows ([`coupling_dofs`]).
pub fn coupling(kw: &Keyword, src: Src) -> CouplingDef {
    CouplingDef {
        kind: CouplingKind::Kinematic,
        name: kw.value("CONSTRAINTNAME").unwrap_or("").to_string(),
        reference: kw.value("REFNODE").map(set_item),
        rotation_node: None,
        members: upper(kw, "SURFACE").map(CouplingMembers::Surface).into_iter().collect(),
        dofs: vec![],
        weighting: None,
        src,
    }
}

/// `*RIGID BODY` (Abaqus `ELSET`/`TIE NSET`/`PIN NSET`/`ANALYTICAL SURFACE`, ccx `NSET`/`ELSET`).
pub fn rigid_body(kw: &Keyword, src: Src) -> CouplingDef {
    let mut members = Vec::new();
    for (p, pinned) in [("NSET", false), ("TIENSET", false), ("PINNSET", true)] {
        if let Some(nset) = upper(kw, p) {
            members.push(CouplingMembers::Nodes { nset, pinned });
        }
    }
    if let Some(e) = upper(kw, "ELSET") {
        members.push(CouplingMembers::Elements(e));
    }
    if let Some(a) = upper(kw, "ANALYTICALSURFACE") {
        members.push(CouplingMembers::Analytical(a));
    }
    CouplingDef {
        kind: CouplingKind::RigidBody,
        name: String::new(),
        reference: kw.value("REFNODE").map(set_item),
        rotation_node: kw.value("ROTNODE").map(set_item),
        members,
        dofs: vec![],
        weighting: None,
        src,
    }
}

/// The DOF ranges of a `*KINEMATIC`/`*DISTRIBUTING` block (`first[, last]` per line).
pub fn coupling_dofs(deck: &Deck, recs: &[Rec<'_>]) -> Result<Vec<u8>, DeckError> {
    let mut dofs = Vec::new();
    for r in recs.iter().filter(|r| r.fields.first().is_some_and(|f| !f.is_empty())) {
        let first = int(deck, r.src, r.fields[0], "degree of freedom")?;
        let last = match r.fields.get(1).filter(|f| !f.is_empty()) {
            Some(f) => int(deck, r.src, f, "degree of freedom")?,
            None => first,
        };
        if !(1..=6).contains(&first) || !(first..=6).contains(&last) {
            return Err(err(deck, r.src, ErrorKind::Invalid(format!("degrees of freedom {first} to {last}: they must lie in 1..=6"))));
        }
        dofs.extend(first as u8..=last as u8);
    }
    dofs.sort_unstable();
    dofs.dedup();
    Ok(dofs)
}

/// `*SPRING, ELSET=…`: a line of DOFs (none for `SPRINGA`), then the stiffness. Nonlinear
/// and oriented springs are kept as sections no solver adapter here models.
pub fn spring(deck: &Deck, kw: &Keyword, recs: &[Rec<'_>], src: Src) -> Result<SectionDef, DeckError> {
    let elset = upper(kw, "ELSET").unwrap_or_default();
    if let Some(p) = ["NONLINEAR", "ORIENTATION"].into_iter().find(|p| kw.has(p)) {
        // read as linear in global axes it would be wrong: a solver that needs it says so
        return Ok(SectionDef { kind: SectionKind::Other(format!("SPRING, {p}")), elset, material: None, src });
    }
    let lines: Vec<&Rec<'_>> = recs.iter().filter(|r| r.fields.first().is_some_and(|f| !f.is_empty())).collect();
    let Some((last, before)) = lines.split_last() else {
        return Err(err(deck, src, ErrorKind::Invalid("*SPRING without a stiffness line".into())));
    };
    let stiffness = real(deck, last.src, last.fields[0], "spring stiffness")?;
    let mut dofs = Vec::new();
    for r in before {
        for f in r.fields.iter().filter(|f| !f.is_empty()) {
            let d = int(deck, r.src, f, "spring degree of freedom")?;
            if !(1..=6).contains(&d) {
                return Err(err(deck, r.src, ErrorKind::Invalid(format!("spring degree of freedom {d} is not in 1..=6"))));
            }
            dofs.push(d as u8);
        }
    }
    Ok(SectionDef { kind: SectionKind::Spring { dofs, stiffness }, elset, material: None, src })
}

/// `*CONNECTOR SECTION, ELSET=…`: the connection types of its first data line.
pub fn connector_section(kw: &Keyword, recs: &[Rec<'_>], src: Src) -> SectionDef {
    let types = recs
        .first()
        .map(|r| r.fields.iter().filter(|f| !f.is_empty()).map(|f| lex::squeeze(f).to_ascii_uppercase()).collect())
        .unwrap_or_default();
    let elset = upper(kw, "ELSET").unwrap_or_default();
    SectionDef { kind: SectionKind::Connector { types }, elset, material: None, src }
}

/// `*KINEMATIC COUPLING, REF NODE=…`: one coupling per data line `node or nset, first[, last]`.
pub fn kinematic_coupling(deck: &Deck, kw: &Keyword, recs: &[Rec<'_>]) -> Result<Vec<CouplingDef>, DeckError> {
    let mut out = Vec::new();
    for r in recs.iter().filter(|r| r.fields.first().is_some_and(|f| !f.is_empty())) {
        let nset = lex::squeeze(r.fields[0]).to_ascii_uppercase();
        let dofs = coupling_dofs(deck, &[Rec { fields: r.fields[1..].to_vec(), src: r.src }])?;
        out.push(CouplingDef {
            kind: CouplingKind::Kinematic,
            name: String::new(),
            reference: kw.value("REFNODE").map(set_item),
            rotation_node: None,
            members: vec![CouplingMembers::Nodes { nset, pinned: false }],
            dofs,
            weighting: None,
            src: r.src,
        });
    }
    Ok(out)
}
