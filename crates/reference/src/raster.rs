//! The reference rasteriser: n×n stratified samples per pixel, box pixel filter, exact integer
//! coverage with the top-left rule, depth-tested nearest hit, perspective-correct face uv, and
//! the ideal signal at each sample (DESIGN.md §7.2; the rules are in [`super::conventions`]).
//!
//! How: every quad becomes two triangles, clipped in clip space (near plane and a guard band),
//! projected, snapped to the sub-pixel grid and binned into 16×16-pixel tiles by bounding box.
//! Rows of tiles run in parallel (rayon); inside a tile, triangles are drawn in scene order
//! into a per-sample depth buffer, then every sample that hit is shaded once. Sample positions
//! come from a hash of (seed, pixel), so the image is bit-identical at any thread count.
//!
//! Outputs besides the image: coverage alpha (fraction of samples that hit), the per-pixel
//! face-coverage record (face ids hit and their sample counts), and the projected face-edge
//! mask derived from it: a pixel is an **edge pixel** when its samples hit more than one face,
//! or a face and the background — i.e. a visible projected face edge or silhouette crosses
//! the pixel, as resolved by its n×n samples. (An edge that runs exactly along a pixel border
//! marks no pixel; one that crosses a pixel between two sample rows is missed; both are below
//! the sample spacing 1/n.)
//!
//! [`visit_samples`] runs the same rasterisation without shading: per sample, the nearest face
//! and its uv with the screen-space derivatives (what the view budget of `ptexpack::plan::budget`
//! measures footprints from).

use rayon::prelude::*;
use serde::Serialize;

use super::conventions::{
    CORNER_UV, GUARD_BAND, MAX_SAMPLES_PER_AXIS, NO_FACE, QUAD_TRIANGLES, SUBPIXEL_STEPS,
};
use super::error::{ReferenceError, Result};
use super::procedural::{Signal, SurfacePoint};
use super::rng::SplitMix64;
use super::scene::{scene_origin, Scene};

/// Tile side in pixels.
const TILE: usize = 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderSettings {
    /// n of the n×n stratified samples per pixel.
    pub samples_per_axis: u32,
    /// `Some(seed)`: one uniformly jittered sample per stratum; `None`: the strata centres (a
    /// regular grid, symmetric about the pixel centre).
    pub seed: Option<u64>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            samples_per_axis: super::conventions::DEFAULT_SAMPLES_PER_AXIS,
            seed: None,
        }
    }
}

impl RenderSettings {
    pub fn validate(&self) -> Result<()> {
        if self.samples_per_axis == 0 || self.samples_per_axis > MAX_SAMPLES_PER_AXIS {
            return Err(ReferenceError::Usage(format!(
                "samples per axis {} is outside 1..={MAX_SAMPLES_PER_AXIS}",
                self.samples_per_axis
            )));
        }
        Ok(())
    }
}

/// How many samples of a pixel hit one face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FaceCount {
    pub face: u32,
    pub count: u32,
}

/// Per pixel, the faces its samples hit (sorted by face id) and how many samples each.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FaceCoverage {
    pub samples_per_pixel: u32,
    offsets: Vec<u32>,
    entries: Vec<FaceCount>,
}

