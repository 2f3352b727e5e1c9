//! Mip levels of the bordered arrays (DESIGN §4.4, McDonald & Burley 2011): every level's
//! border comes from the neighbours. Level L of a (2^u+2)-texel axis has floor((2^u+2)/2^L)
//! texels, all read through the one mapping s = (uv·2^u + 1)/(2^u + 2), so texel j covers the
//! face interval centred at ((j + ½)(2^u+2)/l − 1)/2^u, (2^u+2)/(l·2^u) wide: the outer
//! texels reach up to one level-0 texel beyond the edge, into the neighbour. Three checks,
//! computed here from the mesh (its geometry, or the §3.2 rules) and the stored texels,
//! independently of the converter's links:
//!
//! * across an edge between faces of the same resolution, levels 0 and 1 have texels that
//!   cover the same piece of surface on both sides (level 1's outer texels are centred on the
//!   edge), and the two sides hold the same value there: the border texel is the
//!   neighbour's texel, in the right orientation. (From level 2 on, the texel grids of the two
//!   sides no longer line up across the edge: no texel of the neighbour covers the same
//!   surface.);
//! * on a flat grid of mixed resolutions and rotated frames, every texel of every level ≥ 1
//!   is the box filter over its footprint of the bilinear reconstruction of the cells around
//!   the face, where the cells beyond an edge or a vertex are the area averages of the
//!   neighbour's (or the diagonal face's) stored level-0 texels over the cell — the face
//!   containing them found from the 3-D geometry;
//! * on that grid baked from a function linear in the 3-D position (linear across faces
//!   too), the texels of levels ≥ 1 hold that function at their footprint's centre, the
//!   footprint clipped only at mesh borders.

use std::collections::{HashMap, HashSet};

use mesh::{Mesh, Topology};
use ptex::format::{DataType, Res};
use ptexpack::convert::Converted;
use ptexpack::encode::ArrayKind;
use ptexpack::settings::{FloatFormat, Runtime};
use testkit::source;
use testkit::Scratch;

use crate::common::*;
use source::*;

/// Centre and half-width (face uv) of texel j of a level with `l` texels on an axis of n
/// face texels.
fn footprint(j: usize, l: usize, n: usize) -> (f64, f64) {
    let (n, l) = (n as f64, l as f64);
    (
        ((j as f64 + 0.5) * (n + 2.0) / l - 1.0) / n,
        0.5 * (n + 2.0) / (l * n),
    )
}

/// §3.2: a point just beyond edge e, in the neighbour's frame (its edge e2).
fn cross(e: usize, e2: usize, (u, v): (f64, f64)) -> (f64, f64) {
    let (mut u, mut v) = match e {
        0 => (u, v + 1.0),
        1 => (u - 1.0, v),
        2 => (u, v - 1.0),
        _ => (u + 1.0, v),
    };
    for _ in 0..(e2 + 6 - e) % 4 {
        (u, v) = (1.0 - v, u);
    }
    (u, v)
}

