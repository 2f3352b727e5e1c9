//! The native .ptx writer (the `write` stage of the Ptex layer): turns per-face texels, face
//! info and meta data into a file the reference library reads back exactly as it would read a
//! file written by its own `PtexWriter` (ptex-format.md §18). The inflated content of every
//! block (face info, constant data, level headers' encodings, level data, meta data) is the
//! reference writer's; only the deflate bytes differ (flate2 instead of zlib).
//!
//! What it writes, in file order (§1): header, 40-byte ext header, zlib face info, zlib
//! constant data, level info, level data (level 0 in face order, reductions in the reduction
//! order of §9.1), small meta data, the 8-byte compatibility barrier (always, unlike the
//! reference, §2), large meta data. No edit blocks.
//!
//! Faces are encoded in parallel (rayon) and assembled in face order, so the output does not
//! depend on the thread count.

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

use flate2::write::ZlibEncoder;
use flate2::Compression;
use rayon::prelude::*;

use super::error::{PtexError, Result};
use super::format::{
    face_flags, BorderMode, DataType, EdgeFilterMode, Encoding, ExtHeader, FaceDataHeader,
    FaceInfo, Header, LevelInfo, MeshType, MetaEntry, MetaValue, Res, EXT_HEADER_SIZE,
    FACE_INFO_SIZE, HEADER_SIZE, LEVEL_INFO_SIZE, MAGIC, META_DATA_THRESHOLD, TILE_SIZE,
};
use super::utils::{
    average, div_alpha, encode_difference, interleaved_to_planar, is_constant, mult_alpha, reduce,
    reduce_tri, PixelFormat,
};

/// File format version written (PtexVersion.h: major 1, minor 4).
const VERSION: u32 = 1;
const MINOR_VERSION: u32 = 4;
/// Reductions stop when the smaller side reaches 2^MIN_REDUCTION_LOG2 texels (PtexWriter.h).
const MIN_REDUCTION_LOG2: i8 = 2;
/// Longest meta data key: its length + 1 must fit the u8 keysize (§16.1).
const MAX_META_KEY_LEN: usize = 254;
/// Walk limit around a vertex in the nbconstant test (the reference's "max valence").
const MAX_VALENCE_WALK: u32 = 10;

/// Whole-texture settings: everything in the header and ext header that is not a size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TextureSpec {
    pub mesh_type: MeshType,
    pub data_type: DataType,
    pub nchannels: usize,
    /// Alpha channel index; `None` writes alphachan = −1.
    pub alpha_channel: Option<usize>,
    pub u_border: BorderMode,
    pub v_border: BorderMode,
    pub edge_filter: EdgeFilterMode,
    /// Store reduction levels (the reference's `genmipmaps`); `false` writes nlevels = 1.
    pub mipmaps: bool,
}

impl TextureSpec {
    /// Clamp borders, no edge filter, no alpha, mipmaps on: what `PtexWriter::open` defaults to.
    pub fn new(mesh_type: MeshType, data_type: DataType, nchannels: usize) -> Self {
        Self {
            mesh_type,
            data_type,
            nchannels,
            alpha_channel: None,
            u_border: BorderMode::Clamp,
            v_border: BorderMode::Clamp,
            edge_filter: EdgeFilterMode::None,
            mipmaps: true,
        }
    }

    pub fn pixel_format(&self) -> PixelFormat {
        PixelFormat {
            data_type: self.data_type,
            nchannels: self.nchannels,
            alpha: self.alpha_channel,
        }
    }
}