impl FaceCoverage {
    pub fn pixel(&self, i: usize) -> &[FaceCount] {
        &self.entries[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
    /// Samples of pixel `i` that hit nothing.
    pub fn background(&self, i: usize) -> u32 {
        self.samples_per_pixel - self.pixel(i).iter().map(|c| c.count).sum::<u32>()
    }
    /// The face with the most samples in pixel `i` (the lowest id on a tie), or `NO_FACE`.
    pub fn dominant(&self, i: usize) -> u32 {
        let mut best = FaceCount {
            face: NO_FACE,
            count: 0,
        };
        for &c in self.pixel(i) {
            if c.count > best.count {
                best = c;
            }
        }
        best.face
    }
    /// Edge pixel: more than one face, or a face and the background.
    pub fn is_edge(&self, i: usize) -> bool {
        let p = self.pixel(i);
        p.len() > 1 || (p.len() == 1 && p[0].count < self.samples_per_pixel)
    }
}

/// A rendered reference image (row 0 = top; RGB premultiplied by coverage, linear).
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    pub width: u32,
    pub height: u32,
    pub samples_per_axis: u32,
    /// Box-filtered RGB, 3 per pixel.
    pub rgb: Vec<f32>,
    /// Fraction of the pixel's samples that hit a face.
    pub alpha: Vec<f32>,
    /// Per pixel and channel, the variance of the n² sample values (background samples count
    /// as 0). Divided by n² it bounds the variance of the pixel estimate (stratified sampling
    /// does no worse than independent samples).
    pub sample_variance: Vec<f32>,
    pub coverage: FaceCoverage,
    /// Projected face-edge mask (module comment).
    pub edge_mask: Vec<bool>,
    /// Triangles drawn after clipping (fan pieces count separately).
    pub triangles: usize,
}

impl Rendered {
    /// RGBA interleaved.
    pub fn rgba(&self) -> Vec<f32> {
        let n = self.alpha.len();
        let mut out = Vec::with_capacity(4 * n);
        for i in 0..n {
            out.extend_from_slice(&self.rgb[3 * i..3 * i + 3]);
            out.push(self.alpha[i]);
        }
        out
    }
    /// Dominant face id per pixel (`NO_FACE` where none).
    pub fn dominant_faces(&self) -> Vec<u32> {
        (0..self.alpha.len())
            .map(|i| self.coverage.dominant(i))
            .collect()
    }
}

#[derive(Clone, Copy)]
struct ClipVert {
    c: [f64; 4],
    uv: [f64; 2],
    p: [f64; 3],
}

fn lerp_vert(a: &ClipVert, b: &ClipVert, t: f64) -> ClipVert {
    let l = |x: f64, y: f64| x + (y - x) * t;
    ClipVert {
        c: [0, 1, 2, 3].map(|k| l(a.c[k], b.c[k])),
        uv: [0, 1].map(|k| l(a.uv[k], b.uv[k])),
        p: [0, 1, 2].map(|k| l(a.p[k], b.p[k])),
    }
}

/// Sutherland–Hodgman against one plane `d(c) >= 0`.
fn clip_plane(poly: &[ClipVert], d: impl Fn(&[f64; 4]) -> f64) -> Vec<ClipVert> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let (a, b) = (&poly[i], &poly[(i + 1) % poly.len()]);
        let (da, db) = (d(&a.c), d(&b.c));
        if da >= 0.0 {
            out.push(*a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            out.push(lerp_vert(a, b, da / (da - db)));
        }
    }
    out
}

/// Attribute planes, affine in screen space: a(x, y) = a0 + ax (x − x0) + ay (y − y0).
const N_ATTR: usize = 7; // z, 1/w, u/w, v/w, px/w, py/w, pz/w

struct ScreenTri {
    x: [i64; 3],
    y: [i64; 3],
    top_left: [bool; 3],
    bbox: [i64; 4],
    origin: [f64; 2],
    planes: [[f64; 3]; N_ATTR],
    face_index: u32,
}

impl ScreenTri {
    #[inline]
    fn covers(&self, sx: i64, sy: i64) -> bool {
        for k in 0..3 {
            let j = (k + 1) % 3;
            let (dx, dy) = (self.x[j] - self.x[k], self.y[j] - self.y[k]);
            let e = dx * (sy - self.y[k]) - dy * (sx - self.x[k]);
            if e < 0 || (e == 0 && !self.top_left[k]) {
                return false;
            }
        }
        true
    }
    #[inline]
    fn attr(&self, a: usize, fx: f64, fy: f64) -> f64 {
        let p = &self.planes[a];
        p[0] + p[1] * (fx - self.origin[0]) + p[2] * (fy - self.origin[1])
    }
}

