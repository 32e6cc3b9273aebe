//! The morph step as `.inp` text that ccx and Abaqus both read: normal BCs as `*EQUATION`s on one
//! dummy node, vector BCs as `*BOUNDARY` DOFs 1–3, `*NORMAL` against knots, `*NODE PRINT`.

use crate::{FeModel, Prescribed, SolveError, SolveJob};
use std::collections::HashSet;
use std::fmt::Write as _;
use twinmorph_geom::vec::{add, cross, norm, sub};

/// Node set printed by the morph step; every node of the model, in dense order.
pub const PRINT_NSET: &str = "TWINMORPH_NODES";

/// Coefficients below this fraction of the largest normal component are dropped.
const TINY_COMPONENT: f64 = 1e-14;

/// One normal constraint as written: terms (node id, dof, coefficient), largest first, and
/// the coefficient of the dummy node (absent when d = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct NormalEquation {
    pub terms: Vec<(i64, u8, f64)>,
    pub dummy_coefficient: Option<f64>,
}

/// Deck numbers: 12 decimals keep double precision relevant digits and fit ccx's 20-character
/// fields (`-1.234567890123e-300` is 20).
pub fn num(x: f64) -> String {
    if x == 0.0 {
        "0.".into()
    } else {
        format!("{x:.12e}")
    }
}

/// The dummy node id: one above the largest model node id.
pub fn dummy_node_id(model: &FeModel) -> i64 {
    model.node_ids.iter().copied().max().unwrap_or(0).max(0) + 1
}

/// Whether the morph step defines the dummy node: some normal BC has a value other than 0.
pub fn uses_dummy(load: &crate::LoadCase) -> bool {
    load.prescribed.iter().any(|(_, p)| matches!(p, Prescribed::Normal { value, .. } if *value != 0.0))
}

/// The node whose translations carry each coupling's rotations in a ccx job: the deck's
/// `ROT NODE`, or, for a `*RIGID BODY` without one, a node the job adds above the dummy node.
pub fn rotation_node_ids(model: &FeModel) -> Vec<Option<i64>> {
    let dummy = dummy_node_id(model);
    let added = |k: usize| dummy + 1 + k as i64;
    model
        .couplings
        .iter()
        .enumerate()
        .map(|(k, c)| match c.rotation {
            Some(r) => model.node_ids.get(r as usize).copied(),
            None => c.rigid_body.then(|| added(k)),
        })
        .collect()
}

/// Validate the job's names, indices and vectors; everything here would otherwise surface as
/// a cryptic solver error or a silently wrong deck.
pub fn validate(job: &SolveJob<'_>) -> Result<(), SolveError> {
    let refuse = |m: String| Err(SolveError::ModelRefused(m));
    let name_ok =
        !job.name.is_empty() && !job.name.starts_with('-') && job.name.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
    if !name_ok {
        return refuse(format!("job name {:?} must be a plain file stem (letters, digits, _ - .)", job.name));
    }
    let n = job.model.node_count();
    if job.model.node_ids.len() != n || job.coords.len() != n {
        return refuse(format!("model has {} node ids and {n} nodes, the job {} coordinates", job.model.node_ids.len(), job.coords.len()));
    }
    if let Some(e) = job.model.elements.iter().find(|e| e.nodes.iter().any(|&k| k as usize >= n)) {
        return refuse(format!("element {} names a node index outside the model ({n} nodes)", e.id));
    }
    if let Some(normals) = job.normals {
        if normals.len() != n {
            return refuse(format!("{} nodal normals for {n} nodes", normals.len()));
        }
        // Only shell nodes get a `*NORMAL`; a node on no shell (a coupling's reference node, a
        // beam-only node) has none and follows the solution.
        let on_shell = job.model.elements.iter().filter(|e| e.family.is_shell()).flat_map(|e| e.nodes.iter().copied());
        if let Some(i) = on_shell.into_iter().find(|&i| normals.get(i as usize).is_some_and(|v| !unit_ok(*v))) {
            return refuse(format!("nodal normal of shell node {} is zero or not finite", job.model.node_ids[i as usize]));
        }
    }
    let mut seen = HashSet::new();
    for (i, p) in &job.load.prescribed {
        let Some(&id) = job.model.node_ids.get(*i as usize) else {
            return refuse(format!("load case names node index {i}, model has {n} nodes"));
        };
        if !seen.insert(*i) {
            return refuse(format!("node {id} is prescribed twice in the load case"));
        }
        let ok = match p {
            Prescribed::Normal { normal, value } => unit_ok(*normal) && value.is_finite(),
            Prescribed::Vector(v) => v.iter().all(|c| c.is_finite()),
        };
        if !ok {
            return refuse(format!("prescribed displacement of node {id} has a zero normal or non-finite values"));
        }
    }
    Ok(())
}

