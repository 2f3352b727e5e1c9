//! The GPU verifier end to end on the adapter there is (lavapipe in CI): procedural scenes
//! written as assets, converted, loaded back from their files and rendered in every runtime,
//! against the CPU reference. The bounds are those of the verifier issue (from a 2-D numerical
//! study of this design); the measured values print with `--nocapture`.
//!
//! Without an adapter the tests say so and pass, except under `CI=true`, where the software
//! Vulkan driver is installed by `.ci/run` and a missing adapter is a failure.
#![cfg(feature = "verify")]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use reference::procedural::TextureDesc;
use reference::{Face, Scene};
use std::process::Command;
use testkit::cli::succeeded;
use testkit::Scratch;
use verify::{self, Asset, Gpu, Options, Run, Runtime};

fn gpu() -> Option<&'static Gpu> {
    static GPU: OnceLock<Option<Gpu>> = OnceLock::new();
    GPU.get_or_init(|| match Gpu::new() {
        Ok(g) => Some(g),
        Err(e) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("CI=true and no GPU adapter: {e}");
            }
            eprintln!("skipped: no GPU adapter ({e})");
            None
        }
    })
    .as_ref()
}

/// The adapter's device opened at WebGPU's default limits (what a browser gives).
fn webgpu() -> Option<&'static Gpu> {
    gpu()?;
    static GPU: OnceLock<Option<Gpu>> = OnceLock::new();
    GPU.get_or_init(|| Gpu::with_limits(verify::DeviceLimits::WebGpu).ok())
        .as_ref()
}

/// The adapter, where it renders 4x MSAA (the seam bounds are at 4x); else says why not.
fn gpu_with_4x() -> Option<&'static Gpu> {
    let gpu = gpu()?;
    if let Some(why) = gpu.msaa_unsupported(4) {
        eprintln!("skipped: {why}");
        return None;
    }
    Some(gpu)
}

/// A preset at `size` px with the field of view scaled so texel density per pixel stays that
/// of the preset at 256 px (`keep_density`), or as it is.
fn preset(name: &str, size: u32, keep_density: bool) -> Scene {
    let mut s = Scene::preset(name).expect("preset");
    if keep_density {
        let t = (s.camera.fov_y_deg.to_radians() * 0.5).tan() * size as f64 / s.width as f64;
        s.camera.fov_y_deg = 2.0 * t.atan().to_degrees();
    }
    s.width = size;
    s.height = size;
    s
}

struct Converted {
    _dir: Scratch,
    out: PathBuf,
    ptx: PathBuf,
}

fn convert(scene: &Scene, tag: &str) -> Converted {
    let dir = Scratch::new(&format!("verify-{tag}"));
    let (out, ptx) = ptexpack_cli::suite::convert_scene(scene, &dir.0, &verify::report_order())
        .expect("scene converts");
    Converted {
        _dir: dir,
        out,
        ptx,
    }
}

fn runs_of(gpu: &Gpu, out: &Path, ptx: &Path, scene: &Scene, msaa: &[u32]) -> Vec<Run> {
    let asset = Asset::load(out).expect("output loads");
    verify::check_source(&asset, ptx).expect("source matches");
    let mut scene = scene.clone();
    scene.texture = TextureDesc::Ptex {
        file: ptx.to_path_buf(),
    };
    let opts = Options {
        runtimes: None,
        msaa: msaa.to_vec(),
        spp: 8,
        // Timing is checked through the command (verify_command_writes_...).
        frames: 0,
        time_size: Some((64, 64)),
        heatmap_per_image: false,
        images: std::env::var("VERIFY_TEST_IMAGES").ok().map(|d| {
            PathBuf::from(d)
                .join(out.file_name().unwrap_or_default())
                .join(out.parent().and_then(|p| p.file_name()).unwrap_or_default())
        }),
    };
    let runs = verify::verify_scene(gpu, &asset, &scene, &scene.name, &opts).expect("verifies");
    for r in &runs {
        if r.status == "ok" {
            eprintln!(
                "{:<10} {:<16} {}x mean {:.5} p99.9 {:.4} seam {:.3} fseam {:.3} nan {} inf {} black {} bytes {}",
                r.scene,
                r.runtime,
                r.msaa,
                r.mean.unwrap_or(f64::NAN),
                r.p999.unwrap_or(f64::NAN),
                r.seam_excess.unwrap_or(f64::NAN),
                r.face_seam_excess.unwrap_or(f64::NAN),
                r.nan,
                r.inf,
                r.black,
                r.gpu_bytes
            );
        }
    }
    runs
}

fn seam(runs: &[Run], rt: Runtime, msaa: u32) -> Option<f64> {
    runs.iter()
        .find(|r| r.runtime == rt.name() && r.msaa == msaa && r.status == "ok")
        .and_then(|r| r.seam_excess)
}

