//! The shared edge functions of the banded runtime (docs/output-format.md §7). Every physical edge gets one
//! chain of samples B(k/n), k = 0..n, at the finer side's resolution (n a power of two, so the
//! coarser side's texel boundaries are sample positions too), stored once in the `band` texture
//! and read by every face along it: the faces meeting at an edge blend towards the same
//! function, so the lookup is continuous across every edge and vertex at any mix of
//! resolutions, while each face's interior keeps its own cell-centred texels exactly.
//!
//! B is the boundary function of the asset's signal (`ptex::signal`): on each edge segment the
//! mean of both faces' width-0 bilinear values, `E = ½(S_F + S_G)` (F's own on a mesh border),
//! tapered over half a texel of the coarser side to the vertex value `V` (the mean of every
//! face's value at the vertex: corners of any valence and T-junction midpoints), which the
//! chain's end samples hold exactly. `S_F` is read from the face's cells and ghost cells
//! ([`Extended`]): across a mesh border the Ptex border rule clamps the kernel into the face.
//!
//! Flow: [`BandLayout::build`] assigns every face edge its chain (before any face is encoded);
//! pass 1 samples each face's `S_F` at its chains' sample positions ([`Ctx::band_values`], kept
//! per face: O(perimeter)); after pass 1 [`BandLayout::texture`] makes the chains and the
//! texture, and [`BandLayout::table`] the per-face records.

use format::manifest::{band_edge, BandRecord};
use ptex::format::Res;
use rayon::prelude::*;

use super::array::{ArrayKind, TextureArray};
use super::links::Links;
use super::signal::{quotient, Extended, Px};
use super::tables::Table;
use super::texel::{store, store_all};
use super::Ctx;
use crate::input::faceset::FaceSet;
use crate::plan::{Plan, TexelFormat};

/// Texels per row of the band texture (a chain may continue on the next row: the lookup
/// loads its two samples by index).
const BAND_WIDTH: usize = 1024;

/// The most samples the records can address (25 bits of first-sample index).
pub const MAX_BAND_SAMPLES: u64 = 1 << 25;

/// Which part of a chain a face edge reads, and in which direction: chain parameter
/// c = base + scale·t for the face's own edge parameter t (t runs from the edge's start
/// corner, counter-clockwise). The codes are the records' `mode` ([`band_edge`]).
const MODES: [(f32, f32); 6] = [
    (0.0, 1.0),
    (1.0, -1.0),
    (0.0, 0.5),
    (0.5, 0.5),
    (0.5, -0.5),
    (1.0, -0.5),
];

fn mode_of(base: f32, scale: f32) -> u8 {
    MODES
        .iter()
        .position(|&(b, s)| (b - base).abs() < 1e-6 && (s - scale).abs() < 1e-6)
        .unwrap_or(0) as u8
}

/// One face edge's part of a chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct EdgeRef {
    pub chain: u32,
    pub mode: u8,
}

impl EdgeRef {
    /// The chain sample indices this edge covers, ascending, and their own parameters.
    fn samples(&self, n: usize) -> std::ops::RangeInclusive<usize> {
        let (base, scale) = MODES[self.mode as usize];
        let (a, b) = (base, base + scale);
        let (lo, hi) = (a.min(b), a.max(b));
        ((lo * n as f32).round() as usize)..=((hi * n as f32).round() as usize)
    }
}

/// A piece of a chain between two vertices, with the partner across it.
#[derive(Debug, Clone, Copy)]
struct Piece {
    c0: f32,
    c1: f32,
    /// Vertex groups at c0 and c1.
    v0: u32,
    v1: u32,
    /// Taper length in units of the piece (half a texel of the coarser side).
    rho: f32,
}

#[derive(Debug, Clone)]
pub(super) struct Chain {
    /// Samples − 1 (a power of two).
    pub n: u32,
    /// Index of sample 0 in the band texture.
    pub first: u32,
    /// The faces reading it: (face, edge), the owner first.
    parties: Vec<(u32, u8)>,
    pieces: Vec<Piece>,
}