fn unit_ok(v: [f64; 3]) -> bool {
    let l = norm(v);
    l.is_finite() && l > 1e-12
}

/// The equation of one normal BC u·n̂ = d: the largest |n̂ₖ| not already dependent in a
/// model `*EQUATION` comes first (ccx eliminates the first term); −d goes on the dummy.
pub fn normal_equation(id: i64, normal: [f64; 3], value: f64, taken: &HashSet<(i64, u8)>) -> Result<NormalEquation, SolveError> {
    let l = norm(normal);
    let n = normal.map(|c| c / l);
    let big = n.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    let mut dofs: Vec<usize> = (0..3).filter(|&k| n[k].abs() > TINY_COMPONENT * big).collect();
    dofs.sort_by(|&a, &b| n[b].abs().total_cmp(&n[a].abs()));
    let first = dofs.iter().position(|&k| !taken.contains(&(id, k as u8 + 1))).ok_or_else(|| {
        SolveError::ModelRefused(format!("node {id}: every DOF of its normal BC is already the dependent DOF of a model *EQUATION"))
    })?;
    let lead = dofs.remove(first);
    dofs.insert(0, lead);
    Ok(NormalEquation {
        terms: dofs.iter().map(|&k| (id, k as u8 + 1, n[k])).collect(),
        dummy_coefficient: (value != 0.0).then_some(-value),
    })
}

/// Geometric normal of a shell element at its `k`-th corner (right-hand rule on node order).
fn corner_normal(coords: &[[f64; 3]], nodes: &[u32], k: usize) -> [f64; 3] {
    let m = nodes.len();
    let x = |i: usize| coords[nodes[i % m] as usize];
    let (p, a, b) = (x(k), x(k + 1), x(k + m - 1));
    cross(sub(a, p), sub(b, p))
}

/// The deck text appended to the model definition: dummy node, print set, `*NORMAL`,
/// `*EQUATION`s and the `*STEP`. `extra_output` lines go inside the step after `*NODE PRINT`
/// (the Abaqus adapter adds its `.fil` request there).
pub fn morph_step(job: &SolveJob<'_>, extra_output: &str) -> Result<String, SolveError> {
    morph_step_with(job, "", extra_output)
}

