//! Lap joints of two sheets joined by square spot welds: their geometry, and the shell model
//! with B31 welds that the solvers run (the solid reference is `examples/weld_reference.rs`).
#![allow(dead_code)]

use twinmorph_builtin::case::{NodeBc, StaticCase};
use twinmorph_builtin::{reactions, Engine};
use twinmorph_solver_api::{BeamProfile, Element, ElementFamily, FeModel, Material, Property};

pub const YOUNG: f64 = 210_000.0;
pub const POISSON: f64 = 0.3;
/// The pulled end's displacement, mm.
pub const DELTA: f64 = 0.01;

/// Sheet 0 spans x ∈ [0, length], sheet 1 x ∈ [length − overlap, 2·length − overlap]; both
/// y ∈ [0, width]. Sheet 0 lies under sheet 1. Square nuggets of side `nugget` sit at
/// x = length − overlap/2 and each y of `welds_y`.
#[derive(Debug, Clone)]
pub struct Joint {
    pub name: &'static str,
    pub t: [f64; 2],
    pub length: f64,
    pub overlap: f64,
    pub width: f64,
    pub nugget: f64,
    pub welds_y: Vec<f64>,
}

/// The far end of sheet 0 is clamped; the far end of sheet 1 moves by [`DELTA`] along x
/// (shear) or z (peel), its other DOFs held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pull {
    Shear,
    Peel,
}

impl Pull {
    pub fn dof(self) -> usize {
        match self {
            Pull::Shear => 0,
            Pull::Peel => 2,
        }
    }
}

/// The joints of the reference: one weld, unequal sheets with a larger weld, a seam of three.
pub fn joints() -> Vec<Joint> {
    let j = |name, t, length, overlap, width, nugget, welds_y| Joint { name, t, length, overlap, width, nugget, welds_y };
    vec![
        j("one weld", [1.0, 1.0], 50.0, 20.0, 20.0, 5.0, vec![10.0]),
        j("unequal sheets", [0.8, 1.5], 60.0, 24.0, 24.0, 6.0, vec![12.0]),
        j("seam of three", [1.0, 1.0], 50.0, 20.0, 60.0, 5.0, vec![10.0, 30.0, 50.0]),
    ]
}

impl Joint {
    pub fn weld_x(&self) -> f64 {
        self.length - self.overlap / 2.0
    }

    /// Sheet k's x range.
    pub fn span(&self, k: usize) -> (f64, f64) {
        let x0 = if k == 0 { 0.0 } else { self.length - self.overlap };
        (x0, x0 + self.length)
    }

    /// The z of sheet k's mid-surface (the sheets touch at z = t0).
    pub fn mid_z(&self, k: usize) -> f64 {
        if k == 0 {
            0.5 * self.t[0]
        } else {
            self.t[0] + 0.5 * self.t[1]
        }
    }

    /// The shell model on grids of size `h` (which must divide the dimensions and put the weld
    /// centres on nodes), with the clamped and the pulled nodes.
    pub fn shell(&self, h: f64) -> (FeModel, Vec<u32>, Vec<u32>) {
        let mut m = FeModel {
            materials: vec![Material { name: "STEEL".into(), young: Some(YOUNG), poisson: Some(POISSON), other_behaviours: vec![] }],
            ..Default::default()
        };
        let (nx, ny) = (steps(self.length, h), steps(self.width, h));
        let (mut fixed, mut pulled) = (Vec::new(), Vec::new());
        for k in 0..2 {
            let base = m.coords.len() as u32;
            let (x0, _) = self.span(k);
            for i in 0..=nx {
                for j in 0..=ny {
                    let dense = m.coords.len() as u32;
                    m.coords.push([x0 + h * i as f64, h * j as f64, self.mid_z(k)]);
                    match (k, i) {
                        (0, 0) => fixed.push(dense),
                        (1, i) if i == nx => pulled.push(dense),
                        _ => {}
                    }
                }
            }
            m.properties.push(Property::Shell {
                thickness: self.t[k],
                material: Some(0),
                offset: 0.0,
                opaque: false,
                elset: format!("SHEET{k}"),
            });
            let at = |i: usize, j: usize| base + (i * (ny + 1) + j) as u32;
            for i in 0..nx {
                for j in 0..ny {
                    let nodes = vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
                    push(&mut m, "S4", ElementFamily::Shell4, nodes, k as u32);
                }
            }
        }
        self.add_welds(&mut m, h, nx, ny);
        m.node_ids = (1..=m.coords.len() as i64).collect();
        (m, fixed, pulled)
    }

    fn add_welds(&self, m: &mut FeModel, h: f64, nx: usize, ny: usize) {
        m.properties.push(Property::Beam {
            profile: BeamProfile::Rect { a: self.nugget, b: self.nugget },
            material: Some(0),
            orientation: Some([1.0, 0.0, 0.0]),
            elset: "WELDS".into(),
        });
        let per_sheet = ((nx + 1) * (ny + 1)) as u32;
        let (x1, _) = self.span(1);
        for &y in &self.welds_y {
            let j = steps(y, h);
            let lower = (steps(self.weld_x(), h) * (ny + 1) + j) as u32;
            let upper = per_sheet + (steps(self.weld_x() - x1, h) * (ny + 1) + j) as u32;
            push(m, "B31", ElementFamily::Beam2, vec![lower, upper], 2);
        }
    }

    /// The load case of `pull` on the shell model's clamped and pulled nodes.
    pub fn case(fixed: &[u32], pulled: &[u32], pull: Pull) -> StaticCase {
        let mut bcs = Vec::new();
        for &n in fixed {
            bcs.push((n, NodeBc { frame: None, fixed: [Some(0.0); 6] }));
        }
        for &n in pulled {
            let mut bc = NodeBc { frame: None, fixed: [Some(0.0); 6] };
            bc.fixed[pull.dof()] = Some(DELTA);
            bcs.push((n, bc));
        }
        StaticCase { bcs, forces: vec![] }
    }

    /// The joint's stiffness in the built-in solver: the pulled end's force over [`DELTA`], N/mm.
    pub fn builtin_stiffness(&self, h: f64, pull: Pull) -> f64 {
        let (m, fixed, pulled) = self.shell(h);
        let u = Engine::new(2).solve(&m, &Joint::case(&fixed, &pulled, pull)).expect("built-in solve").u;
        let f = reactions::internal_forces(&m, &u).expect("internal forces");
        pulled.iter().map(|&n| f[n as usize][pull.dof()]).sum::<f64>() / DELTA
    }
}

/// Grid steps of size h over `len`, checked to be whole.
pub fn steps(len: f64, h: f64) -> usize {
    let n = (len / h).round();
    assert!((n * h - len).abs() < 1e-9 * len.max(1.0), "grid {h} does not divide {len}");
    n as usize
}

fn push(m: &mut FeModel, type_name: &str, family: ElementFamily, nodes: Vec<u32>, property: u32) {
    let id = m.elements.len() as i64 + 1;
    m.elements.push(Element { id, type_name: type_name.into(), family, nodes, property: Some(property) });
}
