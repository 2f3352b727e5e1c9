//! The `convert` verb: mesh + texels → face set → (view budget) → plan → encode → write,
//! driven by one [`Settings`] value. [`prepare`] runs the stages in memory (what the tests inspect);
//! [`convert`] also writes the output directory — KTX2 (or PNG/EXR debug images) per array,
//! the tables as little-endian `.bin` files, the mesh as `.glb`, and `manifest.json` last —
//! as one transaction, and returns the [`Report`].

use std::fmt;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

pub mod describe;

use format::manifest::{
    self, ArrayEntry, ClassEntry, FileRef, Input, Manifest, ManifestSettings, NaiveRect, Record,
    RuntimeEntry, Source, TableEntry, Tool, MANIFEST_FILE, MANIFEST_FORMAT, MANIFEST_VERSION,
};
use format::vocab::{Coverage, Endianness, InputRole, MeshOrigin};

use crate::encode::{self, bc, ArrayKind, Encoded, TextureArray};
use crate::input::faceset::{FaceSet, FaceSetError, MeshSource};
use crate::output::{self, OutputDir, OutputError};
use crate::plan::budget::{self, BudgetError, BudgetReport, ViewBudget};
use crate::plan::{Plan, PlanError};
use crate::settings::{OutputFormat, Runtime, Settings, SettingsError};

// The manifest's memory figures are the report's.
pub use format::manifest::Memory;