/// Every edge's chain: the layout of the band texture and the per-face records.
#[derive(Debug, Clone)]
pub(super) struct BandLayout {
    pub chains: Vec<Chain>,
    pub refs: Vec<[EdgeRef; 4]>,
    pub samples: u64,
}

impl BandLayout {
    /// Bytes the faces' [`FaceBand`]s take once pass 1 has made them all (they are kept until
    /// the band texture is made).
    pub fn kept_bytes(&self) -> u64 {
        let px = std::mem::size_of::<Px>() as u64;
        self.refs
            .iter()
            .flatten()
            .map(|r| {
                let n = self.chains[r.chain as usize].n as usize;
                let k = r.samples(n);
                (k.end() + 1).saturating_sub(*k.start()) as u64 * px
            })
            .sum()
    }
}

/// Per face, `S_F` at the chain samples of each edge, in ascending chain-sample order, and a
/// 1×1 face's one cell.
pub(crate) struct FaceBand {
    edges: [Vec<Px>; 4],
    single: Option<Px>,
}

/// A made band texture, with what the table needs of it.
pub(super) struct BandTexture {
    pub array: TextureArray,
    /// Per chain, its stored bytes where every level-0 sample has the same ones.
    flat: Vec<Option<Vec<u8>>>,
}

/// The packed edge of a face whose lookup equals B along that edge (`band_edge` mode 7).
const NO_BAND: u8 = 7;

/// Samples of a chain of n + 1 with all its levels: level l holds n/2^l + 1 samples, from
/// sample [`level_offset`]`(n, l)`, down to level log2 n − 1 (three samples: the last level
/// with a midpoint; a chain of n = 1 has its level 0 only).
pub(super) fn chain_len(n: u32) -> u32 {
    if n == 1 {
        2
    } else {
        level_offset(n, n.trailing_zeros())
    }
}

/// Where level l of a chain of n + 1 samples starts: Σ_{j<l} (n/2^j + 1) = 2n − 2(n/2^l) + l.
pub(super) fn level_offset(n: u32, l: u32) -> u32 {
    2 * n - 2 * (n >> l) + l
}

fn along(res: Res, e: usize) -> usize {
    if e.is_multiple_of(2) {
        res.u()
    } else {
        res.v()
    }
}

/// The point of edge e at own parameter t (§3.1; t from the edge's start corner).
fn edge_point(e: usize, t: f32) -> (f32, f32) {
    match e {
        0 => (t, 0.0),
        1 => (1.0, t),
        2 => (1.0 - t, 1.0),
        _ => (0.0, 1.0 - t),
    }
}

impl BandLayout {
    /// Assigns every face edge its chain, in face and edge order (so the texture's layout is
    /// a function of the mesh and the planned resolutions alone).
    pub fn build(set: &FaceSet, plan: &Plan, links: &Links) -> Self {
        let nf = set.faces.len();
        let res = |f: usize| plan.faces[f].res;
        let sub = |f: usize| set.faces[f].is_subface();
        let unset = EdgeRef {
            chain: u32::MAX,
            mode: 0,
        };
        let mut refs = vec![[unset; 4]; nf];
        let mut chains: Vec<Chain> = Vec::new();
        let mut first = 0u64;
        for f in 0..nf {
            for e in 0..4 {
                if refs[f][e].chain != u32::MAX {
                    continue;
                }
                let segs = &links.segments[f][e];
                // The owner is the main face of a T-junction edge, else this side (the first
                // met in face order).
                if sub(f) && segs.iter().any(|s| !sub(s.face as usize)) {
                    // Claimed when the main face is met; a main face earlier in the order
                    // already did.
                    let s = segs[0];
                    let (g, ge) = (s.face as usize, s.edge as usize);
                    if refs[g][ge].chain == u32::MAX {
                        Self::add(&mut chains, &mut refs, &mut first, set, plan, links, g, ge);
                    }
                    continue;
                }
                Self::add(&mut chains, &mut refs, &mut first, set, plan, links, f, e);
            }
        }
        let _ = res;
        Self {
            chains,
            refs,
            samples: first,
        }
    }

