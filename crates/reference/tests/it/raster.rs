//! Reference renderer against independent expectations: exact pixel-centre values of a linear
//! signal, exact area fractions on edges, sampling-error bounds, presets, thread-count
//! determinism, and scene-file errors.

use reference::procedural::{Space, TextureDesc};
use reference::{render, Camera, Face, RenderSettings, Rendered, Scene, SurfacePoint};
use std::path::Path;

const D: f64 = 2.0; // camera distance to the z = 0 plane
const FOV: f64 = 60.0;

fn top_down(w: u32, h: u32, faces: Vec<Face>, texture: TextureDesc) -> Scene {
    Scene {
        name: "test".into(),
        width: w,
        height: h,
        camera: Camera {
            position: [0.0, 0.0, D],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: FOV,
            near: 0.1,
            far: 10.0,
        },
        faces,
        texture,
    }
}

/// World point on z = 0 seen at screen position (sx, sy) (pixels, row 0 at the top): the
/// fronto-parallel screen → plane map, written out independently of the renderer.
fn world_at(w: u32, h: u32, sx: f64, sy: f64) -> [f64; 2] {
    let hy = D * (FOV.to_radians() / 2.0).tan();
    let hx = hy * w as f64 / h as f64;
    [
        (2.0 * sx / w as f64 - 1.0) * hx,
        (1.0 - 2.0 * sy / h as f64) * hy,
    ]
}

fn quad(id: u32, x0: f64, x1: f64, y0: f64, y1: f64, rot: usize) -> Face {
    let q = [[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]];
    Face {
        id,
        res: [4, 4],
        corners: [0, 1, 2, 3].map(|k| q[(k + rot) % 4]),
    }
}

fn px(r: &Rendered, x: usize, y: usize) -> [f32; 4] {
    let i = y * r.width as usize + x;
    [r.rgb[3 * i], r.rgb[3 * i + 1], r.rgb[3 * i + 2], r.alpha[i]]
}

#[test]
fn plane_filling_the_image_gives_the_linear_signal_at_pixel_centres() {
    let (w, h) = (48, 32);
    let g = [[0.3, -0.2, 0.0], [0.05, 0.4, 0.0], [-0.25, -0.1, 0.0]];
    let base = [0.5, 0.4, 0.6];
    // A face far larger than the view: clipped against the guard band, still one plane.
    let faces = vec![quad(0, -30.0, 30.0, -20.0, 20.0, 0)];
    let tex = TextureDesc::Linear {
        base,
        gradient: g,
        space: Space::World,
    };
    let scene = top_down(w, h, faces, tex.clone());
    for n in [16, 4, 3] {
        let r = render(
            &scene,
            &*tex.build(),
            &RenderSettings {
                samples_per_axis: n,
                seed: None,
            },
        )
        .unwrap();
        let mut worst = 0.0f64;
        for y in 0..h as usize {
            for x in 0..w as usize {
                let p = world_at(w, h, x as f64 + 0.5, y as f64 + 0.5);
                let got = px(&r, x, y);
                assert_eq!(got[3], 1.0);
                for c in 0..3 {
                    let want = base[c] + g[c][0] * p[0] + g[c][1] * p[1];
                    worst = worst.max((got[c] as f64 - want).abs());
                }
            }
        }
        assert!(worst < 1e-5, "n = {n}: worst error {worst}");
    }
}

#[test]
fn face_uv_follows_the_rotated_ptex_frame() {
    let (w, h) = (32, 32);
    // Left face unrotated, right face with v0 at its top-right corner (two quarter turns).
    let faces = vec![
        quad(7, -2.0, 0.0, -2.0, 2.0, 0),
        quad(9, 0.0, 2.0, -2.0, 2.0, 2),
    ];
    let uv = |at: &SurfacePoint| [at.uv[0], at.uv[1], at.face as f64 / 10.0];
    let scene = top_down(w, h, faces, TextureDesc::Constant { color: [0.0; 3] });
    let r = render(&scene, &uv, &RenderSettings::default()).unwrap();
    for y in 0..h as usize {
        for x in 0..w as usize {
            let i = y * w as usize + x;
            if r.edge_mask[i] {
                continue;
            }
            let p = world_at(w, h, x as f64 + 0.5, y as f64 + 0.5);
            let (u, v, id) = if p[0] < 0.0 {
                ((p[0] + 2.0) / 2.0, (p[1] + 2.0) / 4.0, 7)
            } else {
                ((2.0 - p[0]) / 2.0, (2.0 - p[1]) / 4.0, 9)
            };
            let got = px(&r, x, y);
            assert!(
                (got[0] as f64 - u).abs() < 1e-5 && (got[1] as f64 - v).abs() < 1e-5,
                "pixel ({x},{y}): {got:?} vs ({u},{v})"
            );
            assert_eq!(r.coverage.dominant(i), id);
            assert_eq!(got[2], id as f32 / 10.0);
        }
    }
}

