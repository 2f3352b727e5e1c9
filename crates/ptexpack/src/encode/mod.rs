//! Stage **encode** (DESIGN §2, §4): turns the face set and the plan into what each runtime
//! reads — texture arrays per resolution class (in memory: format, size, layers, level bytes)
//! and little-endian tables with their field layouts. Only what the runtimes asked for is
//! made; the cell-centred arrays are shared by discard-plain and traverse, which need the same
//! data. Faces are encoded in parallel, in batches, each face into its own slices of a batch's
//! buffers, which go to a [`LevelSink`] (to the KTX2 files, or kept in memory by [`encode`]:
//! one code path), so the result does not depend on the thread count.
//!
//! * `array`: the arrays' layout (kinds, shapes, a face's slices);
//! * [`atlas`]: the atlas runtime's unwrap and its baked array;
//! * `band`: the banded runtime's shared edge functions, texture and table (docs/output-format.md §7);
//! * [`bc`]: block compression of the arrays and the boundary agreement under it;
//! * `bordered`: the bordered arrays (§4.4) and the diagonal ghosts the mapped levels use;
//! * `corner`: the corner-sampled level 0 and the Purnomo boundary agreement (§4.2);
//! * [`links`]: which edge parts and corners coincide (§3.2, §15.2);
//! * `mips`: box mip chains of cell-centred images;
//! * `naive`: naive atlas pages;
//! * [`pages`]: the page layout (`--layout pages`), made from the class arrays;
//! * `scratch`: per-thread texel buffers reused from face to face;
//! * [`signal`]: cells with neighbour ghosts, the level-0 kernels, mapped box-filtered levels;
//! * `stream`: the batched per-face pass and the [`LevelSink`] its levels go to;
//! * [`tables`]: the per-face tables (faces, traverse, corners, naive rectangles);
//! * `texel`: texel codecs (store, load, what a format holds);
//! * this file: the per-face pass (which arrays a face feeds, the mapped levels' weights),
//!   the passes in order and the runtimes' file lists.

mod array;
pub mod atlas;
mod band;
pub mod bc;
mod bordered;
mod corner;
pub mod links;
mod mips;
mod naive;
pub mod pages;
mod scratch;
pub mod signal;
mod stream;
pub mod tables;
mod texel;

use std::borrow::Cow;
use std::collections::HashMap;

use rayon::prelude::*;

use ptex::format::DataType;

use crate::input::faceset::{Decoder, FaceSet};
use crate::plan::{level_size, Plan, TexelFormat};
use crate::settings::{Runtime, Settings};
use links::Links;
use signal::{planned_cells, AxisMap, AxisWeights, Extended, Px};

pub use array::{ArrayKind, TextureArray};
pub use stream::LevelSink;
pub use tables::{Field, Table};
pub use texel::load;

use band::{BandLayout, FaceBand};
use corner::{edge_len, edge_sample_index, Boundary};
use mips::store_chain;
use stream::{stream_pass1, FirstError, Level0};
use texel::{clamp_unit, store_all};

/// What one runtime reads.
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimeData {
    pub runtime: Runtime,
    /// How its faces lie in its arrays.
    pub layout: format::Layout,
    pub arrays: Vec<String>,
    pub tables: Vec<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Encoded {
    pub arrays: Vec<TextureArray>,
    pub tables: Vec<Table>,
    pub runtimes: Vec<RuntimeData>,
    /// Naive atlas page size (texels per side), when pages were made.
    pub page_size: Option<u32>,
    /// The atlas runtime's unwrap, once [`atlas::bake`] has added its array.
    pub atlas: Option<atlas::AtlasBake>,
}

impl Encoded {
    pub fn array(&self, name: &str) -> Option<&TextureArray> {
        self.arrays.iter().find(|a| a.name == name)
    }
    pub fn table(&self, name: &str) -> Option<&Table> {
        self.tables.iter().find(|t| t.name == name)
    }
    /// The arrays of `kind`, in class order.
    pub fn arrays_of(&self, kind: ArrayKind) -> impl Iterator<Item = &TextureArray> {
        self.arrays.iter().filter(move |a| a.kind == kind)
    }
}

/// The slices of one face in each array set it is written to (one entry per level).
#[derive(Default)]
struct Targets<'a> {
    corner: Vec<&'a mut [u8]>,
    cell: Vec<&'a mut [u8]>,
    bordered: Vec<&'a mut [u8]>,
}