/// Every rendered run put exactly the manifest's bytes for its runtime on the GPU, and never
/// a NaN, an Inf or a black hole.
fn assert_stable(runs: &[Run]) {
    assert!(runs.iter().any(|r| r.status == "ok"), "nothing rendered");
    for r in runs {
        if r.status != "ok" {
            assert!(r.skip_reason.is_some(), "{r:?}");
            continue;
        }
        assert_eq!(
            r.gpu_bytes, r.manifest_bytes,
            "{} {} {}x: GPU bytes vs the manifest's",
            r.scene, r.runtime, r.msaa
        );
        assert_eq!(
            (r.nan, r.inf, r.black),
            (0, 0, 0),
            "{} {} {}x: NaN, Inf, black-hole pixels",
            r.scene,
            r.runtime,
            r.msaa
        );
    }
}

/// The preset's grid with every face at one resolution (frames still rotated).
fn uniform(name: &str, size: u32, res: u8) -> Scene {
    let mut s = preset(name, size, true);
    for f in &mut s.faces {
        f.res = [res, res];
    }
    s.name = format!("{name}-uniform");
    s
}

#[test]
fn constant_colour_renders_exactly_in_every_runtime_and_rate() {
    let Some(gpu) = gpu() else { return };
    let mut s = preset("plane", 64, false);
    s.texture = TextureDesc::Constant {
        color: [0.3, 0.62, 0.45],
    };
    let c = convert(&s, "constant");
    let runs = runs_of(gpu, &c.out, &c.ptx, &s, &verify::DEFAULT_MSAA);
    assert_stable(&runs);
    for rt in verify::report_order() {
        for m in verify::DEFAULT_MSAA {
            let r = runs
                .iter()
                .find(|r| r.runtime == rt.name() && r.msaa == m)
                .expect("a run per runtime and rate");
            match gpu.msaa_unsupported(m) {
                Some(_) => assert_eq!(r.status, "skipped", "{r:?}"),
                None => {
                    // Lookups per shaded sample, counted on the GPU: one for the single-lookup
                    // runtimes (coverage in A, no W < W_min fallback on a plane seen whole),
                    // one to five for traverse, up to nine with the diagonals, and for banded
                    // one plus a band lookup per edge band the sample is in (two, and the
                    // vertex value, in a corner square): a small share of the samples.
                    let f = r.fetches_per_sample.expect("counted");
                    match rt {
                        Runtime::Banded => assert!((1.0..=1.5).contains(&f), "{f}"),
                        Runtime::Traverse => assert!((1.0..=5.0).contains(&f), "{f}"),
                        Runtime::TraverseCorners => assert!((1.0..=9.0).contains(&f), "{f}"),
                        _ => assert!((f - 1.0).abs() < 1e-9, "{}: {f}", rt.name()),
                    }
                    let max = r.max.expect("measured");
                    assert!(r.pixels > 1000, "{r:?}");
                    assert!(max <= 1e-3, "{} {}x: max error {max}", rt.name(), m);
                }
            }
        }
    }
}

#[test]
fn seams_where_each_method_is_expected_to_show_them() {
    let Some(gpu) = gpu_with_4x() else { return };
    // plane and minify at the presets' own size and texel densities (1:1, minified);
    // magnify at 128 px with the view narrowed to keep its magnification.
    let mut found = Vec::new();
    for (name, scene) in [
        ("plane", preset("plane", 256, false)),
        ("magnify", preset("magnify", 128, true)),
        ("minify", preset("minify", 256, false)),
    ] {
        let c = convert(&scene, name);
        let runs = runs_of(gpu, &c.out, &c.ptx, &scene, &[4]);
        assert_stable(&runs);
        let at = |rt| seam(&runs, rt, 4).expect("seam excess measured");
        found.push((
            name,
            at(Runtime::Discard),
            at(Runtime::DiscardPlain),
            at(Runtime::Naive),
        ));
    }
    for (name, discard, plain, naive) in &found {
        eprintln!("{name}: discard {discard:.3}, discard-plain {plain:.3}, naive {naive:.3}");
        assert!(
            *naive >= 2.0,
            "{name}: naive seam excess {naive} (>= 2.0 expected)"
        );
    }
    let (_, plane, _, _) = found[0];
    let (_, magnified, magnified_plain, _) = found[1];
    assert!(plane <= 1.1, "discard at 1:1: {plane}");
    assert!(magnified <= 1.3, "discard magnified: {magnified}");
    assert!(
        magnified_plain >= 1.5,
        "discard-plain magnified: {magnified_plain}"
    );
}

#[test]
fn traverse_is_seamless_where_neighbours_share_a_resolution() {
    let Some(gpu) = gpu_with_4x() else { return };
    let s = uniform("plane", 128, 5);
    let c = convert(&s, "uniform");
    let runs = runs_of(gpu, &c.out, &c.ptx, &s, &[4]);
    assert_stable(&runs);
    let t = seam(&runs, Runtime::Traverse, 4).expect("measured");
    assert!(t <= 1.2, "traverse on equal resolutions: {t}");
}

/// Copies a converted directory (flat: every output is a plain file).
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("copy dir");
    for e in std::fs::read_dir(from).expect("read dir") {
        let e = e.expect("entry");
        std::fs::copy(e.path(), to.join(e.file_name())).expect("copy");
    }
}

