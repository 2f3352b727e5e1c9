//! Stage: the continuous signal of a Ptex asset — the ideal surface value the verifier's CPU
//! reference renderer samples (DESIGN §7.2).
//!
//! What "the bilinear filter at vanishing width" means here. With all widths 0 the reference
//! bilinear filter (§17.4) clamps its kernel to one texel of the looked-up face, so
//! `S_F(u, v)` = bilinear interpolation of F's texel centres, blended across edges and
//! corners with the neighbours' data *read at F's resolution*. `S_F` is continuous on F's
//! closed square, and where the faces meeting at an edge or vertex have the same resolution
//! both sides agree on the boundary (the reference's edge and corner rules — valence-3 drop,
//! valence ≥ 5 symmetric split — are symmetric). Where resolutions differ they do not: F reads
//! G reduced to F's res, G reads F reduced to G's res, so `S_F ≠ S_G` on the shared edge
//! (by up to 0.2 on the fixtures). No choice of the filter's width fixes that without throwing
//! the finer data away, so the signal is `S_F` plus the smallest correction that makes it
//! continuous:
//!
//! * each edge segment (a whole edge, or half a main face's edge against a subface) gets one
//!   boundary function shared by both faces: `E(s) = ½(S_F(s) + S_G(s))`, tapered near each end
//!   to the vertex value `V` = the mean of `S_X` at that vertex over every face X around it
//!   (corners of any valence, T-vertices, mesh borders), over half a texel of the coarser side;
//!   on a mesh border `E = S_F`;
//! * inside F the difference `Δ = B − S_F` between that boundary function and F's own values
//!   is spread in by a Coons (boolean-sum) blend over half a texel of F from each edge:
//!   `value = S_F + Σ_e β_e Δ_e(proj_e) − Σ_corners β_e1 β_e2 Δ_corner`, `β = 1 − d/(½ texel)`.
//!
//! On every edge the value is exactly B (both faces compute the same B from the same points),
//! at every vertex exactly V, and inside each face it is continuous; hence it is continuous on
//! the whole surface. Where the reference is already continuous (equal resolutions around an
//! edge and its vertices) `Δ` is 0 up to rounding, and the signal *is* the reference bilinear
//! filter at width 0 — also in every face interior more than half a texel from an edge.
//!
//! Triangle meshes: the signal is the triangle filter at width 0 (§17.8), uncorrected.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::error::PtexError;
use super::filter::{FilterOptions, FilterType, PtexFilter};
use super::format::{FaceInfo, MeshType};
use super::read::PtexReader;

/// Longest vertex walk (valence) followed; the reference stops at 10, real meshes have less.
const MAX_WALK: usize = 64;

/// A vertex: a face corner (0..3, corner e = start of edge e), or the midpoint of a main
/// face's edge that two subfaces meet (a T-vertex).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum VRef {
    Corner(usize, usize),
    Mid(usize, usize),
}

/// One piece of a face's edge shared with one neighbour edge (or a mesh border).
#[derive(Debug, Clone, Copy)]
struct Segment {
    /// Range of the edge parameter s ∈ [0, 1] it covers.
    lo: f32,
    hi: f32,
    /// (face, its edge, a, b): the partner's edge parameter is `a + b·s`.
    partner: Option<(usize, usize, f32, f32)>,
    v_lo: VRef,
    v_hi: VRef,
    /// Taper length towards each end, in units of the segment (same from both sides).
    rho: f32,
}

/// The continuous signal of one texture (see the module comment). `Sync`.
pub struct AssetSignal<'a> {
    filter: PtexFilter<'a>,
    infos: &'a [FaceInfo],
    nch: usize,
    quad: bool,
    vertices: Mutex<HashMap<VRef, Arc<[f32]>>>,
}

impl<'a> AssetSignal<'a> {
    /// The signal of `tex` as opened (open it with `premultiply` for alpha textures that are
    /// rendered premultiplied).
    pub fn new(tex: &'a PtexReader) -> Self {
        let filter = PtexFilter::new(
            tex,
            FilterOptions {
                filter: FilterType::Bilinear,
                ..FilterOptions::default()
            },
        );
        Self {
            filter,
            infos: tex.face_infos(),
            nch: tex.info().nchannels,
            quad: tex.info().mesh_type == MeshType::Quad,
            vertices: Mutex::new(HashMap::new()),
        }
    }

    pub fn nchannels(&self) -> usize {
        self.nch
    }

