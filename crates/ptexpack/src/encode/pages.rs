//! The page layout (`--layout pages`, docs/output-format.md §5): every face's levels in one
//! rectangle of a few 2D array layers, located by a per-face table, so a runtime reads any
//! class count from one texture of its layout kind (two with banded's band array) and draws
//! the whole asset at once. Made from the per-class arrays after encoding: the same texels,
//! moved. Level 0 of a face lies at its rectangle's corner and levels 1, 2, … in a row under
//! it (faces at least as wide as tall) or in a column beside it (taller faces): the packed
//! mip layout, [`level_offsets`]. Rectangles are packed
//! in shelves (tallest first), at the page width that needs the fewest texels in all. Pages
//! have one level: the runtimes filter between a face's levels themselves, with every lookup
//! clamped to its level's rectangle, so no filter reads another face.

use format::manifest::{BorderedPageRecord, CornerPageRecord, PageRecord};

use super::array::{ArrayKind, TextureArray};
use super::tables::Table;
use crate::input::faceset::FaceSet;
use crate::plan::Plan;

/// Largest page side (WebGPU's default `maxTextureDimension2D`).
pub const MAX_PAGE: usize = 8192;
/// Page widths tried are multiples of this (the packing is tried at each).
const WIDTH_STEP: usize = 16;

/// Where one face's levels lie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot {
    pub layer: u32,
    pub x: u32,
    pub y: u32,
}

pub use format::manifest::{page_level_offsets as level_offsets, page_level_sizes as level_sizes};

/// Shelf packing of rectangles (w, h) into layers of `width × height`, in the order given:
/// the slots, the layer count and the tallest layer's used height; `None` where one does not
/// fit. The page layout and the naive atlas (`tables::pack_pages`) both pack with it.
pub(super) fn shelves(
    rects: &[(usize, usize)],
    order: &[usize],
    width: usize,
    height: usize,
) -> Option<(Vec<Slot>, u32, usize)> {
    let mut slots = vec![
        Slot {
            layer: 0,
            x: 0,
            y: 0
        };
        rects.len()
    ];
    let (mut layer, mut x, mut y, mut shelf_h, mut used_h) = (0u32, 0usize, 0usize, 0usize, 0usize);
    for &i in order {
        let (w, h) = rects[i];
        if w > width || h > height {
            return None;
        }
        if x + w > width {
            y += shelf_h;
            x = 0;
            shelf_h = 0;
        }
        if y + h > height {
            layer += 1;
            x = 0;
            y = 0;
            shelf_h = 0;
        }
        slots[i] = Slot {
            layer,
            x: x as u32,
            y: y as u32,
        };
        x += w;
        shelf_h = shelf_h.max(h);
        used_h = used_h.max(y + h);
    }
    Some((slots, layer + 1, used_h))
}

/// The shelf order: tallest first, then widest, then by index (the same layout from the same
/// faces).
pub(super) fn tallest_first(rects: &[(usize, usize)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..rects.len()).collect();
    order.sort_by_key(|&i| {
        (
            std::cmp::Reverse(rects[i].1),
            std::cmp::Reverse(rects[i].0),
            i,
        )
    });
    order
}

/// The packing of `rects` with the fewest texels: (slots, page width, page height, layers).
/// Widths from the widest rectangle to [`MAX_PAGE`] in steps of [`WIDTH_STEP`] are tried;
/// the pages are as tall as their tallest layer's shelves.
pub fn pack(rects: &[(usize, usize)]) -> Option<(Vec<Slot>, usize, usize, u32)> {
    let order = tallest_first(rects);
    let widest = rects.iter().map(|r| r.0).max().unwrap_or(1);
    let mut best: Option<(Vec<Slot>, usize, usize, u32)> = None;
    let mut width = widest.div_ceil(WIDTH_STEP) * WIDTH_STEP;
    while width <= MAX_PAGE {
        if let Some((slots, layers, used_h)) = shelves(rects, &order, width, MAX_PAGE) {
            let h = used_h.max(1);
            let texels = width as u64 * h as u64 * layers as u64;
            let better = best
                .as_ref()
                .is_none_or(|b| texels < b.1 as u64 * b.2 as u64 * b.3 as u64);
            if better {
                best = Some((slots, width, h, layers));
            }
        }
        width += WIDTH_STEP;
    }
    best
}

/// The page kind of a per-class kind.
fn paged(kind: ArrayKind) -> Option<ArrayKind> {
    match kind {
        ArrayKind::Cell => Some(ArrayKind::CellPages),
        ArrayKind::Corner => Some(ArrayKind::CornerPages),
        ArrayKind::Bordered => Some(ArrayKind::BorderedPages),
        _ => None,
    }
}

/// Why the faces do not fit pages.
#[derive(Debug, Clone, PartialEq)]
pub struct TooLarge {
    pub face: usize,
    pub width: usize,
    pub height: usize,
}

/// For a page array: the bytes of its faces' level 0 and of their other levels (the rest of
/// the array is the packing's gaps). `None` for any other array.
pub fn face_bytes(a: &TextureArray, plan: &Plan) -> Option<(u64, u64)> {
    let levels_of = |c: &crate::plan::ResClass| -> (usize, usize, u32) {
        let (w, h) = (c.res.u(), c.res.v());
        match a.kind {
            ArrayKind::CornerPages => (w + 1, h + 1, c.corner_levels),
            ArrayKind::BorderedPages => (w + 2, h + 2, c.bordered_levels),
            _ => (w, h, c.levels),
        }
    };
    if !matches!(
        a.kind,
        ArrayKind::CellPages | ArrayKind::CornerPages | ArrayKind::BorderedPages
    ) {
        return None;
    }
    let bpp = a.format.bytes() as u64;
    let (mut own, mut rest) = (0u64, 0u64);
    for c in &plan.classes {
        let (w, h, levels) = levels_of(c);
        let sizes = level_sizes(w, h, levels);
        let n = c.faces.len() as u64;
        own += n * (sizes[0].0 * sizes[0].1) as u64 * bpp;
        rest += n * sizes[1..].iter().map(|&(x, y)| (x * y) as u64).sum::<u64>() * bpp;
    }
    Some((own, rest))
}

