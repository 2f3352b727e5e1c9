//! Per-texel index edits of BC1 / BC4 / BC5 / BC7 blocks: where a texel's index bits sit in a
//! block, and the values that texel can take by changing them alone. Endpoints, partition and
//! mode stay as they are, so an edit changes that texel and no other; the boundary agreement
//! uses it to move a shared sample onto the palette entry nearest its partners'.
//!
//! Layouts (little-endian bit stream of the block): BC1 colours in bits 0-31, 2-bit indices
//! from bit 32; BC4 endpoints in bits 0-15, 3-bit indices from bit 16 (BC5: two BC4 halves, R
//! then G); BC7 per mode (the lowest set bit) header, endpoints, p-bits, then 16 primary
//! indices and, in modes 4 and 5, 16 secondary ones. A BC7 anchor ("fix-up") index is stored
//! with one bit less (its MSB is implicitly 0), so an anchor texel is offered only the half of
//! its palette with MSB 0 (swapping the subset's endpoints would reach the rest, at the price
//! of rewriting all of the subset's indices).

use crate::plan::TexelFormat;

/// One index field of a texel: first bit in the block and width.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    pub at: u32,
    pub bits: u32,
}

/// The anchor texel of subset 1 of each 2-subset BC7 partition (subset 0's is texel 0), from
/// the fix-up flags of bcdec's partition tables (the BC7 specification's).
const ANCHOR2: [u8; 64] = [
    15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 2, 8, 2, 2, 8, 8, 15, 2, 8,
    2, 2, 8, 8, 2, 2, 15, 15, 6, 8, 2, 8, 15, 15, 2, 8, 2, 2, 2, 15, 15, 6, 6, 2, 6, 8, 15, 15, 2,
    2, 15, 15, 15, 15, 15, 2, 2, 15,
];

/// The two further anchors of each 3-subset BC7 partition (as [`ANCHOR2`]).
const ANCHOR3: [(u8, u8); 64] = [
    (3, 15),
    (3, 8),
    (8, 15),
    (3, 15),
    (8, 15),
    (3, 15),
    (3, 15),
    (8, 15),
    (8, 15),
    (8, 15),
    (6, 15),
    (6, 15),
    (6, 15),
    (5, 15),
    (3, 15),
    (3, 8),
    (3, 15),
    (3, 8),
    (8, 15),
    (3, 15),
    (3, 15),
    (3, 8),
    (6, 15),
    (8, 10),
    (3, 5),
    (8, 15),
    (6, 8),
    (6, 10),
    (8, 15),
    (5, 15),
    (10, 15),
    (8, 15),
    (8, 15),
    (3, 15),
    (3, 15),
    (5, 10),
    (6, 10),
    (8, 10),
    (8, 9),
    (10, 15),
    (6, 15),
    (3, 15),
    (8, 15),
    (5, 15),
    (3, 15),
    (6, 15),
    (6, 15),
    (8, 15),
    (3, 15),
    (3, 15),
    (5, 15),
    (5, 15),
    (5, 15),
    (8, 15),
    (5, 15),
    (10, 15),
    (5, 15),
    (10, 15),
    (8, 15),
    (13, 15),
    (3, 15),
    (12, 15),
    (3, 15),
    (3, 8),
];

fn bits_of(block: &[u8]) -> u128 {
    let mut b = [0u8; 16];
    let n = block.len().min(16);
    b[..n].copy_from_slice(&block[..n]);
    u128::from_le_bytes(b)
}

/// The value of field `f` in `block`.
pub fn get(block: &[u8], f: Field) -> u32 {
    ((bits_of(block) >> f.at) & ((1u128 << f.bits) - 1)) as u32
}

/// Writes `v` (< 2^bits) into field `f` of `block`.
pub fn set(block: &mut [u8], f: Field, v: u32) {
    let mask = ((1u128 << f.bits) - 1) << f.at;
    let x = (bits_of(block) & !mask) | (((v as u128) << f.at) & mask);
    let n = block.len().min(16);
    block[..n].copy_from_slice(&x.to_le_bytes()[..n]);
}