    /// The chain of owner (f, e): its resolution, its parties' references and its pieces.
    #[allow(clippy::too_many_arguments)]
    fn add(
        chains: &mut Vec<Chain>,
        refs: &mut [[EdgeRef; 4]],
        first: &mut u64,
        set: &FaceSet,
        plan: &Plan,
        links: &Links,
        f: usize,
        e: usize,
    ) {
        let res = |g: usize| plan.faces[g].res;
        let id = chains.len() as u32;
        let own = along(res(f), e) as f32;
        let segs = &links.segments[f][e];
        // Samples: the finer side's texels over the whole chain (a partner on half the edge
        // counts double).
        let mut n = own;
        for s in segs {
            n = n.max(along(res(s.face as usize), s.edge as usize) as f32 / s.len());
        }
        let n = (n.max(1.0) as u32).next_power_of_two();
        refs[f][e] = EdgeRef { chain: id, mode: 0 };
        let mut parties = vec![(f as u32, e as u8)];
        for s in segs {
            let (g, ge) = (s.face as usize, s.edge as usize);
            // Own t ↔ partner s: t = t0 + (s − s0)(t1 − t0)/(s1 − s0), so the partner's chain
            // parameter is base + scale·s.
            let scale = (s.t1 - s.t0) / (s.s1 - s.s0);
            let base = s.t0 - s.s0 * scale;
            refs[g][ge] = EdgeRef {
                chain: id,
                mode: mode_of(base, scale),
            };
            parties.push((g as u32, ge as u8));
        }
        // Pieces: split at a T-junction midpoint.
        let v_start = links.corner_group[f][e];
        let v_end = links.corner_group[f][(e + 1) % 4];
        let partner_texels = |c0: f32, c1: f32| -> f32 {
            segs.iter()
                .find(|s| s.t0 <= c0 + 1e-6 && s.t1 >= c1 - 1e-6)
                .map(|s| along(res(s.face as usize), s.edge as usize) as f32)
                .unwrap_or(f32::INFINITY)
        };
        let piece = |c0: f32, c1: f32, v0: u32, v1: u32| {
            let texels = (own * (c1 - c0)).min(partner_texels(c0, c1));
            Piece {
                c0,
                c1,
                v0,
                v1,
                rho: (0.5 / texels.max(1e-6)).min(0.5),
            }
        };
        let pieces = match links.mid_group[f][e] {
            Some(m) if !set.faces[f].is_subface() => {
                vec![piece(0.0, 0.5, v_start, m), piece(0.5, 1.0, m, v_end)]
            }
            _ => vec![piece(0.0, 1.0, v_start, v_end)],
        };
        chains.push(Chain {
            n,
            first: *first as u32,
            parties,
            pieces,
        });
        *first += chain_len(n) as u64;
    }

    /// The band texture (rows of [`BAND_WIDTH`] texels, chains one after another) from every
    /// face's kept edge values, and the chains' samples written into it.
    pub fn texture(
        &self,
        values: &[Option<FaceBand>],
        links: &Links,
        fmt: TexelFormat,
        alpha_one: bool,
        unit_range: bool,
    ) -> BandTexture {
        let total = self.samples as usize;
        let width = BAND_WIDTH.min(total.max(1));
        let height = total.div_ceil(width).max(1);
        let mut a = TextureArray::new(
            "band".to_string(),
            ArrayKind::Band,
            None,
            fmt,
            width,
            height,
            1,
            1,
        );
        let vertex = self.vertex_values(values, links);
        let bpp = fmt.bytes();
        // The chains lie one after another: each writes its own run of the texture, so they
        // are made in parallel (the same bytes whatever the order).
        let mut runs: Vec<&mut [u8]> = Vec::with_capacity(self.chains.len());
        let mut rest: &mut [u8] = &mut a.levels[0];
        let mut at = 0;
        for ch in &self.chains {
            // Checked in release too (the tests run optimised): a gap or overlap in the layout
            // would put every later chain's bytes in the wrong place.
            assert_eq!(ch.first as usize, at, "chains are laid out in order");
            let len = chain_len(ch.n) as usize;
            let (run, tail) = std::mem::take(&mut rest).split_at_mut(len * bpp);
            runs.push(run);
            rest = tail;
            at += len;
        }
        let flat: Vec<Option<Vec<u8>>> = self
            .chains
            .par_iter()
            .zip(runs)
            .map_init(ChainScratch::default, |scratch, (ch, run)| {
                self.chain_texture(
                    ch, values, &vertex, fmt, alpha_one, unit_range, scratch, run,
                );
                // A chain whose level-0 samples are all the same texel is flat.
                let first = &run[..bpp];
                (1..ch.n as usize + 1)
                    .all(|k| &run[k * bpp..(k + 1) * bpp] == first)
                    .then(|| first.to_vec())
            })
            .collect();
        BandTexture { array: a, flat }
    }

