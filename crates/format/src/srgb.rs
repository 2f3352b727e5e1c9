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

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// Every threshold against the reference: its own code is ≥ k, its predecessor's < k, and
    /// neither sits so near a rounding boundary that f64 could have decided it wrongly.
    #[test]
    fn thresholds_match_the_reference() {
        let t = tables();
        for k in 1..=255usize {
            let x = t.thresholds[k];
            let prev = f32::from_bits(x.to_bits() - 1);
            assert!(encode_reference(x) as usize >= k, "k {k}");
            assert!((encode_reference(prev) as usize) < k, "k {k}");
            for y in [x, prev] {
                let d = (oetf(y as f64) * 255.0 - (k as f64 - 0.5)).abs();
                assert!(d > 1e-9, "k {k}: {y} is {d} from the rounding boundary");
            }
        }
    }

    /// Exhaustive in release builds: every f32 bit pattern in [0, 1] (1 065 353 217 values),
    /// each checked to encode to the k whose threshold interval holds it. With the thresholds
    /// verified above and the reference monotone, that is `encode == encode_reference` for all
    /// of them. Debug builds check every 61st pattern (the same walk, thinned, for speed).
    #[test]
    fn encoder_is_exact_for_every_f32_in_the_unit_interval() {
        let t = tables();
        let stride = if cfg!(debug_assertions) { 61 } else { 1 };
        let one = 1f32.to_bits();
        let checked: u64 = (0..=255usize)
            .into_par_iter()
            .map(|k| {
                let a = t.thresholds[k].to_bits();
                let b = if k == 255 {
                    one + 1
                } else {
                    t.thresholds[k + 1].to_bits()
                };
                // Counted, not asserted per value, so that the loop stays tight; the first
                // wrong value is found again for the message.
                let wrong = (a..b)
                    .step_by(stride)
                    .filter(|&bits| t.encode(f32::from_bits(bits)) as usize != k)
                    .count();
                if wrong > 0 {
                    let bits = (a..b)
                        .find(|&bits| t.encode(f32::from_bits(bits)) as usize != k)
                        .unwrap_or(a);
                    panic!("{wrong} values wrong for code {k}, e.g. {bits:#x}");
                }
                (a..b).step_by(stride).len() as u64
            })
            .sum();
        if stride == 1 {
            assert_eq!(checked, one as u64 + 1);
        }
    }

    /// The direct comparison with the f64 reference on a dense sample (every 4096th pattern)
    /// and around every threshold, plus the values outside [0, 1] and NaN.
    #[test]
    fn encoder_matches_the_reference_directly() {
        let t = tables();
        let one = 1f32.to_bits();
        (0..=one / 4096).into_par_iter().for_each(|i| {
            let x = f32::from_bits(i * 4096);
            assert_eq!(t.encode(x), encode_reference(x), "{x:e}");
        });
        for k in 1..=255 {
            let b = t.thresholds[k].to_bits();
            for bits in b - 8..b + 8 {
                let x = f32::from_bits(bits);
                assert_eq!(t.encode(x), encode_reference(x), "{x:e}");
            }
        }
        for x in [-1.0, -0.0, 1.5, f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
            assert_eq!(t.encode(x), encode_reference(x), "{x}");
        }
        assert_eq!(t.encode(f32::NAN), 0);
    }

    /// Every byte survives decode then encode, and decode is monotone.
    #[test]
    fn bytes_round_trip() {
        for b in 0..=255u8 {
            assert_eq!(encode(decode(b)), b);
        }
        assert_eq!(decode(0), 0.0);
        assert_eq!(decode(255), 1.0);
        assert!(tables().decode.windows(2).all(|w| w[0] < w[1]));
    }
}
