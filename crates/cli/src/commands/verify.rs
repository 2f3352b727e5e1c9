//! `ptexpack verify` (feature `verify`): every runtime rendered from converted files on the
//! GPU and measured against the CPU reference ([`ptexpack_cli::suite`]).

use std::path::PathBuf;

use clap::Args;

use format::manifest::MANIFEST_FILE;
use format::{Compression, Runtime};
use ptexpack_cli::suite::{self, AssetInput, SuiteOptions};
use reference::conventions::MAX_SAMPLES_PER_AXIS;
use reference::views::{ViewChoice, Views};
use verify::Gpu;

use super::{classified, input_file, parse_power_of_two, parse_size, print, Failure, Outcome};

#[derive(Args)]
pub struct VerifyArgs {
    /// Procedural presets (plane, magnify, minify, grazing, cube, sphere, torus, stretched) or
    /// scene JSON files: each is written as an asset, converted and verified. Default: every
    /// preset, unless --asset is given.
    #[arg(long, value_delimiter = ',')]
    scene: Vec<String>,
    /// A converted output directory to verify from its asset's orbit views.
    #[arg(long, value_name = "OUTDIR", requires = "ptex")]
    asset: Option<PathBuf>,
    /// The .ptx the --asset was converted from (checked against the manifest's sha256): the
    /// reference signal.
    #[arg(long, value_name = "FILE.ptx", requires = "asset")]
    ptex: Option<PathBuf>,
    /// The mesh the --asset was converted with (default: the .ptx's mesh meta keys).
    #[arg(long, requires = "asset")]
    mesh: Option<PathBuf>,
    /// Views of --asset: orbit views (a list of 0-3, default all four), or a VIEWS.json file
    /// (the form `convert --views` reads; each view renders at its own size).
    #[arg(long, value_name = "LIST|VIEWS.json")]
    views: Option<String>,
    /// Runtimes: banded, discard, discard-plain, traverse, traverse-corners, bordered, naive,
    /// atlas (default: all for the --scene presets; for --asset, those it was converted for,
    /// and naming one it was not converted for is a usage error).
    #[arg(long, value_delimiter = ',', hide_possible_values = true)]
    runtime: Vec<Runtime>,
    /// MSAA rates (1, 2, 4, 8; 16 where the adapter has it); the rates the adapter lacks are
    /// listed once in the report, not run.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8")]
    msaa: Vec<u32>,
    /// Image size, WIDTHxHEIGHT (default: the scene's, 256x256 for the presets).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Reference samples per pixel axis (n of n x n).
    #[arg(long, default_value_t = 16)]
    spp: u32,
    /// Timed frames per run, after 3 warm-up frames (median, min, max; 0: no timing). Default
    /// 10, or 3 on a CPU adapter (lavapipe), whose times are not GPU figures.
    #[arg(long, value_name = "N")]
    frames: Option<u32>,
    /// Image size of the timed frames, WIDTHxHEIGHT (separate from --size). Default
    /// 1024x1024, or each view's render size on a CPU adapter (a default verify there takes
    /// minutes, not most of an hour).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    time_size: Option<(u32, u32)>,
    /// Heatmap colour scale: scene (one per scene, its runs' largest p99.9, so colours compare
    /// across runtimes and rates) or image (each its own run's p99.9).
    #[arg(long, value_name = "SCALE", default_value = "scene",
          value_parser = clap::builder::PossibleValuesParser::new(["scene", "image"]))]
    heatmap_scale: String,
    /// Remove the presets' converted assets (REPORTDIR/assets/: most of a report's bytes) when
    /// done; report.json, index.html, images/ and charts/ stay.
    #[arg(long)]
    no_assets: bool,
    /// Budget sweep: convert each scene again at each --max-res N (powers of two) and verify
    /// it untimed; report.json's `sweep` and the error-against-GPU-bytes charts.
    #[arg(long, value_name = "N,...", value_delimiter = ',', value_parser = parse_power_of_two)]
    sweep_max_res: Vec<u32>,
    /// Also convert each scene block-compressed in these modes (e.g. bc7) and verify it as
    /// scene NAME+MODE beside the uncompressed runs (the adapter needs BC textures, else the
    /// runs are reported skipped).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "MODE,...",
        hide_possible_values = true
    )]
    compress: Vec<Compression>,
    /// How the presets are converted: classes (one array per resolution class) or pages (any
    /// class count in one texture, one draw; what an engine within WebGPU's limits needs).
    #[arg(long, default_value = "classes")]
    layout: format::Layout,
    /// The device's limits: adapter (all it has) or webgpu (WebGPU's defaults: 16 sampled
    /// textures per stage, 4 bind groups, no clamp-to-border or binding arrays), to check that
    /// an asset renders in a browser's budget.
    #[arg(long, default_value = "adapter", value_parser = ["adapter", "webgpu"])]
    limits: String,
    /// Report directory: report.json, index.html, images/, charts/, and the presets'
    /// converted assets in assets/. A new or empty directory, or an earlier report's.
    #[arg(short, long, value_name = "REPORTDIR")]
    out: PathBuf,
}