fn build_triangles(scene: &Scene) -> Vec<ScreenTri> {
    let (w, h) = (scene.width as f64, scene.height as f64);
    let m = scene.camera.view_projection(w / h);
    let to_clip = |p: [f64; 3]| -> [f64; 4] {
        [0, 1, 2, 3].map(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
    };
    let g = GUARD_BAND;
    let mut out = Vec::new();
    for (fi, face) in scene.faces.iter().enumerate() {
        for tri in QUAD_TRIANGLES {
            let mut poly: Vec<ClipVert> = tri
                .iter()
                .map(|&k| ClipVert {
                    c: to_clip(face.corners[k]),
                    uv: CORNER_UV[k],
                    p: face.corners[k],
                })
                .collect();
            poly = clip_plane(&poly, |c| c[2]);
            poly = clip_plane(&poly, |c| g * c[3] - c[0]);
            poly = clip_plane(&poly, |c| g * c[3] + c[0]);
            poly = clip_plane(&poly, |c| g * c[3] - c[1]);
            poly = clip_plane(&poly, |c| g * c[3] + c[1]);
            if poly.len() < 3 {
                continue;
            }
            // Screen position (row 0 at the top), depth, 1/w and the attributes over w.
            let verts: Vec<([f64; 2], [f64; N_ATTR])> = poly
                .iter()
                .map(|v| {
                    let iw = 1.0 / v.c[3];
                    let s = [(v.c[0] * iw + 1.0) * 0.5 * w, (1.0 - v.c[1] * iw) * 0.5 * h];
                    let a = [
                        v.c[2] * iw,
                        iw,
                        v.uv[0] * iw,
                        v.uv[1] * iw,
                        v.p[0] * iw,
                        v.p[1] * iw,
                        v.p[2] * iw,
                    ];
                    (s, a)
                })
                .collect();
            for k in 1..verts.len() - 1 {
                if let Some(t) = screen_tri([&verts[0], &verts[k], &verts[k + 1]], fi as u32) {
                    out.push(t);
                }
            }
        }
    }
    out
}

/// The largest snapped coordinate a triangle may have, in subpixels (2^29: edge-function
/// products of differences then stay below 2^61). Clipped to the guard band, a vertex lies
/// within (GUARD_BAND + 1) / 2 image sides of the image, 2^23.4 subpixels at the largest
/// image; one beyond this comes from a projection that lost its precision (a camera whose
/// matrix holds values near f64's limits, such as a field of view of 1e-300 degrees), and is
/// not drawn rather than overflowing the edge functions.
const MAX_SNAPPED: f64 = (1u64 << 29) as f64;

fn screen_tri(v: [&([f64; 2], [f64; N_ATTR]); 3], face_index: u32) -> Option<ScreenTri> {
    let in_range = |x: f64| (x * SUBPIXEL_STEPS as f64).abs() <= MAX_SNAPPED;
    if !v.iter().all(|q| in_range(q.0[0]) && in_range(q.0[1])) {
        return None;
    }
    let snap = |x: f64| (x * SUBPIXEL_STEPS as f64).round() as i64;
    let (mut x, mut y) = (v.map(|q| snap(q.0[0])), v.map(|q| snap(q.0[1])));
    let area = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
    if area == 0 {
        return None;
    }
    if area < 0 {
        // Orient so that the inside has all edge functions > 0 (no culling: both facings
        // draw). The attribute planes below do not depend on vertex order.
        x.swap(1, 2);
        y.swap(1, 2);
    }
    let top_left = [0, 1, 2].map(|k| {
        let j = (k + 1) % 3;
        let (dx, dy) = (x[j] - x[k], y[j] - y[k]);
        (dy == 0 && dx > 0) || dy < 0
    });
    // Attribute planes from the unsnapped positions: the signal sees the exact geometry.
    let (p0, p1, p2) = (v[0].0, v[1].0, v[2].0);
    let det = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1]);
    if !det.is_finite() || det == 0.0 {
        return None;
    }
    let mut planes = [[0.0; 3]; N_ATTR];
    for (a, plane) in planes.iter_mut().enumerate() {
        let (a0, a1, a2) = (v[0].1[a], v[1].1[a], v[2].1[a]);
        let ax = ((a1 - a0) * (p2[1] - p0[1]) - (a2 - a0) * (p1[1] - p0[1])) / det;
        let ay = ((p1[0] - p0[0]) * (a2 - a0) - (p2[0] - p0[0]) * (a1 - a0)) / det;
        *plane = [a0, ax, ay];
    }
    Some(ScreenTri {
        x,
        y,
        top_left,
        bbox: [
            x.iter().copied().min().unwrap_or(0),
            y.iter().copied().min().unwrap_or(0),
            x.iter().copied().max().unwrap_or(0),
            y.iter().copied().max().unwrap_or(0),
        ],
        origin: p0,
        planes,
        face_index,
    })
}

