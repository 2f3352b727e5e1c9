//! The boundary agreement under block compression (src/encode/bc.rs, issue 12): after it, the
//! mismatch of the shared Purnomo samples (edges and vertices, as the manifest reports it from
//! the decoded blocks) is at most half of plain per-face encoding's (`--bc-agree-passes 0`)
//! for BC5, on a mixed-resolution grey asset made here and on the Disney teapot (BC7, on the
//! RGB copy of that asset, stays above half); and the decoded texels stay
//! as near the uncompressed conversion's as plain encoding leaves them (agreement must not
//! buy its figures with accuracy).

use std::path::{Path, PathBuf};

use format::manifest::{BoundaryEntry, Manifest};
use ptexpack::settings::{Compression, Runtime, Settings};
use testkit::fixtures;
use testkit::Scratch;

use crate::common::write_mixed_grid;

/// Resolutions (log2) of the 3 × 2 grid's faces: every edge between two faces of different
/// resolution in at least one direction, and all classes large enough to compress.
const RES: [(i8, i8); 6] = [(5, 5), (4, 5), (6, 4), (5, 3), (3, 5), (6, 6)];

/// A 3 × 2 grid at the mixed resolutions [`RES`] ([`write_mixed_grid`]).
fn write_asset(dir: &Path, channels: usize) -> PathBuf {
    write_mixed_grid(dir, channels, RES)
}

/// Converts `ptx` (`mesh` or its meta keys) with `--compress auto`, `passes` agreement passes,
/// into `out`; also uncompressed into `out`-raw when `raw`.
fn convert(mesh: Option<&Path>, ptx: &Path, out: &Path, compress: Compression, passes: u32) {
    let mut s = Settings::new(
        mesh.map(Path::to_path_buf),
        ptx.to_path_buf(),
        out.to_path_buf(),
    );
    s.runtimes = vec![Runtime::Discard, Runtime::Traverse];
    s.compress = compress;
    s.bc_agree_passes = passes;
    s.force = true;
    ptexpack::convert(&s).unwrap_or_else(|e| panic!("convert {}: {e}", ptx.display()));
}

