//! PLY reading and writing.

use codim::io::ply::{self, PlyError, PointCloud};

fn sample() -> PointCloud {
    PointCloud {
        positions: vec![[0.0, 1.0, 2.0], [-1.5, 2.25, 1e-3], [3.0, 4.0, 5.0]],
        scalars: vec![
            ("temp".into(), vec![1.0, 2.0, 3.0]),
            ("u".into(), vec![-1.0, 0.5, 7.0]),
        ],
    }
}

#[test]
fn binary_round_trip_is_exact() {
    let mut b = Vec::new();
    ply::write_to(&mut b, &sample()).unwrap();
    assert_eq!(ply::read_bytes(&b, "mem").unwrap(), sample());
}

#[test]
fn ascii_round_trip() {
    let mut b = Vec::new();
    ply::write_ascii(&mut b, &sample()).unwrap();
    assert_eq!(ply::read_bytes(&b, "mem").unwrap(), sample());
}

#[test]
fn big_endian_float_with_faces_and_uchar_colour() {
    let mut b = b"ply\nformat binary_big_endian 1.0\ncomment x\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for (p, c) in [([1.0f32, 2.0, 3.0], 200u8), ([4.0, 5.0, 6.0], 7)] {
        for v in p {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.push(c);
    }
    b.push(3);
    for i in [0i32, 1, 1] {
        b.extend_from_slice(&i.to_be_bytes());
    }
    let c = ply::read_bytes(&b, "mem").unwrap();
    assert_eq!(c.positions, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    assert_eq!(c.scalars, vec![("red".to_string(), vec![200.0, 7.0])]);
}

#[test]
fn malformed_files_give_located_errors() {
    let cases: [(&[u8], &str); 6] = [
        (b"", "first line"),
        (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n0\n1\n", "x, y and z"),
        (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n", "truncated"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 zero 0\n", "not a number"),
        (b"ply\nformat weird 1.0\nend_header\n", "unknown format"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nend_header\n\x00\x00", "truncated"),
    ];
    for (bytes, want) in cases {
        let e = ply::read_bytes(bytes, "f.ply").unwrap_err().to_string();
        assert!(
            e.contains(want) && e.contains("f.ply"),
            "{e:?} should mention {want:?}"
        );
    }
    let empty = b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    assert!(matches!(
        ply::read_bytes(empty, "e"),
        Err(PlyError::Empty { .. })
    ));
}