struct Ctx<'a> {
    set: &'a FaceSet,
    plan: &'a Plan,
    dec: Decoder,
    links: Links,
    settings: &'a Settings,
    alpha_one: bool,
    /// The source holds integers, i.e. values in [0, 1] (premultiplied colour included).
    unit_range: bool,
    /// Mapped-level weights by (layout, cells, level texels): the same for every face of a
    /// class (and set of linked sides), so made once (they were a per-face, per-level cost).
    weights: HashMap<(Layout, usize, usize), AxisWeights>,
    /// Every edge's chain, when the banded runtime is made.
    band: Option<BandLayout>,
}

/// What pass 1 keeps of a face for the agreements after it (O(perimeter)).
#[derive(Default)]
pub(super) struct Kept {
    /// The corner-sampled edges (discard).
    pub(super) corner: Option<Boundary>,
    /// The face's signal at its edges' chain samples (banded).
    pub(super) band: Option<FaceBand>,
}

/// Which mapped levels an axis's weights are for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Layout {
    /// Corner-sampled (§4.2). Texel 0's box is centred half a fine cell inside the face and
    /// reaches exactly as far beyond it (at every level); where a neighbour lies beyond, it
    /// takes the neighbour's signal from the ghosts, so that the edge texel is the signal
    /// filtered around its own centre. Clipped to the face, the box's centre moved a quarter
    /// cell inward, and the divided lookup, flat from that texel out to the edge, read the
    /// signal ¾ of a cell inside it: level 1 near an edge had 1.8× the error of inside.
    /// On a mesh border the box stops at the face, as the Ptex filters do.
    Corner { open: [bool; 2] },
    /// Bordered: a box reaches past the face's low (`open[0]`) or high (`open[1]`) end
    /// where a neighbour lies beyond it, into the ghost cells (the neighbour's signal), and
    /// stops at the face on a mesh border, where the ghosts are only extrapolations (§4.4).
    Bordered { open: [bool; 2] },
}

impl Layout {
    /// The weights of `len` level texels along an axis of n cells.
    fn weights(self, n: usize, len: usize) -> AxisWeights {
        // The texture's outer texel edges lie at most one cell beyond the face (bordered:
        // s = 0 and 1; corner-sampled: half a cell).
        let beyond = 1.0 / n as f32;
        let (map, open) = match self {
            Layout::Corner { open } => (AxisMap::corner(n), open),
            Layout::Bordered { open } => (AxisMap::bordered(n), open),
        };
        let lo = if open[0] { -beyond } else { 0.0 };
        let hi = if open[1] { 1.0 + beyond } else { 1.0 };
        AxisWeights::within(n, map, len, lo, hi)
    }
}

/// The mapped-level weight tables every class needs.
fn class_weights(
    plan: &Plan,
    corner: bool,
    bordered: bool,
) -> HashMap<(Layout, usize, usize), AxisWeights> {
    let mut m = HashMap::new();
    let open = [[false, false], [false, true], [true, false], [true, true]];
    for c in &plan.classes {
        for n in [c.res.u(), c.res.v()] {
            let mut add = |layout: Layout, size: usize, levels: u32| {
                for l in 1..levels {
                    let len = level_size(size, l);
                    m.entry((layout, n, len))
                        .or_insert_with(|| layout.weights(n, len));
                }
            };
            for open in open {
                if corner {
                    add(Layout::Corner { open }, n + 1, c.corner_levels);
                }
                if bordered {
                    add(Layout::Bordered { open }, n + 2, c.bordered_levels);
                }
            }
        }
    }
    m
}

