//! Parametric sheet-metal parts as plain shell meshes (quads, or triangles on request):
//! the bead panel with a hole, the hat-section rail, the bent bracket and the skin+rail assembly.

/// A shell mesh of one part: coordinates and faces (3 or 4 dense node indices).
#[derive(Debug, Clone, Default)]
pub struct ShellMesh {
    pub coords: Vec<[f64; 3]>,
    pub faces: Vec<Vec<u32>>,
}

impl ShellMesh {
    /// Append `other`, merging nodes that coincide within `tol`.
    pub fn merge(&mut self, other: &ShellMesh, tol: f64) {
        let mut map = Vec::with_capacity(other.coords.len());
        let key = |p: &[f64; 3]| [(p[0] / tol).round() as i64, (p[1] / tol).round() as i64, (p[2] / tol).round() as i64];
        let mut index: std::collections::HashMap<[i64; 3], u32> = self.coords.iter().enumerate().map(|(i, p)| (key(p), i as u32)).collect();
        for p in &other.coords {
            let k = key(p);
            let id = *index.entry(k).or_insert_with(|| {
                self.coords.push(*p);
                (self.coords.len() - 1) as u32
            });
            map.push(id);
        }
        for f in &other.faces {
            self.faces.push(f.iter().map(|&i| map[i as usize]).collect());
        }
    }

    /// Split every quad into two triangles, alternating the diagonal in a checkerboard.
    pub fn triangulated(&self) -> ShellMesh {
        let mut faces = Vec::with_capacity(self.faces.len() * 2);
        for (k, f) in self.faces.iter().enumerate() {
            if f.len() == 4 {
                if k % 2 == 0 {
                    faces.push(vec![f[0], f[1], f[2]]);
                    faces.push(vec![f[0], f[2], f[3]]);
                } else {
                    faces.push(vec![f[0], f[1], f[3]]);
                    faces.push(vec![f[1], f[2], f[3]]);
                }
            } else {
                faces.push(f.clone());
            }
        }
        ShellMesh { coords: self.coords.clone(), faces }
    }

    pub fn map_coords(&mut self, f: impl Fn([f64; 3]) -> [f64; 3]) {
        for p in &mut self.coords {
            *p = f(*p);
        }
    }
}

