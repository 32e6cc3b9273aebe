//! Pairing FE perimeters with scan perimeters by characteristic length and centre of mass
//! (paper §3.3, Fig. 4), with partial-coverage handling and a reasoned report of every decision.

use crate::error::{RegError, Side};
use crate::polyline::{bbox, validate_points, validate_scan_curve, Polyline};
use twinmorph_geom::vec::dist;

/// Matching tolerances; the distances are fractions of the part size (the bounding-box diagonal
/// of all FE perimeters), so the defaults work without tuning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchParams {
    /// Max centre-of-mass distance, relative to part size.
    pub centroid_tol: f64,
    /// Max |l_scan/l_fe − 1| for a full match.
    pub length_tol: f64,
    /// A shorter scan perimeter failing the full rule is a partial match only if it covers
    /// at least this fraction of the FE perimeter.
    pub min_coverage: f64,
    /// A curve point counts as covered within this distance of the other curve (relative).
    pub coverage_dist: f64,
}

impl Default for MatchParams {
    fn default() -> Self {
        MatchParams { centroid_tol: 0.05, length_tol: 0.15, min_coverage: 0.8, coverage_dist: 0.02 }
    }
}

/// Characteristic length (see [`Polyline::characteristic_length`]) and centroid of one perimeter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerimeterStats {
    pub length: f64,
    pub centroid: [f64; 3],
}

/// A matched pair with the numbers that justified it.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair {
    pub fe: usize,
    pub scan: usize,
    /// Centre-of-mass distance (data units).
    pub centroid_distance: f64,
    /// l_scan / l_fe.
    pub length_ratio: f64,
    /// Fraction of the FE perimeter lying within `coverage_dist` of the scan perimeter.
    pub coverage: f64,
    /// Matched through the partial-coverage rule rather than the length rule.
    pub partial: bool,
}

/// The best candidate a perimeter had, for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub other: usize,
    pub centroid_distance: f64,
    pub length_ratio: f64,
    pub coverage: Option<f64>,
}

/// A perimeter left unmatched (never forced), with the reason and its nearest candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Unmatched {
    pub side: Side,
    pub index: usize,
    pub nearest: Option<Candidate>,
    pub reason: String,
    /// Set when a scan perimeter was unusable (NaN, collinear, too few points).
    pub error: Option<RegError>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MatchReport {
    /// Part size used for the relative tolerances (data units).
    pub part_size: f64,
    pub fe_stats: Vec<PerimeterStats>,
    pub scan_stats: Vec<PerimeterStats>,
    pub pairs: Vec<Pair>,
    pub unmatched: Vec<Unmatched>,
}

fn stats(p: &Polyline) -> PerimeterStats {
    PerimeterStats { length: p.characteristic_length(), centroid: p.centroid() }
}

/// Fraction of `a` (re-sampled at 256 points) within `d` of curve `b`.
fn covered_fraction(a: &Polyline, b: &Polyline, d: f64) -> f64 {
    let pts = a.resample(256);
    let near = b.distances_to(&pts).iter().filter(|&&v| v <= d).count();
    near as f64 / pts.len().max(1) as f64
}