impl Ctx<'_> {
    /// The weights of one mapped level's axis (from the table, or made here).
    fn axis_weights(&self, layout: Layout, n: usize, len: usize) -> Cow<'_, AxisWeights> {
        match self.weights.get(&(layout, n, len)) {
            Some(w) => Cow::Borrowed(w),
            None => Cow::Owned(layout.weights(n, len)),
        }
    }

    fn encode_face(&self, f: usize, t: &mut Targets<'_>) -> Kept {
        let face = &self.set.faces[f];
        let res = self.plan.faces[f].res;
        let (w, h) = (res.u(), res.v());
        let fmt = self.plan.format;
        let cells = planned_cells(face, &self.dec, res);
        // The edge functions read one ring of ghosts (the width-0 bilinear at the edge); the
        // corner kernels and the borders two.
        let kernels = !t.corner.is_empty() || !t.bordered.is_empty();
        let rings = if kernels { signal::RING } else { 1 };
        let mut ext = (kernels || self.band.is_some()).then(|| {
            Extended::build(
                &self.set.faces,
                &self.dec,
                &self.links,
                f,
                res,
                &cells,
                rings,
            )
        });
        let mut boundary = None;
        let mut band = None;
        if let Some(ext) = &mut ext {
            // Before the corner pass: its diagonal ghosts for the mapped levels replace the
            // extrapolated ones the edge functions' corner values read.
            if self.band.is_some() {
                band = Some(self.band_values(f, ext));
            }
            if !t.corner.is_empty() {
                let grid = self.corner_samples(ext);
                let b: Boundary = [0, 1, 2, 3].map(|e| {
                    (0..=edge_len(res, e))
                        .map(|i| grid[edge_sample_index(res, e, i)])
                        .collect()
                });
                boundary = Some(b);
                store_all(fmt, &grid, self.alpha_one, t.corner[0]);
                scratch::give(grid);
                let (open_u, open_v) = if t.corner.len() > 1 {
                    let linked = [0, 1, 2, 3].map(|e| !self.links.segments[f][e].is_empty());
                    self.diagonal_ghosts(f, ext, linked);
                    ([linked[3], linked[1]], [linked[0], linked[2]])
                } else {
                    ([false; 2], [false; 2])
                };
                for (l, out) in t.corner.iter_mut().enumerate().skip(1) {
                    let (lw, lh) = (level_size(w + 1, l as u32), level_size(h + 1, l as u32));
                    let (wu, wv) = (
                        self.axis_weights(Layout::Corner { open: open_u }, w, lw),
                        self.axis_weights(Layout::Corner { open: open_v }, h, lh),
                    );
                    let mut lv = ext.mapped_level_with(&wu, &wv);
                    if self.unit_range {
                        clamp_unit(&mut lv);
                    }
                    store_all(fmt, &lv, self.alpha_one, out);
                    scratch::give(lv);
                }
            }
            if !t.bordered.is_empty() {
                self.encode_bordered(f, ext, &mut t.bordered);
            }
        }
        if let Some(ext) = ext {
            scratch::give(ext.data);
        }
        if !t.cell.is_empty() {
            store_chain(fmt, cells, w, h, self.alpha_one, &mut t.cell);
        } else {
            scratch::give(cells);
        }
        Kept {
            corner: boundary,
            band,
        }
    }
}

/// The class arrays `settings` asks for, the streamed ones without their level data (they go
/// to the sink), the one-arrays (all 1) held.
fn class_arrays(plan: &Plan, settings: &Settings) -> Vec<TextureArray> {
    let rts = settings.runtime_set();
    let want_corner = rts.contains(&Runtime::Discard);
    let want_cell = rts.iter().any(|r| {
        matches!(
            r,
            Runtime::DiscardPlain | Runtime::Banded | Runtime::Traverse | Runtime::TraverseCorners
        )
    });
    let want_bordered = rts.contains(&Runtime::Bordered);
    let fmt = plan.format;
    let sep = plan.separate_coverage;
    let make = TextureArray::new_streamed;
    let mut arrays = Vec::new();
    for (ci, c) in plan.classes.iter().enumerate() {
        let (w, h, n) = (c.res.u(), c.res.v(), c.faces.len());
        let name = |k: ArrayKind, w: usize, h: usize| format!("{}_c{ci}_{w}x{h}", k.name());
        let ci = Some(ci as u32);
        if want_corner {
            arrays.push(make(
                name(ArrayKind::Corner, w + 1, h + 1),
                ArrayKind::Corner,
                ci,
                fmt,
                w + 1,
                h + 1,
                n,
                c.corner_levels,
            ));
            if sep {
                let mut one = TextureArray::new(
                    name(ArrayKind::CornerOne, w + 1, h + 1),
                    ArrayKind::CornerOne,
                    ci,
                    TexelFormat::R8Unorm,
                    w + 1,
                    h + 1,
                    1,
                    c.corner_levels,
                );
                one.levels.iter_mut().for_each(|l| l.fill(255));
                arrays.push(one);
            }
        }
        if want_cell {
            arrays.push(make(
                name(ArrayKind::Cell, w, h),
                ArrayKind::Cell,
                ci,
                fmt,
                w,
                h,
                n,
                c.levels,
            ));
            if sep {
                let mut one = TextureArray::new(
                    name(ArrayKind::CellOne, w, h),
                    ArrayKind::CellOne,
                    ci,
                    TexelFormat::R8Unorm,
                    w,
                    h,
                    1,
                    c.levels,
                );
                one.levels.iter_mut().for_each(|l| l.fill(255));
                arrays.push(one);
            }
        }
        if want_bordered {
            arrays.push(make(
                name(ArrayKind::Bordered, w + 2, h + 2),
                ArrayKind::Bordered,
                ci,
                fmt,
                w + 2,
                h + 2,
                n,
                c.bordered_levels,
            ));
        }
    }

    arrays
}

