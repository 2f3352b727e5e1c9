//! `convert --views` (issue 13): per-face resolution from the cameras that will see the scene.
//! What a footprint asks for (against the analytic pixel size of a face), faces no view sees
//! and faces hidden behind others, the bytes it saves on the issue's plane, what the manifest,
//! `info` and `--report` say, the views file's errors, and the minor-axis rule against the
//! major-axis one under a 16x anisotropic sampler (a CPU model of the GPU's: the lavapipe
//! adapter of CI renders with isotropic samplers, so the GPU verifier cannot show it there).

use std::path::{Path, PathBuf};
use std::process::Command;

use format::manifest::Manifest;
use format::InputRole;
use ptex::format::Res;
use ptexpack::convert::{prepare, Converted};
use ptexpack::encode::ArrayKind;
use ptexpack::plan::budget::ViewBudget;
use ptexpack::settings::{Runtime, Settings, ViewBudgetSettings};
use reference::raster::visit_samples;
use reference::{Camera, Face, Scene};
use testkit::Scratch;

use crate::common::{self, face_image};
use crate::support::views;
use views::SIDE;

fn bin() -> Command {
    crate::exe().command()
}

fn settings(obj: &Path, ptx: &Path, out: PathBuf, runtimes: &[Runtime]) -> Settings {
    let mut s = Settings::new(Some(obj.to_path_buf()), ptx.to_path_buf(), out);
    s.runtimes = runtimes.to_vec();
    s
}

fn with_views(mut s: Settings, file: &Path, k: f64, anisotropy: u32) -> Settings {
    let mut v = ViewBudgetSettings::new(file.to_path_buf());
    v.texels_per_pixel = k;
    v.anisotropy = anisotropy;
    s.views = Some(v);
    s
}

fn budget_of(c: &Converted) -> &ViewBudget {
    c.budget.as_ref().expect("a view budget")
}

/// A camera on the z axis looking down at the origin, fov small enough to be close to
/// orthographic: a face of side `side` at distance `d` spans side / (2 d tan(fov/2)) · H px.
fn top_camera(d: f64, fov: f64) -> Camera {
    Camera {
        position: [0.0, 0.0, d],
        target: [0.0, 0.0, 0.0],
        up: [0.0, 1.0, 0.0],
        fov_y_deg: fov,
        near: 0.05,
        far: 100.0,
    }
}

#[test]
fn the_budget_keeps_k_texels_per_pixel_of_the_footprint() {
    let dir = Scratch::new("views-footprint");
    // 4x4 faces of 0.5 units, 128² each, seen face-on from 4 units with fov 20: a face spans
    // 0.5 / (2·4·tan 10°) · 128 = 45.4 px, so 128 / 45.4 = 2.82 source texels per pixel.
    let mut scene = views::plane(4, 7, 6.0);
    scene.camera = top_camera(4.0, 20.0);
    let (obj, ptx) = views::write_asset(&scene, &dir.0);
    let vf = dir.0.join("top.json");
    views::write_views(&vf, &views::views_of(&[top_camera(4.0, 20.0)], SIDE));
    let px_per_face = 0.5 / (2.0 * 4.0 * 10f64.to_radians().tan()) * SIDE as f64;
    let texels_per_px = 128.0 / px_per_face;
    for (k, want) in [
        (1.0, 64usize),
        (0.25, 16),
        (0.5, 32),
        (2.0, 128),
        (4.0, 128),
    ] {
        let s = with_views(
            settings(&obj, &ptx, dir.0.join("unused"), &[Runtime::Discard]),
            &vf,
            k,
            16,
        );
        let c = prepare(&s).expect("converts");
        let b = budget_of(&c);
        // The view sees every face (the plane spans 2 units, the view 2·4·tan 10° = 1.41 at
        // the centre: the corner faces only in part).
        assert_eq!(b.seen(), 16, "K {k}");
        for (f, need) in b.faces.iter().enumerate() {
            let d = need.decider.expect("seen");
            // Perspective makes the finest pixel a little finer than the centre's figure.
            assert!(
                d.texels_per_pixel <= texels_per_px * 1.001
                    && d.texels_per_pixel > texels_per_px * 0.9,
                "face {f}: {} texels per pixel, analytic {texels_per_px}",
                d.texels_per_pixel
            );
            // Smallest power of two with at least K texels per pixel: 128 / 2^⌊log2(2.82/K)⌋.
            assert_eq!(
                (need.res.u(), need.res.v()),
                (want, want),
                "K {k}, face {f}"
            );
            assert_eq!(c.plan.faces[f].res, need.res);
            // The deciding pixel sees the face.
            assert!(d.x < SIDE && d.y < SIDE && d.view == 0);
        }
    }
}

