//! The flattened FE model as plain arrays and the morph load case: what the morph loop hands a
//! solver. Nodes are dense 0-based indices; deck ids are kept alongside for decks and messages.

mod model;
pub mod restraint;

pub use model::*;

/// What one node of the morph load case is made to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Prescribed {
    /// Displacement `value` along the unit `normal` (u·n = value); the two in-plane
    /// translations stay free. Paper, Algorithm 1 line 22, class "normal BC".
    Normal { normal: [f64; 3], value: f64 },
    /// Full 3-DOF translation (perimeter nodes after registration, Algorithm 1 line 12).
    Vector([f64; 3]),
}

/// The morph load case: linear elastic static, Eq. 2 of the paper, driven only by
/// prescribed displacements. Node indices are dense (see crate docs); each node at most once.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadCase {
    pub prescribed: Vec<(u32, Prescribed)>,
}

impl LoadCase {
    /// The largest prescribed displacement magnitude (0 for an empty load case).
    pub fn max_magnitude(&self) -> f64 {
        self.prescribed
            .iter()
            .map(|(_, p)| match p {
                Prescribed::Normal { value, .. } => value.abs(),
                Prescribed::Vector(v) => (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
            })
            .fold(0.0, f64::max)
    }
}

/// Nodal translations in global axes, one per dense node index of the model.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Displacements {
    pub u: Vec<[f64; 3]>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_magnitude_covers_both_kinds() {
        let lc = LoadCase {
            prescribed: vec![(0, Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: -2.0 }), (1, Prescribed::Vector([1.0, 1.0, 1.0]))],
        };
        assert!((lc.max_magnitude() - 2.0).abs() < 1e-15);
        assert_eq!(LoadCase::default().max_magnitude(), 0.0);
    }
}
