//! The output directories kept from the `verify_outdir` fuzz target's findings
//! (`fuzz/regressions/verify_outdir/`, fuzz/README.md), and the loader's side of findings made
//! through other targets: each must load as an error naming the file at fault, never a panic.

use std::path::Path;

use testkit::fixtures::workspace_root;
use testkit::{bundle, fuzz_regressions, Scratch};
use verify::load::Asset;

/// A converted output directory from the fuzz seeds (every runtime, KTX2), written out.
fn seed_outdir(tag: &str) -> Scratch {
    let bytes = std::fs::read(workspace_root().join("fuzz/seeds/verify_outdir/every_runtime"))
        .expect("the verify_outdir seed");
    let dir = Scratch::new(tag);
    bundle::split(&bytes).write_to(&dir.0);
    dir
}

fn load_err(dir: &Path) -> String {
    match Asset::load(dir) {
        Ok(_) => panic!("{} loads", dir.display()),
        Err(e) => e.to_string(),
    }
}

/// Every kept output directory, with the message it must load with (from the file name on).
#[test]
fn verify_outdir_findings_are_errors_naming_the_file() {
    let expect: &[(&str, &str)] = &[
        (
            "ktx2-dfd-texel-block-dimension-255",
            "cell_c3_2x4.ktx2: not KTX2: data format descriptor block 0: texel block dimension 1 is 256 texels, more than a KTX2 reader takes",
        ),
        // gltf 1.4's reader reached `unreachable!()` on FLOAT indices (the primitive's
        // `indices` mutated from 5 to 0, the POSITION accessor).
        (
            "mesh-glb-indices-are-the-float-position-accessor",
            "mesh.glb: glTF: the indices are accessor 0, F32 Vec3, not an unsigned integer SCALAR",
        ),
        // And on a POSITION accessor that is not FLOAT VEC3 (the CI smoke after the merge).
        (
            "mesh-glb-position-accessor-not-float-vec3",
            "mesh.glb: glTF: Positions is accessor",
        ),
    ];
    let kept = fuzz_regressions("verify_outdir");
    assert!(!kept.is_empty());
    for (name, bytes) in &kept {
        let want = expect
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("verify_outdir/{name} has no expected message here"))
            .1;
        let dir = Scratch::new("fuzz-verify-outdir");
        bundle::split(bytes).write_to(&dir.0);
        let msg = load_err(&dir.0);
        assert!(msg.contains(want), "{name}: {msg:?} does not say {want:?}");
    }
}

#[test]
fn the_seed_output_loads() {
    let dir = seed_outdir("fuzz-seed");
    Asset::load(&dir.0).expect("the seed output directory loads");
}

/// gltf-json 1.4 indexes a primitive's POSITION accessor unchecked while validating (found by
/// the bake_model and faces_dir targets in the mesh loader): the loader's mesh.glb is checked
/// first, so the file is named and the field said.
#[test]
fn a_mesh_glb_whose_position_accessor_is_past_the_list_is_an_error() {
    let dir = seed_outdir("fuzz-glb-position");
    let json =
        br#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":3}}]}]}"#;
    std::fs::write(
        dir.0.join("mesh.glb"),
        testkit::model::glb(std::str::from_utf8(json).unwrap(), &[]),
    )
    .unwrap();
    let msg = load_err(&dir.0);
    assert!(msg.contains("mesh.glb"), "{msg}");
    assert!(
        msg.contains("meshes[0].primitives[0].attributes.POSITION is accessor 3, but the file has 0 accessors"),
        "{msg}"
    );
}

/// The GLB reader subtracts its 12-byte header from the declared length unchecked (an
/// overflow panic where overflow is checked).
#[test]
fn a_mesh_glb_declaring_less_than_its_header_is_an_error() {
    let dir = seed_outdir("fuzz-glb-length");
    let mut glb = b"glTF\x02\x00\x00\x00\x04\x00\x00\x00".to_vec();
    glb.extend_from_slice(&[0; 8]);
    std::fs::write(dir.0.join("mesh.glb"), glb).unwrap();
    let msg = load_err(&dir.0);
    assert!(
        msg.contains("mesh.glb") && msg.contains("declares a length under 12 bytes"),
        "{msg}"
    );
}
