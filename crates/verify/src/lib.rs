//! ptexpack-verify: the GPU verifier (DESIGN.md §2 "written asset → verifier → renders", §7):
//! renders each runtime's data from an output directory with wgpu, at MSAA 1/2/4/8 where the
//! adapter has the rate, and measures it against the CPU reference of the same scene with
//! `reference::metrics`.
//!
//! It is a client of the files on disk, as an engine is: [`load`] reads OUTDIR through the
//! typed manifest of `format` (KTX2 through the `ktx2` reader, the tables, `mesh.glb` through
//! `gltf`), so a writer bug shows in its renders. It depends on `format`, `reference` and
//! `ptex` (half floats, the atomic writer), never on the converter crate `ptexpack` — not even
//! in its tests, which the manifests' layering test checks (crates/cli/tests/it/layering.rs)
//! — so it cannot see the converter's memory; it reads the vocabulary (runtimes, array kinds,
//! texel formats) as the manifest's typed values, never out of names. Nor does it use the Ptex
//! filters:
//! the reference of an asset is its continuous signal (`reference::asset`), so an error
//! measured here is the runtime's, not the bake's.
//!
//! - [`gpu`]: the device and what the adapter can do;
//! - [`load`]: the output directory as typed, checked data;
//! - [`render`]: one runtime's resources, shaders and draws (the `.wgsl` files beside it);
//! - this file: a scene's runs — reference, renders, metrics, images — and `report.json`;
//! - [`tradeoff`]: Pareto fronts, iso-time, memory split and budget-sweep points;
//! - [`chart`] and [`html`]: the report's SVG charts and `index.html`.

pub mod chart;
pub mod error;
pub mod gpu;
pub mod html;
pub mod load;
pub mod render;
pub mod tradeoff;

use std::path::{Path, PathBuf};

use serde::Serialize;

use reference::metrics::{self, Annotations};
use reference::{image_io, RenderSettings, Scene};

pub use error::VerifyError;
pub use format::Runtime;
pub use gpu::{AdapterReport, DeviceLimits, Gpu};
pub use load::Asset;
pub use render::{report_order, report_rank, Prepare, Prepared, View};

/// MSAA rates the verifier asks for by default.
pub const DEFAULT_MSAA: [u32; 4] = [1, 2, 4, 8];

/// A pixel is a black hole where the render is below this and the reference above
/// [`BLACK_REFERENCE`] (max over RGB, linear).
pub const BLACK_RENDER: f32 = 0.05;
pub const BLACK_REFERENCE: f32 = 0.3;

/// What to render and where the images go.
#[derive(Debug, Clone)]
pub struct Options {
    /// Runtimes to render (`None`: every runtime the asset was converted for).
    pub runtimes: Option<Vec<Runtime>>,
    pub msaa: Vec<u32>,
    /// n of the reference's n×n samples per pixel.
    pub spp: u32,
    /// Write renders (PNG, sRGB-encoded for viewing), heatmaps and the reference here.
    pub images: Option<PathBuf>,
    /// Timed frames per run after [`WARMUP_FRAMES`] (0: no timing).
    pub frames: u32,
    /// Image size of the timed frames (separate from the accuracy size); `None`: each view's
    /// own render size (the default on a CPU adapter, where 1024x1024 takes minutes a scene).
    pub time_size: Option<(u32, u32)>,
    /// Each heatmap on its own scale (its run's p99.9) instead of one scale per scene (the
    /// largest p99.9 of the scene's runs, so colours compare across runtimes and rates).
    pub heatmap_per_image: bool,
}

/// Frames rendered and thrown away before a run is timed (pipeline compilation, caches).
pub const WARMUP_FRAMES: u32 = 3;
/// Defaults of `--frames` and `--time-size`.
pub const DEFAULT_FRAMES: u32 = 10;
pub const DEFAULT_TIME_SIZE: (u32, u32) = (1024, 1024);
/// Defaults of `--frames` on a CPU adapter (lavapipe, llvmpipe), where the time is the
/// rasteriser's on the CPU, not a GPU figure, and the timing is at the render size: a default
/// `verify` in minutes, not most of an hour.
pub const CPU_DEFAULT_FRAMES: u32 = 3;

