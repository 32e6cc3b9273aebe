//! The morph's files: `iterations/NN.vtu` + `morph.pvd` (ParaView series), `report.json` and
//! the morphed deck. Everything is written atomically (temp file in the same directory,
//! fsync, rename) so a crash never leaves a half-written output.

use crate::atomic::write_atomic;
use crate::morph::IterationView;
use std::path::{Path, PathBuf};
use twinmorph_geom::vtu::{write_pvd, write_vtu, DataArray, Values};

/// Writes one VTU per iteration and keeps `morph.pvd` listing them (iteration 0 = nominal).
pub struct IterationWriter {
    dir: PathBuf,
    faces: Vec<Vec<u32>>,
    entries: Vec<(f64, String)>,
    /// Each iteration's signed node-to-scan distance seen by this run, for report.html.
    signed: std::collections::BTreeMap<usize, Vec<f64>>,
}

impl IterationWriter {
    pub fn new(out_dir: &Path, faces: Vec<Vec<u32>>) -> IterationWriter {
        IterationWriter { dir: out_dir.to_path_buf(), faces, entries: Vec::new(), signed: Default::default() }
    }

    /// The signed distances of `iteration`, if this run computed them (not one resumed past).
    pub fn signed(&self, iteration: usize) -> Option<&[f64]> {
        self.signed.get(&iteration).map(Vec::as_slice)
    }

    pub fn faces(&self) -> &[Vec<u32>] {
        &self.faces
    }

    /// Iterations already written by an earlier run (resume): they stay in the series.
    pub fn adopt_existing(&mut self, iterations: usize) {
        for it in 0..=iterations {
            let name = format!("iterations/{it:02}.vtu");
            if self.dir.join(&name).exists() {
                self.entries.push((it as f64, name));
            }
        }
    }

    pub fn write(&mut self, v: &IterationView<'_>) -> std::io::Result<()> {
        let iter_dir = self.dir.join("iterations");
        std::fs::create_dir_all(&iter_dir).map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", iter_dir.display())))?;
        let roles: Vec<u8> = v.roles.iter().map(|r| r.code()).collect();
        let covered: Vec<u8> = v.signed_distance.iter().map(|d| u8::from(d.is_finite())).collect();
        let normals: Vec<f64> = v.normals.iter().flatten().copied().collect();
        let quality = crate::morph::quality::table4_failures(v.coords, &self.faces);
        let mut flags = vec![0u8; self.faces.len()];
        for i in quality {
            flags[i as usize] = 1;
        }
        let point_data = [
            DataArray { name: "signed_distance", components: 1, values: Values::F64(v.signed_distance) },
            DataArray { name: "normal", components: 3, values: Values::F64(&normals) },
            DataArray { name: "covered", components: 1, values: Values::U8(&covered) },
            DataArray { name: "bc_role", components: 1, values: Values::U8(&roles) },
            DataArray { name: "prescribed_normal_value", components: 1, values: Values::F64(v.values) },
        ];
        let cell_data = [DataArray { name: "table4_failure", components: 1, values: Values::U8(&flags) }];
        let mut bytes = Vec::new();
        write_vtu(&mut bytes, v.coords, &self.faces, &point_data, &cell_data)?;
        let name = format!("iterations/{:02}.vtu", v.iteration);
        write_atomic_named(&self.dir.join(&name), &bytes)?;
        self.signed.insert(v.iteration, v.signed_distance.to_vec());
        self.entries.retain(|e| e.1 != name);
        self.entries.push((v.iteration as f64, name));
        let mut pvd = Vec::new();
        let refs: Vec<(f64, &str)> = self.entries.iter().map(|(t, n)| (*t, n.as_str())).collect();
        write_pvd(&mut pvd, &refs)?;
        write_atomic_named(&self.dir.join("morph.pvd"), &pvd)
    }
}

/// [`write_atomic`] with the file's path in the error (the caller only knows the directory).
fn write_atomic_named(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic(path, bytes).map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

/// Write the morphed deck files (root at `root_out`, includes beside it as in the input).
pub fn write_deck_files(files: &[(PathBuf, Vec<u8>)]) -> std::io::Result<()> {
    for (path, bytes) in files {
        if let Some(parent) = path.parent() {
            if !parent.as_os_str().is_empty() {
                std::fs::create_dir_all(parent)?;
            }
        }
        write_atomic(path, bytes)?;
    }
    Ok(())
}
