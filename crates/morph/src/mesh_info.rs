//! Per-node facts about the current FE shell surface that the loop needs each iteration:
//! normals, local element size, element rows around seed nodes, perimeter nodes.

use twinmorph_geom::normals::vertex_normals;

/// (max, mean) length of the element edges at each node; nodes on no face get (0, 0).
pub fn edge_lengths(coords: &[[f64; 3]], faces: &[Vec<u32>]) -> (Vec<f64>, Vec<f64>) {
    let n = coords.len();
    let mut max = vec![0.0f64; n];
    let mut sum = vec![0.0f64; n];
    let mut cnt = vec![0u32; n];
    for f in faces {
        for k in 0..f.len() {
            let (a, b) = (f[k] as usize, f[(k + 1) % f.len()] as usize);
            let d = twinmorph_geom::vec::sub(coords[a], coords[b]);
            let l = twinmorph_geom::vec::dot(d, d).sqrt();
            for v in [a, b] {
                max[v] = max[v].max(l);
                sum[v] += l;
                cnt[v] += 1;
            }
        }
    }
    let mean = sum.iter().zip(&cnt).map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 }).collect();
    (max, mean)
}

/// Median edge length of the faces (the model's element size).
pub fn median_edge(coords: &[[f64; 3]], faces: &[Vec<u32>]) -> f64 {
    let mut l: Vec<f64> = faces
        .iter()
        .flat_map(|f| (0..f.len()).map(move |k| (f[k], f[(k + 1) % f.len()])))
        .map(|(a, b)| {
            let d = twinmorph_geom::vec::sub(coords[a as usize], coords[b as usize]);
            twinmorph_geom::vec::dot(d, d).sqrt()
        })
        .collect();
    if l.is_empty() {
        return 1.0;
    }
    let mid = l.len() / 2;
    *l.select_nth_unstable_by(mid, f64::total_cmp).1
}

pub fn node_normals(coords: &[[f64; 3]], faces: &[Vec<u32>]) -> Vec<[f64; 3]> {
    vertex_normals(coords, faces)
}

/// Faces meeting at a node at more than this (degrees) make it a node of a sharp fold.
pub const FOLD_ANGLE: f64 = 60.0;

/// For each node on a sharp fold of the surface (two of its faces meet at more than
/// [`FOLD_ANGLE`]), a node on each side: of each side's faces, the vertex straightest across
/// the fold (off the other side's plane). `None` elsewhere.
pub fn fold_partners(coords: &[[f64; 3]], faces: &[Vec<u32>]) -> Vec<Option<[u32; 2]>> {
    use twinmorph_geom::vec::{angle, cross, dot, sub, unit_or_zero};
    let mut around: Vec<Vec<usize>> = vec![Vec::new(); coords.len()];
    for (k, f) in faces.iter().enumerate() {
        f.iter().for_each(|&v| around[v as usize].push(k));
    }
    let normal = |f: &Vec<u32>| {
        unit_or_zero(cross(sub(coords[f[1] as usize], coords[f[0] as usize]), sub(coords[f[2] as usize], coords[f[0] as usize])))
    };
    let limit = FOLD_ANGLE.to_radians();
    (0..coords.len())
        .map(|i| {
            let normals: Vec<[f64; 3]> = around[i].iter().map(|&k| normal(&faces[k])).collect();
            let mut widest = (0.0, 0, 0);
            for a in 0..normals.len() {
                for b in a + 1..normals.len() {
                    let t = angle(normals[a], normals[b]);
                    if t > widest.0 {
                        widest = (t, a, b);
                    }
                }
            }
            if widest.0 <= limit {
                return None;
            }
            let (na, nb) = (normals[widest.1], normals[widest.2]);
            let side = |own: [f64; 3], other: [f64; 3]| -> Option<u32> {
                let faces_here = around[i].iter().zip(&normals).filter(|(_, n)| dot(**n, own) >= dot(**n, other)).map(|(&k, _)| &faces[k]);
                faces_here.flat_map(|f| f.iter().copied()).filter(|&v| v as usize != i).max_by(|&a, &b| {
                    // straight across the fold: the edge most nearly along the other side's normal
                    let across = |v: u32| {
                        let d = sub(coords[v as usize], coords[i]);
                        dot(d, other).abs() / dot(d, d).sqrt().max(1e-300)
                    };
                    across(a).total_cmp(&across(b)).then(b.cmp(&a))
                })
            };
            Some([side(na, nb)?, side(nb, na)?])
        })
        .collect()
}