/// A face's texels, borrowed or owned.
#[derive(Debug, Clone, PartialEq)]
pub enum FaceTexels<'a> {
    /// Full resolution (`info.res`), channel-interleaved, native little-endian values, v-major
    /// (row 0 = v = 0). Bitwise-uniform data is stored as a constant face, like the reference.
    Texels(Cow<'a, [u8]>),
    /// One pixel (interleaved); the face is constant at the logical resolution `info.res`
    /// (the reference's `writeConstantFace`).
    Constant(Cow<'a, [u8]>),
}

/// One face to write: its info and its data.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceInput<'a> {
    /// Resolution, adjacency and flags. Only the subface flag is taken from the caller (quad
    /// meshes); constant and nbconstant are computed, as in the reference (§5).
    pub info: FaceInfo,
    pub texels: FaceTexels<'a>,
}

impl<'a> FaceInput<'a> {
    /// A face with full-resolution texels (a `Vec<u8>` or a borrowed `&[u8]`).
    pub fn texels(info: FaceInfo, data: impl Into<Cow<'a, [u8]>>) -> Self {
        Self {
            info,
            texels: FaceTexels::Texels(data.into()),
        }
    }
    /// A constant face: one pixel at the logical resolution `info.res`.
    pub fn constant(info: FaceInfo, pixel: impl Into<Cow<'a, [u8]>>) -> Self {
        Self {
            info,
            texels: FaceTexels::Constant(pixel.into()),
        }
    }
}

/// How `write_ptex_with` puts the file on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriteOptions {
    /// fsync the temp file before the rename (durability across a crash; slower).
    pub sync: bool,
}

/// Encodes and writes `path` atomically: the bytes go to a temp file in the destination
/// directory, which is renamed over `path` only when complete. On any error nothing is left
/// behind (an existing `path` is untouched).
pub fn write_ptex(
    path: &Path,
    spec: &TextureSpec,
    faces: &[FaceInput],
    meta: &[MetaEntry],
) -> Result<()> {
    write_ptex_with(path, spec, faces, meta, &WriteOptions::default())
}

/// `write_ptex` with options.
pub fn write_ptex_with(
    path: &Path,
    spec: &TextureSpec,
    faces: &[FaceInput],
    meta: &[MetaEntry],
    opts: &WriteOptions,
) -> Result<()> {
    let bytes = encode_impl(path, spec, faces, meta)?;
    crate::write_atomic(path, &bytes, opts.sync).map_err(|e| PtexError::io(path, e))
}

/// Encodes the whole file in memory.
pub fn encode_ptex(spec: &TextureSpec, faces: &[FaceInput], meta: &[MetaEntry]) -> Result<Vec<u8>> {
    encode_impl(Path::new(MEMORY_PATH), spec, faces, meta)
}

/// Encodes the file and writes it to `out`; returns the number of bytes written. The file is
/// assembled in memory first (its header holds sizes known only at the end), so nothing is
/// written to `out` when the input is invalid.
pub fn encode_ptex_to<W: Write>(
    out: &mut W,
    spec: &TextureSpec,
    faces: &[FaceInput],
    meta: &[MetaEntry],
) -> Result<u64> {
    let path = Path::new(MEMORY_PATH);
    let bytes = encode_impl(path, spec, faces, meta)?;
    out.write_all(&bytes).map_err(|e| PtexError::io(path, e))?;
    Ok(bytes.len() as u64)
}

/// The "path" named in errors of the in-memory encoders.
const MEMORY_PATH: &str = "<in-memory ptex>";

// ---------------------------------------------------------------------------------------------
// Whole file

/// One stored block (a face, a tile or a reduction) and its FaceDataHeader.
struct Block {
    fdh: FaceDataHeader,
    data: Vec<u8>,
}

/// Everything one face contributes to the file.
struct EncodedFace {
    /// Flags masked per §5, constant flag set (nbconstant is computed on the whole set).
    info: FaceInfo,
    /// Constant value or (unmultiplied) average, one pixel.
    constval: Vec<u8>,
    /// Level-0 block; empty with header 0 for constant faces.
    level0: Block,
    /// Stored reductions, level 1 first (premultiplied when the texture has alpha).
    reductions: Vec<Block>,
}

