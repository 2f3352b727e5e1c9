//! Stage **encode**, block compression: the boundary agreement under compression (DESIGN §4.2;
//! docs/output-format.md §5, *Block compression*). A lossy 4×4 block encoder gives each face's
//! copy of a shared boundary sample of the corner-sampled level 0 its own error. After the
//! plain encode the samples are decoded and up to `bc_agree_passes` passes move them towards
//! common values, a block or sample changed only where its cost falls: each pass sets every
//! shared sample's target (the mean of the copies as they decode), refits the BC7 blocks
//! that miss a target in mode 6 (`refit7.rs`), and edits each shared sample's index bits
//! alone (`index.rs`: that changes no other texel) to the palette entry that agrees best
//! with the other copies. Before that, the first pass re-encodes the BC7 blocks from
//! error-fed inputs (one encoder call per block) and refits the BC5 ones per channel
//! (`refit.rs`); the blocks of the cheap encoders (BC5, BC1) are re-encoded from six
//! error-fed candidates in every pass. Where the boundary holds few blocks
//! ([`THOROUGH_BLOCKS`]: small assets, whose small faces have most of their blocks on it),
//! the first pass re-encodes every format thoroughly instead (rounds of seven candidates).
//! The refit after the edits is what the second pass adds: it starts from copies that
//! mostly meet, so its palettes hold the common values.
//!
//! The passes redo nothing whose inputs did not change: the first re-encode skips the blocks
//! whose error-fed input is their original texels, a BC7 refit that found nothing is not
//! repeated on the same block and values, and the index edits start their descent near the
//! changes only ([`edit_indices`]).
//!
//! Only the blocks that hold a shared sample are touched (about an eighth of level 0 at
//! 128² faces), and what this holds is per such sample and block (O(perimeter)), never per
//! texel of an array. Their original texels are taken from the working images as the plain
//! encode makes them ([`Setup::orig_slices`]), so the uncompressed level 0 may be released
//! before the agreement runs.

use rayon::prelude::*;

use super::{decode_block, encode_image, index, refit, refit7, Agreement, Compressed, Mismatch};
use crate::encode::links::Links;
use crate::encode::{ArrayKind, TextureArray};
use crate::input::faceset::FaceSet;
use crate::plan::{Plan, TexelFormat};
use crate::settings::{BcQuality, Settings};

/// A texel of level 0 of a corner-sampled array: (array, layer, x, y), ordered so.
type Texel = (u32, u32, u16, u16);

/// No sample (a texel of a block that holds none), or a sample of no store (an uncompressed
/// corner-sampled array, read as it is).
const NONE: u32 = u32::MAX;

/// Weight of a boundary texel's error against an interior one's in a block's cost: the
/// passes trade some interior accuracy for agreement, never all of it.
const BOUNDARY_WEIGHT: f32 = 8.0;

/// A vertex sample's weight in the same cost: one sample against the 2^u − 1 of an edge,
/// where every face around the vertex must meet.
const VERTEX_WEIGHT: f32 = 32.0;

/// Boundary blocks per parallel job of a pass (each block is encoded on its own, so the
/// result does not depend on it).
const PASS_CHUNK: usize = 512;

/// Weights of a shared edge sample and of a vertex sample in the BC5 refit's cost against an
/// interior texel's (measured on the Disney teapot: 8 → 32 lowers the edge residual a little;
/// vertices need a level of their own, 8 and 32 leave most of their spread, 128 almost none).
const REFIT_WEIGHT: f32 = 32.0;
const REFIT_VERTEX_WEIGHT: f32 = 128.0;

/// Endpoint range (steps either way of the encoder's) the BC5 refit searches, besides one
/// endpoint on each vertex sample's value (4 → 8: edges 0.23 → 0.19 of plain on the teapot).
const REFIT_RANGE: i32 = 8;

/// Weight of a boundary sample's distance from its agreed (uncompressed) value against the
/// mismatch in the index edits' cost: agreement first, but not at any price in accuracy.
const EDIT_FIDELITY: f32 = 0.25;

/// Entries per side the joint pair moves of the index edits try (nearest the agreed value).
const PAIR_CHOICES: usize = 8;

/// How much further from its agreed value than the encoder left it a pair move may take a
/// sample (steps): agreement must not cost a texel its accuracy.
const PAIR_SLACK: f32 = 2.0;

/// The shared boundary samples of the corner-sampled level 0 (§4.2), by sample id: an index
/// into `samples`.
struct Boundary {
    /// Every texel a term names, ascending.
    samples: Vec<Texel>,
    /// Per face edge segment and own inner sample: the own sample, and the neighbour's edge
    /// as two samples and the weight of the second (its linear function at the same point).
    edges: Vec<EdgeTerm>,
    /// Per vertex group: the member samples.
    vertices: Vec<Vec<u32>>,
    /// Every boundary sample that has a partner (what the passes adjust), ascending.
    shared: Vec<u32>,
}

fn corner_xy(u: usize, v: usize, e: usize, i: usize) -> (usize, usize) {
    match e {
        0 => (i, 0),
        1 => (u, i),
        2 => (u - i, v),
        _ => (0, v - i),
    }
}

/// An edge term as texels: own, and the partner's two with the weight of the second (`None`
/// at a segment's end, which the vertex groups hold).
type Term = (Texel, Option<(Texel, Texel, f32)>);

/// An edge term by sample ids: own, the partner's two, the weight of the second.
type EdgeTerm = (u32, u32, u32, f32);

/// One layer's blocks of a store as [`Setup::orig_slices`] hands them out: (layer, keys,
/// their original texels to fill).
type OrigSlice<'a> = (usize, &'a [(u32, u32)], &'a mut [[[u8; 4]; 16]]);

/// Calls its argument with (var, item) for every item of every var: what
/// [`edit_indices`] lays out flat.
type Items<'a> = &'a mut dyn FnMut(&mut dyn FnMut(u32, u32));

/// Every boundary sample with a partner along an edge, face by face, edge by edge, segment by
/// segment.
fn edge_terms(
    links: &Links,
    plan: &Plan,
    texel: &(dyn Fn(usize, usize, usize) -> Option<Texel> + Sync),
    f: usize,
    out: &mut Vec<Term>,
) {
    let len = |f: usize, e: usize| {
        let r = plan.faces[f].res;
        if e.is_multiple_of(2) {
            r.u()
        } else {
            r.v()
        }
    };
    for e in 0..4 {
        let n = len(f, e);
        for seg in &links.segments[f][e] {
            let g = seg.face as usize;
            let e2 = seg.edge as usize;
            let ng = len(g, e2);
            for i in 0..=n {
                let t = i as f32 / n as f32;
                if t < seg.t0 || t > seg.t1 {
                    continue;
                }
                let Some(own) = texel(f, e, i) else { continue };
                if t == seg.t0 || t == seg.t1 {
                    out.push((own, None)); // segment ends: vertex groups
                    continue;
                }
                let x = (seg.map(t) * ng as f32).clamp(0.0, ng as f32);
                let j0 = (x.floor() as usize).min(ng);
                let j1 = (j0 + 1).min(ng);
                let w = x - j0 as f32;
                match (texel(g, e2, j0), texel(g, e2, j1)) {
                    (Some(a), Some(b)) => out.push((own, Some((a, b, w)))),
                    _ => out.push((own, None)),
                }
            }
        }
    }
}

/// Faces per parallel job of the boundary's construction.
const FACE_CHUNK: usize = 256;