/// Mask of the nodes within `rows` element rows of the seed mask (seeds included).
pub fn within_rows(seeds: &[bool], rows: usize, faces: &[Vec<u32>]) -> Vec<bool> {
    let seed_ids: Vec<u32> = (0..seeds.len() as u32).filter(|&i| seeds[i as usize]).collect();
    let mut mask = vec![false; seeds.len()];
    if seed_ids.is_empty() {
        return mask;
    }
    for i in twinmorph_geom::nodes_within_rows(faces, seeds.len(), &seed_ids, rows as u32) {
        mask[i as usize] = true;
    }
    mask
}

/// Mask of the nodes on the outline: edges of exactly one face, less seams (the perimeters).
pub fn boundary_nodes(coords: &[[f64; 3]], faces: &[Vec<u32>]) -> Vec<bool> {
    let mut out = vec![false; coords.len()];
    for [a, b] in twinmorph_geom::outline_edges(coords, faces) {
        out[a as usize] = true;
        out[b as usize] = true;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fold_nodes_get_a_partner_straight_across_on_each_side() {
        // an L of 3 × 2 quads per leg, folded by 90° along y = 2 (nodes 8..12 on the fold)
        let mut coords = Vec::new();
        for j in 0..5 {
            for i in 0..4 {
                let s = j as f64;
                coords.push(if s <= 2.0 { [i as f64, s, 0.0] } else { [i as f64, 2.0, s - 2.0] });
            }
        }
        let faces: Vec<Vec<u32>> =
            (0..4).flat_map(|j| (0..3).map(move |i| vec![j * 4 + i, j * 4 + i + 1, j * 4 + i + 5, j * 4 + i + 4])).collect();
        let folds = fold_partners(&coords, &faces);
        for (i, f) in folds.iter().enumerate() {
            match f {
                Some([a, b]) => {
                    assert!((8..12).contains(&i), "node {i} is no fold node");
                    let mut got = [*a as usize, *b as usize];
                    got.sort();
                    assert_eq!(got, [i - 4, i + 4], "node {i}");
                }
                None => assert!(!(8..12).contains(&i), "fold node {i} missed"),
            }
        }
        let flat: Vec<[f64; 3]> = coords.iter().map(|p| [p[0], p[1] + p[2], 0.0]).collect();
        assert!(fold_partners(&flat, &faces).iter().all(|f| f.is_none()));
    }

    #[test]
    fn rows_grow_one_element_ring_at_a_time() {
        // 4×1 strip of quads: nodes 0..5 bottom, 5..10 top.
        let faces: Vec<Vec<u32>> = (0..4).map(|i| vec![i, i + 1, i + 6, i + 5]).collect();
        let mut seeds = vec![false; 10];
        seeds[0] = true;
        let r1 = within_rows(&seeds, 1, &faces);
        assert_eq!(r1.iter().filter(|x| **x).count(), 4); // 0,1,5,6
        let r2 = within_rows(&seeds, 2, &faces);
        assert_eq!(r2.iter().filter(|x| **x).count(), 6);
        assert_eq!(within_rows(&seeds, 0, &faces), seeds);
        let coords: Vec<[f64; 3]> = (0..10).map(|k| [(k % 5) as f64, (k / 5) as f64, 0.0]).collect();
        assert!(boundary_nodes(&coords, &faces).iter().all(|b| *b));
    }
}