fn encode_impl(
    path: &Path,
    spec: &TextureSpec,
    faces: &[FaceInput],
    meta: &[MetaEntry],
) -> Result<Vec<u8>> {
    validate_spec(path, spec)?;
    let nfaces = faces.len();
    if nfaces == 0 {
        return Err(PtexError::usage(path, "a texture needs at least one face"));
    }
    // Adjacency ids are i32 on disk.
    if nfaces > i32::MAX as usize {
        return Err(PtexError::usage(path, format!("too many faces ({nfaces})")));
    }
    for (id, f) in faces.iter().enumerate() {
        validate_face(path, spec, nfaces, f).map_err(|e| e.at_face(id))?;
    }
    let meta = prepare_meta(path, meta)?;

    let pf = spec.pixel_format();
    let ps = pf.pixel_size();
    let encoded: Vec<EncodedFace> = faces
        .par_iter()
        .enumerate()
        .map(|(id, f)| encode_face(path, spec, pf, f).map_err(|e| e.at_face(id)))
        .collect::<Result<_>>()?;

    let mut constdata = Vec::with_capacity(nfaces * ps);
    for f in &encoded {
        constdata.extend_from_slice(&f.constval);
    }
    let mut infos: Vec<FaceInfo> = encoded.iter().map(|f| f.info).collect();
    flag_constant_neighborhoods(&mut infos, &constdata, ps, spec);

    let mut faceinfo_raw = Vec::with_capacity(nfaces * FACE_INFO_SIZE);
    for info in &infos {
        faceinfo_raw.extend_from_slice(&info.encode());
    }
    let faceinfo_zip = zip(path, &faceinfo_raw)?;
    let constdata_zip = zip(path, &constdata)?;

    // Levels: 0 in face order, then the reduction order of §9.1 (stable sort by key desc).
    let nlevels = 1 + encoded
        .iter()
        .map(|f| f.reductions.len())
        .max()
        .unwrap_or(0);
    // At most 14 (res log2 ≤ 15, reductions stop at 4 texels), so it fits the u16 field.
    let mut order: Vec<usize> = (0..nfaces).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(reduction_key(&infos[i])));
    let mut levels: Vec<(LevelInfo, Vec<u8>)> = Vec::with_capacity(nlevels);
    for l in 0..nlevels {
        let blocks: Vec<&Block> = if l == 0 {
            encoded.iter().map(|f| &f.level0).collect()
        } else {
            // The faces with a level-l reduction are a prefix of the order: membership is
            // min(ulog2, vlog2) ≥ l + 2, and the order sorts by that key.
            order
                .iter()
                .map_while(|&i| encoded[i].reductions.get(l - 1))
                .collect()
        };
        let mut header = Vec::with_capacity(blocks.len() * 4);
        for b in &blocks {
            header.extend_from_slice(&b.fdh.0.to_le_bytes());
        }
        let header_zip = zip(path, &header)?;
        let mut data = header_zip;
        let headersize = to_u32(path, data.len(), "level header")?;
        for b in &blocks {
            data.extend_from_slice(&b.data);
        }
        let info = LevelInfo {
            leveldatasize: data.len() as u64,
            levelheadersize: headersize,
            nfaces: blocks.len() as u32,
        };
        levels.push((info, data));
    }

    let (small_meta, small_meta_memsize) = encode_small_meta(path, &meta)?;
    let large_meta = encode_large_meta(path, &meta)?;

    let header = Header {
        magic: MAGIC,
        version: VERSION,
        meshtype: spec.mesh_type as u32,
        datatype: spec.data_type as u32,
        alphachan: spec.alpha_channel.map_or(-1, |a| a as i32),
        nchannels: spec.nchannels as u16,
        nlevels: nlevels as u16,
        nfaces: nfaces as u32,
        extheadersize: EXT_HEADER_SIZE as u32,
        faceinfosize: to_u32(path, faceinfo_zip.len(), "face info block")?,
        constdatasize: to_u32(path, constdata_zip.len(), "constant data block")?,
        levelinfosize: (LEVEL_INFO_SIZE * nlevels) as u32,
        minorversion: MINOR_VERSION,
        leveldatasize: levels.iter().map(|(i, _)| i.leveldatasize).sum(),
        metadatazipsize: to_u32(path, small_meta.len(), "meta data block")?,
        metadatamemsize: small_meta_memsize,
    };
    let total = HEADER_SIZE
        + EXT_HEADER_SIZE
        + faceinfo_zip.len()
        + constdata_zip.len()
        + LEVEL_INFO_SIZE * nlevels
        + header.leveldatasize as usize
        + small_meta.len()
        + 8
        + large_meta.header_zip.len()
        + large_meta.data.len();
    let ext = ExtHeader {
        ubordermode: spec.u_border as u16,
        pad: 0,
        vbordermode: spec.v_border as u16,
        edgefiltermode: spec.edge_filter as u16,
        lmdheaderzipsize: to_u32(path, large_meta.header_zip.len(), "large meta data header")?,
        lmdheadermemsize: large_meta.header_memsize,
        lmddatasize: large_meta.data.len() as u64,
        editdatasize: 0,
        // The reference sets this to the file size even without edits (§4).
        editdatapos: total as u64,
    };

    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&header.encode());
    out.extend_from_slice(&ext.encode());
    out.extend_from_slice(&faceinfo_zip);
    out.extend_from_slice(&constdata_zip);
    for (info, _) in &levels {
        out.extend_from_slice(&info.encode());
    }
    for (_, data) in &levels {
        out.extend_from_slice(data);
    }
    out.extend_from_slice(&small_meta);
    // Always written: the reader assumes it, and edits appended later depend on it (§2).
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&large_meta.header_zip);
    out.extend_from_slice(&large_meta.data);
    debug_assert_eq!(out.len(), total);
    Ok(out)
}