impl Default for Options {
    fn default() -> Self {
        Options {
            runtimes: None,
            msaa: DEFAULT_MSAA.to_vec(),
            spp: reference::conventions::DEFAULT_SAMPLES_PER_AXIS,
            images: None,
            frames: DEFAULT_FRAMES,
            time_size: Some(DEFAULT_TIME_SIZE),
            heatmap_per_image: false,
        }
    }
}

/// One runtime at one rate on one scene: the contract of `report.json`'s `runs`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    pub scene: String,
    pub runtime: String,
    pub msaa: u32,
    /// "ok" or "skipped".
    pub status: String,
    pub skip_reason: Option<String>,
    pub width: u32,
    pub height: u32,
    /// Pixels measured (covered whole by the surface in the reference, finite in both) and
    /// the seam pixels among them (samples of more than one face).
    pub pixels: usize,
    pub seam_pixels: usize,
    pub mean: Option<f64>,
    pub rmse: Option<f64>,
    pub p99: Option<f64>,
    pub p999: Option<f64>,
    pub max: Option<f64>,
    pub psnr_db: Option<f64>,
    pub flip: Option<f64>,
    pub seam_excess: Option<f64>,
    pub face_seam_excess: Option<f64>,
    pub step_ratio: Option<f64>,
    /// Mean error of the measured pixels within 1 px of a face edge (the profile's first two
    /// bins): judge runtimes by this and `interior_error`, not by `seam_excess`, a ratio that
    /// a runtime which blurs every interior scores well on (DESIGN §7.3).
    pub edge_error: Option<f64>,
    /// Mean error of the measured pixels at least 4 px from every face edge.
    pub interior_error: Option<f64>,
    /// `edge_error` over the lowest `interior_error` of any runtime on this scene (and view)
    /// at this rate: a seam measure that compares runtimes (1: the edges as good as the best
    /// interiors).
    pub edge_vs_best_interior: Option<f64>,
    /// Pixels with a NaN / an Inf in any channel.
    pub nan: usize,
    pub inf: usize,
    /// Black holes: pixels the surface covers whole, below [`BLACK_RENDER`] in every channel,
    /// where the reference is above [`BLACK_REFERENCE`] across the pixel (in some channel, its
    /// mean less two standard deviations of its samples).
    pub black: usize,
    /// Draw calls per frame (1 for every runtime in the page layout; per class or naive page
    /// in the class layout).
    pub draws: usize,
    /// Texel and table bytes the runtime put on the GPU.
    pub gpu_bytes: u64,
    /// The manifest's figure for the runtime (texel_bytes + table_bytes), to compare.
    pub manifest_bytes: u64,
    /// Frame time at `time_width` x `time_height`: median, min and max of `frames` frames
    /// (after the warm-up), from GPU timestamps around the pass or CPU time around submit and
    /// wait (`timer`: "gpu-timestamp" | "cpu"); `None` when not timed.
    pub time_ms: Option<f64>,
    pub time_ms_min: Option<f64>,
    pub time_ms_max: Option<f64>,
    pub timer: Option<String>,
    pub frames: u32,
    pub time_width: u32,
    pub time_height: u32,
    /// Texture lookups per shaded sample (fragment invocation) at the accuracy view, counted
    /// by the instrumented shader.
    pub fetches_per_sample: Option<f64>,
    /// Mean error by distance from the nearest face edge (DESIGN §7.3 bins).
    pub profile: Vec<metrics::ProfileBin>,
    /// Files written for this run, relative to the images directory.
    pub render_png: Option<String>,
    pub heatmap_png: Option<String>,
}

