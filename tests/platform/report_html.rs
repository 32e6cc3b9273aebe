//! report.html in a real headless Chromium: the page loads without console errors and makes
//! no request beyond its own file, and its colour maps show the known deviation of the bundled
//! bead panel with the right sign in the right place (red where the scan lies above the
//! nominal surface along the normal, green within ±0.05 mm after the morph).

use crate::common::{bin, sample};
use std::path::Path;
use std::process::Command;

const WINDOW: &str = "--window-size=1100,2600";

fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser"].into_iter().find(|c| Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()))
}

/// Headless Chromium without its own background traffic, at device scale 1.
fn browser(program: &str, dir: &Path) -> Command {
    let mut c = Command::new(program);
    c.args(["--headless=new", "--no-sandbox", "--disable-gpu", "--force-device-scale-factor=1", "--hide-scrollbars", WINDOW])
        .args(["--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-extensions", "--no-first-run"])
        .arg(format!("--user-data-dir={}", dir.join("profile").display()))
        .args(["--enable-logging=stderr", "--v=0"]);
    c
}

/// Requests made on behalf of the page (its network isolation key is the file's) to anything
/// but files and data URIs, from a Chromium net log.
fn page_requests(net_log: &Path) -> Vec<String> {
    let log: serde_json::Value = serde_json::from_slice(&std::fs::read(net_log).unwrap()).unwrap();
    let mut out = Vec::new();
    for e in log["events"].as_array().unwrap() {
        let p = &e["params"];
        let (Some(url), Some(key)) = (p["url"].as_str(), p["network_isolation_key"].as_str()) else { continue };
        if key.contains("file://") && !url.starts_with("file:") && !url.starts_with("data:") {
            out.push(url.to_string());
        }
    }
    out
}

