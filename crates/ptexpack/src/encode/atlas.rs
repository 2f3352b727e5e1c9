//! The conventional-atlas baseline's texture: the faces unwrapped by [`crate::atlas`] at the
//! Ptex data's own texel density, each atlas texel centre inside a triangle baked from the
//! face's planned cells (bilinear, clamped to the face: what an ordinary bake tool does), the
//! padding and the rest of the atlas dilated from the nearest charts so that mips and the
//! bilinear filter never blend in black, and a box mip chain. Its sides are whole 4×4 blocks,
//! so `--compress` stores it as BC7 / BC1 / BC5 like a page: the reference point of the
//! compressed runtimes, whose block edges are seams too.
//!
//! The atlas is baked in bands of rows, in parallel, each band's levels going to a
//! [`LevelSink`] as it is done (a KTX2 file, or memory), so that no whole-atlas image is held:
//! a coverage bitmap (one bit per texel) and the dilation's sources come first, then each band
//! bakes its texels, fills its uncovered ones and box-reduces its share of the mip levels
//! while a level's rows pair up inside the band; the small levels left are reduced whole. The
//! bytes are those of baking the whole image at once: every texel takes the last triangle's
//! value that covers it, the dilation copies what a breadth-first fill from every covered texel
//! in texel order copies, and each mip texel is the same box sum.

use rayon::prelude::*;

use super::mips::reduce;
use super::scratch;
use super::signal::planned_cells;
use super::stream::MemorySink;
use super::texel::store_all;
use super::{ArrayKind, LevelSink, Px, TextureArray};
use crate::atlas::{self, AtlasError, AtlasOptions, Unwrapped};
use crate::input::faceset::{Decoder, FaceSet};
use crate::output::OutputError;
use crate::plan::{full_levels, level_size, Plan, TexelFormat};

/// The unwrap and what the bake found, for the manifest and the glb's atlas uvs.
#[derive(Debug, Clone, PartialEq)]
pub struct AtlasBake {
    pub unwrapped: Unwrapped,
    pub padding: u32,
    pub texels_per_unit: f32,
    /// Share of the atlas's texels that no triangle covers (padding and gaps), before
    /// dilation.
    pub empty_share: f64,
    /// Level 0 as a PNG for mesh.glb's preview material, once the converter has encoded the
    /// bake's RGB rows (empty until then).
    pub preview: Vec<u8>,
}

/// The atlas texel density that spends as many texels as the planned Ptex faces hold:
/// √(Σ texels / Σ area).
pub fn ptex_density(set: &FaceSet, plan: &Plan) -> f32 {
    let (mut texels, mut area) = (0f64, 0f64);
    for (f, p) in set.faces.iter().zip(&plan.faces) {
        texels += p.res.size() as f64;
        area += quad_area(&f.corners);
    }
    if area > 0.0 {
        (texels / area).sqrt() as f32
    } else {
        0.0
    }
}

