//! Output stage, **the on-disk contract** (DESIGN §5): `manifest.json` and the table records
//! as typed structs, in one place — written by the converter, read by the verifier and the
//! tests — as Ptex keeps its on-disk structs in one header. A change to a field here changes
//! the writer and every reader at once; a reader of an older or newer output fails with an
//! error that names the file instead of reading the wrong bytes.
//!
//! * [`Manifest`]: the JSON document. [`Manifest::to_json`] gives the bytes the converter
//!   writes (keys sorted at every level, so the bytes depend on the values only);
//!   [`Manifest::read`] parses and validates one, never panicking on a hostile file.
//! * [`Record`]: a fixed-layout little-endian table record ([`FaceRecord`],
//!   [`TraverseRecord`], [`CornersRecord`], [`NaiveRect`]); its layout ([`Record::fields`]) is
//!   what the manifest lists, and [`Manifest::read_table`] refuses a file whose listed layout is
//!   not the record's.

use std::io::Read;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::vocab::{
    ArrayKind, BcQuality, ColorSpace, Compression, Coverage, DataType, FloatFormat, InputRole,
    MeshOrigin, OutputFormat, Reconstruction, Runtime, TexelFormat,
};
pub use crate::vocab::{Endianness, FieldType};

/// Version of the manifest's schema; bumped on any incompatible change.
pub const MANIFEST_VERSION: u32 = 1;
/// The manifest's file name in the output directory.
pub const MANIFEST_FILE: &str = "manifest.json";
/// The manifest's `format` string.
pub const MANIFEST_FORMAT: &str = "ptexpack-manifest";
/// Largest manifest [`Manifest::read`] accepts. A real one holds a few entries per resolution
/// class (at most 16 × 16 classes) and is well under a megabyte; the cap keeps a hostile file
/// from taking all memory.
pub const MAX_MANIFEST_BYTES: u64 = 64 << 20;

/// Which program wrote the output.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tool {
    pub name: String,
    pub version: String,
}

impl Tool {
    /// This build of ptexpack.
    pub fn current() -> Self {
        Self {
            name: "ptexpack".to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }
}

/// One input file, by name and content hash: the same inputs give the same manifest from any
/// working directory, and a user can check the hash with `sha256sum`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Input {
    /// "ptex", "faces" (per-face images, `convert --faces DIR`), "mesh" or "views" (the
    /// VIEWS.json of a view budget).
    pub role: InputRole,
    /// The file (or, for "faces", directory) name only.
    pub file: String,
    /// Lower-case hex SHA-256 of the file's bytes; for "faces", of the text `NAME\0SHA256\n`
    /// per file of the directory (face images in id order, then `faces.json`).
    pub sha256: String,
}

/// The source's texels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Source {
    /// "uint8", "uint16", "float16", "float32".
    pub data_type: DataType,
    pub channels: u32,
    /// Index of the real alpha channel, if there is one.
    pub alpha_channel: Option<u32>,
}

/// The conversion options that shaped the output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestSettings {
    pub runtimes: Vec<Runtime>,
    pub max_res: Option<u32>,
    pub texel_density: Option<f64>,
    /// The view budget's texels per pixel and sampler anisotropy (`--views`; the views file
    /// itself is the "views" input). Missing in manifests written before the view budget.
    #[serde(default)]
    pub texels_per_pixel: Option<f64>,
    #[serde(default)]
    pub anisotropy: Option<u32>,
    pub mip_levels: Option<u32>,
    pub reconstruction: Reconstruction,
    pub zstd: Option<i32>,
    pub color_space: ColorSpace,
    /// Storage of 16-bit and float sources ("f16", "f32") and the texture container ("ktx2",
    /// "png"): they shape the files too, so an incremental run compares them. Missing in
    /// manifests written before they were recorded (such an output is reconverted).
    #[serde(default)]
    pub float: Option<FloatFormat>,
    #[serde(default)]
    pub container: Option<OutputFormat>,
    /// Block compression (`--compress`: "none", "bc7", …) and the encoder effort
    /// (`--bc-quality`), with the agreement passes; missing before compression existed.
    #[serde(default)]
    pub compress: Option<Compression>,
    #[serde(default)]
    pub bc_quality: Option<BcQuality>,
    #[serde(default)]
    pub bc_agree_passes: Option<u32>,
    /// Texels between the atlas runtime's charts (only with that runtime).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atlas_padding: Option<u32>,
    /// `--layout` (absent: classes).
    #[serde(default, skip_serializing_if = "crate::vocab::Layout::is_classes")]
    pub layout: crate::vocab::Layout,
}

/// The conventional atlas (runtime `atlas`): one array, sampled with mesh.glb's TEXCOORD_1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AtlasEntry {
    pub width: u32,
    pub height: u32,
    pub charts: u32,
    /// Texels between charts.
    pub padding: u32,
    /// Atlas texels per world unit: the planned Ptex faces' √(texels / area).
    pub texels_per_unit: f32,
    /// Share of level 0's texels that no chart covers (padding and gaps; dilated from the
    /// charts in the file).
    pub empty_share: f64,
}

/// One resolution class: the faces stored in one texture array per runtime.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassEntry {
    /// Its position in [`Manifest::classes`] (what arrays and records call `class`).
    pub index: u32,
    pub ulog2: u32,
    pub vlog2: u32,
    /// Faces in the class (one array layer each).
    pub slices: u32,
    /// Mip levels of the cell-centred (2^u × 2^v) arrays.
    pub levels: u32,
    /// Mip levels of the corner-sampled ((2^u+1) × (2^v+1)) arrays.
    pub corner_levels: u32,
    /// Mip levels of the bordered ((2^u+2) × (2^v+2)) arrays.
    pub bordered_levels: u32,
}

/// One file of an array (KTX2: one per array; debug images: one per level).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileRef {
    pub file: String,
    /// Bytes of the file on disk.
    pub file_bytes: Option<u64>,
    /// Texel bytes it holds, uncompressed.
    pub payload_bytes: Option<u64>,
}

