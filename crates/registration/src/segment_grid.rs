//! A uniform grid over a polyline's segments: exact nearest-point and nearest-vertex queries
//! that give what the scans over all segments give, ties included, in near-constant time.

use crate::polyline::{bbox, Polyline};
use twinmorph_geom::closest::tri::closest_on_segment;
use twinmorph_geom::vec::dist;

/// Cells per segment at most; the cell starts at twice the mean segment length.
const CELLS_PER_SEGMENT: usize = 8;

pub struct SegmentGrid<'a> {
    line: Polyline<'a>,
    origin: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// Segments of each cell (CSR: `items[start[c]..start[c + 1]]`).
    start: Vec<u32>,
    items: Vec<u32>,
}

impl<'a> SegmentGrid<'a> {
    pub fn new(line: Polyline<'a>) -> SegmentGrid<'a> {
        let n = line.n_segments();
        let (lo, hi) = if line.points.is_empty() { ([0.0; 3], [0.0; 3]) } else { bbox(line.points) };
        let mean = if n > 0 { line.length() / n as f64 } else { 0.0 };
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        let mut cell = (2.0 * mean).max(extent * 1e-6).max(f64::MIN_POSITIVE);
        let dims_of = |cell: f64| -> [usize; 3] { std::array::from_fn(|k| ((hi[k] - lo[k]) / cell).floor() as usize + 1) };
        while dims_of(cell).iter().product::<usize>() > CELLS_PER_SEGMENT * n + 64 {
            cell *= 1.5;
        }
        let mut grid = SegmentGrid { line, origin: lo, cell, dims: dims_of(cell), start: Vec::new(), items: Vec::new() };
        grid.fill();
        grid
    }

    /// The curve this grid indexes.
    pub fn line(&self) -> Polyline<'a> {
        self.line
    }

    fn fill(&mut self) {
        let cells = self.dims.iter().product::<usize>();
        let mut count = vec![0u32; cells + 1];
        let each = |grid: &SegmentGrid, f: &mut dyn FnMut(usize, u32)| {
            for e in 0..grid.line.n_segments() {
                let (a, b) = grid.line.segment(e);
                let (lo, hi) =
                    (grid.index_of(std::array::from_fn(|k| a[k].min(b[k]))), grid.index_of(std::array::from_fn(|k| a[k].max(b[k]))));
                for z in lo[2]..=hi[2] {
                    for y in lo[1]..=hi[1] {
                        for x in lo[0]..=hi[0] {
                            f(grid.flat([x, y, z]), e as u32);
                        }
                    }
                }
            }
        };
        each(self, &mut |c, _| count[c + 1] += 1);
        for c in 0..cells {
            count[c + 1] += count[c];
        }
        let mut items = vec![0u32; count[cells] as usize];
        let mut next = count.clone();
        each(self, &mut |c, e| {
            items[next[c] as usize] = e;
            next[c] += 1;
        });
        (self.start, self.items) = (count, items);
    }