/// Vertices where exactly four quads meet around an interior point (every edge there shared
/// by two of them): the only corners with one diagonal face to agree on.
fn regular_vertices(m: &Mesh) -> HashSet<u32> {
    let mut faces: HashMap<u32, usize> = HashMap::new();
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for p in m.polygons() {
        for (k, &a) in p.iter().enumerate() {
            let b = p[(k + 1) % p.len()];
            *faces.entry(a).or_default() += 1;
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    faces
        .iter()
        .filter(|&(&v, &n)| {
            let around: Vec<usize> = edges
                .iter()
                .filter(|(&(a, b), _)| a == v || b == v)
                .map(|(_, &k)| k)
                .collect();
            n == 4 && around.len() == 4 && around.iter().all(|&k| k == 2)
        })
        .map(|(&v, _)| v)
        .collect()
}

/// Which of the face's edges (0 bottom, 1 right, 2 top, 3 left) the value of a texel with
/// footprint (cu ± hu) × (cv ± hv) depends on beyond: its footprint at level 0 (a copied
/// cell), its footprint widened by the half cell of bilinear reconstruction above.
fn reach(
    level: usize,
    (cu, hu): (f64, f64),
    (cv, hv): (f64, f64),
    w: usize,
    h: usize,
) -> [bool; 4] {
    let (mu, mv) = if level == 0 {
        (-1e-9, -1e-9)
    } else {
        (0.5 / w as f64, 0.5 / h as f64)
    };
    [
        cv - hv < mv,
        cu + hu > 1.0 - mu,
        cv + hv > 1.0 - mv,
        cu - hu < mu,
    ]
}

/// Bordered level `l` of face f.
fn level(c: &Converted, f: usize, l: usize) -> FaceImage {
    face_image(c, ArrayKind::Bordered, f, l)
}

fn levels(c: &Converted, f: usize) -> usize {
    array_of(c, ArrayKind::Bordered, f).levels.len()
}

/// Every texel reaching past an edge between two faces of the same resolution (along and
/// across the edge) against the neighbour's texel over the same surface, at the levels where
/// there is one (0 and 1); returns (texels checked per level, max difference).
fn same_footprint_check(c: &Converted, m: &Mesh, tol: f32) -> (Vec<usize>, f32) {
    let regular = regular_vertices(m);
    let mut checked = Vec::new();
    let mut worst = 0f32;
    for (f, face) in c.set.faces.iter().enumerate() {
        let res = c.plan.faces[f].res;
        let (w, h) = (res.u(), res.v());
        let corner_ok = |k: usize| regular.contains(&m.polygon(f)[k % 4]);
        for e in 0..4 {
            let g = face.info.adjfaces[e];
            if g < 0 {
                continue;
            }
            let (g, e2) = (g as usize, face.info.adjedge(e));
            let gres = c.plan.faces[g].res;
            let k = (e2 + 6 - e) % 4;
            let (gw, gh) = if k % 2 == 0 {
                (gres.u(), gres.v())
            } else {
                (gres.v(), gres.u())
            };
            if (gw, gh) != (w, h) {
                continue; // not the same resolution seen from f's frame
            }
            for l in 0..levels(c, f).min(levels(c, g)).min(2) {
                if checked.len() <= l {
                    checked.resize(l + 1, 0);
                }
                let (fi, gi) = (level(c, f, l), level(c, g, l));
                for y in 0..fi.h {
                    for x in 0..fi.w {
                        let (fu, fv) = (footprint(x, fi.w, w), footprint(y, fi.h, h));
                        let r = reach(l, fu, fv, w, h);
                        if !r[e] || r[(e + 2) % 4] {
                            continue;
                        }
                        // Past the edge's ends only where one diagonal face closes the vertex
                        // (corner e is edge e's start, corner e+1 its end).
                        if (r[(e + 3) % 4] && !corner_ok(e))
                            || (r[(e + 1) % 4] && !corner_ok(e + 1))
                        {
                            continue;
                        }
                        let (gu, gv) = cross(e, e2, (fu.0, fv.0));
                        let (hu, hv) = if k % 2 == 0 {
                            (fu.1, fv.1)
                        } else {
                            (fv.1, fu.1)
                        };
                        // The neighbour's texel with that centre (and the same size).
                        let idx = |t: f64, n: usize, len: usize, half: f64| -> Option<usize> {
                            let j = (t * n as f64 + 1.0) / (n + 2) as f64 * len as f64 - 0.5;
                            let jr = j.round();
                            let ok = (j - jr).abs() < 1e-6
                                && jr >= 0.0
                                && (jr as usize) < len
                                && (footprint(jr as usize, len, n).1 - half).abs() < 1e-9;
                            ok.then_some(jr as usize)
                        };
                        let (Some(gx), Some(gy)) =
                            (idx(gu, gres.u(), gi.w, hu), idx(gv, gres.v(), gi.h, hv))
                        else {
                            panic!(
                                "face {f} level {l} texel ({x},{y}): no texel of face {g} over \
                                 the same surface at ({gu}, {gv})"
                            );
                        };
                        let (a, b) = (fi.at(x, y), gi.at(gx, gy));
                        for q in 0..4 {
                            let d = (a[q] - b[q]).abs();
                            worst = worst.max(d);
                            assert!(
                                d <= tol,
                                "face {f} edge {e} level {l} texel ({x},{y}) = {a:?}, face {g} \
                                 texel ({gx},{gy}) = {b:?}"
                            );
                        }
                        checked[l] += 1;
                    }
                }
            }
        }
    }
    (checked, worst)
}

fn paint(f: usize, i: usize, j: usize, _uv: [f64; 2], p: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = p;
    [
        0.5 + 0.3 * (5.0 * x + 2.0 * y + z).sin() + 0.05 * noise(f, i, j, 0),
        0.5 + 0.3 * (4.0 * y - 3.0 * z).cos(),
        0.5 + 0.3 * (2.0 * z + x * y).sin() + 0.05 * noise(f, i, j, 2),
    ]
}

fn bordered(
    ptx: std::path::PathBuf,
    mesh: Option<std::path::PathBuf>,
    float: FloatFormat,
) -> Converted {
    let mut s = settings(mesh, ptx, &[Runtime::Bordered]);
    s.float_format = float;
    run(&s)
}

#[test]
fn border_texels_of_levels_0_and_1_are_the_neighbours_texels() {
    let dir = Scratch::new("convert_bordered_levels_same");
    // The example cube's geometry (every rotation, valence 3) at one resolution, and a 4×4
    // grid with rotated frames (valence 4 inside: the corner texels are checked there too).
    let (cube, _) = ptexpack::input::synth::example_cube().unwrap();
    let grid = rotated_grid(4, 4, &|f| (f * 3 + f / 4) % 4);
    let mut total = 0;
    for (mesh, n, name) in [(&cube, 6, "cube"), (&grid, 16, "grid")] {
        let res = vec![Res::new(4, 4); n];
        for (dt, float, tol, tag) in [
            (DataType::U16, FloatFormat::F32, 1e-5, "u16 stored f32"),
            (
                DataType::U8,
                FloatFormat::F16,
                1.0 / 255.0 + 1e-6,
                "u8 stored unorm8",
            ),
        ] {
            let ptx = write_source(&dir, &format!("{name}.ptx"), mesh, &res, dt, &paint);
            let c = bordered(ptx, None, float);
            let (checked, worst) = same_footprint_check(&c, mesh, tol);
            eprintln!(
                "{name} {tag}: texels checked per level {checked:?}, max difference {worst:.2e}"
            );
            assert!(checked.len() == 2 && checked.iter().all(|&k| k > 0));
            total += checked.iter().sum::<usize>();
        }
    }
    assert!(total > 500, "{total}");
}

/// A function linear in the 3-D point.
fn lin(p: [f64; 3]) -> [f64; 3] {
    let [x, y, _] = p;
    [
        0.2 + 0.5 * x + 0.3 * y,
        0.9 - 0.4 * x + 0.2 * y,
        0.1 + 0.25 * x + 0.6 * y,
    ]
}

#[test]
fn levels_reproduce_a_linear_function_across_edges() {
    let dir = Scratch::new("convert_bordered_levels_linear");
    let (gw, gh) = (4, 3);
    let grid = rotated_grid(gw, gh, &|f| (f * 3 + f / 4) % 4);
    let res: Vec<Res> = (0..gw * gh)
        .map(|f| {
            [
                Res::new(4, 4),
                Res::new(3, 4),
                Res::new(4, 3),
                Res::new(5, 4),
                Res::new(3, 3),
            ][f % 5]
        })
        .collect();
    let ptx = write_source(
        &dir,
        "grid.ptx",
        &grid,
        &res,
        DataType::F32,
        &|_, _, _, _, p| lin(p),
    );
    let c = bordered(ptx, None, FloatFormat::F32);
    let topo = Topology::quad(&grid).unwrap();
    let regular = regular_vertices(&grid);
    let (mut exact, mut straddling, mut other, mut worst_other) = (0usize, 0usize, 0usize, 0f64);
    for (f, face) in c.set.faces.iter().enumerate() {
        let (w, h) = (res[f].u(), res[f].v());
        let adj = face.info.adjfaces;
        // Neighbour across e at least as fine as f along and across the edge: its texels tile
        // f's ghost cells, whose averages are then exact for a linear function.
        let fine_enough = |e: usize| -> bool {
            let g = adj[e] as usize;
            let e2 = face.info.adjedge(e);
            let k = (e2 + 6 - e) % 4;
            let (u, v) = (res[g].u(), res[g].v());
            let (gu, gv) = if k.is_multiple_of(2) { (u, v) } else { (v, u) };
            gu >= w && gv >= h
        };
        for l in 1..levels(&c, f) {
            let im = level(&c, f, l);
            for y in 0..im.h {
                for x in 0..im.w {
                    let (cu, hu) = footprint(x, im.w, w);
                    let (cv, hv) = footprint(y, im.h, h);
                    // Clipped where there is no neighbour (a mesh border).
                    let clip = |c: f64, h: f64, lo_e: usize, hi_e: usize| {
                        let lo = if adj[lo_e] < 0 {
                            (c - h).max(0.0)
                        } else {
                            c - h
                        };
                        let hi = if adj[hi_e] < 0 {
                            (c + h).min(1.0)
                        } else {
                            c + h
                        };
                        (lo, hi)
                    };
                    let (u0, u1) = clip(cu, hu, 3, 1);
                    let (v0, v1) = clip(cv, hv, 0, 2);
                    let r = reach(l, (cu, hu), (cv, hv), w, h);
                    let mut ok = (0..4).all(|e| !r[e] || adj[e] < 0 || fine_enough(e));
                    for k in 0..4 {
                        // Corner k lies between edges k−1 and k: with both linked, the
                        // diagonal face fills the corner; it must be fine enough too.
                        let (ea, eb) = ((k + 3) % 4, k);
                        if r[ea] && r[eb] && adj[ea] >= 0 && adj[eb] >= 0 {
                            let v = grid.polygon(f)[k];
                            let d = diagonal(&grid, f, v);
                            ok &= regular.contains(&v)
                                && d.is_some_and(|d| res[d].u().min(res[d].v()) >= w.max(h));
                        }
                    }
                    let p = point(&topo.faces[f].corners, 0.5 * (u0 + u1), 0.5 * (v0 + v1));
                    let want = lin(p);
                    let got = im.at(x, y);
                    let err = (0..3)
                        .map(|q| (got[q] as f64 - want[q]).abs())
                        .fold(0.0, f64::max);
                    let beyond = cu - hu < 0.0 || cv - hv < 0.0 || cu + hu > 1.0 || cv + hv > 1.0;
                    if ok {
                        assert!(
                            err < 2e-5,
                            "face {f} level {l} texel ({x},{y}): {got:?} vs {want:?}"
                        );
                        exact += 1;
                        straddling += usize::from(beyond);
                    } else {
                        worst_other = worst_other.max(err);
                        other += 1;
                    }
                }
            }
        }
    }
    eprintln!(
        "{exact} texels of levels >= 1 exact ({straddling} of them reaching past an edge); \
         {other} beside coarser neighbours, max error {worst_other:.2e}"
    );
    assert!(straddling > 200, "{straddling}");
}

/// The quad diagonal to face f at vertex v (sharing v but no edge with f), where there is one.
fn diagonal(m: &Mesh, f: usize, v: u32) -> Option<usize> {
    let own: HashSet<u32> = m.polygon(f).iter().copied().collect();
    let mut found = None;
    for (g, p) in m.polygons().enumerate() {
        if g != f && p.contains(&v) && p.iter().filter(|x| own.contains(x)).count() == 1 {
            found = Some(g);
        }
    }
    found
}

/// Where 3-D point p lies on a flat grid of axis-aligned squares: (face, u, v), the face
/// whose square holds p (inside by a margin: the points asked for are cell centres).
fn locate(topo: &Topology, p: [f64; 3]) -> Option<(usize, f64, f64)> {
    topo.faces.iter().enumerate().find_map(|(g, face)| {
        let (u, v) = uv_in(&face.corners, p);
        ((-1e-9..=1.0 + 1e-9).contains(&u) && (-1e-9..=1.0 + 1e-9).contains(&v))
            .then_some((g, u, v))
    })
}

/// uv of 3-D point p in a square face (corners (0,0), (1,0), (1,1), (0,1)), extended outside.
fn uv_in(c: &[[f32; 3]; 4], p: [f64; 3]) -> (f64, f64) {
    let d = |a: [f32; 3], b: [f32; 3]| [0, 1, 2].map(|k| b[k] as f64 - a[k] as f64);
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (eu, ev) = (d(c[0], c[1]), d(c[0], c[3]));
    let q = [0, 1, 2].map(|k| p[k] - c[0][k] as f64);
    (dot(q, eu) / dot(eu, eu), dot(q, ev) / dot(ev, ev))
}

/// ∫ over [a, b] of the unit hat centred at 0, divided by b − a (the hat at a point when the
/// interval is empty).
fn hat_mean(a: f64, b: f64) -> f64 {
    // ∫_{−∞}^{x} of the hat.
    let cdf = |x: f64| {
        if x <= -1.0 {
            0.0
        } else if x <= 0.0 {
            0.5 * (x + 1.0).powi(2)
        } else if x <= 1.0 {
            1.0 - 0.5 * (1.0 - x).powi(2)
        } else {
            1.0
        }
    };
    if b > a {
        (cdf(b) - cdf(a)) / (b - a)
    } else {
        (1.0 - a.abs()).max(0.0)
    }
}

/// Which face holds cell (i, j) of face f's extended grid (i ∈ [−2, w + 2)) outside f, and
/// the cell's footprint in that face's uv: (face, u0, u1, v0, v1); `None` where the check
/// cannot say.
type Lookup<'a> = dyn Fn(usize, isize, isize) -> Option<(usize, [f64; 4])> + 'a;

/// The cell's footprint corners in f's uv.
fn cell_box(res: Res, i: isize, j: isize) -> [f64; 4] {
    let (w, h) = (res.u() as f64, res.v() as f64);
    [
        i as f64 / w,
        (i + 1) as f64 / w,
        j as f64 / h,
        (j + 1) as f64 / h,
    ]
}

/// Cells found from the geometry of a flat grid of squares (edges and diagonals alike).
fn by_geometry<'a>(c: &'a Converted, topo: &'a Topology) -> Box<Lookup<'a>> {
    Box::new(move |f, i, j| {
        let [u0, u1, v0, v1] = cell_box(c.plan.faces[f].res, i, j);
        let corners = &topo.faces[f].corners;
        let centre = point(corners, 0.5 * (u0 + u1), 0.5 * (v0 + v1));
        let (g, _, _) = locate(topo, centre)?;
        let gc = &topo.faces[g].corners;
        let (a0, b0) = uv_in(gc, point(corners, u0, v0));
        let (a1, b1) = uv_in(gc, point(corners, u1, v1));
        Some((g, [a0.min(a1), a0.max(a1), b0.min(b1), b0.max(b1)]))
    })
}

/// Cells beyond one edge carried across it by §3.2 (any mesh); none at the diagonals.
fn by_adjacency(c: &Converted) -> Box<Lookup<'_>> {
    Box::new(move |f, i, j| {
        let res = c.plan.faces[f].res;
        let (w, h) = (res.u() as isize, res.v() as isize);
        let (out_u, out_v) = (!(0..w).contains(&i), !(0..h).contains(&j));
        if out_u == out_v {
            return None;
        }
        let e = if j < 0 {
            0
        } else if i >= w {
            1
        } else if j >= h {
            2
        } else {
            3
        };
        let info = &c.set.faces[f].info;
        let g = usize::try_from(info.adjfaces[e]).ok()?;
        let [u0, u1, v0, v1] = cell_box(res, i, j);
        let (a0, b0) = cross(e, info.adjedge(e), (u0, v0));
        let (a1, b1) = cross(e, info.adjedge(e), (u1, v1));
        Some((g, [a0.min(a1), a0.max(a1), b0.min(b1), b0.max(b1)]))
    })
}

/// Every texel of every level ≥ 1 whose reconstruction stays off mesh borders (and off the
/// cells `lookup` cannot place) against the box filter, over its footprint, of the bilinear
/// reconstruction of the extended cells: f's own level-0 texels inside, the area average of
/// the other face's level-0 texels over each cell beyond. Returns (texels checked, those of
/// them reaching past an edge, max difference).
fn filter_check(c: &Converted, lookup: &Lookup<'_>, tol: f64) -> (usize, usize, f64) {
    let l0: Vec<FaceImage> = (0..c.set.faces.len()).map(|f| level(c, f, 0)).collect();
    // The area average of face g's level-0 texels (bordered level 0 less its border) over
    // the uv box [u0, u1] × [v0, v1].
    let average = |g: usize, [u0, u1, v0, v1]: [f64; 4]| -> [f64; 4] {
        let r = c.plan.faces[g].res;
        let (w, h) = (r.u(), r.v());
        let mut acc = [0f64; 4];
        let mut total = 0.0;
        for j in 0..h {
            let oy = (v1.min((j + 1) as f64 / h as f64) - v0.max(j as f64 / h as f64)).max(0.0);
            for i in 0..w {
                let ox = (u1.min((i + 1) as f64 / w as f64) - u0.max(i as f64 / w as f64)).max(0.0);
                if ox * oy > 0.0 {
                    let p = l0[g].at(i + 1, j + 1);
                    for q in 0..4 {
                        acc[q] += p[q] as f64 * ox * oy;
                    }
                    total += ox * oy;
                }
            }
        }
        acc.map(|a| a / total)
    };
    let (mut checked, mut beyond, mut worst) = (0usize, 0usize, 0f64);
    for (f, face) in c.set.faces.iter().enumerate() {
        let res = c.plan.faces[f].res;
        let (w, h) = (res.u(), res.v());
        let adj = face.info.adjfaces;
        let cell = |i: isize, j: isize| -> Option<[f64; 4]> {
            if (0..w as isize).contains(&i) && (0..h as isize).contains(&j) {
                return Some(l0[f].at(i as usize + 1, j as usize + 1).map(|x| x as f64));
            }
            let (g, b) = lookup(f, i, j)?;
            Some(average(g, b))
        };
        for l in 1..levels(c, f) {
            let im = level(c, f, l);
            'texel: for y in 0..im.h {
                for x in 0..im.w {
                    let (fu, fv) = (footprint(x, im.w, w), footprint(y, im.h, h));
                    // Past a mesh border the converter stops the box at the face and the
                    // reconstruction extrapolates: not this check's business.
                    let r = reach(l, fu, fv, w, h);
                    if (0..4).any(|e| r[e] && adj[e] < 0) {
                        continue;
                    }
                    // Separable weights of the cells over the footprint (cell coordinates:
                    // cell i's centre at i).
                    let weights = |(c, hw): (f64, f64), n: usize| -> Vec<(isize, f64)> {
                        let (a, b) = ((c - hw) * n as f64 - 0.5, (c + hw) * n as f64 - 0.5);
                        (a.floor() as isize - 1..=b.ceil() as isize + 1)
                            .map(|i| (i, hat_mean(a - i as f64, b - i as f64)))
                            .filter(|&(_, wt)| wt > 0.0)
                            .collect()
                    };
                    let mut want = [0f64; 4];
                    for (j, wv) in weights(fv, h) {
                        for &(i, wu) in &weights(fu, w) {
                            let Some(p) = cell(i, j) else {
                                continue 'texel;
                            };
                            for q in 0..4 {
                                want[q] += p[q] * wu * wv;
                            }
                        }
                    }
                    let got = im.at(x, y);
                    let err = (0..4)
                        .map(|q| (got[q] as f64 - want[q]).abs())
                        .fold(0.0, f64::max);
                    worst = worst.max(err);
                    assert!(
                        err <= tol,
                        "face {f} level {l} texel ({x},{y}): {got:?}, want {want:?}"
                    );
                    checked += 1;
                    beyond += usize::from(
                        fu.0 - fu.1 < 0.0
                            || fv.0 - fv.1 < 0.0
                            || fu.0 + fu.1 > 1.0
                            || fv.0 + fv.1 > 1.0,
                    );
                }
            }
        }
    }
    (checked, beyond, worst)
}