/// One texture array.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArrayEntry {
    /// File stem, unique within the output.
    pub name: String,
    /// "corner", "cell", "bordered", "corner-one", "cell-one", "page", "atlas".
    pub kind: ArrayKind,
    /// What it holds, in words ([`ArrayKind::holds`]).
    pub holds: String,
    /// Resolution class (`None` for naive pages).
    pub class: Option<u32>,
    /// "rgba8unorm", "rgba8srgb", "rgba16float", "rgba32float", "r8unorm", the grey
    /// two-channel formats, the block formats ([`TexelFormat`]).
    pub format: TexelFormat,
    pub width: u32,
    pub height: u32,
    pub layers: u32,
    pub levels: u32,
    pub corner_sampled: bool,
    pub premultiplied_alpha: bool,
    /// Bytes of every level and layer as stored for the GPU (texels, or the blocks of a
    /// compressed array).
    pub payload_bytes: u64,
    pub files: Vec<FileRef>,
    /// True for the block-compressed formats (`bc*`); `width` × `height` is then the padded
    /// size (multiples of 4) and `used_width` × `used_height` what the runtimes sample.
    #[serde(default)]
    pub compressed: bool,
    #[serde(default)]
    pub used_width: Option<u32>,
    #[serde(default)]
    pub used_height: Option<u32>,
}

impl ArrayEntry {
    /// The level-0 size the runtimes sample (the used size; without padding `width` ×
    /// `height`).
    pub fn used_size(&self) -> (u32, u32) {
        (
            self.used_width.unwrap_or(self.width),
            self.used_height.unwrap_or(self.height),
        )
    }
}

/// Mismatch of shared boundary samples, in storage steps (1/255 of the 8-bit range).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MismatchEntry {
    pub max: f64,
    pub mean: f64,
    /// Edge samples or vertices measured.
    pub count: u64,
}

/// The boundary agreement of the compressed corner-sampled arrays (decoded level 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundaryEntry {
    /// After plain per-face encoding.
    pub plain_edges: MismatchEntry,
    pub plain_vertices: MismatchEntry,
    /// After the agreement passes (what the files hold).
    pub edges: MismatchEntry,
    pub vertices: MismatchEntry,
    pub passes: u32,
    /// Passes run (they stop once no block improves).
    pub passes_run: u32,
}

/// How the arrays were block-compressed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompressionEntry {
    /// `--compress` as given ("auto", "bc7", …).
    pub mode: Compression,
    pub quality: BcQuality,
    /// Arrays stored compressed, and those left as they are.
    pub compressed_arrays: u32,
    pub uncompressed_arrays: u32,
    /// `None` where no corner-sampled array was compressed.
    pub boundary: Option<BoundaryEntry>,
}

/// One field of a table record.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FieldEntry {
    pub name: String,
    /// "u8", "u16", "u32", "i32".
    #[serde(rename = "type")]
    pub ty: FieldType,
    /// Byte offset in the record.
    pub offset: u32,
}

/// One table file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TableEntry {
    /// [`Record::TABLE`].
    pub name: String,
    pub file: String,
    pub records: u32,
    pub record_size: u32,
    /// "little".
    pub endianness: Endianness,
    pub fields: Vec<FieldEntry>,
    pub payload_bytes: u64,
    /// What the records mean, in words.
    pub notes: String,
}

/// What one runtime reads.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RuntimeEntry {
    pub runtime: Runtime,
    /// How its faces lie in its arrays; absent: `classes`.
    #[serde(default, skip_serializing_if = "crate::vocab::Layout::is_classes")]
    pub layout: crate::vocab::Layout,
    /// Array names ([`ArrayEntry::name`]).
    pub arrays: Vec<String>,
    /// Table names ([`TableEntry::name`]).
    pub tables: Vec<String>,
}

/// Memory of one runtime's data. (The field order is that of the `--report` JSON, which
/// serializes this struct directly.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Memory {
    pub runtime: Runtime,
    /// All texel bytes (every array, level and slice) the runtime reads.
    pub texel_bytes: u64,
    pub table_bytes: u64,
    /// Parts of texel_bytes: level 0 of the faces' own texels, the border / corner-sample /
    /// page padding beyond them, the mip levels, and the coverage ("one") arrays.
    pub face_bytes: u64,
    pub border_padding_bytes: u64,
    pub mip_bytes: u64,
    pub coverage_bytes: u64,
    pub border_padding_share: f64,
    pub mip_share: f64,
}

/// What one budgeting step bought, in texel bytes of the cell-centred layout with its mips.
/// The manifest's own copy of `plan::Saving`, so that the contract does not depend on the
/// planner's types.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Saving {
    pub what: String,
    pub faces_changed: u64,
    pub bytes_before: u64,
    pub bytes_after: u64,
}

/// `manifest.json` (DESIGN §5): everything a runtime loader needs to find and read the files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// [`MANIFEST_VERSION`].
    pub version: u32,
    pub tool: Tool,
    pub inputs: Vec<Input>,
    /// Where the mesh came from: "file" or "ptex meta data".
    pub mesh: MeshOrigin,
    pub faces: u32,
    pub source: Source,
    pub settings: ManifestSettings,
    /// Of the colour channels (R, G, B) of 8-bit arrays; alpha, coverage and the one-arrays
    /// are linear in every case.
    pub color_space: ColorSpace,
    pub texel_format: TexelFormat,
    /// "alpha" (coverage in A; in G of the two-channel grey formats) or "one-arrays" (A, or
    /// G, holds a real alpha; coverage in the one-arrays).
    pub coverage: Coverage,
    pub mesh_file: String,
    pub classes: Vec<ClassEntry>,
    pub arrays: Vec<ArrayEntry>,
    pub tables: Vec<TableEntry>,
    pub runtimes: Vec<RuntimeEntry>,
    /// Naive atlas page size (texels per side); `None` without the naive runtime.
    pub naive_page_size: Option<u32>,
    /// The atlas runtime's unwrap; `None` without it (and in manifests before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atlas: Option<AtlasEntry>,
    pub memory: Vec<Memory>,
    pub savings: Vec<Saving>,
    /// Block compression (`None`: the arrays hold texels).
    #[serde(default)]
    pub compression: Option<CompressionEntry>,
}

