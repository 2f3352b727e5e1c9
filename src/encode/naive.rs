//! Naive atlas pages: faces packed edge to edge into square pages; the texels no face covers
//! are filled from the faces around them.

use super::signal::Px;

/// Fills the texels of a naive page that no face covers by extending the faces into them
/// (down then up each column, then across from the nearest filled column), as atlas tools
/// dilate: the page's mips then blend a face with faces, never with black padding. Unfilled
/// space read as black holes where a thin face (a 2^10 x 1 strip) met it at minification.
/// Deterministic: a fixed sweep order.
pub(super) fn fill_unused(img: &mut [Px], covered: &[bool], p: usize) {
    let mut filled = covered.to_vec();
    for x in 0..p {
        let mut last: Option<Px> = None;
        for y in 0..p {
            let i = y * p + x;
            if filled[i] {
                last = Some(img[i]);
            } else if let Some(v) = last {
                img[i] = v;
                filled[i] = true;
            }
        }
        let mut next: Option<Px> = None;
        for y in (0..p).rev() {
            let i = y * p + x;
            if filled[i] {
                next = Some(img[i]);
            } else if let Some(v) = next {
                img[i] = v;
                filled[i] = true;
            }
        }
    }
    // Columns with no face at all take the nearest filled column to their left, else right.
    let full: Vec<bool> = (0..p).map(|x| filled[x]).collect();
    let copy_col = |img: &mut [Px], from: usize, to: usize| {
        for y in 0..p {
            img[y * p + to] = img[y * p + from];
        }
    };
    let mut src = None;
    for (x, &has) in full.iter().enumerate() {
        if has {
            src = Some(x);
        } else if let Some(f) = src {
            copy_col(img, f, x);
        }
    }
    if let Some(first) = full.iter().position(|&c| c) {
        for x in 0..first {
            copy_col(img, first, x);
        }
    }
}
