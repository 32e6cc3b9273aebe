//! The outline a scan can show: two meshes side by side with unmerged nodes are one outline,
//! an edge lying on another mesh's face is no outline, and an open edge stays one.

use twinmorph_geom::{outline_edges, perimeters};

/// An nx × ny grid of unit quads in the plane z = 0 from `origin`, node ids from `first`.
fn grid(nx: u32, ny: u32, origin: [f64; 3], first: u32, coords: &mut Vec<[f64; 3]>, faces: &mut Vec<Vec<u32>>) {
    for j in 0..=ny {
        for i in 0..=nx {
            coords.push([origin[0] + i as f64, origin[1] + j as f64, origin[2]]);
        }
    }
    let id = |i: u32, j: u32| first + j * (nx + 1) + i;
    for j in 0..ny {
        for i in 0..nx {
            faces.push(vec![id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
}

#[test]
fn two_grids_with_unmerged_nodes_along_a_common_edge_have_one_outline() {
    let (mut coords, mut faces) = (Vec::new(), Vec::new());
    grid(3, 2, [0.0; 3], 0, &mut coords, &mut faces);
    grid(3, 2, [3.0, 0.0, 0.0], 12, &mut coords, &mut faces);
    let plain = twinmorph_geom::topo::EdgeTable::new(&faces).boundary_edges();
    assert_eq!(plain.len(), 2 * 10);
    let outline = outline_edges(&coords, &faces);
    assert_eq!(outline.len(), 20 - 4, "{outline:?}");
    let loops = perimeters(&coords, &outline);
    assert_eq!(loops.len(), 1, "{loops:?}");
    assert!(loops[0].closed && (loops[0].length - 16.0).abs() < 1e-9, "{:?}", loops[0]);
}

#[test]
fn an_edge_lying_on_another_face_is_no_outline_and_a_gap_keeps_both_edges() {
    // a 4 × 4 plate, and a 2 × 2 flange standing on its face along x = 2 (a T-joint)
    let (mut coords, mut faces) = (Vec::new(), Vec::new());
    grid(4, 4, [0.0; 3], 0, &mut coords, &mut faces);
    let base = coords.len() as u32;
    for k in 0..3 {
        for j in 0..3 {
            coords.push([2.0, 1.0 + j as f64, k as f64]);
        }
    }
    for k in 0..2 {
        for j in 0..2 {
            let a = base + k * 3 + j;
            faces.push(vec![a, a + 1, a + 4, a + 3]);
        }
    }
    let outline = outline_edges(&coords, &faces);
    let on_plate = outline.iter().filter(|e| e.iter().all(|&v| coords[v as usize][2] == 0.0)).count();
    assert_eq!(on_plate, 16, "the plate's own outline stays; the flange's foot on it goes: {outline:?}");
    assert_eq!(outline.len(), 16 + 6, "{outline:?}");
    // lifted by a fifth of an element, the flange's foot is an outline again
    for c in coords.iter_mut().skip(base as usize) {
        c[2] += 0.2;
    }
    assert_eq!(outline_edges(&coords, &faces).len(), 16 + 8);
}