    /// The signal of `face` at (u, v) (clamped to the face), normalised like the filter
    /// (uint8 → [0, 1]); writes `min(out.len(), nchannels)` channels from channel 0. A face id
    /// out of range or non-finite (u, v) writes NaN.
    pub fn eval(&self, face: usize, u: f32, v: f32, out: &mut [f32]) -> Result<(), PtexError> {
        let n = out.len().min(self.nch);
        let out = &mut out[..n];
        if face >= self.infos.len() || !u.is_finite() || !v.is_finite() {
            out.fill(f32::NAN);
            return Ok(());
        }
        let (u, v) = (u.clamp(0.0, 1.0), v.clamp(0.0, 1.0));
        self.raw(face, u, v, out)?;
        if !self.quad {
            return Ok(());
        }
        let fi = &self.infos[face];
        // β per edge (0 outside its band).
        let mut beta = [0.0f32; 4];
        for (e, b) in beta.iter_mut().enumerate() {
            let d = match e {
                0 => v,
                1 => 1.0 - u,
                2 => 1.0 - v,
                _ => u,
            };
            let h = band(fi, e);
            if d < h {
                *b = 1.0 - d / h;
            }
        }
        if beta.iter().all(|&b| b == 0.0) {
            return Ok(());
        }
        let mut tmp = vec![0.0f32; n];
        for (e, &b) in beta.iter().enumerate() {
            if b > 0.0 {
                let s = match e {
                    0 => u,
                    1 => v,
                    2 => 1.0 - u,
                    _ => 1.0 - v,
                };
                self.edge_delta(face, e, s, &mut tmp)?;
                for (o, d) in out.iter_mut().zip(&tmp) {
                    *o += b * d;
                }
            }
        }
        for c in 0..4 {
            // Corner c joins edge c (which starts there) and edge c − 1 (which ends there).
            let bb = beta[c] * beta[(c + 3) % 4];
            if bb > 0.0 {
                let vc = self.vertex_value(VRef::Corner(face, c))?;
                let (cu, cv) = corner_uv(c);
                self.raw(face, cu, cv, &mut tmp)?;
                for ((o, t), vv) in out.iter_mut().zip(&tmp).zip(vc.iter()) {
                    *o -= bb * (vv - t);
                }
            }
        }
        Ok(())
    }