/// A manifest or table that cannot be read, or does not hold together. Every variant names the
/// file it concerns (`path`).
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("{}: {what}: {source}", path.display())]
    Io {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {bytes} bytes, over the limit of {limit} bytes for a manifest", path.display())]
    TooLarge {
        path: PathBuf,
        bytes: u64,
        limit: u64,
    },
    /// Not JSON, or JSON that is not a manifest; `field` is where it failed ("" at the top).
    #[error("{}: {}{source}", path.display(), if field.is_empty() || field == "." { String::new() } else { format!("{field}: ") })]
    Json {
        path: PathBuf,
        field: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{}: format is {found}, not \"{MANIFEST_FORMAT}\" (not a ptexpack manifest)", path.display())]
    Format { path: PathBuf, found: String },
    #[error("{}: manifest version {found}; this reader reads version {MANIFEST_VERSION}", path.display())]
    Version { path: PathBuf, found: String },
    /// Parses, but does not hold together.
    #[error("{}: {what}", path.display())]
    Invalid { path: PathBuf, what: String },
    /// [`Manifest::read_table`] was asked for a table the manifest does not list.
    #[error("{}: no table \"{table}\" is listed", path.display())]
    MissingTable { path: PathBuf, table: &'static str },
    /// The manifest's layout of a table is not the record type's.
    #[error("{}: table \"{table}\": the listed layout is not this reader's: {what}", path.display())]
    Layout {
        path: PathBuf,
        table: String,
        what: String,
    },
    /// A table file's length is not records × record_size.
    #[error("{}: {found} bytes, but the manifest lists {records} records of {record_size} bytes", path.display())]
    TableLength {
        path: PathBuf,
        found: u64,
        records: u32,
        record_size: u32,
    },
}

impl ManifestError {
    /// The file this error concerns.
    pub fn path(&self) -> &Path {
        match self {
            Self::Io { path, .. }
            | Self::TooLarge { path, .. }
            | Self::Json { path, .. }
            | Self::Format { path, .. }
            | Self::Version { path, .. }
            | Self::Invalid { path, .. }
            | Self::MissingTable { path, .. }
            | Self::Layout { path, .. }
            | Self::TableLength { path, .. } => path,
        }
    }
}

/// A name a manifest may give a file in (or next to) the output directory: a plain file name,
/// so that a hostile manifest cannot send a reader outside the directory.
#[doc(hidden)] // pub for the tests (tests/it/records.rs), not an API
pub fn plain_name(s: &str) -> bool {
    !s.is_empty() && s != "." && s != ".." && !s.contains(['/', '\\', '\0'])
}

/// Reads `path` whole, refusing more than `limit` bytes (checked while reading too: the file
/// may grow, or be a pipe).
fn read_capped(path: &Path, limit: u64) -> Result<Vec<u8>, ManifestError> {
    let io = |what, source| ManifestError::Io {
        path: path.to_path_buf(),
        what,
        source,
    };
    let file = std::fs::File::open(path).map_err(|e| io("cannot open", e))?;
    let len = file.metadata().map_err(|e| io("cannot read", e))?.len();
    if len > limit {
        return Err(ManifestError::TooLarge {
            path: path.to_path_buf(),
            bytes: len,
            limit,
        });
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| io("cannot read", e))?;
    if bytes.len() as u64 > limit {
        return Err(ManifestError::TooLarge {
            path: path.to_path_buf(),
            bytes: bytes.len() as u64,
            limit,
        });
    }
    Ok(bytes)
}

impl Manifest {
    /// Reads and validates `DIR/manifest.json` ([`Manifest::parse`]).
    pub fn read(dir: &Path) -> Result<Manifest, ManifestError> {
        let path = dir.join(MANIFEST_FILE);
        let bytes = read_capped(&path, MAX_MANIFEST_BYTES)?;
        Self::parse(&bytes, &path)
    }

