//! The view budget through the GPU verifier (issue 13): the plane converted with and
//! without `--views`, rendered at those views at 4x MSAA in every runtime, measured against
//! the same reference (the source's continuous signal); and `verify --views VIEWS.json`
//! rendering exactly the views of a file and writing the views it rendered in that form.
//!
//! Without an adapter the tests say so and pass, except under `CI=true`.
#![cfg(feature = "verify")]

use std::path::Path;

use ptexpack::settings::{Runtime, Settings, ViewBudgetSettings};
use reference::procedural::TextureDesc;
use reference::views::Views;
use reference::Scene;
use testkit::Scratch;
use verify::{self, Asset, Gpu, Options, Run};

use crate::support::views;
use views::SIDE;

fn gpu_with_4x() -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) => match g.msaa_unsupported(4) {
            None => Some(g),
            Some(why) => {
                eprintln!("skipped: {why}");
                None
            }
        },
        Err(e) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("CI=true and no GPU adapter: {e}");
            }
            eprintln!("skipped: no GPU adapter ({e})");
            None
        }
    }
}

fn runs(gpu: &Gpu, out: &Path, scene: &Scene, label: &str) -> Vec<Run> {
    let asset = Asset::load(out).expect("output loads");
    let opts = Options {
        runtimes: None,
        msaa: vec![4],
        spp: 8,
        frames: 0,
        time_size: Some((64, 64)),
        images: None,
        heatmap_per_image: false,
    };
    verify::verify_scene(gpu, &asset, scene, label, &opts).expect("verifies")
}

#[test]
fn the_budget_keeps_the_error_and_the_seams_at_its_views() {
    let Some(gpu) = gpu_with_4x() else { return };
    let dir = Scratch::new("views-gpu");
    let scene = views::plane(8, 7, 8.0);
    let (obj, ptx) = views::write_asset(&scene, &dir.0);
    let vs = views::views_of(&[views::near_far_camera(), views::away_camera()], SIDE);
    let vf = dir.0.join("views.json");
    views::write_views(&vf, &vs);
    let convert = |out: &str, budget: bool| {
        let mut s = Settings::new(Some(obj.clone()), ptx.clone(), dir.0.join(out));
        s.runtimes = Runtime::per_face();
        if budget {
            s.views = Some(ViewBudgetSettings::new(vf.clone()));
        }
        ptexpack::convert(&s).expect("converts");
        dir.0.join(out)
    };
    let (base, bud) = (convert("base", false), convert("bud", true));
    let mut seen = scene.clone();
    seen.texture = TextureDesc::Ptex { file: ptx.clone() };
    for (i, v) in vs.views.iter().enumerate() {
        seen.camera = v.camera.clone();
        (seen.width, seen.height) = (v.width, v.height);
        let label = format!("plane64:view{i}");
        let (a, b) = (
            runs(&gpu, &base, &seen, &label),
            runs(&gpu, &bud, &seen, &label),
        );
        assert_eq!(a.len(), Runtime::per_face().len());
        let mut bad = Vec::new();
        for (ra, rb) in a.iter().zip(&b) {
            assert_eq!(
                (ra.runtime.as_str(), ra.status.as_str()),
                (rb.runtime.as_str(), "ok")
            );
            assert_eq!(rb.nan + rb.inf + rb.black, 0, "{rb:?}");
            eprintln!(
                "{label} {:<16} mean {:.6} -> {:.6} ({:+.2}%), seam excess {:.3} -> {:.3}, bytes {} -> {}",
                ra.runtime,
                ra.mean.unwrap_or(f64::NAN),
                rb.mean.unwrap_or(f64::NAN),
                100.0 * (rb.mean.unwrap_or(f64::NAN) / ra.mean.unwrap_or(f64::NAN) - 1.0),
                ra.seam_excess.unwrap_or(f64::NAN),
                rb.seam_excess.unwrap_or(f64::NAN),
                ra.gpu_bytes,
                rb.gpu_bytes
            );
            if i == 1 {
                // The away view: nothing to measure, in either.
                assert_eq!((ra.pixels, rb.pixels), (0, 0), "{label}");
                continue;
            }
            assert!(ra.pixels > 5000 && ra.pixels == rb.pixels, "{label}");
            assert!(rb.gpu_bytes * 2 <= ra.gpu_bytes, "{label} {}", ra.runtime);
            let (ma, mb) = (ra.mean.unwrap(), rb.mean.unwrap());
            if mb > ma * 1.05 {
                bad.push(format!("{}: mean {ma} -> {mb}", ra.runtime));
            }
            // The seam excess stays where it was (±0.05). Bordered and naive lay out level 0
            // by the face's size (a one-texel border around each face; faces edge to edge in
            // atlas pages), and discard's levels ≥ 1 reach half a fine cell into the
            // neighbour's signal, so a smaller face changes what their filters blend at its
            // edges and the ratio moves with the resolution: there it must not rise. Banded's
            // edge functions are made from both sides' planned faces at the finer side's
            // resolution, so a neighbour the budget makes smaller changes a seen face's bands.
            let (sa, sb) = (ra.seam_excess.unwrap(), rb.seam_excess.unwrap());
            let layout_moves = matches!(
                ra.runtime.as_str(),
                "bordered" | "naive" | "discard" | "banded"
            );
            if sb - sa > 0.05 || (!layout_moves && sa - sb > 0.05) {
                bad.push(format!("{}: seam excess {sa} -> {sb}", ra.runtime));
            }
        }
        assert!(bad.is_empty(), "{label}: {bad:?}");
    }
}

