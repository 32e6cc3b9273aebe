#![allow(clippy::needless_range_loop)]
//! Scan readers on good and bad files: every bad input gives a typed error naming the file and
//! the position, never a panic or a huge allocation.

use std::path::{Path, PathBuf};
use twinmorph_geom::scan::{read_scan, read_scan_with, ReadOptions, ScanError, ScanFormat};
use twinmorph_geom::V3;

/// Two triangles of a unit square plus, optionally, extra triangles.
fn square() -> Vec<[V3; 3]> {
    vec![[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]]
}

fn binary_stl(header: &[u8], tris: &[[V3; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..header.len()].copy_from_slice(header);
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0u8; 12]);
        for p in t {
            for c in p {
                b.extend((*c as f32).to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

fn ascii_stl(tris: &[[V3; 3]]) -> String {
    let mut s = String::from("solid test\n");
    for t in tris {
        s.push_str("  facet normal 0 0 1\n    outer loop\n");
        for p in t {
            s.push_str(&format!("      vertex {:e} {:e} {:e}\n", p[0], p[1], p[2]));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid test\n");
    s
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn binary_stl_with_solid_header_is_binary() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "a.stl", &binary_stl(b"solid looks like ascii but is binary", &square()));
    let s = read_scan(&p).unwrap();
    assert_eq!(s.report.format, Some(ScanFormat::Stl));
    assert_eq!((s.mesh.vertices.len(), s.mesh.faces.len()), (4, 2));
    assert_eq!(s.report.boundaries.len(), 1);
    assert_eq!(s.report.boundaries[0].length, 4.0);
    assert_eq!(s.report.components, 1);
    assert!(s.report.degenerate.is_empty() && s.report.non_manifold_edges.is_empty());
}

#[test]
fn ascii_and_binary_agree_and_match_stl_io() {
    let d = tempfile::tempdir().unwrap();
    let mut tris = square();
    tris.push([[1.0, 0.0, 0.0], [2.0, 0.5, 0.25], [1.0, 1.0, 0.0]]);
    let pb = write(d.path(), "b.STL", &binary_stl(b"bin", &tris));
    let pa = write(d.path(), "a.stl", ascii_stl(&tris).as_bytes());
    let (a, b) = (read_scan(&pa).unwrap(), read_scan(&pb).unwrap());
    assert_eq!(a.mesh, b.mesh);
    let mut f = std::fs::File::open(&pb).unwrap();
    let oracle = stl_io::read_stl(&mut f).unwrap();
    assert_eq!(oracle.vertices.len(), b.mesh.vertices.len());
    for (o, m) in oracle.faces.iter().zip(&b.mesh.faces) {
        for k in 0..3 {
            let v = oracle.vertices[o.vertices[k]];
            let w = b.mesh.vertices[m[k] as usize];
            assert_eq!([v[0] as f64, v[1] as f64, v[2] as f64], w);
        }
    }
}

#[test]
fn truncated_and_bogus_counts_are_rejected_by_size() {
    let d = tempfile::tempdir().unwrap();
    let mut b = binary_stl(b"x", &square());
    b.truncate(b.len() - 10);
    let p = write(d.path(), "t.stl", &b);
    match read_scan(&p) {
        Err(ScanError::StlSize { file, declared: 2, expected: 184, actual: 174 }) => assert_eq!(file, p),
        other => panic!("{other:?}"),
    }
    let mut b = binary_stl(b"solid but binary", &square());
    b[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    let p = write(d.path(), "ff.stl", &b);
    let e = read_scan(&p).unwrap_err();
    assert!(matches!(e, ScanError::StlSize { declared: 4294967295, .. }), "{e:?}");
    assert!(e.to_string().contains("ff.stl"));
    let p = write(d.path(), "short.stl", b"\x00\x01");
    assert!(matches!(read_scan(&p), Err(ScanError::ShortStl { actual: 2, .. })));
    // An empty file is empty, not a header that declares 0 triangles.
    let p = write(d.path(), "empty.stl", b"");
    let e = read_scan(&p).unwrap_err();
    assert!(matches!(e, ScanError::Empty { .. }) && e.to_string().contains("no triangles"), "{e:?}");
}

#[test]
fn non_finite_vertices_name_the_facet() {
    let d = tempfile::tempdir().unwrap();
    let mut t = square();
    t[1][2][1] = f64::NAN;
    let p = write(d.path(), "nan.stl", &binary_stl(b"", &t));
    let e = read_scan(&p).unwrap_err();
    match &e {
        ScanError::NonFinite { at, .. } => assert!(at.starts_with("facet 1 ") && at.contains("vertex 2"), "{at}"),
        other => panic!("{other:?}"),
    }
    t[1][2][1] = f64::INFINITY;
    let p = write(d.path(), "inf.stl", ascii_stl(&t).as_bytes());
    let e = read_scan(&p).unwrap_err();
    assert!(e.to_string().contains("line 13, facet 1"), "{e}");
}

#[test]
fn empty_and_all_degenerate_scans() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "e.stl", b"solid empty\nendsolid empty\n");
    assert!(matches!(read_scan(&p), Err(ScanError::Empty { .. })));
    let p = write(d.path(), "e0.stl", &binary_stl(b"", &[]));
    assert!(matches!(read_scan(&p), Err(ScanError::Empty { .. })));
    let flat = vec![[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]], [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]];
    let p = write(d.path(), "deg.stl", &binary_stl(b"", &flat));
    assert!(matches!(read_scan(&p), Err(ScanError::AllDegenerate { count: 2, .. })));
}

#[test]
fn ascii_stl_syntax_errors_have_lines() {
    let d = tempfile::tempdir().unwrap();
    let s = ascii_stl(&square()).replace("      vertex 0e0 1e0 0e0\n", "      vertex 0e0 1e0\n");
    let p = write(d.path(), "bad.stl", s.as_bytes());
    let e = read_scan(&p).unwrap_err();
    assert!(matches!(e, ScanError::Parse { line: 13, .. }), "{e:?}");
    assert!(e.to_string().contains("bad.stl:13: vertex needs 3 coordinates"), "{e}");
    let p = write(d.path(), "two.stl", ascii_stl(&square()).replacen("      vertex 1e0 0e0 0e0\n", "", 1).as_bytes());
    assert!(read_scan(&p).unwrap_err().to_string().contains("facet 0 has 2 vertices"));
}

#[test]
fn welding_tolerance_and_report() {
    let d = tempfile::tempdir().unwrap();
    // square split in 2, a jittered copy of a corner, a fin making a non-manifold edge,
    // a degenerate sliver and a separate triangle
    let mut t = square();
    t[1][0] = [1e-9, -1e-9, 0.0];
    t.push([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.5, 0.5, 1.0]]);
    t.push([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 0.0]]);
    t.push([[5.0, 5.0, 0.0], [6.0, 5.0, 0.0], [5.0, 6.0, 0.0]]);
    let p = write(d.path(), "w.stl", ascii_stl(&t).as_bytes());
    let s = read_scan(&p).unwrap();
    assert_eq!(s.mesh.vertices.len(), 4 + 1 + 1 + 3);
    assert_eq!(s.report.non_manifold_edges, vec![[0, 2]]);
    assert_eq!(s.report.degenerate, vec![3]);
    assert_eq!(s.report.components, 2);
    assert_eq!(s.report.collapsed, 0);
    let exact = read_scan_with(&p, &ReadOptions { weld_tolerance: Some(0.0), scale: 1.0 }).unwrap();
    assert_eq!(exact.mesh.vertices.len(), s.mesh.vertices.len() + 1);
    let scaled = read_scan_with(&p, &ReadOptions { weld_tolerance: None, scale: 25.4 }).unwrap();
    assert_eq!(scaled.report.bbox.unwrap().1, [6.0 * 25.4, 6.0 * 25.4, 25.4]);
}

