//! `twinmorph compare MODEL.inp SCAN`: node-to-scan distance statistics, Table-4 element
//! quality and perimeters of both sides, as text or JSON, optionally as a ParaView `.vtu`.

use super::{CliError, Outcome};
use anyhow::anyhow;
use std::path::PathBuf;
use twinmorph_geom::vtu::{write_vtu_file, DataArray, Values};
use twinmorph_geom::{check_units, read_scan_with, ReadOptions, V3};
pub use twinmorph_morph::compare::{compare, CompareReport, Fields};
use twinmorph_morph::params::DEFAULT_SEARCH_DISTANCE;
use twinmorph_solver_api::FeModel;

#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// The FE model (.inp deck).
    pub model: PathBuf,
    /// The scan (.stl, .ply or .obj).
    pub scan: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write a ParaView file: per node distance, signed distance, normal, covered flag; per
    /// element the failed Table-4 criteria (bit flags).
    #[arg(long, value_name = "OUT.vtu")]
    pub vtu: Option<PathBuf>,
    /// Write the scan as a ParaView file with its scan-to-model distance per vertex (NaN beside
    /// the model's outline) and where its closest point lies (0 interior, 1 near the outline,
    /// 2 near an outline corner, 3 beside the outline).
    #[arg(long, value_name = "OUT.vtu")]
    pub scan_vtu: Option<PathBuf>,
    /// Write the comparison as one self-contained HTML page: colour maps of the signed
    /// distance from three views, its histogram and this report.
    #[arg(long, value_name = "OUT.html")]
    pub html: Option<PathBuf>,
    /// Coverage distance (mm): nodes whose closest scan point is farther, or that lie off to
    /// the side of the scan's outline, are "not covered" and left out of the statistics. The
    /// default is the morph's (its initial search distance), so both count the same nodes.
    #[arg(long, value_name = "D", default_value_t = DEFAULT_SEARCH_DISTANCE)]
    pub cover: f64,
    /// Scale the scan coordinates by S (e.g. 25.4 for a scan in inches); also skips the
    /// units check.
    #[arg(long, value_name = "S")]
    pub scan_scale: Option<f64>,
    /// Input dialect (default: detected from the deck, and printed).
    #[arg(long, value_enum, default_value = "auto")]
    pub dialect: super::dialect::DialectArg,
}

fn shell_bbox(model: &FeModel) -> Option<(V3, V3)> {
    let pts: Vec<V3> =
        model.elements.iter().filter(|e| e.family.is_shell()).flat_map(|e| e.nodes.iter().map(|&n| model.coords[n as usize])).collect();
    twinmorph_geom::vec::bbox(&pts)
}

