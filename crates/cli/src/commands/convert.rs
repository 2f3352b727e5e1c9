//! `ptexpack convert`: a mesh and its texels into what the real-time runtimes read; its
//! options (shared with `batch`) become one [`ptexpack::Settings`].

use std::path::PathBuf;

use clap::Args;

use format::{BcQuality, ColorSpace, Compression, FloatFormat, OutputFormat, Runtime};
use ptexpack::settings::{
    Settings, ViewBudgetSettings, DEFAULT_ATLAS_PADDING, DEFAULT_BC_AGREE_PASSES,
    MAX_ATLAS_PADDING, MAX_BC_AGREE_PASSES, MEMORY_MIB, ZSTD_LEVELS,
};

use super::{
    classified, input_dir, input_file, output_file, parse_power_of_two, print, writable_dir_of,
    Failure, Outcome,
};

#[derive(Args)]
pub struct ConvertArgs {
    /// The mesh (.obj, .gltf, .glb); or the .ptx alone (no --ptex) when it carries the
    /// standard mesh meta keys (PtexFaceVertCounts, PtexFaceVertIndices, PtexVertPositions).
    #[arg(value_name = "MESH|FILE.ptx")]
    mesh: Option<PathBuf>,
    /// The per-face texels (leave out when the .ptx is given first, in the mesh's place).
    #[arg(long, value_name = "FILE.ptx")]
    ptex: Option<PathBuf>,
    /// Per-face images instead of a .ptx (the layout `export` writes: ID.png or ID.exr per
    /// face, bottom row v = 0); needs MESH.
    #[arg(long, value_name = "DIR", conflicts_with = "ptex", requires = "mesh")]
    faces: Option<PathBuf>,
    /// Output directory: replaced whole at the end, or left as it was. Skipped ("up to date")
    /// when it already holds this output; see --force.
    #[arg(short, long, value_name = "OUTDIR")]
    out: PathBuf,
    #[command(flatten)]
    options: ConvertOptions,
    /// Cap each face at what these views need (VIEWS.json: cameras in the reference
    /// renderer's form with their image sizes); faces no view sees become 1x1.
    #[arg(long, value_name = "VIEWS.json")]
    views: Option<PathBuf>,
    /// With --views: keep at least K texels per pixel along each pixel's filter probe (1/64
    /// to 64; default 1).
    #[arg(long, value_name = "K", requires = "views")]
    texels_per_pixel: Option<f64>,
    /// With --views: the runtimes' sampler anisotropy (1-16, default 16; 1: isotropic, where
    /// the footprint's major axis decides the level).
    #[arg(long, value_name = "N", requires = "views")]
    anisotropy: Option<u32>,
    /// Also write the report as JSON to this file (with --views: a per-face table).
    #[arg(long, value_name = "R.json")]
    report: Option<PathBuf>,
    /// Also write a Make/Ninja depfile here (after a conversion or an up-to-date skip): the
    /// target OUTDIR/manifest.json, the prerequisites every file read (the .ptx, the mesh).
    #[arg(long, value_name = "OUT.d")]
    depfile: Option<PathBuf>,
}

