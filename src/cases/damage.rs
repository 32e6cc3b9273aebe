//! Scan damage of the kinds a real scan has, each with its own size: every border cropped, round
//! unmeasured spots, spiked vertices, and floating debris patches.

use super::deck_out::Rng;
use twinmorph_geom::topo::EdgeTable;
use twinmorph_geom::vec::{add, cross, dist, norm, scale, sub};

/// How a scan is damaged; the default is no damage.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Damage {
    /// Crop every border (outer outline and the rims of the part's own holes) by this many mm.
    pub crop_all: f64,
    /// Unmeasured round spots inside the part, and their radius (mm).
    pub hole_count: usize,
    pub hole_radius: f64,
    /// Share of the vertices spiked along the normal, by 1/6 to 1 times `outlier_size` (mm),
    /// either way.
    pub outlier_fraction: f64,
    pub outlier_size: f64,
    /// Small floating patches (about 3 mm across) 4 to 8 mm off the surface.
    pub debris: usize,
}

impl Damage {
    pub fn is_none(&self) -> bool {
        *self == Damage::default()
    }
}

/// Damage the scan `coords`/`tris`, whose nominal (undeformed) positions are `nominal`.
pub fn apply(nominal: &[[f64; 3]], coords: &mut Vec<[f64; 3]>, tris: &mut Vec<[u32; 3]>, d: &Damage, seed: u64) {
    let mut rng = Rng::new(seed ^ 0xDA3A_6E00);
    let outline = outline_segments(nominal, tris);
    let to_outline = |p: [f64; 3]| outline.iter().map(|&(a, b)| segment_distance(p, a, b)).fold(f64::INFINITY, f64::min);
    let centre = |t: &[u32; 3]| scale(add(add(nominal[t[0] as usize], nominal[t[1] as usize]), nominal[t[2] as usize]), 1.0 / 3.0);
    let spots = hole_centres(nominal, d, &mut rng, &to_outline);
    if d.crop_all > 0.0 || !spots.is_empty() {
        tris.retain(|t| {
            let c = centre(t);
            let in_hole = spots.iter().any(|s| dist(c, *s) < d.hole_radius);
            let cropped = d.crop_all > 0.0 && to_outline(c) < d.crop_all;
            !in_hole && !cropped
        });
    }
    let normals = vertex_normals(coords, tris);
    let used: Vec<u32> = tris.iter().flatten().copied().collect();
    for _ in 0..d.debris {
        if used.is_empty() {
            break;
        }
        let v = used[((rng.uniform() * used.len() as f64) as usize).min(used.len() - 1)] as usize;
        let off = 4.0 + 4.0 * rng.uniform();
        add_patch(coords, tris, add(coords[v], scale(normals[v], off)), normals[v], 1.5);
    }
    if d.outlier_fraction > 0.0 {
        for (p, n) in coords.iter_mut().zip(&normals) {
            if rng.uniform() < d.outlier_fraction {
                let size = d.outlier_size * (1.0 + 5.0 * rng.uniform()) / 6.0;
                let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                *p = add(*p, scale(*n, sign * size));
            }
        }
    }
}

/// The nominal outline of the undamaged scan as segments.
fn outline_segments(nominal: &[[f64; 3]], tris: &[[u32; 3]]) -> Vec<([f64; 3], [f64; 3])> {
    EdgeTable::new(tris).boundary_edges().into_iter().map(|[a, b]| (nominal[a as usize], nominal[b as usize])).collect()
}

fn segment_distance(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    dist(p, twinmorph_geom::closest::tri::closest_on_segment(p, a, b).0)
}

/// Centres of the unmeasured spots: random nominal vertices at least a radius plus 2 mm from
/// the outline, and two radii from each other.
fn hole_centres(nominal: &[[f64; 3]], d: &Damage, rng: &mut Rng, to_outline: &dyn Fn([f64; 3]) -> f64) -> Vec<[f64; 3]> {
    let mut spots: Vec<[f64; 3]> = Vec::new();
    let mut tries = 0;
    while spots.len() < d.hole_count && tries < 1000 * d.hole_count.max(1) && !nominal.is_empty() {
        tries += 1;
        let p = nominal[((rng.uniform() * nominal.len() as f64) as usize).min(nominal.len() - 1)];
        if to_outline(p) > d.hole_radius + 2.0 && spots.iter().all(|s| dist(*s, p) > 2.0 * d.hole_radius) {
            spots.push(p);
        }
    }
    spots
}

