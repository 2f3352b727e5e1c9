//! Shared by the mesh tests: fixture paths and the adjacency properties every derived
//! topology must have (symmetry; DESIGN.md §3.2's edge map lands on the same 3-D point).
#![allow(dead_code)]

use std::path::PathBuf;

use mesh::Topology;
use ptex::format::{FaceInfo, MeshType};

/// A test that reads `fixtures()` calls this first: `None` (after a line saying the test skips)
/// where the fixtures are missing; a panic instead under CI.
pub fn shared_fixtures(why: &str) -> Option<PathBuf> {
    testkit::fixtures::shared_fixtures(why)
}

/// `../shared/fixtures`; see [`shared_fixtures`].
pub fn fixtures() -> PathBuf {
    testkit::fixtures::shared_dir()
}

pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn adj(info: &FaceInfo, e: usize) -> Option<(usize, usize)> {
    (info.adjfaces[e] >= 0).then(|| (info.adjfaces[e] as usize, info.adjedge(e)))
}

/// Every adjacency points back (ptex-format.md §15.2): equal kinds point at each other; a
/// quad points at the first subface met counter-clockwise (edge 3), whose sibling (across its
/// edge 2) covers the other half with its edge 0; a subface's quad neighbour points back at
/// it or at that sibling.
pub fn check_symmetry(t: &Topology) -> Vec<String> {
    let mut errs = Vec::new();
    let n = t.faces.len();
    let edges = if t.mesh_type == MeshType::Triangle {
        3
    } else {
        4
    };
    for (f, face) in t.faces.iter().enumerate() {
        let fi = &face.info;
        if t.mesh_type == MeshType::Triangle && (fi.adjfaces[3] != -1 || fi.adjedge(3) != 0) {
            errs.push(format!("triangle face {f}: edge 3 is not empty"));
        }
        for e in 0..edges {
            let Some((g, ge)) = adj(fi, e) else { continue };
            if g >= n {
                errs.push(format!("face {f} edge {e}: neighbour {g} out of range"));
                continue;
            }
            let gi = &t.faces[g].info;
            let back = adj(gi, ge);
            let ok = match (fi.is_subface(), gi.is_subface()) {
                (false, true) => {
                    let sibling = adj(gi, 2);
                    ge == 3
                        && back == Some((f, e))
                        && sibling.is_some_and(|(s, se)| {
                            se == 1
                                && t.faces[s].info.is_subface()
                                && adj(&t.faces[s].info, 0) == Some((f, e))
                        })
                }
                (true, false) => {
                    let next = adj(fi, 1).map(|(s, _)| s);
                    (e == 3 && back == Some((f, e)))
                        || (e == 0 && next.is_some_and(|s| back == Some((s, 3))))
                }
                _ => back == Some((f, e)),
            };
            if !ok {
                errs.push(format!(
                    "face {f} edge {e} → ({g}, {ge}) but that edge → {back:?}"
                ));
            }
        }
    }
    errs
}

fn bilerp(c: &[[f32; 3]; 4], (u, v): (f64, f64)) -> [f64; 3] {
    let w = [(1.0 - u) * (1.0 - v), u * (1.0 - v), u * v, (1.0 - u) * v];
    let mut p = [0.0; 3];
    for (k, wk) in w.iter().enumerate() {
        for (i, pi) in p.iter_mut().enumerate() {
            *pi += wk * c[k][i] as f64;
        }
    }
    p
}

/// (s, d): s along edge e in its direction (0 at its start corner), d the distance beyond it.
fn to_edge(e: usize, (u, v): (f64, f64)) -> (f64, f64) {
    match e {
        0 => (u, -v),
        1 => (v, u - 1.0),
        2 => (1.0 - u, v - 1.0),
        _ => (1.0 - v, -u),
    }
}

fn from_edge(e: usize, s: f64, d: f64) -> (f64, f64) {
    match e {
        0 => (s, -d),
        1 => (1.0 + d, s),
        2 => (1.0 - s, 1.0 + d),
        _ => (-d, 1.0 - s),
    }
}

