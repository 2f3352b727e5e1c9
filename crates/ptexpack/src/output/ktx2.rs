//! Output stage, **KTX2 writer** (DESIGN.md §5): one texture array → the bytes of one KTX 2.0
//! file, written from the KTX 2.0 specification (Khronos) and checked with the `ktx2` reader.
//!
//! What every file holds:
//! * header: `vkFormat` from [`TexelFormat`], `typeSize` = bytes per component, `pixelWidth`/
//!   `pixelHeight` = level 0 size, `pixelDepth` = 0, `layerCount` = [`TextureArray::layers`]
//!   (always ≥ 1: every texture is an array texture, even with one slice), `faceCount` = 1,
//!   `levelCount` = the levels given (never 0: the levels are baked, not left to the loader).
//! * level index: level 0 first, each with its byte offset and length and its
//!   `uncompressedByteLength` (= `byteLength` without supercompression).
//! * data format descriptor: one Basic DFD block (KDFS 1.3, `versionNumber` 2), colour model
//!   RGBSDA, primaries BT.709, transfer sRGB for `*_SRGB` else linear, flags straight or
//!   premultiplied alpha, texel block 1×1×1×1, `bytesPlane0` = texel bytes, one sample per
//!   channel in memory order (bit offset, length; float formats FLOAT|SIGNED with lower/upper
//!   −1.0f/1.0f; UNORM formats 0 and 2^bits − 1; the alpha of an sRGB format LINEAR).
//! * key/value data, sorted by key: `KTXorientation` = `"ru"` (row 0 is the face's v = 0, the
//!   bottom of the face as seen with v up: Ptex rows start at v = 0 and are stored as they
//!   are, never flipped), `KTXwriter` = [`WRITER`]. Both NUL-terminated.
//! * no supercompression global data (zstd has none).
//! * the levels, smallest first (the specification's order), each starting at a multiple of
//!   lcm(texel bytes, 4) without supercompression (zero padding), unaligned with zstd, where
//!   each level is one zstd frame holding all its layers.
//!
//! Within a level the layers follow one another, each `max(1, w >> l) × max(1, h >> l)` texels
//! in rows of increasing v, texels of increasing u: exactly the layout of [`TextureArray`].

use super::{OutputError, OutputErrorKind, WRITER};

/// The KTX2 file identifier `«KTX 20»\r\n\x1A\n`.
const IDENTIFIER: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];
const HEADER_BYTES: usize = 80;
const LEVEL_INDEX_ENTRY_BYTES: usize = 24;
/// `supercompressionScheme` values.
const SCHEME_NONE: u32 = 0;
const SCHEME_ZSTD: u32 = 2;

// Khronos Data Format Specification 1.3 values used by the Basic block.
const KHR_DF_VERSIONNUMBER_1_3: u16 = 2;
const KHR_DF_MODEL_RGBSDA: u8 = 1;
const KHR_DF_PRIMARIES_BT709: u8 = 1;
const KHR_DF_TRANSFER_LINEAR: u8 = 1;
const KHR_DF_TRANSFER_SRGB: u8 = 2;
const KHR_DF_FLAG_ALPHA_PREMULTIPLIED: u8 = 1;
const KHR_DF_CHANNEL_RGBSDA_R: u8 = 0;
const KHR_DF_CHANNEL_RGBSDA_G: u8 = 1;
const KHR_DF_CHANNEL_RGBSDA_B: u8 = 2;
const KHR_DF_CHANNEL_RGBSDA_A: u8 = 15;
const KHR_DF_SAMPLE_DATATYPE_LINEAR: u8 = 0x10;
const KHR_DF_SAMPLE_DATATYPE_SIGNED: u8 = 0x40;
const KHR_DF_SAMPLE_DATATYPE_FLOAT: u8 = 0x80;
/// 24-byte block header and fixed fields, then 16 bytes per sample.
const DFD_BASIC_FIXED_BYTES: usize = 24;
const DFD_SAMPLE_BYTES: usize = 16;