#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    /// An option wrong whatever the input ([`Settings::validate`]; a usage error).
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// An output that is, or is inside, an input or another output ([`Settings::paths`]; a
    /// usage error).
    #[error(transparent)]
    Paths(#[from] mesh::paths::PathClash),
    #[error(transparent)]
    Input(#[from] FaceSetError),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Budget(#[from] BudgetError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Atlas(#[from] crate::atlas::AtlasError),
    /// `--compress` cannot apply to this source (a usage error).
    #[error("{0}")]
    Compress(String),
    /// The faces do not fit the page layout (a usage error: the other layout takes them).
    #[error("{0}")]
    Pages(String),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl ConvertError {
    /// The request is to blame (exit code 2), not an input file: bad options, or an output
    /// directory that cannot be written where asked.
    pub fn is_usage(&self) -> bool {
        match self {
            ConvertError::Output(_) => true,
            ConvertError::Settings(_) | ConvertError::Plan(PlanError::Settings(_)) => true,
            ConvertError::Paths(_) => true,
            ConvertError::Budget(e) => e.is_usage(),
            ConvertError::Compress(_) | ConvertError::Pages(_) => true,
            _ => false,
        }
    }
}

/// The stages' results in memory.
pub struct Converted {
    pub set: FaceSet,
    /// What the views need (with `--views`).
    pub budget: Option<ViewBudget>,
    pub plan: Plan,
    pub encoded: Encoded,
    /// The block-compressed arrays (`--compress`; empty without it).
    pub compressed: bc::BcOutput,
}

/// The views of `--views`, read and checked before any other work.
fn load_views(settings: &Settings) -> Result<Option<reference::views::Views>, ConvertError> {
    Ok(settings.views.as_ref().map(budget::load).transpose()?)
}

/// The face set's view budget and plan.
fn plan_faces(
    set: &FaceSet,
    settings: &Settings,
    views: Option<&reference::views::Views>,
) -> Result<(Option<ViewBudget>, Plan), ConvertError> {
    let vb = match (&settings.views, views) {
        (Some(vs), Some(v)) => Some(ViewBudget::compute(
            set,
            v,
            vs.texels_per_pixel,
            vs.anisotropy,
        )?),
        _ => None,
    };
    let plan = Plan::new(set, settings, vb.as_ref())?;
    Ok((vb, plan))
}

/// Shows progress over faces on stderr when asked, stderr is a terminal and the job is long.
fn progress_bar(settings: &Settings, plan: &Plan) -> indicatif::ProgressBar {
    let texels: usize = plan.faces.iter().map(|f| f.res.size()).sum();
    let long = texels > 16 << 20 || plan.faces.len() > 20_000;
    if !(settings.progress && long && std::io::stderr().is_terminal()) {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(plan.faces.len() as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} faces ({eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb.set_message("encoding");
    pb
}

/// A face that stayed in the .ptx and could not be read while encoding (a bad block, or the
/// file changed underneath): what was made of it is zeros, so the conversion fails, naming
/// the face.
fn deferred_ok(set: &FaceSet) -> Result<(), ConvertError> {
    match set.deferred_error() {
        Some(e) => Err(FaceSetError::from(e).into()),
        None => Ok(()),
    }
}

/// The atlas runtime's array, baked after the rest (its unwrap can fail on input, encoding
/// cannot): added to the arrays, to the runtime's file list and as `encoded.atlas`. With a
/// sink (the streamed KTX2 output) its levels go to their file band by band, else into
/// memory.
fn add_atlas(
    set: &FaceSet,
    plan: &Plan,
    settings: &Settings,
    encoded: &mut encode::Encoded,
    sink: Option<&mut KtxSink>,
) -> Result<(), ConvertError> {
    let Some(rd) = encoded
        .runtimes
        .iter_mut()
        .find(|r| r.runtime == Runtime::Atlas)
    else {
        return Ok(());
    };
    let dec = crate::input::faceset::Decoder::with_color_space(set.format, settings.color_space);
    let named = |e| match e {
        crate::atlas::AtlasError::Unwrap(m) => {
            crate::atlas::AtlasError::Unwrap(format!("{}: {m}", set.source.path().display()))
        }
        e => e,
    };
    let padding = settings.atlas_padding;
    let mip_cap = settings.mip_levels.unwrap_or(u32::MAX);
    let (array, mut bake, rgb) = match sink {
        Some(sink) => {
            let layout = encode::atlas::layout(set, plan, &dec, padding, mip_cap).map_err(named)?;
            let array = layout.array();
            // The sink's files are by array index, and arrays made after it opened (naive
            // pages) have none.
            sink.files.resize_with(encoded.arrays.len(), || None);
            use encode::LevelSink;
            sink.open(std::slice::from_ref(&array))?;
            let (bake, rgb) = layout.bake_into(set, plan, &dec, sink, encoded.arrays.len())?;
            (array, bake, rgb)
        }
        None => encode::atlas::bake(set, plan, &dec, padding, mip_cap).map_err(named)?,
    };
    // A face that could not be read again baked nothing.
    deferred_ok(set)?;
    bake.preview =
        atlas_preview(&rgb, array.width, array.height).map_err(|e| e.in_file("mesh.glb"))?;
    rd.arrays.push(array.name.clone());
    encoded.arrays.push(array);
    encoded.atlas = Some(bake);
    Ok(())
}

/// The atlas's level 0 as 8-bit sRGB RGB rows encoded as a PNG, for mesh.glb's preview
/// material.
fn atlas_preview(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, OutputError> {
    let mut png = Vec::new();
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| output::OutputErrorKind::Image(Box::new(e)))?;
    Ok(png)
}

/// Loads, plans and encodes without writing anything.
pub fn prepare(settings: &Settings) -> Result<Converted, ConvertError> {
    settings.validate()?;
    check_compress_early(settings)?;
    let views = load_views(settings)?;
    prepare_with(settings, views.as_ref(), false)
}

/// Loads the face set and plans it (with its view budget where `--views` asks).
fn load_planned(
    settings: &Settings,
    views: Option<&reference::views::Views>,
) -> Result<(FaceSet, Option<ViewBudget>, Plan), ConvertError> {
    let set = FaceSet::load_for(settings)?;
    check_compress(&set, settings)?;
    let (budget, plan) = plan_faces(&set, settings, views)?;
    Ok((set, budget, plan))
}

/// With `release`, block compression frees each compressed array's texels as it makes its
/// blocks ([`bc::compress_releasing`]: the levels are left empty, their shapes kept), so
/// that a conversion that writes the blocks holds little more than them.
fn prepare_with(
    settings: &Settings,
    views: Option<&reference::views::Views>,
    release: bool,
) -> Result<Converted, ConvertError> {
    let (set, budget, plan) = load_planned(settings, views)?;
    prepare_planned(set, budget, plan, settings, release)
}

/// Whether [`convert`] encodes the arrays into memory ([`prepare_planned`]) rather than
/// streaming them to their files: the page layout, made from the whole class arrays, and
/// block compression where the class arrays take at most half the memory budget (the
/// streamed path reads them back from scratch files to compress them) and there is no atlas
/// (whose streamed bake is bounded, its bake into memory not).
fn arrays_in_memory(settings: &Settings, plan: &Plan) -> bool {
    settings.layout == format::Layout::Pages
        || (settings.compress != crate::settings::Compression::None
            && !settings.runtime_set().contains(&Runtime::Atlas)
            && encode::class_array_bytes(plan, settings) <= settings.memory / 2)
}

/// [`prepare_with`] of a loaded and planned face set.
fn prepare_planned(
    set: FaceSet,
    budget: Option<ViewBudget>,
    plan: Plan,
    settings: &Settings,
    release: bool,
) -> Result<Converted, ConvertError> {
    let pb = progress_bar(settings, &plan);
    let encoded = encode::encode(&set, &plan, settings, &|| pb.inc(1));
    pb.finish_and_clear();
    deferred_ok(&set)?;
    let mut encoded = encoded;
    if settings.layout == format::Layout::Pages {
        encoded.into_pages(&set, &plan).map_err(|t| {
            ConvertError::Pages(format!(
                "face {}: its levels take {}x{} texels, above the largest page ({}); use \
                 --layout classes, or lower --max-res",
                t.face,
                t.width,
                t.height,
                encode::pages::MAX_PAGE
            ))
        })?;
    }
    add_atlas(&set, &plan, settings, &mut encoded, None)?;
    let compressed = if settings.compress == crate::settings::Compression::None {
        bc::BcOutput::default()
    } else if release {
        bc::compress_releasing(&mut encoded, &set, &plan, settings)
    } else {
        bc::compress(&encoded, &set, &plan, settings)
    };
    Ok(Converted {
        set,
        budget,
        plan,
        encoded,
        compressed,
    })
}

/// `--compress` against the source's header alone (data type, channels, alpha), read before
/// any face is decoded, so that an unsupported combination is a usage error before any work
/// (even where a face's data would not decode). A header that does not read is left to the
/// load, which names the input error; [`check_compress`] checks again once the faces are in
/// (per-face images without a `faces.json` have no header to read first).
fn check_compress_early(settings: &Settings) -> Result<(), ConvertError> {
    if settings.compress == crate::settings::Compression::None {
        return Ok(());
    }
    let (data_type, nchannels, alpha) = match &settings.faces {
        Some(dir) => match mesh::faces::read_spec(dir) {
            Ok(Some((_, t))) => (t.data_type, t.nchannels, t.alpha_channel.is_some()),
            // No faces.json: the first image says (loading checks the others against it).
            Ok(None) => match mesh::faces::first_image_format(dir) {
                Ok(Some(f)) => f,
                _ => return Ok(()),
            },
            Err(_) => return Ok(()),
        },
        None => match ptex::read::PtexReader::open(&settings.ptex) {
            Ok(r) => {
                let f = r.pixel_format();
                (f.data_type, f.nchannels, f.alpha.is_some())
            }
            Err(_) => return Ok(()),
        },
    };
    let grey = nchannels - usize::from(alpha) == 1;
    bc::check(settings, data_type, alpha, grey).map_err(ConvertError::Compress)
}

/// `--compress` against the loaded source's data type and alpha (a usage error before
/// encoding).
fn check_compress(set: &FaceSet, settings: &Settings) -> Result<(), ConvertError> {
    let f = set.format;
    let grey = f.nchannels - usize::from(f.alpha.is_some()) == 1;
    bc::check(settings, f.data_type, f.alpha.is_some(), grey).map_err(ConvertError::Compress)
}

/// One written file.
#[derive(Debug, Clone, Serialize)]
pub struct FileEntry {
    pub file: String,
    /// Bytes of the file on disk.
    pub file_bytes: u64,
    /// Texel (or record) bytes it holds, uncompressed.
    pub payload_bytes: u64,
}

/// What a conversion did.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub out_dir: PathBuf,
    pub faces: usize,
    pub classes: usize,
    pub files: Vec<FileEntry>,
    pub memory: Vec<Memory>,
    pub savings: Vec<crate::plan::Saving>,
    /// The view budget (`--views`): its figures and the per-face table; `None` without
    /// `--views`, and for an up-to-date OUTDIR (the manifest keeps the savings, not the table).
    pub view_budget: Option<BudgetReport>,
    /// Nothing was converted: OUTDIR already held this output (see [`Settings::incremental`]);
    /// the figures are its manifest's.
    pub up_to_date: bool,
    /// Options that did nothing with this input ([`ineffective`]), one line each.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// The options that can do nothing with a source of `data_type` (its texels are stored as they
/// are): said, not refused, since the same flags may serve a whole library.
pub fn ineffective(settings: &Settings, data_type: format::DataType) -> Vec<String> {
    let mut v = Vec::new();
    if data_type == format::DataType::Uint8
        && settings.float_format == crate::settings::FloatFormat::F32
    {
        v.push(
            "--float f32 does nothing here: the source is 8-bit, stored as 8-bit (--float is \
             for 16-bit and float sources)"
                .to_string(),
        );
    }
    v
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.up_to_date {
            return writeln!(f, "{}: up to date", self.out_dir.display());
        }
        let total: u64 = self.files.iter().map(|e| e.file_bytes).sum();
        writeln!(
            f,
            "{}: {} faces in {} resolution class{}, {} files, {:.2} MB",
            self.out_dir.display(),
            self.faces,
            self.classes,
            if self.classes == 1 { "" } else { "es" },
            self.files.len(),
            total as f64 / 1e6
        )?;
        for m in &self.memory {
            writeln!(
                f,
                "  {:<16} {:>10.3} MB texels ({:.1}% borders/padding, {:.1}% mips), {} B tables",
                m.runtime,
                m.texel_bytes as f64 / 1e6,
                100.0 * m.border_padding_share,
                100.0 * m.mip_share,
                m.table_bytes
            )?;
        }
        if let Some(b) = &self.view_budget {
            writeln!(
                f,
                "  views: {} view{} of {}: {} faces seen, {} reached across edges ({} capped by their footprint), {} neither (1x1)",
                b.views,
                if b.views == 1 { "" } else { "s" },
                b.views_file,
                b.faces_seen,
                b.faces_reached,
                b.faces_capped,
                b.faces_unseen
            )?;
        }
        for s in &self.savings {
            if s.bytes_before != s.bytes_after {
                writeln!(
                    f,
                    "  saving: {}: {} faces, {:.3} MB -> {:.3} MB",
                    s.what,
                    s.faces_changed,
                    s.bytes_before as f64 / 1e6,
                    s.bytes_after as f64 / 1e6
                )?;
            }
        }
        Ok(())
    }
}

fn sha256_file(path: &Path) -> Result<String, ConvertError> {
    manifest::sha256_file(path).map_err(|source| ConvertError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The manifest's name of the source's Ptex data type.
fn manifest_data_type(d: ptex::format::DataType) -> format::DataType {
    use ptex::format::DataType as P;
    match d {
        P::U8 => format::DataType::Uint8,
        P::U16 => format::DataType::Uint16,
        P::Half => format::DataType::Float16,
        P::F32 => format::DataType::Float32,
    }
}

/// What a table's records mean, for the manifest.
fn table_notes(name: &str) -> &'static str {
    match name {
        "faces" => "per face id: its class and slice, planned ulog2/vlog2, flags (1 subface, 2 constant)",
        "traverse" => "per face id: own class and slice; per edge e: neighbour face (-1 border), its class, rotation k = (e' - e + 2) mod 4 (quarter turns (u,v) -> (1-v,u) after the shift across e), flags (1: the neighbour is a subface covering the first half of this edge, the second half's subface is its neighbour across edge (e'+3) mod 4, neighbour uv units twice ours; 2/4: this subface's edge is the first/second half of the main neighbour's edge e', neighbour uv units half ours), its slice",
        "corners" => "per face id, per corner c: the diagonal face at a regular valence-4 vertex (-1 otherwise), its class, rotation k, its corner at the vertex, its slice; p beyond corner c maps to R_k(p - uv(c)) + uv(corner), R_k: (du,dv) -> (-dv,du) k times",
        "naive_rects" => "per face id: atlas page, x, y, w, h in texels (row 0 = v 0)",
        "bands" => "per face id: its class and slice, planned ulog2/vlog2, flags (as faces); per edge e a packed u32: bits 0-24 the index of the edge chain's sample 0 in the band texture (row-major), bits 25-28 log2 n (the chain's samples sit at chain parameter k/n, k = 0..n), bits 29-31 the mode mapping this face's edge parameter t (from corner e, counter-clockwise) to the chain parameter c = base + scale t: 0 (0,1), 1 (1,-1), 2 (0,1/2), 3 (1/2,1/2), 4 (1/2,-1/2), 5 (1,-1/2)",
        _ => "",
    }
}

/// Bytes array `i` holds for the GPU: its blocks where compressed, else its texels.
fn payload_bytes(c: &Converted, i: usize) -> u64 {
    match c.compressed.arrays.get(i).and_then(Option::as_ref) {
        Some(b) => b.payload_bytes(),
        None => c.encoded.arrays[i].payload_bytes(),
    }
}

fn memory(c: &Converted, rd: &encode::RuntimeData) -> Memory {
    let (mut texel, mut face, mut pad, mut mips, mut cov) = (0u64, 0u64, 0u64, 0u64, 0u64);
    for name in &rd.arrays {
        let Some(i) = c.encoded.arrays.iter().position(|a| &a.name == name) else {
            continue;
        };
        let a = &c.encoded.arrays[i];
        let bc = c.compressed.arrays.get(i).and_then(Option::as_ref);
        let total = payload_bytes(c, i);
        texel += total;
        if a.kind.is_one() {
            cov += total;
            continue;
        }
        if let Some((own, levels)) = encode::pages::face_bytes(a, &c.plan) {
            // Pages hold every level in one level: the faces' level 0, their other levels,
            // and the packing's gaps.
            face += own;
            mips += levels;
            pad += total.saturating_sub(own + levels);
            continue;
        }
        let l0 = match bc {
            Some(b) => b.levels.first().map_or(0, |l| l.len() as u64),
            None if a.levels.is_empty() => 0,
            None => a.level_len(0) as u64,
        };
        mips += total - l0;
        // Bytes per texel ×16 (a BC1 texel is half a byte).
        let px16 = match bc {
            Some(b) => b.format.bytes() as u64,
            None => 16 * c.plan.format.bytes() as u64,
        };
        // The faces' own texels at level 0; the rest of level 0 is border or padding.
        let own: u64 = match a.class {
            // Boundary data, like a border.
            None if a.kind == ArrayKind::Band => 0,
            None if a.kind == ArrayKind::Atlas => {
                // The texels the charts cover; the rest is padding and gaps.
                let empty = c.encoded.atlas.as_ref().map_or(1.0, |b| b.empty_share);
                ((l0 * 16 / px16) as f64 * (1.0 - empty)).round() as u64 * px16 / 16
            }
            Some(ci) => {
                let cl = &c.plan.classes[ci as usize];
                cl.faces.len() as u64 * cl.res.size() as u64 * px16 / 16
            }
            None => {
                // A naive page (or all of them, as one array's layers): the faces placed on it.
                let page = a.name.split('_').nth(1).and_then(|s| s.parse::<u32>().ok());
                let all = a.kind == ArrayKind::NaivePages;
                c.encoded
                    .table(NaiveRect::TABLE)
                    .and_then(|t| t.records::<NaiveRect>())
                    .unwrap_or_default()
                    .iter()
                    .filter(|r| all || Some(r.page) == page)
                    .map(|r| r.w as u64 * r.h as u64 * px16 / 16)
                    .sum()
            }
        };
        face += own;
        pad += l0.saturating_sub(own);
    }
    let table = rd
        .tables
        .iter()
        .filter_map(|t| c.encoded.table(t))
        .map(|t| t.bytes.len() as u64)
        .sum();
    let share = |x: u64| {
        if texel == 0 {
            0.0
        } else {
            x as f64 / texel as f64
        }
    };
    Memory {
        runtime: rd.runtime,
        texel_bytes: texel,
        table_bytes: table,
        face_bytes: face,
        border_padding_bytes: pad,
        mip_bytes: mips,
        coverage_bytes: cov,
        border_padding_share: share(pad),
        mip_share: share(mips),
    }
}

fn array_files(a: &TextureArray, settings: &Settings) -> Vec<String> {
    match settings.format {
        OutputFormat::Ktx2 => vec![format!("{}.ktx2", a.name)],
        OutputFormat::Png => {
            // 8-bit arrays: PNG, the stored bytes as they are (sRGB ones need no conversion:
            // PNG is sRGB by convention).
            let ext = if a.format.is_float() { "exr" } else { "png" };
            (0..a.levels.len())
                .map(|l| format!("{}.level{l}.{ext}", a.name))
                .collect()
        }
    }
}

/// The manifest (DESIGN §5): everything a runtime loader needs to find and read the files.
/// The options that shape the files, as the manifest records them (and an incremental run
/// compares them).
fn manifest_settings(settings: &Settings) -> ManifestSettings {
    ManifestSettings {
        runtimes: settings.runtime_set(),
        max_res: settings.max_res,
        texel_density: settings.texel_density,
        texels_per_pixel: settings.views.as_ref().map(|v| v.texels_per_pixel),
        anisotropy: settings.views.as_ref().map(|v| v.anisotropy),
        mip_levels: settings.mip_levels,
        reconstruction: settings.reconstruction,
        zstd: settings.zstd,
        color_space: settings.color_space,
        float: Some(settings.float_format),
        container: Some(settings.format),
        atlas_padding: settings
            .wants(Runtime::Atlas)
            .then_some(settings.atlas_padding),
        compress: Some(settings.compress),
        bc_quality: Some(settings.bc_quality),
        bc_agree_passes: Some(settings.bc_agree_passes),
        layout: settings.layout,
    }
}

fn manifest(
    c: &Converted,
    settings: &Settings,
    inputs: Vec<Input>,
    files: &[FileEntry],
    memory: &[Memory],
) -> Manifest {
    let e = &c.encoded;
    let classes = c
        .plan
        .classes
        .iter()
        .enumerate()
        .map(|(i, cl)| ClassEntry {
            index: i as u32,
            ulog2: cl.res.ulog2.max(0) as u32,
            vlog2: cl.res.vlog2.max(0) as u32,
            slices: cl.faces.len() as u32,
            levels: cl.levels,
            corner_levels: cl.corner_levels,
            bordered_levels: cl.bordered_levels,
        })
        .collect();
    let file_of = |name: &str| files.iter().find(|f| f.file == name);
    let arrays = e
        .arrays
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let one = a.kind.is_one();
            let bc = c.compressed.arrays.get(i).and_then(Option::as_ref);
            ArrayEntry {
                name: a.name.clone(),
                kind: a.kind,
                holds: a.kind.holds().to_string(),
                class: a.class,
                format: bc.map_or(a.format, |b| b.format),
                width: bc.map_or(a.width, |b| b.width),
                height: bc.map_or(a.height, |b| b.height),
                layers: a.layers,
                levels: a.levels.len() as u32,
                corner_sampled: a.kind.is_corner_sampled(),
                premultiplied_alpha: c.set.format.alpha.is_some() && !one,
                payload_bytes: payload_bytes(c, i),
                compressed: bc.is_some(),
                used_width: Some(a.width),
                used_height: Some(a.height),
                files: array_files(a, settings)
                    .into_iter()
                    .map(|f| {
                        let fe = file_of(&f);
                        FileRef {
                            file_bytes: fe.map(|x| x.file_bytes),
                            payload_bytes: fe.map(|x| x.payload_bytes),
                            file: f,
                        }
                    })
                    .collect(),
            }
        })
        .collect();
    let tables = e
        .tables
        .iter()
        .map(|t| TableEntry {
            name: t.name.clone(),
            file: format!("{}.bin", t.name),
            records: t.records,
            record_size: t.record_size,
            endianness: Endianness::Little,
            fields: t.fields.clone(),
            payload_bytes: t.bytes.len() as u64,
            notes: table_notes(&t.name).to_string(),
        })
        .collect();
    let runtimes = e
        .runtimes
        .iter()
        .map(|r| RuntimeEntry {
            runtime: r.runtime,
            layout: r.layout,
            arrays: r.arrays.clone(),
            tables: r.tables.clone(),
        })
        .collect();
    Manifest {
        format: MANIFEST_FORMAT.to_string(),
        version: MANIFEST_VERSION,
        tool: Tool::current(),
        inputs,
        mesh: match &c.set.mesh_source {
            MeshSource::File(_) => MeshOrigin::File,
            MeshSource::PtexMeta => MeshOrigin::PtexMeta,
        },
        faces: c.set.faces.len() as u32,
        source: Source {
            data_type: manifest_data_type(c.set.format.data_type),
            channels: c.set.format.nchannels as u32,
            alpha_channel: c.set.format.alpha.map(|a| a as u32),
        },
        settings: manifest_settings(settings),
        color_space: settings.color_space,
        texel_format: c.plan.format,
        coverage: if c.plan.separate_coverage {
            Coverage::OneArrays
        } else {
            Coverage::Alpha
        },
        mesh_file: "mesh.glb".to_string(),
        classes,
        arrays,
        tables,
        runtimes,
        naive_page_size: e.page_size,
        atlas: e.atlas.as_ref().map(|b| format::manifest::AtlasEntry {
            width: b.unwrapped.width,
            height: b.unwrapped.height,
            charts: b.unwrapped.charts,
            padding: b.padding,
            texels_per_unit: b.texels_per_unit,
            empty_share: b.empty_share,
        }),
        memory: memory.to_vec(),
        savings: c
            .plan
            .savings
            .iter()
            .map(|s| manifest::Saving {
                what: s.what.clone(),
                faces_changed: s.faces_changed as u64,
                bytes_before: s.bytes_before,
                bytes_after: s.bytes_after,
            })
            .collect(),
        compression: compression_entry(c, settings),
    }
}

fn compression_entry(c: &Converted, settings: &Settings) -> Option<manifest::CompressionEntry> {
    if settings.compress == crate::settings::Compression::None {
        return None;
    }
    let n = c.compressed.arrays.iter().filter(|a| a.is_some()).count() as u32;
    let m = |x: &bc::Mismatch| manifest::MismatchEntry {
        max: x.max,
        mean: x.mean,
        count: x.count,
    };
    Some(manifest::CompressionEntry {
        mode: settings.compress,
        quality: settings.bc_quality,
        compressed_arrays: n,
        uncompressed_arrays: c.encoded.arrays.len() as u32 - n,
        boundary: c
            .compressed
            .agreement
            .as_ref()
            .map(|g| manifest::BoundaryEntry {
                plain_edges: m(&g.plain_edges),
                plain_vertices: m(&g.plain_vertices),
                edges: m(&g.edges),
                vertices: m(&g.vertices),
                passes: g.passes,
                passes_run: g.passes_run,
            }),
    })
}

/// An input as the manifest records it: by file name and content hash, not by the path as
/// typed, so that the same inputs give the same manifest from any working directory.
fn input(role: InputRole, path: &Path) -> Result<Input, ConvertError> {
    let sha256 = sha256_file(path)?;
    // A path without a file name ("..", "/") cannot be hashed as a file, so the fallback to
    // the path as typed is never written; it only keeps this total.
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    Ok(Input { role, file, sha256 })
}

/// A streamed array being written from the encoder's batches: its levels at their places in
/// the layout of a KTX2 file without supercompression ([`output::ktx2_layout`]).
struct Staged {
    /// Where the levels are put: the output file itself, or (with `--zstd` or `--format png`)
    /// a scratch file that the output is made from once the levels are complete.
    file: std::fs::File,
    /// The output file's final path (for errors).
    target: PathBuf,
    level_offsets: Vec<u64>,
    /// The output file's length (with `--zstd`, known once it is compressed).
    total: u64,
    /// The array's shape (no levels).
    shape: output::TextureArray,
    /// With `--zstd`: the output file, still empty, made from `file` by [`Staged::compress`].
    zstd: Option<(std::fs::File, i32)>,
    /// Block-compressed: `file` is a scratch file that [`KtxSink::compress`] reads back, and
    /// the output file is written from the blocks.
    blocks: bool,
}

/// What [`KtxSink`] makes of the streamed arrays.
#[derive(Clone, Copy, PartialEq, Eq)]
enum SinkMode {
    /// KTX2 files without supercompression, written in place.
    Ktx2,
    /// KTX2 files with zstd at this level, each made from its levels when they are complete.
    Zstd(i32),
    /// Debug images, made level by level when the levels are complete.
    Images,
}

/// Puts the streamed arrays' levels at their places in their staged files.
struct KtxSink<'d> {
    dir: &'d mut OutputDir,
    premultiplied: bool,
    mode: SinkMode,
    /// Per array: its file when streamed.
    files: Vec<Option<Staged>>,
    /// With `--compress`: the plan and the mode, which say what arrays are compressed (those
    /// go to scratch files).
    compress: Option<(&'d Plan, crate::settings::Compression)>,
}

impl encode::LevelSink for KtxSink<'_> {
    fn open(&mut self, arrays: &[TextureArray]) -> Result<(), OutputError> {
        use std::os::unix::fs::FileExt;
        for a in arrays {
            if !a.streamed {
                self.files.push(None);
                continue;
            }
            let shape = output::TextureArray {
                format: a.format,
                width: a.width,
                height: a.height,
                layers: a.layers,
                alpha_premultiplied: self.premultiplied && !a.kind.is_one(),
                levels: vec![Vec::new(); a.levels.len()],
            };
            let name = format!("{}.ktx2", a.name);
            let layout = output::ktx2_layout(&shape).map_err(|e| e.in_file(&name))?;
            let blocks = self
                .compress
                .is_some_and(|(plan, mode)| bc::compresses(mode, a, plan));
            let (file, target, zstd) = match self.mode {
                _ if blocks => (self.dir.scratch(&name)?, self.dir.path().join(&name), None),
                SinkMode::Ktx2 => {
                    let (file, target) = self.dir.create(&name)?;
                    (file, target, None)
                }
                SinkMode::Zstd(level) => {
                    let (out, target) = self.dir.create(&name)?;
                    (self.dir.scratch(&name)?, target, Some((out, level)))
                }
                SinkMode::Images => (
                    self.dir.scratch(&a.name)?,
                    self.dir.path().join(&a.name),
                    None,
                ),
            };
            let io = |e| {
                OutputError::from(output::OutputErrorKind::io(
                    "cannot write the staged file",
                    e,
                ))
                .in_file(&target)
            };
            file.write_all_at(&layout.head, 0).map_err(io)?;
            // The padding between the levels reads as zeros.
            file.set_len(layout.total).map_err(io)?;
            self.files.push(Some(Staged {
                file,
                target,
                level_offsets: layout.level_offsets,
                total: layout.total,
                shape,
                zstd,
                blocks,
            }));
        }
        Ok(())
    }

    fn put(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        bytes: &[u8],
    ) -> Result<(), OutputError> {
        let s = self.staged(array)?;
        output::dir::write_all_at(&s.file, bytes, s.level_offsets[level] + offset)
            .map_err(|e| s.io("cannot write the staged file", e))
    }

    fn can_read(&self) -> bool {
        true
    }

    fn get(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        buf: &mut [u8],
    ) -> Result<(), OutputError> {
        use std::os::unix::fs::FileExt;
        let s = self.staged(array)?;
        s.file
            .read_exact_at(buf, s.level_offsets[level] + offset)
            .map_err(|e| s.io("cannot read back the staged file", e))
    }
}

impl KtxSink<'_> {
    /// With `--compress`: compresses the arrays ([`bc::compress_streamed`], reading the
    /// streamed ones back from their scratch files), which are then written from their
    /// blocks like arrays held in memory, their scratch files dropped.
    fn compress(
        &mut self,
        encoded: &mut encode::Encoded,
        set: &FaceSet,
        plan: &Plan,
        settings: &Settings,
    ) -> Result<bc::BcOutput, OutputError> {
        if self.compress.is_none() {
            return Ok(bc::BcOutput::default());
        }
        let out = bc::compress_streamed(encoded, &*self, set, plan, settings)?;
        for (i, a) in encoded.arrays.iter_mut().enumerate() {
            let blocks = out.arrays.get(i).is_some_and(Option::is_some);
            let Some(slot) = self.files.get_mut(i) else {
                continue;
            };
            match slot.as_ref().map(|s| s.blocks) {
                Some(staged) if staged != blocks => {
                    return Err(output::OutputErrorKind::InvalidTexture(format!(
                        "array {} was staged {} block compression",
                        a.name,
                        if staged { "for" } else { "without" }
                    ))
                    .into())
                }
                Some(true) => {
                    *slot = None;
                    a.streamed = false;
                }
                _ => {}
            }
        }
        Ok(out)
    }

    /// The staged file of a streamed array.
    fn staged(&self, array: usize) -> Result<&Staged, OutputError> {
        match self.files.get(array) {
            Some(Some(s)) => Ok(s),
            _ => Err(output::OutputErrorKind::InvalidTexture(format!(
                "array {array} is not streamed"
            ))
            .into()),
        }
    }
}

impl Staged {
    fn io(&self, what: &'static str, e: std::io::Error) -> OutputError {
        OutputError::from(output::OutputErrorKind::io(what, e)).in_file(&self.target)
    }

    /// With `--zstd`: writes the output file from the complete levels, which then replaces the
    /// scratch file (dropped, so its space is freed).
    fn compress(&mut self) -> Result<(), OutputError> {
        let Some((out, level)) = self.zstd.take() else {
            return Ok(());
        };
        self.total = output::write_ktx2_zstd_from(&self.shape, level, &self.file, &out)
            .map_err(|e| e.in_file(&self.target))?;
        self.file = out;
        Ok(())
    }

    /// Level `level`, read back whole (for a debug image).
    fn level(&self, level: usize) -> Result<Vec<u8>, OutputError> {
        use std::os::unix::fs::FileExt;
        let bytes = self.shape.level_bytes(level as u32).unwrap_or(0);
        let mut buf = vec![0u8; bytes as usize];
        self.file
            .read_exact_at(&mut buf, self.level_offsets[level])
            .map_err(|e| self.io("cannot read back the staged levels", e))?;
        Ok(buf)
    }
}

/// The encoded data, the output directory when files were laid out up front, and those files.
type Prepared = (Converted, Option<OutputDir>, Vec<Option<Staged>>);

/// Converts and writes `settings.out_dir`, replacing it whole or not at all (see
/// [`OutputDir`]); with [`Settings::incremental`], returns at once (`up_to_date`) when it
/// already holds this output.
pub fn convert(settings: &Settings) -> Result<Report, ConvertError> {
    settings.validate()?;
    // No output may be an input or inside one, nor OUTDIR hold one: before any work.
    settings.paths().check()?;
    // A directory we may not replace is refused before any work.
    output::dir::preflight(&settings.out_dir, settings.force)?;
    check_compress_early(settings)?;
    let views = load_views(settings)?;
    let mut hashed = None;
    if settings.incremental {
        match existing(settings)? {
            Existing::Current(report) => {
                write_side_files(settings, &report)?;
                return Ok(*report);
            }
            Existing::Stale(inputs) => hashed = inputs,
        }
    }
    // Hash the inputs while the faces decode (unless that was done already).
    let (inputs, c) = rayon::join(
        || match hashed.take() {
            Some(v) => Ok(v),
            None => hash_inputs(settings),
        },
        || -> Result<Prepared, ConvertError> {
            let (set, budget, plan) = load_planned(settings, views.as_ref())?;
            if arrays_in_memory(settings, &plan) {
                return Ok((
                    prepare_planned(set, budget, plan, settings, true)?,
                    None,
                    Vec::new(),
                ));
            }
            // The level offsets are known from the shapes, so the class arrays go to their
            // files as they encode (no arrays in memory): to the KTX2 files themselves, or to
            // scratch files that zstd, the debug images and block compression read back once
            // they are complete.
            let mut dir = OutputDir::begin_with(&settings.out_dir, settings.force)?;
            let mode = match (settings.format, settings.zstd) {
                (OutputFormat::Png, _) => SinkMode::Images,
                (OutputFormat::Ktx2, Some(level)) => SinkMode::Zstd(level),
                (OutputFormat::Ktx2, None) => SinkMode::Ktx2,
            };
            let mut sink = KtxSink {
                dir: &mut dir,
                premultiplied: set.format.alpha.is_some(),
                mode,
                files: Vec::new(),
                compress: (settings.compress != crate::settings::Compression::None)
                    .then_some((&plan, settings.compress)),
            };
            let pb = progress_bar(settings, &plan);
            let encoded = encode::encode_streamed(&set, &plan, settings, &|| pb.inc(1), &mut sink)?;
            pb.finish_and_clear();
            deferred_ok(&set)?;
            let mut encoded = encoded;
            add_atlas(&set, &plan, settings, &mut encoded, Some(&mut sink))?;
            let compressed = sink.compress(&mut encoded, &set, &plan, settings)?;
            let mut staged = std::mem::take(&mut sink.files);
            // The files one to a thread: a level's frame is sequential.
            staged
                .par_iter_mut()
                .flatten()
                .try_for_each(Staged::compress)?;
            Ok((
                Converted {
                    set,
                    budget,
                    plan,
                    encoded,
                    compressed,
                },
                Some(dir),
                staged,
            ))
        },
    );
    let (inputs, (mut c, dir, streamed)) = (inputs?, c?);
    let mut dir = match dir {
        Some(d) => d,
        None => OutputDir::begin_with(&settings.out_dir, settings.force)?,
    };
    let mut files: Vec<FileEntry> = Vec::new();
    fn put(
        dir: &mut OutputDir,
        files: &mut Vec<FileEntry>,
        name: String,
        bytes: &[u8],
        payload: u64,
    ) -> Result<(), ConvertError> {
        dir.write(&name, bytes)?;
        files.push(FileEntry {
            file: name,
            file_bytes: bytes.len() as u64,
            payload_bytes: payload,
        });
        Ok(())
    }
    let premult = c.set.format.alpha.is_some();
    let payloads: Vec<u64> = (0..c.encoded.arrays.len())
        .map(|i| payload_bytes(&c, i))
        .collect();
    // The levels move to the writer's type and back: no copy of the texels.
    let mut bcs = std::mem::take(&mut c.compressed.arrays);
    bcs.resize(c.encoded.arrays.len(), None);
    let mut texs: Vec<output::TextureArray> = c
        .encoded
        .arrays
        .iter_mut()
        .zip(bcs.iter_mut())
        .map(|(a, bc)| {
            let alpha_premultiplied = premult && !a.kind.is_one();
            match bc {
                Some(b) => output::TextureArray {
                    format: b.format,
                    width: b.width,
                    height: b.height,
                    layers: a.layers,
                    alpha_premultiplied,
                    levels: std::mem::take(&mut b.levels),
                },
                None => output::TextureArray {
                    format: a.format,
                    width: a.width,
                    height: a.height,
                    layers: a.layers,
                    alpha_premultiplied,
                    levels: std::mem::take(&mut a.levels),
                },
            }
        })
        .collect();
    match settings.format {
        OutputFormat::Ktx2 => {
            let opts = output::Ktx2Options {
                supercompression: match settings.zstd {
                    Some(level) => output::Supercompression::Zstd { level },
                    None => output::Supercompression::None,
                },
            };
            // Each file streams from its levels (no second copy of the output in memory),
            // the files in parallel; the streamed arrays are written already.
            let jobs: Vec<(String, _)> = c
                .encoded
                .arrays
                .iter()
                .zip(&texs)
                .filter(|(a, _)| !a.streamed)
                .map(|(a, tex)| {
                    let name = format!("{}.ktx2", a.name);
                    let opts = &opts;
                    let job = move |w: &mut dyn std::io::Write| {
                        let mut w = w;
                        output::write_ktx2_to(tex, opts, &mut w)
                    };
                    (name, job)
                })
                .collect();
            let mut sizes = dir.write_parallel(jobs)?.into_iter();
            let mut staged = streamed.into_iter();
            for (a, &payload) in c.encoded.arrays.iter().zip(&payloads) {
                let size = if a.streamed {
                    match staged.next().flatten() {
                        Some(s) => {
                            dir.finish(s.file, &s.target)?;
                            s.total
                        }
                        None => 0,
                    }
                } else {
                    staged.next();
                    sizes.next().unwrap_or(0)
                };
                files.push(FileEntry {
                    file: format!("{}.ktx2", a.name),
                    file_bytes: size,
                    payload_bytes: payload,
                });
            }
        }
        OutputFormat::Png => {
            let mut staged = streamed.into_iter();
            for (a, tex) in c.encoded.arrays.iter().zip(&texs) {
                if let Some(s) = staged.next().flatten() {
                    // One level in memory at a time.
                    for l in 0..s.level_offsets.len() {
                        let data = s.level(l)?;
                        let img = output::images::debug_image_of(&s.shape, l as u32, &data)
                            .map_err(|e| e.in_file(&a.name))?;
                        let name = img.file_name(&a.name);
                        put(&mut dir, &mut files, name, &img.bytes, data.len() as u64)?;
                    }
                    continue;
                }
                for img in output::debug_images(tex).map_err(|e| e.in_file(&a.name))? {
                    let l = img.level as usize;
                    put(
                        &mut dir,
                        &mut files,
                        img.file_name(&a.name),
                        &img.bytes,
                        tex.levels[l].len() as u64,
                    )?;
                }
            }
        }
    }
    for ((a, tex), bc) in c
        .encoded
        .arrays
        .iter_mut()
        .zip(&mut texs)
        .zip(bcs.iter_mut())
    {
        match bc {
            Some(b) => b.levels = std::mem::take(&mut tex.levels),
            None => a.levels = std::mem::take(&mut tex.levels),
        }
    }
    c.compressed.arrays = bcs;
    for t in &c.encoded.tables {
        put(
            &mut dir,
            &mut files,
            format!("{}.bin", t.name),
            &t.bytes,
            t.bytes.len() as u64,
        )?;
    }
    let faces: Vec<output::GlbFace> = c
        .set
        .faces
        .iter()
        .enumerate()
        .map(|(i, f)| output::GlbFace {
            face_id: i as u32,
            corners: f.corners,
            triangle: false,
            atlas_uv: c.encoded.atlas.as_ref().map(|b| {
                let u = &b.unwrapped;
                let n = |p: [f32; 2]| [p[0] / u.width as f32, p[1] / u.height as f32];
                let (t0, t1) = (u.uv[2 * i], u.uv[2 * i + 1]);
                [n(t0[0]), n(t0[1]), n(t0[2]), n(t1[0]), n(t1[1]), n(t1[2])]
            }),
        })
        .collect();
    let preview = c.encoded.atlas.as_ref().map(|b| b.preview.as_slice());
    let glb = output::write_glb_with(&faces, &output::GlbOptions { normals: true }, preview)
        .map_err(|e| e.in_file("mesh.glb"))?;
    put(
        &mut dir,
        &mut files,
        "mesh.glb".to_string(),
        &glb,
        glb.len() as u64,
    )?;

    let memory: Vec<Memory> = c.encoded.runtimes.iter().map(|r| memory(&c, r)).collect();
    let text = manifest(&c, settings, inputs, &files, &memory).to_json();
    put(
        &mut dir,
        &mut files,
        MANIFEST_FILE.to_string(),
        text.as_bytes(),
        text.len() as u64,
    )?;
    dir.commit()?;
    let report = Report {
        out_dir: settings.out_dir.clone(),
        faces: c.set.faces.len(),
        classes: c.plan.classes.len(),
        files,
        memory,
        savings: c.plan.savings.clone(),
        view_budget: match (&c.budget, &settings.views) {
            (Some(b), Some(vs)) => {
                let source: Vec<_> = c.set.faces.iter().map(|f| f.res).collect();
                let planned: Vec<_> = c.plan.faces.iter().map(|f| f.res).collect();
                Some(BudgetReport::new(b, &vs.file, &source, &planned))
            }
            _ => None,
        },
        up_to_date: false,
        warnings: ineffective(settings, manifest_data_type(c.set.format.data_type)),
    };
    write_side_files(settings, &report)?;
    Ok(report)
}

/// Writes the report as JSON where `--report` asks, and the depfile where `--depfile` asks
/// (also after an up-to-date skip: a build system that lost its deps log learns them again).
fn write_side_files(settings: &Settings, report: &Report) -> Result<(), ConvertError> {
    let write = |p: &PathBuf, text: &str| {
        ptex::write_atomic(p, text.as_bytes(), false).map_err(|source| ConvertError::Io {
            path: p.clone(),
            source,
        })
    };
    if let Some(p) = &settings.report {
        let mut s = serde_json::to_string_pretty(&report).unwrap_or_default();
        s.push('\n');
        write(p, &s)?;
    }
    if let Some(d) = &settings.depfile {
        let read = input_files(settings)?;
        let read: Vec<&Path> = read.iter().map(PathBuf::as_path).collect();
        let target = settings.out_dir.join(MANIFEST_FILE);
        write(d, &crate::buildsys::depfile(&target, &read))?;
    }
    Ok(())
}

/// Every file a conversion reads: the .ptx, or the face images and `faces.json` of
/// `--faces`; then the mesh and the `--views` file. What a depfile lists and the incremental
/// check compares mtimes of.
pub fn input_files(settings: &Settings) -> Result<Vec<PathBuf>, ConvertError> {
    let mut v = match &settings.faces {
        None => vec![settings.ptex.clone()],
        Some(dir) => face_files(dir)?,
    };
    v.extend(settings.mesh.clone());
    v.extend(settings.views.as_ref().map(|x| x.file.clone()));
    Ok(v)
}

/// The image files of a faces directory in id order, then its `faces.json` if any.
fn face_files(dir: &Path) -> Result<Vec<PathBuf>, ConvertError> {
    let list = mesh::faces::list(dir).map_err(FaceSetError::from)?;
    let mut v: Vec<PathBuf> = list.into_values().collect();
    let spec = dir.join(mesh::faces::SPEC_FILE);
    if spec.is_file() {
        v.push(spec);
    }
    Ok(v)
}

/// The `faces` input of the manifest: the directory's name, and one SHA-256 over its files
/// (in [`face_files`] order) as the text `NAME\0SHA256\n` per file, so that any changed,
/// added, removed or renamed image changes it.
fn faces_input(dir: &Path) -> Result<Input, ConvertError> {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for f in face_files(dir)? {
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
        h.update(name.unwrap_or_default().as_bytes());
        h.update(b"\0");
        h.update(sha256_file(&f)?.as_bytes());
        h.update(b"\n");
    }
    let hex: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    let file = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    Ok(Input {
        role: InputRole::Faces,
        file,
        sha256: hex,
    })
}

/// The inputs as the manifest records them.
fn hash_inputs(settings: &Settings) -> Result<Vec<Input>, ConvertError> {
    let mut v = match &settings.faces {
        None => vec![input(InputRole::Ptex, &settings.ptex)?],
        Some(dir) => vec![faces_input(dir)?],
    };
    if let Some(m) = &settings.mesh {
        v.push(input(InputRole::Mesh, m)?);
    }
    if let Some(views) = &settings.views {
        v.push(input(InputRole::Views, &views.file)?);
    }
    Ok(v)
}

/// What an incremental run found in OUTDIR.
enum Existing {
    /// OUTDIR holds this very output: the report from its manifest.
    Current(Box<Report>),
    /// Something else (or nothing); the inputs' hashes where they were computed on the way.
    Stale(Option<Vec<Input>>),
}

/// Whether OUTDIR's manifest records the same tool version, settings and input hashes, and
/// every file it lists is there with its listed size. The cheap checks come first, so the
/// inputs are hashed only when the rest matches.
fn existing(settings: &Settings) -> Result<Existing, ConvertError> {
    let dir = &settings.out_dir;
    // Missing, unreadable or another version's manifest: not this output.
    let Ok(m) = Manifest::read(dir) else {
        return Ok(Existing::Stale(None));
    };
    if m.tool != Tool::current() || m.settings != manifest_settings(settings) {
        return Ok(Existing::Stale(None));
    }
    // An input touched since the manifest was written is converted again, as make expects
    // (it would otherwise run the rule on every build); the hashes below catch the changes
    // that keep an old mtime (a checkout, a copy with -p).
    let written = std::fs::metadata(dir.join(MANIFEST_FILE)).and_then(|m| m.modified());
    for p in &input_files(settings)? {
        let newer = match (&written, std::fs::metadata(p).and_then(|m| m.modified())) {
            (Ok(w), Ok(t)) => t > *w,
            _ => true,
        };
        if newer {
            return Ok(Existing::Stale(None));
        }
    }
    let mut files = Vec::new();
    for (name, size) in m.listed_files() {
        let on_disk = match std::fs::metadata(dir.join(name)) {
            Ok(md) if md.is_file() => md.len(),
            _ => return Ok(Existing::Stale(None)),
        };
        if size.is_some_and(|s| s != on_disk) {
            return Ok(Existing::Stale(None));
        }
        files.push(FileEntry {
            file: name.to_string(),
            file_bytes: on_disk,
            payload_bytes: on_disk,
        });
    }
    // The manifest itself last, as a conversion lists it: the same files and bytes either way.
    let manifest_bytes = std::fs::metadata(dir.join(MANIFEST_FILE)).map_or(0, |md| md.len());
    files.push(FileEntry {
        file: MANIFEST_FILE.to_string(),
        file_bytes: manifest_bytes,
        payload_bytes: manifest_bytes,
    });
    let inputs = hash_inputs(settings)?;
    if inputs != m.inputs {
        return Ok(Existing::Stale(Some(inputs)));
    }
    // The payloads the manifest records, where it does.
    for a in &m.arrays {
        for fr in &a.files {
            if let (Some(p), Some(e)) = (
                fr.payload_bytes,
                files.iter_mut().find(|e| e.file == fr.file),
            ) {
                e.payload_bytes = p;
            }
        }
    }
    Ok(Existing::Current(Box::new(Report {
        out_dir: dir.clone(),
        faces: m.faces as usize,
        classes: m.classes.len(),
        files,
        memory: m.memory.clone(),
        savings: m
            .savings
            .iter()
            .map(|s| crate::plan::Saving {
                what: s.what.clone(),
                faces_changed: s.faces_changed as usize,
                bytes_before: s.bytes_before,
                bytes_after: s.bytes_after,
            })
            .collect(),
        view_budget: None,
        up_to_date: true,
        warnings: ineffective(settings, m.source.data_type),
    })))
}
