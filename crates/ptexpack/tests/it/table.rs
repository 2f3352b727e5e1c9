//! The traverse table (DESIGN §4.3): every record matches the mesh adjacency (derived here from
//! the mesh, not read from the .ptx), and the stored rotation k maps points on each edge to the
//! same 3-D position on the neighbour (positions from the mesh geometry). For T-junctions the
//! half flags are checked the same way; the corner variant's diagonal records likewise.

use format::manifest::{edge_flags, CornersRecord, TraverseRecord};
use mesh::{self, Topology};
use ptexpack::settings::Runtime;

use crate::common::*;

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

/// §3.2 with the record's k: shift across edge e, then k quarter turns (u, v) → (1 − v, u).
fn across(e: usize, k: usize, (u, v): (f64, f64)) -> (f64, f64) {
    let (mut u, mut v) = match e {
        0 => (u, v + 1.0),
        1 => (u - 1.0, v),
        2 => (u, v - 1.0),
        _ => (u + 1.0, v),
    };
    for _ in 0..k {
        (u, v) = (1.0 - v, u);
    }
    (u, v)
}

fn edge_point(e: usize, t: f64) -> (f64, f64) {
    match e {
        0 => (t, 0.0),
        1 => (1.0, t),
        2 => (1.0 - t, 1.0),
        _ => (0.0, 1.0 - t),
    }
}

fn edge_param(e: usize, (u, v): (f64, f64)) -> f64 {
    match e {
        0 => u,
        1 => v,
        2 => 1.0 - u,
        _ => 1.0 - v,
    }
}

fn check(mesh_path: std::path::PathBuf, ptx: std::path::PathBuf) -> (usize, usize, usize) {
    let c = run(&settings(
        Some(mesh_path.clone()),
        ptx,
        &[Runtime::TraverseCorners],
    ));
    let m = mesh::load(&mesh_path).unwrap();
    let topo = Topology::quad(&m).unwrap();
    let t: Vec<TraverseRecord> = c
        .encoded
        .table("traverse")
        .and_then(|t| t.records())
        .expect("traverse table");
    let ct: Vec<CornersRecord> = c
        .encoded
        .table("corners")
        .and_then(|t| t.records())
        .expect("corners table");
    assert_eq!(t.len(), topo.faces.len());
    assert_eq!(ct.len(), topo.faces.len());
    let (mut edges, mut halves, mut diags) = (0, 0, 0);
    for (f, pf) in topo.faces.iter().enumerate() {
        let p = &c.plan.faces[f];
        assert_eq!((t[f].class, t[f].slice), (p.class, p.slice));
        let size = dist(bilerp(&pf.corners, 0.0, 0.0), bilerp(&pf.corners, 1.0, 1.0));
        for e in 0..4 {
            let r = t[f].edges[e];
            assert_eq!(r.face, pf.info.adjfaces[e], "face {f} edge {e}");
            if r.face < 0 {
                continue;
            }
            let g = r.face as usize;
            let q = &c.plan.faces[g];
            assert_eq!((r.class as u32, r.slice), (q.class, q.slice));
            let k = r.rot as usize;
            let flags = r.flags;
            let e2 = (e + k + 2) % 4;
            for &tt in &[0.1, 0.3, 0.45, 0.7, 0.9] {
                let pt = edge_point(e, tt);
                let want = bilerp(&pf.corners, pt.0, pt.1);
                let qn = across(e, k, pt);
                let sq = edge_param(e2, qn);
                let (face, s) = if flags & edge_flags::SUBFACE_HALF != 0 {
                    // First half: the named subface; second: its neighbour across (e2+3)%4.
                    if tt < 0.5 {
                        (g, 2.0 * sq - 1.0)
                    } else {
                        let ne = (e2 + 3) % 4;
                        let g2 = topo.faces[g].info.adjfaces[ne] as usize;
                        let e3 = (topo.faces[g].info.adjedge(ne) + 3) % 4;
                        let pt2 = edge_point(e3, 2.0 * sq);
                        let got = bilerp(&topo.faces[g2].corners, pt2.0, pt2.1);
                        assert!(
                            dist(got, want) < 1e-4 * size.max(1.0),
                            "face {f} edge {e} t {tt}: second half"
                        );
                        halves += 1;
                        continue;
                    }
                } else if flags & edge_flags::FIRST_HALF_OF_NEIGHBOUR != 0 {
                    (g, 0.5 * sq)
                } else if flags & edge_flags::SECOND_HALF_OF_NEIGHBOUR != 0 {
                    (g, 0.5 + 0.5 * sq)
                } else {
                    (g, sq)
                };
                if flags != 0 {
                    halves += 1;
                }
                let pe = edge_point(e2, s);
                let got = bilerp(&topo.faces[face].corners, pe.0, pe.1);
                // The mapped point must also lie on the neighbour's edge e2 (k names it).
                let on_edge = match e2 {
                    0 => qn.1.abs(),
                    1 => (qn.0 - 1.0).abs(),
                    2 => (qn.1 - 1.0).abs(),
                    _ => qn.0.abs(),
                };
                assert!(
                    on_edge < 1e-9,
                    "face {f} edge {e}: k={k} does not land on edge {e2}"
                );
                assert!(
                    dist(got, want) < 1e-4 * size.max(1.0),
                    "face {f} edge {e} t {tt}: k={k} maps to {got:?}, the mesh has {want:?}"
                );
                edges += 1;
            }
        }
        // Diagonals: the diagonal face's corner is this corner, and a point just beyond the
        // corner maps inside it near the same 3-D position.
        for cc in 0..4 {
            let link = ct[f].corners[cc];
            if link.face < 0 {
                continue;
            }
            let d = link.face as usize;
            let k = link.rot as usize;
            let dc = link.corner as usize;
            let cuv = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
            let dcorn = &topo.faces[d].corners;
            let a = bilerp(&pf.corners, cuv[cc].0, cuv[cc].1);
            let b = bilerp(dcorn, cuv[dc].0, cuv[dc].1);
            assert!(
                dist(a, b) < 1e-5 * size.max(1.0),
                "face {f} corner {cc}: diagonal corner elsewhere"
            );
            let eps = 1e-3;
            let out = (
                cuv[cc].0 + if cuv[cc].0 == 0.0 { -eps } else { eps },
                cuv[cc].1 + if cuv[cc].1 == 0.0 { -eps } else { eps },
            );
            let (mut du, mut dv) = (out.0 - cuv[cc].0, out.1 - cuv[cc].1);
            for _ in 0..k {
                (du, dv) = (-dv, du);
            }
            let p2 = (cuv[dc].0 + du, cuv[dc].1 + dv);
            assert!(
                p2.0 > 0.0 && p2.0 < 1.0 && p2.1 > 0.0 && p2.1 < 1.0,
                "face {f} corner {cc}: rot {k} leads outside"
            );
            diags += 1;
        }
    }
    (edges, halves, diags)
}

