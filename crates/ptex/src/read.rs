//! Stage: reading `.ptx` files natively (ptex-format.md §2–§16), returning exactly what the
//! reference `PtexTexture` returns: header, face info, constant values, meta data, full-res
//! face data and every resolution of `getData(face, res)` (stored mip levels and
//! reader-computed reductions, §9.3), optionally premultiplied by alpha (§13), with edit
//! blocks applied (§14).
//!
//! Nothing in the file is trusted (§19): every field is range-checked before it sizes an
//! allocation, every block must lie inside the file, and every zlib stream must inflate to
//! exactly the size the format implies. Opening reads only the headers, face info, constant
//! data, level info, edit records and meta data; face data is decoded on demand through
//! `&self` (positioned reads or an in-memory buffer), so any number of rayon threads can read
//! faces of one `PtexReader` at once.

use std::borrow::Cow;
use std::cell::RefCell;
use std::collections::HashMap;
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use flate2::{Decompress, FlushDecompress, Status};
use rayon::prelude::*;

use super::error::{PtexError, Result};
use super::format::{
    BorderMode, DataType, EdgeFilterMode, Encoding, ExtHeader, FaceDataHeader, FaceInfo, Header,
    LevelInfo, MeshType, MetaDataType, MetaEntry, MetaValue, Res, EDIT_FACE_DATA, EDIT_META_DATA,
    EXT_HEADER_SIZE, FACE_INFO_SIZE, HEADER_SIZE, LEVEL_INFO_SIZE, MAGIC,
};
use super::utils::{self, PixelFormat};

/// How a texture is opened.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Multiply level-0 data and constant values by alpha at load (what renderers use);
    /// stored reductions are premultiplied either way (§9.1).
    pub premultiply: bool,
}

/// Texture-wide properties as the reference API reports them (after edits).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TextureInfo {
    pub mesh_type: MeshType,
    pub data_type: DataType,
    pub alpha_channel: Option<usize>,
    pub nchannels: usize,
    pub nfaces: usize,
    pub u_border_mode: BorderMode,
    pub v_border_mode: BorderMode,
    pub edge_filter_mode: EdgeFilterMode,
    /// Any edit record (face or meta data) was found.
    pub has_edits: bool,
    /// More than one resolution level is stored.
    pub has_mipmaps: bool,
}

/// Face data at one resolution, kept compact: a constant face or tile is one pixel until the
/// caller expands it, and tiled data keeps its tiles (the filter needs them individually).
#[derive(Debug, Clone, PartialEq)]
pub enum FaceData {
    /// Every texel of the `res` image is `pixel` (interleaved, native type).
    Constant { res: Res, pixel: Vec<u8> },
    /// `res.size()` interleaved texels, v-major.
    Packed { res: Res, data: Vec<u8> },
    /// Tiles of `tile_res` in v-major tile order; each is `Constant` or `Packed`.
    Tiled {
        res: Res,
        tile_res: Res,
        tiles: Vec<FaceData>,
    },
}

impl FaceData {
    pub fn res(&self) -> Res {
        match self {
            Self::Constant { res, .. } | Self::Packed { res, .. } | Self::Tiled { res, .. } => *res,
        }
    }

    pub fn is_constant(&self) -> bool {
        matches!(self, Self::Constant { .. })
    }

    /// Tiles per row and per column (1×1 for untiled data).
    pub fn tile_counts(&self) -> (usize, usize) {
        match self {
            Self::Tiled { res, tile_res, .. } => tiles_along(*res, *tile_res),
            _ => (1, 1),
        }
    }

    /// Bytes `to_vec` would allocate: check before expanding data from an untrusted file.
    pub fn expanded_len(&self, pixel_size: usize) -> usize {
        self.res().size() * pixel_size
    }

    /// Texel (u, v) without expanding anything; `None` outside the image.
    pub fn texel(&self, u: usize, v: usize, pixel_size: usize) -> Option<&[u8]> {
        let res = self.res();
        if u >= res.u() || v >= res.v() {
            return None;
        }
        match self {
            Self::Constant { pixel, .. } => Some(pixel),
            Self::Packed { data, .. } => {
                let o = (v * res.u() + u) * pixel_size;
                data.get(o..o + pixel_size)
            }
            Self::Tiled {
                tile_res, tiles, ..
            } => {
                let (tw, th) = (tile_res.u(), tile_res.v());
                let (ntu, _) = tiles_along(res, *tile_res);
                tiles
                    .get((v / th) * ntu + u / tw)?
                    .texel(u % tw, v % th, pixel_size)
            }
        }
    }

    /// The expanded image: interleaved texels, v-major.
    pub fn to_vec(&self, pixel_size: usize) -> Vec<u8> {
        match self {
            Self::Constant { res, pixel } => pixel.repeat(res.size()),
            Self::Packed { data, .. } => data.clone(),
            Self::Tiled {
                res,
                tile_res,
                tiles,
            } => {
                let (ntu, ntv) = tiles_along(*res, *tile_res);
                assemble(tiles.iter(), ntu, ntv, *tile_res, pixel_size)
            }
        }
    }

    /// As `to_vec`, without copying packed data.
    pub fn into_vec(self, pixel_size: usize) -> Vec<u8> {
        match self {
            Self::Packed { data, .. } => data,
            other => other.to_vec(pixel_size),
        }
    }

    /// How this data is stored, in the terms of the dump schema.
    pub fn storage(&self) -> FaceStorage {
        match self {
            Self::Constant { .. } => FaceStorage::constant(),
            Self::Packed { .. } => FaceStorage::packed(),
            Self::Tiled {
                tile_res, tiles, ..
            } => FaceStorage {
                kind: StorageKind::Tiled,
                tile_res: Some(*tile_res),
                ntiles: tiles.len(),
                constant_tiles: (0..tiles.len())
                    .filter(|&i| tiles[i].is_constant())
                    .collect(),
            },
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageKind {
    Constant,
    Packed,
    Tiled,
}

impl StorageKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::Constant => "constant",
            Self::Packed => "packed",
            Self::Tiled => "tiled",
        }
    }
}

/// The storage of a face's full-res data (the dump's storage/tileres/ntiles/constant_tiles).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FaceStorage {
    pub kind: StorageKind,
    pub tile_res: Option<Res>,
    pub ntiles: usize,
    pub constant_tiles: Vec<usize>,
}

impl FaceStorage {
    fn constant() -> Self {
        Self {
            kind: StorageKind::Constant,
            tile_res: None,
            ntiles: 0,
            constant_tiles: Vec::new(),
        }
    }
    fn packed() -> Self {
        Self {
            kind: StorageKind::Packed,
            ..Self::constant()
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Internal errors: a reason without the path; the public methods add path and face.

enum Fail {
    Io(io::Error),
    Format(String),
    Usage(String),
}

impl From<String> for Fail {
    fn from(s: String) -> Self {
        Fail::Format(s)
    }
}

type R<T> = std::result::Result<T, Fail>;

// ---------------------------------------------------------------------------------------------
// Byte sources

enum Source {
    File { file: File, len: u64 },
    Mem(Vec<u8>),
}

impl Source {
    fn len(&self) -> u64 {
        match self {
            Source::File { len, .. } => *len,
            Source::Mem(v) => v.len() as u64,
        }
    }

    /// `len` bytes at `pos`; the range is checked against the file size before anything is
    /// allocated.
    fn read(&self, pos: u64, len: u64, what: &str) -> R<Cow<'_, [u8]>> {
        let end = self.end_of(pos, len, what)?;
        match self {
            Source::Mem(v) => v
                .get(pos as usize..end as usize)
                .map(Cow::Borrowed)
                .ok_or_else(|| Fail::Format(format!("{what}: bad range"))),
            Source::File { file, .. } => {
                let mut buf = vec![0u8; len as usize];
                read_exact_at(file, &mut buf, pos).map_err(Fail::Io)?;
                Ok(Cow::Owned(buf))
            }
        }
    }

    /// As [`read`](Self::read), a file's bytes read into `buf` (grown to `len` where it is
    /// shorter; its bytes beyond `len` are left as they are) rather than a new buffer.
    fn read_with<'a>(
        &'a self,
        pos: u64,
        len: u64,
        what: &str,
        buf: &'a mut Vec<u8>,
    ) -> R<Cow<'a, [u8]>> {
        match self {
            Source::Mem(_) => self.read(pos, len, what),
            Source::File { file, .. } => {
                self.end_of(pos, len, what)?;
                let len = len as usize;
                if buf.len() < len {
                    buf.resize(len, 0);
                }
                read_exact_at(file, &mut buf[..len], pos).map_err(Fail::Io)?;
                Ok(Cow::Borrowed(&buf[..len]))
            }
        }
    }

