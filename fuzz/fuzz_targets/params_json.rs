//! Fuzz target: a parameter file parses and validates, or says why not; valid parameters
//! survive a JSON round trip unchanged.
#![no_main]
use libfuzzer_sys::fuzz_target;
use twinmorph::morph::MorphParams;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(p) = MorphParams::parse_json(text) else { return };
    if p.validate().is_ok() {
        let again = serde_json::to_string(&p).expect("valid parameters serialise");
        assert_eq!(MorphParams::parse_json(&again).expect("reparse"), p);
    }
});