fn boundary(arrays: &[TextureArray], set: &FaceSet, plan: &Plan) -> Boundary {
    let links = Links::build(&set.faces);
    let corner_of: Vec<Option<usize>> = (0..plan.classes.len())
        .map(|c| {
            arrays
                .iter()
                .position(|a| a.kind == ArrayKind::Corner && a.class == Some(c as u32))
        })
        .collect();
    let texel = |f: usize, e: usize, i: usize| -> Option<Texel> {
        let pf = &plan.faces[f];
        let a = corner_of.get(pf.class as usize).copied().flatten()?;
        let (x, y) = corner_xy(pf.res.u(), pf.res.v(), e, i);
        Some((a as u32, pf.slice, x as u16, y as u16))
    };
    let nf = plan.faces.len();
    let chunks: Vec<std::ops::Range<usize>> = (0..nf.div_ceil(FACE_CHUNK))
        .map(|c| c * FACE_CHUNK..((c + 1) * FACE_CHUNK).min(nf))
        .collect();
    // The texels first (own samples, partners, vertex members), then the terms by id: the
    // terms as texels would be several times the size.
    let mut samples: Vec<Texel> = chunks
        .par_iter()
        .map(|r| {
            let mut terms = Vec::new();
            let mut out = Vec::new();
            for f in r.clone() {
                terms.clear();
                edge_terms(&links, plan, &texel, f, &mut terms);
                for &(own, p) in &terms {
                    out.push(own);
                    if let Some((a, b, _)) = p {
                        out.push(a);
                        out.push(b);
                    }
                }
            }
            out.sort_unstable();
            out.dedup();
            out
        })
        .flatten()
        .collect();
    let mut vertex_texels = Vec::new();
    for grp in &links.groups {
        let mut m: Vec<Texel> = grp
            .members
            .iter()
            .filter_map(|&(f, c)| texel(f as usize, c as usize, 0))
            .collect();
        if let Some((f, e)) = grp.t_junction {
            let r = plan.faces[f as usize].res;
            let n = if e % 2 == 0 { r.u() } else { r.v() };
            if n >= 2 {
                if let Some(t) = texel(f as usize, e as usize, n / 2) {
                    m.push(t);
                }
            }
        }
        if m.len() >= 2 {
            samples.extend_from_slice(&m);
            vertex_texels.push(m);
        }
    }
    samples.par_sort_unstable();
    samples.dedup();
    samples.shrink_to_fit();
    let id = |t: &Texel| samples.binary_search(t).map_or(NONE, |i| i as u32);
    let per: Vec<(Vec<u32>, Vec<EdgeTerm>)> = chunks
        .par_iter()
        .map(|r| {
            let mut terms = Vec::new();
            let (mut shared, mut edges) = (Vec::new(), Vec::new());
            for f in r.clone() {
                terms.clear();
                edge_terms(&links, plan, &texel, f, &mut terms);
                for &(own, p) in &terms {
                    let o = id(&own);
                    shared.push(o);
                    if let Some((a, b, w)) = p {
                        edges.push((o, id(&a), id(&b), w));
                    }
                }
            }
            (shared, edges)
        })
        .collect();
    let mut shared: Vec<u32> = Vec::new();
    let mut edges = Vec::with_capacity(per.iter().map(|p| p.1.len()).sum());
    for (s, e) in per {
        shared.extend(s);
        edges.extend(e);
    }
    shared.par_sort_unstable();
    shared.dedup();
    let vertices = vertex_texels
        .iter()
        .map(|m| m.iter().map(&id).collect())
        .collect();
    Boundary {
        samples,
        edges,
        vertices,
        shared,
    }
}

/// One compressed corner-sampled array's blocks that hold boundary samples.
struct Store {
    a: usize,
    format: TexelFormat,
    /// Padded width of a layer (texels); block rows of all layers are stacked.
    w: usize,
    /// Block keys (block row over all layers, block column), ascending.
    keys: Vec<(u32, u32)>,
    /// The keys (indices) that hold a shared sample: the blocks the passes and refits work on.
    work: Vec<u32>,
    /// Per key: the padded original texels (the agreed values on the boundary), as the plain
    /// encode's working image holds them, and the texels as they decode now (not held while
    /// the index edits run, which read the samples' values).
    orig: Vec<[[u8; 4]; 16]>,
    dec: Vec<[[u8; 4]; 16]>,
    /// Per key and texel: 0 padding, 1 interior, 2 shared edge sample, 3 vertex sample.
    role: Vec<[u8; 16]>,
    /// Per key and texel: its sample id, or [`NONE`].
    sid: Vec<[u32; 16]>,
    /// Per key: the input its block was last re-encoded from, for the formats re-encoded
    /// pass after pass ([`cheap`]; empty for the others, whose input is the original).
    input: Vec<[u8; 64]>,
}

impl Store {
    /// Index of a block's bytes in level 0.
    fn block(&self, k: usize) -> usize {
        let (by, bx) = self.keys[k];
        by as usize * (self.w / 4) + bx as usize
    }
}

/// Where a sample lives: its store, key and texel.
#[derive(Clone, Copy)]
struct Loc {
    slot: usize,
    key: usize,
    texel: usize,
}

/// Every sample's [`Loc`], packed in 4 bytes: (its key's index over all stores) × 16 + its
/// texel, or [`NONE`] for a sample of an uncompressed array (read from its level 0).
struct Locs {
    packed: Vec<u32>,
    /// Per store, the index of its first key over all stores.
    base: Vec<u32>,
}

impl Locs {
    fn get(&self, s: u32) -> Option<Loc> {
        let p = *self.packed.get(s as usize)?;
        if p == NONE {
            return None;
        }
        let g = p >> 4;
        let slot = self.base.partition_point(|&b| b <= g).checked_sub(1)?;
        Some(Loc {
            slot,
            key: (g - self.base[slot]) as usize,
            texel: (p & 15) as usize,
        })
    }
}

/// Most keys [`Locs`] can pack (2^28, far more than a conversion that fits in memory has).
const MAX_KEYS: usize = 1 << 28;

/// The agreement's state from before the plain encode (which fills the stores' original
/// texels) to its end.
pub(super) struct Setup {
    b: Boundary,
    stores: Vec<Store>,
    /// Per array: its store.
    slot: Vec<Option<usize>>,
    loc: Locs,
}

impl Setup {
    /// The boundary and the blocks of `corner` (compressed corner-sampled arrays, formats in
    /// `formats`) that hold its samples; `None` where there are none.
    pub(super) fn new(
        arrays: &[TextureArray],
        set: &FaceSet,
        plan: &Plan,
        corner: &[usize],
        formats: &[Option<TexelFormat>],
    ) -> Option<Self> {
        if corner.is_empty() {
            return None;
        }
        let b = boundary(arrays, set, plan);
        let mut slot = vec![None; arrays.len()];
        let mut stores = Vec::new();
        for &i in corner {
            let Some(format) = formats[i] else { continue };
            let a = &arrays[i];
            let (w, h) = (
                super::padded(a.width) as usize,
                super::padded(a.height) as usize,
            );
            // This array's samples: a run of the sorted samples.
            let lo = b.samples.partition_point(|t| (t.0 as usize) < i);
            let hi = b.samples.partition_point(|t| (t.0 as usize) <= i);
            let key = |t: &Texel| {
                (
                    ((t.1 as usize * h + t.3 as usize) / 4) as u32,
                    t.2 as u32 / 4,
                )
            };
            let mut keys: Vec<(u32, u32)> = b.samples[lo..hi].iter().map(key).collect();
            keys.par_sort_unstable();
            keys.dedup();
            let bh = h / 4;
            let role: Vec<[u8; 16]> = keys
                .iter()
                .map(|&(by, bx)| {
                    let y0 = (by as usize % bh) * 4;
                    std::array::from_fn(|i| {
                        let (x, y) = (bx as usize * 4 + i % 4, y0 + i / 4);
                        u8::from(x < a.width as usize && y < a.height as usize)
                    })
                })
                .collect();
            slot[i] = Some(stores.len());
            stores.push(Store {
                a: i,
                format,
                w,
                sid: vec![[NONE; 16]; keys.len()],
                orig: vec![[[0; 4]; 16]; keys.len()],
                dec: Vec::new(),
                role,
                work: Vec::new(),
                keys,
                input: Vec::new(),
            });
        }
        let mut base = Vec::with_capacity(stores.len());
        let mut total = 0usize;
        for st in &stores {
            base.push(total as u32);
            total += st.keys.len();
        }
        if total >= MAX_KEYS {
            return None;
        }
        let mut loc = Locs {
            packed: vec![NONE; b.samples.len()],
            base,
        };
        for (id, t) in b.samples.iter().enumerate() {
            let Some(k) = slot.get(t.0 as usize).copied().flatten() else {
                continue;
            };
            let st = &mut stores[k];
            let h = super::padded(arrays[st.a].height) as usize;
            let row = t.1 as usize * h + t.3 as usize;
            let key = ((row / 4) as u32, t.2 as u32 / 4);
            let Ok(kk) = st.keys.binary_search(&key) else {
                continue;
            };
            let texel = (row % 4) * 4 + t.2 as usize % 4;
            st.sid[kk][texel] = id as u32;
            loc.packed[id] = ((loc.base[k] + kk as u32) << 4) | texel as u32;
        }
        for &s in &b.shared {
            if let Some(l) = loc.get(s) {
                stores[l.slot].role[l.key][l.texel] = 2;
            }
        }
        for &s in b.vertices.iter().flatten() {
            if let Some(l) = loc.get(s) {
                let r = &mut stores[l.slot].role[l.key][l.texel];
                if *r == 2 {
                    *r = 3;
                }
            }
        }
        for st in &mut stores {
            st.work = (0..st.keys.len() as u32)
                .filter(|&k| st.role[k as usize].iter().any(|&r| r >= 2))
                .collect();
        }
        Some(Self {
            b,
            stores,
            slot,
            loc,
        })
    }

