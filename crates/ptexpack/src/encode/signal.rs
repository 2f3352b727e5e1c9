//! The face signal the encoders sample: a face's texels at its planned resolution, extended by
//! two rings of ghost cells taken from the neighbours (area averages of the neighbour's source
//! texels over the ghost cell's footprint mapped across the edge, §3.2 and the T-junction
//! halves of [`Links`]), and the two reconstructions built on it — the 4-tap kernels at the
//! half-texel positions of the corner samples, and box filters of the bilinear reconstruction
//! for mip levels baked through a shared coordinate mapping (§4.2).

use ptex::format::Res;

use super::links::{from_edge, to_edge, Links, Segment};
use super::scratch;
use crate::input::faceset::{Decoder, Face, FaceBytes, Fast8, Texels};

pub type Px = [f32; 4];

/// Ghost rings around the face (the 4-tap kernels reach two cells beyond an edge).
pub const RING: usize = 2;

/// Rows summed together by the mapped levels' along-u pass.
const ROW_BLOCK: usize = 8;

/// d += s·w over flat channel slices: the inner loop of the separable passes, written so that
/// it vectorises (the same float operations per element as [`add`]).
#[inline(always)]
fn axpy(d: &mut [f32], s: &[f32], w: f32) {
    for (d, s) in d.iter_mut().zip(s) {
        *d += *s * w;
    }
}

/// d = 0 + s·w: [`axpy`] into a zeroed d, without the zeroing (the same float operations:
/// the add keeps −0 out, as it did).
#[inline(always)]
fn first_axpy(d: &mut [f32], s: &[f32], w: f32) {
    for (d, s) in d.iter_mut().zip(s) {
        *d = 0.0 + *s * w;
    }
}

/// The along-u pass of the corner-sample kernel over N taps (N known at compile time, so that
/// the tap loop unrolls and the element loop vectorises): out[k] = Σ_t s_t[k]·w_t, summed from
/// zero in tap order (the float operations of one axpy per tap), and the taps' range,
/// lo[k] = min_t s_t[k], hi[k] = max_t s_t[k]. The comparisons are selects rather than
/// `f32::min`, whose NaN rule costs blends (the values are finite).
#[inline(always)]
fn taps_u<const N: usize>(
    s: [&[f32]; N],
    w: [f32; N],
    out: &mut [f32],
    lo: &mut [f32],
    hi: &mut [f32],
) {
    let n = out.len();
    let (s, lo, hi) = (s.map(|x| &x[..n]), &mut lo[..n], &mut hi[..n]);
    for k in 0..n {
        let mut acc = 0f32;
        let (mut l, mut h) = (s[0][k], s[0][k]);
        for t in 0..N {
            let x = s[t][k];
            acc += x * w[t];
            l = if x < l { x } else { l };
            h = if x > h { x } else { h };
        }
        out[k] = acc;
        lo[k] = l;
        hi[k] = h;
    }
}

/// The along-v pass: out[k] = Σ_t s_t[k]·w_t (as [`taps_u`]) clamped to [min_t lo_t[k],
/// max_t hi_t[k]], the range of all the taps behind it.
#[inline(always)]
fn taps_v<const N: usize>(
    s: [&[f32]; N],
    lo: [&[f32]; N],
    hi: [&[f32]; N],
    w: [f32; N],
    out: &mut [f32],
) {
    let n = out.len();
    let (s, lo, hi) = (s.map(|x| &x[..n]), lo.map(|x| &x[..n]), hi.map(|x| &x[..n]));
    for k in 0..n {
        let mut acc = 0f32;
        let (mut l, mut h) = (lo[0][k], hi[0][k]);
        for t in 0..N {
            acc += s[t][k] * w[t];
            l = if lo[t][k] < l { lo[t][k] } else { l };
            h = if hi[t][k] > h { hi[t][k] } else { h };
        }
        // Clamped by selects too (l ≤ h: the range is never empty).
        let x = if acc < l { l } else { acc };
        out[k] = if x > h { h } else { x };
    }
}

/// The slices of the taps (offset, weight) as an array, source `f(offset)`.
fn tap_slices<'a, const N: usize>(
    taps: &[(usize, f32)],
    f: impl Fn(usize) -> &'a [f32],
) -> [&'a [f32]; N] {
    std::array::from_fn(|t| f(taps[t].0))
}

fn tap_weights<const N: usize>(taps: &[(usize, f32)]) -> [f32; N] {
    std::array::from_fn(|t| taps[t].1)
}

/// Rows of the corner grid's along-u pass held at once: output row j takes rows j + t, t ≤ 3.
const WINDOW: usize = 4;

/// [`corner_grid`](Extended::corner_grid) with N non-zero taps, compiled for each
/// instruction set (the same float operations in the same order on each).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512bw", "x86_64+avx2"))]
fn corner_grid_n<const N: usize>(ext: &Extended, taps: &[(usize, f32)]) -> Vec<Px> {
    let (cw, ch) = (ext.w + 1, ext.h + 1);
    let w = tap_weights::<N>(taps);
    let reach = taps.iter().map(|t| t.0).max().unwrap_or(0);
    // Along u: sample i uses cells i−2 .. i+1, i.e. ext columns i .. i+3. The taps' range is
    // separable too: the min (max) of the 4 × 4 block is the min (max) over its rows of each
    // row's min (max), kept beside the sums. Row r goes to slot r mod 4 just before the
    // first output row that takes it, so the three passes stay in L1 (whole, they were
    // 3 × 270 KB for a 128² face, read back from L2 four times each); each row is the same
    // sums as before, so the bytes do not change.
    // Every texel of these is written before it is read (scratch buffers, not zeroed).
    let mut hpass = scratch::take(cw * WINDOW);
    let mut hmin = scratch::take(cw * WINDOW);
    let mut hmax = scratch::take(cw * WINDOW);
    let mut out = scratch::take(cw * ch);
    let mut next = 0; // the first ext row not made yet
    for (j, dst) in out.chunks_exact_mut(cw).enumerate() {
        // Rows j + t, t ≤ 3, all below j + 4 ≤ ch + 3 = ext rows.
        while next <= j + reach {
            let row = &ext.data[next * ext.stride..(next + 1) * ext.stride];
            let slot = (next % WINDOW) * cw..(next % WINDOW + 1) * cw;
            let s = tap_slices::<N>(taps, |t| row[t..t + cw].as_flattened());
            taps_u(
                s,
                w,
                hpass[slot.clone()].as_flattened_mut(),
                hmin[slot.clone()].as_flattened_mut(),
                hmax[slot].as_flattened_mut(),
            );
            next += 1;
        }
        // Along v, each sample clamped to the range of its taps.
        let (s, lo, hi) = (
            window_rows::<N>(&hpass, taps, j, cw),
            window_rows::<N>(&hmin, taps, j, cw),
            window_rows::<N>(&hmax, taps, j, cw),
        );
        taps_v(s, lo, hi, w, dst.as_flattened_mut());
    }
    scratch::give(hpass);
    scratch::give(hmin);
    scratch::give(hmax);
    out
}

/// Rows j + offset of an along-u pass held in a window of [`WINDOW`] rows (row r in slot
/// r mod WINDOW), one per tap.
#[inline(always)]
fn window_rows<'a, const N: usize>(
    a: &'a [Px],
    taps: &[(usize, f32)],
    j: usize,
    cw: usize,
) -> [&'a [f32]; N] {
    tap_slices::<N>(taps, |t| {
        let slot = (j + t) % WINDOW;
        a[slot * cw..(slot + 1) * cw].as_flattened()
    })
}

#[inline]
fn add(a: &mut Px, b: Px, w: f32) {
    for c in 0..4 {
        a[c] += b[c] * w;
    }
}

/// `x.floor() as usize` for the texel coordinates of a clipped box (x ≥ 0, finite, far below
/// 2^24): the truncating cast already floors there. `f32::floor` is a libm call on x86-64's
/// baseline, once per box side per ghost cell. Through u32: a conversion to or from u64 takes
/// several instructions on x86-64 (it has no unsigned one).
#[inline(always)]
fn floor_index(x: f32) -> usize {
    x as u32 as usize
}

/// `x.ceil() as usize` for x as in [`floor_index`].
#[inline(always)]
fn ceil_index(x: f32) -> usize {
    let t = x as u32;
    (t + u32::from((t as f32) < x)) as usize
}

/// Area-weighted average of a face's source texels over the uv rectangle, clipped to the face;
/// `None` when nothing of the rectangle lies inside.
pub fn box_average(face: &Face, dec: &Decoder, u0: f32, u1: f32, v0: f32, v1: f32) -> Option<Px> {
    box_average_in(face, None, dec, u0, u1, v0, v1)
}