/// Decoded level 0 of every compressed `corner` array against the uncompressed conversion's
/// texels, over the used texels: mean absolute error per channel (in steps) and the worst.
fn accuracy(bc: &Path, raw: &Path) -> (f64, u32) {
    let (mb, mr) = (Manifest::read(bc).unwrap(), Manifest::read(raw).unwrap());
    let (mut sum, mut n, mut worst) = (0f64, 0u64, 0u32);
    for a in mb
        .arrays
        .iter()
        .filter(|a| a.compressed && a.kind == format::ArrayKind::Corner)
    {
        let u = mr.array(&a.name).expect("same arrays");
        let bytes = std::fs::read(bc.join(&a.files[0].file)).unwrap();
        let r = ktx2::Reader::new(&bytes[..]).expect("ktx2");
        let vk = r.header().format.map(|f| f.value());
        let data = r.levels().next().unwrap().data.to_vec();
        let ub = std::fs::read(raw.join(&u.files[0].file)).unwrap();
        let ur = ktx2::Reader::new(&ub[..]).expect("ktx2");
        let src = ur.levels().next().unwrap().data.to_vec();
        let (w, h) = (a.width as usize, a.height as usize);
        let (uw, uh) = (u.width as usize, u.height as usize);
        let bpt = src.len() / (uw * uh * a.layers as usize);
        let (bw, bh) = (w / 4, h / 4);
        let bb = if vk == Some(141) || vk == Some(145) || vk == Some(146) {
            16
        } else {
            8
        };
        for s in 0..a.layers as usize {
            for by in 0..bh {
                for bx in 0..bw {
                    let k = (s * bh + by) * bw + bx;
                    let blk = &data[k * bb..(k + 1) * bb];
                    // Decoded texels as (channel values) of the source's texel format.
                    let mut d = [[0u8; 4]; 16];
                    match vk {
                        Some(145) | Some(146) => {
                            let mut o = [0u8; 64];
                            bcdec_rs::bc7(blk, &mut o, 16);
                            for i in 0..16 {
                                d[i].copy_from_slice(&o[4 * i..4 * i + 4]);
                            }
                        }
                        Some(141) => {
                            let mut o = [0u8; 32];
                            bcdec_rs::bc5(blk, &mut o, 8, false);
                            for i in 0..16 {
                                d[i][..2].copy_from_slice(&o[2 * i..2 * i + 2]);
                            }
                        }
                        v => panic!("{}: format {v:?} not decoded here", a.name),
                    }
                    for (i, t) in d.iter().enumerate() {
                        let (x, y) = (4 * bx + i % 4, 4 * by + i / 4);
                        if x >= uw || y >= uh {
                            continue; // padding
                        }
                        let o = ((s * uh + y) * uw + x) * bpt;
                        for c in 0..bpt {
                            let e = (t[c] as i32 - src[o + c] as i32).unsigned_abs();
                            worst = worst.max(e);
                            sum += e as f64;
                            n += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(n > 0, "{}: no compressed corner array", bc.display());
    (sum / n as f64, worst)
}

fn boundary(out: &Path) -> BoundaryEntry {
    Manifest::read(out)
        .unwrap()
        .compression
        .expect("compression recorded")
        .boundary
        .expect("corner arrays compressed")
}

/// Converts with plain encoding and with the default agreement, uncompressed as well, and
/// checks that the agreed residual (edges and vertices, mean) is at most `ratio` × plain's
/// and that the accuracy holds.
fn check(name: &str, mesh: Option<&Path>, ptx: &Path, tmp: &Path, ratio: f64) {
    let (plain, agreed, raw) = (tmp.join("plain"), tmp.join("agreed"), tmp.join("raw"));
    convert(mesh, ptx, &plain, Compression::Auto, 0);
    let default_passes = Settings::new(None, ptx.into(), tmp.into()).bc_agree_passes;
    convert(mesh, ptx, &agreed, Compression::Auto, default_passes);
    convert(mesh, ptx, &raw, Compression::None, 0);
    let (b0, b) = (boundary(&plain), boundary(&agreed));
    // The agreed run measured the same plain encoding before agreeing.
    assert_eq!(b.plain_edges, b0.edges, "{name}");
    assert_eq!(b.plain_vertices, b0.vertices, "{name}");
    assert!(
        b.edges.count > 100 && b.vertices.count >= 6,
        "{name}: {b:?}"
    );
    // Plain encoding really leaves a mismatch, which the agreement cuts to `ratio` of it.
    assert!(
        b.plain_edges.mean > 0.1 && b.plain_vertices.mean > 0.1,
        "{name}: {b:?}"
    );
    eprintln!(
        "{name}: edges {:.3} -> {:.3} (max {} -> {}), vertices {:.3} -> {:.3} (max {} -> {})",
        b.plain_edges.mean,
        b.edges.mean,
        b.plain_edges.max,
        b.edges.max,
        b.plain_vertices.mean,
        b.vertices.mean,
        b.plain_vertices.max,
        b.vertices.max
    );
    assert!(
        b.edges.mean <= ratio * b.plain_edges.mean,
        "{name}: edges {:.3} against plain {:.3} steps",
        b.edges.mean,
        b.plain_edges.mean
    );
    assert!(
        b.vertices.mean <= ratio * b.plain_vertices.mean,
        "{name}: vertices {:.3} against plain {:.3} steps",
        b.vertices.mean,
        b.plain_vertices.mean
    );
    assert!(b.edges.max <= b.plain_edges.max, "{name}: {b:?}");
    // Accuracy: the decoded level 0 against the uncompressed texels, no worse than plain
    // encoding's by more than a tenth (plus a hundredth of a step for smooth paint, where
    // plain's is tiny), and within BC's usual error of a few steps mean.
    let ((e0, w0), (e, w)) = (accuracy(&plain, &raw), accuracy(&agreed, &raw));
    eprintln!("{name}: decoded error mean {e0:.3} -> {e:.3} steps, worst {w0} -> {w}");
    assert!(
        e <= 1.1 * e0 + 0.01,
        "{name}: mean error {e0:.3} -> {e:.3} steps"
    );
    assert!(e < 4.0 && w < 80, "{name}: mean {e:.3}, worst {w}");
}

#[test]
fn agreement_halves_the_residual_on_a_grey_mixed_resolution_asset() {
    let tmp = Scratch::new("bc-agree-grey");
    let ptx = write_asset(&tmp.0, 1);
    check("grey mixed (BC5)", None, &ptx, &tmp.0, 0.5);
}

/// BC7: its palettes are lines in RGBA, so the boundary blocks are refitted in mode 6 towards
/// the samples' common targets (measured 0.42 of plain on edges, 0.44 on vertices; 0.60 and
/// 0.44 with index edits alone).
#[test]
fn agreement_halves_the_residual_on_an_rgb_mixed_resolution_asset() {
    let tmp = Scratch::new("bc-agree-rgb");
    let ptx = write_asset(&tmp.0, 3);
    check("rgb mixed (BC7)", None, &ptx, &tmp.0, 0.5);
}

#[test]
fn agreement_halves_the_residual_on_the_disney_teapot() {
    let Some(shared) = fixtures::shared_fixtures("the Disney teapot's BC5 boundary residual")
    else {
        return;
    };
    let dir = shared.join("ptex/disney/teapot");
    let tmp = Scratch::new("bc-agree-teapot");
    check(
        "teapot (BC5)",
        Some(&dir.join("teapot.obj")),
        &dir.join("teapot.ptx"),
        &tmp.0,
        0.5,
    );
}
