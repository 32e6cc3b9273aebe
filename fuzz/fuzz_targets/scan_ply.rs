//! Fuzz target: any bytes read as an PLY scan give a scan or a typed error, never a panic or
//! an allocation beyond what the bytes can hold.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use twinmorph_geom::{read_scan_bytes, ReadOptions, ScanFormat};

fuzz_target!(|data: &[u8]| {
    let _ = read_scan_bytes(Path::new("fuzz.ply"), data, ScanFormat::Ply, &ReadOptions::default());
});