/// [`box_average`] with the face's texels given where the caller holds them (`None`: read
/// here, through the cache for a face left in the file).
fn box_average_in(
    face: &Face,
    held: Option<&[u8]>,
    dec: &Decoder,
    u0: f32,
    u1: f32,
    v0: f32,
    v1: f32,
) -> Option<Px> {
    let b = BoxRange::clipped(face.res, u0, u1, v0, v1)?;
    let ps = dec.pixel_size();
    let fetched;
    let data: &[u8] = match (&face.texels, held) {
        (Texels::Constant(d), _) => return Some(dec.rgba(&d[..ps])),
        (_, Some(d)) => d,
        (t, None) => {
            fetched = t.full()?;
            &fetched
        }
    };
    box_mean(&b, data, ps, dec)
}

/// The area-weighted mean of the texels of `data` (a face's, texels of `ps` bytes) over `b`.
#[inline(always)]
fn box_mean(b: &BoxRange, data: &[u8], ps: usize, dec: &Decoder) -> Option<Px> {
    if b.i1 == b.i0 + 1 && b.j1 == b.j0 + 1 {
        // Inside one texel (the ghosts of a face beside one of its resolution or coarser, most
        // of all ghost cells): the one term of the sum, in its float operations, without the
        // call and the column weights.
        let wt = b.wx(b.i0) * b.wy(b.j0);
        return (wt > 0.0).then(|| {
            let o = (b.j0 * b.w + b.i0) * ps;
            mean_of_one(dec.rgba(&data[o..o + ps]), wt)
        });
    }
    let (acc, total) = match dec.fast8() {
        Fast8::Rgb => b.sum::<3>(data, |p| dec.rgb8(p)),
        Fast8::RgbaPremultiplied => b.sum::<4>(data, |p| dec.rgba8_premultiplied(p)),
        _ => b.sum_any(data, ps, dec),
    };
    (total > 0.0).then(|| quotient(acc, total))
}

/// The weighted mean of one term `p` of weight `w`, as a sum that starts at 0 makes it
/// (Σ w·p / Σ w): a box inside one texel, and [`across`] over one segment.
#[inline(always)]
fn mean_of_one(p: Px, w: f32) -> Px {
    quotient(p.map(|x| 0.0 + x * w), 0.0 + w)
}

/// a / d per channel, written out: through `[f32; 4]::map` the four divisions stayed scalar
/// and serial on every ghost cell's path (one vector division is the same four quotients).
#[inline(always)]
pub(super) fn quotient(a: Px, d: f32) -> Px {
    [a[0] / d, a[1] / d, a[2] / d, a[3] / d]
}

/// Columns whose x weights [`BoxRange::sum`] computes once per box rather than per texel.
const BOX_COLUMNS: usize = 64;

/// A box's texel ranges and its clipped extent in texels (as [`box_average_in`] made them).
struct BoxRange {
    w: usize,
    i0: usize,
    i1: usize,
    j0: usize,
    j1: usize,
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
}

impl BoxRange {
    /// The texels of a `res` face that the box [u0, u1] x [v0, v1] (face coordinates) covers,
    /// clipped to the face; `None` where nothing of it is inside.
    #[inline]
    fn clipped(res: Res, u0: f32, u1: f32, v0: f32, v1: f32) -> Option<Self> {
        let (u0, u1) = (u0.max(0.0), u1.min(1.0));
        let (v0, v1) = (v0.max(0.0), v1.min(1.0));
        if !(u1 > u0 && v1 > v0) {
            return None;
        }
        let (w, h) = (res.u(), res.v());
        let (x0, x1) = (u0 * w as f32, u1 * w as f32);
        let (y0, y1) = (v0 * h as f32, v1 * h as f32);
        Some(Self {
            w,
            i0: floor_index(x0),
            i1: ceil_index(x1).min(w),
            j0: floor_index(y0),
            j1: ceil_index(y1).min(h),
            x0,
            x1,
            y0,
            y1,
        })
    }

    /// Texel i's overlap with [x0, x1] (the same float operations as before: the bytes do not
    /// change).
    #[inline(always)]
    fn wx(&self, i: usize) -> f32 {
        (self.x1.min(i as f32 + 1.0) - self.x0.max(i as f32)).max(0.0)
    }

    #[inline(always)]
    fn wy(&self, j: usize) -> f32 {
        (self.y1.min(j as f32 + 1.0) - self.y0.max(j as f32)).max(0.0)
    }

    /// Σ wt·texel and Σ wt over the box, wt = wx·wy, row by row in texel order, for texels of
    /// PS bytes decoded by `px` (inlined: the ghost boxes of a small face beside a large one
    /// read many of the large one's texels each). The column weights are the same per row,
    /// so they are made once. Not inlined: inside [`box_average_in`] the running sums were
    /// spilled to the stack, a store-to-load round trip per texel on the sum's serial chain.
    #[inline(never)]
    fn sum<const PS: usize>(&self, data: &[u8], px: impl Fn(&[u8]) -> Px) -> (Px, f32) {
        let n = self.i1.saturating_sub(self.i0);
        if n > BOX_COLUMNS {
            return self.sum_with(data, PS, px);
        }
        let mut wxs = [0f32; BOX_COLUMNS];
        for (k, v) in wxs[..n].iter_mut().enumerate() {
            *v = self.wx(self.i0 + k);
        }
        // The same float operations in the same order as [`add`] (the bytes do not change).
        let (mut a0, mut a1, mut a2, mut a3) = (0f32, 0f32, 0f32, 0f32);
        let mut total = 0f32;
        for j in self.j0..self.j1 {
            let wy = self.wy(j);
            if wy == 0.0 {
                continue;
            }
            let o = (j * self.w + self.i0) * PS;
            let row = &data[o..o + n * PS];
            for (p, &wx) in row.chunks_exact(PS).zip(&wxs[..n]) {
                let wt = wx * wy;
                if wt > 0.0 {
                    let v = px(p);
                    a0 += v[0] * wt;
                    a1 += v[1] * wt;
                    a2 += v[2] * wt;
                    a3 += v[3] * wt;
                    total += wt;
                }
            }
        }
        ([a0, a1, a2, a3], total)
    }

    /// [`sum`](Self::sum) of any source (the decoder's own texel function).
    fn sum_any(&self, data: &[u8], ps: usize, dec: &Decoder) -> (Px, f32) {
        self.sum_with(data, ps, |p| dec.rgba(p))
    }

    /// [`sum`](Self::sum) with the weights made per texel, for any width.
    #[inline(always)]
    fn sum_with(&self, data: &[u8], ps: usize, px: impl Fn(&[u8]) -> Px) -> (Px, f32) {
        let mut acc = [0f32; 4];
        let mut total = 0f32;
        for j in self.j0..self.j1 {
            let wy = self.wy(j);
            if wy == 0.0 {
                continue;
            }
            for i in self.i0..self.i1 {
                let wt = self.wx(i) * wy;
                if wt > 0.0 {
                    let o = (j * self.w + i) * ps;
                    add(&mut acc, px(&data[o..o + ps]), wt);
                    total += wt;
                }
            }
        }
        (acc, total)
    }
}

/// Boxes reaching more source texels than this along one axis, while at most [`THIN`] across
/// and mostly outside the texels they touch (a ghost cell of a long thin face meeting a face
/// of the other orientation), are summed from [`LineSums`]: summing them directly makes that
/// pair's ghosts quadratic in the strip length. Every other box is summed directly, texel by
/// texel, as before (so the bytes of ordinary inputs do not change).
const LONG_RUN: usize = 256;
/// See [`LONG_RUN`].
const THIN: usize = 4;
/// Cached prefix-sum entries per [`LineSums`] (32 bytes each): 8 MiB, then the cache restarts.
const LINE_CACHE_ENTRIES: usize = 1 << 18;

/// Running sums (f64) along single rows or columns of faces' source texels, built on first
/// use, so that a long run of a line sums in O(1): what turns the long-strip ghosts linear.
/// Local to one face's [`Extended::build`] (no sharing between threads: deterministic).
#[derive(Default)]
pub struct LineSums {
    lines: Vec<Line>,
    held: usize,
}

struct Line {
    face: usize,
    along_v: bool,
    index: usize,
    /// sums[k] = texels 0..k of the line; `finite` false when one of them is not finite (the
    /// decoder maps those to 0 already; a guard, since a difference of sums would spread a NaN
    /// or Inf to boxes that do not hold it: such lines are summed directly).
    sums: Vec<[f64; 4]>,
    finite: bool,
}

