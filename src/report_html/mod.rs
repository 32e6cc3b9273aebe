//! `report.html`: one self-contained page (maps as data-URI PNG, charts as inline SVG, no
//! network) with the header, colour maps nominal vs final, convergence, histogram and tables.

pub mod charts;
pub mod maps;

use base64::Engine as _;
use std::fmt::Write as _;
use twinmorph_morph::report::MorphReport;

/// What the page shows. The signed fields are per node (NaN: not covered); a field that is
/// not at hand (a resumed run's nominal one) is `None` and its maps say so.
pub struct PageInputs<'a> {
    pub title: &'a str,
    /// Header rows: model, scan, solver, parameters, version.
    pub header: Vec<(String, String)>,
    pub report: &'a MorphReport,
    pub nominal: &'a [[f64; 3]],
    pub last: &'a [[f64; 3]],
    pub faces: &'a [Vec<u32>],
    pub nominal_signed: Option<&'a [f64]>,
    pub last_signed: Option<&'a [f64]>,
    /// Per node: an FE perimeter node matched to the scan's outline (it got a vector BC).
    pub perimeter_matched: Option<&'a [bool]>,
    pub scan: Option<ScanField<'a>>,
}

/// The scan and each vertex's distance to the morphed model (NaN beside its outline).
pub struct ScanField<'a> {
    pub vertices: &'a [[f64; 3]],
    pub triangles: &'a [[u32; 3]],
    pub distance: &'a [f64],
}

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

const STYLE: &str = "body{font-family:sans-serif;margin:16px;color:#222;max-width:1100px}h1{font-size:20px}h2{font-size:16px;margin-top:26px;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;font-size:12px;max-width:1060px}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right;overflow-wrap:anywhere}th{background:#f2f2f2;white-space:nowrap}td.l,th.l{text-align:left}\
.maps{display:grid;grid-template-columns:repeat(auto-fill,482px);gap:8px 16px}.maps img{display:block;border:1px solid #ccc}.mapbox{position:relative}.mk{position:absolute;transform:translate(-50%,-50%);width:18px;height:18px;border:2px solid #000;border-radius:50%;background:#fffd;font:bold 11px sans-serif;text-align:center;line-height:18px}.cap{font-size:12px;margin:2px 0 8px}.warn{color:#8a4b00}";

/// The scale limit shared by every map: the nominal field's 99th percentile of |d|, at least 0.1 mm.
fn scale_limit(fields: &[Option<&[f64]>]) -> f64 {
    let mut abs: Vec<f64> = fields.iter().flatten().flat_map(|f| f.iter().copied()).filter(|v| v.is_finite()).map(f64::abs).collect();
    abs.sort_by(f64::total_cmp);
    let p99 = abs.get((abs.len() as f64 * 0.99) as usize).or(abs.last()).copied().unwrap_or(0.0);
    p99.max(0.1)
}

/// The page's head and its header table.
fn head(title: &str, header: &[(String, String)]) -> String {
    let mut s = format!("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
        <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\
        <title>{}</title><style>{STYLE}</style></head><body>\n<h1>{}</h1>\n<table>", escape(title), escape(title));
    for (k, v) in header {
        let _ = write!(s, "<tr><th class=\"l\">{}</th><td class=\"l\">{}</td></tr>", escape(k), escape(v));
    }
    s + "</table>\n"
}

/// The page's end; the script records where each map sits on the page, for tests and tools.
fn foot() -> &'static str {
    "<script>for(const m of document.querySelectorAll('img.map')){const b=m.getBoundingClientRect();m.dataset.rect=[b.left+window.scrollX,b.top+window.scrollY,b.width,b.height].map(Math.round).join(',');}</script>\n</body></html>\n"
}