/// A structured `nu × nv` grid of quads over `p(u, v)`, u and v in [0, 1].
pub fn grid(nu: usize, nv: usize, p: impl Fn(f64, f64) -> [f64; 3]) -> ShellMesh {
    let mut m = ShellMesh::default();
    for j in 0..=nv {
        for i in 0..=nu {
            m.coords.push(p(i as f64 / nu as f64, j as f64 / nv as f64));
        }
    }
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    for j in 0..nv {
        for i in 0..nu {
            m.faces.push(vec![id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    m
}

/// An O-grid: the square `[cx±a] × [cy±a]` with a central hole of radius `r`; `m` divisions
/// per square side, `n` radial divisions (graded towards the hole).
pub fn o_grid(cx: f64, cy: f64, a: f64, r: f64, m: usize, n: usize) -> ShellMesh {
    let around = 4 * m;
    let square = |k: usize| -> [f64; 2] {
        let side = k / m;
        let s = (k % m) as f64 / m as f64 * 2.0 - 1.0;
        match side {
            0 => [a, -a + (s + 1.0) * a],  // right side, upwards
            1 => [a - (s + 1.0) * a, a],   // top, leftwards
            2 => [-a, a - (s + 1.0) * a],  // left, downwards
            _ => [-a + (s + 1.0) * a, -a], // bottom, rightwards
        }
    };
    let mut mesh = ShellMesh::default();
    for j in 0..=n {
        let t = j as f64 / n as f64;
        let t = t.powf(1.3);
        for k in 0..around {
            let q = square(k);
            let th = q[1].atan2(q[0]);
            let c = [r * th.cos(), r * th.sin()];
            mesh.coords.push([cx + (1.0 - t) * c[0] + t * q[0], cy + (1.0 - t) * c[1] + t * q[1], 0.0]);
        }
    }
    let id = |k: usize, j: usize| (j * around + k % around) as u32;
    for j in 0..n {
        for k in 0..around {
            mesh.faces.push(vec![id(k, j), id(k, j + 1), id(k + 1, j + 1), id(k + 1, j)]);
        }
    }
    mesh
}

/// A planar profile given by corner points with fillets of radius `r`, sampled with spacing
/// about `h` on straights and `arc_segments` segments per fillet. Returns points (y, z).
pub fn filleted_profile(corners: &[[f64; 2]], r: f64, h: f64, arc_segments: usize) -> Vec<[f64; 2]> {
    let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
    let norm = |a: [f64; 2]| (a[0] * a[0] + a[1] * a[1]).sqrt();
    let unit = |a: [f64; 2]| {
        let l = norm(a);
        [a[0] / l, a[1] / l]
    };
    // Tangent points and arcs at each interior corner: (from, to, arc (centre, a1, a2)).
    type Arc = ([f64; 2], f64, f64);
    let mut pieces: Vec<([f64; 2], [f64; 2], Option<Arc>)> = Vec::new();
    let mut start = corners[0];
    for w in corners.windows(3) {
        let (p0, p1, p2) = (w[0], w[1], w[2]);
        let d1 = unit(sub(p0, p1));
        let d2 = unit(sub(p2, p1));
        let cosang = (d1[0] * d2[0] + d1[1] * d2[1]).clamp(-1.0, 1.0);
        let half = cosang.acos() / 2.0;
        let dist = r / half.tan();
        let t1 = [p1[0] + d1[0] * dist, p1[1] + d1[1] * dist];
        let t2 = [p1[0] + d2[0] * dist, p1[1] + d2[1] * dist];
        let bis = unit([d1[0] + d2[0], d1[1] + d2[1]]);
        let cdist = r / half.sin();
        let c = [p1[0] + bis[0] * cdist, p1[1] + bis[1] * cdist];
        let a1 = (t1[1] - c[1]).atan2(t1[0] - c[0]);
        let mut a2 = (t2[1] - c[1]).atan2(t2[0] - c[0]);
        let mut da = a2 - a1;
        if da > std::f64::consts::PI {
            da -= 2.0 * std::f64::consts::PI;
        }
        if da < -std::f64::consts::PI {
            da += 2.0 * std::f64::consts::PI;
        }
        a2 = a1 + da;
        pieces.push((start, t1, Some((c, a1, a2))));
        start = t2;
    }
    pieces.push((start, corners[corners.len() - 1], None));
    let mut out = vec![corners[0]];
    for (a, b, arc) in pieces {
        let len = norm(sub(b, a));
        let n = ((len / h).round() as usize).max(1);
        for i in 1..=n {
            let t = i as f64 / n as f64;
            out.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
        }
        if let Some((c, a1, a2)) = arc {
            for i in 1..=arc_segments {
                let ang = a1 + (a2 - a1) * i as f64 / arc_segments as f64;
                out.push([c[0] + r * ang.cos(), c[1] + r * ang.sin()]);
            }
        }
    }
    out
}

/// Extrude a profile (y, z) along x from 0 to `length` with `nx` divisions.
pub fn extrude(profile: &[[f64; 2]], length: f64, nx: usize) -> ShellMesh {
    let np = profile.len();
    let mut m = ShellMesh::default();
    for i in 0..=nx {
        let x = length * i as f64 / nx as f64;
        for p in profile {
            m.coords.push([x, p[0], p[1]]);
        }
    }
    let id = |i: usize, j: usize| (i * np + j) as u32;
    for i in 0..nx {
        for j in 0..np - 1 {
            m.faces.push(vec![id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    m
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Bead panel 200 × 120 mm with a Ø30 hole and a 4 mm bead; element size ≈ `h` mm.
pub fn bead_panel(h: f64) -> ShellMesh {
    let m = ((120.0 / h).round() as usize).max(4);
    let n = ((45.0 / h).round() as usize).max(2);
    let mut mesh = o_grid(-40.0, 0.0, 60.0, 15.0, m, n);
    let right = grid(((80.0 / h).round() as usize).max(2), m, |u, v| [20.0 + 80.0 * u, -60.0 + 120.0 * v, 0.0]);
    mesh.merge(&right, 1e-6);
    mesh.map_coords(|[x, y, _]| {
        let taper = smoothstep(-95.0, -80.0, x) * (1.0 - smoothstep(80.0, 95.0, x));
        let bead = 4.0 * (-((y - 38.0) / 7.0).powi(2)).exp() * taper;
        [x, y, bead]
    });
    mesh
}

/// Hat-section rail 300 mm long: flanges, drafted walls 40 mm high, top 40 mm wide, R3 bends.
pub fn hat_rail(h: f64) -> ShellMesh {
    let corners = [[-55.0, 0.0], [-28.0, 0.0], [-22.0, 40.0], [22.0, 40.0], [28.0, 0.0], [55.0, 0.0]];
    let arc = ((6.0 * 4.0 / h).round() as usize).clamp(6, 24);
    let profile = filleted_profile(&corners, 4.0, h, arc);
    extrude(&profile, 300.0, ((300.0 / h).round() as usize).max(4))
}

/// L-bracket folded without a radius: 60 mm leg, sharp 90° fold, 50 mm leg, 40 mm wide; quads.
pub fn sharp_bracket(h: f64) -> ShellMesh {
    let corners: [[f64; 2]; 3] = [[0.0, 0.0], [60.0, 0.0], [60.0, 50.0]];
    let mut profile = vec![corners[0]];
    for w in corners.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = (((b[0] - a[0]).hypot(b[1] - a[1]) / h).round() as usize).max(1);
        profile.extend((1..=n).map(|i| i as f64 / n as f64).map(|t| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]));
    }
    extrude(&profile, 40.0, ((40.0 / h).round() as usize).max(2))
}

/// L-bracket: 60 mm leg, R4 90° bend, 50 mm leg, 40 mm wide; triangles.
pub fn bent_bracket(h: f64) -> ShellMesh {
    let corners = [[0.0, 0.0], [60.0, 0.0], [60.0, 50.0]];
    let arc = ((6.0 * 4.0 / h).round() as usize).clamp(6, 24);
    let profile = filleted_profile(&corners, 4.0, h, arc);
    extrude(&profile, 40.0, ((40.0 / h).round() as usize).max(2)).triangulated()
}
