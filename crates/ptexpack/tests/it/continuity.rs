//! Continuity of the discard (Purnomo corner-sampled) level 0 (DESIGN §4.2): for every shared
//! edge, the two faces' stored boundary samples at the coarser side's positions are identical
//! and the finer side's others equal the linear interpolation within one unit of the storage
//! precision; at every vertex all corner samples are identical. Edges and vertices are found
//! here from the mesh (polygon vertex lists and the subface rule), independently of the
//! converter's own link code.

use std::collections::HashMap;

use mesh::{self, Topology};
use ptexpack::encode::ArrayKind;
use ptexpack::settings::Runtime;

use crate::common::*;

/// A point of the surface that face corners can sit on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Point {
    Vertex(u32),
    Midpoint(u32, u32),
    Centre(u32),
}

fn mid(a: u32, b: u32) -> Point {
    Point::Midpoint(a.min(b), a.max(b))
}

/// Corner c's point of every Ptex face (quads: the polygon's vertices; subface i of polygon P:
/// P[i], m(i,i+1), centre, m(i−1,i)).
pub(crate) fn corner_points(mesh: &mesh::Mesh, topo: &Topology) -> Vec<[Point; 4]> {
    topo.faces
        .iter()
        .map(|pf| {
            let p = mesh.polygon(pf.polygon as usize);
            match pf.subface {
                None => [0, 1, 2, 3].map(|c| Point::Vertex(p[c])),
                Some(i) => {
                    let n = p.len();
                    let i = i as usize;
                    [
                        Point::Vertex(p[i]),
                        mid(p[i], p[(i + 1) % n]),
                        Point::Centre(pf.polygon),
                        mid(p[(i + n - 1) % n], p[i]),
                    ]
                }
            }
        })
        .collect()
}

/// Texel coordinates of sample i of edge e on a (w+1) × (h+1) corner grid.
fn edge_xy(w: usize, h: usize, e: usize, i: usize) -> (usize, usize) {
    match e {
        0 => (i, 0),
        1 => (w, i),
        2 => (w - i, h),
        _ => (0, h - i),
    }
}

struct Stats {
    edges: usize,
    coarse_checked: usize,
    fine_checked: usize,
    max_fine_err: f32,
    vertices: usize,
}

fn check(mesh_path: std::path::PathBuf, ptx: std::path::PathBuf) -> Stats {
    check_with(mesh_path, ptx, None)
}