    /// One chain's levels into `run` (its part of the band texture): level 0 its samples,
    /// levels 1 to a − 1 of a chain of n = 2^a (the lookup never reads a level without a
    /// midpoint sample) each the [1 2 1]/4 filter of the level before, with its vertex samples
    /// — the ends, and the midpoint where subfaces meet a quad — kept at level 0's V. The faces
    /// at a vertex pick their levels each from their own footprint along their own edges,
    /// which differ in length, so no finer rule could make them agree; with V at every level
    /// they agree at every vertex whatever levels they read.
    #[allow(clippy::too_many_arguments)]
    fn chain_texture<'v>(
        &self,
        ch: &Chain,
        values: &'v [Option<FaceBand>],
        vertex: &[Px],
        fmt: TexelFormat,
        alpha_one: bool,
        unit_range: bool,
        scratch: &mut ChainScratch<'v>,
        run: &mut [u8],
    ) {
        let bpp = fmt.bytes();
        self.chain_samples_into(ch, values, vertex, scratch);
        let ChainScratch {
            samples,
            next,
            clamped,
            ..
        } = scratch;
        // A level's samples stored as one run (the run store is the per-texel one,
        // vectorised), clamped first in a copy where the source is unit range (the next level
        // reduces the unclamped).
        let mut put = |l: u32, level: &[Px]| {
            let at = level_offset(ch.n, l) as usize * bpp;
            let level = if unit_range {
                clamped.clear();
                clamped.extend(level.iter().map(|p| p.map(|x| x.clamp(0.0, 1.0))));
                &clamped[..]
            } else {
                level
            };
            store_all(fmt, level, alpha_one, &mut run[at..at + level.len() * bpp]);
        };
        put(0, samples);
        let mid = ch.pieces.len() > 1;
        for l in 1..ch.n.trailing_zeros() {
            reduce_into(samples, next);
            let m = next.len() - 1;
            next[0] = samples[0];
            next[m] = samples[samples.len() - 1];
            if mid {
                next[m / 2] = samples[(samples.len() - 1) / 2];
            }
            std::mem::swap(samples, next);
            put(l, samples);
        }
    }

    /// Face f's value at chain sample k of its edge e (None where the edge does not cover it).
    fn value_at(&self, values: &[Option<FaceBand>], f: usize, e: usize, k: usize) -> Option<Px> {
        let r = self.refs[f][e];
        let n = self.chains[r.chain as usize].n as usize;
        let range = r.samples(n);
        if !range.contains(&k) {
            return None;
        }
        values[f].as_ref()?.edges[e].get(k - range.start()).copied()
    }

    /// V of every vertex group: the mean of its members' values there, in member order.
    fn vertex_values(&self, values: &[Option<FaceBand>], links: &Links) -> Vec<Px> {
        links
            .groups
            .iter()
            .map(|g| {
                let mut sum = [0f32; 4];
                let mut k = 0usize;
                let mut add = |p: Option<Px>| {
                    if let Some(p) = p {
                        for c in 0..4 {
                            sum[c] += p[c];
                        }
                        k += 1;
                    }
                };
                for &(f, c) in &g.members {
                    // Corner c is edge c's start.
                    let (f, c) = (f as usize, c as usize);
                    let r = self.refs[f][c];
                    let n = self.chains[r.chain as usize].n as usize;
                    let (base, _) = MODES[r.mode as usize];
                    let kc = (base * n as f32).round() as usize;
                    add(self.value_at(values, f, c, kc));
                }
                if let Some((m, e)) = g.t_junction {
                    let (m, e) = (m as usize, e as usize);
                    let n = self.chains[self.refs[m][e].chain as usize].n as usize;
                    add(self.value_at(values, m, e, n / 2));
                }
                let k = k.max(1) as f32;
                sum.map(|s| s / k)
            })
            .collect()
    }

    /// B at every sample of one chain (ends and T-junction midpoints exactly V), into the
    /// scratch's `samples` (its `parties` and `e` reused).
    fn chain_samples_into<'v>(
        &self,
        ch: &Chain,
        values: &'v [Option<FaceBand>],
        vertex: &[Px],
        ChainScratch {
            parties,
            e,
            samples: b,
            ..
        }: &mut ChainScratch<'v>,
    ) {
        let n = ch.n as usize;
        // Each party's samples and the chain indices they cover, found once per chain (not
        // per sample: a range costs two roundings).
        parties.clear();
        parties.extend(ch.parties.iter().filter_map(|&(f, ed)| {
            let (f, ed) = (f as usize, ed as usize);
            let r = self.refs[f][ed];
            let start = *r.samples(self.chains[r.chain as usize].n as usize).start();
            Some((start, values[f].as_ref()?.edges[ed].as_slice()))
        }));
        // E: the mean of the parties' values at each sample.
        e.clear();
        e.extend((0..n + 1).map(|k| {
            let mut sum = [0f32; 4];
            let mut m = 0usize;
            for &(start, v) in parties.iter() {
                if let Some(p) = k.checked_sub(start).and_then(|i| v.get(i)) {
                    for c in 0..4 {
                        sum[c] += p[c];
                    }
                    m += 1;
                }
            }
            quotient(sum, m.max(1) as f32)
        }));
        b.clear();
        b.extend_from_slice(e);
        for p in &ch.pieces {
            let (k0, k1) = (
                (p.c0 * n as f32).round() as usize,
                (p.c1 * n as f32).round() as usize,
            );
            let (v0, v1) = (vertex[p.v0 as usize], vertex[p.v1 as usize]);
            // The ends' offsets from E are the same at every sample: made once. The blend
            // weights' three divisions per sample, over a slice, vectorise.
            let (a0, a1) = (e[k0], e[k1]);
            let (d0, d1): (Px, Px) = (
                std::array::from_fn(|c| v0[c] - a0[c]),
                std::array::from_fn(|c| v1[c] - a1[c]),
            );
            let span = (k1 - k0).max(1) as f32;
            for (i, (bk, ek)) in b[k0..=k1].iter_mut().zip(&e[k0..=k1]).enumerate() {
                let tau = i as f32 / span;
                let l0 = (1.0 - tau / p.rho).max(0.0);
                let l1 = (1.0 - (1.0 - tau) / p.rho).max(0.0);
                for c in 0..4 {
                    bk[c] = ek[c] + l0 * d0[c] + l1 * d1[c];
                }
            }
            b[k0] = v0;
            b[k1] = v1;
        }
    }

    /// The `bands` table: per face its class and slice (as `faces`) and its four edges' chains.
    /// A 1×1 face whose edge's chain holds its own cell throughout (a constant region) gets
    /// no band on that edge: its lookup is B there already, and it reads nothing more.
    #[allow(clippy::too_many_arguments)]
    pub fn table(
        &self,
        set: &FaceSet,
        plan: &Plan,
        tex: &BandTexture,
        values: &[Option<FaceBand>],
        fmt: TexelFormat,
        alpha_one: bool,
    ) -> Table {
        let bpp = fmt.bytes();
        let records: Vec<BandRecord> = plan
            .faces
            .iter()
            .zip(&set.faces)
            .zip(&self.refs)
            .zip(values)
            .map(|(((p, face), refs), vals)| {
                let own = vals.as_ref().and_then(|v| v.single).map(|px| {
                    let mut b = vec![0u8; bpp];
                    store(fmt, px, alpha_one, &mut b);
                    b
                });
                let edges = refs.map(|r| {
                    let ch = &self.chains[r.chain as usize];
                    let flat = tex.flat[r.chain as usize].as_ref();
                    if own.is_some() && flat == own.as_ref() {
                        return band_edge::pack(0, 0, NO_BAND);
                    }
                    band_edge::pack(ch.first, ch.n.trailing_zeros(), r.mode)
                });
                BandRecord {
                    class: p.class,
                    slice: p.slice,
                    ulog2: p.res.ulog2 as u8,
                    vlog2: p.res.vlog2 as u8,
                    flags: super::tables::face_flags_of(face),
                    edges,
                }
            })
            .collect();
        Table::of(&records)
    }
}