/// Front: a plane of 2x2 faces at z = 0 over [-1, 1]²; back: 2x2 faces at z = -1 over
/// [-0.5, 0.5]², hidden behind the front from +z; aside: one face far off to the side.
fn layered() -> Scene {
    let quad = |x0: f64, y0: f64, s: f64, z: f64| {
        [
            [x0, y0, z],
            [x0 + s, y0, z],
            [x0 + s, y0 + s, z],
            [x0, y0 + s, z],
        ]
    };
    let mut faces = Vec::new();
    for (x0, y0, s, z) in [
        (-1.0, -1.0, 1.0, 0.0),
        (0.0, -1.0, 1.0, 0.0),
        (-1.0, 0.0, 1.0, 0.0),
        (0.0, 0.0, 1.0, 0.0),
        (-0.5, -0.5, 0.5, -1.0),
        (0.0, -0.5, 0.5, -1.0),
        (-0.5, 0.0, 0.5, -1.0),
        (0.0, 0.0, 0.5, -1.0),
        (10.0, 10.0, 1.0, 0.0),
    ] {
        faces.push(Face {
            id: faces.len() as u32,
            res: [5, 5],
            corners: quad(x0, y0, s, z),
        });
    }
    let mut scene = views::plane(1, 5, 4.0);
    scene.name = "layered".into();
    scene.faces = faces;
    scene
}

/// The average of a face's texels in the source (RGB), read with the Ptex reader.
fn source_average(ptx: &Path, face: usize) -> [f64; 3] {
    let r = ptex::read::PtexReader::open(ptx).expect("ptx");
    // The scene assets are f32 RGB.
    let px: Vec<f32> = r
        .face_data(face)
        .expect("face data")
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let n = px.len() / 3;
    let mut sum = [0.0f64; 3];
    for t in px.chunks_exact(3) {
        for c in 0..3 {
            sum[c] += t[c] as f64;
        }
    }
    sum.map(|s| s / n as f64)
}

#[test]
fn a_face_no_view_sees_is_1x1_and_a_face_behind_another_is_not_seen() {
    let dir = Scratch::new("views-hidden");
    let scene = layered();
    let (obj, ptx) = views::write_asset(&scene, &dir.0);
    let front = top_camera(3.0, 30.0);
    let mut behind = top_camera(-3.0, 30.0);
    behind.position = [0.0, 0.0, -4.0];
    let run = |cams: &[Camera], name: &str| {
        let vf = dir.0.join(name);
        views::write_views(&vf, &views::views_of(cams, 64));
        let s = with_views(
            settings(&obj, &ptx, dir.0.join("unused"), &[Runtime::DiscardPlain]),
            &vf,
            1.0,
            16,
        );
        prepare(&s).expect("converts")
    };
    // From the front, the back faces are behind the front plane everywhere and the aside face
    // is outside the view: both are seen by none.
    let c = run(std::slice::from_ref(&front), "front.json");
    let b = budget_of(&c);
    let seen: Vec<bool> = b.faces.iter().map(|f| f.decider.is_some()).collect();
    assert_eq!(
        seen,
        [true, true, true, true, false, false, false, false, false]
    );
    for f in 4..9 {
        assert_eq!(c.plan.faces[f].res, Res::new(0, 0), "face {f}");
        // 1x1: the face's average (the cell array stores it at f16).
        let img = face_image(&c, ArrayKind::Cell, f, 0);
        assert_eq!((img.w, img.h), (1, 1));
        let avg = source_average(&ptx, f);
        for (ch, a) in avg.iter().enumerate() {
            assert!(
                (img.px[0][ch] as f64 - a).abs() < 2e-3,
                "face {f} channel {ch}: {} vs the source average {a}",
                img.px[0][ch],
            );
        }
    }
    // From behind, the same back faces are in front: seen, so the first view hid them by
    // depth, not by the frustum.
    let c = run(std::slice::from_ref(&behind), "behind.json");
    let b = budget_of(&c);
    for f in 4..8 {
        assert!(b.faces[f].decider.is_some(), "face {f} seen from behind");
        assert_ne!(c.plan.faces[f].res, Res::new(0, 0), "face {f}");
    }
    assert!(b.faces[8].decider.is_none());
    // Both views: the union.
    let c = run(&[front, behind], "both.json");
    let seen = budget_of(&c).seen();
    assert_eq!(seen, 8);
}

