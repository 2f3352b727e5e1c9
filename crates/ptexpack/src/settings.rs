//! The one value that carries every conversion option down the pipeline (gltfpack style): the
//! CLI fills it from flags, library users build it in code, and no stage reads anything else.

use std::path::PathBuf;

// The closed vocabularies of the options live in the format crate (what an engine links);
// re-exported so that `ptexpack::settings::Runtime` and the rest keep their paths.
pub use format::vocab::{
    BcQuality, ColorSpace, Compression, FloatFormat, OutputFormat, Reconstruction, Runtime,
};

/// Boundary agreement passes under compression unless given (`--bc-agree-passes`).
pub const DEFAULT_BC_AGREE_PASSES: u32 = 4;

/// Largest `--bc-agree-passes`.
pub const MAX_BC_AGREE_PASSES: u32 = 32;

/// `--texels-per-pixel` unless given.
pub const DEFAULT_TEXELS_PER_PIXEL: f64 = 1.0;
/// Range of `--texels-per-pixel` (a budget outside it is a typo, not a budget).
pub const TEXELS_PER_PIXEL_RANGE: (f64, f64) = (1.0 / 64.0, 64.0);
/// `--anisotropy` unless given: what the runtimes' samplers use (DESIGN §4).
pub const DEFAULT_ANISOTROPY: u32 = 16;
/// Largest `--anisotropy` (what GPUs offer).
pub const MAX_ANISOTROPY: u32 = 16;

/// `--atlas-padding` unless given.
pub const DEFAULT_ATLAS_PADDING: u32 = 4;
/// Largest `--atlas-padding`.
pub const MAX_ATLAS_PADDING: u32 = 64;

/// zstd's levels (`--zstd`).
pub const ZSTD_LEVELS: std::ops::RangeInclusive<i32> = 1..=22;

/// `--memory` unless given: 768 MiB.
pub const DEFAULT_MEMORY: u64 = 768 << 20;
/// Range of `--memory` in MiB.
pub const MEMORY_MIB: std::ops::RangeInclusive<u64> = 16..=1 << 30;

/// The names and extensions of the files a conversion writes into OUTDIR (what a depfile or a
/// report inside it may not be called).
pub const OUTDIR_FILES: &[&str] = &["manifest.json", "mesh.glb"];
pub const OUTDIR_EXTENSIONS: &[&str] = &["ktx2", "bin", "png", "exr"];

/// Extensions of files (inputs and outputs of the workspace) that `-o OUTDIR` is surely not
/// meant to be.
const FILE_EXTENSIONS: &[&str] = &[
    "ktx2", "ktx", "ptx", "obj", "gltf", "glb", "json", "png", "exr", "bin", "d",
];

/// An option that is wrong whatever the input (a usage error), found by
/// [`Settings::validate`] before any file is read. The message names the flag.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct SettingsError(pub String);

/// The mesh and the .ptx of a conversion as the user named them, sorted out before any input
/// is read: a Ptex file where the mesh goes (`convert FILE.ptx`, by name or magic number) is
/// the texels, its mesh meta keys standing in for the mesh — also when `--ptex` names that
/// same file again. Returns (mesh, ptex); `ptex` is `None` only where `faces` gives the texels.
pub fn mesh_and_ptex(
    mesh: Option<PathBuf>,
    ptex: Option<PathBuf>,
    faces: bool,
) -> Result<(Option<PathBuf>, Option<PathBuf>), SettingsError> {
    let ptex_as_mesh = mesh.as_deref().is_some_and(mesh::is_ptex_file) && !faces;
    match (mesh, ptex) {
        (Some(m), None) if ptex_as_mesh => Ok((None, Some(m))),
        (Some(m), Some(p)) if ptex_as_mesh => {
            if mesh::paths::resolve(&m) == mesh::paths::resolve(&p) {
                Ok((None, Some(p)))
            } else {
                Err(SettingsError(format!(
                    "{}: is a Ptex file, not a mesh, and --ptex names another ({}): give the \
                     mesh (.obj, .gltf, .glb) first, or leave it out when the .ptx carries the \
                     mesh meta keys",
                    m.display(),
                    p.display()
                )))
            }
        }
        (m, None) if !faces => Err(SettingsError(match m {
            Some(m) => format!(
                "{}: no texels for this mesh: give --ptex FILE.ptx or --faces DIR",
                m.display()
            ),
            None => "no input: give FILE.ptx (its mesh meta keys stand in for the mesh), \
                     MESH --ptex FILE.ptx, or MESH --faces DIR"
                .to_string(),
        })),
        (m, p) => Ok((m, p)),
    }
}

/// The budget from the views the scene will be seen from (`--views`, `crate::plan::budget`).
#[derive(Debug, Clone, PartialEq)]
pub struct ViewBudgetSettings {
    /// VIEWS.json (`reference::views`).
    pub file: PathBuf,
    /// Texels per pixel kept along each pixel's probe (`--texels-per-pixel`, default 1).
    pub texels_per_pixel: f64,
    /// Anisotropy of the runtimes' samplers (`--anisotropy`, default 16; 1: isotropic, where
    /// the footprint's major axis decides).
    pub anisotropy: u32,
}

