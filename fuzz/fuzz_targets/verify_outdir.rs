//! A converter output directory as an engine (and the verifier) loads it: a bundle
//! (fuzz/src/lib.rs) of `manifest.json`, the `.bin` tables, the KTX2 arrays and `mesh.glb`,
//! written to a folder and read by `verify::load::Asset::load` — the typed manifest and its
//! validation, each runtime's arrays (KTX2 header, levels, zstd supercompression), its tables
//! against the record layouts, the records' references, and the mesh. No GPU: this is what runs
//! before anything is uploaded.
//!
//! A directory that loads must then answer every question a renderer asks of it in range.
//!
//! A manifest whose arrays declare more than [`MAX_TEXEL_BYTES`] of texels is not loaded: the
//! loader takes up to 4 GiB per array (what a real asset may hold), and zstd levels can reach
//! that from a few bytes, so the declared size is the caller's budget to check, as an engine
//! checks what it will upload.
//!
//! -max_len=65536 (fuzz/run.sh).
#![no_main]

use format::ArrayKind;
use libfuzzer_sys::fuzz_target;
use verify::load::Asset;

/// Most texel bytes (all arrays, every level and layer) loaded per input.
const MAX_TEXEL_BYTES: u64 = 16 << 20;

/// The texel bytes the manifest's arrays declare.
fn declared(m: &format::manifest::Manifest) -> u64 {
    m.arrays
        .iter()
        .map(|a| {
            let f = a.format;
            (0..a.levels.min(32))
                .map(|l| {
                    f.image_bytes((a.width >> l).max(1), (a.height >> l).max(1))
                        .saturating_mul(a.layers as u64)
                })
                .fold(0u64, u64::saturating_add)
        })
        .fold(0u64, u64::saturating_add)
}

fuzz_target!(|data: &[u8]| {
    let bundle = ptexpack_fuzz::split(data);
    let dir = ptexpack_fuzz::scratch("verify_outdir");
    bundle.write_to(&dir);
    // The engine-side manifest reader alone first (format crate), then the whole loader
    // (which reads the same manifest first and fails the same way where this does).
    if let Ok(m) = format::manifest::Manifest::read(&dir) {
        let _ = (m.listed_files(), m.to_json());
        if declared(&m) > MAX_TEXEL_BYTES {
            return;
        }
    }
    let Ok(asset) = Asset::load(&dir) else {
        return;
    };
    for a in asset.arrays.values() {
        assert_eq!(a.levels.len(), a.entry.levels as usize);
        for l in 0..a.levels.len() {
            let (w, h) = a.level_dims(l);
            assert_eq!(
                a.levels[l].len() as u64,
                a.format.image_bytes(w, h) * a.entry.layers as u64
            );
        }
    }
    let m = &asset.mesh;
    for t in 0..m.triangles() {
        assert!(m.triangle_face(t) < asset.manifest.faces);
    }
    for rt in &asset.manifest.runtimes {
        for kind in ArrayKind::ALL {
            let _ = asset.class_arrays(rt.runtime, kind);
        }
    }
    let _ = (asset.atlas_array(), asset.band_array());
    if let Some(rects) = &asset.naive_rects {
        for r in rects {
            assert!(asset.page_array(r.page).is_some());
        }
    }
});