impl Run {
    #[doc(hidden)] // pub for the tests (tests/it/tradeoff.rs), not an API
    pub fn skipped(scene: &str, runtime: &str, msaa: u32, w: u32, h: u32, why: String) -> Run {
        Run {
            scene: scene.to_string(),
            runtime: runtime.to_string(),
            msaa,
            status: "skipped".into(),
            skip_reason: Some(why),
            width: w,
            height: h,
            pixels: 0,
            seam_pixels: 0,
            mean: None,
            rmse: None,
            p99: None,
            p999: None,
            max: None,
            psnr_db: None,
            flip: None,
            seam_excess: None,
            face_seam_excess: None,
            step_ratio: None,
            edge_error: None,
            interior_error: None,
            edge_vs_best_interior: None,
            nan: 0,
            inf: 0,
            black: 0,
            draws: 0,
            gpu_bytes: 0,
            manifest_bytes: 0,
            time_ms: None,
            time_ms_min: None,
            time_ms_max: None,
            timer: None,
            frames: 0,
            time_width: 0,
            time_height: 0,
            fetches_per_sample: None,
            profile: Vec::new(),
            render_png: None,
            heatmap_png: None,
        }
    }
}

/// `report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub tool: String,
    pub adapter: AdapterReport,
    pub runs: Vec<Run>,
    /// Per scene, the Pareto front of (frame time, p99.9) and of (frame time, mean).
    pub pareto: Vec<tradeoff::Front>,
    /// Per scene, each runtime's lowest p99.9 within the time of traverse at 1x.
    pub iso_time: Vec<tradeoff::IsoTime>,
    /// Per scene, each runtime's GPU memory by part (the manifest's split).
    pub memory: Vec<tradeoff::RuntimeMemory>,
    /// Budget sweep (`--sweep-max-res`): per scene, max-res, runtime and rate.
    pub sweep: Vec<tradeoff::SweepPoint>,
    /// `--compress`: each compressed run against its uncompressed 8-bit baseline.
    pub compression: Vec<tradeoff::CompressionPoint>,
    /// How the report was made: the command line and the settings that shape every run.
    pub invocation: Invocation,
    /// The adapter renders on the CPU (lavapipe, llvmpipe, SwiftShader): its frame times are
    /// the CPU's, not GPU figures, and rank the runtimes differently.
    pub cpu_adapter: bool,
    /// Rates asked for that the adapter cannot render: listed once here, not as runs.
    pub skipped_rates: Vec<SkippedRate>,
    /// Per scene and rate: the most accurate, the fastest and the recommended runtime
    /// ([`tradeoff::VERDICT_RULE`], also in `verdict_rule`).
    pub verdicts: Vec<tradeoff::Verdict>,
    pub verdict_rule: String,
}

/// The command line and the settings of a report (`report.json`'s `invocation`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Invocation {
    /// The command as run (arguments joined by spaces; empty when not run from the CLI).
    pub command: String,
    /// Reference samples per pixel axis (`--spp`).
    pub spp: u32,
    /// Timed frames per run (`--frames`; 0: untimed).
    pub frames: u32,
    /// Size of the timed frames, `null`: each view's render size (`--time-size`).
    pub time_size: Option<[u32; 2]>,
    /// MSAA rates asked for (`--msaa`).
    pub msaa: Vec<u32>,
    /// "scene": one heatmap scale per scene; "image": each its own run's p99.9.
    pub heatmap_scale: String,
}

/// An MSAA rate the adapter cannot render, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkippedRate {
    pub msaa: u32,
    pub reason: String,
}

impl Report {
    pub fn new(gpu: &Gpu) -> Report {
        Report {
            tool: format!("ptexpack {}", env!("CARGO_PKG_VERSION")),
            adapter: gpu.report.clone(),
            runs: Vec::new(),
            pareto: Vec::new(),
            iso_time: Vec::new(),
            memory: Vec::new(),
            sweep: Vec::new(),
            compression: Vec::new(),
            invocation: Invocation::default(),
            cpu_adapter: gpu.is_cpu(),
            skipped_rates: Vec::new(),
            verdicts: Vec::new(),
            verdict_rule: tradeoff::VERDICT_RULE.to_string(),
        }
    }