/// `rt`'s seam excess at 4x on `s` as converted, and on a copy of the output whose `file` was
/// changed by `edit`.
fn tampered_seam(
    gpu: &Gpu,
    s: &Scene,
    tag: &str,
    rt: Runtime,
    file: &dyn Fn(&Asset) -> String,
    edit: &dyn Fn(&Asset, &mut Vec<u8>),
) -> (f64, f64) {
    let c = convert(s, tag);
    let good = seam(&runs_of(gpu, &c.out, &c.ptx, s, &[4]), rt, 4).expect("measured");
    let asset = Asset::load(&c.out).expect("loads");
    let bad_dir = c._dir.0.join("tampered");
    copy_dir(&c.out, &bad_dir);
    let path = bad_dir.join(file(&asset));
    let mut bytes = std::fs::read(&path).expect("read");
    edit(&asset, &mut bytes);
    std::fs::write(&path, &bytes).expect("write");
    let bad = seam(&runs_of(gpu, &bad_dir, &c.ptx, s, &[4]), rt, 4).expect("measured");
    eprintln!(
        "{tag}: {} seam excess {good:.3} as written, {bad:.3} tampered",
        rt.name()
    );
    (good, bad)
}

/// An interior face of the 8x8 preset grids.
const INTERIOR_FACE: usize = 27;

#[test]
fn the_verifier_catches_a_wrong_traverse_rotation() {
    let Some(gpu) = gpu_with_4x() else { return };
    // Edge 0's rotation byte (record of 56 bytes, edges at 8 + 12e, rot at +6), a half turn.
    let (good, bad) = tampered_seam(
        gpu,
        &uniform("plane", 128, 5),
        "tamper-rot",
        Runtime::Traverse,
        &|_| "traverse.bin".into(),
        &|_, t| {
            let at = INTERIOR_FACE * 56 + 8 + 6;
            t[at] = (t[at] + 2) % 4;
        },
    );
    assert!(good <= 1.2 && bad > 1.2, "{good} -> {bad}");
}

#[test]
fn the_verifier_catches_a_wrong_diagonal() {
    let Some(gpu) = gpu_with_4x() else { return };
    // Corner 0's rotation byte (record of 48 bytes, corners at 12c, rot at +6), a half turn.
    let (good, bad) = tampered_seam(
        gpu,
        &uniform("plane", 128, 5),
        "tamper-corner",
        Runtime::TraverseCorners,
        &|_| "corners.bin".into(),
        &|_, t| {
            let r = INTERIOR_FACE * 48;
            assert!(i32::from_le_bytes(t[r..r + 4].try_into().expect("4")) >= 0);
            t[r + 6] = (t[r + 6] + 2) % 4;
        },
    );
    assert!(good <= 1.2 && bad > good * 1.1, "{good} -> {bad}");
}

#[test]
fn the_verifier_catches_a_zeroed_boundary_row() {
    let Some(gpu) = gpu_with_4x() else { return };
    // The colour of the v = 0 boundary row of face (4, 4) of magnify (x, y in [0, 0.25],
    // frame unrotated, that edge in view) set to zero; coverage kept, since a zeroed coverage
    // would be divided out.
    const FACE: usize = 36;
    let corner_array = |a: &Asset| {
        let class = a.faces.as_ref().expect("faces table")[FACE].class;
        a.manifest
            .arrays
            .iter()
            .find(|x| x.kind == format::ArrayKind::Corner && x.class == Some(class))
            .expect("the face's corner array")
            .clone()
    };
    let (good, bad) = tampered_seam(
        gpu,
        &preset("magnify", 128, true),
        "tamper-row",
        Runtime::Discard,
        &|a| corner_array(a).files[0].file.clone(),
        &|a, k| {
            let array = corner_array(a);
            let slice = a.faces.as_ref().expect("faces")[FACE].slice as usize;
            let level0 = u64::from_le_bytes(k[80..88].try_into().expect("8 bytes")) as usize;
            let texel = array.format.bytes();
            let row = array.width as usize * texel;
            let at = level0 + slice * array.height as usize * row;
            for t in k[at..at + row].chunks_exact_mut(texel) {
                t[..3 * texel / 4].fill(0);
            }
        },
    );
    assert!(good <= 1.3 && bad > 1.3, "{good} -> {bad}");
}

fn of(runs: &[Run], rt: Runtime, msaa: u32) -> &Run {
    runs.iter()
        .find(|r| r.runtime == rt.name() && r.msaa == msaa && r.status == "ok")
        .unwrap_or_else(|| panic!("no {} run at {msaa}x", rt.name()))
}

