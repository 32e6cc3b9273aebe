//! The platform around the morph, end to end through the binary: solver choice, batches on
//! a real SLURM, the container image with podman, and report.html in headless Chromium.
//! One test binary (each binary links every dependency again: tens of MB of target/ apiece).

#[path = "../common/mod.rs"]
mod common;

mod batch;
mod container_image;
mod report_html;
mod solver_choice;

/// Held by the tests that drive a service or a solver for minutes (SLURM, podman, Chromium),
/// so that they do not compete with each other for the cores in one run.
pub static HEAVY: std::sync::Mutex<()> = std::sync::Mutex::new(());

pub fn heavy() -> std::sync::MutexGuard<'static, ()> {
    HEAVY.lock().unwrap_or_else(|e| e.into_inner())
}