    /// Derives the Pareto fronts, the iso-time table and the compression pairs from the runs.
    pub fn summarise(&mut self) {
        self.pareto = tradeoff::fronts(&self.runs);
        self.iso_time = tradeoff::iso_time(&self.runs);
        self.compression = tradeoff::compression(&self.runs);
        self.verdicts = tradeoff::verdicts(&self.runs);
    }

    /// The runs as an aligned text table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "adapter: {} ({}, {}, {})\n{:<22} {:<16} {:>4} {:>9} {:>9} {:>9} {:>8} {:>9} {:>9} {:>7} {:>7} {:>7} {:>5} {:>10} {:>9} {:>7}\n",
            self.adapter.name,
            self.adapter.backend,
            self.adapter.device_type,
            self.adapter.driver,
            "scene",
            "runtime",
            "msaa",
            "mean",
            "edge",
            "interior",
            "e/best i",
            "p99.9",
            "max",
            "seam",
            "fseam",
            "step",
            "bad",
            "gpu bytes",
            "time ms",
            "fetch"
        );
        let opt = |x: Option<f64>, p: usize| x.map_or("-".to_string(), |v| format!("{v:.p$}"));
        for r in &self.runs {
            if r.status != "ok" {
                s.push_str(&format!(
                    "{:<22} {:<16} {:>3}x skipped: {}\n",
                    r.scene,
                    r.runtime,
                    r.msaa,
                    r.skip_reason.as_deref().unwrap_or("")
                ));
                continue;
            }
            s.push_str(&format!(
                "{:<22} {:<16} {:>3}x {:>9} {:>9} {:>9} {:>8} {:>9} {:>9} {:>7} {:>7} {:>7} {:>5} {:>10} {:>9} {:>7}\n",
                r.scene,
                r.runtime,
                r.msaa,
                opt(r.mean, 6),
                opt(r.edge_error, 6),
                opt(r.interior_error, 6),
                opt(r.edge_vs_best_interior, 2),
                opt(r.p999, 5),
                opt(r.max, 4),
                opt(r.seam_excess, 3),
                opt(r.face_seam_excess, 3),
                opt(r.step_ratio, 3),
                r.nan + r.inf + r.black,
                r.gpu_bytes,
                opt(r.time_ms, 3),
                opt(r.fetches_per_sample, 2)
            ));
        }
        for sr in &self.skipped_rates {
            s.push_str(&format!("not run: {}x MSAA ({})\n", sr.msaa, sr.reason));
        }
        if self.cpu_adapter {
            s.push_str(&format!(
                "note: {} renders on the CPU: its frame times are not GPU figures\n",
                self.adapter.name
            ));
        }
        for v in &self.verdicts {
            let r = &v.recommended;
            s.push_str(&format!(
                "use: {} {}x: {} (mean {:.6}, {}, {} GPU bytes; most accurate {})\n",
                v.scene,
                v.msaa,
                r.runtime,
                r.mean,
                r.time_ms
                    .map_or("untimed".to_string(), |t| format!("{t:.3} ms")),
                r.gpu_bytes,
                v.most_accurate.runtime
            ));
        }
        s
    }

    /// The Pareto fronts and the iso-time table as text.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        for f in &self.pareto {
            s.push_str(&format!(
                "pareto {} (time, {}): {}\n",
                f.scene,
                f.error,
                f.runs.join(", ")
            ));
        }
        for t in &self.iso_time {
            s.push_str(&format!(
                "within traverse 1x ({:.3} ms) on {}:",
                t.budget_ms, t.scene
            ));
            for e in &t.entries {
                match (e.msaa, e.p999) {
                    (Some(m), Some(p)) => s.push_str(&format!(" {}@{m}x p99.9 {p:.4};", e.runtime)),
                    _ => s.push_str(&format!(" {} none;", e.runtime)),
                }
            }
            if let (Some(tr), Some(er)) =
                (t.discard4_vs_traverse1_time, t.discard4_vs_traverse1_p999)
            {
                s.push_str(&format!(
                    " discard 4x / traverse 1x: time {tr:.2}, p99.9 {er:.2}"
                ));
            }
            s.push('\n');
        }
        let mut groups: Vec<(&str, &str, &str, u32)> = Vec::new();
        for c in &self.compression {
            let k = (
                c.scene.as_str(),
                c.mode.as_str(),
                c.baseline.as_str(),
                c.msaa,
            );
            if !groups.contains(&k) {
                groups.push(k);
            }
        }
        let opt = |x: Option<f64>, p: usize| x.map_or("-".to_string(), |v| format!("{v:.p$}"));
        for (scene, mode, base, m) in groups {
            s.push_str(&format!(
                "{scene}+{mode} against {base} at {m}x (seam excess, mean error, GPU bytes, frame ms):"
            ));
            for c in self
                .compression
                .iter()
                .filter(|c| c.scene == scene && c.mode == mode && c.msaa == m)
            {
                s.push_str(&format!(
                    " {} {} -> {}, {} -> {}, {} -> {} ({:.2}x less), {} -> {};",
                    c.runtime,
                    opt(c.seam_excess_base, 3),
                    opt(c.seam_excess, 3),
                    opt(c.mean_base, 4),
                    opt(c.mean, 4),
                    chart::fmt_bytes(c.gpu_bytes_base as f64),
                    chart::fmt_bytes(c.gpu_bytes as f64),
                    c.gpu_bytes_base as f64 / c.gpu_bytes.max(1) as f64,
                    opt(c.time_ms_base, 2),
                    opt(c.time_ms, 2),
                ));
            }
            s.push('\n');
        }
        let mut lines: Vec<(String, String, u32)> = Vec::new();
        for p in &self.sweep {
            let k = (p.scene.clone(), p.runtime.clone(), p.msaa);
            if !lines.contains(&k) {
                lines.push(k);
            }
        }
        for (scene, rt, m) in lines {
            s.push_str(&format!(
                "sweep {scene} {rt}@{m}x (max-res: GPU bytes, p99.9):"
            ));
            for p in self
                .sweep
                .iter()
                .filter(|p| p.scene == scene && p.runtime == rt && p.msaa == m)
            {
                match p.p999 {
                    Some(e) => s.push_str(&format!(
                        " {}: {}, {e:.4};",
                        p.max_res,
                        chart::fmt_bytes(p.gpu_bytes as f64)
                    )),
                    None => s.push_str(&format!(" {}: skipped;", p.max_res)),
                }
            }
            s.push('\n');
        }
        s
    }

    /// Writes `DIR/report.json` atomically.
    pub fn write(&self, dir: &Path) -> Result<PathBuf, VerifyError> {
        let path = dir.join("report.json");
        let mut text = serde_json::to_string_pretty(self)
            .map_err(|e| VerifyError::file(&path, format!("cannot serialise: {e}")))?;
        text.push('\n');
        ptex::write_atomic(&path, text.as_bytes(), false)
            .map_err(|e| VerifyError::file(&path, format!("cannot write: {e}")))?;
        Ok(path)
    }
}