/// BC7: the index fields of texel `t` (primary, then the secondary of modes 4 and 5), or
/// nothing for the reserved mode 8 (a block of zeros, transparent black).
fn bc7_fields(block: &[u8], t: usize) -> Vec<Field> {
    let x = bits_of(block);
    let Some(mode) = (0..8u32).find(|&m| (x >> m) & 1 == 1) else {
        return Vec::new();
    };
    const NS: [u32; 8] = [3, 2, 3, 2, 1, 1, 1, 2];
    const PB: [u32; 8] = [4, 6, 6, 6, 0, 0, 0, 6];
    const CB: [u32; 8] = [4, 6, 5, 7, 5, 7, 7, 5];
    const AB: [u32; 8] = [0, 0, 0, 0, 6, 8, 7, 5];
    const IB: [u32; 8] = [3, 3, 2, 2, 2, 2, 4, 2];
    const IB2: [u32; 8] = [0, 0, 0, 0, 3, 2, 0, 0];
    let m = mode as usize;
    let ns = NS[m];
    let partition = ((x >> (mode + 1)) & ((1u128 << PB[m]) - 1)) as usize;
    let header = mode
        + 1
        + PB[m]
        + if m == 4 {
            3
        } else if m == 5 {
            2
        } else {
            0
        };
    let pbits = match m {
        0 | 3 | 6 | 7 => 2 * ns,
        1 => ns,
        _ => 0,
    };
    let primary = header + 2 * ns * (3 * CB[m] + AB[m]) + pbits;
    let anchors: u16 = match ns {
        1 => 1,
        2 => 1 | 1 << ANCHOR2[partition],
        _ => 1 | 1 << ANCHOR3[partition].0 | 1 << ANCHOR3[partition].1,
    };
    let width = |i: usize| IB[m] - u32::from(anchors >> i & 1 == 1);
    let at = primary + (0..t).map(width).sum::<u32>();
    let mut out = vec![Field { at, bits: width(t) }];
    if IB2[m] > 0 {
        // The secondary set's only anchor is texel 0.
        let start = primary + 16 * IB[m] - ns;
        let at = if t == 0 {
            start
        } else {
            start + IB2[m] - 1 + (t as u32 - 1) * IB2[m]
        };
        out.push(Field {
            at,
            bits: IB2[m] - u32::from(t == 0),
        });
    }
    out
}

/// The index fields of texel `t` (0-15, row-major) of `block` in `format`; empty where the
/// format is not edited here (BC6H) or the block is the reserved BC7 mode.
pub fn fields(format: TexelFormat, block: &[u8], t: usize) -> Vec<Field> {
    let t32 = t as u32;
    match format {
        TexelFormat::Bc1Unorm | TexelFormat::Bc1Srgb => vec![Field {
            at: 32 + 2 * t32,
            bits: 2,
        }],
        TexelFormat::Bc4Unorm => vec![Field {
            at: 16 + 3 * t32,
            bits: 3,
        }],
        TexelFormat::Bc5Unorm => vec![
            Field {
                at: 16 + 3 * t32,
                bits: 3,
            },
            Field {
                at: 64 + 16 + 3 * t32,
                bits: 3,
            },
        ],
        TexelFormat::Bc7Unorm | TexelFormat::Bc7Srgb => bc7_fields(block, t),
        _ => Vec::new(),
    }
}

/// One value texel `t` can take: the field values that give it, and the decoded texel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    pub values: [u32; 2],
    pub texel: [u8; 4],
}

/// Every distinct value texel `t` of `block` can take by its index fields alone, decoded
/// with `decode` (the decoder the measure uses), the block's current value first.
pub fn choices(
    format: TexelFormat,
    block: &[u8],
    t: usize,
    decode: &dyn Fn(&[u8]) -> [[u8; 4]; 16],
) -> Vec<Choice> {
    let f = fields(format, block, t);
    if f.is_empty() {
        return Vec::new();
    }
    let cur = Choice {
        values: [get(block, f[0]), f.get(1).map_or(0, |&g| get(block, g))],
        texel: decode(block)[t],
    };
    let mut out = vec![cur];
    let n1 = f.get(1).map_or(1, |g| 1u32 << g.bits);
    let mut b = block.to_vec();
    for v0 in 0..1u32 << f[0].bits {
        for v1 in 0..n1 {
            set(&mut b, f[0], v0);
            if let Some(&g) = f.get(1) {
                set(&mut b, g, v1);
            }
            let texel = decode(&b)[t];
            if !out.iter().any(|c| c.texel == texel) {
                out.push(Choice {
                    values: [v0, v1],
                    texel,
                });
            }
        }
    }
    out
}