impl LineSums {
    /// Column `index` (`along_v`) or row `index` of face `id`'s full-resolution texels.
    fn line(
        &mut self,
        id: usize,
        data: &[u8],
        res: Res,
        dec: &Decoder,
        along_v: bool,
        index: usize,
    ) -> &Line {
        if let Some(k) = self
            .lines
            .iter()
            .rposition(|l| l.face == id && l.along_v == along_v && l.index == index)
        {
            return &self.lines[k];
        }
        let (w, n) = (res.u(), if along_v { res.v() } else { res.u() });
        let ps = dec.pixel_size();
        let mut sums = Vec::with_capacity(n + 1);
        let mut acc = [0f64; 4];
        let mut finite = true;
        sums.push(acc);
        for k in 0..n {
            let o = if along_v {
                k * w + index
            } else {
                index * w + k
            } * ps;
            let p = dec.rgba(&data[o..o + ps]);
            for c in 0..4 {
                finite &= p[c].is_finite();
                acc[c] += p[c] as f64;
            }
            sums.push(acc);
        }
        if self.held + sums.len() > LINE_CACHE_ENTRIES {
            self.lines.clear();
            self.held = 0;
        }
        self.held += sums.len();
        self.lines.push(Line {
            face: id,
            along_v,
            index,
            sums,
            finite,
        });
        &self.lines[self.lines.len() - 1]
    }
}

/// Σ_k w(k)·p(k) over the texels k ∈ [a, b) of a line that [lo, hi] overlaps, w(k) the
/// overlap of [k, k+1] with [lo, hi] (1 inside), from the line's running sums.
fn weighted_run(l: &Line, a: usize, b: usize, lo: f64, hi: f64) -> [f64; 4] {
    let w = |k: usize| (hi.min(k as f64 + 1.0) - lo.max(k as f64)).max(0.0);
    let s = &l.sums;
    let px = |k: usize| -> [f64; 4] { std::array::from_fn(|c| s[k + 1][c] - s[k][c]) };
    if b - a == 1 {
        let (p, wa) = (px(a), w(a));
        return p.map(|x| x * wa);
    }
    let (pa, pb, wa, wb) = (px(a), px(b - 1), w(a), w(b - 1));
    std::array::from_fn(|c| s[b][c] - s[a][c] - (1.0 - wa) * pa[c] - (1.0 - wb) * pb[c])
}

/// As [`box_average`], for face `id` (its texels `held` where the caller has them): long thin
/// boxes (see [`LONG_RUN`]) are summed from `sums`, every other box directly.
#[allow(clippy::too_many_arguments)]
pub fn box_average_with(
    id: usize,
    face: &Face,
    held: Option<&[u8]>,
    dec: &Decoder,
    u0: f32,
    u1: f32,
    v0: f32,
    v1: f32,
    sums: &mut LineSums,
) -> Option<Px> {
    if matches!(face.texels, Texels::Constant(_)) {
        return box_average_in(face, held, dec, u0, u1, v0, v1);
    }
    // The same texel ranges as the direct sum.
    let range = BoxRange::clipped(face.res, u0, u1, v0, v1)?;
    let BoxRange {
        i0,
        i1,
        j0,
        j1,
        x0,
        x1,
        y0,
        y1,
        ..
    } = range;
    let (nx, ny) = (i1.saturating_sub(i0), j1.saturating_sub(j0));
    let area = (x1 - x0) as f64 * (y1 - y0) as f64;
    let thin = |long: usize, short: usize| {
        long > LONG_RUN && (1..=THIN).contains(&short) && (long * short) as f64 > 4.0 * area
    };
    let along_v = if thin(ny, nx) {
        Some(true)
    } else if thin(nx, ny) {
        Some(false)
    } else {
        None
    };
    let fetched;
    let data: &[u8] = match held {
        Some(d) => d,
        None => {
            fetched = face.texels.full()?;
            &fetched
        }
    };
    let Some(along_v) = along_v else {
        // The direct sum over the ranges made above (not box_average_in, which would make them
        // again once per ghost box).
        return box_mean(&range, data, dec.pixel_size(), dec);
    };
    // Lines across the short axis, each weighted by its overlap; runs along the long one.
    let (short, s_lo, s_hi, a, b, lo, hi) = if along_v {
        (i0..i1, x0 as f64, x1 as f64, j0, j1, y0 as f64, y1 as f64)
    } else {
        (j0..j1, y0 as f64, y1 as f64, i0, i1, x0 as f64, x1 as f64)
    };
    let mut acc = [0f64; 4];
    let mut total_short = 0f64;
    for k in short {
        let wk = (s_hi.min(k as f64 + 1.0) - s_lo.max(k as f64)).max(0.0);
        if wk == 0.0 {
            continue;
        }
        let l = sums.line(id, data, face.res, dec, along_v, k);
        if !l.finite {
            return box_average_in(face, held, dec, u0, u1, v0, v1);
        }
        let r = weighted_run(l, a, b, lo, hi);
        for c in 0..4 {
            acc[c] += wk * r[c];
        }
        total_short += wk;
    }
    let total = total_short * (hi.min(b as f64) - lo.max(a as f64));
    (total > 0.0).then(|| acc.map(|x| (x / total) as f32))
}

/// The face's texels box-reduced from its source resolution to `res` (area averages).
pub fn planned_cells(face: &Face, dec: &Decoder, res: Res) -> Vec<Px> {
    let (w, h) = (res.u(), res.v());
    let ps = dec.pixel_size();
    match &face.texels {
        Texels::Constant(d) => vec![dec.rgba(&d[..ps]); w * h],
        t => {
            let Some(d) = t.full() else {
                return Vec::new();
            };
            let (sw, sh) = (face.res.u(), face.res.v());
            let (bx, by) = (sw / w, sh / h);
            let inv = 1.0 / (bx * by) as f32;
            let mut out = scratch::take_empty(w * h);
            if bx == 1 && by == 1 {
                dec.extend_rgba(&d, &mut out);
                return out;
            }
            for j in 0..h {
                for i in 0..w {
                    let mut acc = [0f32; 4];
                    for y in j * by..(j + 1) * by {
                        let row = y * sw;
                        for x in i * bx..(i + 1) * bx {
                            let o = (row + x) * ps;
                            add(&mut acc, dec.rgba(&d[o..o + ps]), 1.0);
                        }
                    }
                    out.push(acc.map(|a| a * inv));
                }
            }
            out
        }
    }
}

/// A face's cells with [`RING`] rings of ghost cells: cell (i, j), i ∈ [−2, U+2), is at
/// `data[(j + 2) * stride + i + 2]`. Only the inner `rings` of them are made (the rest of the
/// layout holds stale values): the edge functions read one ring, the kernels and borders two.
pub struct Extended {
    pub w: usize,
    pub h: usize,
    pub stride: usize,
    pub data: Vec<Px>,
    pub rings: usize,
    /// Edge e (0: v = 0, 1: u = 1, 2: v = 1, 3: u = 0) has ghosts beyond a mesh border.
    pub border: [bool; 4],
}

impl Extended {
    #[inline]
    pub fn at(&self, i: isize, j: isize) -> Px {
        debug_assert!(
            self.made(i, j),
            "ghost ({i}, {j}) beyond the {} ring(s) made",
            self.rings
        );
        self.data[(j + RING as isize) as usize * self.stride + (i + RING as isize) as usize]
    }

    /// Replaces cell (i, j), i ∈ [−2, U+2), j ∈ [−2, V+2).
    #[inline]
    pub fn set(&mut self, i: isize, j: isize, p: Px) {
        self.data[(j + RING as isize) as usize * self.stride + (i + RING as isize) as usize] = p;
    }

    /// Whether cell (i, j) is within the rings made.
    fn made(&self, i: isize, j: isize) -> bool {
        let r = self.rings as isize;
        (-r..self.w as isize + r).contains(&i) && (-r..self.h as isize + r).contains(&j)
    }

