//! Units sanity check: a scan in inches or metres against a model in mm (or the reverse) shows
//! up as a bounding-box size ratio near 25.4 or 1000.

use crate::vec::{dist, V3};

/// The suspected unit mix-up.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("unit mismatch? the scan's bounding box is {ratio:.4}× the model's (close to {factor}: {hint}); give --scan-scale to convert the scan, or --scan-scale 1 to keep it")]
pub struct UnitMismatch {
    /// scan bbox diagonal / model bbox diagonal.
    pub ratio: f64,
    /// The nearby conversion factor (25.4, 1000, 1/25.4 or 1/1000).
    pub factor: f64,
    pub hint: &'static str,
}

/// Compares bounding-box diagonals; `Err` when their ratio is within a factor 1.3 of 25.4 or
/// 1000 or their inverses. A partial scan (ratio < 1) does not trigger it unless it is ~1/25.4
/// or ~1/1000 of the model.
pub fn check_units(model_bbox: (V3, V3), scan_bbox: (V3, V3)) -> Result<(), UnitMismatch> {
    let dm = dist(model_bbox.0, model_bbox.1);
    let ds = dist(scan_bbox.0, scan_bbox.1);
    if !(dm > 0.0 && ds > 0.0) {
        return Ok(());
    }
    let ratio = ds / dm;
    let cases: [(f64, &'static str); 4] = [
        (25.4, "scan in mm, model in inches?"),
        (1000.0, "scan in mm, model in metres?"),
        (1.0 / 25.4, "scan in inches, model in mm?"),
        (1.0 / 1000.0, "scan in metres, model in mm?"),
    ];
    for (factor, hint) in cases {
        let r = ratio / factor;
        if (1.0 / 1.3..=1.3).contains(&r) {
            return Err(UnitMismatch { ratio, factor, hint });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratios() {
        let m = ([0.0; 3], [100.0, 50.0, 10.0]);
        let s = |k: f64| ([0.0; 3], [100.0 * k, 50.0 * k, 10.0 * k]);
        assert!(check_units(m, s(1.0)).is_ok());
        assert!(check_units(m, s(0.6)).is_ok());
        assert_eq!(check_units(m, s(1000.0)).unwrap_err().factor, 1000.0);
        assert_eq!(check_units(m, s(25.4)).unwrap_err().factor, 25.4);
        assert_eq!(check_units(m, s(1.0 / 25.4)).unwrap_err().factor, 1.0 / 25.4);
        assert!(check_units(m, s(1e-3)).unwrap_err().to_string().starts_with("unit mismatch?"));
        assert!(check_units(m, s(5.0)).is_ok());
    }
}
