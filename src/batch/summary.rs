//! The batch summary: one row per part from its exit status and report.json, written as CSV
//! and JSON; and the series statistics of the parts' deviation from the nominal model.

use serde::Serialize;
use twinmorph_morph::report::MorphReport;

/// What is known of one part when the summary is made.
#[derive(Debug, Clone, Default)]
pub struct PartOutcome {
    pub name: String,
    /// The morph's exit code; `None` while it has not finished.
    pub exit_code: Option<i32>,
    pub report: Option<MorphReport>,
    /// The morph's own error line (`error: …`) from its log.
    pub error: Option<String>,
    /// Wall time when the batch measured it, else the report's.
    pub seconds: Option<f64>,
}

/// One row of summary.csv / summary.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SummaryRow {
    pub name: String,
    /// converged, not-converged, rejected, failed or unfinished.
    pub status: String,
    pub exit_code: Option<i32>,
    pub iterations: Option<usize>,
    pub rms: Option<f64>,
    pub max: Option<f64>,
    pub p99: Option<f64>,
    pub scan_to_model_max: Option<f64>,
    pub scan_to_model_p99: Option<f64>,
    pub quality_failures: Option<usize>,
    pub seconds: Option<f64>,
    pub warnings: Vec<String>,
    pub message: Option<String>,
}

pub fn summary_row(p: &PartOutcome) -> SummaryRow {
    let r = p.report.as_ref();
    let status = match p.exit_code {
        None => "unfinished",
        Some(0) => "converged",
        Some(1) => "not-converged",
        Some(7) => "rejected",
        Some(_) => "failed",
    };
    let best = r.and_then(|r| r.iterations.iter().find(|i| i.iteration == r.best_iteration));
    let after = best.map(|b| b.after).or(r.map(|r| r.initial));
    SummaryRow {
        name: p.name.clone(),
        status: status.into(),
        exit_code: p.exit_code,
        iterations: r.map(|r| r.iterations.len()),
        rms: after.map(|a| a.rms),
        max: after.map(|a| a.max),
        p99: after.map(|a| a.p99),
        scan_to_model_max: r.map(|r| r.scan_to_model.max),
        scan_to_model_p99: r.map(|r| r.scan_to_model.p99),
        quality_failures: best.map(|b| b.quality_failures).or(r.map(|r| r.initial_quality_failures)),
        seconds: p.seconds.or(r.map(|r| r.total_seconds)),
        warnings: r.map(|r| r.warnings.clone()).unwrap_or_default(),
        message: p.error.clone().or_else(|| r.and_then(|r| r.rejected.clone())),
    }
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace(['\n', '\r'], " "))
    } else {
        s.to_string()
    }
}

/// summary.csv text: a header and one line per row; numbers in full, blanks where unknown.
pub fn summary_csv(rows: &[SummaryRow]) -> String {
    let mut out = String::from("name,status,exit_code,iterations,rms_mm,max_mm,p99_mm,scan_to_model_max_mm,scan_to_model_p99_mm,quality_failures,seconds,warnings,message\n");
    let num = |v: Option<f64>| v.map(|x| format!("{x}")).unwrap_or_default();
    let int = |v: Option<usize>| v.map(|x| x.to_string()).unwrap_or_default();
    for r in rows {
        let cells = [
            csv_cell(&r.name),
            r.status.clone(),
            r.exit_code.map(|c| c.to_string()).unwrap_or_default(),
            int(r.iterations),
            num(r.rms),
            num(r.max),
            num(r.p99),
            num(r.scan_to_model_max),
            num(r.scan_to_model_p99),
            int(r.quality_failures),
            num(r.seconds.map(|s| (s * 100.0).round() / 100.0)),
            csv_cell(&r.warnings.join(" | ")),
            csv_cell(r.message.as_deref().unwrap_or_default()),
        ];
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// Per-node mean and standard deviation (n − 1) over the parts of a signed field, e.g. the
/// deviation from nominal along the nominal normal; `fields[k][i]` is part k at node i.
pub fn mean_and_sigma(fields: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = fields.first().map_or(0, Vec::len);
    let k = fields.len() as f64;
    let mean: Vec<f64> = (0..n).map(|i| fields.iter().map(|f| f[i]).sum::<f64>() / k).collect();
    let sigma = (0..n)
        .map(|i| if fields.len() < 2 { 0.0 } else { (fields.iter().map(|f| (f[i] - mean[i]).powi(2)).sum::<f64>() / (k - 1.0)).sqrt() })
        .collect();
    (mean, sigma)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_follow_the_exit_codes() {
        let row = |code| summary_row(&PartOutcome { name: "p".into(), exit_code: code, ..Default::default() }).status;
        assert_eq!(
            [row(Some(0)), row(Some(1)), row(Some(7)), row(Some(3)), row(None)],
            ["converged", "not-converged", "rejected", "failed", "unfinished"]
        );
    }

    #[test]
    fn csv_quotes_what_needs_it() {
        let r = summary_row(&PartOutcome {
            name: "p1".into(),
            exit_code: Some(3),
            error: Some("error: m.inp:4: bad, \"x\"".into()),
            ..Default::default()
        });
        let text = summary_csv(&[r]);
        assert_eq!(text.lines().nth(1), Some("p1,failed,3,,,,,,,,,,\"error: m.inp:4: bad, \"\"x\"\"\""));
    }

    #[test]
    fn series_statistics() {
        let (m, s) = mean_and_sigma(&[vec![1.0, 0.0], vec![3.0, 0.0]]);
        assert_eq!((m, s), (vec![2.0, 0.0], vec![std::f64::consts::SQRT_2, 0.0]));
    }
}
