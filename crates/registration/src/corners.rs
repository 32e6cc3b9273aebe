//! Sharp outline corners as landmarks: found on the FE perimeter and on the scan outline, paired,
//! and pinned, so that a corner node goes to the scan's corner instead of sliding along an edge.

use crate::polyline::{angle_between, Polyline};
use twinmorph_geom::vec::{add, dist, dot, scale, sub, unit_or_zero};

/// A corner of a curve: the point index, its turning angle (radians) and the unit bisector
/// pointing to the inside of the turn (independent of the curve's direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    pub index: usize,
    pub turn: f64,
    pub bisector: [f64; 3],
    /// Where the corner is: the point itself on an FE perimeter, where the edges meet on a scan.
    pub point: [f64; 3],
}

/// Outline corners turning more than this (degrees) are landmarks: a corner of 150° inside
/// turns by 30°, and mesh and field take a few degrees off it.
pub const MIN_CORNER_TURN_DEG: f64 = 20.0;

/// Turning and bisector at `p` between the chords from `a` and to `b`.
fn turn_at(a: [f64; 3], p: [f64; 3], b: [f64; 3]) -> Option<(f64, [f64; 3])> {
    let (u, v) = (unit_or_zero(sub(p, a)), unit_or_zero(sub(b, p)));
    if dot(u, u) == 0.0 || dot(v, v) == 0.0 {
        return None;
    }
    Some((angle_between(u, v), unit_or_zero(sub(v, u))))
}

/// How far (windows) either side of a corner its edges are fitted.
const FIT_SPAN: f64 = 2.5;

/// Corners of a curve measured over chords of arc length `window` either side of each point:
/// the points whose turning is at least `min_turn` (radians) and largest within 2.5 windows,
/// then measured again from the edges either side.
/// A window of about half an element keeps the zig-zag of a scan's boundary edges out.
pub fn sharp_corners(curve: &Polyline, window: f64, min_turn: f64) -> Vec<Corner> {
    let n = curve.points.len();
    if n < 3 || !(window > 0.0) {
        return Vec::new();
    }
    let cum = curve.cumulative();
    let length = curve.length();
    if !(length > 2.0 * window) {
        return Vec::new();
    }
    let mut found: Vec<Corner> = (0..n)
        .filter_map(|i| {
            let s = cum[i];
            if !curve.closed && (s < window || s > length - window) {
                return None;
            }
            let (a, b) = (curve.eval(&cum, length, s - window), curve.eval(&cum, length, s + window));
            let (turn, bisector) = turn_at(a, curve.points[i], b)?;
            (turn >= min_turn).then_some(Corner { index: i, turn, bisector, point: curve.points[i] })
        })
        .collect();
    found.sort_by(|a, b| b.turn.total_cmp(&a.turn).then(a.index.cmp(&b.index)));
    // one corner per span of the edge fits: a spike beside a corner makes side peaks
    let apart = |a: usize, b: usize| dist(curve.points[a], curve.points[b]) > FIT_SPAN * window;
    let mut kept: Vec<Corner> = Vec::new();
    for c in found {
        if kept.iter().all(|k| apart(k.index, c.index)) {
            kept.push(c);
        }
    }
    kept.sort_by_key(|c| c.index);
    let along = |a: usize, b: usize| {
        let d = (cum[a] - cum[b]).abs();
        if curve.closed {
            d.min(length - d)
        } else {
            d
        }
    };
    // an edge fit must not reach the next corner
    let alone: Vec<bool> = (0..kept.len())
        .map(|k| kept.iter().enumerate().all(|(j, o)| j == k || along(o.index, kept[k].index) > 2.0 * FIT_SPAN * window))
        .collect();
    for (c, alone) in kept.iter_mut().zip(alone) {
        if let Some(fitted) = edge_meet(curve, &cum, length, cum[c.index], window).filter(|_| alone) {
            *c = Corner { index: c.index, ..fitted };
        }
    }
    kept.retain(|c| c.turn >= min_turn);
    kept
}