/// The texel formats (DESIGN.md §5), with their `VkFormat`, sizes and block layout: the
/// format crate's one vocabulary.
pub use format::vocab::TexelFormat;

/// One 2D array texture with its whole baked mip chain: the input of [`write_ktx2`] and
/// [`debug_images`](super::debug_images).
///
/// `levels[l]` holds level l of every layer, layer after layer; a layer of level l is
/// `max(1, width >> l)` × `max(1, height >> l)` texels, tightly packed rows (no row padding),
/// row 0 first (Ptex v = 0), texel 0 of a row first (u = 0), each texel
/// [`TexelFormat::bytes`] little-endian bytes. So texel (x, y) of layer s in level l
/// starts at byte `((s * h_l + y) * w_l + x) * bytes`.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureArray {
    pub format: TexelFormat,
    /// Level 0 size in texels (≥ 1).
    pub width: u32,
    pub height: u32,
    /// Array layers (slices, ≥ 1).
    pub layers: u32,
    /// True when colour is premultiplied by alpha (DESIGN.md §4.1, sources with a real
    /// alpha): sets the DFD's `KHR_DF_FLAG_ALPHA_PREMULTIPLIED`.
    pub alpha_premultiplied: bool,
    /// 1 to `floor(log2(max(width, height))) + 1` levels, level 0 first.
    pub levels: Vec<Vec<u8>>,
}

impl TextureArray {
    /// Size in texels of level `level`: `(max(1, width >> level), max(1, height >> level))`.
    pub fn level_size(&self, level: u32) -> (u32, u32) {
        (
            mip_extent(self.width, level),
            mip_extent(self.height, level),
        )
    }

    /// Checks that the texture is well formed: sizes and layers ≥ 1, a level count the
    /// specification allows, and every level exactly as long as its layout needs.
    pub fn validate(&self) -> Result<(), OutputError> {
        let bad = |msg: String| Err(OutputErrorKind::InvalidTexture(msg).into());
        if self.width == 0 || self.height == 0 || self.layers == 0 {
            return bad(format!(
                "width {}, height {} and layers {} must all be at least 1",
                self.width, self.height, self.layers
            ));
        }
        let b = self.format.block_side();
        if !self.width.is_multiple_of(b) || !self.height.is_multiple_of(b) {
            return bad(format!(
                "a {:?} texture's level 0 must be whole {b}×{b} blocks, not {}×{}",
                self.format, self.width, self.height
            ));
        }
        let max_levels = 32 - self.width.max(self.height).leading_zeros();
        if self.levels.is_empty() || self.levels.len() > max_levels as usize {
            return bad(format!(
                "{} levels given; a {}×{} texture has 1 to {max_levels}",
                self.levels.len(),
                self.width,
                self.height
            ));
        }
        for (l, data) in self.levels.iter().enumerate() {
            let expected = self.level_bytes(l as u32);
            if expected != Some(data.len() as u64) {
                let (w, h) = self.level_size(l as u32);
                return bad(format!(
                    "level {l} holds {} bytes; {} layers of {w}×{h} {:?} texels need {}",
                    data.len(),
                    self.layers,
                    self.format,
                    expected.map_or("more than 2^64".to_string(), |n| n.to_string()),
                ));
            }
        }
        Ok(())
    }

    /// Bytes of level `level` (all layers), or `None` on overflow.
    pub(crate) fn level_bytes(&self, level: u32) -> Option<u64> {
        let (w, h) = self.level_size(level);
        let b = self.format.block_side();
        (w.div_ceil(b) as u64)
            .checked_mul(h.div_ceil(b) as u64)?
            .checked_mul(self.layers as u64)?
            .checked_mul(self.format.bytes() as u64)
    }
}

impl TextureArray {
    fn clone_shape(&self) -> Self {
        Self {
            format: self.format,
            width: self.width,
            height: self.height,
            layers: self.layers,
            alpha_premultiplied: self.alpha_premultiplied,
            levels: Vec::new(),
        }
    }
}

