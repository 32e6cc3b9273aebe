//! Fuzz target: any bytes either fail to parse with a typed error or parse and write back
//! byte for byte; the typed and flat views never panic, and neither does a coordinate edit.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use twinmorph_deck::{Deck, Dialect, LoadedDeck, ParseOptions};

fuzz_target!(|data: &[u8]| {
    for dialect in [Dialect::Calculix, Dialect::Abaqus] {
        let opts = ParseOptions { dialect, ..Default::default() };
        let Ok(deck) = Deck::parse_bytes(Path::new("fuzz.inp"), data, &opts) else { continue };
        assert_eq!(deck.files[0].to_bytes(), data, "round trip differs");
        if let Ok(mut loaded) = LoadedDeck::from_deck(deck) {
            let moved: Vec<(i64, [f64; 3])> = loaded.flat.nodes.iter().map(|n| (n.id, [n.xyz[0] + 0.5, n.xyz[1], -n.xyz[2]])).collect();
            let _ = loaded.set_coordinates(&moved);
            let _ = loaded.flat_model_deck();
        }
    }
});
