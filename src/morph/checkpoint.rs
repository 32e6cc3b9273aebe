//! Checkpoints of a morph: after each finished iteration, its exact f64 coordinates (binary,
//! little endian), the best iteration's, the last BC distances, and the records so far;
//! `--resume` continues from the last one. The inputs' hash is stored so that a resume with changed inputs is refused.

use crate::atomic::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use twinmorph_morph::report::IterationRecord;
use twinmorph_morph::step::{Best, MorphState, Suspects};

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot write checkpoint {path}: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("checkpoint {path} is unreadable: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("refusing to resume: the inputs changed since the checkpoint in {dir} (model, scan, parameters or solver differ); use a new output directory or drop --resume")]
    InputsChanged { dir: PathBuf },
}

/// A saved [`MorphState`] and the hash of the inputs it was made from.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    pub input_hash: String,
    pub state: MorphState,
}

#[derive(Serialize, Deserialize)]
struct State {
    input_hash: String,
    iteration: usize,
    nodes: usize,
    coords_file: String,
    best_file: String,
    active: Vec<bool>,
    best_iteration: usize,
    best_rms: f64,
    records: Vec<IterationRecord>,
    #[serde(default)]
    suspect_perimeters: bool,
    #[serde(default)]
    suspect_far_normals: bool,
    #[serde(default)]
    suspect_removed_rows: bool,
    /// [`MorphState::previous`], two f64 per node; none before the first iteration.
    #[serde(default)]
    previous_file: Option<String>,
    /// [`MorphState::anchor`]; none before the two-sided fit began.
    #[serde(default)]
    anchor_file: Option<String>,
}

fn to_bytes<const K: usize>(c: &[[f64; K]]) -> Vec<u8> {
    c.iter().flat_map(|p| p.iter().flat_map(|x| x.to_le_bytes())).collect()
}

fn from_bytes<const K: usize>(b: &[u8], n: usize, path: &Path) -> Result<Vec<[f64; K]>, CheckpointError> {
    if b.len() != n * 8 * K {
        return Err(CheckpointError::Corrupt {
            path: path.into(),
            message: format!("{} bytes, expected {} for {n} nodes", b.len(), n * 8 * K),
        });
    }
    Ok(b.chunks_exact(8 * K)
        .map(|c| std::array::from_fn(|k| f64::from_le_bytes(c[k * 8..k * 8 + 8].try_into().unwrap_or([0; 8]))))
        .collect())
}

impl Checkpoint {
    /// Write the coordinate files first, then the state that names them (atomically), then
    /// remove older coordinate files: a crash at any point leaves a consistent checkpoint.
    pub fn save(dir: &Path, input_hash: &str, state: &MorphState) -> Result<(), CheckpointError> {
        let werr = |path: &Path| {
            let path = path.to_path_buf();
            move |source| CheckpointError::Write { path, source }
        };
        std::fs::create_dir_all(dir).map_err(werr(dir))?;
        let it = state.records.len();
        let coords_file = format!("coords_{it:03}.bin");
        let best_file = format!("best_{it:03}.bin");
        write_atomic(&dir.join(&coords_file), &to_bytes(&state.coords)).map_err(werr(&dir.join(&coords_file)))?;
        write_atomic(&dir.join(&best_file), &to_bytes(&state.best.coords)).map_err(werr(&dir.join(&best_file)))?;
        let previous_file = (!state.previous.is_empty()).then(|| format!("previous_{it:03}.bin"));
        if let Some(name) = &previous_file {
            write_atomic(&dir.join(name), &to_bytes(&state.previous)).map_err(werr(&dir.join(name)))?;
        }
        let anchor_file = (!state.anchor.is_empty()).then(|| format!("anchor_{it:03}.bin"));
        if let Some(name) = &anchor_file {
            write_atomic(&dir.join(name), &to_bytes(&state.anchor)).map_err(werr(&dir.join(name)))?;
        }
        let saved = State {
            input_hash: input_hash.to_string(),
            iteration: it,
            nodes: state.coords.len(),
            coords_file: coords_file.clone(),
            best_file: best_file.clone(),
            active: state.active.clone(),
            best_iteration: state.best.iteration,
            best_rms: state.best.rms,
            records: state.records.clone(),
            suspect_perimeters: state.suspects.perimeters,
            suspect_far_normals: state.suspects.far_normals,
            suspect_removed_rows: state.suspects.removed_rows,
            previous_file: previous_file.clone(),
            anchor_file: anchor_file.clone(),
        };
        let json = serde_json::to_vec_pretty(&saved)
            .map_err(|e| CheckpointError::Write { path: dir.join("state.json"), source: std::io::Error::other(e) })?;
        write_atomic(&dir.join("state.json"), &json).map_err(werr(&dir.join("state.json")))?;
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                let kept = [Some(&coords_file), Some(&best_file), previous_file.as_ref(), anchor_file.as_ref()];
                if name.ends_with(".bin") && !kept.contains(&Some(&name)) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        Ok(())
    }

