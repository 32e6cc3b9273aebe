//! The paper's library as an oracle: closest-point distances (`trimesh.proximity.closest_point`)
//! and vertex normals (`Trimesh.vertex_normals`, corner-angle weighted) on the same generated
//! mesh. Skips loudly without the Python venv unless `CI=true`.

use std::path::{Path, PathBuf};
use std::process::Command;
use twinmorph_geom::{BvhIndex, ClosestPoint, QueryOptions, QueryOrder, TriMesh, V3};

fn python() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = Command::new(root.join("scripts/python-venv")).output();
    match out {
        Ok(o) if o.status.success() => Some(PathBuf::from(String::from_utf8_lossy(&o.stdout).trim())),
        other => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("CI=true but the Python venv is unavailable: {other:?}");
            }
            eprintln!("\n*** SKIPPING trimesh_oracle: scripts/python-venv failed ({other:?}); set CI=true to make this an error ***\n");
            None
        }
    }
}

/// Jittered wavy height field with random diagonals (≈ 4.7k triangles).
fn mesh() -> TriMesh {
    let (nx, ny) = (60usize, 40usize);
    let mut s = 0x2545f4914f6cdd1du64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut v = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (i as f64 + (rnd() - 0.5) * 0.4, j as f64 + (rnd() - 0.5) * 0.4);
            v.push([x, y, 4.0 * (x / 9.0).sin() * (y / 7.0).cos() + 0.5 * ((x + y) / 3.0).sin()]);
        }
    }
    let mut f = Vec::new();
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if rnd() < 0.5 {
                f.extend([[a, b, c], [a, c, d]]);
            } else {
                f.extend([[a, b, d], [b, c, d]]);
            }
        }
    }
    TriMesh::new(v, f).unwrap()
}

fn write_f64(p: &Path, v: impl IntoIterator<Item = f64>) {
    std::fs::write(p, v.into_iter().flat_map(f64::to_le_bytes).collect::<Vec<u8>>()).unwrap();
}

fn read_f64(p: &Path) -> Vec<f64> {
    std::fs::read(p).unwrap().chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}

const SCRIPT: &str = r#"
import sys, numpy as np, trimesh
d = sys.argv[1]
v = np.fromfile(f"{d}/v.bin", dtype="<f8").reshape(-1, 3)
f = np.fromfile(f"{d}/f.bin", dtype="<f8").reshape(-1, 3).astype(np.int64)
q = np.fromfile(f"{d}/q.bin", dtype="<f8").reshape(-1, 3)
m = trimesh.Trimesh(v, f, process=False)
_, dist, tri = trimesh.proximity.closest_point(m, q)
dist.astype("<f8").tofile(f"{d}/dist.bin")
np.asarray(m.vertex_normals, dtype="<f8").tofile(f"{d}/vn.bin")
"#;

#[test]
fn distances_and_vertex_normals_match_trimesh() {
    let Some(py) = python() else { return };
    let m = mesh();
    // queries: random points ±3 mm around the surface (and a rim outside), every 7th vertex,
    // midpoints of edges
    let mut q: Vec<V3> = Vec::new();
    let mut s = 7u64;
    let mut rnd = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..3000 {
        q.push([-2.0 + rnd() * 64.0, -2.0 + rnd() * 44.0, (rnd() - 0.5) * 14.0]);
    }
    q.extend(m.vertices.iter().step_by(7));
    for t in m.faces.iter().step_by(11) {
        let (a, b) = (m.vertices[t[0] as usize], m.vertices[t[1] as usize]);
        q.push([(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0]);
    }
    let d = tempfile::tempdir().unwrap();
    write_f64(&d.path().join("v.bin"), m.vertices.iter().flatten().copied());
    write_f64(&d.path().join("f.bin"), m.faces.iter().flatten().map(|&i| i as f64));
    write_f64(&d.path().join("q.bin"), q.iter().flatten().copied());
    let out = Command::new(&py).arg("-c").arg(SCRIPT).arg(d.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let theirs = read_f64(&d.path().join("dist.bin"));
    let index = BvhIndex::build(&m);
    let hits = index.closest_batch(&q, &QueryOrder::morton(&q), &QueryOptions::default(), None, true);
    let worst = hits.iter().zip(&theirs).map(|(h, t)| (h.unwrap().distance - t).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-7, "max |Δd| = {worst:e} mm");

    let vn = read_f64(&d.path().join("vn.bin"));
    let ours = m.vertex_normals();
    let mut worst_deg = 0.0f64;
    for (i, n) in ours.iter().enumerate() {
        let t = [vn[3 * i], vn[3 * i + 1], vn[3 * i + 2]];
        worst_deg = worst_deg.max(twinmorph_geom::vec::angle(*n, t).to_degrees());
    }
    assert!(worst_deg <= 1e-6, "max normal angle vs trimesh {worst_deg:e}°");
    eprintln!("trimesh_oracle: {} queries, max |Δd| {worst:.2e} mm, max normal angle {worst_deg:.2e}°", q.len());
}
