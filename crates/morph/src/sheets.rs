//! Which sheet of a multi-sheet model the scan shows: a node behind another sheet (a skin over
//! its inner panel) is hidden, and one that strayed onto another sheet's scan part is kept off it.

use std::collections::HashMap;
use twinmorph_geom::{BvhIndex, ClosestPoint, Hit, QueryOptions, QueryOrder, TriMesh};

/// A node is hidden when its scan point lies nearer than this share of its own distance to a
/// sheet of another component: the scan shows that sheet, not the node's.
pub const HIDDEN_NEARER: f64 = 0.5;

/// The shell components of a model with more than one, as triangles.
#[derive(Debug, Clone)]
pub struct Sheets {
    node_sheet: Vec<u32>,
    tris: Vec<[u32; 3]>,
    tri_sheet: Vec<u32>,
}

impl Sheets {
    /// `None` for a model of one shell component: its own folds never hide it.
    pub fn of(faces: &[Vec<u32>], node_count: usize) -> Option<Sheets> {
        let (face_sheet, count) = twinmorph_geom::topo::face_components(faces, node_count);
        if count < 2 {
            return None;
        }
        let mut s = Sheets { node_sheet: vec![u32::MAX; node_count], tris: Vec::new(), tri_sheet: Vec::new() };
        for (f, &sheet) in faces.iter().zip(&face_sheet) {
            for &v in f {
                s.node_sheet[v as usize] = sheet;
            }
            for k in 1..f.len().saturating_sub(1) {
                s.tris.push([f[0], f[k], f[k + 1]]);
                s.tri_sheet.push(sheet);
            }
        }
        Some(s)
    }

    /// The sheet (shell component) of a node on a shell.
    pub fn sheet_of(&self, node: u32) -> u32 {
        self.node_sheet[node as usize]
    }

    /// For each `(node, scan point, distance)` of the model at `coords`: is the node hidden?
    pub fn hidden(&self, coords: &[[f64; 3]], seen: &[(u32, [f64; 3], f64)]) -> Vec<bool> {
        let Some(mesh) = TriMesh::new(coords.to_vec(), self.tris.clone()) else { return vec![false; seen.len()] };
        let bvh = BvhIndex::build_for(&mesh, seen.len());
        let points: Vec<[f64; 3]> = seen.iter().map(|s| s.1).collect();
        let nearest = bvh.closest_batch(&points, &QueryOrder::morton(&points), &QueryOptions::default(), None, true);
        seen.iter()
            .zip(&nearest)
            .map(|(&(node, _, distance), hit)| {
                hit.is_some_and(|h| {
                    h.distance < HIDDEN_NEARER * distance && self.tri_sheet[h.tri as usize] != self.node_sheet[node as usize]
                })
            })
            .collect()
    }
}

/// A sheet's matches into another sheet's scan part count as strays below this share of
/// that sheet's own matches there (two tubes 1 mm apart under a 7 mm deviation: a few dozen).
const STRAY_SHARE: f64 = 0.1;

/// The scan's connected parts, each with its own index: a node of one sheet whose closest point
/// lies on the part that another sheet matches (two separate parts scanned as two) is matched
/// on its own sheet's part instead.
pub struct ScanParts {
    tri_part: Vec<u32>,
    /// Per part: its index, and the scan's id of each of its triangles.
    parts: Vec<(BvhIndex, Vec<u32>)>,
}

impl ScanParts {
    /// `None` for a scan of one connected part.
    pub fn of(scan: &TriMesh) -> Option<ScanParts> {
        let (tri_part, count) = twinmorph_geom::topo::face_components(&scan.faces, scan.vertices.len());
        if count < 2 {
            return None;
        }
        let mut members = vec![Vec::new(); count];
        for (t, &p) in tri_part.iter().enumerate() {
            members[p as usize].push(t as u32);
        }
        // all parts or none: `parts` is indexed by the part ids of `tri_part`
        let parts = members.into_iter().map(|ids| Some((BvhIndex::build(&part_mesh(scan, &ids)?), ids))).collect::<Option<_>>()?;
        Some(ScanParts { tri_part, parts })
    }

