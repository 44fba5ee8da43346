//! The checkpoint decoder. Random bytes rarely pass its checksum and scene fingerprint, so
//! the input is also decoded with its FNV-1a checksum appended and its own fingerprint field
//! accepted: the fuzzer then reaches the particle, emitter and transfer-state sections.
#![no_main]
use codim::sim::checkpoint::{decode, fnv1a};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = decode(data, 0);
    let mut b = data.to_vec();
    let h = fnv1a(&b);
    b.extend_from_slice(&h.to_le_bytes());
    let fingerprint = b
        .get(12..20)
        .and_then(|s| s.try_into().ok())
        .map_or(0, u64::from_le_bytes);
    if let Ok(state) = decode(&b, fingerprint) {
        assert!(state.particles.len() <= data.len());
    }
});
