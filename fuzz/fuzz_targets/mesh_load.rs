//! A mesh file from memory through the mesh stage: OBJ text, or glTF JSON / GLB (told apart by
//! their first bytes, as the loaders' callers would by extension), then what every later stage
//! does with a mesh — the analysis (`ptexpack info`), the Ptex faces of both mesh types under
//! both degenerate policies, quad recovery and the faces of the recovered mesh, and the round
//! trip through the standard Ptex meta keys; the printed analysis and topology (`ptexpack
//! info`); an OBJ mesh written back by the OBJ writer and parsed again (the same polygons).
//! From a file, the loaders the commands call, `bake`'s textured loader among them (its
//! `mtllib`s resolve in the scratch folder, where there are none: bake_model fuzzes those).
//!
//! glTF is read without a base folder (only the GLB blob and `data:` URIs resolve), welded and
//! transformed (the defaults), then unwelded and untransformed.
//!
//! -max_len=65536 (fuzz/run.sh).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mesh::gltf::{parse_gltf, GltfOptions};
use mesh::quads::{recover, RecoverOptions};
use mesh::{DegeneratePolicy, Mesh, MeshAnalysis, Topology, TopologyOptions};
use ptex::format::{MeshType, MetaValue};

fn topology(mesh: &Mesh) {
    let a = MeshAnalysis::new(mesh);
    let _ = a.to_string();
    for policy in [DegeneratePolicy::Keep, DegeneratePolicy::Reject] {
        let _ = a.is_ptex_ready(policy);
        for mesh_type in [MeshType::Quad, MeshType::Triangle] {
            let opts = TopologyOptions {
                mesh_type,
                degenerate: policy,
            };
            if let Ok(t) = Topology::build(mesh, &opts) {
                let infos = t.face_infos();
                let n = infos.len() as i32;
                for fi in &infos {
                    for &adj in &fi.adjfaces {
                        assert!(adj >= -1 && adj < n, "adjacent face {adj} of {n}");
                    }
                }
                assert_eq!(t.poly_first_ptex_face.len(), mesh.polygon_count());
                assert_eq!(t.face_count(), infos.len());
                let _ = (t.to_string(), t.kept_degenerate().len());
            }
        }
    }
}

fn stages(mesh: &Mesh) {
    topology(mesh);
    let r = recover(mesh, &RecoverOptions::default());
    assert!(r.mesh.polygon_count() <= mesh.polygon_count());
    topology(&r.mesh);
    for p in 0..mesh.polygon_count().min(64) {
        let _ = (mesh.polygon_uvs(p), mesh.polygon_material(p));
    }
    // The meta-key round trip is the converter's mesh when none is given.
    let meta = mesh.ptex_meta();
    let (MetaValue::Int32(c), MetaValue::Int32(i), MetaValue::Float(p)) =
        (&meta[0].value, &meta[1].value, &meta[2].value)
    else {
        panic!("ptex_meta layout");
    };
    let back = Mesh::from_ptex_meta(c, i, p).expect("a valid mesh's own meta keys");
    assert_eq!(back.face_vertex_indices(), mesh.face_vertex_indices());
}

fuzz_target!(|data: &[u8]| {
    let first = data.iter().find(|b| !b.is_ascii_whitespace());
    if data.starts_with(b"glTF") || first == Some(&b'{') {
        for options in [
            GltfOptions::default(),
            GltfOptions {
                weld: false,
                transforms: false,
            },
        ] {
            if let Ok(g) = parse_gltf(data, None, &options) {
                assert!(g.mesh.polygons().all(|p| p.len() == 3));
                stages(&g.mesh);
            }
        }
    } else if let Ok(m) = mesh::obj::parse_obj(data) {
        stages(&m);
        let _ = (Topology::quad(&m), Topology::triangle(&m));
        // What `ptexpack` writes as OBJ (a recovered mesh, the example cube) reads back as the
        // same polygons.
        let text = mesh::obj::to_obj_text(&m, "mesh_load");
        let back = mesh::obj::parse_obj(text.as_bytes()).expect("the OBJ writer's output parses");
        assert_eq!(back.face_vertex_counts(), m.face_vertex_counts());
        assert_eq!(back.face_vertex_indices(), m.face_vertex_indices());
        assert_eq!(back.vertex_count(), m.vertex_count());
    }
    // The same bytes as a file, through the loaders the commands call (by extension).
    let name = if data.starts_with(b"glTF") {
        "m.glb"
    } else if first == Some(&b'{') {
        "m.gltf"
    } else {
        "m.obj"
    };
    let path = ptexpack_fuzz::scratch("mesh_load").join(name);
    std::fs::write(&path, data).expect("scratch file");
    assert!(mesh::is_mesh(&path));
    if mesh::load(&path).is_ok() {
        let _ = mesh::load_for(&path, MeshType::Quad);
    }
    if let Ok(t) = mesh::load_textured(&path) {
        assert!(t.mesh.polygon_count() > 0);
        for p in 0..t.mesh.polygon_count().min(64) {
            let _ = (t.mesh.polygon_uvs(p), t.mesh.polygon_material(p));
        }
    }
});
