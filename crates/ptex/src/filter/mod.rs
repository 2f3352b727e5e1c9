//! Stage: filtering a Ptex texture exactly as the reference `PtexFilter` does
//! (ptex-format.md §17): the quad point filter, the separable filters (bilinear, box and the
//! width-4 family — gaussian, bicubic, bspline, catmullrom, mitchell) with edge and corner
//! blending (`separable`), and the triangle point and ellipse filters (`triangle`).
//!
//! Every result is bit-exact with the reference when the inputs are the same float32 values:
//! all arithmetic is f32, evaluated in the order §17 gives (Rust never fuses a multiply-add
//! unless asked to), with the C library's `expf` (`f32::exp`).
//!
//! Face data at every resolution the kernels ask for comes from the reader's
//! `face_data_at` (= the reference `getData(face, res)`), converted once to f32 native units and
//! kept in a bounded, thread-safe cache (`TexelCache`) the way the reference caches its
//! reductions; a `PtexFilter` is `Sync`, so any number of threads may call `eval` at once.

mod cache;
mod samples;
mod separable;
mod triangle;

use std::sync::Arc;

use super::error::PtexError;
use super::format::{BorderMode, DataType, EdgeFilterMode, FaceInfo, MeshType, Res};
use super::read::PtexReader;

pub use cache::TexelCache;
pub use samples::run_filter_samples;

use cache::Texels;

/// The reference's filter types (Ptexture.h `FilterType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FilterType {
    Point,
    Bilinear,
    Box,
    Gaussian,
    /// Bicubic with the caller's sharpness.
    Bicubic,
    /// Bicubic with sharpness 0.
    BSpline,
    /// Bicubic with sharpness 1.
    CatmullRom,
    /// Bicubic with sharpness 2/3.
    Mitchell,
}

impl FilterType {
    /// The names used by the fixtures' `*.filter.json` files.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "point" => Self::Point,
            "bilinear" => Self::Bilinear,
            "box" => Self::Box,
            "gaussian" => Self::Gaussian,
            "bicubic" => Self::Bicubic,
            "bspline" => Self::BSpline,
            "catmullrom" => Self::CatmullRom,
            "mitchell" => Self::Mitchell,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Point => "point",
            Self::Bilinear => "bilinear",
            Self::Box => "box",
            Self::Gaussian => "gaussian",
            Self::Bicubic => "bicubic",
            Self::BSpline => "bspline",
            Self::CatmullRom => "catmullrom",
            Self::Mitchell => "mitchell",
        }
    }
}

/// `PtexFilter::Options` (§17.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOptions {
    pub filter: FilterType,
    /// Interpolate between two resolution levels (width-4 family only).
    pub lerp: bool,
    /// Bicubic sharpness (only `Bicubic` reads it).
    pub sharpness: f32,
    /// Do not blend across edges: fold the kernel onto the face (separable filters only).
    pub noedgeblend: bool,
}

impl Default for FilterOptions {
    /// The reference's defaults: box, no lerp, sharpness 0, edge blending on.
    fn default() -> Self {
        Self {
            filter: FilterType::Box,
            lerp: false,
            sharpness: 0.0,
            noedgeblend: false,
        }
    }
}

/// Which evaluator a filter uses (getFilter's dispatch, §17.1).
#[derive(Debug, Clone, Copy)]
enum Kind {
    QuadPoint,
    Separable(separable::Builder),
    TriPoint,
    Triangle,
}

/// Default texel cache budget: enough for the reductions of a typical asset's working set.
pub const DEFAULT_CACHE_BYTES: usize = 256 << 20;

/// A filter on one texture. Borrows the reader; `Sync`.
pub struct PtexFilter<'a> {
    tex: &'a PtexReader,
    opts: FilterOptions,
    kind: Kind,
    cache: Arc<TexelCache>,
    nchannels: usize,
    one: f32,
    /// `f32(1/One)`: the point filter and the constant shortcut multiply by it (§17.0).
    inv_one: f32,
    umode: BorderMode,
    vmode: BorderMode,
    tanvec: bool,
}

