//! The text ccx 2.20 gets: Abaqus spellings it does not read (a `*BOUNDARY` type name, a
//! `*SHELL SECTION` offset named `SPOS`/`SNEG`/`SMID`) written as the numbers it reads.

use std::collections::HashSet;
use twinmorph_deck::syntax::{Line, SourceFile};

/// DOF range of a `*BOUNDARY` type name.
pub fn bc_type(name: &str) -> Option<&'static [u8]> {
    Some(match name {
        "ENCASTRE" => &[1, 2, 3, 4, 5, 6],
        "PINNED" => &[1, 2, 3],
        "XSYMM" => &[1, 5, 6],
        "YSYMM" => &[2, 4, 6],
        "ZSYMM" => &[3, 4, 5],
        "XASYMM" => &[2, 3, 4],
        "YASYMM" => &[1, 3, 5],
        "ZASYMM" => &[1, 2, 6],
        _ => return None,
    })
}

/// The offset a named shell-section `OFFSET=` stands for, in shell thicknesses.
fn named_offset(name: &str) -> Option<&'static str> {
    Some(match name {
        "SPOS" => "0.5",
        "SNEG" => "-0.5",
        "SMID" => "0.",
        _ => return None,
    })
}

/// `text` as ccx reads it, read by the deck's own reader: each `*BOUNDARY` line that names a
/// type (`SET, ENCASTRE`) written as the lines of its DOF ranges (`SET, 1, 6`), and each named
/// shell offset as its number. With one note per kind of change.
pub fn for_ccx(text: &str) -> (String, Vec<String>) {
    let opts = twinmorph_deck::ParseOptions { dialect: twinmorph_deck::Dialect::Calculix, ..Default::default() };
    let Ok((file, _)) = twinmorph_deck::parse::parse_source(std::path::Path::new("ccx.inp"), text.as_bytes(), &opts) else {
        return (text.to_string(), Vec::new());
    };
    let (boundary, offsets) = lines_to_spell(&file);
    let (mut out, mut spelled, mut offset_lines) = (String::with_capacity(text.len()), 0, 0);
    for (i, line) in file.lines.iter().enumerate() {
        let eol = String::from_utf8_lossy(line.ending.as_bytes());
        let new = if boundary.contains(&i) {
            bc_ranges(line, &eol).inspect(|_| spelled += 1)
        } else if offsets.contains(&i) {
            offset_number(line.as_str()).map(|l| format!("{l}{eol}")).inspect(|_| offset_lines += 1)
        } else {
            None
        };
        match new {
            Some(t) => out.push_str(&t),
            None => {
                out.push_str(&String::from_utf8_lossy(&line.text));
                out.push_str(&eol);
            }
        }
    }
    let mut notes = Vec::new();
    if spelled > 0 {
        notes.push(format!(
            "{spelled} *BOUNDARY line(s) with a type name (ENCASTRE …) given to ccx as their DOF ranges: ccx does not read the names"
        ));
    }
    if offset_lines > 0 {
        notes.push(format!("{offset_lines} *SHELL SECTION OFFSET=SPOS/SNEG/SMID given to ccx as 0.5/-0.5/0: ccx reads only numbers"));
    }
    (out, notes)
}

/// A `*RIGID BODY` of the model, for the ccx job's text.
#[derive(Debug, Clone, PartialEq)]
pub struct CcxRigidBody {
    /// Dense index and id of the reference node.
    pub reference: u32,
    pub reference_id: i64,
    /// The rotation node the job adds (the deck names none).
    pub added_rotation: Option<i64>,
    /// Member node ids.
    pub members: Vec<i64>,
}

/// The model's rigid bodies as a ccx deck writes them, with the rotation nodes that a morph
/// job adds (`add_rotations`) for those that name none.
pub fn rigid_bodies(model: &twinmorph_solver_api::FeModel, add_rotations: bool) -> Vec<CcxRigidBody> {
    let ids = twinmorph_solver_api::inp_step::rotation_node_ids(model);
    let id = |k: u32| model.node_ids.get(k as usize).copied();
    let bodies = model.couplings.iter().zip(ids).filter(|(c, _)| c.rigid_body);
    bodies
        .filter_map(|(c, rot)| {
            Some(CcxRigidBody {
                reference: c.reference,
                reference_id: id(c.reference)?,
                added_rotation: rot.filter(|_| add_rotations && c.rotation.is_none()),
                members: c.nodes.iter().filter_map(|&k| id(k)).collect(),
            })
        })
        .collect()
}