    /// Builds the extended grid of `face` (id `f`) at `res` from its planned cells, with
    /// `rings` (1 or [`RING`]) rings of ghosts; ghosts come from the neighbours' source
    /// texels through `links`, each made alone (so a ring's values do not depend on how many
    /// are made). Beyond a mesh border the edge cells are extrapolated linearly; diagonal
    /// ghosts are extrapolated (g(i,j) = g(i,j') + g(i',j) − g(i',j') with i', j' clamped into
    /// the face), exact for bilinear signals.
    pub fn build(
        faces: &[Face],
        dec: &Decoder,
        links: &Links,
        f: usize,
        res: Res,
        cells: &[Px],
        rings: usize,
    ) -> Self {
        debug_assert!((1..=RING).contains(&rings));
        let (w, h) = (res.u(), res.v());
        let stride = w + 2 * RING;
        // Every cell of the rings made is written below: the face's cells, the edge ghosts,
        // the diagonal ones.
        let mut data = scratch::take(stride * (h + 2 * RING));
        for j in 0..h {
            let o = (j + RING) * stride + RING;
            data[o..o + w].copy_from_slice(&cells[j * w..(j + 1) * w]);
        }
        let mut border = [false; 4];
        let mut ext = Self {
            w,
            h,
            stride,
            data,
            rings,
            border,
        };
        let (wi, hi) = (w as isize, h as isize);
        let r = rings as isize;
        let held = Held::new(faces, links, f);
        held.prefetch(faces, dec, links, f, w, h, rings);
        let mut sums = LineSums::default();
        // Cell boundaries k/n, k ∈ [−RING, n + RING], made once: divided per ghost cell, they
        // were four of the ghost's chain of dependent divisions (the same quotients).
        let bounds = |n: usize| -> Vec<f32> {
            (-(RING as isize)..=(n + RING) as isize)
                .map(|k| k as f32 / n as f32)
                .collect()
        };
        let (xs, ys) = (bounds(w), bounds(h));
        let at = |b: &[f32], k: isize| b[(k + RING as isize) as usize];
        let one_texel: [Option<OneTexel>; 4] =
            std::array::from_fn(|e| OneTexel::new(faces, dec, links, f, e, res, &held));
        // The ghost of cell (i, j) beyond edge e: the neighbours' texels over its footprint.
        let mut ghost = |e: usize, i: isize, j: isize| {
            if let Some(v) = one_texel[e].as_ref().and_then(|o| o.ghost(dec, e, i, j)) {
                return Some(v);
            }
            let (x0, x1) = (at(&xs, i), at(&xs, i + 1));
            let (y0, y1) = (at(&ys, j), at(&ys, j + 1));
            across(faces, dec, links, f, e, x0, x1, y0, y1, &held, &mut sums)
        };
        let o = RING as isize;
        let idx = |i: isize, j: isize| ((j + o) as usize) * stride + (i + o) as usize;
        // Edge ghosts: the cells outside the face in exactly one of u and v (each made from
        // the face's own cells at most, so the order does not matter), row by row over the
        // ghost columns only.
        let ghosts = (-r..hi + r).flat_map(|j| {
            let inside_v = (0..hi).contains(&j);
            let (a, b) = if inside_v {
                (-r..0, wi..wi + r)
            } else {
                (0..wi, 0..0)
            };
            a.chain(b).map(move |i| (i, j))
        });
        for (i, j) in ghosts {
            let e = if j < 0 {
                0
            } else if i >= wi {
                1
            } else if j >= hi {
                2
            } else {
                3
            };
            let v = match ghost(e, i, j) {
                Some(v) => v,
                None => {
                    // Mesh border: linear extrapolation of the two edge cells (exact for
                    // linear signals: what the mapped levels' boxes reach), or the edge
                    // cell of a one-cell-wide face. [`corner_grid`](Self::corner_grid)
                    // keeps the Ptex border rule on the border itself.
                    border[e] = true;
                    let (ic, jc) = (i.clamp(0, wi - 1), j.clamp(0, hi - 1));
                    let (di, dj) = ((i - ic).signum(), (j - jc).signum());
                    let (i2, j2) = (ic - di, jc - dj);
                    let a = ext.data[idx(ic, jc)];
                    if i2 < 0 || i2 >= wi || j2 < 0 || j2 >= hi {
                        a
                    } else {
                        let b = ext.data[idx(i2, j2)];
                        let k = ((i - ic).abs() + (j - jc).abs()) as f32;
                        [0, 1, 2, 3].map(|q| a[q] + (a[q] - b[q]) * k)
                    }
                }
            };
            ext.data[idx(i, j)] = v;
        }
        // A ghost of the outer ring that falls beyond the far side of a thin neighbour has
        // nothing to average and marks its edge as a border, as an unlinked one does: the
        // kernels then keep the Ptex border rule there. Built with fewer rings, the same
        // edges are marked, so that the inner ring's readers see the same faces either way.
        // Only across a face at most 4 cells deep can the outer ring leave the neighbour (it
        // lies 1/n to 2/n deep, times the link's scale, at most 2).
        for (e, marked) in border.iter_mut().enumerate() {
            let across_n = if e % 2 == 0 { hi } else { wi };
            if rings >= RING || *marked || across_n > 4 {
                continue;
            }
            let (along, d) = (if e % 2 == 0 { wi } else { hi }, RING as isize);
            for k in 0..along {
                let (i, j) = match e {
                    0 => (k, -d),
                    1 => (wi - 1 + d, k),
                    2 => (k, hi - 1 + d),
                    _ => (-d, k),
                };
                if ghost(e, i, j).is_none() {
                    *marked = true;
                    break;
                }
            }
        }
        ext.border = border;
        ext.extrapolate_diagonals();
        ext
    }

    /// Fills the diagonal ghost blocks from the edge ghosts: g(i,j) = g(i,j') + g(i',j) −
    /// g(i',j') with i', j' clamped into the face (exact for bilinear signals).
    fn extrapolate_diagonals(&mut self) {
        let (wi, hi) = (self.w as isize, self.h as isize);
        let r = self.rings as isize;
        // Only the four rings × rings corner blocks (each cell reads edge ghosts and face cells,
        // never another diagonal, so the order is free); visiting every cell of the grid to
        // find them was one test per texel.
        for (js, is) in [
            (-r..0, -r..0),
            (-r..0, wi..wi + r),
            (hi..hi + r, -r..0),
            (hi..hi + r, wi..wi + r),
        ] {
            for j in js {
                for i in is.clone() {
                    let (ic, jc) = (i.clamp(0, wi - 1), j.clamp(0, hi - 1));
                    let (a, b, c) = (self.at(i, jc), self.at(ic, j), self.at(ic, jc));
                    self.set(i, j, [0, 1, 2, 3].map(|k| a[k] + b[k] - c[k]));
                }
            }
        }
    }

    /// The corner-sampled grid ((U+1) × (V+1), sample (i, j) at uv (i/U, j/V)) by the
    /// separable 4-tap kernel `w` at the half-texel positions, each sample clamped to the range
    /// of the cells it was made from (the 4 × 4 taps of non-zero weight). The sharper kernels
    /// have negative lobes: at a hard step they overshoot past both sides (cells 1, 0, 0, 0
    /// give −1/12 with the cell-average kernel, per axis), ringing that a float format would
    /// store as it is, below 0 for a source that has no negative values. A smooth signal's
    /// sample leaves its taps' range only near an extremum, where the point value rightly
    /// exceeds the cell averages around it; there the clamp costs a little accuracy (the mean
    /// error of tests/it/reconstruction.rs went from 46.1% to 47.0% of the 2×2 average's).
    ///
    /// On a mesh border the samples keep the Ptex border rule: the Ptex filters drop the part
    /// of a kernel beyond a border and renormalise, so the asset's signal is flat across the
    /// outer half texel and equals the edge cells' along the border (ptex::signal: E = S_F
    /// there). Those samples are the kernel along the border over the edge row alone (a mesh
    /// corner: its corner cell). The 2-D kernel reached into the linearly extrapolated ghosts
    /// there and landed half a texel's slope off the signal (16× the interior samples'
    /// error on a smooth source; tests/it/border_rule.rs). Inside the face the
    /// extrapolation stays: one texel in, the signal no longer sees the border.
    pub fn corner_grid(&self, w: [f32; 4]) -> Vec<Px> {
        let mut grid = self.corner_grid_inner(w);
        if self.border.iter().any(|&b| b) {
            self.border_samples(w, &mut grid);
        }
        grid
    }

    /// Overwrites the samples on mesh-border edges (see [`corner_grid`](Self::corner_grid)).
    fn border_samples(&self, w: [f32; 4], grid: &mut [Px]) {
        let (wi, hi) = (self.w as isize, self.h as isize);
        let cw = self.w + 1;
        // The kernel along a line of cells at the interface before cell k, clamped to the
        // range of its taps (as the 2-D kernel is to its 4 × 4).
        let along = |cell: &dyn Fn(isize) -> Px, k: isize| -> Px {
            let mut acc = [0f32; 4];
            let (mut lo, mut hi) = ([f32::INFINITY; 4], [f32::NEG_INFINITY; 4]);
            for (t, &wt) in w.iter().enumerate() {
                if wt == 0.0 {
                    continue;
                }
                let c = cell(k - 2 + t as isize);
                for q in 0..4 {
                    acc[q] += c[q] * wt;
                    lo[q] = lo[q].min(c[q]);
                    hi[q] = hi[q].max(c[q]);
                }
            }
            if lo[0] > hi[0] {
                return acc; // an all-zero kernel
            }
            [0, 1, 2, 3].map(|q| acc[q].clamp(lo[q], hi[q]))
        };
        for e in 0..4 {
            if !self.border[e] {
                continue;
            }
            match e {
                0 | 2 => {
                    let (row, gj) = if e == 0 { (0, 0) } else { (hi - 1, self.h) };
                    for i in 0..=self.w {
                        grid[gj * cw + i] = along(&|k| self.at(k, row), i as isize);
                    }
                }
                _ => {
                    let (col, gi) = if e == 3 { (0, 0) } else { (wi - 1, self.w) };
                    for j in 0..=self.h {
                        grid[j * cw + gi] = along(&|k| self.at(col, k), j as isize);
                    }
                }
            }
        }
        // Corner c lies between edges c − 1 and c; with both on the border, its cell.
        for c in 0..4 {
            if self.border[(c + 3) % 4] && self.border[c] {
                let (i, j) = [(0, 0), (wi - 1, 0), (wi - 1, hi - 1), (0, hi - 1)][c];
                let (gi, gj) = [(0, 0), (self.w, 0), (self.w, self.h), (0, self.h)][c];
                grid[gj * cw + gi] = self.at(i, j);
            }
        }
    }