    /// Parses and validates a manifest's bytes; errors name `path`. The format string and the
    /// version are checked before the rest, so a file of another kind or version says so
    /// instead of naming the first field this version does not know.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Manifest, ManifestError> {
        let json = |field: String, source| ManifestError::Json {
            path: path.to_path_buf(),
            field,
            source,
        };
        let value: serde_json::Value =
            serde_json::from_slice(bytes).map_err(|e| json(String::new(), e))?;
        let Some(top) = value.as_object() else {
            return Err(ManifestError::Invalid {
                path: path.to_path_buf(),
                what: "not a JSON object".to_string(),
            });
        };
        let shown = |key: &str| match top.get(key) {
            Some(v) => v.to_string(),
            None => "missing".to_string(),
        };
        if top.get("format").and_then(|v| v.as_str()) != Some(MANIFEST_FORMAT) {
            return Err(ManifestError::Format {
                path: path.to_path_buf(),
                found: shown("format"),
            });
        }
        if top.get("version").and_then(|v| v.as_u64()) != Some(MANIFEST_VERSION as u64) {
            return Err(ManifestError::Version {
                path: path.to_path_buf(),
                found: shown("version"),
            });
        }
        // Through the path-tracking deserializer, so an error names the field
        // ("arrays[3].width: invalid type ...").
        let m: Manifest = serde_path_to_error::deserialize(value).map_err(|e| {
            let field = e.path().to_string();
            json(field, e.into_inner())
        })?;
        m.validate(path)?;
        Ok(m)
    }

    /// Checks that the manifest holds together: format and version, unique names, every
    /// reference (a runtime's arrays and tables, an array's class, a memory figure's runtime)
    /// resolves, class indices are positions, file names are plain names, table layouts fit
    /// their records. Errors name `path`.
    pub fn validate(&self, path: &Path) -> Result<(), ManifestError> {
        let bad = |what: String| {
            Err(ManifestError::Invalid {
                path: path.to_path_buf(),
                what,
            })
        };
        if self.format != MANIFEST_FORMAT {
            return Err(ManifestError::Format {
                path: path.to_path_buf(),
                found: format!("{:?}", self.format),
            });
        }
        if self.version != MANIFEST_VERSION {
            return Err(ManifestError::Version {
                path: path.to_path_buf(),
                found: self.version.to_string(),
            });
        }
        fn duplicate<'a>(names: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
            let mut seen = std::collections::HashSet::new();
            names.into_iter().find(|n| !seen.insert(*n))
        }
        let name_ok = |what: &str, file: &str| {
            if plain_name(file) {
                Ok(())
            } else {
                bad(format!("{what}: {file:?} is not a plain file name"))
            }
        };

        if let Some(r) = duplicate(self.inputs.iter().map(|i| i.role.name())) {
            return bad(format!("inputs: role {r:?} listed twice"));
        }
        for (k, i) in self.inputs.iter().enumerate() {
            name_ok(&format!("inputs[{k}].file"), &i.file)?;
            if i.sha256.len() != 64 || !i.sha256.bytes().all(|b| b.is_ascii_hexdigit()) {
                return bad(format!(
                    "inputs[{k}].sha256: {:?} is not a SHA-256 in hex",
                    i.sha256
                ));
            }
        }
        if self.input(InputRole::Ptex).is_some() == self.input(InputRole::Faces).is_some() {
            return bad("inputs: not exactly one \"ptex\" or \"faces\" input".to_string());
        }
        name_ok("mesh_file", &self.mesh_file)?;

        let mut slices = 0u64;
        for (k, c) in self.classes.iter().enumerate() {
            if c.index as usize != k {
                return bad(format!("classes[{k}]: index {} is not {k}", c.index));
            }
            slices += c.slices as u64;
        }
        // Every face is one slice of one class.
        if slices != self.faces as u64 {
            return bad(format!(
                "classes: {slices} slices in all, but {} faces",
                self.faces
            ));
        }

        if let Some(n) = duplicate(self.arrays.iter().map(|a| a.name.as_str())) {
            return bad(format!("arrays: name {n:?} listed twice"));
        }
        for a in &self.arrays {
            if let Some(c) = a.class {
                if c as usize >= self.classes.len() {
                    return bad(format!(
                        "array {:?}: class {c} out of range ({} classes)",
                        a.name,
                        self.classes.len()
                    ));
                }
            }
            if a.files.is_empty() {
                return bad(format!("array {:?}: no files", a.name));
            }
            for f in &a.files {
                name_ok(&format!("array {:?}", a.name), &f.file)?;
            }
        }
        if let Some(f) = duplicate(
            self.arrays
                .iter()
                .flat_map(|a| a.files.iter().map(|f| f.file.as_str()))
                .chain(self.tables.iter().map(|t| t.file.as_str()))
                .chain([self.mesh_file.as_str(), MANIFEST_FILE]),
        ) {
            return bad(format!("file {f:?} listed twice"));
        }

        if let Some(n) = duplicate(self.tables.iter().map(|t| t.name.as_str())) {
            return bad(format!("tables: name {n:?} listed twice"));
        }
        for t in &self.tables {
            name_ok(&format!("table {:?}", t.name), &t.file)?;
            if t.records as u64 * t.record_size as u64 != t.payload_bytes {
                return bad(format!(
                    "table {:?}: {} records of {} bytes are not its payload_bytes {}",
                    t.name, t.records, t.record_size, t.payload_bytes
                ));
            }
            if let Some(n) = duplicate(t.fields.iter().map(|f| f.name.as_str())) {
                return bad(format!("table {:?}: field {n:?} listed twice", t.name));
            }
            let mut spans = Vec::with_capacity(t.fields.len());
            for f in &t.fields {
                let end = f.offset as u64 + f.ty.size() as u64;
                if end > t.record_size as u64 {
                    return bad(format!(
                        "table {:?}: field {:?} ends at byte {end}, past the {}-byte record",
                        t.name, f.name, t.record_size
                    ));
                }
                spans.push((f.offset as u64, end, &f.name));
            }
            spans.sort();
            if let Some(w) = spans.windows(2).find(|w| w[1].0 < w[0].1) {
                return bad(format!(
                    "table {:?}: fields {:?} and {:?} overlap",
                    t.name, w[0].2, w[1].2
                ));
            }
        }

        if let Some(r) = duplicate(self.runtimes.iter().map(|r| r.runtime.name())) {
            return bad(format!("runtimes: {r:?} listed twice"));
        }
        for r in &self.runtimes {
            if let Some(a) = r.arrays.iter().find(|a| self.array(a).is_none()) {
                return bad(format!(
                    "runtime {:?} lists array {a:?}, which is not in arrays",
                    r.runtime
                ));
            }
            if let Some(t) = r.tables.iter().find(|t| self.table(t).is_none()) {
                return bad(format!(
                    "runtime {:?} lists table {t:?}, which is not in tables",
                    r.runtime
                ));
            }
        }
        if let Some(r) = duplicate(self.memory.iter().map(|m| m.runtime.name())) {
            return bad(format!("memory: {r:?} listed twice"));
        }
        if let Some(m) = self
            .memory
            .iter()
            .find(|m| self.runtime(m.runtime).is_none())
        {
            return bad(format!(
                "memory: runtime {:?} is not in runtimes",
                m.runtime.name()
            ));
        }
        Ok(())
    }

    /// The JSON text the converter writes: pretty, keys sorted at every level, a trailing
    /// newline. Sorting explicitly keeps the bytes the same even if a dependency turns on
    /// serde_json's `preserve_order` (which would otherwise order keys as the structs do).
    pub fn to_json(&self) -> String {
        // Cannot fail: every key is a string and no Serialize impl here reports errors
        // (non-finite floats become null).
        let mut v = serde_json::to_value(self).expect("a manifest is plain data");
        v.sort_all_objects();
        let mut text = serde_json::to_string_pretty(&v).expect("a JSON value serializes");
        text.push('\n');
        text
    }

    /// Every file the manifest lists (arrays' files, tables, the mesh; not the manifest
    /// itself), with its size where the manifest records one: what a complete output holds.
    pub fn listed_files(&self) -> Vec<(&str, Option<u64>)> {
        let mut v: Vec<(&str, Option<u64>)> = Vec::new();
        for a in &self.arrays {
            v.extend(a.files.iter().map(|f| (f.file.as_str(), f.file_bytes)));
        }
        for t in &self.tables {
            v.push((
                t.file.as_str(),
                Some(t.records as u64 * t.record_size as u64),
            ));
        }
        v.push((self.mesh_file.as_str(), None));
        v
    }

    pub fn runtime(&self, runtime: Runtime) -> Option<&RuntimeEntry> {
        self.runtimes.iter().find(|r| r.runtime == runtime)
    }
    pub fn array(&self, name: &str) -> Option<&ArrayEntry> {
        self.arrays.iter().find(|a| a.name == name)
    }
    pub fn table(&self, name: &str) -> Option<&TableEntry> {
        self.tables.iter().find(|t| t.name == name)
    }
    pub fn memory_of(&self, runtime: Runtime) -> Option<&Memory> {
        self.memory.iter().find(|m| m.runtime == runtime)
    }
    pub fn input(&self, role: InputRole) -> Option<&Input> {
        self.inputs.iter().find(|i| i.role == role)
    }

    /// The naive runtime's atlas pages, page P at index P ([`NaiveRect::page`]): the arrays
    /// of kind `page` in the order the naive runtime's entry lists them (empty without that
    /// runtime).
    pub fn naive_pages(&self) -> Vec<&ArrayEntry> {
        let Some(rt) = self.runtime(Runtime::Naive) else {
            return Vec::new();
        };
        rt.arrays
            .iter()
            .filter_map(|n| self.array(n))
            .filter(|a| a.kind == ArrayKind::Page)
            .collect()
    }

    /// Reads `DIR/<table file>` as records of `R`: the table must be listed, its listed layout
    /// (record size, field names, types and offsets, endianness) must be `R`'s — so a writer
    /// change that breaks the layout fails here, loudly — and the file must be exactly
    /// records × record_size bytes.
    pub fn read_table<R: Record>(&self, dir: &Path) -> Result<Vec<R>, ManifestError> {
        let bytes = self.read_table_bytes::<R>(dir)?;
        Ok(bytes.chunks_exact(R::SIZE).map(R::read).collect())
    }

    /// The bytes of R's table file after the checks of [`read_table`](Self::read_table): what a
    /// runtime uploads as it is.
    pub fn read_table_bytes<R: Record>(&self, dir: &Path) -> Result<Vec<u8>, ManifestError> {
        let mpath = dir.join(MANIFEST_FILE);
        let t = self
            .table(R::TABLE)
            .ok_or_else(|| ManifestError::MissingTable {
                path: mpath.clone(),
                table: R::TABLE,
            })?;
        let layout = |what: String| ManifestError::Layout {
            path: mpath.clone(),
            table: t.name.clone(),
            what,
        };
        if t.record_size as usize != R::SIZE {
            return Err(layout(format!(
                "record_size {}, not {}",
                t.record_size,
                R::SIZE
            )));
        }
        let want = R::fields();
        if t.fields != want {
            let what = match t.fields.iter().zip(&want).find(|(a, b)| a != b) {
                Some((a, b)) => format!(
                    "field {:?} {} at {}, where this reader has {:?} {} at {}",
                    a.name, a.ty, a.offset, b.name, b.ty, b.offset
                ),
                None => format!("{} fields, not {}", t.fields.len(), want.len()),
            };
            return Err(layout(what));
        }
        if !plain_name(&t.file) {
            return Err(ManifestError::Invalid {
                path: mpath,
                what: format!("table {:?}: {:?} is not a plain file name", t.name, t.file),
            });
        }
        let path = dir.join(&t.file);
        let expected = t.records as u64 * t.record_size as u64;
        let length = |found| ManifestError::TableLength {
            path: path.clone(),
            found,
            records: t.records,
            record_size: t.record_size,
        };
        // Checked before reading, so a claim of a huge table reads nothing.
        let meta = std::fs::metadata(&path).map_err(|source| ManifestError::Io {
            path: path.clone(),
            what: "cannot open",
            source,
        })?;
        if meta.len() != expected {
            return Err(length(meta.len()));
        }
        let bytes = read_capped(&path, expected).map_err(|e| match e {
            ManifestError::TooLarge { bytes, .. } => length(bytes),
            e => e,
        })?;
        if bytes.len() as u64 != expected {
            return Err(length(bytes.len() as u64));
        }
        Ok(bytes)
    }
}

