//! A rigid body whose reference node is free makes SPOOLES fill the matrix (a 401-node ring:
//! over 29 min, 13 s held). Such a job is solved with the references held, then superposed.

use crate::dat::DatBlock;
use crate::deck::PRINT_NSET;
use std::collections::HashMap;
use std::fmt::Write as _;
use twinmorph_geom::vec::{cross, norm, sub};
use twinmorph_solver_api::{inp_step, Displacements, Prescribed, SolveError, SolveJob};

/// Members from which a rigid body with a free reference is superposed rather than solved
/// directly: 27 members solved directly in 1.4 s, 401 in over 29 min (docs/SOLVERS.md).
pub const SUPERPOSED_MEMBERS: usize = 64;

/// Each unit step moves the body's members by this share of its size.
const UNIT: f64 = 1e-3;

/// A rigid body held at its reference and rotation nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldBody {
    /// Dense index of the reference node.
    pub reference: u32,
    pub rotation_id: i64,
    /// Dense indices of the members.
    pub members: Vec<u32>,
    /// Largest distance of a member from the reference (the lever of its rotations).
    pub size: f64,
}

fn nset(k: usize) -> String {
    format!("TWINMORPH_HELD_{k}")
}

/// The rigid bodies of the job to superpose: at least `min_members` members, a reference the
/// load case leaves free, and a rotation node that `model_deck` defines.
pub fn held_bodies(job: &SolveJob<'_>, model_deck: &str, min_members: usize) -> Vec<HeldBody> {
    let model = job.model;
    let prescribed: std::collections::HashSet<u32> = job.load.prescribed.iter().map(|(i, _)| *i).collect();
    let rotations = inp_step::rotation_node_ids(model);
    let mut bodies = Vec::new();
    for (c, rot) in model.couplings.iter().zip(rotations) {
        let Some(rot) = rot else { continue };
        // a rotation node the ccx job adds is there only where the model deck names it
        let defined = c.rotation.is_some() || model_deck.contains(&format!("ROT NODE={rot}"));
        if !c.rigid_body || c.nodes.len() < min_members || prescribed.contains(&c.reference) || !defined {
            continue;
        }
        let at = job.coords[c.reference as usize];
        let size = c.nodes.iter().map(|&m| norm(sub(job.coords[m as usize], at))).fold(0.0, f64::max);
        // members all at the reference (a degenerate body) still need a translation to move
        bodies.push(HeldBody { reference: c.reference, rotation_id: rot, members: c.nodes.clone(), size: size.max(1e-3) });
    }
    bodies
}

/// The held DOFs (node id, DOF, unit value): per body its reference's translations, then
/// its rotation node's.
fn held_dofs(job: &SolveJob<'_>, bodies: &[HeldBody]) -> Vec<(i64, u8, f64)> {
    let mut dofs = Vec::new();
    for b in bodies {
        let id = job.model.node_ids[b.reference as usize];
        dofs.extend((1..=3).map(|d| (id, d, UNIT * b.size)));
        dofs.extend((1..=3).map(|d| (b.rotation_id, d, UNIT)));
    }
    dofs
}

/// The morph step with the bodies held, then one step per held DOF moved by its unit with
/// every other BC at zero; each step prints `U` and the members' forces.
pub fn steps(job: &SolveJob<'_>, bodies: &[HeldBody]) -> Result<String, SolveError> {
    let mut head = String::new();
    let mut prints = String::new();
    for (k, b) in bodies.iter().enumerate() {
        let _ = writeln!(head, "*NSET, NSET={}", nset(k));
        for chunk in b.members.chunks(16) {
            let ids: Vec<String> = chunk.iter().map(|&m| job.model.node_ids[m as usize].to_string()).collect();
            let _ = writeln!(head, "{},", ids.join(", "));
        }
        let _ = writeln!(prints, "*NODE PRINT, NSET={}, GLOBAL=YES, TOTALS=NO\nRF", nset(k));
    }
    let dofs = held_dofs(job, bodies);
    let held = |moved: Option<usize>| -> String {
        let value = |j: usize, unit: f64| if Some(j) == moved { inp_step::num(unit) } else { "0.".into() };
        dofs.iter().enumerate().map(|(j, &(id, d, unit))| format!("{id}, {d}, {d}, {}\n", value(j, unit))).collect()
    };
    let mut text = head;
    text.push_str(&inp_step::morph_step_with(job, &held(None), &prints)?);
    let mut homogeneous = String::new();
    for (i, p) in &job.load.prescribed {
        if let Prescribed::Vector(_) = p {
            let _ = writeln!(homogeneous, "{}, 1, 3, 0.", job.model.node_ids[*i as usize]);
        }
    }
    if inp_step::uses_dummy(job.load) {
        let _ = writeln!(homogeneous, "{}, 1, 1, 0.", inp_step::dummy_node_id(job.model));
    }
    for j in 0..dofs.len() {
        let _ = write!(text, "*STEP\n*STATIC\n*BOUNDARY, OP=NEW\n{homogeneous}{}", held(Some(j)));
        let _ = write!(text, "*NODE PRINT, NSET={PRINT_NSET}, GLOBAL=YES\nU\n{prints}*END STEP\n");
    }
    Ok(text)
}