/// Sample (a, b) of pixel (px, py) in sub-pixel units.
fn sample_positions(px: usize, py: usize, n: usize, seed: Option<u64>, out: &mut Vec<[i64; 2]>) {
    let steps = SUBPIXEL_STEPS as f64;
    let cell = steps / n as f64;
    let (bx, by) = (px as i64 * SUBPIXEL_STEPS, py as i64 * SUBPIXEL_STEPS);
    match seed {
        None => {
            for b in 0..n {
                for a in 0..n {
                    // Rounding keeps the grid symmetric about the pixel centre.
                    let sx = ((a as f64 + 0.5) * cell).round() as i64;
                    let sy = ((b as f64 + 0.5) * cell).round() as i64;
                    out.push([bx + sx, by + sy]);
                }
            }
        }
        Some(seed) => {
            let mut rng = SplitMix64::keyed(&[seed, px as u64, py as u64]);
            for b in 0..n {
                for a in 0..n {
                    let sx = ((a as f64 + rng.next_f64()) * cell).floor() as i64;
                    let sy = ((b as f64 + rng.next_f64()) * cell).floor() as i64;
                    out.push([
                        bx + sx.min(SUBPIXEL_STEPS - 1),
                        by + sy.min(SUBPIXEL_STEPS - 1),
                    ]);
                }
            }
        }
    }
}

struct RowOut {
    rgb: Vec<f32>,
    alpha: Vec<f32>,
    var: Vec<f32>,
    cov: Vec<Vec<FaceCount>>,
}

/// Renders `scene`'s geometry with `signal` (the scene's own texture is not read here, so any
/// signal, e.g. a Ptex asset's, can be used).
pub fn render(scene: &Scene, signal: &dyn Signal, settings: &RenderSettings) -> Result<Rendered> {
    scene.validate(&scene_origin(scene))?;
    settings.validate()?;
    let (w, h) = (scene.width as usize, scene.height as usize);
    let n = settings.samples_per_axis as usize;
    let tris = build_triangles(scene);
    let (tx, ty, bins) = bin_triangles(&tris, w, h);
    let rows: Vec<RowOut> = (0..ty)
        .into_par_iter()
        .map(|row| {
            render_tile_row(
                scene,
                signal,
                settings,
                &tris,
                &bins[row * tx..(row + 1) * tx],
                row,
            )
        })
        .collect();

    let mut rgb = Vec::with_capacity(3 * w * h);
    let mut alpha = Vec::with_capacity(w * h);
    let mut var = Vec::with_capacity(3 * w * h);
    let mut offsets = Vec::with_capacity(w * h + 1);
    let mut entries = Vec::new();
    offsets.push(0u32);
    for r in rows {
        rgb.extend(r.rgb);
        alpha.extend(r.alpha);
        var.extend(r.var);
        for c in r.cov {
            entries.extend(c);
            offsets.push(entries.len() as u32);
        }
    }
    let coverage = FaceCoverage {
        samples_per_pixel: (n * n) as u32,
        offsets,
        entries,
    };
    let edge_mask = (0..w * h).map(|i| coverage.is_edge(i)).collect();
    Ok(Rendered {
        width: scene.width,
        height: scene.height,
        samples_per_axis: settings.samples_per_axis,
        rgb,
        alpha,
        sample_variance: var,
        coverage,
        edge_mask,
        triangles: tris.len(),
    })
}