#[test]
fn half_covered_silhouette_pixel_has_the_exact_area_fraction() {
    let (w, h) = (32, 32);
    // Silhouette edge at screen x = 10.5 (the middle of pixel column 10), face to the right.
    let x_edge = world_at(w, h, 10.5, 0.0)[0];
    let faces = vec![quad(0, x_edge, 30.0, -30.0, 30.0, 1)];
    let tex = TextureDesc::Constant {
        color: [0.8, 0.4, 0.2],
    };
    let scene = top_down(w, h, faces, tex.clone());
    for seed in [None, Some(3)] {
        let n = 16;
        let r = render(
            &scene,
            &*tex.build(),
            &RenderSettings {
                samples_per_axis: n,
                seed,
            },
        )
        .unwrap();
        let tol = 1.0 / (n * n) as f32;
        for y in 0..h as usize {
            let p = px(&r, 10, y);
            assert!(
                (p[3] - 0.5).abs() <= tol,
                "seed {seed:?} row {y}: alpha {}",
                p[3]
            );
            assert!((p[0] - 0.4).abs() <= tol, "premultiplied red {}", p[0]);
            assert_eq!(px(&r, 9, y)[3], 0.0);
            assert_eq!(px(&r, 11, y)[3], 1.0);
            let i = y * w as usize;
            assert!(r.edge_mask[i + 10] && !r.edge_mask[i + 9] && !r.edge_mask[i + 11]);
        }
    }
}

/// Fraction of pixel (x, y) right of the line through screen points a and b, by a fine
/// midpoint rule (independent of the renderer's sample layout).
fn fraction_right_of(a: [f64; 2], b: [f64; 2], x: usize, y: usize) -> f64 {
    let m = 400;
    let mut inside = 0;
    for j in 0..m {
        for i in 0..m {
            let (sx, sy) = (
                x as f64 + (i as f64 + 0.5) / m as f64,
                y as f64 + (j as f64 + 0.5) / m as f64,
            );
            let t = (sy - a[1]) / (b[1] - a[1]);
            if sx > a[0] + t * (b[0] - a[0]) {
                inside += 1;
            }
        }
    }
    inside as f64 / (m * m) as f64
}

#[test]
fn slanted_silhouette_matches_area_fractions_within_the_stratification_bound() {
    let (w, h) = (32, 32);
    // A silhouette from screen (8.2, 0) to (19.7, 32).
    let (a, b) = ([8.2, 0.0], [19.7, 32.0]);
    let (wa, wb) = (world_at(w, h, a[0], a[1]), world_at(w, h, b[0], b[1]));
    let face = Face {
        id: 0,
        res: [4, 4],
        corners: [
            [wa[0], wa[1], 0.0],
            [wa[0] + 40.0, wa[1], 0.0],
            [wb[0] + 40.0, wb[1], 0.0],
            [wb[0], wb[1], 0.0],
        ],
    };
    let tex = TextureDesc::Constant { color: [1.0; 3] };
    // Extend the face along the edge so it covers the whole image height.
    let dir = [wb[0] - wa[0], wb[1] - wa[1]];
    let mut f = face;
    f.corners[0] = [wa[0] - dir[0], wa[1] - dir[1], 0.0];
    f.corners[1] = [wa[0] - dir[0] + 40.0, wa[1] - dir[1], 0.0];
    f.corners[2] = [wb[0] + dir[0] + 40.0, wb[1] + dir[1], 0.0];
    f.corners[3] = [wb[0] + dir[0], wb[1] + dir[1], 0.0];
    let scene = top_down(w, h, vec![f], tex.clone());
    let n = 16usize;
    let r = render(
        &scene,
        &*tex.build(),
        &RenderSettings {
            samples_per_axis: n as u32,
            seed: Some(11),
        },
    )
    .unwrap();
    // A line crosses at most 2n − 1 of the n×n strata; only those can be miscounted, by at
    // most one sample each.
    let bound = (2 * n - 1) as f64 / (n * n) as f64;
    let (mut sum, mut count, mut var_bound) = (0.0, 0, 0.0);
    for y in 0..h as usize {
        for x in 0..w as usize {
            let want = fraction_right_of(a, b, x, y);
            let got = px(&r, x, y)[3] as f64;
            // 1/400² quadrature error in `want` on top.
            assert!(
                (got - want).abs() <= bound + 1e-4,
                "({x},{y}): {got} vs {want}"
            );
            if want > 0.0 && want < 1.0 {
                sum += got - want;
                count += 1;
                // Each crossed stratum is a Bernoulli draw: variance ≤ 1/4 sample².
                var_bound += (2 * n - 1) as f64 * 0.25 / ((n * n) as f64).powi(2);
            }
        }
    }
    assert!(count >= 32);
    let mean = sum / count as f64;
    let sd = var_bound.sqrt() / count as f64;
    assert!(
        mean.abs() <= 4.0 * sd + 1e-4,
        "mean signed error {mean}, 4 sd = {}",
        4.0 * sd
    );
}