/// Bytes of the class arrays' levels `settings` asks for (held or streamed): what a
/// conversion that keeps its arrays in memory holds of them.
pub fn class_array_bytes(plan: &Plan, settings: &Settings) -> u64 {
    class_arrays(plan, settings)
        .iter()
        .map(TextureArray::payload_bytes)
        .sum()
}

/// Encodes every runtime `settings` asks for. `progress` is called once per face done.
pub fn encode(
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
) -> Encoded {
    let mut sink = stream::MemorySink::default();
    match encode_streamed(set, plan, settings, progress, &mut sink) {
        Ok(mut e) => {
            sink.fill(&mut e.arrays);
            e
        }
        // The in-memory sink does not fail (it takes each level's bytes where they belong).
        Err(e) => unreachable!("in-memory encoding failed: {e}"),
    }
}

/// As [`encode`], but the corner-sampled, cell-centred and bordered arrays are not kept: their
/// levels go to `sink` as they are made, once [`LevelSink::open`] has seen the arrays' shapes
/// (those [`TextureArray::streamed`] without level data). Memory holds a few
/// batches of faces and the corner-sampled level 0 (until pass 2 is done), not the arrays.
/// [`encode`] is this into a sink that keeps the bytes, so both give the same bytes.
/// Errors: `open`'s or the sink's first.
pub fn encode_streamed(
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
    sink: &mut dyn LevelSink,
) -> Result<Encoded, crate::output::OutputError> {
    let rts = settings.runtime_set();
    let want_corner = rts.contains(&Runtime::Discard);
    let want_band = rts.contains(&Runtime::Banded);
    let want_bordered = rts.contains(&Runtime::Bordered);
    let fmt = plan.format;
    let sep = plan.separate_coverage;
    let links = Links::build(&set.faces);
    let band = want_band.then(|| BandLayout::build(set, plan, &links));
    if let Some(b) = band.as_ref().filter(|b| b.samples > band::MAX_BAND_SAMPLES) {
        return Err(crate::output::OutputErrorKind::InvalidTexture(format!(
            "the banded runtime's edge functions need {} samples, more than its records \
             address ({}): leave banded out, or lower --max-res",
            b.samples,
            band::MAX_BAND_SAMPLES
        ))
        .into());
    }
    if let Some(b) = &band {
        // The faces' band values are kept through pass 1: on the cache's share of the budget
        // (a quarter), which keeps at least a sixteenth (face id order needs only the faces
        // near the one being encoded).
        let share = settings.memory / 4;
        set.limit_cache(
            share
                .saturating_sub(b.kept_bytes())
                .max(settings.memory / 16),
        );
    }
    let ctx = Ctx {
        set,
        plan,
        dec: Decoder::with_color_space(set.format, settings.color_space),
        links,
        settings,
        alpha_one: !sep,
        unit_range: matches!(set.format.data_type, DataType::U8 | DataType::U16),
        weights: class_weights(plan, want_corner, want_bordered),
        band,
    };

    let mut arrays = class_arrays(plan, settings);
    sink.open(&arrays)?;
    let sink: &dyn LevelSink = sink;
    // Pass 2 needs the corner-sampled level 0 whole, kept from pass 1 where it
    // fits half the memory budget, else made again face by face.
    let l0_bytes: u64 = arrays
        .iter()
        .filter(|a| a.kind == ArrayKind::Corner)
        .map(|a| a.level_len(0) as u64)
        .sum();
    let level0 = if l0_bytes <= settings.memory / 2 {
        Level0::Kept
    } else if sink.can_read() {
        Level0::ReadBack
    } else {
        Level0::Remade
    };
    if level0 == Level0::Kept {
        for a in arrays.iter_mut().filter(|a| a.kind == ArrayKind::Corner) {
            a.levels[0] = stream::zeroed_large(a.level_len(0));
        }
    }

    // Pass 1: every face into its slices; the corner-sampled edges are kept for pass 2.
    let errors = FirstError::default();
    let kept: Vec<Kept> = stream_pass1(&ctx, &mut arrays, sink, &errors, progress, level0);
    let (boundaries, band_values): (Vec<Option<Boundary>>, Vec<Option<FaceBand>>) =
        kept.into_iter().map(|k| (k.corner, k.band)).unzip();
    if errors.failed() {
        return Err(errors.into_result().err().unwrap_or_else(|| {
            crate::output::OutputErrorKind::InvalidTexture("lost write error".into()).into()
        }));
    }

    // Pass 2: the agreed boundary samples of the corner-sampled level 0.
    if want_corner {
        let vals = ctx.group_values(&boundaries);
        for (i, a) in arrays.iter_mut().enumerate() {
            if a.kind != ArrayKind::Corner {
                continue;
            }
            let class = &plan.classes[a.class.unwrap_or(0) as usize];
            let lb = a.level_len(0) / a.layers as usize;
            // Read back or made again, agreed and written a few MB at a time.
            let per_chunk = ((4 << 20) / lb).max(1);
            let agree = |k: usize, chunk: &mut [u8]| {
                if errors.failed() {
                    return;
                }
                let offset = (k * per_chunk * lb) as u64;
                if level0 == Level0::ReadBack {
                    if let Err(e) = sink.get(i, 0, offset, chunk) {
                        errors.fail((i, 0, offset), e);
                        return;
                    }
                }
                for (j, buf) in chunk.chunks_exact_mut(lb).enumerate() {
                    let f = class.faces[k * per_chunk + j] as usize;
                    if level0 == Level0::Remade {
                        ctx.corner_level0(f, buf);
                    }
                    ctx.store_agreed(f, &boundaries, &vals, buf);
                }
                errors.put(sink, i, 0, offset, chunk);
            };
            if level0 == Level0::Kept {
                // Agreed in place, then handed to the sink whole (a sink in memory keeps
                // this buffer rather than a copy).
                let mut l0 = std::mem::take(&mut a.levels[0]);
                l0.par_chunks_mut(lb)
                    .zip(&class.faces)
                    .for_each(|(buf, &f)| ctx.store_agreed(f as usize, &boundaries, &vals, buf));
                if let Err(e) = sink.put_level(i, 0, l0) {
                    errors.fail((i, 0, 0), e);
                }
            } else {
                let faces = class.faces.len();
                (0..faces.div_ceil(per_chunk))
                    .into_par_iter()
                    .for_each(|k| {
                        let m = per_chunk.min(faces - k * per_chunk);
                        agree(k, &mut vec![0u8; m * lb]);
                    });
            }
        }
        errors.into_result()?;
    }

    // The banded runtime's edge functions, from every face's values along its edges.
    let band_tex = ctx
        .band
        .as_ref()
        .map(|b| b.texture(&band_values, &ctx.links, fmt, !sep, ctx.unit_range));

    // Naive pages.
    let mut page_size = None;
    let mut rects = Vec::new();
    if rts.contains(&Runtime::Naive) {
        let (p, placed) = tables::pack_pages(plan);
        page_size = Some(p as u32);
        arrays.extend(naive::pages(&ctx, &placed, p));
        rects = placed;
    }

    // Tables and the runtimes' file lists.
    let mut tabs = vec![tables::faces_table(set, plan)];
    if rts
        .iter()
        .any(|r| matches!(r, Runtime::Traverse | Runtime::TraverseCorners))
    {
        tabs.push(tables::traverse_table(set, plan, &ctx.links));
    }
    if rts.contains(&Runtime::TraverseCorners) {
        tabs.push(tables::corners_table(set, plan, &ctx.links));
    }
    if rts.contains(&Runtime::Naive) {
        tabs.push(tables::rects_table(&rects));
    }
    if let (Some(b), Some(t)) = (&ctx.band, &band_tex) {
        tabs.push(b.table(set, plan, t, &band_values, fmt, !sep));
    }
    drop(band_values);
    if let Some(t) = band_tex {
        arrays.push(t.array);
    }
    let names = |k: &[ArrayKind]| -> Vec<String> {
        arrays
            .iter()
            .filter(|a| k.contains(&a.kind))
            .map(|a| a.name.clone())
            .collect()
    };
    let runtimes = rts
        .iter()
        .map(|&r| {
            let (a, t): (Vec<String>, Vec<&str>) = match r {
                Runtime::Discard => (
                    names(&[ArrayKind::Corner, ArrayKind::CornerOne]),
                    vec!["faces"],
                ),
                Runtime::DiscardPlain => {
                    (names(&[ArrayKind::Cell, ArrayKind::CellOne]), vec!["faces"])
                }
                // Premultiplied colour through clamp-to-edge: no coverage arrays.
                Runtime::Banded => (names(&[ArrayKind::Cell, ArrayKind::Band]), vec!["bands"]),
                Runtime::Traverse => (
                    names(&[ArrayKind::Cell, ArrayKind::CellOne]),
                    vec!["traverse"],
                ),
                Runtime::TraverseCorners => (
                    names(&[ArrayKind::Cell, ArrayKind::CellOne]),
                    vec!["traverse", "corners"],
                ),
                Runtime::Bordered => (names(&[ArrayKind::Bordered]), vec!["faces"]),
                Runtime::Naive => (names(&[ArrayKind::Page]), vec!["naive_rects"]),
                // Baked after encoding ([`atlas::bake`]): it can fail, encoding cannot.
                Runtime::Atlas => (Vec::new(), Vec::new()),
            };
            RuntimeData {
                runtime: r,
                layout: format::Layout::Classes,
                arrays: a,
                tables: t.into_iter().map(String::from).collect(),
            }
        })
        .collect();
    Ok(Encoded {
        arrays,
        tables: tabs,
        runtimes,
        page_size,
        atlas: None,
    })
}

