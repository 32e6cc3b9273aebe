//! Spikes are pressed back where they stand, on the outline too; a fold, a curved outline and
//! a stepped outline are shape, not spikes.

use twinmorph_geom::TriMesh;

/// A grid of `nx` × `ny` vertices 2.5 mm apart placed by `at(x, y)`, two triangles per cell.
fn grid(nx: usize, ny: usize, at: impl Fn(f64, f64) -> [f64; 3]) -> TriMesh {
    let mut vertices = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            vertices.push(at(2.5 * i as f64, 2.5 * j as f64));
        }
    }
    let mut faces = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let a = (j * nx + i) as u32;
            let (b, c, d) = (a + 1, a + 1 + nx as u32, a + nx as u32);
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    TriMesh::new(vertices, faces).unwrap()
}

#[test]
fn a_spike_on_the_outline_is_pressed_back() {
    let flat = grid(12, 10, |x, y| [x, y, 0.01 * x]);
    for v in [5, 12 * 4, 12 * 9 + 7] {
        // the bottom edge, the left edge, the top edge
        let mut spiked = flat.clone();
        spiked.vertices[v][2] += 2.0;
        let (mended, moved) = spiked.without_spikes(0.2);
        assert_eq!(moved, 1, "vertex {v}");
        let dz = mended.vertices[v][2] - flat.vertices[v][2];
        assert!(dz.abs() < 0.01, "vertex {v} left {dz} mm off");
    }
}

#[test]
fn two_spikes_side_by_side_inside_are_both_pressed_back() {
    // across a bend of radius 6 mm, where the spikes' common neighbours outgrow them
    let flat = grid(12, 10, |x, y| [x, 6.0 * (y / 6.0).sin(), 6.0 * (1.0 - (y / 6.0).cos())]);
    let mut spiked = flat.clone();
    for (v, h) in [(65, 2.9), (66, 2.7)] {
        let p = flat.vertices[v];
        let n = [0.0, -p[1] / 6.0, (6.0 - p[2]) / 6.0];
        spiked.vertices[v] = [p[0], p[1] + h * n[1], p[2] + h * n[2]];
    }
    let (mended, moved) = spiked.without_spikes(0.2);
    assert!(moved >= 2, "{moved} pressed");
    for v in [65, 66] {
        let p = mended.vertices[v];
        let off = (p[1].hypot(p[2] - 6.0) - 6.0).abs();
        assert!(off < 0.3, "vertex {v} left {off} mm off the bend");
    }
}

#[test]
fn folds_curves_and_steps_of_the_outline_stay() {
    // a sharp 90° fold across the outline
    let fold = grid(12, 10, |x, y| if y <= 12.5 { [x, y, 0.0] } else { [x, 12.5, y - 12.5] });
    assert_eq!(fold.without_spikes(0.2).1, 0, "fold");
    // a tight bend (radius 3 mm) across the outline
    let bend = grid(12, 12, |x, y| {
        let r = 3.0;
        let t = (y / r).min(std::f64::consts::FRAC_PI_2);
        let rest = (y - r * std::f64::consts::FRAC_PI_2).max(0.0);
        [x, r * t.sin(), r * (1.0 - t.cos()) + rest]
    });
    assert_eq!(bend.without_spikes(0.2).1, 0, "bend");
    // a stepped outline on a cylinder of radius 40 mm: drop every other cell of the top row
    let mut stepped = grid(12, 10, |x, y| [x, 40.0 * (y / 40.0).sin(), 40.0 * (1.0 - (y / 40.0).cos())]);
    let cells = 11 * 8;
    stepped.faces = stepped.faces.iter().enumerate().filter(|(k, _)| *k < 2 * cells || (k / 2) % 2 == 0).map(|(_, f)| *f).collect();
    assert_eq!(stepped.without_spikes(0.2).1, 0, "stepped outline");
}
