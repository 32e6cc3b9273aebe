//! `*Instance` placement: a translation, then an optional rotation by an angle (degrees,
//! right-hand rule) about the axis through points a and b (Abaqus data lines 1 and 2).

use twinmorph_geom::vec::{add, norm, sub};

/// Instance placement; `Transform::default()` is the identity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Transform {
    pub translation: [f64; 3],
    /// (a, b, angle in degrees) about the axis a→b, applied after the translation.
    pub rotation: Option<([f64; 3], [f64; 3], f64)>,
}

impl Transform {
    pub fn is_identity(&self) -> bool {
        self.translation == [0.0; 3] && self.rotation.is_none_or(|r| r.2 == 0.0)
    }

    /// Rotation matrix (row-major) of the rotation part, identity without one.
    fn matrix(&self, sign: f64) -> [[f64; 3]; 3] {
        let Some((a, b, deg)) = self.rotation else {
            return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        };
        let d = sub(b, a);
        let len = norm(d);
        if len == 0.0 {
            return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        }
        let [x, y, z] = [d[0] / len, d[1] / len, d[2] / len];
        let t = sign * deg.to_radians();
        let (s, c) = t.sin_cos();
        let k = 1.0 - c;
        [
            [c + x * x * k, x * y * k - z * s, x * z * k + y * s],
            [y * x * k + z * s, c + y * y * k, y * z * k - x * s],
            [z * x * k - y * s, z * y * k + x * s, c + z * z * k],
        ]
    }

    fn rotate(&self, p: [f64; 3], sign: f64) -> [f64; 3] {
        let Some((a, _, _)) = self.rotation else { return p };
        let m = self.matrix(sign);
        let q = sub(p, a);
        add(
            [
                m[0][0] * q[0] + m[0][1] * q[1] + m[0][2] * q[2],
                m[1][0] * q[0] + m[1][1] * q[1] + m[1][2] * q[2],
                m[2][0] * q[0] + m[2][1] * q[1] + m[2][2] * q[2],
            ],
            a,
        )
    }

    /// Part-local → global.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        self.rotate(add(p, self.translation), 1.0)
    }

    /// Global → part-local.
    pub fn inverse(&self, g: [f64; 3]) -> [f64; 3] {
        sub(self.rotate(g, -1.0), self.translation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_turn_about_z_after_translation() {
        let t = Transform { translation: [1.0, 0.0, 0.0], rotation: Some(([0.0; 3], [0.0, 0.0, 1.0], 90.0)) };
        let g = t.apply([1.0, 0.0, 5.0]);
        assert!((g[0] - 0.0).abs() < 1e-12 && (g[1] - 2.0).abs() < 1e-12 && (g[2] - 5.0).abs() < 1e-12, "{g:?}");
        let back = t.inverse(g);
        assert!((back[0] - 1.0).abs() < 1e-12 && back[1].abs() < 1e-12 && (back[2] - 5.0).abs() < 1e-12);
        assert!(Transform::default().is_identity());
        assert!(!t.is_identity());
    }
}
