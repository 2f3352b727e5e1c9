//! glb writer (src/output/glb.rs): parsed back with the `gltf` crate (attributes, counts,
//! values), and checked with the Khronos glTF validator (npm `gltf-validator`, run by
//! crates/testkit/src/validate_gltf.mjs under node; .ci/run installs it).

use std::process::Command;

use mesh::topology::{Topology, TopologyOptions};
use mesh::Mesh;
use ptex::format::MeshType;
use ptexpack::output::glb::MAX_FACE_ID;
use ptexpack::output::{faces_from_topology, write_glb, GlbFace, GlbOptions, OutputErrorKind};

/// A unit cube, 6 quads, counter-clockwise seen from outside.
fn cube() -> Mesh {
    let p = (0..8)
        .map(|i| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32])
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    Mesh::from_polygons(p, &quads.map(|q| q.to_vec())).unwrap()
}

/// A pentagon beside a quad: 5 subfaces + 1 face in a quad-mesh file.
fn pentagon_and_quad() -> Mesh {
    let p = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.3, 0.8, 0.0],
        [0.5, 1.4, 0.0],
        [-0.3, 0.8, 0.0],
        [2.0, 0.0, 0.1],
        [2.2, 0.8, 0.1],
    ];
    Mesh::from_polygons(p, &[vec![0, 1, 2, 3, 4], vec![1, 5, 6, 2]]).unwrap()
}

fn faces(mesh: &Mesh, mesh_type: MeshType) -> Vec<GlbFace> {
    let t = Topology::build(
        mesh,
        &TopologyOptions {
            mesh_type,
            ..Default::default()
        },
    )
    .unwrap();
    faces_from_topology(&t)
}

/// Triangle-mesh faces of a tetrahedron-ish fan, ids not starting at 0, and a decimal
/// coordinate whose f32 differs from its shortest decimal text.
fn triangles() -> Vec<GlbFace> {
    let c = |a: [f32; 3], b: [f32; 3], d: [f32; 3]| [a, b, d, d];
    vec![
        GlbFace {
            face_id: 7,
            corners: c([0.1, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.3]),
            triangle: true,
            atlas_uv: None,
        },
        GlbFace {
            face_id: 8,
            corners: c([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.3]),
            triangle: true,
            atlas_uv: None,
        },
    ]
}

/// Every case the validator and the parser see: (name, faces, options).
fn cases() -> Vec<(&'static str, Vec<GlbFace>, GlbOptions)> {
    let with_normals = GlbOptions { normals: true };
    let mut degenerate = faces(&cube(), MeshType::Quad);
    degenerate.push(GlbFace {
        face_id: MAX_FACE_ID,
        corners: [[0.5; 3]; 4],
        triangle: false,
        atlas_uv: None,
    });
    vec![
        (
            "cube",
            faces(&cube(), MeshType::Quad),
            GlbOptions::default(),
        ),
        ("cube_normals", faces(&cube(), MeshType::Quad), with_normals),
        (
            "subfaces",
            faces(&pentagon_and_quad(), MeshType::Quad),
            with_normals,
        ),
        ("triangles", triangles(), with_normals),
        ("degenerate", degenerate, with_normals),
    ]
}

fn check_parsed(name: &str, input: &[GlbFace], options: &GlbOptions, bytes: &[u8]) {
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(
        u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
        bytes.len()
    );
    let (doc, buffers, images) = gltf::import_slice(bytes).expect("gltf parses our glb");
    assert!(images.is_empty());
    assert_eq!(doc.scenes().count(), 1);
    assert_eq!(doc.nodes().count(), 1);
    assert_eq!(doc.meshes().count(), 1);
    assert_eq!(doc.default_scene().unwrap().nodes().count(), 1);
    let json = doc.as_json();
    assert_eq!(
        json.asset.generator.as_deref(),
        Some(concat!("ptexpack ", env!("CARGO_PKG_VERSION")))
    );
    let mesh = doc.meshes().next().unwrap();
    let prims: Vec<_> = mesh.primitives().collect();
    assert_eq!(prims.len(), 1);
    let prim = &prims[0];
    assert_eq!(prim.mode(), gltf::mesh::Mode::Triangles);
    let reader = prim.reader(|b| Some(&buffers[b.index()].0[..]));

    let mut want_pos = Vec::new();
    let mut want_uv = Vec::new();
    let mut want_id = Vec::new();
    let mut want_idx = Vec::new();
    for f in input {
        let base = want_pos.len() as u32;
        let uv: &[[f32; 2]] = if f.triangle {
            &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
        } else {
            &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
        };
        for (k, &t) in uv.iter().enumerate() {
            want_pos.push(f.corners[k]);
            want_uv.push(t);
            want_id.push(f.face_id as f32);
        }
        let tri: &[u32] = if f.triangle {
            &[0, 1, 2]
        } else {
            &[0, 1, 2, 0, 2, 3]
        };
        want_idx.extend(tri.iter().map(|t| base + t));
    }
    let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    assert_eq!(pos, want_pos, "{name}: positions");
    let uv: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
    assert_eq!(uv, want_uv, "{name}: uv");
    let idx: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx, want_idx, "{name}: indices");
    assert!(matches!(
        prim.indices().unwrap().data_type(),
        gltf::accessor::DataType::U32
    ));

    // _FACEID: an application attribute, FLOAT SCALAR, exact face ids.
    let (_, acc) = prim
        .attributes()
        .find(|(s, _)| *s == gltf::Semantic::Extras("FACEID".into()))
        .expect("_FACEID attribute");
    assert_eq!(acc.data_type(), gltf::accessor::DataType::F32);
    assert_eq!(acc.dimensions(), gltf::accessor::Dimensions::Scalar);
    assert_eq!(acc.count(), want_id.len());
    let view = acc.view().unwrap();
    let data = &buffers[0].0[view.offset() + acc.offset()..][..acc.count() * 4];
    let ids: Vec<f32> = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(ids, want_id, "{name}: _FACEID");

    // POSITION min/max are the data's exact bounds.
    let pacc = prim.get(&gltf::Semantic::Positions).unwrap();
    let bounds = |v: Option<gltf::json::Value>| -> Vec<f64> {
        v.unwrap()
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (min, max) = (bounds(pacc.min()), bounds(pacc.max()));
    for a in 0..3 {
        let lo = want_pos.iter().map(|p| p[a]).fold(f32::INFINITY, f32::min);
        let hi = want_pos
            .iter()
            .map(|p| p[a])
            .fold(f32::NEG_INFINITY, f32::max);
        assert_eq!((min[a], max[a]), (lo as f64, hi as f64), "{name}: bounds");
    }

    // NORMAL only when asked, unit length, flat per face.
    match reader.read_normals() {
        None => assert!(!options.normals, "{name}: normals missing"),
        Some(n) => {
            assert!(options.normals, "{name}: normals not asked for");
            let n: Vec<[f32; 3]> = n.collect();
            assert_eq!(n.len(), want_pos.len());
            for v in &n {
                let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                assert!((len - 1.0).abs() < 1e-6, "{name}: normal {v:?}");
            }
        }
    }
}

