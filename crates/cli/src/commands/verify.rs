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
    /// Runtimes: naive, bordered, traverse, traverse-corners, discard-plain, discard (default:
    /// all; for --asset, those it was converted for).
    #[arg(long, value_delimiter = ',', hide_possible_values = true)]
    runtime: Vec<Runtime>,
    /// MSAA rates; a rate the adapter lacks is reported as skipped.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8")]
    msaa: Vec<u32>,
    /// Image size, WIDTHxHEIGHT (default: the scene's, 256x256 for the presets).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Reference samples per pixel axis (n of n x n).
    #[arg(long, default_value_t = 16)]
    spp: u32,
    /// Timed frames per run, after 3 warm-up frames (median, min, max; 0: no timing).
    #[arg(long, default_value_t = verify::DEFAULT_FRAMES)]
    frames: u32,
    /// Image size of the timed frames, WIDTHxHEIGHT (separate from --size).
    #[arg(long, value_parser = parse_size, default_value = "1024x1024")]
    time_size: (u32, u32),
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
    /// Report directory: report.json, images/, and the presets' converted assets in assets/.
    #[arg(short, long, value_name = "REPORTDIR")]
    out: PathBuf,
}

/// Checks every flag (and a views file) before the device or any conversion is touched.
pub fn run(a: VerifyArgs) -> Outcome {
    let runtimes = (!a.runtime.is_empty()).then_some(a.runtime);
    if let Some(m) = a.msaa.iter().find(|&&m| !matches!(m, 1 | 2 | 4 | 8 | 16)) {
        return Err(Failure::usage(format!(
            "--msaa {m}: rates are 1, 2, 4, 8 or 16"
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
    let opts = SuiteOptions {
        scenes,
        asset,
        verify: verify::Options {
            runtimes,
            msaa: a.msaa,
            spp: a.spp,
            images: None,
            frames: a.frames,
            time_size: a.time_size,
        },
        size: a.size,
        report_dir: a.out,
        sweep_max_res: a.sweep_max_res,
        compress: a.compress,
    };
    let gpu = Gpu::new().map_err(|e| Failure::Usage(e.into()))?;
    let report = suite::run(&gpu, &opts).map_err(classified)?;
    print(&format!(
        "{}{}report: {}\npage: {}\n",
        report.table(),
        report.summary(),
        opts.report_dir.join("report.json").display(),
        opts.report_dir.join("index.html").display()
    ))
}
