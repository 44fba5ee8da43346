//! The scene parser (TOML, then validation with line and column): any text is a scene or a
//! `SceneError`, never a panic; invalid UTF-8 is tried lossily.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = codim::scene::parse(&text, "fuzz.toml") {
        // The message is built (it looks up the field's line and column): it must not panic.
        let _ = e.to_string();
    }
});
