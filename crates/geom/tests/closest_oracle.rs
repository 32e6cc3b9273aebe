//! Closest point and ray queries of `BvhIndex` against brute force and parry3d-f64 on random
//! meshes (height fields plus triangle soup with degenerate triangles), including queries
//! exactly on vertices and edges and far away.

use parry3d_f64::math::Vector as DVec3;
use parry3d_f64::query::PointQueryWithLocation;
use proptest::prelude::*;
use twinmorph_geom::closest::tri::{closest_on_triangle, ray_triangle};
use twinmorph_geom::{BruteForce, BvhIndex, ClosestPoint, QueryOptions, QueryOrder, TriMesh, V3};

const TOL: f64 = 1e-9;

fn mesh_strategy() -> impl Strategy<Value = TriMesh> {
    let grid = (2usize..12, 2usize..12, any::<u64>());
    let soup = prop::collection::vec(prop::array::uniform3(prop::array::uniform3(-20.0f64..20.0)), 0..30);
    (grid, soup, any::<bool>()).prop_map(|((nx, ny, seed), soup, degen)| {
        let mut rng = seed;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut v = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let x = i as f64 * 2.0 + (next() - 0.5);
                let y = j as f64 * 2.0 + (next() - 0.5);
                v.push([x, y, 3.0 * (x * 0.3).sin() * (y * 0.2).cos() + next()]);
            }
        }
        let mut f = Vec::new();
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let a = (j * nx + i) as u32;
                let (b, c, d) = (a + 1, a + nx as u32 + 1, a + nx as u32);
                if next() < 0.5 {
                    f.push([a, b, c]);
                    f.push([a, c, d]);
                } else {
                    f.push([a, b, d]);
                    f.push([b, c, d]);
                }
            }
        }
        for t in soup {
            let base = v.len() as u32;
            v.extend_from_slice(&t);
            f.push([base, base + 1, base + 2]);
        }
        if degen {
            // a collinear sliver and a point-triangle
            let base = v.len() as u32;
            v.extend_from_slice(&[[1.0, 1.0, 9.0], [2.0, 2.0, 9.0], [3.0, 3.0, 9.0], [5.0, -4.0, 2.0]]);
            f.push([base, base + 1, base + 2]);
            f.push([base + 3, base + 3, base + 3]);
        }
        TriMesh::new(v, f).unwrap()
    })
}

/// Queries: random near points, mesh vertices, points on edges, and far points.
fn queries(mesh: &TriMesh, raw: &[(f64, f64, f64, u8, u32, f64)]) -> Vec<V3> {
    raw.iter()
        .map(|&(x, y, z, kind, pick, t)| match kind % 4 {
            0 => [x, y, z],
            1 => mesh.vertices[pick as usize % mesh.vertices.len()],
            2 => {
                let f = mesh.faces[pick as usize % mesh.faces.len()];
                let (a, b) = (mesh.vertices[f[0] as usize], mesh.vertices[f[1] as usize]);
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])]
            }
            _ => [x * 1e3, y * 1e3, z * 1e3],
        })
        .collect()
}

fn parry_distance(mesh: &parry3d_f64::shape::TriMesh, p: V3) -> f64 {
    let q = DVec3::new(p[0], p[1], p[2]);
    let (proj, _) = mesh.project_local_point_and_get_location(q, false);
    (proj.point - q).length()
}