// ---------------------------------------------------------------------------------------------
// Table records

/// A fixed-layout little-endian table record; its layout is described once, here, by
/// [`Record::fields`] beside the [`write`](Record::write) and [`read`](Record::read) that
/// follow it (the unit tests check the three agree).
pub trait Record: Sized {
    /// The table's name ([`TableEntry::name`]; its file is `NAME.bin`).
    const TABLE: &'static str;
    /// Bytes per record.
    const SIZE: usize;
    /// The layout, for the manifest.
    fn fields() -> Vec<FieldEntry>;
    /// Appends the record's [`SIZE`](Record::SIZE) bytes.
    fn write(&self, out: &mut Vec<u8>);
    /// The record in `bytes`, which the caller guarantees to be [`SIZE`](Record::SIZE) bytes
    /// long (bytes past a shorter slice's end read as zeros rather than panic).
    fn read(bytes: &[u8]) -> Self;
}

/// The records' bytes, one after another.
pub fn encode_records<R: Record>(records: &[R]) -> Vec<u8> {
    let mut out = Vec::with_capacity(records.len() * R::SIZE);
    for r in records {
        r.write(&mut out);
    }
    out
}

/// The records in `bytes`; `None` when its length is not a multiple of the record size.
pub fn decode_records<R: Record>(bytes: &[u8]) -> Option<Vec<R>> {
    if R::SIZE == 0 || !bytes.len().is_multiple_of(R::SIZE) {
        return None;
    }
    Some(bytes.chunks_exact(R::SIZE).map(R::read).collect())
}

