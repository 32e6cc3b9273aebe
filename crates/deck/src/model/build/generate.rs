//! Abaqus mesh generation: `*NGEN` (nodes on a straight line), `*NFILL` (nodes between two
//! node sets) and `*ELGEN` (copies of a master element), read into the scope's mesh.

use super::super::records::{err, id, int, Rec};
use super::super::{ElementDef, Mesh, NodeDef, SetDef, SetItem, Src};
use super::{scope_key, Builder};
use crate::error::{DeckError, ErrorKind};
use crate::syntax::Keyword;

/// At most this many nodes or elements from one generation line.
const MAX_GENERATED: i64 = 10_000_000;

impl Builder<'_> {
    fn invalid(&self, src: Src, msg: String) -> DeckError {
        err(self.deck, src, ErrorKind::Invalid(msg))
    }

    fn scope_mesh(&self) -> &Mesh {
        match self.scope {
            super::Scope::Top => &self.model.top,
            super::Scope::Part(p) => &self.model.parts[p].mesh,
            super::Scope::Instance(k) => &self.model.instances[k].mesh,
        }
    }

    fn node_at(&self, id: i64) -> Option<[f64; 3]> {
        let (_, i) = self.seen_nodes.get(&(scope_key(self.scope), id))?;
        Some(self.scope_mesh().nodes[*i].xyz)
    }

    /// The optional integer field `k` of `r`, or `default`.
    fn field_or(&self, r: &Rec<'_>, k: usize, default: i64, what: &str) -> Result<i64, DeckError> {
        match r.fields.get(k).map(|f| f.trim()).filter(|f| !f.is_empty()) {
            Some(f) => int(self.deck, r.src, f, what),
            None => Ok(default),
        }
    }

    fn generated_node(&mut self, id: i64, a: [f64; 3], b: [f64; 3], t: f64, src: Src) {
        let xyz = [0, 1, 2].map(|k| a[k] + t * (b[k] - a[k]));
        self.put_node(NodeDef { id, xyz, src, coord_fields: 0, generated: true });
    }

    fn add_to_nset(&mut self, kw: &Keyword, ids: Vec<i64>, src: Src) {
        if let Some(set) = kw.value("NSET") {
            let items = ids.into_iter().map(SetItem::Id).collect();
            self.mesh().nsets.push(SetDef { name: set.to_ascii_uppercase(), instance: None, items, src });
        }
    }

    /// `*NGEN`: `first, last, increment` — the nodes between two defined end nodes, evenly
    /// spaced on the straight line (`LINE=L`, the default).
    pub(super) fn node_generation(&mut self, kw: &Keyword, recs: Vec<Rec<'_>>, src: Src) -> Result<(), DeckError> {
        if let Some(line) = kw.value("LINE").filter(|l| !l.eq_ignore_ascii_case("L")) {
            return Err(self.invalid(src, format!("*NGEN, LINE={line} (a circular or parabolic line) is not read; only LINE=L")));
        }
        let mut ids = Vec::new();
        for r in recs.iter().filter(|r| r.fields.iter().any(|f| !f.trim().is_empty())) {
            let first = id(self.deck, r.src, r.fields[0], "node")?;
            let last = id(self.deck, r.src, r.fields.get(1).copied().unwrap_or(""), "node")?;
            let inc = self.field_or(r, 2, 1, "*NGEN increment")?;
            let steps = self.steps_between(first, last, inc, r.src)?;
            let (a, b) = self.end_nodes(first, last, r.src)?;
            for k in 0..=steps {
                if k > 0 && k < steps {
                    self.generated_node(first + k * inc, a, b, k as f64 / steps as f64, r.src);
                }
                ids.push(first + k * inc);
            }
        }
        self.add_to_nset(kw, ids, src);
        Ok(())
    }

    fn steps_between(&self, first: i64, last: i64, inc: i64, src: Src) -> Result<i64, DeckError> {
        if inc == 0 || (last - first) % inc != 0 || (last - first) / inc < 0 {
            return Err(self.invalid(src, format!("nodes {first} to {last} are not reached in steps of {inc}")));
        }
        let steps = (last - first) / inc;
        if steps > MAX_GENERATED {
            return Err(self.invalid(src, format!("{steps} nodes from one line; at most {MAX_GENERATED}")));
        }
        Ok(steps)
    }

    fn end_nodes(&self, first: i64, last: i64, src: Src) -> Result<([f64; 3], [f64; 3]), DeckError> {
        let end = |n: i64| self.node_at(n).ok_or_else(|| self.invalid(src, format!("end node {n} is not defined before this line")));
        Ok((end(first)?, end(last)?))
    }

    /// The node ids of a node set defined before, in the order written.
    fn set_nodes(&self, name: &str, src: Src) -> Result<Vec<i64>, DeckError> {
        let name = crate::lex::squeeze(name).to_ascii_uppercase();
        let mut ids = Vec::new();
        for s in self.scope_mesh().nsets.iter().filter(|s| s.name == name) {
            for item in &s.items {
                match item {
                    SetItem::Id(i) => ids.push(*i),
                    _ => return Err(self.invalid(src, format!("node set {name} names another set; *NFILL reads sets of node labels"))),
                }
            }
        }
        if ids.is_empty() {
            return Err(self.invalid(src, format!("node set {name} is not defined before this line")));
        }
        Ok(ids)
    }

    /// `*NFILL`: `set one, set two, intervals, increment` — the nodes of the layers between
    /// two node sets of as many nodes, paired in their order, evenly spaced (no `BIAS`).
    pub(super) fn node_fill(&mut self, kw: &Keyword, recs: Vec<Rec<'_>>, src: Src) -> Result<(), DeckError> {
        if let Some(p) = ["BIAS", "SINGULAR", "TWOSTEP", "CYLINDRICAL", "SPHERICAL"].iter().find(|p| kw.has(p)) {
            return Err(self.invalid(src, format!("*NFILL, {p} is not read; only evenly spaced straight fills")));
        }
        let mut ids = Vec::new();
        for r in recs.iter().filter(|r| r.fields.iter().any(|f| !f.trim().is_empty())) {
            let one = self.set_nodes(r.fields[0], r.src)?;
            let two = self.set_nodes(r.fields.get(1).copied().unwrap_or(""), r.src)?;
            if one.len() != two.len() {
                return Err(
                    self.invalid(r.src, format!("the node sets hold {} and {} nodes; *NFILL pairs them one to one", one.len(), two.len()))
                );
            }
            let intervals = self.field_or(r, 2, 1, "*NFILL intervals")?;
            let inc = self.field_or(r, 3, 1, "*NFILL increment")?;
            if intervals < 1 || intervals * one.len() as i64 > MAX_GENERATED || inc < 1 {
                return Err(self.invalid(r.src, format!("{intervals} intervals in steps of {inc} are not a fill")));
            }
            for (&p, &q) in one.iter().zip(&two) {
                let (a, b) = self.end_nodes(p, q, r.src)?;
                for j in 1..intervals {
                    self.generated_node(p + j * inc, a, b, j as f64 / intervals as f64, r.src);
                }
            }
            for j in 0..=intervals {
                ids.extend(one.iter().map(|&p| p + j * inc));
            }
        }
        self.add_to_nset(kw, ids, src);
        Ok(())
    }

    /// `*ELGEN`: `master, count, node step, element step` per direction (up to three) — copies
    /// of a defined master element with shifted node and element labels.
    pub(super) fn element_generation(&mut self, kw: &Keyword, recs: Vec<Rec<'_>>, src: Src) -> Result<(), DeckError> {
        let mut ids = Vec::new();
        for r in recs.iter().filter(|r| r.fields.iter().any(|f| !f.trim().is_empty())) {
            let master = id(self.deck, r.src, r.fields[0], "element")?;
            let key = (scope_key(self.scope), master);
            let Some(&(_, mi)) = self.seen_elements.get(&key) else {
                return Err(self.invalid(r.src, format!("master element {master} is not defined before this line")));
            };
            let m = self.mesh().elements[mi].clone();
            let mut dirs = Vec::new();
            for d in 0..3 {
                let count = self.field_or(r, 1 + 3 * d, 1, "*ELGEN count")?;
                let written = r.fields.get(2 + 3 * d).is_some_and(|f| !f.trim().is_empty());
                if count > 1 && d > 0 && !written {
                    return Err(self.invalid(r.src, format!("direction {} makes {count} elements but gives no node step", d + 1)));
                }
                let node_step = self.field_or(r, 2 + 3 * d, 1, "*ELGEN node step")?;
                let elem_step = self.field_or(r, 3 + 3 * d, 1, "*ELGEN element step")?;
                if count < 1 {
                    return Err(self.invalid(r.src, format!("direction {} makes {count} elements", d + 1)));
                }
                dirs.push((count, node_step, elem_step));
            }
            if dirs.iter().map(|d| d.0).product::<i64>() > MAX_GENERATED {
                return Err(self.invalid(r.src, format!("more than {MAX_GENERATED} elements from one line")));
            }
            for i in 0..dirs[0].0 {
                for j in 0..dirs[1].0 {
                    for k in 0..dirs[2].0 {
                        let shift = |x: usize| [i, j, k].iter().zip(&dirs).map(|(n, d)| n * [d.1, d.2][x]).sum::<i64>();
                        let (dn, de) = (shift(0), shift(1));
                        ids.push(m.id + de);
                        if dn == 0 && de == 0 {
                            continue;
                        }
                        let nodes = m.nodes.iter().map(|&n| if n == 0 { 0 } else { n + dn }).collect();
                        let def = ElementDef { id: m.id + de, type_name: m.type_name.clone(), nodes, instance_nodes: vec![], src: r.src };
                        self.put_element(def);
                    }
                }
            }
        }
        if let Some(set) = kw.value("ELSET") {
            let items = ids.into_iter().map(SetItem::Id).collect();
            self.mesh().elsets.push(SetDef { name: set.to_ascii_uppercase(), instance: None, items, src });
        }
        Ok(())
    }
}
