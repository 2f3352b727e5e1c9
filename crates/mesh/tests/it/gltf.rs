//! glTF input: a GLB built here (two cube instances, one mirrored; vertices split per cube
//! face as exporters do; u16 and u32 indices; a line primitive) loads, welds and becomes a
//! consistent subface topology; malformed files are errors, not panics.

use mesh::gltf::{load_gltf, parse_gltf, GltfOptions};
use mesh::{MeshErrorKind, Topology};
use testkit::Scratch;

use crate::common::assert_adjacency_properties;

/// A GLB container around `json` and `bin`.
fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + if b.is_empty() { 0 } else { 8 + b.len() };
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    if !b.is_empty() {
        out.extend_from_slice(&(b.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&b);
    }
    out
}

/// The cube [-1, 1]³ as 6 faces of 4 unshared vertices, counter-clockwise seen from outside.
fn cube_bin() -> Vec<u8> {
    let faces: [[[f32; 3]; 4]; 6] = [
        [[1., -1., -1.], [1., 1., -1.], [1., 1., 1.], [1., -1., 1.]],
        [
            [-1., -1., -1.],
            [-1., -1., 1.],
            [-1., 1., 1.],
            [-1., 1., -1.],
        ],
        [[-1., 1., -1.], [-1., 1., 1.], [1., 1., 1.], [1., 1., -1.]],
        [
            [-1., -1., -1.],
            [1., -1., -1.],
            [1., -1., 1.],
            [-1., -1., 1.],
        ],
        [[-1., -1., 1.], [1., -1., 1.], [1., 1., 1.], [-1., 1., 1.]],
        [
            [-1., -1., -1.],
            [-1., 1., -1.],
            [1., 1., -1.],
            [1., -1., -1.],
        ],
    ];
    let mut bin = Vec::new();
    for p in faces.iter().flatten().flatten() {
        bin.extend_from_slice(&p.to_le_bytes());
    }
    let tri = |f: u32| [4 * f, 4 * f + 1, 4 * f + 2, 4 * f, 4 * f + 2, 4 * f + 3];
    for i in (0..3).flat_map(tri) {
        bin.extend_from_slice(&(i as u16).to_le_bytes());
    }
    for i in (3..6).flat_map(tri) {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    assert_eq!(bin.len(), 396);
    bin
}

const CUBE_JSON: &str = r#"{
  "asset": {"version": "2.0"},
  "scene": 0,
  "scenes": [{"nodes": [0, 1]}],
  "nodes": [
    {"mesh": 0, "children": [2]},
    {"mesh": 0, "translation": [5, 0, 0], "scale": [-1, 1, 1]},
    {"mesh": 1}
  ],
  "meshes": [
    {"primitives": [
      {"attributes": {"POSITION": 0}, "indices": 1},
      {"attributes": {"POSITION": 0}, "indices": 2}
    ]},
    {"primitives": [{"attributes": {"POSITION": 0}, "mode": 1}]}
  ],
  "buffers": [{"byteLength": 396}],
  "bufferViews": [
    {"buffer": 0, "byteOffset": 0, "byteLength": 288},
    {"buffer": 0, "byteOffset": 288, "byteLength": 36},
    {"buffer": 0, "byteOffset": 324, "byteLength": 72}
  ],
  "accessors": [
    {"bufferView": 0, "componentType": 5126, "count": 24, "type": "VEC3",
     "min": [-1, -1, -1], "max": [1, 1, 1]},
    {"bufferView": 1, "componentType": 5123, "count": 18, "type": "SCALAR"},
    {"bufferView": 2, "componentType": 5125, "count": 18, "type": "SCALAR"}
  ]
}"#;

