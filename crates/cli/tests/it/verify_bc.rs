//! The GPU verifier on block-compressed outputs (`convert --compress bc7`): `plane` and
//! `magnify` baked to 8 bits, converted uncompressed and with BC7, rendered at 4x MSAA on the
//! adapter there is (lavapipe in CI: it has BC textures). Discard with BC7 keeps its seam
//! excess within 1.1x of the uncompressed run's and at most the BC7 atlas's (the conventional
//! baseline compressed the same way), every runtime renders without NaN or black holes, and
//! the GPU bytes are the manifest's. Measured values print with `--nocapture`.
//!
//! BC6H is measured the same way on the float bake, against the uncompressed float run.
//!
//! Without an adapter (or without BC on it) the test says so and passes, except under
//! `CI=true`, where lavapipe is installed by `.ci/run`.
#![cfg(feature = "verify")]

use ptexpack::settings::Compression;
use reference::procedural::TextureDesc;
use reference::Scene;
use testkit::Scratch;
use verify::{self, Asset, Gpu, Options, Run, Runtime};

fn gpu() -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) => Some(g),
        Err(e) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("CI=true and no GPU adapter: {e}");
            }
            eprintln!("skipped: no GPU adapter ({e})");
            None
        }
    }
}

fn runs(gpu: &Gpu, scene: &Scene, dir: &std::path::Path, c: Compression) -> Vec<Run> {
    runs_of(gpu, scene, dir, c, true)
}

/// [`runs`] of the 8-bit bake (`eight_bit`) or of the float bake.
fn runs_of(
    gpu: &Gpu,
    scene: &Scene,
    dir: &std::path::Path,
    c: Compression,
    eight_bit: bool,
) -> Vec<Run> {
    let (out, ptx) = ptexpack_cli::suite::convert_scene_with(
        scene,
        dir,
        &verify::report_order(),
        c,
        eight_bit,
        format::Layout::Classes,
    )
    .expect("scene converts");
    let asset = Asset::load(&out).expect("output loads");
    verify::check_source(&asset, &ptx).expect("source matches");
    let mut scene = scene.clone();
    scene.texture = TextureDesc::Ptex { file: ptx };
    let opts = Options {
        runtimes: Some(vec![
            Runtime::Discard,
            Runtime::Traverse,
            Runtime::Bordered,
            Runtime::Atlas,
        ]),
        msaa: vec![4],
        spp: 8,
        frames: 0,
        time_size: Some((64, 64)),
        heatmap_per_image: false,
        images: None,
    };
    let label = format!("{}+{}", scene.name, c.name());
    let runs = verify::verify_scene(gpu, &asset, &scene, &label, &opts).expect("verifies");
    for r in &runs {
        eprintln!(
            "{:<14} {:<10} {} mean {:.5} seam {:.3} bytes {} {:?}",
            r.scene,
            r.runtime,
            r.status,
            r.mean.unwrap_or(f64::NAN),
            r.seam_excess.unwrap_or(f64::NAN),
            r.gpu_bytes,
            r.skip_reason
        );
    }
    runs
}

fn find(runs: &[Run], rt: Runtime) -> &Run {
    runs.iter()
        .find(|r| r.runtime == rt.name())
        .expect("the runtime ran")
}

/// The preset at 96 px with the field of view widened to keep its texel density per pixel.
fn small(name: &str) -> Scene {
    let mut scene = Scene::preset(name).expect("preset");
    let t = (scene.camera.fov_y_deg.to_radians() * 0.5).tan() * 96.0 / scene.width as f64;
    scene.camera.fov_y_deg = 2.0 * t.atan().to_degrees();
    (scene.width, scene.height) = (96, 96);
    scene
}

/// `false` (after a line saying so) where the adapter skipped every compressed run for want
/// of BC textures, a panic under CI; else every run of both sets rendered: no NaN, Inf or
/// black holes, and the GPU bytes the manifest's.
fn all_rendered(name: &str, plain: &[Run], bc: &[Run]) -> bool {
    if bc.iter().all(|r| r.status != "ok") {
        let why = bc[0].skip_reason.clone().unwrap_or_default();
        assert!(
            why.contains("BC"),
            "{name}: skipped for another reason: {why}"
        );
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("CI=true and the adapter has no BC textures: {why}");
        }
        eprintln!("skipped: {why}");
        return false;
    }
    for r in plain.iter().chain(bc) {
        assert_eq!(r.status, "ok", "{r:?}");
        assert_eq!(r.gpu_bytes, r.manifest_bytes, "{} {}", r.scene, r.runtime);
        assert_eq!(
            (r.nan, r.inf, r.black),
            (0, 0, 0),
            "{} {}",
            r.scene,
            r.runtime
        );
    }
    true
}