fn texel_bytes(m: &Manifest) -> u64 {
    m.memory.iter().map(|x| x.texel_bytes).sum()
}

#[test]
fn the_issue_plane_halves_its_bytes_and_the_manifest_info_and_report_say_why() {
    let dir = Scratch::new("views-plane");
    let scene = views::plane(8, 7, 8.0);
    let (obj, ptx) = views::write_asset(&scene, &dir.0);
    let vf = dir.0.join("views.json");
    views::write_views(
        &vf,
        &views::views_of(&[views::near_far_camera(), views::away_camera()], SIDE),
    );
    let rts = [
        "discard",
        "discard-plain",
        "traverse",
        "traverse-corners",
        "bordered",
        "naive",
    ]
    .join(",");
    let convert = |out: &Path, extra: &[&str]| {
        let o = bin()
            .arg("convert")
            .arg(&obj)
            .arg("--ptex")
            .arg(&ptx)
            .arg("-o")
            .arg(out)
            .args(["--runtime", &rts])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let base = dir.0.join("base");
    let bud = dir.0.join("bud");
    let report = dir.0.join("report.json");
    convert(&base, &[]);
    let printed = convert(
        &bud,
        &[
            "--views",
            vf.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ],
    );
    let (mb, mv) = (
        Manifest::read(&base).unwrap(),
        Manifest::read(&bud).unwrap(),
    );
    let (before, after) = (texel_bytes(&mb), texel_bytes(&mv));
    eprintln!("texel bytes {before} -> {after}\n{printed}");
    assert!(
        after * 2 <= before,
        "bytes fall by half: {before} -> {after}"
    );
    // Every runtime's data falls by half, not only the sum.
    for m in &mb.memory {
        let a = mv.memory_of(m.runtime).unwrap().texel_bytes;
        assert!(
            a * 2 <= m.texel_bytes,
            "{}: {} -> {a}",
            m.runtime,
            m.texel_bytes
        );
    }

    // The manifest: the views file by name and hash, the settings, and each rule's faces and
    // bytes.
    let views_in = mv.input(InputRole::Views).expect("views input");
    let bytes = std::fs::read(&vf).unwrap();
    use sha2::Digest;
    let hex: String = sha2::Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(
        (views_in.file.as_str(), views_in.sha256.as_str()),
        ("views.json", hex.as_str())
    );
    assert_eq!(mv.settings.texels_per_pixel, Some(1.0));
    assert_eq!(mv.settings.anisotropy, Some(16));
    assert!(mb.input(InputRole::Views).is_none() && mb.settings.texels_per_pixel.is_none());
    let unseen = mv
        .savings
        .iter()
        .find(|s| s.what == "--views views.json: faces no view sees nor reaches to 1x1")
        .expect("unseen rule");
    let foot = mv
        .savings
        .iter()
        .find(|s| {
            s.what
                .starts_with("--views views.json: footprints at 1 texels per pixel")
        })
        .expect("footprint rule");
    assert_eq!(unseen.bytes_after, foot.bytes_before);
    assert!(foot.bytes_after < foot.bytes_before && unseen.bytes_after < unseen.bytes_before);

    // The report's table: one row per face, agreeing with the manifest's counts, and each
    // deciding pixel is one where the reference renderer sees that face.
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let vb = &r["view_budget"];
    let rows = vb["faces"].as_array().unwrap();
    assert_eq!(rows.len(), 64);
    let n_unseen = rows.iter().filter(|f| f["view"].is_null()).count();
    assert_eq!(n_unseen as u64, unseen.faces_changed);
    assert_eq!(vb["faces_unseen"].as_u64(), Some(n_unseen as u64));
    let capped = rows
        .iter()
        .filter(|f| !f["view"].is_null() && f["view_res"] != f["source_res"])
        .count();
    assert_eq!(capped as u64, foot.faces_changed);
    assert_eq!(vb["faces_capped"].as_u64(), Some(capped as u64));
    // Every kind occurs: faces beside the view seen by none, far faces capped, the nearest
    // kept whole, and faces beside the seen ones kept for the filters that reach into them.
    for f in rows {
        eprintln!(
            "face {:>2}: {} -> {} (seen {}, view {} pixel {} sees {}, {} texels per pixel)",
            f["face"],
            f["source_res"],
            f["planned_res"],
            f["seen"],
            f["view"],
            f["pixel"],
            f["seen_face"],
            f["texels_per_pixel"]
        );
    }
    let n_reached = rows
        .iter()
        .filter(|f| f["seen"] == false && !f["view"].is_null())
        .count();
    assert_eq!(vb["faces_reached"].as_u64(), Some(n_reached as u64));
    assert!(
        n_unseen > 0 && n_reached > 0 && capped > 0 && n_unseen + capped < 64,
        "{n_unseen} {n_reached} {capped}"
    );
    let mut seen_scene = scene.clone();
    seen_scene.texture = reference::procedural::TextureDesc::Ptex { file: ptx.clone() };
    let rendered = reference::asset::render_scene(
        &seen_scene,
        &reference::RenderSettings {
            samples_per_axis: 4,
            seed: None,
        },
    )
    .unwrap();
    let topo = mesh::Topology::quad(&mesh::load(&obj).unwrap()).unwrap();
    for f in rows.iter().filter(|f| !f["view"].is_null()) {
        assert_eq!(f["view"].as_u64(), Some(0), "the away view sees nothing");
        let (x, y) = (
            f["pixel"][0].as_u64().unwrap(),
            f["pixel"][1].as_u64().unwrap(),
        );
        let face = f["face"].as_u64().unwrap() as u32;
        let sees = f["seen_face"].as_u64().unwrap() as u32;
        let i = (y * SIDE as u64 + x) as usize;
        assert!(
            rendered.coverage.pixel(i).iter().any(|c| c.face == sees),
            "face {sees} at the deciding pixel ({x}, {y}) of face {face}"
        );
        if f["seen"] == false {
            // Reached from a face that shares a vertex with it.
            let corners = |g: u32| topo.faces[g as usize].corners;
            let shares = corners(face).iter().any(|p| corners(sees).contains(p));
            assert!(sees != face && shares, "face {face} reached from {sees}");
        }
        assert_eq!(
            f["planned_res"], f["view_res"],
            "no other rule applies here"
        );
    }

    // `convert` prints the rule; `info OUTDIR` summarises the budget.
    assert!(
        printed.contains("views: 2 views of views.json"),
        "{printed}"
    );
    let o = bin().arg("info").arg(&bud).output().unwrap();
    assert!(o.status.success());
    let info = String::from_utf8_lossy(&o.stdout);
    assert!(
        info.contains(&format!("input views  views.json (sha256 {hex})")),
        "{info}"
    );
    assert!(
        info.contains(&format!(
            "saving: --views views.json: faces no view sees nor reaches to 1x1: {} faces capped, {} B -> {} B",
            unseen.faces_changed, unseen.bytes_before, unseen.bytes_after
        )),
        "{info}"
    );
    let o = bin()
        .arg("info")
        .arg(bud.join("manifest.json"))
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&o.stdout), info);

    // The same views again: up to date; touched views: converted again; the depfile names
    // them.
    let dep = dir.0.join("bud.d");
    let again = convert(
        &bud,
        &[
            "--views",
            vf.to_str().unwrap(),
            "--depfile",
            dep.to_str().unwrap(),
        ],
    );
    assert!(again.contains("up to date"), "{again}");
    assert!(std::fs::read_to_string(&dep)
        .unwrap()
        .contains("views.json"));
    let mut v = views::views_of(&[views::near_far_camera()], SIDE);
    v.views[0].camera.fov_y_deg = 45.0;
    views::write_views(&vf, &v);
    let changed = convert(&bud, &["--views", vf.to_str().unwrap()]);
    assert!(!changed.contains("up to date"), "{changed}");
    assert_ne!(
        Manifest::read(&bud)
            .unwrap()
            .input(InputRole::Views)
            .unwrap()
            .sha256,
        hex
    );
}

