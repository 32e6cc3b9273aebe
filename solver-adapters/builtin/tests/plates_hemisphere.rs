//! MacNeal–Harder patch tests (membrane and bending, also placed obliquely in space), the
//! pinched hemisphere with an 18° hole and Morley's 30° skew plate.
#![allow(clippy::needless_range_loop, clippy::type_complexity)]

mod common;
use common::{ratio_ok, Supports};
use twinmorph_builtin::case::{NodeBc, StaticCase};
use twinmorph_builtin::engine::Engine;
use twinmorph_builtin::meshgen::{distorted, grid, node, regular, surface_load, GridSpec};
use twinmorph_solver_api::{Element, ElementFamily, FeModel, Material, Property};

const PATCH_XY: [[f64; 2]; 8] =
    [[0.0, 0.0], [0.24, 0.0], [0.24, 0.12], [0.0, 0.12], [0.04, 0.02], [0.18, 0.03], [0.16, 0.08], [0.08, 0.08]];
const PATCH_QUADS: [[u32; 4]; 5] = [[0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7], [4, 5, 6, 7]];

/// Placement in space: a rotation with no zero entries (global = Q·local).
fn q() -> [[f64; 3]; 3] {
    let (a, b, c) = (0.4f64, -0.7f64, 1.1f64);
    let rx = [[1.0, 0.0, 0.0], [0.0, a.cos(), -a.sin()], [0.0, a.sin(), a.cos()]];
    let ry = [[b.cos(), 0.0, b.sin()], [0.0, 1.0, 0.0], [-b.sin(), 0.0, b.cos()]];
    let rz = [[c.cos(), -c.sin(), 0.0], [c.sin(), c.cos(), 0.0], [0.0, 0.0, 1.0]];
    let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
    };
    mul(rz, mul(ry, rx))
}

fn apply(q: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|k| q[i][k] * v[k]).sum())
}

fn patch_model(triangles: bool, rot: &[[f64; 3]; 3]) -> FeModel {
    let mut elements = Vec::new();
    for (k, qd) in PATCH_QUADS.iter().enumerate() {
        if triangles {
            elements.push(Element {
                id: 2 * k as i64 + 1,
                type_name: "S3".into(),
                family: ElementFamily::Shell3,
                nodes: vec![qd[0], qd[1], qd[2]],
                property: Some(0),
            });
            elements.push(Element {
                id: 2 * k as i64 + 2,
                type_name: "S3".into(),
                family: ElementFamily::Shell3,
                nodes: vec![qd[0], qd[2], qd[3]],
                property: Some(0),
            });
        } else {
            elements.push(Element {
                id: k as i64 + 1,
                type_name: "S4".into(),
                family: ElementFamily::Shell4,
                nodes: qd.to_vec(),
                property: Some(0),
            });
        }
    }
    FeModel {
        node_ids: (1..=8).collect(),
        coords: PATCH_XY.iter().map(|p| apply(rot, [p[0], p[1], 0.0])).collect(),
        elements,
        properties: vec![Property::Shell { thickness: 0.001, material: Some(0), offset: 0.0, opaque: false, elset: "E".into() }],
        materials: vec![Material { name: "M".into(), young: Some(1e6), poisson: Some(0.25), other_behaviours: vec![] }],
        ..Default::default()
    }
}

/// Exact local field (u, v, w, θx, θy, θz) of the membrane or the bending patch test.
fn field(bending: bool, p: [f64; 2]) -> [f64; 6] {
    let (x, y) = (p[0], p[1]);
    if bending {
        // w = 1e-3 (x² + xy + y²)/2, θx = w,y, θy = −w,x
        [0.0, 0.0, 1e-3 * (x * x + x * y + y * y) / 2.0, 1e-3 * (y + x / 2.0), -1e-3 * (x + y / 2.0), 0.0]
    } else {
        // u = 1e-3 (x + y/2), v = 1e-3 (y + x/2); ω = ½(v,x − u,y) = 0
        [1e-3 * (x + y / 2.0), 1e-3 * (y + x / 2.0), 0.0, 0.0, 0.0, 0.0]
    }
}

