//! Block compression of the encoded arrays (`--compress`, DESIGN §5): BC7 / BC1 for 8-bit
//! colour, BC5 for grey, BC6H for HDR colour (bc/hdr.rs; not agreed), BC4 for the coverage
//! one-arrays, with intel_tex_2's ISPC kernels; and the boundary agreement under compression (§4.2): a lossy 4×4 block encoder
//! gives each face's copy of a shared boundary sample its own error, so after a plain encode
//! the corner-sampled level 0's boundary samples are decoded (bcdec_rs), pushed back towards
//! their agreed value by error feedback, and their blocks re-encoded, a bounded number of
//! passes, keeping per block what measures best. After the passes, BC5 boundary blocks are
//! refitted per channel towards the agreed values (`bc/refit.rs`), and each shared sample's
//! index bits are edited on their own (`bc/index.rs`: that changes no other texel) to the
//! palette entry that agrees best with the other faces' copies.
//!
//! Block alignment: level 0 of a compressed array has sides that are multiples of 4. The
//! corner-sampled (2^u+1) and bordered (2^u+2) layouts are padded (edge texels replicated) to
//! P = the next multiple of 4; a runtime maps uv into the used N texels with N from the face
//! table (`faces.bin` ulog2/vlog2) and P from the texture, s = (uv·(N−k)+k/2)/P, so it never
//! samples the padding at level 0. The GPU makes level L of the padded texture P >> L wide,
//! not N >> L, so the baked levels ≥ 1 are resampled (linear) to the padded chain's texel
//! centres through the same s. Cell-centred arrays and pages are compressed only where their
//! sides are multiples of 4 already (no padding), and classes of at most 4×4 texels stay
//! uncompressed: they gain nothing. Every array of a class takes the same decision, so a
//! one-array always has its colour array's size.
//!
//! Deterministic: every (array, level, layer) image is compressed on its own and the results
//! are collected in order, whatever the thread count; the kernels' output depends only on
//! the input and the instruction set they dispatch to (the same on one machine).

use rayon::prelude::*;

mod hdr;
mod index;
mod refit;
mod refit7;

pub use hdr::encode as encode_bc6h;

use ptex::format::DataType;

use super::links::Links;
use super::{ArrayKind, Encoded, TextureArray};
use crate::input::faceset::FaceSet;
use crate::plan::{Plan, TexelFormat};
use crate::settings::{BcQuality, Compression, Settings};

/// Why `--compress` cannot apply to this source (a usage error, before any work; what
/// cannot apply whatever the source, `Settings::validate` refused already).
pub fn check(
    settings: &Settings,
    data_type: DataType,
    alpha: bool,
    grey: bool,
) -> Result<(), String> {
    let c = settings.compress;
    if c == Compression::None {
        return Ok(());
    }
    let hdr = data_type != DataType::U8;
    let src = format!(
        "{} holds {} data{}",
        settings.ptex.display(),
        data_type.name(),
        if alpha { " with an alpha channel" } else { "" }
    );
    match c {
        // Grey 8-bit sources are stored rg8unorm (value, coverage or alpha): BC5's two
        // channels, no more.
        Compression::Bc5 | Compression::Auto if grey && !hdr => Ok(()),
        Compression::Bc7 | Compression::Bc1 if grey && !hdr => Err(format!(
            "--compress {}: {src} in one colour channel, stored as rg8unorm (value and \
             coverage or alpha), which BC5 holds (use --compress bc5 or auto)",
            c.name()
        )),
        Compression::Bc7 | Compression::Bc1 if hdr => Err(format!(
            "--compress {} stores 8-bit colour; {src} (use --compress bc6h or auto)",
            c.name()
        )),
        Compression::Bc1 if alpha => Err(format!(
            "--compress bc1 has no alpha beyond one bit; {src} (use --compress bc7)"
        )),
        Compression::Bc6h if !hdr => Err(format!(
            "--compress bc6h stores half floats; {src} (use --compress bc7 or auto)"
        )),
        Compression::Bc6h | Compression::Auto if hdr && alpha => Err(format!(
            "BC6H has no alpha channel and {src}; keep it uncompressed (--compress none)"
        )),
        Compression::Bc6h | Compression::Auto if hdr && grey => Err(format!(
            "--compress {}: {src} in one colour channel, stored as two (value and coverage); \
             BC6H would spend three on it and BC5 holds 8-bit unorm only (--compress none)",
            c.name()
        )),
        // HDR colour: BC6H, with the coverage in BC4 one-arrays (the plan separates it).
        Compression::Bc6h | Compression::Auto if hdr => Ok(()),
        Compression::Bc4 | Compression::Bc5 => Err(format!(
            "--compress {}: {src}; BC5 holds the two channels of grey 8-bit sources \
             (rg8unorm), BC4 only the one-arrays (under bc7, bc1, bc5 and auto); colour \
             arrays hold four channels (use --compress bc7 or auto)",
            c.name(),
        )),
        _ => Ok(()),
    }
}

/// One compressed array: the block data of every level at the padded size.
#[derive(Debug, Clone, PartialEq)]
pub struct Compressed {
    pub format: TexelFormat,
    /// Level 0 size in the file (multiples of 4).
    pub width: u32,
    pub height: u32,
    /// The encoded array's level 0 size (what a runtime samples).
    pub used_width: u32,
    pub used_height: u32,
    /// Per level: every layer's blocks, layer after layer, block rows of increasing v.
    pub levels: Vec<Vec<u8>>,
}

impl Compressed {
    pub fn payload_bytes(&self) -> u64 {
        self.levels.iter().map(|l| l.len() as u64).sum()
    }
}

/// Mismatch of the boundary samples two or more faces share, in storage steps (1/255).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Mismatch {
    pub max: f64,
    pub mean: f64,
    /// Samples (edge) or vertices measured.
    pub count: u64,
}

/// Boundary agreement of the corner-sampled arrays before and after the agreement passes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Agreement {
    pub plain_edges: Mismatch,
    pub plain_vertices: Mismatch,
    pub edges: Mismatch,
    pub vertices: Mismatch,
    /// Passes allowed, and run (they stop early once no block improves).
    pub passes: u32,
    pub passes_run: u32,
}

/// What [`compress`] made.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BcOutput {
    /// Per array of [`Encoded::arrays`], its compressed form (`None`: stored as it is).
    pub arrays: Vec<Option<Compressed>>,
    /// `None` where no corner-sampled array was compressed.
    pub agreement: Option<Agreement>,
}