    /// [`corner_grid`](Self::corner_grid) before the mesh-border samples.
    fn corner_grid_inner(&self, w: [f32; 4]) -> Vec<Px> {
        // Each output sums its non-zero taps in order t = 0..4 from zero.
        let taps: Vec<(usize, f32)> = w
            .iter()
            .enumerate()
            .filter(|(_, &wt)| wt != 0.0)
            .map(|(t, &wt)| (t, wt))
            .collect();
        match taps.len() {
            // An all-zero kernel: nothing to sum, no range to clamp to.
            0 => vec![[0f32; 4]; (self.w + 1) * (self.h + 1)],
            1 => corner_grid_n::<1>(self, &taps),
            2 => corner_grid_n::<2>(self, &taps),
            3 => corner_grid_n::<3>(self, &taps),
            _ => corner_grid_n::<4>(self, &taps),
        }
    }

    /// One mip level baked through a texture-to-face mapping: per axis, level texel j of
    /// `levels` texels has texture coordinate s = (j + ½)/levels and face coordinate
    /// uv = (s·nb − off)/ne; it holds the bilinear reconstruction of the cells box-filtered
    /// over the level texel's footprint (width nb/(levels·ne)), clipped to the face.
    pub fn mapped_level(&self, u_map: AxisMap, v_map: AxisMap, lw: usize, lh: usize) -> Vec<Px> {
        let wu = AxisWeights::new(self.w, u_map, lw);
        let wv = AxisWeights::new(self.h, v_map, lh);
        self.mapped_level_with(&wu, &wv)
    }

    /// [`mapped_level`](Self::mapped_level) with the per-axis weights given (they depend only
    /// on the face's resolution, the mapping and the level: the encoder computes them once per
    /// class, not per face).
    pub fn mapped_level_with(&self, wu: &AxisWeights, wv: &AxisWeights) -> Vec<Px> {
        let (lw, lh) = (wu.len(), wv.len());
        // Along u for every row the v weights take (within cells −RING .. h + RING: the boxes
        // of the bordered levels reach past the face).
        let rows = self.h + 2 * RING;
        let (mut r0, mut r1) = (rows, 0);
        for y in 0..lh {
            let (first, ws) = wv.get(y);
            if !ws.is_empty() {
                let r = (first + RING as isize) as usize;
                (r0, r1) = (r0.min(r), r1.max(r + ws.len()));
            }
        }
        // Every texel that is read is written first (each x of each row of the span; each
        // level texel).
        let mut hpass = scratch::take(lw * rows);
        let mut out = scratch::take(lw * lh);
        mapped_passes(self, r0..r1, wu, wv, &mut hpass, &mut out);
        scratch::give(hpass);
        out
    }
}

/// hpass[(r + q)·lw + x] = Σ_k cell(r + q, c0 + k)·ws[k] for q < B, summed from zero in
/// tap order.
#[inline(always)]
fn u_taps<const B: usize>(
    ext: &Extended,
    r: usize,
    c0: usize,
    ws: &[f32],
    hpass: &mut [Px],
    lw: usize,
    x: usize,
) {
    let n = ws.len();
    let src: [&[Px]; B] = std::array::from_fn(|q| &ext.data[(r + q) * ext.stride + c0..][..n]);
    let mut acc = [[0f32; 4]; B];
    for (k, &wt) in ws.iter().enumerate() {
        for q in 0..B {
            add(&mut acc[q], src[q][k], wt);
        }
    }
    for (q, a) in acc.into_iter().enumerate() {
        hpass[(r + q) * lw + x] = a;
    }
}

/// The two passes of a mapped level, compiled for each instruction set (the same float
/// operations in the same order on each): along u over the ext rows `rows` into `hpass`
/// (row-major, lw per row), then along v into `out`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512bw", "x86_64+avx2"))]
fn mapped_passes(
    ext: &Extended,
    rows: std::ops::Range<usize>,
    wu: &AxisWeights,
    wv: &AxisWeights,
    hpass: &mut [Px],
    out: &mut [Px],
) {
    let lw = wu.len();
    for x in 0..lw {
        let (first, ws) = wu.get(x);
        // Cell `first` is ext column first + RING (≥ 0: first ≥ −RING).
        let c0 = (first + RING as isize) as usize;
        // Blocks of rows at once: one texel's sum is a chain of dependent adds, so
        // independent rows (the same taps) keep the adder busy; each texel still sums
        // its taps from zero in order, so the bytes do not change.
        let mut r = rows.start;
        while r + ROW_BLOCK <= rows.end {
            u_taps::<ROW_BLOCK>(ext, r, c0, ws, hpass, lw, x);
            r += ROW_BLOCK;
        }
        while r < rows.end {
            u_taps::<1>(ext, r, c0, ws, hpass, lw, x);
            r += 1;
        }
    }
    for (y, dst) in out.chunks_exact_mut(lw).enumerate() {
        let (first, ws) = wv.get(y);
        if ws.is_empty() {
            dst.fill([0.0; 4]);
        }
        for (k, &wt) in ws.iter().enumerate() {
            let jr = (first + k as isize + RING as isize) as usize;
            let src = &hpass[jr * lw..(jr + 1) * lw];
            if k == 0 {
                first_axpy(dst.as_flattened_mut(), src.as_flattened(), wt);
            } else {
                axpy(dst.as_flattened_mut(), src.as_flattened(), wt);
            }
        }
    }
}

/// Per level texel along one axis: the first cell index (cells −1 .. n) and the weights of
/// cells first.., flat.
#[derive(Debug, Clone)]
pub struct AxisWeights {
    /// (first cell, start in `w`, end in `w`) per level texel.
    taps: Vec<(isize, usize, usize)>,
    w: Vec<f32>,
}

impl AxisWeights {
    /// The weights of `levels` level texels over n cells through mapping `m`, each texel's box
    /// clipped to the face.
    pub fn new(n: usize, m: AxisMap, levels: usize) -> Self {
        Self::within(n, m, levels, 0.0, 1.0)
    }

    /// As [`new`](Self::new), with the boxes clipped to [lo, hi] of face uv instead, at most
    /// one cell beyond the face on either side (the ghost rings hold the signal there).
    pub fn within(n: usize, m: AxisMap, levels: usize, lo: f32, hi: f32) -> Self {
        let nf = n as f32;
        // The cells whose hats reach [lo, hi] (−1 .. n for the face itself).
        let first_cell = ((lo * nf - 0.5).floor() as isize).max(-(RING as isize));
        let last_cell = ((hi * nf - 0.5).ceil() as isize).min((n + RING - 1) as isize);
        let mut taps = Vec::with_capacity(levels);
        let mut w = Vec::new();
        for j in 0..levels {
            let c = ((j as f32 + 0.5) * m.nb / levels as f32 - m.off) / m.ne;
            let half = 0.5 * m.nb / (levels as f32 * m.ne);
            let (lo, hi) = ((c - half).max(lo), (c + half).min(hi));
            // Cell coordinates: cell i's centre at x = i.
            let (a, b) = (lo * nf - 0.5, hi * nf - 0.5);
            let first = ((a.floor() as isize) - 1).max(first_cell);
            let last = ((b.ceil() as isize) + 1).min(last_cell);
            let start = w.len();
            w.extend((first..=last).map(|i| {
                let i = i as f32;
                if b > a {
                    (hat_cdf(b - i) - hat_cdf(a - i)) / (b - a)
                } else {
                    (1.0 - (a - i).abs()).max(0.0)
                }
            }));
            let ws = &mut w[start..];
            let s: f32 = ws.iter().sum();
            if s > 0.0 {
                ws.iter_mut().for_each(|x| *x /= s);
            }
            // The cells one beyond the box's on each side have weight 0 (their hats end where
            // the box begins): dropped, they leave every sum as it was (a sum from +0 never
            // reaches −0, so adding 0·x, x finite, changes nothing) and were an eighth of the
            // mapped levels' work.
            let lead = ws.iter().take_while(|&&x| x == 0.0).count();
            let trail = ws[lead..].iter().rev().take_while(|&&x| x == 0.0).count();
            let (a, b) = (start + lead, w.len() - trail);
            w.copy_within(a..b, start);
            w.truncate(start + (b - a));
            taps.push((first + lead as isize, start, w.len()));
        }
        Self { taps, w }
    }

