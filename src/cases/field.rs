//! The known smooth deformation fields that turn a nominal part into its "measured" shape.

pub use twinmorph_geom::vec::unit_or_zero as normalize;

/// A smooth field over the box `[lo, hi]`: out-of-plane bending and twist (up to about
/// `amplitude` mm) plus a smaller in-plane stretch/shear, as a springback-like deviation.
#[derive(Debug, Clone, Copy)]
pub struct KnownField {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub amplitude: f64,
}

impl KnownField {
    pub fn for_points(points: &[[f64; 3]], amplitude: f64) -> KnownField {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        KnownField { lo, hi, amplitude }
    }

    pub fn displacement(&self, p: [f64; 3]) -> [f64; 3] {
        use std::f64::consts::PI;
        let s = |k: usize| {
            let span = (self.hi[k] - self.lo[k]).max(1e-9);
            (p[k] - self.lo[k]) / span // 0..1
        };
        let (u, v, w) = (s(0), s(1), s(2));
        let a = self.amplitude;
        let bend = (PI * u).sin() * (0.6 + 0.4 * (PI * v).sin());
        let twist = (u - 0.5) * (v - 0.5) * 2.0;
        let dz = a * (0.7 * bend + 0.5 * twist) + 0.1 * a * w;
        let dx = 0.25 * a * (PI * v).sin() * (0.5 + u);
        let dy = 0.15 * a * (PI * u).cos() + 0.1 * a * w;
        [dx, dy, dz]
    }

    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let d = self.displacement(p);
        [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
    }
}
