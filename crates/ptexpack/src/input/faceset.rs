//! Stage **face set** (DESIGN §2): what the later stages know about every Ptex face — its
//! resolution, its texels (still in the source's data type; converted only at encode), the
//! constant flag, its adjacency and its corners in 3-D. Built from an asset that the mesh
//! crate's one checked loader ([`mesh::asset`]) accepts: a mesh and a .ptx whose adjacency
//! agrees with the mesh's, or a mesh and its per-face images (`--faces DIR`), whose adjacency
//! is the mesh's own ([`TexelSource`]).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use mesh::asset::{load_asset, load_asset_images, AssetError};
pub use mesh::asset::{mesh_from_meta, MeshSource};
use ptex::format::{DataType, FaceInfo, MeshType, Res};
use ptex::read::PtexReader;
use ptex::utils::{half_to_f32, PixelFormat};
use ptex::PtexError;

use crate::settings::ColorSpace;

#[derive(Debug, thiserror::Error)]
pub enum FaceSetError {
    /// Decoding a face.
    #[error(transparent)]
    Ptex(#[from] PtexError),
    /// The asset's mesh and texels do not load or do not agree ([`mesh::asset`]).
    #[error(transparent)]
    Asset(#[from] AssetError),
    #[error("{path}: {what}")]
    Unsupported { path: PathBuf, what: String },
}

impl From<mesh::faces::FacesError> for FaceSetError {
    fn from(e: mesh::faces::FacesError) -> Self {
        FaceSetError::Asset(e.into())
    }
}

/// Where the texels come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TexelSource {
    /// A .ptx file.
    Ptex(PathBuf),
    /// A directory of per-face images ([`mesh::faces`]).
    FaceImages(PathBuf),
}

impl TexelSource {
    pub fn path(&self) -> &Path {
        match self {
            TexelSource::Ptex(p) | TexelSource::FaceImages(p) => p,
        }
    }
}

/// Refuses pixel formats the outputs (RGBA) cannot hold.
fn check_channels(pf: PixelFormat, path: &Path) -> Result<(), FaceSetError> {
    let colour = pf.nchannels - usize::from(pf.alpha.is_some());
    if pf.nchannels == 0 || colour > 4 || (pf.alpha.is_some() && colour > 3) {
        return Err(FaceSetError::Unsupported {
            path: path.to_path_buf(),
            what: format!(
                "{} channels (alpha {:?}): the outputs are RGBA",
                pf.nchannels, pf.alpha
            ),
        });
    }
    Ok(())
}

/// A face's texels in the source's native type (little-endian, channel-interleaved, v-major).
#[derive(Debug, Clone, PartialEq)]
pub enum Texels {
    /// `res.size()` texels.
    Full(Vec<u8>),
    /// One texel standing for the whole face.
    Constant(Vec<u8>),
    /// `res.size()` texels left in the .ptx: read (and inflated) when a stage needs them,
    /// through the set's bounded cache ([`TexelStore`]), so that memory does not grow with
    /// the asset.
    InFile(InFile),
}

impl Texels {
    /// The texels of a non-constant face (`None` for a constant one). A face left in the
    /// file is read through the cache; a read error there is recorded in the store (see
    /// [`FaceSet::deferred_error`]) and reads as zeros, so the stage can finish and the
    /// conversion then fails with it.
    pub fn full(&self) -> Option<FaceBytes<'_>> {
        match self {
            Texels::Full(d) => Some(FaceBytes::Borrowed(d)),
            Texels::Constant(_) => None,
            Texels::InFile(r) => Some(FaceBytes::Shared(r.store.get_many(&[r.face]).remove(0))),
        }
    }

    /// [`full`](Self::full) of several faces' texels at once: those left in one file are
    /// looked up under one hold of the cache's lock. Each lookup on its own took the lock
    /// once per neighbour of every face encoded, its line bouncing between the threads.
    pub fn full_many<'a>(texels: &[&'a Texels]) -> Vec<Option<FaceBytes<'a>>> {
        let mut out: Vec<Option<FaceBytes<'a>>> = Vec::with_capacity(texels.len());
        let mut in_file: Vec<(usize, u32)> = Vec::new();
        let mut store: Option<&Arc<TexelStore>> = None;
        for (k, t) in texels.iter().enumerate() {
            out.push(match t {
                Texels::InFile(r) if store.is_none_or(|s| Arc::ptr_eq(s, &r.store)) => {
                    store = Some(&r.store);
                    in_file.push((k, r.face));
                    None
                }
                t => t.full(),
            });
        }
        if let Some(s) = store {
            let ids: Vec<u32> = in_file.iter().map(|&(_, f)| f).collect();
            for ((k, _), d) in in_file.iter().zip(s.get_many(&ids)) {
                out[*k] = Some(FaceBytes::Shared(d));
            }
        }
        out
    }
}

