//! A .ptx file from memory: open it, then read everything a caller can ask of it — header,
//! level info, meta data (after large meta data and meta edits), every face's info, constant
//! value and storage, its data at full resolution and at every reduction the reference dump
//! lists (stored levels and reader-computed ones, with face edits applied), the same again
//! premultiplied where the file has alpha, and a few filter lookups across the file's adjacency.
//! The header, extended header, level infos and face infos must encode back to what was read
//! (the writer's side of `format`), and `ptexpack info`'s summary must be made.
//!
//! The reader must answer every one with a value or an error; expanding compact (constant or
//! tiled) data is the caller's choice, so this caller checks `expanded_len` first, as the
//! converter does.
//!
//! -max_len=16384 (fuzz/run.sh).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ptex::dump::{dump_reductions, summary};
use ptex::filter::{FilterOptions, FilterType, PtexFilter, TexelCache};
use ptex::format::{
    ExtHeader, FaceInfo, Header, LevelInfo, MeshType, EXT_HEADER_SIZE, HEADER_SIZE,
};
use ptex::{PtexReader, ReadOptions};
use std::sync::Arc;

/// Most bytes this caller expands one face image to.
const EXPAND_LIMIT: usize = 8 << 20;
/// Faces filtered per input (the filter visits neighbours, so a few are enough).
const FILTERED_FACES: usize = 16;

/// What the reader parsed encodes back to the file's bytes (the header and the extended header
/// as far as the file has one) and decodes back to itself (level and face infos; the reader
/// may have adjusted a face's flags or adjacency, so not compared with the file).
fn round_trip(r: &PtexReader, data: &[u8]) {
    let h = r.header();
    assert_eq!(h.encode()[..], data[..HEADER_SIZE], "header");
    assert_eq!(Header::decode(&h.encode()), *h);
    let e = r.ext_header();
    let ext_len = (h.extheadersize as usize).min(EXT_HEADER_SIZE);
    assert_eq!(
        e.encode()[..ext_len],
        data[HEADER_SIZE..HEADER_SIZE + ext_len],
        "extended header"
    );
    assert_eq!(ExtHeader::decode(&e.encode()), *e);
    for li in r.level_infos() {
        assert_eq!(LevelInfo::decode(&li.encode()), *li);
    }
    for fi in r.face_infos() {
        assert_eq!(FaceInfo::decode(&fi.encode()), *fi);
    }
    assert!(!summary(r, data.len() as u64).is_empty());
}

fn read_all(r: &PtexReader, filter: bool) {
    let ps = r.pixel_size();
    let _ = (r.info(), r.header(), r.ext_header(), r.level_infos());
    let _ = r.header().pixel_size();
    for (i, e) in r.meta().iter().enumerate() {
        let _ = (r.meta_value(&e.key), r.meta_raw(i), e.value.to_bytes());
    }
    let quad = r.info().mesh_type == MeshType::Quad;
    for f in 0..r.nfaces() {
        let Some(fi) = r.face_info(f).copied() else {
            continue;
        };
        let _ = r.constant_value(f);
        let _ = r.face_storage(f);
        // The converter's cheap constant test over the memory budget reads this one first.
        if let Some(res) = r.coarsest_stored_reduction(f) {
            if let Ok(d) = r.face_data_at(f, res) {
                assert_eq!(d.res(), res, "face {f}: its stored reduction");
                if d.expanded_len(ps) <= EXPAND_LIMIT {
                    let _ = ptex::utils::is_constant(&d.to_vec(ps), ps);
                }
            }
        }
        for res in std::iter::once(fi.res).chain(dump_reductions(fi.res, quad)) {
            if let Ok(d) = r.face_data_at(f, res) {
                let _ = d.tile_counts();
                let _ = d.texel(0, 0, ps);
                let _ = d.texel(res.u().saturating_sub(1), res.v().saturating_sub(1), ps);
                if d.expanded_len(ps) <= EXPAND_LIMIT {
                    let v = d.to_vec(ps);
                    assert_eq!(v.len(), res.size() * ps, "face {f} at {res:?}");
                }
            }
        }
        if fi.res.size() * ps <= EXPAND_LIMIT {
            let _ = r.face_data(f);
        }
    }
    // Out of range: an error, not a panic.
    assert!(r
        .face_data_at(r.nfaces(), ptex::format::Res::new(0, 0))
        .is_err());

    if !filter {
        return;
    }
    let cache = Arc::new(TexelCache::new(16 << 20));
    let mut out = vec![0f32; r.info().nchannels.max(1)];
    for (k, filter) in [
        FilterType::Point,
        FilterType::Bilinear,
        FilterType::Box,
        FilterType::Gaussian,
        FilterType::Mitchell,
    ]
    .into_iter()
    .enumerate()
    {
        let opts = FilterOptions {
            filter,
            lerp: k % 2 == 1,
            ..FilterOptions::default()
        };
        let flt = PtexFilter::with_cache(r, opts, cache.clone());
        for f in 0..r.nfaces().min(FILTERED_FACES) {
            let Some(fi) = r.face_info(f).copied() else {
                continue;
            };
            if fi.res.size() * ps > EXPAND_LIMIT {
                continue;
            }
            // Near a corner with a wide footprint: reaches the neighbours through the adjacency.
            let _ = flt.eval(&mut out, 0, 8, f, 0.97, 0.03, 0.4, 0.0, 0.0, 0.4, 1.0, 0.0);
            let _ = flt.eval(&mut out, 0, 8, f, 0.5, 0.5, 0.01, 0.0, 0.0, 0.01, 1.0, 0.1);
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(r) = PtexReader::from_bytes("fuzz.ptx", data.to_vec(), ReadOptions::default()) else {
        return;
    };
    round_trip(&r, data);
    read_all(&r, true);
    if r.info().alpha_channel.is_some() {
        if let Ok(p) =
            PtexReader::from_bytes("fuzz.ptx", data.to_vec(), ReadOptions { premultiply: true })
        {
            read_all(&p, false);
        }
    }
});
