//! ptexpack-reference: the CPU reference renderer and image metrics, the ground truth and the
//! rulers of the verifier (DESIGN.md §2 "source asset → CPU reference → images → metrics",
//! §7.2, §7.3). CPU only, deterministic at any thread count, no GPU needed. It reads the source
//! asset with `ptex` and `mesh` and shares `format`'s sRGB; it depends on nothing of the
//! converter or the verifier (the converter's view budget uses its cameras and rasteriser, so
//! that a budget is made by the conventions the verifier renders by).
//!
//! One stage per file, in data-flow order; each file imports only the files above it (and the
//! leaves), so there is no import cycle:
//! - leaves, importing no stage: [`conventions`] (the camera, raster and face-frame rules,
//!   fixed once and shared with the GPU path), [`error`], `vec` (3-vector helpers), `rng`;
//! - [`scene`]: the scene description (camera, image size, Ptex quad faces, and the texture
//!   as a pure description, [`scene::TextureDesc`]) in its procedural JSON form and as the
//!   built-in presets of §7.1;
//! - [`procedural`]: the [`Signal`] seam (what the renderer evaluates at a surface point),
//!   the analytic textures (`TextureDesc::build`), and their bake into per-face texels;
//! - [`raster`]: the stratified-supersampling rasteriser (image, coverage, face-edge mask);
//! - [`image_io`]: EXR and PNG reading and writing (of [`Rendered`] images);
//! - [`metrics`]: error statistics, seam excess, step ratio, error-by-distance profile,
//!   heatmaps (on [`image_io`]'s images);
//! - [`views`]: VIEWS.json, the cameras (with image sizes) a scene will be seen from — what
//!   `convert --views` budgets from and `verify` renders;
//! - [`asset`]: asset scenes (a mesh and a .ptx, the asset's continuous signal as the
//!   [`Signal`]), procedural scenes written out as real assets, and loading a scene by name
//!   or file ([`Scene::load`], [`Scene::from_json_str`]: presets, `asset:PTX[:VIEW]`, both
//!   JSON forms), which needs both forms and so sits above them;
//! - this file: `ptexpack reference` (load, render, write).
//!
//! So `scene` → `procedural` → `raster` → `asset`, read "is imported by". Only [`asset`]
//! reads Ptex files or mesh topology; the renderer sees a [`Signal`].

pub mod asset;
pub mod conventions;
pub mod error;
pub mod image_io;
pub mod metrics;
pub mod procedural;
pub mod raster;
mod rng;
pub mod scene;
mod vec;
pub mod views;

pub use error::{ReferenceError, Result};
pub use procedural::{Signal, SurfacePoint};
pub use raster::{render, RenderSettings, Rendered};
pub use scene::{Camera, Face, Scene};

use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// What `render_scene_to_exr` did, for the CLI to print or serialise.
#[derive(Debug, Clone, Serialize)]
pub struct RenderReport {
    pub scene: String,
    pub output: PathBuf,
    pub edges_png: Option<PathBuf>,
    pub width: u32,
    pub height: u32,
    pub samples_per_axis: u32,
    pub seed: Option<u64>,
    pub faces: usize,
    pub triangles: usize,
    /// Pixels with at least one sample on the surface.
    pub covered_pixels: usize,
    /// Pixels in the projected face-edge mask.
    pub edge_pixels: usize,
    pub render_seconds: f64,
}

impl fmt::Display for RenderReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: scene {}, {}x{} px, {}x{} samples/px ({}), {} faces, {} triangles",
            self.output.display(),
            self.scene,
            self.width,
            self.height,
            self.samples_per_axis,
            self.samples_per_axis,
            match self.seed {
                Some(s) => format!("jitter seed {s}"),
                None => "regular grid".to_string(),
            },
            self.faces,
            self.triangles
        )?;
        write!(
            f,
            "covered {} px, edge mask {} px, rendered in {:.3} s",
            self.covered_pixels, self.edge_pixels, self.render_seconds
        )?;
        if let Some(p) = &self.edges_png {
            write!(f, "\nedge mask: {}", p.display())?;
        }
        Ok(())
    }
}

/// Options of `ptexpack reference` beyond the scene.
#[derive(Debug, Clone, Default)]
pub struct ReferenceOptions {
    /// Samples per pixel axis (n of n×n); `None` = [`conventions::DEFAULT_SAMPLES_PER_AXIS`].
    pub samples_per_axis: Option<u32>,
    /// Jitter seed; `None` = regular n×n grid (sample centres of the strata).
    pub seed: Option<u64>,
    /// Image size override (width, height).
    pub size: Option<(u32, u32)>,
    /// Also write the face-edge mask as a PNG here.
    pub edges_png: Option<PathBuf>,
}

/// `ptexpack reference --scene NAME|asset:PTX[:VIEW]|FILE.json -o OUT.exr [--spp N] [--seed S]
/// [--size WxH]`: loads a preset (by name), an asset view or a JSON scene file, renders it with
/// its texture (procedural, or the asset's continuous signal) and
/// writes OUT.exr (channels R, G, B, A = coverage, `face` = dominant face id, `edge` = mask).
pub fn render_scene_to_exr(
    scene: &str,
    out: &Path,
    opts: &ReferenceOptions,
) -> Result<RenderReport> {
    let mut scene = Scene::load(scene)?;
    if let Some((w, h)) = opts.size {
        scene.width = w;
        scene.height = h;
    }
    let settings = RenderSettings {
        samples_per_axis: opts
            .samples_per_axis
            .unwrap_or(conventions::DEFAULT_SAMPLES_PER_AXIS),
        seed: opts.seed,
    };
    let origin = PathBuf::from(format!("<scene {}>", scene.name));
    scene.validate(&origin)?;
    settings.validate()?;
    let start = std::time::Instant::now();
    let rendered = asset::render_scene(&scene, &settings)?;
    let render_seconds = start.elapsed().as_secs_f64();
    image_io::write_rendered_exr(out, &rendered)?;
    if let Some(p) = &opts.edges_png {
        image_io::write_mask_png(p, rendered.width, rendered.height, &rendered.edge_mask)?;
    }
    Ok(RenderReport {
        scene: scene.name.clone(),
        output: out.to_path_buf(),
        edges_png: opts.edges_png.clone(),
        width: rendered.width,
        height: rendered.height,
        samples_per_axis: settings.samples_per_axis,
        seed: settings.seed,
        faces: scene.faces.len(),
        triangles: rendered.triangles,
        covered_pixels: rendered.alpha.iter().filter(|&&a| a > 0.0).count(),
        edge_pixels: rendered.edge_mask.iter().filter(|&&m| m).count(),
        render_seconds,
    })
}