fn mip_extent(size: u32, level: u32) -> u32 {
    size.checked_shr(level).unwrap_or(0).max(1)
}

/// Supercompression of the level data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Supercompression {
    /// Levels stored as they are (`supercompressionScheme` 0): a loader can upload them
    /// straight from the file.
    #[default]
    None,
    /// One Zstandard frame per level (`supercompressionScheme` 2), at this zstd level
    /// (1 to 22; 19 is a good size/time trade-off for offline conversion, 3 is zstd's default).
    Zstd { level: i32 },
}

/// How [`write_ktx2`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Ktx2Options {
    pub supercompression: Supercompression,
}

/// Encodes `texture` as a complete KTX 2.0 file (layout in the module documentation).
/// Errors: the texture fails [`TextureArray::validate`], the zstd level is out of range, or
/// zstd fails; the error names no file (the caller adds it with
/// [`OutputError::in_file`]).
pub fn write_ktx2(texture: &TextureArray, options: &Ktx2Options) -> Result<Vec<u8>, OutputError> {
    let file = Ktx2File::new(texture, options)?;
    let mut out = Vec::with_capacity(file.total);
    file.write_to(&mut out)
        .map_err(|e| OutputErrorKind::io("cannot write the file", e))?;
    debug_assert_eq!(out.len(), file.total);
    Ok(out)
}

/// Writes the same bytes as [`write_ktx2`] to `out`, straight from the texture's levels (no
/// copy of the file in memory: the converter's arrays are as large as its output). Returns the
/// file's length. Errors as [`write_ktx2`], and `out`'s as [`OutputErrorKind::Io`].
pub fn write_ktx2_to(
    texture: &TextureArray,
    options: &Ktx2Options,
    out: &mut impl std::io::Write,
) -> Result<u64, OutputError> {
    let file = Ktx2File::new(texture, options)?;
    file.write_to(out)
        .map_err(|e| OutputErrorKind::io("cannot write the file", e))?;
    Ok(file.total as u64)
}

/// A KTX2 file laid out: everything before the level data, and the level payloads (borrowed
/// when not supercompressed) with their offsets.
struct Ktx2File<'a> {
    head: Vec<u8>,
    payloads: Vec<std::borrow::Cow<'a, [u8]>>,
    /// (byteOffset, byteLength) per level, level 0 first.
    placed: Vec<(u64, u64)>,
    total: usize,
}