impl ViewBudgetSettings {
    /// The defaults: 1 texel per pixel, anisotropy 16.
    pub fn new(file: PathBuf) -> Self {
        Self {
            file,
            texels_per_pixel: DEFAULT_TEXELS_PER_PIXEL,
            anisotropy: DEFAULT_ANISOTROPY,
        }
    }
}

/// Every option of a conversion.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The mesh (.obj, .gltf, .glb); `None`: rebuilt from the .ptx's standard mesh meta keys.
    pub mesh: Option<PathBuf>,
    /// The per-face texels.
    pub ptex: PathBuf,
    /// Output directory (created; written atomically).
    pub out_dir: PathBuf,
    /// Runtimes to emit, in any order (duplicates ignored).
    pub runtimes: Vec<Runtime>,
    /// Cap on a face's texels per side (a power of two is not required; the cap is rounded
    /// down to one).
    pub max_res: Option<u32>,
    /// Cap in texels per world unit along each face axis.
    pub texel_density: Option<f64>,
    /// Cap each face at what the views need (`None`: no view budget).
    pub views: Option<ViewBudgetSettings>,
    /// At most this many mip levels per texture (1 = level 0 only); `None`: full chains.
    pub mip_levels: Option<u32>,
    pub float_format: FloatFormat,
    /// Encoding of 8-bit colour channels (sRGB is refused for other sources).
    pub color_space: ColorSpace,
    pub format: OutputFormat,
    /// zstd supercompression level for KTX2 (`None`: none).
    pub zstd: Option<i32>,
    /// Block compression of the arrays (KTX2 only).
    pub compress: Compression,
    pub bc_quality: BcQuality,
    /// Passes of the boundary agreement under compression (0: plain per-face encoding).
    pub bc_agree_passes: u32,
    /// Also write the report as JSON here.
    pub report: Option<PathBuf>,
    /// Also write a Make/Ninja depfile here (target OUTDIR/manifest.json, prerequisites every
    /// file read), after a conversion or an up-to-date skip.
    pub depfile: Option<PathBuf>,
    pub reconstruction: Reconstruction,
    /// Per-face images ([`mesh::faces`]) to read instead of `ptex` (which is then
    /// unused); they need `mesh`.
    pub faces: Option<PathBuf>,
    /// Show a progress bar on stderr when it is a terminal and the job is long.
    pub progress: bool,
    /// Replace a non-empty output directory that ptexpack did not write.
    pub force: bool,
    /// Skip the conversion when the output directory's manifest records the same inputs,
    /// settings and tool version (the CLI's default; `--force` turns it off).
    pub incremental: bool,
    /// Bytes of texel data a conversion keeps in memory at once, roughly (`--memory`): the
    /// decoded source texels stay resident while they take at most half of it (else the faces
    /// are read from the .ptx as encoding needs them, through a cache of a quarter of it),
    /// and so does the corner-sampled level 0 that the boundary agreement changes (else it
    /// is read back from its file or made a second time after the agreement), and so do the
    /// arrays `--compress` compresses (else they are read back from scratch files a run of
    /// layers at a time). It changes the time and the peak memory of a conversion, never its
    /// bytes.
    pub memory: u64,
    /// Texels of padding between the atlas runtime's charts (`--atlas-padding`, default 4).
    pub atlas_padding: u32,
    /// How the per-face runtimes' faces lie in their textures (`--layout`).
    pub layout: format::Layout,
}

impl Settings {
    /// The defaults of the CLI: the banded runtime (docs/runtimes.md: the most accurate on
    /// every preset at about one lookup per sample), RGBA16F for non-8-bit sources, KTX2.
    pub fn new(mesh: Option<PathBuf>, ptex: PathBuf, out_dir: PathBuf) -> Self {
        Self {
            mesh,
            ptex,
            out_dir,
            runtimes: vec![Runtime::Banded],
            max_res: None,
            texel_density: None,
            views: None,
            mip_levels: None,
            float_format: FloatFormat::F16,
            color_space: ColorSpace::Linear,
            format: OutputFormat::Ktx2,
            zstd: None,
            compress: Compression::None,
            bc_quality: BcQuality::default(),
            bc_agree_passes: DEFAULT_BC_AGREE_PASSES,
            report: None,
            depfile: None,
            reconstruction: Reconstruction::default(),
            faces: None,
            progress: false,
            force: false,
            incremental: false,
            memory: DEFAULT_MEMORY,
            atlas_padding: DEFAULT_ATLAS_PADDING,
            layout: format::Layout::Classes,
        }
    }