/// [`choices`] of each of `texels` of `block` (each the list [`choices`] gives it: a texel's
/// value does not depend on the other texels' index bits), decoding the block once per
/// combination of index values rather than once per texel and combination.
pub fn choices_of(
    format: TexelFormat,
    block: &[u8],
    texels: &[usize],
    decode: &dyn Fn(&[u8]) -> [[u8; 4]; 16],
) -> Vec<Vec<Choice>> {
    let fs: Vec<Vec<Field>> = texels.iter().map(|&t| fields(format, block, t)).collect();
    if fs.iter().all(|f| f.is_empty()) {
        return vec![Vec::new(); texels.len()];
    }
    // Mode 6 (what the BC7 refit writes): one subset, its palette read from the endpoints,
    // which is what decoding each index gives (refit7's tests).
    let bc7 = matches!(format, TexelFormat::Bc7Unorm | TexelFormat::Bc7Srgb);
    if let Some(pal) = bc7.then(|| super::refit7::mode6_palette(block)).flatten() {
        return fs
            .iter()
            .map(|f| {
                let Some(&f0) = f.first() else {
                    return Vec::new();
                };
                let cur = get(block, f0);
                let mut o = vec![Choice {
                    values: [cur, 0],
                    texel: pal[cur as usize & 15],
                }];
                for v0 in 0..1u32 << f0.bits {
                    let texel = pal[v0 as usize & 15];
                    if !o.iter().any(|c| c.texel == texel) {
                        o.push(Choice {
                            values: [v0, 0],
                            texel,
                        });
                    }
                }
                o
            })
            .collect();
    }
    let now = decode(block);
    let mut out: Vec<Vec<Choice>> = texels
        .iter()
        .zip(&fs)
        .map(|(&t, f)| match f.first() {
            None => Vec::new(),
            Some(&f0) => vec![Choice {
                values: [get(block, f0), f.get(1).map_or(0, |&g| get(block, g))],
                texel: now[t],
            }],
        })
        .collect();
    let range = |f: &[Field], k: usize| f.get(k).map_or(1, |g| 1u32 << g.bits);
    let n0 = fs.iter().map(|f| range(f, 0)).max().unwrap_or(1);
    let n1 = fs.iter().map(|f| range(f, 1)).max().unwrap_or(1);
    let mut b = block.to_vec();
    for v0 in 0..n0 {
        for v1 in 0..n1 {
            let fits = |f: &[Field]| !f.is_empty() && v0 < range(f, 0) && v1 < range(f, 1);
            for f in &fs {
                if fits(f) {
                    set(&mut b, f[0], v0);
                    if let Some(&g) = f.get(1) {
                        set(&mut b, g, v1);
                    }
                }
            }
            if !fs.iter().any(|f| fits(f)) {
                continue;
            }
            let d = decode(&b);
            for ((&t, f), o) in texels.iter().zip(&fs).zip(&mut out) {
                if fits(f) && !o.iter().any(|c| c.texel == d[t]) {
                    o.push(Choice {
                        values: [v0, v1],
                        texel: d[t],
                    });
                }
            }
        }
    }
    out
}