/// The buffers one thread's chains reuse (a chain's levels were a handful of allocations).
#[derive(Default)]
struct ChainScratch<'v> {
    parties: Vec<(usize, &'v [Px])>,
    e: Vec<Px>,
    samples: Vec<Px>,
    next: Vec<Px>,
    clamped: Vec<Px>,
}

/// The next level of a chain (into `out`): [1 2 1]/4 at its samples, the mean of the end pair
/// at the ends.
fn reduce_into(p: &[Px], out: &mut Vec<Px>) {
    let n = (p.len() - 1) / 2;
    let last = p.len() - 1;
    out.clear();
    out.extend((0..n + 1).map(|k| {
        let mut q = [0f32; 4];
        for c in 0..4 {
            q[c] = if k == 0 {
                0.5 * (p[0][c] + p[1][c])
            } else if k == n {
                0.5 * (p[last][c] + p[last - 1][c])
            } else {
                0.25 * p[2 * k - 1][c] + 0.5 * p[2 * k][c] + 0.25 * p[2 * k + 1][c]
            };
        }
        q
    }));
}

impl Ctx<'_> {
    /// `S_F` of face f at its chains' sample positions, from its extended cells.
    pub(super) fn band_values(&self, f: usize, ext: &Extended) -> FaceBand {
        let layout = self
            .band
            .as_ref()
            .expect("band values without a band layout");
        let (w, h) = (ext.w, ext.h);
        let edges = [0, 1, 2, 3].map(|e| {
            let r = layout.refs[f][e];
            let n = layout.chains[r.chain as usize].n as usize;
            let (base, scale) = MODES[r.mode as usize];
            // The taps across the edge are the same at every sample: made once.
            let (u, v) = edge_point(e, 0.0);
            let fixed = if e % 2 == 0 {
                y_taps(ext, v)
            } else {
                x_taps(ext, u)
            };
            // A plain loop over a half-open range: a RangeInclusive's fold called the sample
            // closure out of line, per sample.
            let range = r.samples(n);
            let mut out = Vec::with_capacity(range.end() + 1 - range.start());
            let param = SampleParam::new(n, base, scale);
            for k in *range.start()..range.end() + 1 {
                let (u, v) = edge_point(e, param.at(k));
                out.push(if e % 2 == 0 {
                    bilinear(ext, x_taps(ext, u), fixed)
                } else {
                    bilinear(ext, fixed, y_taps(ext, v))
                });
            }
            out
        });
        FaceBand {
            edges,
            single: (w == 1 && h == 1).then(|| ext.at(0, 0)),
        }
    }
}