/// [`Texels::full`]'s bytes: borrowed from the face, or shared with the cache.
pub enum FaceBytes<'a> {
    Borrowed(&'a [u8]),
    Shared(Arc<Vec<u8>>),
}

impl std::ops::Deref for FaceBytes<'_> {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FaceBytes::Borrowed(d) => d,
            FaceBytes::Shared(d) => d,
        }
    }
}

/// A face whose texels stay in the file.
#[derive(Clone)]
pub struct InFile {
    store: Arc<TexelStore>,
    face: u32,
}

impl std::fmt::Debug for InFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "InFile({})", self.face)
    }
}

impl PartialEq for InFile {
    fn eq(&self, o: &Self) -> bool {
        self.face == o.face && Arc::ptr_eq(&self.store, &o.store)
    }
}

/// The source .ptx of an asset whose texels do not stay in memory, and a cache of the faces
/// read from it, bounded in bytes (least recently used out first). Which faces are cached
/// changes how often a face is inflated, never what is read.
pub struct TexelStore {
    reader: PtexReader,
    pixel_size: usize,
    /// Bytes the cache may hold (lowered by [`FaceSet::limit_cache`]).
    capacity: std::sync::atomic::AtomicUsize,
    cache: Mutex<Cache>,
    error: Mutex<Option<PtexError>>,
}

#[derive(Default)]
struct Cache {
    /// Face → (texels, last use).
    faces: HashMap<u32, (Arc<Vec<u8>>, u64)>,
    /// Last use → face, for the faces held (uses are distinct: the clock ticks on each), so
    /// that the least recently used comes first. Found by scanning `faces` instead, each
    /// eviction cost O(faces held), under the lock: with the mixed asset's small faces (a
    /// 16² RGBA8 face is 1 KiB) the cache holds thousands, and the scans took 2–4% of the
    /// 65,536-face convert.
    by_use: BTreeMap<u64, u32>,
    bytes: usize,
    clock: u64,
    /// The most bytes held at once, and the faces read (misses).
    peak: usize,
    reads: u64,
}

impl TexelStore {
    fn new(reader: PtexReader, capacity: usize) -> Self {
        let pixel_size = reader.pixel_size();
        Self {
            reader,
            pixel_size,
            capacity: capacity.into(),
            cache: Mutex::new(Cache::default()),
            error: Mutex::new(None),
        }
    }

    /// The texels of `faces` (each once), from the cache where they are held, else read
    /// (outside the lock) and cached.
    fn get_many(&self, faces: &[u32]) -> Vec<Arc<Vec<u8>>> {
        let mut got: Vec<Option<Arc<Vec<u8>>>> = vec![None; faces.len()];
        {
            let mut c = lock(&self.cache);
            let c = &mut *c;
            for (slot, face) in got.iter_mut().zip(faces) {
                c.clock += 1;
                let now = c.clock;
                if let Some((d, used)) = c.faces.get_mut(face) {
                    c.by_use.remove(used);
                    c.by_use.insert(now, *face);
                    *used = now;
                    *slot = Some(d.clone());
                }
            }
        }
        if got.iter().all(Option::is_some) {
            return got.into_iter().flatten().collect();
        }
        // Read outside the lock: the other threads keep hitting the cache meanwhile (two
        // threads may read one face at once; both read the same bytes).
        let read: Vec<(usize, u32, Arc<Vec<u8>>)> = faces
            .iter()
            .zip(&got)
            .enumerate()
            .filter(|(_, (_, g))| g.is_none())
            .map(|(k, (&face, _))| (k, face, Arc::new(self.read(face))))
            .collect();
        let mut c = lock(&self.cache);
        c.reads += read.len() as u64;
        let capacity = self.capacity.load(std::sync::atomic::Ordering::Relaxed);
        for (_, face, d) in &read {
            if c.faces.contains_key(face) {
                continue;
            }
            while c.bytes + d.len() > capacity {
                let Some((_, old)) = c.by_use.pop_first() else {
                    break;
                };
                if let Some((gone, _)) = c.faces.remove(&old) {
                    c.bytes -= gone.len();
                }
            }
            c.clock += 1;
            let now = c.clock;
            c.bytes += d.len();
            c.peak = c.peak.max(c.bytes);
            c.faces.insert(*face, (d.clone(), now));
            c.by_use.insert(now, *face);
        }
        drop(c);
        for (k, _, d) in read {
            got[k] = Some(d);
        }
        got.into_iter()
            .map(|g| g.expect("every face missed was read"))
            .collect()
    }