/// Pairs FE perimeters with scan perimeters one-to-one; see the crate docs for the rules.
pub fn match_perimeters(fe: &[Polyline], scan: &[Polyline], p: &MatchParams) -> Result<MatchReport, RegError> {
    if fe.is_empty() {
        return Err(RegError::NoPerimeters { side: Side::Fe });
    }
    if scan.is_empty() {
        return Err(RegError::NoPerimeters { side: Side::Scan });
    }
    for pl in fe {
        validate_points(pl.points, Side::Fe, 3)?;
    }
    // an unusable scan loop (NaN, degenerate) is reported and skipped, not fatal: measurements
    // carry junk boundaries; the FE model must be clean
    let scan_err: Vec<Option<RegError>> = scan.iter().map(|pl| validate_scan_curve(pl.points).err()).collect();
    if scan_err.iter().all(|e| e.is_some()) {
        if let Some(Some(e)) = scan_err.into_iter().next() {
            return Err(e);
        }
        return Err(RegError::NoPerimeters { side: Side::Scan });
    }
    let all: Vec<[f64; 3]> = fe.iter().flat_map(|pl| pl.points.iter().copied()).collect();
    let (lo, hi) = bbox(&all);
    let size = dist(lo, hi);
    let (ctol, cdist) = (p.centroid_tol * size, p.coverage_dist * size);
    let fs: Vec<PerimeterStats> = fe.iter().map(stats).collect();
    let ss: Vec<PerimeterStats> = scan
        .iter()
        .zip(&scan_err)
        .map(|(pl, e)| if e.is_none() { stats(pl) } else { PerimeterStats { length: f64::NAN, centroid: [f64::NAN; 3] } })
        .collect();

    struct Cand {
        cost: f64,
        pair: Pair,
    }
    let mut cands = Vec::new();
    let mut best_fe: Vec<Option<(Candidate, String)>> = vec![None; fe.len()];
    let mut best_scan: Vec<Option<(Candidate, String)>> = vec![None; scan.len()];
    for (i, f) in fs.iter().enumerate() {
        for (j, s) in ss.iter().enumerate() {
            if scan_err[j].is_some() {
                continue;
            }
            let d = dist(f.centroid, s.centroid);
            let r = s.length / f.length;
            let mut coverage = None;
            let reason;
            if (r - 1.0).abs() <= p.length_tol && d <= ctol {
                let cov = covered_fraction(&fe[i], &scan[j], cdist);
                coverage = Some(cov);
                let pair = Pair { fe: i, scan: j, centroid_distance: d, length_ratio: r, coverage: cov, partial: false };
                cands.push(Cand { cost: d / ctol + (r - 1.0).abs() / p.length_tol, pair });
                reason = format!("candidate (centroid distance {d:.3} ≤ {ctol:.3}, length ratio {r:.3}) taken by a better pair");
            } else if r < 1.0 && r > 0.0 {
                // a shorter scan perimeter failing the full rule may be partial: its centroid is
                // shifted, so judge it by coverage
                let back = covered_fraction(&scan[j], &fe[i], cdist);
                let cov = covered_fraction(&fe[i], &scan[j], cdist);
                coverage = Some(cov);
                if back >= 0.9 && cov >= p.min_coverage {
                    let pair = Pair { fe: i, scan: j, centroid_distance: d, length_ratio: r, coverage: cov, partial: true };
                    cands.push(Cand { cost: 2.0 + (1.0 - cov), pair });
                    reason = format!("partial candidate (coverage {cov:.2}) taken by a better pair");
                } else if back >= 0.9 {
                    reason = format!(
                        "partial scan perimeter: lies on the FE perimeter but covers only {:.0} % of it (< {:.0} %), skipped",
                        100.0 * cov,
                        100.0 * p.min_coverage
                    );
                } else {
                    reason = format!(
                        "centroid distance {d:.3} (limit {ctol:.3}), length ratio {r:.3} (limit 1 ± {}), and only {:.0} % of the scan curve lies within {cdist:.3} of the FE curve (hole or noise loop)",
                        p.length_tol,
                        100.0 * back
                    );
                }
            } else {
                reason = format!("centroid distance {d:.3} (limit {ctol:.3}) / length ratio {r:.3} (limit 1 ± {})", p.length_tol);
            }
            let c = Candidate { other: j, centroid_distance: d, length_ratio: r, coverage };
            let better = |b: &Option<(Candidate, String)>| b.as_ref().is_none_or(|(o, _)| d < o.centroid_distance);
            if better(&best_fe[i]) {
                best_fe[i] = Some((c.clone(), reason.clone()));
            }
            if better(&best_scan[j]) {
                best_scan[j] = Some((Candidate { other: i, ..c }, reason));
            }
        }
    }
    cands.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let (mut fe_used, mut scan_used) = (vec![false; fe.len()], vec![false; scan.len()]);
    let mut pairs = Vec::new();
    for c in cands {
        if !fe_used[c.pair.fe] && !scan_used[c.pair.scan] {
            fe_used[c.pair.fe] = true;
            scan_used[c.pair.scan] = true;
            pairs.push(c.pair);
        }
    }
    pairs.sort_by_key(|p| p.fe);
    let mut unmatched = Vec::new();
    for (side, used, best) in [(Side::Fe, &fe_used, best_fe), (Side::Scan, &scan_used, best_scan)] {
        for (index, b) in best.into_iter().enumerate() {
            if !used[index] {
                let error = if side == Side::Scan { scan_err[index].clone() } else { None };
                let (nearest, reason) = match (b, &error) {
                    (_, Some(e)) => (None, format!("unusable scan perimeter: {e}")),
                    (Some((c, r)), None) => (Some(c), r),
                    (None, None) => (None, "no candidate".to_string()),
                };
                unmatched.push(Unmatched { side, index, nearest, reason, error });
            }
        }
    }
    Ok(MatchReport { part_size: size, fe_stats: fs, scan_stats: ss, pairs, unmatched })
}

impl std::fmt::Display for MatchReport {
    /// One line per pair and per unmatched perimeter, for logs and the CLI.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "perimeter matching (part size {:.3}): {} pair(s), {} unmatched",
            self.part_size,
            self.pairs.len(),
            self.unmatched.len()
        )?;
        for p in &self.pairs {
            writeln!(
                f,
                "  FE {} ↔ scan {}: centroid distance {:.3}, length ratio {:.3}, coverage {:.0} %{}",
                p.fe,
                p.scan,
                p.centroid_distance,
                p.length_ratio,
                100.0 * p.coverage,
                if p.partial { " (partial)" } else { "" }
            )?;
        }
        for u in &self.unmatched {
            writeln!(f, "  unmatched {} perimeter {}: {}", u.side, u.index, u.reason)?;
        }
        Ok(())
    }
}
