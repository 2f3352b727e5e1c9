//! The budget sweep of `ptexpack verify --sweep-max-res N,...`: a scene's asset converted again
//! at each `--max-res`, loaded back from its files and verified untimed, so that the report
//! shows how much GPU memory buys how much accuracy (error against GPU bytes). Above both the
//! converter and the verifier, like `suite`; the verifier sees only each output directory.

use std::path::Path;

use ptexpack::settings::Settings;
use reference::Scene;
use verify::tradeoff::SweepPoint;
use verify::{self, Asset, Gpu, Runtime};

use crate::suite::SuiteError;

/// Converts `ptx` (which carries its mesh in the standard meta keys, as the suite writes it)
/// into `work/max-res-N/` for each `max_res`, and verifies `scene` (whose texture is `ptx`)
/// with `opts`' runtimes and rates, untimed and without images.
pub fn sweep_scene(
    gpu: &Gpu,
    scene: &Scene,
    label: &str,
    ptx: &Path,
    work: &Path,
    opts: &verify::Options,
    max_res: &[u32],
) -> Result<Vec<SweepPoint>, SuiteError> {
    let runtimes: Vec<Runtime> = opts
        .runtimes
        .clone()
        .unwrap_or_else(|| verify::report_order().to_vec());
    let vopts = verify::Options {
        images: None,
        frames: 0,
        ..opts.clone()
    };
    let mut points = Vec::new();
    for &n in max_res {
        let out = work.join(format!("max-res-{n}"));
        let mut s = Settings::new(None, ptx.to_path_buf(), out.clone());
        s.runtimes = runtimes.clone();
        s.max_res = Some(n);
        ptexpack::convert(&s)?;
        let asset = Asset::load(&out)?;
        verify::check_source(&asset, ptx)?;
        for run in verify::verify_scene(gpu, &asset, scene, label, &vopts)? {
            points.push(SweepPoint::of(&run, n));
        }
    }
    Ok(points)
}
