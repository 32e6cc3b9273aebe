//! `twinmorph compare MODEL.inp SCAN`: node-to-scan distance statistics, Table-4 element
//! quality and perimeters of both sides, as text or JSON, optionally as a ParaView `.vtu`.

use super::{CliError, Outcome};
use anyhow::anyhow;
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;
use twinmorph_geom::quality::fail;
use twinmorph_geom::vtu::{write_vtu_file, DataArray, Values};
use twinmorph_geom::{
    check_quality, check_units, read_scan_with, BvhIndex, ClosestPoint, Face, FeSurface, Hit, QualityLimits, QueryOptions, QueryOrder,
    ReadOptions, Scan, V3,
};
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
    /// Coverage distance (mm): nodes whose closest scan point is farther, or that lie off to
    /// the side of the scan's outline, are "not covered" and left out of the statistics.
    #[arg(long, value_name = "D", default_value_t = 5.0)]
    pub cover: f64,
    /// Scale the scan coordinates by S (e.g. 25.4 for a scan in inches); also skips the
    /// units check.
    #[arg(long, value_name = "S")]
    pub scan_scale: Option<f64>,
    /// Input dialect (default: detected from the deck, and printed).
    #[arg(long, value_enum, default_value = "auto")]
    pub dialect: super::dialect::DialectArg,
}

