//! The page layout (`--layout pages`, docs/output-format.md §5), read back from the written
//! files: on the every-class grid (64 faces, one in each resolution class 1..128 × 1..128,
//! with alpha) every face's every level lies in its page rectangle exactly as the per-class
//! conversion stores it (bit-exact, the levels placed as the page table's record says),
//! inside the page, overlapping no other face; each runtime lists at most two textures; and
//! the manifest says which layout each runtime uses.

use format::manifest::{BorderedPageRecord, CornerPageRecord, PageRecord, Record};
use format::Layout;
use ptexpack::convert::Converted;
use ptexpack::encode::ArrayKind;
use ptexpack::settings::Runtime;
use testkit::Scratch;

use crate::common::*;

const PAGED: [Runtime; 6] = [
    Runtime::Discard,
    Runtime::DiscardPlain,
    Runtime::Banded,
    Runtime::Traverse,
    Runtime::Bordered,
    Runtime::Naive,
];

fn convert(ptx: &std::path::Path, layout: Layout) -> Converted {
    let mut s = settings(None, ptx.to_path_buf(), &PAGED);
    s.layout = layout;
    run(&s)
}

/// The level sizes of a face of 2^u × 2^v in a layout kind (max(1, n >> l)).
fn level_size(kind: ArrayKind, log2: u8, l: usize) -> usize {
    let extra = match kind {
        ArrayKind::CornerPages => 1,
        ArrayKind::BorderedPages => 2,
        _ => 0,
    };
    (((1usize << log2) + extra) >> l).max(1)
}

#[test]
fn every_faces_levels_lie_in_its_page_rectangle_as_the_classes_store_them() {
    let dir = Scratch::new("pages-grid");
    let ptx = testkit::source::write_class_grid(dir.path());
    let classes = convert(&ptx, Layout::Classes);
    let pages = convert(&ptx, Layout::Pages);
    assert_eq!(classes.plan.classes.len(), 64, "the grid has every class");
    for (class_kind, page_kind, table) in [
        (ArrayKind::Cell, ArrayKind::CellPages, PageRecord::TABLE),
        (
            ArrayKind::Corner,
            ArrayKind::CornerPages,
            CornerPageRecord::TABLE,
        ),
        (
            ArrayKind::Bordered,
            ArrayKind::BorderedPages,
            BorderedPageRecord::TABLE,
        ),
    ] {
        let t = pages.encoded.table(table);
        let records: Vec<PageRecord> = match page_kind {
            ArrayKind::CornerPages => t
                .and_then(|t| t.records::<CornerPageRecord>())
                .map(|r| r.into_iter().map(|r| r.0).collect()),
            ArrayKind::BorderedPages => t
                .and_then(|t| t.records::<BorderedPageRecord>())
                .map(|r| r.into_iter().map(|r| r.0).collect()),
            _ => t.and_then(|t| t.records::<PageRecord>()),
        }
        .unwrap_or_else(|| panic!("a {table} table"));
        assert_eq!(records.len(), 64);
        let mut of_kind = pages.encoded.arrays_of(page_kind);
        let page = of_kind
            .next()
            .unwrap_or_else(|| panic!("a {page_kind} array"));
        assert!(of_kind.next().is_none(), "one {page_kind} array");
        assert_eq!(page.levels.len(), 1, "pages have one level");
        let (pw, ph) = (page.width as usize, page.height as usize);
        let b = page.format.bytes();
        let mut owner = vec![u32::MAX; pw * ph * page.layers as usize];
        for (f, r) in records.iter().enumerate() {
            let res = classes.plan.faces[f].res;
            assert_eq!(
                (r.ulog2 as i8, r.vlog2 as i8),
                (res.ulog2, res.vlog2),
                "face {f}"
            );
            let a = array_of(&classes, class_kind, f);
            assert_eq!(r.levels as usize, a.levels.len(), "face {f}: levels");
            let (w0, h0) = (
                level_size(page_kind, r.ulog2, 0),
                level_size(page_kind, r.vlog2, 0),
            );
            // Levels 1.. in a row under level 0 (at least as wide as tall), else a column.
            let row = r.ulog2 >= r.vlog2;
            let mut along = 0;
            for l in 0..a.levels.len() {
                let (lw, lh) = (
                    level_size(page_kind, r.ulog2, l),
                    level_size(page_kind, r.vlog2, l),
                );
                assert_eq!((lw, lh), a.level_dims(l));
                let (ox, oy) = match (l, row) {
                    (0, _) => (0, 0),
                    (_, true) => (along, h0),
                    (_, false) => (w0, along),
                };
                if l > 0 {
                    along += if row { lw } else { lh };
                }
                let want = face_image(&classes, class_kind, f, l);
                for y in 0..lh {
                    for x in 0..lw {
                        let (px, py) = (r.x as usize + ox + x, r.y as usize + oy + y);
                        assert!(
                            px < pw && py < ph,
                            "face {f} level {l}: ({px}, {py}) outside the {pw}x{ph} page"
                        );
                        let t = (r.layer as usize * ph + py) * pw + px;
                        assert_eq!(
                            owner[t],
                            u32::MAX,
                            "face {f} level {l}: texel ({px}, {py}) is face {}'s",
                            owner[t]
                        );
                        owner[t] = f as u32;
                        assert_eq!(
                            &page.levels[0][t * b..(t + 1) * b],
                            want.raw_at(x, y),
                            "{page_kind}: face {f} level {l} texel ({x}, {y})"
                        );
                    }
                }
            }
        }
        // The packing wastes little: the faces' texels over the page's.
        let used = owner.iter().filter(|&&o| o != u32::MAX).count();
        let fill = used as f64 / owner.len() as f64;
        assert!(fill > 0.6, "{page_kind}: pages {:.0}% full", 100.0 * fill);
    }
    // No one-arrays: coverage comes from the rectangles.
    assert_eq!(
        pages
            .encoded
            .arrays
            .iter()
            .filter(|a| a.kind.is_one())
            .count(),
        0
    );
    // Every runtime reads at most two textures (banded: its page array and band array).
    for rd in &pages.encoded.runtimes {
        assert_eq!(rd.layout, Layout::Pages, "{}", rd.runtime);
        assert!(rd.arrays.len() <= 2, "{}: {:?}", rd.runtime, rd.arrays);
    }
}
