//! A BC7 refit for the boundary agreement: the block re-fitted in mode 6 (one subset, RGBA
//! endpoints of 7 bits and a p-bit each, 4-bit indices) to wanted values under weights that
//! favour the shared samples. The encoder fits each block as a whole, so its palette line
//! passes a few steps from a boundary sample and the other face's block misses it the other
//! way; index edits only move along that line. Weighted least squares on the indices, then a
//! local search over the quantised endpoints, measured with the decoder the measure uses.

/// Mode 6's 4-bit interpolation weights (of 64).
const W4: [i32; 16] = [0, 4, 9, 13, 17, 21, 26, 30, 34, 38, 43, 47, 51, 55, 60, 64];

/// 7-bit endpoints and their p-bits: the 8-bit endpoint is (c << 1) | p.
#[derive(Clone, Copy, PartialEq, Debug)]
struct Ends {
    e: [[u8; 4]; 2],
    p: [u8; 2],
}

impl Ends {
    fn full(&self, k: usize) -> [i32; 4] {
        std::array::from_fn(|c| ((self.e[k][c] as i32) << 1) | self.p[k] as i32)
    }

    fn palette(&self) -> [[i32; 4]; 16] {
        let (a, b) = (self.full(0), self.full(1));
        std::array::from_fn(|i| {
            std::array::from_fn(|c| ((64 - W4[i]) * a[c] + W4[i] * b[c] + 32) >> 6)
        })
    }
}

/// Little-endian bit writer over a 128-bit block.
fn put(block: &mut u128, at: &mut u32, bits: u32, v: u32) {
    *block |= ((v as u128) & ((1u128 << bits) - 1)) << *at;
    *at += bits;
}

/// The mode 6 block of `ends` and `idx`; texel 0 is the anchor (its index MSB is implicit 0),
/// so where it holds an index ≥ 8 the endpoints swap and every index inverts.
fn pack(ends: Ends, idx: &[u8; 16]) -> [u8; 16] {
    let (mut ends, mut idx) = (ends, *idx);
    if idx[0] >= 8 {
        ends.e.swap(0, 1);
        ends.p.swap(0, 1);
        idx.iter_mut().for_each(|i| *i = 15 - *i);
    }
    let (mut b, mut at) = (0u128, 0u32);
    put(&mut b, &mut at, 7, 1 << 6);
    for c in 0..4 {
        for k in 0..2 {
            put(&mut b, &mut at, 7, ends.e[k][c] as u32);
        }
    }
    put(&mut b, &mut at, 1, ends.p[0] as u32);
    put(&mut b, &mut at, 1, ends.p[1] as u32);
    put(&mut b, &mut at, 3, idx[0] as u32);
    for &i in &idx[1..] {
        put(&mut b, &mut at, 4, i as u32);
    }
    b.to_le_bytes()
}

fn decode(block: &[u8; 16]) -> [[u8; 4]; 16] {
    let mut d = [0u8; 64];
    bcdec_rs::bc7(block, &mut d, 16);
    std::array::from_fn(|i| [d[4 * i], d[4 * i + 1], d[4 * i + 2], d[4 * i + 3]])
}

/// Per texel the largest channel distance of `got` from `want`.
fn dist(got: &[u8; 4], want: &[f32; 4]) -> f32 {
    (0..4)
        .map(|c| (got[c] as f32 - want[c]).abs())
        .fold(0.0, f32::max)
}

/// Weighted cost of a decoded block, and the worst weighted texel's distance.
fn cost(d: &[[u8; 4]; 16], want: &[[f32; 4]; 16], weight: &[f32; 16]) -> (f32, f32) {
    let (mut c, mut w) = (0.0, 0f32);
    for t in 0..16 {
        if weight[t] > 0.0 {
            let e = dist(&d[t], &want[t]);
            c += weight[t] * e;
            w = w.max(e);
        }
    }
    (c, w)
}

/// The nearest palette entry of every texel (by the largest channel distance, ties to the
/// lower index).
fn indices(pal: &[[i32; 4]; 16], want: &[[f32; 4]; 16]) -> [u8; 16] {
    let pl = planes(pal);
    std::array::from_fn(|t| {
        let m = entry_dists(&pl, &want[t]);
        let mut best = (f32::MAX, 0u8);
        for (i, &e) in m.iter().enumerate() {
            if e < best.0 {
                best = (e, i as u8);
            }
        }
        best.1
    })
}

/// The palette channel by channel (16 entries per channel), for the nearest-entry searches.
fn planes(pal: &[[i32; 4]; 16]) -> [[f32; 16]; 4] {
    std::array::from_fn(|k| std::array::from_fn(|i| pal[i][k] as f32))
}

/// Per entry of `planes` the largest channel distance from `want` (what [`dist`] measures).
fn entry_dists(planes: &[[f32; 16]; 4], want: &[f32; 4]) -> [f32; 16] {
    // Comparisons rather than f32::max (no NaN here): they vectorise.
    let mut m = [0f32; 16];
    for k in 0..4 {
        for i in 0..16 {
            let d = (planes[k][i] - want[k]).abs();
            m[i] = if d > m[i] { d } else { m[i] };
        }
    }
    m
}