/// Sort key of the reduction order (PtexUtils::genRfaceids): constant faces count as 1.
fn reduction_key(f: &FaceInfo) -> i8 {
    if f.is_constant() {
        1
    } else {
        f.res.ulog2.min(f.res.vlog2)
    }
}

// ---------------------------------------------------------------------------------------------
// Validation

fn validate_spec(path: &Path, spec: &TextureSpec) -> Result<()> {
    if spec.nchannels == 0 || spec.nchannels > u16::MAX as usize {
        return Err(PtexError::usage(
            path,
            format!("nchannels must be 1..=65535, got {}", spec.nchannels),
        ));
    }
    if let Some(a) = spec.alpha_channel {
        if a >= spec.nchannels {
            return Err(PtexError::usage(
                path,
                format!(
                    "alpha channel {a} out of range for {} channels",
                    spec.nchannels
                ),
            ));
        }
    }
    Ok(())
}

fn validate_face(path: &Path, spec: &TextureSpec, nfaces: usize, f: &FaceInput) -> Result<()> {
    let res = f.info.res;
    if !res.is_valid() {
        return Err(PtexError::usage(
            path,
            format!(
                "resolution log2 ({}, {}) outside 0..=15",
                res.ulog2, res.vlog2
            ),
        ));
    }
    let tri = spec.mesh_type == MeshType::Triangle;
    if tri && res.ulog2 != res.vlog2 {
        return Err(PtexError::usage(
            path,
            format!("triangle faces must be square, got {res}"),
        ));
    }
    let nedges = if tri { 3 } else { 4 };
    for e in 0..nedges {
        let a = f.info.adjfaces[e];
        if a < -1 || a >= nfaces as i32 {
            return Err(PtexError::usage(
                path,
                format!("adjacent face {a} across edge {e} out of range (nfaces = {nfaces})"),
            ));
        }
    }
    let ps = spec.pixel_format().pixel_size();
    let (got, want, what) = match &f.texels {
        FaceTexels::Texels(d) => (d.len(), res.size() * ps, "texel buffer"),
        FaceTexels::Constant(d) => (d.len(), ps, "constant pixel"),
    };
    if got != want {
        return Err(PtexError::usage(
            path,
            format!(
                "{what} has {got} bytes, expected {want} ({res}, {} x {})",
                spec.nchannels,
                spec.data_type.name()
            ),
        ));
    }
    Ok(())
}

