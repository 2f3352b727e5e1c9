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

mod agree;
mod hdr;
mod index;
mod refit;
mod refit7;

pub use hdr::encode as encode_bc6h;

use ptex::format::DataType;

use super::{ArrayKind, Encoded, LevelSink, TextureArray};
use crate::input::faceset::FaceSet;
use crate::output::OutputError;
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

/// One layer of level `l` of `a` (its bytes `src`) at the padded size `p`, whole blocks
/// (rows and columns beyond the level's size replicate its last ones, as a block of a small
/// level holds them), `out_bpt` bytes per texel: channel `c` of source texel `i` is
/// `read(src, i, c)`, and `write(texel, c, v)` stores the bilinear value `v` of output
/// channels `0..channels`.
pub(super) fn resample_padded(
    a: &TextureArray,
    l: usize,
    src: &[u8],
    p: (u32, u32),
    (channels, out_bpt): (usize, usize),
    read: impl Fn(&[u8], usize, usize) -> f32,
    write: impl Fn(&mut [u8], usize, f32),
) -> (Vec<u8>, usize, usize) {
    let (nw, _) = a.level_dims(l);
    let tu = axis_taps(a.width, p.0, l as u32);
    let tv = axis_taps(a.height, p.1, l as u32);
    let (pw, ph) = (tu.len(), tv.len());
    let (bw, bh) = (pw.next_multiple_of(4), ph.next_multiple_of(4));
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
fn padded_image(a: &TextureArray, l: usize, src: &[u8], p: (u32, u32)) -> (Vec<u8>, usize, usize) {
    let bpt = a.format.bytes();
    resample_padded(
        a,
        l,
        src,
        p,
        (bpt, bpt),
        |src, i, c| src[i * bpt + c] as f32,
        |t, c, v| t[c] = v.round().clamp(0.0, 255.0) as u8,
    )
}

/// [`padded_image`] as the encoder and the agreement work on it: grey (R, G) texels widened to
/// (R, G, 0, 255), so that BC5 shares BC7's four-byte texel path; other formats as they are.
fn working_image(a: &TextureArray, l: usize, src: &[u8], p: (u32, u32)) -> (Vec<u8>, usize, usize) {
    let (img, w, h) = padded_image(a, l, src, p);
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
/// the corner-sampled ones. `set` gives the adjacency. `encoded` keeps its texels.
pub fn compress(encoded: &Encoded, set: &FaceSet, plan: &Plan, settings: &Settings) -> BcOutput {
    infallible(run(Src::Keep(&encoded.arrays), set, plan, settings))
}

/// As [`compress`], releasing each compressed array's uncompressed levels as its blocks are
/// made: they are left empty (their count kept; [`TextureArray::level_len`] still gives their
/// sizes), so a conversion holds little more than the blocks. The same blocks as
/// [`compress`]. The atlas array keeps its texels (the converter previews it in mesh.glb).
pub fn compress_releasing(
    encoded: &mut Encoded,
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
) -> BcOutput {
    infallible(run(Src::Release(&mut encoded.arrays), set, plan, settings))
}

/// As [`compress`], for arrays [`TextureArray::streamed`] to `sink` (which must
/// [`can_read`](LevelSink::can_read)): their levels are read back from it a run of layers at a
/// time, so that memory holds the blocks and one run, not the arrays; the arrays held in
/// memory are read where they are. The same blocks as [`compress`] of the same arrays held.
/// The uncompressed corner-sampled arrays' level 0 (the agreement reads their boundary
/// texels) is held while the agreement runs. Errors: the sink's first read error.
pub fn compress_streamed(
    encoded: &mut Encoded,
    sink: &dyn LevelSink,
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
) -> Result<BcOutput, OutputError> {
    run(Src::Sink(&mut encoded.arrays, sink), set, plan, settings)
}

/// Whether `a` is block-compressed under `mode` (see the module comment): what
/// [`compress`] makes a [`Compressed`] of.
pub fn compresses(mode: Compression, a: &TextureArray, plan: &Plan) -> bool {
    target_format(mode, a, plan).is_some()
}

/// The result of a [`run`] that reads no sink (so cannot fail).
fn infallible(r: Result<BcOutput, OutputError>) -> BcOutput {
    match r {
        Ok(o) => o,
        Err(e) => unreachable!("block compression of arrays in memory failed: {e}"),
    }
}

/// The uncompressed arrays [`run`] reads: kept, released level by level as compressed, or
/// (streamed ones) read back from a sink run by run.
enum Src<'a> {
    Keep(&'a [TextureArray]),
    Release(&'a mut [TextureArray]),
    Sink(&'a mut [TextureArray], &'a dyn LevelSink),
}

impl Src<'_> {
    fn arrays(&self) -> &[TextureArray] {
        match self {
            Src::Keep(a) => a,
            Src::Release(a) => a,
            Src::Sink(a, _) => a,
        }
    }

    /// Layers `first..end` of level `l` of array `i` read back from the sink, or `None` where
    /// the array holds its levels.
    fn load(
        &self,
        i: usize,
        l: usize,
        first: usize,
        end: usize,
    ) -> Result<Option<Vec<u8>>, OutputError> {
        let Src::Sink(arrays, sink) = self else {
            return Ok(None);
        };
        let a = &arrays[i];
        if !a.streamed {
            return Ok(None);
        }
        let lb = a.level_len(l) / (a.layers as usize).max(1);
        let mut buf = vec![0u8; (end - first) * lb];
        sink.get(i, l, (first * lb) as u64, &mut buf)?;
        Ok(Some(buf))
    }
}

/// Uncompressed bytes (every level of a run of layers) [`run`] encodes at once: with
/// [`compress_releasing`], what it frees after each run; with [`compress_streamed`], what it
/// reads back at once.
const RUN_BYTES: usize = 32 << 20;

/// Texels of the whole-block working image of level `l` at padded size `p` (as
/// [`resample_padded`] makes it).
fn working_dims(p: (u32, u32), l: usize) -> (usize, usize) {
    let d = |n: u32| ((n >> l).max(1) as usize).next_multiple_of(4);
    (d(p.0), d(p.1))
}

fn run(
    mut src: Src,
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
) -> Result<BcOutput, OutputError> {
    let mode = settings.compress;
    let alpha = plan.separate_coverage;
    let formats: Vec<Option<TexelFormat>> = src
        .arrays()
        .iter()
        .map(|a| target_format(mode, a, plan))
        .collect();
    let mut arrays: Vec<Option<Compressed>> = src
        .arrays()
        .iter()
        .zip(&formats)
        .map(|(a, f)| {
            let f = (*f)?;
            let p = (padded(a.width), padded(a.height));
            Some(Compressed {
                format: f,
                width: p.0,
                height: p.1,
                used_width: a.width,
                used_height: a.height,
                levels: (0..a.levels.len())
                    .map(|l| vec![0u8; layer_blocks(p, l) * f.bytes() * a.layers as usize])
                    .collect(),
            })
        })
        .collect();
    // Levels 1 and up first (released as they are made), then the agreement's boundary and
    // blocks, then level 0, whose working images give those blocks' original texels.
    for (i, c) in arrays.iter_mut().enumerate() {
        if let Some(c) = c {
            encode_levels(&mut src, i, c, 1, None, settings, alpha)?;
        }
    }
    // BC6H arrays (half floats) are not agreed: the working texels there are 8-bit.
    let corner: Vec<usize> = (0..formats.len())
        .filter(|&i| src.arrays()[i].kind == ArrayKind::Corner)
        .filter(|&i| formats[i].is_some_and(|f| f != TexelFormat::Bc6hUfloat))
        .collect();
    let mut setup = agree::Setup::new(src.arrays(), set, plan, &corner, &formats);
    for (i, c) in arrays.iter_mut().enumerate() {
        if let Some(c) = c {
            encode_levels(&mut src, i, c, 0, setup.as_mut(), settings, alpha)?;
        }
    }
    let Some(setup) = setup else {
        return Ok(BcOutput {
            arrays,
            agreement: None,
        });
    };
    // The agreement reads the boundary texels of the corner-sampled arrays it does not
    // compress from their level 0: read back for it where streamed, and let go after.
    let raw: Vec<usize> = (0..formats.len())
        .filter(|i| !corner.contains(i))
        .filter(|&i| src.arrays()[i].kind == ArrayKind::Corner)
        .collect();
    let mut loaded = Vec::new();
    for &i in &raw {
        let layers = src.arrays()[i].layers as usize;
        if let Some(l0) = src.load(i, 0, 0, layers)? {
            loaded.push((i, l0));
        }
    }
    if let Src::Sink(arrs, _) = &mut src {
        for (i, l0) in loaded {
            arrs[i].levels[0] = l0;
        }
    }
    let agreement = agree::run(setup, src.arrays(), &mut arrays, settings, alpha);
    if let Src::Sink(arrs, _) = &mut src {
        for &i in &raw {
            if arrs[i].streamed {
                arrs[i].levels[0] = Vec::new();
            }
        }
    }
    Ok(BcOutput {
        arrays,
        agreement: Some(agreement),
    })
}

/// Blocks of one layer of level `l` at padded size `p`.
fn layer_blocks(p: (u32, u32), l: usize) -> usize {
    let (w, h) = working_dims(p, l);
    w * h / 16
}

/// Encodes level 0 (`level0`) or levels 1 and up of array `i` into `c`, every layer on its
/// own and in parallel, in runs of layers from the last (so that, released, the levels
/// shrink from their ends); level 0's working images also fill `setup`'s original texels.
fn encode_levels(
    src: &mut Src,
    i: usize,
    c: &mut Compressed,
    from: usize,
    mut setup: Option<&mut agree::Setup>,
    settings: &Settings,
    alpha: bool,
) -> Result<(), OutputError> {
    let q = settings.bc_quality;
    let f = c.format;
    let a = &src.arrays()[i];
    let layers = a.layers as usize;
    let levels = if from == 0 {
        0..1.min(a.levels.len())
    } else {
        1..a.levels.len()
    };
    let p = (c.width, c.height);
    let bh = p.1 as usize / 4;
    let per_layer: usize = levels.clone().map(|l| a.level_len(l)).sum::<usize>() / layers.max(1);
    let run_layers = (RUN_BYTES / per_layer.max(1)).max(1);
    let mut end = layers;
    while end > 0 {
        let first = end.saturating_sub(run_layers);
        // The run's levels read back (streamed arrays), by level; empty for the others.
        let mut run: Vec<Option<Vec<u8>>> = Vec::new();
        for l in 0..c.levels.len() {
            run.push(if levels.contains(&l) {
                src.load(i, l, first, end)?
            } else {
                None
            });
        }
        let a = &src.arrays()[i];
        let mut origs = match (from, setup.as_deref_mut()) {
            (0, Some(s)) => s.orig_slices(i, first, end, bh),
            _ => Vec::new(),
        }
        .into_iter()
        .peekable();
        // One job per (level, layer), each writing its own blocks.
        let mut jobs = Vec::new();
        for (l, o) in c.levels.iter_mut().enumerate() {
            if !levels.contains(&l) {
                continue;
            }
            let lb = layer_blocks(p, l) * f.bytes();
            for (s, dst) in (first..end).zip(o[first * lb..end * lb].chunks_mut(lb.max(1))) {
                let orig = if l == 0 && origs.peek().is_some_and(|x| x.0 == s) {
                    origs.next().map(|x| (x.1, x.2))
                } else {
                    None
                };
                jobs.push((l, s, dst, orig));
            }
        }
        let run = &run;
        jobs.par_iter_mut().for_each(|(l, s, dst, orig)| {
            let (l, s) = (*l, *s);
            // Layer s's bytes: from the run read back, or where the array holds them.
            let tb = a.level_len(l) / layers.max(1);
            let texels = match &run[l] {
                Some(r) => &r[(s - first) * tb..(s - first + 1) * tb],
                None => &a.levels[l][s * tb..(s + 1) * tb],
            };
            let blocks = if f == TexelFormat::Bc6hUfloat {
                let (img, w, h) = hdr::working_image(a, l, texels, p);
                hdr::encode(q, &img, w, h)
            } else {
                let (img, w, h) = working_image(a, l, texels, p);
                if let Some((keys, o)) = orig.as_mut() {
                    agree::fill_orig(&img, w, s, bh, keys, o);
                }
                encode_image(f, q, alpha, &img, w, h)
            };
            let n = dst.len().min(blocks.len());
            dst[..n].copy_from_slice(&blocks[..n]);
        });
        drop(jobs);
        // The atlas's level 0 is read again after compressing (mesh.glb's preview image).
        if let Src::Release(arrs) = src {
            let a = &mut arrs[i];
            let keep_all = a.kind == ArrayKind::Atlas;
            for l in levels.clone().filter(|_| !keep_all) {
                let keep = first * a.level_len(l) / layers.max(1);
                a.levels[l].truncate(keep);
                a.levels[l].shrink_to_fit();
            }
        }
        end = first;
    }
    Ok(())
}