    /// Level texels.
    pub fn len(&self) -> usize {
        self.taps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.taps.is_empty()
    }

    #[inline]
    fn get(&self, j: usize) -> (isize, &[f32]) {
        let (first, a, b) = self.taps[j];
        (first, &self.w[a..b])
    }
}

/// Texture coordinate → face coordinate along one axis: uv = (s·nb − off)/ne.
#[derive(Debug, Clone, Copy)]
pub struct AxisMap {
    pub nb: f32,
    pub off: f32,
    pub ne: f32,
}

impl AxisMap {
    /// Corner-sampled: N = n + 1 texels, uv = 0 and 1 on texel centres (§4.2).
    pub fn corner(n: usize) -> Self {
        Self {
            nb: (n + 1) as f32,
            off: 0.5,
            ne: n as f32,
        }
    }
    /// Bordered: n + 2 texels, one border texel each side (§4.4).
    pub fn bordered(n: usize) -> Self {
        Self {
            nb: (n + 2) as f32,
            off: 1.0,
            ne: n as f32,
        }
    }
}

/// ∫_{−∞}^{x} of the unit hat function.
fn hat_cdf(x: f32) -> f32 {
    if x <= -1.0 {
        0.0
    } else if x <= 0.0 {
        0.5 * (x + 1.0) * (x + 1.0)
    } else if x <= 1.0 {
        1.0 - 0.5 * (1.0 - x) * (1.0 - x)
    } else {
        1.0
    }
}

/// The texels of the faces across face `f`'s edges, fetched once for all its ghost cells. A
/// face left in the file is behind the texel cache's lock: fetched per ghost cell, the lock
/// and the lookups took 13% of the 16,384-face encode.
struct Held<'a>(Vec<(u32, FaceBytes<'a>)>);

impl<'a> Held<'a> {
    fn new(faces: &'a [Face], links: &Links, f: usize) -> Self {
        let mut ids: Vec<u32> = Vec::new();
        for s in links.segments[f].iter().flatten() {
            if !ids.contains(&s.face) {
                ids.push(s.face);
            }
        }
        let texels: Vec<&Texels> = ids.iter().map(|&g| &faces[g as usize].texels).collect();
        let held = ids
            .into_iter()
            .zip(Texels::full_many(&texels))
            .filter_map(|(g, b)| Some((g, b?)))
            .collect();
        Self(held)
    }

    fn get(&self, face: u32) -> Option<&[u8]> {
        self.0.iter().find(|(g, _)| *g == face).map(|(_, b)| &**b)
    }

    /// Prefetches what face `f`'s edge ghosts read: the strips `rings` cells deep along each
    /// linked edge. Those faces were decoded long before (the asset is resident, or in the
    /// cache), and the strip along a u edge is one texel per row, a cache line each: read one
    /// by one as the ghosts are made, the misses took a quarter of the ghosts' time. Asked
    /// for together, they overlap.
    #[allow(clippy::too_many_arguments)]
    fn prefetch(
        &self,
        faces: &[Face],
        dec: &Decoder,
        links: &Links,
        f: usize,
        w: usize,
        h: usize,
        rings: usize,
    ) {
        /// Strips larger than this (texels) are left to the hardware (a long strip's neighbour).
        const MOST: usize = 1 << 12;
        let ps = dec.pixel_size();
        for (e, segments) in links.segments[f].iter().enumerate() {
            let across = if e % 2 == 0 { h } else { w };
            let depth = rings as f32 / across as f32;
            for s in segments {
                let Some(data) = self.get(s.face) else {
                    continue;
                };
                let g = &faces[s.face as usize];
                let k = s.scale();
                let (a, b) = (s.map(s.t0), s.map(s.t1));
                let corners = [(a, 0.0), (b, 0.0), (a, depth * k), (b, depth * k)]
                    .map(|(t, d)| from_edge(s.edge as usize, t, -d));
                let lo = |c: fn(&(f32, f32)) -> f32| {
                    corners.iter().map(c).fold(1.0f32, f32::min).max(0.0)
                };
                let hi = |c: fn(&(f32, f32)) -> f32| {
                    corners.iter().map(c).fold(0.0f32, f32::max).min(1.0)
                };
                let (gw, gh) = (g.res.u(), g.res.v());
                let (i0, i1) = (
                    floor_index(lo(|p| p.0) * gw as f32),
                    ceil_index(hi(|p| p.0) * gw as f32).min(gw),
                );
                let (j0, j1) = (
                    floor_index(lo(|p| p.1) * gh as f32),
                    ceil_index(hi(|p| p.1) * gh as f32).min(gh),
                );
                if i1 <= i0 || j1 <= j0 || (i1 - i0) * (j1 - j0) > MOST {
                    continue;
                }
                for j in j0..j1 {
                    let row = data
                        .get((j * gw + i0) * ps..(j * gw + i1) * ps)
                        .unwrap_or_default();
                    for line in row.chunks(64) {
                        prefetch(line.as_ptr());
                    }
                    if let Some(last) = row.last() {
                        prefetch(last);
                    }
                }
            }
        }
    }
}

/// An edge linked whole to one face (scale 1, the common case) that is no finer along it nor
/// across it (the same resolution, most of all): each ghost cell lies inside one of its texels.
/// Resolutions are powers of two up to 2^15, so every coordinate [`across`] computes for such
/// a cell is dyadic and exact: its box weight and segment length are the same powers of two
/// for every cell of the edge, and the ghost is that texel's value through the same float
/// operations, with no mapping, clipping or texel range per cell (those were ~550
/// instructions of each ghost cell). Beside a finer face the box sums dominate, and
/// [`across`] makes the ghosts.
struct OneTexel<'a> {
    /// The neighbour's texels, or its constant value.
    texels: OneTexelData<'a>,
    segment: Segment,
    /// The neighbour's resolution.
    gw: usize,
    gh: usize,
    /// Own cells across the edge: a ring deeper than this leaves the neighbour.
    depth: isize,
    /// Box weight (wx·wy, in the neighbour's texels) and segment length (in t).
    wt: f32,
    len: f32,
    /// Own resolution, and its cell size.
    w: isize,
    h: isize,
    cw: f32,
    ch: f32,
}

enum OneTexelData<'a> {
    Texels(&'a [u8]),
    Constant(Px),
}

impl<'a> OneTexel<'a> {
    fn new(
        faces: &[Face],
        dec: &Decoder,
        links: &Links,
        f: usize,
        e: usize,
        res: Res,
        held: &'a Held<'_>,
    ) -> Option<Self> {
        let [s] = links.segments[f][e].as_slice() else {
            return None;
        };
        let whole = s.t0 == 0.0 && s.t1 == 1.0 && (s.s1 - s.s0).abs() == 1.0;
        if !whole {
            return None;
        }
        let g = &faces[s.face as usize];
        let texels = match &g.texels {
            Texels::Constant(d) => OneTexelData::Constant(dec.rgba(&d[..dec.pixel_size()])),
            _ => OneTexelData::Texels(held.get(s.face)?),
        };
        let (w, h) = (res.u(), res.v());
        let (gw, gh) = (g.res.u(), g.res.v());
        let (along, across) = if e.is_multiple_of(2) { (w, h) } else { (h, w) };
        let (g_along, g_across) = if s.edge.is_multiple_of(2) {
            (gw, gh)
        } else {
            (gh, gw)
        };
        if g_along > along || g_across > across {
            return None;
        }
        let frac = |m: usize, n: usize| m as f32 / n as f32;
        Some(Self {
            texels,
            segment: *s,
            gw,
            gh,
            depth: across as isize,
            wt: frac(g_along, along) * frac(g_across, across),
            len: 1.0 / along as f32,
            w: w as isize,
            h: h as isize,
            cw: 1.0 / w as f32,
            ch: 1.0 / h as f32,
        })
    }