/// Checks the meta data and merges duplicate keys the reference way: the last value wins, at
/// the position of the first occurrence.
fn prepare_meta<'m>(path: &Path, meta: &'m [MetaEntry]) -> Result<Vec<(&'m str, MetaValue)>> {
    let mut out: Vec<(&str, MetaValue)> = Vec::with_capacity(meta.len());
    let mut index: HashMap<&str, usize> = HashMap::new();
    for m in meta {
        let key = m.key.as_str();
        let bad = |msg: String| {
            Err(PtexError::usage(
                path,
                format!("meta data key {key:?}: {msg}"),
            ))
        };
        if key.is_empty() {
            return bad("empty key".into());
        }
        if key.len() > MAX_META_KEY_LEN {
            return bad(format!("key longer than {MAX_META_KEY_LEN} bytes"));
        }
        if key.contains('\0') {
            return bad("key contains NUL".into());
        }
        let size = match &m.value {
            MetaValue::String(s) => {
                if s.contains('\0') {
                    return bad("string value contains NUL".into());
                }
                s.len() + 1
            }
            MetaValue::Int8(v) => v.len(),
            MetaValue::Int16(v) => v.len() * 2,
            MetaValue::Int32(v) => v.len() * 4,
            MetaValue::Float(v) => v.len() * 4,
            MetaValue::Double(v) => v.len() * 8,
        };
        if size == 0 {
            // The reference rejects empty values (size <= 0).
            return bad("empty value".into());
        }
        if size > u32::MAX as usize {
            return bad(format!("value of {size} bytes exceeds the u32 size field"));
        }
        match index.get(key) {
            Some(&i) => out[i].1 = m.value.clone(),
            None => {
                index.insert(key, out.len());
                out.push((key, m.value.clone()));
            }
        }
    }
    Ok(out)
}

fn to_u32(path: &Path, n: usize, what: &str) -> Result<u32> {
    u32::try_from(n).map_err(|_| {
        PtexError::usage(
            path,
            format!("{what} of {n} bytes exceeds the format's 32-bit size field"),
        )
    })
}

// ---------------------------------------------------------------------------------------------
// Faces, blocks, tiles, reductions