/// Checks that `ptx` is the .ptx the asset was converted from (the manifest's sha256).
pub fn check_source(asset: &Asset, ptx: &Path) -> Result<(), VerifyError> {
    let input = asset
        .manifest
        .input(format::InputRole::Ptex)
        .ok_or_else(|| {
            VerifyError::file(
                asset.dir.join("manifest.json"),
                "no ptex input recorded".to_string(),
            )
        })?;
    let have = format::manifest::sha256_file(ptx)
        .map_err(|e| VerifyError::file(ptx, format!("cannot read: {e}")))?;
    if have != input.sha256 {
        return Err(VerifyError::Usage(format!(
            "{} (sha256 {have}) is not the .ptx {} was converted from ({} sha256 {})",
            ptx.display(),
            asset.dir.display(),
            input.file,
            input.sha256
        )));
    }
    Ok(())
}

fn srgb_png(rgba: &[f32]) -> Vec<u8> {
    let t = format::srgb::tables();
    let mut rgb = Vec::with_capacity(rgba.len() / 4 * 3);
    for p in rgba.chunks_exact(4) {
        for &c in &p[..3] {
            rgb.push(t.encode(if c.is_finite() { c } else { 0.0 }));
        }
    }
    rgb
}

/// The reference image of scene `label` in the images directory.
pub fn reference_png(label: &str) -> String {
    format!("{}_reference.png", file_safe(label))
}