/// The block format an array takes under `mode`, or `None` (stays as it is).
fn target_format(mode: Compression, a: &TextureArray, plan: &Plan) -> Option<TexelFormat> {
    if mode == Compression::None {
        return None;
    }
    let eligible = match (a.kind, a.class) {
        (ArrayKind::Page | ArrayKind::Atlas, _) => {
            a.width.is_multiple_of(4) && a.height.is_multiple_of(4) && a.width >= 8
        }
        (_, Some(c)) => {
            let r = plan.classes.get(c as usize)?.res;
            let (u, v) = (r.u(), r.v());
            let big = u >= 4 && v >= 4 && u * v > 16;
            match a.kind {
                // Padded to whole blocks.
                ArrayKind::Corner | ArrayKind::CornerOne | ArrayKind::Bordered => big,
                _ => big && a.width.is_multiple_of(4) && a.height.is_multiple_of(4),
            }
        }
        _ => false,
    };
    if !eligible {
        return None;
    }
    match a.format {
        TexelFormat::R8Unorm => Some(TexelFormat::Bc4Unorm),
        // `check` let only bc5 and auto through for grey sources.
        TexelFormat::Rg8Unorm => Some(TexelFormat::Bc5Unorm),
        TexelFormat::Rgba8Unorm => Some(if mode == Compression::Bc1 {
            TexelFormat::Bc1Unorm
        } else {
            TexelFormat::Bc7Unorm
        }),
        TexelFormat::Rgba8Srgb => Some(if mode == Compression::Bc1 {
            TexelFormat::Bc1Srgb
        } else {
            TexelFormat::Bc7Srgb
        }),
        // `check` let only bc6h and auto through for HDR colour.
        TexelFormat::Rgba16Float | TexelFormat::Rgba32Float => Some(TexelFormat::Bc6hUfloat),
        // Refused by `check` (HDR); the encoder makes no other format.
        _ => None,
    }
}

/// Where the used texels of level 0 sit in the texture: k = 1 for corner-sampled (uv 0 and 1
/// on texel centres), 2 for bordered, 0 for cell-centred layouts and pages.
fn padded(n: u32) -> u32 {
    n.next_multiple_of(4)
}

/// Per padded texel j of a level (len `pl`): the two source texels of the baked level (len
/// `nl`) and the weight of the second, for the same s (see the module comment).
fn axis_taps(n: u32, p: u32, l: u32) -> Vec<(usize, usize, f32)> {
    let nl = (n >> l).max(1) as usize;
    let pl = (p >> l).max(1) as usize;
    (0..pl)
        .map(|j| {
            let s = (j as f64 + 0.5) / pl as f64 * p as f64 / n as f64;
            let x = (s * nl as f64 - 0.5).clamp(0.0, (nl - 1) as f64);
            let i0 = x.floor() as usize;
            let f = x - i0 as f64;
            // Exact copies where the positions coincide (level 0, unpadded arrays).
            if f < 1e-9 {
                (i0, i0, 0.0)
            } else {
                (i0, (i0 + 1).min(nl - 1), f as f32)
            }
        })
        .collect()
}

/// One layer of level `l` of `a` at the padded size `p`, whole blocks (rows and columns
/// beyond the level's size replicate its last ones, as a block of a small level holds them),
/// `out_bpt` bytes per texel: channel `c` of source texel `i` is `read(src, i, c)`, and
/// `write(texel, c, v)` stores the bilinear value `v` of output channels `0..channels`.
pub(super) fn resample_padded(
    a: &TextureArray,
    l: usize,
    layer: usize,
    p: (u32, u32),
    (channels, out_bpt): (usize, usize),
    read: impl Fn(&[u8], usize, usize) -> f32,
    write: impl Fn(&mut [u8], usize, f32),
) -> (Vec<u8>, usize, usize) {
    let bpt = a.format.bytes();
    let (nw, nh) = a.level_dims(l);
    let tu = axis_taps(a.width, p.0, l as u32);
    let tv = axis_taps(a.height, p.1, l as u32);
    let (pw, ph) = (tu.len(), tv.len());
    let (bw, bh) = (pw.next_multiple_of(4), ph.next_multiple_of(4));
    let src = &a.levels[l][layer * nw * nh * bpt..(layer + 1) * nw * nh * bpt];
    let mut out = vec![0u8; bw * bh * out_bpt];
    for y in 0..bh {
        let (j0, j1, fy) = tv[y.min(ph - 1)];
        for x in 0..bw {
            let (i0, i1, fx) = tu[x.min(pw - 1)];
            let texel = &mut out[(y * bw + x) * out_bpt..(y * bw + x + 1) * out_bpt];
            for c in 0..channels {
                let t = |i: usize, j: usize| read(src, j * nw + i, c);
                let v = if fx == 0.0 && fy == 0.0 {
                    t(i0, j0)
                } else {
                    let a0 = t(i0, j0) * (1.0 - fx) + t(i1, j0) * fx;
                    let a1 = t(i0, j1) * (1.0 - fx) + t(i1, j1) * fx;
                    a0 * (1.0 - fy) + a1 * fy
                };
                write(texel, c, v);
            }
        }
    }
    (out, bw, bh)
}

/// [`resample_padded`] of an 8-bit array (1, 2 or 4 bytes per texel), byte by byte.
fn padded_image(
    a: &TextureArray,
    l: usize,
    layer: usize,
    p: (u32, u32),
) -> (Vec<u8>, usize, usize) {
    let bpt = a.format.bytes();
    resample_padded(
        a,
        l,
        layer,
        p,
        (bpt, bpt),
        |src, i, c| src[i * bpt + c] as f32,
        |t, c, v| t[c] = v.round().clamp(0.0, 255.0) as u8,
    )
}

/// [`padded_image`] as the encoder and the agreement work on it: grey (R, G) texels widened to
/// (R, G, 0, 255), so that BC5 shares BC7's four-byte texel path; other formats as they are.
fn working_image(
    a: &TextureArray,
    l: usize,
    layer: usize,
    p: (u32, u32),
) -> (Vec<u8>, usize, usize) {
    let (img, w, h) = padded_image(a, l, layer, p);
    if a.format != TexelFormat::Rg8Unorm {
        return (img, w, h);
    }
    let wide = img
        .chunks_exact(2)
        .flat_map(|t| [t[0], t[1], 0, 255])
        .collect();
    (wide, w, h)
}

fn bc7_settings(q: BcQuality, alpha: bool) -> intel_tex_2::bc7::EncodeSettings {
    use intel_tex_2::bc7::*;
    match (q, alpha) {
        (BcQuality::UltraFast, false) => opaque_ultra_fast_settings(),
        (BcQuality::VeryFast, false) => opaque_very_fast_settings(),
        (BcQuality::Fast, false) => opaque_fast_settings(),
        (BcQuality::Basic, false) => opaque_basic_settings(),
        (BcQuality::Slow, false) => opaque_slow_settings(),
        (BcQuality::UltraFast, true) => alpha_ultra_fast_settings(),
        (BcQuality::VeryFast, true) => alpha_very_fast_settings(),
        (BcQuality::Fast, true) => alpha_fast_settings(),
        (BcQuality::Basic, true) => alpha_basic_settings(),
        (BcQuality::Slow, true) => alpha_slow_settings(),
    }
}

