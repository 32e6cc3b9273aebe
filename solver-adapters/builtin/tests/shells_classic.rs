//! Scordelis–Lo roof and pinched cylinder (MacNeal & Harder 1985; Belytschko et al. 1985),
//! quads and triangles, regular and distorted meshes.

mod common;
use common::{ratio_ok, Supports};
use twinmorph_builtin::engine::Engine;
use twinmorph_builtin::meshgen::{distorted, grid, node, surface_load, GridSpec};

/// Quarter roof: x ∈ [0, 25] from the diaphragm to mid-span, θ ∈ [0, 40°] from the crown.
fn scordelis(n: usize, triangles: bool, distort: f64) -> f64 {
    let spec = GridSpec { nx: n, ny: n, triangles, young: 4.32e8, poisson: 0.0, thickness: 0.25 };
    let r = 25.0;
    let th = 40f64.to_radians();
    let map = |u: f64, v: f64| [25.0 * u, r * (th * v).sin(), r * (th * v).cos()];
    let m = grid(&spec, map, distorted(spec, distort));
    let mut s = Supports::default();
    for k in 0..=n {
        s.fix(node(&spec, 0, k), &[1, 2, 3]); // diaphragm
        s.fix(node(&spec, n, k), &[0, 4, 5]); // symmetry x = L/2
        s.fix(node(&spec, k, 0), &[1, 3, 5]); // symmetry at the crown
    }
    let case = s.case(surface_load(&m, [0.0, 0.0, -90.0]));
    let sol = Engine::new(1).solve(&m, &case).unwrap();
    -sol.u[node(&spec, n, n) as usize][2]
}

#[test]
fn scordelis_lo_roof() {
    // MITC4 converges to ≈0.3024 from slightly above at 16×16 (the deep-shell value is 0.3086)
    ratio_ok("Scordelis-Lo Q 16x16", scordelis(16, false, 0.0), 0.3024, 0.03);
    ratio_ok("Scordelis-Lo Q 16x16 distorted", scordelis(16, false, 0.25), 0.3024, 0.04);
    ratio_ok("Scordelis-Lo T 16x16", scordelis(16, true, 0.0), 0.3024, 0.04);
    ratio_ok("Scordelis-Lo T 16x16 distorted", scordelis(16, true, 0.25), 0.3024, 0.05);
}

/// Octant of the pinched cylinder with rigid end diaphragms: x ∈ [0, 300], θ ∈ [0, 90°].
fn pinched_cylinder(n: usize, triangles: bool, distort: f64) -> f64 {
    let spec = GridSpec { nx: n, ny: n, triangles, young: 3e6, poisson: 0.3, thickness: 3.0 };
    let r = 300.0;
    let map = |u: f64, v: f64| {
        let t = std::f64::consts::FRAC_PI_2 * v;
        [300.0 * u, r * t.sin(), r * t.cos()]
    };
    let m = grid(&spec, map, distorted(spec, distort));
    let mut s = Supports::default();
    for k in 0..=n {
        s.fix(node(&spec, 0, k), &[1, 2, 3]); // diaphragm
        s.fix(node(&spec, n, k), &[0, 4, 5]); // symmetry x = L/2
        s.fix(node(&spec, k, 0), &[1, 3, 5]); // symmetry y = 0
        s.fix(node(&spec, k, n), &[2, 3, 4]); // symmetry z = 0
    }
    let load = node(&spec, n, 0);
    let case = s.case(vec![(load, [0.0, 0.0, -0.25, 0.0, 0.0, 0.0])]);
    let sol = Engine::new(1).solve(&m, &case).unwrap();
    -sol.u[load as usize][2]
}

#[test]
fn pinched_cylinder_with_diaphragms() {
    // reference 1.8248e-5; MITC4 converges from below (0.93 at 16×16, 0.99 at 32×32)
    ratio_ok("pinched cylinder Q 32x32", pinched_cylinder(32, false, 0.0), 1.8248e-5, 0.03);
    ratio_ok("pinched cylinder Q 32x32 distorted", pinched_cylinder(32, false, 0.2), 1.8248e-5, 0.05);
    ratio_ok("pinched cylinder T 32x32", pinched_cylinder(32, true, 0.0), 1.8248e-5, 0.06);
}