/// `s` with every character but ASCII letters, digits, `-` and `_` replaced by `_`.
pub fn file_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Pixels within one pixel of a face edge inside the surface: those whose reference samples
/// hit more than one face, and the two pixels on either side of an edge that runs exactly
/// along a pixel border (which no sample of either crosses: straight-on views of grids put
/// edges there, and without them a broken edge can go unmeasured).
pub fn seam_mask(r: &reference::Rendered, inside: &[bool]) -> Vec<bool> {
    let (w, h) = (r.width as usize, r.height as usize);
    let cov = &r.coverage;
    let single = |i: usize| -> Option<u32> {
        let p = cov.pixel(i);
        (inside[i] && p.len() == 1).then(|| p[0].face)
    };
    (0..w * h)
        .map(|i| {
            if !inside[i] {
                return false;
            }
            if cov.pixel(i).len() > 1 {
                return true;
            }
            let (x, y) = (i % w, i / w);
            let own = single(i);
            let mut nb = [None; 4];
            if x > 0 {
                nb[0] = single(i - 1);
            }
            if x + 1 < w {
                nb[1] = single(i + 1);
            }
            if y > 0 {
                nb[2] = single(i - w);
            }
            if y + 1 < h {
                nb[3] = single(i + w);
            }
            nb.iter().flatten().any(|&f| Some(f) != own)
        })
        .collect()
}

