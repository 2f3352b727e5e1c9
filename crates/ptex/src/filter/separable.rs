//! The separable filters of quad meshes (§17.3–§17.6): the per-axis kernel builders
//! (bilinear, box, width-4 family), the kernel operations (split, merge, rotate, up/downres,
//! makeSymmetric), and the driver that splits a kernel across edges, corners of any valence,
//! subfaces and T-corners and accumulates it over the face data.

use super::cache::Texels;
use super::{calc_res, fmax, fmin, pow2f, rp2, sum, FilterOptions, FilterType, PtexFilter, Query};
use crate::error::PtexError;
use crate::format::{BorderMode, FaceInfo, Res};

/// Tap buffer size. Builders make at most 10 taps per axis; only kernels at res 1 (≤ 3 taps)
/// are ever upres'd, so 16 is never reached.
const KMAX: usize = 16;

/// Recursion bound for subface splitting: real adjacency needs a few levels; broken adjacency
/// must not overflow the stack.
const MAX_DEPTH: u32 = 24;

/// The per-axis builder and its constants (§17.4).
#[derive(Debug, Clone, Copy)]
pub(super) enum Builder {
    Bilinear,
    Box,
    Width4 { kf: KernelFn, lerp: bool },
}

#[derive(Debug, Clone, Copy)]
pub(super) enum KernelFn {
    Gaussian,
    Bicubic([f32; 7]),
}

impl Builder {
    pub(super) fn new(f: FilterType, o: &FilterOptions) -> Self {
        let bicubic = |s: f32| Self::Width4 {
            kf: KernelFn::bicubic(s),
            lerp: o.lerp,
        };
        match f {
            FilterType::Bilinear => Self::Bilinear,
            FilterType::Gaussian => Self::Width4 {
                kf: KernelFn::Gaussian,
                lerp: o.lerp,
            },
            FilterType::Bicubic => bicubic(o.sharpness),
            FilterType::BSpline => bicubic(0.0),
            FilterType::CatmullRom => bicubic(1.0),
            FilterType::Mitchell => bicubic((2.0f64 / 3.0) as f32),
            // Point never reaches here; box is also the reference's fallback.
            FilterType::Box | FilterType::Point => Self::Box,
        }
    }

    /// One axis: (log2 res, first tap index, taps).
    fn axis(&self, x: f32, w: f32, fl: i32) -> Axis {
        match *self {
            Self::Bilinear => bilinear_axis(x, w, fl),
            Self::Box => box_axis(x, w, fl),
            Self::Width4 { kf, lerp } => width4_axis(x, w, fl, kf, lerp),
        }
    }
}

impl KernelFn {
    fn bicubic(sharpness: f32) -> Self {
        let b = 1.0 - sharpness;
        let t = (1.0f64 / 3.0) as f32;
        let t2 = (2.0f64 / 3.0) as f32;
        Self::Bicubic([
            1.5 - b,
            1.5 * b - 2.5,
            1.0 - t * b,
            t * b - 0.5,
            2.5 - 1.5 * b,
            2.0 * b - 4.0,
            2.0 - t2 * b,
        ])
    }

    #[inline]
    fn k(&self, x: f32) -> f32 {
        match self {
            Self::Gaussian => ((-2.0 * x) * x).exp(),
            Self::Bicubic(c) => {
                let a = x.abs();
                if a < 1.0 {
                    ((c[0] * a + c[1]) * a) * a + c[2]
                } else if a < 2.0 {
                    ((c[3] * a + c[4]) * a + c[5]) * a + c[6]
                } else {
                    0.0
                }
            }
        }
    }
}

/// The Hermite blur used to blend between levels.
#[inline]
fn hermite(x: f32) -> f32 {
    let a = x.abs();
    if a < 1.0 {
        ((2.0 * a - 3.0) * a) * a + 1.0
    } else {
        0.0
    }
}

struct Axis {
    l: i32,
    start: i32,
    n: usize,
    k: [f32; KMAX],
}

impl Axis {
    fn new(l: i32, start: i32) -> Self {
        Self {
            l,
            start,
            n: 0,
            k: [0.0; KMAX],
        }
    }
    fn push(&mut self, t: f32) {
        if self.n < KMAX {
            self.k[self.n] = t;
            self.n += 1;
        }
    }
}

