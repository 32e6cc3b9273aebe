//! MacNeal & Harder (1985) beam problems: straight cantilever (rectangular, trapezoidal and
//! parallelogram elements), curved beam and twisted beam, quads and triangles.
//! Tolerances are stated per case: regular meshes within a few per cent of the published
//! value; the skewed straight-beam meshes with the loose bands typical of 4-node elements.

mod common;
use common::{ratio_ok, Supports};
use twinmorph_builtin::engine::Engine;
use twinmorph_builtin::meshgen::{grid, node, regular, GridSpec};
use twinmorph_solver_api::FeModel;

/// Tip displacement along `dir` under a unit total force along `dir` spread over the tip
/// nodes (1/2n at the corners, 1/n inside), root clamped.
fn cantilever(m: &FeModel, spec: &GridSpec, dir: usize) -> f64 {
    let mut s = Supports::default();
    for j in 0..=spec.ny {
        s.fix(node(spec, 0, j), &[0, 1, 2, 3, 4, 5]);
    }
    let ny = spec.ny as f64;
    let forces = (0..=spec.ny)
        .map(|j| {
            let w = if j == 0 || j == spec.ny { 0.5 / ny } else { 1.0 / ny };
            let mut f = [0.0; 6];
            f[dir] = w;
            (node(spec, spec.nx, j), f)
        })
        .collect();
    let sol = Engine::new(1).solve(m, &s.case(forces)).unwrap();
    (0..=spec.ny).map(|j| sol.u[node(spec, spec.nx, j) as usize][dir]).sum::<f64>() / (ny + 1.0)
}

fn straight(shape: &str, triangles: bool) -> (FeModel, GridSpec) {
    let spec = GridSpec { nx: 6, ny: 1, triangles, young: 1e7, poisson: 0.3, thickness: 0.1 };
    // internal element boundaries skewed by ±45° over the 0.2 width (MacNeal–Harder fig. 2)
    let shape = shape.to_string();
    let m = grid(
        &spec,
        |u, v| [6.0 * u, 0.2 * v, 0.0],
        move |i, j, u, v| {
            if i == 0 || i == 6 {
                return (u, v);
            }
            let d = match shape.as_str() {
                "trapezoid" => {
                    if i % 2 == 0 {
                        0.1
                    } else {
                        -0.1
                    }
                }
                "parallelogram" => 0.1,
                _ => 0.0,
            };
            (u + if j == 0 { -d } else { d } / 6.0, v)
        },
    );
    (m, spec)
}

#[test]
fn straight_cantilever() {
    // in-plane bending of skewed 4-node elements is the classic weak spot (MacNeal–Harder:
    // trapezoidal QUAD4 ≈ 0.07); the bands state what this QM6 membrane achieves
    for (shape, tol_inplane) in [("rect", 0.03), ("trapezoid", 0.96), ("parallelogram", 0.45)] {
        let (m, spec) = straight(shape, false);
        ratio_ok(&format!("straight {shape} Q extension"), cantilever(&m, &spec, 0), 3.0e-5, 0.02);
        ratio_ok(&format!("straight {shape} Q in-plane"), cantilever(&m, &spec, 1), 0.1081, tol_inplane);
        ratio_ok(&format!("straight {shape} Q out-of-plane"), cantilever(&m, &spec, 2), 0.4321, 0.05);
    }
    let (m, spec) = straight("rect", true);
    ratio_ok("straight rect T extension", cantilever(&m, &spec, 0), 3.0e-5, 0.02);
    ratio_ok("straight rect T out-of-plane", cantilever(&m, &spec, 2), 0.4321, 0.05);
}

/// The OPT membrane converges to the in-plane bending answer from slightly above (the tip
/// load is lumped without drilling moments): 1.065, 1.017, 1.000, 0.998 at 6×1…48×8.
/// (The Allman membrane this replaced gave 0.22, 0.50, 0.78, 0.93.)
#[test]
fn triangle_in_plane_bending_converges() {
    for (k, tol) in [(1usize, 0.07), (2, 0.02), (4, 0.005), (8, 0.005)] {
        let spec = GridSpec { nx: 6 * k, ny: k, triangles: true, young: 1e7, poisson: 0.3, thickness: 0.1 };
        let m = grid(&spec, |u, v| [6.0 * u, 0.2 * v, 0.0], regular);
        ratio_ok(&format!("straight T in-plane {}x{k}", 6 * k), cantilever(&m, &spec, 1), 0.1081, tol);
    }
}