#[test]
fn traverse_records_match_the_mesh() {
    if shared_fixtures("checks the tables of reference meshes").is_none() {
        return;
    }
    for (name, mesh, ptx) in [
        (
            "cube_rgb8",
            generated("cube.obj"),
            generated("cube_rgb8.ptx"),
        ),
        (
            "house_subfaces_rgb8",
            generated("house.obj"),
            generated("house_subfaces_rgb8.ptx"),
        ),
        (
            "grid5_const_tiled_rgb8",
            generated("grid5.obj"),
            generated("grid5_const_tiled_rgb8.ptx"),
        ),
        (
            "nonquad",
            disney("nonquad", "nonquad.obj"),
            disney("nonquad", "nonquad.ptx"),
        ),
        (
            "teapot",
            disney("teapot", "teapot.obj"),
            disney("teapot", "teapot.ptx"),
        ),
    ] {
        let (e, h, d) = check(mesh, ptx);
        eprintln!(
            "{name}: {e} edge points mapped by k, {h} on T-junction halves, {d} diagonal corners"
        );
        assert!(e > 0);
    }
}

#[test]
fn corner_table_only_for_the_corner_variant() {
    if shared_fixtures("converts the reference cube").is_none() {
        return;
    }
    let c = run(&settings(
        Some(generated("cube.obj")),
        generated("cube_rgb8.ptx"),
        &[Runtime::Traverse],
    ));
    assert!(c.encoded.table("traverse").is_some());
    assert!(c.encoded.table("corners").is_none());
    assert!(c.encoded.arrays.iter().all(|a| a.name.starts_with("cell_")));
}