/// The own parameter t of chain sample k: ((k / n) − base) / scale clamped to [0, 1], as the
/// products it equals. A chain's n is a power of two (its record holds log2 n), so k/n is
/// k·(1/n) exactly; every mode's scale is ±1 or ±½, whose reciprocal is exact too. The two
/// divisions per sample were most of a small face's band cost along a large neighbour.
struct SampleParam {
    inv_n: f32,
    base: f32,
    inv_scale: f32,
}

impl SampleParam {
    fn new(n: usize, base: f32, scale: f32) -> Self {
        debug_assert!(n.is_power_of_two(), "chain of {n} samples");
        debug_assert!(
            scale.is_normal() && scale.to_bits() & 0x007f_ffff == 0,
            "scale {scale} not a power of two"
        );
        Self {
            inv_n: 1.0 / n as f32,
            base,
            inv_scale: 1.0 / scale,
        }
    }

    #[inline(always)]
    fn at(&self, k: usize) -> f32 {
        ((k as f32 * self.inv_n - self.base) * self.inv_scale).clamp(0.0, 1.0)
    }
}

/// Two taps (cell, weight) of the width-0 bilinear along one axis at x, over n cells: the
/// ghosts beyond a linked edge, the Ptex border rule (taps clamped into the face) beyond a
/// mesh border.
#[inline(always)]
fn tap(x: f32, n: usize, lo_border: bool, hi_border: bool) -> [(isize, f32); 2] {
    let x = x * n as f32 - 0.5;
    let i0 = floor(x);
    let f = x - i0;
    let clamp = |i: isize| {
        let mut i = i;
        if lo_border {
            i = i.max(0);
        }
        if hi_border {
            i = i.min(n as isize - 1);
        }
        i.clamp(-2, n as isize + 1)
    };
    let i0 = i0 as isize;
    [(clamp(i0), 1.0 - f), (clamp(i0 + 1), f)]
}