/// The smallest of `m`.
fn least(m: &[f32; 16]) -> f32 {
    let mut h = [f32::MAX; 4];
    for (i, &x) in m.iter().enumerate() {
        let j = i % 4;
        h[j] = if x < h[j] { x } else { h[j] };
    }
    let a = if h[0] < h[1] { h[0] } else { h[1] };
    let b = if h[2] < h[3] { h[2] } else { h[3] };
    if a < b {
        a
    } else {
        b
    }
}

/// [`cost`] of the block whose texels take their nearest entries of `pal` (what [`indices`]
/// picks, so the same sums in the same order): weighted texels only.
/// Stops once the sum reaches `bound` (the terms are never negative, so it can only grow):
/// then the cost returned is at least `bound` and the worst distance is not known.
fn nearest_cost(
    pal: &[[i32; 4]; 16],
    want: &[[f32; 4]; 16],
    weight: &[f32; 16],
    bound: f32,
) -> (f32, f32) {
    let pl = planes(pal);
    let (mut c, mut w) = (0.0, 0f32);
    for t in 0..16 {
        if weight[t] > 0.0 {
            let e = least(&entry_dists(&pl, &want[t]));
            c += weight[t] * e;
            w = w.max(e);
            if c >= bound {
                return (c, f32::MAX);
            }
        }
    }
    (c, w)
}

/// 8-bit endpoint values → the nearest 7-bit + p-bit endpoints (the p-bit shared by a
/// endpoint's four channels: both tried).
fn quantise(v: [[f32; 4]; 2]) -> Vec<Ends> {
    let mut out = Vec::with_capacity(4);
    for p0 in 0..2u8 {
        for p1 in 0..2u8 {
            let q = |x: f32, p: u8| (((x - p as f32) / 2.0).round().clamp(0.0, 127.0)) as u8;
            out.push(Ends {
                e: [
                    std::array::from_fn(|c| q(v[0][c], p0)),
                    std::array::from_fn(|c| q(v[1][c], p1)),
                ],
                p: [p0, p1],
            });
        }
    }
    out
}

/// Weighted least squares of the two endpoints for fixed indices.
fn solve(idx: &[u8; 16], want: &[[f32; 4]; 16], weight: &[f32; 16]) -> Option<[[f32; 4]; 2]> {
    let (mut aa, mut ab, mut bb) = (0f64, 0f64, 0f64);
    let (mut xa, mut xb) = ([0f64; 4], [0f64; 4]);
    for t in 0..16 {
        let w = weight[t] as f64;
        if w == 0.0 {
            continue;
        }
        let b = W4[idx[t] as usize] as f64 / 64.0;
        let a = 1.0 - b;
        aa += w * a * a;
        ab += w * a * b;
        bb += w * b * b;
        for c in 0..4 {
            xa[c] += w * a * want[t][c] as f64;
            xb[c] += w * b * want[t][c] as f64;
        }
    }
    let det = aa * bb - ab * ab;
    if det.abs() < 1e-9 {
        return None;
    }
    Some([
        std::array::from_fn(|c| ((bb * xa[c] - ab * xb[c]) / det).clamp(0.0, 255.0) as f32),
        std::array::from_fn(|c| ((aa * xb[c] - ab * xa[c]) / det).clamp(0.0, 255.0) as f32),
    ])
}

/// How much further from what it wants than the encoder's block any texel of a refitted
/// block may land (as the BC4 refit).
const SLACK: f32 = 2.0;