/// [`morph_step`] with `extra_boundary` lines in its `*BOUNDARY` (nodes the adapter holds).
pub fn morph_step_with(job: &SolveJob<'_>, extra_boundary: &str, extra_output: &str) -> Result<String, SolveError> {
    validate(job)?;
    let model = job.model;
    let ids = &model.node_ids;
    let dummy = dummy_node_id(model);
    let taken: HashSet<(i64, u8)> = model
        .equations
        .iter()
        .filter_map(|e| e.terms.first())
        .filter_map(|&(i, dof, _)| ids.get(i as usize).map(|&id| (id, dof)))
        .collect();

    let mut equations = Vec::new();
    let mut vectors = Vec::new();
    for (i, p) in &job.load.prescribed {
        let id = ids[*i as usize];
        match *p {
            Prescribed::Normal { normal, value } => equations.push(normal_equation(id, normal, value, &taken)?),
            Prescribed::Vector(v) => {
                if let Some(dof) = (1..=3u8).find(|d| taken.contains(&(id, *d))) {
                    return Err(SolveError::ModelRefused(format!(
                        "node {id}: DOF {dof} is the dependent DOF of a model *EQUATION and cannot also be prescribed"
                    )));
                }
                vectors.push((id, v));
            }
        }
    }
    let uses_dummy = uses_dummy(job.load);

    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(w, "**\n** ---- twinmorph morph step: everything below is generated ----\n**");
    if uses_dummy {
        let _ = writeln!(w, "** dummy node: DOF 1 = 1 carries the prescribed normal displacements");
        let _ = writeln!(w, "*NODE\n{dummy}, 0., 0., 0.");
    }
    let _ = writeln!(w, "*NSET, NSET={PRINT_NSET}");
    for chunk in ids.chunks(16) {
        let line: Vec<String> = chunk.iter().map(|i| i.to_string()).collect();
        let _ = writeln!(w, "{},", line.join(", "));
    }
    if let Some(normals) = job.normals {
        write_normals(w, model, job.coords, normals)?;
    }
    if !equations.is_empty() {
        let _ = writeln!(w, "*EQUATION");
        for e in &equations {
            let count = e.terms.len() + usize::from(e.dummy_coefficient.is_some());
            let mut fields: Vec<String> = e.terms.iter().map(|(id, dof, c)| format!("{id}, {dof}, {}", num(*c))).collect();
            if let Some(c) = e.dummy_coefficient {
                fields.push(format!("{dummy}, 1, {}", num(c)));
            }
            let _ = writeln!(w, "{count}\n{}", fields.join(", "));
        }
    }
    let _ = writeln!(w, "*STEP\n*STATIC\n*BOUNDARY");
    for (id, v) in &vectors {
        for (k, c) in v.iter().enumerate() {
            let _ = writeln!(w, "{id}, {d}, {d}, {}", num(*c), d = k + 1);
        }
    }
    if uses_dummy {
        let _ = writeln!(w, "{dummy}, 1, 1, 1.");
    }
    s.push_str(extra_boundary);
    let w = &mut s;
    let _ = writeln!(w, "*NODE PRINT, NSET={PRINT_NSET}, GLOBAL=YES\nU");
    s.push_str(extra_output);
    s.push_str("*END STEP\n");
    Ok(s)
}

/// The expanded solid's faces may shift sideways by at most this share of the corner's
/// shortest edge; past it the element keeps its own normal there and ccx makes a knot.
const MAX_EXPANSION_SHIFT: f64 = 0.25;

/// `*NORMAL` for every (shell element, node) pair, each oriented like the element itself so
/// that the expanded solid is never inverted; ccx then sees one normal per node and makes no
/// knot, except where the averaged normal would tilt a thick element's solid over (box corners)
/// or turn a small warped one inside out ([`element_normals`]).
fn write_normals(w: &mut String, model: &FeModel, coords: &[[f64; 3]], normals: &[[f64; 3]]) -> Result<(), SolveError> {
    let mut any = false;
    for e in model.elements.iter().filter(|e| e.family.is_shell()) {
        // mid-side nodes get ccx's own normal, which follows the corners'
        let corners = e.nodes.len().min(e.family.corners());
        if let Some(&node) = e.nodes[..corners].iter().find(|&&v| normals.get(v as usize).is_none()) {
            return Err(SolveError::ModelRefused(format!("element {} names node index {node} outside the model", e.id)));
        }
        for (k, written) in element_normals(model, e, coords, normals).into_iter().enumerate() {
            let node = e.nodes[k];
            if !any {
                let _ = writeln!(w, "*NORMAL");
                any = true;
            }
            let _ =
                writeln!(w, "{}, {}, {}, {}, {}", e.id, model.node_ids[node as usize], num(written[0]), num(written[1]), num(written[2]));
        }
    }
    Ok(())
}

