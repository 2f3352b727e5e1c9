//! Stage **encode** (DESIGN §2, §4): turns the face set and the plan into what each runtime
//! reads — texture arrays per resolution class (in memory: format, size, layers, level bytes)
//! and little-endian tables with their field layouts. Only what the runtimes asked for is
//! made; the cell-centred arrays are shared by discard-plain and traverse, which need the same
//! data. Faces are encoded in parallel straight into their array slices, so the result does
//! not depend on the thread count.
//!
//! * [`bc`]: block compression of the arrays and the boundary agreement under it;
//! * [`links`]: which edge parts and corners coincide (§3.2, §15.2);
//! * [`signal`]: cells with neighbour ghosts, the level-0 kernels, mapped box-filtered levels;
//! * [`tables`]: the per-face tables (faces, traverse, corners, naive rectangles);
//! * this file: texel storage, mip chains, the Purnomo boundary agreement (§4.2), bordered
//!   copies, naive pages.

pub mod atlas;
pub mod bc;
pub mod links;
mod scratch;
pub mod signal;
pub mod tables;

use std::borrow::Cow;
use std::collections::HashMap;

use rayon::prelude::*;

use crate::faceset::{Decoder, FaceSet};
use crate::plan::{full_levels, level_size, Plan, TexelFormat};
use crate::ptex::format::{DataType, Res};
use crate::ptex::utils::f32_to_half;
use crate::settings::{Runtime, Settings};
use links::Links;
use signal::{box_average, planned_cells, AxisMap, AxisWeights, Extended, Px};

pub use tables::{Field, Table};

/// What a texture array holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ArrayKind {
    /// Corner-sampled level 0 ((2^u+1) × (2^v+1)), mapped levels: discard.
    Corner,
    /// Cell-centred 2^u × 2^v with box mips: discard-plain, traverse.
    Cell,
    /// (2^u+2) × (2^v+2) with one-texel neighbour borders: bordered.
    Bordered,
    /// One slice of ones per class (coverage where A holds a real alpha).
    CornerOne,
    CellOne,
    /// Naive atlas pages (faces edge to edge).
    Page,
    /// The conventional UV atlas (xatlas unwrap, padded charts): atlas.
    Atlas,
}

impl ArrayKind {
    pub fn name(self) -> &'static str {
        match self {
            ArrayKind::Corner => "corner",
            ArrayKind::Cell => "cell",
            ArrayKind::Bordered => "bordered",
            ArrayKind::CornerOne => "corner-one",
            ArrayKind::CellOne => "cell-one",
            ArrayKind::Page => "page",
            ArrayKind::Atlas => "atlas",
        }
    }
}

/// A 2D texture array with its whole mip chain, in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureArray {
    /// File stem, unique within the output.
    pub name: String,
    pub kind: ArrayKind,
    /// Resolution class (`None` for naive pages).
    pub class: Option<u32>,
    pub format: TexelFormat,
    pub width: u32,
    pub height: u32,
    pub layers: u32,
    /// Level l: every layer's level-l image, layer after layer, v-major rows (row 0 = v 0).
    /// Empty (one empty vector per level) when [`streamed`](Self::streamed).
    pub levels: Vec<Vec<u8>>,
    /// The levels went to a [`LevelSink`] ([`encode_streamed`]) and are not held here.
    pub streamed: bool,
}

impl TextureArray {
    pub fn level_dims(&self, l: usize) -> (usize, usize) {
        (
            level_size(self.width as usize, l as u32),
            level_size(self.height as usize, l as u32),
        )
    }
    /// Bytes of level `l` (all layers), held or streamed.
    pub fn level_len(&self, l: usize) -> usize {
        let (w, h) = self.level_dims(l);
        w * h * self.layers as usize * self.format.bytes()
    }
    pub fn payload_bytes(&self) -> u64 {
        (0..self.levels.len())
            .map(|l| self.level_len(l) as u64)
            .sum()
    }
    /// Texel (x, y) of `layer` at level `l` as f32 (channels of the format).
    pub fn texel(&self, l: usize, layer: usize, x: usize, y: usize) -> Px {
        let (w, h) = self.level_dims(l);
        let b = self.format.bytes();
        let o = ((layer * h + y) * w + x) * b;
        load(self.format, &self.levels[l][o..o + b])
    }
    #[allow(clippy::too_many_arguments)]
    fn new(
        name: String,
        kind: ArrayKind,
        class: Option<u32>,
        format: TexelFormat,
        w: usize,
        h: usize,
        layers: usize,
        levels: u32,
    ) -> Self {
        let mut a = Self::new_streamed(name, kind, class, format, w, h, layers, levels);
        a.levels = (0..levels)
            .map(|l| vec![0u8; level_size(w, l) * level_size(h, l) * layers * format.bytes()])
            .collect();
        a.streamed = false;
        a
    }

    /// The same array without its level data: streamed to a [`LevelSink`].
    #[allow(clippy::too_many_arguments)]
    fn new_streamed(
        name: String,
        kind: ArrayKind,
        class: Option<u32>,
        format: TexelFormat,
        w: usize,
        h: usize,
        layers: usize,
        levels: u32,
    ) -> Self {
        Self {
            name,
            kind,
            class,
            format,
            width: w as u32,
            height: h as u32,
            layers: layers as u32,
            levels: vec![Vec::new(); levels as usize],
            streamed: true,
        }
    }
}

