//! The sRGB transfer functions (IEC 61966-2-1) for 8-bit colour declared sRGB-encoded
//! (`--color-space srgb`): an exact 256-entry decode table (EOTF, byte → linear f32) and an
//! encoder that gives exactly `round(OETF(x) · 255)` for every f32 x in [0, 1] (the OETF in
//! f64 is the reference). Everything between decode and encode stays linear float.

use std::sync::OnceLock;

/// Buckets of the encoder's start table over [0, 1]. The OETF's steepest slope is its linear
/// segment's, 12.92 · 255 ≈ 3295 codes per unit < 4096, so no bucket holds two decision
/// thresholds and one comparison after the lookup makes the code exact.
const BUCKETS: usize = 4096;

/// sRGB EOTF: encoded value in [0, 1] → linear light.
pub fn eotf(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB OETF: linear light in [0, 1] → encoded value.
pub fn oetf(x: f64) -> f64 {
    if x <= 0.0031308 {
        x * 12.92
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The reference encoder: `round(OETF(x) · 255)` in f64 (x clamped to [0, 1], NaN → 0).
pub fn encode_reference(x: f32) -> u8 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    (oetf(x as f64) * 255.0).round() as u8
}

/// The precomputed tables (made once, on first use).
pub struct Tables {
    /// Byte → linear value (the EOTF, rounded once to f32).
    pub decode: [f32; 256],
    /// `thresholds[k]`, k in 1..=255: the smallest f32 whose reference code is ≥ k;
    /// `thresholds[256]` = +∞ so that code 255 never steps on.
    pub thresholds: [f32; 257],
    /// Reference code at the start of each bucket (b / 4096), bucket 4096 holding x = 1.
    start: Vec<u8>,
}

impl Tables {
    fn new() -> Self {
        let decode = std::array::from_fn(|i| eotf(i as f64 / 255.0) as f32);
        let mut thresholds = [0f32; 257];
        thresholds[256] = f32::INFINITY;
        // Non-negative f32s order as their bit patterns: binary search over the patterns.
        let one = 1f32.to_bits();
        for (k, t) in thresholds.iter_mut().enumerate().take(256).skip(1) {
            let (mut lo, mut hi) = (0u32, one);
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if (encode_reference(f32::from_bits(mid)) as usize) < k {
                    lo = mid + 1;
                } else {
                    hi = mid;
                }
            }
            *t = f32::from_bits(lo);
        }
        let start = (0..=BUCKETS)
            .map(|b| encode_reference(b as f32 / BUCKETS as f32))
            .collect();
        Self {
            decode,
            thresholds,
            start,
        }
    }

    /// Linear x → sRGB byte, exactly [`encode_reference`]: the code at the bucket's start, one
    /// more where x has reached the next threshold.
    #[inline]
    #[allow(clippy::manual_clamp)] // clamp keeps NaN; max/min take it to 0, as the reference
    pub fn encode(&self, x: f32) -> u8 {
        let x = x.max(0.0).min(1.0);
        // Exact: the product by a power of two is exact and the cast truncates, i.e. floors.
        let lo = self.start[(x * BUCKETS as f32) as usize];
        lo + u8::from(x >= self.thresholds[lo as usize + 1])
    }
}

/// The shared tables.
pub fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(Tables::new)
}

/// sRGB byte → linear f32 (exact EOTF, rounded once).
#[inline]
pub fn decode(b: u8) -> f32 {
    tables().decode[b as usize]
}

/// Linear f32 → sRGB byte, `round(OETF(x) · 255)` exactly.
#[inline]
pub fn encode(x: f32) -> u8 {
    tables().encode(x)
}