#[test]
fn the_budget_is_the_same_at_any_thread_count() {
    let dir = Scratch::new("views-threads");
    let scene = views::plane(8, 5, 8.0);
    let (obj, ptx) = views::write_asset(&scene, &dir.0);
    let vf = dir.0.join("v.json");
    views::write_views(
        &vf,
        &views::views_of(&[views::near_far_camera(), top_camera(3.0, 30.0)], 96),
    );
    let run = |threads: &str, out: &str| {
        let report = dir.0.join(format!("{out}.json"));
        let o = bin()
            .env("RAYON_NUM_THREADS", threads)
            .arg("convert")
            .arg(&obj)
            .arg("--ptex")
            .arg(&ptx)
            .arg("-o")
            .arg(dir.0.join(out))
            .arg("--views")
            .arg(&vf)
            .arg("--report")
            .arg(&report)
            .arg("-q")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        (
            std::fs::read(dir.0.join(out).join("manifest.json")).unwrap(),
            r["view_budget"].clone(),
        )
    };
    let (m1, t1) = run("1", "one");
    let (m4, t4) = run("4", "four");
    assert_eq!(m1, m4);
    assert_eq!(t1, t4);
}

#[test]
fn a_bad_camera_is_a_usage_error_naming_it_before_any_work() {
    let dir = Scratch::new("views-bad");
    // No real asset: a usage error in the views must come before the .ptx is read.
    let ptx = dir.0.join("junk.ptx");
    std::fs::write(&ptx, b"not a ptex file").unwrap();
    let good = views::views_of(&[views::near_far_camera(), views::near_far_camera()], 64);
    type Spoil = Box<dyn Fn(&mut reference::views::ViewSpec)>;
    let cases: Vec<(&str, Spoil, &str)> = vec![
        (
            "zero direction",
            Box::new(|v| v.camera.target = v.camera.position),
            "camera.target: equals position (a zero-length view direction)",
        ),
        (
            "fov 0",
            Box::new(|v| v.camera.fov_y_deg = 0.0),
            "camera.fov_y_deg: must be in (0, 180)",
        ),
        (
            "fov 180",
            Box::new(|v| v.camera.fov_y_deg = 180.0),
            "camera.fov_y_deg: must be in (0, 180)",
        ),
        ("width 0", Box::new(|v| v.width = 0), "width: 0 is outside"),
        (
            "height 0",
            Box::new(|v| v.height = 0),
            "height: 0 is outside",
        ),
    ];
    for (what, bad, msg) in cases {
        let mut v = good.clone();
        bad(&mut v.views[1]);
        let vf = dir.0.join("bad.json");
        views::write_views(&vf, &v);
        let out = dir.0.join("out");
        let o = bin()
            .arg("convert")
            .arg("--ptex")
            .arg(&ptx)
            .arg("-o")
            .arg(&out)
            .arg("--views")
            .arg(&vf)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert_eq!(err.lines().count(), 1, "{what}: one line: {err}");
        assert!(
            err.contains(&format!("{}: views[1] (camera 1): {msg}", vf.display())),
            "{what}: {err}"
        );
        assert!(!out.exists(), "{what}: nothing written");
    }
    // Not JSON, no views, an unknown field, --texels-per-pixel 0, --anisotropy 17: usage too.
    let vf = dir.0.join("v.json");
    for (text, extra, msg) in [
        ("{", vec![], "EOF while parsing"),
        (r#"{"views": []}"#, vec![], "views: no views"),
        (r#"{"views": [], "x": 1}"#, vec![], "unknown field `x`"),
        (
            &good.to_json() as &str,
            vec!["--texels-per-pixel", "0"],
            "--texels-per-pixel 0",
        ),
        (
            &good.to_json() as &str,
            vec!["--anisotropy", "17"],
            "--anisotropy 17",
        ),
    ] {
        std::fs::write(&vf, text).unwrap();
        let o = bin()
            .arg("convert")
            .arg("--ptex")
            .arg(&ptx)
            .arg("-o")
            .arg(dir.0.join("out"))
            .arg("--views")
            .arg(&vf)
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(msg), "{text}: {err}");
    }
    // A missing views file too, and --texels-per-pixel without --views.
    let o = bin()
        .args(["convert", "--ptex"])
        .arg(&ptx)
        .arg("-o")
        .arg(dir.0.join("out"))
        .arg("--views")
        .arg(dir.0.join("missing.json"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = bin()
        .args(["convert", "--ptex"])
        .arg(&ptx)
        .arg("-o")
        .arg(dir.0.join("out"))
        .args(["--texels-per-pixel", "2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    // verify refuses the same views before it looks for a GPU.
    #[cfg(feature = "verify")]
    {
        let mut v = good.clone();
        v.views[1].camera.fov_y_deg = 200.0;
        views::write_views(&vf, &v);
        let rep = dir.0.join("rep");
        let o = bin()
            .args(["verify", "--asset"])
            .arg(dir.0.join("out"))
            .arg("--ptex")
            .arg(&ptx)
            .arg("--views")
            .arg(&vf)
            .arg("-o")
            .arg(&rep)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("views[1] (camera 1): camera.fov_y_deg"),
            "{err}"
        );
        assert!(!rep.exists());
    }
}

// ---------------------------------------------------------------------------------------------
// The minor axis under a 16x anisotropic sampler.

/// Trilinear, anisotropic sampling of one face's cell-centred mip chain as the Vulkan spec
/// describes it (clamp to edge): in the texel space of level 0, Px = |∂/∂x|, Py = |∂/∂y|,
/// N = min(⌈Pmax / Pmin⌉, max_aniso) probes spaced along the longer derivative, each
/// trilinear at λ = log2(Pmax / N).
struct FaceChain {
    levels: Vec<(usize, usize, Vec<[f32; 4]>)>,
}

impl FaceChain {
    fn of(c: &Converted, f: usize) -> FaceChain {
        let a = common::array_of(c, ArrayKind::Cell, f);
        FaceChain {
            levels: (0..a.levels.len())
                .map(|l| {
                    let img = face_image(c, ArrayKind::Cell, f, l);
                    (img.w, img.h, img.px)
                })
                .collect(),
        }
    }
    fn bilinear(&self, l: usize, u: f64, v: f64) -> [f64; 3] {
        let (w, h, px) = &self.levels[l];
        let (w, h) = (*w, *h);
        let x = (u * w as f64 - 0.5).clamp(0.0, (w - 1) as f64);
        let y = (v * h as f64 - 0.5).clamp(0.0, (h - 1) as f64);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let t = |i: usize, j: usize, c: usize| px[j * w + i][c] as f64;
        [0, 1, 2].map(|c| {
            let a = t(x0, y0, c) * (1.0 - fx) + t(x1, y0, c) * fx;
            let b = t(x0, y1, c) * (1.0 - fx) + t(x1, y1, c) * fx;
            a * (1.0 - fy) + b * fy
        })
    }
    fn sample(&self, uv: [f64; 2], dx: [f64; 2], dy: [f64; 2], max_aniso: f64) -> [f64; 3] {
        let (w, h) = (self.levels[0].0 as f64, self.levels[0].1 as f64);
        let len = |d: [f64; 2]| ((d[0] * w).powi(2) + (d[1] * h).powi(2)).sqrt();
        let (px, py) = (len(dx), len(dy));
        let (pmax, pmin, major) = if px >= py { (px, py, dx) } else { (py, px, dy) };
        let n = if pmin > 0.0 {
            (pmax / pmin).ceil().clamp(1.0, max_aniso)
        } else {
            max_aniso
        };
        let top = (self.levels.len() - 1) as f64;
        let lambda = (pmax / n).max(1e-30).log2().clamp(0.0, top);
        let (l0, t) = (lambda.floor() as usize, lambda.fract());
        let l1 = (l0 + 1).min(self.levels.len() - 1);
        let mut sum = [0.0; 3];
        let k = n as usize;
        for i in 0..k {
            let o = (i as f64 + 0.5) / n - 0.5;
            let (u, v) = (uv[0] + major[0] * o, uv[1] + major[1] * o);
            let a = self.bilinear(l0, u, v);
            let b = self.bilinear(l1, u, v);
            for c in 0..3 {
                sum[c] += (a[c] * (1.0 - t) + b[c] * t) / n;
            }
        }
        sum
    }
}

/// The model sampler's mean error (largest channel, over pixels the surface covers whole in
/// the reference) on `scene`'s view, reading conversion `c`.
fn model_error(c: &Converted, scene: &Scene, reference: &reference::Rendered) -> f64 {
    let chains: Vec<FaceChain> = (0..c.set.faces.len())
        .map(|f| FaceChain::of(c, f))
        .collect();
    let w = scene.width as usize;
    let rows = visit_samples(
        scene,
        1,
        Vec::new,
        |acc: &mut Vec<(usize, [f64; 3])>, hit| {
            let rgb = chains[hit.face_index as usize].sample(hit.uv, hit.duv_dx, hit.duv_dy, 16.0);
            acc.push((hit.y as usize * w + hit.x as usize, rgb));
        },
    )
    .unwrap();
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, rgb) in rows.into_iter().flatten() {
        if reference.coverage.background(i) != 0 || reference.coverage.pixel(i).len() != 1 {
            continue;
        }
        let e = (0..3)
            .map(|ch| (rgb[ch] - reference.rgb[3 * i + ch] as f64).abs())
            .fold(0.0, f64::max);
        sum += e;
        n += 1;
    }
    assert!(n > 1000, "{n} pixels measured");
    sum / n as f64
}

#[test]
fn the_minor_axis_keeps_what_a_16x_anisotropic_sampler_reads_and_the_major_axis_does_not() {
    let dir = Scratch::new("views-grazing");
    // A strip of 4x24 faces of 64² (0.5 units each), seen about 8° above its plane: the
    // footprints run from 2:1 near to far beyond 16:1.
    let mut scene = views::plane(1, 6, 10.0);
    scene.name = "strip".into();
    scene.faces.clear();
    for j in 0..24 {
        for i in 0..4 {
            let (x0, y0) = (-1.0 + 0.5 * i as f64, 0.5 * j as f64);
            scene.faces.push(Face {
                id: scene.faces.len() as u32,
                res: [6, 6],
                corners: [
                    [x0, y0, 0.0],
                    [x0 + 0.5, y0, 0.0],
                    [x0 + 0.5, y0 + 0.5, 0.0],
                    [x0, y0 + 0.5, 0.0],
                ],
            });
        }
    }
    scene.camera = Camera {
        position: [0.0, -0.6, 0.35],
        target: [0.0, 3.0, 0.0],
        up: [0.0, 0.0, 1.0],
        fov_y_deg: 40.0,
        near: 0.05,
        far: 50.0,
    };
    let (obj, ptx) = views::write_asset(&scene, &dir.0);
    let vf = dir.0.join("grazing.json");
    views::write_views(
        &vf,
        &views::views_of(std::slice::from_ref(&scene.camera), SIDE),
    );
    let base = settings(&obj, &ptx, dir.0.join("unused"), &[Runtime::DiscardPlain]);
    let source = prepare(&base).unwrap();
    let minor = prepare(&with_views(base.clone(), &vf, 1.0, 16)).unwrap();
    let major = prepare(&with_views(base.clone(), &vf, 1.0, 1)).unwrap();
    let texels = |c: &Converted| -> usize { c.plan.faces.iter().map(|f| f.res.size()).sum() };
    eprintln!(
        "texels: source {}, minor axis {}, major axis {}",
        texels(&source),
        texels(&minor),
        texels(&major)
    );
    // Both rules do work, the major axis more.
    assert!(texels(&major) < texels(&minor) && texels(&minor) < texels(&source));

    let mut seen = scene.clone();
    seen.texture = reference::procedural::TextureDesc::Ptex { file: ptx.clone() };
    let reference = reference::asset::render_scene(
        &seen,
        &reference::RenderSettings {
            samples_per_axis: 8,
            seed: None,
        },
    )
    .unwrap();
    let (e_source, e_minor, e_major) = (
        model_error(&source, &scene, &reference),
        model_error(&minor, &scene, &reference),
        model_error(&major, &scene, &reference),
    );
    eprintln!(
        "16x sampler mean error: source {e_source:.6}, minor {e_minor:.6}, major {e_major:.6}"
    );
    assert!(e_minor <= e_source * 1.05, "minor: {e_minor} vs {e_source}");
    assert!(e_major > e_source * 1.05, "major: {e_major} vs {e_source}");
}