#[test]
fn glb_cubes_weld_into_closed_subface_meshes() {
    let bytes = glb(CUBE_JSON, &cube_bin());
    let import =
        parse_gltf(&bytes, None, &GltfOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(import.primitives, 4, "2 instances × 2 triangle primitives");
    assert_eq!(import.skipped_primitives, 1, "the line primitive");
    assert_eq!(import.dropped_triangles, 0);
    let mesh = &import.mesh;
    assert_eq!(mesh.vertex_count(), 16);
    assert_eq!(mesh.polygon_count(), 24);
    // The mirrored instance sits at x = 5 - x.
    assert!(mesh.positions().contains(&[6.0, 1.0, 1.0]));

    let t = Topology::quad(mesh).unwrap_or_else(|e| panic!("{e}"));
    let s = &t.analysis.stats;
    assert_eq!((s.triangles, s.ptex_faces, t.faces.len()), (24, 72, 72));
    assert_eq!(
        (s.boundary_edges, s.components, s.repeated_half_edges),
        (0, 2, 0)
    );
    // Both cubes counter-clockwise outside, the mirrored one included: 2 × 8.
    assert!((s.signed_volume - 16.0).abs() < 1e-9, "{}", s.signed_volume);
    assert!(t
        .faces
        .iter()
        .all(|f| f.info.is_subface() && f.info.adjfaces.iter().all(|&g| g >= 0)));
    assert_adjacency_properties("glb cubes", &t);

    // As a triangle-mesh Ptex file: one face per triangle.
    let tri = Topology::triangle(mesh).unwrap();
    assert_eq!(tri.faces.len(), 24);
    assert_adjacency_properties("glb cubes (triangle mesh type)", &tri);
}

#[test]
fn glb_options_change_what_is_connected() {
    let bytes = glb(CUBE_JSON, &cube_bin());
    // Unwelded: every cube face is its own two-triangle patch; the two primitives of an
    // instance share their POSITION accessor, hence their vertices.
    let unwelded = GltfOptions {
        weld: false,
        ..Default::default()
    };
    let import = parse_gltf(&bytes, None, &unwelded).unwrap();
    assert_eq!(import.mesh.vertex_count(), 2 * 24);
    let t = Topology::quad(&import.mesh).unwrap();
    assert_eq!(t.analysis.stats.boundary_edges, 2 * 6 * 4);
    assert_adjacency_properties("glb unwelded", &t);
    // Untransformed: the two instances coincide, so every edge is used four times.
    let flat = GltfOptions {
        transforms: false,
        ..Default::default()
    };
    let import = parse_gltf(&bytes, None, &flat).unwrap();
    let err = Topology::quad(&import.mesh).unwrap_err();
    assert!(
        matches!(err.kind, MeshErrorKind::NonManifoldEdges(_)),
        "{err}"
    );
}

#[test]
fn gltf_file_with_external_buffer() {
    let dir = Scratch::new("mesh-gltf");
    std::fs::write(dir.join("cube.bin"), cube_bin()).unwrap();
    let json = CUBE_JSON.replace(
        r#""byteLength": 396}"#,
        r#""byteLength": 396, "uri": "cube.bin"}"#,
    );
    let path = dir.join("cube.gltf");
    std::fs::write(&path, json).unwrap();
    let import = load_gltf(&path, &GltfOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(import.mesh.polygon_count(), 24);
    assert_eq!(import.mesh.source.as_deref(), Some(path.as_path()));
}

#[test]
fn malformed_gltf_is_an_error_not_a_panic() {
    let bin = cube_bin();
    let good = glb(CUBE_JSON, &bin);
    let mut cases: Vec<(String, Vec<u8>)> = vec![
        ("empty".into(), Vec::new()),
        (
            "noise".into(),
            (0..999u32).map(|i| (i * 7919 % 251) as u8).collect(),
        ),
        ("short header".into(), b"glTF\x02\0\0\0".to_vec()),
        (
            "length under 12".into(),
            b"glTF\x02\0\0\0\x04\0\0\0".to_vec(),
        ),
        ("truncated".into(), good[..good.len() - 40].to_vec()),
        ("bad json".into(), glb("{ not json", &bin)),
    ];
    let edits: &[(&str, &str, &str)] = &[
        ("count 0", r#""count": 24"#, r#""count": 0"#),
        (
            "accessor beyond view",
            r#""componentType": 5125, "count": 18"#,
            r#""componentType": 5125, "count": 99"#,
        ),
        (
            "huge count",
            r#""componentType": 5125, "count": 18"#,
            r#""componentType": 5125, "count": 4611686018427387904"#,
        ),
        (
            "stride under element size",
            r#""byteOffset": 0, "byteLength": 288}"#,
            r#""byteOffset": 0, "byteLength": 288, "byteStride": 4}"#,
        ),
        (
            "float indices",
            r#""componentType": 5123"#,
            r#""componentType": 5126"#,
        ),
        (
            "missing position",
            r#"{"attributes": {"POSITION": 0}, "indices": 1}"#,
            r#"{"attributes": {}, "indices": 1}"#,
        ),
        (
            "buffer too long",
            r#""byteLength": 396}"#,
            r#""byteLength": 4000}"#,
        ),
        (
            "view beyond buffer",
            r#""byteOffset": 324, "byteLength": 72}"#,
            r#""byteOffset": 18446744073709551615, "byteLength": 72}"#,
        ),
        (
            "node cycle",
            r#"{"mesh": 1}"#,
            r#"{"mesh": 1, "children": [0]}"#,
        ),
        ("bad mode", r#""mode": 1"#, r#""mode": 9"#),
        (
            "index out of range",
            r#""count": 24, "type": "VEC3""#,
            r#""count": 4, "type": "VEC3""#,
        ),
    ];
    for (name, from, to) in edits {
        assert!(CUBE_JSON.contains(from), "{name}");
        cases.push((name.to_string(), glb(&CUBE_JSON.replace(from, to), &bin)));
    }
    for (name, bytes) in &cases {
        match parse_gltf(bytes, None, &GltfOptions::default()) {
            Err(e) => assert!(!e.to_string().is_empty(), "{name}"),
            Ok(import) => panic!(
                "{name}: accepted ({} polygons)",
                import.mesh.polygon_count()
            ),
        }
    }
}
