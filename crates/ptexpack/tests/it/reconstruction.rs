//! Reconstruction accuracy of the corner-sampled level 0 (DESIGN §4.2): faces baked from a
//! known smooth function (texel = area average) are converted, and the corner samples' error
//! against the function's point values at the sample positions is measured for each kernel.
//! The default must be at most half the error of the 2×2-average construction. Samples on the
//! mesh border are left out: there the samples keep the Ptex border rule (the asset's signal is
//! flat across the outer half texel), not the baking function's continuation
//! (border_rule.rs checks them against the Ptex signal).

use ptex::format::Res;
use ptexpack::encode::ArrayKind;
use ptexpack::input::synth::grid_mesh;
use ptexpack::settings::{FloatFormat, Reconstruction, Runtime};
use testkit::Scratch;

use crate::common::*;

fn signal(p: [f64; 3]) -> [f64; 3] {
    let [x, y, _] = p;
    [
        0.5 + 0.4 * (9.0 * x + 2.0).sin() * (7.0 * y - 1.0).cos(),
        0.5 + 0.3 * (11.0 * y - 4.0 * x).sin(),
        0.2 + 0.6 * x * y,
    ]
}

/// Mean and max absolute error of the corner samples off the mesh border (all channels, all
/// faces), and the mean over interior samples only.
fn error(k: Reconstruction, ptx: &std::path::Path) -> (f64, f64, f64) {
    let mut s = settings(None, ptx.to_path_buf(), &[Runtime::Discard]);
    s.float_format = FloatFormat::F32;
    s.reconstruction = k;
    let c = run(&s);
    let (mut sum, mut n, mut max) = (0f64, 0usize, 0f64);
    let (mut isum, mut ni) = (0f64, 0usize);
    for f in 0..c.set.faces.len() {
        let im = face_image(&c, ArrayKind::Corner, f, 0);
        let (w, h) = (im.w - 1, im.h - 1);
        for y in 0..=h {
            for x in 0..=w {
                let p = bilerp(
                    &c.set.faces[f].corners,
                    x as f64 / w as f64,
                    y as f64 / h as f64,
                );
                // The grid covers [0, 1]²: its border is the mesh border.
                if p[..2]
                    .iter()
                    .any(|&c| c.abs() < 1e-9 || (c - 1.0).abs() < 1e-9)
                {
                    continue;
                }
                let want = signal(p);
                let got = im.at(x, y);
                for q in 0..3 {
                    let e = (got[q] as f64 - want[q]).abs();
                    sum += e;
                    if x > 0 && y > 0 && x < w && y < h {
                        isum += e;
                        ni += 1;
                    }
                    max = max.max(e);
                    n += 1;
                }
            }
        }
    }
    (sum / n as f64, max, isum / ni as f64)
}

#[test]
fn sharper_kernel_halves_the_error_of_the_2x2_average() {
    let dir = Scratch::new("convert_reconstruction");
    // A 4×4 grid over [0,1]² with mixed resolutions (16², 8×16, 32×8) so that ghosts come
    // from coarser and finer neighbours.
    let mesh = grid_mesh(16).unwrap();
    let res: Vec<Res> = (0..16)
        .map(|i| match i % 3 {
            0 => Res::new(4, 4),
            1 => Res::new(3, 4),
            _ => Res::new(5, 3),
        })
        .collect();
    let ptx = write_baked(&dir, &mesh, &res, &|_, _, p| signal(p));
    let (box2, box2_max, box2_in) = error(Reconstruction::Box2, &ptx);
    let (cr, cr_max, cr_in) = error(Reconstruction::CatmullRom, &ptx);
    let (ca, ca_max, ca_in) = error(Reconstruction::CellAverage, &ptx);
    eprintln!(
        "corner-sample error vs point values (mean / max / interior mean): 2x2 average \
         {box2:.3e} / {box2_max:.3e} / {box2_in:.3e}; Catmull-Rom {cr:.3e} / {cr_max:.3e} / \
         {cr_in:.3e} ({:.0}% of 2x2); cell-average cubic {ca:.3e} / {ca_max:.3e} / {ca_in:.3e} \
         ({:.0}%)",
        100.0 * cr / box2,
        100.0 * ca / box2
    );
    let default = error(Reconstruction::default(), &ptx).0;
    assert!(default <= 0.5 * box2, "default {default} vs 2x2 {box2}");
    // Away from edges (where mixed-resolution edges pay the C0 price on both kernels alike)
    // the gain is larger still.
    assert!(ca_in <= 0.25 * box2_in, "interior {ca_in} vs 2x2 {box2_in}");
    assert!(cr < box2);
}