    /// Face `face`'s texels from the file; a read error is recorded and reads as zeros.
    fn read(&self, face: u32) -> Vec<u8> {
        let res = self.reader.face_infos()[face as usize].res;
        match self.reader.face_data_at(face as usize, res) {
            Ok(d) => d.into_vec(self.pixel_size),
            Err(e) => {
                lock(&self.error).get_or_insert(e);
                vec![0; res.size() * self.pixel_size]
            }
        }
    }
}

impl std::fmt::Debug for TexelStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "TexelStore({}, {} bytes)",
            self.reader.path().display(),
            self.capacity.load(std::sync::atomic::Ordering::Relaxed)
        )
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A panic elsewhere while holding the lock leaves the cache consistent (every update is
    // complete before the guard drops).
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// How much of an asset [`FaceSet::load_with`] keeps in memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Residency {
    /// Decoded source texels stay in memory up to this many bytes in all; a larger asset's
    /// faces stay in the .ptx and are read through a cache of `cache` bytes.
    pub texels: u64,
    pub cache: u64,
}

impl Residency {
    /// Out of a memory budget of `bytes`: half for resident texels, a quarter for the cache.
    pub fn of_budget(bytes: u64) -> Self {
        Self {
            texels: bytes / 2,
            cache: bytes / 4,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    /// Source resolution.
    pub res: Res,
    pub texels: Texels,
    /// Constant in the file, or every texel identical.
    pub constant: bool,
    /// Adjacency (checked against the mesh) and the subface flag.
    pub info: FaceInfo,
    /// 3-D positions of the uv corners (0,0), (1,0), (1,1), (0,1).
    pub corners: [[f32; 3]; 4],
}

impl Face {
    pub fn is_subface(&self) -> bool {
        self.info.is_subface()
    }
}

/// All faces of one asset.
#[derive(Debug, Clone)]
pub struct FaceSet {
    pub source: TexelSource,
    /// Where the mesh came from: a file, or the .ptx's meta keys.
    pub mesh_source: MeshSource,
    pub format: PixelFormat,
    pub faces: Vec<Face>,
    /// Where faces left in the file ([`Texels::InFile`]) are read from; `None` when every
    /// face is in memory.
    pub store: Option<Arc<TexelStore>>,
}

/// Faces whose constant test [`varies`] settles per batch: their reductions are read together.
const REDUCTION_BATCH: usize = 1024;

/// Per face, whether its smallest stored reduction has two different texels: then so has the
/// face, and it is not constant (a reduction of equal texels is equal, in every data type).
/// `false` says nothing: the face must be decoded to tell. The reductions of a batch of faces
/// are read in runs of adjacent blocks (one read per run, not per face: a large asset's
/// small faces paid a system call each).
fn varies(r: &PtexReader, ps: usize) -> Result<Vec<bool>, PtexError> {
    let reqs: Vec<(usize, Res)> = (0..r.nfaces())
        .filter_map(|f| r.coarsest_stored_reduction(f).map(|res| (f, res)))
        .collect();
    let found = reqs
        .par_chunks(REDUCTION_BATCH)
        .map(|batch| {
            let data = r.face_data_many(batch)?;
            Ok(batch
                .iter()
                .zip(data)
                .map(|(&(f, _), d)| {
                    (
                        f,
                        !d.is_constant() && !ptex::utils::is_constant(&d.into_vec(ps), ps),
                    )
                })
                .collect::<Vec<_>>())
        })
        .collect::<Result<Vec<_>, PtexError>>()?;
    let mut varies = vec![false; r.nfaces()];
    for (f, v) in found.into_iter().flatten() {
        varies[f] = v;
    }
    Ok(varies)
}

/// Refuses a triangle-mesh texture: the runtimes draw quad faces.
fn check_quads(mesh_type: MeshType, path: &Path) -> Result<(), FaceSetError> {
    if mesh_type != MeshType::Quad {
        return Err(FaceSetError::Unsupported {
            path: path.to_path_buf(),
            what: "triangle-mesh Ptex is not supported by the converter's runtimes".into(),
        });
    }
    Ok(())
}

impl FaceSet {
    /// Loads the mesh (or rebuilds it from the meta keys) and the .ptx, checks that the
    /// adjacency agrees face by face, and decodes every face (in parallel).
    pub fn load(mesh_path: Option<&Path>, ptex: &Path) -> Result<Self, FaceSetError> {
        Self::load_with(mesh_path, ptex, Residency::of_budget(u64::MAX))
    }

    /// As [`load`](Self::load); where the decoded texels would take more than
    /// `residency.texels` bytes, the faces are left in the file and decoded as they are
    /// encoded. The constant test is settled from a face's smallest stored reduction where
    /// that varies (one small block read), else by decoding the face here. A bad block of a
    /// face left in the file surfaces at encode, naming the face ([`deferred_error`]
    /// (Self::deferred_error)); nothing is written then.
    pub fn load_with(
        mesh_path: Option<&Path>,
        ptex: &Path,
        residency: Residency,
    ) -> Result<Self, FaceSetError> {
        let r = PtexReader::open(ptex)?;
        // What the runtimes cannot hold is refused on the header, before the mesh is read.
        check_quads(r.info().mesh_type, ptex)?;
        let pf = r.pixel_format();
        check_channels(pf, ptex)?;
        let asset = load_asset(mesh_path, &r)?;
        let (topo, mesh_source) = (asset.topology, asset.mesh_source);
        let ps = pf.pixel_size();
        let decoded: u64 = r
            .face_infos()
            .iter()
            .map(|fi| fi.res.size() as u64 * ps as u64)
            .sum();
        let mut owned = Some(r);
        let store = if decoded > residency.texels {
            let cache = usize::try_from(residency.cache).unwrap_or(usize::MAX);
            owned.take().map(|r| Arc::new(TexelStore::new(r, cache)))
        } else {
            None
        };
        let r: &PtexReader = match (&store, &owned) {
            (Some(s), _) => &s.reader,
            (None, Some(r)) => r,
            (None, None) => unreachable!("the reader is in the store or still here"),
        };
        let varies = match &store {
            Some(_) => varies(r, ps)?,
            None => Vec::new(),
        };
        let faces = (0..r.nfaces())
            .into_par_iter()
            .map(|f| {
                let fi = r.face_infos()[f];
                let mut info = topo.faces[f].info;
                info.res = fi.res;
                let face = |texels, constant| Face {
                    res: fi.res,
                    texels,
                    constant,
                    info,
                    corners: topo.faces[f].corners,
                };
                // A face left in the file is decoded again to encode: where its stored
                // reduction varies, the constant test is settled without decoding it here.
                if let Some(s) = &store {
                    if varies[f] {
                        let texels = Texels::InFile(InFile {
                            store: s.clone(),
                            face: f as u32,
                        });
                        return Ok(face(texels, false));
                    }
                }
                let data = r.face_data_at(f, fi.res)?;
                let (texels, constant) = if data.is_constant() || fi.is_constant() {
                    let c = r.face_data_at(f, Res::new(0, 0))?.into_vec(ps);
                    (Texels::Constant(c), true)
                } else {
                    let d = data.into_vec(ps);
                    let constant = ptex::utils::is_constant(&d, ps);
                    match &store {
                        Some(s) => (
                            Texels::InFile(InFile {
                                store: s.clone(),
                                face: f as u32,
                            }),
                            constant,
                        ),
                        None => (Texels::Full(d), constant),
                    }
                };
                Ok(face(texels, constant))
            })
            .collect::<Result<Vec<_>, PtexError>>()?;
        Ok(Self {
            source: TexelSource::Ptex(ptex.to_path_buf()),
            mesh_source,
            format: pf,
            faces,
            store,
        })
    }

    /// The texels `settings` names: its per-face images (with its mesh) where it has them,
    /// else its .ptx.
    pub fn load_for(settings: &crate::settings::Settings) -> Result<Self, FaceSetError> {
        match (&settings.faces, &settings.mesh) {
            (None, mesh) => Self::load_with(
                mesh.as_deref(),
                &settings.ptex,
                Residency::of_budget(settings.memory),
            ),
            (Some(dir), Some(mesh)) => Self::load_faces(mesh, dir),
            (Some(dir), None) => Err(FaceSetError::Unsupported {
                path: dir.clone(),
                what: "per-face images need the mesh (give it as MESH)".into(),
            }),
        }
    }

    /// Loads the mesh and its per-face images ([`mesh::faces`]); the adjacency is the
    /// mesh's. A face whose texels are all equal becomes a constant face, as the .ptx that
    /// `pack` writes from the same images would hold it, so both convert alike.
    pub fn load_faces(mesh_path: &Path, dir: &Path) -> Result<Self, FaceSetError> {
        let (asset, images) = load_asset_images(mesh_path, dir)?;
        let topo = asset.topology;
        check_quads(images.spec.mesh_type, dir)?;
        let pf = images.spec.pixel_format();
        check_channels(pf, dir)?;
        let ps = pf.pixel_size();
        let faces = images
            .faces
            .into_par_iter()
            .zip(topo.faces.par_iter())
            .map(|((res, data), f)| {
                let constant = ptex::utils::is_constant(&data, ps);
                let texels = if constant {
                    Texels::Constant(data[..ps.min(data.len())].to_vec())
                } else {
                    Texels::Full(data)
                };
                let mut info = f.info;
                info.res = res;
                Face {
                    res,
                    texels,
                    constant,
                    info,
                    corners: f.corners,
                }
            })
            .collect();
        Ok(Self {
            source: TexelSource::FaceImages(dir.to_path_buf()),
            mesh_source: asset.mesh_source,
            format: pf,
            faces,
            store: None,
        })
    }

    /// The first error reading a face left in the file after loading (the file changed or
    /// went away meanwhile): the stages that read it then made zeros, so a conversion that
    /// sees one must fail.
    pub fn deferred_error(&self) -> Option<PtexError> {
        let s = self.store.as_ref()?;
        lock(&s.error).take()
    }

    /// Lowers the bytes the cache of faces left in the file may hold to `bytes` (never
    /// raises it; nothing without faces in the file): for a stage that keeps data of its own
    /// on the cache's share of the memory budget. Changes what is decoded again, not a byte
    /// of the output.
    pub fn limit_cache(&self, bytes: u64) {
        if let Some(s) = &self.store {
            let b = usize::try_from(bytes).unwrap_or(usize::MAX);
            s.capacity
                .fetch_min(b, std::sync::atomic::Ordering::Relaxed);
        }
    }

    /// Of the faces left in the file: the most decoded bytes the cache held at once, and how
    /// many faces it read (`None` when every face is in memory).
    pub fn cache_stats(&self) -> Option<(usize, u64)> {
        let s = self.store.as_ref()?;
        let c = lock(&s.cache);
        Some((c.peak, c.reads))
    }

    /// Whether colour and coverage need separate textures: a real alpha channel (colour is
    /// then premultiplied) or four colour channels leave no room for coverage in A.
    pub fn separate_coverage(&self) -> bool {
        self.format.alpha.is_some() || self.format.nchannels == 4
    }
}

/// Native texels → linear RGBA f32 in [0, 1] units (u8 / 255, u16 / 65535, floats as they
/// are; 8-bit colour declared sRGB through the exact EOTF), colour premultiplied by alpha
/// where there is a real alpha channel — after decoding, so in linear light, as blending
/// expects. One colour channel is replicated to RGB; without alpha (and fewer than four
/// channels) A is 1 — the coverage. A is never sRGB-decoded: an sRGB texture format stores A
/// linearly (that holds for a fourth colour channel too, which lands in A).
#[derive(Debug, Clone)]
pub struct Decoder {
    dt: DataType,
    nch: usize,
    /// Source channel of R, G, B, A (`None`: derived).
    map: [Option<usize>; 4],
    gray: bool,
    premultiply: bool,
    /// 8-bit colour (R, G, B) → linear.
    lut8: [f32; 256],
    /// 8-bit A → linear (u8 / 255 always).
    lut8_alpha: [f32; 256],
    /// The 8-bit layouts decoded without the general path's per-channel tests.
    fast: Fast8,
}

/// 8-bit layouts [`Decoder::rgba`] decodes inline: the same values, in the same float
/// operations, as [`Decoder::rgba_general`] (the LUT values are finite, so its NaN guard
/// changes nothing). Outside the plain RGB case, RGBA8 sources took the general path per
/// texel, out of line: 13% of a mixed RGBA8 asset's convert.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fast8 {
    /// R, G, B in channels 0..3; A is 1.
    Rgb,
    /// R, G, B, A in channels 0..4, A a real alpha: colour premultiplied.
    RgbaPremultiplied,
    /// Four colour channels (no alpha): the fourth lands in A as it is.
    Rgba,
    /// Anything else: [`Decoder::rgba_general`].
    None,
}

impl Decoder {
    /// Linear 8-bit colour.
    pub fn new(pf: PixelFormat) -> Self {
        Self::with_color_space(pf, ColorSpace::Linear)
    }