#[inline(always)]
fn x_taps(ext: &Extended, u: f32) -> [(isize, f32); 2] {
    tap(u, ext.w, ext.border[3], ext.border[1])
}

#[inline(always)]
fn y_taps(ext: &Extended, v: f32) -> [(isize, f32); 2] {
    tap(v, ext.h, ext.border[0], ext.border[2])
}

/// The width-0 bilinear value of the extended cells from the taps of each axis.
#[inline(always)]
fn bilinear(ext: &Extended, xs: [(isize, f32); 2], ys: [(isize, f32); 2]) -> Px {
    let mut out = [0f32; 4];
    for &(j, wy) in &ys {
        for &(i, wx) in &xs {
            let p = ext.at(i, j);
            let wt = wx * wy;
            for c in 0..4 {
                out[c] += wt * p[c];
            }
        }
    }
    out
}

/// `x.floor()` for the finite tap coordinates of [`bilinear`] (|x| far below 2^23): without
/// SSE4.1, `f32::floor` is a libm call, and the band samples of a small face along a large
/// neighbour's chain take two per sample. Truncation is exact there, and one step down for a
/// negative non-integer gives the floor. Only x = −0 differs (+0 here): u·n − ½ is never −0.
#[inline(always)]
fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::{floor, SampleParam, MODES};

    /// The sample parameters are the quotients ((k / n) − base) / scale, bit for bit, for every
    /// mode and every chain length a face resolution gives.
    #[test]
    fn sample_params_are_the_quotients() {
        for n in (0..=15).map(|l| 1usize << l) {
            for &(base, scale) in &MODES {
                let p = SampleParam::new(n, base, scale);
                for k in 0..=n {
                    let want = ((k as f32 / n as f32 - base) / scale).clamp(0.0, 1.0);
                    assert_eq!(
                        p.at(k).to_bits(),
                        want.to_bits(),
                        "n {n} k {k} mode {base} {scale}"
                    );
                }
            }
        }
    }

    /// The inline floor is libm's, bit for bit, over the taps' range: integers, halves, the
    /// neighbours of each (one ulp off), and a sweep of u·n − ½.
    #[test]
    fn floor_matches_libm() {
        let mut xs = vec![-2.5f32, -1.0, -0.5, 0.0, 0.5, 1.0, 4095.5, 65536.0];
        for k in -600..600 {
            let x = k as f32 * 0.5;
            xs.extend([
                x,
                f32::from_bits(x.to_bits() + 1),
                x - x.abs() * f32::EPSILON,
            ]);
        }
        for n in [1usize, 3, 16, 256, 4096] {
            for i in 0..=1000 {
                xs.push(i as f32 / 1000.0 * n as f32 - 0.5);
            }
        }
        for x in xs
            .into_iter()
            .filter(|x| x.to_bits() != (-0.0f32).to_bits())
        {
            assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "{x}");
        }
    }
}