    /// The end of `len` bytes at `pos`, where they lie within the file.
    fn end_of(&self, pos: u64, len: u64, what: &str) -> R<u64> {
        let flen = self.len();
        pos.checked_add(len).filter(|&e| e <= flen).ok_or_else(|| {
            Fail::Format(format!(
                "{what} ({len} bytes at offset {pos}) extends past the end of the file ({flen} bytes)"
            ))
        })
    }
}

/// The longest run of blocks [`PtexReader::face_data_many`] reads at once, and the widest gap
/// between two blocks of one run (read and not used).
const RUN_BYTES: u64 = 1 << 20;
const RUN_GAP: u64 = 4 << 10;

/// Scratch buffers larger than this are not kept between blocks: one huge face must not hold
/// its size on every thread for the rest of a run.
const KEPT_SCRATCH: usize = 1 << 20;

thread_local! {
    // A face's compressed block and its planar inflation live only while it is decoded: reused
    // per thread, they cost no allocation, no zeroing and no page faults per face (with the
    // small faces of a large asset, the allocator's work was 3% of a conversion).
    static BLOCK: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
    static PLANAR: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
}

/// `f` on the thread's `key` buffer (a fresh one where it is in use already).
fn with_scratch<T>(
    key: &'static std::thread::LocalKey<RefCell<Vec<u8>>>,
    f: impl FnOnce(&mut Vec<u8>) -> T,
) -> T {
    key.with(|cell| match cell.try_borrow_mut() {
        Ok(mut b) => {
            let r = f(&mut b);
            if b.capacity() > KEPT_SCRATCH {
                *b = Vec::new();
            }
            r
        }
        Err(_) => f(&mut Vec::new()),
    })
}

#[cfg(unix)]
fn read_exact_at(f: &File, buf: &mut [u8], pos: u64) -> io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(f, buf, pos)
}