#[test]
fn parsed_back_with_the_gltf_crate() {
    for (name, input, options) in cases() {
        let bytes = write_glb(&input, &options).unwrap();
        check_parsed(name, &input, &options, &bytes);
        assert_eq!(write_glb(&input, &options).unwrap(), bytes, "deterministic");
    }
}

#[test]
fn cube_normals_point_outwards() {
    let input = faces(&cube(), MeshType::Quad);
    let bytes = write_glb(&input, &GlbOptions { normals: true }).unwrap();
    let (doc, buffers, _) = gltf::import_slice(&bytes).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()].0[..]));
    let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let nrm: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
    for (p, n) in pos.iter().zip(&nrm) {
        // Outward: from the cube centre towards the vertex, along the normal.
        let d: f32 = (0..3).map(|a| (p[a] - 0.5) * n[a]).sum();
        assert!(d > 0.0, "{p:?} {n:?}");
    }
}

#[test]
fn invalid_meshes_are_errors() {
    let opts = GlbOptions::default();
    let e = write_glb(&[], &opts).unwrap_err();
    assert!(matches!(e.kind, OutputErrorKind::InvalidMesh(_)), "{e}");
    let mut f = triangles();
    f[1].face_id = MAX_FACE_ID + 1;
    let e = write_glb(&f, &opts).unwrap_err();
    assert!(e.to_string().contains("face 1: face id 16777217"), "{e}");
    let mut f = triangles();
    f[0].corners[2][1] = f32::NAN;
    let e = write_glb(&f, &opts).unwrap_err();
    assert!(e.to_string().contains("face 0 (id 7): position NaN"), "{e}");
    // A triangle ignores its fourth corner, even a bad one.
    let mut f = triangles();
    f[0].corners[3][0] = f32::INFINITY;
    assert!(write_glb(&f, &opts).is_ok());
}

use testkit::{gltf_validator, Scratch};

#[test]
fn khronos_validator_reports_no_errors() {
    let Some(package) = gltf_validator::package() else {
        return;
    };
    let dir = Scratch::new("output-glb");
    let mut files = Vec::new();
    for (name, input, options) in cases() {
        let path = dir.join(format!("{name}.glb"));
        std::fs::write(&path, write_glb(&input, &options).unwrap()).unwrap();
        files.push(path);
    }
    // The mesh.glb of a real conversion (the example asset), as `ptexpack convert` writes it.
    let root = testkit::fixtures::workspace_root();
    let out = dir.join("convert_example");
    let s = ptexpack::Settings::new(
        Some(root.join("fixtures/example/cube.obj")),
        root.join("fixtures/example/cube.ptx"),
        out.clone(),
    );
    ptexpack::convert(&s).expect("convert the example asset");
    files.push(out.join("mesh.glb"));
    // With the atlas runtime: TEXCOORD_1 and the preview material with its embedded PNG.
    let out = dir.join("convert_example_atlas");
    let mut s = s.clone();
    s.out_dir = out.clone();
    s.runtimes = vec![ptexpack::Runtime::Discard, ptexpack::Runtime::Atlas];
    ptexpack::convert(&s).expect("convert the example asset with the atlas");
    files.push(out.join("mesh.glb"));
    let script = gltf_validator::script();
    let out = Command::new("node")
        .arg(&script)
        .args(&files)
        .env("PTEXPACK_GLTF_VALIDATOR", &package)
        .output()
        .expect("run node");
    drop(dir);
    assert!(
        out.status.success(),
        "validator script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let reports: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(reports.len(), files.len());
    for r in &reports {
        let file = r["file"].as_str().unwrap();
        let issues = &r["report"]["issues"];
        let messages = serde_json::to_string_pretty(&issues["messages"]).unwrap();
        assert_eq!(
            issues["numErrors"].as_u64(),
            Some(0),
            "{file}: validator errors: {messages}"
        );
        // Warnings would mean an engine may mis-read the file; none are expected either.
        assert_eq!(
            issues["numWarnings"].as_u64(),
            Some(0),
            "{file}: validator warnings: {messages}"
        );
        assert!(r["report"]["validatorVersion"].is_string());
    }
}
