//! The known smooth deformation fields that turn a nominal part into its "measured" shape.

pub use twinmorph_geom::vec::unit_or_zero as normalize;

/// A smooth field over the box `[lo, hi]`, of one of two shapes (up to about `amplitude` mm).
#[derive(Debug, Clone, Copy)]
pub struct KnownField {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub amplitude: f64,
    pub shape: FieldShape,
}

/// What the known field does to the part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldShape {
    /// Out-of-plane bending and twist plus a smaller in-plane stretch and shear: springback.
    Springback,
    /// An off-centre bump with its edges sliding in-plane, which leaves the box's four corners
    /// exactly in place: a corner that moves in the morph has slid.
    Bump,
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
        KnownField { lo, hi, amplitude, shape: FieldShape::Springback }
    }

    pub fn displacement(&self, p: [f64; 3]) -> [f64; 3] {
        let s = |k: usize| {
            let span = (self.hi[k] - self.lo[k]).max(1e-9);
            (p[k] - self.lo[k]) / span // 0..1
        };
        let (u, v, w) = (s(0), s(1), s(2));
        match self.shape {
            FieldShape::Springback => self.springback(u, v, w),
            FieldShape::Bump => self.bump(u, v),
        }
    }

    fn springback(&self, u: f64, v: f64, w: f64) -> [f64; 3] {
        use std::f64::consts::PI;
        let a = self.amplitude;
        let bend = (PI * u).sin() * (0.6 + 0.4 * (PI * v).sin());
        let twist = (u - 0.5) * (v - 0.5) * 2.0;
        let dz = a * (0.7 * bend + 0.5 * twist) + 0.1 * a * w;
        let dx = 0.25 * a * (PI * v).sin() * (0.5 + u);
        let dy = 0.15 * a * (PI * u).cos() + 0.1 * a * w;
        [dx, dy, dz]
    }

    /// A Gaussian bump less its bilinear interpolation between the corners (0 at the corners),
    /// and in-plane sliding along the edges that vanishes at the corners.
    fn bump(&self, u: f64, v: f64) -> [f64; 3] {
        use std::f64::consts::PI;
        let g = |u: f64, v: f64| (-((u - 0.42).powi(2) + (v - 0.57).powi(2)) / (2.0 * 0.18f64.powi(2))).exp();
        let corners = (1.0 - u) * (1.0 - v) * g(0.0, 0.0) + u * (1.0 - v) * g(1.0, 0.0) + (1.0 - u) * v * g(0.0, 1.0) + u * v * g(1.0, 1.0);
        let a = self.amplitude;
        let dx = 0.1 * a * (PI * u).sin() * (0.5 + 0.5 * v);
        let dy = 0.07 * a * (PI * v).sin() * (0.3 + 0.7 * u);
        [dx, dy, a * (g(u, v) - corners)]
    }

    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let d = self.displacement(p);
        [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
    }
}