/// The normal written for an element's `k`-th corner: the node's averaged normal `n`
/// oriented like the element, or the element's own where `n` would tilt its solid over.
fn written_normal(model: &FeModel, e: &crate::Element, coords: &[[f64; 3]], k: usize, n: [f64; 3]) -> [f64; 3] {
    let g = corner_normal(coords, &e.nodes[..e.nodes.len().min(e.family.corners())], k);
    let sign = if g[0] * n[0] + g[1] * n[1] + g[2] * n[2] < 0.0 { -1.0 } else { 1.0 };
    let l = sign / norm(n);
    let averaged = n.map(|c| c * l);
    if tilts_the_solid_over(model, e, coords, k, averaged, g) {
        g.map(|c| c / norm(g))
    } else {
        averaged
    }
}

/// First-order shell elements (by id) whose solid, expanded along the written normals, is
/// inverted at an integration point: ccx stops on these with "nonpositive jacobian".
pub fn inverted_expansions(model: &FeModel, coords: &[[f64; 3]], normals: &[[f64; 3]]) -> Vec<i64> {
    let mut out = Vec::new();
    for e in model.elements.iter().filter(|e| e.family.is_shell() && e.nodes.len() == e.family.corners()) {
        let Some(offset) = shell_section(model, e, e.nodes[0]).map(|s| s.1) else { continue };
        if e.nodes.iter().any(|&v| normals.get(v as usize).is_none_or(|&n| norm(n) == 0.0)) {
            continue;
        }
        if !expands_positive(model, e, coords, offset, &element_normals(model, e, coords, normals)) {
            out.push(e.id);
        }
    }
    out
}

/// The normals written for a first-order shell element's corners: each corner's
/// [`written_normal`], or, where those would expand it inverted (a small, warped element of a
/// thick sheet), the element's own face normal at every corner (ccx then makes knots there).
fn element_normals(model: &FeModel, e: &crate::Element, coords: &[[f64; 3]], normals: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let corners = e.nodes.len().min(e.family.corners());
    let written: Vec<[f64; 3]> = (0..corners).map(|k| written_normal(model, e, coords, k, normals[e.nodes[k] as usize])).collect();
    let offset = shell_section(model, e, e.nodes[0]).map_or(0.0, |s| s.1);
    if corners != e.nodes.len() || expands_positive(model, e, coords, offset, &written) {
        return written;
    }
    let face = (0..corners).map(|k| corner_normal(coords, &e.nodes[..corners], k)).fold([0.0; 3], add);
    let l = norm(face);
    if l == 0.0 {
        return written;
    }
    vec![face.map(|c| c / l); corners]
}

/// Is the element's solid, expanded along `written` (one unit normal per corner), positive?
fn expands_positive(model: &FeModel, e: &crate::Element, coords: &[[f64; 3]], offset: f64, written: &[[f64; 3]]) -> bool {
    let layers: Vec<([f64; 3], f64, [f64; 3])> = written
        .iter()
        .enumerate()
        .map(|(k, &n)| {
            let v = e.nodes[k];
            (coords[v as usize], shell_section(model, e, v).map_or(0.0, |s| s.0), n)
        })
        .collect();
    // OFFSET o puts the reference surface o·t above the mid-surface, as ccx reads it
    expansion_positive(&layers, -(0.5 + offset), 0.5 - offset)
}

