//! The morph load case's decisive check: perimeter nodes get a full rigid motion, interior
//! nodes only its normal component; the exact answer is that rigid motion everywhere
//! (tangential part included), which must come out to 1e-8 mm.

use twinmorph_builtin::case::StaticCase;
use twinmorph_builtin::engine::Engine;
use twinmorph_builtin::meshgen::{distorted, grid, regular, GridSpec};
use twinmorph_solver_api::{FeModel, LoadCase, Prescribed};

const A: [f64; 3] = [0.3, -0.2, 0.5];
const W: [f64; 3] = [0.002, -0.003, 0.004];

fn rigid(x: [f64; 3]) -> [f64; 3] {
    let c = [W[1] * x[2] - W[2] * x[1], W[2] * x[0] - W[0] * x[2], W[0] * x[1] - W[1] * x[0]];
    [A[0] + c[0], A[1] + c[1], A[2] + c[2]]
}

/// A rotation with no zero entries, so that every normal has three non-zero components.
fn rotate(p: [f64; 3]) -> [f64; 3] {
    let (a, b, c) = (0.4f64, -0.7f64, 1.1f64);
    let rx = |p: [f64; 3]| [p[0], a.cos() * p[1] - a.sin() * p[2], a.sin() * p[1] + a.cos() * p[2]];
    let ry = |p: [f64; 3]| [b.cos() * p[0] + b.sin() * p[2], p[1], -b.sin() * p[0] + b.cos() * p[2]];
    let rz = |p: [f64; 3]| [c.cos() * p[0] - c.sin() * p[1], c.sin() * p[0] + c.cos() * p[1], p[2]];
    let q = rz(ry(rx(p)));
    [q[0] + 50.0, q[1] - 20.0, q[2] + 10.0]
}

fn run(m: &FeModel, spec: &GridSpec, normal: &dyn Fn(u32) -> [f64; 3], every: usize, engine: &mut Engine) -> f64 {
    let mut lc = LoadCase::default();
    for j in 0..=spec.ny {
        for i in 0..=spec.nx {
            let n = (j * (spec.nx + 1) + i) as u32;
            let u = rigid(m.coords[n as usize]);
            if i == 0 || j == 0 || i == spec.nx || j == spec.ny {
                lc.prescribed.push((n, Prescribed::Vector(u)));
            } else if (i + 2 * j) % every == 0 {
                let nv = normal(n);
                lc.prescribed.push((n, Prescribed::Normal { normal: nv, value: nv[0] * u[0] + nv[1] * u[1] + nv[2] * u[2] }));
            }
        }
    }
    let sol = engine.solve(m, &StaticCase::from_load_case(&lc)).unwrap();
    let mut err = 0.0f64;
    for (n, u) in sol.u.iter().enumerate() {
        let r = rigid(m.coords[n]);
        for k in 0..3 {
            err = err.max((u[k] - r[k]).abs());
        }
        for k in 0..3 {
            err = err.max((u[3 + k] - W[k]).abs() * 100.0); // rotations, scaled to mm at 100 mm
        }
    }
    err
}

#[test]
fn curved_patch_reproduces_rigid_motion() {
    let r = 200.0;
    let arc = 60f64.to_radians();
    let map = |u: f64, v: f64| {
        let t = arc * (v - 0.5);
        rotate([100.0 * u, r * t.sin(), r * t.cos() - r])
    };
    for triangles in [false, true] {
        for amp in [0.0, 0.3] {
            let spec = GridSpec { nx: 16, ny: 16, triangles, young: 210e3, poisson: 0.3, thickness: 1.0 };
            let m = if amp == 0.0 { grid(&spec, map, regular) } else { grid(&spec, map, distorted(spec, amp)) };
            // analytic normal from the undistorted parameterisation: radial direction
            let normal = |n: u32| {
                let p = m.coords[n as usize];
                // invert the rigid placement: normal = rotated (0, sin t, cos t)
                let o = rotate([0.0, 0.0, -r]);
                let ax = {
                    let e = rotate([1.0, 0.0, -r]);
                    [e[0] - o[0], e[1] - o[1], e[2] - o[2]]
                };
                let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
                let s = d[0] * ax[0] + d[1] * ax[1] + d[2] * ax[2];
                let rad = [d[0] - s * ax[0], d[1] - s * ax[1], d[2] - s * ax[2]];
                let l = (rad[0] * rad[0] + rad[1] * rad[1] + rad[2] * rad[2]).sqrt();
                [rad[0] / l, rad[1] / l, rad[2] / l]
            };
            let mut engine = Engine::new(2);
            for every in [1, 3] {
                let err = run(&m, &spec, &normal, every, &mut engine);
                eprintln!("curved patch tri={triangles} distort={amp} every={every}: max error {err:.2e} mm");
                assert!(err < 1e-8, "rigid motion not reproduced: {err:.3e} mm");
            }
        }
    }
}

#[test]
fn bent_sheet_reproduces_rigid_motion() {
    // 30 mm flange, 90° bend of radius 3 mm (6 elements), 30 mm flange; 40 mm wide
    let (l1, rb, l2) = (30.0, 3.0, 30.0);
    let arc = rb * std::f64::consts::FRAC_PI_2;
    let total = l1 + arc + l2;
    let profile = move |s: f64| -> ([f64; 2], [f64; 2]) {
        if s <= l1 {
            ([s, 0.0], [0.0, 1.0])
        } else if s <= l1 + arc {
            let t = (s - l1) / rb;
            ([l1 + rb * t.sin(), rb - rb * t.cos()], [-t.sin(), t.cos()])
        } else {
            ([l1 + rb, rb + (s - l1 - arc)], [-1.0, 0.0])
        }
    };
    // parameter breakpoints so that elements end exactly at the tangent lines
    let (n1, nb, n2) = (10usize, 6usize, 10usize);
    let nx = n1 + nb + n2;
    let s_of = move |u: f64| {
        let i = u * nx as f64;
        if i <= n1 as f64 {
            l1 * i / n1 as f64
        } else if i <= (n1 + nb) as f64 {
            l1 + arc * (i - n1 as f64) / nb as f64
        } else {
            l1 + arc + l2 * (i - (n1 + nb) as f64) / n2 as f64
        }
    };
    assert!((s_of(1.0) - total).abs() < 1e-12);
    let map = move |u: f64, v: f64| {
        let (p, _) = profile(s_of(u));
        rotate([p[0], 40.0 * v, p[1]])
    };
    for triangles in [false, true] {
        let spec = GridSpec { nx, ny: 8, triangles, young: 210e3, poisson: 0.3, thickness: 1.0 };
        let m = grid(&spec, map, regular);
        let normal = |n: u32| {
            let i = n as usize % (nx + 1);
            let (_, nv) = profile(s_of(i as f64 / nx as f64));
            let o = rotate([0.0; 3]);
            let e = rotate([nv[0], 0.0, nv[1]]);
            [e[0] - o[0], e[1] - o[1], e[2] - o[2]]
        };
        let mut engine = Engine::new(1);
        for every in [1, 2] {
            let err = run(&m, &spec, &normal, every, &mut engine);
            eprintln!("bent sheet tri={triangles} every={every}: max error {err:.2e} mm");
            assert!(err < 1e-8, "rigid motion not reproduced: {err:.3e} mm");
        }
    }
}