    /// The ghost of cell (i, j) beyond edge `e`, as [`across`] makes it; `None` where the cell
    /// is deeper than the neighbour (left to [`across`]).
    #[inline]
    fn ghost(&self, dec: &Decoder, e: usize, i: isize, j: isize) -> Option<Px> {
        let ring = match e {
            0 => -j,
            1 => i - self.w + 1,
            2 => j - self.h + 1,
            _ => -i,
        };
        if ring > self.depth {
            return None;
        }
        let q = match self.texels {
            OneTexelData::Constant(p) => p,
            OneTexelData::Texels(data) => {
                // The cell's centre, carried across the edge, lies inside the one texel.
                let (cu, cv) = ((i as f32 + 0.5) * self.cw, (j as f32 + 0.5) * self.ch);
                let (t, d) = to_edge(e, cu, cv);
                let s = &self.segment;
                let (pu, pv) = from_edge(s.edge as usize, s.map(t), -d);
                let gi = floor_index(pu * self.gw as f32).min(self.gw - 1);
                let gj = floor_index(pv * self.gh as f32).min(self.gh - 1);
                let ps = dec.pixel_size();
                let o = (gj * self.gw + gi) * ps;
                // box_mean's one-texel term.
                mean_of_one(dec.rgba(&data[o..o + ps]), self.wt)
            }
        };
        // across's sum over its one segment.
        Some(mean_of_one(q, self.len))
    }
}

