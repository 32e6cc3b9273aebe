//! Shared helpers of the verification tests: per-DOF supports merged into node BCs, and lap joints.
#![allow(dead_code)]

pub mod lap_joint;

use std::collections::BTreeMap;
use twinmorph_builtin::case::{NodeBc, StaticCase};

#[derive(Default)]
pub struct Supports(BTreeMap<u32, NodeBc>);

impl Supports {
    /// Fixes the given global DOFs (0..6) of `node` to zero.
    pub fn fix(&mut self, node: u32, dofs: &[usize]) {
        let bc = self.0.entry(node).or_default();
        for &d in dofs {
            bc.fixed[d] = Some(0.0);
        }
    }

    pub fn case(self, forces: Vec<(u32, [f64; 6])>) -> StaticCase {
        StaticCase { bcs: self.0.into_iter().collect(), forces }
    }
}

pub fn ratio_ok(name: &str, got: f64, reference: f64, tol: f64) {
    let r = got / reference;
    eprintln!("{name}: {got:.6e} / reference {reference:.6e} = {r:.4}");
    assert!((r - 1.0).abs() <= tol, "{name}: ratio {r:.4} outside 1 ± {tol}");
}
