//! Quad recovery (stage **mesh**, before topology): a triangle mesh — every glTF mesh is one —
//! gets back the quads it was triangulated from, so that a quad asset's Ptex faces are the
//! quads again rather than 3 subfaces per triangle.
//!
//! Two triangles sharing an edge become one quad when the pair
//! * uses the edge in opposite directions (consistently oriented) and has the same material;
//! * is **convex** with every corner angle in [`RecoverOptions::min_angle_deg`, 180° − that];
//! * is **near-planar**: the distance between the quad's two diagonals, over their mean length,
//!   is at most [`RecoverOptions::max_warp`] (scale-free; 0 for a planar quad). Measured on the
//!   triangulated teapot it stays ≤ 0.036, while a pair of an 80-face icosphere's triangles is
//!   ≥ 0.096: a shape test alone cannot tell them apart (the teapot has quads with 54–65° corner
//!   skew, an icosphere pair is a 60°/120° rhombus), but the fold can;
//! * is **UV-continuous**: where the mesh has texture coordinates, both triangles have them at
//!   every corner, they agree at the two shared vertices, and the quad is convex in UV space too
//!   (so a bilinear map over it is one-to-one).
//!
//! Matching is greedy over all admissible pairs: first the pairs of triangles that follow each
//! other in the mesh (exporters write a quad's two triangles together), then the others; within
//! each group best shape first (smallest largest deviation of a corner angle from 90°, then
//! smallest warp, then lowest triangle ids). Deterministic. Shape alone is not enough: the
//! teapot's lid top is four kites around one vertex, where a pair straddling two kites is
//! better-shaped than a kite's own two triangles, and a shape-only greedy leaves six of its
//! triangles unpaired.
//!
//! The quad starts at the first corner of its lower-numbered triangle, the other triangle's
//! free vertex inserted into the shared edge, and takes that triangle's place in polygon order
//! (the higher-numbered triangle drops out). Both usual triangulations of a quad (a b c)(a c d)
//! and (a b d)(b c d), emitted in quad order, give back (a b c d) at the quad's position: the
//! Ptex face ids and edge numbering of a .ptx authored on the quads. Triangles left unpaired
//! stay triangles (3 subfaces each in a quad-mesh Ptex file); other polygons are kept.

use std::collections::HashMap;

use super::Mesh;

/// Thresholds of [`recover`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoverOptions {
    /// Smallest corner angle of a recovered quad (degrees); the largest is 180° minus it.
    pub min_angle_deg: f64,
    /// Largest distance between the diagonals / their mean length.
    pub max_warp: f64,
    /// How close the two triangles' texture coordinates at a shared vertex must be.
    pub uv_tolerance: f32,
}

impl Default for RecoverOptions {
    fn default() -> Self {
        Self {
            min_angle_deg: 5.0,
            max_warp: 0.06,
            uv_tolerance: 1e-5,
        }
    }
}

