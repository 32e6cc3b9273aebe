//! Deviation colour maps of the shell surface: three views (along the smallest principal axis
//! and two oblique ones), faces filled by tiny-skia in depth order, as PNG.

use twinmorph_geom::vec::{dot, sub};

/// Width of the tolerance band drawn green, mm (GOM's habit: green is within tolerance).
pub const BAND_MM: f64 = 0.05;
pub const MAP_W: u32 = 480;
pub const MAP_H: u32 = 360;

/// A view: screen x and y axes and the direction towards the viewer.
#[derive(Debug, Clone, Copy)]
pub struct View {
    pub name: &'static str,
    pub right: [f64; 3],
    pub up: [f64; 3],
    pub towards: [f64; 3],
}

fn rotate(v: [f64; 3], axis: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    let k = axis;
    let kxv = [k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]];
    let kv = dot(k, v);
    std::array::from_fn(|i| v[i] * c + kxv[i] * s + k[i] * kv * (1.0 - c))
}

/// Views from the principal axes (rows, largest moment first): along the smallest axis, then
/// tilted 50° about the first and about the second axis.
pub fn views(axes: &[[f64; 3]; 3]) -> [View; 3] {
    let [e1, e2, e3] = *axes;
    let tilt = 50f64.to_radians();
    let about_e1 =
        View { name: "oblique (tilted about the long axis)", right: e1, up: rotate(e2, e1, tilt), towards: rotate(e3, e1, tilt) };
    let about_e2 =
        View { name: "oblique (tilted about the short axis)", right: rotate(e1, e2, -tilt), up: e2, towards: rotate(e3, e2, -tilt) };
    [View { name: "along the smallest principal axis", right: e1, up: e2, towards: e3 }, about_e1, about_e2]
}

/// The colour of a signed distance for scale limit `limit`: green in the band, white→red
/// above, white→blue below, grey where unknown.
pub fn colour(v: f64, limit: f64) -> [u8; 3] {
    if !v.is_finite() {
        return [170, 170, 170];
    }
    if v.abs() <= BAND_MM {
        return [60, 170, 75];
    }
    let t = ((v.abs() - BAND_MM) / (limit - BAND_MM).max(1e-9)).clamp(0.0, 1.0);
    let mix = |a: f64, b: f64| (a + (b - a) * (0.35 + 0.65 * t)).round() as u8;
    if v > 0.0 {
        [mix(255.0, 205.0), mix(255.0, 25.0), mix(255.0, 30.0)]
    } else {
        [mix(255.0, 30.0), mix(255.0, 60.0), mix(255.0, 200.0)]
    }
}

/// Screen placement of a view: model → pixel, the same for every map drawn in this view.
pub struct Frame {
    view: View,
    centre: [f64; 3],
    scale: f64,
}