#[test]
fn obj_polygons_negative_indices_and_bad_indices() {
    let d = tempfile::tempdir().unwrap();
    let good = "# quad and a triangle with relative indices\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nv 2 0.5 0\nf -4 -1 -3\n";
    let s = read_scan(&write(d.path(), "g.obj", good.as_bytes())).unwrap();
    assert_eq!(s.report.format, Some(ScanFormat::Obj));
    assert_eq!((s.mesh.vertices.len(), s.mesh.faces.len()), (5, 3));
    assert_eq!(s.report.boundaries.len(), 1);
    let zero = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n";
    let e = read_scan(&write(d.path(), "z.obj", zero.as_bytes())).unwrap_err();
    assert!(matches!(e, ScanError::Parse { line: 4, .. }), "{e:?}");
    assert!(e.to_string().contains("z.obj:4: face index 0"));
    let far = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1/1 2/2 7/7\n";
    let e = read_scan(&write(d.path(), "f.obj", far.as_bytes())).unwrap_err();
    assert!(matches!(e, ScanError::Parse { line: 5, .. }), "{e:?}");
    let neg = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf -1 -2 -4\n";
    assert!(matches!(read_scan(&write(d.path(), "n.obj", neg.as_bytes())), Err(ScanError::Parse { line: 4, .. })));
    let nan = "v 0 0 0\nv nan 0 0\nv 1 1 0\nf 1 2 3\n";
    assert!(read_scan(&write(d.path(), "nan.obj", nan.as_bytes())).unwrap_err().to_string().contains("line 2"));
}