/// The mesh after recovery and what recovery did.
#[derive(Debug, Clone)]
pub struct Recovery {
    pub mesh: Mesh,
    /// Quads made from triangle pairs.
    pub quads: usize,
    /// Triangles left unpaired.
    pub triangles: usize,
}

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn len(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// Shape of the quad `p` (corners in order): (largest |corner angle − 90°|, warp), or None when
/// it is not convex, has a corner angle outside the limits, or is degenerate.
fn quad_shape(p: [V3; 4], options: &RecoverOptions) -> Option<(f64, f64)> {
    // Newell normal: robust for a slightly non-planar quad.
    let mut n = [0.0; 3];
    for i in 0..4 {
        let (a, b) = (p[i], p[(i + 1) % 4]);
        n[0] += (a[1] - b[1]) * (a[2] + b[2]);
        n[1] += (a[2] - b[2]) * (a[0] + b[0]);
        n[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    if len(n) == 0.0 {
        return None;
    }
    let mut dev: f64 = 0.0;
    for i in 0..4 {
        let e1 = sub(p[(i + 1) % 4], p[i]);
        let e0 = sub(p[(i + 3) % 4], p[i]);
        let (l1, l0) = (len(e1), len(e0));
        if l1 == 0.0 || l0 == 0.0 {
            return None;
        }
        // Convex: every corner turns the same way as the quad's normal.
        if dot(cross(e1, e0), n) <= 0.0 {
            return None;
        }
        let angle = (dot(e1, e0) / (l1 * l0))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        if angle < options.min_angle_deg || angle > 180.0 - options.min_angle_deg {
            return None;
        }
        dev = dev.max((angle - 90.0).abs());
    }
    let (d1, d2) = (sub(p[2], p[0]), sub(p[3], p[1]));
    let m = cross(d1, d2);
    let mean = (len(d1) + len(d2)) * 0.5;
    let warp = if len(m) == 0.0 {
        0.0
    } else {
        dot(sub(p[1], p[0]), m).abs() / len(m) / mean
    };
    (warp <= options.max_warp).then_some((dev, warp))
}

/// True when the 2-D quad is strictly convex (either orientation, consistently).
fn uv_convex(t: [[f32; 2]; 4]) -> bool {
    let mut sign = 0.0f64;
    for i in 0..4 {
        let (a, b, c) = (t[i], t[(i + 1) % 4], t[(i + 2) % 4]);
        let z = (b[0] as f64 - a[0] as f64) * (c[1] as f64 - b[1] as f64)
            - (b[1] as f64 - a[1] as f64) * (c[0] as f64 - b[0] as f64);
        if z == 0.0 || (sign != 0.0 && z.signum() != sign) {
            return false;
        }
        sign = z.signum();
    }
    true
}

/// Pairs the triangles of `mesh` into quads (see the module comment). Texture coordinates and
/// materials travel with their corners and polygons; `source` is kept.
pub fn recover(mesh: &Mesh, options: &RecoverOptions) -> Recovery {
    let npoly = mesh.polygon_count();
    let is_tri: Vec<bool> = mesh.polygons().map(|p| p.len() == 3).collect();
    let pos = |v: u32| mesh.positions()[v as usize].map(f64::from);

    // Undirected edge → the triangle edges (triangle, edge k = corner k → k + 1) on it.
    let mut edges: HashMap<(u32, u32), Vec<(u32, u8)>> = HashMap::new();
    for (t, poly) in mesh.polygons().enumerate() {
        if poly.len() != 3 {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (poly[k], poly[(k + 1) % 3]);
            edges
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push((t as u32, k as u8));
        }
    }

    // Admissible pairs: (deviation, warp, t1, t2, k = t1's shared edge, the quad).
    let mut pairs: Vec<(f64, f64, u32, u32, u8)> = Vec::new();
    for uses in edges.values() {
        let &[(t1, k1), (t2, k2)] = uses.as_slice() else {
            continue;
        };
        let (t1, k1, t2, k2) = if t1 < t2 {
            (t1, k1 as usize, t2, k2 as usize)
        } else {
            (t2, k2 as usize, t1, k1 as usize)
        };
        if t1 == t2 || mesh.polygon_material(t1 as usize) != mesh.polygon_material(t2 as usize) {
            continue;
        }
        let (p1, p2) = (mesh.polygon(t1 as usize), mesh.polygon(t2 as usize));
        // Opposite directions: t2's edge k2 runs from t1's k1 + 1 to its k1.
        if p2[k2] != p1[(k1 + 1) % 3] || p2[(k2 + 1) % 3] != p1[k1] {
            continue;
        }
        let o = p2[(k2 + 2) % 3];
        if p1.contains(&o) {
            continue;
        }
        let quad = quad_of(p1, k1, o);
        let Some((dev, warp)) = quad_shape(quad.map(pos), options) else {
            continue;
        };
        if mesh.has_uvs() {
            let (u1, u2) = (mesh.polygon_uvs(t1 as usize), mesh.polygon_uvs(t2 as usize));
            let close = |a: Option<[f32; 2]>, b: Option<[f32; 2]>| match (a, b) {
                (Some(a), Some(b)) => {
                    (a[0] - b[0]).abs() <= options.uv_tolerance
                        && (a[1] - b[1]).abs() <= options.uv_tolerance
                }
                _ => false,
            };
            if !close(u1[k1], u2[(k2 + 1) % 3]) || !close(u1[(k1 + 1) % 3], u2[k2]) {
                continue;
            }
            match quad_uvs(&u1, k1, u2[(k2 + 2) % 3]) {
                Some(q) if uv_convex(q) => {}
                _ => continue,
            }
        }
        pairs.push((dev, warp, t1, t2, k1 as u8));
    }
    pairs.sort_by(|a, b| {
        let apart = |p: &(f64, f64, u32, u32, u8)| p.3 != p.2 + 1;
        apart(a)
            .cmp(&apart(b))
            .then(a.0.total_cmp(&b.0))
            .then(a.1.total_cmp(&b.1))
            .then(a.2.cmp(&b.2))
            .then(a.3.cmp(&b.3))
    });

    // partner[t] = (other triangle, t1's shared edge) once matched.
    let mut partner: Vec<Option<(u32, u8)>> = vec![None; npoly];
    let mut quads = 0;
    for &(_, _, t1, t2, k) in &pairs {
        if partner[t1 as usize].is_none() && partner[t2 as usize].is_none() {
            partner[t1 as usize] = Some((t2, k));
            partner[t2 as usize] = Some((t1, k));
            quads += 1;
        }
    }

    let mut polys: Vec<Vec<u32>> = Vec::with_capacity(npoly - quads);
    let mut uvs: Vec<Option<[f32; 2]>> = Vec::new();
    let mut mats: Vec<u32> = Vec::new();
    for (t, poly) in mesh.polygons().enumerate() {
        let tuv = mesh.polygon_uvs(t);
        match partner[t] {
            Some((t2, _)) if (t2 as usize) < t => continue,
            Some((t2, k)) if is_tri[t] => {
                let k = k as usize;
                let p2 = mesh.polygon(t2 as usize);
                let k2 = (0..3)
                    .find(|&j| p2[j] == poly[(k + 1) % 3] && p2[(j + 1) % 3] == poly[k])
                    .unwrap_or(0);
                let o = p2[(k2 + 2) % 3];
                polys.push(quad_of(poly, k, o).to_vec());
                if mesh.has_uvs() {
                    let uo = mesh.polygon_uvs(t2 as usize)[(k2 + 2) % 3];
                    let mut q = tuv[..=k].to_vec();
                    q.push(uo);
                    q.extend_from_slice(&tuv[k + 1..]);
                    uvs.extend(q);
                }
            }
            _ => {
                polys.push(poly.to_vec());
                uvs.extend(tuv);
            }
        }
        if let Some(m) = mesh.polygon_material(t) {
            mats.push(m);
        }
    }
    let triangles = polys.iter().filter(|p| p.len() == 3).count();
    // Every piece of the input was valid, and recovery only regroups it.
    let mut out = Mesh::from_polygons(mesh.positions().to_vec(), &polys)
        .and_then(|m| {
            if mesh.has_uvs() {
                m.with_corner_uvs(uvs)
            } else {
                Ok(m)
            }
        })
        .and_then(|m| {
            if mats.is_empty() {
                Ok(m)
            } else {
                m.with_polygon_materials(mats)
            }
        })
        .unwrap_or_else(|_| mesh.clone());
    out.source = mesh.source.clone();
    Recovery {
        mesh: out,
        quads,
        triangles,
    }
}

/// Triangle `p` with vertex `o` inserted into its edge `k` (between corners k and k + 1).
fn quad_of(p: &[u32], k: usize, o: u32) -> [u32; 4] {
    let mut q = [0u32; 4];
    let mut n = 0;
    for (i, &v) in p.iter().enumerate().take(3) {
        q[n] = v;
        n += 1;
        if i == k {
            q[n] = o;
            n += 1;
        }
    }
    q
}

/// The UVs of [`quad_of`]'s quad, where all four are known.
fn quad_uvs(t: &[Option<[f32; 2]>], k: usize, o: Option<[f32; 2]>) -> Option<[[f32; 2]; 4]> {
    let mut q = [[0.0f32; 2]; 4];
    let mut n = 0;
    for (i, uv) in t.iter().enumerate().take(3) {
        q[n] = (*uv)?;
        n += 1;
        if i == k {
            q[n] = o?;
            n += 1;
        }
    }
    Some(q)
}
