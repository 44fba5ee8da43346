//! The four readers of outside bytes (scene TOML, PLY, MatrixMarket, checkpoints) meet hostile
//! input: random bytes, random tails after a valid header, and headers that claim more than
//! the file holds. Each must return an error (or a value), never panic, hang or allocate what
//! a header merely claims.

use codim::io::{mtx, ply};
use codim::sim::checkpoint;
use proptest::prelude::*;
use std::io::Cursor;

const PLY_HEAD: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float mass\nend_header\n";
const MTX_HEAD: &str = "%%MatrixMarket matrix coordinate real general\n3 3 4\n";
const SCENE_HEAD: &str =
    "name = \"x\"\n[domain]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\ncell_size = 0.1\n";

fn all_readers(bytes: &[u8]) {
    let _ = ply::read_bytes(bytes, "fuzz.ply");
    let _ = mtx::read_from(Cursor::new(bytes), "fuzz.mtx");
    let _ = checkpoint::decode(bytes, 0);
    let _ = codim::scene::parse(&String::from_utf8_lossy(bytes), "fuzz.toml");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn random_bytes_are_errors_not_panics(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        all_readers(&bytes);
    }

    #[test]
    fn random_tails_after_valid_headers_are_errors_not_panics(
        tail in proptest::collection::vec(any::<u8>(), 0..256),
        text in "[ 0-9.eE+\\-\\n%a-z=\\[\\],\"]{0,200}",
    ) {
        for head in [PLY_HEAD, MTX_HEAD, SCENE_HEAD] {
            let mut b = head.as_bytes().to_vec();
            b.extend_from_slice(&tail);
            all_readers(&b);
            let mut b = head.as_bytes().to_vec();
            b.extend_from_slice(text.as_bytes());
            all_readers(&b);
        }
    }
}

/// Headers claiming 10¹² points, entries or values, or sizes whose product overflows, are
/// errors that name the problem, found without allocating for the claim.
#[test]
fn headers_that_claim_too_much_are_errors() {
    let ply = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0";
    let e = ply::read_bytes(ply.as_bytes(), "big.ply").expect_err("truncated");
    assert!(e.to_string().contains("truncated"), "{e}");
    let ply = ply
        .replace("binary_little_endian", "ascii")
        .replace("\0\0\0\0", "1 2 3\n");
    let e = ply::read_bytes(ply.as_bytes(), "big.ply").expect_err("truncated");
    assert!(e.to_string().contains("truncated"), "{e}");
    let m = "%%MatrixMarket matrix coordinate real general\n3 3 1000000000000\n1 1 1.0\n";
    let e = mtx::read_from(Cursor::new(m), "big.mtx").expect_err("truncated");
    assert!(e.to_string().contains("truncated"), "{e}");
    let m = "%%MatrixMarket matrix coordinate real symmetric\n3 3 18446744073709551615\n1 1 1.0\n";
    assert!(mtx::read_from(Cursor::new(m), "big.mtx").is_err());
    let m = "%%MatrixMarket matrix coordinate real general\n1000000000000 3 1\n1 1 1.0\n";
    let e = mtx::read_from(Cursor::new(m), "big.mtx").expect_err("too many rows");
    assert!(e.to_string().contains("beyond"), "{e}");
    let m = "%%MatrixMarket matrix array real general\n4294967296 4294967296\n1.0\n";
    let e = mtx::read_from(Cursor::new(m), "big.mtx").expect_err("overflow");
    assert!(e.to_string().contains("beyond"), "{e}");
    let m = "%%MatrixMarket matrix array real general\n100000 100000\n1.0\n";
    let e = mtx::read_from(Cursor::new(m), "big.mtx").expect_err("truncated");
    assert!(e.to_string().contains("truncated"), "{e}");
}

/// Found by fuzzing (`fuzz/`, target `mtx`): a symmetric matrix declared non-square mirrored
/// an entry outside its columns and sprs panicked. Now a clear error.
#[test]
fn a_non_square_symmetric_matrix_is_an_error_not_a_panic() {
    let m = "%%MatrixMarket matrix coordinate real symmetric\n2 1 2\n2 1 -1\n2 2 2\n";
    let e = mtx::read_from(Cursor::new(m), "sym.mtx").expect_err("not square");
    assert!(e.to_string().contains("must be square"), "{e}");
    let m = m.replace("symmetric", "skew-symmetric");
    let e = mtx::read_from(Cursor::new(m), "skew.mtx").expect_err("not square");
    assert!(e.to_string().contains("must be square"), "{e}");
}

/// Found by fuzzing (target `ply`): an element without properties claiming 10¹⁸ rows before
/// the vertices held no bytes, but the binary reader counted through its rows one by one (a
/// hang). It is skipped now, in both encodings, and the vertices after it are read.
#[test]
fn an_element_without_properties_claiming_huge_counts_is_skipped_at_once() {
    for (format, body) in [
        ("binary_little_endian", {
            let mut b = Vec::new();
            for v in [1.0f32, 2.0, 3.0] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b
        }),
        ("ascii", b"1 2 3\n".to_vec()),
    ] {
        let mut f = format!(
            "ply\nformat {format} 1.0\nelement empty 1000000000000000000\nelement vertex 1\n\
             property float x\nproperty float y\nproperty float z\nend_header\n"
        )
        .into_bytes();
        f.extend_from_slice(&body);
        let t = std::time::Instant::now();
        let cloud = ply::read_bytes(&f, "empty.ply").expect(format);
        assert_eq!(cloud.positions, [[1.0, 2.0, 3.0]]);
        assert!(t.elapsed().as_secs_f64() < 1.0, "{format}: read at once");
    }
}