/// Moves the per-class arrays of `arrays` into pages: returns the new arrays (page arrays in
/// place of the class arrays of each paged kind; one-arrays dropped — coverage comes from the
/// rectangles — and the naive pages made one array) and the page tables.
pub fn repack(
    arrays: Vec<TextureArray>,
    set: &FaceSet,
    plan: &Plan,
) -> Result<(Vec<TextureArray>, Vec<Table>), TooLarge> {
    let mut out = Vec::new();
    let mut tables = Vec::new();
    let mut classes: Vec<TextureArray> = Vec::new();
    let mut naive: Vec<TextureArray> = Vec::new();
    for a in arrays {
        match a.kind {
            k if paged(k).is_some() => classes.push(a),
            k if k.is_one() => {}
            ArrayKind::Page => naive.push(a),
            _ => out.push(a),
        }
    }
    for kind in [ArrayKind::Corner, ArrayKind::Cell, ArrayKind::Bordered] {
        let of_kind: Vec<&TextureArray> = classes.iter().filter(|a| a.kind == kind).collect();
        if of_kind.is_empty() {
            continue;
        }
        let page_kind = paged(kind).unwrap_or(ArrayKind::CellPages);
        // Per face: its class array, level sizes, offsets, rectangle.
        let n = plan.faces.len();
        let mut geo = Vec::with_capacity(n);
        for (f, p) in plan.faces.iter().enumerate() {
            let a = of_kind
                .iter()
                .find(|a| a.class == Some(p.class))
                .copied()
                .expect("every class has an array of each kind encoded");
            let sizes = level_sizes(a.width as usize, a.height as usize, a.levels.len() as u32);
            let (offs, rect) = level_offsets(&sizes);
            if rect.0 > MAX_PAGE || rect.1 > MAX_PAGE {
                return Err(TooLarge {
                    face: f,
                    width: rect.0,
                    height: rect.1,
                });
            }
            geo.push((a, sizes, offs, rect));
        }
        let rects: Vec<(usize, usize)> = geo.iter().map(|g| g.3).collect();
        let (slots, w, h, layers) = pack(&rects).ok_or(TooLarge {
            face: 0,
            width: rects.iter().map(|r| r.0).max().unwrap_or(0),
            height: rects.iter().map(|r| r.1).max().unwrap_or(0),
        })?;
        let fmt = of_kind[0].format;
        let bpp = fmt.bytes();
        let mut page = TextureArray::new(
            format!("{}_{w}x{h}", page_kind.name()),
            page_kind,
            None,
            fmt,
            w,
            h,
            layers as usize,
            1,
        );
        let dst = &mut page.levels[0];
        for (f, ((a, sizes, offs, _), slot)) in geo.iter().zip(&slots).enumerate() {
            let slice = plan.faces[f].slice as usize;
            for (l, (&(lw, lh), &(ox, oy))) in sizes.iter().zip(offs).enumerate() {
                let src = &a.levels[l][slice * lw * lh * bpp..(slice + 1) * lw * lh * bpp];
                for row in 0..lh {
                    let y = slot.y as usize + oy + row;
                    let x = slot.x as usize + ox;
                    let d = ((slot.layer as usize * h + y) * w + x) * bpp;
                    dst[d..d + lw * bpp]
                        .copy_from_slice(&src[row * lw * bpp..(row + 1) * lw * bpp]);
                }
            }
        }
        let records: Vec<PageRecord> = slots
            .iter()
            .zip(&geo)
            .zip(plan.faces.iter().zip(&set.faces))
            .map(|((s, g), (p, face))| PageRecord {
                layer: s.layer as u16,
                x: s.x as u16,
                y: s.y as u16,
                levels: g.1.len() as u8,
                flags: super::tables::face_flags_of(face),
                ulog2: p.res.ulog2 as u8,
                vlog2: p.res.vlog2 as u8,
            })
            .collect();
        tables.push(match kind {
            ArrayKind::Corner => Table::of(
                &records
                    .iter()
                    .map(|&r| CornerPageRecord(r))
                    .collect::<Vec<_>>(),
            ),
            ArrayKind::Bordered => Table::of(
                &records
                    .iter()
                    .map(|&r| BorderedPageRecord(r))
                    .collect::<Vec<_>>(),
            ),
            _ => Table::of(&records),
        });
        out.push(page);
    }
    if let Some(first) = naive.first() {
        let (w, h, fmt) = (first.width, first.height, first.format);
        let levels = first.levels.len() as u32;
        let mut all = TextureArray::new(
            format!("{}_{w}x{h}", ArrayKind::NaivePages.name()),
            ArrayKind::NaivePages,
            None,
            fmt,
            w as usize,
            h as usize,
            naive.len(),
            levels,
        );
        for (l, level) in all.levels.iter_mut().enumerate() {
            let per = level.len() / naive.len();
            for (p, page) in naive.iter().enumerate() {
                level[p * per..(p + 1) * per].copy_from_slice(&page.levels[l]);
            }
        }
        out.push(all);
    }
    Ok((out, tables))
}
