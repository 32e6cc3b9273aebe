//! Fuzz target: the Abaqus ASCII `.fil` and `.dat` readers give records or a typed error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(records) = twinmorph_abaqus::fil::parse_fil(text) {
        let _ = twinmorph_abaqus::fil::nodal_by_increment(&records, 101);
    }
    let _ = twinmorph_abaqus::displacements_from_fil(&[1, 2, 3], text);
    let _ = twinmorph_abaqus::displacements_from_dat(&[1, 2, 3], text);
});