impl<'a> PtexFilter<'a> {
    /// `PtexFilter::getFilter(tex, opts)` with its own texel cache.
    pub fn new(tex: &'a PtexReader, opts: FilterOptions) -> Self {
        Self::with_cache(tex, opts, Arc::new(TexelCache::new(DEFAULT_CACHE_BYTES)))
    }

    /// As `new`, sharing `cache` — which must only ever hold data of this same `tex`.
    pub fn with_cache(tex: &'a PtexReader, opts: FilterOptions, cache: Arc<TexelCache>) -> Self {
        let info = tex.info();
        let kind = match (info.mesh_type, opts.filter) {
            (MeshType::Triangle, FilterType::Point) => Kind::TriPoint,
            (MeshType::Triangle, _) => Kind::Triangle,
            (MeshType::Quad, FilterType::Point) => Kind::QuadPoint,
            (MeshType::Quad, f) => Kind::Separable(separable::Builder::new(f, &opts)),
        };
        let one = info.data_type.one();
        Self {
            tex,
            opts,
            kind,
            cache,
            nchannels: info.nchannels,
            one,
            inv_one: inv_one(info.data_type),
            umode: info.u_border_mode,
            vmode: info.v_border_mode,
            tanvec: info.edge_filter_mode == EdgeFilterMode::TanVec,
        }
    }

    /// Another filter on the same texture, sharing this one's texel cache.
    pub fn with_options(&self, opts: FilterOptions) -> PtexFilter<'a> {
        Self::with_cache(self.tex, opts, self.cache.clone())
    }

    pub fn options(&self) -> FilterOptions {
        self.opts
    }

    pub fn texture(&self) -> &'a PtexReader {
        self.tex
    }

    pub fn cache(&self) -> &Arc<TexelCache> {
        &self.cache
    }

    /// `PtexFilter::eval`: filters channels `firstchan..firstchan+n` of `face` around (u, v)
    /// with the footprint spanned by the two vectors (uw1, vw1), (uw2, vw2), scaled by `width`
    /// and widened by `blur`, and writes `n = min(nchan, nchannels − firstchan, result.len())`
    /// values; returns n. Like the reference it writes nothing (returns 0) for a face id out of
    /// range or no channels; non-finite inputs give NaN results. Errors only when face data
    /// cannot be read.
    #[allow(clippy::too_many_arguments)]
    pub fn eval(
        &self,
        result: &mut [f32],
        firstchan: usize,
        nchan: usize,
        face: usize,
        u: f32,
        v: f32,
        uw1: f32,
        vw1: f32,
        uw2: f32,
        vw2: f32,
        width: f32,
        blur: f32,
    ) -> Result<usize, PtexError> {
        let n = nchan
            .min(self.nchannels.saturating_sub(firstchan))
            .min(result.len());
        if n == 0 || face >= self.tex.nfaces() {
            return Ok(0);
        }
        let out = &mut result[..n];
        let finite = match self.kind {
            Kind::QuadPoint | Kind::TriPoint => u.is_finite() && v.is_finite(),
            _ => [u, v, uw1, vw1, uw2, vw2, width, blur]
                .iter()
                .all(|x| x.is_finite()),
        };
        if !finite {
            // The reference's behaviour is undefined here (float → int of NaN); say so.
            out.fill(f32::NAN);
            return Ok(n);
        }
        let q = Query {
            first: firstchan,
            face,
            u,
            v,
            uw1,
            vw1,
            uw2,
            vw2,
            width,
            blur,
        };
        match self.kind {
            Kind::QuadPoint => self.point_quad(out, &q)?,
            Kind::TriPoint => self.point_tri(out, &q)?,
            Kind::Separable(b) => separable::eval(self, b, out, &q)?,
            Kind::Triangle => triangle::eval(self, out, &q)?,
        }
        Ok(n)
    }

    fn face_info(&self, face: i32) -> Option<&'a FaceInfo> {
        usize::try_from(face)
            .ok()
            .and_then(|f| self.tex.face_infos().get(f))
    }

    /// Face data of `face` at `res` in f32 native units, through the cache.
    fn texels(&self, face: usize, res: Res) -> Result<Arc<Texels>, PtexError> {
        self.cache.get_or_load(face, res, || {
            let data = self.tex.face_data_at(face, res)?;
            Ok(Texels::from_face_data(
                &data,
                self.tex.info().data_type,
                self.nchannels,
            ))
        })
    }

    /// The normalised constant value (nbconstant shortcut, §17.3 step 1).
    fn write_constant(&self, out: &mut [f32], face: usize, first: usize) {
        let dt = self.tex.info().data_type;
        let ds = dt.size();
        let px = self.tex.constant_value(face);
        for (i, o) in out.iter_mut().enumerate() {
            let c = first + i;
            *o = px
                .get(c * ds..(c + 1) * ds)
                .map_or(0.0, |b| super::utils::value_to_f32(dt, b) * self.inv_one);
        }
    }

    fn write_texel(&self, out: &mut [f32], t: &Texels, x: usize, y: usize, first: usize) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = t.get(x, y, first + i).unwrap_or(0.0) * self.inv_one;
        }
    }

    /// §17.2: nearest texel of the full-res face; border modes are ignored.
    fn point_quad(&self, out: &mut [f32], q: &Query) -> Result<(), PtexError> {
        let Some(fi) = self.face_info(q.face as i32) else {
            return Ok(());
        };
        let (ru, rv) = (fi.res.u() as i32, fi.res.v() as i32);
        let ui = ((q.u * ru as f32) as i32).clamp(0, ru - 1);
        let vi = ((q.v * rv as f32) as i32).clamp(0, rv - 1);
        let t = self.texels(q.face, fi.res)?;
        self.write_texel(out, &t, ui as usize, vi as usize, q.first);
        Ok(())
    }

    /// §17.7: the even or odd triangular texel containing (u, v).
    fn point_tri(&self, out: &mut [f32], q: &Query) -> Result<(), PtexError> {
        let Some(fi) = self.face_info(q.face as i32) else {
            return Ok(());
        };
        let r = fi.res.u() as i32;
        let ut = q.u * r as f32;
        let vt = q.v * r as f32;
        let ui = (ut as i32).clamp(0, r - 1);
        let vi = (vt as i32).clamp(0, r - 1);
        let uf = ut - ui as f32;
        let vf = vt - vi as f32;
        let (x, y) = if uf + vf <= 1.0 {
            (ui, vi)
        } else {
            (r - 1 - vi, r - 1 - ui)
        };
        let t = self.texels(q.face, fi.res)?;
        self.write_texel(out, &t, x as usize, y as usize, q.first);
        Ok(())
    }
}

