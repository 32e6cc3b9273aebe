//! Following `*INCLUDE, INPUT=…` safely: resolution relative to the including file's
//! directory (as Abaqus does), root confinement, file-type checks, cycles and depth.
//!
//! Abaqus resolves a relative `INPUT=` against the directory of the file that contains the
//! `*INCLUDE`. ccx 2.20 resolves it against the **process working directory** (also for
//! nested includes) and strips blanks from the name; the solver adapters therefore run ccx
//! in the job directory with a flat deck (see `Deck::flat_model_deck`), so the difference
//! never matters to them.

use crate::error::{DeckError, ErrorKind, Location};
use std::fs;
use std::path::{Path, PathBuf};

/// Why a path cannot be read as a deck file, or `Ok` with its canonical path.
pub fn check_regular_file(spec: &str, path: &Path) -> Result<PathBuf, ErrorKind> {
    let meta = match fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(ErrorKind::IncludeMissing { spec: spec.to_string(), resolved: path.to_path_buf() })
        }
        Err(e) => return Err(ErrorKind::Io(format!("{}: {e}", path.display()))),
    };
    let ft = meta.file_type();
    if !ft.is_file() {
        return Err(ErrorKind::IncludeNotAFile { spec: spec.to_string(), resolved: path.to_path_buf(), what: describe(&ft) });
    }
    fs::canonicalize(path).map_err(|e| ErrorKind::Io(format!("{}: {e}", path.display())))
}

#[cfg(unix)]
fn describe(ft: &fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_dir() {
        "directory"
    } else if ft.is_fifo() {
        "FIFO"
    } else if ft.is_char_device() {
        "character device"
    } else if ft.is_block_device() {
        "block device"
    } else if ft.is_socket() {
        "socket"
    } else {
        "special file"
    }
}

#[cfg(not(unix))]
fn describe(ft: &fs::FileType) -> &'static str {
    if ft.is_dir() {
        "directory"
    } else {
        "special file"
    }
}

/// Where an include points, checked: (path as named for messages, canonical path).
pub struct Resolved {
    pub named: PathBuf,
    pub canonical: PathBuf,
}

/// Resolve `spec` from an `*INCLUDE` at `site` in the file `including` (as named), with the
/// model root directory `root` (canonical).
pub fn resolve(spec: &str, including: &Path, root: &Path, allow_outside: bool, site: &Location) -> Result<Resolved, DeckError> {
    let dir = including.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let canonical_dir = fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    resolve_in(spec, including, &canonical_dir, root, allow_outside, site)
}

/// [`resolve`] with the canonical directory of the including file given. Without
/// `allow_outside`, confinement is decided before anything about the target is looked up:
/// first lexically (`..` folded without touching the file system), then through the real
/// location of the deepest existing ancestor (symlinks), so that a path outside the root
/// gets the same answer whether it exists or not.
pub fn resolve_in(
    spec: &str,
    including: &Path,
    including_dir: &Path,
    root: &Path,
    allow_outside: bool,
    site: &Location,
) -> Result<Resolved, DeckError> {
    let err = |k| DeckError::at(site.clone(), k);
    let p = Path::new(spec);
    if p.is_absolute() && !allow_outside {
        return Err(err(ErrorKind::IncludeAbsolute { spec: spec.to_string() }));
    }
    let dir = including.parent().unwrap_or(Path::new(""));
    let named = if p.is_absolute() { p.to_path_buf() } else { dir.join(p) };
    let target = including_dir.join(p);
    if allow_outside {
        let canonical = check_regular_file(spec, &target).map_err(err)?;
        return Ok(Resolved { named, canonical });
    }
    let lexical = normalize(&target);
    let outside = || err(ErrorKind::IncludeOutsideRoot { spec: spec.to_string(), resolved: lexical.clone(), root: root.to_path_buf() });
    if !lexical.starts_with(root) || !real_location_inside(&target, root) {
        return Err(outside());
    }
    let canonical = check_regular_file(spec, &target).map_err(err)?;
    if !canonical.starts_with(root) {
        return Err(outside());
    }
    Ok(Resolved { named, canonical })
}

/// `path` with `.` dropped and `..` folded into its parent, lexically (`/..` stays `/`).
pub fn normalize(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if matches!(out.components().next_back(), Some(Component::Normal(_))) {
                    out.pop();
                } else if !out.has_root() {
                    out.push("..");
                }
            }
            c => out.push(c.as_os_str()),
        }
    }
    out
}

/// Whether the deepest ancestor of `path` (itself included) that exists lies inside `root`
/// once symlinks are resolved; a dangling symlink counts where it points.
fn real_location_inside(path: &Path, root: &Path) -> bool {
    real_inside(path, root, 0)
}

fn real_inside(path: &Path, root: &Path, hops: usize) -> bool {
    for a in path.ancestors() {
        if let Ok(real) = fs::canonicalize(a) {
            return real.starts_with(root);
        }
        if let Ok(target) = fs::read_link(a) {
            let Some(dir) = a.parent().and_then(|d| fs::canonicalize(d).ok()) else { return false };
            let t = dir.join(target);
            return hops < 40 && normalize(&t).starts_with(root) && real_inside(&t, root, hops + 1);
        }
    }
    false
}

/// Read a checked regular file.
pub fn read(path: &Path) -> Result<Vec<u8>, ErrorKind> {
    fs::read(path).map_err(|e| ErrorKind::Io(format!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_folds_dots_without_the_file_system() {
        assert_eq!(normalize(Path::new("/m/a/./b/../c.inp")), Path::new("/m/a/c.inp"));
        assert_eq!(normalize(Path::new("/m/../../../etc/passwd")), Path::new("/etc/passwd"));
        assert_eq!(normalize(Path::new("a/../../b")), Path::new("../b"));
    }
}
