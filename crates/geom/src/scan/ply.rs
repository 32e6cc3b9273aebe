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

pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Soup, ScanError> {
    let file = path.to_path_buf();
    let perr = |msg: String| ScanError::Ply { file: file.clone(), msg };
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
