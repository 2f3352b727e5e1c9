//! `ptexpack convert`: a mesh and its texels into what the real-time runtimes read; its
//! options (shared with `batch`) become one [`ptexpack::Settings`].

use std::path::{Path, PathBuf};

use anyhow::Context;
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
    /// The mesh (.obj, .gltf, .glb). Leave out when the .ptx carries the standard mesh meta
    /// keys (PtexFaceVertCounts, PtexFaceVertIndices, PtexVertPositions).
    mesh: Option<PathBuf>,
    /// The per-face texels.
    #[arg(long, required_unless_present = "faces")]
    ptex: Option<PathBuf>,
    /// Per-face images instead of a .ptx (the layout `export --faces` writes: ID.png or
    /// ID.exr per face, bottom row v = 0); needs MESH.
    #[arg(long, value_name = "DIR", conflicts_with = "ptex", requires = "mesh")]
    faces: Option<PathBuf>,
    /// Output directory: replaced whole at the end, or left as it was. Skipped ("up to date")
    /// when it already holds this output; see --force.
    #[arg(short, long)]
    out: PathBuf,
    #[command(flatten)]
    options: ConvertOptions,
    /// Cap each face at what these views need (VIEWS.json: cameras in the reference
    /// renderer's form with their image sizes); faces no view sees become 1x1.
    #[arg(long, value_name = "VIEWS.json")]
    views: Option<PathBuf>,
    /// With --views: keep at least K texels per pixel along each pixel's filter probe.
    #[arg(long, value_name = "K", requires = "views")]
    texels_per_pixel: Option<f64>,
    /// With --views: the runtimes' sampler anisotropy (1-16; 1: isotropic, where the
    /// footprint's major axis decides the level).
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
    /// No face gets more than D texels per world unit along its sides.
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
    /// encoded and the corner-sampled level 0 is made twice; the output bytes are the same
    /// (not with --zstd or --format png, which hold every array in memory).
    #[arg(long, value_name = "MIB", value_parser = clap::value_parser!(u64)
        .range(*MEMORY_MIB.start()..=*MEMORY_MIB.end()))]
    memory: Option<u64>,
    /// Texels of padding between the atlas runtime's charts (dilated from the charts).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_ATLAS_PADDING,
          value_parser = clap::value_parser!(u32).range(0..=i64::from(MAX_ATLAS_PADDING)))]
    atlas_padding: u32,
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
    /// Encoder effort for BC7: ultra-fast, very-fast, fast, basic, slow.
    #[arg(
        long,
        default_value = "fast",
        value_name = "Q",
        hide_possible_values = true
    )]
    bc_quality: BcQuality,
    /// Boundary agreement passes after compressing (0: plain per-face encoding).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_BC_AGREE_PASSES,
          value_parser = clap::value_parser!(u32).range(0..=i64::from(MAX_BC_AGREE_PASSES)))]
    bc_agree_passes: u32,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// Convert even when the output directory already holds this output (same inputs,
    /// settings and ptexpack version), and replace a non-empty output directory that ptexpack
    /// did not write.
    #[arg(long)]
    force: bool,
}

impl ConvertOptions {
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
        s.atlas_padding = self.atlas_padding;
        s.compress = self.compress;
        s.bc_quality = self.bc_quality;
        s.bc_agree_passes = self.bc_agree_passes;
        s.progress = !self.quiet;
        s.force = self.force;
        s.incremental = !self.force;
        s
    }
}

pub fn run(a: ConvertArgs) -> Outcome {
    let target = a.out.join(format::manifest::MANIFEST_FILE);
    let mut s = a
        .options
        .settings(a.mesh, a.ptex.unwrap_or_default(), a.out);
    s.faces = a.faces;
    s.report = a.report;
    if let Some(file) = a.views {
        let mut v = ViewBudgetSettings::new(file);
        v.texels_per_pixel = a.texels_per_pixel.unwrap_or(v.texels_per_pixel);
        v.anisotropy = a.anisotropy.unwrap_or(v.anisotropy);
        s.views = Some(v);
    }
    // The options first: a bad value is refused before any path is looked at.
    s.validate().map_err(|e| Failure::Usage(e.into()))?;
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
    if let Some(d) = &a.depfile {
        // Inside OUTDIR (ninja's `$out.d`) it is written after the swap, so that directory
        // need not exist yet.
        if d.parent() != Some(s.out_dir.as_path()) {
            writable_dir_of(d, "depfile")?;
        }
    }
    let report = ptexpack::convert(&s).map_err(classified)?;
    if let Some(d) = &a.depfile {
        // Also on an up-to-date skip: a build system that lost its deps log still learns them.
        let read = ptexpack::convert::input_files(&s).map_err(classified)?;
        let read: Vec<&Path> = read.iter().map(PathBuf::as_path).collect();
        let text = ptexpack::buildsys::depfile(&target, &read);
        ptex::write_atomic(d, text.as_bytes(), false)
            .with_context(|| format!("{}: writing the depfile", d.display()))?;
    }
    print(&report.to_string())
}
