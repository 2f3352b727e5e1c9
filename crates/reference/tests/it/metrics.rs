//! Metrics on synthetic image pairs with known answers, the distance transform against brute
//! force, and the file round trip (EXR, mask PNG, heatmap).

use reference::image_io::{self, FloatImage};
use reference::metrics::{
    compare, compare_files, edge_distance, Annotations, CompareOptions, CompareReport,
};
use reference::{render, RenderSettings, Scene};
use testkit::Scratch;

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn image(w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> FloatImage {
    let mut rgba = Vec::with_capacity(4 * w * h);
    for y in 0..h {
        for x in 0..w {
            let c = f(x, y);
            rgba.extend_from_slice(&[c[0], c[1], c[2], 1.0]);
        }
    }
    FloatImage {
        width: w,
        height: h,
        rgba,
        has_alpha: false,
        face: None,
        edge: None,
    }
}

/// Reference with smooth content; test = reference + err(x, y) on every channel.
fn pair(w: usize, h: usize, err: impl Fn(usize, usize) -> f64) -> (FloatImage, FloatImage) {
    let base = |x: usize, y: usize| [0.3 + 0.001 * x as f32, 0.5, 0.6 - 0.001 * y as f32];
    let r = image(w, h, base);
    let t = image(w, h, |x, y| {
        base(x, y).map(|v| (v as f64 + err(x, y)) as f32)
    });
    (t, r)
}

fn column_mask(w: usize, h: usize, cols: &[usize]) -> Vec<bool> {
    (0..w * h).map(|i| cols.contains(&(i % w))).collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn constant_offset_gives_that_offset_everywhere() {
    let (t, r) = pair(32, 32, |_, _| 0.05);
    let (m, _) = compare(&t, &r, Annotations::default());
    for v in [m.mean, m.rmse, m.max, m.p99, m.p999] {
        assert!(close(v, 0.05, 1e-6), "{m:?}");
    }
    assert_eq!(
        (m.pixels, m.nan_pixels, m.inf_pixels, m.negative_pixels),
        (1024, 0, 0, 0)
    );
}

#[test]
fn single_bad_pixel_sets_max_and_p999_only_at_one_in_a_thousand() {
    let bad = |x: usize, y: usize| if (x, y) == (7, 3) { 0.5 } else { 0.0 };
    // 1000 pixels: 1 in 1000 has error ≥ 0.5.
    let (t, r) = pair(40, 25, bad);
    let (m, _) = compare(&t, &r, Annotations::default());
    assert!(close(m.max, 0.5, 1e-6) && close(m.p999, 0.5, 1e-6), "{m:?}");
    assert_eq!(m.p99, 0.0);
    assert!(close(m.mean, 0.5 / 1000.0, 1e-8));
    assert!(close(m.rmse, (0.25f64 / 1000.0).sqrt(), 1e-7));
    // 4096 pixels: p99.9 needs 5 pixels, so one bad pixel does not move it.
    let (t, r) = pair(64, 64, bad);
    let (m, _) = compare(&t, &r, Annotations::default());
    assert!(close(m.max, 0.5, 1e-6));
    assert_eq!((m.p999, m.p99), (0.0, 0.0));
}

#[test]
fn nan_inf_and_negative_pixels_are_counted_and_kept_out_of_the_statistics() {
    let (mut t, r) = pair(16, 16, |_, _| 0.01);
    let set = |t: &mut FloatImage, i: usize, c: usize, v: f32| t.rgba[4 * i + c] = v;
    set(&mut t, 3, 0, f32::NAN);
    set(&mut t, 4, 1, f32::NAN);
    set(&mut t, 10, 2, f32::INFINITY);
    set(&mut t, 11, 0, f32::NEG_INFINITY);
    set(&mut t, 12, 1, f32::INFINITY);
    for i in [20, 21, 22, 23] {
        set(&mut t, i, 1, -0.25);
    }
    set(&mut t, 24, 0, -0.0); // −0 is not negative
    let (m, map) = compare(&t, &r, Annotations::default());
    assert_eq!((m.nan_pixels, m.inf_pixels, m.negative_pixels), (2, 3, 4));
    assert_eq!(m.pixels, 256 - 5);
    assert!(m.mean.is_finite() && m.max.is_finite());
    assert!(map.error[3].is_some_and(|e| e.is_nan()));
}

#[test]
fn error_band_along_an_edge_has_a_large_seam_excess_and_a_near_profile() {
    let (w, h) = (64, 48);
    let mut rng = Rng(7);
    let noise: Vec<f64> = (0..w * h).map(|_| 0.01 * rng.f()).collect();
    // 0.2 on the edge column and its two neighbours.
    let (t, r) = pair(w, h, |x, y| {
        if (31..=33).contains(&x) {
            0.2
        } else {
            noise[y * w + x]
        }
    });
    let mask = column_mask(w, h, &[32]);
    let (m, _) = compare(
        &t,
        &r,
        Annotations {
            edges: Some(&mask),
            faces: None,
        },
    );
    assert!(m.seam_excess.unwrap() > 10.0, "{m:?}");
    let p = &m.profile;
    assert_eq!((p[0].pixels, p[1].pixels), (h, 2 * h));
    assert!(
        close(p[0].mean_error.unwrap(), 0.2, 1e-6) && close(p[1].mean_error.unwrap(), 0.2, 1e-6)
    );
    for b in &p[2..] {
        assert!(b.mean_error.is_none_or(|e| e < 0.011), "{b:?}");
    }
}

#[test]
fn step_across_an_edge_has_a_large_step_ratio() {
    let (w, h) = (64, 48);
    let mut rng = Rng(9);
    let noise: Vec<f64> = (0..w * h).map(|_| 0.001 * rng.f()).collect();
    // Signed error steps from 0 to 0.1 across column 32, halfway inside it.
    let step = |x: usize| match x {
        0..=31 => 0.0,
        32 => 0.05,
        _ => 0.1,
    };
    let (t, r) = pair(w, h, |x, y| step(x) + noise[y * w + x]);
    let mask = column_mask(w, h, &[32]);
    let (m, _) = compare(
        &t,
        &r,
        Annotations {
            edges: Some(&mask),
            faces: None,
        },
    );
    assert!(m.step_ratio.unwrap() > 20.0, "{m:?}");
}

#[test]
fn uniform_noise_has_seam_excess_near_one() {
    let (w, h) = (128, 128);
    let mut rng = Rng(11);
    let noise: Vec<f64> = (0..w * h).map(|_| 0.1 * rng.f()).collect();
    let (t, r) = pair(w, h, |x, y| noise[y * w + x]);
    // Edges on a 16-px grid of lines.
    let mask: Vec<bool> = (0..w * h)
        .map(|i| (i % w) % 16 == 5 || (i / w) % 16 == 9)
        .collect();
    let (m, _) = compare(
        &t,
        &r,
        Annotations {
            edges: Some(&mask),
            faces: None,
        },
    );
    let ns = mask.iter().filter(|&&e| e).count() as f64;
    let no = (w * h) as f64 - ns;
    // U(0, a): sd/mean = 1/√3 per pixel; the ratio's relative sd from both means.
    let rel_sd = (1.0 / (3.0 * ns) + 1.0 / (3.0 * no)).sqrt();
    let se = m.seam_excess.unwrap();
    assert!(
        (se - 1.0).abs() < 4.0 * rel_sd,
        "seam excess {se}, 4 sd = {}",
        4.0 * rel_sd
    );
    let sr = m.step_ratio.unwrap();
    assert!((sr - 1.0).abs() < 0.1, "step ratio of white noise {sr}");
}

#[test]
fn smooth_error_ramp_has_step_ratio_one() {
    let (t, r) = pair(64, 64, |x, y| 0.002 * (x + y) as f64);
    let mask = column_mask(64, 64, &[20, 41]);
    let (m, _) = compare(
        &t,
        &r,
        Annotations {
            edges: Some(&mask),
            faces: None,
        },
    );
    assert!(close(m.step_ratio.unwrap(), 1.0, 1e-3), "{m:?}");
}

#[test]
fn face_normalised_seam_excess_divides_by_the_own_faces_interior_error() {
    let (w, h) = (64, 32);
    // Face 0 (left half) has error 0.01 everywhere, face 1 (right half) 0.1: no seam, but the
    // plain seam excess is not 1 because the edge pixels are unevenly split.
    let (t, r) = pair(w, h, |x, _| if x < 32 { 0.01 } else { 0.1 });
    let faces: Vec<u32> = (0..w * h).map(|i| (i % w >= 32) as u32).collect();
    let mask = column_mask(w, h, &[31, 32, 33]);
    let (m, _) = compare(
        &t,
        &r,
        Annotations {
            edges: Some(&mask),
            faces: Some(&faces),
        },
    );
    assert!(
        close(m.face_normalised_seam_excess.unwrap(), 1.0, 1e-5),
        "{m:?}"
    );
    assert!(m.seam_excess.unwrap() > 1.05);
    assert_eq!(m.face_normalised_skipped, 0);
}

#[test]
fn distance_transform_is_exact() {
    let (w, h) = (37, 23);
    let mut rng = Rng(3);
    let mask: Vec<bool> = (0..w * h).map(|_| rng.f() < 0.02).collect();
    let d = edge_distance(w, h, &mask);
    for y in 0..h {
        for x in 0..w {
            let mut best = f64::INFINITY;
            for (j, _) in mask.iter().enumerate().filter(|(_, &m)| m) {
                let (dx, dy) = (x as f64 - (j % w) as f64, y as f64 - (j / w) as f64);
                best = best.min((dx * dx + dy * dy).sqrt());
            }
            let want = if best == 0.0 { 0.0 } else { best - 0.5 };
            assert!(
                close(d[y * w + x], want, 1e-9),
                "({x},{y}): {} vs {want}",
                d[y * w + x]
            );
        }
    }
    assert!(edge_distance(4, 4, &[false; 16])
        .iter()
        .all(|d| d.is_infinite()));
}

fn small_render(threads: usize) -> reference::Rendered {
    let mut scene = Scene::preset("cube").unwrap();
    scene.width = 48;
    scene.height = 40;
    let sig = scene.texture.build();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        render(
            &scene,
            &*sig,
            &RenderSettings {
                samples_per_axis: 4,
                seed: Some(1),
            },
        )
        .unwrap()
    })
}

