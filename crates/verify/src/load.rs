//! Loads an output directory as an engine would: the typed manifest, the KTX2 arrays through the
//! `ktx2` reader (a reader this project did not write), the tables as the raw little-endian
//! bytes a shader reads (checked against the manifest's layout through the typed records), and
//! `mesh.glb` through `gltf`. Every size is checked against the manifest before it is trusted,
//! so a writer bug shows up here or in the renders, and a hostile directory is an error, never
//! a panic or an allocation sized by an unchecked field.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use format::manifest::{
    band_edge, decode_records, page_level_offsets, page_level_sizes, ArrayEntry, BandRecord,
    BorderedPageRecord, CornerPageRecord, CornersRecord, FaceRecord, Manifest, NaiveRect,
    PageRecord, Record, TraverseRecord,
};
use format::{ArrayKind, Layout, Runtime, TexelFormat};

use super::error::{Result, VerifyError};

/// The wgpu format of a texel format (what an array is uploaded as; the block formats as
/// they are, where the adapter has BC).
pub fn wgpu_format(f: TexelFormat) -> wgpu::TextureFormat {
    match f {
        TexelFormat::R8Unorm => wgpu::TextureFormat::R8Unorm,
        TexelFormat::Rgba8Unorm => wgpu::TextureFormat::Rgba8Unorm,
        TexelFormat::Rgba8Srgb => wgpu::TextureFormat::Rgba8UnormSrgb,
        TexelFormat::Rgba16Unorm => wgpu::TextureFormat::Rgba16Unorm,
        TexelFormat::Rgba16Float => wgpu::TextureFormat::Rgba16Float,
        TexelFormat::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
        TexelFormat::Rg8Unorm => wgpu::TextureFormat::Rg8Unorm,
        TexelFormat::Rg16Float => wgpu::TextureFormat::Rg16Float,
        TexelFormat::Rg32Float => wgpu::TextureFormat::Rg32Float,
        TexelFormat::Bc1Unorm => wgpu::TextureFormat::Bc1RgbaUnorm,
        TexelFormat::Bc1Srgb => wgpu::TextureFormat::Bc1RgbaUnormSrgb,
        TexelFormat::Bc4Unorm => wgpu::TextureFormat::Bc4RUnorm,
        TexelFormat::Bc5Unorm => wgpu::TextureFormat::Bc5RgUnorm,
        TexelFormat::Bc6hUfloat => wgpu::TextureFormat::Bc6hRgbUfloat,
        TexelFormat::Bc7Unorm => wgpu::TextureFormat::Bc7RgbaUnorm,
        TexelFormat::Bc7Srgb => wgpu::TextureFormat::Bc7RgbaUnormSrgb,
    }
}

/// One texture array, every level, as read from its KTX2 file.
#[derive(Debug, Clone)]
pub struct ArrayData {
    pub entry: ArrayEntry,
    pub format: TexelFormat,
    /// Level l: all layers' level-l images, layer after layer, rows of v (row 0 = v 0).
    pub levels: Vec<Vec<u8>>,
}

impl ArrayData {
    pub fn level_dims(&self, l: usize) -> (u32, u32) {
        (
            (self.entry.width >> l).max(1),
            (self.entry.height >> l).max(1),
        )
    }
    pub fn bytes(&self) -> u64 {
        self.levels.iter().map(|l| l.len() as u64).sum()
    }
}

/// The drawable mesh of `mesh.glb`: per-face vertices with the face-frame uv and the face id.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    /// `TEXCOORD_1`, the atlas runtime's uv (empty when the glb has none).
    pub atlas_uvs: Vec<[f32; 2]>,
    /// `_FACEID` as stored (FLOAT); checked integral and below the face count.
    pub face_ids: Vec<f32>,
    pub indices: Vec<u32>,
}

impl Mesh {
    /// The face id of triangle t (its first vertex's; the loader checked all three agree).
    pub fn triangle_face(&self, t: usize) -> u32 {
        self.face_ids[self.indices[3 * t] as usize] as u32
    }
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }
}

