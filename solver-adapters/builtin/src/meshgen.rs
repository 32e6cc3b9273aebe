//! Structured shell meshes for the verification suite, the benchmark and examples: a (u, v)
//! grid on [0,1]² mapped into 3-D, as quads or as triangles (each quad split in two).

use twinmorph_solver_api::{Element, ElementFamily, FeModel, Material, Property};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    pub nx: usize,
    pub ny: usize,
    pub triangles: bool,
    pub young: f64,
    pub poisson: f64,
    pub thickness: f64,
}

/// Node index of grid point (i, j), 0 ≤ i ≤ nx, 0 ≤ j ≤ ny.
pub fn node(spec: &GridSpec, i: usize, j: usize) -> u32 {
    (j * (spec.nx + 1) + i) as u32
}

/// A grid mapped by `f(u, v)`; `uv` optionally moves interior grid points in parameter space
/// (distorted meshes). Node ids are index + 1, one shell section, one material.
pub fn grid(spec: &GridSpec, f: impl Fn(f64, f64) -> [f64; 3], uv: impl Fn(usize, usize, f64, f64) -> (f64, f64)) -> FeModel {
    let mut coords = Vec::with_capacity((spec.nx + 1) * (spec.ny + 1));
    for j in 0..=spec.ny {
        for i in 0..=spec.nx {
            let (u, v) = uv(i, j, i as f64 / spec.nx as f64, j as f64 / spec.ny as f64);
            coords.push(f(u, v));
        }
    }
    let mut elements = Vec::new();
    let mut id = 1;
    for j in 0..spec.ny {
        for i in 0..spec.nx {
            let q = [node(spec, i, j), node(spec, i + 1, j), node(spec, i + 1, j + 1), node(spec, i, j + 1)];
            let mut push = |nodes: Vec<u32>, ty: &str, fam| {
                elements.push(Element { id, type_name: ty.into(), family: fam, nodes, property: Some(0) });
                id += 1;
            };
            if spec.triangles {
                // alternate the diagonal to avoid a directional bias
                if (i + j) % 2 == 0 {
                    push(vec![q[0], q[1], q[2]], "S3", ElementFamily::Shell3);
                    push(vec![q[0], q[2], q[3]], "S3", ElementFamily::Shell3);
                } else {
                    push(vec![q[0], q[1], q[3]], "S3", ElementFamily::Shell3);
                    push(vec![q[1], q[2], q[3]], "S3", ElementFamily::Shell3);
                }
            } else {
                push(q.to_vec(), "S4R", ElementFamily::Shell4);
            }
        }
    }
    FeModel {
        node_ids: (1..=coords.len() as i64).collect(),
        coords,
        elements,
        properties: vec![Property::Shell {
            thickness: spec.thickness,
            material: Some(0),
            offset: 0.0,
            opaque: false,
            elset: "EALL".into(),
        }],
        materials: vec![Material { name: "MAT".into(), young: Some(spec.young), poisson: Some(spec.poisson), other_behaviours: vec![] }],
        ..Default::default()
    }
}

/// Appends `other`'s nodes and elements to `m` (element ids raised by `id_offset`, node ids
/// renumbered 1..), sharing `m`'s section and material; returns the first appended node.
pub fn append(m: &mut FeModel, other: FeModel, id_offset: i64) -> u32 {
    let off = m.coords.len() as u32;
    m.coords.extend(other.coords);
    m.node_ids = (1..=m.coords.len() as i64).collect();
    for mut el in other.elements {
        el.id += id_offset;
        el.nodes.iter_mut().for_each(|n| *n += off);
        m.elements.push(el);
    }
    off
}

/// No distortion.
pub fn regular(_: usize, _: usize, u: f64, v: f64) -> (f64, f64) {
    (u, v)
}

/// A deterministic interior distortion of up to `amp` cell sizes (boundary points stay).
pub fn distorted(spec: GridSpec, amp: f64) -> impl Fn(usize, usize, f64, f64) -> (f64, f64) {
    move |i, j, u, v| {
        if i == 0 || j == 0 || i == spec.nx || j == spec.ny {
            return (u, v);
        }
        let h = (i * 7 + j * 13) as f64;
        (u + amp / spec.nx as f64 * (h * 0.7).sin(), v + amp / spec.ny as f64 * (h * 1.3).cos())
    }
}

/// Consistent nodal forces of a uniform surface load `q` (force per area, global vector).
pub fn surface_load(model: &FeModel, q: [f64; 3]) -> Vec<(u32, [f64; 6])> {
    let mut f = vec![[0.0; 6]; model.coords.len()];
    for e in &model.elements {
        let x: Vec<[f64; 3]> = e.nodes.iter().map(|&n| model.coords[n as usize]).collect();
        let tri_area = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
            let (u, v) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
            let w = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            0.5 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt()
        };
        let area = if x.len() == 4 { tri_area(x[0], x[1], x[2]) + tri_area(x[0], x[2], x[3]) } else { tri_area(x[0], x[1], x[2]) };
        let share = area / x.len() as f64;
        for &n in &e.nodes {
            for k in 0..3 {
                f[n as usize][k] += q[k] * share;
            }
        }
    }
    f.into_iter().enumerate().map(|(i, v)| (i as u32, v)).collect()
}