impl Frame {
    pub fn fit(view: View, coords: &[[f64; 3]]) -> Frame {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &p in coords {
            let q = [dot(p, view.right), dot(p, view.up)];
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let span = [(hi[0] - lo[0]).max(1e-9), (hi[1] - lo[1]).max(1e-9)];
        let scale = 0.92 * (MAP_W as f64 / span[0]).min(MAP_H as f64 / span[1]);
        let mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let centre = std::array::from_fn(|i| view.right[i] * mid[0] + view.up[i] * mid[1]);
        Frame { view, centre, scale }
    }

    /// Pixel position (x right, y down) and depth towards the viewer.
    pub fn project(&self, p: [f64; 3]) -> (f32, f32, f64) {
        let d = sub(p, self.centre);
        let x = MAP_W as f64 / 2.0 + self.scale * dot(d, self.view.right);
        let y = MAP_H as f64 / 2.0 - self.scale * dot(d, self.view.up);
        (x as f32, y as f32, dot(d, self.view.towards))
    }
}

/// The map as PNG: each face filled with the colour of its nodes' mean value, far faces first.
pub fn render<F: AsRef<[u32]>>(frame: &Frame, coords: &[[f64; 3]], faces: &[F], values: &[f64], limit: f64) -> Result<Vec<u8>, String> {
    let colours: Vec<[u8; 3]> = faces.iter().map(|f| colour(mean_known(f.as_ref(), values), limit)).collect();
    let pixmap = fill_faces(frame, coords, faces, &colours)?;
    pixmap.encode_png().map_err(|e| format!("cannot encode the map: {e}"))
}

/// The mean of the finite values at a face's nodes (NaN when none is).
fn mean_known(f: &[u32], values: &[f64]) -> f64 {
    let known: Vec<f64> = f.iter().map(|&n| values[n as usize]).filter(|v| v.is_finite()).collect();
    if known.is_empty() {
        f64::NAN
    } else {
        known.iter().sum::<f64>() / known.len() as f64
    }
}

/// The model in one grey with its outline edges drawn over it, green where `matched` holds
/// at both ends and red elsewhere.
pub fn render_outline(frame: &Frame, coords: &[[f64; 3]], faces: &[Vec<u32>], matched: &[bool]) -> Result<Vec<u8>, String> {
    use tiny_skia::{Paint, PathBuilder, Stroke, Transform};
    let mut pixmap = fill_faces(frame, coords, faces, &vec![[225, 225, 225]; faces.len()])?;
    let mut paint = Paint { anti_alias: true, ..Paint::default() };
    let stroke = Stroke { width: 2.5, ..Stroke::default() };
    for [a, b] in twinmorph_geom::topo::EdgeTable::new(faces).boundary_edges() {
        let ok = matched[a as usize] && matched[b as usize];
        if ok {
            paint.set_color_rgba8(30, 150, 60, 255);
        } else {
            paint.set_color_rgba8(210, 40, 40, 255);
        }
        let ((xa, ya, _), (xb, yb, _)) = (frame.project(coords[a as usize]), frame.project(coords[b as usize]));
        if (xa, ya) == (xb, yb) {
            // an edge seen end-on: no line to draw (tiny-skia would log a failed stroke)
            continue;
        }
        let mut pb = PathBuilder::new();
        pb.move_to(xa, ya);
        pb.line_to(xb, yb);
        if let Some(path) = pb.finish() {
            pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
    }
    pixmap.encode_png().map_err(|e| format!("cannot encode the map: {e}"))
}

/// Faces filled in their colours, far faces first (painter's order along the view).
fn fill_faces<F: AsRef<[u32]>>(frame: &Frame, coords: &[[f64; 3]], faces: &[F], colours: &[[u8; 3]]) -> Result<tiny_skia::Pixmap, String> {
    use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Transform};
    let mut pixmap = Pixmap::new(MAP_W, MAP_H).ok_or("cannot make the map's pixmap")?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let projected: Vec<(f32, f32, f64)> = coords.iter().map(|&p| frame.project(p)).collect();
    let depth = |f: &[u32]| f.iter().map(|&i| projected[i as usize].2).sum::<f64>() / f.len() as f64;
    let mut order: Vec<usize> = (0..faces.len()).collect();
    order.sort_by(|&a, &b| depth(faces[a].as_ref()).total_cmp(&depth(faces[b].as_ref())));
    let mut paint = Paint { anti_alias: false, ..Paint::default() };
    for i in order {
        let f = faces[i].as_ref();
        let [r, g, b] = colours[i];
        paint.set_color_rgba8(r, g, b, 255);
        let mut pb = PathBuilder::new();
        for (k, &n) in f.iter().enumerate() {
            let (x, y, _) = projected[n as usize];
            if k == 0 {
                pb.move_to(x, y);
            } else {
                pb.line_to(x, y);
            }
        }
        pb.close();
        // a face seen edge-on along an axis is a line: it covers no pixel, and tiny-skia
        // logs a warning for each such fill (thousands on an extruded rail's top view)
        let Some(path) = pb.finish().filter(|p| p.bounds().width() > 0.0 && p.bounds().height() > 0.0) else { continue };
        pixmap.fill_path(&path, &paint, FillRule::Winding, Transform::identity(), None);
    }
    Ok(pixmap)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_follow_the_sign_and_the_band() {
        assert_eq!(colour(0.01, 1.0), [60, 170, 75]);
        let red = colour(0.8, 1.0);
        let blue = colour(-0.8, 1.0);
        assert!(red[0] > 150 && red[1] < 100 && red[2] < 100, "{red:?}");
        assert!(blue[2] > 150 && blue[0] < 100, "{blue:?}");
        assert_eq!(colour(f64::NAN, 1.0), [170, 170, 170]);
    }

    /// Counts the warnings logged through the `log` facade (tiny-skia's).
    struct Warnings(std::sync::atomic::AtomicUsize);
    impl log::Log for Warnings {
        fn enabled(&self, m: &log::Metadata) -> bool {
            m.level() <= log::Level::Warn
        }
        fn log(&self, r: &log::Record) {
            if self.enabled(r.metadata()) {
                self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        }
        fn flush(&self) {}
    }

    #[test]
    fn a_face_seen_edge_on_and_an_edge_seen_end_on_log_nothing() {
        static WARNINGS: Warnings = Warnings(std::sync::atomic::AtomicUsize::new(0));
        log::set_logger(&WARNINGS).expect("no other logger in these tests");
        log::set_max_level(log::LevelFilter::Warn);
        // a square in z = 0 and one standing in x = 0.5: seen along z, the second is a line
        let coords = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.0, 0.0],
            [0.5, 1.0, 0.0],
            [0.5, 1.0, 1.0],
            [0.5, 0.0, 1.0],
        ];
        let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let frame = Frame::fit(views(&axes)[0], &coords);
        let faces = [vec![0u32, 1, 2, 3], vec![4, 5, 6, 7]];
        render(&frame, &coords, &faces, &[0.5; 8], 1.0).unwrap();
        // and its outline edges along z are points
        render_outline(&frame, &coords, &[faces[1].clone()], &[true; 8]).unwrap();
        assert_eq!(WARNINGS.0.load(std::sync::atomic::Ordering::Relaxed), 0);
    }

    #[test]
    fn a_square_fills_the_middle_of_the_map() {
        let coords = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let frame = Frame::fit(views(&axes)[0], &coords);
        let (x, y, _) = frame.project([0.5, 0.5, 0.0]);
        assert!((x - MAP_W as f32 / 2.0).abs() < 1e-3 && (y - MAP_H as f32 / 2.0).abs() < 1e-3);
        let png = render(&frame, &coords, &[vec![0u32, 1, 2, 3]], &[0.5; 4], 1.0).unwrap();
        let pixmap = tiny_skia::Pixmap::decode_png(&png).unwrap();
        let px = pixmap.pixel(MAP_W / 2, MAP_H / 2).unwrap();
        assert_eq!([px.red(), px.green(), px.blue()], colour(0.5, 1.0));
        let corner = pixmap.pixel(1, 1).unwrap();
        assert_eq!([corner.red(), corner.green(), corner.blue()], [255, 255, 255]);
    }
}
