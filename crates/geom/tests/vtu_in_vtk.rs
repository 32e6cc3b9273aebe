//! The hand-written VTU read back by VTK's `vtkXMLUnstructuredGridReader` (what ParaView uses).
//! VTK is not in the project venv: set `TWINMORPH_VTK_PYTHON` to a Python with `vtk` installed
//! to run this; otherwise it skips with a message.

use std::process::Command;
use twinmorph_geom::vtu::{write_vtu_file, DataArray, Values};

const SCRIPT: &str = r#"
import sys, vtk
from vtk.util.numpy_support import vtk_to_numpy as v2n
r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(sys.argv[1]); r.Update()
g = r.GetOutput()
assert r.GetErrorCode() == 0
print(g.GetNumberOfPoints(), g.GetNumberOfCells(), *[g.GetCellType(i) for i in range(g.GetNumberOfCells())])
print(*v2n(g.GetPointData().GetArray("d")).tolist())
print(*v2n(g.GetPointData().GetArray("n")).ravel().tolist())
print(*v2n(g.GetCellData().GetArray("flags")).tolist())
print(*v2n(g.GetPoints().GetData()).ravel().tolist())
c = g.GetCell(1); print(*[c.GetPointId(k) for k in range(c.GetNumberOfPoints())])
"#;

#[test]
fn vtk_reads_mixed_tri_quad_file() {
    let Ok(py) = std::env::var("TWINMORPH_VTK_PYTHON") else {
        eprintln!("\n*** SKIPPING vtu_in_vtk: set TWINMORPH_VTK_PYTHON to a python with `vtk` to run it ***\n");
        return;
    };
    let pts = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.5, 0.25]];
    let cells: Vec<Vec<u32>> = vec![vec![0, 1, 2, 3], vec![1, 4, 2]];
    let d = [0.5, -1.5, 2.25, 0.0, 1e-9];
    let n: Vec<f64> = (0..15).map(|i| i as f64 * 0.5).collect();
    let flags = [3u8, 0];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mixed.vtu");
    write_vtu_file(
        &path,
        &pts,
        &cells,
        &[DataArray { name: "d", components: 1, values: Values::F64(&d) }, DataArray { name: "n", components: 3, values: Values::F64(&n) }],
        &[DataArray { name: "flags", components: 1, values: Values::U8(&flags) }],
    )
    .unwrap();
    let out = Command::new(py).arg("-c").arg(SCRIPT).arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<Vec<f64>> = text.lines().map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(lines[0], vec![5.0, 2.0, 9.0, 5.0]);
    assert_eq!(lines[1], d.to_vec());
    assert_eq!(lines[2], n);
    assert_eq!(lines[3], vec![3.0, 0.0]);
    assert_eq!(lines[4], pts.iter().flatten().copied().collect::<Vec<f64>>());
    assert_eq!(lines[5], vec![1.0, 4.0, 2.0]);
}
