//! Naive atlas pages: faces packed edge to edge into square pages; the texels no face covers
//! are filled from the faces around them.

use rayon::prelude::*;

use super::mips::store_chain;
use super::signal::{planned_cells, Px};
use super::tables::Rect;
use super::{ArrayKind, Ctx, TextureArray};
use crate::plan::full_levels;

/// Fills the texels of a naive page that no face covers by extending the faces into them
/// (down then up each column, then across from the nearest filled column), as atlas tools
/// dilate: the page's mips then blend a face with faces, never with black padding. Unfilled
/// space read as black holes where a thin face (a 2^10 x 1 strip) met it at minification.
/// Deterministic: a fixed sweep order.
fn fill_unused(img: &mut [Px], covered: &[bool], p: usize) {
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

/// The naive runtime's pages: each face's cells at its place in `placed` on its
/// page of p × p texels, the rest filled ([`fill_unused`]), with box mips.
pub(super) fn pages(ctx: &Ctx<'_>, placed: &[Rect], p: usize) -> Vec<TextureArray> {
    let (set, plan, settings, fmt) = (ctx.set, ctx.plan, ctx.settings, ctx.plan.format);
    let npages = placed
        .iter()
        .map(|r| r.page as usize + 1)
        .max()
        .unwrap_or(0);
    let levels = full_levels(p, p).min(settings.mip_levels.unwrap_or(u32::MAX));
    (0..npages)
        .into_par_iter()
        .map(|pg| {
            let mut img = vec![[0f32; 4]; p * p];
            let mut covered = vec![false; p * p];
            for (f, r) in placed
                .iter()
                .enumerate()
                .filter(|(_, r)| r.page as usize == pg)
            {
                let cells = planned_cells(&set.faces[f], &ctx.dec, plan.faces[f].res);
                let (w, h) = (r.w as usize, r.h as usize);
                for j in 0..h {
                    let o = (r.y as usize + j) * p + r.x as usize;
                    img[o..o + w].copy_from_slice(&cells[j * w..(j + 1) * w]);
                    covered[o..o + w].fill(true);
                }
            }
            fill_unused(&mut img, &covered, p);
            let mut a = TextureArray::new(
                format!("page_{pg}_{p}x{p}"),
                ArrayKind::Page,
                None,
                fmt,
                p,
                p,
                1,
                levels,
            );
            let mut outs: Vec<&mut [u8]> = a.levels.iter_mut().map(|l| l.as_mut_slice()).collect();
            // Naive: no normalisation; A is the source alpha, or 1.
            store_chain(fmt, img, p, p, false, &mut outs);
            a
        })
        .collect()
}