/// Renders `scene` (its camera and size; its texture is the asset's .ptx, the reference
/// signal) with every asked runtime and rate from `asset`, and measures each against the
/// reference. `label` names the scene in the runs and the image files.
pub fn verify_scene(
    gpu: &Gpu,
    asset: &Asset,
    scene: &Scene,
    label: &str,
    opts: &Options,
) -> Result<Vec<Run>, VerifyError> {
    let settings = RenderSettings {
        samples_per_axis: opts.spp,
        seed: None,
    };
    settings.validate()?;
    let rendered = reference::asset::render_scene(scene, &settings)?;
    let mut reference = image_io::FloatImage::from_rendered(&rendered);
    let faces = rendered.dominant_faces();
    // The measured pixels are those the surface covers whole: at a silhouette the error is the
    // MSAA coverage estimate (4 samples against the reference's n²), the same for every
    // runtime, and it would swamp the seams. Seams are the pixels where faces meet.
    let cov = &rendered.coverage;
    let inside: Vec<bool> = (0..faces.len()).map(|i| cov.background(i) == 0).collect();
    let seams = seam_mask(&rendered, &inside);
    let measured = |rgba: &[f32]| -> Vec<f32> {
        let mut m = rgba.to_vec();
        for (p, &keep) in m.chunks_exact_mut(4).zip(&inside) {
            if !keep {
                p.fill(0.0);
            }
        }
        m
    };
    let reference_full = reference.rgba.clone();
    reference.rgba = measured(&reference_full);
    let (w, h) = (scene.width, scene.height);
    let view = View {
        view_proj: scene.camera.view_projection(w as f64 / h as f64),
        width: w,
        height: h,
    };
    let (tw, th) = opts.time_size.unwrap_or((w, h));
    let time_view = View {
        view_proj: scene.camera.view_projection(tw as f64 / th.max(1) as f64),
        width: tw,
        height: th,
    };
    if let Some(dir) = &opts.images {
        std::fs::create_dir_all(dir)
            .map_err(|e| VerifyError::file(dir, format!("cannot create: {e}")))?;
        let p = dir.join(reference_png(label));
        image_io::write_rgb_png(&p, w as usize, h as usize, &srgb_png(&reference_full))?;
    }
    let runtimes: Vec<Runtime> = match &opts.runtimes {
        Some(r) => r.clone(),
        None => report_order()
            .into_iter()
            .filter(|r| asset.manifest.runtime(*r).is_some())
            .collect(),
    };
    let mut runs = Vec::new();
    // Error maps kept until every run's p99.9 is known, for one heatmap scale per scene.
    let mut maps = Vec::new();
    for rt in runtimes {
        let manifest_bytes = asset
            .manifest
            .memory_of(rt)
            .map_or(0, |m| m.texel_bytes + m.table_bytes);
        // A runtime that cannot run here is a skipped row; the others still run.
        let prepared = match Prepared::prepare(gpu, asset, rt) {
            Err(e) if !e.is_usage() => Prepare::Skipped(e.to_string()),
            other => other?,
        };
        for &samples in &opts.msaa {
            let p = match &prepared {
                Prepare::Skipped(why) => {
                    runs.push(Run::skipped(label, rt.name(), samples, w, h, why.clone()));
                    continue;
                }
                Prepare::Ready(p) => p,
            };
            if let Some(why) = gpu.msaa_unsupported(samples) {
                runs.push(Run::skipped(label, rt.name(), samples, w, h, why));
                continue;
            }
            let result = p.render(&view, samples).and_then(|img| {
                let fetches = p.fetches_per_sample(&view, samples)?;
                let timing = if opts.frames > 0 {
                    Some(p.time(&time_view, samples, WARMUP_FRAMES, opts.frames)?)
                } else {
                    None
                };
                Ok((img, fetches, timing))
            });
            let (img, fetches, timing) = match result {
                Ok(r) => r,
                Err(e) if !e.is_usage() => {
                    runs.push(Run::skipped(label, rt.name(), samples, w, h, e.to_string()));
                    continue;
                }
                Err(e) => return Err(e),
            };
            let test = image_io::FloatImage {
                width: w as usize,
                height: h as usize,
                rgba: measured(&img.rgba),
                has_alpha: true,
                face: None,
                edge: None,
            };
            let (cmp, map) = metrics::compare(
                &test,
                &reference,
                Annotations {
                    edges: Some(&seams),
                    faces: Some(&faces),
                },
            );
            // NaN, Inf and black holes count over the whole image, silhouettes included.
            let nan = img
                .rgba
                .chunks_exact(4)
                .filter(|p| p.iter().any(|x| x.is_nan()))
                .count();
            let inf = img
                .rgba
                .chunks_exact(4)
                .filter(|p| p.iter().any(|x| x.is_infinite()))
                .count();
            // Black holes: black where the surface covers the whole pixel and the reference
            // signal is bright across it (mean less two standard deviations of its samples
            // above the threshold): a pixel that straddles a sharp dark edge is an aliasing
            // estimate, not a hole.
            let black = (0..inside.len())
                .filter(|&i| inside[i])
                .filter(|&i| {
                    let t = &img.rgba[4 * i..4 * i + 3];
                    let bright = (0..3).any(|c| {
                        let m = reference_full[4 * i + c];
                        let sd = rendered.sample_variance[3 * i + c].max(0.0).sqrt();
                        m - 2.0 * sd > BLACK_REFERENCE
                    });
                    let tm = t.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
                    // NaN counts as black (a NaN pixel is never bright).
                    bright && (tm.is_nan() || tm < BLACK_RENDER)
                })
                .count();
            let mut run = Run {
                scene: label.to_string(),
                runtime: rt.name().to_string(),
                msaa: samples,
                status: "ok".into(),
                skip_reason: None,
                width: w,
                height: h,
                pixels: cmp.pixels,
                seam_pixels: cmp.edge_pixels,
                mean: Some(cmp.mean),
                rmse: Some(cmp.rmse),
                p99: Some(cmp.p99),
                p999: Some(cmp.p999),
                max: Some(cmp.max),
                psnr_db: (cmp.rmse > 0.0).then(|| -20.0 * cmp.rmse.log10()),
                flip: cmp.flip_mean,
                seam_excess: cmp.seam_excess,
                face_seam_excess: cmp.face_normalised_seam_excess,
                step_ratio: cmp.step_ratio,
                edge_error: profile_mean(&cmp.profile, 0.0, Some(1.0)),
                interior_error: profile_mean(&cmp.profile, 4.0, None),
                edge_vs_best_interior: None,
                nan,
                inf,
                black,
                draws: p.draw_calls(),
                gpu_bytes: p.gpu_bytes,
                manifest_bytes,
                time_ms: timing.map(|t| t.median_ms),
                time_ms_min: timing.map(|t| t.min_ms),
                time_ms_max: timing.map(|t| t.max_ms),
                timer: timing.map(|t| t.timer.to_string()),
                frames: timing.map_or(0, |t| t.frames),
                time_width: if timing.is_some() { time_view.width } else { 0 },
                time_height: if timing.is_some() {
                    time_view.height
                } else {
                    0
                },
                fetches_per_sample: Some(fetches),
                profile: cmp.profile.clone(),
                render_png: None,
                heatmap_png: None,
            };
            if let Some(dir) = &opts.images {
                let stem = format!("{}_{}_{}x", file_safe(label), rt.name(), samples);
                let render = format!("{stem}.png");
                image_io::write_rgb_png(
                    &dir.join(&render),
                    w as usize,
                    h as usize,
                    &srgb_png(&img.rgba),
                )?;
                run.render_png = Some(render);
                run.heatmap_png = Some(format!("{stem}_error.png"));
                maps.push((runs.len(), map));
            }
            runs.push(run);
        }
    }
    if let Some(dir) = &opts.images {
        // One scale for the scene (the largest p99.9 of its runs), so a colour means the same
        // error in every heatmap of it; or each run's own.
        let scene_scale = runs.iter().filter_map(|r| r.p999).fold(0.0f64, f64::max);
        for (i, map) in &maps {
            let r = &runs[*i];
            let scale = if opts.heatmap_per_image {
                r.p999.unwrap_or(0.0)
            } else {
                scene_scale
            };
            let (rgb, hw) = metrics::heatmap(map, scale.max(1e-6));
            if let Some(heat) = &r.heatmap_png {
                image_io::write_rgb_png(&dir.join(heat), hw, h as usize, &rgb)?;
            }
        }
    }
    edge_vs_best_interior(&mut runs);
    Ok(runs)
}