/// REPORTDIR must be a directory that is new, empty or an earlier report (it holds
/// report.json), and none of the inputs may be inside it nor it inside them.
fn check_report_dir(a: &VerifyArgs) -> Result<(), Failure> {
    let out = &a.out;
    let usage = |m: &str| Err(Failure::usage(format!("{}: {m}", out.display())));
    match std::fs::metadata(out) {
        Ok(m) if !m.is_dir() => {
            return usage(
                "is a file; -o names the report directory (report.json, index.html, images/)",
            )
        }
        Ok(_) => {
            let empty = std::fs::read_dir(out)
                .map_err(|e| Failure::usage(format!("{}: {e}", out.display())))?
                .next()
                .is_none();
            if out.join(MANIFEST_FILE).is_file() {
                return usage(
                    "is a converted output directory (it holds manifest.json); verify it with \
                     --asset and give -o a new report directory",
                );
            }
            if !empty && !out.join("report.json").is_file() {
                return usage(
                    "is not empty and holds no earlier report (report.json); name a new or \
                     empty directory",
                );
            }
        }
        Err(_) => {}
    }
    let mut p = mesh::paths::Paths::new();
    if let Some(d) = &a.asset {
        p.input("--asset", d);
    }
    if let Some(f) = &a.ptex {
        p.input("--ptex", f);
    }
    if let Some(f) = &a.mesh {
        p.input("--mesh", f);
    }
    if let Some(v) = a.views.as_deref().filter(|v| v.ends_with(".json")) {
        p.input("--views", std::path::Path::new(v));
    }
    p.output("-o", out);
    p.check().map_err(|e| Failure::Usage(e.into()))
}

/// Checks every flag (and a views file) before the device or any conversion is touched.
pub fn run(a: VerifyArgs) -> Outcome {
    check_report_dir(&a)?;
    let runtimes = (!a.runtime.is_empty()).then_some(a.runtime);
    if let Some(m) = a.msaa.iter().find(|&&m| !matches!(m, 1 | 2 | 4 | 8 | 16)) {
        return Err(Failure::usage(format!(
            "--msaa {m}: not an MSAA rate (1, 2, 4 or 8 samples; 16 where the adapter has it)"
        )));
    }
    if a.spp == 0 || a.spp > MAX_SAMPLES_PER_AXIS {
        return Err(Failure::usage(format!(
            "--spp {}: must be in 1..={MAX_SAMPLES_PER_AXIS}",
            a.spp
        )));
    }
    let views = match a.views.as_deref() {
        None => ViewChoice::all_orbits(),
        Some(v) => ViewChoice::parse(v).map_err(classified)?,
    };
    let (orbit, cameras) = match views {
        ViewChoice::Orbit(v) => (v, None),
        ViewChoice::File(file) => {
            if a.asset.is_none() {
                return Err(Failure::usage(format!(
                    "--views {}: a views file is rendered for --asset OUTDIR",
                    file.display()
                )));
            }
            if a.size.is_some() {
                return Err(Failure::usage(format!(
                    "--views {}: the views carry their image sizes; leave out --size",
                    file.display()
                )));
            }
            let v = Views::read(&file).map_err(|e| Failure::Usage(e.into()))?;
            (Vec::new(), Some(v))
        }
    };
    let asset = match (a.asset, a.ptex) {
        (Some(out_dir), Some(ptex)) => {
            input_file(&ptex)?;
            if let Some(m) = &a.mesh {
                input_file(m)?;
            }
            if !out_dir.join(MANIFEST_FILE).is_file() {
                return Err(Failure::usage(format!(
                    "{}: not a converted output directory (no manifest.json)",
                    out_dir.display()
                )));
            }
            Some(AssetInput {
                out_dir,
                ptex,
                mesh: a.mesh,
                views: orbit,
                cameras,
            })
        }
        _ => None,
    };
    let scenes = if a.scene.is_empty() && asset.is_none() {
        reference::scene::PRESETS
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        a.scene
    };
    // A scene that does not load is a usage error before any device or conversion work.
    for s in &scenes {
        reference::Scene::load(s).map_err(classified)?;
    }
    if !a.sweep_max_res.is_empty() && scenes.is_empty() {
        return Err(Failure::usage(
            "--sweep-max-res converts the --scene presets again; there are none with --asset alone",
        ));
    }
    let gpu = Gpu::new().map_err(|e| Failure::Usage(e.into()))?;
    // On a CPU adapter the defaults time fewer frames at the render size: its times are not
    // GPU figures, and 1024x1024 there takes minutes a scene.
    let (frames, time_size) = if gpu.is_cpu() {
        (a.frames.unwrap_or(verify::CPU_DEFAULT_FRAMES), a.time_size)
    } else {
        (
            a.frames.unwrap_or(verify::DEFAULT_FRAMES),
            Some(a.time_size.unwrap_or(verify::DEFAULT_TIME_SIZE)),
        )
    };
    let command = std::env::args()
        .map(|a| {
            if a.is_empty() || a.contains(|c: char| c.is_whitespace() || c == '\'') {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ");
    let opts = SuiteOptions {
        scenes,
        asset,
        verify: verify::Options {
            runtimes,
            msaa: a.msaa,
            spp: a.spp,
            images: None,
            frames,
            time_size,
            heatmap_per_image: a.heatmap_scale == "image",
        },
        size: a.size,
        report_dir: a.out,
        sweep_max_res: a.sweep_max_res,
        compress: a.compress,
        layout: a.layout,
        command,
    };
    let limits = if a.limits == "webgpu" {
        verify::DeviceLimits::WebGpu
    } else {
        verify::DeviceLimits::Adapter
    };
    let gpu = Gpu::with_limits(limits).map_err(|e| Failure::Usage(e.into()))?;
    let report = suite::run(&gpu, &opts).map_err(classified)?;
    if a.no_assets {
        let assets = opts.report_dir.join("assets");
        if assets.is_dir() {
            std::fs::remove_dir_all(&assets).map_err(|e| {
                Failure::Input(anyhow::anyhow!("{}: cannot remove: {e}", assets.display()))
            })?;
        }
    }
    print(&format!(
        "{}{}report: {}\npage: {}\n",
        report.table(),
        report.summary(),
        opts.report_dir.join("report.json").display(),
        opts.report_dir.join("index.html").display()
    ))
}