/// A converted asset, loaded from its output directory.
pub struct Asset {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub mesh: Mesh,
    pub arrays: BTreeMap<String, ArrayData>,
    /// Raw table bytes by table name (what the shaders bind).
    pub tables: BTreeMap<String, Vec<u8>>,
    pub faces: Option<Vec<FaceRecord>>,
    pub traverse: Option<Vec<TraverseRecord>>,
    pub corners: Option<Vec<CornersRecord>>,
    pub naive_rects: Option<Vec<NaiveRect>>,
    pub bands: Option<Vec<BandRecord>>,
    /// The page tables of `--layout pages`, by table name (`pages`, `corner_pages`,
    /// `bordered_pages`).
    pub pages: BTreeMap<String, Vec<PageRecord>>,
}

/// Largest texture side or layer count the loader accepts before asking the GPU (wgpu's own
/// limits are checked again at upload).
const MAX_SIDE: u32 = 1 << 15;
const MAX_LAYERS: u32 = 1 << 16;

impl Asset {
    /// Loads everything the manifest's runtimes read.
    pub fn load(dir: &Path) -> Result<Asset> {
        let manifest = Manifest::read(dir)?;
        let mesh = read_glb(&dir.join(&manifest.mesh_file), manifest.faces)?;
        let mut arrays = BTreeMap::new();
        let mut tables = BTreeMap::new();
        for rt in &manifest.runtimes {
            for name in &rt.arrays {
                if arrays.contains_key(name) {
                    continue;
                }
                let entry = manifest.array(name).ok_or_else(|| {
                    VerifyError::file(
                        dir.join("manifest.json"),
                        format!(
                            "runtime {} lists array {name}, which is not there",
                            rt.runtime
                        ),
                    )
                })?;
                arrays.insert(name.clone(), read_array(dir, entry)?);
            }
            for name in &rt.tables {
                if tables.contains_key(name) {
                    continue;
                }
                if manifest.table(name).is_none() {
                    return Err(VerifyError::file(
                        dir.join("manifest.json"),
                        format!(
                            "runtime {} lists table {name}, which is not there",
                            rt.runtime
                        ),
                    ));
                }
                // Read once, after the manifest's layout of the table is checked against the
                // record type; these are the bytes the shaders bind.
                let bytes = match name.as_str() {
                    FaceRecord::TABLE => manifest.read_table_bytes::<FaceRecord>(dir)?,
                    TraverseRecord::TABLE => manifest.read_table_bytes::<TraverseRecord>(dir)?,
                    CornersRecord::TABLE => manifest.read_table_bytes::<CornersRecord>(dir)?,
                    NaiveRect::TABLE => manifest.read_table_bytes::<NaiveRect>(dir)?,
                    BandRecord::TABLE => manifest.read_table_bytes::<BandRecord>(dir)?,
                    PageRecord::TABLE => manifest.read_table_bytes::<PageRecord>(dir)?,
                    CornerPageRecord::TABLE => {
                        manifest.read_table_bytes::<CornerPageRecord>(dir)?
                    }
                    BorderedPageRecord::TABLE => {
                        manifest.read_table_bytes::<BorderedPageRecord>(dir)?
                    }
                    other => {
                        return Err(VerifyError::file(
                            dir.join("manifest.json"),
                            format!("table {other} is not one this verifier reads"),
                        ))
                    }
                };
                tables.insert(name.clone(), bytes);
            }
        }
        fn typed<R: Record>(tables: &BTreeMap<String, Vec<u8>>) -> Option<Vec<R>> {
            tables.get(R::TABLE).and_then(|b| decode_records::<R>(b))
        }
        let faces = typed::<FaceRecord>(&tables);
        let traverse = typed::<TraverseRecord>(&tables);
        let corners = typed::<CornersRecord>(&tables);
        let naive_rects = typed::<NaiveRect>(&tables);
        let bands = typed::<BandRecord>(&tables);
        let pages = [
            PageRecord::TABLE,
            CornerPageRecord::TABLE,
            BorderedPageRecord::TABLE,
        ]
        .into_iter()
        .filter_map(|t| {
            let b = tables.get(t)?;
            Some((t.to_string(), decode_records::<PageRecord>(b)?))
        })
        .collect();
        let asset = Asset {
            dir: dir.to_path_buf(),
            manifest,
            mesh,
            arrays,
            tables,
            faces,
            traverse,
            corners,
            naive_rects,
            bands,
            pages,
        };
        asset.check_records()?;
        asset.check_pages()?;
        Ok(asset)
    }

