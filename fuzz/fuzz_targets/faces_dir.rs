//! A per-face image folder with its mesh (`convert --faces`, `pack --faces`): a bundle
//! (fuzz/src/lib.rs) of a mesh file at the top (the first `.obj`, `.gltf` or `.glb`, with any
//! buffers beside it) and `faces/` holding `faces.json` and the images (`ID.png`, `ID.exr`).
//!
//! Read as `mesh::asset::load_asset_images` reads it, packed into a .ptx as `ptexpack pack --faces` does
//! (which must read back with the images' texels, face by face), the packed .ptx loaded with
//! the mesh file and with its own mesh meta keys as `convert` and `check` load them (both must
//! give the file's faces), and that .ptx exported to a folder again (`export --faces`) that must load back to the same texels.
//!
//! -max_len=16384 (fuzz/run.sh).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mesh::asset::{load_asset, load_asset_images};
use ptex::PtexReader;
use ptexpack::input::faces_export::{export, pack};

fuzz_target!(|data: &[u8]| {
    let bundle = ptexpack_fuzz::split(data);
    let Some(mesh_name) = bundle.files.iter().map(|(n, _)| n).find(|n| {
        !n.contains('/') && (n.ends_with(".obj") || n.ends_with(".gltf") || n.ends_with(".glb"))
    }) else {
        return;
    };
    let dir = ptexpack_fuzz::scratch("faces_dir");
    bundle.write_to(&dir);
    let faces = dir.join("faces");
    let mesh_path = dir.join(mesh_name);
    let _ = mesh::faces::first_image_format(&faces);
    let Ok((asset, images)) = load_asset_images(&mesh_path, &faces) else {
        return;
    };
    assert_eq!(images.faces.len(), asset.topology.face_count());
    let ps = images.spec.pixel_format().pixel_size();
    for (res, texels) in &images.faces {
        assert_eq!(texels.len(), res.size() * ps);
    }

    let ptx = dir.join("packed.ptx");
    pack(&mesh_path, &faces, &ptx).expect("a folder that loads packs");
    let r = PtexReader::open(&ptx).expect("packed .ptx opens");
    assert_eq!(r.nfaces(), images.faces.len());
    for (f, (res, texels)) in images.faces.iter().enumerate() {
        assert_eq!(r.face_info(f).map(|i| i.res), Some(*res), "face {f}");
        assert!(
            r.face_data(f).expect("packed face reads") == *texels,
            "face {f} texels"
        );
    }

    // The packed file with its mesh, as `convert MESH --ptex` and `check` load it: the mesh
    // file and the meta keys pack wrote both give the file's own faces.
    let cmp = mesh::asset::compare(Some(&mesh_path), &r).expect("the packed mesh compares");
    assert!(cmp.diffs.is_empty(), "{}", cmp.report(&r));
    let _ = cmp.recovery_hint();
    let a = cmp.into_asset(&r).expect("the packed mesh is the file's");
    assert_eq!(a.topology.face_count(), r.nfaces());
    let meta = load_asset(None, &r).expect("the packed meta keys give the file's mesh");
    assert_eq!(meta.topology.face_count(), r.nfaces());

    let back = dir.join("exported");
    export(&ptx, &back).expect("a packed .ptx exports");
    let (_, again) = load_asset_images(&mesh_path, &back).expect("an exported folder loads");
    assert!(
        again.faces == images.faces,
        "faces changed through pack and export"
    );
});