fn quad_area(c: &[[f32; 3]; 4]) -> f64 {
    let d = |a: [f32; 3], b: [f32; 3]| [0, 1, 2].map(|k| (b[k] - a[k]) as f64);
    let (p, q) = (d(c[0], c[2]), d(c[1], c[3]));
    let x = [
        p[1] * q[2] - p[2] * q[1],
        p[2] * q[0] - p[0] * q[2],
        p[0] * q[1] - p[1] * q[0],
    ];
    0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

/// Bilinear lookup of a face's cells (w × h, cell-centred) at face uv, clamped to the face.
fn bilinear(cells: &[Px], w: usize, h: usize, u: f32, v: f32) -> Px {
    let x = (u * w as f32 - 0.5).clamp(0.0, (w - 1) as f32);
    let y = (v * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
    // x, y >= 0: the cast truncates, i.e. floors (without a call to floorf).
    let (x0, y0) = (x as usize, y as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |i: usize, j: usize| cells[j * w + i];
    std::array::from_fn(|c| {
        let a = at(x0, y0)[c] * (1.0 - fx) + at(x1, y0)[c] * fx;
        let b = at(x0, y1)[c] * (1.0 - fx) + at(x1, y1)[c] * fx;
        a * (1.0 - fy) + b * fy
    })
}

/// One triangle as the bake rasterizes it: corners in atlas texels, the texel columns and rows
/// its bounding box spans (clamped to the atlas), its face and face uv.
struct Tri {
    p: [[f32; 2]; 3],
    det: f32,
    xa: usize,
    xb: usize,
    ya: usize,
    yb: usize,
    face: usize,
    fuv: [[f32; 2]; 3],
}

impl Tri {
    /// Triangle `t` of the unwrap; `None` when it has no area in the atlas (it bakes nothing).
    fn new(u: &Unwrapped, t: usize, w: usize, h: usize) -> Option<Tri> {
        let p = u.uv[t];
        let (x0, x1) = (
            p.iter().map(|q| q[0]).fold(f32::INFINITY, f32::min),
            p.iter().map(|q| q[0]).fold(f32::NEG_INFINITY, f32::max),
        );
        let (y0, y1) = (
            p.iter().map(|q| q[1]).fold(f32::INFINITY, f32::min),
            p.iter().map(|q| q[1]).fold(f32::NEG_INFINITY, f32::max),
        );
        let det =
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        if det.abs() < 1e-12 {
            return None;
        }
        Some(Tri {
            p,
            det,
            xa: (x0 - 0.5).floor().max(0.0) as usize,
            xb: ((x1 - 0.5).ceil().max(0.0) as usize).min(w - 1),
            ya: (y0 - 0.5).floor().max(0.0) as usize,
            yb: ((y1 - 0.5).ceil().max(0.0) as usize).min(h - 1),
            face: t / 2,
            fuv: atlas::triangle_face_uv(t),
        })
    }

    /// The barycentric weights of the texel centre (x + ½, `py`) when it lies in the triangle
    /// (with a small tolerance, so that texels on a shared edge belong to both sides).
    #[inline]
    fn weights(&self, x: usize, py: f32) -> Option<[f32; 3]> {
        let p = &self.p;
        let px = x as f32 + 0.5;
        let l1 = ((p[1][0] - px) * (p[2][1] - py) - (p[2][0] - px) * (p[1][1] - py)) / self.det;
        let l2 = ((p[2][0] - px) * (p[0][1] - py) - (p[0][0] - px) * (p[2][1] - py)) / self.det;
        let l3 = 1.0 - l1 - l2;
        let eps = -1e-4;
        if l1 < eps || l2 < eps || l3 < eps {
            None
        } else {
            Some([l1, l2, l3])
        }
    }

    /// The face's value at the texel whose weights are `l`.
    #[inline]
    fn value(&self, l: [f32; 3], cells: &Cells) -> Px {
        let f = &self.fuv;
        let fu = l[0] * f[0][0] + l[1] * f[1][0] + l[2] * f[2][0];
        let fv = l[0] * f[0][1] + l[1] * f[1][1] + l[2] * f[2][1];
        bilinear(&cells.px, cells.w, cells.h, fu, fv)
    }

    /// Whether the triangle covers texel (x, y).
    fn covers(&self, x: usize, y: usize) -> bool {
        (self.xa..=self.xb).contains(&x)
            && (self.ya..=self.yb).contains(&y)
            && self.weights(x, y as f32 + 0.5).is_some()
    }
}

/// A face's planned cells (`px` empty when the face could not be read: it bakes nothing, and
/// the conversion fails on the face set's deferred error).
struct Cells {
    px: Vec<Px>,
    w: usize,
    h: usize,
}

impl Cells {
    fn none() -> Cells {
        Cells {
            px: Vec::new(),
            w: 0,
            h: 0,
        }
    }

    fn of(set: &FaceSet, plan: &Plan, dec: &Decoder, f: usize) -> Cells {
        let res = plan.faces[f].res;
        let (w, h) = (res.u(), res.v());
        let px = planned_cells(&set.faces[f], dec, res);
        Cells {
            px: if px.len() == w * h { px } else { Vec::new() },
            w,
            h,
        }
    }
}

/// The unwrapped atlas and what the bake needs of it: its triangles by band of rows, which
/// texels they cover, and for every other texel the covered texel the dilation copies.
pub struct AtlasLayout {
    bake: AtlasBake,
    format: TexelFormat,
    w: usize,
    h: usize,
    levels: u32,
    tris: Vec<Option<Tri>>,
    /// log2 of the rows per band (the last band may be shorter).
    band_log2: u32,
    /// Per band, its triangles (indices into `tris`) in bake order.
    bins: Vec<Vec<u32>>,
    /// The uncovered texels in texel order, each with the covered texel whose value it takes.
    fill: Vec<(u32, u32)>,
    /// The values of the covered texels that fill texels of another band, by texel.
    far: Vec<(u32, Px)>,
    /// Whether any texel is covered (else the dilation has nothing to copy).
    any_covered: bool,
}

/// Unwraps the faces and lays out the bake of an atlas with a full (or `mip_cap`) box chain.
pub fn layout(
    set: &FaceSet,
    plan: &Plan,
    dec: &Decoder,
    padding: u32,
    mip_cap: u32,
) -> Result<AtlasLayout, AtlasError> {
    layout_in(set, plan, dec, padding, mip_cap, None)
}

/// [`layout`] with bands of 2^`band_log2` rows (`None`: [`band_log2`]'s).
fn layout_in(
    set: &FaceSet,
    plan: &Plan,
    dec: &Decoder,
    padding: u32,
    mip_cap: u32,
    band_log2: Option<u32>,
) -> Result<AtlasLayout, AtlasError> {
    let texels_per_unit = ptex_density(set, plan);
    // The atlas the density asks for, before xatlas packs it (with no area, none).
    let area: f64 = set.faces.iter().map(|f| quad_area(&f.corners)).sum();
    let want = area * (texels_per_unit as f64).powi(2);
    if !(texels_per_unit > 0.0 && texels_per_unit.is_finite() && area > 0.0) {
        return Err(AtlasError::Unwrap(
            "the faces have no area to unwrap".into(),
        ));
    }
    if want > (atlas::MAX_ATLAS_SIDE as f64).powi(2) {
        let side = want.sqrt().ceil() as u32;
        return Err(AtlasError::TooLarge {
            width: side,
            height: side,
            limit: atlas::MAX_ATLAS_SIDE,
        });
    }
    let quads: Vec<[[f32; 3]; 4]> = set.faces.iter().map(|f| f.corners).collect();
    let mut u = atlas::unwrap(
        &quads,
        &AtlasOptions {
            texels_per_unit,
            padding,
        },
    )?;
    // Whole 4×4 blocks, so that `--compress` can store the atlas as BC without padding or a
    // used size: the added columns and rows are dilated like any other gap, and the uvs (in
    // texels) are unchanged.
    u.width = u.width.next_multiple_of(4);
    u.height = u.height.next_multiple_of(4);
    let (w, h) = (u.width as usize, u.height as usize);
    let levels = full_levels(w, h).min(mip_cap.max(1));
    let band_log2 = band_log2.unwrap_or_else(|| self::band_log2(w, rayon::current_num_threads()));
    let tris: Vec<Option<Tri>> = (0..u.uv.len()).map(|t| Tri::new(&u, t, w, h)).collect();
    let bands = h.div_ceil(1 << band_log2);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (t, tri) in tris.iter().enumerate() {
        if let Some(tri) = tri {
            for bin in &mut bins[tri.ya >> band_log2..=tri.yb >> band_log2] {
                bin.push(t as u32);
            }
        }
    }
    let covered = coverage(&tris, &bins, w, h, band_log2);
    let stride = w.div_ceil(64);
    let empty = w * h
        - covered
            .iter()
            .map(|x| x.count_ones() as usize)
            .sum::<usize>();
    let fill = dilation(&covered, w, h, stride);
    let mut layout = AtlasLayout {
        bake: AtlasBake {
            unwrapped: u,
            padding,
            texels_per_unit,
            empty_share: empty as f64 / (w * h) as f64,
            preview: Vec::new(),
        },
        format: plan.format,
        w,
        h,
        levels,
        tris,
        band_log2,
        bins,
        fill,
        far: Vec::new(),
        any_covered: empty < w * h,
    };
    layout.far = layout.far_values(set, plan, dec);
    Ok(layout)
}

/// Rows per band, as a power of two: some 4 Mi texels of bands in flight in all (one per
/// thread; a band holds its texels as f32, their bytes and its decoded faces), and whole
/// faces in most bands; the bytes do not depend on it.
fn band_log2(w: usize, threads: usize) -> u32 {
    let texels = (8usize << 20) / threads.clamp(1, 64);
    let rows = (texels / w.max(1)).max(16);
    (usize::BITS - 1 - rows.leading_zeros()).clamp(4, 9)
}

/// One bit per texel (rows of `w.div_ceil(64)` words): whether a triangle covers it.
fn coverage(
    tris: &[Option<Tri>],
    bins: &[Vec<u32>],
    w: usize,
    h: usize,
    band_log2: u32,
) -> Vec<u64> {
    let stride = w.div_ceil(64);
    let mut bits = vec![0u64; h * stride];
    bits.par_chunks_mut(stride << band_log2)
        .zip(bins)
        .enumerate()
        .for_each(|(b, (chunk, bin))| {
            let r0 = b << band_log2;
            let r1 = r0 + chunk.len() / stride;
            for &t in bin {
                let Some(tri) = &tris[t as usize] else {
                    continue;
                };
                for y in tri.ya.max(r0)..=tri.yb.min(r1 - 1) {
                    let py = y as f32 + 0.5;
                    let row = &mut chunk[(y - r0) * stride..][..stride];
                    for x in tri.xa..=tri.xb {
                        if tri.weights(x, py).is_some() {
                            row[x / 64] |= 1 << (x % 64);
                        }
                    }
                }
            }
        });
    bits
}

/// The dilation's fill: for every uncovered texel, in texel order, the covered texel whose
/// value it takes. This is the breadth-first fill that starts from every covered texel in
/// texel order and visits each texel's left, right, upper and lower neighbour in turn, a
/// texel taking its value from the one that reached it first; the covered texels that have no
/// uncovered neighbour reach nothing and are skipped.
fn dilation(covered: &[u64], w: usize, h: usize, stride: usize) -> Vec<(u32, u32)> {
    let mut reached = covered.to_vec();
    let bit = |b: &[u64], i: usize| b[(i / w) * stride + (i % w) / 64] >> ((i % w) % 64) & 1 != 0;
    let set = |b: &mut [u64], i: usize| b[(i / w) * stride + (i % w) / 64] |= 1 << ((i % w) % 64);
    // (texel, the covered texel it copies), in the order the fill reaches them.
    let mut queue: Vec<(u32, u32)> = Vec::new();
    let visit = |reached: &mut [u64], queue: &mut Vec<(u32, u32)>, i: usize, root: u32| {
        let (x, y) = (i % w, i / w);
        let mut go = |j: usize| {
            if !bit(reached, j) {
                set(reached, j);
                queue.push((j as u32, root));
            }
        };
        if x > 0 {
            go(i - 1);
        }
        if x + 1 < w {
            go(i + 1);
        }
        if y > 0 {
            go(i - w);
        }
        if y + 1 < h {
            go(i + w);
        }
    };
    let last_mask = match w % 64 {
        0 => u64::MAX,
        r => (1u64 << r) - 1,
    };
    for y in 0..h {
        let row = &covered[y * stride..][..stride];
        for k in 0..stride {
            // The covered texels with an uncovered neighbour (beyond the edge counts as covered).
            let mask = if k + 1 == stride { last_mask } else { u64::MAX };
            let c = row[k];
            let left = (c << 1) | if k > 0 { row[k - 1] >> 63 } else { 1 };
            let right = (c >> 1)
                | if k + 1 < stride {
                    row[k + 1] << 63
                } else {
                    !(last_mask >> 1) & mask
                };
            let up = if y > 0 {
                covered[(y - 1) * stride + k]
            } else {
                u64::MAX
            };
            let down = if y + 1 < h {
                covered[(y + 1) * stride + k]
            } else {
                u64::MAX
            };
            let mut edge = c & !(left & right & up & down) & mask;
            while edge != 0 {
                let x = k * 64 + edge.trailing_zeros() as usize;
                edge &= edge - 1;
                let i = y * w + x;
                visit(&mut reached, &mut queue, i, i as u32);
            }
        }
    }
    let mut next = 0;
    while next < queue.len() {
        let (i, root) = queue[next];
        next += 1;
        visit(&mut reached, &mut queue, i as usize, root);
    }
    queue.par_sort_unstable_by_key(|&(j, _)| j);
    queue
}

impl AtlasLayout {
    pub fn width(&self) -> usize {
        self.w
    }

    pub fn height(&self) -> usize {
        self.h
    }

    /// The atlas array's shape, its levels to come from [`bake_into`](Self::bake_into).
    pub fn array(&self) -> TextureArray {
        TextureArray::new_streamed(
            format!("atlas_{}x{}", self.w, self.h),
            ArrayKind::Atlas,
            None,
            self.format,
            self.w,
            self.h,
            1,
            self.levels,
        )
    }

    fn band_of(&self, texel: u32) -> usize {
        (texel as usize / self.w) >> self.band_log2
    }

    /// The values of the covered texels that fill a texel of another band: each the value of
    /// the last triangle that covers it, as the band that holds it bakes it.
    fn far_values(&self, set: &FaceSet, plan: &Plan, dec: &Decoder) -> Vec<(u32, Px)> {
        let mut roots: Vec<u32> = self
            .fill
            .iter()
            .filter(|&&(j, r)| self.band_of(j) != self.band_of(r))
            .map(|&(_, r)| r)
            .collect();
        roots.sort_unstable();
        roots.dedup();
        // (face, triangle, texel), by face, so that each face is decoded once.
        let mut owned: Vec<(usize, u32, u32)> = roots
            .iter()
            .filter_map(|&r| {
                let (x, y) = (r as usize % self.w, r as usize / self.w);
                let t = *self.bins[self.band_of(r)].iter().rev().find(|&&t| {
                    self.tris[t as usize]
                        .as_ref()
                        .is_some_and(|tri| tri.covers(x, y))
                })?;
                Some((self.tris[t as usize].as_ref()?.face, t, r))
            })
            .collect();
        owned.sort_unstable();
        let groups: Vec<&[(usize, u32, u32)]> = owned.chunk_by(|a, b| a.0 == b.0).collect();
        let mut far: Vec<(u32, Px)> = groups
            .par_iter()
            .flat_map_iter(|g| {
                let cells = Cells::of(set, plan, dec, g[0].0);
                g.iter()
                    .filter_map(|&(_, t, r)| {
                        let tri = self.tris[t as usize].as_ref()?;
                        let (x, y) = (r as usize % self.w, r as usize / self.w);
                        let l = tri.weights(x, y as f32 + 0.5)?;
                        (!cells.px.is_empty()).then(|| (r, tri.value(l, &cells)))
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        far.sort_unstable_by_key(|&(r, _)| r);
        far
    }

    /// Bakes every band into `sink` as array `index` (opened there with [`array`](Self::array)'s
    /// shape) and returns the bake's figures with level 0 as 8-bit sRGB RGB rows (mesh.glb's
    /// preview: a real alpha's premultiplied colour shown as it is).
    pub fn bake_into(
        self,
        set: &FaceSet,
        plan: &Plan,
        dec: &Decoder,
        sink: &dyn LevelSink,
        index: usize,
    ) -> Result<(AtlasBake, Vec<u8>), OutputError> {
        let (w, h) = (self.w, self.h);
        let bh = 1usize << self.band_log2;
        // Levels reduced inside a band: while a level has at least 4 rows its rows pair up
        // (2j, 2j + 1), which a band of 2^k rows holds for k levels.
        let mut local = 0;
        while local < self.band_log2.min(self.levels - 1) && (h >> local) >= 4 {
            local += 1;
        }
        let mut preview = vec![0u8; w * h * 3];
        // The bands' buffers, reused from band to band and freed with the pool (a fresh one
        // per band cost as much in page faults as the stores).
        let pool = Pool::default();
        let tails: Vec<Vec<Px>> = preview
            .par_chunks_mut(bh * w * 3)
            .enumerate()
            .map(|(b, rgb)| self.bake_band(set, plan, dec, sink, index, b, local, rgb, &pool))
            .collect::<Result<_, _>>()?;
        drop(pool);
        // The levels past the bands', from their last level's rows.
        let (mut cw, mut ch) = (level_size(w, local), level_size(h, local));
        let mut cur: Vec<Px> = tails.into_iter().flatten().collect();
        for l in local + 1..self.levels {
            let (next, nw, nh) = reduce(&cur, cw, ch);
            (cur, cw, ch) = (next, nw, nh);
            let mut bytes = vec![0u8; cw * ch * self.format.bytes()];
            store_all(self.format, &cur, false, &mut bytes);
            sink.put(index, l as usize, 0, &bytes)?;
        }
        Ok((self.bake, preview))
    }

    /// Band `b`: its texels baked and filled, its levels 0..=`local` put, level 0 as sRGB
    /// RGB into `rgb`; returns its rows of level `local`.
    #[allow(clippy::too_many_arguments)]
    fn bake_band(
        &self,
        set: &FaceSet,
        plan: &Plan,
        dec: &Decoder,
        sink: &dyn LevelSink,
        index: usize,
        b: usize,
        local: u32,
        rgb: &mut [u8],
        pool: &Pool,
    ) -> Result<Vec<Px>, OutputError> {
        let w = self.w;
        let r0 = b << self.band_log2;
        let r1 = (r0 + (1 << self.band_log2)).min(self.h);
        let mut px = Pool::take(&pool.px);
        if !self.any_covered {
            px.clear();
        }
        // Every texel is baked or filled, unless no triangle covers any (then all are zero):
        // what the buffer held before does not matter.
        px.resize((r1 - r0) * w, [0.0; 4]);
        // The band's triangles in bake order, a later one overwriting: a face's two triangles
        // are neighbours in it, so each face is decoded once per band, or not at all when the
        // band before decoded it and handed it on.
        let mut carried = pool.carried_to(b);
        let mut keep: Vec<(usize, Cells)> = Vec::new();
        let mut cells = Cells::none();
        let (mut face, mut reaches) = (usize::MAX, false);
        for &t in &self.bins[b] {
            let Some(tri) = &self.tris[t as usize] else {
                continue;
            };
            if tri.face != face {
                let done = std::mem::replace(&mut cells, Cells::none());
                if reaches {
                    keep.push((face, done));
                } else {
                    scratch::give(done.px);
                }
                face = tri.face;
                reaches = false;
                cells = match carried.binary_search_by_key(&face, |c| c.0) {
                    Ok(k) => std::mem::replace(&mut carried[k].1, Cells::none()),
                    Err(_) => Cells::of(set, plan, dec, face),
                };
            }
            reaches |= tri.yb >= r1;
            if cells.px.is_empty() {
                continue;
            }
            for y in tri.ya.max(r0)..=tri.yb.min(r1 - 1) {
                let py = y as f32 + 0.5;
                let row = &mut px[(y - r0) * w..][tri.xa..=tri.xb];
                for (x, o) in (tri.xa..).zip(row) {
                    if let Some(l) = tri.weights(x, py) {
                        *o = tri.value(l, &cells);
                    }
                }
            }
        }
        if reaches {
            keep.push((face, cells));
        } else {
            scratch::give(cells.px);
        }
        for (_, c) in carried {
            scratch::give(c.px);
        }
        pool.carry_from(b, keep);
        // The uncovered texels, from their covered ones (here, or baked by another band).
        let base = (r0 * w) as u32;
        let lo = self.fill.partition_point(|&(j, _)| j < base);
        let hi = self.fill.partition_point(|&(j, _)| (j as usize) < r1 * w);
        for &(j, r) in &self.fill[lo..hi] {
            let v = if self.band_of(r) == b {
                px[(r - base) as usize]
            } else {
                match self.far.binary_search_by_key(&r, |&(t, _)| t) {
                    Ok(k) => self.far[k].1,
                    Err(_) => [0.0; 4],
                }
            };
            px[(j - base) as usize] = v;
        }
        let fmt = self.format;
        let bpp = fmt.bytes();
        let mut bytes = Pool::take(&pool.bytes);
        bytes.resize(px.len() * bpp, 0);
        store_all(fmt, &px, false, &mut bytes);
        preview_rows(fmt, &bytes, rgb);
        sink.put(index, 0, (r0 * w * bpp) as u64, &bytes)?;
        // The band's share of levels 1..=local, each reduced from the one before (`None`:
        // level 0, in `px`).
        let mut cur: Option<Vec<Px>> = None;
        let mut cw = w;
        for l in 1..=local {
            let src = cur.as_deref().unwrap_or(&px);
            let pairs = src.len() / cw / 2;
            let next = if pairs == 0 {
                Vec::new()
            } else {
                reduce(&src[..2 * pairs * cw], cw, 2 * pairs).0
            };
            cw = level_size(cw, 1);
            cur = Some(next);
            let cur = cur.as_deref().unwrap_or_default();
            bytes.truncate(cur.len() * bpp);
            store_all(fmt, cur, false, &mut bytes);
            sink.put(index, l as usize, ((r0 >> l) * cw * bpp) as u64, &bytes)?;
        }
        Pool::give(&pool.bytes, bytes);
        // The rows the levels past the bands' are reduced from (none when there are none).
        if local + 1 == self.levels {
            Pool::give(&pool.px, px);
            return Ok(Vec::new());
        }
        Ok(match cur {
            Some(cur) => {
                Pool::give(&pool.px, px);
                cur
            }
            // Bands of one row: level 0 itself.
            None => px,
        })
    }
}

/// Buffers the bands hand on to later bands (at most one of each per thread at a time), and
/// the decoded faces a band hands on to the next when that one has not started yet.
#[derive(Default)]
struct Pool {
    px: std::sync::Mutex<Vec<Vec<Px>>>,
    bytes: std::sync::Mutex<Vec<Vec<u8>>>,
    /// The bands started, and per band the faces it decoded that reach into the next one.
    carry: std::sync::Mutex<(Vec<bool>, Vec<Handed>)>,
}

/// A band and the decoded faces it hands on to the next, by face.
type Handed = (usize, Vec<(usize, Cells)>);

impl Pool {
    /// Band `b` starts: the faces band `b - 1` handed on, by face.
    fn carried_to(&self, b: usize) -> Vec<(usize, Cells)> {
        let mut c = self.carry.lock().unwrap_or_else(|p| p.into_inner());
        let (started, handed) = &mut *c;
        if started.len() <= b {
            started.resize(b + 1, false);
        }
        started[b] = true;
        match handed.iter().position(|h| h.0 + 1 == b) {
            Some(k) => handed.swap_remove(k).1,
            None => Vec::new(),
        }
    }

    /// Band `b` is done with `faces` (decoded, and reaching into band `b + 1`): kept for that
    /// band unless it has started already.
    fn carry_from(&self, b: usize, faces: Vec<(usize, Cells)>) {
        if faces.is_empty() {
            return;
        }
        let mut c = self.carry.lock().unwrap_or_else(|p| p.into_inner());
        let (started, handed) = &mut *c;
        if started.get(b + 1).copied().unwrap_or(false) {
            drop(c);
            for (_, f) in faces {
                scratch::give(f.px);
            }
        } else {
            handed.push((b, faces));
        }
    }

    fn take<T>(list: &std::sync::Mutex<Vec<Vec<T>>>) -> Vec<T> {
        list.lock()
            .unwrap_or_else(|p| p.into_inner())
            .pop()
            .unwrap_or_default()
    }

    fn give<T>(list: &std::sync::Mutex<Vec<Vec<T>>>, v: Vec<T>) {
        list.lock().unwrap_or_else(|p| p.into_inner()).push(v);
    }
}

/// Level-0 texel bytes of `fmt` as mesh.glb's preview shows them: 8-bit sRGB RGB of the
/// stored value ([`load`](super::load), then [`format::srgb::encode`] per channel). A preview
/// channel of an 8-bit format depends on one stored byte, so those go through a table per
/// channel made by that same path.
fn preview_rows(fmt: TexelFormat, bytes: &[u8], rgb: &mut [u8]) {
    let bpp = fmt.bytes();
    // Per preview channel, the stored byte it is made of (None: the same for every texel).
    let src: Option<[Option<usize>; 3]> = match fmt {
        TexelFormat::Rgba8Unorm | TexelFormat::Rgba8Srgb => Some([Some(0), Some(1), Some(2)]),
        TexelFormat::Rg8Unorm => Some([Some(0), Some(0), Some(0)]),
        TexelFormat::R8Unorm => Some([Some(0), None, None]),
        _ => None,
    };
    let Some(src) = src else {
        for (o, t) in rgb.chunks_exact_mut(3).zip(bytes.chunks_exact(bpp)) {
            let p = super::load(fmt, t);
            for c in 0..3 {
                o[c] = format::srgb::encode(p[c]);
            }
        }
        return;
    };
    let lut: [[u8; 256]; 3] = std::array::from_fn(|c| {
        std::array::from_fn(|v| {
            let mut t = [0u8; 4];
            if let Some(k) = src[c] {
                t[k] = v as u8;
            }
            format::srgb::encode(super::load(fmt, &t[..bpp])[c])
        })
    });
    let k = src.map(|s| s.unwrap_or(0));
    for (o, t) in rgb.chunks_exact_mut(3).zip(bytes.chunks_exact(bpp)) {
        o[0] = lut[0][t[k[0]] as usize];
        o[1] = lut[1][t[k[1]] as usize];
        o[2] = lut[2][t[k[2]] as usize];
    }
}

/// Unwraps and bakes into memory: the array holds one layer with a full (or `mip_cap`) box
/// chain; returns the bake's figures and level 0 as sRGB RGB (see [`AtlasLayout::bake_into`]).
pub fn bake(
    set: &FaceSet,
    plan: &Plan,
    dec: &Decoder,
    padding: u32,
    mip_cap: u32,
) -> Result<(TextureArray, AtlasBake, Vec<u8>), AtlasError> {
    bake_in(set, plan, dec, padding, mip_cap, None)
}

fn bake_in(
    set: &FaceSet,
    plan: &Plan,
    dec: &Decoder,
    padding: u32,
    mip_cap: u32,
    band_log2: Option<u32>,
) -> Result<(TextureArray, AtlasBake, Vec<u8>), AtlasError> {
    let layout = layout_in(set, plan, dec, padding, mip_cap, band_log2)?;
    let mut array = layout.array();
    let mut sink = MemorySink::default();
    let memory = |e: OutputError| AtlasError::Unwrap(format!("baking into memory: {e}"));
    sink.open(std::slice::from_ref(&array)).map_err(memory)?;
    let (bake, preview) = layout.bake_into(set, plan, dec, &sink, 0).map_err(memory)?;
    sink.fill(std::slice::from_mut(&mut array));
    Ok((array, bake, preview))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encode::mips::store_chain;
    use crate::settings::{Runtime, Settings};

    /// [`bilinear`] as it was written first (floor, not the cast).
    fn bilinear_floor(cells: &[Px], w: usize, h: usize, u: f32, v: f32) -> Px {
        let x = (u * w as f32 - 0.5).clamp(0.0, (w - 1) as f32);
        let y = (v * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let at = |i: usize, j: usize| cells[j * w + i];
        std::array::from_fn(|c| {
            let a = at(x0, y0)[c] * (1.0 - fx) + at(x1, y0)[c] * fx;
            let b = at(x0, y1)[c] * (1.0 - fx) + at(x1, y1)[c] * fx;
            a * (1.0 - fy) + b * fy
        })
    }

    /// The bake of the whole atlas at once, as the converter did it before the bands: each
    /// face's texels in face order, a breadth-first fill from a queue of every covered texel,
    /// the box chain of the whole level 0; returns the levels, the empty share and the sRGB
    /// RGB of level 0.
    fn whole(
        u: &Unwrapped,
        set: &FaceSet,
        plan: &Plan,
        dec: &Decoder,
        levels: u32,
    ) -> (Vec<Vec<u8>>, f64, Vec<u8>) {
        let (w, h) = (u.width as usize, u.height as usize);
        let baked: Vec<Vec<(usize, Px)>> = (0..set.faces.len())
            .map(|f| {
                let res = plan.faces[f].res;
                let cells = planned_cells(&set.faces[f], dec, res);
                let (cw, ch) = (res.u(), res.v());
                let mut out = Vec::new();
                for t in [2 * f, 2 * f + 1] {
                    let p = u.uv[t];
                    let fuv = atlas::triangle_face_uv(t);
                    let fold = |k: usize, init: f32, m: fn(f32, f32) -> f32| {
                        p.iter().map(|q| q[k]).fold(init, m)
                    };
                    let (x0, x1) = (
                        fold(0, f32::INFINITY, f32::min),
                        fold(0, f32::NEG_INFINITY, f32::max),
                    );
                    let (y0, y1) = (
                        fold(1, f32::INFINITY, f32::min),
                        fold(1, f32::NEG_INFINITY, f32::max),
                    );
                    let det = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                        - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
                    if det.abs() < 1e-12 {
                        continue;
                    }
                    let xa = (x0 - 0.5).floor().max(0.0) as usize;
                    let xb = ((x1 - 0.5).ceil().max(0.0) as usize).min(w - 1);
                    let ya = (y0 - 0.5).floor().max(0.0) as usize;
                    let yb = ((y1 - 0.5).ceil().max(0.0) as usize).min(h - 1);
                    for y in ya..=yb {
                        for x in xa..=xb {
                            let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                            let l1 = ((p[1][0] - px) * (p[2][1] - py)
                                - (p[2][0] - px) * (p[1][1] - py))
                                / det;
                            let l2 = ((p[2][0] - px) * (p[0][1] - py)
                                - (p[0][0] - px) * (p[2][1] - py))
                                / det;
                            let l3 = 1.0 - l1 - l2;
                            let eps = -1e-4;
                            if l1 < eps || l2 < eps || l3 < eps {
                                continue;
                            }
                            let fu = l1 * fuv[0][0] + l2 * fuv[1][0] + l3 * fuv[2][0];
                            let fv = l1 * fuv[0][1] + l2 * fuv[1][1] + l3 * fuv[2][1];
                            out.push((y * w + x, bilinear_floor(&cells, cw, ch, fu, fv)));
                        }
                    }
                }
                out
            })
            .collect();
        let mut img = vec![[0f32; 4]; w * h];
        let mut covered = vec![false; w * h];
        for (i, p) in baked.into_iter().flatten() {
            img[i] = p;
            covered[i] = true;
        }
        let empty = covered.iter().filter(|&&c| !c).count();
        let mut queue: std::collections::VecDeque<usize> =
            (0..w * h).filter(|&i| covered[i]).collect();
        while let Some(i) = queue.pop_front() {
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if !covered[j] {
                    covered[j] = true;
                    img[j] = img[i];
                    queue.push_back(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        let bpp = plan.format.bytes();
        let mut out: Vec<Vec<u8>> = (0..levels)
            .map(|l| vec![0u8; level_size(w, l) * level_size(h, l) * bpp])
            .collect();
        let mut outs: Vec<&mut [u8]> = out.iter_mut().map(|l| l.as_mut_slice()).collect();
        store_chain(plan.format, img, w, h, false, &mut outs);
        let rgb = out[0]
            .chunks_exact(bpp)
            .flat_map(|t| {
                let p = super::super::load(plan.format, t);
                [0, 1, 2].map(|c| format::srgb::encode(p[c]))
            })
            .collect();
        (out, empty as f64 / (w * h) as f64, rgb)
    }

    /// Banded bakes (bands of 1 to 512 rows, and mip caps) give the whole-atlas bake's bytes;
    /// returns how many texels filled a texel of another band with bands of 2 rows.
    fn bands_bake_the_whole_atlas(
        tag: &str,
        mesh: Option<std::path::PathBuf>,
        ptx: &std::path::Path,
    ) -> usize {
        let mut s = Settings::new(mesh, ptx.to_path_buf(), std::env::temp_dir());
        s.runtimes = vec![Runtime::Atlas];
        let set = FaceSet::load_for(&s).unwrap_or_else(|e| panic!("{tag}: {e}"));
        let plan = Plan::new(&set, &s, None).unwrap_or_else(|e| panic!("{tag}: {e}"));
        let dec = Decoder::with_color_space(set.format, s.color_space);
        for (cap, padding) in [(u32::MAX, 4), (1, 2), (3, 0)] {
            let mut want = None;
            for band_log2 in [0, 1, 2, 3, 5, 9] {
                let (a, bake, rgb) = bake_in(&set, &plan, &dec, padding, cap, Some(band_log2))
                    .unwrap_or_else(|e| panic!("{tag}: {e}"));
                let (levels, empty, wrgb) = want.get_or_insert_with(|| {
                    whole(&bake.unwrapped, &set, &plan, &dec, a.levels.len() as u32)
                });
                let at =
                    format!("{tag}, mip cap {cap}, padding {padding}, bands of 2^{band_log2} rows");
                assert_eq!(a.levels.len(), levels.len(), "{at}");
                for (l, (got, want)) in a.levels.iter().zip(levels.iter()).enumerate() {
                    assert!(got == want, "{at}: level {l} differs");
                }
                assert_eq!(bake.empty_share, *empty, "{at}");
                assert!(rgb == *wrgb, "{at}: preview differs");
            }
        }
        layout_in(&set, &plan, &dec, 4, u32::MAX, Some(1)).map_or(0, |l| l.far.len())
    }

    #[test]
    fn banded_bakes_are_the_whole_atlas_bake() {
        let dir = std::env::temp_dir().join(format!("ptexpack-atlas-bands-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let grid = dir.join("grid.ptx");
        crate::input::synth::write_grid_asset(&grid, 40, 16).expect("grid");
        let mut far = bands_bake_the_whole_atlas("grid", None, &grid);
        let strips = dir.join("strips.ptx");
        crate::input::synth::write_strip_asset(&strips, 5).expect("strips");
        far += bands_bake_the_whole_atlas("strips", None, &strips);
        crate::input::synth::write_example(&dir).expect("example");
        far += bands_bake_the_whole_atlas(
            "example",
            Some(dir.join("cube.obj")),
            &dir.join("cube.ptx"),
        );
        // The fills across bands were exercised.
        assert!(far > 0);
        let _ = std::fs::remove_dir_all(&dir);
        let Some(shared) = testkit::fixtures::shared_fixtures("banded atlas bakes of the fixtures")
        else {
            return;
        };
        let ptex = shared.join("ptex");
        for (mesh, ptx) in [
            ("disney/teapot/teapot.obj", "disney/teapot/teapot.ptx"),
            (
                "disney/holeycube/holeycube.obj",
                "disney/holeycube/holeycube.ptx",
            ),
            ("generated/cube.obj", "generated/cube_rgba_f16.ptx"),
            ("generated/house.obj", "generated/house_subfaces_rgb8.ptx"),
        ] {
            bands_bake_the_whole_atlas(ptx, Some(ptex.join(mesh)), &ptex.join(ptx));
        }
    }
}