    /// Per layer `first..end` of array `a` (its level 0 being encoded): the original texels of
    /// the store's blocks in that layer, to be filled from the layer's working image
    /// ([`fill_orig`]); empty slices where the array has no store.
    pub(super) fn orig_slices(
        &mut self,
        a: usize,
        first: usize,
        end: usize,
        bh: usize,
    ) -> Vec<OrigSlice<'_>> {
        let Some(k) = self.slot.get(a).copied().flatten() else {
            return Vec::new();
        };
        let st = &mut self.stores[k];
        let at = |s: usize| st.keys.partition_point(|key| (key.0 as usize) < s * bh);
        let (k0, k1) = (at(first), at(end));
        let mut rest = &mut st.orig[k0..k1];
        let mut keys = &st.keys[k0..k1];
        let mut out = Vec::with_capacity(end - first);
        for s in first..end {
            let n = at(s + 1) - at(s);
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(n);
            let (kh, kt) = keys.split_at(n);
            out.push((s, kh, head));
            rest = tail;
            keys = kt;
        }
        out
    }
}

/// Fills `orig` (the blocks `keys` of layer `s`, block rows `bh` per layer) from the layer's
/// working image `img` (RGBA8, `w` texels wide).
pub(super) fn fill_orig(
    img: &[u8],
    w: usize,
    s: usize,
    bh: usize,
    keys: &[(u32, u32)],
    orig: &mut [[[u8; 4]; 16]],
) {
    for (&(by, bx), o) in keys.iter().zip(orig) {
        let (y0, x0) = ((by as usize - s * bh) * 4, bx as usize * 4);
        for (i, t) in o.iter_mut().enumerate() {
            let p = ((y0 + i / 4) * w + x0 + i % 4) * 4;
            if let Some(v) = img.get(p..p + 4) {
                t.copy_from_slice(v);
            }
        }
    }
}

/// The level-0 block of key `k` of `st` in `c`.
fn block_of<'a>(st: &Store, c: &'a Compressed, k: usize) -> &'a [u8] {
    let bb = st.format.bytes();
    let i = st.block(k);
    c.levels[0].get(i * bb..(i + 1) * bb).unwrap_or(&[])
}

/// The running agreement: the setup, each sample's value as it decodes now, and the targets.
struct State {
    b: Boundary,
    stores: Vec<Store>,
    loc: Locs,
    /// Per sample: its value as the runtimes read it (decoded where compressed).
    values: Vec<[u8; 4]>,
    /// Per sample: this pass's common target (RGBA, in steps), see [`set_targets`].
    targets: Vec<[f32; 4]>,
    /// Per sample: whether its value changed since the last BC7 refit ([`State::retarget`]).
    dirty: Vec<bool>,
    /// Per sample: whether its block changed since the last index edits began (its value
    /// and its choices may differ), and whether those edits ended settled (a sweep changed
    /// nothing): then the next edits start from the samples near a change only.
    touched: Vec<bool>,
    settled: bool,
    /// Per store and work block (as `work`): a 64-bit hash of the block and wanted texels of
    /// its last BC7 refit where that found nothing (0: none). 8 bytes a block rather than the
    /// 272 of the inputs themselves; two inputs of one block that hash alike (odds about
    /// 2^-64 per refit) would skip a refit.
    refit_failed: Vec<Vec<u64>>,
}

/// The hash [`State::refit_failed`] keeps (never 0).
fn refit_key(cur: &[u8; 16], want: &[[f32; 4]; 16]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    cur.hash(&mut h);
    for t in want {
        for v in t {
            v.to_bits().hash(&mut h);
        }
    }
    h.finish().max(1)
}

impl State {
    fn get(&self, s: u32) -> [f32; 4] {
        self.values[s as usize].map(|c| c as f32)
    }

    /// Block `k` of store `st` decodes to `d` now: its texels and its samples' values.
    fn set_dec(&mut self, st: usize, k: usize, d: [[u8; 4]; 16]) {
        let s = &mut self.stores[st];
        s.dec[k] = d;
        for (i, &id) in s.sid[k].iter().enumerate() {
            if id != NONE {
                self.values[id as usize] = d[i];
                if let Some(m) = self.dirty.get_mut(id as usize) {
                    *m = true;
                }
                if let Some(m) = self.touched.get_mut(id as usize) {
                    *m = true;
                }
            }
        }
    }

    /// Per sample, whether its target may have changed since the last BC7 refit: a
    /// sample of one of its terms changed value. A block none of whose samples' targets nor
    /// texels changed since it was last refitted would be refitted the same way, so the
    /// refit skips it (the same blocks result).
    fn retarget(&mut self) -> Vec<bool> {
        let d = std::mem::replace(&mut self.dirty, vec![false; self.b.samples.len()]);
        let mut on = d.clone();
        for &(o, a, c, _) in &self.b.edges {
            if d[o as usize] || d[a as usize] || d[c as usize] {
                for x in [o, a, c] {
                    on[x as usize] = true;
                }
            }
        }
        for g in &self.b.vertices {
            if g.iter().any(|&x| d[x as usize]) {
                for &x in g {
                    on[x as usize] = true;
                }
            }
        }
        on
    }
}

/// Level-0 texel of an uncompressed corner array as the working images hold texels: grey
/// (R, G) as (R, G, 0, 255).
fn raw(arrays: &[TextureArray], t: Texel) -> [u8; 4] {
    let (a, s, x, y) = (t.0 as usize, t.1 as usize, t.2 as usize, t.3 as usize);
    let mut p = [0, 0, 0, 255];
    let Some(arr) = arrays.get(a) else { return p };
    let (w, h) = (arr.width as usize, arr.height as usize);
    let b = arr.format.bytes();
    let o = ((s * h + y) * w + x) * b;
    for (c, v) in p.iter_mut().enumerate().take(b.min(4)) {
        *v = arr
            .levels
            .first()
            .and_then(|l| l.get(o + c))
            .copied()
            .unwrap_or(0);
    }
    p
}

fn measure(b: &Boundary, get: &dyn Fn(u32) -> [f32; 4]) -> (Mismatch, Mismatch) {
    let stat = |v: &mut dyn Iterator<Item = f64>| {
        let (mut max, mut sum, mut n) = (0f64, 0f64, 0u64);
        for x in v {
            max = max.max(x);
            sum += x;
            n += 1;
        }
        Mismatch {
            max,
            mean: if n > 0 { sum / n as f64 } else { 0.0 },
            count: n,
        }
    };
    let edges = stat(&mut b.edges.iter().map(|&(own, a, c, w)| {
        let (p, qa, qc) = (get(own), get(a), get(c));
        (0..4)
            .map(|k| (p[k] - (qa[k] * (1.0 - w) + qc[k] * w)).abs() as f64)
            .fold(0.0, f64::max)
    }));
    let vertices = stat(&mut b.vertices.iter().map(|m| {
        let vals: Vec<[f32; 4]> = m.iter().map(|&t| get(t)).collect();
        (0..4)
            .map(|k| {
                let lo = vals.iter().map(|v| v[k]).fold(f32::MAX, f32::min);
                let hi = vals.iter().map(|v| v[k]).fold(f32::MIN, f32::max);
                (hi - lo) as f64
            })
            .fold(0.0, f64::max)
    }));
    (edges, vertices)
}