fn vertex_normals(coords: &[[f64; 3]], tris: &[[u32; 3]]) -> Vec<[f64; 3]> {
    let mut normals = vec![[0.0; 3]; coords.len()];
    for t in tris {
        let [a, b, c] = [coords[t[0] as usize], coords[t[1] as usize], coords[t[2] as usize]];
        let n = cross(sub(b, a), sub(c, a));
        for &i in t {
            normals[i as usize] = add(normals[i as usize], n);
        }
    }
    normals.iter().map(|n| twinmorph_geom::vec::unit_or_zero(*n)).collect()
}

/// A hexagonal patch of radius `r` around `c`, facing `n`, as new vertices and triangles.
fn add_patch(coords: &mut Vec<[f64; 3]>, tris: &mut Vec<[u32; 3]>, c: [f64; 3], n: [f64; 3], r: f64) {
    let helper = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let u = scale(cross(n, helper), 1.0 / norm(cross(n, helper)).max(1e-12));
    let v = cross(n, u);
    let first = coords.len() as u32;
    coords.push(c);
    for k in 0..6 {
        let a = std::f64::consts::PI / 3.0 * k as f64;
        coords.push(add(c, add(scale(u, r * a.cos()), scale(v, r * a.sin()))));
    }
    for k in 0..6u32 {
        tris.push([first, first + 1 + k, first + 1 + (k + 1) % 6]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plate() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let n = 41;
        let coords: Vec<[f64; 3]> = (0..n * n).map(|k| [(k % n) as f64 * 2.5, (k / n) as f64 * 2.5, 0.0]).collect();
        let mut tris = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u32;
                tris.push([a, a + 1, a + n as u32 + 1]);
                tris.push([a, a + n as u32 + 1, a + n as u32]);
            }
        }
        (coords, tris)
    }

    #[test]
    fn crop_all_moves_every_border_inward() {
        let (nominal, mut tris) = plate();
        let mut coords = nominal.clone();
        apply(&nominal, &mut coords, &mut tris, &Damage { crop_all: 10.0, ..Default::default() }, 1);
        let used: Vec<[f64; 3]> = tris.iter().flatten().map(|&i| coords[i as usize]).collect();
        let lo = used.iter().fold(f64::INFINITY, |m, p| m.min(p[0]).min(p[1]));
        let hi = used.iter().fold(0.0f64, |m, p| m.max(p[0]).max(p[1]));
        assert!((7.5..=10.0).contains(&lo) && (90.0..=92.5).contains(&hi), "{lo} {hi}");
    }

    #[test]
    fn holes_outliers_and_debris_have_their_sizes() {
        let (nominal, mut tris) = plate();
        let mut coords = nominal.clone();
        let before = tris.len();
        let d = Damage { hole_count: 3, hole_radius: 8.0, outlier_fraction: 0.05, outlier_size: 3.0, debris: 4, ..Default::default() };
        apply(&nominal, &mut coords, &mut tris, &d, 2);
        let cut = before + 4 * 6 - tris.len();
        let area_per_tri = 2.5 * 2.5 / 2.0;
        let holes = cut as f64 * area_per_tri / (std::f64::consts::PI * 64.0);
        assert!((2.5..3.5).contains(&holes), "{holes} holes' worth cut");
        let spiked: Vec<f64> = coords[..nominal.len()].iter().map(|p| p[2].abs()).filter(|z| *z > 0.0).collect();
        assert!(spiked.iter().all(|z| (0.5 - 1e-9..=3.0 + 1e-9).contains(z)), "{spiked:?}");
        assert!((30..130).contains(&spiked.len()), "{}", spiked.len());
        let debris: Vec<f64> = coords[nominal.len()..].iter().map(|p| p[2].abs()).collect();
        assert_eq!(debris.len(), 4 * 7);
        assert!(debris.iter().all(|z| (4.0 - 1e-9..=8.0 + 1e-9).contains(z)), "{debris:?}");
    }
}