/// Sharp corners of an FE perimeter: nodes turning by at least `min_turn` (between their two
/// elements) whose neighbours turn by at most half of it. A fillet spread over several nodes
/// is no landmark: sliding along it is the slip fix's business.
pub fn node_corners(curve: &Polyline, min_turn: f64) -> Vec<Corner> {
    let n = curve.points.len();
    let theta = curve.turning_angles();
    (0..n)
        .filter(|&i| {
            let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
            let end = !curve.closed && (i == 0 || i + 1 == n);
            !end && theta[i] >= min_turn && theta[prev] <= 0.5 * theta[i] && theta[next] <= 0.5 * theta[i]
        })
        .filter_map(|i| {
            let (turn, bisector) = turn_at(curve.points[(i + n - 1) % n], curve.points[i], curve.points[(i + 1) % n])?;
            Some(Corner { index: i, turn, bisector, point: curve.points[i] })
        })
        .collect()
}

/// Two corners are the same corner of the part when they turn alike (within a quarter of the
/// FE turn, at least 5°) and to the same side (bisectors within 60°). A smooth bend turns the
/// scan's half-element chords by half of what it turns an FE node's elements, so it fails.
fn alike(fe: &Corner, scan: &Corner) -> bool {
    let close_turn = (fe.turn - scan.turn).abs() <= (fe.turn / 4.0).max(5f64.to_radians());
    close_turn && dot(fe.bisector, scan.bisector) >= 0.5
}

/// Pairs of (FE corner, scan corner), one to one, nearest first: the FE corner's registered
/// target must lie within `tol` of the scan corner.
pub fn pair_corners(fe: &[Corner], targets: &[[f64; 3]], scan: &[Corner], tol: f64) -> Vec<(Corner, Corner)> {
    let mut options: Vec<(f64, usize, usize)> = Vec::new();
    for (i, f) in fe.iter().enumerate() {
        for (j, s) in scan.iter().enumerate() {
            let d = dist(targets[f.index], s.point);
            if d <= tol && alike(f, s) {
                options.push((d, i, j));
            }
        }
    }
    options.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let (mut fe_used, mut scan_used) = (vec![false; fe.len()], vec![false; scan.len()]);
    let mut pairs = Vec::new();
    for (_, i, j) in options {
        if !fe_used[i] && !scan_used[j] {
            fe_used[i] = true;
            scan_used[j] = true;
            pairs.push((fe[i], scan[j]));
        }
    }
    pairs.sort_by_key(|p| p.0.index);
    pairs
}

/// Targets on the scan curve with every paired FE corner moved exactly onto its scan corner.
/// Each node's place along the scan curve is corrected by an amount interpolated linearly, by
/// FE arc length, between the corners around it, so that the edges between stretch evenly.
/// `fe` is the FE perimeter at its current positions, `targets` its nodes' places on `scan`.
pub fn pin_corners(fe: &Polyline, targets: &[[f64; 3]], scan: &Polyline, pairs: &[(Corner, Corner)]) -> Vec<[f64; 3]> {
    if pairs.is_empty() || targets.len() != fe.points.len() {
        return targets.to_vec();
    }
    let (cum, length) = (scan.cumulative(), scan.length());
    let place = |p: [f64; 3]| scan.closest_param(&cum, length, p);
    let wrap = |d: f64| if scan.closed { (d + 0.5 * length).rem_euclid(length) - 0.5 * length } else { d };
    let s = fe.cumulative();
    let total = fe.length();
    let marks: Vec<(f64, f64)> = pairs.iter().map(|(f, c)| (s[f.index], wrap(place(c.point) - place(targets[f.index])))).collect();
    let shift = |x: f64| -> f64 {
        let after = marks.partition_point(|m| m.0 <= x);
        let (left, right) = match (after, fe.closed) {
            (0, false) => return marks[0].1,
            (a, false) if a == marks.len() => return marks[a - 1].1,
            (0, true) => ((marks[marks.len() - 1].0 - total, marks[marks.len() - 1].1), marks[0]),
            (a, true) if a == marks.len() => (marks[a - 1], (marks[0].0 + total, marks[0].1)),
            (a, _) => (marks[a - 1], marks[a]),
        };
        let w = if right.0 > left.0 { (x - left.0) / (right.0 - left.0) } else { 0.0 };
        (1.0 - w) * left.1 + w * right.1
    };
    let mut out: Vec<[f64; 3]> = s.iter().zip(targets).map(|(&x, &t)| scan.eval(&cum, length, place(t) + shift(x))).collect();
    for (f, c) in pairs {
        out[f.index] = c.point;
    }
    out
}