/// Writes choice `c` of texel `t` into `block`.
pub fn apply(format: TexelFormat, block: &mut [u8], t: usize, c: &Choice) {
    let f = fields(format, block, t);
    for (k, &g) in f.iter().enumerate() {
        set(block, g, c.values[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encode::bc::{decode_block, encode_image};
    use crate::settings::BcQuality;

    /// A small deterministic noise (no RNG crate): splitmix64.
    fn noise(seed: &mut u64) -> u64 {
        *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn bc7_mode(block: &[u8]) -> u32 {
        block[0].trailing_zeros()
    }

    /// Random BC7 blocks of every mode (random bits after the mode prefix are valid blocks of
    /// that mode: every field value is legal).
    fn bc7_blocks() -> Vec<[u8; 16]> {
        let mut seed = 7u64;
        let mut out = Vec::new();
        for mode in 0..8u32 {
            for _ in 0..40 {
                let x = (noise(&mut seed) as u128) << 64 | noise(&mut seed) as u128;
                let x = (x << (mode + 1)) | (1u128 << mode);
                out.push(x.to_le_bytes());
            }
        }
        out
    }

    /// Every index edit changes the edited texel and no other, to the value `choices` said,
    /// and every offered value is reachable; checked with bcdec_rs on every BC7 mode, BC5,
    /// BC4 and BC1.
    fn check_block(format: TexelFormat, block: &[u8]) {
        let dec = |b: &[u8]| decode_block(format, b);
        let before = dec(block);
        for t in 0..16 {
            let cs = choices(format, block, t, &dec);
            assert!(!cs.is_empty());
            assert_eq!(cs[0].texel, before[t], "current value first");
            for c in &cs {
                let mut b = block.to_vec();
                apply(format, &mut b, t, c);
                let after = dec(&b);
                for i in 0..16 {
                    if i == t {
                        assert_eq!(after[i], c.texel, "{format:?} texel {t}");
                    } else {
                        assert_eq!(after[i], before[i], "{format:?} edit of {t} moved {i}");
                    }
                }
            }
        }
    }

    #[test]
    fn bc7_edits_of_every_mode_change_only_their_texel() {
        let mut modes = [0usize; 8];
        for b in bc7_blocks() {
            modes[bc7_mode(&b) as usize] += 1;
            check_block(TexelFormat::Bc7Unorm, &b);
        }
        assert!(modes.iter().all(|&n| n == 40), "{modes:?}");
    }

    /// `choices_of` gives each texel the list `choices` gives it, on every BC7 mode (mode 6
    /// by its palette, the others by one decode per combination), BC5, BC4 and BC1.
    #[test]
    fn choices_of_a_block_are_each_texels_choices() {
        let mut blocks: Vec<(TexelFormat, Vec<u8>)> = bc7_blocks()
            .into_iter()
            .map(|b| (TexelFormat::Bc7Unorm, b.to_vec()))
            .collect();
        let mut seed = 11u64;
        for f in [
            TexelFormat::Bc5Unorm,
            TexelFormat::Bc4Unorm,
            TexelFormat::Bc1Unorm,
        ] {
            for _ in 0..20 {
                let n = f.bytes();
                let b: Vec<u8> = (0..n).map(|_| noise(&mut seed) as u8).collect();
                blocks.push((f, b));
            }
        }
        for (f, b) in &blocks {
            let dec = |x: &[u8]| decode_block(*f, x);
            let texels: Vec<usize> = vec![0, 1, 5, 6, 15];
            let all = choices_of(*f, b, &texels, &dec);
            for (&t, got) in texels.iter().zip(&all) {
                assert_eq!(got, &choices(*f, b, t, &dec), "{f:?} texel {t}");
            }
        }
    }

    #[test]
    fn bc7_field_widths_fill_the_block() {
        // The last texel's last field ends at bit 128 in every mode: the layout adds up.
        for b in bc7_blocks() {
            let f = fields(TexelFormat::Bc7Unorm, &b, 15);
            let last = f.last().expect("a field");
            assert_eq!(last.at + last.bits, 128, "mode {}", bc7_mode(&b));
            let widths: u32 = (0..16)
                .map(|t| fields(TexelFormat::Bc7Unorm, &b, t)[0].bits)
                .sum();
            let ns = [3, 2, 3, 2, 1, 1, 1, 2][bc7_mode(&b) as usize];
            let ib = [3, 3, 2, 2, 2, 2, 4, 2][bc7_mode(&b) as usize];
            assert_eq!(widths, 16 * ib - ns, "one bit less per anchor");
        }
    }

    #[test]
    fn encoder_output_edits_change_only_their_texel() {
        // Blocks as the encoder writes them, from a noisy RGBA image (several modes) and an RG one.
        let mut seed = 3u64;
        let (w, h) = (32usize, 16usize);
        let img: Vec<u8> = (0..w * h * 4)
            .map(|i| {
                let (x, y) = ((i / 4) % w, (i / 4) / w);
                let n = (noise(&mut seed) % 64) as i32;
                ((x * 7 + y * 3) as i32 * if i % 4 == 3 { 0 } else { 1 } + n + 96).clamp(0, 255)
                    as u8
            })
            .collect();
        for format in [
            TexelFormat::Bc7Unorm,
            TexelFormat::Bc5Unorm,
            TexelFormat::Bc1Unorm,
        ] {
            let enc = encode_image(format, BcQuality::Fast, true, &img, w, h);
            let bb = format.bytes();
            for blk in enc.chunks_exact(bb) {
                check_block(format, blk);
            }
        }
        let r: Vec<u8> = img.chunks_exact(4).map(|t| t[0]).collect();
        let enc = encode_image(TexelFormat::Bc4Unorm, BcQuality::Fast, false, &r, w, h);
        for blk in enc.chunks_exact(8) {
            check_block(TexelFormat::Bc4Unorm, blk);
        }
    }

    #[test]
    fn bc5_offers_every_pair_of_channel_levels() {
        // e0 > e1 in both halves: eight distinct levels per channel, so 64 distinct (R, G)
        // values per texel.
        let mut b = [0u8; 16];
        b[0] = 255;
        b[1] = 0;
        b[8] = 200;
        b[9] = 10;
        let cs = choices(TexelFormat::Bc5Unorm, &b, 5, &|x| {
            decode_block(TexelFormat::Bc5Unorm, x)
        });
        assert_eq!(cs.len(), 64);
    }
}