/// A hint to bring the cache line at `p` in (no effect on any value).
#[inline(always)]
fn prefetch(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: SSE is part of x86-64's baseline; a prefetch reads nothing and may name
        // any address.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p as *const i8) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// The area average beyond edge `e` of face `f` over the footprint [x0,x1]×[y0,y1] (in f's
/// uv, outside the face across e), from the linked neighbours' source texels.
#[allow(clippy::too_many_arguments)]
fn across(
    faces: &[Face],
    dec: &Decoder,
    links: &Links,
    f: usize,
    e: usize,
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
    held: &Held<'_>,
    sums: &mut LineSums,
) -> Option<Px> {
    let (ta, da) = to_edge(e, x0, y0);
    let (tb, db) = to_edge(e, x1, y1);
    let (t_lo, t_hi) = (ta.min(tb), ta.max(tb));
    let (d_lo, d_hi) = (da.min(db), da.max(db));
    let mut acc = [0f32; 4];
    let mut total = 0f32;
    for s in &links.segments[f][e] {
        let (lo, hi) = (t_lo.max(s.t0), t_hi.min(s.t1));
        if hi <= lo {
            continue;
        }
        let (sa, sb) = (s.map(lo), s.map(hi));
        let k = s.scale();
        // Inside the neighbour the depth is inward: outward depth −d·k.
        let (pu0, pv0) = from_edge(s.edge as usize, sa, -d_lo * k);
        let (pu1, pv1) = from_edge(s.edge as usize, sb, -d_hi * k);
        let g = &faces[s.face as usize];
        if let Some(v) = box_average_with(
            s.face as usize,
            g,
            held.get(s.face),
            dec,
            pu0.min(pu1),
            pu0.max(pu1),
            pv0.min(pv1),
            pv0.max(pv1),
            sums,
        ) {
            add(&mut acc, v, hi - lo);
            total += hi - lo;
        }
    }
    (total > 0.0).then(|| quotient(acc, total))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ptex::format::{DataType, FaceInfo};
    use ptex::utils::PixelFormat;

    /// A face of f32 RGB texels `value(i, j, c)` at `res`.
    fn face(res: Res, value: impl Fn(usize, usize, usize) -> f32) -> Face {
        let mut bytes = Vec::new();
        for j in 0..res.v() {
            for i in 0..res.u() {
                for c in 0..3 {
                    bytes.extend_from_slice(&value(i, j, c).to_le_bytes());
                }
            }
        }
        Face {
            res,
            texels: Texels::Full(bytes),
            constant: false,
            info: FaceInfo::default(),
            corners: [[0.0; 3]; 4],
        }
    }

    fn decoder() -> Decoder {
        Decoder::new(PixelFormat {
            data_type: DataType::F32,
            nchannels: 3,
            alpha: None,
        })
    }

    /// The area average in f64, texel by texel, from the texel values themselves.
    fn exact(f: &Face, u0: f32, u1: f32, v0: f32, v1: f32) -> [f64; 3] {
        let Texels::Full(d) = &f.texels else {
            unreachable!()
        };
        let (w, h) = (f.res.u(), f.res.v());
        let (x0, x1) = (u0 as f64 * w as f64, u1 as f64 * w as f64);
        let (y0, y1) = (v0 as f64 * h as f64, v1 as f64 * h as f64);
        let (mut acc, mut total) = ([0f64; 3], 0f64);
        for j in 0..h {
            let wy = (y1.min(j as f64 + 1.0) - y0.max(j as f64)).max(0.0);
            for i in 0..w {
                let wt = wy * (x1.min(i as f64 + 1.0) - x0.max(i as f64)).max(0.0);
                for (c, a) in acc.iter_mut().enumerate() {
                    let o = ((j * w + i) * 3 + c) * 4;
                    let t = f32::from_le_bytes([d[o], d[o + 1], d[o + 2], d[o + 3]]);
                    *a += wt * t as f64;
                }
                total += wt;
            }
        }
        acc.map(|a| a / total)
    }

    /// The index floor and ceiling equal `f32::floor`/`ceil` on the coordinates boxes have
    /// (non-negative, up to a few times 2^15): every multiple of 2^-12 up to 64, the
    /// neighbours of every integer up to 2^15, and values scattered beyond.
    #[test]
    fn index_floor_and_ceil_match_libm() {
        let mut xs: Vec<f32> = (0..=64 * 4096).map(|k| k as f32 / 4096.0).collect();
        for n in 0..=(1u32 << 15) {
            let x = n as f32;
            xs.extend([x, x.next_up(), x.next_down().max(0.0)]);
        }
        xs.extend((0..10_000).map(|k| (k as f32 * 12.345_679).rem_euclid(1e6)));
        for x in xs {
            assert_eq!(floor_index(x), x.floor() as usize, "floor of {x}");
            assert_eq!(ceil_index(x), x.ceil() as usize, "ceil of {x}");
        }
    }

    /// Dropping the zero weights at the ends of a tap list leaves the mapped levels as they
    /// were: each level of a random face with and without the trimming, bit for bit (the
    /// untrimmed lists rebuilt here by padding the trimmed ones with their zero neighbours).
    #[test]
    fn trimmed_weights_sum_as_before() {
        let (w, h) = (16usize, 16usize);
        let stride = w + 2 * RING;
        let mut seed = 12345u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32
        };
        let data: Vec<Px> = (0..stride * (h + 2 * RING))
            .map(|_| [rnd(), rnd(), rnd(), 1.0])
            .collect();
        let ext = Extended {
            w,
            h,
            stride,
            data,
            rings: RING,
            border: [false; 4],
        };
        let pad = |a: &AxisWeights, n: usize| {
            let mut taps = Vec::new();
            let mut wt = Vec::new();
            for j in 0..a.len() {
                let (first, ws) = a.get(j);
                let lo = first > -(RING as isize);
                let hi = first + (ws.len() as isize) < (n + RING) as isize;
                let start = wt.len();
                if lo {
                    wt.push(0.0);
                }
                wt.extend_from_slice(ws);
                if hi {
                    wt.push(0.0);
                }
                taps.push((first - isize::from(lo), start, wt.len()));
            }
            AxisWeights { taps, w: wt }
        };
        for l in 1..5 {
            let lw = (w + 1) >> l;
            let map = AxisMap::corner(w);
            let trimmed = AxisWeights::within(w, map, lw, -1.0 / w as f32, 1.0 + 1.0 / w as f32);
            let padded = pad(&trimmed, w);
            assert!(padded.w.len() > trimmed.w.len());
            let a = ext.mapped_level_with(&trimmed, &trimmed);
            let b = ext.mapped_level_with(&padded, &padded);
            let bits = |v: &[Px]| {
                v.iter()
                    .flat_map(|p| p.map(f32::to_bits))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&a), bits(&b), "level {l}");
        }
    }

    /// The long thin boxes that take the running sums agree with the direct texel sum (to f32
    /// rounding), in both orientations, for boxes straddling one or two texels across and with
    /// partial texels at both ends along.
    #[test]
    fn thin_boxes_match_the_direct_sum() {
        let dec = decoder();
        let val = |i: usize, j: usize, c: usize| ((i * 7 + j * 13 + c * 5) % 17) as f32 / 17.0;
        let tall = face(Res::new(1, 12), val); // 2 x 4096
        let wide = face(Res::new(12, 1), |i, j, c| val(j, i, c));
        let mut sums = LineSums::default();
        let mut fast = 0;
        for (k, (u0, u1, v0, v1)) in [
            (0.1, 0.15, 0.0, 1.0),
            (0.45, 0.55, 0.01, 0.93),
            (0.7, 0.71, 0.123_456, 0.654_321),
            (0.0, 0.02, 0.25, 0.5),
        ]
        .into_iter()
        .enumerate()
        {
            for (id, f, (a0, a1, b0, b1)) in
                [(0, &tall, (u0, u1, v0, v1)), (1, &wide, (v0, v1, u0, u1))]
            {
                let direct = exact(f, a0, a1, b0, b1);
                let summed = box_average_with(id, f, None, &dec, a0, a1, b0, b1, &mut sums)
                    .expect("a covered box has an average");
                for c in 0..3 {
                    assert!(
                        (direct[c] - summed[c] as f64).abs() < 1e-6,
                        "box {k} face {id} channel {c}: direct {} summed {}",
                        direct[c],
                        summed[c]
                    );
                }
            }
            fast = sums.lines.len();
        }
        // The boxes did go through the running sums (not the direct sum).
        assert!(fast > 0);
    }

    /// The corner samples (the multiversioned `corner_grid_n`, one instance per tap count)
    /// are the separable 4 × 4 kernel over the cells around each grid corner, clamped to the
    /// range of the cells it takes, here summed directly.
    #[test]
    fn corner_samples_are_the_clamped_kernel() {
        let (w, h) = (5usize, 3usize);
        let stride = w + 2 * RING;
        let data: Vec<Px> = (0..stride * (h + 2 * RING))
            .map(|k| {
                let x = ((k * 37) % 23) as f32 / 23.0;
                [x, 1.0 - x, (x * 5.0).fract(), 1.0]
            })
            .collect();
        let ext = Extended {
            w,
            h,
            stride,
            data,
            rings: RING,
            border: [false; 4],
        };
        for wts in [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.5, 0.5, 0.0],
            [-0.0625, 0.5625, 0.5625, 0.0],
            [-1.0 / 12.0, 7.0 / 12.0, 7.0 / 12.0, -1.0 / 12.0],
        ] {
            let grid = ext.corner_grid(wts);
            assert_eq!(grid.len(), (w + 1) * (h + 1));
            for j in 0..=h {
                for i in 0..=w {
                    let mut want = [0f32; 4];
                    let (mut lo, mut hi) = ([f32::INFINITY; 4], [f32::NEG_INFINITY; 4]);
                    for (s, &ws) in wts.iter().enumerate() {
                        for (t, &wt) in wts.iter().enumerate() {
                            if ws == 0.0 || wt == 0.0 {
                                continue;
                            }
                            let c =
                                ext.at(i as isize - 2 + t as isize, j as isize - 2 + s as isize);
                            for q in 0..4 {
                                want[q] += ws * wt * c[q];
                                lo[q] = lo[q].min(c[q]);
                                hi[q] = hi[q].max(c[q]);
                            }
                        }
                    }
                    let got = grid[j * (w + 1) + i];
                    for q in 0..4 {
                        let want = want[q].clamp(lo[q], hi[q]);
                        assert!(
                            (got[q] - want).abs() <= 1e-5,
                            "taps {wts:?} corner ({i},{j}) channel {q}: {} vs {want}",
                            got[q]
                        );
                    }
                }
            }
        }
    }

    /// The one-texel ghosts are [`across`]'s, bit for bit: every pairing of the two faces'
    /// edges, neighbours as fine as the face or coarser along it, across it or both, both
    /// rings, f32 texels from subnormal to huge (and −0), and a constant neighbour. Beside a
    /// finer face the fast path must leave every edge alone.
    #[test]
    fn one_texel_ghosts_are_across_bit_for_bit() {
        let dec = decoder();
        let value = |i: usize, j: usize, c: usize| -> f32 {
            match (i * 7 + j * 13 + c * 5) % 9 {
                // Odd subnormals: a weight step that is left out changes their bits.
                0 => f32::from_bits(3 + 2 * (i + j) as u32),
                1 => -0.0,
                2 => 3.0e30,
                k => k as f32 * 0.37 - 1.1,
            }
        };
        let sizes = [
            ((3, 2), (3, 2)),
            ((3, 2), (1, 2)),
            ((2, 3), (2, 1)),
            ((4, 4), (2, 1)),
            ((1, 1), (0, 0)),
            ((1, 0), (1, 0)),
            // Finer along, across or both: left to across.
            ((3, 3), (4, 3)),
            ((3, 3), (3, 4)),
            ((2, 2), (3, 3)),
        ];
        let (mut fast, mut compared) = (0, 0);
        for e in 0..4 {
            for e2 in 0..4 {
                for ((ou, ov), (gu, gv)) in sizes {
                    for constant in [false, true] {
                        let mut faces = vec![
                            face(Res::new(ou, ov), value),
                            face(Res::new(gu, gv), |i, j, c| value(j, i + 3, c)),
                        ];
                        if constant {
                            faces[1].texels = Texels::Constant(0.625f32.to_le_bytes().repeat(3));
                            faces[1].constant = true;
                        }
                        for (f, (g, ef, eg)) in [(0usize, (1, e, e2)), (1, (0, e2, e))] {
                            faces[f].info.res = faces[f].res;
                            faces[f].info.adjfaces[ef] = g;
                            faces[f].info.adjedges |= (eg as u8) << (2 * ef);
                        }
                        let links = Links::build(&faces);
                        let held = Held::new(&faces, &links, 0);
                        let res = faces[0].res;
                        let one = OneTexel::new(&faces, &dec, &links, 0, e, res, &held);
                        let (w, h) = (res.u() as isize, res.v() as isize);
                        let r = RING as isize;
                        let cells: Vec<(isize, isize)> = match e {
                            0 => (0..w).flat_map(|i| (-r..0).map(move |j| (i, j))).collect(),
                            1 => (0..h)
                                .flat_map(|j| (w..w + r).map(move |i| (i, j)))
                                .collect(),
                            2 => (0..w)
                                .flat_map(|i| (h..h + r).map(move |j| (i, j)))
                                .collect(),
                            _ => (0..h).flat_map(|j| (-r..0).map(move |i| (i, j))).collect(),
                        };
                        for (i, j) in cells {
                            let b = |k: isize, n: isize| k as f32 / n as f32;
                            let (x0, x1, y0, y1) = (b(i, w), b(i + 1, w), b(j, h), b(j + 1, h));
                            let Some(got) = one.as_ref().and_then(|o| o.ghost(&dec, e, i, j))
                            else {
                                continue;
                            };
                            let want = across(
                                &faces,
                                &dec,
                                &links,
                                0,
                                e,
                                x0,
                                x1,
                                y0,
                                y1,
                                &held,
                                &mut LineSums::default(),
                            );
                            let want = want.expect("a one-texel ghost has a neighbour");
                            let at = format!(
                                "edge {e} to edge {e2}, {res} beside {}, constant {constant}, \
                                 cell ({i}, {j})",
                                faces[1].res
                            );
                            assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "{at}");
                            // And the value itself: the area average of the neighbour's
                            // texels over the cell's box carried across the edge (f64, texel
                            // by texel), which inside one texel is that texel. Where a weight
                            // step rounds an odd subnormal, only the bits above hold.
                            let s = links.segments[0][e][0];
                            let [(pu0, pv0), (pu1, pv1)] = [(x0, y0), (x1, y1)].map(|(x, y)| {
                                let (t, d) = to_edge(e, x, y);
                                from_edge(s.edge as usize, s.map(t), -d)
                            });
                            let expect = if constant {
                                [0.625f32; 3]
                            } else {
                                exact(
                                    &faces[1],
                                    pu0.min(pu1),
                                    pu0.max(pu1),
                                    pv0.min(pv1),
                                    pv0.max(pv1),
                                )
                                .map(|x| x as f32)
                            };
                            if expect.iter().all(|x| x.is_normal() || *x == 0.0) {
                                assert_eq!(got[..3], expect, "{at}: the texel's value");
                            }
                            compared += 1;
                        }
                        let finer = {
                            let g = faces[1].res;
                            let (a, c) = if e % 2 == 0 {
                                (res.u(), res.v())
                            } else {
                                (res.v(), res.u())
                            };
                            let (ga, gc) = if e2 % 2 == 0 {
                                (g.u(), g.v())
                            } else {
                                (g.v(), g.u())
                            };
                            ga > a || gc > c
                        };
                        assert_eq!(
                            one.is_some(),
                            !finer,
                            "edge {e} to {e2}, {res} beside {}",
                            faces[1].res
                        );
                        fast += usize::from(one.is_some());
                    }
                }
            }
        }
        assert!(fast >= 100, "the fast path took {fast} edges");
        assert!(compared > 1000, "{compared} cells compared");
    }
}