/// `text` with each one-line `*RIGID BODY` whose numeric `REF NODE` is one of `bodies`
/// written as a ccx job needs it: on a node set of its members where it names an `ELSET`
/// (ccx 2.20 aborts on an element set of shells, "free(): invalid pointer"), and with the
/// `ROT NODE` the job adds, defined just before it at the reference's `coords`.
pub fn rigid_bodies_for_ccx(text: &str, bodies: &[CcxRigidBody], coords: &[[f64; 3]]) -> String {
    if bodies.is_empty() {
        return text.to_string();
    }
    let opts = twinmorph_deck::ParseOptions { dialect: twinmorph_deck::Dialect::Calculix, ..Default::default() };
    let Ok((file, _)) = twinmorph_deck::parse::parse_source(std::path::Path::new("ccx.inp"), text.as_bytes(), &opts) else {
        return text.to_string();
    };
    let body_of = |b: &twinmorph_deck::syntax::Block| {
        let single = b.keyword.name == "RIGIDBODY" && b.keyword_lines == 1;
        let reference = b.keyword.value("REFNODE").and_then(|v| v.trim().parse::<i64>().ok()).filter(|_| single)?;
        let body = bodies.iter().find(|r| r.reference_id == reference)?;
        // every other line stays as written
        (b.keyword.has("ELSET") || (body.added_rotation.is_some() && !b.keyword.has("ROTNODE"))).then_some(body)
    };
    let rewritten: std::collections::HashMap<usize, (&twinmorph_deck::syntax::Block, &CcxRigidBody)> =
        file.blocks.iter().filter_map(|b| body_of(b).map(|r| (b.line, (b, r)))).collect();
    let mut out = String::with_capacity(text.len());
    for (i, line) in file.lines.iter().enumerate() {
        let eol = String::from_utf8_lossy(line.ending.as_bytes());
        match rewritten.get(&i) {
            Some((b, r)) => out.push_str(&rigid_body_lines(b, r, coords, &eol)),
            None => {
                out.push_str(&String::from_utf8_lossy(&line.text));
                out.push_str(&eol);
            }
        }
    }
    out
}

/// The lines that stand for one `*RIGID BODY` keyword line in the ccx job.
fn rigid_body_lines(b: &twinmorph_deck::syntax::Block, r: &CcxRigidBody, coords: &[[f64; 3]], eol: &str) -> String {
    let mut out = String::new();
    let on_elements = b.keyword.has("ELSET");
    let nset = format!("TWINMORPH_RIGID_{}", r.reference_id);
    if on_elements {
        out.push_str(&format!("*NSET, NSET={nset}{eol}"));
        for chunk in r.members.chunks(16) {
            let ids: Vec<String> = chunk.iter().map(|m| m.to_string()).collect();
            out.push_str(&format!("{},{eol}", ids.join(", ")));
        }
    }
    let mut keyword = format!("*{}", b.keyword.raw_name.trim());
    for p in &b.keyword.params {
        match p.name.as_str() {
            "ELSET" => keyword.push_str(&format!(", NSET={nset}")),
            _ => keyword.push_str(&format!(",{}", p.raw)),
        }
    }
    let added = r.added_rotation.filter(|_| !b.keyword.has("ROTNODE"));
    if let Some(rot) = added {
        let x = coords.get(r.reference as usize).copied().unwrap_or_default();
        let n = twinmorph_solver_api::inp_step::num;
        out.push_str(&format!("*NODE{eol}{rot}, {}, {}, {}{eol}", n(x[0]), n(x[1]), n(x[2])));
        keyword.push_str(&format!(", ROT NODE={rot}"));
    }
    out.push_str(&keyword);
    out.push_str(eol);
    out
}

/// The data lines of `*BOUNDARY` blocks and the keyword lines of `*SHELL SECTION`s.
fn lines_to_spell(file: &SourceFile) -> (HashSet<usize>, HashSet<usize>) {
    let boundary = file.blocks.iter().filter(|b| b.keyword.name == "BOUNDARY").flat_map(|b| b.data.iter().copied()).collect();
    let offsets = file.blocks.iter().filter(|b| b.keyword.name == "SHELLSECTION").flat_map(|b| b.line..b.line + b.keyword_lines).collect();
    (boundary, offsets)
}

fn bc_ranges(line: &Line, eol: &str) -> Option<String> {
    let fields: Vec<&str> = line.as_str().split(',').map(str::trim).collect();
    let (target, dofs) = match fields.as_slice() {
        [target, name] | [target, name, ""] => (*target, bc_type(&name.to_ascii_uppercase())?),
        _ => return None,
    };
    Some(dof_runs(dofs).into_iter().map(|(first, last)| format!("{target}, {first}, {last}{eol}")).collect())
}

