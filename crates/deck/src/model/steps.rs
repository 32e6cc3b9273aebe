//! Typed load and output data: `*BOUNDARY`, `*CLOAD`, `*NODE PRINT` and `*TRANSFORM`, read
//! once here with the deck's own number rules, so that solvers resolve them to nodes and DOFs.

use super::records::{int, real, Rec};
use super::Src;
use crate::error::{DeckError, ErrorKind};
use crate::syntax::Keyword;
use crate::Deck;

/// A node label or a node set name (upper-cased) as a record names it.
#[derive(Debug, Clone, PartialEq)]
pub enum NodeRef {
    Id(i64),
    Set(String),
    /// `INSTANCE.LABEL`: the upper-cased instance and its own node label.
    InstanceId(String, i64),
}

/// The DOFs of a `*BOUNDARY` record: a range `first..=last`, or a type name (`ENCASTRE` …).
#[derive(Debug, Clone, PartialEq)]
pub enum Dofs {
    Range(u8, u8),
    Type(String),
}

#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryRec {
    pub target: NodeRef,
    pub dofs: Dofs,
    pub value: f64,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct CloadRec {
    pub target: NodeRef,
    pub dof: u8,
    pub value: f64,
    pub src: Src,
}

/// One `*BOUNDARY` or `*CLOAD` block: `OP=NEW` replaces what earlier steps prescribed.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadBlock<T> {
    pub op_new: bool,
    pub records: Vec<T>,
    pub src: Src,
}

/// `TOTALS=` of a `*NODE PRINT`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Totals {
    No,
    Yes,
    Only,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NodePrint {
    /// `NSET=` (upper-cased); ccx accepts a `*NODE PRINT` without one in some procedures.
    pub nset: Option<String>,
    pub global: bool,
    pub totals: Totals,
    /// Output variables, upper-cased (`U`, `RF` …).
    pub vars: Vec<String>,
    pub src: Src,
}

/// `*TRANSFORM`: local axes of a node set, from the points `a` and `b` (TYPE=R, C or S).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeTransform {
    pub nset: String,
    pub kind: char,
    pub a: [f64; 3],
    pub b: [f64; 3],
    pub src: Src,
}

/// What a step (or the model definition before the first step) prescribes and requests.
#[derive(Debug, Clone, PartialEq)]
pub enum StepItem {
    Boundary(LoadBlock<BoundaryRec>),
    Cload(LoadBlock<CloadRec>),
    NodePrint(NodePrint),
    /// A block that does not read: kept, so that a solver that needs it says why, while
    /// `check` and a morph (which uses no step data) still read the deck.
    Unreadable(DeckError),
}

fn invalid(deck: &Deck, src: Src, msg: String) -> DeckError {
    DeckError::at(deck.location(src.file, src.line), ErrorKind::Invalid(msg))
}

fn node_ref(deck: &Deck, r: &Rec<'_>) -> Result<NodeRef, DeckError> {
    let f = r.fields.first().copied().unwrap_or("").trim();
    if f.is_empty() {
        return Err(invalid(deck, r.src, "a record without a node or node set".into()));
    }
    if f.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '+') {
        return Ok(NodeRef::Id(int(deck, r.src, f, "node id")?));
    }
    if let Some((inst, label)) = crate::lex::instance_label(f) {
        return Ok(NodeRef::InstanceId(inst, label));
    }
    Ok(NodeRef::Set(f.to_ascii_uppercase()))
}

fn dof(deck: &Deck, src: Src, field: &str) -> Result<u8, DeckError> {
    let d = int(deck, src, field, "degree of freedom")?;
    // ccx networks use DOF 0 (and 11 for temperature); which DOFs apply is the solver's rule.
    u8::try_from(d).ok().filter(|d| *d <= 99).ok_or_else(|| invalid(deck, src, format!("degree of freedom {d} is out of range")))
}

fn value(deck: &Deck, r: &Rec<'_>, k: usize, what: &str) -> Result<f64, DeckError> {
    match r.fields.get(k).map(|f| f.trim()).filter(|f| !f.is_empty()) {
        Some(f) => real(deck, r.src, f, what),
        None => Ok(0.0),
    }
}