/// Encodes one image of whole blocks (`w`, `h` multiples of 4; texels as `format` expects:
/// RGBA8, or R8 for BC4).
pub fn encode_image(
    format: TexelFormat,
    q: BcQuality,
    alpha: bool,
    data: &[u8],
    w: usize,
    h: usize,
) -> Vec<u8> {
    use intel_tex_2::{RSurface, RgSurface, RgbaSurface};
    match format {
        // The working image holds (R, G, 0, 255) per texel (see `working_image`).
        TexelFormat::Bc5Unorm => {
            let rg: Vec<u8> = data.chunks_exact(4).flat_map(|t| [t[0], t[1]]).collect();
            intel_tex_2::bc5::compress_blocks(&RgSurface {
                data: &rg,
                width: w as u32,
                height: h as u32,
                stride: 2 * w as u32,
            })
        }
        TexelFormat::Bc4Unorm => intel_tex_2::bc4::compress_blocks(&RSurface {
            data,
            width: w as u32,
            height: h as u32,
            stride: w as u32,
        }),
        TexelFormat::Bc1Unorm | TexelFormat::Bc1Srgb => {
            intel_tex_2::bc1::compress_blocks(&RgbaSurface {
                data,
                width: w as u32,
                height: h as u32,
                stride: 4 * w as u32,
            })
        }
        _ => intel_tex_2::bc7::compress_blocks(
            &bc7_settings(q, alpha),
            &RgbaSurface {
                data,
                width: w as u32,
                height: h as u32,
                stride: 4 * w as u32,
            },
        ),
    }
}

/// Decodes one block to RGBA8 (BC4: R in every channel but A = 255).
pub fn decode_block(format: TexelFormat, block: &[u8]) -> [[u8; 4]; 16] {
    let mut out = [[0u8; 4]; 16];
    match format {
        TexelFormat::Bc5Unorm => {
            let mut rg = [0u8; 32];
            bcdec_rs::bc5(block, &mut rg, 8, false);
            for (o, t) in out.iter_mut().zip(rg.chunks_exact(2)) {
                *o = [t[0], t[1], 0, 255];
            }
        }
        TexelFormat::Bc4Unorm => {
            let mut r = [0u8; 16];
            bcdec_rs::bc4(block, &mut r, 4, false);
            for (o, v) in out.iter_mut().zip(r) {
                *o = [v, v, v, 255];
            }
        }
        TexelFormat::Bc1Unorm | TexelFormat::Bc1Srgb => {
            let mut d = [0u8; 64];
            bcdec_rs::bc1(block, &mut d, 16);
            for (i, o) in out.iter_mut().enumerate() {
                o.copy_from_slice(&d[4 * i..4 * i + 4]);
            }
        }
        _ => {
            let mut d = [0u8; 64];
            bcdec_rs::bc7(block, &mut d, 16);
            for (i, o) in out.iter_mut().enumerate() {
                o.copy_from_slice(&d[4 * i..4 * i + 4]);
            }
        }
    }
    out
}

/// Decodes a whole image of `w` × `h` texels (whole blocks) to RGBA8.
pub fn decode_image(format: TexelFormat, blocks: &[u8], w: usize, h: usize) -> Vec<[u8; 4]> {
    let bb = format.bytes();
    let bw = w / 4;
    let mut out = vec![[0u8; 4]; w * h];
    for by in 0..h / 4 {
        for bx in 0..bw {
            let k = by * bw + bx;
            let d = decode_block(format, &blocks[k * bb..(k + 1) * bb]);
            for (i, t) in d.iter().enumerate() {
                out[(4 * by + i / 4) * w + 4 * bx + i % 4] = *t;
            }
        }
    }
    out
}

/// Compresses `encoded`'s arrays under `settings.compress` and runs the boundary agreement on
/// the corner-sampled ones. `set` gives the adjacency.
pub fn compress(encoded: &Encoded, set: &FaceSet, plan: &Plan, settings: &Settings) -> BcOutput {
    let mode = settings.compress;
    let alpha = plan.separate_coverage;
    let q = settings.bc_quality;
    let formats: Vec<Option<TexelFormat>> = encoded
        .arrays
        .iter()
        .map(|a| target_format(mode, a, plan))
        .collect();
    // Every (array, level, layer) image on its own, in parallel, collected in order.
    let jobs: Vec<(usize, usize, usize)> = encoded
        .arrays
        .iter()
        .enumerate()
        .filter(|(i, _)| formats[*i].is_some())
        .flat_map(|(i, a)| {
            (0..a.levels.len()).flat_map(move |l| (0..a.layers as usize).map(move |s| (i, l, s)))
        })
        .collect();
    let images: Vec<Vec<u8>> = jobs
        .par_iter()
        .map(|&(i, l, s)| {
            let a = &encoded.arrays[i];
            let p = (padded(a.width), padded(a.height));
            let f = formats[i].unwrap_or(TexelFormat::Bc7Unorm);
            if f == TexelFormat::Bc6hUfloat {
                let (img, w, h) = hdr::working_image(a, l, s, p);
                return hdr::encode(q, &img, w, h);
            }
            let (img, w, h) = working_image(a, l, s, p);
            encode_image(f, q, alpha, &img, w, h)
        })
        .collect();
    let mut arrays: Vec<Option<Compressed>> = encoded
        .arrays
        .iter()
        .zip(&formats)
        .map(|(a, f)| {
            f.map(|format| Compressed {
                format,
                width: padded(a.width),
                height: padded(a.height),
                used_width: a.width,
                used_height: a.height,
                levels: vec![Vec::new(); a.levels.len()],
            })
        })
        .collect();
    for (&(i, l, _), img) in jobs.iter().zip(images) {
        if let Some(c) = arrays[i].as_mut() {
            c.levels[l].extend_from_slice(&img);
        }
    }
    let agreement = agree(encoded, set, plan, settings, &mut arrays, alpha);
    BcOutput { arrays, agreement }
}

// ---------------------------------------------------------------------------------------------
// Boundary agreement

/// A texel of level 0 of a corner-sampled array: (array, layer, x, y).
type Texel = (usize, usize, usize, usize);