#[test]
fn exr_files_round_trip_and_are_identical_at_one_and_two_threads() {
    let dir = Scratch::new("metrics-exr");
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    let r1 = small_render(1);
    image_io::write_rendered_exr(&a, &r1).unwrap();
    image_io::write_rendered_exr(&b, &small_render(2)).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let back = image_io::read_exr(&a).unwrap();
    assert_eq!(back, FloatImage::from_rendered(&r1));

    // Self-comparison: zero error, the edge mask and faces come from the file.
    let heat = dir.join("heat.png");
    let m: CompareReport = compare_files(
        &a,
        &b,
        &CompareOptions {
            heatmap: Some(heat.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!((m.max, m.edge_source.as_str()), (0.0, "reference"));
    // Zero interior error: every edge pixel's ratio is undefined and skipped.
    assert!(m.edge_pixels > 0 && m.face_normalised_seam_excess.is_none());
    let (hw, hh, _) = image_io::read_mask_png(&heat).unwrap();
    // Image, colour bar, and a label column of 7 glyphs of 3+1 px (+1) at this height.
    assert_eq!((hw, hh), (48 + 16 + 29, 40));
    let json = serde_json::to_string(&m).unwrap();
    assert!(json.contains("\"seam_excess\""));
    assert!(m.to_string().contains("p99.9"));

    // An explicit mask PNG overrides the file's; a wrong-size one is an error naming it.
    let mask = dir.join("mask.png");
    image_io::write_mask_png(&mask, 48, 40, &vec![true; 48 * 40]).unwrap();
    let m = compare_files(
        &a,
        &b,
        &CompareOptions {
            edges: Some(mask.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!((m.edge_source.as_str(), m.edge_pixels), ("png", 48 * 40));
    image_io::write_mask_png(&mask, 8, 8, &[false; 64]).unwrap();
    let err = compare_files(
        &a,
        &b,
        &CompareOptions {
            edges: Some(mask.clone()),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("mask.png") && err.contains("8x8"), "{err}");

    // Garbage and missing files name the file.
    let junk = dir.join("junk.exr");
    std::fs::write(&junk, b"not an exr").unwrap();
    let err = compare_files(&junk, &b, &CompareOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("junk.exr"), "{err}");
    let err = compare_files(&dir.join("missing.exr"), &b, &CompareOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing.exr"), "{err}");
}

#[test]
fn render_scene_to_exr_writes_the_exr_and_the_mask() {
    use reference::{render_scene_to_exr, ReferenceOptions};
    let dir = Scratch::new("metrics-torus");
    let out = dir.join("torus.exr");
    let opts = ReferenceOptions {
        samples_per_axis: Some(2),
        seed: Some(3),
        size: Some((40, 30)),
        edges_png: Some(dir.join("e.png")),
    };
    let rep = render_scene_to_exr("torus", &out, &opts).unwrap();
    assert_eq!((rep.width, rep.height, rep.samples_per_axis), (40, 30, 2));
    let img = image_io::read_exr(&out).unwrap();
    let (w, h, mask) = image_io::read_mask_png(&dir.join("e.png")).unwrap();
    assert_eq!((w, h), (40, 30));
    assert_eq!(img.edge.unwrap(), mask);
    assert!(rep.to_string().contains("torus"));
    let err = render_scene_to_exr("nope", &out, &opts)
        .unwrap_err()
        .to_string();
    assert!(err.contains("nope"), "{err}");
}

#[test]
fn tick_labels_fit() {
    use reference::metrics::{tick_label, LABEL_CHARS};
    assert_eq!(tick_label(0.0), "0");
    assert_eq!(tick_label(0.059417), "0.0594");
    assert_eq!(tick_label(0.25), "0.25");
    assert_eq!(tick_label(12.5), "12.5");
    assert_eq!(tick_label(2.4e-5), "2e-5");
    assert!(tick_label(123456.0).len() <= LABEL_CHARS);
}
