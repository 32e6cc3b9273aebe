//! Inline SVG for the report: the colour scale, the convergence chart (log scale, stage
//! switches marked) and the distance histogram. Vector markup; the browser draws it.

use super::maps::{colour, BAND_MM};
use std::fmt::Write as _;

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The diverging scale from −limit to +limit with the ±0.05 mm band marked.
pub fn scale_bar(limit: f64) -> String {
    let (w, h, x0) = (520.0, 54.0, 20.0);
    let bar = w - 2.0 * x0;
    let x = |v: f64| x0 + (v + limit) / (2.0 * limit) * bar;
    let mut s = format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" role="img" aria-label="colour scale">"#);
    let steps = 96;
    for k in 0..steps {
        let v = -limit + (k as f64 + 0.5) / steps as f64 * 2.0 * limit;
        let _ = write!(
            s,
            r#"<rect x="{:.2}" y="6" width="{:.2}" height="18" fill="{}"/>"#,
            x0 + k as f64 * bar / steps as f64,
            bar / steps as f64 + 0.3,
            hex(colour(v, limit))
        );
    }
    let _ = write!(
        s,
        r#"<rect x="{:.2}" y="3" width="{:.2}" height="24" fill="none" stroke="black" stroke-width="1.5"/>"#,
        x(-BAND_MM),
        x(BAND_MM) - x(-BAND_MM)
    );
    // The band's own ticks only where they do not crowd the zero.
    let ticks: &[f64] = if x(BAND_MM) - x(0.0) > 28.0 { &[-limit, -BAND_MM, 0.0, BAND_MM, limit] } else { &[-limit, 0.0, limit] };
    for &v in ticks {
        let _ =
            write!(s, r#"<text x="{:.1}" y="42" font-size="11" text-anchor="middle" font-family="sans-serif">{}</text>"#, x(v), tick(v));
    }
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="52" font-size="10" text-anchor="middle" font-family="sans-serif">mm (box: ±{BAND_MM} mm band; grey: not covered)</text>"#,
        w / 2.0
    );
    s + "</svg>"
}

fn tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() < 1.0 {
        format!("{v:+.2}")
    } else {
        format!("{v:+.1}")
    }
}

/// One series of the convergence chart.
pub struct Series<'a> {
    pub name: &'a str,
    pub colour: &'a str,
    pub values: Vec<f64>,
}

/// Values per iteration (0 = nominal) on a log scale; `switches` are the iterations where a
/// new stage began, drawn as dashed lines.
pub fn convergence(series: &[Series<'_>], switches: &[usize]) -> String {
    let (w, h, left, right, top, bottom) = (640.0, 300.0, 60.0, 110.0, 14.0, 36.0);
    let n = series.iter().map(|s| s.values.len()).max().unwrap_or(0).max(2);
    let positive = series.iter().flat_map(|s| s.values.iter().copied()).filter(|v| *v > 0.0 && v.is_finite());
    let (lo, hi) = positive.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() {
        (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0)))
    } else {
        (1e-4, 1.0)
    };
    let x = |i: f64| left + i / (n - 1) as f64 * (w - left - right);
    let y = |v: f64| top + (hi.log10() - v.max(lo).log10()) / (hi.log10() - lo.log10()) * (h - top - bottom);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" role="img" aria-label="convergence" font-family="sans-serif" font-size="11">"#
    );
    let _ =
        write!(s, r##"<rect x="{left}" y="{top}" width="{}" height="{}" fill="none" stroke="#888"/>"##, w - left - right, h - top - bottom);
    let mut decade = lo;
    while decade <= hi * 1.0001 {
        let _ = write!(
            s,
            r##"<line x1="{left}" x2="{}" y1="{y:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{decade:e}</text>"##,
            w - right,
            left - 4.0,
            y(decade) + 4.0,
            y = y(decade)
        );
        decade *= 10.0;
    }
    for i in 0..n {
        let _ = write!(s, r#"<text x="{:.1}" y="{}" text-anchor="middle">{i}</text>"#, x(i as f64), h - bottom + 14.0);
    }
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{}" text-anchor="middle">iteration</text><text x="14" y="{:.1}" transform="rotate(-90 14 {:.1})" text-anchor="middle">mm</text>"#,
        (left + w - right) / 2.0,
        h - 4.0,
        h / 2.0,
        h / 2.0
    );
    for &sw in switches {
        let _ = write!(
            s,
            r##"<line x1="{xs:.1}" x2="{xs:.1}" y1="{top}" y2="{}" stroke="#555" stroke-dasharray="4 3"/>"##,
            h - bottom,
            xs = x(sw as f64 - 0.5)
        );
    }
    for (k, ser) in series.iter().enumerate() {
        let pts: Vec<String> =
            ser.values.iter().enumerate().filter(|(_, v)| **v > 0.0).map(|(i, v)| format!("{:.1},{:.1}", x(i as f64), y(*v))).collect();
        let _ = write!(s, r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="2"/>"#, pts.join(" "), ser.colour);
        let ly = top + 14.0 + 16.0 * k as f64;
        let _ = write!(
            s,
            r#"<line x1="{}" x2="{}" y1="{ly}" y2="{ly}" stroke="{}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#,
            w - right + 8.0,
            w - right + 28.0,
            ser.colour,
            w - right + 32.0,
            ly + 4.0,
            ser.name
        );
    }
    let _ = write!(
        s,
        r##"<text x="{}" y="{}" fill="#555">- - stage switch</text>"##,
        w - right + 8.0,
        top + 14.0 + 16.0 * series.len() as f64 + 4.0
    );
    s + "</svg>"
}

/// Histogram of finite signed distances over ±limit, one bar colour per field.
pub fn histogram(fields: &[(&str, &str, &[f64])], limit: f64) -> String {
    let (w, h, left, bottom, bins) = (640.0, 240.0, 50.0, 36.0, 40usize);
    let count = |v: &[f64]| {
        let mut c = vec![0usize; bins];
        for &d in v.iter().filter(|d| d.is_finite()) {
            let k = (((d.clamp(-limit, limit) + limit) / (2.0 * limit)) * bins as f64) as usize;
            c[k.min(bins - 1)] += 1;
        }
        c
    };
    let counts: Vec<Vec<usize>> = fields.iter().map(|f| count(f.2)).collect();
    let top_count = counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64;
    let bw = (w - left - 10.0) / bins as f64;
    let sub = bw / fields.len().max(1) as f64;
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" role="img" aria-label="histogram" font-family="sans-serif" font-size="11">"#
    );
    for (j, (c, (_, fill, _))) in counts.iter().zip(fields).enumerate() {
        for (k, n) in c.iter().enumerate() {
            let hh = *n as f64 / top_count * (h - bottom - 10.0);
            let _ = write!(
                s,
                r#"<rect x="{:.1}" y="{:.1}" width="{sub:.1}" height="{hh:.1}" fill="{fill}"/>"#,
                left + k as f64 * bw + j as f64 * sub,
                h - bottom - hh
            );
        }
    }
    for v in [-limit, 0.0, limit] {
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{} mm</text>"#,
            left + (v + limit) / (2.0 * limit) * (w - left - 10.0),
            h - bottom + 14.0,
            tick(v)
        );
    }
    let legend: Vec<String> = fields.iter().map(|(name, fill, _)| format!(r#"<tspan fill="{fill}">■ {name}</tspan>"#)).collect();
    let _ = write!(
        s,
        r#"<text x="{left}" y="{}">{}  (nodes; beyond ±{limit:.2} mm counted in the end bins)</text>"#,
        h - 6.0,
        legend.join("  ")
    );
    s + "</svg>"
}