/// The shared boundary samples of the corner-sampled level 0 (§4.2).
struct Boundary {
    /// Per face edge segment and own inner sample: the own texel, and the neighbour's edge as
    /// two texels and the weight of the second (its linear function at the same point).
    edges: Vec<(Texel, Texel, Texel, f32)>,
    /// Per vertex group: the member samples.
    vertices: Vec<Vec<Texel>>,
    /// Every boundary sample that has a partner (what the passes adjust).
    shared: Vec<Texel>,
}

fn corner_xy(u: usize, v: usize, e: usize, i: usize) -> (usize, usize) {
    match e {
        0 => (i, 0),
        1 => (u, i),
        2 => (u - i, v),
        _ => (0, v - i),
    }
}

fn boundary(encoded: &Encoded, set: &FaceSet, plan: &Plan) -> Boundary {
    let links = Links::build(&set.faces);
    let corner_of: Vec<Option<usize>> = (0..plan.classes.len())
        .map(|c| {
            encoded
                .arrays
                .iter()
                .position(|a| a.kind == ArrayKind::Corner && a.class == Some(c as u32))
        })
        .collect();
    let texel = |f: usize, e: usize, i: usize| -> Option<Texel> {
        let pf = &plan.faces[f];
        let a = corner_of.get(pf.class as usize).copied().flatten()?;
        let (x, y) = corner_xy(pf.res.u(), pf.res.v(), e, i);
        Some((a, pf.slice as usize, x, y))
    };
    let len = |f: usize, e: usize| {
        let r = plan.faces[f].res;
        if e.is_multiple_of(2) {
            r.u()
        } else {
            r.v()
        }
    };
    let mut edges = Vec::new();
    let mut shared = Vec::new();
    for f in 0..plan.faces.len() {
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
                    shared.push(own);
                    if t == seg.t0 || t == seg.t1 {
                        continue; // segment ends: vertex groups
                    }
                    let x = (seg.map(t) * ng as f32).clamp(0.0, ng as f32);
                    let j0 = (x.floor() as usize).min(ng);
                    let j1 = (j0 + 1).min(ng);
                    let w = x - j0 as f32;
                    if let (Some(a), Some(b)) = (texel(g, e2, j0), texel(g, e2, j1)) {
                        edges.push((own, a, b, w));
                    }
                }
            }
        }
    }
    let mut vertices = Vec::new();
    for grp in &links.groups {
        let mut m: Vec<Texel> = grp
            .members
            .iter()
            .filter_map(|&(f, c)| texel(f as usize, c as usize, 0))
            .collect();
        if let Some((f, e)) = grp.t_junction {
            let n = len(f as usize, e as usize);
            if n >= 2 {
                if let Some(t) = texel(f as usize, e as usize, n / 2) {
                    m.push(t);
                }
            }
        }
        if m.len() >= 2 {
            vertices.push(m);
        }
    }
    shared.sort_unstable();
    shared.dedup();
    Boundary {
        edges,
        vertices,
        shared,
    }
}

/// Level 0 of every corner-sampled array as the runtimes see it: decoded where compressed.
struct Level0<'a> {
    encoded: &'a Encoded,
    /// Per array: decoded RGBA8 of every layer at the padded width (compressed arrays only).
    decoded: Vec<Option<Vec<[u8; 4]>>>,
}

impl Level0<'_> {
    fn get(&self, t: Texel) -> [f32; 4] {
        let (a, s, x, y) = t;
        let arr = &self.encoded.arrays[a];
        match &self.decoded[a] {
            Some(d) => {
                let (w, h) = (padded(arr.width) as usize, padded(arr.height) as usize);
                d[(s * h + y) * w + x].map(|c| c as f32)
            }
            None => {
                let (w, h) = (arr.width as usize, arr.height as usize);
                let b = arr.format.bytes();
                let o = ((s * h + y) * w + x) * b;
                // As the working images hold texels: grey (R, G) as (R, G, 0, 255).
                let mut p = [0.0, 0.0, 0.0, 255.0];
                for (c, v) in p.iter_mut().enumerate().take(b.min(4)) {
                    *v = arr.levels[0][o + c] as f32;
                }
                p
            }
        }
    }
}