/// The pixels of one tile: columns `x0..x1`, rows `y0..y1`.
#[derive(Clone, Copy)]
struct TileRect {
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
}

/// Depth-tests the tile's triangles (`bin`, in scene order) at its samples (`pos`, `spp` per
/// pixel, row-major): `hit[s]` becomes the triangle nearest at sample s (`u32::MAX`: none).
fn depth_pass(
    tris: &[ScreenTri],
    bin: &[u32],
    tile: &TileRect,
    spp: usize,
    pos: &[[i64; 2]],
    depth: &mut [f64],
    hit: &mut [u32],
) {
    let TileRect { x0, x1, y0, y1 } = *tile;
    let tw = x1 - x0;
    let count = tw * (y1 - y0) * spp;
    depth[..count].fill(f64::INFINITY);
    hit[..count].fill(u32::MAX);
    let inv = 1.0 / SUBPIXEL_STEPS as f64;
    for &ti in bin {
        let t = &tris[ti as usize];
        let pxr = |v: i64| v.div_euclid(SUBPIXEL_STEPS);
        let (bx0, bx1) = (
            pxr(t.bbox[0]).max(x0 as i64),
            pxr(t.bbox[2]).min(x1 as i64 - 1),
        );
        let (by0, by1) = (
            pxr(t.bbox[1]).max(y0 as i64),
            pxr(t.bbox[3]).min(y1 as i64 - 1),
        );
        for py in by0..=by1 {
            for px in bx0..=bx1 {
                let base = (((py as usize - y0) * tw) + (px as usize - x0)) * spp;
                for s in base..base + spp {
                    let [sx, sy] = pos[s];
                    if !t.covers(sx, sy) {
                        continue;
                    }
                    let z = t.attr(0, sx as f64 * inv, sy as f64 * inv);
                    // Far plane: a GPU clips at depth 1; nearest wins, ties keep the earlier.
                    if z <= 1.0 && z < depth[s] {
                        depth[s] = z;
                        hit[s] = ti;
                    }
                }
            }
        }
    }
}

/// Bins the triangles into TILE×TILE-pixel tiles by bounding box: (tiles across, tiles down,
/// per tile the triangle indices in scene order).
fn bin_triangles(tris: &[ScreenTri], w: usize, h: usize) -> (usize, usize, Vec<Vec<u32>>) {
    let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    let tile_px = TILE as i64 * SUBPIXEL_STEPS;
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); tx * ty];
    for (ti, t) in tris.iter().enumerate() {
        let clampx = |v: i64| v.div_euclid(tile_px).clamp(0, tx as i64 - 1) as usize;
        let clampy = |v: i64| v.div_euclid(tile_px).clamp(0, ty as i64 - 1) as usize;
        if t.bbox[2] < 0
            || t.bbox[3] < 0
            || t.bbox[0] >= (w as i64) * SUBPIXEL_STEPS
            || t.bbox[1] >= (h as i64) * SUBPIXEL_STEPS
        {
            continue;
        }
        for by in clampy(t.bbox[1])..=clampy(t.bbox[3]) {
            for bx in clampx(t.bbox[0])..=clampx(t.bbox[2]) {
                bins[by * tx + bx].push(ti as u32);
            }
        }
    }
    (tx, ty, bins)
}

/// What one sample sees (from [`visit_samples`]): the nearest face and its uv there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvSample {
    /// The pixel (row 0 at the top).
    pub x: u32,
    pub y: u32,
    /// Index of the face in the scene's `faces`.
    pub face_index: u32,
    /// Face uv at the sample (perspective-correct, clamped to the face as the renderer does).
    pub uv: [f64; 2],
    /// ∂(u, v)/∂x and ∂(u, v)/∂y at the sample, in face uv per pixel: the exact derivatives of
    /// the triangle's perspective-correct interpolation (what a GPU's screen-space derivatives
    /// of the interpolated uv approximate).
    pub duv_dx: [f64; 2],
    pub duv_dy: [f64; 2],
}

