//! Query order along a 3-D Morton (Z-order) curve: neighbouring queries then walk the same
//! BVH nodes, which keeps them in cache (3.5–5× faster, docs/GEOMETRY.md §1.4). Computed once per FE mesh.

use crate::vec::V3;

/// A permutation of query indices (visit order).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueryOrder {
    perm: Vec<u32>,
}

impl QueryOrder {
    /// Points in their given order.
    pub fn identity(n: usize) -> QueryOrder {
        QueryOrder { perm: (0..n as u32).collect() }
    }

    /// Points sorted by the Morton code of their position quantised to 21 bits per axis inside
    /// the points' bounding box (non-finite points last, ties by index).
    pub fn morton(points: &[V3]) -> QueryOrder {
        let finite: Vec<V3> = points.iter().copied().filter(|p| p.iter().all(|c| c.is_finite())).collect();
        let Some((lo, hi)) = crate::vec::bbox(&finite) else {
            return QueryOrder::identity(points.len());
        };
        let ext = (0..3).map(|k| hi[k] - lo[k]).fold(0.0f64, f64::max);
        let s = if ext > 0.0 { ((1u64 << 21) - 1) as f64 / ext } else { 0.0 };
        let mut keyed: Vec<(u64, u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let code = if p.iter().all(|c| c.is_finite()) {
                    let q = |k: usize| ((p[k] - lo[k]) * s).clamp(0.0, ((1u64 << 21) - 1) as f64) as u64;
                    spread(q(0)) | (spread(q(1)) << 1) | (spread(q(2)) << 2)
                } else {
                    u64::MAX
                };
                (code, i as u32)
            })
            .collect();
        keyed.sort_unstable();
        QueryOrder { perm: keyed.into_iter().map(|(_, i)| i).collect() }
    }

    pub fn perm(&self) -> &[u32] {
        &self.perm
    }

    pub fn len(&self) -> usize {
        self.perm.len()
    }

    pub fn is_empty(&self) -> bool {
        self.perm.is_empty()
    }
}

/// Inserts two zero bits between each of the low 21 bits.
fn spread(mut x: u64) -> u64 {
    x &= 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f00000000ffff;
    x = (x | (x << 16)) & 0x1f0000ff0000ff;
    x = (x | (x << 8)) & 0x100f00f00f00f00f;
    x = (x | (x << 4)) & 0x10c30c30c30c30c3;
    x = (x | (x << 2)) & 0x1249249249249249;
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_interleaves() {
        assert_eq!(spread(0b111), 0b1001001);
        assert_eq!(spread(0x1f_ffff).count_ones(), 21);
    }

    #[test]
    fn order_is_a_permutation_and_groups_neighbours() {
        let pts = vec![[0.0, 0.0, 0.0], [10.0, 10.0, 10.0], [0.1, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [9.9, 10.0, 10.0]];
        let o = QueryOrder::morton(&pts);
        let mut sorted = o.perm().to_vec();
        sorted.sort();
        assert_eq!(sorted, vec![0, 1, 2, 3, 4]);
        assert_eq!(o.perm(), &[0, 2, 4, 1, 3]);
    }
}
