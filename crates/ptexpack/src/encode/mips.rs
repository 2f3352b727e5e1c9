//! Box mip chains of cell-centred images (cell arrays, naive pages, the atlas): each level
//! the 2×2 box reduction of the one before it, stored level by level.

use super::scratch;
use super::signal::Px;
use super::texel::store_all;
use crate::plan::TexelFormat;

/// One 2×2 box reduction (an axis already at 1 stays).
pub(super) fn reduce(src: &[Px], w: usize, h: usize) -> (Vec<Px>, usize, usize) {
    let (w2, h2) = ((w / 2).max(1), (h / 2).max(1));
    let (sx, sy) = (w / w2, h / h2);
    if (sx, sy) == (2, 2) {
        // Every texel is written.
        let mut out = scratch::take(w2 * h2);
        reduce_2x2(src, w, &mut out, w2);
        return (out, w2, h2);
    }
    let k = 1.0 / (sx * sy) as f32;
    let mut out = scratch::take_empty(w2 * h2);
    for j in 0..h2 {
        for i in 0..w2 {
            let mut a = [0f32; 4];
            for y in 0..sy {
                for x in 0..sx {
                    let p = src[(j * sy + y) * w + i * sx + x];
                    for c in 0..4 {
                        a[c] += p[c];
                    }
                }
            }
            out.push(a.map(|v| v * k));
        }
    }
    (out, w2, h2)
}

/// The 2×2 case of [`reduce`] row pair by row pair, compiled for each instruction set: each
/// texel is ((((0 + a) + b) + c) + d)·¼ as the general loop sums it (rows in order, left to
/// right), so the bytes are the same.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512bw", "x86_64+avx2"))]
fn reduce_2x2(src: &[Px], w: usize, out: &mut [Px], w2: usize) {
    for (j, dst) in out.chunks_exact_mut(w2).enumerate() {
        let r0 = &src[2 * j * w..][..2 * w2];
        let r1 = &src[(2 * j + 1) * w..][..2 * w2];
        for ((d, a), b) in dst
            .iter_mut()
            .zip(r0.chunks_exact(2))
            .zip(r1.chunks_exact(2))
        {
            for c in 0..4 {
                d[c] = ((((0.0 + a[0][c]) + a[1][c]) + b[0][c]) + b[1][c]) * 0.25;
            }
        }
    }
}

/// A cell-centred image and its box mip chain into `levels`.
pub(super) fn store_chain(
    fmt: TexelFormat,
    cells: Vec<Px>,
    w: usize,
    h: usize,
    alpha_one: bool,
    levels: &mut [&mut [u8]],
) {
    let (mut cur, mut cw, mut ch) = (cells, w, h);
    for (l, out) in levels.iter_mut().enumerate() {
        if l > 0 {
            let (next, nw, nh) = reduce(&cur, cw, ch);
            scratch::give(std::mem::replace(&mut cur, next));
            (cw, ch) = (nw, nh);
        }
        store_all(fmt, &cur, alpha_one, out);
    }
    scratch::give(cur);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `reduce` takes the multiversioned 2×2 path for even sides and the general loop for an
    /// axis at 1; both give each texel the mean of its box, summed in row order.
    #[test]
    fn reductions_are_the_box_means() {
        let px = |i: usize, j: usize| -> Px {
            let x = (i * 7 + j * 13) as f32 / 17.0;
            [x, 1.0 - x, x * x, 0.5]
        };
        for (w, h) in [(8, 6), (2, 2), (16, 1), (1, 4), (6, 3)] {
            let src: Vec<Px> = (0..w * h).map(|k| px(k % w, k / w)).collect();
            let (out, w2, h2) = reduce(&src, w, h);
            assert_eq!((w2, h2), ((w / 2).max(1), (h / 2).max(1)));
            let (sx, sy) = (w / w2, h / h2);
            for j in 0..h2 {
                for i in 0..w2 {
                    let mut want = [0f32; 4];
                    for y in 0..sy {
                        for x in 0..sx {
                            let p = src[(j * sy + y) * w + i * sx + x];
                            for c in 0..4 {
                                want[c] += p[c];
                            }
                        }
                    }
                    let got = out[j * w2 + i];
                    for c in 0..4 {
                        let want = want[c] / (sx * sy) as f32;
                        assert!((got[c] - want).abs() <= 1e-6, "{w}x{h} ({i},{j}) {c}");
                    }
                }
            }
        }
    }
}