    /// 8-bit colour in `cs` (only 8-bit data has a colour space: the plan refuses sRGB for
    /// others).
    pub fn with_color_space(pf: PixelFormat, cs: ColorSpace) -> Self {
        let colour: Vec<usize> = (0..pf.nchannels).filter(|&c| Some(c) != pf.alpha).collect();
        let mut map = [None; 4];
        for (slot, &c) in colour.iter().take(4).enumerate() {
            map[slot] = Some(c);
        }
        if let Some(a) = pf.alpha {
            map[3] = Some(a);
        }
        let mut lut8_alpha = [0f32; 256];
        for (i, v) in lut8_alpha.iter_mut().enumerate() {
            *v = i as f32 / 255.0;
        }
        let lut8 = match cs {
            ColorSpace::Linear => lut8_alpha,
            ColorSpace::Srgb => format::srgb::tables().decode,
        };
        let identity = map == [Some(0), Some(1), Some(2), Some(3)];
        let fast = match (pf.data_type, pf.nchannels, pf.alpha) {
            (DataType::U8, 3, None) if map[..3] == [Some(0), Some(1), Some(2)] => Fast8::Rgb,
            (DataType::U8, 4, Some(3)) if identity => Fast8::RgbaPremultiplied,
            (DataType::U8, 4, None) if identity => Fast8::Rgba,
            _ => Fast8::None,
        };
        Self {
            dt: pf.data_type,
            nch: pf.nchannels,
            map,
            gray: colour.len() == 1,
            premultiply: pf.alpha.is_some(),
            lut8,
            lut8_alpha,
            fast,
        }
    }