pub fn run(args: CompareArgs) -> Result<Outcome, CliError> {
    if !(args.cover > 0.0 && args.cover.is_finite()) {
        return Err(CliError::Usage(anyhow!("--cover must be a positive distance in mm, got {}", args.cover)));
    }
    if let Some(s) = args.scan_scale {
        if !(s > 0.0 && s.is_finite()) {
            return Err(CliError::Usage(anyhow!("--scan-scale must be a positive factor, got {s}")));
        }
    }
    let opts = super::dialect::options(args.dialect, &args.model, None, false);
    let model = crate::fe_model::load_deck_and_model(&args.model, &opts).map_err(|e| CliError::Input(e.into()))?.1;
    let opts = ReadOptions { scale: args.scan_scale.unwrap_or(1.0), ..Default::default() };
    let scan = read_scan_with(&args.scan, &opts).map_err(|e| CliError::Input(e.into()))?;
    if args.scan_scale.is_none() {
        if let (Some(m), Some(s)) = (shell_bbox(&model), scan.report.bbox) {
            check_units(m, s).map_err(|e| CliError::Input(anyhow!("{}: {e}", args.scan.display())))?;
        }
    }
    let (mut report, fields) = compare(&model, &scan, args.cover).map_err(|e| CliError::Input(anyhow!("{}: {e}", args.model.display())))?;
    report.model = args.model.display().to_string();
    report.scan = args.scan.display().to_string();
    report.scan_info.scale = opts.scale;
    if let Some(out) = &args.vtu {
        let n3: Vec<f64> = fields.normals.iter().flatten().copied().collect();
        let pd = [
            DataArray { name: "distance", components: 1, values: Values::F64(&fields.distance) },
            DataArray { name: "signed_distance", components: 1, values: Values::F64(&fields.signed) },
            DataArray { name: "normal", components: 3, values: Values::F64(&n3) },
            DataArray { name: "covered", components: 1, values: Values::U8(&fields.covered) },
        ];
        let cd = [DataArray { name: "quality_flags", components: 1, values: Values::U8(&fields.quality) }];
        write_vtu_file(out, &fields.coords, &fields.cells, &pd, &cd)
            .map_err(|e| CliError::Output(anyhow!("cannot write {}: {e}", out.display())))?;
    }
    if let Some(out) = &args.scan_vtu {
        let cells: Vec<Vec<u32>> = scan.mesh.faces.iter().map(|t| t.to_vec()).collect();
        let pd = [
            DataArray { name: "scan_to_model", components: 1, values: Values::F64(&fields.scan_to_model) },
            DataArray { name: "region", components: 1, values: Values::U8(&fields.scan_region) },
        ];
        write_vtu_file(out, &scan.mesh.vertices, &cells, &pd, &[])
            .map_err(|e| CliError::Output(anyhow!("cannot write {}: {e}", out.display())))?;
    }
    if let Some(out) = &args.html {
        crate::outdir::refuse_replacing_inputs(std::slice::from_ref(out), &[args.model.clone(), args.scan.clone()])
            .map_err(|e| CliError::Usage(anyhow!("{e}")))?;
        let header = vec![
            ("model".to_string(), report.model.clone()),
            ("scan".to_string(), report.scan.clone()),
            ("coverage distance".to_string(), format!("{} mm", args.cover)),
            ("twinmorph".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ];
        let html = crate::report_html::compare_page(&header, &text(&report), &fields.coords, &fields.cells, &fields.signed)
            .map_err(|e| CliError::Output(anyhow!("{}: {e}", out.display())))?;
        crate::atomic::write_atomic(out, html.as_bytes()).map_err(|e| CliError::Output(anyhow!("cannot write {}: {e}", out.display())))?;
    }
    let out = if args.json { serde_json::to_string_pretty(&report).map_err(|e| CliError::Output(e.into()))? + "\n" } else { text(&report) };
    super::exit::print_stdout(&out)?;
    Ok(Outcome::Ok)
}

/// The human-readable report.
pub fn text(r: &CompareReport) -> String {
    let d = &r.distance;
    let mut s = format!(
        "model {}: {} shell elements, {} nodes\nscan  {}: {} triangles, {} vertices, {} components, {} degenerate, {} non-manifold edges{}\n",
        r.model, r.shell_elements, d.nodes, r.scan, r.scan_info.triangles, r.scan_info.vertices, r.scan_info.components, r.scan_info.degenerate,
        r.scan_info.non_manifold_edges,
        if r.scan_info.collapsed > 0 { format!(" ({} input triangles with coincident corners dropped)", r.scan_info.collapsed) } else { String::new() }
    );
    if d.stats.covered == 0 {
        s += "warning: no node is covered by the scan (wrong scan, units or alignment?); the distance figures below are empty\n";
    }
    s += &format!(
        "distance (covered nodes, within {} mm, not beside the scan outline): {} of {}\n  max {:.4} mm  RMS {:.4} mm  p99 {:.4} mm  signed mean {:+.4} mm  over 0.05 mm: {}\n",
        d.coverage_distance, d.stats.covered, d.nodes, d.stats.max, d.stats.rms, d.stats.p99, d.stats.signed_mean, d.stats.over_0_05
    );
    let t = &r.scan_to_model;
    s += &format!(
        "scan-to-model (every scan vertex over the model): max {:.4} mm  RMS {:.4} mm  p99 {:.4} mm; peak {:?} (interior {:.4}, outline {:.4}, corners {:.4}); {} scan vertices beside the model's outline\n",
        t.over_model.max, t.over_model.rms, t.over_model.p99, t.peak, t.interior_max, t.outline_max, t.corner_max, t.beyond_outline
    );
    let q = &r.quality;
    // a second-order shell is checked as the facets its mid-side nodes split it into
    let what = if q.checked == r.shell_elements { "" } else { " facets" };
    s += &format!("element quality (Table 4): {} of {}{what} fail", q.failing, q.checked);
    let per: Vec<String> = q.per_criterion.iter().filter(|(_, &c)| c > 0).map(|(n, c)| format!("{n} {c}")).collect();
    if !per.is_empty() {
        s += &format!(" ({})", per.join(", "));
    }
    s.push('\n');
    for e in q.elements.iter().take(20) {
        s += &format!("  element {}: {}\n", e.id, e.failed.join(", "));
    }
    if q.elements.len() > 20 {
        s += &format!("  … {} more (use --json for all)\n", q.elements.len() - 20);
    }
    if r.inconsistent_orientation_components > 0 {
        s += &format!("orientation: {} component(s) cannot be oriented consistently\n", r.inconsistent_orientation_components);
    }
    for (name, list) in [("model", &r.model_perimeters), ("scan", &r.scan_perimeters)] {
        let total: f64 = list.iter().map(|p| p.length).sum();
        s += &format!("{name} perimeters: {} (total length {:.1} mm)\n", list.len(), total);
        for p in list.iter().take(10) {
            s += &format!(
                "  {} {:>6} nodes  length {:>9.2} mm  centre ({:.2}, {:.2}, {:.2})\n",
                if p.closed { "loop " } else { "chain" },
                p.nodes,
                p.length,
                p.centroid[0],
                p.centroid[1],
                p.centroid[2]
            );
        }
        if list.len() > 10 {
            let rest = &list[10..];
            s += &format!(
                "  … {} shorter ones, {:.2} mm together (longest {:.2} mm)\n",
                rest.len(),
                rest.iter().map(|p| p.length).sum::<f64>(),
                rest[0].length
            );
        }
    }
    s
}