fn op_new(kw: &Keyword) -> bool {
    kw.value("OP").is_some_and(|v| v.eq_ignore_ascii_case("NEW"))
}

/// The typed item of a `*BOUNDARY`, `*CLOAD` or `*NODE PRINT` block; `None` for other keywords.
pub(crate) fn step_item(deck: &Deck, kw: &Keyword, recs: &[Rec<'_>], src: Src) -> Result<Option<StepItem>, DeckError> {
    let recs = recs.iter().filter(|r| r.fields.iter().any(|f| !f.trim().is_empty()));
    Ok(Some(match kw.name.as_str() {
        "BOUNDARY" => {
            let mut records = Vec::new();
            for r in recs {
                let second = r.fields.get(1).map(|f| f.trim()).unwrap_or("");
                let dofs = if second.starts_with(|c: char| c.is_ascii_digit()) {
                    let first = dof(deck, r.src, second)?;
                    let last = match r.fields.get(2).map(|f| f.trim()).filter(|f| !f.is_empty()) {
                        Some(f) => dof(deck, r.src, f)?,
                        None => first,
                    };
                    Dofs::Range(first, last)
                } else {
                    Dofs::Type(second.to_ascii_uppercase())
                };
                records.push(BoundaryRec { target: node_ref(deck, r)?, dofs, value: value(deck, r, 3, "prescribed value")?, src: r.src });
            }
            StepItem::Boundary(LoadBlock { op_new: op_new(kw), records, src })
        }
        "CLOAD" => {
            let mut records = Vec::new();
            for r in recs {
                let d = dof(deck, r.src, r.fields.get(1).copied().unwrap_or("").trim())?;
                records.push(CloadRec { target: node_ref(deck, r)?, dof: d, value: value(deck, r, 2, "load")?, src: r.src });
            }
            StepItem::Cload(LoadBlock { op_new: op_new(kw), records, src })
        }
        "NODEPRINT" => {
            let nset = kw.value("NSET").map(str::to_ascii_uppercase);
            let totals = match kw.value("TOTALS").map(str::to_ascii_uppercase).as_deref() {
                None | Some("NO") => Totals::No,
                Some("YES") => Totals::Yes,
                Some("ONLY") => Totals::Only,
                Some(v) => return Err(invalid(deck, src, format!("TOTALS={v} (expected YES, ONLY or NO)"))),
            };
            let global = kw.value("GLOBAL").is_some_and(|v| v.eq_ignore_ascii_case("YES"));
            let vars = recs.flat_map(|r| r.fields.iter()).map(|f| f.trim().to_ascii_uppercase()).filter(|f| !f.is_empty()).collect();
            StepItem::NodePrint(NodePrint { nset, global, totals, vars, src })
        }
        _ => return Ok(None),
    }))
}

/// A `*TRANSFORM` block.
pub(crate) fn transform(deck: &Deck, kw: &Keyword, recs: &[Rec<'_>], src: Src) -> Result<NodeTransform, DeckError> {
    let nset = kw.value("NSET").ok_or_else(|| invalid(deck, src, "*TRANSFORM without NSET=".into()))?.to_ascii_uppercase();
    let kind = kw.value("TYPE").and_then(|t| t.trim().chars().next()).unwrap_or('R').to_ascii_uppercase();
    let r = recs.first().ok_or_else(|| invalid(deck, src, "*TRANSFORM without its data line".into()))?;
    let v: Vec<f64> =
        r.fields.iter().filter(|f| !f.trim().is_empty()).map(|f| real(deck, r.src, f.trim(), "*TRANSFORM")).collect::<Result<_, _>>()?;
    if v.len() < 6 {
        return Err(invalid(deck, r.src, format!("*TRANSFORM needs the points a and b (6 numbers), got {}", v.len())));
    }
    Ok(NodeTransform { nset, kind, a: [v[0], v[1], v[2]], b: [v[3], v[4], v[5]], src: r.src })
}