impl<'a> Ktx2File<'a> {
    fn new(texture: &'a TextureArray, options: &Ktx2Options) -> Result<Self, OutputError> {
        texture.validate()?;
        let format = texture.format;
        let level_count = texture.levels.len();

        // Level payloads (compressed or not), level 0 first.
        let (scheme, payloads): (u32, Vec<std::borrow::Cow<'a, [u8]>>) =
            match options.supercompression {
                Supercompression::None => (
                    SCHEME_NONE,
                    texture.levels.iter().map(|l| l.as_slice().into()).collect(),
                ),
                Supercompression::Zstd { level } => {
                    if !(1..=22).contains(&level) {
                        return Err(OutputErrorKind::InvalidTexture(format!(
                            "zstd level {level} is outside 1..=22"
                        ))
                        .into());
                    }
                    let mut out = Vec::with_capacity(level_count);
                    let mut z = ZstdLevels::new(level)?;
                    for data in &texture.levels {
                        let mut frame = Vec::new();
                        z.frame(
                            data.len() as u64,
                            |at, buf| {
                                buf.copy_from_slice(&data[at as usize..at as usize + buf.len()]);
                                Ok(())
                            },
                            &mut frame,
                        )?;
                        out.push(frame.into());
                    }
                    (SCHEME_ZSTD, out)
                }
            };

        let lens: Vec<u64> = payloads.iter().map(|p| p.len() as u64).collect();
        let uncompressed: Vec<u64> = texture.levels.iter().map(|l| l.len() as u64).collect();
        let (head, placed, total) = lay_out(
            format,
            texture.width,
            texture.height,
            texture.layers,
            texture.alpha_premultiplied,
            scheme,
            &lens,
            &uncompressed,
        )?;
        let total = usize::try_from(total).map_err(|_| {
            OutputErrorKind::InvalidTexture(format!("a {total}-byte file does not fit in memory"))
        })?;
        Ok(Self {
            head,
            payloads,
            placed,
            total,
        })
    }

    fn write_to(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        out.write_all(&self.head)?;
        let mut at = self.head.len() as u64;
        for l in (0..self.payloads.len()).rev() {
            // mipPadding: fewer than `alignment` (≤ 16) zero bytes.
            let pad = (self.placed[l].0 - at) as usize;
            out.write_all(&[0u8; 16][..pad])?;
            out.write_all(&self.payloads[l])?;
            at = self.placed[l].0 + self.placed[l].1;
        }
        debug_assert_eq!(at as usize, self.total);
        Ok(())
    }
}

/// The header bytes (up to the first level), each level's (offset, length), and the file length.
type Layout = (Vec<u8>, Vec<(u64, u64)>, u64);

/// Everything before the level data, the (byteOffset, byteLength) of each level and the file
/// length, for levels of `payload_lens` bytes (`uncompressed` before supercompression).
#[allow(clippy::too_many_arguments)]
fn lay_out(
    format: TexelFormat,
    width: u32,
    height: u32,
    layers: u32,
    premultiplied: bool,
    scheme: u32,
    payload_lens: &[u64],
    uncompressed: &[u64],
) -> Result<Layout, OutputError> {
    let level_count = payload_lens.len();
    let dfd = basic_dfd(format, premultiplied);
    let writer = [WRITER.as_bytes(), b"\0"].concat();
    let kvd = key_value_data(&[("KTXorientation", b"ru\0"), ("KTXwriter", &writer)]);

    let dfd_offset = HEADER_BYTES + LEVEL_INDEX_ENTRY_BYTES * level_count;
    let kvd_offset = dfd_offset + dfd.len();
    let mut offset = (kvd_offset + kvd.len()) as u64;

    // Level placement, smallest level first in the file.
    let alignment = match scheme {
        SCHEME_NONE => lcm(format.bytes() as u64, 4),
        _ => 1,
    };
    let mut placed = vec![(0u64, 0u64); level_count];
    for l in (0..level_count).rev() {
        offset = offset.next_multiple_of(alignment);
        placed[l] = (offset, payload_lens[l]);
        offset += payload_lens[l];
    }

    let mut head = Vec::with_capacity(kvd_offset + kvd.len());
    head.extend_from_slice(&IDENTIFIER);
    for v in [
        format.vk_format(),
        format.component_bytes(), // typeSize
        width,
        height,
        0, // pixelDepth: 2D
        layers,
        1, // faceCount
        level_count as u32,
        scheme,
        dfd_offset as u32,
        dfd.len() as u32,
        kvd_offset as u32,
        kvd.len() as u32,
    ] {
        head.extend_from_slice(&v.to_le_bytes());
    }
    head.extend_from_slice(&0u64.to_le_bytes()); // sgdByteOffset: no global data
    head.extend_from_slice(&0u64.to_le_bytes()); // sgdByteLength
    for (l, &(off, len)) in placed.iter().enumerate() {
        let uncompressed = uncompressed[l];
        for v in [off, len, uncompressed] {
            head.extend_from_slice(&v.to_le_bytes());
        }
    }
    head.extend_from_slice(&dfd);
    head.extend_from_slice(&kvd);
    Ok((head, placed, offset))
}

/// Where the parts of a KTX2 file without supercompression go, for writing its levels as they
/// are made (see [`ktx2_layout`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ktx2Layout {
    /// Bytes 0.. of the file: everything before the first level's padding.
    pub head: Vec<u8>,
    /// File offset of each level, level 0 first.
    pub level_offsets: Vec<u64>,
    /// File length. The bytes between the head and the levels (mipPadding) are zero.
    pub total: u64,
}