/// Lists fields in record order, each at the end of the previous one.
struct Layout {
    fields: Vec<FieldEntry>,
    end: u32,
}

impl Layout {
    fn new() -> Self {
        Self {
            fields: Vec::new(),
            end: 0,
        }
    }
    fn field(&mut self, name: impl Into<String>, ty: FieldType) -> &mut Self {
        self.fields.push(FieldEntry {
            name: name.into(),
            ty,
            offset: self.end,
        });
        self.end += ty.size();
        self
    }
    fn done(&mut self) -> Vec<FieldEntry> {
        std::mem::take(&mut self.fields)
    }
}

/// Reads little-endian fields in order.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut b = [0u8; N];
        if let Some(s) = self.bytes.get(self.at..self.at + N) {
            b.copy_from_slice(s);
        }
        self.at += N;
        b
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take())
    }
}

/// Face flags in the `faces` table.
pub mod face_flags {
    /// The face is a subface (one of the quads a non-quad polygon is split into).
    pub const SUBFACE: u8 = 1;
    /// Every texel of the face had the same value (it is stored at 1×1).
    pub const CONSTANT: u8 = 2;
}

/// Edge flags in the `traverse` table.
pub mod edge_flags {
    /// The neighbour is a subface covering the first half of this (main-face) edge, from the
    /// edge's start corner; the second half's subface is the neighbour's neighbour across its
    /// edge (adjedge + 3) % 4. Across the edge, neighbour uv units are twice this face's.
    pub const SUBFACE_HALF: u8 = 1;
    /// This subface's edge is the first half of the (main) neighbour's edge (from the
    /// neighbour edge's start corner); neighbour uv units are half this face's.
    pub const FIRST_HALF_OF_NEIGHBOUR: u8 = 2;
    /// ... the second half.
    pub const SECOND_HALF_OF_NEIGHBOUR: u8 = 4;
}

/// `faces`, 12 bytes per face: class u32, slice u32, ulog2 u8, vlog2 u8, flags u8
/// ([`face_flags`]), pad u8 (0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaceRecord {
    pub class: u32,
    pub slice: u32,
    pub ulog2: u8,
    pub vlog2: u8,
    pub flags: u8,
}

impl Record for FaceRecord {
    const TABLE: &'static str = "faces";
    const SIZE: usize = 12;
    fn fields() -> Vec<FieldEntry> {
        Layout::new()
            .field("class", FieldType::U32)
            .field("slice", FieldType::U32)
            .field("ulog2", FieldType::U8)
            .field("vlog2", FieldType::U8)
            .field("flags", FieldType::U8)
            .field("pad", FieldType::U8)
            .done()
    }
    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.class.to_le_bytes());
        out.extend_from_slice(&self.slice.to_le_bytes());
        out.extend_from_slice(&[self.ulog2, self.vlog2, self.flags, 0]);
    }
    fn read(bytes: &[u8]) -> Self {
        let mut c = Cursor::new(bytes);
        Self {
            class: c.u32(),
            slice: c.u32(),
            ulog2: c.u8(),
            vlog2: c.u8(),
            flags: c.u8(),
        }
    }
}

/// One edge of a [`TraverseRecord`], 12 bytes: neighbour face i32 (−1: mesh border), its class
/// u16, rotation k = (e′ − e + 2) mod 4 u8, flags u8 ([`edge_flags`]), its slice u32.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TraverseEdge {
    pub face: i32,
    pub class: u16,
    pub rot: u8,
    pub flags: u8,
    pub slice: u32,
}

impl TraverseEdge {
    /// An edge on the mesh border: no neighbour.
    pub const BORDER: Self = Self {
        face: -1,
        class: 0,
        rot: 0,
        flags: 0,
        slice: 0,
    };
}

/// `traverse` (§4.3), 56 bytes per face: class u32, slice u32, then per edge e the
/// [`TraverseEdge`] at 8 + 12e (fields named `edge{e}.face` ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TraverseRecord {
    pub class: u32,
    pub slice: u32,
    pub edges: [TraverseEdge; 4],
}

impl Record for TraverseRecord {
    const TABLE: &'static str = "traverse";
    const SIZE: usize = 56;
    fn fields() -> Vec<FieldEntry> {
        let mut l = Layout::new();
        l.field("class", FieldType::U32)
            .field("slice", FieldType::U32);
        for e in 0..4 {
            l.field(format!("edge{e}.face"), FieldType::I32)
                .field(format!("edge{e}.class"), FieldType::U16)
                .field(format!("edge{e}.rot"), FieldType::U8)
                .field(format!("edge{e}.flags"), FieldType::U8)
                .field(format!("edge{e}.slice"), FieldType::U32);
        }
        l.done()
    }
    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.class.to_le_bytes());
        out.extend_from_slice(&self.slice.to_le_bytes());
        for e in &self.edges {
            out.extend_from_slice(&e.face.to_le_bytes());
            out.extend_from_slice(&e.class.to_le_bytes());
            out.extend_from_slice(&[e.rot, e.flags]);
            out.extend_from_slice(&e.slice.to_le_bytes());
        }
    }
    fn read(bytes: &[u8]) -> Self {
        let mut c = Cursor::new(bytes);
        let class = c.u32();
        let slice = c.u32();
        let edges = [(); 4].map(|_| TraverseEdge {
            face: c.i32(),
            class: c.u16(),
            rot: c.u8(),
            flags: c.u8(),
            slice: c.u32(),
        });
        Self {
            class,
            slice,
            edges,
        }
    }
}