/// The banded runtime on magnify (texels 12–50 px wide, 96 px, the issue's scene): its edges
/// at most 0.7 of traverse's error, its interiors within 1.1 of discard-plain's (the
/// cell-centred bilinear), its mean at most traverse's. And the bound can fail: with one
/// shared edge sample of face (4, 4)'s bottom edge (x in [0, 0.25] at y = 0, in view) set to
/// black in a copy of the band array, its edge error rises above the bound.
#[test]
fn banded_beats_traverse_at_magnified_edges_and_a_wrong_edge_sample_shows() {
    let Some(gpu) = gpu_with_4x() else { return };
    let s = preset("magnify", 96, true);
    let c = convert(&s, "banded-magnify");
    let runs = runs_of(gpu, &c.out, &c.ptx, &s, &[1, 4]);
    assert_stable(&runs);
    let edge = |r: &Run| r.edge_error.expect("edge error");
    for m in [1, 4] {
        let (b, t, p) = (
            of(&runs, Runtime::Banded, m),
            of(&runs, Runtime::Traverse, m),
            of(&runs, Runtime::DiscardPlain, m),
        );
        eprintln!(
            "magnify {m}x: edge banded {:.5} traverse {:.5}; interior banded {:.5} \
             discard-plain {:.5}; mean banded {:.5} traverse {:.5}",
            edge(b),
            edge(t),
            b.interior_error.unwrap(),
            p.interior_error.unwrap(),
            b.mean.unwrap(),
            t.mean.unwrap()
        );
        assert!(
            edge(b) <= 0.7 * edge(t),
            "{m}x: edge {} vs {}",
            edge(b),
            edge(t)
        );
        assert!(b.interior_error.unwrap() <= 1.1 * p.interior_error.unwrap());
        assert!(b.mean.unwrap() <= t.mean.unwrap());
    }
    let bound = 0.7 * edge(of(&runs, Runtime::Traverse, 4));
    const FACE: usize = 36;
    let asset = Asset::load(&c.out).expect("loads");
    let rec = asset.bands.as_ref().expect("bands")[FACE];
    let (first, log2n, mode) = format::manifest::band_edge::unpack(rec.edges[0]);
    assert!(mode < 6, "face {FACE} reads its bottom edge's band");
    // The chain sample a quarter along the edge from its start corner (x = 1/16, in view):
    // chain parameter ¼ (mode 0) or ¾ (mode 1, the chain run the other way).
    assert!(mode < 2, "a whole edge");
    let n = 1usize << log2n;
    let k = first as usize + if mode == 0 { n / 4 } else { 3 * n / 4 };
    let band = asset.band_array().expect("band array");
    let texel = band.format.bytes();
    let bad_dir = c._dir.0.join("tampered");
    copy_dir(&c.out, &bad_dir);
    let path = bad_dir.join(format!("{}.ktx2", band.entry.name));
    let mut bytes = std::fs::read(&path).expect("read");
    let level0 = u64::from_le_bytes(bytes[80..88].try_into().expect("8 bytes")) as usize;
    let at = level0 + k * texel;
    bytes[at..at + 3 * texel / 4].fill(0);
    std::fs::write(&path, &bytes).expect("write");
    let bad = runs_of(gpu, &bad_dir, &c.ptx, &s, &[4]);
    let tampered = edge(of(&bad, Runtime::Banded, 4));
    eprintln!("magnify 4x: banded edge error {tampered:.5} tampered (bound {bound:.5})");
    assert!(tampered > bound, "{tampered} <= {bound}");
}

#[test]
fn no_runtime_breaks_where_its_assumptions_fail() {
    let Some(gpu) = gpu() else { return };
    for name in ["grazing", "sphere", "torus", "stretched", "cube"] {
        let s = preset(name, 64, false);
        let c = convert(&s, name);
        assert_stable(&runs_of(gpu, &c.out, &c.ptx, &s, &verify::DEFAULT_MSAA));
    }
}