#[test]
fn verify_renders_exactly_the_views_of_a_views_file_and_writes_the_views_it_rendered() {
    if gpu_with_4x().is_none() {
        return;
    }
    let dir = Scratch::new("views-cli");
    let mut scene = views::plane(2, 4, 4.0);
    scene.name = "small".into();
    let (obj, ptx) = views::write_asset(&scene, &dir.0);
    let out = dir.0.join("out");
    let st = crate::exe()
        .command()
        .arg("convert")
        .arg(&obj)
        .arg("--ptex")
        .arg(&ptx)
        .arg("-o")
        .arg(&out)
        .args(["--runtime", "discard", "-q"])
        .status()
        .unwrap();
    assert!(st.success());
    let mut vs = views::views_of(&[views::near_far_camera(), views::away_camera()], 40);
    vs.views[1].width = 24;
    let vf = dir.0.join("mine.json");
    views::write_views(&vf, &vs);
    let verify = |extra: &[&str], rep: &Path| {
        let o = crate::exe()
            .command()
            .args(["verify", "--asset"])
            .arg(&out)
            .arg("--ptex")
            .arg(&ptx)
            .arg("--mesh")
            .arg(&obj)
            .args(["--msaa", "1", "--frames", "0", "--spp", "2"])
            .args(extra)
            .arg("-o")
            .arg(rep)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(rep.join("report.json")).unwrap())
                .unwrap();
        let written = Views::read(&rep.join("views.json")).expect("views.json");
        (r, written)
    };
    let rep = dir.0.join("rep");
    let (r, written) = verify(&["--views", vf.to_str().unwrap()], &rep);
    // Exactly the file's views, each at its own size, and they are what it writes back.
    assert_eq!(written, vs);
    let scenes: Vec<(String, u64, u64)> = r["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|x| x["runtime"] == "discard")
        .map(|x| {
            (
                x["scene"].as_str().unwrap().to_string(),
                x["width"].as_u64().unwrap(),
                x["height"].as_u64().unwrap(),
            )
        })
        .collect();
    let stem = ptx.file_stem().unwrap().to_string_lossy().into_owned();
    assert_eq!(
        scenes,
        [
            (format!("{stem}:view0"), 40, 40),
            (format!("{stem}:view1"), 24, 40)
        ]
    );
    // The orbit views are written in the same form: the cameras of `asset:` views.
    let rep = dir.0.join("orbit");
    let (_, written) = verify(&["--views", "0,3", "--size", "32x32"], &rep);
    assert_eq!(written.views.len(), 2);
    for (k, v) in [0usize, 3].into_iter().enumerate() {
        let s = reference::asset::asset_scene(&ptx, Some(&obj), v).unwrap();
        assert_eq!(written.views[k].camera, s.camera);
        assert_eq!((written.views[k].width, written.views[k].height), (32, 32));
    }
    // A views file and --size conflict (the views carry their sizes).
    let o = crate::exe()
        .command()
        .args(["verify", "--asset"])
        .arg(&out)
        .arg("--ptex")
        .arg(&ptx)
        .arg("--views")
        .arg(&vf)
        .args(["--size", "32x32", "-o"])
        .arg(dir.0.join("x"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