fn encode_face(
    path: &Path,
    spec: &TextureSpec,
    pf: PixelFormat,
    f: &FaceInput,
) -> Result<EncodedFace> {
    let ps = pf.pixel_size();
    let res = f.info.res;
    let mut info = f.info;
    // Only the subface flag is the caller's; triangle meshes have no user flags and only 3
    // edges (storeFaceInfo, §5).
    if spec.mesh_type == MeshType::Triangle {
        info.flags = 0;
        info.adjfaces[3] = -1;
        info.adjedges &= 0x3f;
    } else {
        info.flags &= face_flags::SUBFACE;
    }
    let data: &[u8] = match &f.texels {
        FaceTexels::Constant(px) => px,
        FaceTexels::Texels(d) => d,
    };
    if matches!(f.texels, FaceTexels::Constant(_)) || is_constant(data, ps) {
        info.flags |= face_flags::CONSTANT;
        return Ok(EncodedFace {
            info,
            constval: data[..ps].to_vec(),
            level0: Block {
                fdh: FaceDataHeader(0),
                data: Vec::new(),
            },
            reductions: Vec::new(),
        });
    }

    let level0 = encode_face_data(path, data, res, pf)?;
    // Reductions and the average are built from premultiplied data (§9.1, §6).
    let premult: Cow<[u8]> = if pf.alpha.is_some() {
        let mut d = data.to_vec();
        mult_alpha(&mut d, pf);
        Cow::Owned(d)
    } else {
        Cow::Borrowed(data)
    };
    let reduce_fn = match spec.mesh_type {
        MeshType::Quad => reduce,
        MeshType::Triangle => reduce_tri,
    };
    let mut reductions = Vec::new();
    let mut constval;
    if spec.mipmaps && res.ulog2 > MIN_REDUCTION_LOG2 && res.vlog2 > MIN_REDUCTION_LOG2 {
        let mut r = Res::new(res.ulog2 - 1, res.vlog2 - 1);
        let mut cur = reduce_fn(&premult, res, pf);
        loop {
            reductions.push(encode_face_data(path, &cur, r, pf)?);
            if r.ulog2 > MIN_REDUCTION_LOG2 && r.vlog2 > MIN_REDUCTION_LOG2 {
                cur = reduce_fn(&cur, r, pf);
                r = Res::new(r.ulog2 - 1, r.vlog2 - 1);
            } else {
                // The last stored reduction gives the average.
                constval = average(&cur, pf);
                break;
            }
        }
    } else {
        constval = average(&premult, pf);
    }
    div_alpha(&mut constval, pf);
    Ok(EncodedFace {
        info,
        constval,
        level0,
        reductions,
    })
}

/// The writer's tile resolution for a face (calcTileRes, §8.3); equal to `res` when untiled.
pub fn calc_tile_res(res: Res, pixel_size: usize) -> Res {
    let facesize = res.size() * pixel_size;
    let q = facesize / TILE_SIZE;
    if q < 2 {
        return res;
    }
    let ntileslog2 = (usize::BITS - 1 - q.leading_zeros()) as i32;
    let n = res.ulog2 as i32 + res.vlog2 as i32 - ntileslog2;
    let tu = ((n + 1) / 2).min(res.ulog2 as i32);
    let tv = (n - tu).min(res.vlog2 as i32);
    Res::new(tu as i8, tv as i8)
}

/// Encodes a face image (level 0 or a reduction), tiled when the tiling rule says so.
fn encode_face_data(path: &Path, data: &[u8], res: Res, pf: PixelFormat) -> Result<Block> {
    let ps = pf.pixel_size();
    let tile = calc_tile_res(res, ps);
    let ntu = 1usize << (res.ulog2 - tile.ulog2);
    let ntv = 1usize << (res.vlog2 - tile.vlog2);
    if ntu * ntv == 1 {
        return encode_block(path, data, res, pf);
    }
    let (tw, th, w) = (tile.u(), tile.v(), res.u());
    let tiles: Vec<Block> = (0..ntu * ntv)
        .into_par_iter()
        .map(|t| {
            let (tu, tv) = (t % ntu, t / ntu);
            let mut td = Vec::with_capacity(tw * th * ps);
            for y in tv * th..(tv + 1) * th {
                let o = (y * w + tu * tw) * ps;
                td.extend_from_slice(&data[o..o + tw * ps]);
            }
            if is_constant(&td, ps) {
                td.truncate(ps);
                Ok(Block {
                    fdh: FaceDataHeader::new(ps as u32, Encoding::Constant),
                    data: td,
                })
            } else {
                encode_block(path, &td, tile, pf)
            }
        })
        .collect::<Result<_>>()?;
    let mut header = Vec::with_capacity(tiles.len() * 4);
    for t in &tiles {
        header.extend_from_slice(&t.fdh.0.to_le_bytes());
    }
    let header_zip = zip(path, &header)?;
    let body: usize = tiles.iter().map(|t| t.data.len()).sum();
    let mut out = Vec::with_capacity(6 + header_zip.len() + body);
    out.push(tile.ulog2 as u8);
    out.push(tile.vlog2 as u8);
    out.extend_from_slice(&to_u32(path, header_zip.len(), "tile header")?.to_le_bytes());
    out.extend_from_slice(&header_zip);
    for t in &tiles {
        out.extend_from_slice(&t.data);
    }
    Ok(Block {
        fdh: block_header(path, out.len(), Encoding::Tiled)?,
        data: out,
    })
}