/// The morph's page.
pub fn page(p: &PageInputs<'_>) -> Result<String, String> {
    let r = p.report;
    let mut s = head(p.title, &p.header);
    s.push_str(&outcome_line(r));
    let columns = [
        MapColumn { label: "nominal", coords: p.nominal, signed: p.nominal_signed },
        MapColumn { label: "final", coords: p.last, signed: p.last_signed },
    ];
    let limit = scale_limit(&[p.nominal_signed]);
    let markers: Vec<[f64; 3]> = r.located.iter().map(|w| w.at).collect();
    s.push_str(&map_section("Signed node-to-scan distance: nominal and final", p.nominal, p.faces, &columns, limit, &markers)?);
    if let Some(scan) = &p.scan {
        s.push_str(&scan_section(p, scan)?);
    }
    s.push_str(&convergence_section(r));
    if let (Some(a), Some(b)) = (p.nominal_signed, p.last_signed) {
        let _ = write!(s, "<h2>Distance histogram</h2>{}", charts::histogram(&[("nominal", "#9aa7c7", a), ("final", "#2f7d3a", b)], limit));
    }
    s.push_str(&iteration_table(r));
    s.push_str(&perimeter_and_quality(p)?);
    s.push_str(&warnings(r));
    s.push_str(foot());
    Ok(s)
}

/// `twinmorph compare --html`: the model's map against the scan, its histogram and the
/// comparison's text report.
pub fn compare_page(
    header: &[(String, String)],
    report_text: &str,
    coords: &[[f64; 3]],
    faces: &[Vec<u32>],
    signed: &[f64],
) -> Result<String, String> {
    let mut s = head("twinmorph compare", header);
    let limit = scale_limit(&[Some(signed)]);
    s.push_str(&map_section(
        "Signed node-to-scan distance",
        coords,
        faces,
        &[MapColumn { label: "model", coords, signed: Some(signed) }],
        limit,
        &[],
    )?);
    let _ = write!(
        s,
        "<h2>Distance histogram</h2>{}<h2>Comparison</h2><pre>{}</pre>",
        charts::histogram(&[("model", "#2f7d3a", signed)], limit),
        escape(report_text)
    );
    s.push_str(foot());
    Ok(s)
}

/// A plain table: header cells and rows of cells (escaped here), numbers right-aligned.
pub fn table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table><tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr>");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let class = if c.parse::<f64>().is_ok() || c.is_empty() { "" } else { " class=\"l\"" };
            let _ = write!(s, "<td{class}>{}</td>", escape(c));
        }
        s.push_str("</tr>");
    }
    s + "</table>\n"
}

/// The series fields over the nominal mesh, per node.
pub struct SeriesMaps<'a> {
    pub coords: &'a [[f64; 3]],
    pub faces: &'a [Vec<u32>],
    pub mean: &'a [f64],
    pub sigma: &'a [f64],
}

/// A batch's summary.html: the parts table and, for a series on one model, maps of the mean
/// and σ of the parts' deviation from nominal along the normal.
pub fn series_page(header: &[(String, String)], parts_table: &str, series: Option<SeriesMaps<'_>>) -> Result<String, String> {
    let mut s = head("twinmorph batch", header);
    let _ = write!(s, "<h2>Parts</h2>{parts_table}");
    if let Some(SeriesMaps { coords, faces, mean, sigma }) = series {
        let limit = scale_limit(&[Some(mean), Some(sigma)]);
        let columns = [MapColumn { label: "mean", coords, signed: Some(mean) }, MapColumn { label: "sigma", coords, signed: Some(sigma) }];
        s.push_str(&map_section(
            "Series: each part's deviation from nominal along the normal, per node",
            coords,
            faces,
            &columns,
            limit,
            &[],
        )?);
        s.push_str("<p>Left: the mean over the parts. Right: its standard deviation σ. Both on the nominal shape.</p>");
    }
    s.push_str(foot());
    Ok(s)
}

/// One column of maps: a field over some coordinates, drawn in the views of the nominal shape.
pub struct MapColumn<'a> {
    pub label: &'a str,
    pub coords: &'a [[f64; 3]],
    pub signed: Option<&'a [f64]>,
}

