//! Fuzz target: a checkpoint's `state.json` and coordinate file decode or give a typed
//! error. The input is the state text, a 0xFF byte, then the coordinate bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use twinmorph::morph::checkpoint::Checkpoint;

fuzz_target!(|data: &[u8]| {
    let (state, coords) = match data.iter().position(|&b| b == 0xFF) {
        Some(k) => (&data[..k], data[k + 1..].to_vec()),
        None => (data, Vec::new()),
    };
    let hash = serde_json::from_slice::<serde_json::Value>(state)
        .ok()
        .and_then(|v| Some((v.get("input_hash")?.as_str()?.to_string(), v.get("nodes")?.as_u64()? as usize)));
    let (hash, nodes) = hash.unwrap_or_default();
    if nodes > 1 << 20 {
        return;
    }
    let _ = Checkpoint::decode(state, &hash, nodes, Path::new("fuzz"), |_| Ok(coords.clone()));
});
