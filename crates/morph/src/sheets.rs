//! Which sheet of a multi-sheet model the scan shows: a node whose scan point lies much nearer
//! to another shell component (a skin over its inner panel) is hidden behind that sheet.

use twinmorph_geom::{BvhIndex, ClosestPoint, QueryOptions, QueryOrder, TriMesh};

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

    #[test]
    fn one_sheet_has_nothing_to_hide() {
        let faces = [square(0), vec![vec![1, 4, 5, 2]]].concat();
        assert!(Sheets::of(&faces, 6).is_none());
    }
}