    fn channel(&self, px: &[u8], c: usize, lut8: &[f32; 256]) -> f32 {
        match self.dt {
            DataType::U8 => lut8[px[c] as usize],
            DataType::U16 => u16::from_le_bytes([px[2 * c], px[2 * c + 1]]) as f32 / 65535.0,
            DataType::Half => half_to_f32(u16::from_le_bytes([px[2 * c], px[2 * c + 1]])),
            DataType::F32 => {
                let o = 4 * c;
                f32::from_le_bytes([px[o], px[o + 1], px[o + 2], px[o + 3]])
            }
        }
    }

    /// One texel (`px` holds `nchannels` native values).
    #[inline(always)]
    pub fn rgba(&self, px: &[u8]) -> [f32; 4] {
        // The common 8-bit layouts without the general path's tests, inlined into the box
        // filters that call this per texel.
        match self.fast {
            Fast8::Rgb => self.rgb8(px),
            Fast8::RgbaPremultiplied => self.rgba8_premultiplied(px),
            Fast8::Rgba => {
                let (l, la) = (&self.lut8, &self.lut8_alpha);
                [
                    l[px[0] as usize],
                    l[px[1] as usize],
                    l[px[2] as usize],
                    la[px[3] as usize],
                ]
            }
            Fast8::None => self.rgba_general(px),
        }
    }