/// The mean error of the profile bins within [from, to) pixels of an edge (`to` None: no
/// upper bound), weighted by their pixels; `None` without pixels there.
pub fn profile_mean(profile: &[metrics::ProfileBin], from: f64, to: Option<f64>) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for b in profile {
        let inside = b.from >= from
            && match (to, b.to) {
                (Some(t), Some(bt)) => bt <= t,
                (Some(_), None) => false,
                (None, _) => true,
            };
        if let (true, Some(m)) = (inside, b.mean_error) {
            sum += m * b.pixels as f64;
            n += b.pixels;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// Sets each run's `edge_vs_best_interior`: its edge error over the lowest interior error of
/// any runtime with the same scene label and rate.
pub fn edge_vs_best_interior(runs: &mut [Run]) {
    let best: Vec<Option<f64>> = runs
        .iter()
        .map(|r| {
            runs.iter()
                .filter(|o| o.scene == r.scene && o.msaa == r.msaa)
                .filter_map(|o| o.interior_error)
                .filter(|x| *x > 0.0)
                .min_by(f64::total_cmp)
        })
        .collect();
    for (r, b) in runs.iter_mut().zip(best) {
        r.edge_vs_best_interior = match (r.edge_error, b) {
            (Some(e), Some(b)) => Some(e / b),
            _ => None,
        };
    }
}
