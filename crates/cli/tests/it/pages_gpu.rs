//! The page layout through the GPU verifier: the every-class grid (64 faces, one in each
//! resolution class, with alpha) converted for every runtime with `--layout pages` renders in
//! every runtime on a device opened at WebGPU's default limits (16 sampled textures per stage,
//! 4 bind groups, no clamp-to-border, no binding arrays), one draw each, with no NaN, Inf or
//! black hole; and the same asset in the class layout, where traverse cannot bind 64 classes,
//! reports traverse as skipped with its reason while every other runtime completes.
//!
//! Without an adapter the tests say so and pass, except under `CI=true`.
#![cfg(feature = "verify")]

use std::path::{Path, PathBuf};

use format::Layout;
use ptexpack::settings::{Runtime, Settings};
use testkit::Scratch;

use crate::exe;

fn adapter() -> bool {
    match verify::Gpu::new() {
        Ok(_) => true,
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true and no GPU adapter: {e}")
        }
        Err(e) => {
            eprintln!("skipped: no GPU adapter ({e})");
            false
        }
    }
}

fn convert(ptx: &Path, dir: &Path, layout: Layout) -> PathBuf {
    convert_for(ptx, dir, layout, &Runtime::ALL)
}

fn convert_for(ptx: &Path, dir: &Path, layout: Layout, runtimes: &[Runtime]) -> PathBuf {
    let out = dir.join(format!("out-{layout}-{}", runtimes.len()));
    let mut s = Settings::new(None, ptx.to_path_buf(), out.clone());
    s.runtimes = runtimes.to_vec();
    s.layout = layout;
    ptexpack::convert(&s).unwrap_or_else(|e| panic!("convert {layout}: {e}"));
    out
}

