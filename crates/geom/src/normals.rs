//! Vertex normals by corner-angle weighting (trimesh's `weighted_vertex_normals`, Thürrner &
//! Wüthrich 1998) for triangle and quad faces, and face normals by Newell's method.

use crate::vec::{add, angle, cross, normalize, sub, V3};

/// Unit normal of a planar or warped polygon by Newell's method (for a triangle the cross
/// product of two edges, for a quad the cross product of the diagonals); `None` if degenerate.
pub fn face_normal(coords: &[V3], face: &[u32]) -> Option<V3> {
    let n = face.len();
    let mut acc = [0.0; 3];
    for i in 0..n {
        let p = coords[face[i] as usize];
        let q = coords[face[(i + 1) % n] as usize];
        acc[0] += (p[1] - q[1]) * (p[2] + q[2]);
        acc[1] += (p[2] - q[2]) * (p[0] + q[0]);
        acc[2] += (p[0] - q[0]) * (p[1] + q[1]);
    }
    normalize(acc)
}

/// Vertex normals: Σ over incident faces of (corner angle at the vertex) × (unit face normal),
/// normalised. Corner angle = `atan2(|e1×e2|, e1·e2)` with `e1`, `e2` the two face edges leaving
/// the vertex. Faces without a valid normal are skipped; a vertex whose corner angles are all
/// zero gets weight 1 per face (as trimesh does). Vertices on no valid face get `[0, 0, 0]`.
///
/// Faces are lists of vertex indices (3 or 4, any polygon works); indices must be in range.
pub fn vertex_normals<F: AsRef<[u32]> + Sync>(coords: &[V3], faces: &[F]) -> Vec<V3> {
    use rayon::prelude::*;
    // normals and corner angles in parallel, their sums in face order (the bits of one loop)
    let normal: Vec<Option<V3>> = faces.par_iter().map(|f| face_normal(coords, f.as_ref())).collect();
    let weights: Vec<f64> = faces
        .par_iter()
        .zip(&normal)
        .flat_map_iter(|(f, n)| {
            let f = f.as_ref();
            let k = if n.is_some() { f.len() } else { 0 };
            (0..k).map(move |i| {
                let p = coords[f[i] as usize];
                let w = angle(sub(coords[f[(i + 1) % k] as usize], p), sub(coords[f[(i + k - 1) % k] as usize], p));
                if w.is_finite() {
                    w
                } else {
                    0.0
                }
            })
        })
        .collect();
    let mut sum = vec![[0.0; 3]; coords.len()];
    let mut plain = vec![[0.0; 3]; coords.len()];
    let mut wsum = vec![0.0f64; coords.len()];
    let mut weight = weights.iter();
    for (f, n) in faces.iter().zip(&normal) {
        let Some(n) = *n else { continue };
        for (&v, &w) in f.as_ref().iter().zip(weight.by_ref()) {
            let v = v as usize;
            sum[v] = add(sum[v], [n[0] * w, n[1] * w, n[2] * w]);
            plain[v] = add(plain[v], n);
            wsum[v] += w;
        }
    }
    sum.par_iter()
        .zip(&plain)
        .zip(&wsum)
        .map(|((s, p), &w)| {
            let v = if w > 0.0 { *s } else { *p };
            normalize(v).unwrap_or([0.0; 3])
        })
        .collect()
}

/// Unit normal of a triangle `(a, b, c)` (right-hand rule), `None` if degenerate.
pub fn triangle_normal(a: V3, b: V3, c: V3) -> Option<V3> {
    normalize(cross(sub(b, a), sub(c, a)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_corner_is_diagonal() {
        // three faces of a unit cube around the origin, outward normals -x, -y, -z
        let c = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0]];
        let faces: Vec<Vec<u32>> = vec![vec![0, 2, 4, 1], vec![0, 3, 5, 2], vec![0, 1, 6, 3]];
        let n = vertex_normals(&c, &faces);
        let s = -1.0 / 3f64.sqrt();
        for k in 0..3 {
            assert!((n[0][k] - s).abs() < 1e-12, "{:?}", n[0]);
        }
    }

    #[test]
    fn angle_weighting_not_area_weighting() {
        // vertex 0 shared by a 90° corner in the plane z=0 and a 45° corner in a tilted plane
        let c = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 10.0, 10.0]];
        let faces = vec![[0u32, 1, 2], [0, 3, 2]];
        let n = vertex_normals(&c, &faces);
        // face 0 normal +z (angle 90°), face 1 normal is along (-1,0,0)... compute expected directly
        let n0 = triangle_normal(c[0], c[1], c[2]).unwrap();
        let n1 = triangle_normal(c[0], c[3], c[2]).unwrap();
        let w0 = std::f64::consts::FRAC_PI_2;
        let w1 = std::f64::consts::FRAC_PI_4;
        let e = normalize(add([n0[0] * w0, n0[1] * w0, n0[2] * w0], [n1[0] * w1, n1[1] * w1, n1[2] * w1])).unwrap();
        for k in 0..3 {
            assert!((n[0][k] - e[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn planar_quad_equals_its_split() {
        let c = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.5, 1.0, 0.0], [0.0, 1.5, 0.0], [1.0, -1.0, 0.7]];
        let quads: Vec<Vec<u32>> = vec![vec![0, 1, 2, 3], vec![0, 4, 1]];
        let tris: Vec<Vec<u32>> = vec![vec![0, 1, 2], vec![0, 2, 3], vec![0, 4, 1]];
        let a = vertex_normals(&c, &quads);
        let b = vertex_normals(&c, &tris);
        for (x, y) in a.iter().zip(&b) {
            for k in 0..3 {
                assert!((x[k] - y[k]).abs() < 1e-12);
            }
        }
    }
}