fn dist(a: V3, b: V3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn agrees_with_brute_force_and_parry(
        mesh in mesh_strategy(),
        raw in prop::collection::vec((-30.0f64..60.0, -30.0f64..60.0, -20.0f64..20.0, any::<u8>(), any::<u32>(), 0.0f64..1.0), 1..60),
        hint in any::<u32>(),
    ) {
        let index = BvhIndex::build(&mesh);
        let brute = BruteForce::new(&mesh);
        let pverts = mesh.vertices.iter().map(|p| DVec3::new(p[0], p[1], p[2])).collect();
        let parry = parry3d_f64::shape::TriMesh::new(pverts, mesh.faces.clone()).unwrap();
        let pts = queries(&mesh, &raw);
        let opts = QueryOptions::default();
        for &p in &pts {
            let h = index.closest(p, &opts, None).unwrap();
            let b = brute.closest(p, &opts, None).unwrap();
            prop_assert!((h.distance - b.distance).abs() <= TOL, "bvh {} brute {} at {:?}", h.distance, b.distance, p);
            let dp = parry_distance(&parry, p);
            prop_assert!((h.distance - dp).abs() <= TOL, "bvh {} parry {} at {:?}", h.distance, dp, p);
            // the hit is self-consistent: the point is where the barycentrics say, on that triangle
            let [a, bb, c] = mesh.triangle(h.tri as usize);
            let rec = [0, 1, 2].map(|k| h.bary[0] * a[k] + h.bary[1] * bb[k] + h.bary[2] * c[k]);
            prop_assert!(dist(rec, h.point) <= 1e-9 * (1.0 + dist(p, [0.0; 3])));
            prop_assert!((dist(p, h.point) - h.distance).abs() <= TOL);
            prop_assert!((h.bary.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            prop_assert!(h.bary.iter().all(|&w| w >= -1e-12));
            let (_, _, d2) = closest_on_triangle(p, a, bb, c);
            prop_assert!((d2.sqrt() - h.distance).abs() <= TOL);
            // the normal is a unit vector
            let nn = (h.normal[0].powi(2) + h.normal[1].powi(2) + h.normal[2].powi(2)).sqrt();
            prop_assert!((nn - 1.0).abs() < 1e-9 || nn == 0.0);
            // warm start does not change the answer
            let hh = index.closest(p, &opts, Some(hint % mesh.faces.len() as u32)).unwrap();
            prop_assert!((hh.distance - h.distance).abs() <= TOL);
            // max_dist: found iff within
            let md = QueryOptions { max_dist: 2.0 };
            match index.closest(p, &md, None) {
                Some(x) => prop_assert!(x.distance <= 2.0 && (x.distance - b.distance).abs() <= TOL),
                None => prop_assert!(b.distance > 2.0 - TOL),
            }
        }
        // batch (Morton order, parallel and not) equals single queries
        let order = QueryOrder::morton(&pts);
        let single: Vec<f64> = pts.iter().map(|&p| index.closest(p, &opts, None).unwrap().distance).collect();
        for par in [false, true] {
            let batch = index.closest_batch(&pts, &order, &opts, None, par);
            for (s, b) in single.iter().zip(&batch) {
                prop_assert_eq!(*s, b.unwrap().distance);
            }
        }
    }

    #[test]
    fn a_refitted_tree_answers_as_a_new_one(
        mesh in mesh_strategy(),
        raw in prop::collection::vec((-30.0f64..60.0, -30.0f64..60.0, -20.0f64..20.0, any::<u8>(), any::<u32>(), 0.0f64..1.0), 1..60),
        amplitude in prop_oneof![0.0f64..0.5, 0.5f64..40.0],
    ) {
        // small motions (a morph step) and large ones (a spoilt tree): the answers stay exact
        let moved: Vec<V3> = mesh
            .vertices
            .iter()
            .map(|p| [p[0] + amplitude * (p[1] * 0.7).sin(), p[1], p[2] + amplitude * (p[0] * 0.4).cos()])
            .collect();
        let refit = BvhIndex::build(&mesh).refit(&moved).unwrap();
        let moved_mesh = TriMesh::new(moved, mesh.faces.clone()).unwrap();
        let fresh = BvhIndex::build(&moved_mesh);
        let brute = BruteForce::new(&moved_mesh);
        prop_assert_eq!(refit.vertex_normals(), fresh.vertex_normals());
        let opts = QueryOptions::default();
        for p in queries(&moved_mesh, &raw) {
            let (r, f, b) = (refit.closest(p, &opts, None).unwrap(), fresh.closest(p, &opts, None).unwrap(), brute.closest(p, &opts, None).unwrap());
            prop_assert_eq!(r.distance, f.distance);
            prop_assert!((r.distance - b.distance).abs() <= TOL);
            let [a, bb, c] = moved_mesh.triangle(r.tri as usize);
            prop_assert!((closest_on_triangle(p, a, bb, c).2.sqrt() - r.distance).abs() <= TOL);
        }
        prop_assert!(BvhIndex::build(&mesh).refit(&moved_mesh.vertices[1..]).is_none());
    }

    #[test]
    fn ray_matches_brute_force(
        mesh in mesh_strategy(),
        rays in prop::collection::vec((prop::array::uniform3(-10.0f64..30.0), prop::array::uniform3(-1.0f64..1.0)), 1..40),
    ) {
        let index = BvhIndex::build(&mesh);
        for (o, d) in rays {
            let got = index.ray(o, d, -50.0, 50.0);
            let mut best: Option<f64> = None;
            for t in 0..mesh.faces.len() {
                let [a, b, c] = mesh.triangle(t);
                if let Some((tt, _)) = ray_triangle(o, d, a, b, c, -50.0, 50.0) {
                    if best.is_none_or(|x| tt.abs() < x.abs()) { best = Some(tt); }
                }
            }
            match (got, best) {
                (Some(g), Some(b)) => prop_assert!((g.t.abs() - b.abs()).abs() < 1e-12, "{} vs {}", g.t, b),
                (None, None) => {}
                (g, b) => prop_assert!(false, "bvh {:?} brute {:?}", g.map(|x| x.t), b),
            }
        }
    }
}

#[test]
fn edge_hit_normal_is_tie_independent() {
    // two triangles folded along the edge (0,0,0)-(1,0,0); a point straight above the edge
    // ties both faces; the normal must be the average of the two edge vertex normals.
    let m = TriMesh::new(vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1.0, -0.2], [0.5, -1.0, -0.2]], vec![[0, 1, 2], [1, 0, 3]]).unwrap();
    let idx = BvhIndex::build(&m);
    let h = idx.closest([0.5, 0.0, 1.0], &QueryOptions::default(), None).unwrap();
    assert!((h.distance - 1.0).abs() < 1e-12);
    let vn = m.vertex_normals();
    let e = twinmorph_geom::vec::normalize(twinmorph_geom::vec::add(vn[0], vn[1])).unwrap();
    for k in 0..3 {
        assert!((h.normal[k] - e[k]).abs() < 1e-12, "{:?} vs {:?}", h.normal, e);
    }
    assert!(h.normal[2] > 0.99);
}