/// The conversion options `convert` and `batch` share (everything but the paths).
#[derive(Args)]
pub struct ConvertOptions {
    /// Runtimes to emit: banded, discard, discard-plain, traverse, traverse-corners,
    /// bordered, naive, atlas (docs/runtimes.md says which to use; banded is the most
    /// accurate at about one lookup per sample on every preset measured).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "banded",
        hide_possible_values = true
    )]
    runtime: Vec<Runtime>,
    /// No face gets more than N texels on a side (a power of two).
    #[arg(long, value_name = "N", value_parser = parse_power_of_two)]
    max_res: Option<u32>,
    /// No face gets more than D texels per world unit (of the mesh's positions) along its
    /// sides. (bake's --texel-density is per source-texture pixel instead.)
    #[arg(long, value_name = "D")]
    texel_density: Option<f64>,
    /// At most N mip levels per texture (1: level 0 only).
    #[arg(long, value_name = "N")]
    mip_levels: Option<u32>,
    /// Texture container: ktx2, or png (PNG/EXR debug images, one per class and level).
    #[arg(long, default_value = "ktx2")]
    format: OutputFormat,
    /// Storage of 16-bit and float sources (8-bit sources stay RGBA8): f16 or f32.
    #[arg(long, default_value = "f16")]
    float: FloatFormat,
    /// Encoding of the source's 8-bit colour channels: linear, or srgb (decoded to linear
    /// for filtering, stored as RGBA8 sRGB; alpha stays linear). 8-bit sources only.
    #[arg(
        long,
        default_value = "linear",
        value_name = "SPACE",
        hide_possible_values = true
    )]
    color_space: ColorSpace,
    /// zstd supercompression of the KTX2 levels at this level (1-22).
    #[arg(long, value_name = "LEVEL", value_parser = clap::value_parser!(i32)
        .range(i64::from(*ZSTD_LEVELS.start())..=i64::from(*ZSTD_LEVELS.end())))]
    zstd: Option<i32>,
    /// MiB of texel data a conversion keeps in memory at once, roughly (default 768; per
    /// asset under batch --jobs). Above half of it, faces are read from the .ptx as they are
    /// encoded (each once) and the corner-sampled level 0 is read back from its file; the
    /// output bytes are the same. --zstd and --format png stage the arrays in scratch files
    /// (as much disk again as the uncompressed output), and so does --compress where the
    /// arrays take more than half of it (then only their blocks are held); --layout pages and
    /// the atlas hold their arrays in memory.
    #[arg(long, value_name = "MIB", value_parser = clap::value_parser!(u64)
        .range(*MEMORY_MIB.start()..=*MEMORY_MIB.end()))]
    memory: Option<u64>,
    /// How the per-face runtimes' faces lie in their textures: classes (one 2D array per
    /// resolution class, drawn class by class; traverse binds every class at once) or pages
    /// (every face's levels in rectangles of a few layers of one array per layout: any class
    /// count within WebGPU's texture limits, one draw per asset; not with --compress).
    #[arg(long, default_value = "classes")]
    layout: format::Layout,
    /// Texels of padding between the atlas runtime's charts (dilated from the charts; 0-64,
    /// default 4). With the atlas runtime only.
    #[arg(long, value_name = "N",
          value_parser = clap::value_parser!(u32).range(0..=i64::from(MAX_ATLAS_PADDING)))]
    atlas_padding: Option<u32>,
    /// Block-compress the arrays: none, auto (8-bit colour BC7, grey 8-bit BC5, HDR colour
    /// BC6H, one-arrays BC4), bc7, bc1 (opaque sources), bc5 (grey 8-bit sources), bc6h (HDR
    /// colour without alpha; coverage moves to BC4 one-arrays). KTX2 only.
    #[arg(
        long,
        default_value = "none",
        value_name = "FORMAT",
        hide_possible_values = true
    )]
    compress: Compression,
    /// Encoder effort for BC7: ultra-fast, very-fast, fast, basic, slow (default fast). With
    /// --compress only.
    #[arg(long, value_name = "Q", hide_possible_values = true)]
    bc_quality: Option<BcQuality>,
    /// Boundary agreement passes after compressing (0-32, default 4; 0: plain per-face
    /// encoding). With --compress only.
    #[arg(long, value_name = "N",
          value_parser = clap::value_parser!(u32).range(0..=i64::from(MAX_BC_AGREE_PASSES)))]
    bc_agree_passes: Option<u32>,
    /// Print nothing on success (no summary, no progress bar); errors and warnings still go
    /// to stderr. What a build step wants.
    #[arg(short, long)]
    pub quiet: bool,
    /// Convert even when the output directory already holds this output (same inputs,
    /// settings and ptexpack version), and replace a non-empty output directory that ptexpack
    /// did not write.
    #[arg(long)]
    force: bool,
}