#[cfg(windows)]
fn read_exact_at(f: &File, mut buf: &mut [u8], mut pos: u64) -> io::Result<()> {
    use std::os::windows::fs::FileExt;
    while !buf.is_empty() {
        match f.seek_read(buf, pos) {
            Ok(0) => return Err(io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => {
                buf = &mut buf[n..];
                pos += n as u64;
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// zlib

/// A deflate stream expands at most ~1032×; claims beyond this are rejected before allocating.
fn max_inflated(zipsize: u64) -> u64 {
    zipsize.saturating_mul(1100).saturating_add(64)
}

thread_local! {
    // Reused per thread: a fresh inflate state costs tens of KB of zeroing per block.
    static INFLATER: RefCell<Decompress> = RefCell::new(Decompress::new(true));
}

/// Inflates one complete zlib stream to exactly `expected` bytes. The output buffer grows
/// with what the stream actually produces, so a lying size field cannot make it allocate
/// more than about twice the real output.
#[doc(hidden)] // pub for the tests (tests/it/read_internals.rs), not an API
pub fn inflate_exact(
    src: &[u8],
    expected: usize,
    what: &str,
) -> std::result::Result<Vec<u8>, String> {
    inflatable(src, expected, what)?;
    let mut out = Vec::with_capacity((expected + 1).min(src.len().saturating_mul(16) + 4096));
    inflate_into(src, expected, what, &mut out)?;
    Ok(out)
}

/// Refuses a size that `src` cannot inflate to, before anything is allocated for it.
fn inflatable(src: &[u8], expected: usize, what: &str) -> std::result::Result<(), String> {
    if expected as u64 > max_inflated(src.len() as u64) {
        return Err(format!(
            "{what}: {} compressed bytes cannot inflate to the {expected} bytes the format implies",
            src.len()
        ));
    }
    Ok(())
}

/// [`inflate_exact`] into `out` (cleared first; its capacity is kept, grown as needed), for a
/// size [`inflatable`] has accepted.
fn inflate_into(
    src: &[u8],
    expected: usize,
    what: &str,
    out: &mut Vec<u8>,
) -> std::result::Result<(), String> {
    out.clear();
    let mut run = |d: &mut Decompress| inflate_with(d, src, expected, what, &mut *out);
    INFLATER.with(|cell| match cell.try_borrow_mut() {
        Ok(mut d) => run(&mut d),
        Err(_) => run(&mut Decompress::new(true)),
    })
}

fn inflate_with(
    d: &mut Decompress,
    src: &[u8],
    expected: usize,
    what: &str,
    out: &mut Vec<u8>,
) -> std::result::Result<(), String> {
    d.reset(true);
    // One spare byte detects a stream longer than expected.
    let limit = expected + 1;
    loop {
        let in_before = d.total_in();
        let out_before = out.len();
        let input = src.get(in_before as usize..).unwrap_or(&[]);
        let status = d
            // Not `Finish`: miniz_oxide treats a first `Finish` call as one-shot and fails
            // for good when the output buffer is still growing.
            .decompress_vec(input, out, FlushDecompress::None)
            .map_err(|e| format!("{what}: corrupt zlib stream ({e})"))?;
        if out.len() > expected {
            return Err(format!(
                "{what}: zlib stream inflates to more than the {expected} bytes expected"
            ));
        }
        if status == Status::StreamEnd {
            break;
        }
        if out.len() == out.capacity() {
            let grow = out.capacity().max(4096).min(limit - out.len());
            out.reserve_exact(grow);
        } else if d.total_in() == in_before && out.len() == out_before {
            return Err(format!(
                "{what}: zlib stream is truncated ({} compressed bytes)",
                src.len()
            ));
        }
    }
    if out.len() != expected {
        return Err(format!(
            "{what}: zlib stream inflates to {} bytes, expected {expected}",
            out.len()
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Little-endian field access that cannot panic

fn le_u32(b: &[u8], o: usize) -> Option<u32> {
    let s = b.get(o..o.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

// ---------------------------------------------------------------------------------------------
// The reader

struct LevelSlot {
    pos: u64,
    info: LevelInfo,
    /// The level's face data headers and block offsets, read on first use.
    blocks: OnceLock<std::result::Result<LevelBlocks, String>>,
}

struct LevelBlocks {
    fdh: Vec<FaceDataHeader>,
    offsets: Vec<u64>,
}

/// Where an edited face's new level-0 block lives.
#[derive(Clone, Copy)]
struct FaceEdit {
    pos: u64,
    fdh: FaceDataHeader,
}

/// A native Ptex reader; `Send + Sync`, all reads through `&self`.
pub struct PtexReader {
    path: PathBuf,
    src: Source,
    opts: ReadOptions,
    header: Header,
    ext: ExtHeader,
    info: TextureInfo,
    pf: PixelFormat,
    face_infos: Vec<FaceInfo>,
    /// Face id → index in the reduction order (from the face info before edits, §9.1).
    rfaceids: Vec<u32>,
    const_data: Vec<u8>,
    level_infos: Vec<LevelInfo>,
    levels: Vec<LevelSlot>,
    face_edits: HashMap<usize, FaceEdit>,
    meta: Vec<MetaEntry>,
    meta_raw: Vec<Vec<u8>>,
    meta_keys: Vec<Vec<u8>>,
}

/// Largest full-res face in bytes; bigger faces are refused at open (the reference's `int`
/// sizes would overflow there too).
const MAX_FACE_BYTES: u64 = i32::MAX as u64;

impl PtexReader {
    /// Opens a file (not premultiplied).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Self::open_with(path, ReadOptions::default())
    }

    pub fn open_with(path: impl AsRef<Path>, opts: ReadOptions) -> Result<Self> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|e| PtexError::io(path, e))?;
        let len = file.metadata().map_err(|e| PtexError::io(path, e))?.len();
        Self::from_source(path.to_path_buf(), Source::File { file, len }, opts)
    }

    /// Reads a texture held in memory; `name` is used in error messages.
    pub fn from_bytes(name: impl Into<PathBuf>, bytes: Vec<u8>, opts: ReadOptions) -> Result<Self> {
        Self::from_source(name.into(), Source::Mem(bytes), opts)
    }

    fn from_source(path: PathBuf, src: Source, opts: ReadOptions) -> Result<Self> {
        match Self::load(&path, src, opts) {
            Ok(r) => Ok(r),
            Err((face, f)) => {
                let e = match f {
                    Fail::Io(e) => PtexError::io(&path, e),
                    Fail::Format(m) => PtexError::format(&path, m),
                    Fail::Usage(m) => PtexError::usage(&path, m),
                };
                Err(match face {
                    Some(fc) => e.at_face(fc),
                    None => e,
                })
            }
        }
    }

    fn load(
        path: &Path,
        src: Source,
        opts: ReadOptions,
    ) -> std::result::Result<Self, (Option<usize>, Fail)> {
        let g = |f: Fail| (None, f);
        let flen = src.len();
        if flen < HEADER_SIZE as u64 {
            return Err(g(Fail::Format(format!(
                "file is too small to contain a Ptex header ({flen} of {HEADER_SIZE} bytes)"
            ))));
        }
        let hb = src.read(0, HEADER_SIZE as u64, "header").map_err(g)?;
        let mut hbuf = [0u8; HEADER_SIZE];
        hbuf.copy_from_slice(&hb);
        drop(hb);
        let header = Header::decode(&hbuf);
        let (data_type, mesh_type) = check_header(&header, flen).map_err(g)?;
        let nchannels = header.nchannels as usize;
        let alpha = usize::try_from(header.alphachan).ok();
        let pf = PixelFormat {
            data_type,
            nchannels,
            alpha,
        };
        let ps = pf.pixel_size();
        let nfaces = header.nfaces as usize;

        // Extended header: only what is there, zero-filled (§2).
        let ext_len = (header.extheadersize as u64).min(EXT_HEADER_SIZE as u64);
        let eb = src
            .read(HEADER_SIZE as u64, ext_len, "extended header")
            .map_err(g)?;
        let mut ebuf = [0u8; EXT_HEADER_SIZE];
        ebuf[..eb.len()].copy_from_slice(&eb);
        drop(eb);
        let ext = ExtHeader::decode(&ebuf);
        let u_border_mode = BorderMode::from_u16(ext.ubordermode)
            .ok_or_else(|| g(format!("unknown u border mode {}", ext.ubordermode).into()))?;
        let v_border_mode = BorderMode::from_u16(ext.vbordermode)
            .ok_or_else(|| g(format!("unknown v border mode {}", ext.vbordermode).into()))?;
        let edge_filter_mode = EdgeFilterMode::from_u16(ext.edgefiltermode)
            .ok_or_else(|| g(format!("unknown edge filter mode {}", ext.edgefiltermode).into()))?;
        if ext.lmdheadermemsize as u64 > max_inflated(ext.lmdheaderzipsize as u64) {
            return Err(g(format!(
                "large meta data header claims {} bytes from {} compressed bytes",
                ext.lmdheadermemsize, ext.lmdheaderzipsize
            )
            .into()));
        }

        // Section positions (§2), overflow-checked.
        let add = |a: u64, b: u64| {
            a.checked_add(b)
                .ok_or_else(|| g(Fail::Format("header block sizes overflow".into())))
        };
        let faceinfo_pos = add(HEADER_SIZE as u64, header.extheadersize as u64)?;
        let constdata_pos = add(faceinfo_pos, header.faceinfosize as u64)?;
        let levelinfo_pos = add(constdata_pos, header.constdatasize as u64)?;
        let leveldata_pos = add(levelinfo_pos, header.levelinfosize as u64)?;
        let metadata_pos = add(leveldata_pos, header.leveldatasize)?;
        let barrier_pos = add(metadata_pos, header.metadatazipsize as u64)?;
        let lmdheader_pos = add(barrier_pos, 8)?;
        let lmddata_pos = add(lmdheader_pos, ext.lmdheaderzipsize as u64)?;
        let lmd_end = add(lmddata_pos, ext.lmddatasize)?;
        let editdata_pos = ext.editdatapos.max(lmd_end);
        if barrier_pos > flen {
            return Err(g(Fail::Format(format!(
                "header block sizes exceed the file size (sections end at byte {barrier_pos}, file has {flen} bytes)"
            ))));
        }

        // Face info.
        let fib = src
            .read(faceinfo_pos, header.faceinfosize as u64, "face info block")
            .map_err(g)?;
        let raw = inflate_exact(&fib, nfaces * FACE_INFO_SIZE, "face info block")
            .map_err(|e| g(e.into()))?;
        drop(fib);
        let mut face_infos = Vec::with_capacity(nfaces);
        for (i, rec) in raw.chunks_exact(FACE_INFO_SIZE).enumerate() {
            let mut b = [0u8; FACE_INFO_SIZE];
            b.copy_from_slice(rec);
            let fi = FaceInfo::decode(&b);
            check_face_info(&fi, nfaces, mesh_type, ps).map_err(|e| (Some(i), e.into()))?;
            face_infos.push(fi);
        }
        drop(raw);
        let rfaceids = reduction_ids(&face_infos);

        // Constant data.
        let cdb = src
            .read(
                constdata_pos,
                header.constdatasize as u64,
                "constant data block",
            )
            .map_err(g)?;
        let mut const_data =
            inflate_exact(&cdb, nfaces * ps, "constant data block").map_err(|e| g(e.into()))?;
        drop(cdb);

        // Level info.
        let lib = src
            .read(
                levelinfo_pos,
                header.levelinfosize as u64,
                "level info block",
            )
            .map_err(g)?;
        let level_infos: Vec<LevelInfo> = lib
            .chunks_exact(LEVEL_INFO_SIZE)
            .map(|c| {
                let mut b = [0u8; LEVEL_INFO_SIZE];
                b.copy_from_slice(c);
                LevelInfo::decode(&b)
            })
            .collect();
        drop(lib);
        let mut levels = Vec::with_capacity(level_infos.len());
        let mut pos = leveldata_pos;
        for (l, li) in level_infos.iter().enumerate() {
            if l == 0 && li.nfaces as usize != nfaces {
                return Err(g(format!(
                    "level 0 holds {} faces, the file has {nfaces}",
                    li.nfaces
                )
                .into()));
            }
            if li.nfaces as usize > nfaces {
                return Err(g(format!(
                    "level {l} claims {} faces, the file has {nfaces}",
                    li.nfaces
                )
                .into()));
            }
            if li.levelheadersize as u64 > li.leveldatasize {
                return Err(g(format!(
                    "level {l}: header size {} exceeds the level size {}",
                    li.levelheadersize, li.leveldatasize
                )
                .into()));
            }
            levels.push(LevelSlot {
                pos,
                info: *li,
                blocks: OnceLock::new(),
            });
            pos = add(pos, li.leveldatasize)?;
        }
        if pos != metadata_pos {
            return Err(g(format!(
                "level sizes add up to {} bytes, the header says {}",
                pos - leveldata_pos,
                header.leveldatasize
            )
            .into()));
        }

        let mut reader = PtexReader {
            path: path.to_path_buf(),
            src,
            opts,
            header,
            ext,
            info: TextureInfo {
                mesh_type,
                data_type,
                alpha_channel: alpha,
                nchannels,
                nfaces,
                u_border_mode,
                v_border_mode,
                edge_filter_mode,
                has_edits: false,
                has_mipmaps: header.nlevels > 1,
            },
            pf,
            face_infos,
            rfaceids,
            const_data: Vec::new(),
            level_infos,
            levels,
            face_edits: HashMap::new(),
            meta: Vec::new(),
            meta_raw: Vec::new(),
            meta_keys: Vec::new(),
        };

        // Edit records (§14): face edits replace face info, constant value and level-0 block.
        let mut meta_edits = Vec::new();
        let end = if ext.editdatapos > 0 {
            add(editdata_pos, ext.editdatasize)?
        } else {
            flen
        };
        if end > flen && ext.editdatasize > 0 {
            return Err(g(format!(
                "edit data ({} bytes at offset {editdata_pos}) extends past the end of the file ({flen} bytes)",
                ext.editdatasize
            )
            .into()));
        }
        let mut pos = editdata_pos;
        while pos.saturating_add(5) <= end {
            let pre = reader.src.read(pos, 5, "edit record").map_err(g)?;
            let edittype = pre[0];
            let editsize = le_u32(&pre, 1).unwrap_or(0) as u64;
            drop(pre);
            if editsize == 0 {
                break;
            }
            let body_pos = pos + 5;
            if body_pos.saturating_add(editsize) > end {
                return Err(g(format!(
                    "edit record at offset {pos} ({editsize} bytes) extends past the end of the edit data"
                )
                .into()));
            }
            reader.info.has_edits = true;
            match edittype {
                EDIT_FACE_DATA => {
                    let fixed = 28 + ps as u64;
                    if editsize < fixed {
                        return Err(g(format!(
                            "face edit at offset {pos} is {editsize} bytes, need at least {fixed}"
                        )
                        .into()));
                    }
                    let body = reader.src.read(body_pos, fixed, "face edit").map_err(g)?;
                    let faceid = le_u32(&body, 0).unwrap_or(u32::MAX) as usize;
                    let mut fib = [0u8; FACE_INFO_SIZE];
                    fib.copy_from_slice(&body[4..24]);
                    let mut fi = FaceInfo::decode(&fib);
                    let fdh = FaceDataHeader(le_u32(&body, 24).unwrap_or(0));
                    // Faces out of range are ignored, as the reference does.
                    if faceid < nfaces {
                        check_face_info(&fi, nfaces, mesh_type, ps)
                            .map_err(|e| (Some(faceid), format!("edit: {e}").into()))?;
                        fi.flags |= super::format::face_flags::HAS_EDITS;
                        reader.face_infos[faceid] = fi;
                        if let Some(dst) = const_data.get_mut(faceid * ps..(faceid + 1) * ps) {
                            dst.copy_from_slice(&body[28..28 + ps]);
                        }
                        if !fi.is_constant() {
                            if fdh.blocksize() as u64 > editsize - fixed {
                                return Err((
                                    Some(faceid),
                                    format!(
                                        "edit at offset {pos}: block of {} bytes exceeds the edit record",
                                        fdh.blocksize()
                                    )
                                    .into(),
                                ));
                            }
                            reader.face_edits.insert(
                                faceid,
                                FaceEdit {
                                    pos: body_pos + fixed,
                                    fdh,
                                },
                            );
                        }
                    }
                }
                EDIT_META_DATA => {
                    if editsize < 8 {
                        return Err(g(format!(
                            "meta data edit at offset {pos} is {editsize} bytes, need at least 8"
                        )
                        .into()));
                    }
                    let body = reader.src.read(body_pos, 8, "meta data edit").map_err(g)?;
                    let zipsize = le_u32(&body, 0).unwrap_or(0) as u64;
                    let memsize = le_u32(&body, 4).unwrap_or(0) as u64;
                    if zipsize > editsize - 8 {
                        return Err(g(format!(
                            "meta data edit at offset {pos}: {zipsize} compressed bytes exceed the edit record"
                        )
                        .into()));
                    }
                    meta_edits.push((body_pos + 8, zipsize, memsize));
                }
                _ => {} // unknown edit types are skipped, as the reference does
            }
            pos = body_pos + editsize;
        }

        if reader.opts.premultiply && alpha.is_some() {
            utils::mult_alpha(&mut const_data, pf);
        }
        reader.const_data = const_data;

        // Meta data (§16): small, large, then edits, merged by key in place.
        if header.metadatamemsize > 0 {
            reader
                .read_meta_block(
                    metadata_pos,
                    header.metadatazipsize as u64,
                    header.metadatamemsize as u64,
                    "meta data block",
                )
                .map_err(g)?;
        }
        if ext.lmdheadermemsize > 0 {
            reader
                .read_large_meta(
                    lmdheader_pos,
                    ext.lmdheaderzipsize as u64,
                    ext.lmdheadermemsize as u64,
                    lmddata_pos,
                    ext.lmddatasize,
                )
                .map_err(g)?;
        }
        for (p, z, m) in meta_edits {
            if m > 0 {
                reader
                    .read_meta_block(p, z, m, "meta data edit")
                    .map_err(g)?;
            }
        }
        Ok(reader)
    }

    fn read_meta_block(&mut self, pos: u64, zipsize: u64, memsize: u64, what: &str) -> R<()> {
        if memsize > max_inflated(zipsize) {
            return Err(Fail::Format(format!(
                "{what} claims {memsize} bytes from {zipsize} compressed bytes"
            )));
        }
        let zb = self.src.read(pos, zipsize, what)?;
        let buf = inflate_exact(&zb, memsize as usize, what)?;
        drop(zb);
        let mut p = 0usize;
        while p < buf.len() {
            let (key, t, dsize, next) = parse_meta_record(&buf, p, 0, what)?;
            let data = buf
                .get(next..next + dsize)
                .ok_or_else(|| {
                    Fail::Format(format!(
                        "{what}: entry '{}' value runs past the end of the block",
                        String::from_utf8_lossy(key)
                    ))
                })?
                .to_vec();
            let key = key.to_vec();
            self.add_meta(&key, t, data);
            p = next + dsize;
        }
        Ok(())
    }

    fn read_large_meta(
        &mut self,
        pos: u64,
        zipsize: u64,
        memsize: u64,
        data_pos: u64,
        data_size: u64,
    ) -> R<()> {
        let what = "large meta data header";
        let zb = self.src.read(pos, zipsize, what)?;
        let buf = inflate_exact(&zb, memsize as usize, what)?;
        drop(zb);
        let mut p = 0usize;
        let mut dpos = data_pos;
        let data_end = data_pos.saturating_add(data_size);
        while p < buf.len() {
            let (key, t, dsize, next) = parse_meta_record(&buf, p, 4, what)?;
            let zsize = le_u32(&buf, next).unwrap_or(0) as u64;
            let keys = String::from_utf8_lossy(key).into_owned();
            if dpos.saturating_add(zsize) > data_end {
                return Err(Fail::Format(format!(
                    "large meta data entry '{keys}' extends past the large meta data section"
                )));
            }
            let zd = self
                .src
                .read(dpos, zsize, &format!("large meta data entry '{keys}'"))?;
            let data = inflate_exact(&zd, dsize, &format!("large meta data entry '{keys}'"))?;
            drop(zd);
            let key = key.to_vec();
            self.add_meta(&key, t, data);
            dpos += zsize;
            p = next + 4;
        }
        Ok(())
    }

    /// Adds an entry, replacing an existing one with the same key in place (§14).
    fn add_meta(&mut self, raw_key: &[u8], t: MetaDataType, data: Vec<u8>) {
        let shown = raw_key.split(|&c| c == 0).next().unwrap_or(&[]);
        let entry = MetaEntry {
            key: String::from_utf8_lossy(shown).into_owned(),
            value: MetaValue::from_bytes(t, &data),
        };
        // Keys compare on all their bytes, like the reference's std::string map.
        match self.meta_keys.iter().position(|k| k.as_slice() == raw_key) {
            Some(i) => {
                self.meta[i] = entry;
                self.meta_raw[i] = data;
            }
            None => {
                self.meta.push(entry);
                self.meta_raw.push(data);
                self.meta_keys.push(raw_key.to_vec());
            }
        }
    }
}

// Public accessors and face reading.
impl PtexReader {
    pub fn path(&self) -> &Path {
        &self.path
    }
    pub fn options(&self) -> ReadOptions {
        self.opts
    }
    /// Raw on-disk header.
    pub fn header(&self) -> &Header {
        &self.header
    }
    /// Raw extended header (zero-filled where the file's is shorter).
    pub fn ext_header(&self) -> &ExtHeader {
        &self.ext
    }
    pub fn level_infos(&self) -> &[LevelInfo] {
        &self.level_infos
    }
    pub fn info(&self) -> TextureInfo {
        self.info
    }
    pub fn pixel_format(&self) -> PixelFormat {
        self.pf
    }
    pub fn pixel_size(&self) -> usize {
        self.pf.pixel_size()
    }
    pub fn nfaces(&self) -> usize {
        self.face_infos.len()
    }
    /// Face info after edits (edited faces carry the `hasedits` flag).
    pub fn face_infos(&self) -> &[FaceInfo] {
        &self.face_infos
    }
    pub fn face_info(&self, face: usize) -> Option<&FaceInfo> {
        self.face_infos.get(face)
    }
    /// The constant-data value of a face (its average for non-constant faces), premultiplied
    /// when the texture was opened so; empty for a face id out of range.
    pub fn constant_value(&self, face: usize) -> &[u8] {
        let ps = self.pf.pixel_size();
        self.const_data
            .get(face * ps..(face + 1) * ps)
            .unwrap_or(&[])
    }
    /// Meta data in file order, after large meta data and meta edits.
    pub fn meta(&self) -> &[MetaEntry] {
        &self.meta
    }
    pub fn meta_value(&self, key: &str) -> Option<&MetaValue> {
        self.meta.iter().find(|e| e.key == key).map(|e| &e.value)
    }
    /// The on-disk bytes of meta entry `index` (strings include their NUL).
    pub fn meta_raw(&self, index: usize) -> Option<&[u8]> {
        self.meta_raw.get(index).map(|v| v.as_slice())
    }

    fn err(&self, face: Option<usize>, f: Fail) -> PtexError {
        let e = match f {
            Fail::Io(e) => PtexError::io(&self.path, e),
            Fail::Format(m) => PtexError::format(&self.path, m),
            Fail::Usage(m) => PtexError::usage(&self.path, m),
        };
        match face {
            Some(fc) => e.at_face(fc),
            None => e,
        }
    }

    fn check_face(&self, face: usize) -> Result<&FaceInfo> {
        self.face_infos.get(face).ok_or_else(|| {
            self.err(
                None,
                Fail::Usage(format!(
                    "face {face} out of range (the texture has {} faces)",
                    self.face_infos.len()
                )),
            )
        })
    }

    /// Full-resolution data of a face, expanded: interleaved native little-endian texels,
    /// v-major (the reference's `getData(face, buf, 0)`).
    pub fn face_data(&self, face: usize) -> Result<Vec<u8>> {
        let res = self.check_face(face)?.res;
        Ok(self.face_data_at(face, res)?.into_vec(self.pf.pixel_size()))
    }

    /// `getData(face, res)`: the constant value for constant faces and `Res(0,0)`, level 0 at
    /// the face's res, a stored reduction where one exists, else a reader-computed one (§9.3).
    pub fn face_data_at(&self, face: usize, res: Res) -> Result<FaceData> {
        self.check_face(face)?;
        self.data_at(face, res).map_err(|e| self.err(Some(face), e))
    }

    /// [`face_data_at`](Self::face_data_at) of each `(face, res)`, in order. Requests for
    /// stored blocks (level 0 at the face's res, or a stored square reduction) are read
    /// together where their blocks lie close in the file: one read for each run of them (at
    /// most [`RUN_BYTES`] long, gaps under [`RUN_GAP`]) instead of one per block. The rest are
    /// read one by one. The data are those `face_data_at` gives.
    pub fn face_data_many(&self, reqs: &[(usize, Res)]) -> Result<Vec<FaceData>> {
        let mut out: Vec<Option<FaceData>> = vec![None; reqs.len()];
        // (request, block position, header, level 0)
        let mut stored: Vec<(usize, u64, FaceDataHeader, bool)> = Vec::new();
        for (k, &(face, res)) in reqs.iter().enumerate() {
            let fi = *self.check_face(face)?;
            let block = self.stored_block(face, &fi, res).and_then(|b| {
                // Each block within the file, so that a run's read fails only where one of
                // its blocks would have alone, and the error names that face.
                if let Some((pos, fdh, _)) = b {
                    self.src
                        .end_of(pos, fdh.blocksize() as u64, "face data block")?;
                }
                Ok(b)
            });
            match block.map_err(|e| self.err(Some(face), e))? {
                Some((pos, fdh, level0)) => stored.push((k, pos, fdh, level0)),
                None => out[k] = Some(self.face_data_at(face, res)?),
            }
        }
        stored.sort_by_key(|b| b.1);
        let mut run = 0;
        while run < stored.len() {
            let start = stored[run].1;
            // Within the file (checked above), so these sums cannot overflow.
            let mut end = start + stored[run].2.blocksize() as u64;
            let mut next = run + 1;
            while let Some(&(_, pos, fdh, _)) = stored.get(next) {
                let e = pos + fdh.blocksize() as u64;
                if pos > end + RUN_GAP || e - start > RUN_BYTES {
                    break;
                }
                end = end.max(e);
                next += 1;
            }
            with_scratch(&BLOCK, |buf| -> Result<()> {
                let first = reqs[stored[run].0].0;
                let bytes = self
                    .src
                    .read_with(start, end - start, "face data blocks", buf)
                    .map_err(|e| self.err(Some(first), e))?;
                for &(k, pos, fdh, level0) in &stored[run..next] {
                    let (face, res) = reqs[k];
                    let o = (pos - start) as usize;
                    let block = &bytes[o..o + fdh.blocksize() as usize];
                    let premult = level0 && self.opts.premultiply && self.pf.alpha.is_some();
                    let d = decode_block(block, fdh, res, self.pf, premult, true)
                        .map_err(|m| self.err(Some(face), Fail::Format(m)))?;
                    out[k] = Some(d);
                }
                Ok(())
            })?;
            run = next;
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// Where `face`'s data at `res` is one stored block (level 0 at the face's res, or a
    /// stored square reduction): its position, header and whether it is level 0. `None`:
    /// constant, computed, or not a valid request ([`data_at`](Self::data_at) says which).
    fn stored_block(
        &self,
        face: usize,
        fi: &FaceInfo,
        res: Res,
    ) -> R<Option<(u64, FaceDataHeader, bool)>> {
        if !res.is_valid() || fi.is_constant() || (res.ulog2 == 0 && res.vlog2 == 0) {
            return Ok(None);
        }
        if res == fi.res {
            let (pos, fdh) = self.level0_block(face)?;
            return Ok(Some((pos, fdh, true)));
        }
        let redu = fi.res.ulog2 as i32 - res.ulog2 as i32;
        let redv = fi.res.vlog2 as i32 - res.vlog2 as i32;
        if redu < 0 || redu != redv || fi.has_edits() {
            return Ok(None);
        }
        let l = redu as usize;
        match (self.levels.get(l), self.rfaceids.get(face)) {
            (Some(slot), Some(&r)) if r < slot.info.nfaces => {
                let (pos, fdh) = self.level_block(l, r as usize)?;
                Ok(Some((pos, fdh, false)))
            }
            _ => Ok(None),
        }
    }

    /// The smallest reduction of `face` the file stores (a square reduction from a level
    /// block, §9.1), which [`face_data_at`](Self::face_data_at) reads without touching level
    /// 0: `None` for a constant face, one with edits (its reductions are computed), or one
    /// with no stored reduction. A box reduction of a constant face is constant, so where this
    /// one varies the face does too — the cheap half of a constant test.
    pub fn coarsest_stored_reduction(&self, face: usize) -> Option<Res> {
        let fi = self.face_infos.get(face)?;
        if fi.is_constant() || fi.has_edits() {
            return None;
        }
        let r = *self.rfaceids.get(face)?;
        (1..self.levels.len())
            .rev()
            .filter(|&l| r < self.levels[l].info.nfaces)
            .find_map(|l| {
                let l = i8::try_from(l).ok()?;
                let res = Res::new(fi.res.ulog2.checked_sub(l)?, fi.res.vlog2.checked_sub(l)?);
                (res.ulog2 >= 0 && res.vlog2 >= 0).then_some(res)
            })
    }

    /// Decodes every face at full res in parallel (rayon), in face order.
    pub fn read_all_faces(&self) -> Result<Vec<Vec<u8>>> {
        (0..self.nfaces())
            .into_par_iter()
            .map(|f| self.face_data(f))
            .collect()
    }

    /// Decodes every face at full res in parallel and hands each (compact) to `f`, without
    /// keeping them all in memory. Stops at the first error.
    pub fn par_for_each_face<F>(&self, f: F) -> Result<()>
    where
        F: Fn(usize, FaceData) + Sync + Send,
    {
        (0..self.nfaces()).into_par_iter().try_for_each(|i| {
            let res = self.check_face(i)?.res;
            f(i, self.face_data_at(i, res)?);
            Ok(())
        })
    }

    /// How the face's full-res data is stored; reads only block and tile headers.
    pub fn face_storage(&self, face: usize) -> Result<FaceStorage> {
        let fi = *self.check_face(face)?;
        self.storage_of(face, &fi)
            .map_err(|e| self.err(Some(face), e))
    }

    fn storage_of(&self, face: usize, fi: &FaceInfo) -> R<FaceStorage> {
        if fi.is_constant() || (fi.res.ulog2 == 0 && fi.res.vlog2 == 0) {
            return Ok(FaceStorage::constant());
        }
        let (pos, fdh) = self.level0_block(face)?;
        match fdh.encoding() {
            Encoding::Constant => Ok(FaceStorage::constant()),
            Encoding::Zipped | Encoding::DiffZipped => Ok(FaceStorage::packed()),
            Encoding::Tiled => {
                let bs = fdh.blocksize() as u64;
                let pre = self.src.read(pos, bs.min(6), "tiled face block")?;
                let (tres, ths) = tiled_preheader(&pre, bs as usize, fi.res)?;
                drop(pre);
                let (ntu, ntv) = tiles_along(fi.res, tres);
                let hdr = self.src.read(pos + 6, ths as u64, "tile header")?;
                let raw = inflate_exact(&hdr, ntu * ntv * 4, "tile header")?;
                let constant_tiles = raw
                    .chunks_exact(4)
                    .enumerate()
                    .filter(|(_, c)| {
                        FaceDataHeader(u32::from_le_bytes([c[0], c[1], c[2], c[3]])).encoding()
                            == Encoding::Constant
                    })
                    .map(|(i, _)| i)
                    .collect();
                Ok(FaceStorage {
                    kind: StorageKind::Tiled,
                    tile_res: Some(tres),
                    ntiles: ntu * ntv,
                    constant_tiles,
                })
            }
        }
    }

    fn data_at(&self, face: usize, res: Res) -> R<FaceData> {
        let Some(fi) = self.face_infos.get(face) else {
            return Err(Fail::Usage(format!("face {face} out of range")));
        };
        if !res.is_valid() {
            return Err(Fail::Usage(format!(
                "resolution log2 ({}, {}) out of range",
                res.ulog2, res.vlog2
            )));
        }
        if fi.is_constant() || (res.ulog2 == 0 && res.vlog2 == 0) {
            return Ok(FaceData::Constant {
                res,
                pixel: self.constant_value(face).to_vec(),
            });
        }
        if let Some((pos, fdh, level0)) = self.stored_block(face, fi, res)? {
            return self.read_block(pos, fdh, res, level0);
        }
        let redu = fi.res.ulog2 as i32 - res.ulog2 as i32;
        let redv = fi.res.vlog2 as i32 - res.vlog2 as i32;
        if redu < 0 || redv < 0 {
            return Err(Fail::Usage(format!(
                "enlargement to {res} not supported (face is {})",
                fi.res
            )));
        }
        match self.info.mesh_type {
            MeshType::Triangle => {
                if redu != redv {
                    return Err(Fail::Usage(format!(
                        "anisotropic reduction to {res} not supported on a triangle mesh"
                    )));
                }
                let src = self.data_at(face, Res::new(res.ulog2 + 1, res.vlog2 + 1))?;
                reduce_face(src, Reduction::Tri, self.pf, MeshType::Triangle)
            }
            MeshType::Quad => {
                let blendu = if redu == redv {
                    res.ulog2 & 1 != 0
                } else {
                    redu > redv
                };
                if blendu {
                    let src = self.data_at(face, Res::new(res.ulog2 + 1, res.vlog2))?;
                    reduce_face(src, Reduction::U, self.pf, MeshType::Quad)
                } else {
                    let src = self.data_at(face, Res::new(res.ulog2, res.vlog2 + 1))?;
                    reduce_face(src, Reduction::V, self.pf, MeshType::Quad)
                }
            }
        }
        .map_err(Fail::Format)
    }

    fn level(&self, l: usize) -> R<&LevelBlocks> {
        let slot = self
            .levels
            .get(l)
            .ok_or_else(|| Fail::Format(format!("level {l} missing")))?;
        slot.blocks
            .get_or_init(|| self.load_level(slot, l))
            .as_ref()
            .map_err(|e| Fail::Format(e.clone()))
    }

    fn load_level(&self, slot: &LevelSlot, l: usize) -> std::result::Result<LevelBlocks, String> {
        let what = format!("level {l} header");
        let li = slot.info;
        let n = li.nfaces as usize;
        let hdr = self
            .src
            .read(slot.pos, li.levelheadersize as u64, &what)
            .map_err(|e| match e {
                Fail::Io(e) => format!("{what}: {e}"),
                Fail::Format(m) | Fail::Usage(m) => m,
            })?;
        let raw = inflate_exact(&hdr, n * 4, &what)?;
        let mut fdh = Vec::with_capacity(n);
        let mut offsets = Vec::with_capacity(n);
        let mut pos = slot.pos + li.levelheadersize as u64;
        for c in raw.chunks_exact(4) {
            let h = FaceDataHeader(u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
            fdh.push(h);
            offsets.push(pos);
            pos += h.blocksize() as u64;
        }
        let end = slot.pos + li.leveldatasize;
        if pos != end {
            return Err(format!(
                "level {l}: block sizes add up to {} bytes, the level info says {}",
                pos - slot.pos,
                li.leveldatasize
            ));
        }
        Ok(LevelBlocks { fdh, offsets })
    }

    fn level_block(&self, l: usize, k: usize) -> R<(u64, FaceDataHeader)> {
        let lv = self.level(l)?;
        match (lv.offsets.get(k), lv.fdh.get(k)) {
            (Some(&p), Some(&h)) => Ok((p, h)),
            _ => Err(Fail::Format(format!("level {l} has no entry {k}"))),
        }
    }

    fn level0_block(&self, face: usize) -> R<(u64, FaceDataHeader)> {
        match self.face_edits.get(&face) {
            Some(e) => Ok((e.pos, e.fdh)),
            None => self.level_block(0, face),
        }
    }

    fn read_block(&self, pos: u64, fdh: FaceDataHeader, res: Res, level0: bool) -> R<FaceData> {
        let premult = level0 && self.opts.premultiply && self.pf.alpha.is_some();
        with_scratch(&BLOCK, |buf| {
            let bytes = self
                .src
                .read_with(pos, fdh.blocksize() as u64, "face data block", buf)?;
            Ok(decode_block(&bytes, fdh, res, self.pf, premult, true)?)
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Validation helpers (§19)

/// What a file that does not start with "Ptex" looks like instead, from its first 4 bytes.
fn not_ptex(b: [u8; 4]) -> String {
    let what = match &b {
        b"glTF" => Some("a binary glTF (.glb) mesh"),
        [0x89, b'P', b'N', b'G'] => Some("a PNG image"),
        [0x76, 0x2f, 0x31, 0x01] => Some("an OpenEXR image"),
        [0xab, b'K', b'T', b'X'] => Some("a KTX texture"),
        [0xff, 0xd8, 0xff, _] => Some("a JPEG image"),
        _ if b
            .iter()
            .all(|c| c.is_ascii_graphic() || c.is_ascii_whitespace()) =>
        {
            let t = b.trim_ascii_start();
            Some(match t.first() {
                Some(b'{' | b'[') => "JSON text",
                Some(b'#' | b'v' | b'o' | b'g' | b'f' | b'm') => "text (an OBJ mesh, perhaps)",
                _ => "text",
            })
        }
        _ => None,
    };
    let shown: String = b
        .iter()
        .map(|&c| {
            if c.is_ascii_graphic() || c == b' ' {
                (c as char).to_string()
            } else {
                format!("\\x{c:02x}")
            }
        })
        .collect();
    match what {
        Some(w) => {
            format!("not a Ptex file: it starts with \"{shown}\", not \"Ptex\" (it looks like {w})")
        }
        None => format!("not a Ptex file: it starts with \"{shown}\", not \"Ptex\""),
    }
}

fn check_header(h: &Header, flen: u64) -> R<(DataType, MeshType)> {
    let bad = |m: String| Err(Fail::Format(m));
    if h.magic != MAGIC {
        return bad(not_ptex(h.magic.to_le_bytes()));
    }
    if h.version != 1 {
        return bad(format!("unsupported Ptex major version {}", h.version));
    }
    let Some(mesh) = MeshType::from_u32(h.meshtype) else {
        return bad(format!("unknown mesh type {}", h.meshtype));
    };
    let Some(dt) = DataType::from_u32(h.datatype) else {
        return bad(format!("unknown data type {}", h.datatype));
    };
    if h.nchannels == 0 {
        return bad("texture has no channels".into());
    }
    if h.alphachan < -1 || h.alphachan >= h.nchannels as i32 {
        return bad(format!(
            "alpha channel {} out of range for {} channels",
            h.alphachan, h.nchannels
        ));
    }
    if h.nlevels == 0 {
        return bad("texture has no resolution levels".into());
    }
    if h.levelinfosize as u64 != LEVEL_INFO_SIZE as u64 * h.nlevels as u64 {
        return bad(format!(
            "inconsistent Ptex level info size ({} bytes for {} levels, expected {})",
            h.levelinfosize,
            h.nlevels,
            LEVEL_INFO_SIZE * h.nlevels as usize
        ));
    }
    let ps = dt.size() as u64 * h.nchannels as u64;
    let nfaces = h.nfaces as u64;
    if nfaces * FACE_INFO_SIZE as u64 > max_inflated(h.faceinfosize as u64) {
        return bad(format!(
            "face info block of {} compressed bytes cannot hold {} faces",
            h.faceinfosize, h.nfaces
        ));
    }
    if nfaces * ps > max_inflated(h.constdatasize as u64) {
        return bad(format!(
            "constant data block of {} compressed bytes cannot hold {} faces",
            h.constdatasize, h.nfaces
        ));
    }
    if h.metadatamemsize as u64 > max_inflated(h.metadatazipsize as u64) {
        return bad(format!(
            "meta data block claims {} bytes from {} compressed bytes",
            h.metadatamemsize, h.metadatazipsize
        ));
    }
    for (what, size) in [
        ("extended header", h.extheadersize as u64),
        ("face info block", h.faceinfosize as u64),
        ("constant data block", h.constdatasize as u64),
        ("level data", h.leveldatasize),
        ("meta data block", h.metadatazipsize as u64),
    ] {
        if size > flen {
            return bad(format!(
                "{what} size ({size} bytes) exceeds the file size ({flen} bytes)"
            ));
        }
    }
    Ok((dt, mesh))
}

fn check_face_info(
    fi: &FaceInfo,
    nfaces: usize,
    mesh: MeshType,
    ps: usize,
) -> std::result::Result<(), String> {
    if !fi.res.is_valid() {
        return Err(format!(
            "resolution log2 ({}, {}) out of range 0..={}",
            fi.res.ulog2,
            fi.res.vlog2,
            super::format::MAX_RES_LOG2
        ));
    }
    if mesh == MeshType::Triangle && fi.res.ulog2 != fi.res.vlog2 {
        return Err(format!("triangle face is not square ({})", fi.res));
    }
    if fi.res.size() as u64 * ps as u64 > MAX_FACE_BYTES {
        return Err(format!(
            "face of {} with {ps}-byte texels exceeds 2 GiB",
            fi.res
        ));
    }
    for (e, &a) in fi.adjfaces.iter().enumerate() {
        if a < -1 || a as i64 >= nfaces as i64 {
            return Err(format!(
                "adjacent face {a} across edge {e} out of range (the file has {nfaces} faces)"
            ));
        }
    }
    Ok(())
}

/// Face id → position in the reduction order: stable sort by `min(ulog2, vlog2)` descending,
/// constant faces counting as 1 (§9.1).
#[doc(hidden)] // pub for the tests (tests/it/read_internals.rs), not an API
pub fn reduction_ids(fis: &[FaceInfo]) -> Vec<u32> {
    let key = |f: &FaceInfo| {
        if f.is_constant() {
            1
        } else {
            f.res.ulog2.min(f.res.vlog2) as i32
        }
    };
    let mut order: Vec<u32> = (0..fis.len() as u32).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(key(&fis[i as usize])));
    let mut r = vec![0u32; fis.len()];
    for (k, &f) in order.iter().enumerate() {
        r[f as usize] = k as u32;
    }
    r
}

/// Parses `keysize key datatype datasize` at `p`; `extra` more bytes must follow. Returns the
/// key without its NUL, the type, the data size and the offset after the datasize field.
fn parse_meta_record<'a>(
    buf: &'a [u8],
    p: usize,
    extra: usize,
    what: &str,
) -> R<(&'a [u8], MetaDataType, usize, usize)> {
    let trunc = || Fail::Format(format!("{what}: truncated entry at byte {p}"));
    let keysize = *buf.get(p).ok_or_else(trunc)? as usize;
    if keysize == 0 {
        return Err(Fail::Format(format!("{what}: empty key at byte {p}")));
    }
    let key = buf.get(p + 1..p + keysize).ok_or_else(trunc)?;
    let tpos = p + 1 + keysize;
    let t = *buf.get(tpos).ok_or_else(trunc)?;
    let dsize = le_u32(buf, tpos + 1).ok_or_else(trunc)? as usize;
    let next = tpos + 5;
    if buf.len() < next + extra {
        return Err(trunc());
    }
    let t = MetaDataType::from_u8(t).ok_or_else(|| {
        Fail::Format(format!(
            "{what}: entry '{}' has unknown type {t}",
            String::from_utf8_lossy(key)
        ))
    })?;
    Ok((key, t, dsize, next))
}

// ---------------------------------------------------------------------------------------------
// Block decoding (§8)

/// Tiles per row and per column for a face of `res` cut into `tile_res` tiles.
fn tiles_along(res: Res, tile_res: Res) -> (usize, usize) {
    let du = (res.ulog2 - tile_res.ulog2).max(0) as u32;
    let dv = (res.vlog2 - tile_res.vlog2).max(0) as u32;
    (1usize << du, 1usize << dv)
}

/// Tile res and tile header size of a tiled block (§8.3), validated against the face res.
fn tiled_preheader(
    pre: &[u8],
    blocksize: usize,
    res: Res,
) -> std::result::Result<(Res, usize), String> {
    if blocksize < 6 || pre.len() < 6 {
        return Err(format!("tiled block of {blocksize} bytes is too small"));
    }
    let tres = Res::new(pre[0] as i8, pre[1] as i8);
    if !(0..=res.ulog2).contains(&tres.ulog2) || !(0..=res.vlog2).contains(&tres.vlog2) {
        return Err(format!(
            "tile resolution log2 ({}, {}) invalid for a face of {res}",
            tres.ulog2, tres.vlog2
        ));
    }
    let ths = le_u32(pre, 2).unwrap_or(u32::MAX) as usize;
    if ths > blocksize - 6 {
        return Err(format!(
            "tile header of {ths} bytes exceeds the tiled block ({blocksize} bytes)"
        ));
    }
    Ok((tres, ths))
}

/// Decodes one block (`bytes` = exactly its blocksize) holding a `res` image.
fn decode_block(
    bytes: &[u8],
    fdh: FaceDataHeader,
    res: Res,
    pf: PixelFormat,
    premult: bool,
    tiled_ok: bool,
) -> std::result::Result<FaceData, String> {
    let ps = pf.pixel_size();
    match fdh.encoding() {
        Encoding::Constant => {
            if bytes.len() != ps {
                return Err(format!(
                    "constant block of {} bytes, expected {ps}",
                    bytes.len()
                ));
            }
            let mut pixel = bytes.to_vec();
            if premult {
                utils::mult_alpha(&mut pixel, pf);
            }
            Ok(FaceData::Constant { res, pixel })
        }
        enc @ (Encoding::Zipped | Encoding::DiffZipped) => {
            let (ntex, what) = (res.size(), "face data block");
            let diff = enc == Encoding::DiffZipped;
            let mut data = if pf.nchannels == 1 {
                let mut d = inflate_exact(bytes, ntex * ps, what)?;
                if diff {
                    utils::decode_difference(&mut d, pf.data_type);
                }
                d
            } else {
                inflatable(bytes, ntex * ps, what)?;
                with_scratch(&PLANAR, |planar| {
                    inflate_into(bytes, ntex * ps, what, planar)?;
                    let mut out = vec![0u8; planar.len()];
                    deinterleave(planar, &mut out, ntex, pf, diff);
                    Ok::<_, String>(out)
                })?
            };
            if premult {
                utils::mult_alpha(&mut data, pf);
            }
            Ok(FaceData::Packed { res, data })
        }
        Encoding::Tiled => {
            if !tiled_ok {
                return Err("tile uses the tiled encoding (nested tiling)".into());
            }
            let (tres, ths) = tiled_preheader(bytes, bytes.len(), res)?;
            let (ntu, ntv) = tiles_along(res, tres);
            let ntiles = ntu * ntv;
            let hdr = bytes.get(6..6 + ths).unwrap_or(&[]);
            let body = bytes.get(6 + ths..).unwrap_or(&[]);
            // Every tile takes at least one byte: bounds the tile list by the block size.
            if ntiles > body.len() {
                return Err(format!(
                    "{ntiles} tiles of {tres} cannot fit in {} bytes",
                    body.len()
                ));
            }
            let raw = inflate_exact(hdr, ntiles * 4, "tile header")?;
            let mut tiles = Vec::with_capacity(ntiles);
            let mut p = 0usize;
            for (t, c) in raw.chunks_exact(4).enumerate() {
                let tfdh = FaceDataHeader(u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
                let bs = tfdh.blocksize() as usize;
                let tb = body.get(p..p + bs).ok_or_else(|| {
                    format!("tile {t} ({bs} bytes) extends past the end of its face block")
                })?;
                let tile = decode_block(tb, tfdh, tres, pf, premult, false)
                    .map_err(|e| format!("tile {t}: {e}"))?;
                tiles.push(tile);
                p += bs;
            }
            if p != body.len() {
                return Err(format!(
                    "tile sizes add up to {p} bytes, the block holds {}",
                    body.len()
                ));
            }
            Ok(FaceData::Tiled {
                res,
                tile_res: tres,
                tiles,
            })
        }
    }
}

/// Planar → interleaved, undoing the differencing (it runs over the planar order, §8.2).
/// `src` is left undefined: 8-bit difference coding is undone in it, in place.
#[doc(hidden)] // pub for the tests (tests/it/read_internals.rs), not an API
pub fn deinterleave(src: &mut [u8], dst: &mut [u8], ntex: usize, pf: PixelFormat, diff: bool) {
    let n = pf.nchannels;
    match (pf.data_type, diff) {
        // 8-bit: the running sum (where difference-coded) over the planes in place, then the
        // planes interleaved. As one pass, the sum's serial chain and the strided stores took
        // a cycle a byte.
        (DataType::U8, diff) => {
            let len = (ntex * n).min(src.len());
            let planes = &mut src[..len];
            if diff {
                running_sum_u8(planes);
            }
            interleave_u8(planes, dst, ntex, n);
        }
        (DataType::U16, true) => {
            let mut prev = 0u16;
            for (c, plane) in src.chunks_exact(ntex * 2).enumerate().take(n) {
                for (px, d) in dst.chunks_exact_mut(n * 2).zip(plane.chunks_exact(2)) {
                    prev = prev.wrapping_add(u16::from_le_bytes([d[0], d[1]]));
                    px[2 * c..2 * c + 2].copy_from_slice(&prev.to_le_bytes());
                }
            }
        }
        (dt, _) => match dt.size() {
            2 => interleave_n::<2>(src, dst, ntex, n),
            _ => interleave_n::<4>(src, dst, ntex, n),
        },
    }
}

/// The wrapping running sum of `buf`, in place: undoes 8-bit difference coding (the sum
/// carries on from one plane to the next, as the format writes it).
fn running_sum_u8(buf: &mut [u8]) {
    #[cfg(target_arch = "x86_64")]
    let (buf, mut prev) = {
        let mut chunks = buf.chunks_exact_mut(16);
        let prev = running_sum_16s(&mut chunks);
        (chunks.into_remainder(), prev)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let mut prev = 0u8;
    for b in buf {
        prev = prev.wrapping_add(*b);
        *b = prev;
    }
}

/// [`running_sum_u8`] of whole 16-byte chunks; returns the total. Four shifted adds make each
/// chunk's own sums, and the running total is a vector of its byte, carried by one add a chunk
/// (byte additions wrap as the scalar's do, and are associative: the same bytes). Read back
/// from the stored chunk instead, the total made the chunks serial again.
#[cfg(target_arch = "x86_64")]
fn running_sum_16s(chunks: &mut std::slice::ChunksExactMut<'_, u8>) -> u8 {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of x86-64's baseline; each load and store is an unaligned one of
    // the 16 bytes of its chunk.
    unsafe {
        let mut total = _mm_setzero_si128();
        for c in chunks {
            let mut x = _mm_loadu_si128(c.as_ptr() as *const __m128i);
            x = _mm_add_epi8(x, _mm_slli_si128::<1>(x));
            x = _mm_add_epi8(x, _mm_slli_si128::<2>(x));
            x = _mm_add_epi8(x, _mm_slli_si128::<4>(x));
            x = _mm_add_epi8(x, _mm_slli_si128::<8>(x));
            _mm_storeu_si128(c.as_mut_ptr() as *mut __m128i, _mm_add_epi8(x, total));
            // The chunk's own sum (its byte 15) in every byte, added to the total.
            let hi = _mm_unpackhi_epi8(x, x);
            let own = _mm_shuffle_epi32::<0xff>(_mm_unpackhi_epi16(hi, hi));
            total = _mm_add_epi8(total, own);
        }
        _mm_cvtsi128_si32(total) as u8
    }
}

/// `n` planes of `ntex` bytes into `n`-byte texels; the usual channel counts with the texel
/// size known at compile time (a runtime stride cost a bounds test and an index multiply per
/// byte), four channels as whole texels (stored four bytes at a time, the loop vectorises).
fn interleave_u8(src: &[u8], dst: &mut [u8], ntex: usize, n: usize) {
    match n {
        4 if src.len() >= 4 * ntex => {
            let (p0, rest) = src.split_at(ntex);
            let (p1, rest) = rest.split_at(ntex);
            let (p2, p3) = rest.split_at(ntex);
            let texels = dst
                .chunks_exact_mut(4)
                .zip(p0.iter().zip(p1).zip(p2.iter().zip(p3)));
            for (px, ((&a, &b), (&c, &d))) in texels {
                px.copy_from_slice(&[a, b, c, d]);
            }
        }
        3 => interleave_n::<1>(src, dst, ntex, 3),
        _ => interleave_n::<1>(src, dst, ntex, n),
    }
}

/// Inlined, so that a call with a constant `n` loops with the texel size known.
#[inline(always)]
fn interleave_n<const DS: usize>(src: &[u8], dst: &mut [u8], ntex: usize, n: usize) {
    for (c, plane) in src.chunks_exact(ntex * DS).enumerate().take(n) {
        for (px, v) in dst.chunks_exact_mut(n * DS).zip(plane.chunks_exact(DS)) {
            px[c * DS..c * DS + DS].copy_from_slice(v);
        }
    }
}

/// Copies tiles (v-major tile order, `ntu` per row) into one image.
fn assemble<'a>(
    tiles: impl Iterator<Item = &'a FaceData>,
    ntu: usize,
    ntv: usize,
    tres: Res,
    ps: usize,
) -> Vec<u8> {
    let (tw, th) = (tres.u(), tres.v());
    let row = tw * ntu * ps;
    let mut out = vec![0u8; row * th * ntv];
    for (i, t) in tiles.enumerate().take(ntu * ntv) {
        let (tx, ty) = (i % ntu, i / ntu);
        let rows = out
            .chunks_exact_mut(row)
            .skip(ty * th)
            .take(th)
            .map(|r| &mut r[tx * tw * ps..(tx + 1) * tw * ps]);
        match t {
            FaceData::Constant { pixel, .. } => {
                for r in rows {
                    for px in r.chunks_exact_mut(ps) {
                        px.copy_from_slice(pixel);
                    }
                }
            }
            FaceData::Packed { data, .. } => {
                for (r, s) in rows.zip(data.chunks_exact(tw * ps)) {
                    r.copy_from_slice(s);
                }
            }
            // Tiles are never tiled themselves (decode_block refuses it).
            FaceData::Tiled { .. } => {}
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Reader-computed reductions (§9.3)

#[doc(hidden)] // pub for the tests (tests/it/read_internals.rs), not an API
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Reduction {
    U,
    V,
    Tri,
}

#[doc(hidden)] // pub for the tests (tests/it/read_internals.rs), not an API
pub fn reduced(res: Res, how: Reduction) -> Res {
    match how {
        Reduction::U => Res::new(res.ulog2 - 1, res.vlog2),
        Reduction::V => Res::new(res.ulog2, res.vlog2 - 1),
        Reduction::Tri => Res::new(res.ulog2 - 1, res.vlog2 - 1),
    }
}

#[doc(hidden)] // pub for the tests (tests/it/read_internals.rs), not an API
pub fn reduce_image(
    data: &[u8],
    res: Res,
    how: Reduction,
    pf: PixelFormat,
) -> std::result::Result<Vec<u8>, String> {
    // The utils kernels index by res; never call them on a buffer of another size.
    let ok = data.len() == res.size() * pf.pixel_size()
        && match how {
            Reduction::U => res.ulog2 >= 1,
            Reduction::V => res.vlog2 >= 1,
            Reduction::Tri => res.ulog2 >= 1 && res.ulog2 == res.vlog2,
        };
    if !ok {
        return Err(format!(
            "cannot reduce a {res} image of {} bytes",
            data.len()
        ));
    }
    Ok(match how {
        Reduction::U => utils::reduce_u(data, res, pf),
        Reduction::V => utils::reduce_v(data, res, pf),
        Reduction::Tri => utils::reduce_tri(data, res, pf),
    })
}

/// The constant pixel shared by all `tiles`, if every one is constant with the same value.
fn common_constant<'a>(mut tiles: impl Iterator<Item = &'a FaceData>) -> Option<&'a [u8]> {
    let first = match tiles.next()? {
        FaceData::Constant { pixel, .. } => pixel.as_slice(),
        _ => return None,
    };
    tiles
        .all(|t| matches!(t, FaceData::Constant { pixel, .. } if pixel.as_slice() == first))
        .then_some(first)
}

/// Reduces face data one step. Tiled quad data stays tiled while the result has more than one
/// tile, with tiles constant where all their source tiles are the same constant (the
/// reference's TiledReducedFace); results are identical to reducing the assembled image.
#[doc(hidden)] // pub for the tests (tests/it/read_internals.rs), not an API
pub fn reduce_face(
    src: FaceData,
    how: Reduction,
    pf: PixelFormat,
    mesh: MeshType,
) -> std::result::Result<FaceData, String> {
    let ps = pf.pixel_size();
    match src {
        FaceData::Constant { res, pixel } => Ok(FaceData::Constant {
            res: reduced(res, how),
            pixel,
        }),
        FaceData::Packed { res, data } => Ok(FaceData::Packed {
            res: reduced(res, how),
            data: reduce_image(&data, res, how, pf)?,
        }),
        FaceData::Tiled {
            res,
            tile_res,
            tiles,
        } => {
            let newres = reduced(res, how);
            let (ntu, ntv) = tiles_along(res, tile_res);
            let newtile = if mesh == MeshType::Triangle {
                newres
            } else {
                Res::new(
                    tile_res.ulog2.min(newres.ulog2),
                    tile_res.vlog2.min(newres.vlog2),
                )
            };
            let (nntu, nntv) = tiles_along(newres, newtile);
            if nntu * nntv == 1 {
                if let Some(p) = common_constant(tiles.iter()) {
                    return Ok(FaceData::Constant {
                        res: newres,
                        pixel: p.to_vec(),
                    });
                }
                let img = assemble(tiles.iter(), ntu, ntv, tile_res, ps);
                return Ok(FaceData::Packed {
                    res: newres,
                    data: reduce_image(&img, res, how, pf)?,
                });
            }
            // Source tiles per new tile along u and v.
            let (nu, nv) = (ntu / nntu, ntv / nntv);
            let region = Res::new(
                tile_res.ulog2 + nu.trailing_zeros() as i8,
                tile_res.vlog2 + nv.trailing_zeros() as i8,
            );
            let mut out = Vec::with_capacity(nntu * nntv);
            for ty in 0..nntv {
                for tx in 0..nntu {
                    let parents = || {
                        (0..nv).flat_map(move |j| {
                            (0..nu).map(move |i| (ty * nv + j) * ntu + tx * nu + i)
                        })
                    };
                    let ptiles = parents().filter_map(|k| tiles.get(k));
                    if let Some(p) = common_constant(ptiles) {
                        out.push(FaceData::Constant {
                            res: newtile,
                            pixel: p.to_vec(),
                        });
                        continue;
                    }
                    let img =
                        assemble(parents().filter_map(|k| tiles.get(k)), nu, nv, tile_res, ps);
                    out.push(FaceData::Packed {
                        res: newtile,
                        data: reduce_image(&img, region, how, pf)?,
                    });
                }
            }
            Ok(FaceData::Tiled {
                res: newres,
                tile_res: newtile,
                tiles: out,
            })
        }
    }
}
