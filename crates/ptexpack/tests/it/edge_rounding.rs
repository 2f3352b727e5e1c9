//! Mixed-resolution edges of the corner-sampled level 0 after storage (DESIGN §4.2): along an
//! edge between a finer and a coarser face, the finer face's stored samples are its
//! piecewise-linear edge function; the coarser face's stored samples define its own. Both
//! must agree at the finer side's sample positions within half a storage step — the rounding
//! of the finer sample itself, which is all that is left when the finer side interpolates the
//! values the coarser side really stores. The edges are found from the Ptex adjacency and
//! the stored rows read from the written KTX2 files.

use ptex::format::{DataType, Res};
use ptexpack::convert::Converted;
use ptexpack::encode::ArrayKind;
use ptexpack::plan::TexelFormat;
use ptexpack::settings::{FloatFormat, Runtime};
use testkit::source;
use testkit::Scratch;

use crate::common::*;
use source::*;

/// Stored samples of edge e of a face's corner-sampled level 0, in edge-parameter order
/// (t = i/n from the edge's start corner, §3.2 frame).
fn edge_row(img: &FaceImage, e: usize) -> Vec<[f32; 4]> {
    let (w, h) = (img.w - 1, img.h - 1);
    let n = if e.is_multiple_of(2) { w } else { h };
    (0..=n)
        .map(|i| {
            let (x, y) = match e {
                0 => (i, 0),
                1 => (w, i),
                2 => (w - i, h),
                _ => (0, h - i),
            };
            img.at(x, y)
        })
        .collect()
}

/// One storage step at value x: 1/255 for unorm8, the f16 spacing in x's binade for f16.
fn step(fmt: TexelFormat, x: f64) -> f64 {
    match fmt {
        TexelFormat::Rgba8Unorm => 1.0 / 255.0,
        TexelFormat::Rgba16Float => {
            let a = x.abs();
            if a < 2f64.powi(-14) {
                2f64.powi(-24)
            } else {
                2f64.powi(a.log2().floor() as i32 - 10)
            }
        }
        other => panic!("step: no test format {other:?}"),
    }
}

/// The largest gap over every mixed-resolution edge, in storage steps at the coarser side's
/// value, and how many edges and fine samples were measured.
fn max_gap(c: &Converted) -> (f64, usize, usize) {
    let fmt = c.plan.format;
    let imgs: Vec<FaceImage> = (0..c.set.faces.len())
        .map(|f| face_image(c, ArrayKind::Corner, f, 0))
        .collect();
    let (mut worst, mut edges, mut samples) = (0f64, 0, 0);
    for (f, face) in c.set.faces.iter().enumerate() {
        for e in 0..4 {
            let g = face.info.adjfaces[e];
            if g < 0 {
                continue;
            }
            let (g, e2) = (g as usize, face.info.adjedge(e));
            let a = edge_row(&imgs[f], e);
            // The neighbour runs the shared edge the other way (§3.2).
            let mut b = edge_row(&imgs[g], e2);
            b.reverse();
            if a.len() <= b.len() {
                continue; // measured once, from the finer side
            }
            let (fine, coarse) = (a, b);
            let (nf, nc) = (fine.len() - 1, coarse.len() - 1);
            edges += 1;
            for (i, got) in fine.iter().enumerate() {
                let x = i as f64 * nc as f64 / nf as f64;
                let k = (x.floor() as usize).min(nc - 1);
                let fr = x - k as f64;
                for q in 0..4 {
                    let (p0, p1) = (coarse[k][q] as f64, coarse[k + 1][q] as f64);
                    let want = p0 + (p1 - p0) * fr;
                    let gap = (got[q] as f64 - want).abs() / step(fmt, want);
                    worst = worst.max(gap);
                }
                samples += 1;
            }
        }
    }
    (worst, edges, samples)
}

/// Smooth paint with per-texel noise, so that the agreed knots land anywhere between codes.
fn paint(f: usize, i: usize, j: usize, _uv: [f64; 2], p: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = p;
    [
        0.5 + 0.3 * (5.0 * x + 2.0 * y + z).sin() + 0.1 * noise(f, i, j, 0),
        0.5 + 0.3 * (4.0 * y - 3.0 * z).cos() + 0.1 * noise(f, i, j, 1),
        0.5 + 0.3 * (2.0 * z + x * y).sin() + 0.1 * noise(f, i, j, 2),
    ]
}

#[test]
fn finer_side_is_within_half_a_step_of_the_coarser_side() {
    let dir = Scratch::new("convert_edge_rounding");
    // The example cube (every rotation, ratios 1 to 8) and a grid whose neighbours differ by
    // 2× and 4× along and across their edges.
    let (cube, cube_res) = ptexpack::input::synth::example_cube().unwrap();
    let grid = rotated_grid(4, 4, &|f| (f * 3 + f / 4) % 4);
    let grid_res: Vec<Res> = (0..16)
        .map(|f| match (f * 5) % 4 {
            0 => Res::new(4, 4),
            1 => Res::new(2, 4),
            2 => Res::new(5, 3),
            _ => Res::new(3, 5),
        })
        .collect();
    let (mut total_edges, mut failed) = (0, Vec::new());
    for (dt, tag) in [(DataType::U8, "u8"), (DataType::U16, "u16")] {
        for (mesh, res, name) in [(&cube, &cube_res, "cube"), (&grid, &grid_res, "grid")] {
            let ptx = write_source(&dir, &format!("{name}_{tag}.ptx"), mesh, res, dt, &paint);
            let mut s = settings(None, ptx, &[Runtime::Discard]);
            s.float_format = FloatFormat::F16;
            let c = run(&s);
            let (gap, edges, samples) = max_gap(&c);
            eprintln!(
                "{name} {tag} ({:?}): {edges} mixed-resolution edges, {samples} fine samples, \
                 max gap {gap:.3} storage steps",
                c.plan.format
            );
            // Half a step, and what the converter's f32 arithmetic may add at a tie.
            if gap > 0.5 + 1e-3 {
                failed.push(format!("{name} {tag}: gap {gap:.3} steps > 0.5"));
            }
            total_edges += edges;
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
    assert!(
        total_edges > 20,
        "{total_edges} mixed-resolution edges measured"
    );
}
