//! `ptexpack verify` end to end, above both the converter and the verifier: each procedural
//! preset is written as a real asset (welded .obj + baked .ptx), converted for the asked
//! runtimes like any user asset, loaded back from its files and verified; or a converted
//! asset the user names is verified from its four orbit views, or from the views of a
//! VIEWS.json (those a view budget was made for); `crate::sweep` adds the budget sweep. The
//! views of every scene and of the asset are written in that form (`views.json`), so they can
//! be handed to `convert --views`. The verifier itself (`verify`) sees only the output
//! directory. Last come report.json, the charts and index.html.

use std::path::{Path, PathBuf};

use ptexpack::settings::{Runtime, Settings};
use reference::{self, Scene};
use verify::{self, Asset, Gpu, Report, VerifyError};

#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    #[error(transparent)]
    Verify(#[from] VerifyError),
    #[error(transparent)]
    Convert(#[from] ptexpack::ConvertError),
    #[error(transparent)]
    Reference(#[from] reference::ReferenceError),
    #[error("{0}")]
    Usage(String),
}

impl SuiteError {
    pub fn is_usage(&self) -> bool {
        match self {
            SuiteError::Usage(_) => true,
            SuiteError::Verify(e) => e.is_usage(),
            SuiteError::Reference(e) => e.is_usage(),
            SuiteError::Convert(e) => e.is_usage(),
        }
    }
}

/// A converted asset to verify from its orbit views.
#[derive(Debug, Clone)]
pub struct AssetInput {
    pub out_dir: PathBuf,
    pub ptex: PathBuf,
    /// The mesh it was converted with, when not the .ptx's meta keys.
    pub mesh: Option<PathBuf>,
    /// Orbit views (0..4) to render.
    pub views: Vec<usize>,
    /// Render these views instead of the orbit views (each at its own size).
    pub cameras: Option<reference::views::Views>,
}

/// Writes `views` as `path` (VIEWS.json form).
fn write_views(path: &Path, views: Vec<reference::views::ViewSpec>) -> Result<(), SuiteError> {
    let text = reference::views::Views { views }.to_json();
    ptex::write_atomic(path, text.as_bytes(), false)
        .map_err(|e| VerifyError::file(path, format!("cannot write: {e}")))?;
    Ok(())
}

/// A scene's camera and size as a view.
fn view_of(scene: &Scene) -> reference::views::ViewSpec {
    reference::views::ViewSpec {
        camera: scene.camera.clone(),
        width: scene.width,
        height: scene.height,
    }
}

#[derive(Debug, Clone)]
pub struct SuiteOptions {
    /// Preset names (or scene JSON files) to write, convert and verify.
    pub scenes: Vec<String>,
    pub asset: Option<AssetInput>,
    pub verify: verify::Options,
    /// Image size override.
    pub size: Option<(u32, u32)>,
    /// Where report.json, the images and the scenes' converted assets go.
    pub report_dir: PathBuf,
    /// Budget sweep: each scene converted again at each of these `--max-res` (empty: none).
    pub sweep_max_res: Vec<u32>,
    /// Each scene also converted block-compressed in each of these modes (`--compress`) and
    /// verified as scene `NAME+MODE`, beside the uncompressed runs.
    pub compress: Vec<ptexpack::settings::Compression>,
    /// How the scenes' conversions lay out their faces (`--layout`).
    pub layout: format::Layout,
    /// The command line, recorded in report.json and the page (empty: not from the CLI).
    pub command: String,
}

/// The runtimes to verify `asset` with: those asked for, each of which it must have been
/// converted for (else a usage error naming what it has), or by default every runtime it was
/// converted for, in report order.
pub fn asset_runtimes(
    asset: &Asset,
    out_dir: &Path,
    asked: Option<&[Runtime]>,
) -> Result<Vec<Runtime>, SuiteError> {
    let has: Vec<Runtime> = verify::report_order()
        .into_iter()
        .filter(|r| asset.manifest.runtime(*r).is_some())
        .collect();
    let Some(asked) = asked else {
        return Ok(has);
    };
    let missing: Vec<&str> = asked
        .iter()
        .filter(|r| !has.contains(r))
        .map(|r| r.name())
        .collect();
    if !missing.is_empty() {
        let names: Vec<&str> = has.iter().map(|r| r.name()).collect();
        return Err(SuiteError::Usage(format!(
            "{}: --runtime {}: the asset was not converted for {} (it has {}); convert it with \
             --runtime {} or leave --runtime out",
            out_dir.display(),
            asked.iter().map(|r| r.name()).collect::<Vec<_>>().join(","),
            missing.join(", "),
            names.join(", "),
            asked.iter().map(|r| r.name()).collect::<Vec<_>>().join(","),
        )));
    }
    Ok(asked.to_vec())
}

/// Writes `scene` as an asset under `dir` and converts it for `runtimes`; returns the
/// output directory and the .ptx.
pub fn convert_scene(
    scene: &Scene,
    dir: &Path,
    runtimes: &[Runtime],
) -> Result<(PathBuf, PathBuf), SuiteError> {
    convert_scene_with(
        scene,
        dir,
        runtimes,
        ptexpack::settings::Compression::None,
        false,
        format::Layout::Classes,
    )
}

/// [`convert_scene`] with block compression `compress` (output in `converted-MODE`), from
/// the bake quantised to 8 bits where `eight_bit`.
pub fn convert_scene_with(
    scene: &Scene,
    dir: &Path,
    runtimes: &[Runtime],
    compress: ptexpack::settings::Compression,
    eight_bit: bool,
    layout: format::Layout,
) -> Result<(PathBuf, PathBuf), SuiteError> {
    let written = reference::asset::write_scene_asset_as(
        scene,
        dir,
        &reference::procedural::BakeSettings::default(),
        eight_bit,
    )?;
    let out = match compress {
        ptexpack::settings::Compression::None => dir.join("converted"),
        c => dir.join(format!("converted-{}", c.name())),
    };
    let mut s = Settings::new(Some(written.obj.clone()), written.ptx.clone(), out.clone());
    s.compress = compress;
    s.runtimes = runtimes.to_vec();
    s.layout = layout;
    ptexpack::convert(&s)?;
    Ok((out, written.ptx))
}

/// Runs the whole suite on `gpu`: every scene and the asset views; writes report.json.
pub fn run(gpu: &Gpu, opts: &SuiteOptions) -> Result<Report, SuiteError> {
    // The asset first: a runtime it was not converted for is a usage error before anything is written.
    let user_asset = match &opts.asset {
        Some(a) => {
            let asset = Asset::load(&a.out_dir)?;
            verify::check_source(&asset, &a.ptex)?;
            let rts = asset_runtimes(&asset, &a.out_dir, opts.verify.runtimes.as_deref())?;
            Some((asset, rts))
        }
        None => None,
    };
    let dir = &opts.report_dir;
    std::fs::create_dir_all(dir)
        .map_err(|e| VerifyError::file(dir, format!("cannot create the report directory: {e}")))?;
    let mut report = Report::new(gpu);
    let runtimes = opts
        .verify
        .runtimes
        .clone()
        .unwrap_or_else(|| verify::report_order().to_vec());
    let mut vopts = opts.verify.clone();
    vopts.runtimes = Some(runtimes.clone());
    // Rates the adapter lacks are said once, not as a skipped run per runtime and scene.
    let (rates, lacking): (Vec<u32>, Vec<u32>) = opts
        .verify
        .msaa
        .iter()
        .partition(|&&m| gpu.msaa_unsupported(m).is_none());
    for m in lacking {
        let reason = gpu.msaa_unsupported(m).unwrap_or_default();
        report
            .skipped_rates
            .push(verify::SkippedRate { msaa: m, reason });
    }
    vopts.msaa = rates;
    report.invocation = verify::Invocation {
        command: opts.command.clone(),
        spp: opts.verify.spp,
        frames: opts.verify.frames,
        time_size: opts.verify.time_size.map(|(w, h)| [w, h]),
        msaa: opts.verify.msaa.clone(),
        heatmap_scale: if opts.verify.heatmap_per_image {
            "image"
        } else {
            "scene"
        }
        .to_string(),
    };
    if vopts.images.is_none() {
        vopts.images = Some(dir.join("images"));
    }
    for name in &opts.scenes {
        let mut scene = Scene::load(name)?;
        if let Some((w, h)) = opts.size {
            scene.width = w;
            scene.height = h;
        }
        let label = scene.name.clone();
        // The scene name is the user's (a JSON file may say "../x"): a safe file name only.
        let work = dir.join("assets").join(verify::file_safe(&label));
        let none = ptexpack::settings::Compression::None;
        let (out, ptx) = convert_scene_with(&scene, &work, &runtimes, none, false, opts.layout)?;
        // The compressed conversions (before the scene points at its .ptx): BC7, BC1 and BC5
        // take 8-bit data, so the bake is quantised to 8 bits in u8/ and converted there both
        // uncompressed (scene NAME+u8, the baseline) and in each mode (NAME+MODE); each is
        // measured against its own 8-bit .ptx. BC6H (NAME+bc6h) converts the float bake.
        let mut compressed = Vec::new();
        let modes: Vec<_> = opts
            .compress
            .iter()
            .copied()
            .filter(|c| *c != ptexpack::settings::Compression::None)
            .collect();
        // BC6H takes the float bake itself: its baseline is the scene's own run.
        let (hdr, eight): (Vec<_>, Vec<_>) = modes
            .into_iter()
            .partition(|c| *c == ptexpack::settings::Compression::Bc6h);
        if !eight.is_empty() {
            let u8dir = work.join("u8");
            let (o, p) = convert_scene_with(&scene, &u8dir, &runtimes, none, true, opts.layout)?;
            compressed.push((verify::tradeoff::U8_VARIANT.to_string(), o, p));
            for c in eight {
                let (o, p) = convert_scene_with(&scene, &u8dir, &runtimes, c, true, opts.layout)?;
                compressed.push((c.name().to_string(), o, p));
            }
        }
        for c in hdr {
            let (o, p) = convert_scene_with(&scene, &work, &runtimes, c, false, opts.layout)?;
            compressed.push((c.name().to_string(), o, p));
        }
        write_views(&work.join("views.json"), vec![view_of(&scene)])?;
        let asset = Asset::load(&out)?;
        verify::check_source(&asset, &ptx)?;
        scene.texture = reference::procedural::TextureDesc::Ptex { file: ptx.clone() };
        report
            .runs
            .extend(verify::verify_scene(gpu, &asset, &scene, &label, &vopts)?);
        report
            .memory
            .extend(verify::tradeoff::memory(&asset, &label, &runtimes));
        for (c, out, ptx) in &compressed {
            let asset = Asset::load(out)?;
            verify::check_source(&asset, ptx)?;
            let label = format!("{label}+{c}");
            let mut scene = scene.clone();
            scene.texture = reference::procedural::TextureDesc::Ptex { file: ptx.clone() };
            report
                .runs
                .extend(verify::verify_scene(gpu, &asset, &scene, &label, &vopts)?);
            report
                .memory
                .extend(verify::tradeoff::memory(&asset, &label, &runtimes));
        }
        if !opts.sweep_max_res.is_empty() {
            report.sweep.extend(crate::sweep::sweep_scene(
                gpu,
                &scene,
                &label,
                &ptx,
                &work.join("sweep"),
                &vopts,
                &opts.sweep_max_res,
            )?);
        }
    }
    if let (Some(a), Some((asset, asset_rts))) = (&opts.asset, &user_asset) {
        let mut vopts = vopts.clone();
        vopts.runtimes = Some(asset_rts.clone());
        let stem = a
            .ptex
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "asset".into());
        let mut scenes = Vec::new();
        if let Some(views) = &a.cameras {
            let base = reference::asset::asset_scene(&a.ptex, a.mesh.as_deref(), 0)?;
            for (i, v) in views.views.iter().enumerate() {
                let mut scene = base.clone();
                scene.camera = v.camera.clone();
                (scene.width, scene.height) = (v.width, v.height);
                scenes.push((format!("{stem}:view{i}"), scene));
            }
        } else {
            for &v in &a.views {
                let mut scene = reference::asset::asset_scene(&a.ptex, a.mesh.as_deref(), v)?;
                if let Some((w, h)) = opts.size {
                    scene.width = w;
                    scene.height = h;
                }
                scenes.push((format!("{stem}:{v}"), scene));
            }
        }
        write_views(
            &dir.join("views.json"),
            scenes.iter().map(|(_, s)| view_of(s)).collect(),
        )?;
        for (label, scene) in &scenes {
            report
                .runs
                .extend(verify::verify_scene(gpu, asset, scene, label, &vopts)?);
            report
                .memory
                .extend(verify::tradeoff::memory(asset, label, asset_rts));
        }
    }
    report.summarise();
    report.write(dir)?;
    verify::html::write_all(dir, &report)?;
    Ok(report)
}