    /// Matches again, on its own sheet's part, each node in `hits` (on the whole scan) that
    /// strayed onto a part another sheet matches. Returns how many.
    pub fn keep_to_own_parts(&self, sheets: &Sheets, coords: &[[f64; 3]], measured: &[bool], hits: &mut [Option<Hit>]) -> usize {
        let part_of = |h: &Hit| self.tri_part[h.tri as usize];
        let mut count: HashMap<(u32, u32), usize> = HashMap::new();
        for (i, h) in hits.iter().enumerate().filter(|(i, _)| measured[*i]) {
            if let Some(h) = h {
                *count.entry((sheets.sheet_of(i as u32), part_of(h))).or_default() += 1;
            }
        }
        let mut ranked: Vec<(&(u32, u32), &usize)> = count.iter().collect();
        ranked.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        let (mut home, mut owner): (HashMap<u32, u32>, HashMap<u32, (u32, usize)>) = Default::default();
        for (&(sheet, part), &n) in ranked {
            home.entry(sheet).or_insert(part);
            owner.entry(part).or_insert((sheet, n));
        }
        let mut moved = 0;
        for (i, h) in hits.iter_mut().enumerate().filter(|(i, _)| measured[*i]) {
            let Some(hit) = h else { continue };
            let (sheet, part) = (sheets.sheet_of(i as u32), part_of(hit));
            let (claimer, claimed) = owner[&part];
            let strays = count[&(sheet, part)] as f64;
            let Some(&own) = home.get(&sheet).filter(|&&p| p != part && claimer != sheet && strays < STRAY_SHARE * claimed as f64) else {
                continue;
            };
            let (index, ids) = &self.parts[own as usize];
            if let Some(mut again) = index.closest(coords[i], &QueryOptions::default(), None) {
                again.tri = ids[again.tri as usize];
                *h = Some(again);
                moved += 1;
            }
        }
        moved
    }
}