/// The keyword line with a named `OFFSET=` written as its number.
fn offset_number(line: &str) -> Option<String> {
    let mut changed = false;
    let segments: Vec<String> = line
        .split(',')
        .map(|seg| {
            let squeezed = twinmorph_deck::lex::squeeze(seg).to_ascii_uppercase();
            match squeezed.strip_prefix("OFFSET=").and_then(named_offset) {
                Some(v) => {
                    changed = true;
                    let lead = &seg[..seg.len() - seg.trim_start().len()];
                    format!("{lead}OFFSET={v}")
                }
                None => seg.to_string(),
            }
        })
        .collect();
    changed.then(|| segments.join(","))
}

/// Consecutive runs of an increasing DOF list: [1, 5, 6] → (1, 1), (5, 6).
fn dof_runs(dofs: &[u8]) -> Vec<(u8, u8)> {
    let mut runs: Vec<(u8, u8)> = Vec::new();
    for &d in dofs {
        match runs.last_mut() {
            Some(run) if run.1 + 1 == d => run.1 = d,
            _ => runs.push((d, d)),
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundary_type_names_are_written_as_dof_ranges_for_ccx() {
        let deck = "*NSET, NSET=A\r\n1\r\n*BOUNDARY\r\nA, ENCASTRE\r\nB, xsymm,\r\nC, 1, 3\r\n*CLOAD\r\nA, PINNED\r\n  *boundary\r\n** A, PINNED\r\nD, PINNED";
        let (text, notes) = for_ccx(deck);
        assert_eq!(notes.len(), 1);
        assert!(notes[0].starts_with("3 *BOUNDARY line(s)"), "{notes:?}");
        assert_eq!(
            text,
            "*NSET, NSET=A\r\n1\r\n*BOUNDARY\r\nA, 1, 6\r\nB, 1, 1\r\nB, 5, 6\r\nC, 1, 3\r\n*CLOAD\r\nA, PINNED\r\n  *boundary\r\n** A, PINNED\r\nD, 1, 3"
        );
        assert_eq!(dof_runs(&[2, 4, 6]), vec![(2, 2), (4, 4), (6, 6)]);
    }

    #[test]
    fn rigid_bodies_are_written_on_node_sets_with_the_rotation_nodes_the_job_adds() {
        let deck = "*NSET, NSET=R\n1, 2\n*RIGID BODY, NSET=R, REF NODE=9\n*Rigid Body, NSET=R, REF NODE=8, ROT NODE=7\n\
*RIGID BODY, ELSET=E, REF NODE=6\n*RIGID BODY, NSET=R, REF NODE=S\n";
        let body = |reference: u32, reference_id: i64, added_rotation: Option<i64>| CcxRigidBody {
            reference,
            reference_id,
            added_rotation,
            members: vec![1, 2, 3],
        };
        let bodies = [body(0, 9, Some(12)), body(1, 8, None), body(2, 6, Some(13))];
        let coords = [[1.0, 0.0, -2.5], [0.0; 3], [0.0, 4.0, 0.0]];
        assert_eq!(
            rigid_bodies_for_ccx(deck, &bodies, &coords),
            "*NSET, NSET=R\n1, 2\n*NODE\n12, 1.000000000000e0, 0., -2.500000000000e0\n*RIGID BODY, NSET=R, REF NODE=9, ROT NODE=12\n\
*Rigid Body, NSET=R, REF NODE=8, ROT NODE=7\n*NSET, NSET=TWINMORPH_RIGID_6\n1, 2, 3,\n*NODE\n13, 0., 4.000000000000e0, 0.\n\
*RIGID BODY, NSET=TWINMORPH_RIGID_6, REF NODE=6, ROT NODE=13\n*RIGID BODY, NSET=R, REF NODE=S\n"
        );
    }

    #[test]
    fn named_shell_offsets_are_written_as_numbers_for_ccx() {
        let deck = "*SHELL SECTION, ELSET=A, MATERIAL=M, offset = sneg\n1.\n*Shell Section,ELSET=B,MATERIAL=M,OFFSET=SPOS\n1.\n\
*SHELL SECTION, ELSET=C, MATERIAL=M, OFFSET=0.25\n1.\n*NSET, NSET=OFFSET=SNEG\n1\n";
        let (text, notes) = for_ccx(deck);
        assert_eq!(notes, ["2 *SHELL SECTION OFFSET=SPOS/SNEG/SMID given to ccx as 0.5/-0.5/0: ccx reads only numbers"]);
        assert_eq!(
            text,
            "*SHELL SECTION, ELSET=A, MATERIAL=M, OFFSET=-0.5\n1.\n*Shell Section,ELSET=B,MATERIAL=M,OFFSET=0.5\n1.\n\
*SHELL SECTION, ELSET=C, MATERIAL=M, OFFSET=0.25\n1.\n*NSET, NSET=OFFSET=SNEG\n1\n"
        );
    }
}
