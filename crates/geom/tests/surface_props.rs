//! Properties of the FE-surface tools on random shell grids: orientation repair, perimeters
//! (every boundary edge in exactly one perimeter, lengths add up), element rows, resampling.

use proptest::prelude::*;
use std::collections::HashSet;
use twinmorph_geom::normals::face_normal;
use twinmorph_geom::{node_rows, nodes_within_rows, Face, FeSurface, V3};

/// nx × ny grid over a gently curved sheet; cells become a quad or two triangles, some are
/// removed (holes), some reversed.
fn grid(nx: usize, ny: usize, kinds: &[u8]) -> FeSurface {
    let mut c: Vec<V3> = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (i as f64 * 2.0, j as f64 * 1.5);
            c.push([x, y, 0.05 * x * x / 10.0 + 0.3 * (y / 3.0).sin()]);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut f = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let k = kinds[(j * nx + i) % kinds.len()];
            let (a, b, cc, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            let rev = k & 1 == 1;
            match (k >> 1) % 4 {
                0 if rev => f.push(Face::Quad([a, d, cc, b])),
                0 | 3 => f.push(Face::Quad([a, b, cc, d])),
                1 => {
                    f.push(Face::Tri([a, b, cc]));
                    f.push(if rev { Face::Tri([a, d, cc]) } else { Face::Tri([a, cc, d]) });
                }
                _ => {} // hole
            }
        }
    }
    FeSurface::new(c, f).unwrap()
}

fn edge_components(s: &FeSurface) -> (Vec<u32>, usize) {
    let adj = s.element_adjacency();
    let mut comp = vec![u32::MAX; s.faces.len()];
    let mut n = 0u32;
    for f in 0..s.faces.len() {
        if comp[f] != u32::MAX {
            continue;
        }
        let mut stack = vec![f];
        comp[f] = n;
        while let Some(g) = stack.pop() {
            for &h in adj.of(g) {
                if comp[h as usize] == u32::MAX {
                    comp[h as usize] = n;
                    stack.push(h as usize);
                }
            }
        }
        n += 1;
    }
    (comp, n as usize)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn orient_makes_neighbours_agree(nx in 2usize..9, ny in 2usize..9, kinds in prop::collection::vec(any::<u8>(), 1..40)) {
        let mut s = grid(nx, ny, &kinds);
        prop_assume!(!s.faces.is_empty());
        let before = s.faces.clone();
        let r = s.orient();
        prop_assert!(r.inconsistent.is_empty());
        // every face of an edge-connected component points to the same side (the sheet is a
        // height field); faces touching only at a vertex cannot be related
        let (comp, ncomp) = edge_components(&s);
        for c in 0..ncomp as u32 {
            let signs: HashSet<bool> = s.faces.iter().zip(&comp).filter(|(_, &k)| k == c)
                .map(|(f, _)| face_normal(&s.coords, f.nodes()).unwrap()[2] > 0.0).collect();
            prop_assert_eq!(signs.len(), 1);
        }
        // the majority orientation per component is kept
        for c in 0..ncomp as u32 {
            let members: Vec<usize> = (0..s.faces.len()).filter(|&i| comp[i] == c).collect();
            let flipped = members.iter().filter(|&&i| s.faces[i] != before[i]).count();
            prop_assert!(2 * flipped <= members.len());
        }
        prop_assert_eq!(r.flipped.len(), s.faces.iter().zip(&before).filter(|(a, b)| a != b).count());
    }

    #[test]
    fn perimeters_partition_the_boundary(nx in 1usize..9, ny in 1usize..9, kinds in prop::collection::vec(any::<u8>(), 1..40), spacing in 0.3f64..5.0) {
        let s = grid(nx, ny, &kinds);
        prop_assume!(!s.faces.is_empty());
        let be = s.boundary_edges();
        let per = s.perimeters();
        let mut seen = HashSet::new();
        let mut total = 0.0;
        for p in &per {
            let n = p.nodes.len();
            let segs = if p.closed { n } else { n - 1 };
            for k in 0..segs {
                let (a, b) = (p.nodes[k], p.nodes[(k + 1) % n]);
                prop_assert!(seen.insert([a.min(b), a.max(b)]), "edge twice");
            }
            total += p.length;
            let r = p.resample(&s.coords, spacing);
            let steps = (p.length / spacing).ceil() as usize;
            prop_assert_eq!(r.len(), if p.closed { steps } else { steps + 1 });
            for w in r.windows(2) {
                let d = twinmorph_geom::vec::dist(w[0], w[1]);
                prop_assert!(d <= p.length / steps as f64 + 1e-9);
            }
        }
        let expect: f64 = be.iter().map(|e| twinmorph_geom::vec::dist(s.coords[e[0] as usize], s.coords[e[1] as usize])).sum();
        prop_assert_eq!(seen.len(), be.len());
        prop_assert!((total - expect).abs() < 1e-9 * expect.max(1.0));
        // the surface's perimeters are all closed (a grid with holes has no open chains)
        prop_assert!(per.iter().all(|p| p.closed));
    }

    #[test]
    fn rows_grow_by_one_element_ring(nx in 1usize..9, ny in 1usize..9, kinds in prop::collection::vec(any::<u8>(), 1..40), seed in any::<prop::sample::Index>(), k in 0u32..5) {
        let s = grid(nx, ny, &kinds);
        prop_assume!(!s.faces.is_empty());
        let n = s.coords.len();
        let seeds = vec![s.faces[seed.index(s.faces.len())].nodes()[0]];
        let rows = node_rows(&s.faces, n, &seeds, k);
        // within an element, rows differ by at most one (when both are reached)
        for f in &s.faces {
            let r: Vec<u32> = f.nodes().iter().map(|&v| rows[v as usize]).filter(|&r| r != u32::MAX).collect();
            if let (Some(lo), Some(hi)) = (r.iter().min(), r.iter().max()) {
                prop_assert!(hi - lo <= 1);
                // an element touching a node of row < k has all its nodes reached
                if *lo < k { prop_assert_eq!(r.len(), f.nodes().len()); }
            }
        }
        let a = nodes_within_rows(&s.faces, n, &seeds, k);
        let b = nodes_within_rows(&s.faces, n, &seeds, k + 1);
        prop_assert!(a.iter().all(|x| b.contains(x)));
        prop_assert!(a.contains(&seeds[0]));
    }
}
