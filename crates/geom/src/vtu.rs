//! ParaView output: a hand-written VTK XML UnstructuredGrid (`.vtu`, one raw appended block,
//! UInt64 headers, little-endian) with point and cell data, and a `.pvd` series index.

use crate::vec::V3;
use std::io::{self, Write};
use std::path::Path;

/// Values of one data array.
#[derive(Debug, Clone, Copy)]
pub enum Values<'a> {
    F64(&'a [f64]),
    I32(&'a [i32]),
    U8(&'a [u8]),
}

impl Values<'_> {
    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I32(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }
    fn vtk_type(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I32(_) => "Int32",
            Values::U8(_) => "UInt8",
        }
    }
    fn bytes(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.to_vec(),
        }
    }
}

/// A named array with `components` values per point (or per cell), interleaved.
#[derive(Debug, Clone, Copy)]
pub struct DataArray<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: Values<'a>,
}

/// VTK cell type of a node count: 1 vertex, 3 line, 5 triangle, 9 quad, 7 polygon.
fn cell_type(n: usize) -> u8 {
    match n {
        1 => 1,
        2 => 3,
        3 => 5,
        4 => 9,
        _ => 7,
    }
}

fn bad(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Writes a `.vtu`. `cells[i]` lists point indices (1–4 or more nodes: vertex, line, triangle,
/// quad, polygon). Data array lengths must be `components ×` point (cell) count.
pub fn write_vtu<W: Write, F: AsRef<[u32]>>(
    out: &mut W,
    points: &[V3],
    cells: &[F],
    point_data: &[DataArray],
    cell_data: &[DataArray],
) -> io::Result<()> {
    let np = points.len();
    for c in cells {
        if let Some(&i) = c.as_ref().iter().find(|&&i| i as usize >= np) {
            return Err(bad(format!("cell references point {i} of {np}")));
        }
    }
    for (arrs, n, what) in [(point_data, np, "point"), (cell_data, cells.len(), "cell")] {
        for a in arrs {
            if a.components == 0 || a.values.len() != a.components * n {
                return Err(bad(format!(
                    "{what} array {:?}: {} values for {n} {what}s × {} components",
                    a.name,
                    a.values.len(),
                    a.components
                )));
            }
        }
    }
    let mut blocks: Vec<Vec<u8>> = Vec::new();
    let mut xml = String::new();
    let mut offset = 0u64;
    let mut add = |xml: &mut String, attrs: String, data: Vec<u8>| {
        xml.push_str(&format!("<DataArray {attrs} format=\"appended\" offset=\"{offset}\"/>\n"));
        offset += 8 + data.len() as u64;
        blocks.push(data);
    };
    xml.push_str(&format!("<Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{}\">\n", cells.len()));
    for (tag, arrs) in [("PointData", point_data), ("CellData", cell_data)] {
        xml.push_str(&format!("<{tag}>\n"));
        for a in arrs {
            let attrs = format!("type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"", a.values.vtk_type(), xml_escape(a.name), a.components);
            add(&mut xml, attrs, a.values.bytes());
        }
        xml.push_str(&format!("</{tag}>\n"));
    }
    xml.push_str("<Points>\n");
    let pts: Vec<u8> = points.iter().flat_map(|p| p.iter().flat_map(|x| x.to_le_bytes())).collect();
    add(&mut xml, "type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"".into(), pts);
    xml.push_str("</Points>\n<Cells>\n");
    let conn: Vec<u8> = cells.iter().flat_map(|c| c.as_ref().iter().flat_map(|&i| (i as i64).to_le_bytes())).collect();
    let mut acc = 0i64;
    let offs: Vec<u8> = cells
        .iter()
        .flat_map(|c| {
            acc += c.as_ref().len() as i64;
            acc.to_le_bytes()
        })
        .collect();
    let types: Vec<u8> = cells.iter().map(|c| cell_type(c.as_ref().len())).collect();
    add(&mut xml, "type=\"Int64\" Name=\"connectivity\"".into(), conn);
    add(&mut xml, "type=\"Int64\" Name=\"offsets\"".into(), offs);
    add(&mut xml, "type=\"UInt8\" Name=\"types\"".into(), types);
    xml.push_str("</Cells>\n</Piece>\n");

    out.write_all(b"<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n")?;
    out.write_all(xml.as_bytes())?;
    out.write_all(b"</UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_")?;
    for b in &blocks {
        out.write_all(&(b.len() as u64).to_le_bytes())?;
        out.write_all(b)?;
    }
    out.write_all(b"\n</AppendedData>\n</VTKFile>\n")?;
    Ok(())
}

/// [`write_vtu`] to a file (buffered).
pub fn write_vtu_file<F: AsRef<[u32]>>(
    path: &Path,
    points: &[V3],
    cells: &[F],
    point_data: &[DataArray],
    cell_data: &[DataArray],
) -> io::Result<()> {
    let mut w = io::BufWriter::new(std::fs::File::create(path)?);
    write_vtu(&mut w, points, cells, point_data, cell_data)?;
    w.flush()
}

/// Writes a ParaView `.pvd` collection: `(time, file)` pairs, file paths as given (relative to
/// the `.pvd` is what ParaView expects).
pub fn write_pvd<W: Write>(out: &mut W, entries: &[(f64, &str)]) -> io::Result<()> {
    writeln!(out, "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>")?;
    for (t, f) in entries {
        writeln!(out, "<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{}\"/>", xml_escape(f))?;
    }
    writeln!(out, "</Collection>\n</VTKFile>")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Minimal reader for what [`write_vtu`] writes: (attributes of each DataArray, blocks).
    fn read_back(bytes: &[u8]) -> (Vec<String>, Vec<Vec<u8>>) {
        let start = bytes.windows(2).position(|w| w == b"\n_").unwrap() + 2;
        let head = std::str::from_utf8(&bytes[..start]).unwrap();
        let arrays: Vec<String> = head.lines().filter(|l| l.starts_with("<DataArray")).map(String::from).collect();
        let mut blocks = Vec::new();
        for a in &arrays {
            let off: usize = a.split("offset=\"").nth(1).unwrap().split('"').next().unwrap().parse().unwrap();
            let p = start + off;
            let n = u64::from_le_bytes(bytes[p..p + 8].try_into().unwrap()) as usize;
            blocks.push(bytes[p + 8..p + 8 + n].to_vec());
        }
        assert!(bytes.ends_with(b"\n</AppendedData>\n</VTKFile>\n"));
        (arrays, blocks)
    }

    #[test]
    fn mixed_cells_round_trip() {
        let pts = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.5, 0.25]];
        let cells: Vec<Vec<u32>> = vec![vec![0, 1, 2, 3], vec![1, 4, 2]];
        let d = [0.1, 0.2, 0.3, 0.4, 0.5];
        let n: Vec<f64> = (0..15).map(|i| i as f64).collect();
        let flag = [1u8, 0];
        let mut buf = Vec::new();
        let pd = [
            DataArray { name: "distance", components: 1, values: Values::F64(&d) },
            DataArray { name: "normal", components: 3, values: Values::F64(&n) },
        ];
        let cd = [DataArray { name: "quality<fail>", components: 1, values: Values::U8(&flag) }];
        write_vtu(&mut buf, &pts, &cells, &pd, &cd).unwrap();
        let (arrays, blocks) = read_back(&buf);
        assert_eq!(arrays.len(), 7);
        assert!(arrays[2].contains("Name=\"quality&lt;fail&gt;\""));
        assert_eq!(blocks[0].len(), 5 * 8);
        assert_eq!(f64::from_le_bytes(blocks[0][32..40].try_into().unwrap()), 0.5);
        assert_eq!(blocks[1].len(), 15 * 8);
        assert_eq!(blocks[2], vec![1, 0]);
        assert_eq!(blocks[3].len(), 5 * 3 * 8);
        assert_eq!(f64::from_le_bytes(blocks[3][14 * 8..15 * 8].try_into().unwrap()), 0.25);
        let conn: Vec<i64> = blocks[4].chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(conn, vec![0, 1, 2, 3, 1, 4, 2]);
        let offs: Vec<i64> = blocks[5].chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(offs, vec![4, 7]);
        assert_eq!(blocks[6], vec![9, 5]);
        let head = std::str::from_utf8(&buf[..200]).unwrap();
        assert!(head.contains("NumberOfPoints=\"5\" NumberOfCells=\"2\""));
    }

    #[test]
    fn wrong_lengths_are_errors() {
        let pts = vec![[0.0; 3]; 3];
        let d = [1.0];
        let err =
            write_vtu(&mut Vec::new(), &pts, &[[0u32, 1, 2]], &[DataArray { name: "d", components: 1, values: Values::F64(&d) }], &[]);
        assert!(err.unwrap_err().to_string().contains("point array \"d\""));
        assert!(write_vtu(&mut Vec::new(), &pts, &[[0u32, 1, 7]], &[], &[]).is_err());
    }

    #[test]
    fn pvd_lists_files() {
        let mut b = Vec::new();
        write_pvd(&mut b, &[(0.0, "it_000.vtu"), (1.0, "it_001.vtu")]).unwrap();
        let s = String::from_utf8(b).unwrap();
        assert!(s.contains("timestep=\"1\" group=\"\" part=\"0\" file=\"it_001.vtu\""));
    }
}
