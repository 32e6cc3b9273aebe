//! PLY (ASCII, binary little and big endian) via `ply-rs-bw`: `vertex` x/y/z of any scalar type,
//! `face` `vertex_indices`/`vertex_index` lists of any integer type; polygons fan-triangulated.

use super::{ScanError, Soup};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{Property, PropertyAccess};
use std::path::Path;

#[derive(Default)]
struct Rec {
    xyz: [f64; 3],
    idx: Vec<i64>,
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

fn list(p: Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
        Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
        Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
        Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
        Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
        Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
        _ => return None,
    })
}

impl PropertyAccess for Rec {
    fn new() -> Self {
        Rec::default()
    }
    fn set_property(&mut self, name: &str, p: Property) -> ply_rs_bw::ply::PropertyAccessResult {
        match name {
            "x" | "y" | "z" => {
                if let Some(v) = scalar(&p) {
                    self.xyz[(name.as_bytes()[0] - b'x') as usize] = v;
                }
            }
            "vertex_indices" | "vertex_index" => {
                if let Some(l) = list(p) {
                    self.idx = l;
                }
            }
            _ => {}
        }
        ply_rs_bw::ply::PropertyAccessResult::Ignored
    }
}

/// Smallest size in bytes of one value of a PLY scalar type in a binary body.
fn binary_size(ty: &str) -> Option<u64> {
    Some(match ty {
        "char" | "uchar" | "int8" | "uint8" => 1,
        "short" | "ushort" | "int16" | "uint16" => 2,
        "int" | "uint" | "float" | "int32" | "uint32" | "float32" => 4,
        "double" | "float64" => 8,
        _ => return None,
    })
}

/// Refuses a header whose element counts cannot fit in the body that follows, before the
/// parser reserves memory for them (a lying header must not cost gigabytes).
fn check_counts(bytes: &[u8]) -> Result<(), String> {
    let Some(end) = bytes.windows(10).position(|w| w == b"end_header") else { return Ok(()) };
    let header = String::from_utf8_lossy(&bytes[..end]);
    let body = (bytes.len() - end) as u64;
    let ascii = header.lines().any(|l| l.split_whitespace().nth(1) == Some("ascii"));
    let mut elements: Vec<(String, u64, u64)> = Vec::new();
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["element", name, count, ..] => {
                let count = count.parse::<u64>().map_err(|_| format!("element `{name}` has count `{count}`, not a number"))?;
                elements.push((name.to_string(), count, 0));
            }
            ["property", "list", count_ty, ..] => {
                if let Some(e) = elements.last_mut() {
                    e.2 += if ascii { 2 } else { binary_size(count_ty).unwrap_or(1) };
                }
            }
            ["property", ty, ..] => {
                if let Some(e) = elements.last_mut() {
                    e.2 += if ascii { 2 } else { binary_size(ty).unwrap_or(1) };
                }
            }
            _ => {}
        }
    }
    let mut need: u64 = 0;
    for (name, count, min_record) in &elements {
        need = need.saturating_add(count.saturating_mul((*min_record).max(1)));
        if need > body {
            return Err(format!("the header's counts up to `element {name} {count}` need at least {need} bytes of data; the file has {body} after the header"));
        }
    }
    Ok(())
}

pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Soup, ScanError> {
    let file = path.to_path_buf();
    let perr = |msg: String| ScanError::Ply { file: file.clone(), msg };
    check_counts(bytes).map_err(perr)?;
    let ply = Parser::<Rec>::new().read_ply(&mut std::io::Cursor::new(bytes)).map_err(|e| perr(e.to_string()))?;
    let verts = ply.payload.get("vertex").ok_or_else(|| perr("no `vertex` element".into()))?;
    let faces = ply.payload.get("face").ok_or_else(|| perr("no `face` element (a point cloud is not a scan mesh)".into()))?;
    for (i, v) in verts.iter().enumerate() {
        if let Some(&x) = v.xyz.iter().find(|c| !c.is_finite()) {
            return Err(ScanError::NonFinite { file: file.clone(), at: format!("vertex {i}"), value: x });
        }
    }
    let mut soup = Soup::with_capacity(faces.len());
    for (fi, f) in faces.iter().enumerate() {
        if f.idx.len() < 3 {
            return Err(perr(format!("face {fi} has {} vertex indices", f.idx.len())));
        }
        let get = |i: i64| -> Result<[f64; 3], ScanError> {
            usize::try_from(i)
                .ok()
                .and_then(|i| verts.get(i))
                .map(|v| v.xyz)
                .ok_or_else(|| perr(format!("face {fi}: vertex index {i} out of range ({} vertices)", verts.len())))
        };
        let a = get(f.idx[0])?;
        for w in f.idx[1..].windows(2) {
            soup.push([a, get(w[0])?, get(w[1])?]);
        }
    }
    Ok(soup)
}