/// Where [`encode_streamed`] puts the level data of the corner-sampled, cell-centred and
/// bordered arrays: `put(array, level, offset, bytes)` places `bytes` at byte `offset` of level
/// `level` of the array at index `array` of [`Encoded::arrays`]. Each byte of every streamed
/// level is put once, in no particular order, from several threads — except, where the
/// corner-sampled level 0 does not fit the memory budget and the sink [`can_read`]
/// (Self::can_read), that level: put as made, read back after the boundary agreement and put
/// again with its edges agreed.
pub trait LevelSink: Sync {
    /// Called once, before any `put`, with every array (those streamed without level data).
    fn open(&mut self, arrays: &[TextureArray]) -> Result<(), crate::output::OutputError>;
    fn put(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        bytes: &[u8],
    ) -> Result<(), crate::output::OutputError>;
    /// Whether [`get`](Self::get) reads back what was put.
    fn can_read(&self) -> bool {
        false
    }
    /// Fills `buf` with the bytes put at (array, level, offset).
    fn get(
        &self,
        _array: usize,
        _level: usize,
        _offset: u64,
        _buf: &mut [u8],
    ) -> Result<(), crate::output::OutputError> {
        Err(
            crate::output::OutputErrorKind::InvalidTexture("the sink cannot read back".into())
                .into(),
        )
    }
}

/// Where pass 2 of a streamed encoding finds the corner-sampled level 0 (§4.2) whose edges
/// it agrees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Level0 {
    /// Kept in memory from pass 1 (it fits half the memory budget).
    Kept,
    /// Put in pass 1, read back from the sink.
    ReadBack,
    /// Made again, face by face.
    Remade,
}

/// The first sink error in (array, level, offset) order, so that the error reported does not
/// depend on the thread timing.
#[derive(Default)]
struct FirstError(std::sync::Mutex<Option<(SinkKey, crate::output::OutputError)>>);

/// Where a sink write went: (array, level, byte offset).
type SinkKey = (usize, usize, u64);

impl FirstError {
    fn failed(&self) -> bool {
        self.0.lock().map_or(true, |e| e.is_some())
    }
    fn put(&self, sink: &dyn LevelSink, array: usize, level: usize, offset: u64, bytes: &[u8]) {
        if let Err(e) = sink.put(array, level, offset, bytes) {
            self.fail((array, level, offset), e);
        }
    }
    fn fail(&self, key: SinkKey, e: crate::output::OutputError) {
        if let Ok(mut first) = self.0.lock() {
            if first.as_ref().is_none_or(|(k, _)| key < *k) {
                *first = Some((key, e));
            }
        }
    }
    fn into_result(self) -> Result<(), crate::output::OutputError> {
        match self.0.into_inner() {
            Ok(Some((_, e))) => Err(e),
            Ok(None) => Ok(()),
            Err(p) => p.into_inner().map_or(Ok(()), |(_, e)| Err(e)),
        }
    }
}