/// A .ptx with its mesh in the meta data that breaks every assumption at once: 1x1 faces beside
/// a 256x256 one, a 2^10 x 1 strip, an interior vertex of valence 3 and one of valence 8,
/// the subfaces of a pentagon, and regions of alpha 0 (RGBA8, so coverage goes to one-arrays).
fn hostile_asset(dir: &Path) -> PathBuf {
    use mesh::Mesh;
    use ptex::format::{DataType, MeshType, Res};
    use ptex::write::TextureSpec;
    let mut pos: Vec<[f32; 3]> = Vec::new();
    let mut polys: Vec<Vec<u32>> = Vec::new();
    // A 4x4 grid of unit quads with a pentagon on its right side.
    for y in 0..=4 {
        for x in 0..=4 {
            pos.push([x as f32, y as f32, 0.0]);
        }
    }
    let id = |x: u32, y: u32| y * 5 + x;
    for y in 0..4 {
        for x in 0..4 {
            polys.push(vec![id(x, y), id(x + 1, y), id(x + 1, y + 1), id(x, y + 1)]);
        }
    }
    let b = pos.len() as u32;
    pos.extend([[5.0, 0.0, 0.0], [5.5, 0.5, 0.0], [5.0, 1.0, 0.0]]);
    polys.push(vec![id(4, 0), b, b + 1, b + 2, id(4, 1)]);
    // Three rhombi around one interior-like vertex (valence 3), beside the grid.
    let c = pos.len() as u32;
    pos.push([2.0, 6.0, 0.0]);
    for k in 0..6 {
        let a = k as f32 * std::f32::consts::PI / 3.0;
        pos.push([2.0 + a.cos(), 6.0 + a.sin(), 0.0]);
    }
    for k in 0..3u32 {
        polys.push(vec![
            c,
            c + 1 + 2 * k,
            c + 2 + 2 * k,
            c + 1 + (2 * k + 2) % 6,
        ]);
    }
    // A fan of eight quads around one vertex (valence 8).
    let f = pos.len() as u32;
    pos.push([7.0, 5.0, 0.0]);
    for k in 0..16 {
        let a = k as f32 * std::f32::consts::PI / 8.0;
        let r = if k % 2 == 0 { 1.0 } else { 1.3 };
        pos.push([7.0 + r * a.cos(), 5.0 + r * a.sin(), 0.0]);
    }
    for i in 0..8u32 {
        polys.push(vec![
            f,
            f + 1 + 2 * i,
            f + 2 + 2 * i,
            f + 1 + (2 * i + 2) % 16,
        ]);
    }
    let mesh = Mesh::from_polygons(pos, &polys).expect("hostile mesh");
    let mut spec = TextureSpec::new(MeshType::Quad, DataType::U8, 4);
    spec.alpha_channel = Some(3);
    let res = |fi: usize| match fi {
        5 => Res::new(8, 8),             // 256 x 256 ...
        1 | 4 | 6 | 9 => Res::new(0, 0), // ... beside 1 x 1 faces
        10 => Res::new(10, 0),           // a 2^10 x 1 strip
        _ => Res::new(2 + (fi % 3) as i8, 2 + (fi % 2) as i8),
    };
    let path = dir.join("hostile.ptx");
    testkit::source::write_ptx(&path, &mesh, &spec, &res, &|t, data| {
        let fi = t.face;
        let (u, v) = (
            (t.i as f32 + 0.5) / t.w as f32,
            (t.j as f32 + 0.5) / t.h as f32,
        );
        // Alpha 0 on a band of some faces and on all of face 2.
        let a = if fi == 2 || (fi % 4 == 3 && u < 0.4) {
            0.0
        } else {
            1.0
        };
        for ch in 0..3 {
            let x = 0.55 + 0.3 * ((fi + ch) as f32 * 1.7 + 5.0 * u - 3.0 * v).sin();
            data.push((x * a * 255.0).round() as u8);
        }
        data.push((a * 255.0) as u8);
    });
    path
}

#[test]
fn the_hostile_asset_renders_without_nan_inf_or_black_holes() {
    let Some(gpu) = gpu() else { return };
    let dir = Scratch::new("verify-hostile");
    let ptx = hostile_asset(&dir.0);
    // The class layout on the adapter, and the page layout at WebGPU's default limits.
    let Some(webgpu) = webgpu() else {
        panic!("the adapter opens at WebGPU's default limits")
    };
    for (layout, gpu) in [
        (format::Layout::Classes, gpu),
        (format::Layout::Pages, webgpu),
    ] {
        let out = dir.0.join(format!("converted-{layout}"));
        let mut s = ptexpack::Settings::new(None, ptx.clone(), out.clone());
        s.runtimes = Runtime::per_face();
        s.layout = layout;
        ptexpack::convert(&s).expect("the hostile asset converts");
        let asset = Asset::load(&out).expect("loads");
        assert_eq!(asset.manifest.coverage, format::Coverage::OneArrays);
        for view in 0..4 {
            let mut scene = reference::asset::asset_scene(&ptx, None, view).expect("view");
            scene.width = 96;
            scene.height = 96;
            let runs = runs_of(gpu, &out, &ptx, &scene, &verify::DEFAULT_MSAA);
            assert!(
                runs.iter().all(|r| r.status == "ok"
                    || r.skip_reason
                        .as_deref()
                        .is_some_and(|w| w.contains("MSAA") || w.contains("sample"))),
                "{layout}: {:?}",
                runs.iter()
                    .filter(|r| r.status != "ok")
                    .map(|r| (&r.runtime, r.msaa, &r.skip_reason))
                    .collect::<Vec<_>>()
            );
            assert_stable(&runs);
        }
    }
}

/// A 7x7 grid whose face (i, j) has resolution 2^i x 2^j: 49 resolution classes.
fn many_classes() -> Scene {
    let mut s = preset("plane", 64, false);
    s.faces.clear();
    for j in 0..7u8 {
        for i in 0..7u8 {
            let (x0, y0) = (-1.0 + 2.0 * i as f64 / 7.0, -1.0 + 2.0 * j as f64 / 7.0);
            let d = 2.0 / 7.0;
            s.faces.push(Face {
                id: s.faces.len() as u32,
                res: [i, j],
                corners: [
                    [x0, y0, 0.0],
                    [x0 + d, y0, 0.0],
                    [x0 + d, y0 + d, 0.0],
                    [x0, y0 + d, 0.0],
                ],
            });
        }
    }
    s.name = "classes49".into();
    s
}