/// Discard's seam excess compressed (`mode`) within 1.1x of the uncompressed run's, and its
/// mean error at most 0.03 above it (compression costs accuracy, boundedly); returns the
/// compressed seam excess.
fn discard_within(name: &str, mode: &str, plain: &[Run], bc: &[Run]) -> f64 {
    let (p, b) = (find(plain, Runtime::Discard), find(bc, Runtime::Discard));
    let (sp, sb) = (p.seam_excess.unwrap(), b.seam_excess.unwrap());
    assert!(
        sb <= 1.1 * sp,
        "{name}: {mode} discard seam excess {sb:.3} vs {sp:.3} uncompressed"
    );
    let (mp, mb) = (p.mean.unwrap(), b.mean.unwrap());
    assert!(
        mb < mp + 0.03,
        "{name}: {mode} mean error {mb:.4} vs {mp:.4}"
    );
    sb
}

#[test]
fn bc7_discard_keeps_its_seams_and_every_runtime_renders() {
    let Some(gpu) = gpu() else { return };
    if gpu.msaa_unsupported(4).is_some() {
        eprintln!("skipped: no 4x MSAA");
        return;
    }
    for name in ["plane", "magnify"] {
        let scene = small(name);
        let dir = Scratch::new(&format!("verify-bc-{name}"));
        let plain = runs(&gpu, &scene, &dir.0, Compression::None);
        let bc = runs(&gpu, &scene, &dir.0, Compression::Bc7);
        if !all_rendered(name, &plain, &bc) {
            return;
        }
        let sb = discard_within(name, "BC7", &plain, &bc);
        // The conventional atlas, compressed the same way, is the reference point: its block
        // edges and chart borders are seams too, and discard's must not be worse.
        let sa = find(&bc, Runtime::Atlas).seam_excess.unwrap();
        assert!(
            sb <= sa,
            "{name}: BC7 discard seam excess {sb:.3} vs {sa:.3} for the BC7 atlas"
        );
        // And memory: on `plane` at least 2.5x less on the GPU for every runtime (its
        // corner arrays pay the block padding; `bench make-input`'s 128x128 faces reach 3.7x
        // for discard); `magnify`'s few small faces keep classes uncompressed, so only less.
        // The atlas is one texture of whole blocks: 4x at level 0, a little less with the
        // block-padded small mips.
        let least = if name == "plane" { 2.5 } else { 1.2 };
        for rt in [
            Runtime::Discard,
            Runtime::Traverse,
            Runtime::Bordered,
            Runtime::Atlas,
        ] {
            let least = if rt == Runtime::Atlas { 3.5 } else { least };
            let (a, c) = (find(&plain, rt).gpu_bytes, find(&bc, rt).gpu_bytes);
            assert!(
                a as f64 >= least * c as f64,
                "{name} {}: {a} vs {c} bytes",
                rt.name()
            );
        }
    }
}

/// BC6H on the float bake (`plane` and `magnify`): colour in BC6H, coverage in BC4
/// one-arrays. Every runtime renders it without NaN or black holes, discard keeps its seam
/// excess within 1.1x of the uncompressed float run's, and the bytes fall at least 2.5x
/// (`plane`) against RGBA16F.
#[test]
fn bc6h_keeps_discard_seams_and_every_runtime_renders() {
    let Some(gpu) = gpu() else { return };
    if gpu.msaa_unsupported(4).is_some() {
        eprintln!("skipped: no 4x MSAA");
        return;
    }
    for name in ["plane", "magnify"] {
        let scene = small(name);
        let dir = Scratch::new(&format!("verify-bc6h-{name}"));
        let plain = runs_of(&gpu, &scene, &dir.0, Compression::None, false);
        let bc = runs_of(&gpu, &scene, &dir.0, Compression::Bc6h, false);
        if !all_rendered(name, &plain, &bc) {
            return;
        }
        discard_within(name, "BC6H", &plain, &bc);
        if name == "plane" {
            for rt in [Runtime::Discard, Runtime::Traverse, Runtime::Atlas] {
                let (a, c) = (find(&plain, rt).gpu_bytes, find(&bc, rt).gpu_bytes);
                assert!(
                    a as f64 >= 2.5 * c as f64,
                    "{name} {}: {a} vs {c} bytes",
                    rt.name()
                );
            }
        }
    }
}