    /// Which inline layout [`rgba`](Self::rgba) decodes, for loops that choose their texel
    /// function once.
    pub fn fast8(&self) -> Fast8 {
        self.fast
    }

    /// [`rgba`](Self::rgba) of a [`Fast8::Rgb`] source's texel (`px` holds at least 3 bytes).
    #[inline(always)]
    pub fn rgb8(&self, px: &[u8]) -> [f32; 4] {
        let l = &self.lut8;
        [l[px[0] as usize], l[px[1] as usize], l[px[2] as usize], 1.0]
    }

    /// [`rgba`](Self::rgba) of a [`Fast8::RgbaPremultiplied`] source's texel (`px` holds at
    /// least 4 bytes).
    #[inline(always)]
    pub fn rgba8_premultiplied(&self, px: &[u8]) -> [f32; 4] {
        let a = self.lut8_alpha[px[3] as usize];
        let l = &self.lut8;
        [
            l[px[0] as usize] * a,
            l[px[1] as usize] * a,
            l[px[2] as usize] * a,
            a,
        ]
    }

    #[inline(never)]
    fn rgba_general(&self, px: &[u8]) -> [f32; 4] {
        let mut out = [0.0, 0.0, 0.0, 1.0];
        for (slot, m) in self.map.iter().enumerate() {
            if let Some(c) = *m {
                let lut = if slot == 3 {
                    &self.lut8_alpha
                } else {
                    &self.lut8
                };
                out[slot] = self.channel(px, c, lut);
            }
        }
        if self.gray {
            out[1] = out[0];
            out[2] = out[0];
        }
        if self.premultiply {
            for c in 0..3 {
                out[c] *= out[3];
            }
        }
        // NaN/Inf in a float source must not travel into filters and shaders.
        for v in &mut out {
            if !v.is_finite() {
                *v = 0.0;
            }
        }
        out
    }