fn ply_header(format: &str, nv: usize, nf: usize, float: &str, list: &str) -> String {
    format!("ply\nformat {format} 1.0\ncomment test\nelement vertex {nv}\nproperty {float} x\nproperty {float} y\nproperty {float} z\nproperty uchar red\nelement face {nf}\nproperty list uchar {list} vertex_indices\nend_header\n")
}

const PV: [[f64; 3]; 5] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.5, 0.5]];

fn binary_ply(big: bool) -> Vec<u8> {
    let fmt = if big { "binary_big_endian" } else { "binary_little_endian" };
    let mut b = ply_header(fmt, 5, 2, "double", "int").into_bytes();
    for p in PV {
        for c in p {
            b.extend(if big { c.to_be_bytes() } else { c.to_le_bytes() });
        }
        b.push(7);
    }
    for f in [vec![0i32, 1, 2, 3], vec![1, 4, 2]] {
        b.push(f.len() as u8);
        for i in f {
            b.extend(if big { i.to_be_bytes() } else { i.to_le_bytes() });
        }
    }
    b
}

#[test]
fn ply_ascii_and_binary_both_endians() {
    let d = tempfile::tempdir().unwrap();
    let mut a = ply_header("ascii", 5, 2, "float", "uint");
    for p in PV {
        a.push_str(&format!("{} {} {} 9\n", p[0], p[1], p[2]));
    }
    a.push_str("4 0 1 2 3\n3 1 4 2\n");
    let sa = read_scan(&write(d.path(), "a.ply", a.as_bytes())).unwrap();
    let sl = read_scan(&write(d.path(), "l.ply", &binary_ply(false))).unwrap();
    let sb = read_scan(&write(d.path(), "b.ply", &binary_ply(true))).unwrap();
    assert_eq!((sa.mesh.vertices.len(), sa.mesh.faces.len()), (5, 3));
    assert_eq!(sa.report.format, Some(ScanFormat::Ply));
    assert_eq!(sa.mesh, sl.mesh);
    assert_eq!(sl.mesh, sb.mesh);
}

#[test]
fn ply_declared_count_larger_than_data() {
    let d = tempfile::tempdir().unwrap();
    let mut b = binary_ply(false);
    // rewrite the header with a larger face count, keep the data
    let text_end = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let header = String::from_utf8(b[..text_end].to_vec()).unwrap().replacen("element face 2", "element face 9", 1);
    let mut nb = header.into_bytes();
    nb.extend_from_slice(&b.split_off(text_end));
    let e = read_scan(&write(d.path(), "short.ply", &nb)).unwrap_err();
    assert!(matches!(e, ScanError::Ply { .. }), "{e:?}");
    assert!(e.to_string().contains("short.ply"));
    assert!(e.to_string().contains("expected 9, got 2"), "{e}");
    let mut a = ply_header("ascii", 9, 2, "float", "uint");
    for p in PV {
        a.push_str(&format!("{} {} {} 9\n", p[0], p[1], p[2]));
    }
    let e = read_scan(&write(d.path(), "short_a.ply", a.as_bytes())).unwrap_err();
    assert!(matches!(e, ScanError::Ply { .. }), "{e:?}");
    let mut bad = ply_header("ascii", 3, 1, "float", "uint");
    bad.push_str("0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1 5\n");
    let e = read_scan(&write(d.path(), "idx.ply", bad.as_bytes())).unwrap_err();
    assert!(e.to_string().contains("face 0: vertex index 5 out of range"), "{e}");
}

