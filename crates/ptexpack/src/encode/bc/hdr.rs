//! BC6H for HDR colour (`--compress bc6h|auto` on 16-bit and float sources): the padded
//! working image in half floats and the encoder call. BC6H holds
//! RGB only, so a plan that compresses to it keeps coverage in the one-arrays (BC4), and the
//! colour arrays' A (the source has no alpha: 1) is dropped. intel_tex_2's kernel writes the
//! unsigned variant (`BC6H_UFLOAT`): negative values are stored as 0 and values above the
//! largest half as 65504, as the uncompressed half-float arrays already clamp them.

use ptex::utils::{f32_to_half, half_to_f32};

use super::resample_padded;
use crate::encode::TextureArray;
use crate::plan::TexelFormat;
use crate::settings::BcQuality;

/// Bytes of one working texel: RGBA half floats, what the kernel reads.
const TEXEL: usize = 8;

/// One RGBA channel of texel `i` of a half- or single-float level, as f32.
fn channel(fmt: TexelFormat, src: &[u8], i: usize, c: usize) -> f32 {
    match fmt {
        TexelFormat::Rgba32Float => {
            let o = 16 * i + 4 * c;
            f32::from_le_bytes([src[o], src[o + 1], src[o + 2], src[o + 3]])
        }
        _ => {
            let o = 8 * i + 2 * c;
            half_to_f32(u16::from_le_bytes([src[o], src[o + 1]]))
        }
    }
}

/// The unsigned half BC6H stores for `v` (NaN and negatives as 0).
fn ufloat(v: f32) -> u16 {
    f32_to_half(if v > 0.0 { v.min(65504.0) } else { 0.0 })
}

/// One layer of level `l` of `a` (RGBA16F or RGBA32F; its bytes `src`) at the padded size
/// `p`, resampled like the 8-bit working images ([`resample_padded`]) and padded to whole
/// blocks, as RGBA half floats with A = 1.
pub(super) fn working_image(
    a: &TextureArray,
    l: usize,
    src: &[u8],
    p: (u32, u32),
) -> (Vec<u8>, usize, usize) {
    let fmt = a.format;
    let one = f32_to_half(1.0).to_le_bytes();
    resample_padded(
        a,
        l,
        src,
        p,
        (3, TEXEL),
        |src, i, c| channel(fmt, src, i, c),
        |t, c, v| {
            t[2 * c..2 * c + 2].copy_from_slice(&ufloat(v).to_le_bytes());
            if c == 2 {
                t[6..8].copy_from_slice(&one);
            }
        },
    )
}

fn settings(q: BcQuality) -> intel_tex_2::bc6h::EncodeSettings {
    use intel_tex_2::bc6h::*;
    match q {
        BcQuality::UltraFast | BcQuality::VeryFast => very_fast_settings(),
        BcQuality::Fast => fast_settings(),
        BcQuality::Basic => basic_settings(),
        BcQuality::Slow => slow_settings(),
    }
}

/// Encodes a [`working_image`] of whole blocks (RGBA half floats, `w` × `h` multiples of 4).
pub fn encode(q: BcQuality, data: &[u8], w: usize, h: usize) -> Vec<u8> {
    intel_tex_2::bc6h::compress_blocks(
        &settings(q),
        &intel_tex_2::RgbaSurface {
            data,
            width: w as u32,
            height: h as u32,
            stride: (TEXEL * w) as u32,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encode::ArrayKind;

    /// One BC6H (unsigned) block decoded to RGB f32, row-major (bcdec_rs, not written here).
    fn decode_block(block: &[u8]) -> [[f32; 3]; 16] {
        let mut d = [0f32; 48];
        bcdec_rs::bc6h_float(block, &mut d, 12, false);
        std::array::from_fn(|i| [d[3 * i], d[3 * i + 1], d[3 * i + 2]])
    }

    /// A smooth HDR gradient (4 to 40, beyond 8-bit's and unorm's range) survives BC6H within
    /// its usual error (a few per cent of the value: it interpolates half-float bit patterns,
    /// not values), and the padding texels replicate the edge.
    #[test]
    fn hdr_gradients_round_trip_within_bc6h_error() {
        let (w, h) = (9usize, 9usize);
        let mut a = TextureArray::new(
            "t".into(),
            ArrayKind::Corner,
            Some(0),
            TexelFormat::Rgba16Float,
            w,
            h,
            1,
            1,
        );
        let f = |x: usize, y: usize, c: usize| 4.0 + 36.0 * (x + 2 * y + c) as f32 / 27.0;
        for y in 0..h {
            for x in 0..w {
                for c in 0..4 {
                    let v = if c == 3 { 1.0 } else { f(x, y, c) };
                    let o = 8 * (y * w + x) + 2 * c;
                    a.levels[0][o..o + 2].copy_from_slice(&f32_to_half(v).to_le_bytes());
                }
            }
        }
        let (img, bw, bh) = working_image(&a, 0, &a.levels[0], (12, 12));
        assert_eq!((bw, bh), (12, 12));
        let blocks = encode(BcQuality::Fast, &img, bw, bh);
        assert_eq!(blocks.len(), 9 * 16);
        let mut worst = 0f32;
        for by in 0..3 {
            for bx in 0..3 {
                let d = decode_block(&blocks[(by * 3 + bx) * 16..][..16]);
                for (i, t) in d.iter().enumerate() {
                    let (x, y) = (4 * bx + i % 4, 4 * by + i / 4);
                    // The used 9 x 9 texels map onto the padded 12 x 12 by the runtimes' s.
                    let s = |j: usize| {
                        (((j as f64 + 0.5) / 12.0 * 12.0 / 9.0) * 9.0 - 0.5).clamp(0.0, 8.0)
                    };
                    let (sx, sy) = (s(x), s(y));
                    for (c, v) in t.iter().enumerate() {
                        let want = 4.0 + 36.0 * (sx + 2.0 * sy + c as f64) as f32 / 27.0;
                        worst = worst.max((v - want).abs() / want.max(1.0));
                    }
                }
            }
        }
        // Measured 0.056: a block spanning 4 to 14 has palette steps of about 7% of the value.
        assert!(worst < 0.08, "relative error {worst}");
    }

    #[test]
    fn negative_and_huge_values_store_as_the_unsigned_range() {
        assert_eq!(ufloat(-3.0), 0);
        assert_eq!(ufloat(f32::NAN), 0);
        assert_eq!(half_to_f32(ufloat(1e9)), 65504.0);
        assert_eq!(half_to_f32(ufloat(2.5)), 2.5);
    }
}
