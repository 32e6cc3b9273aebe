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

/// Mask of the nodes on edges that belong to exactly one face (the perimeters).
pub fn boundary_nodes(n: usize, faces: &[Vec<u32>]) -> Vec<bool> {
    let mut out = vec![false; n];
    for [a, b] in twinmorph_geom::topo::EdgeTable::new(faces).boundary_edges() {
        out[a as usize] = true;
        out[b as usize] = true;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!(boundary_nodes(10, &faces).iter().all(|b| *b));
    }
}