/// A mode 6 block for `want` under `weight` that costs less than `cur` with no weighted texel
/// more than [`SLACK`] further than `cur`'s worst, or `None`. Deterministic.
pub fn refit(cur: &[u8; 16], want: &[[f32; 4]; 16], weight: &[f32; 16]) -> Option<[u8; 16]> {
    let (base, worst) = cost(&decode(cur), want, weight);
    if base == 0.0 {
        return None;
    }
    let cap = worst + SLACK;
    let mut best: Option<(f32, [u8; 16])> = None;
    // A mode 6 block decodes to its palette entries exactly (the test below), so a
    // candidate's cost is its weighted texels' nearest entries; only a new best is packed.
    // `floor`: the cost below which the caller's own choice (a round's best, a local move)
    // would take the candidate; a candidate at or above it and above what a new best needs
    // is given up as soon as its sum gets there (decisions as with its whole cost).
    let consider = |ends: Ends, best: &mut Option<(f32, [u8; 16])>, floor: f32| -> f32 {
        let pal = ends.palette();
        let need = best.as_ref().map_or(base - 1e-4, |b| b.0.min(base - 1e-4));
        let (c, w) = nearest_cost(&pal, want, weight, floor.max(need));
        if w <= cap && c < base - 1e-4 && best.as_ref().is_none_or(|b| c < b.0) {
            *best = Some((c, pack(ends, &indices(&pal, want))));
        }
        c
    };
    // Start from the wanted texels' span: project each on the line through the two weighted
    // texels farthest apart.
    let mut idx = {
        let (mut i0, mut i1, mut far) = (0, 0, -1.0);
        for a in (0..16).filter(|&t| weight[t] > 0.0) {
            for b in (a + 1..16).filter(|&t| weight[t] > 0.0) {
                let e: f32 = (0..4).map(|c| (want[a][c] - want[b][c]).powi(2)).sum();
                if e > far {
                    (i0, i1, far) = (a, b, e);
                }
            }
        }
        let axis: [f32; 4] = std::array::from_fn(|c| want[i1][c] - want[i0][c]);
        let len: f32 = axis.iter().map(|x| x * x).sum::<f32>().max(1e-6);
        let idx: [u8; 16] = std::array::from_fn(|t| {
            let s: f32 = (0..4)
                .map(|c| (want[t][c] - want[i0][c]) * axis[c])
                .sum::<f32>()
                / len;
            let s = (s.clamp(0.0, 1.0) * 64.0) as i32;
            (0..16).min_by_key(|&i| (W4[i] - s).abs()).unwrap_or(0) as u8
        });
        idx
    };
    let mut ends_best: Option<Ends> = None;
    for _ in 0..4 {
        let Some(v) = solve(&idx, want, weight) else {
            break;
        };
        let mut round_best: Option<(f32, Ends)> = None;
        for e in quantise(v) {
            let c = consider(e, &mut best, round_best.map_or(f32::MAX, |b| b.0));
            if round_best.is_none_or(|b| c < b.0) {
                round_best = Some((c, e));
            }
        }
        let Some((_, e)) = round_best else { break };
        let next = indices(&e.palette(), want);
        ends_best = Some(e);
        if next == idx {
            break;
        }
        idx = next;
    }
    // Where every weighted texel wants alpha 255, lowering an alpha endpoint lowers every
    // entry's alpha, so no texel gets nearer: those moves are not tried.
    let opaque = (0..16).all(|t| weight[t] == 0.0 || want[t][3] == 255.0);
    // Local search: each endpoint channel one step either way while the cost falls.
    if let Some(mut e) = ends_best {
        let mut c0 = consider(e, &mut best, f32::MAX);
        for _ in 0..2 {
            let mut moved = false;
            for k in 0..2 {
                for c in 0..4 {
                    for d in [-1i32, 1] {
                        let v = e.e[k][c] as i32 + d;
                        if !(0..=127).contains(&v) || (opaque && c == 3 && d < 0) {
                            continue;
                        }
                        let mut n = e;
                        n.e[k][c] = v as u8;
                        let cn = consider(n, &mut best, c0);
                        if cn < c0 {
                            (e, c0, moved) = (n, cn, true);
                        }
                    }
                }
            }
            if !moved {
                break;
            }
        }
    }
    best.map(|b| b.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Packed blocks decode (bcdec_rs) to exactly the palette entries the fit computes, the
    /// anchor swap included.
    #[test]
    fn mode6_blocks_decode_to_their_palette() {
        let ends = Ends {
            e: [[10, 100, 50, 127], [120, 3, 64, 90]],
            p: [1, 0],
        };
        let pal = ends.palette();
        for first in [0u8, 3, 8, 15] {
            let idx: [u8; 16] =
                std::array::from_fn(|t| if t == 0 { first } else { (t as u8 * 7) % 16 });
            let d = decode(&pack(ends, &idx));
            for t in 0..16 {
                let want = pal[idx[t] as usize];
                assert_eq!(
                    d[t].map(|x| x as i32),
                    want,
                    "texel {t}, anchor index {first}"
                );
            }
        }
    }

    /// Heavy texels far from the encoder's line are pulled onto it: the refit holds four
    /// weighted samples of a gradient within a step or two while the block's cost falls.
    #[test]
    fn a_weighted_refit_holds_the_heavy_texels() {
        let want: [[f32; 4]; 16] = std::array::from_fn(|t| {
            [
                20.0 + 10.0 * (t % 4) as f32,
                200.0 - 9.0 * (t / 4) as f32,
                90.0,
                255.0,
            ]
        });
        let weight: [f32; 16] = std::array::from_fn(|t| if t < 4 { 32.0 } else { 1.0 });
        // A poor block: every texel the mean colour.
        let mean = Ends {
            e: [[55, 85, 45, 127], [55, 85, 45, 127]],
            p: [0, 0],
        };
        let cur = pack(mean, &[0; 16]);
        let b = refit(&cur, &want, &weight).expect("a better block");
        let d = decode(&b);
        for t in 0..4 {
            assert!(
                dist(&d[t], &want[t]) <= 2.0,
                "texel {t}: {:?} vs {:?}",
                d[t],
                want[t]
            );
        }
        assert!(cost(&d, &want, &weight).0 < cost(&decode(&cur), &want, &weight).0);
    }
}
