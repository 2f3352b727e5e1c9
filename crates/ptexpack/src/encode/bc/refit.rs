//! A BC4 channel refit for the boundary agreement (BC5 is two of them): the endpoints searched
//! exhaustively within a few steps of the encoder's, every texel then taking its nearest
//! level, minimising the weighted distance to wanted values. The plain encoder fits the block
//! as a whole; a shared sample at a block corner is then often between two levels, so no
//! index edit reaches its agreed value. Weighting the shared samples up and searching the
//! endpoints near the encoder's puts a level on them, at little cost to the other texels.

/// The eight levels of BC4 endpoints (e0, e1), as bcdec_rs decodes them (the decoder the
/// measure uses, so the search and the measure agree).
fn levels(e0: u8, e1: u8) -> [u8; 8] {
    let mut b = [0u8; 8];
    b[0] = e0;
    b[1] = e1;
    // Texel i holds index i (3 bits each from bit 16).
    let idx: u64 = (0..8u64).fold(0, |acc, i| acc | i << (3 * i));
    b[2..8].copy_from_slice(&idx.to_le_bytes()[..6]);
    let mut out = [0u8; 16];
    bcdec_rs::bc4(&b, &mut out, 4, false);
    std::array::from_fn(|i| out[i])
}

/// Cost of the best indices of levels `p` for `want` under `weight`, and those indices;
/// `None` where a texel would land further than `cap` from what it wants.
fn fit(p: &[u8; 8], want: &[f32; 16], weight: &[f32; 16], cap: f32) -> Option<(f32, [u8; 16])> {
    let mut idx = [0u8; 16];
    let mut cost = 0.0;
    for t in 0..16 {
        if weight[t] == 0.0 {
            continue;
        }
        let (mut best, mut bi) = (f32::MAX, 0);
        for (i, &v) in p.iter().enumerate() {
            let d = (v as f32 - want[t]).abs();
            if d < best {
                best = d;
                bi = i;
            }
        }
        if best > cap {
            return None;
        }
        idx[t] = bi as u8;
        cost += weight[t] * best;
    }
    Some((cost, idx))
}

fn block(e0: u8, e1: u8, idx: &[u8; 16]) -> [u8; 8] {
    let bits: u64 = (0..16).fold(0, |acc, t| acc | (idx[t] as u64) << (3 * t));
    let mut b = [0u8; 8];
    b[0] = e0;
    b[1] = e1;
    b[2..8].copy_from_slice(&bits.to_le_bytes()[..6]);
    b
}

/// The cost of BC4 block `cur` (8 bytes) against `want` / `weight` as it is.
pub fn cost(cur: &[u8], want: &[f32; 16], weight: &[f32; 16]) -> f32 {
    let mut out = [0u8; 16];
    bcdec_rs::bc4(cur, &mut out, 4, false);
    (0..16)
        .map(|t| weight[t] * (out[t] as f32 - want[t]).abs())
        .sum()
}

/// The largest distance of a weighted texel of `cur` from what it wants.
fn worst(cur: &[u8], want: &[f32; 16], weight: &[f32; 16]) -> f32 {
    let mut out = [0u8; 16];
    bcdec_rs::bc4(cur, &mut out, 4, false);
    (0..16)
        .filter(|&t| weight[t] > 0.0)
        .map(|t| (out[t] as f32 - want[t]).abs())
        .fold(0.0, f32::max)
}

/// How much further from what it wants than the encoder's block any texel of a refitted
/// block may land: the refit trades a little interior accuracy for agreement, never a
/// texel's whole value.
const SLACK: f32 = 2.0;

/// The best BC4 block with endpoints within `r` of `cur`'s (either order), no texel more than
/// [`SLACK`] further from what it wants than `cur`'s worst, or `None` where none costs less
/// than `cur` itself. Ties keep the first found (deterministic).
/// `pins`: values that are also tried as one endpoint with the other anywhere (so that a
/// heavy texel far from the encoder's endpoints can still be held exactly).
pub fn refit(
    cur: &[u8],
    want: &[f32; 16],
    weight: &[f32; 16],
    r: i32,
    pins: &[u8],
) -> Option<[u8; 8]> {
    let base = cost(cur, want, weight);
    if base == 0.0 {
        return None;
    }
    let cap = worst(cur, want, weight) + SLACK;
    let (c0, c1) = (cur[0] as i32, cur[1] as i32);
    let mut best: Option<(f32, [u8; 8])> = None;
    let mut try_pair = |e0: i32, e1: i32| {
        if !(0..=255).contains(&e0) || !(0..=255).contains(&e1) {
            return;
        }
        let p = levels(e0 as u8, e1 as u8);
        let Some((c, idx)) = fit(&p, want, weight, cap) else {
            return;
        };
        if c < base - 1e-4 && best.as_ref().is_none_or(|b| c < b.0) {
            best = Some((c, block(e0 as u8, e1 as u8, &idx)));
        }
    };
    for d0 in -r..=r {
        for d1 in -r..=r {
            try_pair(c0 + d0, c1 + d1);
        }
    }
    for &p in pins {
        for x in 0..=255 {
            try_pair(p as i32, x);
            try_pair(x, p as i32);
        }
    }
    best.map(|b| b.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_are_the_decoders() {
        // e0 > e1: endpoints then six interpolated levels, falling; e0 <= e1: four, then 0 and 255.
        let p = levels(200, 60);
        assert_eq!((p[0], p[1]), (200, 60));
        assert!(
            p[2..].windows(2).all(|w| w[0] > w[1]) && p[2] < 200 && p[7] > 60,
            "{p:?}"
        );
        let q = levels(60, 200);
        assert_eq!((q[6], q[7]), (0, 255));
    }

    #[test]
    fn refit_puts_a_level_on_a_heavy_texel_and_never_costs_more() {
        // A ramp 100..=145 whose encoder-like endpoints (145, 100) give levels 145, 100 and
        // steps of 45/7: texel 5 wants 118, between two levels; weighted up, the refit
        // finds endpoints that hold 118 exactly.
        let want: [f32; 16] = std::array::from_fn(|t| 100.0 + 3.0 * t as f32);
        let mut weight = [1.0f32; 16];
        weight[6] = 50.0;
        let plain = fit(&levels(145, 100), &want, &[1.0; 16], f32::MAX).expect("no cap");
        let cur = block(145, 100, &plain.1);
        let before = cost(&cur, &want, &weight);
        let b = refit(&cur, &want, &weight, 6, &[]).expect("a better block");
        let after = cost(&b, &want, &weight);
        assert!(after < before);
        let mut out = [0u8; 16];
        bcdec_rs::bc4(&b, &mut out, 4, false);
        assert_eq!(out[6], 118, "{out:?}");
        assert!(refit(&b, &want, &weight, 6, &[]).is_none_or(|c| cost(&c, &want, &weight) < after));
    }
}