#[test]
fn huge_coordinates_are_out_of_range() {
    let d = tempfile::tempdir().unwrap();
    let mut a = ply_header("ascii", 3, 1, "double", "uint");
    a.push_str("0 0 0 1\n1e300 0 0 1\n0 1 0 1\n3 0 1 2\n");
    let e = read_scan(&write(d.path(), "big.ply", a.as_bytes())).unwrap_err();
    assert!(matches!(e, ScanError::OutOfRange { .. }), "{e:?}");
}

#[test]
fn unknown_extension_and_missing_file() {
    assert!(matches!(read_scan(Path::new("x.step")), Err(ScanError::UnknownFormat { .. })));
    let e = read_scan(Path::new("does/not/exist.stl")).unwrap_err();
    assert!(matches!(e, ScanError::Io { .. }));
    assert!(e.to_string().starts_with("does/not/exist.stl"));
}

mod mutated_input_never_panics {
    use super::*;
    use proptest::prelude::*;
    use twinmorph_geom::scan::read_scan_bytes;

    fn seeds() -> Vec<(ScanFormat, Vec<u8>)> {
        let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf -1 -2 -3\n".to_vec();
        let mut ply = ply_header("ascii", 5, 2, "float", "uint").into_bytes();
        for p in PV {
            ply.extend(format!("{} {} {} 9\n", p[0], p[1], p[2]).bytes());
        }
        ply.extend(b"4 0 1 2 3\n3 1 4 2\n");
        vec![
            (ScanFormat::Stl, binary_stl(b"solid x", &square())),
            (ScanFormat::Stl, ascii_stl(&square()).into_bytes()),
            (ScanFormat::Ply, binary_ply(false)),
            (ScanFormat::Ply, binary_ply(true)),
            (ScanFormat::Ply, ply),
            (ScanFormat::Obj, obj),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(600))]
        #[test]
        fn any_mutation_gives_ok_or_typed_error(
            which in 0usize..6,
            edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..4), 1..8),
            cut in any::<prop::sample::Index>(),
            do_cut in any::<bool>(),
        ) {
            let (fmt, mut b) = seeds().swap_remove(which);
            for (at, byte, kind) in edits {
                if b.is_empty() { break; }
                let i = at.index(b.len());
                match kind {
                    0 => b[i] = byte,
                    1 => { b.insert(i, byte); }
                    2 => { b.remove(i); }
                    // digits and separators hit the number parsers and index checks
                    _ => b[i] = b"0123456789-+.e \n/"[byte as usize % 17],
                }
            }
            if do_cut && !b.is_empty() {
                b.truncate(cut.index(b.len()));
            }
            let name = Path::new("fuzz.scan");
            match read_scan_bytes(name, &b, fmt, &ReadOptions::default()) {
                Ok(s) => {
                    prop_assert!(!s.mesh.faces.is_empty());
                    prop_assert!(s.mesh.vertices.iter().flatten().all(|c| c.is_finite()));
                }
                Err(e) => prop_assert!(e.to_string().starts_with("fuzz.scan"), "{}", e),
            }
        }
    }
}

#[test]
fn ply_counts_that_cannot_fit_the_body_are_refused_before_allocating() {
    // From the fuzzer: a face count of 2.6e17 made the parser reserve gigabytes.
    let d = tempfile::tempdir().unwrap();
    for format in ["binary_little_endian", "ascii"] {
        let mut b =
            ply_header(format, 3, 1, "double", "uint").replacen("element face 1", "element face 261208778387488767", 1).into_bytes();
        b.extend_from_slice(&[0u8; 100]);
        let e = read_scan(&write(d.path(), "lying.ply", &b)).unwrap_err();
        assert!(matches!(e, ScanError::Ply { .. }), "{e:?}");
        assert!(e.to_string().contains("`element face 261208778387488767` need at least"), "{e}");
    }
}