#[test]
fn traverse_names_the_class_count_and_the_binding_limit() {
    let Some(gpu) = gpu() else { return };
    let s = many_classes();
    let c = convert(&s, "classes");
    let asset = Asset::load(&c.out).expect("loads");
    assert_eq!(asset.manifest.classes.len(), 49);
    let limit = gpu.caps.max_sampled_textures;
    // Per-class runtimes draw class by class: any count works.
    for rt in [Runtime::Discard, Runtime::DiscardPlain, Runtime::Bordered] {
        assert!(matches!(
            verify::Prepared::prepare(gpu, &asset, rt),
            Ok(verify::Prepare::Ready(_))
        ));
    }
    // Above the limit traverse is skipped with its reason (the rest of a report goes on).
    match verify::Prepared::prepare(gpu, &asset, Runtime::Traverse) {
        Ok(verify::Prepare::Skipped(m)) if limit < 49 => {
            assert!(
                m.contains("49 resolution classes") && m.contains(&limit.to_string()),
                "{m}"
            );
        }
        Ok(verify::Prepare::Ready(_)) if limit >= 49 => {}
        Err(e) => panic!("limit {limit}: {e}"),
        Ok(verify::Prepare::Skipped(m)) => panic!("limit {limit}: skipped: {m}"),
        Ok(_) => panic!("limit {limit}: traverse should not have been prepared"),
    }
}

fn bin() -> Command {
    let mut c = crate::exe().command();
    // Mesa's device-select layer complains on stderr without a Wayland socket (.ci/run sets
    // this too); the one-line error rule is about ptexpack's own output.
    c.env("NODEVICE_SELECT", "1");
    c
}

