//! Wavefront OBJ via `tobj` (polygons triangulated, negative indices resolved), preceded by a
//! cheap index pass that reports index 0 or out-of-range references with their line number.

use super::{ScanError, Soup};
use std::path::Path;

pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Soup, ScanError> {
    let file = path.to_path_buf();
    check_indices(path, bytes)?;
    let opts = tobj::LoadOptions { triangulate: true, ignore_points: true, ignore_lines: true, ..Default::default() };
    let (models, _) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| Ok(Default::default()))
        .map_err(|e| ScanError::Parse { file: file.clone(), line: 0, msg: format!("OBJ: {e}") })?;
    let mut soup = Soup::default();
    for m in &models {
        let p = &m.mesh.positions;
        for (t, f) in m.mesh.indices.chunks_exact(3).enumerate() {
            let mut tri = [[0.0; 3]; 3];
            for (k, &i) in f.iter().enumerate() {
                let i = i as usize;
                tri[k] = [p[3 * i], p[3 * i + 1], p[3 * i + 2]];
                if let Some(&v) = tri[k].iter().find(|c| !c.is_finite()) {
                    return Err(ScanError::NonFinite { file: file.clone(), at: format!("object {:?}, triangle {t}", m.name), value: v });
                }
            }
            soup.push(tri);
        }
    }
    Ok(soup)
}

/// Checks every `f` line's position indices against the number of `v` lines before it
/// (positive: 1..=n, negative: -n..=-1, relative to the vertices defined so far).
fn check_indices(path: &Path, bytes: &[u8]) -> Result<(), ScanError> {
    let text = String::from_utf8_lossy(bytes);
    let mut nv: i64 = 0;
    for (li, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                nv += 1;
                let coords: Vec<&str> = w.take(3).collect();
                for c in coords {
                    if let Ok(x) = c.parse::<f64>() {
                        if !x.is_finite() {
                            return Err(ScanError::NonFinite {
                                file: path.to_path_buf(),
                                at: format!("line {}, vertex {nv}", li + 1),
                                value: x,
                            });
                        }
                    }
                }
            }
            Some("f") => {
                for tok in w {
                    let head = tok.split('/').next().unwrap_or("");
                    let bad = |msg: String| ScanError::Parse { file: path.to_path_buf(), line: li + 1, msg };
                    let i: i64 = head.parse().map_err(|_| bad(format!("bad face index {tok:?}")))?;
                    if i == 0 {
                        return Err(bad("face index 0 (OBJ indices start at 1)".into()));
                    }
                    if i > nv || -i > nv {
                        return Err(bad(format!("face index {i} out of range ({nv} vertices defined so far)")));
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}
