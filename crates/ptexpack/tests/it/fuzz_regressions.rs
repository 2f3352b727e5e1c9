//! The inputs kept from the fuzz targets' findings (`fuzz/regressions/TARGET/`, fuzz/README.md),
//! replayed through the stage their target drives: each was a crash, a time-out or a limit hit,
//! and each must now be an error that names the file at fault (and says what is wrong with it)
//! — never a panic, an abort or an allocation sized by an unchecked field.
//!
//! Every kept input has an entry in its target's table here: the message it must give.

use std::path::{Path, PathBuf};

use ptexpack::input::bake::{bake, BakeOptions};
use ptexpack::input::faces_export::pack;
use testkit::{bundle, fuzz_regressions, Scratch};

/// The top-level file of a bundle whose name ends in one of `ext`.
fn top(b: &bundle::Bundle<'_>, ext: &[&str]) -> Option<String> {
    b.files
        .iter()
        .map(|(n, _)| n.clone())
        .find(|n| !n.contains('/') && ext.iter().any(|e| n.ends_with(e)))
}

/// Writes each kept input of `target` into a scratch directory and hands it over with the
/// message its table entry expects.
fn replay(
    target: &str,
    expect: &[(&str, &str)],
    run: impl Fn(&Path, &bundle::Bundle<'_>) -> String,
) {
    let kept = fuzz_regressions(target);
    assert!(!kept.is_empty(), "no kept inputs for {target}");
    for (name, bytes) in &kept {
        let want = expect
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("{target}/{name} has no expected message here"))
            .1;
        let b = bundle::split(bytes);
        let dir = Scratch::new(&format!("fuzz-{target}"));
        b.write_to(&dir.0);
        let msg = run(&dir.0, &b);
        assert!(
            msg.contains(want),
            "{target}/{name}: {msg:?} does not say {want:?}"
        );
    }
}

#[test]
fn bake_model_findings_are_errors_naming_the_model() {
    replay(
        "bake_model",
        &[
            (
                "gltf-position-accessor-past-the-list",
                "t.gltf: glTF: meshes[0].primitives[0].attributes.POSITION is accessor 1, but the file has 0 accessors",
            ),
            // gltf 1.4's Image::source unwraps the uri where there is no bufferView.
            (
                "gltf-base-colour-image-without-uri-or-buffer-view",
                "grid.glb: glTF: materials[0]'s base colour texture is images[0], which has neither a uri nor a bufferView",
            ),
            // And the mimeType where there is one (the input above, its image given a
            // bufferView and nothing else).
            (
                "gltf-base-colour-image-buffer-view-without-mime-type",
                "grid.glb: glTF: materials[0]'s base colour texture is images[0], which has a bufferView but no mimeType",
            ),
            // tobj 4.0.5 unwraps a colour of fewer than three numbers.
            (
                "obj-mtl-colour-with-two-numbers",
                "t.mtl: MTL line 2: Ka has 2 of the 3 numbers a colour needs",
            ),
        ],
        |dir, b| {
            let model = top(b, &[".obj", ".gltf", ".glb"]).expect("a model");
            let out = dir.join("baked.ptx");
            let options = BakeOptions {
                max_texels: 1 << 18,
                ..Default::default()
            };
            let e = bake(&dir.join(&model), &out, &options).expect_err("a bad model");
            assert!(!out.exists());
            e.to_string()
        },
    );
}

#[test]
fn faces_dir_findings_are_errors_naming_the_mesh() {
    replay(
        "faces_dir",
        &[
            (
                "glb-position-accessor-past-the-list",
                "ti.glb: glTF: meshes[0].primitives[0].attributes.POSITION is accessor 0, but the file has 0 accessors",
            ),
            // The same, with bytes that are not UTF-8 in a field gltf skips unread ("accessor0"):
            // a check that parsed the whole JSON would give up there and let gltf panic.
            (
                "glb-position-accessor-past-the-list-beside-unread-non-utf8",
                "tri.glb: glTF: meshes[0].primitives[0].attributes.POSITION is accessor 0, but the file has 0 accessors",
            ),
        ],
        |dir, b| {
            let mesh = top(b, &[".obj", ".gltf", ".glb"]).expect("a mesh");
            let out: PathBuf = dir.join("packed.ptx");
            let e = pack(&dir.join(&mesh), &dir.join("faces"), &out).expect_err("a bad folder");
            assert!(!out.exists());
            // The path is the scratch directory's: compare from the file name on.
            let msg = e.to_string();
            msg[msg.find(&mesh).unwrap_or(0)..].to_string()
        },
    );
}