/// The triangles `ids` of `scan` as a mesh of their own (vertex order within each kept).
fn part_mesh(scan: &TriMesh, ids: &[u32]) -> Option<TriMesh> {
    let mut local: HashMap<u32, u32> = HashMap::new();
    let mut vertices = Vec::new();
    let faces = ids
        .iter()
        .map(|&t| {
            scan.faces[t as usize].map(|v| {
                *local.entry(v).or_insert_with(|| {
                    vertices.push(scan.vertices[v as usize]);
                    vertices.len() as u32 - 1
                })
            })
        })
        .collect();
    TriMesh::new(vertices, faces)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(first: u32) -> Vec<Vec<u32>> {
        vec![vec![first, first + 1, first + 2, first + 3]]
    }

    #[test]
    fn an_inner_sheet_is_hidden_and_the_skin_is_not() {
        let mut coords = vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0], [0.0, 10.0, 0.0]];
        coords.extend(coords.clone().iter().map(|p| [p[0], p[1], -5.0]));
        let faces = [square(0), square(4)].concat();
        let sheets = Sheets::of(&faces, coords.len()).expect("two sheets");
        // the scan 1 mm over the skin: the skin's node sees it at 1 mm, the inner node at 6 mm
        let seen = [(0, [0.0, 0.0, 1.0], 1.0), (4, [0.0, 0.0, 1.0], 6.0)];
        assert_eq!(sheets.hidden(&coords, &seen), vec![false, true]);
        // the scan between the sheets: too close to tell, neither is hidden
        let between = [(0, [5.0, 5.0, -2.0], 2.0), (4, [5.0, 5.0, -2.0], 3.0)];
        assert_eq!(sheets.hidden(&coords, &between), vec![false, false]);
    }

    /// An `nx` × `ny` grid of quads at height `z`, spacing `h`, its first node `first`.
    fn grid(first: u32, nx: u32, ny: u32, h: f64, z: f64) -> (Vec<[f64; 3]>, Vec<Vec<u32>>) {
        let coords = (0..ny).flat_map(|j| (0..nx).map(move |i| [h * i as f64, h * j as f64, z])).collect();
        let at = |i: u32, j: u32| first + j * nx + i;
        let faces =
            (0..ny - 1).flat_map(|j| (0..nx - 1).map(move |i| vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)])).collect();
        (coords, faces)
    }

    fn rectangle(x: f64, y: f64, z: f64, first: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        (vec![[0.0, 0.0, z], [x, 0.0, z], [x, y, z], [0.0, y, z]], vec![[first, first + 1, first + 2], [first, first + 2, first + 3]])
    }

    #[test]
    fn a_node_that_strays_onto_the_other_sheets_scan_part_is_matched_on_its_own() {
        // sheet A (20 × 20, z = 0) over one end of sheet B (100 × 20, z = −1); B's scan lies
        // 1.2 mm under B, so B's nodes under A are nearer to A's scan (1 mm) than to their own
        let (mut coords, mut faces) = grid(0, 21, 21, 1.0, 0.0);
        let (b_coords, b_faces) = grid(coords.len() as u32, 21, 5, 5.0, -1.0);
        let first_b = coords.len();
        coords.extend(b_coords);
        faces.extend(b_faces);
        let sheets = Sheets::of(&faces, coords.len()).expect("two sheets");
        let (mut vertices, mut tris) = rectangle(20.0, 20.0, 0.0, 0);
        let (v, t) = rectangle(100.0, 20.0, -2.2, 4);
        vertices.extend(v);
        tris.extend(t);
        let scan = TriMesh::new(vertices, tris).expect("scan");
        let parts = ScanParts::of(&scan).expect("two parts");
        let bvh = BvhIndex::build(&scan);
        let measured = vec![true; coords.len()];
        let mut hits = bvh.closest_batch(&coords, &QueryOrder::morton(&coords), &QueryOptions::default(), None, false);
        let strays = |hits: &[Option<Hit>]| (first_b..coords.len()).filter(|&i| hits[i].is_some_and(|h| h.tri < 2)).count();
        assert_eq!(strays(&hits), 25, "B's nodes under A");
        assert_eq!(parts.keep_to_own_parts(&sheets, &coords, &measured, &mut hits), 25);
        assert_eq!(strays(&hits), 0);
        for h in &hits[first_b..] {
            assert!((h.expect("a match").distance - 1.2).abs() < 1e-9);
        }
        // A's own nodes stay on A's part; a second pass has nothing left to move
        assert!(hits[..first_b].iter().all(|h| h.is_some_and(|h| h.tri < 2 && h.distance < 1e-9)));
        assert_eq!(parts.keep_to_own_parts(&sheets, &coords, &measured, &mut hits), 0);
    }

    #[test]
    fn a_sheet_matched_mostly_onto_one_part_with_another_keeps_it() {
        // two sheets under one scan part (a skin over its inner panel) move nothing
        let (mut coords, mut faces) = grid(0, 5, 5, 5.0, 0.0);
        let (b_coords, b_faces) = grid(coords.len() as u32, 5, 5, 5.0, -5.0);
        coords.extend(b_coords);
        faces.extend(b_faces);
        let sheets = Sheets::of(&faces, coords.len()).expect("two sheets");
        let (mut vertices, mut tris) = rectangle(20.0, 20.0, 1.0, 0);
        let (v, t) = rectangle(5.0, 5.0, 30.0, 4);
        vertices.extend(v);
        tris.extend(t);
        let scan = TriMesh::new(vertices, tris).expect("scan");
        let parts = ScanParts::of(&scan).expect("two parts");
        let bvh = BvhIndex::build(&scan);
        let mut hits = bvh.closest_batch(&coords, &QueryOrder::morton(&coords), &QueryOptions::default(), None, false);
        assert_eq!(parts.keep_to_own_parts(&sheets, &coords, &vec![true; coords.len()], &mut hits), 0);
    }

    #[test]
    fn one_sheet_has_nothing_to_hide() {
        let faces = [square(0), vec![vec![1, 4, 5, 2]]].concat();
        assert!(Sheets::of(&faces, 6).is_none());
    }
}
