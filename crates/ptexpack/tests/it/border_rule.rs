//! Mesh borders follow the Ptex border rule (DESIGN §7.2, ptex::signal): the Ptex filters drop
//! the part of a kernel beyond a border and renormalise, so the asset's signal is constant from
//! the edge texel's centre out to the border. The corner-sampled boundary samples on a mesh
//! border must reproduce that signal as closely as the samples inside the face reproduce it
//! there; with the edge cells extrapolated linearly beyond the border they sat half a texel's
//! slope away from it (16× the interior samples' error on the smooth source here).

use ptex::format::{DataType, Res};
use ptex::read::PtexReader;
use ptex::signal::AssetSignal;
use ptexpack::encode::ArrayKind;
use ptexpack::settings::{FloatFormat, Runtime};
use testkit::source;
use testkit::Scratch;

use crate::common::*;
use source::*;

/// A smooth signal over the grid (world space), sloped across every border.
fn smooth(_f: usize, _i: usize, _j: usize, _uv: [f64; 2], p: [f64; 3]) -> [f64; 3] {
    let (x, y) = (p[0], p[1]);
    [
        0.5 + 0.4 * (5.0 * x + 1.0).sin() * (3.0 * y).cos(),
        0.2 + 0.6 * x * y,
        0.5 + 0.3 * (7.0 * y - 2.0 * x).sin(),
    ]
}

#[test]
fn border_samples_match_the_signal_as_well_as_interior_samples_do() {
    let dir = Scratch::new("convert_border_rule");
    let mesh = rotated_grid(3, 3, &|f| (f * 3) % 4);
    let res: Vec<Res> = (0..9)
        .map(|f| [Res::new(4, 4), Res::new(5, 4), Res::new(4, 5)][f % 3])
        .collect();
    let ptx = write_source(&dir, "grid.ptx", &mesh, &res, DataType::F32, &smooth);
    let mut s = settings(None, ptx.clone(), &[Runtime::Discard]);
    s.float_format = FloatFormat::F32;
    let c = run(&s);
    let tex = PtexReader::open(&ptx).expect("reads back");
    let sig = AssetSignal::new(&tex);
    let adjacent = |f: usize, e: usize| tex.face_info(f).expect("face").adjfaces[e] >= 0;
    // Mean |sample − signal| over the boundary samples of mesh-border edges (vertices left
    // out: several faces meet there) and over the samples one or more rows inside.
    let (mut border, mut nb, mut inner, mut ni) = (0f64, 0usize, 0f64, 0usize);
    let mut out = [0f32; 3];
    for f in 0..9 {
        let im = face_image(&c, ArrayKind::Corner, f, 0);
        let (w, h) = (im.w, im.h);
        for j in 0..h {
            for i in 0..w {
                let (u, v) = (i as f32 / (w - 1) as f32, j as f32 / (h - 1) as f32);
                sig.eval(f, u, v, &mut out).expect("signal");
                let got = im.at(i, j);
                let err = (0..3)
                    .map(|k| (got[k] - out[k]).abs() as f64)
                    .fold(0.0, f64::max);
                // Edge e of the face: 0 v = 0, 1 u = 1, 2 v = 1, 3 u = 0.
                let on = [j == 0, i == w - 1, j == h - 1, i == 0];
                let edges = on.iter().filter(|&&x| x).count();
                if edges == 1 {
                    let e = on.iter().position(|&x| x).expect("one edge");
                    if !adjacent(f, e) {
                        border += err;
                        nb += 1;
                    }
                } else if edges == 0 {
                    inner += err;
                    ni += 1;
                }
            }
        }
    }
    let (border, inner) = (border / nb as f64, inner / ni as f64);
    eprintln!(
        "mean |sample - signal|: mesh-border edges {border:.6} ({nb}), inside {inner:.6} ({ni})"
    );
    assert!(nb > 100 && ni > 1000, "{nb} {ni}");
    assert!(
        inner > 0.0,
        "the corner samples are not the cells' bilinear values"
    );
    assert!(
        border <= 1.5 * inner,
        "border samples {border} against {inner} inside"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