    /// The reference filter's value: bilinear at width 0 (triangle filter on triangle meshes).
    fn raw(&self, face: usize, u: f32, v: f32, out: &mut [f32]) -> Result<(), PtexError> {
        let n = out.len();
        self.filter
            .eval(out, 0, n, face, u, v, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
            .map(|_| ())
    }

    fn info(&self, face: i32) -> Option<&FaceInfo> {
        usize::try_from(face).ok().and_then(|f| self.infos.get(f))
    }

    /// The segment of `face`'s edge `e` that contains parameter s.
    fn segment(&self, face: usize, e: usize, s: f32) -> Segment {
        let fi = &self.infos[face];
        let along = |i: &FaceInfo, e: usize| res_along(i, e);
        let full = |partner: Option<(usize, usize, f32, f32)>, n_other: f32| {
            let nf = along(fi, e);
            Segment {
                lo: 0.0,
                hi: 1.0,
                partner,
                v_lo: VRef::Corner(face, e),
                v_hi: VRef::Corner(face, (e + 1) % 4),
                rho: taper(nf.min(n_other)),
            }
        };
        let g = fi.adjfaces[e];
        let Some(gi) = self.info(g) else {
            return full(None, f32::INFINITY);
        };
        let g = g as usize;
        let ae = fi.adjedge(e);
        match (fi.is_subface(), gi.is_subface()) {
            (false, true) => {
                // Two subfaces along this edge: the primary (adj[e]) on s ∈ [0, ½].
                let nf = along(fi, e) * 0.5;
                if s <= 0.5 {
                    Segment {
                        lo: 0.0,
                        hi: 0.5,
                        partner: Some((g, ae, 1.0, -2.0)),
                        v_lo: VRef::Corner(face, e),
                        v_hi: VRef::Mid(face, e),
                        rho: taper(nf.min(along(gi, ae))),
                    }
                } else {
                    let second = self.secondary(g, ae, face);
                    let n_other = second
                        .and_then(|(q, y)| Some(along(self.infos.get(q)?, y)))
                        .unwrap_or(f32::INFINITY);
                    Segment {
                        lo: 0.5,
                        hi: 1.0,
                        partner: second.map(|(q, y)| (q, y, 2.0, -2.0)),
                        v_lo: VRef::Mid(face, e),
                        v_hi: VRef::Corner(face, (e + 1) % 4),
                        rho: taper(nf.min(n_other)),
                    }
                }
            }
            (true, false) => {
                // This subface covers one half of the main face's edge.
                let primary = gi.adjfaces[ae] == face as i32;
                let a = if primary { 0.5 } else { 1.0 };
                full(Some((g, ae, a, -0.5)), along(gi, ae) * 0.5)
            }
            _ => full(Some((g, ae, 1.0, -1.0)), along(gi, ae)),
        }
    }

    /// The other subface along a main face's edge whose primary subface is `p` (meeting the
    /// main face on p's edge `pe`), and its edge on the main face.
    fn secondary(&self, p: usize, pe: usize, main: usize) -> Option<(usize, usize)> {
        let pi = self.infos.get(p)?;
        let q = pi.adjfaces[(pe + 3) % 4];
        let qi = self.info(q)?;
        let y = (0..4).find(|&y| qi.adjfaces[y] == main as i32)?;
        Some((q as usize, y))
    }

    /// Δ_e(s) = B(s) − S_F(s) on edge e of `face`.
    fn edge_delta(&self, face: usize, e: usize, s: f32, out: &mut [f32]) -> Result<(), PtexError> {
        let n = out.len();
        let seg = self.segment(face, e, s);
        let mut sf = vec![0.0f32; n];
        let (pu, pv) = edge_point(e, s);
        self.raw(face, pu, pv, &mut sf)?;
        // B starts as E(s).
        self.edge_mean(face, e, &seg, s, Some(&sf), out)?;
        let len = seg.hi - seg.lo;
        let tau = if len > 0.0 { (s - seg.lo) / len } else { 0.0 };
        let mut tmp = vec![0.0f32; n];
        for (lambda, vref, at) in [
            (1.0 - tau / seg.rho, seg.v_lo, seg.lo),
            (1.0 - (1.0 - tau) / seg.rho, seg.v_hi, seg.hi),
        ] {
            if lambda > 0.0 {
                let vv = self.vertex_value(vref)?;
                self.edge_mean(face, e, &seg, at, None, &mut tmp)?;
                for ((o, t), x) in out.iter_mut().zip(&tmp).zip(vv.iter()) {
                    *o += lambda * (x - t);
                }
            }
        }
        for (o, f) in out.iter_mut().zip(&sf) {
            *o -= f;
        }
        Ok(())
    }

    /// E(s): the mean of both faces' reference values at the edge point (F's alone on a
    /// border). `sf` is S_F at that point if already known.
    fn edge_mean(
        &self,
        face: usize,
        e: usize,
        seg: &Segment,
        s: f32,
        sf: Option<&[f32]>,
        out: &mut [f32],
    ) -> Result<(), PtexError> {
        match sf {
            Some(x) => out.copy_from_slice(x),
            None => {
                let (pu, pv) = edge_point(e, s);
                self.raw(face, pu, pv, out)?;
            }
        }
        if let Some((g, ge, a, b)) = seg.partner {
            let mut sg = vec![0.0f32; out.len()];
            let (gu, gv) = edge_point(ge, (a + b * s).clamp(0.0, 1.0));
            self.raw(g, gu, gv, &mut sg)?;
            for (o, x) in out.iter_mut().zip(&sg) {
                *o = 0.5 * (*o + x);
            }
        }
        Ok(())
    }

    /// V: the mean over the faces around the vertex of their reference values there, summed
    /// in a canonical order so every face computes the same bits. Cached.
    fn vertex_value(&self, v: VRef) -> Result<Arc<[f32]>, PtexError> {
        if let Some(x) = self.lock().get(&v) {
            return Ok(x.clone());
        }
        let mut pts = self.incidences(v);
        pts.sort();
        pts.dedup();
        let n = self.nch;
        let mut sum = vec![0.0f32; n];
        let mut tmp = vec![0.0f32; n];
        for &p in &pts {
            let (f, u, v) = point_of(p);
            self.raw(f, u, v, &mut tmp)?;
            for (s, t) in sum.iter_mut().zip(&tmp) {
                *s += t;
            }
        }
        let k = pts.len().max(1) as f32;
        let val: Arc<[f32]> = sum.into_iter().map(|s| s / k).collect();
        self.lock().insert(v, val.clone());
        Ok(val)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<VRef, Arc<[f32]>>> {
        self.vertices.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Every (face, corner or edge midpoint) at the vertex, walking the adjacency clockwise
    /// and, from a mesh border, counter-clockwise (§15.1), through subface T-vertices (§15.2).
    fn incidences(&self, v: VRef) -> Vec<VRef> {
        let (f, c) = match v {
            VRef::Mid(f, e) => return self.t_vertex(f, e),
            VRef::Corner(f, c) => (f, c),
        };
        let start = (f, c);
        let mut out = vec![v];
        let (mut x, mut k) = start;
        let mut closed = false;
        for _ in 0..MAX_WALK {
            let xi = &self.infos[x];
            let Some(ni) = self.info(xi.adjfaces[k]) else {
                break;
            };
            let nf = xi.adjfaces[k] as usize;
            let ae = xi.adjedge(k);
            if xi.is_subface() && !ni.is_subface() && ni.adjfaces[ae] == x as i32 {
                // A primary subface's corner on the middle of the main face's edge.
                return self.t_vertex(nf, ae);
            }
            let next = (nf, (ae + 1) % 4);
            if next == start {
                closed = true;
                break;
            }
            if out.contains(&VRef::Corner(next.0, next.1)) {
                break;
            }
            out.push(VRef::Corner(next.0, next.1));
            (x, k) = next;
        }
        if closed {
            return out;
        }
        let (mut x, mut k) = start;
        for _ in 0..MAX_WALK {
            let xi = &self.infos[x];
            let ke = (k + 3) % 4;
            let Some(ni) = self.info(xi.adjfaces[ke]) else {
                break;
            };
            let nf = xi.adjfaces[ke] as usize;
            let ae = xi.adjedge(ke);
            let next = match (xi.is_subface(), ni.is_subface()) {
                (true, false) if ni.adjfaces[ae] != x as i32 => return self.t_vertex(nf, ae),
                (false, true) => {
                    // The corner is the far end of the secondary subface along this edge.
                    match self.secondary(nf, ae, x) {
                        Some(q) => q,
                        None => break,
                    }
                }
                _ => (nf, ae),
            };
            if next == start || out.contains(&VRef::Corner(next.0, next.1)) {
                break;
            }
            out.push(VRef::Corner(next.0, next.1));
            (x, k) = next;
        }
        out
    }

    /// The three faces at the T-vertex in the middle of main face `f`'s edge e.
    fn t_vertex(&self, f: usize, e: usize) -> Vec<VRef> {
        let mut out = vec![VRef::Mid(f, e)];
        let fi = &self.infos[f];
        let p = fi.adjfaces[e];
        if self.info(p).is_some_and(|pi| pi.is_subface()) {
            let (p, pe) = (p as usize, fi.adjedge(e));
            out.push(VRef::Corner(p, pe));
            if let Some((q, y)) = self.secondary(p, pe, f) {
                out.push(VRef::Corner(q, (y + 1) % 4));
            }
        }
        out
    }
}

/// Texels along edge e (u res for edges 0 and 2, v res for 1 and 3).
fn res_along(fi: &FaceInfo, e: usize) -> f32 {
    if e.is_multiple_of(2) {
        fi.res.u() as f32
    } else {
        fi.res.v() as f32
    }
}

/// The correction band of edge e: half a texel of the face across the edge.
fn band(fi: &FaceInfo, e: usize) -> f32 {
    let r = if e.is_multiple_of(2) {
        fi.res.v()
    } else {
        fi.res.u()
    } as f32;
    (0.5 / r).min(0.5)
}

/// The taper towards a vertex: half a texel of the coarser side, in segment units.
fn taper(texels: f32) -> f32 {
    (0.5 / texels.max(1e-6)).min(0.5)
}

fn corner_uv(c: usize) -> (f32, f32) {
    match c & 3 {
        0 => (0.0, 0.0),
        1 => (1.0, 0.0),
        2 => (1.0, 1.0),
        _ => (0.0, 1.0),
    }
}

/// The point at parameter s along edge e, from corner e to corner e + 1.
fn edge_point(e: usize, s: f32) -> (f32, f32) {
    match e & 3 {
        0 => (s, 0.0),
        1 => (1.0, s),
        2 => (1.0 - s, 1.0),
        _ => (0.0, 1.0 - s),
    }
}

fn point_of(v: VRef) -> (usize, f32, f32) {
    match v {
        VRef::Corner(f, c) => {
            let (u, v) = corner_uv(c);
            (f, u, v)
        }
        VRef::Mid(f, e) => {
            let (u, v) = edge_point(e, 0.5);
            (f, u, v)
        }
    }
}