#[test]
fn empty_mesh_and_non_finite_query() {
    let idx = BvhIndex::build(&TriMesh::default());
    assert!(idx.closest([0.0; 3], &QueryOptions::default(), None).is_none());
    let m = TriMesh::new(vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], vec![[0, 1, 2]]).unwrap();
    let idx = BvhIndex::build(&m);
    assert!(idx.closest([f64::NAN, 0.0, 0.0], &QueryOptions::default(), None).is_none());
    let h = idx.closest([0.2, 0.2, -3.0], &QueryOptions::default(), Some(99)).unwrap();
    assert!(dist(h.point, [0.2, 0.2, 0.0]) < 1e-15);
    assert!((h.distance - 3.0).abs() < 1e-15);
}

#[test]
fn deep_tree_matches_brute_force() {
    // 40k triangles (deep BVH, many leaves) of a folded sheet, queries near, on and far from it
    let n = 100usize;
    let mut v = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 * 0.5, j as f64 * 0.5);
            v.push([x, y, 6.0 * (x / 7.0).sin() + (y * y / 300.0)]);
        }
    }
    let mut f = Vec::new();
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            f.extend([[id(i, j), id(i + 1, j), id(i + 1, j + 1)], [id(i, j), id(i + 1, j + 1), id(i, j + 1)]]);
        }
    }
    // a second, overlapping copy shifted up by 0.3 mm: many near-ties between layers
    let off = v.len() as u32;
    let shifted: Vec<V3> = v.iter().map(|p| [p[0] + 0.1, p[1], p[2] + 0.3]).collect();
    v.extend(shifted);
    let extra: Vec<[u32; 3]> = f.iter().map(|t| t.map(|i| i + off)).collect();
    f.extend(extra);
    let mesh = TriMesh::new(v, f).unwrap();
    let index = BvhIndex::build(&mesh);
    let brute = BruteForce::new(&mesh);
    let mut s = 12345u64;
    let mut rnd = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let opts = QueryOptions::default();
    for k in 0..400 {
        let p = match k % 4 {
            0 => [rnd() * 55.0 - 2.0, rnd() * 55.0 - 2.0, rnd() * 20.0 - 8.0],
            1 => mesh.vertices[(rnd() * mesh.vertices.len() as f64) as usize],
            2 => [rnd() * 50.0, rnd() * 50.0, 300.0 * (rnd() - 0.5)],
            _ => [rnd() * 5000.0 - 2500.0, rnd() * 5000.0, rnd() * 5000.0],
        };
        let (h, b) = (index.closest(p, &opts, None).unwrap(), brute.closest(p, &opts, None).unwrap());
        assert!((h.distance - b.distance).abs() <= TOL, "{p:?}: {} vs {}", h.distance, b.distance);
    }
}

#[test]
fn a_tree_answers_the_same_whatever_the_threads_that_built_it() {
    // 605k triangles: past the sizes from which obvhs builds in parallel (500k primitives);
    // queries straight above vertices and edges, where several triangles tie
    let n = 550usize;
    let mut v = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 * 0.5, j as f64 * 0.5);
            v.push([x, y, 4.0 * (x / 30.0).sin() * (y / 40.0).cos()]);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut f = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            f.extend([[id(i, j), id(i + 1, j), id(i + 1, j + 1)], [id(i, j), id(i + 1, j + 1), id(i, j + 1)]]);
        }
    }
    let m = TriMesh::new(v, f).unwrap();
    let queries: Vec<V3> = (0..4000)
        .map(|k| {
            let (i, j) = ((k * 37) % n, (k * 91) % n);
            let p = m.vertices[id(i, j) as usize];
            let q = if k % 2 == 0 { p } else { m.vertices[id(i + 1, j) as usize] };
            [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0, p[2] + 0.7]
        })
        .collect();
    let answers = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let idx = BvhIndex::build(&m);
            queries.iter().map(|&p| idx.closest(p, &QueryOptions::default(), None).map(|h| (h.tri, h.point, h.normal))).collect::<Vec<_>>()
        })
    };
    let one = answers(1);
    assert!(one.iter().all(Option::is_some));
    assert_eq!(one, answers(3));
}