fn outcome_line(r: &MorphReport) -> String {
    let best = r.iterations.iter().find(|i| i.iteration == r.best_iteration).map(|i| i.after).unwrap_or(r.initial);
    let mut s = format!(
        "<p>Stop: <b>{:?}</b> after {} iterations; iteration {} written. Node-to-scan over the covered nodes: RMS {:.4} → <b>{:.4}</b> mm, max {:.4} → <b>{:.4}</b> mm, p99 {:.4} → {:.4} mm. \
         Scan-to-model (every scan vertex over the model): max {:.4} mm, p99 {:.4} mm, peak {:?}.</p>\n",
        r.stop, r.iterations.len(), r.best_iteration, r.initial.rms, best.rms, r.initial.max, best.max, r.initial.p99, best.p99,
        r.scan_to_model_regions.over_model.max, r.scan_to_model_regions.over_model.p99, r.scan_to_model_regions.peak
    );
    if let Some(why) = &r.rejected {
        let _ = writeln!(s, "<p class=\"warn\"><b>Result rejected:</b> {}</p>", escape(why));
    }
    s
}

/// Probe faces of the maps: the largest and smallest mean nominal deviation and the face
/// nearest the centroid; per probe the face centre in map pixels, its nominal and final mean
/// (what the map's colour shows) and its mean normal.
fn probes(nominal_coords: &[[f64; 3]], faces: &[Vec<u32>], columns: &[MapColumn<'_>], frame: &maps::Frame, normals: &[[f64; 3]]) -> String {
    let Some(nominal) = columns.first().and_then(|c| c.signed) else { return String::new() };
    let last = columns.last().and_then(|c| c.signed).unwrap_or(nominal);
    let mean = |f: &Vec<u32>, field: &[f64]| f.iter().map(|&i| field[i as usize]).sum::<f64>() / f.len() as f64;
    let centre = |f: &Vec<u32>, pts: &[[f64; 3]]| -> [f64; 3] {
        std::array::from_fn(|k| f.iter().map(|&i| pts[i as usize][k]).sum::<f64>() / f.len() as f64)
    };
    let known: Vec<usize> = (0..faces.len()).filter(|&i| mean(&faces[i], nominal).is_finite()).collect();
    let c: [f64; 3] = std::array::from_fn(|k| nominal_coords.iter().map(|x| x[k]).sum::<f64>() / nominal_coords.len().max(1) as f64);
    let by = |key: &dyn Fn(usize) -> f64| known.iter().copied().min_by(|&a, &b| key(a).total_cmp(&key(b)));
    let hi = by(&|i| -mean(&faces[i], nominal));
    let lo = by(&|i| mean(&faces[i], nominal));
    let mid = by(&|i| twinmorph_geom::vec::dist(centre(&faces[i], nominal_coords), c));
    [hi, lo, mid]
        .into_iter()
        .flatten()
        .map(|i| {
            let f = &faces[i];
            let (x, y, _) = frame.project(centre(f, nominal_coords));
            let n = centre(f, normals);
            format!("{x:.1},{y:.1},{:.5},{:.5},{:.4},{:.4},{:.4}", mean(f, nominal), mean(f, last), n[0], n[1], n[2])
        })
        .collect::<Vec<_>>()
        .join(";")
}

/// The three views of the nominal shape (its principal axes).
fn views_of(nominal: &[[f64; 3]], faces: &[Vec<u32>]) -> [maps::View; 3] {
    let tri: Vec<[u32; 3]> = faces.iter().flat_map(|f| (1..f.len().saturating_sub(1)).map(move |k| [f[0], f[k], f[k + 1]])).collect();
    let mesh = twinmorph_geom::TriMesh { vertices: nominal.to_vec(), faces: tri };
    maps::views(&twinmorph_registration::bestfit::principal_axes(&mesh).1)
}

/// Numbered rings over a map at the places of the located warnings.
fn marker_spans(frame: &maps::Frame, markers: &[[f64; 3]]) -> String {
    markers
        .iter()
        .enumerate()
        .map(|(k, &at)| {
            let (x, y, _) = frame.project(at);
            format!("<span class=\"mk\" style=\"left:{:.0}px;top:{:.0}px\">{}</span>", x + 1.0, y + 1.0, k + 1)
        })
        .collect()
}

fn map_section(
    title: &str,
    nominal: &[[f64; 3]],
    faces: &[Vec<u32>],
    columns: &[MapColumn<'_>],
    limit: f64,
    markers: &[[f64; 3]],
) -> Result<String, String> {
    let normals = twinmorph_geom::normals::vertex_normals(nominal, faces);
    let mut s = format!("<h2>{}</h2>{}<div class=\"maps\">", escape(title), charts::scale_bar(limit));
    for (k, view) in views_of(nominal, faces).into_iter().enumerate() {
        let frame = maps::Frame::fit(view, nominal);
        let probe = probes(nominal, faces, columns, &frame, &normals);
        for c in columns {
            s.push_str("<div class=\"mapbox\">");
            match c.signed {
                Some(values) => {
                    let png = maps::render(&frame, c.coords, faces, values, limit)?;
                    let data = base64::engine::general_purpose::STANDARD.encode(png);
                    let _ = write!(s, "<img class=\"map\" id=\"map-{}-{k}\" width=\"{}\" height=\"{}\" alt=\"{}, {}\" data-probes=\"{probe}\" src=\"data:image/png;base64,{data}\">", c.label, maps::MAP_W, maps::MAP_H, c.label, view.name);
                    s.push_str(&marker_spans(&frame, markers));
                }
                None => {
                    let _ = write!(s, "<p class=\"warn\">The {} field is not at hand (a resumed run); see iterations/*.vtu.</p>", c.label);
                }
            }
            let _ = write!(s, "<p class=\"cap\">{}, {}</p></div>", c.label, view.name);
        }
    }
    s.push_str("</div>\n");
    Ok(s)
}

fn convergence_section(r: &MorphReport) -> String {
    let pick = |f: fn(&twinmorph_morph::report::DistanceStats) -> f64| {
        std::iter::once(f(&r.initial)).chain(r.iterations.iter().map(|i| f(&i.after))).collect::<Vec<_>>()
    };
    let series = [
        charts::Series { name: "RMS", colour: "#1f5fbf", values: pick(|d| d.rms) },
        charts::Series { name: "max", colour: "#c0392b", values: pick(|d| d.max) },
        charts::Series { name: "p99", colour: "#7d3c98", values: pick(|d| d.p99) },
    ];
    let switches: Vec<usize> = r.iterations.windows(2).filter(|w| w[1].stage != w[0].stage).map(|w| w[1].iteration).collect();
    format!("<h2>Convergence</h2>{}\n", charts::convergence(&series, &switches))
}

fn iteration_table(r: &MorphReport) -> String {
    let mut s = String::from("<h2>Iterations</h2><table><tr><th>it</th><th>stage</th><th>RMS mm</th><th>max mm</th><th>p99 mm</th><th>covered</th><th>scan→model max mm</th><th>normal BCs</th><th>vector BCs</th><th>Table-4 failures</th><th>solver s</th></tr>");
    let _ = write!(
        s,
        "<tr><td>0</td><td>-</td><td>{:.5}</td><td>{:.5}</td><td>{:.5}</td><td>{}</td><td></td><td></td><td></td><td>{}</td><td></td></tr>",
        r.initial.rms, r.initial.max, r.initial.p99, r.initial.covered, r.initial_quality_failures
    );
    for it in &r.iterations {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{:.5}</td><td>{:.5}</td><td>{:.5}</td><td>{}</td><td>{:.4}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td></tr>",
            it.iteration, it.stage, it.after.rms, it.after.max, it.after.p99, it.after.covered, it.scan_to_model.max, it.roles.normal_bcs(), it.roles.perimeter_vector, it.quality_failures, it.solver_seconds
        );
    }
    s + "</table>\n"
}

fn png_img(id: &str, alt: &str, png: Vec<u8>) -> String {
    let data = base64::engine::general_purpose::STANDARD.encode(png);
    format!(
        "<img class=\"map\" id=\"{id}\" width=\"{}\" height=\"{}\" alt=\"{}\" src=\"data:image/png;base64,{data}\">",
        maps::MAP_W,
        maps::MAP_H,
        escape(alt)
    )
}

/// The scan coloured by each vertex's distance to the morphed model, in the first view.
fn scan_section(p: &PageInputs<'_>, scan: &ScanField<'_>) -> Result<String, String> {
    let view = views_of(p.nominal, p.faces)[0];
    let frame = maps::Frame::fit(view, p.nominal);
    let limit = scale_limit(&[Some(scan.distance)]);
    let png = maps::render(&frame, scan.vertices, scan.triangles, scan.distance, limit)?;
    let t = &p.report.scan_to_model_regions;
    Ok(format!(
        "<h2>Scan-to-model: each scan vertex's distance to the morphed surface</h2>{}<div class=\"mapbox\">{}</div>\
         <p class=\"cap\">the scan, {}; max {:.4} mm (interior {:.4}, near the outline {:.4}, near corners {:.4}); grey: beside the model's outline ({} vertices)</p>\n",
        charts::scale_bar(limit),
        png_img("map-scan-to-model-0", "scan-to-model", png),
        view.name,
        t.over_model.max,
        t.interior_max,
        t.outline_max,
        t.corner_max,
        t.beyond_outline
    ))
}

fn perimeter_and_quality(p: &PageInputs<'_>) -> Result<String, String> {
    let r = p.report;
    let sum = &r.perimeters;
    let mut s = format!(
        "<h2>Perimeters</h2><p>{} FE perimeters, {} scan perimeters, {} matched; {} nodes with vector BCs.</p>",
        sum.fe_perimeters, sum.scan_perimeters, sum.matched, sum.nodes_with_vectors
    );
    if let Some(matched) = p.perimeter_matched {
        let view = views_of(p.nominal, p.faces)[0];
        let png = maps::render_outline(&maps::Frame::fit(view, p.nominal), p.nominal, p.faces, matched)?;
        let _ = write!(s, "<div class=\"mapbox\">{}</div><p class=\"cap\">the model's outline, {}: green where matched to the scan's outline (vector BCs), red where not</p>", png_img("map-perimeters", "perimeters", png), view.name);
    }
    s.push_str("<ul>");
    for d in &sum.details {
        let _ = write!(s, "<li>{}</li>", escape(d));
    }
    let last = r.iterations.iter().find(|i| i.iteration == r.best_iteration).map_or(r.initial_quality_failures, |i| i.quality_failures);
    let _ = writeln!(
        s,
        "</ul><h2>Mesh quality (Table 4)</h2><p>Elements failing a Table-4 limit: nominal {}, written iteration {last}.</p>",
        r.initial_quality_failures
    );
    Ok(s)
}

fn warnings(r: &MorphReport) -> String {
    if r.warnings.is_empty() {
        return "<h2>Warnings</h2><p>None.</p>\n".into();
    }
    let mut items = String::new();
    for w in &r.warnings {
        let at = r.located.iter().position(|l| &l.message == w).map(|k| {
            let p = r.located[k].at;
            format!("<b>({})</b> at ({:.1}, {:.1}, {:.1}): ", k + 1, p[0], p[1], p[2])
        });
        let _ = write!(items, "<li class=\"warn\">{}{}</li>", at.unwrap_or_default(), escape(w));
    }
    format!("<h2>Warnings</h2><p>Numbered rings on the maps mark where a warning applies.</p><ul>{items}</ul>\n")
}