/// Distances above this count as "over tolerance" (the paper's ±0.05 mm precision target).
const TOLERANCE_MM: f64 = 0.05;

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DistanceStats {
    /// Nodes on shell elements.
    pub nodes: usize,
    /// Nodes within the coverage distance that are not off to the side of the scan outline.
    pub covered: usize,
    pub cover_mm: f64,
    pub max: f64,
    pub rms: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Mean of (closest point − node)·node normal.
    pub signed_mean: f64,
    pub over_tolerance: usize,
    pub tolerance_mm: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PerimeterInfo {
    pub closed: bool,
    pub nodes: usize,
    pub length: f64,
    pub centroid: V3,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct QualityInfo {
    pub checked: usize,
    pub failing: usize,
    /// Failing elements per criterion.
    pub per_criterion: BTreeMap<String, usize>,
    /// Failing elements: deck id and the names of the failed criteria.
    pub elements: Vec<FailingElement>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FailingElement {
    pub id: i64,
    pub failed: Vec<String>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ScanInfo {
    pub vertices: usize,
    pub triangles: usize,
    pub degenerate: usize,
    /// Input triangles dropped because corners coincided after welding.
    pub collapsed: usize,
    pub non_manifold_edges: usize,
    pub components: usize,
    pub scale: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CompareReport {
    pub model: String,
    pub scan: String,
    pub shell_elements: usize,
    pub scan_info: ScanInfo,
    pub distance: DistanceStats,
    pub quality: QualityInfo,
    /// Orientation: components of the shell surface that cannot be oriented consistently.
    pub inconsistent_orientation_components: usize,
    pub model_perimeters: Vec<PerimeterInfo>,
    /// Scan boundary loops, longest first (holes and noise give many small ones).
    pub scan_perimeters: Vec<PerimeterInfo>,
}

/// Per-node and per-element fields for the VTU.
pub struct Fields {
    pub coords: Vec<V3>,
    pub cells: Vec<Vec<u32>>,
    pub distance: Vec<f64>,
    pub signed: Vec<f64>,
    pub normals: Vec<V3>,
    pub covered: Vec<u8>,
    pub quality: Vec<u8>,
}

/// The pure core: compares the shell surface of `model` with `scan`.
pub fn compare(model: &FeModel, scan: &Scan, cover: f64) -> anyhow::Result<(CompareReport, Fields)> {
    let shells: Vec<usize> = (0..model.elements.len()).filter(|&i| model.elements[i].family.is_shell()).collect();
    if shells.is_empty() {
        anyhow::bail!("the model has no shell elements (S3/S4/S4R…) to compare");
    }
    let faces = shells
        .iter()
        .map(|&i| {
            let e = &model.elements[i];
            Face::from_nodes_collapsed(&e.nodes).ok_or_else(|| anyhow!("element {} ({}) has {} nodes", e.id, e.type_name, e.nodes.len()))
        })
        .collect::<anyhow::Result<Vec<Face>>>()?;
    let mut surface = FeSurface::new(model.coords.clone(), faces)?;
    let orientation = surface.orient();
    let normals = surface.vertex_normals();
    let on_shell: Vec<bool> = {
        let mut v = vec![false; surface.coords.len()];
        surface.faces.iter().flat_map(|f| f.nodes()).for_each(|&n| v[n as usize] = true);
        v
    };
    let index = BvhIndex::build(&scan.mesh);
    let order = QueryOrder::morton(&surface.coords);
    // no search limit: the VTU shows distances of uncovered nodes too
    let hits = index.closest_batch(&surface.coords, &order, &QueryOptions::default(), None, true);

    let boundary_edges: HashSet<[u32; 2]> = scan
        .report
        .boundaries
        .iter()
        .flat_map(|p| {
            let n = p.nodes.len();
            let segs = if p.closed { n } else { n.saturating_sub(1) };
            (0..segs).map(move |k| {
                let (a, b) = (p.nodes[k], p.nodes[(k + 1) % n]);
                [a.min(b), a.max(b)]
            })
        })
        .collect();
    let boundary_vertex: HashSet<u32> = scan.report.boundaries.iter().flat_map(|p| p.nodes.iter().copied()).collect();
    let on_outline = |h: &Hit| -> bool {
        let f = scan.mesh.faces[h.tri as usize];
        let zero: Vec<usize> = (0..3).filter(|&k| h.bary[k] == 0.0).collect();
        match zero.len() {
            1 => {
                let (a, b) = (f[(zero[0] + 1) % 3], f[(zero[0] + 2) % 3]);
                boundary_edges.contains(&[a.min(b), a.max(b)])
            }
            2 => boundary_vertex.contains(&f[(0..3).find(|k| !zero.contains(k)).unwrap_or(0)]),
            _ => false,
        }
    };

    let n = surface.coords.len();
    let mut f = Fields {
        coords: surface.coords.clone(),
        cells: surface.faces.iter().map(|x| x.nodes().to_vec()).collect(),
        distance: vec![f64::NAN; n],
        signed: vec![f64::NAN; n],
        normals: normals.clone(),
        covered: vec![0; n],
        quality: vec![0; surface.faces.len()],
    };
    let mut d: Vec<f64> = Vec::new();
    let mut signed_sum = 0.0;
    // The same coverage rule as the morph loop: a node whose closest point is on the scan
    // outline counts as uncovered only when it is off to the side of it (so perimeter nodes
    // lying on the scan's own perimeter are covered).
    let (_, mean_edge) = crate::morph::mesh_info::edge_lengths(&surface.coords, &f.cells);
    for i in 0..n {
        let Some(h) = hits[i].filter(|_| on_shell[i]) else { continue };
        let p = surface.coords[i];
        let s = (0..3).map(|k| (h.point[k] - p[k]) * normals[i][k]).sum::<f64>();
        f.distance[i] = h.distance;
        f.signed[i] = s;
        let m = crate::morph::boundary::ScanMatch { point: h.point, normal: h.normal, distance: h.distance, on_boundary: on_outline(&h) };
        if h.distance <= cover && !crate::morph::boundary::is_uncovered(&m, p, mean_edge[i]) {
            f.covered[i] = 1;
            d.push(h.distance);
            signed_sum += s;
        }
    }
    d.sort_by(f64::total_cmp);
    let covered = d.len();
    let distance = DistanceStats {
        nodes: on_shell.iter().filter(|&&b| b).count(),
        covered,
        cover_mm: cover,
        max: d.last().copied().unwrap_or(0.0),
        rms: if covered > 0 { (d.iter().map(|x| x * x).sum::<f64>() / covered as f64).sqrt() } else { 0.0 },
        p99: if covered > 0 { d[((0.99 * covered as f64).ceil() as usize).clamp(1, covered) - 1] } else { 0.0 },
        signed_mean: if covered > 0 { signed_sum / covered as f64 } else { 0.0 },
        over_tolerance: d.iter().filter(|&&x| x > TOLERANCE_MM).count(),
        tolerance_mm: TOLERANCE_MM,
    };

    let q = check_quality(&surface.coords, &surface.faces, &QualityLimits::default());
    for &(e, flags) in &q.failing {
        f.quality[e as usize] = flags;
    }
    let names = |flags: u8| (0..5).filter(|b| flags & (1 << b) != 0).map(|b| fail::NAMES[b].to_string()).collect::<Vec<_>>();
    let quality = QualityInfo {
        checked: q.checked,
        failing: q.failing.len(),
        per_criterion: fail::NAMES.iter().zip(q.per_criterion).map(|(n, c)| (n.to_string(), c)).collect(),
        elements: q
            .failing
            .iter()
            .map(|&(e, fl)| FailingElement { id: model.elements[shells[e as usize]].id, failed: names(fl) })
            .collect(),
    };
    let info =
        |p: &twinmorph_geom::Perimeter| PerimeterInfo { closed: p.closed, nodes: p.nodes.len(), length: p.length, centroid: p.centroid };
    let r = &scan.report;
    let report = CompareReport {
        model: String::new(),
        scan: String::new(),
        shell_elements: shells.len(),
        scan_info: ScanInfo {
            vertices: r.vertices,
            triangles: r.triangles,
            degenerate: r.degenerate.len(),
            collapsed: r.collapsed,
            non_manifold_edges: r.non_manifold_edges.len(),
            components: r.components,
            scale: 1.0,
        },
        distance,
        quality,
        inconsistent_orientation_components: orientation.inconsistent.len(),
        model_perimeters: surface.perimeters().iter().map(info).collect(),
        scan_perimeters: r.boundaries.iter().map(info).collect(),
    };
    Ok((report, f))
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
    let model = crate::fe_model::load_deck_and_model(&args.model, &opts).map_err(CliError::Input)?.1;
    let opts = ReadOptions { scale: args.scan_scale.unwrap_or(1.0), ..Default::default() };
    let scan = read_scan_with(&args.scan, &opts).map_err(|e| CliError::Input(e.into()))?;
    if args.scan_scale.is_none() {
        if let (Some(m), Some(s)) = (shell_bbox(&model), scan.report.bbox) {
            check_units(m, s).map_err(|e| CliError::Input(anyhow!("{}: {e}", args.scan.display())))?;
        }
    }
    let (mut report, fields) =
        compare(&model, &scan, args.cover).map_err(|e| CliError::Input(e.context(args.model.display().to_string())))?;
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
    if d.covered == 0 {
        s += "warning: no node is covered by the scan (wrong scan, units or alignment?); the distance figures below are empty\n";
    }
    s += &format!(
        "distance (covered nodes, within {} mm, not beside the scan outline): {} of {}\n  max {:.4} mm  RMS {:.4} mm  p99 {:.4} mm  signed mean {:+.4} mm  over {} mm: {}\n",
        d.cover_mm, d.covered, d.nodes, d.max, d.rms, d.p99, d.signed_mean, d.tolerance_mm, d.over_tolerance
    );
    let q = &r.quality;
    s += &format!("element quality (Table 4): {} of {} fail", q.failing, q.checked);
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
