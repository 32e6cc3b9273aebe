//! Table-4 element quality for the loop's guard: indices of the failing faces.

use twinmorph_geom::{check_quality, QualityLimits};

/// Faces failing any Table-4 criterion (ABAQUS defaults, see `twinmorph_geom::quality`).
pub fn table4_failures(coords: &[[f64; 3]], faces: &[Vec<u32>]) -> Vec<u32> {
    check_quality(coords, faces, &QualityLimits::default()).failing.into_iter().map(|(i, _)| i).collect()
}