fn bilinear_axis(x: f32, w: f32, fl: i32) -> Axis {
    let w = fmax(fmin(w, 1.0), rp2(fl));
    let l = calc_res(w);
    let p = x * pow2f(l) - 0.5;
    let fp = p.floor();
    let fr = p - fp;
    let mut a = Axis::new(l, fp as i32);
    a.push(1.0 - fr);
    a.push(fr);
    a
}

fn box_axis(x: f32, w: f32, fl: i32) -> Axis {
    let w = fmax(fmin(w, 1.0), rp2(fl));
    let l = calc_res(w);
    let r = pow2f(l);
    let xc = x * r;
    let wp = w * r;
    let a = xc - 0.5 * wp;
    let b = xc + 0.5 * wp;
    let fa = a.floor();
    let fb = b.ceil();
    let start = fa as i32;
    let m = (fb as i32).saturating_sub(start);
    let f1 = 1.0 - (a - fa);
    let f2 = 1.0 - (fb - b);
    let mut ax = Axis::new(l, start);
    if m == 1 {
        ax.push(f1 + f2 - 1.0);
    } else if m >= 2 {
        ax.push(f1);
        for _ in 0..m - 2 {
            ax.push(1.0);
        }
        ax.push(f2);
    }
    ax
}

fn width4_axis(x: f32, w: f32, fl: i32, kf: KernelFn, lerp: bool) -> Axis {
    let w = fmax(w, rp2(fl));
    let l = calc_res(w);
    if w >= 1.0 {
        // One level only (l = 0): the Hermite blend of the two nearest texels.
        let p = x - 0.5;
        let fp = p.floor();
        let t0 = hermite(p - fp);
        let mut a = Axis::new(0, fp as i32);
        a.push(t0);
        a.push(1.0 - t0);
        return a;
    }
    let lo = 1.0 / pow2f(l);
    let l2 = if lerp { (w - lo) / lo } else { 0.0 };
    let l1 = 1.0 - l2;
    if w >= 0.25 {
        if w < 0.5 {
            let p = x * 4.0 - 0.5;
            let a = ((p - 2.0).ceil() as i32) & !1;
            let b = (((p + 2.0).ceil() as i32).saturating_add(1)) & !1;
            let m = b.saturating_sub(a).clamp(0, KMAX as i32);
            let x1 = a as f32 - p;
            let mut ax = Axis::new(2, a);
            let mut i = 0;
            while i + 1 < m {
                let xa = x1 + i as f32;
                let xb = xa + 1.0;
                let xc = (xa + xb) * 0.25;
                let s = 1.0 / (w + 0.75);
                let ka = kf.k(xa);
                let kb = kf.k(xb);
                let kc = hermite(xc * s);
                ax.push(ka * l1 + kc * l2);
                ax.push(kb * l1 + kc * l2);
                i += 2;
            }
            ax
        } else {
            let p = x * 2.0 - 0.5;
            let start = ((x - 0.5).floor() as i32).saturating_mul(2);
            let x1 = start as f32 - p;
            let mut ax = Axis::new(1, start);
            for i in [0, 2] {
                let xa = x1 + i as f32;
                let xb = xa + 1.0;
                let xc = (xa + xb) * 0.5;
                let s = 1.0 / (w * 1.5 + 0.5);
                let ka = hermite(xa * s);
                let kb = hermite(xb * s);
                let kc = hermite(xc * s);
                ax.push(ka * l1 + kc * l2);
                ax.push(kb * l1 + kc * l2);
            }
            ax
        }
    } else {
        let r = pow2f(l);
        let p = x * r - 0.5;
        let wp = w * r;
        let d = 2.0 * wp;
        let mut a = (p - d).ceil() as i32;
        let mut b = (p + d).ceil() as i32;
        if l2 != 0.0 {
            a &= !1;
            b = b.saturating_add(1) & !1;
            let m = b.saturating_sub(a).clamp(0, KMAX as i32);
            let step = 1.0 / wp;
            let x1 = (a as f32 - p) * step;
            let mut ax = Axis::new(l, a);
            let mut i = 0;
            while i + 1 < m {
                let xa = x1 + i as f32 * step;
                let xb = xa + step;
                let xc = (xa + xb) * 0.5;
                let kc = kf.k(xc);
                ax.push(kf.k(xa) * l1 + kc * l2);
                ax.push(kf.k(xb) * l1 + kc * l2);
                i += 2;
            }
            ax
        } else {
            let m = b.saturating_sub(a).clamp(0, KMAX as i32);
            let x1 = (a as f32 - p) / wp;
            let step = 1.0 / wp;
            let mut ax = Axis::new(l, a);
            for i in 0..m {
                ax.push(kf.k(x1 + i as f32 * step));
            }
            ax
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The kernel (PtexSeparableKernel)

#[derive(Debug, Clone, Copy)]
struct Kernel {
    ul: i32,
    vl: i32,
    u: i32,
    v: i32,
    uw: i32,
    vw: i32,
    ku: [f32; KMAX],
    kv: [f32; KMAX],
    rot: i32,
}

impl Kernel {
    fn from_axes(a: Axis, b: Axis) -> Self {
        Self {
            ul: a.l,
            vl: b.l,
            u: a.start,
            v: b.start,
            uw: a.n as i32,
            vw: b.n as i32,
            ku: a.k,
            kv: b.k,
            rot: 0,
        }
    }

    fn empty(&self) -> bool {
        self.uw <= 0 || self.vw <= 0
    }
    fn ru(&self) -> i32 {
        1 << self.ul.clamp(0, 30)
    }
    fn rv(&self) -> i32 {
        1 << self.vl.clamp(0, 30)
    }
    fn kus(&self) -> &[f32] {
        &self.ku[..self.uw.clamp(0, KMAX as i32) as usize]
    }
    fn kvs(&self) -> &[f32] {
        &self.kv[..self.vw.clamp(0, KMAX as i32) as usize]
    }

    fn weight(&self) -> f32 {
        sum(self.kus()) * sum(self.kvs())
    }

    fn strip_zeros(&mut self) {
        strip(&mut self.ku, &mut self.u, &mut self.uw);
        strip(&mut self.kv, &mut self.v, &mut self.vw);
    }

    fn upres_u(&mut self) {
        upres(&mut self.ku, &mut self.u, &mut self.uw, &mut self.ul);
    }
    fn upres_v(&mut self) {
        upres(&mut self.kv, &mut self.v, &mut self.vw, &mut self.vl);
    }
    fn downres_u(&mut self) {
        downres(&mut self.ku, &mut self.u, &mut self.uw, &mut self.ul);
    }
    fn downres_v(&mut self) {
        downres(&mut self.kv, &mut self.v, &mut self.vw, &mut self.vl);
    }

    /// Splits off the part right of the face (u ≥ Ru) into a new kernel.
    fn split_r(&mut self) -> Kernel {
        let w = self.u + self.uw - self.ru();
        if w < self.uw {
            let mut k = *self;
            k.u = 0;
            k.uw = w;
            k.ku = shifted(&self.ku, self.uw - w);
            k.rot = 0;
            self.uw -= w;
            k
        } else {
            let mut k = *self;
            k.u -= self.ru();
            self.u = 0;
            self.uw = 0;
            k
        }
    }

    fn split_l(&mut self) -> Kernel {
        let w = -self.u;
        if w < self.uw {
            let mut k = *self;
            k.u = self.ru() - w;
            k.uw = w;
            k.rot = 0;
            self.ku = shifted(&self.ku, w);
            self.u = 0;
            self.uw -= w;
            k
        } else {
            let mut k = *self;
            k.u += self.ru();
            self.u = 0;
            self.uw = 0;
            k
        }
    }

    fn split_t(&mut self) -> Kernel {
        let w = self.v + self.vw - self.rv();
        if w < self.vw {
            let mut k = *self;
            k.v = 0;
            k.vw = w;
            k.kv = shifted(&self.kv, self.vw - w);
            k.rot = 0;
            self.vw -= w;
            k
        } else {
            let mut k = *self;
            k.v -= self.rv();
            self.v = 0;
            self.vw = 0;
            k
        }
    }

    fn split_b(&mut self) -> Kernel {
        let w = -self.v;
        if w < self.vw {
            let mut k = *self;
            k.v = self.rv() - w;
            k.vw = w;
            k.rot = 0;
            self.kv = shifted(&self.kv, w);
            self.v = 0;
            self.vw -= w;
            k
        } else {
            let mut k = *self;
            k.v += self.rv();
            self.v = 0;
            self.vw = 0;
            k
        }
    }

    fn merge_r(&mut self, mode: BorderMode) {
        let r = self.ru();
        merge_hi(&mut self.ku, self.u, &mut self.uw, r, mode);
    }
    fn merge_t(&mut self, mode: BorderMode) {
        let r = self.rv();
        merge_hi(&mut self.kv, self.v, &mut self.vw, r, mode);
    }
    fn merge_l(&mut self, mode: BorderMode) {
        merge_lo(&mut self.ku, &mut self.u, &mut self.uw, mode);
    }
    fn merge_b(&mut self, mode: BorderMode) {
        merge_lo(&mut self.kv, &mut self.v, &mut self.vw, mode);
    }

    fn flip_u(&mut self) {
        self.u = self.ru() - self.u - self.uw;
        let n = self.uw.clamp(0, KMAX as i32) as usize;
        self.ku[..n].reverse();
    }
    fn flip_v(&mut self) {
        self.v = self.rv() - self.v - self.vw;
        let n = self.vw.clamp(0, KMAX as i32) as usize;
        self.kv[..n].reverse();
    }
    fn swap_uv(&mut self) {
        std::mem::swap(&mut self.ul, &mut self.vl);
        std::mem::swap(&mut self.u, &mut self.v);
        std::mem::swap(&mut self.uw, &mut self.vw);
        std::mem::swap(&mut self.ku, &mut self.kv);
    }

    fn rotate(&mut self, r: i32) {
        match r & 3 {
            1 => {
                self.flip_u();
                self.swap_uv();
            }
            2 => {
                self.flip_u();
                self.flip_v();
            }
            3 => {
                self.flip_v();
                self.swap_uv();
            }
            _ => return,
        }
        self.rot = (self.rot + r) & 3;
    }

    /// Re-addresses the kernel (in the main face's frame, beyond edge e) onto one subface
    /// of the half-res pair along e; true for the primary one (the one `adj[e]` names).
    fn adjust_main_to_subface(&mut self, e: i32) -> bool {
        if self.ul == 0 {
            self.upres_u();
        }
        if self.vl == 0 {
            self.upres_v();
        }
        self.ul -= 1;
        self.vl -= 1;
        let (ru, rv) = (self.ru(), self.rv());
        match e & 3 {
            0 => {
                let primary = self.u < ru;
                self.v -= rv;
                if !primary {
                    self.u -= ru;
                }
                primary
            }
            1 => {
                let primary = self.v < rv;
                if !primary {
                    self.v -= rv;
                }
                primary
            }
            2 => {
                let primary = self.u >= ru;
                if primary {
                    self.u -= ru;
                }
                primary
            }
            _ => {
                let primary = self.v >= rv;
                self.u -= ru;
                if primary {
                    self.v -= rv;
                }
                primary
            }
        }
    }

    fn adjust_subface_to_main(&mut self, e: i32) {
        let (ru, rv) = (self.ru(), self.rv());
        match e & 3 {
            0 => self.v += rv,
            1 => {}
            2 => self.u += ru,
            _ => {
                self.u += ru;
                self.v += rv;
            }
        }
        self.ul += 1;
        self.vl += 1;
    }

    /// Averages the two axes of a corner kernel (u = v = 0) so it can be shared by the faces
    /// of a valence ≥ 5 vertex; returns the weight each copy carries.
    fn make_symmetric(&mut self, w0: f32) -> f32 {
        while self.ul > self.vl {
            self.downres_u();
        }
        while self.vl > self.ul {
            self.downres_v();
        }
        let m = self.uw.min(self.vw).clamp(0, KMAX as i32);
        self.uw = m;
        self.vw = m;
        let mut wn = 0.0f32;
        for i in 0..m as usize {
            let s = self.ku[i] + self.kv[i];
            self.ku[i] = s;
            self.kv[i] = s;
            wn += s;
        }
        wn *= wn;
        let q = if wn == 0.0 { 1.0 } else { w0 / wn };
        if q >= 1.0 {
            // Already light enough.
        } else if q < -1.0 {
            for t in &mut self.ku[..m as usize] {
                *t = -*t;
            }
            wn = -wn;
        } else {
            for t in &mut self.ku[..m as usize] {
                *t *= q;
            }
            wn = w0;
        }
        wn
    }
}

/// `k` with its first `by` taps dropped.
fn shifted(k: &[f32; KMAX], by: i32) -> [f32; KMAX] {
    let by = by.clamp(0, KMAX as i32) as usize;
    let mut out = [0.0; KMAX];
    out[..KMAX - by].copy_from_slice(&k[by..]);
    out
}

fn strip(k: &mut [f32; KMAX], start: &mut i32, n: &mut i32) {
    let mut lead = 0;
    while lead < *n && k[lead as usize] == 0.0 {
        lead += 1;
    }
    if lead > 0 {
        *k = shifted(k, lead);
        *start += lead;
        *n -= lead;
    }
    while *n > 0 && k[(*n - 1) as usize] == 0.0 {
        *n -= 1;
    }
}

fn upres(k: &mut [f32; KMAX], start: &mut i32, n: &mut i32, l: &mut i32) {
    let m = (*n).clamp(0, KMAX as i32 / 2) as usize;
    let mut out = [0.0; KMAX];
    for i in 0..m {
        let t = k[i] * 0.5;
        out[2 * i] = t;
        out[2 * i + 1] = t;
    }
    *k = out;
    *start *= 2;
    *n = 2 * m as i32;
    *l += 1;
}

fn downres(k: &mut [f32; KMAX], start: &mut i32, n: &mut i32, l: &mut i32) {
    let mut out = [0.0; KMAX];
    let mut src = 0usize;
    let mut dst = 0usize;
    let mut rest = (*n).clamp(0, KMAX as i32) as usize;
    if *start & 1 != 0 && rest > 0 {
        out[0] = k[0];
        src = 1;
        dst = 1;
        rest -= 1;
    }
    for _ in 0..rest / 2 {
        out[dst] = k[src] + k[src + 1];
        src += 2;
        dst += 1;
    }
    if rest & 1 != 0 {
        out[dst] = k[src];
        dst += 1;
    }
    *k = out;
    *start = start.div_euclid(2);
    *n = dst as i32;
    *l -= 1;
}

/// Folds (or, in black mode, drops) the taps at index ≥ r into the last tap inside.
fn merge_hi(k: &mut [f32; KMAX], start: i32, n: &mut i32, r: i32, mode: BorderMode) {
    let w = start + *n - r;
    let keep = *n - w;
    if mode != BorderMode::Black && keep >= 1 && w > 0 && *n as usize <= KMAX {
        let s = sum(&k[keep as usize..*n as usize]);
        k[keep as usize - 1] += s;
    }
    *n -= w;
}

fn merge_lo(k: &mut [f32; KMAX], start: &mut i32, n: &mut i32, mode: BorderMode) {
    let w = -*start;
    if mode != BorderMode::Black && w < *n && w > 0 && (w as usize) < KMAX {
        let s = sum(&k[..w as usize]);
        k[w as usize] += s;
    }
    *k = shifted(k, w);
    *n -= w;
    *start = 0;
}

// ---------------------------------------------------------------------------------------------
// The driver (PtexSeparableFilter)

struct Ctx<'f, 'a, 'b> {
    f: &'f PtexFilter<'a>,
    first: usize,
    acc: &'b mut [f32],
    /// The tanvec temporary T.
    tmp: &'b mut [f32],
    row: &'b mut [f32],
    weight: f32,
}

/// Channels kept on the stack; more use the heap.
const STACK_CHANNELS: usize = 16;

pub(super) fn eval(
    f: &PtexFilter<'_>,
    b: Builder,
    out: &mut [f32],
    q: &Query,
) -> Result<(), PtexError> {
    let Some(fi) = f.face_info(q.face as i32) else {
        return Ok(());
    };
    if fi.is_nb_constant() {
        f.write_constant(out, q.face, q.first);
        return Ok(());
    }
    let uw = q.uw1.abs() + q.uw2.abs();
    let vw = q.vw1.abs() + q.vw2.abs();
    let Some(u) = border(q.u, f.umode) else {
        out.fill(0.0);
        return Ok(());
    };
    let Some(v) = border(q.v, f.vmode) else {
        out.fill(0.0);
        return Ok(());
    };
    let (ful, fvl) = (fi.res.ulog2 as i32, fi.res.vlog2 as i32);
    let mut k = if fi.is_subface() {
        // Built for the virtual quad of twice the res, then addressed to its lower-left
        // quadrant (the subface).
        let uw = uw * q.width + q.blur * 2.0;
        let vw = vw * q.width + q.blur * 2.0;
        let mut k = Kernel::from_axes(
            b.axis(u * 0.5, uw * 0.5, ful + 1),
            b.axis(v * 0.5, vw * 0.5, fvl + 1),
        );
        if k.ul == 0 {
            k.upres_u();
        }
        if k.vl == 0 {
            k.upres_v();
        }
        k.ul -= 1;
        k.vl -= 1;
        k
    } else {
        let uw = uw * q.width + q.blur;
        let vw = vw * q.width + q.blur;
        Kernel::from_axes(b.axis(u, uw, ful), b.axis(v, vw, fvl))
    };
    k.strip_zeros();
    let n = out.len();
    let mut stack = [0.0f32; 3 * STACK_CHANNELS];
    let mut heap = Vec::new();
    let buf: &mut [f32] = if n <= STACK_CHANNELS {
        &mut stack[..3 * n]
    } else {
        heap.resize(3 * n, 0.0);
        &mut heap
    };
    let (acc, rest) = buf.split_at_mut(n);
    let (tmp, row) = rest.split_at_mut(n);
    let mut cx = Ctx {
        f,
        first: q.first,
        acc,
        tmp,
        row,
        weight: k.weight(),
    };
    cx.split_and_apply(k, q.face as i32, 0)?;
    let s = 1.0 / (cx.weight * f.one);
    for (o, a) in out.iter_mut().zip(cx.acc.iter()) {
        *o = a * s;
    }
    Ok(())
}

/// Applies the border mode to the lookup coordinate; `None`: black mode, far outside (zeros).
fn border(x: f32, mode: BorderMode) -> Option<f32> {
    match mode {
        BorderMode::Clamp => Some(x.clamp(0.0, 1.0)),
        BorderMode::Periodic => Some(x - x.floor()),
        BorderMode::Black => (x > -1.0 && x < 2.0).then_some(x),
    }
}

impl Ctx<'_, '_, '_> {
    fn info(&self, face: i32) -> Option<&FaceInfo> {
        self.f.face_info(face)
    }

    fn split_and_apply(&mut self, mut k: Kernel, face: i32, depth: u32) -> Result<(), PtexError> {
        let Some(fi) = self.info(face).copied() else {
            return Ok(());
        };
        if depth > MAX_DEPTH {
            return Ok(());
        }
        let (umode, vmode) = (self.f.umode, self.f.vmode);
        let s_r = k.u + k.uw > k.ru();
        let s_l = k.u < 0;
        let s_t = k.v + k.vw > k.rv();
        let s_b = k.v < 0;
        if self.f.opts.noedgeblend {
            if s_r {
                k.merge_r(umode);
            }
            if s_l {
                k.merge_l(umode);
            }
            if s_t {
                k.merge_t(vmode);
            }
            if s_b {
                k.merge_b(vmode);
            }
            return self.apply(k, face);
        }
        let adj = fi.adjfaces;
        for (side, edge, corner_t, corner_b) in [(s_r, 1, 2, 1), (s_l, 3, 3, 0)] {
            if !side {
                continue;
            }
            if adj[edge] >= 0 {
                let mut ka = if edge == 1 { k.split_r() } else { k.split_l() };
                if s_t {
                    if adj[2] >= 0 {
                        let kc = ka.split_t();
                        self.apply_to_corner(kc, face, corner_t, depth)?;
                    } else {
                        ka.merge_t(vmode);
                    }
                }
                if s_b {
                    if adj[0] >= 0 {
                        let kc = ka.split_b();
                        self.apply_to_corner(kc, face, corner_b, depth)?;
                    } else {
                        ka.merge_b(vmode);
                    }
                }
                self.apply_across_edge(ka, face, edge as i32, depth)?;
            } else if edge == 1 {
                k.merge_r(umode);
            } else {
                k.merge_l(umode);
            }
        }
        if s_t {
            if adj[2] >= 0 {
                let ka = k.split_t();
                self.apply_across_edge(ka, face, 2, depth)?;
            } else {
                k.merge_t(vmode);
            }
        }
        if s_b {
            if adj[0] >= 0 {
                let ka = k.split_b();
                self.apply_across_edge(ka, face, 0, depth)?;
            } else {
                k.merge_b(vmode);
            }
        }
        self.apply(k, face)
    }

    fn apply_across_edge(
        &mut self,
        mut k: Kernel,
        face: i32,
        e: i32,
        depth: u32,
    ) -> Result<(), PtexError> {
        let Some(fi) = self.info(face).copied() else {
            return Ok(());
        };
        let eu = e as usize & 3;
        let mut g = fi.adjfaces[eu];
        let ae = fi.adjedge(eu) as i32;
        let Some(gi) = self.info(g).copied() else {
            return Ok(());
        };
        let mut r = e - ae + 2;
        let mut gsub = gi.is_subface();
        if fi.is_subface() != gsub {
            if gsub {
                if !k.adjust_main_to_subface(e) {
                    // The kernel lies on the other subface of the pair: step there through
                    // the primary one's edge (ae + 3).
                    let ne = ((ae + 3) % 4) as usize;
                    let g2 = gi.adjfaces[ne];
                    let ae2 = gi.adjedge(ne) as i32;
                    r += ne as i32 - ae2 + 2;
                    g = g2;
                    let Some(g2i) = self.info(g) else {
                        return Ok(());
                    };
                    gsub = g2i.is_subface();
                }
            } else {
                let primary = gi.adjfaces[ae as usize & 3] == face;
                k.adjust_subface_to_main(e - i32::from(primary));
            }
        }
        k.rotate(r);
        if gsub {
            self.split_and_apply(k, g, depth + 1)
        } else {
            self.apply(k, g)
        }
    }

    fn apply_to_corner(
        &mut self,
        mut k: Kernel,
        face: i32,
        e: i32,
        depth: u32,
    ) -> Result<(), PtexError> {
        let Some(fi) = self.info(face).copied() else {
            return Ok(());
        };
        let mut cur = face;
        let mut ce = e;
        let mut prev_sub = fi.is_subface();
        let mut num_corners = 0i32;
        let mut cs = [(0i32, 0i32); 10];
        for i in 0..10i32 {
            let prev = cur;
            let Some(ci) = self.info(cur).copied() else {
                break;
            };
            let next = ci.adjfaces[ce as usize & 3];
            ce = (ci.adjedge(ce as usize & 3) as i32 + 1) % 4;
            cur = next;
            let ni = match self.info(cur) {
                Some(ni) if !(cur == face && ce == e) => *ni,
                _ => {
                    num_corners = i - 2;
                    break;
                }
            };
            cs[i as usize] = (cur, ce);
            if prev_sub && !ni.is_subface() && ni.adjfaces[((ce + 3) % 4) as usize] == prev {
                // T-corner: a subface's corner on the middle of a main face's edge.
                let primary = i == 1;
                k.adjust_subface_to_main(if primary { e + 2 } else { e });
                k.rotate(e - ce + 3 - i32::from(primary));
                return self.split_and_apply(k, cur, depth + 1);
            }
            prev_sub = ni.is_subface();
        }
        if num_corners == 1 {
            let (c, cei) = cs[1];
            self.apply_to_corner_face(k, face, e, c, cei, depth)
        } else if num_corners > 1 {
            k.rotate(e + 2);
            let w0 = k.weight();
            let wn = k.make_symmetric(w0);
            for &(c, cei) in &cs[1..=num_corners as usize] {
                self.apply_to_corner_face(k, face, 2, c, cei, depth)?;
            }
            self.weight += wn * num_corners as f32 - w0;
            Ok(())
        } else {
            // Valence 2 or 3, or a border: the corner has no face; drop its weight.
            self.weight -= k.weight();
            Ok(())
        }
    }

    fn apply_to_corner_face(
        &mut self,
        mut k: Kernel,
        face: i32,
        e: i32,
        c: i32,
        ce: i32,
        depth: u32,
    ) -> Result<(), PtexError> {
        let (Some(fi), Some(ci)) = (self.info(face).copied(), self.info(c).copied()) else {
            return Ok(());
        };
        if fi.is_subface() != ci.is_subface() {
            if ci.is_subface() {
                k.adjust_main_to_subface(e + 3);
            } else {
                k.adjust_subface_to_main(e + 3);
            }
        }
        k.rotate(e - ce + 2);
        if ci.is_subface() {
            self.split_and_apply(k, c, depth + 1)
        } else {
            self.apply(k, c)
        }
    }

    /// Accumulates the kernel over face `g`'s data (§17.6).
    fn apply(&mut self, mut k: Kernel, g: i32) -> Result<(), PtexError> {
        if k.empty() {
            return Ok(());
        }
        let Some(gi) = self.info(g).copied() else {
            return Ok(());
        };
        while k.ul > gi.res.ulog2 as i32 {
            k.downres_u();
        }
        while k.vl > gi.res.vlog2 as i32 {
            k.downres_v();
        }
        if k.empty() || k.ul < 0 || k.vl < 0 {
            return Ok(());
        }
        let d = self
            .f
            .texels(g as usize, Res::new(k.ul as i8, k.vl as i8))?;
        let n = self.acc.len();
        if let Texels::Constant(c) = &*d {
            let w = k.weight();
            for (i, a) in self.acc.iter_mut().enumerate() {
                *a += c.get(self.first + i).copied().unwrap_or(0.0) * w;
            }
            return Ok(());
        }
        let tanvec = self.f.tanvec && n >= 2 && k.rot > 0;
        let dst: &mut [f32] = if tanvec {
            self.tmp.fill(0.0);
            self.tmp
        } else {
            self.acc
        };
        match &*d {
            Texels::Tiled { tu, tv, ntu, tiles } => {
                apply_tiled(&k, tiles, *tu, *tv, *ntu, self.first, dst, self.row)
            }
            t => apply_rows(t, k.u, k.v, k.kus(), k.kvs(), self.first, dst, self.row),
        }
        if tanvec {
            let t = &*self.tmp;
            let acc = &mut *self.acc;
            match k.rot {
                1 => {
                    acc[0] -= t[1];
                    acc[1] += t[0];
                }
                2 => {
                    acc[0] -= t[0];
                    acc[1] -= t[1];
                }
                _ => {
                    acc[0] += t[1];
                    acc[1] -= t[0];
                }
            }
            for i in 2..n {
                acc[i] += t[i];
            }
        }
        Ok(())
    }
}

/// The row loop over one untiled array: taps `ku` from column x0, `kv` from row y0.
#[allow(clippy::too_many_arguments)]
fn apply_rows(
    t: &Texels,
    x0: i32,
    y0: i32,
    ku: &[f32],
    kv: &[f32],
    first: usize,
    dst: &mut [f32],
    row: &mut [f32],
) {
    match t {
        Texels::Constant(c) => {
            let w = sum(ku) * sum(kv);
            for (i, d) in dst.iter_mut().enumerate() {
                *d += c.get(first + i).copied().unwrap_or(0.0) * w;
            }
        }
        Texels::Packed { ru, rv, nch, data } => {
            let (ru, rv, nch) = (*ru as i64, *rv as i64, *nch);
            for (j, &kvj) in kv.iter().enumerate() {
                let y = y0 as i64 + j as i64;
                if y < 0 || y >= rv {
                    continue;
                }
                let mut started = false;
                for (i, &kui) in ku.iter().enumerate() {
                    let x = x0 as i64 + i as i64;
                    if x < 0 || x >= ru {
                        continue;
                    }
                    let o = ((y * ru + x) as usize) * nch + first;
                    let Some(px) = data.get(o..o + row.len()) else {
                        continue;
                    };
                    if started {
                        for (r, &p) in row.iter_mut().zip(px) {
                            *r += p * kui;
                        }
                    } else {
                        for (r, &p) in row.iter_mut().zip(px) {
                            *r = p * kui;
                        }
                        started = true;
                    }
                }
                if started {
                    for (d, &r) in dst.iter_mut().zip(row.iter()) {
                        *d += r * kvj;
                    }
                }
            }
        }
        // Tiles are never tiled.
        Texels::Tiled { .. } => {}
    }
}

/// Cuts the kernel into per-tile pieces and applies them in tile order (§17.6): the rounding
/// of this order is part of the reference's results.
#[allow(clippy::too_many_arguments)]
fn apply_tiled(
    k: &Kernel,
    tiles: &[Texels],
    tu: usize,
    tv: usize,
    ntu: usize,
    first: usize,
    dst: &mut [f32],
    row: &mut [f32],
) {
    if k.u < 0 || k.v < 0 || tu == 0 || tv == 0 {
        return;
    }
    let (tu, tv) = (tu as i32, tv as i32);
    let (ku, kv) = (k.kus(), k.kvs());
    let mut y = k.v;
    let mut rest_v = kv.len() as i32;
    while rest_v > 0 {
        let ty = y / tv;
        let ly = y % tv;
        let cv = rest_v.min(tv - ly);
        let kvp = &kv[(y - k.v) as usize..(y - k.v + cv) as usize];
        let mut x = k.u;
        let mut rest_u = ku.len() as i32;
        while rest_u > 0 {
            let tx = x / tu;
            let lx = x % tu;
            let cu = rest_u.min(tu - lx);
            let kup = &ku[(x - k.u) as usize..(x - k.u + cu) as usize];
            let tile = (tx as usize) < ntu;
            if let Some(t) = tiles.get(ty as usize * ntu + tx as usize).filter(|_| tile) {
                apply_rows(t, lx, ly, kup, kvp, first, dst, row);
            }
            rest_u -= cu;
            x += cu;
        }
        rest_v -= cv;
        y += cv;
    }
}