#[test]
fn patch_tests_membrane_and_bending() {
    for triangles in [false, true] {
        for rot in [[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], q()] {
            for bending in [false, true] {
                let m = patch_model(triangles, &rot);
                let bcs = (0..4u32)
                    .map(|n| {
                        let f = field(bending, PATCH_XY[n as usize]);
                        let (t, r) = (apply(&rot, [f[0], f[1], f[2]]), apply(&rot, [f[3], f[4], f[5]]));
                        (n, NodeBc { frame: None, fixed: [t[0], t[1], t[2], r[0], r[1], r[2]].map(Some) })
                    })
                    .collect();
                let sol = Engine::new(1).solve(&m, &StaticCase { bcs, forces: vec![] }).unwrap();
                let mut err = 0.0f64;
                for n in 4..8 {
                    let f = field(bending, PATCH_XY[n]);
                    let (t, r) = (apply(&rot, [f[0], f[1], f[2]]), apply(&rot, [f[3], f[4], f[5]]));
                    let want = if bending {
                        [t[0], t[1], t[2], r[0], r[1], r[2]]
                    } else {
                        [t[0], t[1], t[2], sol.u[n][3], sol.u[n][4], sol.u[n][5]]
                    };
                    for k in 0..6 {
                        err = err.max((sol.u[n][k] - want[k]).abs());
                    }
                }
                eprintln!("patch tri={triangles} bending={bending} rotated={}: max error {err:.2e}", rot[0][0] != 1.0);
                assert!(err < 1e-12, "patch test failed: {err:.3e}");
            }
        }
    }
}

/// Quarter hemisphere, polar angle 18°..90°, loads ±1 at the equator on the symmetry planes.
fn hemisphere(n: usize, triangles: bool, distort: f64) -> f64 {
    let spec = GridSpec { nx: n, ny: n, triangles, young: 6.825e7, poisson: 0.3, thickness: 0.04 };
    let map = |u: f64, v: f64| {
        let phi = (18.0 + 72.0 * u).to_radians();
        let th = std::f64::consts::FRAC_PI_2 * v;
        [10.0 * phi.sin() * th.cos(), 10.0 * phi.sin() * th.sin(), 10.0 * phi.cos()]
    };
    let m = grid(&spec, map, distorted(spec, distort));
    let mut s = Supports::default();
    for k in 0..=n {
        s.fix(node(&spec, k, 0), &[1, 3, 5]); // plane y = 0
        s.fix(node(&spec, k, n), &[0, 4, 5]); // plane x = 0
    }
    s.fix(node(&spec, 0, n / 2), &[2]); // rigid z translation
    let (a, b) = (node(&spec, n, 0), node(&spec, n, n));
    let case = s.case(vec![(a, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), (b, [0.0, -1.0, 0.0, 0.0, 0.0, 0.0])]);
    let sol = Engine::new(1).solve(&m, &case).unwrap();
    sol.u[a as usize][0]
}

#[test]
fn pinched_hemisphere() {
    ratio_ok("hemisphere Q 16x16", hemisphere(16, false, 0.0), 0.094, 0.03);
    ratio_ok("hemisphere Q 16x16 distorted", hemisphere(16, false, 0.2), 0.094, 0.04);
    ratio_ok("hemisphere T 32x32", hemisphere(32, true, 0.0), 0.094, 0.06);
}

/// Rhombic plate of side 1, 30° skew, t = 0.01, all edge translations fixed, q = 1.
fn morley(n: usize, triangles: bool) -> f64 {
    let spec = GridSpec { nx: n, ny: n, triangles, young: 3e7, poisson: 0.3, thickness: 0.01 };
    let c = 30f64.to_radians();
    let m = grid(&spec, |u, v| [u + v * c.cos(), v * c.sin(), 0.0], regular);
    let mut s = Supports::default();
    for k in 0..=n {
        for nd in [node(&spec, k, 0), node(&spec, k, n), node(&spec, 0, k), node(&spec, n, k)] {
            s.fix(nd, &[0, 1, 2]);
        }
    }
    let case = s.case(surface_load(&m, [0.0, 0.0, -1.0]));
    let sol = Engine::new(1).solve(&m, &case).unwrap();
    -sol.u[node(&spec, n / 2, n / 2) as usize][2]
}

#[test]
fn morley_skew_plate() {
    // Morley (1963): w_c = 4.08e-4 qL⁴/D (= 1.485e-4 here; also quoted so in the CATIA
    // verification manual); the obtuse-corner singularity makes convergence slow
    let d = 3e7 * 0.01f64.powi(3) / (12.0 * (1.0 - 0.09));
    let w_ref = 4.08e-4 / d;
    // quads converge from below (0.875, 0.940, 0.990, 1.017 at 8…64), triangles from above
    // (1.114, 1.042, 1.024, 1.016); the ≈1.5 % excess is the Mindlin soft simple support
    ratio_ok("Morley Q 32x32", morley(32, false), w_ref, 0.03);
    ratio_ok("Morley T 32x32", morley(32, true), w_ref, 0.04);
    ratio_ok("Morley Q 64x64", morley(64, false), w_ref, 0.025);
    ratio_ok("Morley T 64x64", morley(64, true), w_ref, 0.025);
}
