//! The PLY reader (ASCII, binary little- and big-endian): an error or a point cloud whose
//! columns all have one value per point.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(cloud) = codim::io::ply::read_bytes(data, "fuzz.ply") {
        let n = cloud.positions.len();
        assert!(cloud.scalars.iter().all(|(_, v)| v.len() == n));
    }
});