/// Is the solid x + s·t·n, s ∈ [lo, hi], over a triangle or quad positive at its 2-point
/// (through the thickness) integration points?
fn expansion_positive(corners: &[([f64; 3], f64, [f64; 3])], lo: f64, hi: f64) -> bool {
    let g = 1.0 / 3f64.sqrt();
    let plane: Vec<[f64; 2]> = if corners.len() == 4 {
        vec![[-g, -g], [g, -g], [g, g], [-g, g]]
    } else {
        vec![[1.0 / 6.0, 1.0 / 6.0], [2.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 2.0 / 3.0]]
    };
    plane.iter().all(|&[xi, eta]| {
        let (w, dxi, deta) = shape(corners.len(), xi, eta);
        [-g, g].iter().all(|&zeta| {
            let s = lo + 0.5 * (zeta + 1.0) * (hi - lo);
            let (mut a, mut b, mut c) = ([0.0; 3], [0.0; 3], [0.0; 3]);
            for (k, &(x, t, n)) in corners.iter().enumerate() {
                for d in 0..3 {
                    let p = x[d] + s * t * n[d];
                    a[d] += dxi[k] * p;
                    b[d] += deta[k] * p;
                    c[d] += w[k] * 0.5 * (hi - lo) * t * n[d];
                }
            }
            let ab = cross(a, b);
            ab[0] * c[0] + ab[1] * c[1] + ab[2] * c[2] > 0.0
        })
    })
}

/// Shape functions of a linear triangle or quad and their ξ, η derivatives at (ξ, η).
fn shape(corners: usize, xi: f64, eta: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    if corners == 3 {
        return (vec![1.0 - xi - eta, xi, eta], vec![-1.0, 1.0, 0.0], vec![-1.0, 0.0, 1.0]);
    }
    let sign = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    let w = sign.iter().map(|[a, b]| 0.25 * (1.0 + a * xi) * (1.0 + b * eta)).collect();
    let dxi = sign.iter().map(|[a, b]| 0.25 * a * (1.0 + b * eta)).collect();
    let deta = sign.iter().map(|[a, b]| 0.25 * b * (1.0 + a * xi)).collect();
    (w, dxi, deta)
}

/// A shell element's thickness at `node` (its `*NODAL THICKNESS` if given) and its offset.
fn shell_section(model: &FeModel, e: &crate::Element, node: u32) -> Option<(f64, f64)> {
    let Some(crate::Property::Shell { thickness, offset, .. }) = e.property.and_then(|p| model.properties.get(p as usize)) else {
        return None;
    };
    let nodal = model.nodal_thickness.as_ref().and_then(|v| v.get(node as usize).copied().flatten());
    Some((nodal.unwrap_or(*thickness), *offset))
}

/// Would expanding the element's `k`-th corner along the unit normal `n` (instead of the
/// element's own normal `g`) shift its solid faces by more than [`MAX_EXPANSION_SHIFT`]?
fn tilts_the_solid_over(model: &FeModel, e: &crate::Element, coords: &[[f64; 3]], k: usize, n: [f64; 3], g: [f64; 3]) -> bool {
    let Some((t, offset)) = shell_section(model, e, e.nodes[k]) else { return false };
    let gl = norm(g);
    if gl == 0.0 {
        return false;
    }
    let c = (n[0] * g[0] + n[1] * g[1] + n[2] * g[2]) / gl;
    if c <= 0.0 {
        return true;
    }
    let corners = e.nodes.len().min(e.family.corners());
    let x = |i: usize| coords[e.nodes[i % corners] as usize];
    let edge = norm(sub(x(k + 1), x(k))).min(norm(sub(x(k + corners - 1), x(k))));
    (0.5 + offset.abs()) * t * (1.0 - c * c).max(0.0).sqrt() / c > MAX_EXPANSION_SHIFT * edge
}