#[test]
fn curved_beam() {
    // 90° arc, radii 4.12–4.32, clamped at θ = 0, unit tip load radial (in-plane) or along z
    for triangles in [false, true] {
        let spec = GridSpec { nx: 6, ny: 1, triangles, young: 1e7, poisson: 0.25, thickness: 0.1 };
        let m = grid(
            &spec,
            |u, v| {
                let (t, r) = (std::f64::consts::FRAC_PI_2 * u, 4.12 + 0.2 * v);
                [r * t.cos(), r * t.sin(), 0.0]
            },
            regular,
        );
        let tag = if triangles { "T" } else { "Q" };
        // at the tip (θ = 90°) the radial direction is +y
        if !triangles {
            // 4-node elements are ≈ 0.85–0.95 on the 6×1 mesh (MacNeal–Harder table 4)
            ratio_ok("curved beam Q in-plane 6x1", cantilever(&m, &spec, 1), 0.08734, 0.15);
        }
        // DKT is a Kirchhoff plate: its torsion stiffness of the 0.1×0.2 strip misses the
        // transverse-shear edge effect, hence the wider band for triangles
        ratio_ok(&format!("curved beam {tag} out-of-plane 6x1"), cantilever(&m, &spec, 2), 0.5022, if triangles { 0.13 } else { 0.07 });
    }
    let spec = GridSpec { nx: 12, ny: 2, triangles: false, young: 1e7, poisson: 0.25, thickness: 0.1 };
    let m = grid(
        &spec,
        |u, v| {
            let (t, r) = (std::f64::consts::FRAC_PI_2 * u, 4.12 + 0.2 * v);
            [r * t.cos(), r * t.sin(), 0.0]
        },
        regular,
    );
    ratio_ok("curved beam Q in-plane 12x2", cantilever(&m, &spec, 1), 0.08734, 0.02);
    ratio_ok("curved beam Q out-of-plane 12x2", cantilever(&m, &spec, 2), 0.5022, 0.05);
}

fn twisted(t: f64, triangles: bool) -> (FeModel, GridSpec) {
    twisted_mesh(t, triangles, 12, 2)
}

fn twisted_mesh(t: f64, triangles: bool, nx: usize, ny: usize) -> (FeModel, GridSpec) {
    let spec = GridSpec { nx, ny, triangles, young: 29e6, poisson: 0.22, thickness: t };
    let m = grid(
        &spec,
        |u, v| {
            let a = std::f64::consts::FRAC_PI_2 * u;
            let s = 1.1 * (v - 0.5);
            [12.0 * u, s * a.cos(), s * a.sin()]
        },
        regular,
    );
    (m, spec)
}

#[test]
fn twisted_beam() {
    // root width along y, root normal along z
    for triangles in [false, true] {
        let tag = if triangles { "T" } else { "Q" };
        let (m, spec) = twisted(0.32, triangles);
        let tol = if triangles { 0.1 } else { 0.03 };
        ratio_ok(&format!("twisted {tag} load along root normal"), cantilever(&m, &spec, 2), 5.424e-3, tol);
        ratio_ok(&format!("twisted {tag} load along root width"), cantilever(&m, &spec, 1), 1.754e-3, tol);
    }
}

#[test]
fn twisted_beam_t005_simo() {
    // t = 0.05, P = 1: 1.390 (in-plane at the tip = along the root normal) / 0.3431, Simo et
    // al. 1989 as tabulated in the Abaqus Benchmarks Manual §2.3.7 (its S4: 1.391 / 0.3397 at
    // 12×2). Measured: quads 0.996 / 1.001 at 12×2; triangles 0.847 / 0.861 at 12×2,
    // 0.976 / 0.979 at 24×4, 0.996 / 0.998 at 48×8.
    for (triangles, nx, ny, tol) in [(false, 12, 2, 0.01), (true, 24, 4, 0.03)] {
        let (m, spec) = twisted_mesh(0.05, triangles, nx, ny);
        let tag = if triangles { "T" } else { "Q" };
        ratio_ok(&format!("t=0.05 twisted {tag} {nx}x{ny} along root normal"), cantilever(&m, &spec, 2), 1.390, tol);
        ratio_ok(&format!("t=0.05 twisted {tag} {nx}x{ny} along root width"), cantilever(&m, &spec, 1), 0.3431, tol);
    }
}

#[test]
fn thin_twisted_beam() {
    // t = 0.0032 with P = 1e-6 (Belytschko et al. 1989): 5.256e-3 / 1.294e-3. The values could
    // not be checked against the paper here; the quads agree with them to 0.2 % at 24×4 and
    // with the independently published t = 0.05 values (test above) to 0.4 %, which an error in
    // either would make unlikely. Flat DKT+OPT triangles lock here (0.11 at 12×2, 0.21 at 24×4,
    // 0.73 at 48×8): one facet's bending rotation is its kinked neighbour's drilling rotation,
    // which OPT ties to the membrane (∝ t, against bending ∝ t³). Measured: with OPT's drilling
    // parts removed (α_b = 0, higher-order stiffness × 1e-4) the 12×2 triangles give
    // 0.999 / 0.988 — at the price of a CST membrane's in-plane bending, so not taken. Only the
    // quads are held to the reference.
    let (m, spec) = twisted(0.0032, false);
    ratio_ok("thin twisted Q 12x2 load along root normal", 1e-6 * cantilever(&m, &spec, 2), 5.256e-3, 0.03);
    ratio_ok("thin twisted Q 12x2 load along root width", 1e-6 * cantilever(&m, &spec, 1), 1.294e-3, 0.03);
}