impl ConvertOptions {
    /// Refuses a flag that can do nothing with the others given (what only the flags decide;
    /// the settings carry defaults and cannot tell a flag given from its default).
    pub fn check(&self) -> Result<(), Failure> {
        let uncompressed = self.compress == Compression::None;
        if self.bc_quality.is_some() && uncompressed {
            return Err(Failure::usage(
                "--bc-quality sets the BC7 encoder's effort and does nothing without --compress",
            ));
        }
        if self.bc_agree_passes.is_some() && uncompressed {
            return Err(Failure::usage(
                "--bc-agree-passes agrees compressed boundaries and does nothing without --compress",
            ));
        }
        if self.atlas_padding.is_some() && !self.runtime.contains(&Runtime::Atlas) {
            return Err(Failure::usage(
                "--atlas-padding does nothing without the atlas runtime (--runtime ...,atlas)",
            ));
        }
        Ok(())
    }

    /// The settings these options give a conversion of `ptex` (with `mesh`) into `out`.
    pub fn settings(&self, mesh: Option<PathBuf>, ptex: PathBuf, out: PathBuf) -> Settings {
        let mut s = Settings::new(mesh, ptex, out);
        s.runtimes = self.runtime.clone();
        s.max_res = self.max_res;
        s.texel_density = self.texel_density;
        s.mip_levels = self.mip_levels;
        s.format = self.format;
        s.float_format = self.float;
        s.color_space = self.color_space;
        s.zstd = self.zstd;
        if let Some(m) = self.memory {
            s.memory = m << 20;
        }
        s.atlas_padding = self.atlas_padding.unwrap_or(DEFAULT_ATLAS_PADDING);
        s.layout = self.layout;
        s.compress = self.compress;
        s.bc_quality = self.bc_quality.unwrap_or_default();
        s.bc_agree_passes = self.bc_agree_passes.unwrap_or(DEFAULT_BC_AGREE_PASSES);
        s.progress = !self.quiet;
        s.force = self.force;
        s.incremental = !self.force;
        s
    }
}

pub fn run(a: ConvertArgs) -> Outcome {
    a.options.check()?;
    let (mesh, ptex) = ptexpack::settings::mesh_and_ptex(a.mesh, a.ptex, a.faces.is_some())
        .map_err(|e| Failure::Usage(e.into()))?;
    let quiet = a.options.quiet;
    let mut s = a.options.settings(mesh, ptex.unwrap_or_default(), a.out);
    s.faces = a.faces;
    s.report = a.report;
    s.depfile = a.depfile;
    if let Some(file) = a.views {
        let mut v = ViewBudgetSettings::new(file);
        v.texels_per_pixel = a.texels_per_pixel.unwrap_or(v.texels_per_pixel);
        v.anisotropy = a.anisotropy.unwrap_or(v.anisotropy);
        s.views = Some(v);
    }
    // The options first: a bad value is refused before any path is looked at.
    s.validate().map_err(|e| Failure::Usage(e.into()))?;
    // Then no output may be an input or another output (the library checks it again).
    s.paths().check().map_err(|e| Failure::Usage(e.into()))?;
    if let Some(m) = &s.mesh {
        input_file(m)?;
    }
    match &s.faces {
        Some(d) => input_dir(d)?,
        None => input_file(&s.ptex)?,
    }
    if let Some(r) = &s.report {
        output_file(r, "--report", None)?;
    }
    if let Some(d) = &s.depfile {
        // Inside OUTDIR (ninja's `$out.d`) it is written after the swap, so that directory
        // need not exist yet.
        if d.parent() != Some(s.out_dir.as_path()) {
            writable_dir_of(d, "depfile")?;
        }
    }
    let report = ptexpack::convert(&s).map_err(classified)?;
    for w in &report.warnings {
        eprintln!("ptexpack: warning: {w}");
    }
    if quiet {
        return Ok(std::process::ExitCode::SUCCESS);
    }
    print(&report.to_string())
}
