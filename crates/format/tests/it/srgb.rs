//! The sRGB encoder against the f64 reference: its thresholds, every f32 in [0, 1] (release
//! builds), a dense sample, and the byte round trip.

use format::srgb::{decode, encode, encode_reference, oetf, tables};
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
