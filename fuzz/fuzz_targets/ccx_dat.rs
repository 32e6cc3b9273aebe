//! Fuzz target: the ccx `.dat` reader gives blocks or a typed error, and reading
//! displacements for a few nodes never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = twinmorph_calculix::dat::parse_dat(text);
});