fn check_with(
    mesh_path: std::path::PathBuf,
    ptx: std::path::PathBuf,
    max_res: Option<u32>,
) -> Stats {
    let mut s = settings(Some(mesh_path.clone()), ptx.clone(), &[Runtime::Discard]);
    s.max_res = max_res;
    let c = run(&s);
    let m = mesh::load(&mesh_path).unwrap();
    let topo = Topology::quad(&m).unwrap();
    let points = corner_points(&m, &topo);
    let n = c.set.faces.len();
    let imgs: Vec<_> = (0..n)
        .map(|f| face_image(&c, ArrayKind::Corner, f, 0))
        .collect();
    // One unit of the storage precision at a value (f16: one ulp there).
    let fmt = c.plan.format;
    let mut st = Stats {
        edges: 0,
        coarse_checked: 0,
        fine_checked: 0,
        max_fine_err: 0.0,
        vertices: 0,
    };

    // An edge piece: face f's edge e over [a, b] (of its edge parameter) against face g's
    // edge e2 over [1, 0] (reversed): the shared positions must match.
    let mut piece = |f: usize, e: usize, a: f64, b: f64, g: usize, e2: usize| {
        let (fi, gi) = (&imgs[f], &imgs[g]);
        let nf = if e.is_multiple_of(2) {
            fi.w - 1
        } else {
            fi.h - 1
        };
        let ng = if e2.is_multiple_of(2) {
            gi.w - 1
        } else {
            gi.h - 1
        };
        // Intervals of each side within the piece.
        let (pf, pg) = (nf as f64 * (b - a), ng as f64);
        let coarse = pf.min(pg);
        st.edges += 1;
        let sample_f = |t: f64| {
            let i = (a + t * (b - a)) * nf as f64;
            (i.round() as usize, (i - i.round()).abs() < 1e-9)
        };
        let sample_g = |t: f64| {
            let i = (1.0 - t) * ng as f64;
            (i.round() as usize, (i - i.round()).abs() < 1e-9)
        };
        let kn = coarse.max(1.0) as usize;
        // Coarse positions (only where both sides have samples).
        let mut knots = Vec::new();
        for k in 0..=kn {
            let t = k as f64 / kn as f64;
            let (i, okf) = sample_f(t);
            let (j, okg) = sample_g(t);
            let (xf, yf) = edge_xy(fi.w - 1, fi.h - 1, e, i);
            let (xg, yg) = edge_xy(gi.w - 1, gi.h - 1, e2, j);
            if okf && okg {
                assert_eq!(
                    fi.raw_at(xf, yf),
                    gi.raw_at(xg, yg),
                    "face {f} edge {e} vs face {g} edge {e2} at t={t}"
                );
                st.coarse_checked += 1;
            }
            knots.push(if okg { gi.at(xg, yg) } else { fi.at(xf, yf) });
        }
        // The finer side's other samples: the linear interpolation of the knots.
        for (side, w, h, ed, cnt, map) in [
            (fi, fi.w - 1, fi.h - 1, e, pf, 0),
            (gi, gi.w - 1, gi.h - 1, e2, pg, 1),
        ] {
            if cnt <= kn as f64 {
                continue;
            }
            let total = if ed % 2 == 0 { w } else { h };
            for s in 0..=cnt as usize {
                let t = s as f64 / cnt;
                let idx = if map == 0 {
                    ((a + t * (b - a)) * total as f64).round() as usize
                } else {
                    ((1.0 - t) * total as f64).round() as usize
                };
                let tau = t * kn as f64;
                let k = (tau.floor() as usize).min(kn - 1);
                let fr = (tau - k as f64) as f32;
                let (x, y) = edge_xy(w, h, ed, idx);
                let got = side.at(x, y);
                for q in 0..4 {
                    let want = knots[k][q] + (knots[k + 1][q] - knots[k][q]) * fr;
                    let err = (got[q] - want).abs();
                    st.max_fine_err = st.max_fine_err.max(err);
                    assert!(
                        err <= fmt.unit(want) * 1.0001 + 1e-6,
                        "face {f}/{g} (edges {e}/{e2}, piece {a}..{b}): fine sample {s} channel {q}: {got:?} vs {want}; knots {knots:?}; side samples {:?}",
                        (0..=total).map(|i| { let (x, y) = edge_xy(w, h, ed, i); side.at(x, y)[q] }).collect::<Vec<_>>()
                    );
                }
                st.fine_checked += 1;
            }
        }
    };

    for f in 0..n {
        let fi = &c.set.faces[f].info;
        for e in 0..4 {
            let g = fi.adjfaces[e];
            if g < 0 {
                continue;
            }
            let (g, e2) = (g as usize, fi.adjedge(e));
            let gi = &c.set.faces[g].info;
            match (fi.is_subface(), gi.is_subface()) {
                (false, true) => {
                    piece(f, e, 0.0, 0.5, g, e2);
                    let ne = (e2 + 3) % 4;
                    let g2 = gi.adjfaces[ne] as usize;
                    let e3 = (gi.adjedge(ne) + 3) % 4;
                    piece(f, e, 0.5, 1.0, g2, e3);
                }
                (true, false) => {}
                _ => {
                    if (f, e) < (g, e2) {
                        piece(f, e, 0.0, 1.0, g, e2);
                    }
                }
            }
        }
    }

    // Vertices: every corner sample at one point identical.
    let mut at: HashMap<Point, Vec<u8>> = HashMap::new();
    for f in 0..n {
        let im = &imgs[f];
        let (w, h) = (im.w - 1, im.h - 1);
        for (k, &(x, y)) in [(0, 0), (w, 0), (w, h), (0, h)].iter().enumerate() {
            let raw = im.raw_at(x, y).to_vec();
            match at.get(&points[f][k]) {
                Some(r) => assert_eq!(r, &raw, "face {f} corner {k} at {:?}", points[f][k]),
                None => {
                    at.insert(points[f][k], raw);
                    st.vertices += 1;
                }
            }
        }
    }
    st
}

fn report(name: &str, s: &Stats) {
    eprintln!(
        "{name}: {} edge pieces, {} coarse samples identical, {} fine samples within 1 unit (max \
         {:.2e}), {} vertices agree",
        s.edges, s.coarse_checked, s.fine_checked, s.max_fine_err, s.vertices
    );
}

#[test]
fn generated_fixtures_are_continuous() {
    if shared_fixtures("converts the reference-library fixtures").is_none() {
        return;
    }
    for (mesh, ptx) in [
        ("cube.obj", "cube_rgb8.ptx"),
        ("house.obj", "house_subfaces_rgb8.ptx"),
        ("grid5.obj", "grid5_const_tiled_rgb8.ptx"),
    ] {
        let s = check(generated(mesh), generated(ptx));
        report(ptx, &s);
        assert!(s.edges > 0 && s.vertices > 0);
    }
}

#[test]
fn disney_fixtures_are_continuous() {
    if shared_fixtures("converts the Disney sample files").is_none() {
        return;
    }
    for d in ["nonquad", "teapot"] {
        let s = check(
            disney(d, &format!("{d}.obj")),
            disney(d, &format!("{d}.ptx")),
        );
        report(d, &s);
        assert!(s.edges > 0 && s.vertices > 0);
    }
}

#[test]
fn budgeted_and_float_outputs_are_continuous() {
    if shared_fixtures("converts reference-library fixtures under budgets").is_none() {
        return;
    }
    // Planned resolutions below the source's (ghosts from finer source texels), and a half
    // float source with alpha (RGBA16F, premultiplied colour).
    let s = check_with(
        generated("house.obj"),
        generated("house_subfaces_rgb8.ptx"),
        Some(4),
    );
    report("house_subfaces_rgb8 --max-res 4", &s);
    let s = check_with(
        generated("grid5.obj"),
        generated("grid5_const_tiled_rgb8.ptx"),
        Some(8),
    );
    report("grid5_const_tiled_rgb8 --max-res 8", &s);
    let s = check(generated("cube.obj"), generated("cube_rgba_f16.ptx"));
    report("cube_rgba_f16", &s);
}