/// `verify --asset` of one orbit view at 1x and 4x; the report's runs.
fn verify(out: &Path, ptx: &Path, report: &Path, limits: &str) -> serde_json::Value {
    let o = exe()
        .command()
        .env("PTEXPACK_BINDING_ARRAYS", "0")
        .args([
            "verify",
            "--asset",
            out.to_str().unwrap(),
            "--ptex",
            ptx.to_str().unwrap(),
            "--views",
            "0",
            "--size",
            "96x96",
            "--spp",
            "4",
            "--frames",
            "0",
            "--msaa",
            "1,4",
            "--limits",
            limits,
            "-o",
            report.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "verify {}: {}",
        out.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(report.join("report.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn runs(r: &serde_json::Value) -> &Vec<serde_json::Value> {
    r["runs"].as_array().expect("runs")
}

#[test]
fn every_class_renders_at_webgpus_default_limits_in_one_draw_per_runtime() {
    if !adapter() {
        return;
    }
    let s = Scratch::new("pages-webgpu");
    let ptx = testkit::source::write_class_grid(s.path());
    let out = convert(&ptx, s.path(), Layout::Pages);
    let r = verify(&out, &ptx, &s.path().join("report-pages"), "webgpu");
    assert_eq!(r["adapter"]["limits"], "webgpu");
    let runs = runs(&r);
    assert_eq!(
        runs.len(),
        Runtime::ALL.len() * 2,
        "every runtime at 1x and 4x"
    );
    for x in runs {
        let what = format!("{} {}x", x["runtime"], x["msaa"]);
        assert_eq!(x["status"], "ok", "{what}: {}", x["skip_reason"]);
        assert_eq!(x["draws"], 1, "{what}: draws per frame");
        for k in ["nan", "inf", "black"] {
            assert_eq!(x[k], 0, "{what}: {k} pixels");
        }
        assert!(
            x["pixels"].as_u64().unwrap() > 1000,
            "{what}: the grid is in view"
        );
    }
    // The same texels in the class layout measure alike: a level read from the wrong place of
    // a page (the view minifies every face) would not.
    let classes = convert(&ptx, s.path(), Layout::Classes);
    let c = verify(&classes, &ptx, &s.path().join("report-classes"), "adapter");
    for x in runs {
        let Some(y) = c["runs"].as_array().unwrap().iter().find(|y| {
            y["runtime"] == x["runtime"] && y["msaa"] == x["msaa"] && y["status"] == "ok"
        }) else {
            continue;
        };
        let (p, q) = (x["mean"].as_f64().unwrap(), y["mean"].as_f64().unwrap());
        assert!(
            (0.8..=1.1).contains(&(p / q)),
            "{} {}x: mean error {p} in pages, {q} in classes",
            x["runtime"],
            x["msaa"]
        );
        eprintln!(
            "{} {}x: mean pages/classes {:.3}",
            x["runtime"],
            x["msaa"],
            p / q
        );
    }
}

#[test]
fn a_runtime_that_cannot_bind_the_classes_is_a_skipped_row_and_the_rest_completes() {
    if !adapter() {
        return;
    }
    let s = Scratch::new("pages-classes");
    let ptx = testkit::source::write_class_grid(s.path());
    let out = convert(&ptx, s.path(), Layout::Classes);
    // Adapter limits, binding arrays off: traverse needs a binding per class (64, and as many
    // one-arrays) where the driver has fewer.
    let r = verify(&out, &ptx, &s.path().join("report-classes"), "adapter");
    let runs = runs(&r);
    assert_eq!(
        runs.len(),
        Runtime::ALL.len() * 2,
        "every runtime at 1x and 4x"
    );
    // Converted for banded alone (convert's default), it renders as beside the others: its
    // draws find each face's class in its own table (they once drew every face with class 0's
    // array when no other runtime brought the faces table).
    let alone = convert_for(&ptx, s.path(), Layout::Classes, &[Runtime::Banded]);
    let a = verify(&alone, &ptx, &s.path().join("report-banded"), "adapter");
    for y in crate::pages_gpu::runs(&a) {
        let x = runs
            .iter()
            .find(|x| x["runtime"] == "banded" && x["msaa"] == y["msaa"])
            .expect("banded beside the others");
        assert_eq!(
            x["mean"], y["mean"],
            "banded {}x: alone and beside the others",
            y["msaa"]
        );
    }
    for x in runs {
        let what = format!("{} {}x", x["runtime"], x["msaa"]);
        let traverse = matches!(x["runtime"].as_str(), Some("traverse" | "traverse-corners"));
        if traverse {
            assert_eq!(x["status"], "skipped", "{what}");
            let why = x["skip_reason"].as_str().unwrap_or_default();
            assert!(
                why.contains("64 resolution classes") && why.contains("--layout pages"),
                "{what}: {why}"
            );
        } else {
            assert_eq!(x["status"], "ok", "{what}: {}", x["skip_reason"]);
            assert!(x["mean"].as_f64().is_some(), "{what}: measured");
            // Class by class (naive page by page; the atlas one draw).
            let draws = x["draws"].as_u64().unwrap();
            match x["runtime"].as_str() {
                Some("atlas") => assert_eq!(draws, 1, "{what}"),
                Some("naive") => assert!(draws >= 1, "{what}"),
                _ => assert_eq!(draws, 64, "{what}: one draw per class"),
            }
        }
    }
}

/// The integration example (examples/engine: the format crate, its WGSL library and wgpu,
/// nothing of the converter or the verifier) renders the every-class grid as the verifier
/// does: the same 8-bit sRGB within 1/255 per channel, for each runtime it draws.
#[test]
fn the_integration_example_renders_what_the_verifier_renders() {
    if !adapter() {
        return;
    }
    let s = Scratch::new("pages-example");
    let ptx = testkit::source::write_class_grid(s.path());
    let out = convert(&ptx, s.path(), Layout::Pages);
    let gpu = verify::Gpu::new().expect("adapter");
    let asset = verify::Asset::load(&out).expect("loads");
    let scene = reference::asset::asset_scene(&ptx, None, 0).expect("view 0");
    let (w, h) = (160, 120);
    let view_proj = scene.camera.view_projection(w as f64 / h as f64);
    let view = verify::View {
        view_proj,
        width: w,
        height: h,
    };
    let srgb = format::srgb::tables();
    for rt in [Runtime::Banded, Runtime::DiscardPlain] {
        let verify::Prepare::Ready(p) = verify::Prepared::prepare(&gpu, &asset, rt).unwrap() else {
            panic!("{rt}: not prepared")
        };
        let theirs: Vec<u8> = p
            .render(&view, 1)
            .unwrap()
            .rgba
            .chunks_exact(4)
            .flat_map(|px| {
                px[..3]
                    .iter()
                    .map(|&c| srgb.encode(if c.is_finite() { c } else { 0.0 }))
                    .collect::<Vec<_>>()
            })
            .collect();
        let vp = view_proj.map(|r| r.map(|x| x as f32));
        let ours = engine_example::render(&out, rt, vp, (w, h), 1).unwrap();
        assert_eq!(ours.len(), theirs.len());
        let worst = ours
            .iter()
            .zip(&theirs)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        let lit = theirs.iter().filter(|&&x| x > 8).count();
        assert!(
            lit > ours.len() / 8,
            "{rt}: the grid fills the view ({lit} lit channels)"
        );
        assert!(
            worst <= 1,
            "{rt}: the example differs from the verifier by {worst}/255"
        );
    }
}