    fn index_of(&self, p: [f64; 3]) -> [usize; 3] {
        std::array::from_fn(|k| (((p[k] - self.origin[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1))
    }

    fn flat(&self, [x, y, z]: [usize; 3]) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// Visits the segments of the cells in growing rings around `p`'s cell until no unseen
    /// cell can hold anything nearer than `bound()` says; `visit` may lower that bound.
    fn search(&self, p: [f64; 3], mut visit: impl FnMut(usize) -> f64) {
        let c = self.index_of(p);
        let max_ring = *self.dims.iter().max().unwrap_or(&1);
        let mut best = f64::INFINITY;
        for r in 0..=max_ring {
            // every cell of ring r lies at least (r − 1) cells away from p
            if r >= 1 && (r - 1) as f64 * self.cell > best {
                break;
            }
            let lo: [isize; 3] = std::array::from_fn(|k| c[k] as isize - r as isize);
            let hi: [isize; 3] = std::array::from_fn(|k| c[k] as isize + r as isize);
            for z in lo[2].max(0)..=hi[2].min(self.dims[2] as isize - 1) {
                for y in lo[1].max(0)..=hi[1].min(self.dims[1] as isize - 1) {
                    for x in lo[0].max(0)..=hi[0].min(self.dims[0] as isize - 1) {
                        let on_ring = [x, y, z].iter().zip(lo.iter().zip(&hi)).any(|(&v, (&l, &h))| v == l || v == h);
                        if !on_ring {
                            continue;
                        }
                        let cell = self.flat([x as usize, y as usize, z as usize]);
                        for &e in &self.items[self.start[cell] as usize..self.start[cell + 1] as usize] {
                            best = best.min(visit(e as usize));
                        }
                    }
                }
            }
        }
    }

    /// The nearest point of the curve to `p`, its segment and the parameter along it; the
    /// lowest segment index wins a tie, as in [`Polyline::closest_point`].
    pub fn closest(&self, p: [f64; 3]) -> Option<([f64; 3], usize, f64)> {
        let mut best: Option<(f64, usize, [f64; 3], f64)> = None;
        self.search(p, |e| {
            let (a, b) = self.line.segment(e);
            let (q, t) = closest_on_segment(p, a, b);
            let d = dist(p, q);
            if best.is_none_or(|(bd, be, ..)| d < bd || (d == bd && e < be)) {
                best = Some((d, e, q, t));
            }
            best.map_or(f64::INFINITY, |b| b.0)
        });
        best.map(|(_, e, q, t)| (q, e, t))
    }

    /// The nearest point of the curve to `p` (the first point for a curve without segments).
    pub fn closest_point(&self, p: [f64; 3]) -> [f64; 3] {
        self.closest(p).map_or_else(|| self.line.points.first().copied().unwrap_or(p), |c| c.0)
    }

    /// Index of the curve's point nearest to `p`; the lowest index wins a tie.
    pub fn nearest_vertex(&self, p: [f64; 3]) -> usize {
        let n = self.line.points.len();
        if self.line.n_segments() == 0 {
            return 0;
        }
        let mut best: Option<(f64, usize)> = None;
        self.search(p, |e| {
            for i in [e, (e + 1) % n] {
                let d = dist(p, self.line.points[i]);
                if best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                    best = Some((d, i));
                }
            }
            best.map_or(f64::INFINITY, |b| b.0)
        });
        best.map_or(0, |b| b.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute_vertex(points: &[[f64; 3]], p: [f64; 3]) -> usize {
        (0..points.len()).min_by(|&a, &b| dist(points[a], p).total_cmp(&dist(points[b], p))).unwrap_or(0)
    }

    proptest! {
        /// The grid answers exactly what the scan over all segments answers, on wiggly curves
        /// with queries near, far and outside the curve's box.
        #[test]
        fn grid_answers_what_the_brute_force_answers(
            n in 2usize..200,
            closed in any::<bool>(),
            wiggle in 0.0f64..3.0,
            seed in 0u64..1000,
            queries in prop::collection::vec(prop::array::uniform3(-150.0f64..150.0), 1..40),
        ) {
            let pts: Vec<[f64; 3]> = (0..n)
                .map(|i| {
                    let a = i as f64 / n as f64 * std::f64::consts::TAU;
                    let w = wiggle * ((i as u64 * 7 + seed) % 11) as f64 / 11.0;
                    [(60.0 + w) * a.cos(), (30.0 + w) * a.sin(), w * (3.0 * a).sin()]
                })
                .collect();
            let line = Polyline::new(&pts, closed);
            let grid = SegmentGrid::new(line);
            for q in queries {
                prop_assert_eq!(grid.closest_point(q), line.closest_point(q));
                prop_assert_eq!(grid.nearest_vertex(q), brute_vertex(&pts, q));
            }
        }
    }

    #[test]
    fn a_single_point_and_a_straight_line_are_answered() {
        let one = [[1.0, 2.0, 3.0]];
        let grid = SegmentGrid::new(Polyline::new(&one, false));
        assert_eq!(grid.closest_point([5.0, 5.0, 5.0]), [1.0, 2.0, 3.0]);
        assert_eq!(grid.nearest_vertex([5.0, 5.0, 5.0]), 0);
        let line: Vec<[f64; 3]> = (0..50).map(|i| [i as f64, 0.0, 0.0]).collect();
        let grid = SegmentGrid::new(Polyline::new(&line, false));
        assert_eq!(grid.closest_point([20.5, 7.0, 0.0]), [20.5, 0.0, 0.0]);
        assert_eq!(grid.closest_point([-10.0, 0.0, 0.0]), [0.0, 0.0, 0.0]);
        assert_eq!(grid.nearest_vertex([80.0, 1.0, 0.0]), 49);
    }
}