/// Rasterises `scene`'s geometry (its texture is not read) with the renderer's rules — the
/// same triangles, snapping, fill rule and depth test as [`render`], at a regular n×n grid of
/// samples per pixel — and calls `visit` for every sample that hits a face, with the face
/// nearest there (so a face behind another is not visited where it is hidden). Rows of tiles
/// run in parallel, each with its own accumulator from `init`, visited tile by tile, pixel by
/// pixel, sample by sample; the accumulators come back in row order, so a caller that merges
/// them in that order gets the same result at any thread count.
pub fn visit_samples<A: Send>(
    scene: &Scene,
    samples_per_axis: u32,
    init: impl Fn() -> A + Sync,
    visit: impl Fn(&mut A, &UvSample) + Sync,
) -> Result<Vec<A>> {
    scene.validate(&scene_origin(scene))?;
    let settings = RenderSettings {
        samples_per_axis,
        seed: None,
    };
    settings.validate()?;
    let (w, h) = (scene.width as usize, scene.height as usize);
    let n = samples_per_axis as usize;
    let spp = n * n;
    let tris = build_triangles(scene);
    let (tx, ty, bins) = bin_triangles(&tris, w, h);
    let inv = 1.0 / SUBPIXEL_STEPS as f64;
    Ok((0..ty)
        .into_par_iter()
        .map(|row| {
            let mut acc = init();
            let (y0, y1) = (row * TILE, ((row + 1) * TILE).min(h));
            let mut pos = Vec::with_capacity(TILE * TILE * spp);
            let mut depth = vec![f64::INFINITY; TILE * TILE * spp];
            let mut hit = vec![u32::MAX; TILE * TILE * spp];
            for (col, bin) in bins[row * tx..(row + 1) * tx].iter().enumerate() {
                if bin.is_empty() {
                    continue;
                }
                let (x0, x1) = (col * TILE, ((col + 1) * TILE).min(w));
                let tw = x1 - x0;
                pos.clear();
                for py in y0..y1 {
                    for px in x0..x1 {
                        sample_positions(px, py, n, None, &mut pos);
                    }
                }
                let tile = TileRect { x0, x1, y0, y1 };
                depth_pass(&tris, bin, &tile, spp, &pos, &mut depth, &mut hit);
                for ly in 0..y1 - y0 {
                    for lx in 0..tw {
                        let base = (ly * tw + lx) * spp;
                        for s in base..base + spp {
                            let ti = hit[s];
                            if ti == u32::MAX {
                                continue;
                            }
                            let t = &tris[ti as usize];
                            let [sx, sy] = pos[s];
                            let (fx, fy) = (sx as f64 * inv, sy as f64 * inv);
                            // a = (a/w) / (1/w); ∂a/∂x = (∂(a/w)/∂x − a ∂(1/w)/∂x) / (1/w).
                            let iw = t.attr(1, fx, fy);
                            let (u, v) = (t.attr(2, fx, fy) / iw, t.attr(3, fx, fy) / iw);
                            let d = |k: usize, a: f64, axis: usize| {
                                (t.planes[k][axis] - a * t.planes[1][axis]) / iw
                            };
                            visit(
                                &mut acc,
                                &UvSample {
                                    x: (x0 + lx) as u32,
                                    y: (y0 + ly) as u32,
                                    face_index: t.face_index,
                                    uv: [u.clamp(0.0, 1.0), v.clamp(0.0, 1.0)],
                                    duv_dx: [d(2, u, 1), d(3, v, 1)],
                                    duv_dy: [d(2, u, 2), d(3, v, 2)],
                                },
                            );
                        }
                    }
                }
            }
            acc
        })
        .collect())
}