    /// The checkpoint in `dir`, `None` when there is none; refuses one made from other inputs.
    pub fn load(dir: &Path, input_hash: &str, nodes: usize) -> Result<Option<Checkpoint>, CheckpointError> {
        let state_path = dir.join("state.json");
        let text = match std::fs::read(&state_path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(CheckpointError::Corrupt { path: state_path, message: e.to_string() }),
        };
        Checkpoint::decode(&text, input_hash, nodes, dir, |name| std::fs::read(dir.join(name)).map_err(|e| e.to_string())).map(Some)
    }

    /// The pure core of [`Checkpoint::load`]: `state.json`'s bytes, and the `.bin` files it
    /// names by `read`; `dir` only labels errors.
    pub fn decode(
        state_json: &[u8],
        input_hash: &str,
        nodes: usize,
        dir: &Path,
        read: impl Fn(&str) -> Result<Vec<u8>, String>,
    ) -> Result<Checkpoint, CheckpointError> {
        let state_path = dir.join("state.json");
        let state: State = serde_json::from_slice(state_json)
            .map_err(|e| CheckpointError::Corrupt { path: state_path.clone(), message: e.to_string() })?;
        if state.input_hash != input_hash || state.nodes != nodes {
            return Err(CheckpointError::InputsChanged { dir: dir.into() });
        }
        fn array<const K: usize>(
            name: &str,
            nodes: usize,
            dir: &Path,
            read: &impl Fn(&str) -> Result<Vec<u8>, String>,
        ) -> Result<Vec<[f64; K]>, CheckpointError> {
            let p = dir.join(name);
            let b = read(name).map_err(|message| CheckpointError::Corrupt { path: p.clone(), message })?;
            from_bytes(&b, nodes, &p)
        }
        let coords = |name: &str| array::<3>(name, nodes, dir, &read);
        let best = Best { iteration: state.best_iteration, rms: state.best_rms, coords: coords(&state.best_file)? };
        let suspects = Suspects {
            perimeters: state.suspect_perimeters,
            far_normals: state.suspect_far_normals,
            removed_rows: state.suspect_removed_rows,
        };
        let previous = match &state.previous_file {
            Some(name) => array::<2>(name, nodes, dir, &read)?,
            None => Vec::new(),
        };
        let anchor = match &state.anchor_file {
            Some(name) => coords(name)?,
            None => Vec::new(),
        };
        let morph = MorphState {
            coords: coords(&state.coords_file)?,
            records: state.records,
            active: state.active,
            best,
            suspects,
            previous,
            anchor,
        };
        Ok(Checkpoint { input_hash: state.input_hash, state: morph })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_bit_exact_and_refuses_other_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let c = vec![[0.1, -2.0 / 3.0, 1e-300], [f64::MAX, 5.0, -0.0]];
        let state = MorphState {
            coords: c.clone(),
            records: vec![],
            active: vec![true],
            best: Best { iteration: 0, rms: 1.5, coords: c.clone() },
            suspects: Suspects::default(),
            previous: vec![[0.25, -1.0 / 3.0], [0.0, f64::MIN_POSITIVE]],
            anchor: vec![[1.0 / 7.0, 2.0, -3.5], [0.0, -0.0, 1e-12]],
        };
        Checkpoint::save(dir.path(), "abc", &state).unwrap();
        let back = Checkpoint::load(dir.path(), "abc", 2).unwrap().unwrap();
        let bits = |v: &[[f64; 3]]| v.iter().flat_map(|p| p.map(f64::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&back.state.coords), bits(&c));
        assert_eq!(back.state.previous, state.previous);
        assert_eq!(bits(&back.state.anchor), bits(&state.anchor));
        assert!(matches!(Checkpoint::load(dir.path(), "xyz", 2), Err(CheckpointError::InputsChanged { .. })));
        assert!(Checkpoint::load(&dir.path().join("none"), "abc", 2).unwrap().is_none());
    }
}