    /// The runtimes asked for, sorted and without duplicates (the output order).
    pub fn runtime_set(&self) -> Vec<Runtime> {
        let mut r = self.runtimes.clone();
        r.sort();
        r.dedup();
        r
    }

    pub fn wants(&self, r: Runtime) -> bool {
        self.runtimes.contains(&r)
    }

    /// What the conversion reads and writes, for the output-path rule ([`mesh::paths`]): the
    /// texels, mesh and views file are inputs; OUTDIR is replaced whole (so it may hold none
    /// of them, nor the current directory); the report and the depfile are written after it,
    /// so they may sit directly in it (ninja's `$out.d`) but not be one of its files.
    pub fn paths(&self) -> mesh::paths::Paths {
        let mut p = mesh::paths::Paths::new();
        match &self.faces {
            Some(d) => p.input("--faces", d),
            None => p.input("--ptex", &self.ptex),
        };
        if let Some(m) = &self.mesh {
            p.input("MESH", m);
        }
        if let Some(v) = &self.views {
            p.input("--views", &v.file);
        }
        if let Ok(cwd) = std::env::current_dir() {
            p.kept("the current directory", &cwd);
        }
        p.replaced_dir("-o", &self.out_dir, OUTDIR_FILES, OUTDIR_EXTENSIONS);
        if let Some(r) = &self.report {
            p.output_after("--report", r);
        }
        if let Some(d) = &self.depfile {
            p.output_after("--depfile", d);
        }
        p
    }

    /// Refuses every option value that is wrong whatever the input — a range, or a
    /// combination of options that cannot go together — before a byte of input is read (the
    /// conversion calls it first; the CLI before it looks at any path). What depends on the
    /// input (sRGB of a float source, a compression the source's channels cannot take) is
    /// checked once the input's header is read.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let bad = |m: String| Err(SettingsError(m));
        if self.max_res == Some(0) {
            return bad("--max-res must be at least 1".into());
        }
        if let Some(d) = self.texel_density {
            if !(d > 0.0 && d.is_finite()) {
                return bad("--texel-density must be a positive number".into());
            }
        }
        if self.mip_levels == Some(0) {
            return bad("--mip-levels must be at least 1".into());
        }
        if let Some(z) = self.zstd {
            if !ZSTD_LEVELS.contains(&z) {
                return bad(format!(
                    "--zstd {z}: must be in {}..={}",
                    ZSTD_LEVELS.start(),
                    ZSTD_LEVELS.end()
                ));
            }
        }
        // `memory` takes any byte count (0: every face streamed); the flag's MiB range
        // (MEMORY_MIB) is the CLI's, which checks it while parsing.
        if self.bc_agree_passes > MAX_BC_AGREE_PASSES {
            return bad(format!(
                "--bc-agree-passes {}: must be in 0..={MAX_BC_AGREE_PASSES}",
                self.bc_agree_passes
            ));
        }
        if self.atlas_padding > MAX_ATLAS_PADDING {
            return bad(format!(
                "--atlas-padding {}: must be in 0..={MAX_ATLAS_PADDING}",
                self.atlas_padding
            ));
        }
        if let Some(v) = &self.views {
            let k = v.texels_per_pixel;
            let (lo, hi) = TEXELS_PER_PIXEL_RANGE;
            if !(k.is_finite() && (lo..=hi).contains(&k)) {
                return bad(format!("--texels-per-pixel {k}: must be in [{lo}, {hi}]"));
            }
            if !(1..=MAX_ANISOTROPY).contains(&v.anisotropy) {
                return bad(format!(
                    "--anisotropy {}: must be in 1..={MAX_ANISOTROPY}",
                    v.anisotropy
                ));
            }
        }
        if self.zstd.is_some() && self.format != OutputFormat::Ktx2 {
            return bad("--zstd supercompresses KTX2 levels; it needs --format ktx2".into());
        }
        if !self.out_dir.is_dir() {
            let ext = self.out_dir.extension().and_then(|e| e.to_str());
            if let Some(e) =
                ext.filter(|e| FILE_EXTENSIONS.iter().any(|f| f.eq_ignore_ascii_case(e)))
            {
                return bad(format!(
                    "-o {}: names the output directory, and this looks like a .{e} file; \
                     convert writes a directory of files (name it without the extension)",
                    self.out_dir.display()
                ));
            }
        }
        if self.compress != Compression::None && self.format != OutputFormat::Ktx2 {
            return bad(format!(
                "--compress {} needs --format ktx2 (debug images hold texels)",
                self.compress.name()
            ));
        }
        if let (Some(dir), None) = (&self.faces, &self.mesh) {
            return bad(format!(
                "--faces {}: per-face images need the mesh (give it as MESH)",
                dir.display()
            ));
        }
        if self.layout == format::Layout::Pages && self.compress != Compression::None {
            return bad(format!(
                "--compress {} takes --layout classes: block compression needs rectangles on \
                 4×4 blocks, which pages of small faces do not have",
                self.compress.name()
            ));
        }
        Ok(())
    }
}