/// The layout of the file [`write_ktx2`] makes without supercompression for `texture`'s shape:
/// only its format, size, layers, alpha flag and level count are read (its levels may be
/// empty). Errors: a shape [`TextureArray::validate`] refuses.
pub fn ktx2_layout(texture: &TextureArray) -> Result<Ktx2Layout, OutputError> {
    let shape = texture.clone_shape();
    let lens: Vec<u64> = (0..texture.levels.len() as u32)
        .map(|l| {
            shape.level_bytes(l).ok_or_else(|| {
                OutputError::from(OutputErrorKind::InvalidTexture(
                    "a level of more than 2^64 bytes".to_string(),
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    // validate() on the shape with levels of the right lengths, without allocating them.
    let max_levels = 32 - texture.width.max(texture.height).leading_zeros();
    if texture.width == 0 || texture.height == 0 || texture.layers == 0 {
        return Err(OutputErrorKind::InvalidTexture(format!(
            "width {}, height {} and layers {} must all be at least 1",
            texture.width, texture.height, texture.layers
        ))
        .into());
    }
    if lens.is_empty() || lens.len() > max_levels as usize {
        return Err(OutputErrorKind::InvalidTexture(format!(
            "{} levels given; a {}×{} texture has 1 to {max_levels}",
            lens.len(),
            texture.width,
            texture.height
        ))
        .into());
    }
    let (head, placed, total) = lay_out(
        texture.format,
        texture.width,
        texture.height,
        texture.layers,
        texture.alpha_premultiplied,
        SCHEME_NONE,
        &lens,
        &lens,
    )?;
    Ok(Ktx2Layout {
        head,
        level_offsets: placed.iter().map(|p| p.0).collect(),
        total,
    })
}

/// Writes into `out` the file [`write_ktx2`] makes of `shape` with zstd at `zstd_level`,
/// reading the levels from `raw`, where they lie at [`ktx2_layout`]'s offsets (a staged file
/// without supercompression). Level by level, in chunks: what is held is zstd's window, not
/// the levels. Returns the file's length. Errors as [`write_ktx2`], and the files' as
/// [`OutputErrorKind::Io`] (naming no file).
pub fn write_ktx2_zstd_from(
    shape: &TextureArray,
    zstd_level: i32,
    raw: &std::fs::File,
    out: &std::fs::File,
) -> Result<u64, OutputError> {
    use std::io::{Seek, SeekFrom, Write};
    use std::os::unix::fs::FileExt;
    let layout = ktx2_layout(shape)?;
    let lens: Vec<u64> = (0..shape.levels.len() as u32)
        .map(|l| shape.level_bytes(l).unwrap_or(0))
        .collect();
    let zstd_layout = |frames: &[u64]| {
        lay_out(
            shape.format,
            shape.width,
            shape.height,
            shape.layers,
            shape.alpha_premultiplied,
            SCHEME_ZSTD,
            frames,
            &lens,
        )
    };
    // The head's length does not depend on the levels' lengths: the levels go first, the head
    // (with their offsets) after.
    let (head, _, _) = zstd_layout(&lens)?;
    let io = |what: &'static str| move |e| OutputError::from(OutputErrorKind::io(what, e));
    let mut w = out;
    w.seek(SeekFrom::Start(head.len() as u64))
        .map_err(io("cannot write the file"))?;
    let mut sink = std::io::BufWriter::with_capacity(1 << 20, w);
    let mut z = ZstdLevels::new(zstd_level)?;
    let mut frames = vec![0u64; lens.len()];
    for l in (0..lens.len()).rev() {
        frames[l] = z.frame(
            lens[l],
            |at, buf| {
                raw.read_exact_at(buf, layout.level_offsets[l] + at)
                    .map_err(io("cannot read back the staged levels"))
            },
            &mut sink,
        )?;
    }
    sink.flush().map_err(io("cannot write the file"))?;
    drop(sink);
    let (head, _, total) = zstd_layout(&frames)?;
    out.write_all_at(&head, 0)
        .map_err(io("cannot write the file"))?;
    Ok(total)
}

/// Bytes of a level fed to zstd at a time, by both writers: a frame depends on how its input
/// is fed, so the levels written from memory and those read back from a staged file are fed
/// alike and make the same frames (and the frames depend only on the level's bytes, the zstd
/// level and the libzstd version pinned in Cargo.lock; single-threaded).
const ZSTD_CHUNK: usize = 1 << 20;

/// One zstd context making a frame per level.
struct ZstdLevels {
    cctx: zstd::zstd_safe::CCtx<'static>,
    chunk: Vec<u8>,
    out: Vec<u8>,
}

fn zstd_error(code: usize) -> OutputError {
    OutputErrorKind::Zstd(std::io::Error::other(zstd::zstd_safe::get_error_name(code))).into()
}

impl ZstdLevels {
    fn new(level: i32) -> Result<Self, OutputError> {
        if !(1..=22).contains(&level) {
            return Err(OutputErrorKind::InvalidTexture(format!(
                "zstd level {level} is outside 1..=22"
            ))
            .into());
        }
        let mut cctx = zstd::zstd_safe::CCtx::create();
        cctx.set_parameter(zstd::zstd_safe::CParameter::CompressionLevel(level))
            .map_err(zstd_error)?;
        Ok(Self {
            cctx,
            chunk: vec![0; ZSTD_CHUNK],
            out: Vec::with_capacity(zstd::zstd_safe::CCtx::out_size()),
        })
    }

    /// Writes the frame of a level of `len` bytes to `sink`, reading it [`ZSTD_CHUNK`] bytes
    /// at a time with `read(offset, buf)`; returns the frame's length. The size is pledged (it
    /// is in the frame header) and the last chunk goes in with the end of the frame.
    fn frame(
        &mut self,
        len: u64,
        mut read: impl FnMut(u64, &mut [u8]) -> Result<(), OutputError>,
        sink: &mut impl std::io::Write,
    ) -> Result<u64, OutputError> {
        use zstd::zstd_safe::zstd_sys::ZSTD_EndDirective::{ZSTD_e_continue, ZSTD_e_end};
        let write_err = |e| OutputError::from(OutputErrorKind::io("cannot write the file", e));
        self.cctx
            .set_pledged_src_size(Some(len))
            .map_err(zstd_error)?;
        let mut written = 0u64;
        let mut at = 0u64;
        loop {
            let n = (len - at).min(ZSTD_CHUNK as u64) as usize;
            read(at, &mut self.chunk[..n])?;
            at += n as u64;
            let last = at == len;
            let op = if last { ZSTD_e_end } else { ZSTD_e_continue };
            let mut input = zstd::zstd_safe::InBuffer::around(&self.chunk[..n]);
            loop {
                self.out.clear();
                let mut output = zstd::zstd_safe::OutBuffer::around(&mut self.out);
                let left = self
                    .cctx
                    .compress_stream2(&mut output, &mut input, op)
                    .map_err(zstd_error)?;
                sink.write_all(&self.out).map_err(write_err)?;
                written += self.out.len() as u64;
                if (last && left == 0) || (!last && input.pos() == n) {
                    break;
                }
            }
            if last {
                return Ok(written);
            }
        }
    }
}

fn lcm(a: u64, b: u64) -> u64 {
    fn gcd(a: u64, b: u64) -> u64 {
        if b == 0 {
            a
        } else {
            gcd(b, a % b)
        }
    }
    a / gcd(a, b) * b
}

/// One sample of a Basic DFD block: a channel at a bit range of the texel.
struct Sample {
    channel: u8,
    bit_offset: u16,
    bit_length: u16,
    qualifiers: u8,
    lower: u32,
    upper: u32,
}

/// The DFD section: `dfdTotalSize` and one Basic descriptor block (KDFS 1.3 §5).
pub(crate) fn basic_dfd(format: TexelFormat, premultiplied: bool) -> Vec<u8> {
    if format.is_block_compressed() {
        return block_dfd(format, premultiplied);
    }
    let bits = (format.component_bytes() * 8) as u8;
    let channels: &[u8] = match format.channels() {
        1 => &[KHR_DF_CHANNEL_RGBSDA_R],
        2 => &[KHR_DF_CHANNEL_RGBSDA_R, KHR_DF_CHANNEL_RGBSDA_G],
        _ => &[
            KHR_DF_CHANNEL_RGBSDA_R,
            KHR_DF_CHANNEL_RGBSDA_G,
            KHR_DF_CHANNEL_RGBSDA_B,
            KHR_DF_CHANNEL_RGBSDA_A,
        ],
    };
    let samples: Vec<Sample> = channels
        .iter()
        .enumerate()
        .map(|(i, &channel)| {
            let (mut qualifiers, lower, upper) = if format.is_float() {
                // Float samples: the range that maps to the normalised 0..1 (here −1..1), as
                // 32-bit floats whatever the sample's own width.
                (
                    KHR_DF_SAMPLE_DATATYPE_FLOAT | KHR_DF_SAMPLE_DATATYPE_SIGNED,
                    (-1.0f32).to_bits(),
                    1.0f32.to_bits(),
                )
            } else {
                (0, 0, (1u32 << bits) - 1)
            };
            // The alpha of an sRGB format is stored linearly.
            if format.is_srgb() && channel == KHR_DF_CHANNEL_RGBSDA_A {
                qualifiers |= KHR_DF_SAMPLE_DATATYPE_LINEAR;
            }
            Sample {
                channel,
                bit_offset: i as u16 * bits as u16,
                bit_length: bits as u16,
                qualifiers,
                lower,
                upper,
            }
        })
        .collect();

    dfd_bytes(
        format,
        premultiplied,
        KHR_DF_MODEL_RGBSDA,
        [0; 4],
        format.bytes() as u32,
        &samples,
    )
}

/// The DFD section for `samples`: `dfdTotalSize` and one Basic descriptor block. `block` is
/// texelBlockDimension0..3 stored minus one (1×1 texels: 0s; 4×4 blocks: 3, 3, 0, 0);
/// `plane_bytes` is bytesPlane0 (bytes of one texel block).
fn dfd_bytes(
    format: TexelFormat,
    premultiplied: bool,
    model: u8,
    block: [u8; 4],
    plane_bytes: u32,
    samples: &[Sample],
) -> Vec<u8> {
    let block_size = DFD_BASIC_FIXED_BYTES + DFD_SAMPLE_BYTES * samples.len();
    let mut out = Vec::with_capacity(4 + block_size);
    out.extend_from_slice(&((4 + block_size) as u32).to_le_bytes()); // dfdTotalSize
    out.extend_from_slice(&0u32.to_le_bytes()); // vendorId 0 (Khronos), descriptorType 0 (basic)
    out.extend_from_slice(&KHR_DF_VERSIONNUMBER_1_3.to_le_bytes());
    out.extend_from_slice(&(block_size as u16).to_le_bytes());
    out.push(model);
    out.push(KHR_DF_PRIMARIES_BT709);
    out.push(if format.is_srgb() {
        KHR_DF_TRANSFER_SRGB
    } else {
        KHR_DF_TRANSFER_LINEAR
    });
    out.push(if premultiplied {
        KHR_DF_FLAG_ALPHA_PREMULTIPLIED
    } else {
        0
    });
    out.extend_from_slice(&block);
    let mut bytes_plane = [0u8; 8];
    bytes_plane[0] = plane_bytes as u8;
    out.extend_from_slice(&bytes_plane);
    for s in samples {
        out.extend_from_slice(&s.bit_offset.to_le_bytes());
        out.push((s.bit_length - 1) as u8);
        out.push(s.channel | s.qualifiers);
        out.extend_from_slice(&[0; 4]); // samplePosition0..3: the texel's origin
        out.extend_from_slice(&s.lower.to_le_bytes());
        out.extend_from_slice(&s.upper.to_le_bytes());
    }
    out
}

// KDFS 1.3 §5.6: colour models of the BCn formats and their channel ids.
const KHR_DF_MODEL_BC1A: u8 = 128;
const KHR_DF_MODEL_BC4: u8 = 131;
const KHR_DF_MODEL_BC5: u8 = 132;
const KHR_DF_MODEL_BC6H: u8 = 133;
const KHR_DF_MODEL_BC7: u8 = 134;
const KHR_DF_CHANNEL_BC1A_ALPHAPRESENT: u8 = 1;
const KHR_DF_CHANNEL_DATA: u8 = 0;
const KHR_DF_CHANNEL_BC5_GREEN: u8 = 1;

/// The DFD of a 4×4 block format (as Khronos' vk2dfd writes it): the format's colour model,
/// texel block 4×4, `bytesPlane0` = block bytes, one sample per block plane covering its bits
/// (BC5: red then green, 64 bits each).
fn block_dfd(format: TexelFormat, premultiplied: bool) -> Vec<u8> {
    // One unorm sample per block plane: its channel id, bit offset and length.
    let unorm = |channel: u8, bit_offset: u16, bit_length: u16| Sample {
        channel,
        bit_offset,
        bit_length,
        qualifiers: 0,
        lower: 0,
        upper: u32::MAX,
    };
    let (model, samples): (u8, Vec<Sample>) = match format {
        TexelFormat::Bc1Unorm | TexelFormat::Bc1Srgb => (
            KHR_DF_MODEL_BC1A,
            vec![unorm(KHR_DF_CHANNEL_BC1A_ALPHAPRESENT, 0, 64)],
        ),
        TexelFormat::Bc4Unorm => (KHR_DF_MODEL_BC4, vec![unorm(KHR_DF_CHANNEL_DATA, 0, 64)]),
        TexelFormat::Bc5Unorm => (
            KHR_DF_MODEL_BC5,
            vec![
                unorm(KHR_DF_CHANNEL_DATA, 0, 64),
                unorm(KHR_DF_CHANNEL_BC5_GREEN, 64, 64),
            ],
        ),
        TexelFormat::Bc6hUfloat => (
            KHR_DF_MODEL_BC6H,
            vec![Sample {
                channel: KHR_DF_CHANNEL_DATA,
                bit_offset: 0,
                bit_length: 128,
                qualifiers: KHR_DF_SAMPLE_DATATYPE_FLOAT,
                lower: 0.0f32.to_bits(),
                upper: 1.0f32.to_bits(),
            }],
        ),
        _ => (KHR_DF_MODEL_BC7, vec![unorm(KHR_DF_CHANNEL_DATA, 0, 128)]),
    };
    dfd_bytes(
        format,
        premultiplied,
        model,
        [3, 3, 0, 0],
        format.bytes() as u32,
        &samples,
    )
}

/// The key/value data: entries sorted by key (the specification requires it), each
/// `keyAndValueByteLength`, key, NUL, value, then zero padding to 4 bytes (counted in
/// `kvdByteLength`).
fn key_value_data(entries: &[(&str, &[u8])]) -> Vec<u8> {
    let mut sorted = entries.to_vec();
    sorted.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut out = Vec::new();
    for (key, value) in sorted {
        let len = key.len() + 1 + value.len();
        out.extend_from_slice(&(len as u32).to_le_bytes());
        out.extend_from_slice(key.as_bytes());
        out.push(0);
        out.extend_from_slice(value);
        out.resize(out.len().next_multiple_of(4), 0);
    }
    out
}