impl Encoded {
    /// Moves every per-face runtime to the page layout ([`pages`]): the class arrays become
    /// page arrays (the one-arrays go: in pages the runtimes know a face's coverage from its
    /// rectangle), the naive pages one array, and each runtime reads its layout's page table
    /// in place of `faces`.
    pub fn into_pages(&mut self, set: &FaceSet, plan: &Plan) -> Result<(), pages::TooLarge> {
        use format::manifest::{BorderedPageRecord, CornerPageRecord, PageRecord, Record};
        let (arrays, tables) = pages::repack(std::mem::take(&mut self.arrays), set, plan)?;
        self.arrays = arrays;
        self.tables.retain(|t| t.name != "faces");
        self.tables.extend(tables);
        let names = |k: &[ArrayKind]| -> Vec<String> {
            self.arrays
                .iter()
                .filter(|a| k.contains(&a.kind))
                .map(|a| a.name.clone())
                .collect()
        };
        for rd in &mut self.runtimes {
            let (arrays, tables): (Vec<String>, Vec<&str>) = match rd.runtime {
                Runtime::Discard => (
                    names(&[ArrayKind::CornerPages]),
                    vec![CornerPageRecord::TABLE],
                ),
                Runtime::DiscardPlain => (names(&[ArrayKind::CellPages]), vec![PageRecord::TABLE]),
                Runtime::Banded => (
                    names(&[ArrayKind::CellPages, ArrayKind::Band]),
                    vec![PageRecord::TABLE, "bands"],
                ),
                Runtime::Traverse => (
                    names(&[ArrayKind::CellPages]),
                    vec![PageRecord::TABLE, "traverse"],
                ),
                Runtime::TraverseCorners => (
                    names(&[ArrayKind::CellPages]),
                    vec![PageRecord::TABLE, "traverse", "corners"],
                ),
                Runtime::Bordered => (
                    names(&[ArrayKind::BorderedPages]),
                    vec![BorderedPageRecord::TABLE],
                ),
                Runtime::Naive => (names(&[ArrayKind::NaivePages]), vec!["naive_rects"]),
                // Its own one texture, untouched.
                Runtime::Atlas => continue,
            };
            rd.layout = format::Layout::Pages;
            rd.arrays = arrays;
            rd.tables = tables.into_iter().map(String::from).collect();
        }
        Ok(())
    }
}