/// The corner as its two edges make it: lines through the curve from 1.1 to 2.5 windows either
/// side give the turn, the bisector and the point where they meet (taken onto the curve), so
/// that a spike or the rounding at the corner vertex itself hardly moves them. None where an edge is too short
/// or the lines are nearly parallel.
fn edge_meet(curve: &Polyline, cum: &[f64], length: f64, s: f64, window: f64) -> Option<Corner> {
    let (near, far) = (1.1 * window, FIT_SPAN * window);
    if !curve.closed && (s < far || s > length - far) {
        return None;
    }
    let at = |d: f64| curve.eval(cum, length, s + d);
    let line = |sign: f64| {
        let samples: Vec<[f64; 3]> = (0..8).map(|k| at(sign * (near + (far - near) * k as f64 / 7.0))).collect();
        let centre = samples.iter().fold([0.0; 3], |a, p| add(a, scale(*p, 1.0 / 8.0)));
        (centre, unit_or_zero(sub(samples[7], samples[0])))
    };
    let ((a, u), (b, v)) = (line(-1.0), line(1.0));
    let (uv, w) = (dot(u, v), sub(a, b));
    let det = 1.0 - uv * uv;
    if det < 0.05 {
        return None;
    }
    let (du, dv) = (dot(u, w), dot(v, w));
    let (tu, tv) = ((uv * dv - du) / det, (dv - uv * du) / det);
    // where the lines meet, onto the curve: the node must stay on the scan
    let point = curve.closest_point(scale(add(add(a, scale(u, tu)), add(b, scale(v, tv))), 0.5));
    // u points away from the corner, backwards along the curve
    Some(Corner { index: 0, turn: angle_between(scale(u, -1.0), v), bisector: unit_or_zero(add(v, u)), point })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rectangle `a × b` traced with points every `step` (corners included).
    fn rectangle(a: f64, b: f64, step: f64) -> Vec<[f64; 3]> {
        let corners = [[0.0, 0.0, 0.0], [a, 0.0, 0.0], [a, b, 0.0], [0.0, b, 0.0]];
        let mut v = Vec::new();
        for k in 0..4 {
            let (p, q) = (corners[k], corners[(k + 1) % 4]);
            let n = (dist(p, q) / step).round() as usize;
            for j in 0..n {
                v.push(twinmorph_geom::vec::lerp(p, q, j as f64 / n as f64));
            }
        }
        v
    }

    #[test]
    fn a_rectangle_has_four_corners_on_both_sides() {
        let min = MIN_CORNER_TURN_DEG.to_radians();
        let fine = rectangle(100.0, 60.0, 0.5);
        let c = sharp_corners(&Polyline::new(&fine, true), 2.5, min);
        assert_eq!(c.len(), 4);
        for k in &c {
            assert!((k.turn - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
            let p = fine[k.index];
            assert!((p[0] == 0.0 || p[0] == 100.0) && (p[1] == 0.0 || p[1] == 60.0), "{p:?}");
        }
        let coarse = rectangle(100.0, 60.0, 10.0);
        assert_eq!(node_corners(&Polyline::new(&coarse, true), min).len(), 4);
        let circle: Vec<[f64; 3]> = (0..40).map(|i| [(i as f64 * 0.157).cos(), (i as f64 * 0.157).sin(), 0.0]).collect();
        assert!(node_corners(&Polyline::new(&circle, true), min).is_empty());
    }

    #[test]
    fn pinned_corners_land_on_the_scan_corners_and_edges_stretch_evenly() {
        let min = MIN_CORNER_TURN_DEG.to_radians();
        let fe = rectangle(100.0, 60.0, 10.0);
        let scan = rectangle(100.0, 60.0, 0.5);
        let (fl, sl) = (Polyline::new(&fe, true), Polyline::new(&scan, true));
        // targets slid 4 mm along the outline (a corner cut), still on the scan curve
        let (cum, len) = (sl.cumulative(), sl.length());
        let slid: Vec<[f64; 3]> = fe.iter().map(|&p| sl.eval(&cum, len, sl.closest_param(&cum, len, p) + 4.0)).collect();
        let pairs = pair_corners(&node_corners(&fl, min), &slid, &sharp_corners(&sl, 2.5, min), 5.0);
        assert_eq!(pairs.len(), 4);
        let pinned = pin_corners(&fl, &slid, &sl, &pairs);
        for (a, b) in pinned.iter().zip(&fe) {
            assert!(dist(*a, *b) < 1e-9, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn a_smooth_round_outline_has_no_landmarks() {
        let min = MIN_CORNER_TURN_DEG.to_radians();
        let circle = |n: usize| -> Vec<[f64; 3]> {
            (0..n).map(|i| i as f64 / n as f64 * std::f64::consts::TAU).map(|t| [50.0 * t.cos(), 50.0 * t.sin(), 0.0]).collect()
        };
        // 16 nodes turn 22.5° each: sharp enough, but no node turns more than its neighbours
        let fe = circle(16);
        assert!(node_corners(&Polyline::new(&fe, true), min).is_empty());
    }

    #[test]
    fn a_spike_on_the_scan_corner_does_not_move_the_landmark() {
        let min = MIN_CORNER_TURN_DEG.to_radians();
        let mut scan = rectangle(100.0, 60.0, 0.5);
        let k = scan.iter().position(|p| p[0] == 100.0 && p[1] == 0.0).unwrap();
        scan[k][2] += 2.0;
        let c = sharp_corners(&Polyline::new(&scan, true), 2.5, min);
        let at = c.iter().find(|c| dist(c.point, [100.0, 0.0, 0.0]) < 1.0).expect("the corner is found");
        // the corner vertex stands 2 mm off; the nearest point of the curve is 0.48 mm off
        assert!(dist(at.point, [100.0, 0.0, 0.0]) < 0.5, "{:?}", at.point);
        assert!((at.turn - std::f64::consts::FRAC_PI_2).abs() < 1e-9 && at.bisector[2].abs() < 1e-9, "{at:?}");
    }

    #[test]
    fn corners_that_turn_otherwise_or_lie_far_are_not_paired() {
        let min = MIN_CORNER_TURN_DEG.to_radians();
        let fe = rectangle(100.0, 60.0, 10.0);
        let fl = Polyline::new(&fe, true);
        let fc = node_corners(&fl, min);
        let scan = rectangle(100.0, 60.0, 0.5);
        let sc = sharp_corners(&Polyline::new(&scan, true), 2.5, min);
        assert!(pair_corners(&fc, &fe, &sc, 5.0).len() == 4);
        let far: Vec<[f64; 3]> = fe.iter().map(|p| [p[0] + 6.0, p[1], p[2]]).collect();
        assert!(pair_corners(&fc, &far, &sc, 5.0).is_empty());
        let mut flat = sc.clone();
        flat.iter_mut().for_each(|c| c.turn = 0.6);
        assert!(pair_corners(&fc, &fe, &flat, 5.0).is_empty());
        let mut outward = sc;
        outward.iter_mut().for_each(|c| c.bisector = c.bisector.map(|v| -v));
        assert!(pair_corners(&fc, &fe, &outward, 5.0).is_empty());
    }
}