/// Each shared sample's common target for this pass: along an edge, the mean m of the own
/// sample and the partner's linear function there, the partner's two samples moved by the
/// same m − q; at a vertex, the members' mean. Samples no term names keep their original
/// value.
fn set_targets(st: &mut State) {
    let n = st.b.samples.len();
    // The weighted sums first, in the targets' place.
    let mut sum = std::mem::take(&mut st.targets);
    sum.clear();
    sum.resize(n, [0.0; 4]);
    let mut wsum = vec![0f32; n];
    let loc = &st.loc;
    let mut add = |s: u32, v: [f32; 4], wt: f32| {
        if loc.packed[s as usize] != NONE {
            let e = &mut sum[s as usize];
            for c in 0..4 {
                e[c] += wt * v[c];
            }
            wsum[s as usize] += wt;
        }
    };
    for &(own, pa, pc, w) in &st.b.edges {
        let (d, da, dc) = (st.get(own), st.get(pa), st.get(pc));
        let q: [f32; 4] = std::array::from_fn(|k| da[k] * (1.0 - w) + dc[k] * w);
        // A whole step where the two differ by an odd number: a half-way target is as far
        // from both, and would let neither move. Ties go to the side with the lower texel.
        let lead_own = own < pa;
        let m: [f32; 4] = std::array::from_fn(|k| {
            let h = 0.5 * (d[k] + q[k]);
            if (h - h.round()).abs() > 0.25 {
                if lead_own {
                    d[k]
                } else {
                    q[k]
                }
            } else {
                h
            }
        });
        add(own, m, 1.0);
        add(pa, std::array::from_fn(|k| da[k] + m[k] - q[k]), 1.0 - w);
        add(pc, std::array::from_fn(|k| dc[k] + m[k] - q[k]), w);
    }
    for g in &st.b.vertices {
        let vals: Vec<[f32; 4]> = g.iter().map(|&t| st.get(t)).collect();
        let n = vals.len() as f32;
        let m: [f32; 4] =
            std::array::from_fn(|k| (vals.iter().map(|v| v[k]).sum::<f32>() / n).round());
        for &t in g {
            add(t, m, 2.0);
        }
    }
    for (s, (e, w)) in sum.iter_mut().zip(&wsum).enumerate() {
        *e = if *w > 0.0 {
            std::array::from_fn(|k| e[k] / w)
        } else if let Some(l) = st.loc.get(s as u32) {
            st.stores[l.slot].orig[l.key][l.texel].map(|c| c as f32)
        } else {
            [0.0; 4]
        };
    }
    st.targets = sum;
}

/// The block's cost: boundary errors weighted up, against the original texels.
fn cost(st: &Store, targets: &[[f32; 4]], k: usize, dec: &[[u8; 4]; 16]) -> f32 {
    let mut c = 0.0;
    for (i, d) in dec.iter().enumerate() {
        let o = &st.orig[k][i];
        let e = (0..4)
            .map(|q| (d[q] as f32 - o[q] as f32).abs())
            .fold(0.0, f32::max);
        c += match st.role[k][i] {
            r @ (2 | 3) => {
                let m = &targets[st.sid[k][i] as usize];
                let et = (0..4)
                    .map(|q| (d[q] as f32 - m[q]).abs())
                    .fold(0.0, f32::max);
                let w = if r == 3 {
                    VERTEX_WEIGHT
                } else {
                    BOUNDARY_WEIGHT
                };
                w * et + e
            }
            1 => e,
            _ => 0.0,
        };
    }
    c
}

