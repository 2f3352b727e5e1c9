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

/// BC7 per mode (0-7): subsets, partition bits, colour and alpha endpoint bits, and the
/// primary and secondary index bits (the BC7 specification's mode table).
const NS: [u32; 8] = [3, 2, 3, 2, 1, 1, 1, 2];
const PB: [u32; 8] = [4, 6, 6, 6, 0, 0, 0, 6];
const CB: [u32; 8] = [4, 6, 5, 7, 5, 7, 7, 5];
const AB: [u32; 8] = [0, 0, 0, 0, 6, 8, 7, 5];
const IB: [u32; 8] = [3, 3, 2, 2, 2, 2, 4, 2];
const IB2: [u32; 8] = [0, 0, 0, 0, 3, 2, 0, 0];

/// A BC7 block's mode (its lowest set bit), or `None` for the reserved mode 8.
fn bc7_mode(x: u128) -> Option<u32> {
    (x as u8 != 0).then(|| (x as u8).trailing_zeros())
}

/// BC7: the index fields of texel `t` (primary, then the secondary of modes 4 and 5), or
/// nothing for the reserved mode 8 (a block of zeros, transparent black).
fn bc7_fields(block: &[u8], t: usize) -> Vec<Field> {
    let x = bits_of(block);
    let Some(mode) = bc7_mode(x) else {
        return Vec::new();
    };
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
/// with `decode` (the decoder the measure uses), the block's current value first: one
/// decode per value, the reference the tests hold [`choices_of`] to.
#[cfg(test)]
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

/// Every distinct value each of `texels` of `block` can take by its index fields alone (a
/// texel's value does not depend on the other texels' index bits), as `decode` (the
/// decoder the measure uses) gives it, the block's current value first: for BC7 computed
/// from the block's endpoints and weights ([`Bc7Palette`]), for the other formats by decoding
/// the block once per combination of index values rather than once per texel and
/// combination.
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
    // BC7: each texel's values from the block's endpoints and weights, as the decoder
    // computes them (one decode per combination of index values was most of the edits' setup).
    if matches!(format, TexelFormat::Bc7Unorm | TexelFormat::Bc7Srgb) {
        let Some(pal) = Bc7Palette::read(block) else {
            return vec![Vec::new(); texels.len()];
        };
        // Each subset's values at every (primary, secondary) index pair, made once for the
        // block's texels (at most 32 pairs, 3 subsets).
        let n1 = pal.secondary.map_or(1, |(w, _)| w.len() as u32);
        let pairs = (pal.primary.len() as u32 * n1) as usize;
        let mut table = [[[0u8; 4]; 32]; 3];
        for (s, row) in table.iter_mut().enumerate() {
            if let Some(t) = pal.subset.iter().position(|&x| x as usize == s) {
                for (k, px) in row.iter_mut().take(pairs).enumerate() {
                    *px = pal.texel(t, k as u32 / n1, k as u32 % n1);
                }
            }
        }
        let value =
            |t: usize, v0: u32, v1: u32| table[pal.subset[t] as usize][(v0 * n1 + v1) as usize];
        return texels
            .iter()
            .zip(&fs)
            .map(|(&t, f)| {
                let Some(&f0) = f.first() else {
                    return Vec::new();
                };
                let cur = [get(block, f0), f.get(1).map_or(0, |&g| get(block, g))];
                let mut o = vec![Choice {
                    values: cur,
                    texel: value(t, cur[0], cur[1]),
                }];
                for v0 in 0..1u32 << f0.bits {
                    for v1 in 0..f.get(1).map_or(1, |g| 1u32 << g.bits) {
                        let texel = value(t, v0, v1);
                        if !o.iter().any(|c| c.texel == texel) {
                            o.push(Choice {
                                values: [v0, v1],
                                texel,
                            });
                        }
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

/// BC7 interpolation weights (of 64) of 2-, 3- and 4-bit indices.
const W2: [u32; 4] = [0, 21, 43, 64];
const W3: [u32; 8] = [0, 9, 18, 27, 37, 46, 55, 64];
const W4: [u32; 16] = [0, 4, 9, 13, 17, 21, 26, 30, 34, 38, 43, 47, 51, 55, 60, 64];

fn weights(bits: u32) -> &'static [u32] {
    match bits {
        2 => &W2,
        3 => &W3,
        _ => &W4,
    }
}

/// Per texel the subset of each 2-subset and each 3-subset BC7 partition, as the decoder
/// the measure uses reads them: found once by decoding, for each partition, a mode 1 (two
/// subsets) or mode 2 (three) block whose subsets' first endpoints differ and whose indices
/// are all 0.
fn subsets() -> &'static [[[u8; 16]; 64]; 2] {
    static TABLE: std::sync::OnceLock<[[[u8; 16]; 64]; 2]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [[[0u8; 16]; 64]; 2];
        for p in 0..64u128 {
            // Mode 1: 6 partition bits from bit 2, red endpoints of 6 bits from bit 8
            // (subset 0's two, then subset 1's): subset 1's first red at 63.
            let two = 1u128 << 1 | p << 2 | 63 << 20;
            // Mode 2: 6 partition bits from bit 3, red endpoints of 5 bits from bit 9:
            // subset 1's first red at 15, subset 2's at 31.
            let three = 1u128 << 2 | p << 3 | 15 << 19 | 31 << 29;
            for (k, b) in [two, three].into_iter().enumerate() {
                let d = super::decode_block(TexelFormat::Bc7Unorm, &b.to_le_bytes());
                for (i, px) in d.iter().enumerate() {
                    t[k][p as usize][i] = match px[0] {
                        0 => 0,
                        255 if k == 1 => 2,
                        _ => 1,
                    };
                }
            }
        }
        t
    })
}

/// What every texel of a BC7 block can decode to: its subsets' endpoints (8-bit, as the
/// decoder expands them), the weight tables of its index sets, which set drives colour and
/// which alpha, and the channel rotation (after the decoder, bcdec_rs). A texel's value is
/// a function of these and its own index values alone.
struct Bc7Palette {
    subset: [u8; 16],
    ends: [[u32; 4]; 6],
    primary: &'static [u32],
    /// Modes 4 and 5: the secondary set's weights, and whether it drives colour (the index
    /// selection bit) rather than alpha.
    secondary: Option<(&'static [u32], bool)>,
    rotation: u32,
}

impl Bc7Palette {
    /// `None` for the reserved mode (a block that decodes to transparent black).
    fn read(block: &[u8]) -> Option<Self> {
        let x = bits_of(block);
        let mode = bc7_mode(x)?;
        let m = mode as usize;
        let mut at = mode + 1;
        let mut take = |n: u32| -> u32 {
            let v = ((x >> at) & ((1u128 << n) - 1)) as u32;
            at += n;
            v
        };
        let np = NS[m] as usize;
        let partition = take(PB[m]);
        let (rotation, isb) = match m {
            4 => (take(2), take(1) == 1),
            5 => (take(2), false),
            _ => (0, false),
        };
        let ne = 2 * np;
        let mut ends = [[0u32; 4]; 6];
        for c in 0..3 {
            for e in ends.iter_mut().take(ne) {
                e[c] = take(CB[m]);
            }
        }
        if AB[m] > 0 {
            for e in ends.iter_mut().take(ne) {
                e[3] = take(AB[m]);
            }
        }
        let pbit = matches!(m, 0 | 1 | 3 | 6 | 7);
        if pbit {
            for e in ends.iter_mut().take(ne) {
                e.iter_mut().for_each(|v| *v <<= 1);
            }
            if m == 1 {
                // One p-bit per subset, on its colour channels.
                for s in 0..2 {
                    let p = take(1);
                    for e in &mut ends[2 * s..2 * s + 2] {
                        e[..3].iter_mut().for_each(|v| *v |= p);
                    }
                }
            } else {
                for e in ends.iter_mut().take(ne) {
                    let p = take(1);
                    e.iter_mut().for_each(|v| *v |= p);
                }
            }
        }
        // Each endpoint to 8 bits, its high bits replicated below.
        let expand = |v: u32, bits: u32| {
            let v = v << (8 - bits);
            v | v >> bits
        };
        for e in ends.iter_mut().take(ne) {
            for v in &mut e[..3] {
                *v = expand(*v, CB[m] + u32::from(pbit));
            }
            e[3] = if AB[m] > 0 {
                expand(e[3], AB[m] + u32::from(pbit))
            } else {
                255
            };
        }
        let subset = match np {
            1 => [0; 16],
            _ => subsets()[np - 2][partition as usize],
        };
        Some(Self {
            subset,
            ends,
            primary: weights(IB[m]),
            secondary: (IB2[m] > 0).then(|| (weights(IB2[m]), isb)),
            rotation,
        })
    }

    /// Texel `t` with primary index `v0` and secondary index `v1` (0 where there is none).
    fn texel(&self, t: usize, v0: u32, v1: u32) -> [u8; 4] {
        let s = self.subset[t] as usize;
        let (a, b) = (self.ends[2 * s], self.ends[2 * s + 1]);
        let w0 = self.primary[v0 as usize & (self.primary.len() - 1)];
        let (colour, alpha) = match self.secondary {
            None => (w0, w0),
            Some((w, isb)) => {
                let w1 = w[v1 as usize & (w.len() - 1)];
                if isb {
                    (w1, w0)
                } else {
                    (w0, w1)
                }
            }
        };
        let lerp = |c: usize, w: u32| ((a[c] * (64 - w) + b[c] * w + 32) >> 6) as u8;
        let mut px = [
            lerp(0, colour),
            lerp(1, colour),
            lerp(2, colour),
            lerp(3, alpha),
        ];
        if let r @ 1..=3 = self.rotation {
            px.swap(3, r as usize - 1);
        }
        px
    }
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

    /// The mode of a BC7 block with a mode (its first byte's lowest set bit).
    fn mode_of(block: &[u8]) -> u32 {
        block[0].trailing_zeros()
    }

    /// Random BC7 blocks of every mode (random bits after the mode prefix are valid blocks of
    /// that mode: every field value is legal).
    fn bc7_blocks() -> Vec<[u8; 16]> {
        bc7_blocks_n(&mut 7u64, 40)
    }

    /// `n` random BC7 blocks of each mode.
    fn bc7_blocks_n(seed: &mut u64, n: usize) -> Vec<[u8; 16]> {
        let mut out = Vec::new();
        for mode in 0..8u32 {
            for _ in 0..n {
                let x = (noise(seed) as u128) << 64 | noise(seed) as u128;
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
            modes[mode_of(&b) as usize] += 1;
            check_block(TexelFormat::Bc7Unorm, &b);
        }
        assert!(modes.iter().all(|&n| n == 40), "{modes:?}");
    }

    /// `choices_of` gives each texel the list `choices` (one decode per value) gives it, on
    /// every BC7 mode (by the palette), BC5, BC4 and BC1 (one decode per combination).
    #[test]
    fn choices_of_a_block_are_each_texels_choices() {
        let mut blocks: Vec<(TexelFormat, Vec<u8>)> = bc7_blocks()
            .into_iter()
            .map(|b| (TexelFormat::Bc7Unorm, b.to_vec()))
            .collect();
        let mut seed = 5u64;
        blocks.extend(
            bc7_blocks_n(&mut seed, 400)
                .into_iter()
                .map(|b| (TexelFormat::Bc7Unorm, b.to_vec())),
        );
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
            let texels: Vec<usize> = (0..16).collect();
            let all = choices_of(*f, b, &texels, &dec);
            for (&t, got) in texels.iter().zip(&all) {
                assert_eq!(got, &choices(*f, b, t, &dec), "{f:?} texel {t}");
            }
        }
    }

    /// Every BC7 texel at every value of its index fields decodes (bcdec_rs) to what the
    /// palette computes, on random blocks of every mode (rotations, index selection, p-bits
    /// and every partition among them); the reserved mode has no palette.
    #[test]
    fn bc7_palettes_are_what_the_decoder_gives() {
        let mut seed = 9u64;
        let mut partitions = std::collections::HashSet::new();
        for b in bc7_blocks_n(&mut seed, 300) {
            let pal = Bc7Palette::read(&b).expect("a valid mode");
            let m = mode_of(&b);
            if matches!(m, 0 | 1 | 2 | 3 | 7) {
                let bits = if m == 0 { 4 } else { 6 };
                partitions.insert((m, (u128::from_le_bytes(b) >> (m + 1)) & ((1 << bits) - 1)));
            }
            for t in 0..16 {
                let f = fields(TexelFormat::Bc7Unorm, &b, t);
                let mut e = b;
                for v0 in 0..1u32 << f[0].bits {
                    for v1 in 0..f.get(1).map_or(1, |g| 1u32 << g.bits) {
                        set(&mut e, f[0], v0);
                        if let Some(&g) = f.get(1) {
                            set(&mut e, g, v1);
                        }
                        let want = decode_block(TexelFormat::Bc7Unorm, &e)[t];
                        assert_eq!(
                            pal.texel(t, v0, v1),
                            want,
                            "mode {m} texel {t} ({v0}, {v1})"
                        );
                    }
                }
            }
        }
        // Random partitions: most of the 64 (16 in mode 0) of each partitioned mode seen.
        for m in [0u32, 1, 2, 3, 7] {
            let n = partitions.iter().filter(|p| p.0 == m).count();
            assert!(
                n >= if m == 0 { 14 } else { 50 },
                "mode {m}: {n} partitions"
            );
        }
        assert!(Bc7Palette::read(&[0u8; 16]).is_none());
    }

    /// The partition shapes read from the decoder have their anchors where the fix-up tables
    /// say: texel 0 in subset 0, the further anchors (in texel order) one in each other
    /// subset.
    #[test]
    fn bc7_subsets_hold_their_anchors() {
        let t = subsets();
        for p in 0..64 {
            assert_eq!((t[0][p][0], t[1][p][0]), (0, 0), "partition {p}");
            assert_eq!(t[0][p][ANCHOR2[p] as usize], 1, "2 subsets, partition {p}");
            let (a1, a2) = ANCHOR3[p];
            let mut two = [t[1][p][a1 as usize], t[1][p][a2 as usize]];
            two.sort_unstable();
            assert_eq!(two, [1, 2], "3 subsets, partition {p}");
        }
    }

    #[test]
    fn bc7_field_widths_fill_the_block() {
        // The last texel's last field ends at bit 128 in every mode: the layout adds up.
        for b in bc7_blocks() {
            let f = fields(TexelFormat::Bc7Unorm, &b, 15);
            let last = f.last().expect("a field");
            assert_eq!(last.at + last.bits, 128, "mode {}", mode_of(&b));
            let widths: u32 = (0..16)
                .map(|t| fields(TexelFormat::Bc7Unorm, &b, t)[0].bits)
                .sum();
            let ns = [3, 2, 3, 2, 1, 1, 1, 2][mode_of(&b) as usize];
            let ib = [3, 3, 2, 2, 2, 2, 4, 2][mode_of(&b) as usize];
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
