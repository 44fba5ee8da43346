//! Houdini's JSON geometry: the frames read back through a generic JSON parser walking the
//! format's key/value arrays (as SideFX describes them), not through the writer's code.

use super::scene::SMALL;
use codim::io::geo::{self, GeoAttr};
use codim::scene;
use codim::sim::output::{run, RunOptions};
use codim::sim::Simulation;
use serde_json::Value;

/// The value after `key` in one of the format's `[key, value, key, value, …]` arrays.
fn get<'a>(kv: &'a Value, key: &str) -> &'a Value {
    let a = kv.as_array().expect("a key/value array");
    let k = a
        .iter()
        .step_by(2)
        .position(|k| k.as_str() == Some(key))
        .unwrap_or_else(|| panic!("no key {key}"));
    &a[2 * k + 1]
}

/// One point attribute as read: name, size, storage, type info, tuples flattened.
type Attribute = (String, usize, String, Option<String>, Vec<f64>);

/// Every point attribute, in file order.
fn point_attributes(doc: &Value) -> Vec<Attribute> {
    let attrs = get(get(doc, "attributes"), "pointattributes");
    attrs
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            let (head, data) = (&a[0], &a[1]);
            let name = get(head, "name").as_str().unwrap().to_string();
            assert_eq!(get(head, "type").as_str(), Some("numeric"));
            let info = get(head, "options")
                .get("type")
                .and_then(|t| t.get("value"))
                .and_then(|v| v.as_str())
                .map(str::to_string);
            let size = get(data, "size").as_u64().unwrap() as usize;
            let values = get(data, "values");
            assert_eq!(get(values, "size").as_u64(), Some(size as u64));
            let storage = get(values, "storage").as_str().unwrap().to_string();
            let flat: Vec<f64> = get(values, "tuples")
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|t| {
                    let t = t.as_array().unwrap();
                    assert_eq!(t.len(), size, "{name}: a tuple of the attribute's size");
                    t.iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>()
                })
                .collect();
            (name, size, storage, info, flat)
        })
        .collect()
}

#[test]
fn a_geo_file_holds_its_points_and_attributes_exactly() {
    let points = vec![[0.1, -2.5e-7, 3.0], [1e-300, 4.0 / 3.0, -0.0]];
    let attrs = vec![
        GeoAttr::Float {
            name: "v".into(),
            size: 3,
            type_info: Some("vector"),
            values: vec![1.0, 2.0, 3.0, f64::MAX, f64::MIN_POSITIVE, -1e-12],
        },
        GeoAttr::Int {
            name: "codim".into(),
            values: vec![0, 3],
        },
        GeoAttr::Float {
            name: "pscale".into(),
            size: 1,
            type_info: None,
            values: vec![0.5, std::f64::consts::PI],
        },
    ];
    let bytes = geo::encode(&points, &attrs).unwrap();
    let doc: Value = serde_json::from_slice(&bytes).expect("valid JSON");
    assert_eq!(get(&doc, "pointcount").as_u64(), Some(2));
    assert_eq!(get(&doc, "vertexcount").as_u64(), Some(0));
    assert_eq!(get(&doc, "primitivecount").as_u64(), Some(0));
    assert!(get(&doc, "fileversion").as_str().is_some());
    assert_eq!(get(&doc, "primitives").as_array().map(Vec::len), Some(0));
    let a = point_attributes(&doc);
    let names: Vec<&str> = a.iter().map(|x| x.0.as_str()).collect();
    assert_eq!(names, ["P", "v", "codim", "pscale"]);
    let flat_p: Vec<f64> = points.iter().flatten().copied().collect();
    assert_eq!(a[0].4, flat_p, "positions round-trip bit for bit");
    assert_eq!(a[0].3.as_deref(), Some("point"));
    assert_eq!(a[1].3.as_deref(), Some("vector"));
    let GeoAttr::Float { values: v, .. } = &attrs[0] else {
        unreachable!()
    };
    assert_eq!(&a[1].4, v);
    assert_eq!((a[2].1, a[2].2.as_str()), (1, "int32"));
    assert_eq!(a[2].4, [0.0, 3.0]);
    assert_eq!(a[3].4, [0.5, std::f64::consts::PI]);
    assert_eq!(a[3].2, "fpreal64");
}

#[test]
fn a_non_finite_value_or_a_short_attribute_is_an_error_not_a_broken_file() {
    let nan = GeoAttr::Float {
        name: "mass".into(),
        size: 1,
        type_info: None,
        values: vec![1.0, f64::NAN],
    };
    let e = geo::encode(&[[0.0; 3], [1.0; 3]], &[nan]).unwrap_err();
    assert!(e.to_string().contains("mass of point 1"), "{e}");
    let short = GeoAttr::Int {
        name: "codim".into(),
        values: vec![1],
    };
    let e = geo::encode(&[[0.0; 3], [1.0; 3]], &[short]).unwrap_err();
    assert!(e.to_string().contains("codim has 1 values"), "{e}");
    let e = geo::encode(&[[f64::INFINITY, 0.0, 0.0]], &[]).unwrap_err();
    assert!(e.to_string().contains("P of point 0"), "{e}");
}

/// A run with `geo = true` writes every attribute Houdini users expect, equal to the VTU's.
#[test]
fn a_runs_geo_frames_match_its_vtu_frames() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{SMALL}\n[output]\ngeo = true\n");
    let s = scene::parse(&text, "small").unwrap();
    let mut sim = Simulation::new(s).unwrap();
    let opts = RunOptions {
        quiet: true,
        frames: Some(2),
        ..RunOptions::default()
    };
    run(&mut sim, dir.path(), &opts, |_, _, _| {}).unwrap();
    let n = sim.state.particles.len();
    let doc: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("frame_00002.geo")).unwrap())
            .unwrap();
    let vtu = std::fs::read(dir.path().join("frame_00002.vtu")).unwrap();
    let from_vtu = |name: &str| codim::io::vtu::read_f64_array(&vtu, name).unwrap();
    assert_eq!(get(&doc, "pointcount").as_u64(), Some(n as u64));
    let a = point_attributes(&doc);
    let find = |name: &str| &a.iter().find(|x| x.0 == name).expect(name).4;
    let (gp, vp) = (find("P"), from_vtu("Points"));
    assert_eq!(gp.len(), vp.len());
    let bad = gp.iter().zip(&vp).position(|(g, v)| g != v);
    assert_eq!(bad, None, "{:?}", bad.map(|i| (gp[i], vp[i])));
    assert_eq!(find("v"), &from_vtu("velocity"));
    assert_eq!(find("mass"), &from_vtu("mass"));
    assert_eq!(find("pscale"), &from_vtu("radius"));
    let p = &sim.state.particles;
    let codims: Vec<f64> = p.codim.iter().map(|c| f64::from(*c as u8)).collect();
    assert_eq!(find("codim"), &codims);
    assert_eq!(find("area"), &p.area);
    assert_eq!(find("thickness"), &p.thickness);
    assert_eq!(find("N").len(), 3 * n);
    assert!(p.x.iter().any(|x| x.z != p.x[0].z), "a non-trivial frame");
}