/// One corner of a [`CornersRecord`], 12 bytes: the diagonal face i32 (−1 unless the vertex is
/// regular valence 4), its class u16, rotation k u8 (quarter turns from this frame to the
/// diagonal's), its corner at the vertex u8, its slice u32.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CornerLink {
    pub face: i32,
    pub class: u16,
    pub rot: u8,
    pub corner: u8,
    pub slice: u32,
}

impl CornerLink {
    /// A corner without a diagonal face.
    pub const NONE: Self = Self {
        face: -1,
        class: 0,
        rot: 0,
        corner: 0,
        slice: 0,
    };
}

/// `corners`, 48 bytes per face: per corner c the [`CornerLink`] at 12c (fields named
/// `corner{c}.face` ...). A point p beyond corner c maps to R_k(p − uv(c)) + uv(corner), R_k
/// turning vectors (du, dv) → (−dv, du) k times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CornersRecord {
    pub corners: [CornerLink; 4],
}

impl Record for CornersRecord {
    const TABLE: &'static str = "corners";
    const SIZE: usize = 48;
    fn fields() -> Vec<FieldEntry> {
        let mut l = Layout::new();
        for c in 0..4 {
            l.field(format!("corner{c}.face"), FieldType::I32)
                .field(format!("corner{c}.class"), FieldType::U16)
                .field(format!("corner{c}.rot"), FieldType::U8)
                .field(format!("corner{c}.corner"), FieldType::U8)
                .field(format!("corner{c}.slice"), FieldType::U32);
        }
        l.done()
    }
    fn write(&self, out: &mut Vec<u8>) {
        for c in &self.corners {
            out.extend_from_slice(&c.face.to_le_bytes());
            out.extend_from_slice(&c.class.to_le_bytes());
            out.extend_from_slice(&[c.rot, c.corner]);
            out.extend_from_slice(&c.slice.to_le_bytes());
        }
    }
    fn read(bytes: &[u8]) -> Self {
        let mut c = Cursor::new(bytes);
        Self {
            corners: [(); 4].map(|_| CornerLink {
                face: c.i32(),
                class: c.u16(),
                rot: c.u8(),
                corner: c.u8(),
                slice: c.u32(),
            }),
        }
    }
}

/// `pages`, 12 bytes per face (`--layout pages`): where its levels lie in the page array of
/// its runtime's layout — layer u16, x u16, y u16 (texels, level 0's rectangle's corner; row
/// y = 0 is the first row), levels u8 (how many of its levels are stored), flags u8
/// ([`face_flags`]), ulog2 u8, vlog2 u8, pad u16 (0). Level 0 (w0 × h0) lies at (x, y); for
/// ulog2 ≥ vlog2 level l ≥ 1 lies at (x + w1 + … + w(l−1), y + h0) (a row under level 0),
/// otherwise at (x + w0, y + h1 + … + h(l−1)) (a column beside it), where w_l × h_l are the
/// level sizes of the layout (`cell`: max(1, 2^u >> l); `corner`: max(1, (2^u + 1) >> l);
/// `bordered`: max(1, (2^u + 2) >> l)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PageRecord {
    pub layer: u16,
    pub x: u16,
    pub y: u16,
    pub levels: u8,
    pub flags: u8,
    pub ulog2: u8,
    pub vlog2: u8,
}

impl Record for PageRecord {
    const TABLE: &'static str = "pages";
    const SIZE: usize = 12;
    fn fields() -> Vec<FieldEntry> {
        Layout::new()
            .field("layer", FieldType::U16)
            .field("x", FieldType::U16)
            .field("y", FieldType::U16)
            .field("levels", FieldType::U8)
            .field("flags", FieldType::U8)
            .field("ulog2", FieldType::U8)
            .field("vlog2", FieldType::U8)
            .field("pad", FieldType::U16)
            .done()
    }
    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.layer.to_le_bytes());
        out.extend_from_slice(&self.x.to_le_bytes());
        out.extend_from_slice(&self.y.to_le_bytes());
        out.extend_from_slice(&[self.levels, self.flags, self.ulog2, self.vlog2, 0, 0]);
    }
    fn read(bytes: &[u8]) -> Self {
        let mut c = Cursor::new(bytes);
        Self {
            layer: c.u16(),
            x: c.u16(),
            y: c.u16(),
            levels: c.u8(),
            flags: c.u8(),
            ulog2: c.u8(),
            vlog2: c.u8(),
        }
    }
}

/// The page layout's level sizes of a face whose level 0 is `w × h` with `levels` levels
/// (each axis halved, at least 1: what the per-class arrays hold); `levels` ≤ 64.
pub fn page_level_sizes(w: usize, h: usize, levels: u32) -> Vec<(usize, usize)> {
    (0..levels)
        .map(|l| ((w >> l).max(1), (h >> l).max(1)))
        .collect()
}

/// The offset of each level in a face's page rectangle ([`PageRecord`]), and the rectangle's
/// size, from [`page_level_sizes`]; `sizes` is not empty. A face at
/// least as wide as tall (2^u ≥ 2^v) has its levels 1, 2, … in a row under level 0; a taller
/// one in a column beside it — so a long thin face does not pay for a rectangle as tall as
/// its level count.
pub fn page_level_offsets(sizes: &[(usize, usize)]) -> (Vec<(usize, usize)>, (usize, usize)) {
    let (w0, h0) = sizes[0];
    let row = w0 >= h0;
    let mut offs = vec![(0, 0)];
    let mut along = 0;
    for &(w, h) in &sizes[1..] {
        offs.push(if row { (along, h0) } else { (w0, along) });
        along += if row { w } else { h };
    }
    let (w1, h1) = sizes.get(1).copied().unwrap_or((0, 0));
    let rect = if row {
        (w0.max(along), h0 + h1)
    } else {
        (w0 + w1, h0.max(along))
    };
    (offs, rect)
}