/// One untiled block: planar, differenced for integer types, one zlib stream (§8.2).
fn encode_block(path: &Path, data: &[u8], res: Res, pf: PixelFormat) -> Result<Block> {
    let ds = pf.data_type.size();
    let mut planar = interleaved_to_planar(data, res.size(), pf.nchannels, ds);
    let enc = match pf.data_type {
        DataType::U8 | DataType::U16 => {
            encode_difference(&mut planar, pf.data_type);
            Encoding::DiffZipped
        }
        DataType::Half | DataType::F32 => Encoding::Zipped,
    };
    let z = zip(path, &planar)?;
    Ok(Block {
        fdh: block_header(path, z.len(), enc)?,
        data: z,
    })
}

fn block_header(path: &Path, size: usize, enc: Encoding) -> Result<FaceDataHeader> {
    if size > FaceDataHeader::MAX_BLOCK_SIZE as usize {
        return Err(PtexError::usage(
            path,
            format!("compressed block of {size} bytes exceeds the 30-bit FaceDataHeader limit"),
        ));
    }
    Ok(FaceDataHeader::new(size as u32, enc))
}

/// One complete zlib stream at the default level, like the reference's `deflateInit(-1)`.
fn zip(path: &Path, data: &[u8]) -> Result<Vec<u8>> {
    let mut e = ZlibEncoder::new(
        Vec::with_capacity(data.len() / 2 + 64),
        Compression::default(),
    );
    e.write_all(data)
        .and_then(|_| e.finish())
        .map_err(|err| PtexError::io(path, err))
}

// ---------------------------------------------------------------------------------------------
// nbconstant (§15.4)

/// Flags constant faces whose whole vertex neighbourhood is constant with the same value.
///
/// This follows the reference walk exactly (PtexWriter.cpp flagConstantNeighorhoods), quirks
/// included, because filters shortcut on the flag and files must match the reference's:
/// * around each corner, walk CW across edges until back at the face, a border, a T-vertex
///   (subface → main face) or 10 steps;
/// * at a border (both border modes clamp, else disqualified) walk CCW starting from the edge
///   *before the last adjedge read* (not before the corner's edge: the reference reuses the
///   variable), switching to the secondary subface when the walk enters subfaces.
fn flag_constant_neighborhoods(
    infos: &mut [FaceInfo],
    constdata: &[u8],
    ps: usize,
    spec: &TextureSpec,
) {
    let tri = spec.mesh_type == MeshType::Triangle;
    let nedges = if tri { 3 } else { 4 };
    let clamp = spec.u_border == BorderMode::Clamp && spec.v_border == BorderMode::Clamp;
    let value = |i: usize| &constdata[i * ps..(i + 1) * ps];
    let mut flagged = Vec::new();
    for fid in 0..infos.len() {
        let f = &infos[fid];
        if !f.is_constant() {
            continue;
        }
        let same = |g: i32| {
            let g = g as usize;
            infos[g].is_constant() && value(g) == value(fid)
        };
        let me = fid as i32;
        let mut is_const = true;
        for eid in 0..nedges {
            if !is_const {
                break;
            }
            let mut prev_sub = f.is_subface();
            let mut prev_fid = me;
            let mut afid = f.adjfaces[eid];
            let mut aeid = f.adjedge(eid);
            let mut count = 0;
            // CW
            while afid != me && afid >= 0 && {
                count += 1;
                count < MAX_VALENCE_WALK
            } {
                if !same(afid) {
                    is_const = false;
                    break;
                }
                let af = &infos[afid as usize];
                let is_sub = af.is_subface();
                if !tri && prev_sub && !is_sub && af.adjfaces[aeid] == prev_fid {
                    break; // T-vertex between subfaces and a main face
                }
                prev_sub = is_sub;
                prev_fid = afid;
                aeid = (aeid + 1) % nedges;
                afid = af.adjfaces[aeid];
                aeid = af.adjedge(aeid);
            }
            if afid >= 0 {
                continue;
            }
            if !clamp {
                is_const = false;
                continue;
            }
            // CCW, from the reused `aeid` (see above).
            aeid = (aeid + nedges - 1) % nedges;
            afid = f.adjfaces[aeid];
            aeid = f.adjedge(aeid);
            count = 0;
            while afid != me && afid >= 0 && {
                count += 1;
                count < MAX_VALENCE_WALK
            } {
                if !same(afid) {
                    is_const = false;
                    break;
                }
                let af = &infos[afid as usize];
                aeid = (aeid + nedges - 1) % nedges;
                afid = af.adjfaces[aeid];
                aeid = af.adjedge(aeid);
                let is_sub = af.is_subface();
                if is_sub && !prev_sub {
                    // The reference reads these from the face just left, not the one entered.
                    aeid = (aeid + 3) % 4;
                    afid = af.adjfaces[aeid];
                    aeid = (af.adjedge(aeid) + 3) % 4;
                }
                prev_sub = is_sub;
            }
        }
        if is_const {
            flagged.push(fid);
        }
    }
    for fid in flagged {
        infos[fid].flags |= face_flags::NB_CONSTANT;
    }
}