/// Refuse a model definition that ccx would misread, naming the line: a `*STEP` (the morph
/// step's model-level cards must come before any step), or a numeric field over 20
/// characters — ccx reads each data field into 20 characters and **silently truncates**
/// longer numbers (measured on 2.20: `-2.000000000000000000e-1` is read as -2.0; other cut
/// numbers fail with `*ERROR reading`). `max_field`: `Some(20)` for ccx, `None` for solvers
/// without that limit.
pub fn check_model_deck(model_deck: &str, max_field: Option<usize>) -> Result<(), SolveError> {
    let mut free_text = false;
    for (k, line) in model_deck.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with("**") {
            continue;
        }
        if t.starts_with('*') {
            let kw: String = t.chars().take_while(|&c| c != ',').filter(|c| !c.is_whitespace()).collect();
            if kw.eq_ignore_ascii_case("*STEP") {
                return Err(SolveError::ModelRefused(format!(
                    "model definition line {}: *STEP found; the model deck must end before the first step",
                    k + 1
                )));
            }
            free_text = kw.eq_ignore_ascii_case("*HEADING");
            continue;
        }
        let Some(max_field) = max_field else { continue };
        if free_text {
            continue;
        }
        for field in t.split(',') {
            let f: String = field.chars().filter(|c| !c.is_whitespace()).collect();
            let numeric = f.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '+' || c == '.');
            if numeric && f.len() > max_field {
                return Err(SolveError::ModelRefused(format!(
                    "model definition line {}: field {f:?} has {} characters; ccx reads {max_field} and \
                     would silently truncate it (write at most 13 significant digits)",
                    k + 1,
                    f.len()
                )));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two 1 × 1 quads folded 90° along x = 0 (nodes 2 and 5 on the fold), shell thickness `t`
    /// with the reference surface on one face (`OFFSET=0.5`).
    fn fold(t: f64) -> (FeModel, Vec<[f64; 3]>) {
        let coords = vec![[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 1.0]];
        let mut m = FeModel { node_ids: (1..=6).collect(), coords, ..Default::default() };
        m.properties.push(crate::Property::Shell { thickness: t, material: None, offset: 0.5, opaque: false, elset: "E".into() });
        for (id, nodes) in [(1, vec![0, 1, 4, 3]), (2, vec![1, 2, 5, 4])] {
            m.elements.push(crate::Element { id, type_name: "S4".into(), family: crate::ElementFamily::Shell4, nodes, property: Some(0) });
        }
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let normals = vec![[0.0, 0.0, -1.0], [s, 0.0, -s], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [s, 0.0, -s], [1.0, 0.0, 0.0]];
        (m, normals)
    }

    fn fold_normals(t: f64) -> Vec<String> {
        let (m, normals) = fold(t);
        let mut w = String::new();
        write_normals(&mut w, &m, &m.coords.clone(), &normals).unwrap();
        w.lines().filter(|l| l.split(", ").nth(1) == Some("2")).map(String::from).collect()
    }

    #[test]
    fn a_thin_fold_gets_the_averaged_normal_and_a_thick_one_its_elements_own() {
        // 0.1 thick: the 45° tilt shifts the solid's faces by 0.1, under a quarter of the edge
        let s = num(std::f64::consts::FRAC_1_SQRT_2);
        assert_eq!(fold_normals(0.1), vec![format!("1, 2, -{s}, 0., {s}"), format!("2, 2, -{s}, 0., {s}")]);
        // 1.0 thick: it would shift them by a whole edge; each element keeps its own normal
        assert_eq!(fold_normals(1.0), vec![format!("1, 2, 0., 0., {}", num(1.0)), format!("2, 2, {}, 0., 0.", num(-1.0))]);
    }

    /// One S4 of thickness `t` (OFFSET 0.5) on `coords`, and its corner normals.
    fn one_quad(coords: Vec<[f64; 3]>, t: f64) -> (FeModel, Vec<[f64; 3]>) {
        let mut m = FeModel { node_ids: (1..=4).collect(), coords, ..Default::default() };
        m.properties.push(crate::Property::Shell { thickness: t, material: None, offset: 0.5, opaque: false, elset: "E".into() });
        m.elements.push(crate::Element {
            id: 9,
            type_name: "S4".into(),
            family: crate::ElementFamily::Shell4,
            nodes: vec![0, 1, 2, 3],
            property: Some(0),
        });
        let normals = (0..4).map(|k| corner_normal(&m.coords, &m.elements[0].nodes, k)).collect();
        (m, normals)
    }

    #[test]
    fn a_thick_warped_quad_expands_along_its_face_normal() {
        let warped = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.4], [1.0, 1.0, 0.0], [0.0, 1.0, 0.4]];
        // thin: each corner keeps its own normal
        let (m, normals) = one_quad(warped.clone(), 0.05);
        assert_eq!(inverted_expansions(&m, &m.coords, &normals), Vec::<i64>::new());
        assert!(element_normals(&m, &m.elements[0], &m.coords, &normals).iter().all(|n| n[2] < 0.99));
        // thick: the corner normals would fold its solid over (a grip of the public bottle
        // deck, 0.6 mm elements of a 1 mm sheet); the face normal at every corner does not
        let (m, normals) = one_quad(warped, 3.0);
        let corners: Vec<[f64; 3]> = (0..4).map(|k| written_normal(&m, &m.elements[0], &m.coords, k, normals[k])).collect();
        assert!(!expands_positive(&m, &m.elements[0], &m.coords, 0.5, &corners));
        assert_eq!(element_normals(&m, &m.elements[0], &m.coords, &normals), vec![[0.0, 0.0, 1.0]; 4]);
        assert_eq!(inverted_expansions(&m, &m.coords, &normals), Vec::<i64>::new());
    }

    #[test]
    fn largest_component_first_and_d_on_the_dummy() {
        let e = normal_equation(7, [0.1449, -0.5642, 0.8128], 0.25, &HashSet::new()).unwrap();
        assert_eq!(e.terms.iter().map(|t| t.1).collect::<Vec<_>>(), vec![3, 2, 1]);
        let l = (0.1449f64.powi(2) + 0.5642f64.powi(2) + 0.8128f64.powi(2)).sqrt();
        assert!((e.terms[0].2 - 0.8128 / l).abs() < 1e-15);
        assert_eq!(e.dummy_coefficient, Some(-0.25));
        let zero = normal_equation(7, [0.0, 0.0, -2.0], 0.0, &HashSet::new()).unwrap();
        assert_eq!(zero.terms, vec![(7, 3, -1.0)]);
        assert_eq!(zero.dummy_coefficient, None);
    }

    #[test]
    fn dependent_dof_of_a_model_equation_is_avoided() {
        let taken: HashSet<(i64, u8)> = [(7, 3)].into_iter().collect();
        let e = normal_equation(7, [0.1, -0.5, 0.8], 1.0, &taken).unwrap();
        assert_eq!(e.terms[0].1, 2);
        let all: HashSet<(i64, u8)> = [(7, 1), (7, 2), (7, 3)].into_iter().collect();
        assert!(normal_equation(7, [0.1, -0.5, 0.8], 1.0, &all).is_err());
    }

    #[test]
    fn over_long_numbers_in_the_model_are_refused() {
        let ok = "*HEADING\n a heading with a very long free text 0.1234567890123456789012345\n*NODE\n1, -1.234567890123e-300, 0., 0.\n";
        check_model_deck(ok, Some(20)).unwrap();
        let step = "*NODE\n1, 0., 0., 0.\n * step , name=old\n*STATIC\n";
        assert!(check_model_deck(step, None).unwrap_err().to_string().contains("line 3: *STEP"));
        let bad = "*NODE\n1, 0., 0., 0.\n** comment -0.12345678901234567890123\n2, -2.000000000000000000e-1, 0., 0.\n";
        let e = check_model_deck(bad, Some(20)).unwrap_err().to_string();
        check_model_deck(bad, None).unwrap();
        assert!(e.contains("line 4") && e.contains("24 characters"), "{e}");
    }

    #[test]
    fn numbers_fit_ccx_fields() {
        for x in [-1.234567890123456e-300, 1.0, -0.5, 123456789.0, f64::MIN_POSITIVE] {
            assert!(num(x).len() <= 20, "{}", num(x));
            assert_eq!(num(x).parse::<f64>().unwrap(), format!("{x:.12e}").parse::<f64>().unwrap());
        }
    }
}