/// DESIGN.md §3.2: shift across edge e, then rotate by (e′ − e + 2) mod 4 quarter turns.
pub fn cross_edge(e: usize, e2: usize, (u, v): (f64, f64)) -> (f64, f64) {
    let (mut u, mut v) = match e {
        0 => (u, v + 1.0),
        1 => (u - 1.0, v),
        2 => (u, v - 1.0),
        _ => (u + 1.0, v),
    };
    for _ in 0..(e2 + 4 - e + 2) % 4 {
        (u, v) = (1.0 - v, u);
    }
    (u, v)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// For quad-mesh topologies: points on (d = 0) and just beyond (d > 0) every edge map, by the
/// §3.2 rule, to the same 3-D point on the neighbour (bilinear over its corners) and into the
/// neighbour's square. Between a quad and a subface the quad's half edge is scaled to the
/// subface's edge first (the filter's view of a subface as a quadrant of a virtual quad of
/// twice its resolution, PtexSeparableFilter.cpp:96-105, 224-247).
/// For triangle meshes: the shared edge's end points agree, reversed.
pub fn check_edge_map(t: &Topology) -> Vec<String> {
    let mut errs = Vec::new();
    let mut extent = 0.0f64;
    for f in &t.faces {
        for c in &f.corners {
            extent = extent.max(c.iter().map(|x| x.abs() as f64).fold(0.0, f64::max));
        }
    }
    let tol = 1e-5 * extent.max(1.0);
    if t.mesh_type == MeshType::Triangle {
        for (f, face) in t.faces.iter().enumerate() {
            for e in 0..3 {
                let Some((g, ge)) = adj(&face.info, e) else {
                    continue;
                };
                let (a, b) = (face.corners[e], face.corners[(e + 1) % 3]);
                let gc = &t.faces[g].corners;
                let (c, d) = (gc[ge], gc[(ge + 1) % 3]);
                if a != d || b != c {
                    errs.push(format!(
                        "triangle {f} edge {e} and {g} edge {ge} do not share end points"
                    ));
                }
            }
        }
        return errs;
    }
    for (f, face) in t.faces.iter().enumerate() {
        for e in 0..4 {
            let Some((g, ge)) = adj(&face.info, e) else {
                continue;
            };
            for &s in &[0.0, 0.1, 0.25, 0.37, 0.5, 0.63, 0.8, 0.95, 1.0] {
                for &d in &[0.0, 0.02] {
                    let p = from_edge(e, s, d);
                    let (target, q) = match (face.info.is_subface(), t.faces[g].info.is_subface()) {
                        (false, true) => {
                            // First half along the quad's edge: the subface it points at.
                            if s < 0.5 || (s == 0.5 && d == 0.0) {
                                (g, cross_edge(e, ge, from_edge(e, 2.0 * s, 2.0 * d)))
                            } else {
                                let Some((g2, _)) = adj(&t.faces[g].info, 2) else {
                                    errs.push(format!(
                                        "face {f} edge {e}: subface {g} has no sibling"
                                    ));
                                    continue;
                                };
                                (g2, cross_edge(e, 0, from_edge(e, 2.0 * s - 1.0, 2.0 * d)))
                            }
                        }
                        (true, false) => {
                            let primary = adj(&t.faces[g].info, ge) == Some((f, e));
                            let (s2, d2) = to_edge(ge, cross_edge(e, ge, p));
                            let s3 = if primary { s2 / 2.0 } else { s2 / 2.0 + 0.5 };
                            (g, from_edge(ge, s3, d2 / 2.0))
                        }
                        _ => (g, cross_edge(e, ge, p)),
                    };
                    let inside =
                        q.0 >= -1e-9 && q.0 <= 1.0 + 1e-9 && q.1 >= -1e-9 && q.1 <= 1.0 + 1e-9;
                    if !inside {
                        errs.push(format!(
                            "face {f} edge {e} s={s} d={d}: maps to {q:?}, outside face {target}"
                        ));
                        continue;
                    }
                    if d == 0.0 {
                        let a = bilerp(&face.corners, p);
                        let b = bilerp(&t.faces[target].corners, q);
                        if dist(a, b) > tol {
                            errs.push(format!(
                                "face {f} edge {e} s={s}: {a:?} maps to face {target} {q:?} = {b:?}"
                            ));
                        }
                    }
                }
            }
        }
    }
    errs
}

/// Both properties; panics with the first few problems.
pub fn assert_adjacency_properties(name: &str, t: &Topology) {
    let mut errs = check_symmetry(t);
    errs.extend(check_edge_map(t));
    assert!(
        errs.is_empty(),
        "{name}: {} problems, first: {:#?}",
        errs.len(),
        &errs[..errs.len().min(5)]
    );
}
