//! A converter output directory as an engine (and the verifier) loads it: a bundle
//! (fuzz/src/lib.rs) of `manifest.json`, the `.bin` tables, the KTX2 arrays and `mesh.glb`,
//! written to a folder and read by `verify::load::Asset::load` — the typed manifest and its
//! validation, each runtime's arrays (KTX2 header, levels, zstd supercompression), its tables
//! against the record layouts, the records' references, and the mesh. No GPU: this is what runs
//! before anything is uploaded.
//!
//! A directory that loads must then answer every question a renderer asks of it in range, its
//! arrays must have a GPU format, and its records must write back (the converter's record
//! writer) as bytes that read as the same records. A directory that does not load names a file.
//!
//! A manifest whose arrays declare more than [`MAX_TEXEL_BYTES`] of texels is not loaded: the
//! loader takes up to 4 GiB per array (what a real asset may hold), and zstd levels can reach
//! that from a few bytes, so the declared size is the caller's budget to check, as an engine
//! checks what it will upload.
//!
//! -max_len=65536 (fuzz/run.sh).
#![no_main]

use format::manifest::{decode_records, encode_records, Record};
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

/// The format crate's record writer and reader agree on what the loader read.
fn round_trip<R: Record + PartialEq + std::fmt::Debug>(records: &[R]) {
    let bytes = encode_records(records);
    assert_eq!(bytes.len(), records.len() * R::SIZE);
    let back = decode_records::<R>(&bytes).expect("whole records");
    assert_eq!(back, records);
}

fuzz_target!(|data: &[u8]| {
    let bundle = ptexpack_fuzz::split(data);
    let dir = ptexpack_fuzz::scratch("verify_outdir");
    bundle.write_to(&dir);
    // The engine-side manifest reader alone first (format crate), then the whole loader
    // (which reads the same manifest first and fails the same way where this does).
    match format::manifest::Manifest::read(&dir) {
        Ok(m) => {
            let _ = (m.listed_files(), m.to_json());
            if declared(&m) > MAX_TEXEL_BYTES {
                return;
            }
        }
        Err(e) => assert!(e.path().starts_with(&dir), "{e}"),
    }
    let asset = match Asset::load(&dir) {
        Ok(asset) => asset,
        Err(e) => {
            let _ = format!("{e:#}");
            return;
        }
    };
    for a in asset.arrays.values() {
        let _ = verify::load::wgpu_format(a.format);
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
        // A rectangle's page: an array of the class layout, or a layer of the page layout's
        // one array.
        let layers = asset
            .runtime_pages(format::Runtime::Naive)
            .filter(|(a, _)| a.entry.kind == ArrayKind::NaivePages)
            .map_or(0, |(a, _)| a.entry.layers);
        for r in rects {
            assert!(asset.page_array(r.page).is_some() || r.page < layers);
        }
        round_trip(rects);
    }
    asset.faces.as_deref().map(round_trip);
    asset.traverse.as_deref().map(round_trip);
    asset.corners.as_deref().map(round_trip);
    asset.bands.as_deref().map(round_trip);
    for p in asset.pages.values() {
        round_trip(p);
    }
});