fn render_tile_row(
    scene: &Scene,
    signal: &dyn Signal,
    settings: &RenderSettings,
    tris: &[ScreenTri],
    bins: &[Vec<u32>],
    row: usize,
) -> RowOut {
    let (w, h) = (scene.width as usize, scene.height as usize);
    let n = settings.samples_per_axis as usize;
    let spp = n * n;
    let (y0, y1) = (row * TILE, ((row + 1) * TILE).min(h));
    let rows = y1 - y0;
    let mut out = RowOut {
        rgb: vec![0.0; 3 * w * rows],
        alpha: vec![0.0; w * rows],
        var: vec![0.0; 3 * w * rows],
        cov: vec![Vec::new(); w * rows],
    };
    let mut pos = Vec::with_capacity(TILE * TILE * spp);
    let mut depth = vec![f64::INFINITY; TILE * TILE * spp];
    let mut hit = vec![u32::MAX; TILE * TILE * spp];
    for (col, bin) in bins.iter().enumerate() {
        let (x0, x1) = (col * TILE, ((col + 1) * TILE).min(w));
        let tw = x1 - x0;
        pos.clear();
        for py in y0..y1 {
            for px in x0..x1 {
                sample_positions(px, py, n, settings.seed, &mut pos);
            }
        }
        let tile = TileRect { x0, x1, y0, y1 };
        depth_pass(tris, bin, &tile, spp, &pos, &mut depth, &mut hit);
        let inv = 1.0 / SUBPIXEL_STEPS as f64;
        // Shade and resolve.
        for ly in 0..rows {
            for lx in 0..tw {
                let base = (ly * tw + lx) * spp;
                let mut sum = [0.0f64; 3];
                let mut sq = [0.0f64; 3];
                let mut cov: Vec<FaceCount> = Vec::new();
                let mut covered = 0u32;
                for s in base..base + spp {
                    let ti = hit[s];
                    if ti == u32::MAX {
                        continue;
                    }
                    let t = &tris[ti as usize];
                    let [sx, sy] = pos[s];
                    let (fx, fy) = (sx as f64 * inv, sy as f64 * inv);
                    let iw = 1.0 / t.attr(1, fx, fy);
                    let a = |k: usize| t.attr(k, fx, fy) * iw;
                    let face = &scene.faces[t.face_index as usize];
                    // Snapping can put a covered sample a hair outside the exact triangle.
                    let at = SurfacePoint {
                        face: face.id,
                        index: t.face_index as usize,
                        uv: [a(2).clamp(0.0, 1.0), a(3).clamp(0.0, 1.0)],
                        p: [a(4), a(5), a(6)],
                    };
                    let c = signal.eval(&at);
                    for k in 0..3 {
                        sum[k] += c[k];
                        sq[k] += c[k] * c[k];
                    }
                    covered += 1;
                    match cov.binary_search_by_key(&face.id, |e| e.face) {
                        Ok(i) => cov[i].count += 1,
                        Err(i) => cov.insert(
                            i,
                            FaceCount {
                                face: face.id,
                                count: 1,
                            },
                        ),
                    }
                }
                let o = ly * w + x0 + lx;
                let inv_n = 1.0 / spp as f64;
                for k in 0..3 {
                    let mean = sum[k] * inv_n;
                    out.rgb[3 * o + k] = mean as f32;
                    out.var[3 * o + k] = (sq[k] * inv_n - mean * mean).max(0.0) as f32;
                }
                out.alpha[o] = (covered as f64 * inv_n) as f32;
                out.cov[o] = cov;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vert(x: f64, y: f64) -> ([f64; 2], [f64; N_ATTR]) {
        ([x, y], [0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    }

    /// A triangle within the guard band is drawn; one with a vertex beyond the snapped range
    /// (or not finite) is not, so its edge functions cannot overflow (a fuzz finding of
    /// views_json: a field of view of 2.9e-299 degrees put vertices near f64's limits, and
    /// the area's products overflowed i64).
    #[test]
    fn triangles_beyond_the_snapped_range_are_not_drawn() {
        let (a, b) = (vert(0.0, 0.0), vert(40_000.0, 0.0));
        assert!(screen_tri([&a, &b, &vert(0.0, 40_000.0)], 0).is_some());
        for far in [1e300, -3e6, f64::INFINITY, f64::NAN] {
            assert!(
                screen_tri([&a, &b, &vert(far, 10.0)], 0).is_none(),
                "x {far}"
            );
            assert!(
                screen_tri([&a, &b, &vert(10.0, far)], 0).is_none(),
                "y {far}"
            );
        }
    }
}