/// A re-encode's input for block `k`: the block's input so far (its original texels before
/// any re-encode) with each boundary sample moved by `gain` × its error (target − decoded
/// value, whole steps; error feedback: a palette entry past the target is often nearer to it
/// than the one the plain fit picks), and the interior texels pulled by `flatten` towards
/// the nearest boundary sample of the block (which weights the boundary up in the encoder's
/// own fit; the cost still counts the interior against its original texels).
fn candidate(st: &Store, targets: &[[f32; 4]], k: usize, gain: i32, flatten: f32) -> [u8; 64] {
    let (role, dec) = (&st.role[k], &st.dec[k]);
    let input: [u8; 64] = match st.input.get(k) {
        Some(i) => *i,
        None => std::array::from_fn(|i| st.orig[k][i / 4][i % 4]),
    };
    let mut out = [0u8; 64];
    for i in 0..16 {
        for q in 0..4 {
            let v = input[4 * i + q] as i32;
            let v = if role[i] >= 2 {
                let m = targets[st.sid[k][i] as usize][q];
                v + gain * (m - dec[i][q] as f32).round() as i32
            } else {
                v
            };
            out[4 * i + q] = v.clamp(0, 255) as u8;
        }
    }
    if flatten > 0.0 {
        let flat = out;
        for i in 0..16 {
            if role[i] != 1 {
                continue;
            }
            let (x, y) = ((i % 4) as i32, (i / 4) as i32);
            let near = (0..16).filter(|&j| role[j] >= 2).min_by_key(|&j| {
                let (a, b) = ((j % 4) as i32, (j / 4) as i32);
                ((a - x).abs() + (b - y).abs(), j)
            });
            if let Some(j) = near {
                for q in 0..4 {
                    let v =
                        flat[4 * i + q] as f32 * (1.0 - flatten) + flat[4 * j + q] as f32 * flatten;
                    out[4 * i + q] = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
    out
}

/// Whether a store's encoder is cheap enough for several candidates per block and pass:
/// everything but BC7 (BC5, BC1: a few hundred MB/s).
fn cheap(format: TexelFormat) -> bool {
    !matches!(format, TexelFormat::Bc7Unorm | TexelFormat::Bc7Srgb)
}

/// Work blocks (over all stores) up to which the first pass re-encodes thoroughly: up to
/// `bc_agree_passes` rounds of the six candidates and the slow effort's fit per block, inputs
/// carried from round to round (the passes before this change). At most a few seconds of
/// encoder time; where blocks are few and small faces have most of their blocks on the
/// boundary (the example cube: edges 1.67 -> 1.52, vertices 1.25 -> 0.88), the one re-encode
/// leaves the refits and edits too little.
const THOROUGH_BLOCKS: usize = 4096;

/// The candidates a re-encode tries per block of a format: (gain, interior flattening,
/// effort).
type Candidates<'a> = &'a (dyn Fn(TexelFormat) -> Vec<(i32, f32, BcQuality)> + Sync);

/// The six error-fed candidates (gains 1-3, the interior flattened a quarter or not).
fn six(q: BcQuality) -> Vec<(i32, f32, BcQuality)> {
    (1..=3).flat_map(|g| [(g, 0.0, q), (g, 0.25, q)]).collect()
}

/// Re-encodes of the work blocks from error-fed inputs ([`candidate`]), each block's best
/// candidate kept only where it lowers its cost (so a re-encode never makes a block worse)
/// and its input carried where the store keeps inputs. Returns the blocks changed.
///
/// `plain`: the quality the stores that carry no inputs still hold the plain encode of
/// (their blocks unchanged since it), if they do. A candidate that is such a block's original
/// texels at that quality would encode to the block it has (the encoder fits each block on
/// its own), so it is not encoded: the blocks whose samples all decode within half a step
/// of their targets, most of them in the first pass.
fn reencode(
    st: &mut State,
    arrays: &mut [Option<Compressed>],
    cands: Candidates,
    alpha: bool,
    plain: Option<BcQuality>,
) -> usize {
    let chunks: Vec<(usize, std::ops::Range<usize>)> = st
        .stores
        .iter()
        .enumerate()
        .filter(|(_, s)| !cands(s.format).is_empty() && !s.work.is_empty())
        .flat_map(|(k, s)| {
            let n = s.work.len();
            (0..n.div_ceil(PASS_CHUNK))
                .map(move |c| (k, c * PASS_CHUNK..((c + 1) * PASS_CHUNK).min(n)))
        })
        .collect();
    let stores = &st.stores;
    let targets = &st.targets;
    // Per chunk: (store, key, bytes, decoded, input) of the blocks kept.
    #[allow(clippy::type_complexity)]
    let kept: Vec<Vec<(usize, usize, Vec<u8>, [[u8; 4]; 16], [u8; 64])>> = chunks
        .par_iter()
        .map(|(si, range)| {
            let s = &stores[*si];
            let keys = &s.work[range.clone()];
            let bb = s.format.bytes();
            let n = keys.len();
            #[allow(clippy::type_complexity)]
            let mut best: Vec<(f32, Option<(Vec<u8>, [[u8; 4]; 16], [u8; 64])>)> = keys
                .iter()
                .map(|&k| (cost(s, targets, k as usize, &s.dec[k as usize]), None))
                .collect();
            for &(gain, flatten, q) in &cands(s.format) {
                let inputs: Vec<[u8; 64]> = keys
                    .iter()
                    .map(|&k| candidate(s, targets, k as usize, gain, flatten))
                    .collect();
                let same = plain == Some(q) && s.input.is_empty();
                let todo: Vec<usize> = (0..n)
                    .filter(|&m| {
                        let k = keys[m] as usize;
                        !(same && (0..64).all(|i| inputs[m][i] == s.orig[k][i / 4][i % 4]))
                    })
                    .collect();
                if todo.is_empty() {
                    continue;
                }
                // The blocks side by side: one strip of 4 rows.
                let nt = todo.len();
                let mut strip = vec![0u8; 64 * nt];
                for (j, &m) in todo.iter().enumerate() {
                    let inp = &inputs[m];
                    for r in 0..4 {
                        let dst = (r * 4 * nt + 4 * j) * 4;
                        strip[dst..dst + 16].copy_from_slice(&inp[16 * r..16 * r + 16]);
                    }
                }
                let enc = encode_image(s.format, q, alpha, &strip, 4 * nt, 4);
                for (j, &m) in todo.iter().enumerate() {
                    let k = keys[m];
                    let Some(blk) = enc.get(j * bb..(j + 1) * bb) else {
                        continue;
                    };
                    let d = decode_block(s.format, blk);
                    let c = cost(s, targets, k as usize, &d);
                    if c < best[m].0 {
                        best[m] = (c, Some((blk.to_vec(), d, inputs[m])));
                    }
                }
            }
            keys.iter()
                .zip(best)
                .filter_map(|(&k, (_, x))| x.map(|(blk, d, inp)| (*si, k as usize, blk, d, inp)))
                .collect()
        })
        .collect();
    let mut n = 0;
    for (si, k, blk, d, inp) in kept.into_iter().flatten() {
        let s = &mut st.stores[si];
        let Some(c) = arrays[s.a].as_mut() else {
            continue;
        };
        let bb = s.format.bytes();
        let i = s.block(k);
        c.levels[0][i * bb..(i + 1) * bb].copy_from_slice(&blk);
        if let Some(x) = s.input.get_mut(k) {
            *x = inp;
        }
        st.set_dec(si, k, d);
        n += 1;
    }
    n
}

/// The weights of a block's texels in the refits' costs.
fn refit_weights(role: &[u8; 16]) -> [f32; 16] {
    std::array::from_fn(|i| match role[i] {
        3 => REFIT_VERTEX_WEIGHT,
        2 => REFIT_WEIGHT,
        1 => 1.0,
        _ => 0.0,
    })
}

/// The BC7 work blocks refitted in mode 6 ([`refit7`]) towards the samples' common targets
/// (the interior towards its original texels), the shared samples weighted up; a block is
/// replaced only where its weighted cost falls and no texel lands more than 2 steps further
/// than the encoder left it. A block whose shared samples all decode to their targets
/// already is left as it is (a mode 6 fit rarely betters the encoder's interior). Returns
/// the blocks changed.
fn refit_bc7(st: &mut State, arrays: &mut [Option<Compressed>]) -> usize {
    let mut changed = 0;
    let fresh = st.retarget();
    for si in 0..st.stores.len() {
        let s = &st.stores[si];
        if !matches!(s.format, TexelFormat::Bc7Unorm | TexelFormat::Bc7Srgb) {
            continue;
        }
        let Some(c) = arrays[s.a].as_ref() else {
            continue;
        };
        let targets = &st.targets;
        let mut failed = std::mem::take(&mut st.refit_failed[si]);
        failed.resize(s.work.len(), 0);
        let new: Vec<Option<[u8; 16]>> = s
            .work
            .par_iter()
            .zip(failed.par_iter_mut())
            .map(|(&k, memo)| {
                let k = k as usize;
                if !s.sid[k].iter().any(|&id| id != NONE && fresh[id as usize]) {
                    return None;
                }
                if (0..16).all(|i| {
                    s.role[k][i] < 2
                        || (0..4).all(|q| {
                            (s.dec[k][i][q] as f32 - targets[s.sid[k][i] as usize][q]).abs() < 0.5
                        })
                }) {
                    return None;
                }
                let cur: [u8; 16] = block_of(s, c, k).try_into().ok()?;
                let want: [[f32; 4]; 16] = std::array::from_fn(|i| {
                    if s.role[k][i] >= 2 {
                        targets[s.sid[k][i] as usize]
                    } else {
                        s.orig[k][i].map(|v| v as f32)
                    }
                });
                // The same block towards the same values fails as it did (deterministic).
                let key = refit_key(&cur, &want);
                if *memo == key {
                    return None;
                }
                let weight = refit_weights(&s.role[k]);
                let r = refit7::refit(&cur, &want, &weight);
                *memo = if r.is_none() { key } else { 0 };
                r
            })
            .collect();
        st.refit_failed[si] = failed;
        changed += store_refits(st, arrays, si, new);
    }
    changed
}

/// Writes store `si`'s refitted blocks (`new`, one per work block, `None` where it stays) into
/// its array and takes their decoded texels; returns how many it wrote.
fn store_refits(
    st: &mut State,
    arrays: &mut [Option<Compressed>],
    si: usize,
    new: Vec<Option<[u8; 16]>>,
) -> usize {
    let mut changed = 0;
    for (j, n) in new.into_iter().enumerate() {
        let Some(n) = n else { continue };
        let s = &st.stores[si];
        let (k, format) = (s.work[j] as usize, s.format);
        let i = s.block(k);
        if let Some(c) = arrays[s.a].as_mut() {
            c.levels[0][16 * i..16 * i + 16].copy_from_slice(&n);
        }
        st.set_dec(si, k, decode_block(format, &n));
        changed += 1;
    }
    changed
}

/// BC5 work blocks refitted channel by channel ([`refit`]) towards their original texels
/// (on the boundary the agreed values, equal on both sides); a block changes only where its
/// cost falls. Returns the blocks changed.
fn refit_bc5(st: &mut State, arrays: &mut [Option<Compressed>]) -> usize {
    let rr = REFIT_RANGE;
    let mut changed = 0;
    for si in 0..st.stores.len() {
        let s = &st.stores[si];
        if s.format != TexelFormat::Bc5Unorm {
            continue;
        }
        let Some(c) = arrays[s.a].as_ref() else {
            continue;
        };
        let new: Vec<Option<[u8; 16]>> = s
            .work
            .par_iter()
            .map(|&k| {
                let k = k as usize;
                let cur = block_of(s, c, k);
                let weight = refit_weights(&s.role[k]);
                let mut out: [u8; 16] = cur.try_into().ok()?;
                let mut any = false;
                for ch in 0..2 {
                    let want: [f32; 16] = std::array::from_fn(|i| s.orig[k][i][ch] as f32);
                    // A vertex sample the block holds exactly already needs no pinned search.
                    let mut pins: Vec<u8> = (0..16)
                        .filter(|&i| s.role[k][i] == 3)
                        .filter(|&i| s.dec[k][i][ch] != s.orig[k][i][ch])
                        .map(|i| s.orig[k][i][ch])
                        .collect();
                    pins.sort_unstable();
                    pins.dedup();
                    let half = &cur[8 * ch..8 * ch + 8];
                    if let Some(b) = refit::refit(half, &want, &weight, rr, &pins) {
                        out[8 * ch..8 * ch + 8].copy_from_slice(&b);
                        any = true;
                    }
                }
                any.then_some(out)
            })
            .collect();
        changed += store_refits(st, arrays, si, new);
    }
    changed
}

/// Every store's blocks as they decode now.
fn decode_stores(stores: &mut [Store], arrays: &[Option<Compressed>]) {
    for s in stores {
        let Some(c) = arrays[s.a].as_ref() else {
            continue;
        };
        let st: &Store = s;
        let dec: Vec<[[u8; 4]; 16]> = (0..st.keys.len())
            .into_par_iter()
            .map(|k| decode_block(st.format, block_of(st, c, k)))
            .collect();
        s.dec = dec;
    }
}

/// The agreement on the plainly encoded `arrays` (module comment); `arrays_src` gives the
/// uncompressed corner arrays (read as they are) and the shapes. Each of the
/// `settings.bc_agree_passes` passes sets the samples' common targets from what they decode
/// to, refits the BC7 blocks towards them and edits the shared samples' indices; the first
/// re-encodes the blocks from error-fed inputs and refits the BC5 ones before. The passes
/// stop early once one changes no block.
pub(super) fn run(
    setup: Setup,
    arrays_src: &[TextureArray],
    arrays: &mut [Option<Compressed>],
    settings: &Settings,
    alpha: bool,
) -> Agreement {
    let Setup {
        b,
        mut stores,
        loc,
        slot: _,
    } = setup;
    decode_stores(&mut stores, arrays);
    let values: Vec<[u8; 4]> = b
        .samples
        .par_iter()
        .enumerate()
        .map(|(id, &t)| match loc.get(id as u32) {
            Some(l) => stores[l.slot].dec[l.key][l.texel],
            None => raw(arrays_src, t),
        })
        .collect();
    let mut st = State {
        b,
        stores,
        loc,
        values,
        targets: Vec::new(),
        dirty: Vec::new(),
        touched: Vec::new(),
        settled: false,
        refit_failed: Vec::new(),
    };
    st.refit_failed = vec![Vec::new(); st.stores.len()];
    st.dirty = vec![true; st.b.samples.len()];
    st.touched = vec![true; st.b.samples.len()];
    let (pe, pv) = measure(&st.b, &|s| st.get(s));
    let passes = settings.bc_agree_passes;
    let q = settings.bc_quality;
    let thorough = st.stores.iter().map(|s| s.work.len()).sum::<usize>() <= THOROUGH_BLOCKS;
    for s in st.stores.iter_mut().filter(|s| thorough || cheap(s.format)) {
        s.input = s
            .orig
            .iter()
            .map(|o| std::array::from_fn(|i| o[i / 4][i % 4]))
            .collect();
    }
    let mut run = 0;
    for p in 1..=passes {
        run += 1;
        set_targets(&mut st);
        let mut changed = 0;
        // The re-encodes and the BC5 refit, then the targets as the blocks now decode for
        // the BC7 refit.
        if p == 1 && thorough {
            let all = |f: TexelFormat| {
                let mut c = six(q);
                if !cheap(f) && q != BcQuality::Slow {
                    c.push((1, 0.0, BcQuality::Slow));
                }
                c
            };
            for r in 0..passes {
                if r > 0 {
                    set_targets(&mut st);
                }
                let n = reencode(&mut st, arrays, &all, alpha, (r == 0).then_some(q));
                changed += n;
                if n == 0 {
                    break;
                }
            }
        } else if p == 1 || st.stores.iter().any(|s| cheap(s.format)) {
            // BC7 once, in pass 1, at gain 1 (what the refits and edits after it leave the
            // least to); the cheap formats every pass.
            let some = |f: TexelFormat| match (cheap(f), p) {
                (true, _) => six(q),
                (false, 1) => vec![(1, 0.0, q)],
                _ => Vec::new(),
            };
            changed += reencode(&mut st, arrays, &some, alpha, (p == 1).then_some(q));
        }
        // Once: after the edits it undoes more agreement than it makes (teapot, grey
        // mixed-resolution asset).
        if p == 1 {
            changed += refit_bc5(&mut st, arrays);
        }
        if changed > 0 {
            set_targets(&mut st);
        }
        changed += refit_bc7(&mut st, arrays);
        // The edits left every sample at its best entry; only new blocks offer more.
        if p > 1 && changed == 0 {
            break;
        }
        // Not needed by the edits; made again after them (the targets by the next pass).
        st.targets = Vec::new();
        for s in &mut st.stores {
            s.dec = Vec::new();
        }
        changed += edit_indices(&mut st, arrays);
        decode_stores(&mut st.stores, arrays);
        if changed == 0 {
            break;
        }
    }
    st.targets = Vec::new();
    let (e, v) = measure(&st.b, &|s| st.get(s));
    Agreement {
        plain_edges: pe,
        plain_vertices: pv,
        edges: e,
        vertices: v,
        passes,
        passes_run: run,
    }
}

/// Choice overrides of the index edits' cost: (var, choice) twice, var [`NONE`] for none.
type Ov = [(u32, u8); 2];
const NO_OV: Ov = [(NONE, 0), (NONE, 0)];

/// One shared sample under the index edits: where its block is, the values its index fields
/// can give it (a run of the edits' choice list), its original value, and the choice made.
struct EditVar {
    sample: u32,
    /// Its store and key.
    slot: u32,
    key: u32,
    texel: u8,
    /// Its choices: `choices[first..first + n]`, the block's current value first.
    first: u32,
    n: u8,
    cur: u8,
    orig: [u8; 4],
}

/// Index edits: every shared sample of a compressed block can take any entry of its block's
/// palette by its own index bits, which changes no other texel. Coordinate descent over the
/// samples, in order, each taking the entry that minimises the mismatch of the edges and
/// vertices it belongs to (as [`measure`] counts them) plus [`EDIT_FIDELITY`] × its distance
/// from its agreed value; then the two copies of a same-position edge sample together, and
/// the members of a vertex together (each to its entry nearest a common value); until a
/// sweep changes nothing (at most a few sweeps). The cost of a move never rises, so the
/// edits never measure worse. The joint moves offer no entry further from a sample's agreed
/// value than it is now by more than [`PAIR_SLACK`] (and only pairs that then meet closer):
/// agreement must not cost a texel its accuracy. Returns the samples changed.
///
/// Where the last pass's descent ended settled, only the vars near a sample whose block
/// changed since start stale. Within a sweep each stale move is weighed
/// in parallel on the sweep's starting choices and taken in turn unless its terms changed
/// since (then weighed again): the result is the sequential descent's, whatever the threads.
fn edit_indices(st: &mut State, arrays: &mut [Option<Compressed>]) -> usize {
    let touched = std::mem::take(&mut st.touched);
    let settled = st.settled;
    st.settled = false;
    let stores = &st.stores;
    let b = &st.b;
    let dist = |v: [u8; 4], o: [u8; 4]| -> f32 {
        (0..4)
            .map(|k| (v[k] as f32 - o[k] as f32).abs())
            .fold(0.0, f32::max)
    };
    // Vars and their choices, shared samples in order: block by block (in parallel; one
    // decode per combination of index values serves all of a block's samples), then sorted.
    let blocks: Vec<(usize, u32)> = stores
        .iter()
        .enumerate()
        .flat_map(|(si, s)| s.work.iter().map(move |&k| (si, k)))
        .collect();
    let mut is_shared = vec![false; b.samples.len()];
    for &id in &b.shared {
        is_shared[id as usize] = true;
    }
    // Per chunk of blocks: its vars and their choices (`first` counted in the chunk).
    let parts: Vec<(Vec<EditVar>, Vec<[u8; 4]>)> = blocks
        .par_chunks(256)
        .map(|chunk| {
            let (mut vars, mut choices) = (Vec::new(), Vec::new());
            for &(si, k) in chunk {
                let s = &stores[si];
                let Some(c) = arrays[s.a].as_ref() else {
                    continue;
                };
                let k = k as usize;
                let texels: Vec<usize> = (0..16)
                    .filter(|&i| s.sid[k][i] != NONE && is_shared[s.sid[k][i] as usize])
                    .collect();
                let fmt = s.format;
                let all =
                    index::choices_of(fmt, block_of(s, c, k), &texels, &|x| decode_block(fmt, x));
                for (&i, ch) in texels.iter().zip(all) {
                    if ch.len() < 2 {
                        continue;
                    }
                    let first = choices.len();
                    choices.extend(ch.iter().map(|c| c.texel));
                    let n = ch.len();
                    vars.push(EditVar {
                        sample: s.sid[k][i],
                        slot: si as u32,
                        key: k as u32,
                        texel: i as u8,
                        first: first as u32,
                        n: n as u8,
                        cur: 0,
                        orig: s.orig[k][i],
                    });
                }
            }
            (vars, choices)
        })
        .collect();
    drop(is_shared);
    let mut vars: Vec<EditVar> = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum());
    let mut choices: Vec<[u8; 4]> = Vec::with_capacity(parts.iter().map(|p| p.1.len()).sum());
    for (vs, cs) in parts {
        let base = choices.len() as u32;
        vars.extend(vs.into_iter().map(|mut v| {
            v.first += base;
            v
        }));
        choices.extend(cs);
    }
    // In sample order: the order the descent visits them.
    vars.par_sort_unstable_by_key(|v| v.sample);
    if vars.is_empty() {
        st.touched = vec![false; st.b.samples.len()];
        return 0;
    }
    let mut var_of = vec![NONE; b.samples.len()];
    for (i, v) in vars.iter().enumerate() {
        var_of[v.sample as usize] = i as u32;
    }
    // Per var, the edge terms and vertex groups it belongs to (each once), as flat lists:
    // (offsets, items).
    let flat = |items: Items| -> (Vec<u32>, Vec<u32>) {
        let mut at = vec![0u32; vars.len() + 1];
        items(&mut |v, _| at[v as usize + 1] += 1);
        for i in 1..at.len() {
            at[i] += at[i - 1];
        }
        let mut fill = at.clone();
        let mut out = vec![0u32; at[vars.len()] as usize];
        items(&mut |v, e| {
            out[fill[v as usize] as usize] = e;
            fill[v as usize] += 1;
        });
        (at, out)
    };
    let (eo, el) = flat(&mut |f| {
        for (i, &(own, pa, pc, _)) in b.edges.iter().enumerate() {
            let mut seen = [NONE; 3];
            for (j, s) in [own, pa, pc].into_iter().enumerate() {
                let v = var_of[s as usize];
                if v != NONE {
                    if !seen[..j].contains(&v) {
                        f(v, i as u32);
                    }
                    seen[j] = v;
                }
            }
        }
    });
    let (vo, vl) = flat(&mut |f| {
        for (i, g) in b.vertices.iter().enumerate() {
            let mut vs: Vec<u32> = g
                .iter()
                .map(|&s| var_of[s as usize])
                .filter(|&v| v != NONE)
                .collect();
            vs.sort_unstable();
            vs.dedup();
            for v in vs {
                f(v, i as u32);
            }
        }
    });
    let fixed = &st.values;
    // A var's choice, or the one `ov` gives it (var, choice; NONE for none): what a move
    // would make it, evaluated without making it (so moves can be weighed in parallel).
    let cur_of = |vars: &[EditVar], v: u32, ov: Ov| -> u8 {
        if ov[0].0 == v {
            ov[0].1
        } else if ov[1].0 == v {
            ov[1].1
        } else {
            vars[v as usize].cur
        }
    };
    let value8 = |vars: &[EditVar], s: u32, ov: Ov| -> [u8; 4] {
        let v = var_of[s as usize];
        if v != NONE {
            choices[(vars[v as usize].first + cur_of(vars, v, ov) as u32) as usize]
        } else {
            fixed[s as usize]
        }
    };
    let value =
        |vars: &[EditVar], s: u32, ov: Ov| -> [f32; 4] { value8(vars, s, ov).map(|c| c as f32) };
    let local_ov = |vars: &[EditVar], v: usize, ov: Ov| -> f32 {
        let mut c = 0.0;
        for &e in &el[eo[v] as usize..eo[v + 1] as usize] {
            let (so, sa, sc, w) = b.edges[e as usize];
            let (p, qa, qc) = (
                value(vars, so, ov),
                value(vars, sa, ov),
                value(vars, sc, ov),
            );
            c += (0..4)
                .map(|k| (p[k] - (qa[k] * (1.0 - w) + qc[k] * w)).abs())
                .fold(0.0, f32::max);
        }
        // A vertex's spread (as `measure`, on the whole steps directly).
        for &g in &vl[vo[v] as usize..vo[v + 1] as usize] {
            let (mut lo, mut hi) = ([u8::MAX; 4], [0u8; 4]);
            for &t in &b.vertices[g as usize] {
                let x = value8(vars, t, ov);
                for k in 0..4 {
                    lo[k] = lo[k].min(x[k]);
                    hi[k] = hi[k].max(x[k]);
                }
            }
            c += (0..4)
                .map(|k| hi[k].saturating_sub(lo[k]) as f32)
                .fold(0.0, f32::max);
        }
        let x = &vars[v];
        let own = cur_of(vars, v as u32, ov);
        c + EDIT_FIDELITY * dist(choices[(x.first + own as u32) as usize], x.orig)
    };
    let local = |vars: &[EditVar], v: usize| local_ov(vars, v, NO_OV);
    // Per var, the entries the joint moves try: those nearest its agreed value (ties to the
    // lower entry), at most PAIR_CHOICES.
    let nearest = |vars: &[EditVar], v: usize| -> ([u8; PAIR_CHOICES], usize) {
        let x = &vars[v];
        let d = |c: usize| dist(choices[x.first as usize + c], x.orig);
        let mut idx = [0u8; 64];
        let cap = d(0) + PAIR_SLACK;
        let mut n = 0;
        for c in 0..(x.n as usize).min(64) {
            if d(c) <= cap {
                idx[n] = c as u8;
                n += 1;
            }
        }
        idx[..n].sort_by(|&a, &b| d(a as usize).total_cmp(&d(b as usize)).then(a.cmp(&b)));
        let mut out = [0u8; PAIR_CHOICES];
        let m = n.min(PAIR_CHOICES);
        out[..m].copy_from_slice(&idx[..m]);
        (out, m)
    };
    // A var none of whose terms' vars changed since it was last evaluated would keep its
    // choice (its cost and every other entry's are as they were), so it is skipped; likewise
    // a pair and a vertex. The result is that of evaluating every one in every sweep.
    // Where the last edits ended settled, a var whose block and terms' samples did not
    // change since would keep its choice (as above), so only the vars of touched samples and
    // those sharing a term with a touched sample no var holds start stale.
    let mut stamp = 1u32;
    let mut changed_at = vec![u32::from(!settled); vars.len()];
    if settled {
        for (v, x) in vars.iter().enumerate() {
            if touched[x.sample as usize] {
                changed_at[v] = 1;
            }
        }
        let fixed_touched = |s: u32| touched[s as usize] && var_of[s as usize] == NONE;
        let mut mark = |s: u32| {
            let v = var_of[s as usize];
            if v != NONE {
                changed_at[v as usize] = 1;
            }
        };
        for &(so, sa, sc, _) in &b.edges {
            if fixed_touched(so) || fixed_touched(sa) || fixed_touched(sc) {
                for x in [so, sa, sc] {
                    mark(x);
                }
            }
        }
        for g in &b.vertices {
            if g.iter().any(|&x| fixed_touched(x)) {
                for &x in g {
                    mark(x);
                }
            }
        }
    }
    drop(touched);
    let mut eval_at = vec![0u32; vars.len()];
    let mut pair_at = vec![0u32; b.edges.len()];
    let mut group_at = vec![0u32; b.vertices.len()];
    // A var's neighbours: itself and the vars of the samples of its edge terms and vertex
    // groups (a symmetric relation: each term and group lists every var it holds).
    let for_neighbours = |v: usize, f: &mut dyn FnMut(usize)| {
        f(v);
        let mut var = |s: u32| {
            let x = var_of[s as usize];
            if x != NONE {
                f(x as usize);
            }
        };
        for &e in &el[eo[v] as usize..eo[v + 1] as usize] {
            let (so, sa, sc, _) = b.edges[e as usize];
            var(so);
            var(sa);
            var(sc);
        }
        for &g in &vl[vo[v] as usize..vo[v + 1] as usize] {
            b.vertices[g as usize].iter().for_each(|&s| var(s));
        }
    };
    // Per var, the last stamp at which it or a neighbour changed (stamps only grow): a var is
    // stale since a stamp where this is later, one lookup instead of a walk of its terms.
    let mut near_at = vec![u32::from(!settled); vars.len()];
    if settled {
        for (v, &c) in changed_at.iter().enumerate() {
            if c > 0 {
                for_neighbours(v, &mut |x| near_at[x] = near_at[x].max(c));
            }
        }
    }
    drop(changed_at);
    let mark_changed = |near_at: &mut [u32], v: usize, stamp: u32| {
        for_neighbours(v, &mut |x| near_at[x] = stamp);
    };
    let stale = |near_at: &[u32], v: usize, since: u32| near_at[v] > since;
    // Edge `e`'s own and partner vars where the partner sample sits at the same position
    // and both are vars.
    let pair_of = |e: usize| -> Option<(usize, usize)> {
        let (so, sa, sc, w) = b.edges[e];
        let partner = if w == 0.0 {
            sa
        } else if w == 1.0 {
            sc
        } else {
            return None;
        };
        let (u, v) = (var_of[so as usize], var_of[partner as usize]);
        (u != NONE && v != NONE && u != v).then_some((u as usize, v as usize))
    };
    // The single move of var `v`: its choice of least cost (the current one unless another
    // is cheaper by more than rounding).
    let single = |vars: &[EditVar], v: usize| -> u8 {
        let start = vars[v].cur;
        let mut best = (local(vars, v), start);
        for c in 0..vars[v].n {
            if c == start {
                continue;
            }
            let cost = local_ov(vars, v, [(v as u32, c), (NONE, 0)]);
            if cost < best.0 - 1e-4 {
                best = (cost, c);
            }
        }
        best.1
    };
    // The joint move of the pair (`u`, `v`): only to entries that meet closer than the two
    // do now (what the move is for), among those nearest their agreed values.
    let pair = |vars: &[EditVar], u: usize, v: usize| -> (u8, u8) {
        let start = (vars[u].cur, vars[v].cur);
        let (fu, fv) = (vars[u].first as usize, vars[v].first as usize);
        let apart = |i: u8, j: u8| -> u8 {
            let (a, c) = (choices[fu + i as usize], choices[fv + j as usize]);
            (0..4).map(|k| a[k].abs_diff(c[k])).max().unwrap_or(0)
        };
        let now = apart(start.0, start.1);
        if now == 0 {
            return start;
        }
        let mut best = (local(vars, u) + local(vars, v), start);
        let (nu, mu) = nearest(vars, u);
        let (nv, mv) = nearest(vars, v);
        for &i in &nu[..mu] {
            for &j in &nv[..mv] {
                if apart(i, j) >= now {
                    continue;
                }
                let ov = [(u as u32, i), (v as u32, j)];
                let cost = local_ov(vars, u, ov) + local_ov(vars, v, ov);
                if cost < best.0 - 1e-4 {
                    best = (cost, (i, j));
                }
            }
        }
        best.1
    };
    let mut settled_now = false;
    for _sweep in 0..8 {
        let mut changed = false;
        // Each stale var's move weighed on the sweep's starting choices, in parallel; one
        // whose terms' vars changed since is weighed again in turn (the same result as
        // weighing every one in turn).
        let s0 = stamp;
        let pre: Vec<u8> = (0..vars.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|v| {
                if stale(&near_at, v, eval_at[v]) {
                    single(&vars, v)
                } else {
                    u8::MAX
                }
            })
            .collect();
        for v in 0..vars.len() {
            if !stale(&near_at, v, eval_at[v]) {
                continue;
            }
            let start = vars[v].cur;
            let pick = if pre[v] != u8::MAX && !stale(&near_at, v, s0) {
                pre[v]
            } else {
                single(&vars, v)
            };
            vars[v].cur = pick;
            if pick != start {
                changed = true;
                stamp += 1;
                mark_changed(&mut near_at, v, stamp);
            }
            eval_at[v] = stamp;
        }
        // Pairs that share an edge sample at the same position move together: a pair of
        // entries that meet can need both to leave their nearest-to-target ones, which no
        // single move takes.
        let s0 = stamp;
        let pre: Vec<(u8, u8)> = (0..b.edges.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|e| {
                let Some((u, v)) = pair_of(e) else {
                    return (u8::MAX, u8::MAX);
                };
                if !stale(&near_at, u, pair_at[e]) && !stale(&near_at, v, pair_at[e]) {
                    (u8::MAX, u8::MAX)
                } else {
                    pair(&vars, u, v)
                }
            })
            .collect();
        for e in 0..b.edges.len() {
            let Some((u, v)) = pair_of(e) else {
                continue;
            };
            if !stale(&near_at, u, pair_at[e]) && !stale(&near_at, v, pair_at[e]) {
                continue;
            }
            let start = (vars[u].cur, vars[v].cur);
            let pick = if pre[e].0 != u8::MAX && !stale(&near_at, u, s0) && !stale(&near_at, v, s0)
            {
                pre[e]
            } else {
                pair(&vars, u, v)
            };
            vars[u].cur = pick.0;
            vars[v].cur = pick.1;
            if pick != start {
                changed = true;
                stamp += 1;
                if pick.0 != start.0 {
                    mark_changed(&mut near_at, u, stamp);
                }
                if pick.1 != start.1 {
                    mark_changed(&mut near_at, v, stamp);
                }
            }
            pair_at[e] = stamp;
        }
        // The members of a vertex together: for each entry one of them offers, each takes
        // its entry nearest it. Single moves rarely narrow a vertex's spread, which only its
        // extreme members set.
        for (g, grp) in b.vertices.iter().enumerate() {
            let mut ms: Vec<usize> = grp
                .iter()
                .map(|&s| var_of[s as usize])
                .filter(|&v| v != NONE)
                .map(|v| v as usize)
                .collect();
            ms.sort_unstable();
            ms.dedup();
            if ms.len() < 2 || !ms.iter().any(|&m| stale(&near_at, m, group_at[g])) {
                continue;
            }
            let near: Vec<([u8; PAIR_CHOICES], usize)> =
                ms.iter().map(|&m| nearest(&vars, m)).collect();
            let mut xs: Vec<[u8; 4]> = ms
                .iter()
                .zip(&near)
                .flat_map(|(&m, nm)| nm.0[..nm.1].iter().map(move |&c| (m, c)))
                .map(|(m, c)| choices[vars[m].first as usize + c as usize])
                .collect();
            xs.sort_unstable();
            xs.dedup();
            let start: Vec<u8> = ms.iter().map(|&m| vars[m].cur).collect();
            let total = |vars: &[EditVar]| ms.iter().map(|&m| local(vars, m)).sum::<f32>();
            let mut best = (total(&vars), start.clone());
            for x in &xs {
                for (&m, nm) in ms.iter().zip(&near) {
                    let mut pick = (u32::MAX, vars[m].cur);
                    for &c in &nm.0[..nm.1] {
                        let cv = choices[vars[m].first as usize + c as usize];
                        let d = (0..4)
                            .map(|k| cv[k].abs_diff(x[k]) as u32)
                            .max()
                            .unwrap_or(0);
                        if d < pick.0 {
                            pick = (d, c);
                        }
                    }
                    vars[m].cur = pick.1;
                }
                let cost = total(&vars);
                if cost < best.0 - 1e-4 {
                    best = (cost, ms.iter().map(|&m| vars[m].cur).collect());
                }
            }
            let mut moved = false;
            for (j, &m) in ms.iter().enumerate() {
                vars[m].cur = best.1[j];
                if best.1[j] != start[j] {
                    if !moved {
                        stamp += 1;
                        moved = true;
                    }
                    mark_changed(&mut near_at, m, stamp);
                }
            }
            changed |= moved;
            group_at[g] = stamp;
        }
        if !changed {
            settled_now = true;
            break;
        }
    }
    st.settled = settled_now;
    st.touched = vec![false; st.b.samples.len()];
    // Write the choices into the blocks (the index values found again from the entry: a
    // texel's entries do not depend on the other texels' index bits), and read the edited
    // blocks back as they decode (the measure reads what the files hold).
    for v in vars.iter().filter(|v| v.cur != 0) {
        let s = &st.stores[v.slot as usize];
        let Some(c) = arrays[s.a].as_mut() else {
            continue;
        };
        let fmt = c.format;
        let bb = fmt.bytes();
        let i = s.block(v.key as usize);
        let Some(blk) = c.levels[0].get_mut(i * bb..(i + 1) * bb) else {
            continue;
        };
        let want = choices[(v.first + v.cur as u32) as usize];
        let ch = index::choices_of(fmt, blk, &[v.texel as usize], &|x| decode_block(fmt, x));
        if let Some(choice) = ch.iter().flatten().find(|c| c.texel == want) {
            index::apply(fmt, blk, v.texel as usize, choice);
        }
    }
    // The edited samples as their blocks now decode (no other texel changed).
    for v in vars.iter().filter(|v| v.cur != 0) {
        let s = &st.stores[v.slot as usize];
        if let Some(c) = arrays[s.a].as_ref() {
            let d = decode_block(s.format, block_of(s, c, v.key as usize));
            st.values[v.sample as usize] = d[v.texel as usize];
            st.dirty[v.sample as usize] = true;
            st.touched[v.sample as usize] = true;
        }
    }
    vars.iter().filter(|v| v.cur != 0).count()
}
