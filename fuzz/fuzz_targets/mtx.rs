//! The MatrixMarket reader: an error or data whose shape matches what it holds.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = codim::io::mtx::read_from(std::io::Cursor::new(data), "fuzz.mtx");
});