fn measure(b: &Boundary, l0: &Level0) -> (Mismatch, Mismatch) {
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
        let (p, qa, qc) = (l0.get(own), l0.get(a), l0.get(c));
        (0..4)
            .map(|k| (p[k] - (qa[k] * (1.0 - w) + qc[k] * w)).abs() as f64)
            .fold(0.0, f64::max)
    }));
    let vertices = stat(&mut b.vertices.iter().map(|m| {
        let vals: Vec<[f32; 4]> = m.iter().map(|&t| l0.get(t)).collect();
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

/// Each shared sample's common target for this pass (see [`AgreeArray::target`]): along an
/// edge, the mean m of the own sample and the partner's linear function there, the partner's
/// two samples moved by the same m − q; at a vertex, the members' mean.
fn set_targets(
    b: &Boundary,
    l0: &Level0,
    work: &mut [AgreeArray],
    slot: &[Option<usize>],
    dims: &dyn Fn(usize) -> (usize, usize, usize),
) {
    let mut acc: Vec<Vec<[f32; 5]>> = work.iter().map(|w| vec![[0.0; 5]; w.role.len()]).collect();
    let mut add = |t: Texel, v: [f32; 4], wt: f32| {
        let (a, s, x, y) = t;
        if let Some(k) = slot[a] {
            let h = dims(a).1;
            let i = (s * h + y) * work[k].w + x;
            let e = &mut acc[k][i];
            for c in 0..4 {
                e[c] += wt * v[c];
            }
            e[4] += wt;
        }
    };
    for &(own, pa, pc, w) in &b.edges {
        let (d, da, dc) = (l0.get(own), l0.get(pa), l0.get(pc));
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
    for g in &b.vertices {
        let vals: Vec<[f32; 4]> = g.iter().map(|&t| l0.get(t)).collect();
        let n = vals.len() as f32;
        let m: [f32; 4] =
            std::array::from_fn(|k| (vals.iter().map(|v| v[k]).sum::<f32>() / n).round());
        for &t in g {
            add(t, m, 2.0);
        }
    }
    for (wk, acc) in work.iter_mut().zip(acc) {
        for (i, e) in acc.iter().enumerate() {
            wk.target[i] = if e[4] > 0.0 {
                std::array::from_fn(|k| e[k] / e[4])
            } else {
                std::array::from_fn(|k| wk.orig[4 * i + k] as f32)
            };
        }
    }
}

/// Weight of a boundary texel's error against an interior one's in a block's cost: the
/// passes trade some interior accuracy for agreement, never all of it.
const BOUNDARY_WEIGHT: f32 = 8.0;

/// A vertex sample's weight in the same cost: one sample against the 2^u − 1 of an edge,
/// where every face around the vertex must meet.
const VERTEX_WEIGHT: f32 = 32.0;

/// One corner-sampled array's level 0 under the passes.
struct AgreeArray {
    a: usize,
    format: TexelFormat,
    /// Padded width (texels) of a layer, and rows of all layers stacked.
    w: usize,
    /// The padded original texels (the agreed values on the boundary), and the adjusted
    /// input the current blocks were encoded from.
    orig: Vec<u8>,
    input: Vec<u8>,
    /// Per texel: 0 padding, 1 interior, 2 shared edge sample, 3 vertex sample.
    role: Vec<u8>,
    /// Blocks (block row over all layers, block column) holding a shared sample.
    blocks: Vec<(usize, usize)>,
    /// This pass's common target of each shared sample (RGBA, in steps): the mean of its own
    /// and its partners' decoded values, so both sides move to meet.
    target: Vec<[f32; 4]>,
}

impl AgreeArray {
    /// The block's cost: boundary errors weighted up, against the original texels.
    fn cost(&self, by: usize, bx: usize, dec: &[[u8; 4]; 16]) -> f32 {
        let mut c = 0.0;
        for (i, d) in dec.iter().enumerate() {
            let t = (4 * by + i / 4) * self.w + 4 * bx + i % 4;
            let o = &self.orig[4 * t..4 * t + 4];
            let e = (0..4)
                .map(|k| (d[k] as f32 - o[k] as f32).abs())
                .fold(0.0, f32::max);
            c += match self.role[t] {
                r @ (2 | 3) => {
                    let m = &self.target[t];
                    let et = (0..4)
                        .map(|k| (d[k] as f32 - m[k]).abs())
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

    /// A candidate input for block (by, bx): the current input moved by `gain` × the
    /// boundary samples' error (error feedback towards the agreed value), and the interior
    /// texels pulled by `flatten` towards the nearest boundary sample of the block (which
    /// weights the boundary up in the encoder's own fit; the cost still counts the interior
    /// against its original texels).
    fn candidate(
        &self,
        by: usize,
        bx: usize,
        dec: &[[u8; 4]; 16],
        gain: i32,
        flatten: f32,
    ) -> [u8; 64] {
        let at = |i: usize| (4 * by + i / 4) * self.w + 4 * bx + i % 4;
        let mut out = [0u8; 64];
        for i in 0..16 {
            let t = at(i);
            for k in 0..4 {
                let cur = self.input[4 * t + k] as i32;
                let v = if self.role[t] >= 2 {
                    cur + gain * (self.target[t][k] - dec[i][k] as f32).round() as i32
                } else {
                    cur
                };
                out[4 * i + k] = v.clamp(0, 255) as u8;
            }
        }
        if flatten > 0.0 {
            let flat = out;
            for i in 0..16 {
                if self.role[at(i)] != 1 {
                    continue;
                }
                let (x, y) = ((i % 4) as i32, (i / 4) as i32);
                let near = (0..16).filter(|&j| self.role[at(j)] >= 2).min_by_key(|&j| {
                    let (a, b) = ((j % 4) as i32, (j / 4) as i32);
                    ((a - x).abs() + (b - y).abs(), j)
                });
                if let Some(j) = near {
                    for k in 0..4 {
                        let v = flat[4 * i + k] as f32 * (1.0 - flatten)
                            + flat[4 * j + k] as f32 * flatten;
                        out[4 * i + k] = v.round().clamp(0.0, 255.0) as u8;
                    }
                }
            }
        }
        out
    }
}

/// A block a pass re-encoded and kept: (block row, block column, its bytes, its decoded
/// texels, the input it was encoded from).
type Kept = (usize, usize, Vec<u8>, [[u8; 4]; 16], [u8; 64]);

/// The agreement passes (module comment): per boundary block, candidates re-encoded from
/// error-fed inputs (gains 1 and 2, and the slow encoder in the first pass), each kept only
/// where it lowers the block's cost, so no pass makes a block worse. Only the 8-bit
/// corner-sampled arrays take part (the shared samples live there).
fn agree(
    encoded: &Encoded,
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
    arrays: &mut [Option<Compressed>],
    alpha: bool,
) -> Option<Agreement> {
    // BC6H arrays (half floats) are not agreed: the working texels here are 8-bit.
    let corner: Vec<usize> = (0..encoded.arrays.len())
        .filter(|&i| encoded.arrays[i].kind == ArrayKind::Corner)
        .filter(|&i| {
            arrays[i]
                .as_ref()
                .is_some_and(|c| c.format != TexelFormat::Bc6hUfloat)
        })
        .collect();
    if corner.is_empty() {
        return None;
    }
    let b = boundary(encoded, set, plan);
    let q = settings.bc_quality;
    let dims = |i: usize| {
        let a = &encoded.arrays[i];
        (
            padded(a.width) as usize,
            padded(a.height) as usize,
            a.layers as usize,
        )
    };
    let mut l0 = Level0 {
        encoded,
        decoded: (0..encoded.arrays.len())
            .map(|i| {
                let c = arrays[i].as_ref().filter(|_| corner.contains(&i))?;
                let (w, h, layers) = dims(i);
                Some(decode_image(c.format, &c.levels[0], w, h * layers))
            })
            .collect(),
    };
    let (pe, pv) = measure(&b, &l0);
    let mut work: Vec<AgreeArray> = corner
        .iter()
        .filter_map(|&i| {
            let a = &encoded.arrays[i];
            let (w, h, layers) = dims(i);
            let mut orig = Vec::with_capacity(w * h * layers * 4);
            for s in 0..layers {
                orig.extend(working_image(a, 0, s, (w as u32, h as u32)).0);
            }
            let mut role = vec![0u8; w * h * layers];
            for s in 0..layers {
                for y in 0..a.height as usize {
                    for x in 0..a.width as usize {
                        role[(s * h + y) * w + x] = 1;
                    }
                }
            }
            Some(AgreeArray {
                a: i,
                format: arrays[i].as_ref()?.format,
                w,
                input: orig.clone(),
                orig,
                target: vec![[0.0; 4]; role.len()],
                role,
                blocks: Vec::new(),
            })
        })
        .collect();
    let slot: Vec<Option<usize>> = (0..encoded.arrays.len())
        .map(|i| work.iter().position(|x| x.a == i))
        .collect();
    for &(a, s, x, y) in &b.shared {
        if let Some(k) = slot[a] {
            let (_, h, _) = dims(a);
            let wk = &mut work[k];
            let t = (s * h + y) * wk.w + x;
            wk.role[t] = 2;
            wk.blocks.push(((s * h + y) / 4, x / 4));
        }
    }
    for &(a, s, x, y) in b.vertices.iter().flatten() {
        if let Some(k) = slot[a] {
            let (_, h, _) = dims(a);
            let wk = &mut work[k];
            let t = (s * h + y) * wk.w + x;
            if wk.role[t] == 2 {
                wk.role[t] = 3;
            }
        }
    }
    for wk in &mut work {
        wk.blocks.sort_unstable();
        wk.blocks.dedup();
    }
    let passes = settings.bc_agree_passes;
    let mut run = 0;
    for _ in 1..=passes {
        run += 1;
        set_targets(&b, &l0, &mut work, &slot, &dims);
        // Error-fed inputs at gains 1-3 (a palette entry past the target is often nearer
        // to it than the one the plain fit picks), also with the interior pulled a quarter
        // of the way to the boundary, at the chosen effort.
        // The slowest encoder's fit of the gain-1 input is one more candidate (most of what
        // the passes gain on smooth paint; all six at that effort cost 10x for little more).
        let mut cands: Vec<(BcQuality, i32, f32)> = Vec::new();
        for gain in 1..=3 {
            for flatten in [0.0, 0.25] {
                cands.push((q, gain, flatten));
            }
        }
        if q != BcQuality::Slow {
            cands.push((BcQuality::Slow, 1, 0.0));
        }
        // Per array (in parallel, each on its own data): the accepted blocks.
        let accepted: Vec<Vec<Kept>> = work
            .par_iter()
            .map(|wk| {
                let dec = l0.decoded[wk.a].as_deref().unwrap_or(&[]);
                let bb = wk.format.bytes();
                let cur_dec = |by: usize, bx: usize| -> [[u8; 4]; 16] {
                    let mut d = [[0u8; 4]; 16];
                    for (i, t) in d.iter_mut().enumerate() {
                        *t = dec[(4 * by + i / 4) * wk.w + 4 * bx + i % 4];
                    }
                    d
                };
                let n = wk.blocks.len();
                #[allow(clippy::type_complexity)]
                let mut best: Vec<(
                    f32,
                    Option<(Vec<u8>, [[u8; 4]; 16], [u8; 64])>,
                )> = wk
                    .blocks
                    .iter()
                    .map(|&(by, bx)| (wk.cost(by, bx, &cur_dec(by, bx)), None))
                    .collect();
                for &(cq, gain, flatten) in &cands {
                    let inputs: Vec<[u8; 64]> = wk
                        .blocks
                        .iter()
                        .map(|&(by, bx)| wk.candidate(by, bx, &cur_dec(by, bx), gain, flatten))
                        .collect();
                    let mut strip = vec![0u8; 64 * n];
                    for (m, inp) in inputs.iter().enumerate() {
                        for r in 0..4 {
                            let dst = (r * 4 * n + 4 * m) * 4;
                            strip[dst..dst + 16].copy_from_slice(&inp[16 * r..16 * r + 16]);
                        }
                    }
                    let enc = encode_image(wk.format, cq, alpha, &strip, 4 * n, 4);
                    for (m, &(by, bx)) in wk.blocks.iter().enumerate() {
                        let blk = &enc[m * bb..(m + 1) * bb];
                        let d = decode_block(wk.format, blk);
                        let cost = wk.cost(by, bx, &d);
                        if cost < best[m].0 {
                            best[m] = (cost, Some((blk.to_vec(), d, inputs[m])));
                        }
                    }
                }
                wk.blocks
                    .iter()
                    .zip(best)
                    .filter_map(|(&(by, bx), (_, x))| x.map(|(blk, d, inp)| (by, bx, blk, d, inp)))
                    .collect()
            })
            .collect();
        let mut any = false;
        for (wk, acc) in work.iter_mut().zip(accepted) {
            let Some(c) = arrays[wk.a].as_mut() else {
                continue;
            };
            let bb = wk.format.bytes();
            let bw = wk.w / 4;
            let Some(dec) = l0.decoded[wk.a].as_mut() else {
                continue;
            };
            for (by, bx, blk, d, inp) in acc {
                any = true;
                let k = by * bw + bx;
                c.levels[0][k * bb..(k + 1) * bb].copy_from_slice(&blk);
                for i in 0..16 {
                    let t = (4 * by + i / 4) * wk.w + 4 * bx + i % 4;
                    dec[t] = d[i];
                    wk.input[4 * t..4 * t + 4].copy_from_slice(&inp[4 * i..4 * i + 4]);
                }
            }
        }
        if !any {
            break;
        }
    }
    if passes > 0 {
        refit_bc5(&mut l0, arrays, &work);
        // The common targets of the samples as they now decode, for the BC7 refit; a second
        // round refits towards the targets the first one left.
        for _ in 0..BC7_REFIT_ROUNDS {
            set_targets(&b, &l0, &mut work, &slot, &dims);
            refit_bc7(&mut l0, arrays, &work);
        }
        edit_indices(&b, &mut l0, arrays, &work, &slot, &dims);
    }
    let (e, v) = measure(&b, &l0);
    Some(Agreement {
        plain_edges: pe,
        plain_vertices: pv,
        edges: e,
        vertices: v,
        passes,
        passes_run: run,
    })
}

/// Weight of a boundary sample's distance from its agreed (uncompressed) value against the
/// mismatch in the index edits' cost: agreement first, but not at any price in accuracy.
const EDIT_FIDELITY: f32 = 0.25;

/// Entries per side the joint pair moves of the index edits try (nearest the agreed value).
const PAIR_CHOICES: usize = 8;

/// How much further from its agreed value than the encoder left it a pair move may take a
/// sample (steps): agreement must not cost a texel its accuracy.
const PAIR_SLACK: f32 = 2.0;

/// One shared sample under the index edits: where its block is, the values its index fields
/// can give it, its agreed value, and the choice made.
struct EditVar {
    t: Texel,
    a: usize,
    /// Block index in level 0 (all layers) and texel in the block.
    block: usize,
    texel: usize,
    choices: Vec<(index::Choice, [f32; 4])>,
    orig: [f32; 4],
    cur: usize,
}

/// Index edits after the passes (module comment): every shared sample of a compressed block
/// can take any entry of its block's palette by its own index bits, which changes no other
/// texel. Coordinate descent over the samples, in order, each taking the entry that minimises
/// the mismatch of the edges and vertices it belongs to (as [`measure`] counts them) plus
/// [`EDIT_FIDELITY`] × its distance from its agreed value, until a sweep changes nothing (at
/// most a few sweeps). The cost of a sample never rises, so the edits never measure worse.
fn edit_indices(
    b: &Boundary,
    l0: &mut Level0,
    arrays: &mut [Option<Compressed>],
    work: &[AgreeArray],
    slot: &[Option<usize>],
    dims: &(dyn Fn(usize) -> (usize, usize, usize) + Sync),
) {
    use std::collections::HashMap;
    let locate = |t: Texel| -> Option<(usize, usize, usize, usize)> {
        let (a, s, x, y) = t;
        let k = slot[a]?;
        let (w, h, _) = dims(a);
        let row = s * h + y;
        Some((
            k,
            (row / 4) * (w / 4) + x / 4,
            (row % 4) * 4 + x % 4,
            row * w + x,
        ))
    };
    let mut vars: Vec<EditVar> = b
        .shared
        .par_iter()
        .filter_map(|&t| {
            let (k, block, texel, at) = locate(t)?;
            let wk = &work[k];
            let c = arrays[wk.a].as_ref()?;
            let bb = wk.format.bytes();
            let blk = c.levels[0].get(block * bb..(block + 1) * bb)?;
            let fmt = wk.format;
            let choices: Vec<_> = index::choices(fmt, blk, texel, &|x| decode_block(fmt, x))
                .into_iter()
                .map(|c| (c, c.texel.map(|v| v as f32)))
                .collect();
            if choices.len() < 2 {
                return None;
            }
            Some(EditVar {
                t,
                a: wk.a,
                block,
                texel,
                choices,
                orig: std::array::from_fn(|q| wk.orig[4 * at + q] as f32),
                cur: 0,
            })
        })
        .collect();
    if vars.is_empty() {
        return;
    }
    let var_of: HashMap<Texel, usize> = vars.iter().enumerate().map(|(i, v)| (v.t, i)).collect();
    let mut edges_of: Vec<Vec<u32>> = vec![Vec::new(); vars.len()];
    for (i, &(own, pa, pc, _)) in b.edges.iter().enumerate() {
        let mut seen: [Option<usize>; 3] = [None; 3];
        for (j, t) in [own, pa, pc].into_iter().enumerate() {
            if let Some(&v) = var_of.get(&t) {
                if !seen[..j].contains(&Some(v)) {
                    edges_of[v].push(i as u32);
                }
                seen[j] = Some(v);
            }
        }
    }
    let mut verts_of: Vec<Vec<u32>> = vec![Vec::new(); vars.len()];
    for (i, g) in b.vertices.iter().enumerate() {
        let mut vs: Vec<usize> = g.iter().filter_map(|t| var_of.get(t).copied()).collect();
        vs.sort_unstable();
        vs.dedup();
        for v in vs {
            verts_of[v].push(i as u32);
        }
    }
    // Each edge term's three samples as (var, or the fixed value), looked up once.
    enum Sample {
        Var(usize),
        Fixed([f32; 4]),
    }
    let sample = |t: Texel| match var_of.get(&t) {
        Some(&v) => Sample::Var(v),
        None => Sample::Fixed(l0.get(t)),
    };
    let edge_samples: Vec<[Sample; 3]> = b
        .edges
        .iter()
        .map(|&(own, pa, pc, _)| [sample(own), sample(pa), sample(pc)])
        .collect();
    let get = |vars: &[EditVar], s: &Sample| -> [f32; 4] {
        match *s {
            Sample::Var(v) => vars[v].choices[vars[v].cur].1,
            Sample::Fixed(x) => x,
        }
    };
    let value = |vars: &[EditVar], t: Texel| -> [f32; 4] {
        match var_of.get(&t) {
            Some(&v) => vars[v].choices[vars[v].cur].1,
            None => l0.get(t),
        }
    };
    let local = |vars: &[EditVar], v: usize| -> f32 {
        let mut c = 0.0;
        for &e in &edges_of[v] {
            let w = b.edges[e as usize].3;
            let [so, sa, sc] = &edge_samples[e as usize];
            let (p, qa, qc) = (get(vars, so), get(vars, sa), get(vars, sc));
            c += (0..4)
                .map(|k| (p[k] - (qa[k] * (1.0 - w) + qc[k] * w)).abs())
                .fold(0.0, f32::max);
        }
        for &g in &verts_of[v] {
            let vals: Vec<[f32; 4]> = b.vertices[g as usize]
                .iter()
                .map(|&t| value(vars, t))
                .collect();
            c += (0..4)
                .map(|k| {
                    let lo = vals.iter().map(|x| x[k]).fold(f32::MAX, f32::min);
                    let hi = vals.iter().map(|x| x[k]).fold(f32::MIN, f32::max);
                    hi - lo
                })
                .fold(0.0, f32::max);
        }
        let x = vars[v].choices[vars[v].cur].1;
        let o = vars[v].orig;
        c + EDIT_FIDELITY * (0..4).map(|k| (x[k] - o[k]).abs()).fold(0.0, f32::max)
    };
    let near: Vec<Vec<usize>> = vars
        .iter()
        .map(|x| {
            let d = |c: usize| {
                (0..4)
                    .map(|k| (x.choices[c].1[k] - x.orig[k]).abs())
                    .fold(0.0, f32::max)
            };
            // No further than the encoder left it by more than the refit's slack.
            let cap = d(0) + PAIR_SLACK;
            let mut idx: Vec<usize> = (0..x.choices.len()).filter(|&c| d(c) <= cap).collect();
            idx.sort_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)));
            idx.truncate(PAIR_CHOICES);
            idx
        })
        .collect();
    for _sweep in 0..8 {
        let mut changed = false;
        for v in 0..vars.len() {
            let start = vars[v].cur;
            let mut best = (local(&vars, v), start);
            for c in 0..vars[v].choices.len() {
                if c == start {
                    continue;
                }
                vars[v].cur = c;
                let cost = local(&vars, v);
                if cost < best.0 - 1e-4 {
                    best = (cost, c);
                }
            }
            vars[v].cur = best.1;
            changed |= best.1 != start;
        }
        // Pairs that share an edge sample at the same position move together: a pair of
        // entries that meet can need both to leave their nearest-to-target ones, which no
        // single move takes. Each side's entries nearest its agreed value.
        for (e, &(_, _, _, w)) in b.edges.iter().enumerate() {
            let [so, sa, sc] = &edge_samples[e];
            let partner = if w == 0.0 {
                sa
            } else if w == 1.0 {
                sc
            } else {
                continue;
            };
            let (&Sample::Var(u), &Sample::Var(v)) = (so, partner) else {
                continue;
            };
            if u == v {
                continue;
            }
            let (nu, nv) = (&near[u], &near[v]);
            let start = (vars[u].cur, vars[v].cur);
            let mut best = (local(&vars, u) + local(&vars, v), start);
            for &i in nu {
                for &j in nv {
                    vars[u].cur = i;
                    vars[v].cur = j;
                    let cost = local(&vars, u) + local(&vars, v);
                    if cost < best.0 - 1e-4 {
                        best = (cost, (i, j));
                    }
                }
            }
            vars[u].cur = best.1 .0;
            vars[v].cur = best.1 .1;
            changed |= best.1 != start;
        }
        if !changed {
            break;
        }
    }
    // Write the choices into the blocks, and decode the edited blocks again from their bytes
    // (the measure reads what the files hold).
    let mut touched: Vec<(usize, usize)> = Vec::new();
    for v in &vars {
        if v.cur == 0 {
            continue;
        }
        let Some(c) = arrays[v.a].as_mut() else {
            continue;
        };
        let bb = c.format.bytes();
        let blk = &mut c.levels[0][v.block * bb..(v.block + 1) * bb];
        index::apply(c.format, blk, v.texel, &v.choices[v.cur].0);
        touched.push((v.a, v.block));
    }
    touched.sort_unstable();
    touched.dedup();
    for (a, block) in touched {
        let (Some(c), Some(dec)) = (arrays[a].as_ref(), l0.decoded[a].as_mut()) else {
            continue;
        };
        let bb = c.format.bytes();
        let w = dims(a).0;
        let (by, bx) = (block / (w / 4), block % (w / 4));
        let d = decode_block(c.format, &c.levels[0][block * bb..(block + 1) * bb]);
        for (i, t) in d.iter().enumerate() {
            dec[(4 * by + i / 4) * w + 4 * bx + i % 4] = *t;
        }
    }
}

/// Weights of a shared edge sample and of a vertex sample in the BC5 refit's cost against an
/// interior texel's (measured on the Disney teapot: 8 → 32 lowers the edge residual a little;
/// vertices need a level of their own, 8 and 32 leave most of their spread, 128 almost none).
const REFIT_WEIGHT: f32 = 32.0;
/// Rounds of targets and BC7 refits.
const BC7_REFIT_ROUNDS: usize = 3;
const REFIT_VERTEX_WEIGHT: f32 = 128.0;

/// Endpoint range (steps either way of the encoder's) the BC5 refit searches, besides one
/// endpoint on each vertex sample's value (4 → 8: edges 0.23 → 0.19 of plain on the teapot).
const REFIT_RANGE: i32 = 8;

/// BC5 boundary blocks refitted channel by channel ([`refit`]) towards the agreed values of
/// their shared samples (the uncompressed ones, equal on both sides), the interior against
/// its own; a block changes only where its cost falls.
/// The BC7 boundary blocks refitted in mode 6 ([`refit7`]) towards the source texels, the
/// shared samples weighted up as in [`refit_bc5`]; a block is replaced only where its
/// weighted cost falls and no texel lands more than 2 steps further than the encoder left it.
fn refit_bc7(l0: &mut Level0, arrays: &mut [Option<Compressed>], work: &[AgreeArray]) {
    let (wt, wv) = (REFIT_WEIGHT, REFIT_VERTEX_WEIGHT);
    for wk in work
        .iter()
        .filter(|w| matches!(w.format, TexelFormat::Bc7Unorm | TexelFormat::Bc7Srgb))
    {
        let (Some(c), Some(dec)) = (arrays[wk.a].as_mut(), l0.decoded[wk.a].as_mut()) else {
            continue;
        };
        let bw = wk.w / 4;
        let at = |by: usize, bx: usize, i: usize| (4 * by + i / 4) * wk.w + 4 * bx + i % 4;
        let level0 = &c.levels[0];
        let new: Vec<Option<[u8; 16]>> = wk
            .blocks
            .par_iter()
            .map(|&(by, bx)| {
                let k = by * bw + bx;
                let cur: [u8; 16] = level0[16 * k..16 * k + 16].try_into().ok()?;
                let weight: [f32; 16] = std::array::from_fn(|i| match wk.role[at(by, bx, i)] {
                    3 => wv,
                    2 => wt,
                    1 => 1.0,
                    _ => 0.0,
                });
                let want: [[f32; 4]; 16] = std::array::from_fn(|i| {
                    let t = at(by, bx, i);
                    if wk.role[t] >= 2 {
                        wk.target[t]
                    } else {
                        std::array::from_fn(|ch| wk.orig[4 * t + ch] as f32)
                    }
                });
                refit7::refit(&cur, &want, &weight)
            })
            .collect();
        for (&(by, bx), n) in wk.blocks.iter().zip(new) {
            let Some(n) = n else { continue };
            let k = by * bw + bx;
            c.levels[0][16 * k..16 * k + 16].copy_from_slice(&n);
            for (i, t) in decode_block(wk.format, &n).iter().enumerate() {
                dec[at(by, bx, i)] = *t;
            }
        }
    }
}

fn refit_bc5(l0: &mut Level0, arrays: &mut [Option<Compressed>], work: &[AgreeArray]) {
    let (wt, wv, rr) = (REFIT_WEIGHT, REFIT_VERTEX_WEIGHT, REFIT_RANGE);
    for wk in work.iter().filter(|w| w.format == TexelFormat::Bc5Unorm) {
        let (Some(c), Some(dec)) = (arrays[wk.a].as_mut(), l0.decoded[wk.a].as_mut()) else {
            continue;
        };
        let bw = wk.w / 4;
        let at = |by: usize, bx: usize, i: usize| (4 * by + i / 4) * wk.w + 4 * bx + i % 4;
        let level0 = &c.levels[0];
        let decoded: &[[u8; 4]] = dec;
        let new: Vec<Option<[u8; 16]>> = wk
            .blocks
            .par_iter()
            .map(|&(by, bx)| {
                let k = by * bw + bx;
                let cur = &level0[16 * k..16 * k + 16];
                let weight: [f32; 16] = std::array::from_fn(|i| match wk.role[at(by, bx, i)] {
                    3 => wv,
                    2 => wt,
                    1 => 1.0,
                    _ => 0.0,
                });
                let mut out: [u8; 16] = cur.try_into().ok()?;
                let mut any = false;
                for ch in 0..2 {
                    let want: [f32; 16] =
                        std::array::from_fn(|i| wk.orig[4 * at(by, bx, i) + ch] as f32);
                    // A vertex sample the block holds exactly already needs no pinned search.
                    let mut pins: Vec<u8> = (0..16)
                        .filter(|&i| wk.role[at(by, bx, i)] == 3)
                        .map(|i| at(by, bx, i))
                        .filter(|&t| decoded[t][ch] != wk.orig[4 * t + ch])
                        .map(|t| wk.orig[4 * t + ch])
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
        for (&(by, bx), n) in wk.blocks.iter().zip(new) {
            let Some(n) = n else { continue };
            let k = by * bw + bx;
            c.levels[0][16 * k..16 * k + 16].copy_from_slice(&n);
            for (i, t) in decode_block(TexelFormat::Bc5Unorm, &n).iter().enumerate() {
                dec[at(by, bx, i)] = *t;
            }
        }
    }
}
