//! Levels ≥ 1 of the corner-sampled data (DESIGN §4.2): baked offline through the shared
//! mapping, so for a face baked from a linear function every level reproduces that function at
//! its texel centres' mapped positions uv_j = ((j + ½)·N/2^(u−L) − ½)/(N − 1) (interior
//! texels, whose box stays a texel away from the edge) within the storage precision.

use mesh::Mesh;
use ptex::format::Res;
use ptexpack::encode::ArrayKind;
use ptexpack::settings::{FloatFormat, Runtime};
use testkit::Scratch;

use crate::common::*;

fn lin(uv: [f64; 2]) -> [f64; 3] {
    [
        0.2 + 0.5 * uv[0] + 0.3 * uv[1],
        0.9 - 0.6 * uv[0],
        0.1 + 0.7 * uv[1],
    ]
}

#[test]
fn levels_reproduce_a_linear_function() {
    let dir = Scratch::new("convert_levels");
    let mesh = Mesh::from_polygons(
        vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        &[vec![0, 1, 2, 3]],
    )
    .unwrap();
    let ptx = write_baked(&dir, &mesh, &[Res::new(6, 5)], &|_, uv, _| lin(uv));
    let mut s = settings(None, ptx, &[Runtime::Discard]);
    s.float_format = FloatFormat::F32;
    let c = run(&s);
    let levels = array_of(&c, ArrayKind::Corner, 0).levels.len();
    let (u, v) = (64usize, 32usize);
    let (nu, nv) = (u + 1, v + 1);
    let (mut checked, mut max_err) = (0, 0f64);
    for l in 1..levels {
        let im = face_image(&c, ArrayKind::Corner, 0, l);
        let centre = |j: usize, w: usize, n: usize| {
            ((j as f64 + 0.5) * n as f64 / w as f64 - 0.5) / (n - 1) as f64
        };
        let half = |w: usize, n: usize| 0.5 * n as f64 / (w as f64 * (n - 1) as f64);
        for y in 0..im.h {
            for x in 0..im.w {
                let (cu, cv) = (centre(x, im.w, nu), centre(y, im.h, nv));
                let (hu, hv) = (half(im.w, nu), half(im.h, nv));
                // Interior: the box keeps a texel away from the face edge.
                let inside = |c: f64, h: f64, n: usize| {
                    c - h >= 1.0 / n as f64 && c + h <= 1.0 - 1.0 / n as f64
                };
                if !(inside(cu, hu, u) && inside(cv, hv, v)) {
                    continue;
                }
                let want = lin([cu, cv]);
                let got = im.at(x, y);
                for q in 0..3 {
                    let e = (got[q] as f64 - want[q]).abs();
                    max_err = max_err.max(e);
                    assert!(
                        e < 2e-6,
                        "level {l} texel ({x},{y}) ch {q}: {} vs {}",
                        got[q],
                        want[q]
                    );
                }
                checked += 1;
            }
        }
    }
    eprintln!(
        "{} levels >= 1, {checked} interior texels, max error {max_err:.2e}",
        levels - 1
    );
    assert!(checked > 100);
}

/// At an edge the two faces share, an edge texel's box reaches half a fine cell across into
/// the neighbour's signal, so levels ≥ 1 reproduce a linear function at the texel's own
/// centre there too; on a mesh border the box stops at the face, and the texel holds the
/// function at the clipped box's centre (the Ptex filters' border rule).
#[test]
fn edge_texels_of_levels_filter_across_shared_edges_and_stop_at_borders() {
    let dir = Scratch::new("convert_levels_edges");
    // Two unit quads side by side: world x = face + u, y = v in both frames.
    let mesh = Mesh::from_polygons(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        &[vec![0, 1, 4, 5], vec![1, 2, 3, 4]],
    )
    .unwrap();
    let g = |x: f64, y: f64| [0.1 + 0.4 * x, 0.8 - 0.3 * x + 0.1 * y, 0.2 + 0.2 * y];
    let ptx = write_baked(&dir, &mesh, &[Res::new(5, 5); 2], &|_, _, p| g(p[0], p[1]));
    let mut s = settings(None, ptx, &[Runtime::Discard]);
    s.float_format = FloatFormat::F32;
    let c = run(&s);
    let levels = array_of(&c, ArrayKind::Corner, 0).levels.len();
    let n = 32usize;
    let nn = n + 1;
    let (mut shared, mut border) = (0, 0);
    for f in 0..2 {
        for l in 1..levels {
            let im = face_image(&c, ArrayKind::Corner, f, l);
            let centre = |j: usize| ((j as f64 + 0.5) * nn as f64 / im.w as f64 - 0.5) / n as f64;
            let half = 0.5 * nn as f64 / (im.w as f64 * n as f64);
            for y in 0..im.h {
                let cv = centre(y);
                // Rows whose box stays inside the face along v (v = 0 and 1 are borders).
                if cv - half < 1.0 / n as f64 || cv + half > 1.0 - 1.0 / n as f64 {
                    continue;
                }
                for (x, at_shared) in [(0, f == 1), (im.w - 1, f == 0)] {
                    let c = centre(x);
                    let cu = if at_shared {
                        shared += 1;
                        c
                    } else {
                        border += 1;
                        // The box [c − half, c + half] clipped to [0, 1].
                        0.5 * ((c - half).max(0.0) + (c + half).min(1.0))
                    };
                    let want = g(f as f64 + cu, cv);
                    let got = im.at(x, y);
                    for q in 0..3 {
                        let e = (got[q] as f64 - want[q]).abs();
                        assert!(
                            e < 2e-6,
                            "face {f} level {l} texel ({x},{y}) ch {q} ({}): {} vs {}",
                            if at_shared { "shared edge" } else { "border" },
                            got[q],
                            want[q]
                        );
                    }
                }
            }
        }
    }
    eprintln!("{shared} shared-edge and {border} border texels checked");
    assert!(shared > 20 && border > 20);
}