/// What one runtime reads.
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimeData {
    pub runtime: Runtime,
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

// ---------------------------------------------------------------------------------------------
// Texel storage

/// Stores one texel; `alpha_one` forces A = 1 (coverage in alpha, exact).
#[inline]
fn store(fmt: TexelFormat, px: Px, alpha_one: bool, out: &mut [u8]) {
    let mut p = px;
    if alpha_one {
        p[3] = 1.0;
    }
    match fmt {
        TexelFormat::Rgba8Unorm => {
            for c in 0..4 {
                out[c] = (p[c].clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
            }
        }
        TexelFormat::Rgba8Srgb => {
            let t = crate::srgb::tables();
            for c in 0..3 {
                out[c] = t.encode(p[c]);
            }
            out[3] = (p[3].clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
        }
        TexelFormat::R8Unorm => out[0] = (p[0].clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
        TexelFormat::Rgba16Float => {
            for c in 0..4 {
                // Finite in, finite out: clamp to the largest half.
                let v = if p[c].is_finite() {
                    p[c].clamp(-65504.0, 65504.0)
                } else {
                    0.0
                };
                out[2 * c..2 * c + 2].copy_from_slice(&f32_to_half(v).to_le_bytes());
            }
        }
        TexelFormat::Rgba32Float => {
            for c in 0..4 {
                let v = if p[c].is_finite() { p[c] } else { 0.0 };
                out[4 * c..4 * c + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        // Grey: R is the value (the decoder replicates one colour channel to R, G, B), G the
        // alpha role.
        TexelFormat::Rg8Unorm => {
            out[0] = unorm8(p[0]);
            out[1] = unorm8(p[3]);
        }
        TexelFormat::Rg16Float => {
            for (k, c) in [0, 3].into_iter().enumerate() {
                let v = if p[c].is_finite() {
                    p[c].clamp(-65504.0, 65504.0)
                } else {
                    0.0
                };
                out[2 * k..2 * k + 2].copy_from_slice(&f32_to_half(v).to_le_bytes());
            }
        }
        TexelFormat::Rg32Float => {
            for (k, c) in [0, 3].into_iter().enumerate() {
                let v = if p[c].is_finite() { p[c] } else { 0.0 };
                out[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
    }
}

/// `(x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8` (the unorm store) in operations that vectorise
/// (the saturating float cast does not); equal for every f32, NaN included (checked
/// exhaustively). max/min give the clamp's values and take NaN to 0 as the cast did; then
/// y ∈ [0.5, 255.5], y + 2^23 holds y rounded to nearest in its low mantissa bits, and one
/// is taken off where that rounded up: the truncation.
#[inline]
#[allow(clippy::manual_clamp)] // clamp keeps NaN; max/min take it to 0, as the cast did
fn unorm8(x: f32) -> u8 {
    const MAGIC: f32 = 8_388_608.0; // 2^23
    let y = x.max(0.0).min(1.0) * 255.0 + 0.5;
    let s = y + MAGIC;
    let n = s.to_bits() as i32 - MAGIC.to_bits() as i32;
    (n - i32::from(s - MAGIC > y)) as u8
}

/// Reads one stored texel back as f32 (R8: in R, others 0, A 1).
pub fn load(fmt: TexelFormat, b: &[u8]) -> Px {
    match fmt {
        TexelFormat::Rgba8Unorm => [0, 1, 2, 3].map(|c| b[c] as f32 / 255.0),
        TexelFormat::Rgba8Srgb => {
            let d = &crate::srgb::tables().decode;
            [
                d[b[0] as usize],
                d[b[1] as usize],
                d[b[2] as usize],
                b[3] as f32 / 255.0,
            ]
        }
        TexelFormat::R8Unorm => [b[0] as f32 / 255.0, 0.0, 0.0, 1.0],
        TexelFormat::Rgba16Float => [0, 1, 2, 3]
            .map(|c| crate::ptex::utils::half_to_f32(u16::from_le_bytes([b[2 * c], b[2 * c + 1]]))),
        TexelFormat::Rgba32Float => [0, 1, 2, 3]
            .map(|c| f32::from_le_bytes([b[4 * c], b[4 * c + 1], b[4 * c + 2], b[4 * c + 3]])),
        TexelFormat::Rg8Unorm => {
            let (v, a) = (b[0] as f32 / 255.0, b[1] as f32 / 255.0);
            [v, v, v, a]
        }
        TexelFormat::Rg16Float => {
            let h = |k: usize| {
                crate::ptex::utils::half_to_f32(u16::from_le_bytes([b[2 * k], b[2 * k + 1]]))
            };
            let (v, a) = (h(0), h(1));
            [v, v, v, a]
        }
        TexelFormat::Rg32Float => {
            let f =
                |k: usize| f32::from_le_bytes([b[4 * k], b[4 * k + 1], b[4 * k + 2], b[4 * k + 3]]);
            let (v, a) = (f(0), f(1));
            [v, v, v, a]
        }
    }
}

/// What the format holds for `p`, read back: [`store`]'s clamp and rounding. The agreed
/// boundary knots are made of these values, so that the finer side of a mixed-resolution edge
/// interpolates exactly what the coarser side stores. Interpolating the unrounded knots let
/// the knots' own rounding (up to half a step at each end) add to the rounding of the finer
/// sample, up to a whole step apart; with stored knots only the finer sample's own rounding
/// (at most half a step) is left. Clamping first matters too: a unorm store clamps, and
/// clamping after a lerp breaks linearity.
fn stored(fmt: TexelFormat, p: Px) -> Px {
    let mut b = [0u8; 16];
    let n = fmt.bytes();
    store(fmt, p, false, &mut b[..n]);
    let q = load(fmt, &b[..n]);
    match fmt {
        // One channel stored; the others are not the format's to round.
        TexelFormat::R8Unorm => [q[0], p[1], p[2], p[3]],
        _ => q,
    }
}

/// Clamps to [0, 1]: for an integer source, whose every value lies there, a reconstruction
/// outside it is wrong by at least the clamp's change, so the clamp only brings it nearer.
/// Needed where a float format would store it as it is: the ghosts beyond a mesh border and
/// the diagonal ones are linear extrapolations, which at a hard 0/1 step reach −1 and 2 (and
/// the kernels and box filters carry that into the samples) while every tap is in range
/// elsewhere.
fn clamp_unit(px: &mut [Px]) {
    for x in px.as_flattened_mut() {
        *x = x.clamp(0.0, 1.0);
    }
}

fn store_all(fmt: TexelFormat, src: &[Px], alpha_one: bool, out: &mut [u8]) {
    // The format test is hoisted out of the texel loop: this is the converter's hottest store.
    match fmt {
        TexelFormat::Rgba8Unorm => {
            // Over the flat channels, so that it vectorises.
            for (o, &x) in out.iter_mut().zip(src.as_flattened()) {
                *o = unorm8(x);
            }
            if alpha_one {
                for o in out.chunks_exact_mut(4) {
                    o[3] = 255;
                }
            }
        }
        TexelFormat::Rgba8Srgb => {
            // The tables fetched once for the whole run of texels.
            let t = crate::srgb::tables();
            for (p, o) in src.iter().zip(out.chunks_exact_mut(4)) {
                o[0] = t.encode(p[0]);
                o[1] = t.encode(p[1]);
                o[2] = t.encode(p[2]);
                o[3] = if alpha_one { 255 } else { unorm8(p[3]) };
            }
        }
        _ => {
            let b = fmt.bytes();
            for (p, o) in src.iter().zip(out.chunks_exact_mut(b)) {
                store(fmt, *p, alpha_one, o);
            }
        }
    }
}

/// One 2×2 box reduction (an axis already at 1 stays).
fn reduce(src: &[Px], w: usize, h: usize) -> (Vec<Px>, usize, usize) {
    let (w2, h2) = ((w / 2).max(1), (h / 2).max(1));
    let (sx, sy) = (w / w2, h / h2);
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

/// A cell-centred image and its box mip chain into `levels`.
fn store_chain(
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

// ---------------------------------------------------------------------------------------------
// The per-face pass

/// The slices of one face in each array set it is written to (one entry per level).
#[derive(Default)]
struct Targets<'a> {
    corner: Vec<&'a mut [u8]>,
    cell: Vec<&'a mut [u8]>,
    bordered: Vec<&'a mut [u8]>,
}

/// The face signal along each edge at the edge's corner-sample positions (t = i/n), kept for
/// the boundary agreement after every face is done.
type Boundary = [Vec<Px>; 4];

fn edge_len(res: Res, e: usize) -> usize {
    if e.is_multiple_of(2) {
        res.u()
    } else {
        res.v()
    }
}

/// Corner-grid index of sample i along edge e (grid (U+1) × (V+1)).
fn edge_sample_index(res: Res, e: usize, i: usize) -> usize {
    let (u, v) = (res.u(), res.v());
    let (x, y) = match e {
        0 => (i, 0),
        1 => (u, i),
        2 => (u - i, v),
        _ => (0, v - i),
    };
    y * (u + 1) + x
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

    /// A face's corner cell (of its planned res) at corner c, from its source texels.
    fn corner_cell(&self, g: usize, c: usize) -> Option<Px> {
        let r = self.plan.faces[g].res;
        let (du, dv) = (1.0 / r.u() as f32, 1.0 / r.v() as f32);
        let (u0, v0) = match c {
            0 => (0.0, 0.0),
            1 => (1.0 - du, 0.0),
            2 => (1.0 - du, 1.0 - dv),
            _ => (0.0, 1.0 - dv),
        };
        box_average(&self.set.faces[g], &self.dec, u0, u0 + du, v0, v0 + dv)
    }

    /// The bordered texel at corner c of face f (§4.4): the diagonal face's corner cell at a
    /// regular valence-4 vertex, else the mean of the other faces' corner cells at that
    /// vertex; `None` where f is alone there.
    fn corner_value(&self, f: usize, c: usize) -> Option<Px> {
        if let Some(d) = self.links.diagonals[f][c] {
            return self.corner_cell(d.face as usize, d.corner as usize);
        }
        let g = &self.links.groups[self.links.corner_group[f][c] as usize];
        let others: Vec<Px> = g
            .members
            .iter()
            .filter(|&&(m, _)| m as usize != f)
            .filter_map(|&(m, mc)| self.corner_cell(m as usize, mc as usize))
            .collect();
        mean(&others)
    }

    /// Face f's bordered array levels (§4.4) from its extended cells. Level 0: the cells, the
    /// ghost ring as the border (the neighbours' texels) and the corner values. Levels ≥ 1
    /// (McDonald & Burley fill every level's border from the neighbours at that level): each
    /// texel box-filters the extended signal over its footprint through the shared mapping,
    /// and the outer texels' footprints reach up to one cell past the face, where the ghosts
    /// hold the neighbour's texels in f's frame (§3.2 rotations, T-junction halves, and a
    /// neighbour of another resolution area-averaged onto f's cells). So across an edge
    /// between faces of one resolution, a texel reaching past the edge and the neighbour's
    /// texel over the same surface hold the same value: at level 1, whose outer texels are
    /// centred on the edges (from level 2 on, floor((2^u+2)/2^L) texels through one mapping
    /// no longer line up across an edge, and each side filters the same signal over its own
    /// footprints). Before, the boxes stopped at the face, so the outer texels of every level
    /// held the face's own texels only. The diagonal ghost blocks are made
    /// as level 0's corners are (see [`diagonal_ghosts`](Self::diagonal_ghosts)) — this
    /// changes `ext`, so it comes last.
    fn encode_bordered(&self, f: usize, ext: &mut Extended, out: &mut [&mut [u8]]) {
        let res = self.plan.faces[f].res;
        let (w, h) = (res.u(), res.v());
        let fmt = self.plan.format;
        let (bw, bh) = (w + 2, h + 2);
        let mut img = scratch::take_empty(bw * bh);
        for j in -1..=h as isize {
            for i in -1..=w as isize {
                img.push(ext.at(i, j));
            }
        }
        for c in 0..4 {
            if let Some(v) = self.corner_value(f, c) {
                let (x, y) = [(0, 0), (bw - 1, 0), (bw - 1, bh - 1), (0, bh - 1)][c];
                img[y * bw + x] = v;
            }
        }
        if self.unit_range {
            clamp_unit(&mut img);
        }
        let Some((first, rest)) = out.split_first_mut() else {
            return;
        };
        store_all(fmt, &img, self.alpha_one, first);
        scratch::give(img);
        if rest.is_empty() {
            return;
        }
        // A side reaches into the ghosts only where a neighbour lies beyond it.
        let linked = [0, 1, 2, 3].map(|e| !self.links.segments[f][e].is_empty());
        self.diagonal_ghosts(f, ext, linked);
        let (open_u, open_v) = ([linked[3], linked[1]], [linked[0], linked[2]]);
        for (l, out) in rest.iter_mut().enumerate() {
            let l = l as u32 + 1;
            let (wu, wv) = (
                self.axis_weights(Layout::Bordered { open: open_u }, w, level_size(bw, l)),
                self.axis_weights(Layout::Bordered { open: open_v }, h, level_size(bh, l)),
            );
            let mut lv = ext.mapped_level_with(&wu, &wv);
            if self.unit_range {
                clamp_unit(&mut lv);
            }
            store_all(fmt, &lv, self.alpha_one, out);
            scratch::give(lv);
        }
    }

    /// Replaces face f's 2 × 2 diagonal ghost blocks, at corners whose both sides are linked,
    /// with what lies beyond the vertex as level 0's corners take it: at a regular valence-4
    /// vertex the diagonal face's source texels area-averaged over each ghost cell's
    /// footprint, carried into the diagonal face's frame by its rotation about the shared
    /// corner; elsewhere (no one face there) the mean of the other faces' corner cells. The
    /// extrapolation [`Extended::build`] leaves there (g(i,j) = g(i,j') + g(i',j) − g(i',j'))
    /// knows nothing of the diagonal face and reaches −1 and 2 at a hard step. Corners with an
    /// open side keep it: the boxes stop at the face there, and the extrapolation is what
    /// level 0's border holds along that side.
    fn diagonal_ghosts(&self, f: usize, ext: &mut Extended, linked: [bool; 4]) {
        let res = self.plan.faces[f].res;
        let (w, h) = (res.u() as isize, res.v() as isize);
        for c in 0..4 {
            // Corner c lies between edges c − 1 and c (§3.2: edge c starts at corner c).
            if !(linked[(c + 3) % 4] && linked[c]) {
                continue;
            }
            let is = if c == 0 || c == 3 {
                [-2, -1]
            } else {
                [w, w + 1]
            };
            let js = if c < 2 { [-2, -1] } else { [h, h + 1] };
            match self.links.diagonals[f][c] {
                Some(d) => {
                    let (cu, cv) = links::corner_uv(c);
                    let (du, dv) = links::corner_uv(d.corner as usize);
                    // Offsets from the shared vertex turn with the frames (a quarter turn
                    // takes (x, y) to (−y, x), §3.2).
                    let to_d = |u: f32, v: f32| {
                        let (mut x, mut y) = (u - cu, v - cv);
                        for _ in 0..d.rot {
                            (x, y) = (-y, x);
                        }
                        (du + x, dv + y)
                    };
                    let g = &self.set.faces[d.face as usize];
                    for j in js {
                        for i in is {
                            let (a0, b0) = to_d(i as f32 / w as f32, j as f32 / h as f32);
                            let (a1, b1) =
                                to_d((i + 1) as f32 / w as f32, (j + 1) as f32 / h as f32);
                            let (u0, u1, v0, v1) = (a0.min(a1), a0.max(a1), b0.min(b1), b0.max(b1));
                            if let Some(p) = box_average(g, &self.dec, u0, u1, v0, v1) {
                                ext.set(i, j, p);
                            }
                        }
                    }
                }
                None => {
                    if let Some(p) = self.corner_value(f, c) {
                        for j in js {
                            for i in is {
                                ext.set(i, j, p);
                            }
                        }
                    }
                }
            }
        }
    }

    /// The corner-sampled level 0 of a face (§4.2) before the boundary agreement.
    fn corner_samples(&self, ext: &Extended) -> Vec<Px> {
        let mut grid = ext.corner_grid(self.settings.reconstruction.weights());
        if self.unit_range {
            clamp_unit(&mut grid);
        }
        grid
    }

    /// Face f's corner-sampled level 0 into `buf` exactly as [`encode_face`](Self::encode_face)
    /// stores it: pass 2 makes it again where keeping every face's level 0 until the
    /// agreement would take more than the memory budget.
    fn corner_level0(&self, f: usize, buf: &mut [u8]) {
        let res = self.plan.faces[f].res;
        let cells = planned_cells(&self.set.faces[f], &self.dec, res);
        let ext = Extended::build(&self.set.faces, &self.dec, &self.links, f, res, &cells);
        let grid = self.corner_samples(&ext);
        store_all(self.plan.format, &grid, self.alpha_one, buf);
        scratch::give(grid);
        scratch::give(ext.data);
        scratch::give(cells);
    }

    fn encode_face(&self, f: usize, t: &mut Targets<'_>) -> Option<Boundary> {
        let face = &self.set.faces[f];
        let res = self.plan.faces[f].res;
        let (w, h) = (res.u(), res.v());
        let fmt = self.plan.format;
        let cells = planned_cells(face, &self.dec, res);
        let mut ext = (!t.corner.is_empty() || !t.bordered.is_empty())
            .then(|| Extended::build(&self.set.faces, &self.dec, &self.links, f, res, &cells));
        let mut boundary = None;
        if let Some(ext) = &mut ext {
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
        boundary
    }

    /// The agreed corner-sample value of every vertex group (§4.2): the mean of the member
    /// faces' signals at that point; a T-junction midpoint on a main-face edge without a
    /// sample there takes the edge's linear interpolation instead.
    fn group_values(&self, b: &[Option<Boundary>]) -> Vec<Option<Px>> {
        let l = &self.links;
        let mut vals: Vec<Option<Px>> = l
            .groups
            .iter()
            .map(|g| {
                let mut sig: Vec<Px> = g
                    .members
                    .iter()
                    .filter_map(|&(f, c)| b[f as usize].as_ref().map(|x| x[c as usize][0]))
                    .collect();
                if let Some((f, e)) = g.t_junction {
                    let n = edge_len(self.plan.faces[f as usize].res, e as usize);
                    if n >= 2 {
                        if let Some(x) = &b[f as usize] {
                            sig.push(x[e as usize][n / 2]);
                        }
                    } else {
                        return None; // filled below
                    }
                }
                mean(&sig).map(|v| stored(self.plan.format, v))
            })
            .collect();
        for (gi, g) in l.groups.iter().enumerate() {
            if let Some((f, e)) = g.t_junction {
                if vals[gi].is_none() {
                    let (f, e) = (f as usize, e as usize);
                    let a = vals[l.corner_group[f][e] as usize];
                    let c = vals[l.corner_group[f][(e + 1) % 4] as usize];
                    if let (Some(a), Some(c)) = (a, c) {
                        // The main face's linear edge between its two stored corners, stored.
                        let m = [0, 1, 2, 3].map(|k| 0.5 * (a[k] + c[k]));
                        vals[gi] = Some(stored(self.plan.format, m));
                    }
                }
            }
        }
        vals
    }

    /// Face f's final edge samples (§4.2): agreed knots at the coarser side's positions, the
    /// finer side's others interpolated linearly between those knots as stored (see
    /// [`stored`]), corners from the vertex groups; on a mesh border the face's own signal.
    #[allow(clippy::needless_range_loop)]
    fn agreed_edges(
        &self,
        f: usize,
        b: &[Option<Boundary>],
        vals: &[Option<Px>],
    ) -> Option<Boundary> {
        let own = b[f].as_ref()?;
        let l = &self.links;
        let res = self.plan.faces[f].res;
        let mut out = own.clone();
        for e in 0..4 {
            let n = edge_len(res, e);
            let end_val = |t: f32| -> Option<Px> {
                if t == 0.0 {
                    vals[l.corner_group[f][e] as usize]
                } else if t == 1.0 {
                    vals[l.corner_group[f][(e + 1) % 4] as usize]
                } else {
                    l.mid_group[f][e].and_then(|g| vals[g as usize])
                }
            };
            for s in &l.segments[f][e] {
                let g = s.face as usize;
                let Some(gb) = b[g].as_ref() else { continue };
                let ng = edge_len(self.plan.faces[g].res, s.edge as usize);
                let na = n as f32 * s.len();
                let nb = ng as f32 * (s.s1 - s.s0).abs();
                // Intervals of the coarser side within the segment (0: neither side has an
                // inner sample, the segment is one linear piece between its ends).
                let knots_n = na.min(nb).floor().max(1.0) as usize;
                let (Some(v0), Some(v1)) = (end_val(s.t0), end_val(s.t1)) else {
                    continue;
                };
                let mut knots = Vec::with_capacity(knots_n + 1);
                knots.push(v0);
                for k in 1..knots_n {
                    let tau = k as f32 / knots_n as f32;
                    let ia = ((s.t0 + tau * s.len()) * n as f32).round() as usize;
                    let ib = ((s.s0 + tau * (s.s1 - s.s0)) * ng as f32).round() as usize;
                    let (pa, pb) = (own[e][ia], gb[s.edge as usize][ib]);
                    let m = [0, 1, 2, 3].map(|c| (pa[c] + pb[c]) * 0.5);
                    knots.push(stored(self.plan.format, m));
                }
                knots.push(v1);
                // The own samples inside the segment (dyadic positions: exact).
                let i0 = (s.t0 * n as f32).ceil() as usize;
                let i1 = (s.t1 * n as f32).floor() as usize;
                for i in i0..=i1.min(n) {
                    let tau = (i as f32 / n as f32 - s.t0) / s.len() * knots_n as f32;
                    let k = (tau.floor() as usize).min(knots_n - 1);
                    let fr = tau - k as f32;
                    let (a, c) = (knots[k], knots[k + 1]);
                    out[e][i] = if fr == 0.0 {
                        a
                    } else {
                        [0, 1, 2, 3].map(|q| a[q] + (c[q] - a[q]) * fr)
                    };
                }
            }
            // Corners always take the vertex value (borders included).
            if let Some(v) = end_val(0.0) {
                out[e][0] = v;
            }
            if let Some(v) = end_val(1.0) {
                out[e][n] = v;
            }
        }
        Some(out)
    }
}

impl Ctx<'_> {
    /// Stores face f's agreed edge samples (pass 2) into its corner-sampled level 0 `buf`.
    fn store_agreed(
        &self,
        f: usize,
        boundaries: &[Option<Boundary>],
        vals: &[Option<Px>],
        buf: &mut [u8],
    ) {
        let Some(edges) = self.agreed_edges(f, boundaries, vals) else {
            return;
        };
        let fmt = self.plan.format;
        let res = self.plan.faces[f].res;
        let b = fmt.bytes();
        for (e, samples) in edges.iter().enumerate() {
            for (i, p) in samples.iter().enumerate() {
                let o = edge_sample_index(res, e, i) * b;
                store(fmt, *p, self.alpha_one, &mut buf[o..o + b]);
            }
        }
    }
}

/// One streamed level of one class array: (array index, level, kind, bytes per slice).
type Part = (usize, usize, ArrayKind, usize);

/// Pass 1 with the levels streamed to `sink`: per class, batches of slices are encoded into
/// reused buffers, each batch written while the next one encodes. The corner-sampled level 0,
/// whose edges pass 2 changes, stays in memory ([`Level0::Kept`]), is written with the rest
/// ([`Level0::ReadBack`]), or goes to a scratch buffer for its boundary only
/// ([`Level0::Remade`]). Returns the boundaries as the in-memory pass.
fn stream_pass1(
    ctx: &Ctx<'_>,
    arrays: &mut [TextureArray],
    sink: &dyn LevelSink,
    errors: &FirstError,
    progress: &(dyn Fn() + Sync),
    level0: Level0,
) -> Vec<Option<Boundary>> {
    let keep_l0 = level0 == Level0::Kept;
    /// Bytes of one batch's buffers.
    const BATCH_BYTES: usize = 16 << 20;
    let plan = ctx.plan;
    let mut boundaries: Vec<Option<Boundary>> = (0..plan.faces.len()).map(|_| None).collect();
    for (ci, class) in plan.classes.iter().enumerate() {
        let n = class.faces.len();
        let find = |k: ArrayKind| {
            arrays
                .iter()
                .position(|a| a.kind == k && a.class == Some(ci as u32) && a.streamed)
        };
        let (ic, il, ib) = (
            find(ArrayKind::Corner),
            find(ArrayKind::Cell),
            find(ArrayKind::Bordered),
        );
        let mut parts: Vec<Part> = Vec::new();
        for i in [ic, il, ib].into_iter().flatten() {
            let a = &arrays[i];
            let first = usize::from(a.kind == ArrayKind::Corner && level0 != Level0::ReadBack);
            for l in first..a.levels.len() {
                parts.push((i, l, a.kind, a.level_len(l) / n));
            }
        }
        if n == 0 || (parts.is_empty() && ic.is_none()) {
            continue;
        }
        let per_slice: usize = parts.iter().map(|p| p.3).sum();
        let batch = (BATCH_BYTES / per_slice.max(1)).clamp(1, n);
        let mut bufs: [Vec<Vec<u8>>; 2] =
            [0, 1].map(|_| parts.iter().map(|p| vec![0u8; p.3 * batch]).collect());
        let l0_slice = match ic {
            Some(i) if level0 != Level0::ReadBack => arrays[i].level_len(0) / n,
            _ => 0,
        };
        let mut l0 = match ic.filter(|_| l0_slice > 0) {
            Some(i) if keep_l0 => std::mem::take(&mut arrays[i].levels[0]),
            Some(_) => vec![0u8; batch * l0_slice],
            None => Vec::new(),
        };
        let write = |buf: &[Vec<u8>], s0: usize, m: usize| {
            for (k, &(i, l, _, lb)) in parts.iter().enumerate() {
                errors.put(sink, i, l, (s0 * lb) as u64, &buf[k][..m * lb]);
            }
        };
        // The batch in bufs[1], written while bufs[0] encodes.
        let mut pending: Option<(usize, usize)> = None;
        for s0 in (0..n).step_by(batch) {
            let s1 = (s0 + batch).min(n);
            let [cur, prev] = &mut bufs;
            let l0_part = if keep_l0 {
                &mut l0[s0 * l0_slice..s1 * l0_slice]
            } else {
                &mut l0[..(s1 - s0) * l0_slice]
            };
            let (_, done) = rayon::join(
                || {
                    if let Some((p0, pm)) = pending {
                        write(prev, p0, pm);
                    }
                },
                || {
                    encode_batch(
                        ctx,
                        &class.faces[s0..s1],
                        cur,
                        &parts,
                        l0_part,
                        l0_slice,
                        progress,
                    )
                },
            );
            for (f, b) in done {
                boundaries[f] = b;
            }
            pending = Some((s0, s1 - s0));
            bufs.swap(0, 1);
            if errors.failed() {
                break;
            }
        }
        if let Some((p0, pm)) = pending {
            write(&bufs[1], p0, pm);
        }
        if let Some(i) = ic.filter(|_| keep_l0) {
            arrays[i].levels[0] = l0;
        }
    }
    boundaries
}

/// Encodes the faces of one batch of slices into `bufs` (one per part, slice after slice) and
/// their corner-sampled level 0 into `l0` (`l0_slice` bytes per slice, none without a corner
/// array).
fn encode_batch(
    ctx: &Ctx<'_>,
    faces: &[u32],
    bufs: &mut [Vec<u8>],
    parts: &[Part],
    l0: &mut [u8],
    l0_slice: usize,
    progress: &(dyn Fn() + Sync),
) -> Vec<(usize, Option<Boundary>)> {
    let m = faces.len();
    let mut per: Vec<Targets<'_>> = (0..m).map(|_| Targets::default()).collect();
    if l0_slice > 0 {
        for (t, chunk) in per.iter_mut().zip(l0.chunks_exact_mut(l0_slice)) {
            t.corner.push(chunk);
        }
    }
    // Parts are in level order per array, after the corner level 0: the targets' order.
    for (buf, &(_, _, kind, lb)) in bufs.iter_mut().zip(parts) {
        for (t, chunk) in per.iter_mut().zip(buf[..m * lb].chunks_exact_mut(lb)) {
            match kind {
                ArrayKind::Corner => t.corner.push(chunk),
                ArrayKind::Cell => t.cell.push(chunk),
                _ => t.bordered.push(chunk),
            }
        }
    }
    per.into_par_iter()
        .zip(faces)
        .map(|(mut t, &f)| {
            let f = f as usize;
            let b = ctx.encode_face(f, &mut t);
            progress();
            (f, b)
        })
        .collect()
}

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

fn mean(v: &[Px]) -> Option<Px> {
    if v.is_empty() {
        return None;
    }
    let mut a = [0f32; 4];
    for p in v {
        for c in 0..4 {
            a[c] += p[c];
        }
    }
    Some(a.map(|x| x / v.len() as f32))
}

/// Splits an array into per-face, per-level slices (indexed by face id).
fn split_targets<'a>(a: &'a mut TextureArray, plan: &Plan, per_face: &mut [Vec<&'a mut [u8]>]) {
    let class = &plan.classes[a.class.unwrap_or(0) as usize];
    let (w, h, b) = (a.width as usize, a.height as usize, a.format.bytes());
    for (l, buf) in a.levels.iter_mut().enumerate() {
        let lb = level_size(w, l as u32) * level_size(h, l as u32) * b;
        for (slice, chunk) in buf.chunks_exact_mut(lb).enumerate() {
            per_face[class.faces[slice] as usize].push(chunk);
        }
    }
}

/// Encodes every runtime `settings` asks for. `progress` is called once per face done.
pub fn encode(
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
) -> Encoded {
    match encode_impl(set, plan, settings, progress, None) {
        Ok(e) => e,
        // Without a sink nothing can fail.
        Err(_) => unreachable!("in-memory encoding does not fail"),
    }
}

/// As [`encode`], but the corner-sampled, cell-centred and bordered arrays are not kept: their
/// levels go to `sink` as they are made, once [`LevelSink::open`] has seen the arrays' shapes
/// (those [`TextureArray::streamed`] without level data). Memory holds a few
/// batches of faces and the corner-sampled level 0 (until pass 2 is done), not the arrays.
/// The bytes put are exactly those [`encode`] holds. Errors: `open`'s or the sink's first.
pub fn encode_streamed(
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
    sink: &mut dyn LevelSink,
) -> Result<Encoded, crate::output::OutputError> {
    encode_impl(set, plan, settings, progress, Some(sink))
}

fn encode_impl(
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
    mut sink: Option<&mut dyn LevelSink>,
) -> Result<Encoded, crate::output::OutputError> {
    let stream = sink.is_some();
    let rts = settings.runtime_set();
    let want_corner = rts.contains(&Runtime::Discard);
    let want_cell = rts.iter().any(|r| {
        matches!(
            r,
            Runtime::DiscardPlain | Runtime::Traverse | Runtime::TraverseCorners
        )
    });
    let want_bordered = rts.contains(&Runtime::Bordered);
    let fmt = plan.format;
    let sep = plan.separate_coverage;
    let ctx = Ctx {
        set,
        plan,
        dec: Decoder::with_color_space(set.format, settings.color_space),
        links: Links::build(&set.faces),
        settings,
        alpha_one: !sep,
        unit_range: matches!(set.format.data_type, DataType::U8 | DataType::U16),
        weights: class_weights(plan, want_corner, want_bordered),
    };

    // Streamed: the class arrays without their level data.
    type Make =
        fn(String, ArrayKind, Option<u32>, TexelFormat, usize, usize, usize, u32) -> TextureArray;
    let make: Make = if stream {
        TextureArray::new_streamed
    } else {
        TextureArray::new
    };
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

    if let Some(s) = sink.as_mut() {
        s.open(&arrays)?;
    }
    let sink: Option<&dyn LevelSink> = sink.map(|s| &*s);
    // Streamed, pass 2 needs the corner-sampled level 0 whole, kept from pass 1 where it
    // fits half the memory budget, else made again face by face.
    let l0_bytes: u64 = arrays
        .iter()
        .filter(|a| a.kind == ArrayKind::Corner)
        .map(|a| a.level_len(0) as u64)
        .sum();
    let level0 = match sink {
        _ if l0_bytes <= settings.memory / 2 => Level0::Kept,
        Some(s) if s.can_read() => Level0::ReadBack,
        _ => Level0::Remade,
    };
    if sink.is_some() && level0 == Level0::Kept {
        for a in arrays.iter_mut().filter(|a| a.kind == ArrayKind::Corner) {
            a.levels[0] = vec![0u8; a.level_len(0)];
        }
    }

    // Pass 1: every face into its slices; the corner-sampled edges are kept for pass 2.
    let nf = set.faces.len();
    let errors = FirstError::default();
    let boundaries: Vec<Option<Boundary>> = match &sink {
        Some(sink) => stream_pass1(&ctx, &mut arrays, *sink, &errors, progress, level0),
        None => {
            let mut corner: Vec<Vec<&mut [u8]>> = (0..nf).map(|_| Vec::new()).collect();
            let mut cell: Vec<Vec<&mut [u8]>> = (0..nf).map(|_| Vec::new()).collect();
            let mut bordered: Vec<Vec<&mut [u8]>> = (0..nf).map(|_| Vec::new()).collect();
            for a in arrays.iter_mut() {
                let dst = match a.kind {
                    ArrayKind::Corner => &mut corner,
                    ArrayKind::Cell => &mut cell,
                    ArrayKind::Bordered => &mut bordered,
                    _ => continue,
                };
                split_targets(a, plan, dst);
            }
            corner
                .into_par_iter()
                .zip(cell)
                .zip(bordered)
                .enumerate()
                .map(|(f, ((corner, cell), bordered))| {
                    let mut t = Targets {
                        corner,
                        cell,
                        bordered,
                    };
                    let b = ctx.encode_face(f, &mut t);
                    progress();
                    b
                })
                .collect()
        }
    };
    if errors.failed() {
        return Err(errors.into_result().err().unwrap_or_else(|| {
            crate::output::OutputErrorKind::InvalidTexture("lost write error".into()).into()
        }));
    }

    // Pass 2: the agreed boundary samples of the corner-sampled level 0.
    if want_corner {
        let vals = ctx.group_values(&boundaries);
        match &sink {
            Some(sink) => {
                for (i, a) in arrays.iter_mut().enumerate() {
                    if a.kind != ArrayKind::Corner {
                        continue;
                    }
                    let class = &plan.classes[a.class.unwrap_or(0) as usize];
                    let lb = a.level_len(0) / a.layers as usize;
                    // Agreed, then written, a few MB at a time.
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
                        errors.put(*sink, i, 0, offset, chunk);
                    };
                    if level0 == Level0::Kept {
                        let mut l0 = std::mem::take(&mut a.levels[0]);
                        l0.par_chunks_mut(per_chunk * lb)
                            .enumerate()
                            .for_each(|(k, chunk)| agree(k, chunk));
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
            None => {
                let mut level0: Vec<Vec<&mut [u8]>> = (0..nf).map(|_| Vec::new()).collect();
                for a in arrays.iter_mut().filter(|a| a.kind == ArrayKind::Corner) {
                    let class = &plan.classes[a.class.unwrap_or(0) as usize];
                    let lb = a.width as usize * a.height as usize * fmt.bytes();
                    for (slice, chunk) in a.levels[0].chunks_exact_mut(lb).enumerate() {
                        level0[class.faces[slice] as usize].push(chunk);
                    }
                }
                level0.into_par_iter().enumerate().for_each(|(f, mut out)| {
                    if let Some(buf) = out.first_mut() {
                        ctx.store_agreed(f, &boundaries, &vals, buf);
                    }
                });
            }
        }
    }

    // Naive pages.
    let mut page_size = None;
    let mut rects = Vec::new();
    if rts.contains(&Runtime::Naive) {
        let (p, placed) = tables::pack_pages(plan);
        page_size = Some(p as u32);
        let npages = placed
            .iter()
            .map(|r| r.page as usize + 1)
            .max()
            .unwrap_or(0);
        let levels = full_levels(p, p).min(settings.mip_levels.unwrap_or(u32::MAX));
        let pages: Vec<TextureArray> = (0..npages)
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
                let mut outs: Vec<&mut [u8]> =
                    a.levels.iter_mut().map(|l| l.as_mut_slice()).collect();
                // Naive: no normalisation; A is the source alpha, or 1.
                store_chain(fmt, img, p, p, false, &mut outs);
                a
            })
            .collect();
        arrays.extend(pages);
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
