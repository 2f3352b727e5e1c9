//! Texel arithmetic shared by the Ptex reader and writer, bit-exact with the reference library
//! (ptex-format.md §8.2, §9.2, §9.3, §11.2, §12, §13): half conversion, planar/interleaved
//! layout, differencing, the 2×2 / u / v / triangle reductions, alpha multiply and divide, and
//! the face average.
//!
//! Texel buffers are native little-endian bytes, channel-interleaved, v-major (the layout of
//! `getData`), described by a `PixelFormat`.

use super::format::{DataType, Res};

/// How the bytes of a texel buffer are to be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PixelFormat {
    pub data_type: DataType,
    pub nchannels: usize,
    /// Alpha channel index, if it is a real channel.
    pub alpha: Option<usize>,
}

impl PixelFormat {
    pub fn pixel_size(&self) -> usize {
        self.data_type.size() * self.nchannels
    }
    /// The channels that alpha multiplication touches: all others if alpha is channel 0,
    /// otherwise only the channels before alpha (§13).
    fn alpha_channels(&self) -> Option<(usize, std::ops::Range<usize>)> {
        let a = self.alpha?;
        Some(if a == 0 {
            (0, 1..self.nchannels)
        } else {
            (a, 0..a)
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Half floats (§12)

/// Exact binary16 → binary32.
pub fn half_to_f32(h: u16) -> f32 {
    let sign = ((h as u32) & 0x8000) << 16;
    let exp = ((h >> 10) & 0x1f) as u32;
    let man = (h & 0x3ff) as u32;
    let bits = match (exp, man) {
        (0, 0) => sign,
        (0, m) => {
            // Subnormal: value = m · 2^-24, exactly representable in f32.
            let f = m as f32 * (1.0 / 16_777_216.0);
            return if sign != 0 { -f } else { f };
        }
        (31, m) => sign | 0x7f80_0000 | (m << 13),
        (e, m) => sign | ((e + 127 - 15) << 23) | (m << 13),
    };
    f32::from_bits(bits)
}

/// binary32 → binary16 with the reference library's rounding (round half up on the dropped
/// mantissa bits, not ties-to-even).
pub fn f32_to_half(f: f32) -> u16 {
    let bits = f.to_bits();
    if bits & 0x7fff_ffff == 0 {
        return 0;
    }
    let sign = ((bits >> 16) & 0x8000) as u16;
    let e = ((bits >> 23) & 0xff) as i32;
    let m = bits & 0x007f_ffff;
    if e == 255 {
        return sign | 0x7c00 | (m >> 13) as u16;
    }
    let eh = e - 127 + 15;
    if eh >= 31 {
        return sign | 0x7c00;
    }
    if eh <= 0 {
        // Denormal or underflow: int(|f| · 2^24 + 0.5), computed in f32 like the reference.
        let v = (f.abs() * 16_777_216.0 + 0.5) as u32;
        return sign | v.min(0x7fff) as u16;
    }
    // A carry out of the mantissa correctly bumps the exponent (and may reach inf).
    (sign as u32 | ((eh as u32) << 10)).wrapping_add((m + 0x1000) >> 13) as u16
}

// ---------------------------------------------------------------------------------------------
// Typed views of byte buffers

/// A channel value type with the reference library's arithmetic for reductions.
trait Value: Copy {
    const SIZE: usize;
    fn get(b: &[u8]) -> Self;
    fn put(self, b: &mut [u8]);
    fn to_f32(self) -> f32;
    fn from_f32(f: f32) -> Self;
    /// `quarter(a + b + c + d)` of §9.2.
    fn quarter(a: Self, b: Self, c: Self, d: Self) -> Self;
    /// `halve(a + b)` of §9.3.
    fn halve(a: Self, b: Self) -> Self;
}

impl Value for u8 {
    const SIZE: usize = 1;
    fn get(b: &[u8]) -> Self {
        b[0]
    }
    fn put(self, b: &mut [u8]) {
        b[0] = self;
    }
    fn to_f32(self) -> f32 {
        self as f32
    }
    fn from_f32(f: f32) -> Self {
        f as u8
    }
    fn quarter(a: Self, b: Self, c: Self, d: Self) -> Self {
        ((a as u32 + b as u32 + c as u32 + d as u32) >> 2) as u8
    }
    fn halve(a: Self, b: Self) -> Self {
        ((a as u32 + b as u32) >> 1) as u8
    }
}

impl Value for u16 {
    const SIZE: usize = 2;
    fn get(b: &[u8]) -> Self {
        u16::from_le_bytes([b[0], b[1]])
    }
    fn put(self, b: &mut [u8]) {
        b[..2].copy_from_slice(&self.to_le_bytes());
    }
    fn to_f32(self) -> f32 {
        self as f32
    }
    fn from_f32(f: f32) -> Self {
        f as u16
    }
    fn quarter(a: Self, b: Self, c: Self, d: Self) -> Self {
        ((a as u32 + b as u32 + c as u32 + d as u32) >> 2) as u16
    }
    fn halve(a: Self, b: Self) -> Self {
        ((a as u32 + b as u32) >> 1) as u16
    }
}

/// A half stored as its bit pattern.
#[derive(Clone, Copy)]
struct Half(u16);

impl Value for Half {
    const SIZE: usize = 2;
    fn get(b: &[u8]) -> Self {
        Half(u16::from_le_bytes([b[0], b[1]]))
    }
    fn put(self, b: &mut [u8]) {
        b[..2].copy_from_slice(&self.0.to_le_bytes());
    }
    fn to_f32(self) -> f32 {
        half_to_f32(self.0)
    }
    fn from_f32(f: f32) -> Self {
        Half(f32_to_half(f))
    }
    fn quarter(a: Self, b: Self, c: Self, d: Self) -> Self {
        Self::from_f32((((a.to_f32() + b.to_f32()) + c.to_f32()) + d.to_f32()) * 0.25)
    }
    fn halve(a: Self, b: Self) -> Self {
        Self::from_f32(0.5 * (a.to_f32() + b.to_f32()))
    }
}

impl Value for f32 {
    const SIZE: usize = 4;
    fn get(b: &[u8]) -> Self {
        f32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
    fn put(self, b: &mut [u8]) {
        b[..4].copy_from_slice(&self.to_le_bytes());
    }
    fn to_f32(self) -> f32 {
        self
    }
    fn from_f32(f: f32) -> Self {
        f
    }
    fn quarter(a: Self, b: Self, c: Self, d: Self) -> Self {
        (((a + b) + c) + d) * 0.25
    }
    fn halve(a: Self, b: Self) -> Self {
        0.5 * (a + b)
    }
}

/// Calls `$f::<T>` with `T` the Rust type of `$dt`.
macro_rules! dispatch {
    ($dt:expr, $f:ident ( $($arg:expr),* )) => {
        match $dt {
            DataType::U8 => $f::<u8>($($arg),*),
            DataType::U16 => $f::<u16>($($arg),*),
            DataType::Half => $f::<Half>($($arg),*),
            DataType::F32 => $f::<f32>($($arg),*),
        }
    };
}

/// Converts one channel value to f32 (native units: 0..255 for u8).
pub fn value_to_f32(dt: DataType, b: &[u8]) -> f32 {
    fn go<T: Value>(b: &[u8]) -> f32 {
        T::get(b).to_f32()
    }
    dispatch!(dt, go(b))
}

/// Stores an f32 (native units) with the reference conversion `T(x)`.
pub fn f32_to_value(dt: DataType, f: f32, out: &mut [u8]) {
    fn go<T: Value>(f: f32, out: &mut [u8]) {
        T::from_f32(f).put(out)
    }
    dispatch!(dt, go(f, out))
}

/// Converts a whole buffer to f32 values (native units).
pub fn to_f32_vec(dt: DataType, data: &[u8]) -> Vec<f32> {
    data.chunks_exact(dt.size())
        .map(|c| value_to_f32(dt, c))
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Layout (§8.2)

/// Channel-planar → channel-interleaved.
pub fn planar_to_interleaved(src: &[u8], ntexels: usize, nchan: usize, ds: usize) -> Vec<u8> {
    let mut dst = vec![0u8; src.len()];
    if nchan == 1 {
        dst.copy_from_slice(src);
        return dst;
    }
    let ps = nchan * ds;
    for c in 0..nchan {
        let plane = &src[c * ntexels * ds..(c + 1) * ntexels * ds];
        for (t, v) in plane.chunks_exact(ds).enumerate() {
            let o = t * ps + c * ds;
            dst[o..o + ds].copy_from_slice(v);
        }
    }
    dst
}

/// Channel-interleaved → channel-planar.
pub fn interleaved_to_planar(src: &[u8], ntexels: usize, nchan: usize, ds: usize) -> Vec<u8> {
    let mut dst = vec![0u8; src.len()];
    if nchan == 1 {
        dst.copy_from_slice(src);
        return dst;
    }
    let ps = nchan * ds;
    for c in 0..nchan {
        let plane = &mut dst[c * ntexels * ds..(c + 1) * ntexels * ds];
        for (t, v) in plane.chunks_exact_mut(ds).enumerate() {
            let o = t * ps + c * ds;
            v.copy_from_slice(&src[o..o + ds]);
        }
    }
    dst
}

/// Undoes the writer's differencing: one running sum over the whole buffer (u8 or u16 LE).
pub fn decode_difference(data: &mut [u8], dt: DataType) {
    match dt {
        DataType::U8 => {
            let mut prev = 0u8;
            for x in data.iter_mut() {
                prev = prev.wrapping_add(*x);
                *x = prev;
            }
        }
        DataType::U16 => {
            let mut prev = 0u16;
            for c in data.chunks_exact_mut(2) {
                prev = prev.wrapping_add(u16::from_le_bytes([c[0], c[1]]));
                c.copy_from_slice(&prev.to_le_bytes());
            }
        }
        DataType::Half | DataType::F32 => {}
    }
}

/// The writer's differencing, the inverse of `decode_difference`.
pub fn encode_difference(data: &mut [u8], dt: DataType) {
    match dt {
        DataType::U8 => {
            let mut prev = 0u8;
            for x in data.iter_mut() {
                let cur = *x;
                *x = cur.wrapping_sub(prev);
                prev = cur;
            }
        }
        DataType::U16 => {
            let mut prev = 0u16;
            for c in data.chunks_exact_mut(2) {
                let cur = u16::from_le_bytes([c[0], c[1]]);
                c.copy_from_slice(&cur.wrapping_sub(prev).to_le_bytes());
                prev = cur;
            }
        }
        DataType::Half | DataType::F32 => {}
    }
}

/// True when every texel is bytewise equal to the first (PtexUtils::isConstant).
pub fn is_constant(data: &[u8], pixel_size: usize) -> bool {
    match data.get(..pixel_size) {
        Some(first) => data.chunks_exact(pixel_size).all(|p| p == first),
        None => true,
    }
}

// ---------------------------------------------------------------------------------------------
// Reductions (§9.2, §9.3, §11.2)

/// 2×2 box reduction of a quad face image of `res` (both log2 ≥ 1) to (u−1, v−1).
pub fn reduce(src: &[u8], res: Res, pf: PixelFormat) -> Vec<u8> {
    fn go<T: Value>(src: &[u8], res: Res, n: usize) -> Vec<u8> {
        let (w, h) = (res.u(), res.v());
        let (ow, oh) = (w / 2, h / 2);
        let at = |x: usize, y: usize, c: usize| T::get(&src[((y * w + x) * n + c) * T::SIZE..]);
        let mut out = vec![0u8; ow * oh * n * T::SIZE];
        for y in 0..oh {
            for x in 0..ow {
                for c in 0..n {
                    let (sx, sy) = (2 * x, 2 * y);
                    let r = T::quarter(
                        at(sx, sy, c),
                        at(sx + 1, sy, c),
                        at(sx, sy + 1, c),
                        at(sx + 1, sy + 1, c),
                    );
                    r.put(&mut out[((y * ow + x) * n + c) * T::SIZE..]);
                }
            }
        }
        out
    }
    dispatch!(pf.data_type, go(src, res, pf.nchannels))
}

/// Halves u only: (u, v) → (u−1, v).
pub fn reduce_u(src: &[u8], res: Res, pf: PixelFormat) -> Vec<u8> {
    reduce_axis(src, res, pf, true)
}

/// Halves v only: (u, v) → (u, v−1).
pub fn reduce_v(src: &[u8], res: Res, pf: PixelFormat) -> Vec<u8> {
    reduce_axis(src, res, pf, false)
}

/// `halve` of texel pairs along one axis (PtexUtils::reduceu / reducev).
fn reduce_axis(src: &[u8], res: Res, pf: PixelFormat, along_u: bool) -> Vec<u8> {
    fn go<T: Value>(src: &[u8], res: Res, n: usize, along_u: bool) -> Vec<u8> {
        let (w, h) = (res.u(), res.v());
        let (ow, oh) = if along_u { (w / 2, h) } else { (w, h / 2) };
        let (dx, dy) = if along_u { (1, 0) } else { (0, 1) };
        let at = |x: usize, y: usize, c: usize| T::get(&src[((y * w + x) * n + c) * T::SIZE..]);
        let mut out = vec![0u8; ow * oh * n * T::SIZE];
        for y in 0..oh {
            for x in 0..ow {
                let (sx, sy) = (x * (1 + dx), y * (1 + dy));
                for c in 0..n {
                    T::halve(at(sx, sy, c), at(sx + dx, sy + dy, c))
                        .put(&mut out[((y * ow + x) * n + c) * T::SIZE..]);
                }
            }
        }
        out
    }
    dispatch!(pf.data_type, go(src, res, pf.nchannels, along_u))
}

/// Triangle reduction of a square n×n image to n/2: three upright children plus the inverted
/// middle child stored at the flipped position.
pub fn reduce_tri(src: &[u8], res: Res, pf: PixelFormat) -> Vec<u8> {
    fn go<T: Value>(src: &[u8], res: Res, nc: usize) -> Vec<u8> {
        let n = res.u();
        let on = n / 2;
        let at = |x: usize, y: usize, c: usize| T::get(&src[((y * n + x) * nc + c) * T::SIZE..]);
        let mut out = vec![0u8; on * on * nc * T::SIZE];
        for y in 0..on {
            for x in 0..on {
                for c in 0..nc {
                    let (sx, sy) = (2 * x, 2 * y);
                    let r = T::quarter(
                        at(sx, sy, c),
                        at(sx + 1, sy, c),
                        at(sx, sy + 1, c),
                        at(n - 1 - sy, n - 1 - sx, c),
                    );
                    r.put(&mut out[((y * on + x) * nc + c) * T::SIZE..]);
                }
            }
        }
        out
    }
    dispatch!(pf.data_type, go(src, res, pf.nchannels))
}

// ---------------------------------------------------------------------------------------------
// Alpha (§13) and the face average (§6)

/// Multiplies the colour channels by alpha in place (PtexUtils::multalpha).
pub fn mult_alpha(data: &mut [u8], pf: PixelFormat) {
    fn go<T: Value>(
        data: &mut [u8],
        n: usize,
        a: usize,
        chans: std::ops::Range<usize>,
        scale: f32,
    ) {
        for px in data.chunks_exact_mut(n * T::SIZE) {
            let aval = scale * T::get(&px[a * T::SIZE..]).to_f32();
            for c in chans.clone() {
                let o = c * T::SIZE;
                T::from_f32(T::get(&px[o..]).to_f32() * aval).put(&mut px[o..]);
            }
        }
    }
    if let Some((a, chans)) = pf.alpha_channels() {
        let scale = 1.0 / pf.data_type.one();
        dispatch!(pf.data_type, go(data, pf.nchannels, a, chans, scale))
    }
}

/// Divides the colour channels by alpha in place, skipping alpha == 0 (PtexUtils::divalpha).
pub fn div_alpha(data: &mut [u8], pf: PixelFormat) {
    fn go<T: Value>(data: &mut [u8], n: usize, a: usize, chans: std::ops::Range<usize>, one: f32) {
        for px in data.chunks_exact_mut(n * T::SIZE) {
            let alpha = T::get(&px[a * T::SIZE..]).to_f32();
            if alpha == 0.0 {
                continue;
            }
            let aval = one / alpha;
            for c in chans.clone() {
                let o = c * T::SIZE;
                T::from_f32(T::get(&px[o..]).to_f32() * aval).put(&mut px[o..]);
            }
        }
    }
    if let Some((a, chans)) = pf.alpha_channels() {
        let one = pf.data_type.one();
        dispatch!(pf.data_type, go(data, pf.nchannels, a, chans, one))
    }
}

/// Channel average of a texel buffer: f32 sums in texel order, times f32(1/ntexels), converted
/// with `T(x)` (PtexUtils::average). No alpha handling: callers premultiply / divide.
pub fn average(data: &[u8], pf: PixelFormat) -> Vec<u8> {
    let n = pf.nchannels;
    let ds = pf.data_type.size();
    let ntexels = data.len() / pf.pixel_size().max(1);
    let mut sums = vec![0f32; n];
    for px in data.chunks_exact(pf.pixel_size()) {
        for (c, s) in sums.iter_mut().enumerate() {
            *s += value_to_f32(pf.data_type, &px[c * ds..]);
        }
    }
    let scale = 1.0f32 / ntexels.max(1) as f32;
    let mut out = vec![0u8; pf.pixel_size()];
    for (c, s) in sums.iter().enumerate() {
        f32_to_value(pf.data_type, s * scale, &mut out[c * ds..]);
    }
    out
}