    fn manifest_path(&self) -> PathBuf {
        self.dir.join("manifest.json")
    }

    /// Every record's class, slice, page and rectangle points inside what was loaded, so a
    /// shader never reads out of range.
    fn check_records(&self) -> Result<()> {
        let n = self.manifest.faces as usize;
        let classes = &self.manifest.classes;
        let bad = |table: &str, i: usize, msg: String| {
            VerifyError::file(
                self.dir.join(format!("{table}.bin")),
                format!("record {i}: {msg}"),
            )
        };
        let slot = |class: u32, slice: u32| -> std::result::Result<(), String> {
            let c = classes
                .get(class as usize)
                .ok_or_else(|| format!("class {class} of {}", classes.len()))?;
            if slice >= c.slices {
                return Err(format!("slice {slice} of class {class}'s {}", c.slices));
            }
            Ok(())
        };
        let count = |table: &str, len: usize| {
            if len != n {
                Err(VerifyError::file(
                    self.dir.join(format!("{table}.bin")),
                    format!("{len} records for {n} faces"),
                ))
            } else {
                Ok(())
            }
        };
        if let Some(t) = &self.faces {
            count("faces", t.len())?;
            for (i, r) in t.iter().enumerate() {
                slot(r.class, r.slice).map_err(|m| bad("faces", i, m))?;
            }
        }
        if let Some(t) = &self.traverse {
            count("traverse", t.len())?;
            for (i, r) in t.iter().enumerate() {
                slot(r.class, r.slice).map_err(|m| bad("traverse", i, m))?;
                for (e, x) in r.edges.iter().enumerate() {
                    if x.face < 0 {
                        continue;
                    }
                    if x.face as usize >= n {
                        return Err(bad("traverse", i, format!("edge {e}: face {}", x.face)));
                    }
                    slot(x.class as u32, x.slice)
                        .map_err(|m| bad("traverse", i, format!("edge {e}: {m}")))?;
                }
            }
        }
        if let Some(t) = &self.corners {
            count("corners", t.len())?;
            for (i, r) in t.iter().enumerate() {
                for (c, x) in r.corners.iter().enumerate() {
                    if x.face < 0 {
                        continue;
                    }
                    if x.face as usize >= n || x.corner > 3 {
                        return Err(bad("corners", i, format!("corner {c}: face {}", x.face)));
                    }
                    slot(x.class as u32, x.slice)
                        .map_err(|m| bad("corners", i, format!("corner {c}: {m}")))?;
                }
            }
        }
        if let Some(t) = &self.bands {
            count("bands", t.len())?;
            let samples = self
                .band_array()
                .map_or(0, |a| a.entry.width as u64 * a.entry.height as u64);
            for (i, r) in t.iter().enumerate() {
                slot(r.class, r.slice).map_err(|m| bad("bands", i, m))?;
                for (e, &x) in r.edges.iter().enumerate() {
                    let (first, log2n, mode) = band_edge::unpack(x);
                    if mode == band_edge::NONE {
                        continue;
                    }
                    if mode > 5 || first as u64 + (1u64 << log2n) + 1 > samples {
                        return Err(bad(
                            "bands",
                            i,
                            format!(
                                "edge {e}: chain of {} samples from {first} (mode {mode}) is \
                                 not inside the band array's {samples}",
                                (1u64 << log2n) + 1
                            ),
                        ));
                    }
                }
            }
        }
        if let Some(t) = &self.naive_rects {
            count("naive_rects", t.len())?;
            let p = self.manifest.naive_page_size.ok_or_else(|| {
                VerifyError::file(self.manifest_path(), "naive_rects without naive_page_size")
            })?;
            for (i, r) in t.iter().enumerate() {
                let inside = r.x.checked_add(r.w).is_some_and(|x| x <= p)
                    && r.y.checked_add(r.h).is_some_and(|y| y <= p)
                    && r.w > 0
                    && r.h > 0;
                if !inside {
                    return Err(bad(
                        "naive_rects",
                        i,
                        format!("rectangle {r:?} is not inside the {p}x{p} page"),
                    ));
                }
                if self.page_array(r.page).is_none() && !self.naive_layer(r.page) {
                    return Err(bad(
                        "naive_rects",
                        i,
                        format!("page {} has no array", r.page),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether `page` is a layer of the naive runtime's one array of pages (`--layout pages`).
    fn naive_layer(&self, page: u32) -> bool {
        self.runtime_pages(Runtime::Naive)
            .is_some_and(|(a, _)| a.entry.kind == ArrayKind::NaivePages && page < a.entry.layers)
    }

    /// A runtime converted with `--layout pages`: its page array and its page table (`None`
    /// for naive, whose rectangles are `naive_rects`). `None` for the class layout.
    pub fn runtime_pages(&self, runtime: Runtime) -> Option<(&ArrayData, Option<&str>)> {
        let rt = self.manifest.runtime(runtime)?;
        if rt.layout != Layout::Pages {
            return None;
        }
        let array = rt
            .arrays
            .iter()
            .filter_map(|a| self.arrays.get(a))
            .find(|a| a.entry.kind.is_pages())?;
        let table = rt
            .tables
            .iter()
            .map(String::as_str)
            .find(|t| self.pages.contains_key(*t));
        Some((array, table))
    }

    /// Every page record lies inside its runtime's page array: its layer, and its levels'
    /// rectangle (level 0 and its other levels in a row under it or a column beside it, at
    /// the array kind's level sizes), so no lookup, clamped to a level's rectangle, reads
    /// outside the texture.
    fn check_pages(&self) -> Result<()> {
        let n = self.manifest.faces as usize;
        for rt in &self.manifest.runtimes {
            if rt.layout != Layout::Pages
                || rt.runtime == Runtime::Naive
                || rt.runtime == Runtime::Atlas
            {
                continue;
            }
            let Some((array, Some(table))) = self.runtime_pages(rt.runtime) else {
                return Err(VerifyError::file(
                    self.manifest_path(),
                    format!(
                        "runtime {} (layout pages) has no page array and page table",
                        rt.runtime
                    ),
                ));
            };
            let records = &self.pages[table];
            if records.len() != n {
                return Err(VerifyError::file(
                    self.dir.join(format!("{table}.bin")),
                    format!("{} records for {n} faces", records.len()),
                ));
            }
            let e = &array.entry;
            let extra = match e.kind {
                ArrayKind::CornerPages => 1,
                ArrayKind::BorderedPages => 2,
                _ => 0,
            };
            for (i, r) in records.iter().enumerate() {
                let bad = |msg: String| {
                    VerifyError::file(
                        self.dir.join(format!("{table}.bin")),
                        format!("record {i}: {msg}"),
                    )
                };
                if r.ulog2 > 15 || r.vlog2 > 15 || r.levels == 0 || r.levels > 17 {
                    return Err(bad(format!(
                        "resolution 2^{} x 2^{} with {} levels",
                        r.ulog2, r.vlog2, r.levels
                    )));
                }
                if r.layer as u32 >= e.layers {
                    return Err(bad(format!("layer {} of {}", r.layer, e.layers)));
                }
                let side = |log2: u8| (1usize << log2) + extra;
                let sizes = page_level_sizes(side(r.ulog2), side(r.vlog2), r.levels as u32);
                let (w, h) = page_level_offsets(&sizes).1;
                if r.x as usize + w > e.width as usize || r.y as usize + h > e.height as usize {
                    return Err(bad(format!(
                        "its {w}x{h} rectangle at ({}, {}) is not inside the {}x{} page",
                        r.x, r.y, e.width, e.height
                    )));
                }
            }
        }
        Ok(())
    }

    /// The naive runtime's page array `page` ([`Manifest::naive_pages`]).
    pub fn page_array(&self, page: u32) -> Option<&ArrayData> {
        let entry = *self.manifest.naive_pages().get(page as usize)?;
        self.arrays.get(&entry.name)
    }

    /// The banded runtime's band array (its edge functions).
    pub fn band_array(&self) -> Option<&ArrayData> {
        let rt = self.manifest.runtime(Runtime::Banded)?;
        rt.arrays
            .iter()
            .filter_map(|a| self.arrays.get(a))
            .find(|a| a.entry.kind == ArrayKind::Band)
    }

    /// The atlas runtime's one array.
    pub fn atlas_array(&self) -> Option<&ArrayData> {
        let rt = self.manifest.runtime(Runtime::Atlas)?;
        rt.arrays
            .iter()
            .filter_map(|a| self.arrays.get(a))
            .find(|a| a.entry.kind == ArrayKind::Atlas)
    }

    /// The arrays of `runtime` of kind `kind` by class index.
    pub fn class_arrays(&self, runtime: Runtime, kind: ArrayKind) -> Result<Vec<&ArrayData>> {
        let rt = self.manifest.runtime(runtime).ok_or_else(|| {
            VerifyError::Usage(format!(
                "{} was not converted for runtime {runtime} (it has {})",
                self.dir.display(),
                self.manifest
                    .runtimes
                    .iter()
                    .map(|r| r.runtime.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        let mut out: Vec<Option<&ArrayData>> = vec![None; self.manifest.classes.len()];
        for a in rt.arrays.iter().filter_map(|a| self.arrays.get(a)) {
            if a.entry.kind != kind {
                continue;
            }
            let c = a.entry.class.ok_or_else(|| {
                VerifyError::file(
                    self.manifest_path(),
                    format!("array {} has no class", a.entry.name),
                )
            })? as usize;
            let Some(slot) = out.get_mut(c) else {
                return Err(VerifyError::file(
                    self.manifest_path(),
                    format!("array {}: class {c} out of range", a.entry.name),
                ));
            };
            *slot = Some(a);
        }
        out.into_iter()
            .enumerate()
            .map(|(c, a)| {
                a.ok_or_else(|| {
                    VerifyError::file(
                        self.manifest_path(),
                        format!("runtime {runtime} has no {kind} array for class {c}"),
                    )
                })
            })
            .collect()
    }
}

/// Largest texel payload of one array the verifier loads (4 GiB), and of `mesh.glb`.
const MAX_ARRAY_BYTES: u64 = 1 << 32;
const MAX_GLB_BYTES: u64 = 1 << 32;
/// Bytes of a KTX2 file beyond its level data: header and indices, data format descriptor,
/// key/value data, level alignment padding.
const KTX2_OVERHEAD: u64 = 1 << 20;

/// Reads a regular file whose length must lie in `min..=max` (checked before reading, so a
/// device file or an oversized file is an error, not an unbounded read).
fn read_sized(path: &Path, min: u64, max: u64) -> Result<Vec<u8>> {
    let bad = |msg: String| VerifyError::file(path, msg);
    let meta = std::fs::metadata(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(bad("not a regular file".into()));
    }
    let len = meta.len();
    if len < min || len > max {
        return Err(bad(if min == max {
            format!("{len} bytes, the manifest says {min}")
        } else {
            format!("{len} bytes, outside the {min}..={max} its manifest entry allows")
        }));
    }
    std::fs::read(path).map_err(|e| bad(format!("cannot read: {e}")))
}

/// Refuses what the `ktx2` reader (0.5) would panic on rather than report: a basic data format
/// descriptor block whose texel block dimension byte is 255 (it adds 1 to the byte unchecked).
/// The descriptor blocks are walked as that reader walks them; anything else malformed is left
/// to it, which reports it.
fn ktx2_precheck(bytes: &[u8]) -> std::result::Result<(), String> {
    let le32 = |o: usize| {
        bytes
            .get(o..o + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(off), Some(len)) = (le32(48), le32(52)) else {
        return Ok(());
    };
    let (off, len) = (off as usize, len as usize);
    let Some(mut data) = off
        .checked_add(4)
        .zip(off.checked_add(len))
        .and_then(|(a, b)| bytes.get(a..b))
    else {
        return Ok(());
    };
    let mut block = 0;
    while data.len() >= 8 {
        let word = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
        let version = u16::from_le_bytes([data[4], data[5]]);
        let size = u16::from_le_bytes([data[6], data[7]]) as usize;
        if size < 8 || size > data.len() {
            return Ok(());
        }
        let basic = word & 0x1_ffff == 0 && word >> 17 == 0 && version == 2;
        if let Some(dims) = data.get(12..16).filter(|_| basic && size >= 16) {
            if let Some(d) = dims.iter().position(|&d| d == u8::MAX) {
                return Err(format!(
                    "data format descriptor block {block}: texel block dimension {d} is 256 \
                     texels, more than a KTX2 reader takes"
                ));
            }
        }
        data = &data[size..];
        block += 1;
    }
    Ok(())
}

/// Reads one KTX2 array and checks it against its manifest entry.
fn read_array(dir: &Path, entry: &ArrayEntry) -> Result<ArrayData> {
    let file = entry
        .files
        .first()
        .map(|f| f.file.as_str())
        .ok_or_else(|| {
            VerifyError::file(
                dir.join("manifest.json"),
                format!("array {} lists no file", entry.name),
            )
        })?;
    let path = dir.join(file);
    if !file.ends_with(".ktx2") {
        return Err(VerifyError::file(
            &path,
            "not a KTX2 file: the verifier reads --format ktx2 outputs",
        ));
    }
    let bad = |msg: String| VerifyError::file(&path, msg);
    let format = entry.format;
    // The 16-bit unorm format is the KTX2 writer's, never the converter's, and no runtime
    // samples it.
    if format == TexelFormat::Rgba16Unorm {
        return Err(bad(format!(
            "array format {format}: the runtimes sample none"
        )));
    }
    if entry.width == 0
        || entry.height == 0
        || entry.layers == 0
        || entry.width > MAX_SIDE
        || entry.height > MAX_SIDE
        || entry.layers > MAX_LAYERS
    {
        return Err(bad(format!(
            "manifest size {}x{}x{} is out of range",
            entry.width, entry.height, entry.layers
        )));
    }
    let full = 32 - entry.width.max(entry.height).leading_zeros();
    if entry.levels == 0 || entry.levels > full {
        return Err(bad(format!(
            "{} levels for {}x{}",
            entry.levels, entry.width, entry.height
        )));
    }
    // A compressed array: level 0 in whole blocks (what a GPU accepts), and the used size
    // (what the runtimes sample) inside it.
    let b = format.block_side();
    if entry.compressed != format.is_block_compressed()
        || !entry.width.is_multiple_of(b)
        || !entry.height.is_multiple_of(b)
    {
        return Err(bad(format!(
            "format {} with compressed {} and size {}x{}: a block format needs whole {b}x{b} blocks and compressed true",
            entry.format, entry.compressed, entry.width, entry.height
        )));
    }
    let (uw, uh) = entry.used_size();
    if uw == 0 || uh == 0 || uw > entry.width || uh > entry.height {
        return Err(bad(format!(
            "used size {uw}x{uh} is not inside the {}x{} texture",
            entry.width, entry.height
        )));
    }
    let payload: u64 = (0..entry.levels)
        .map(|l| {
            format.image_bytes((entry.width >> l).max(1), (entry.height >> l).max(1))
                * entry.layers as u64
        })
        .sum();
    if payload > MAX_ARRAY_BYTES {
        return Err(bad(format!(
            "{payload} bytes of texels, above the verifier's {MAX_ARRAY_BYTES}"
        )));
    }
    // A KTX2 file holds at most the payload plus its header, indices, data format descriptor
    // and key/value data, and the level alignment.
    let bytes = read_sized(&path, 80, payload + KTX2_OVERHEAD)?;
    ktx2_precheck(&bytes).map_err(|m| bad(format!("not KTX2: {m}")))?;
    let reader = ktx2::Reader::new(&bytes[..]).map_err(|e| bad(format!("not KTX2: {e}")))?;
    let h = reader.header();
    let vk = h.format.map(|f| f.value()).unwrap_or(0);
    if vk != format.vk_format() {
        return Err(bad(format!(
            "vkFormat {vk}, the manifest says {} ({})",
            entry.format,
            format.vk_format()
        )));
    }
    let layers = h.layer_count.max(1);
    if (h.pixel_width, h.pixel_height, layers, h.level_count.max(1))
        != (entry.width, entry.height, entry.layers, entry.levels)
        || h.pixel_depth != 0
        || h.face_count != 1
    {
        return Err(bad(format!(
            "header {}x{} x {} layers, {} levels (depth {}, faces {}); the manifest says {}x{} x {}, {}",
            h.pixel_width,
            h.pixel_height,
            layers,
            h.level_count,
            h.pixel_depth,
            h.face_count,
            entry.width,
            entry.height,
            entry.layers,
            entry.levels
        )));
    }
    let mut levels = Vec::with_capacity(entry.levels as usize);
    for (l, level) in reader.levels().enumerate() {
        let (w, hh) = (
            (entry.width >> l).max(1) as u64,
            (entry.height >> l).max(1) as u64,
        );
        let want = format.image_bytes(w as u32, hh as u32) * entry.layers as u64;
        let data = match h.supercompression_scheme {
            None => level.data.to_vec(),
            Some(ktx2::SupercompressionScheme::Zstandard) => {
                if level.uncompressed_byte_length != want {
                    return Err(bad(format!(
                        "level {l}: {} bytes uncompressed, {want} expected",
                        level.uncompressed_byte_length
                    )));
                }
                // Streamed through a reader that stops one byte past the expected size: the
                // memory follows the data, not a field.
                use std::io::Read;
                let mut out = Vec::new();
                zstd::stream::read::Decoder::new(level.data)
                    .map_err(|e| bad(format!("level {l}: zstd: {e}")))?
                    .take(want + 1)
                    .read_to_end(&mut out)
                    .map_err(|e| bad(format!("level {l}: zstd: {e}")))?;
                out
            }
            Some(s) => return Err(bad(format!("unsupported supercompression {s:?}"))),
        };
        if data.len() as u64 != want {
            return Err(bad(format!(
                "level {l}: {} bytes, {want} expected for {w}x{hh} x {} layers",
                data.len(),
                entry.layers
            )));
        }
        levels.push(data);
    }
    Ok(ArrayData {
        entry: entry.clone(),
        format,
        levels,
    })
}

/// What gltf 1.4's primitive reader takes on trust and reaches `unreachable!()` on, which its
/// validation lets through (found by the verify_outdir fuzz target: `indices` naming the FLOAT
/// POSITION accessor): indices of another type than U8, U16 or U32, and texture coordinates of
/// another than U8, U16 or FLOAT.
fn check_reader_types(prim: &gltf::Primitive) -> std::result::Result<(), String> {
    use gltf::accessor::{DataType, Dimensions};
    if let Some(a) = prim.indices() {
        let t = a.data_type();
        if !matches!(t, DataType::U8 | DataType::U16 | DataType::U32)
            || a.dimensions() != Dimensions::Scalar
        {
            return Err(format!(
                "the indices are accessor {}, {t:?} {:?}, not an unsigned integer SCALAR",
                a.index(),
                a.dimensions()
            ));
        }
    }
    for (semantic, a) in prim.attributes() {
        let (t, d) = (a.data_type(), a.dimensions());
        // What gltf's reader assumes of them (it reaches `unreachable!()` otherwise).
        let bad = match semantic {
            gltf::Semantic::Positions => !(t == DataType::F32 && d == Dimensions::Vec3),
            gltf::Semantic::TexCoords(_) => {
                !matches!(t, DataType::U8 | DataType::U16 | DataType::F32) || d != Dimensions::Vec2
            }
            _ => false,
        };
        if bad {
            return Err(format!(
                "{semantic:?} is accessor {}, {t:?} {d:?}, not what glTF allows for it",
                a.index()
            ));
        }
    }
    Ok(())
}

/// Reads `mesh.glb`: one triangle primitive with POSITION, TEXCOORD_0 and `_FACEID`.
fn read_glb(path: &Path, faces: u32) -> Result<Mesh> {
    let bad = |msg: String| VerifyError::file(path, msg);
    let bytes = read_sized(path, 12, MAX_GLB_BYTES)?;
    // What the gltf crate would panic on is an error here (mesh::gltf::precheck).
    mesh::gltf::precheck(&bytes).map_err(|m| bad(format!("glTF: {m}")))?;
    // Buffers only: images (which the verifier never uses) are not decoded.
    let gltf::Gltf {
        document: doc,
        blob,
    } = gltf::Gltf::from_slice(&bytes).map_err(|e| bad(format!("glTF: {e}")))?;
    let buffers =
        gltf::import_buffers(&doc, None, blob).map_err(|e| bad(format!("glTF buffers: {e}")))?;
    let mut mesh = Mesh::default();
    for m in doc.meshes() {
        for prim in m.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                return Err(bad(format!(
                    "primitive mode {:?}, not triangles",
                    prim.mode()
                )));
            }
            check_reader_types(&prim).map_err(|m| bad(format!("glTF: {m}")))?;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let base = mesh.positions.len() as u32;
            let pos: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| bad("no POSITION".into()))?
                .collect();
            let uv: Vec<[f32; 2]> = reader
                .read_tex_coords(0)
                .ok_or_else(|| bad("no TEXCOORD_0 (face-frame uv)".into()))?
                .into_f32()
                .collect();
            let uv1: Option<Vec<[f32; 2]>> =
                reader.read_tex_coords(1).map(|t| t.into_f32().collect());
            let acc = prim
                .attributes()
                .find(|(s, _)| *s == gltf::Semantic::Extras("FACEID".into()))
                .map(|(_, a)| a)
                .ok_or_else(|| bad("no _FACEID attribute".into()))?;
            if acc.data_type() != gltf::accessor::DataType::F32
                || acc.dimensions() != gltf::accessor::Dimensions::Scalar
            {
                return Err(bad("_FACEID is not a FLOAT SCALAR".into()));
            }
            let ids: Vec<f32> =
                gltf::accessor::Iter::<f32>::new(acc, |b| buffers.get(b.index()).map(|d| &d.0[..]))
                    .ok_or_else(|| bad("_FACEID cannot be read".into()))?
                    .collect();
            if uv.len() != pos.len() || ids.len() != pos.len() {
                return Err(bad(format!(
                    "{} positions, {} uvs, {} face ids",
                    pos.len(),
                    uv.len(),
                    ids.len()
                )));
            }
            if let Some(id) = ids
                .iter()
                .find(|&&f| !(f >= 0.0 && f < faces as f32 && f.fract() == 0.0))
            {
                return Err(bad(format!("_FACEID {id} is not a face id below {faces}")));
            }
            let idx: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..pos.len() as u32).collect(),
            };
            if !idx.len().is_multiple_of(3) {
                return Err(bad(format!("{} indices, not whole triangles", idx.len())));
            }
            if let Some(i) = idx.iter().find(|&&i| i as usize >= pos.len()) {
                return Err(bad(format!("index {i} past {} vertices", pos.len())));
            }
            for t in idx.chunks_exact(3) {
                if ids[t[0] as usize] != ids[t[1] as usize]
                    || ids[t[0] as usize] != ids[t[2] as usize]
                {
                    return Err(bad(format!(
                        "a triangle's vertices carry face ids {}, {}, {}",
                        ids[t[0] as usize], ids[t[1] as usize], ids[t[2] as usize]
                    )));
                }
            }
            if let Some(a) = &uv1 {
                if a.len() != pos.len() || mesh.atlas_uvs.len() != mesh.positions.len() {
                    return Err(bad(format!(
                        "{} TEXCOORD_1 for {} positions (on every primitive or none)",
                        a.len(),
                        pos.len()
                    )));
                }
            } else if !mesh.atlas_uvs.is_empty() {
                return Err(bad("TEXCOORD_1 on some primitives only".into()));
            }
            mesh.indices.extend(idx.iter().map(|i| i + base));
            mesh.positions.extend(pos);
            mesh.uvs.extend(uv);
            mesh.atlas_uvs.extend(uv1.unwrap_or_default());
            mesh.face_ids.extend(ids);
        }
    }
    if mesh.indices.is_empty() {
        return Err(bad("no triangles".into()));
    }
    Ok(mesh)
}