#[test]
fn doubling_samples_changes_a_fine_checker_by_less_than_the_sampling_error() {
    let (w, h) = (48, 48);
    let tex = TextureDesc::Checker {
        frequency: 37.0,
        colors: [[0.1, 0.2, 0.3], [0.9, 0.7, 0.5]],
        space: Space::World,
    };
    let mut scene = Scene::preset("minify").unwrap();
    scene.width = w;
    scene.height = h;
    scene.texture = tex.clone();
    let sig = tex.build();
    let r8 = render(
        &scene,
        &*sig,
        &RenderSettings {
            samples_per_axis: 8,
            seed: Some(1),
        },
    )
    .unwrap();
    let r16 = render(
        &scene,
        &*sig,
        &RenderSettings {
            samples_per_axis: 16,
            seed: Some(2),
        },
    )
    .unwrap();
    let (mut d2, mut est, mut noisy) = (0.0f64, 0.0f64, 0);
    for i in 0..r8.rgb.len() {
        let d = r16.rgb[i] as f64 - r8.rgb[i] as f64;
        let s2 = r8.sample_variance[i] as f64 / 64.0 + r16.sample_variance[i] as f64 / 256.0;
        d2 += d * d;
        est += s2;
        if s2 > 1e-6 {
            noisy += 1;
        }
        // Per value: far outside 6 estimated standard deviations would be a bug, not noise.
        assert!(
            d.abs() <= 6.0 * s2.sqrt() + 1e-5,
            "value {i}: diff {d}, sd {}",
            s2.sqrt()
        );
    }
    assert!(
        noisy > 1000,
        "the checker must be fine enough to be noisy ({noisy} values)"
    );
    assert!(
        d2 <= est,
        "squared change {d2} exceeds the estimated sampling variance {est}"
    );
}

#[test]
fn every_preset_validates_renders_and_round_trips_through_json() {
    for name in reference::scene::PRESETS {
        let mut scene = Scene::preset(name).unwrap();
        scene.width = 32;
        scene.height = 24;
        let json = scene.to_json();
        let back = Scene::from_json_str(&json, Path::new("x.json")).unwrap();
        assert!(back == scene, "{name}: JSON round trip changed the scene");
        let r = render(
            &scene,
            &*scene.texture.build(),
            &RenderSettings {
                samples_per_axis: 2,
                seed: Some(5),
            },
        )
        .unwrap();
        let covered = r.alpha.iter().filter(|&&a| a > 0.0).count();
        assert!(covered > 100, "{name}: only {covered} px covered");
        assert!(
            r.edge_mask.iter().any(|&m| m),
            "{name}: no face edge visible"
        );
        assert!(r.rgb.iter().all(|v| v.is_finite() && *v >= 0.0), "{name}");
    }
}

#[test]
fn same_image_at_one_and_two_threads() {
    let mut scene = Scene::preset("sphere").unwrap();
    scene.width = 64;
    scene.height = 48;
    let sig = scene.texture.build();
    let settings = RenderSettings {
        samples_per_axis: 8,
        seed: Some(9),
    };
    let run = |k: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(k)
            .build()
            .unwrap();
        pool.install(|| render(&scene, &*sig, &settings).unwrap())
    };
    let (a, b) = (run(1), run(2));
    let bits = |r: &Rendered| r.rgba().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.coverage, b.coverage);
    assert_eq!(a.edge_mask, b.edge_mask);
    assert_eq!(
        a.sample_variance
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>(),
        b.sample_variance
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    );
}

#[test]
fn bad_scene_files_name_the_file_and_the_field() {
    let good = Scene::preset("cube").unwrap().to_json();
    let origin = Path::new("scenes/bad.json");
    let cases: Vec<(String, &str)> = vec![
        (
            good.replacen("\"fov_y_deg\": 40.0", "\"fov_y_deg\": \"wide\"", 1),
            "camera.fov_y_deg",
        ),
        (
            good.replacen("\"fov_y_deg\": 40.0", "\"fov_y_deg\": 200.0", 1),
            "camera.fov_y_deg",
        ),
        (good.replacen("\"width\": 256", "\"width\": 0", 1), "width"),
        (
            good.replacen("\"width\": 256", "\"widht\": 256", 1),
            "widht",
        ),
        (good.replacen("\"id\": 1,", "\"id\": 0,", 1), "faces[1]"),
        (
            good.replacen("\"res\": [\n        4", "\"res\": [\n        400", 1),
            "faces[0].res",
        ),
        (
            good.replacen("\"type\": \"noise\"", "\"type\": \"plaid\"", 1),
            "texture",
        ),
        ("{ \"width\": 3".to_string(), "EOF"),
    ];
    for (text, field) in cases {
        assert_ne!(text, good, "case {field} did not change the scene");
        let err = Scene::from_json_str(&text, origin).unwrap_err().to_string();
        assert!(err.starts_with("scenes/bad.json: "), "{err}");
        assert!(err.contains(field), "{field} not in: {err}");
    }
    let err = Scene::load("no-such-scene").unwrap_err().to_string();
    assert!(
        err.contains("plane") && err.contains("no-such-scene"),
        "{err}"
    );
    let err = Scene::load("/nonexistent/dir/x.json")
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nonexistent/dir/x.json"), "{err}");
}
