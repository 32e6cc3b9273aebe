//! STL reading: binary when the file size is exactly 84 + 50·n for the header count n (whatever
//! the header says — many binary files start with `solid`), ASCII otherwise.

use super::{ScanError, Soup};
use std::path::Path;

/// Decides the flavour from the first bytes and the total size, before reading the body, so a
/// bogus count (truncation, 0xFFFFFFFF) never drives an allocation.
pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Soup, ScanError> {
    let file = path.to_path_buf();
    let size = bytes.len() as u64;
    if size >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        if 84 + 50 * n == size {
            return binary(path, bytes, n as usize);
        }
        if !looks_ascii(bytes) {
            return Err(ScanError::StlSize { file, declared: n, expected: 84 + 50 * n, actual: size });
        }
    } else if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(ScanError::Empty { file });
    } else if !looks_ascii(bytes) {
        return Err(ScanError::ShortStl { file, actual: size });
    }
    ascii(path, bytes)
}

/// ASCII STL starts with `solid` and has only printable/whitespace bytes in its first 1 KiB.
fn looks_ascii(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(1024)];
    let trimmed = head.iter().position(|b| !b.is_ascii_whitespace()).map_or(&[][..], |i| &head[i..]);
    trimmed.len() >= 5
        && trimmed[..5].eq_ignore_ascii_case(b"solid")
        && head.iter().all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace())
}

fn binary(path: &Path, bytes: &[u8], n: usize) -> Result<Soup, ScanError> {
    let mut soup = Soup::with_capacity(n);
    for i in 0..n {
        let base = 84 + 50 * i;
        let mut tri = [[0.0f64; 3]; 3];
        for (v, corner) in tri.iter_mut().enumerate() {
            for (k, c) in corner.iter_mut().enumerate() {
                let o = base + 12 + 12 * v + 4 * k;
                let x = f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
                if !x.is_finite() {
                    return Err(ScanError::NonFinite {
                        file: path.to_path_buf(),
                        at: format!("facet {i} (byte offset {o}), vertex {v}"),
                        value: x as f64,
                    });
                }
                *c = x as f64;
            }
        }
        soup.push(tri);
    }
    Ok(soup)
}

fn ascii(path: &Path, bytes: &[u8]) -> Result<Soup, ScanError> {
    let file = path.to_path_buf();
    let text = std::str::from_utf8(bytes).map_err(|e| ScanError::Parse {
        file: file.clone(),
        line: 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count(),
        msg: "not UTF-8 text".into(),
    })?;
    let mut soup = Soup::default();
    let mut corners: Vec<[f64; 3]> = Vec::with_capacity(3);
    let mut in_facet = false;
    let mut facet = 0usize;
    let err = |line: usize, msg: String| ScanError::Parse { file: file.clone(), line, msg };
    for (li, line) in text.lines().enumerate() {
        let ln = li + 1;
        let mut w = line.split_whitespace();
        match w.next().map(|s| s.to_ascii_lowercase()).as_deref() {
            Some("facet") => {
                if in_facet {
                    return Err(err(ln, "`facet` inside a facet (missing `endfacet`)".into()));
                }
                in_facet = true;
                corners.clear();
            }
            Some("vertex") => {
                if !in_facet {
                    return Err(err(ln, "`vertex` outside a facet".into()));
                }
                let mut p = [0.0; 3];
                for c in p.iter_mut() {
                    let tok = w.next().ok_or_else(|| err(ln, "vertex needs 3 coordinates".into()))?;
                    *c = tok.parse::<f64>().map_err(|_| err(ln, format!("bad coordinate {tok:?}")))?;
                    if !c.is_finite() {
                        return Err(ScanError::NonFinite { file: file.clone(), at: format!("line {ln}, facet {facet}"), value: *c });
                    }
                }
                corners.push(p);
            }
            Some("endfacet") => {
                if corners.len() != 3 {
                    return Err(err(ln, format!("facet {facet} has {} vertices, expected 3", corners.len())));
                }
                soup.push([corners[0], corners[1], corners[2]]);
                in_facet = false;
                facet += 1;
            }
            Some("solid" | "endsolid" | "outer" | "endloop") | None => {}
            Some(other) => return Err(err(ln, format!("unexpected keyword {other:?}"))),
        }
    }
    if in_facet {
        return Err(err(text.lines().count(), "file ends inside a facet".into()));
    }
    Ok(soup)
}
