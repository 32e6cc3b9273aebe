//! Helpers the binary-level tests share: the binary, the bundled sample, the ccx check.
// Each test binary uses only some of these.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_twinmorph"))
}

/// A file of the bundled bead panel sample.
pub fn sample(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("decks/bead_panel").join(name)
}

/// Whether `ccx` runs; without it a test skips loudly, and under `CI=true` it fails.
pub fn ccx_available() -> bool {
    let found = Command::new("ccx").arg("-v").output().is_ok();
    if !found {
        assert!(std::env::var("CI").is_err(), "CI=true but ccx is not installed");
        eprintln!("\n*** SKIPPED: ccx (CalculiX) is not installed; run scripts/setup-test-deps ***\n");
    }
    found
}