#[test]
fn border_texels_of_every_level_filter_the_neighbours_texels() {
    let dir = Scratch::new("convert_bordered_levels_filter");
    // A flat grid, rotated frames, neighbours 2× and 4× finer and coarser along and across
    // their edges; cells placed by the geometry, diagonals included.
    let (gw, gh) = (4, 4);
    let grid = rotated_grid(gw, gh, &|f| (f * 3 + f / 4) % 4);
    let res: Vec<Res> = (0..gw * gh)
        .map(|f| {
            [
                Res::new(5, 5),
                Res::new(4, 5),
                Res::new(5, 3),
                Res::new(3, 4),
            ][(f * 7 / 3) % 4]
        })
        .collect();
    let ptx = write_source(&dir, "grid.ptx", &grid, &res, DataType::U16, &paint);
    let c = bordered(ptx, None, FloatFormat::F32);
    let topo = Topology::quad(&grid).unwrap();
    let (checked, beyond, worst) = filter_check(&c, &by_geometry(&c, &topo), 2e-5);
    eprintln!(
        "grid: {checked} texels of levels >= 1 ({beyond} reaching past an edge) within \
         {worst:.2e} of the neighbours' texels filtered over their footprints"
    );
    assert!(beyond > 300, "{beyond}");
    // The shipped example (a cube, mixed resolutions 8 to 64, every rotation, 8-bit: within
    // the rounding of the level and of the level-0 texels it is checked against).
    let ex = testkit::fixtures::workspace_root().join("fixtures/example");
    let c = bordered(
        ex.join("cube.ptx"),
        Some(ex.join("cube.obj")),
        FloatFormat::F16,
    );
    let (checked, beyond, worst) = filter_check(&c, &by_adjacency(&c), 1.0 / 255.0 + 1e-6);
    eprintln!(
        "fixtures/example: {checked} texels of levels >= 1 ({beyond} reaching past an edge) \
         within {worst:.2e}"
    );
    assert!(beyond > 100, "{beyond}");
}