/// The generalised force on each body in one step: the members' summed force, and their
/// moment about the reference over the body's size.
fn body_forces(job: &SolveJob<'_>, bodies: &[HeldBody], forces: &[&DatBlock]) -> Result<Vec<f64>, (usize, String)> {
    let index: HashMap<i64, usize> = job.model.node_ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    let mut g = Vec::with_capacity(6 * bodies.len());
    for (b, block) in bodies.iter().zip(forces) {
        let at = job.coords[b.reference as usize];
        let (mut f, mut m) = ([0.0; 3], [0.0; 3]);
        for r in &block.rows {
            let &i = index.get(&r.node).ok_or_else(|| (r.line, format!("node {} is not in the model", r.node)))?;
            let v = [r.values[0], r.values[1], r.values[2]];
            let mv = cross(sub(job.coords[i], at), v);
            (0..3).for_each(|k| (f[k], m[k]) = (f[k] + v[k], m[k] + mv[k] / b.size));
        }
        g.extend(f.into_iter().chain(m));
    }
    Ok(g)
}

/// The displacements of the free bodies' job from its `.dat` blocks: the held solution plus
/// the unit solutions that leave every body's members without a resultant force or moment.
pub fn superposed(job: &SolveJob<'_>, bodies: &[HeldBody], blocks: &[DatBlock]) -> Result<Displacements, (usize, String)> {
    let steps = 1 + 6 * bodies.len();
    let of_set =
        |kind: &str, set: &str| -> Vec<&DatBlock> { blocks.iter().filter(|b| b.kind == kind && b.set.eq_ignore_ascii_case(set)).collect() };
    let u_blocks = of_set("displacements", PRINT_NSET);
    let f_sets: Vec<Vec<&DatBlock>> = (0..bodies.len()).map(|k| of_set("forces", &nset(k))).collect();
    if u_blocks.len() != steps || f_sets.iter().any(|f| f.len() != steps) {
        return Err((0, format!("{steps} steps expected, each printing U and the held bodies' forces")));
    }
    let g: Vec<Vec<f64>> =
        (0..steps).map(|s| body_forces(job, bodies, &f_sets.iter().map(|f| f[s]).collect::<Vec<_>>())).collect::<Result<_, _>>()?;
    let n = steps - 1;
    let k = nalgebra::DMatrix::from_fn(n, n, |i, j| g[j + 1][i]);
    let rhs = nalgebra::DVector::from_iterator(n, g[0].iter().map(|v| -v));
    let svd = k.svd(true, true);
    // a rotation that moves no member (about the line of collinear members) has no stiffness
    let cut = 1e-9 * svd.singular_values.max();
    let q = svd.solve(&rhs, cut).map_err(|e| (0, format!("the held bodies' stiffness cannot be solved: {e}")))?;
    let mut u = crate::displacements_from_block(job, u_blocks[0])?.u;
    for (j, block) in u_blocks[1..].iter().enumerate() {
        let uj = crate::displacements_from_block(job, block)?.u;
        for (a, b) in u.iter_mut().zip(&uj) {
            (0..3).for_each(|c| a[c] += q[j] * b[c]);
        }
    }
    Ok(Displacements { u })
}