    /// Appends the texels of `d` (whole native texels) to `out`, as [`rgba`](Self::rgba) each;
    /// the format test is made once, not per texel.
    pub fn extend_rgba(&self, d: &[u8], out: &mut Vec<[f32; 4]>) {
        match self.fast {
            Fast8::Rgb => out.extend(d.chunks_exact(3).map(|p| self.rgb8(p))),
            Fast8::RgbaPremultiplied => {
                out.extend(d.chunks_exact(4).map(|p| self.rgba8_premultiplied(p)))
            }
            _ => out.extend(d.chunks_exact(self.pixel_size()).map(|p| self.rgba(p))),
        }
    }

    pub fn pixel_size(&self) -> usize {
        self.nch * self.dt.size()
    }

    /// A whole face at its source resolution as RGBA f32 (a constant face: one texel).
    pub fn face(&self, t: &Texels) -> Vec<[f32; 4]> {
        let ps = self.pixel_size();
        match t {
            Texels::Full(d) | Texels::Constant(d) => {
                d.chunks_exact(ps).map(|p| self.rgba(p)).collect()
            }
            Texels::InFile(_) => t
                .full()
                .map(|d| d.chunks_exact(ps).map(|p| self.rgba(p)).collect())
                .unwrap_or_default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn u8_format(nchannels: usize, alpha: Option<usize>) -> PixelFormat {
        PixelFormat {
            data_type: DataType::U8,
            nchannels,
            alpha,
        }
    }

    /// The inline 8-bit layouts give the general path's values bit for bit, texel by texel
    /// and through `extend_rgba`, over every byte value in every channel position.
    #[test]
    fn fast_layouts_match_the_general_path() {
        let layouts = [
            (3, None),
            (4, Some(3)),
            (4, None),
            (4, Some(0)),
            (2, Some(1)),
        ];
        for (nch, alpha) in layouts {
            for cs in [ColorSpace::Linear, ColorSpace::Srgb] {
                let dec = Decoder::with_color_space(u8_format(nch, alpha), cs);
                // Channel c of texel k is (k·(2c + 1) + 37c) mod 256: every value in every
                // channel, in varied combinations.
                let bytes: Vec<u8> = (0..256 * 7)
                    .flat_map(|k: usize| {
                        (0..nch).map(move |c| ((k * (2 * c + 1) + 37 * c) % 256) as u8)
                    })
                    .collect();
                let mut extended = Vec::new();
                dec.extend_rgba(&bytes, &mut extended);
                for (k, px) in bytes.chunks_exact(nch).enumerate() {
                    let want = dec.rgba_general(px).map(f32::to_bits);
                    assert_eq!(dec.rgba(px).map(f32::to_bits), want, "{nch} {alpha:?} {k}");
                    assert_eq!(extended[k].map(f32::to_bits), want, "{nch} {alpha:?} {k}");
                }
            }
        }
    }

    /// RGBA8 with alpha: colour × alpha, A as u8 / 255 (linear colour: u8 / 255 too).
    #[test]
    fn rgba8_is_premultiplied() {
        let dec = Decoder::new(u8_format(4, Some(3)));
        let a = 51.0 / 255.0;
        let want = [1.0 * a, 128.0 / 255.0 * a, 0.0, a];
        assert_eq!(dec.rgba(&[255, 128, 0, 51]), want);
        let four = Decoder::new(u8_format(4, None));
        assert_eq!(four.rgba(&[255, 0, 0, 51]), [1.0, 0.0, 0.0, a]);
    }
}