/// One `eval` call's inputs.
#[derive(Debug, Clone, Copy)]
struct Query {
    first: usize,
    face: usize,
    u: f32,
    v: f32,
    uw1: f32,
    vw1: f32,
    uw2: f32,
    vw2: f32,
    width: f32,
    blur: f32,
}

fn inv_one(dt: DataType) -> f32 {
    1.0 / dt.one()
}

// ---------------------------------------------------------------------------------------------
// PtexUtils helpers (§17.0)

/// `PtexUtils::min`: `a < b ? a : b` (not IEEE minNum: a NaN `a` gives `b`).
#[inline]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `PtexUtils::max`: `a > b ? a : b`.
#[inline]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// `calcResFromWidth`: 127 − the biased exponent of w.
#[inline]
fn calc_res(w: f32) -> i32 {
    127 - ((w.to_bits() >> 23) & 0xff) as i32
}

/// `reciprocalPow2(p)` = 2^−p, exact for −126 ≤ p ≤ 127 (the only range used).
#[inline]
fn rp2(p: i32) -> f32 {
    let e = (127 - p).clamp(1, 254) as u32;
    f32::from_bits(e << 23)
}

/// 2^l as f32 for 0 ≤ l ≤ 127 (l is clamped to that range).
#[inline]
fn pow2f(l: i32) -> f32 {
    let e = (127 + l).clamp(127, 254) as u32;
    f32::from_bits(e << 23)
}

/// Sequential f32 sum from 0 (the reference's `accumulate`).
#[inline]
fn sum(k: &[f32]) -> f32 {
    let mut s = 0.0f32;
    for &x in k {
        s += x;
    }
    s
}