// ---------------------------------------------------------------------------------------------
// Meta data (§16)

fn meta_record_prefix(rec: &mut Vec<u8>, key: &str, value: &MetaValue, datasize: u32) {
    rec.push((key.len() + 1) as u8);
    rec.extend_from_slice(key.as_bytes());
    rec.push(0);
    rec.push(value.data_type() as u8);
    rec.extend_from_slice(&datasize.to_le_bytes());
}

/// Small items (≤ 1024 bytes) in one zlib stream; empty (size 0) when there are none.
fn encode_small_meta(path: &Path, meta: &[(&str, MetaValue)]) -> Result<(Vec<u8>, u32)> {
    let mut raw = Vec::new();
    for (key, value) in meta {
        let data = value.to_bytes();
        if data.len() > META_DATA_THRESHOLD {
            continue;
        }
        meta_record_prefix(&mut raw, key, value, data.len() as u32);
        raw.extend_from_slice(&data);
    }
    if raw.is_empty() {
        return Ok((Vec::new(), 0));
    }
    let memsize = to_u32(path, raw.len(), "meta data block")?;
    Ok((zip(path, &raw)?, memsize))
}

struct LargeMeta {
    header_zip: Vec<u8>,
    header_memsize: u32,
    data: Vec<u8>,
}

/// Large items: a zlib header of records, then one zlib stream per item in header order.
fn encode_large_meta(path: &Path, meta: &[(&str, MetaValue)]) -> Result<LargeMeta> {
    let mut header = Vec::new();
    let mut data = Vec::new();
    for (key, value) in meta {
        let bytes = value.to_bytes();
        if bytes.len() <= META_DATA_THRESHOLD {
            continue;
        }
        let z = zip(path, &bytes)?;
        meta_record_prefix(&mut header, key, value, bytes.len() as u32);
        header.extend_from_slice(&to_u32(path, z.len(), "large meta data item")?.to_le_bytes());
        data.extend_from_slice(&z);
    }
    if header.is_empty() {
        return Ok(LargeMeta {
            header_zip: Vec::new(),
            header_memsize: 0,
            data,
        });
    }
    Ok(LargeMeta {
        header_memsize: to_u32(path, header.len(), "large meta data header")?,
        header_zip: zip(path, &header)?,
        data,
    })
}