#[test]
fn verify_command_writes_the_report_images_and_exit_codes() {
    let Some(gpu) = gpu() else { return };
    let dir = Scratch::new("verify-cli");
    let report = dir.0.join("report");
    let out = bin()
        .args(["verify", "--scene", "cube", "--size", "48x48", "--spp", "4"])
        .args(["--frames", "2", "--time-size", "64x64"])
        .args(["--msaa", "1,2,4", "--runtime", "discard,traverse", "-o"])
        .arg(&report)
        .output()
        .expect("runs");
    succeeded(&out);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("discard") && table.contains("report.json"),
        "{table}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("report.json")).expect("report.json"))
            .expect("JSON");
    assert!(json["tool"]
        .as_str()
        .is_some_and(|t| t.starts_with("ptexpack")));
    // Every key as docs/report.schema.json documents it, and nothing it does not.
    crate::docs_cli::check_report_schema(&json);
    for k in ["name", "backend", "device_type", "driver"] {
        assert!(json["adapter"][k].is_string(), "adapter.{k}");
    }
    let runs = json["runs"].as_array().expect("runs");
    // The rates the adapter lacks are listed once, not run.
    let lacking: Vec<u32> = [1, 2, 4]
        .into_iter()
        .filter(|&m| gpu.msaa_unsupported(m).is_some())
        .collect();
    let listed: Vec<u64> = json["skipped_rates"]
        .as_array()
        .expect("skipped_rates")
        .iter()
        .map(|s| s["msaa"].as_u64().expect("msaa"))
        .collect();
    assert_eq!(
        listed,
        lacking.iter().map(|&m| u64::from(m)).collect::<Vec<_>>()
    );
    assert_eq!(
        runs.len(),
        2 * (3 - lacking.len()),
        "two runtimes at the rates it has"
    );
    for r in runs {
        for k in [
            "scene",
            "runtime",
            "msaa",
            "status",
            "skip_reason",
            "width",
            "height",
            "mean",
            "rmse",
            "p99",
            "p999",
            "max",
            "psnr_db",
            "flip",
            "seam_excess",
            "face_seam_excess",
            "step_ratio",
            "nan",
            "inf",
            "black",
            "gpu_bytes",
        ] {
            assert!(r.get(k).is_some(), "run field {k} missing: {r}");
        }
        let rate = r["msaa"].as_u64().expect("msaa") as u32;
        let expect = if gpu.msaa_unsupported(rate).is_some() {
            "skipped"
        } else {
            "ok"
        };
        assert_eq!(r["status"], expect, "{r}");
        if expect == "ok" {
            let t = r["time_ms"].as_f64().expect("timed");
            let (lo, hi) = (r["time_ms_min"].as_f64(), r["time_ms_max"].as_f64());
            assert!(
                lo.is_some_and(|lo| lo <= t) && hi.is_some_and(|hi| hi >= t),
                "{r}"
            );
            assert!(t > 0.0 && t < 60_000.0, "{r}");
            let timer = r["timer"].as_str().expect("timer");
            assert!(timer == "gpu-timestamp" || timer == "cpu", "{r}");
            assert_eq!(r["frames"], 2);
            let png = report
                .join("images")
                .join(r["render_png"].as_str().expect("render png"));
            let img = image::open(&png).expect("a PNG render");
            assert_eq!((img.width(), img.height()), (48, 48));
            assert!(report
                .join("images")
                .join(r["heatmap_png"].as_str().expect("heatmap"))
                .is_file());
        } else {
            assert!(r["skip_reason"]
                .as_str()
                .is_some_and(|s| s.contains(&format!("{rate}x"))));
        }
    }
    // The fronts name timed runs of the scene, and no run on a front is dominated by another.
    let fronts = json["pareto"].as_array().expect("pareto");
    assert_eq!(
        fronts.len(),
        3,
        "p99.9, mean and edge-error fronts of the one scene"
    );
    for f in fronts {
        let key = match f["error"].as_str() {
            Some("p999") => "p999",
            Some("edge") => "edge_error",
            _ => "mean",
        };
        let point = |name: &str| {
            let r = runs
                .iter()
                .find(|r| format!("{}@{}x", r["runtime"].as_str().unwrap_or(""), r["msaa"]) == name)
                .expect("a front names a run");
            (
                r["time_ms"].as_f64().expect("t"),
                r[key].as_f64().expect("e"),
            )
        };
        let names = f["runs"].as_array().expect("runs");
        assert!(!names.is_empty());
        for n in names {
            let (t, e) = point(n.as_str().expect("name"));
            for r in runs.iter().filter(|r| r["status"] == "ok") {
                let (t2, e2) = (
                    r["time_ms"].as_f64().expect("t"),
                    r[key].as_f64().expect("e"),
                );
                assert!(
                    !(t2 <= t && e2 <= e && (t2 < t || e2 < e)),
                    "{n} is dominated by {r}"
                );
            }
        }
    }
    // The converted scene verified as a user asset: its .ptx is checked by sha256.
    let converted = report.join("assets/cube/converted");
    let ptx = report.join("assets/cube/cube.ptx");
    let out = bin()
        .args([
            "verify", "--views", "1", "--size", "32x32", "--spp", "2", "--msaa", "1",
        ])
        .arg("--asset")
        .arg(&converted)
        .arg("--ptex")
        .arg(&ptx)
        .arg("-o")
        .arg(dir.0.join("asset-report"))
        .output()
        .expect("runs");
    succeeded(&out);
    // By default the runtimes the asset was converted for, and no skipped rows.
    let asset_json: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.0.join("asset-report/report.json")).expect("report.json"),
    )
    .expect("JSON");
    let asset_runs = asset_json["runs"].as_array().expect("runs");
    assert!(!asset_runs.is_empty());
    for r in asset_runs {
        assert!(
            r["runtime"] == "discard" || r["runtime"] == "traverse",
            "{r}"
        );
        assert_eq!(r["status"], "ok", "{r}");
    }
    // A runtime the asset was not converted for: exit 2, naming it, nothing written.
    let out = bin()
        .args(["verify", "--runtime", "naive", "--asset"])
        .arg(&converted)
        .arg("--ptex")
        .arg(&ptx)
        .arg("-o")
        .arg(dir.0.join("naive-report"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("naive") && err.contains("not converted for"),
        "{err}"
    );
    assert!(!dir.0.join("naive-report").exists());
    // Another .ptx than the one converted: exit 2, naming it.
    let other = dir.0.join("other.ptx");
    let mut bytes = std::fs::read(&ptx).expect("ptx");
    bytes.push(0);
    std::fs::write(&other, bytes).expect("write");
    let out = bin()
        .args(["verify", "--asset"])
        .arg(&converted)
        .arg("--ptex")
        .arg(&other)
        .arg("-o")
        .arg(dir.0.join("x"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("other.ptx") && err.contains("sha256"), "{err}");
}

#[test]
fn verify_usage_errors_exit_2_before_any_work() {
    for args in [
        &["verify", "--msaa", "3", "-o", "/tmp/x"][..],
        &["verify", "--runtime", "fancy", "-o", "/tmp/x"],
        &["verify", "--spp", "0", "-o", "/tmp/x"],
        &[
            "verify", "--views", "7", "--asset", ".", "--ptex", "x.ptx", "-o", "/tmp/x",
        ],
        &[
            "verify",
            "--scene",
            "nosuchscene",
            "-o",
            "/tmp/ptexpack-verify-nosuch",
        ],
    ] {
        let out = bin().args(args).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: one line: {err}");
    }
    let _ = std::fs::remove_dir_all("/tmp/ptexpack-verify-nosuch");
    // -o a file, a non-empty directory that is no report, or a converted OUTDIR: exit 2.
    let dir = Scratch::new("verify-out");
    std::fs::write(dir.0.join("file"), "x").expect("write");
    std::fs::create_dir(dir.0.join("full")).expect("mkdir");
    std::fs::write(dir.0.join("full/notes.txt"), "x").expect("write");
    for (out, needle) in [("file", "is a file"), ("full", "not empty")] {
        let o = bin()
            .args(["verify", "--scene", "plane", "-o"])
            .arg(dir.0.join(out))
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{out}: {err}");
        assert!(err.contains(needle), "{out}: {err}");
    }
    assert_eq!(dir.entries(), ["file", "full"]);
    assert_eq!(
        std::fs::read_dir(dir.0.join("full")).expect("dir").count(),
        1
    );
}

#[test]
fn verify_prints_no_device_select_error_without_a_session() {
    if gpu().is_none() {
        return;
    }
    let dir = Scratch::new("verify-quiet");
    // As a fresh shell without a display session has it: no NODEVICE_SELECT, no
    // XDG_RUNTIME_DIR. Mesa's device-select layer then printed "error: XDG_RUNTIME_DIR ...".
    let out = crate::exe()
        .command()
        .env_remove("NODEVICE_SELECT")
        .env_remove("XDG_RUNTIME_DIR")
        .args([
            "verify", "--scene", "plane", "--size", "16x16", "--spp", "1",
        ])
        .args(["--msaa", "1", "--frames", "0", "--runtime", "discard", "-o"])
        .arg(dir.0.join("r"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("error"), "{err}");
}

/// Constant faces beside varying ones (the mixed benchmark asset's, 1 in 32 constant): seen
/// close, banded is as accurate there as elsewhere. A constant face planned at one texel would
/// blend across its whole width towards its edges' functions (at 128 px, mean error 5–12×
/// discard-plain's, interior 12–51×, 3.2 lookups per sample); kept at up to 16×16 with banded,
/// its mean error is 0.7–1.8× discard-plain's (lower at the edges, where discard-plain steps)
/// and its lookups 1.2 per sample.
#[test]
fn banded_keeps_constant_faces_sharp_beside_varying_ones() {
    let Some(_gpu) = gpu_with_4x() else { return };
    let dir = Scratch::new("verify-constant");
    let ptx = dir.0.join("mixed.ptx");
    ptexpack::input::synth::write_mixed_asset(&ptx, 256).expect("the mixed asset");
    let out = dir.0.join("out");
    let conv = bin()
        .args(["convert", "--ptex"])
        .arg(&ptx)
        .args(["--runtime", "banded,discard-plain", "-o"])
        .arg(&out)
        .output()
        .expect("runs");
    succeeded(&conv);
    // The asset's 16 × 16 grid of faces on [0, 1]²: a view 0.08 above the centre of each
    // constant face away from the grid's border, about 1.2 faces wide.
    use format::manifest::{face_flags, FaceRecord, Manifest};
    let records = Manifest::read(&out)
        .and_then(|m| m.read_table::<FaceRecord>(&out))
        .expect("the faces table");
    let constant: Vec<usize> = records
        .iter()
        .enumerate()
        .filter(|(f, r)| {
            r.flags & face_flags::CONSTANT != 0
                && (1..15).contains(&(f % 16))
                && (1..15).contains(&(f / 16))
        })
        .map(|(f, _)| f)
        .collect();
    assert!(
        !constant.is_empty(),
        "the asset has constant faces inside the grid"
    );
    let views: Vec<serde_json::Value> = constant
        .iter()
        .map(|&f| {
            let (x, y) = (
                ((f % 16) as f64 + 0.5) / 16.0,
                ((f / 16) as f64 + 0.5) / 16.0,
            );
            serde_json::json!({
                "camera": { "position": [x, y, 0.08], "target": [x, y, 0.0], "up": [0, 1, 0],
                            "fov_y_deg": 50, "near": 0.01, "far": 5 },
                "width": 64, "height": 64 })
        })
        .collect();
    let views_path = dir.0.join("views.json");
    std::fs::write(
        &views_path,
        serde_json::json!({ "views": views }).to_string(),
    )
    .expect("views");
    let report = dir.0.join("report");
    let v = bin()
        .args(["verify", "--asset"])
        .arg(&out)
        .arg("--ptex")
        .arg(&ptx)
        .arg("--views")
        .arg(&views_path)
        .args(["--msaa", "1,4", "--frames", "0", "--spp", "8", "-o"])
        .arg(&report)
        .output()
        .expect("runs");
    succeeded(&v);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("report.json")).expect("report.json"))
            .expect("JSON");
    let runs = json["runs"].as_array().expect("runs");
    let get = |scene: &str, rt: &str, m: u64, k: &str| {
        runs.iter()
            .find(|r| r["scene"] == scene && r["runtime"] == rt && r["msaa"] == m)
            .and_then(|r| r[k].as_f64())
            .unwrap_or_else(|| panic!("{scene} {rt} {m}x {k}"))
    };
    let scenes: std::collections::BTreeSet<String> = runs
        .iter()
        .filter_map(|r| r["scene"].as_str().map(str::to_string))
        .collect();
    assert_eq!(scenes.len(), constant.len(), "a run per view");
    for s in &scenes {
        for m in [1, 4] {
            let (b, p) = (
                get(s, "banded", m, "mean"),
                get(s, "discard-plain", m, "mean"),
            );
            let fetches = get(s, "banded", m, "fetches_per_sample");
            eprintln!(
                "{s} {m}x: mean banded {b:.5} discard-plain {p:.5}; banded lookups {fetches:.2}"
            );
            assert!(
                b <= 2.5 * p,
                "{s} {m}x: banded mean {b}, discard-plain's {p}"
            );
            assert!(fetches <= 1.5, "{s} {m}x: {fetches} lookups per sample");
        }
    }
}