/// A [`PageRecord`] table under another name: the page tables of the corner-sampled
/// (`corner_pages`, discard) and bordered (`bordered_pages`) layouts, whose faces lie in their
/// own page arrays.
macro_rules! page_table {
    ($(#[$m:meta])* $name:ident = $table:literal) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
        pub struct $name(pub PageRecord);

        impl Record for $name {
            const TABLE: &'static str = $table;
            const SIZE: usize = PageRecord::SIZE;
            fn fields() -> Vec<FieldEntry> {
                PageRecord::fields()
            }
            fn write(&self, out: &mut Vec<u8>) {
                self.0.write(out)
            }
            fn read(bytes: &[u8]) -> Self {
                Self(PageRecord::read(bytes))
            }
        }
    };
}

page_table!(
    /// `corner_pages`: where each face's corner-sampled levels lie (discard, `--layout pages`).
    CornerPageRecord = "corner_pages"
);
page_table!(
    /// `bordered_pages`: where each face's bordered levels lie (bordered, `--layout pages`).
    BorderedPageRecord = "bordered_pages"
);

/// The packed edges of a [`BandRecord`]: bits 0–24 the index of the chain's sample 0 in the
/// band texture (row-major, the texture's width texels per row), bits 25–28 log2 of the
/// chain's samples − 1 (n = 2^that, samples at chain parameter k/n, k = 0..n), bits 29–31
/// the mode: how this face's own edge parameter t (from the edge's start corner,
/// counter-clockwise) maps to the chain parameter c = base + scale·t —
/// 0: (0, 1), 1: (1, −1), 2: (0, ½), 3: (½, ½), 4: (½, −½), 5: (1, −½); mode 7 (first and
/// log2 n 0): no band on this edge — the face's own lookup equals the edge function along it
/// (a 1×1 face in a constant region), so it reads none.
pub mod band_edge {
    /// Mode 7: the face reads no band on this edge.
    pub const NONE: u8 = 7;
    /// `first` must be below 2^25, `log2n` below 16, `mode` below 6 or [`NONE`].
    pub fn pack(first: u32, log2n: u32, mode: u8) -> u32 {
        (first & 0x01ff_ffff) | ((log2n & 15) << 25) | (((mode as u32) & 7) << 29)
    }
    /// (first, log2n, mode).
    pub fn unpack(x: u32) -> (u32, u32, u8) {
        (x & 0x01ff_ffff, (x >> 25) & 15, (x >> 29) as u8)
    }
}

/// `bands`, 28 bytes per face: what `faces` holds (class u32, slice u32, ulog2 u8, vlog2 u8,
/// flags u8, pad u8), then edges 0–3 packed as [`band_edge`] (u32 each).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BandRecord {
    pub class: u32,
    pub slice: u32,
    pub ulog2: u8,
    pub vlog2: u8,
    pub flags: u8,
    pub edges: [u32; 4],
}

impl Record for BandRecord {
    const TABLE: &'static str = "bands";
    const SIZE: usize = 28;
    fn fields() -> Vec<FieldEntry> {
        Layout::new()
            .field("class", FieldType::U32)
            .field("slice", FieldType::U32)
            .field("ulog2", FieldType::U8)
            .field("vlog2", FieldType::U8)
            .field("flags", FieldType::U8)
            .field("pad", FieldType::U8)
            .field("edge0", FieldType::U32)
            .field("edge1", FieldType::U32)
            .field("edge2", FieldType::U32)
            .field("edge3", FieldType::U32)
            .done()
    }
    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.class.to_le_bytes());
        out.extend_from_slice(&self.slice.to_le_bytes());
        out.extend_from_slice(&[self.ulog2, self.vlog2, self.flags, 0]);
        for e in self.edges {
            out.extend_from_slice(&e.to_le_bytes());
        }
    }
    fn read(bytes: &[u8]) -> Self {
        let mut c = Cursor::new(bytes);
        let (class, slice) = (c.u32(), c.u32());
        let (ulog2, vlog2, flags) = (c.u8(), c.u8(), c.u8());
        c.u8();
        Self {
            class,
            slice,
            ulog2,
            vlog2,
            flags,
            edges: [c.u32(), c.u32(), c.u32(), c.u32()],
        }
    }
}

/// `naive_rects`, 20 bytes per face: its place in the naive atlas — page, x, y, w, h (u32
/// texels; y = 0 is the first row, v = 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NaiveRect {
    pub page: u32,
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

impl Record for NaiveRect {
    const TABLE: &'static str = "naive_rects";
    const SIZE: usize = 20;
    fn fields() -> Vec<FieldEntry> {
        Layout::new()
            .field("page", FieldType::U32)
            .field("x", FieldType::U32)
            .field("y", FieldType::U32)
            .field("w", FieldType::U32)
            .field("h", FieldType::U32)
            .done()
    }
    fn write(&self, out: &mut Vec<u8>) {
        for v in [self.page, self.x, self.y, self.w, self.h] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    fn read(bytes: &[u8]) -> Self {
        let mut c = Cursor::new(bytes);
        Self {
            page: c.u32(),
            x: c.u32(),
            y: c.u32(),
            w: c.u32(),
            h: c.u32(),
        }
    }
}

/// The sha256 of a file's bytes, lowercase hex (what `sha256sum` prints): how `inputs` name
/// their content, computed the same way by the converter that records it and the verifier
/// that checks it.
pub fn sha256_file(path: &Path) -> std::io::Result<String> {
    use sha2::{Digest, Sha256};
    let mut file = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}
