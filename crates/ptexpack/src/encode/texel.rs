//! Texel codecs of the encode stage: one texel (RGBA f32) into the bytes of each
//! [`TexelFormat`] and back, the run store of a whole level, and what a format holds for a
//! value (its clamp and rounding, which the boundary agreement builds on).

use ptex::utils::f32_to_half;

use super::signal::Px;
use crate::plan::TexelFormat;

/// Stores one texel; `alpha_one` forces A = 1 (coverage in alpha, exact).
#[inline]
pub(super) fn store(fmt: TexelFormat, px: Px, alpha_one: bool, out: &mut [u8]) {
    let mut p = px;
    if alpha_one {
        p[3] = 1.0;
    }
    match fmt {
        TexelFormat::Rgba8Unorm => {
            for c in 0..4 {
                out[c] = (p[c].clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
            }
        }
        TexelFormat::Rgba8Srgb => {
            let t = format::srgb::tables();
            for c in 0..3 {
                out[c] = t.encode(p[c]);
            }
            out[3] = (p[3].clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
        }
        TexelFormat::R8Unorm => out[0] = (p[0].clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
        TexelFormat::Rgba16Float => {
            for c in 0..4 {
                // Finite in, finite out: clamp to the largest half.
                let v = if p[c].is_finite() {
                    p[c].clamp(-65504.0, 65504.0)
                } else {
                    0.0
                };
                out[2 * c..2 * c + 2].copy_from_slice(&f32_to_half(v).to_le_bytes());
            }
        }
        TexelFormat::Rgba32Float => {
            for c in 0..4 {
                let v = if p[c].is_finite() { p[c] } else { 0.0 };
                out[4 * c..4 * c + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        // Grey: R is the value (the decoder replicates one colour channel to R, G, B), G the
        // alpha role.
        TexelFormat::Rg8Unorm => {
            out[0] = unorm8(p[0]);
            out[1] = unorm8(p[3]);
        }
        TexelFormat::Rg16Float => {
            for (k, c) in [0, 3].into_iter().enumerate() {
                let v = if p[c].is_finite() {
                    p[c].clamp(-65504.0, 65504.0)
                } else {
                    0.0
                };
                out[2 * k..2 * k + 2].copy_from_slice(&f32_to_half(v).to_le_bytes());
            }
        }
        TexelFormat::Rg32Float => {
            for (k, c) in [0, 3].into_iter().enumerate() {
                let v = if p[c].is_finite() { p[c] } else { 0.0 };
                out[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        TexelFormat::Rgba16Unorm => {
            for c in 0..4 {
                let v = (p[c].clamp(0.0, 1.0) * 65535.0 + 0.5) as u16;
                out[2 * c..2 * c + 2].copy_from_slice(&v.to_le_bytes());
            }
        }
        f => no_texels(f),
    }
}

/// The block formats hold 4×4 blocks, not texels: the encoder's arrays are in the texel
/// format the plan chose, and only the compression stage (`bc`) makes blocks.
#[cold]
fn no_texels(f: TexelFormat) -> ! {
    unreachable!("{f} holds blocks, not texels: the encoder stores only texel formats")
}

/// `(x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8` (the unorm store) in operations that vectorise
/// (the saturating float cast does not); equal for every f32, NaN included (checked
/// exhaustively). max/min give the clamp's values and take NaN to 0 as the cast did; then
/// y ∈ [0.5, 255.5], y + 2^23 holds y rounded to nearest in its low mantissa bits, and one
/// is taken off where that rounded up: the truncation.
#[inline]
#[allow(clippy::manual_clamp)] // clamp keeps NaN; max/min take it to 0, as the cast did
pub(super) fn unorm8(x: f32) -> u8 {
    const MAGIC: f32 = 8_388_608.0; // 2^23
    let y = x.max(0.0).min(1.0) * 255.0 + 0.5;
    let s = y + MAGIC;
    let n = s.to_bits() as i32 - MAGIC.to_bits() as i32;
    (n - i32::from(s - MAGIC > y)) as u8
}

/// Reads one stored texel back as f32 (R8: in R, others 0, A 1).
pub fn load(fmt: TexelFormat, b: &[u8]) -> Px {
    match fmt {
        TexelFormat::Rgba8Unorm => [0, 1, 2, 3].map(|c| b[c] as f32 / 255.0),
        TexelFormat::Rgba8Srgb => {
            let d = &format::srgb::tables().decode;
            [
                d[b[0] as usize],
                d[b[1] as usize],
                d[b[2] as usize],
                b[3] as f32 / 255.0,
            ]
        }
        TexelFormat::R8Unorm => [b[0] as f32 / 255.0, 0.0, 0.0, 1.0],
        TexelFormat::Rgba16Float => [0, 1, 2, 3]
            .map(|c| ptex::utils::half_to_f32(u16::from_le_bytes([b[2 * c], b[2 * c + 1]]))),
        TexelFormat::Rgba32Float => [0, 1, 2, 3]
            .map(|c| f32::from_le_bytes([b[4 * c], b[4 * c + 1], b[4 * c + 2], b[4 * c + 3]])),
        TexelFormat::Rg8Unorm => {
            let (v, a) = (b[0] as f32 / 255.0, b[1] as f32 / 255.0);
            [v, v, v, a]
        }
        TexelFormat::Rg16Float => {
            let h =
                |k: usize| ptex::utils::half_to_f32(u16::from_le_bytes([b[2 * k], b[2 * k + 1]]));
            let (v, a) = (h(0), h(1));
            [v, v, v, a]
        }
        TexelFormat::Rg32Float => {
            let f =
                |k: usize| f32::from_le_bytes([b[4 * k], b[4 * k + 1], b[4 * k + 2], b[4 * k + 3]]);
            let (v, a) = (f(0), f(1));
            [v, v, v, a]
        }
        TexelFormat::Rgba16Unorm => {
            [0, 1, 2, 3].map(|c| u16::from_le_bytes([b[2 * c], b[2 * c + 1]]) as f32 / 65535.0)
        }
        f => no_texels(f),
    }
}

/// What the format holds for `p`, read back: [`store`]'s clamp and rounding. The agreed
/// boundary knots are made of these values, so that the finer side of a mixed-resolution edge
/// interpolates exactly what the coarser side stores. Interpolating the unrounded knots let
/// the knots' own rounding (up to half a step at each end) add to the rounding of the finer
/// sample, up to a whole step apart; with stored knots only the finer sample's own rounding
/// (at most half a step) is left. Clamping first matters too: a unorm store clamps, and
/// clamping after a lerp breaks linearity.
pub(super) fn stored(fmt: TexelFormat, p: Px) -> Px {
    let mut b = [0u8; 16];
    let n = fmt.bytes();
    store(fmt, p, false, &mut b[..n]);
    let q = load(fmt, &b[..n]);
    match fmt {
        // One channel stored; the others are not the format's to round.
        TexelFormat::R8Unorm => [q[0], p[1], p[2], p[3]],
        _ => q,
    }
}

/// Clamps to [0, 1]: for an integer source, whose every value lies there, a reconstruction
/// outside it is wrong by at least the clamp's change, so the clamp only brings it nearer.
/// Needed where a float format would store it as it is: the ghosts beyond a mesh border and
/// the diagonal ones are linear extrapolations, which at a hard 0/1 step reach −1 and 2 (and
/// the kernels and box filters carry that into the samples) while every tap is in range
/// elsewhere.
pub(super) fn clamp_unit(px: &mut [Px]) {
    for x in px.as_flattened_mut() {
        *x = x.clamp(0.0, 1.0);
    }
}

/// Stores a run of texels, compiled for each instruction set (the unorm store is the same
/// integer and float operations on each).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512bw", "x86_64+avx2"))]
pub(super) fn store_all(fmt: TexelFormat, src: &[Px], alpha_one: bool, out: &mut [u8]) {
    // The format test is hoisted out of the texel loop: this is the converter's hottest store.
    match fmt {
        TexelFormat::Rgba8Unorm => {
            // Over the flat channels, so that it vectorises.
            for (o, &x) in out.iter_mut().zip(src.as_flattened()) {
                *o = unorm8(x);
            }
            if alpha_one {
                for o in out.chunks_exact_mut(4) {
                    o[3] = 255;
                }
            }
        }
        TexelFormat::Rgba8Srgb => {
            // The tables fetched once for the whole run of texels.
            let t = format::srgb::tables();
            for (p, o) in src.iter().zip(out.chunks_exact_mut(4)) {
                o[0] = t.encode(p[0]);
                o[1] = t.encode(p[1]);
                o[2] = t.encode(p[2]);
                o[3] = if alpha_one { 255 } else { unorm8(p[3]) };
            }
        }
        _ => {
            let b = fmt.bytes();
            for (p, o) in src.iter().zip(out.chunks_exact_mut(b)) {
                store(fmt, *p, alpha_one, o);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The multiversioned run store writes what the per-texel store writes, for every format,
    /// with and without forcing alpha to one.
    #[test]
    fn store_all_is_store_texel_by_texel() {
        let src: Vec<Px> = (0..37)
            .map(|k| {
                let x = k as f32 / 36.0;
                [x, 1.0 - x, (x * 3.0).fract(), 0.25 + 0.5 * x]
            })
            .chain([[-0.5, 2.0, f32::NAN, 1.5]])
            .collect();
        for fmt in [
            TexelFormat::Rgba8Unorm,
            TexelFormat::Rgba8Srgb,
            TexelFormat::Rgba16Float,
            TexelFormat::Rgba32Float,
            TexelFormat::Rgba16Unorm,
            TexelFormat::R8Unorm,
            TexelFormat::Rg8Unorm,
            TexelFormat::Rg16Float,
            TexelFormat::Rg32Float,
        ] {
            for alpha_one in [false, true] {
                let b = fmt.bytes();
                let mut run = vec![0u8; src.len() * b];
                store_all(fmt, &src, alpha_one, &mut run);
                let mut one = vec![0u8; src.len() * b];
                for (p, o) in src.iter().zip(one.chunks_exact_mut(b)) {
                    store(fmt, *p, alpha_one, o);
                }
                assert_eq!(run, one, "{fmt:?} alpha_one {alpha_one}");
            }
        }
    }
}