fn load(program: &str, dir: &Path, page: &Path, tag: &str) -> (String, String) {
    let net = dir.join(format!("{tag}-net.json"));
    let o = browser(program, dir)
        .arg(format!("--log-net-log={}", net.display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(o.status.success(), "chromium: {}", String::from_utf8_lossy(&o.stderr));
    let requests = page_requests(&net);
    (String::from_utf8_lossy(&o.stdout).into_owned(), format!("{}\nrequests: {requests:?}", String::from_utf8_lossy(&o.stderr)))
}

/// `data-NAME="…"` of the element with `id`.
fn attribute(dom: &str, id: &str, name: &str) -> String {
    let at = dom.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("no #{id}"));
    let tag_start = dom[..at].rfind('<').unwrap();
    let tag = &dom[tag_start..tag_start + dom[tag_start..].find('>').unwrap()];
    let key = format!("{name}=\"");
    let v = &tag[tag.find(&key).unwrap_or_else(|| panic!("#{id} has no {name}")) + key.len()..];
    v[..v.find('"').unwrap()].to_string()
}

/// The PNG of the `<img id=…>` data URI.
fn embedded_png(html: &str, id: &str) -> tiny_skia::Pixmap {
    use base64::Engine as _;
    let src = attribute(html, id, "src");
    let data = src.strip_prefix("data:image/png;base64,").expect("a PNG data URI");
    tiny_skia::Pixmap::decode_png(&base64::engine::general_purpose::STANDARD.decode(data).unwrap()).unwrap()
}

fn numbers(s: &str) -> Vec<f64> {
    s.split(',').map(|x| x.parse().unwrap()).collect()
}

#[test]
fn the_report_renders_offline_with_the_known_deviation_in_place() {
    let _heavy = crate::heavy();
    let Some(program) = chromium() else {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "chromium is missing (scripts/setup-test-deps installs it)");
        eprintln!("SKIPPED: chromium is not installed");
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let o = bin()
        .args(["morph", "--solver", "builtin", "--threads", "1"])
        .arg(sample("model.inp"))
        .arg(sample("scan.stl"))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("src=\"http") && !html.contains("href="), "the page links outside itself");

    // The detector of outside requests sees one when a page makes it.
    let control = d.path().join("control.html");
    std::fs::write(&control, "<html><body><img src=\"http://192.0.2.1/x.png\"></body></html>").unwrap();
    let (_, log) = load(program, d.path(), &control, "control");
    assert!(log.contains("192.0.2.1"), "the net log missed the control page's request: {log}");

    let (dom, log) = load(program, d.path(), &page, "report");
    assert!(log.ends_with("requests: []"), "report.html made requests: {log}");
    for bad in ["Uncaught", "Refused to", "Failed to load"] {
        assert!(!log.contains(bad), "console: {log}");
    }
    let shot = d.path().join("shot.png");
    let o = browser(program, d.path())
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pixels = tiny_skia::Pixmap::decode_png(&std::fs::read(&shot).unwrap()).unwrap();
    let colour_at = |rect: &[f64], x: f64, y: f64| {
        // The image has a 1 px border; average 3×3 pixels.
        let (cx, cy) = ((rect[0] + 1.0 + x).round() as i64, (rect[1] + 1.0 + y).round() as i64);
        let mut sum = [0u32; 3];
        for dx in -1..=1 {
            for dy in -1..=1 {
                let p = pixels.pixel((cx + dx) as u32, (cy + dy) as u32).unwrap();
                sum[0] += p.red() as u32;
                sum[1] += p.green() as u32;
                sum[2] += p.blue() as u32;
            }
        }
        sum.map(|s| s / 9)
    };
    let probes: Vec<Vec<f64>> = attribute(&dom, "map-nominal-0", "data-probes").split(';').map(numbers).collect();
    let nominal_rect = numbers(&attribute(&dom, "map-nominal-0", "data-rect"));
    let final_rect = numbers(&attribute(&dom, "map-final-0", "data-rect"));
    assert_eq!(probes.len(), 3, "{probes:?}");
    // The sample's scan is the part bent up along +z in the middle: there, the scan lies on
    // the side the normal points to, so the nominal deviation is positive, hence red.
    let centre = &probes[2];
    assert!(centre[2] * centre[6] > 0.5, "centre probe {centre:?}: the scan should lie above the nominal along +z");
    for p in &probes {
        let [r, g, b] = colour_at(&nominal_rect, p[0], p[1]);
        if p[2] > 0.1 {
            assert!(r > 150 && r > g + 60 && r > b + 60, "nominal +{:.3} mm at ({}, {}) is not red: {:?}", p[2], p[0], p[1], [r, g, b]);
        } else if p[2] < -0.1 {
            assert!(b > 150 && b > r + 60, "nominal {:.3} mm at ({}, {}) is not blue: {:?}", p[2], p[0], p[1], [r, g, b]);
        }
        let [r, g, b] = colour_at(&final_rect, p[0], p[1]);
        assert!(
            p[3].abs() <= 0.05 && g > r + 60 && g > b + 60,
            "final {:.4} mm at ({}, {}) is not green: {:?}",
            p[3],
            p[0],
            p[1],
            [r, g, b]
        );
    }

    // The located warnings are rings on all six maps; the scan-to-model map and the outline
    // map are there, the bundled panel's outline all matched (green, no red).
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let located = report["located"].as_array().map_or(0, Vec::len);
    assert!(located > 0, "the sample's scan has features between nodes: {}", report["warnings"]);
    assert_eq!(html.matches("class=\"mk\"").count(), 6 * located, "rings");
    assert!(html.contains("id=\"map-scan-to-model-0\""));
    let outline = embedded_png(&html, "map-perimeters");
    let count = |want: fn(&tiny_skia::PremultipliedColorU8) -> bool| outline.pixels().iter().filter(|p| want(p)).count();
    let green = count(|p| p.green() > 120 && p.red() < 80);
    let red = count(|p| p.red() > 180 && p.green() < 80);
    assert!(green > 200 && red == 0, "outline: {green} green, {red} red pixels");

    // compare --html draws the same nominal map for a plain comparison.
    let page = d.path().join("compare.html");
    let o = bin().arg("compare").arg(sample("model.inp")).arg(sample("scan.stl")).arg("--html").arg(&page).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let (dom, log) = load(program, d.path(), &page, "compare");
    assert!(log.ends_with("requests: []"), "compare.html made requests: {log}");
    let shot = d.path().join("compare.png");
    let o = browser(program, d.path())
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(o.status.success());
    let compared = tiny_skia::Pixmap::decode_png(&std::fs::read(&shot).unwrap()).unwrap();
    let rect = numbers(&attribute(&dom, "map-model-0", "data-rect"));
    for p in attribute(&dom, "map-model-0", "data-probes").split(';').map(numbers).filter(|p| p[2] > 0.1) {
        let px = compared.pixel((rect[0] + 1.0 + p[0]).round() as u32, (rect[1] + 1.0 + p[1]).round() as u32).unwrap();
        assert!(px.red() > 150 && px.red() > px.green() + 60, "compare map at +{:.3} mm is not red: {px:?}", p[2]);
    }
}
