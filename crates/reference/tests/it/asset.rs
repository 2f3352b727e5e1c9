//! Asset scenes and scenes written as assets, each against an independent expectation:
//! interior pixels against the asset signal averaged over the same sample rays (cast here from
//! the camera's own fields, not through the rasteriser's matrices); a procedural scene's
//! asset render against its procedural render; the written files through the reader, the
//! topology stage and the meta-key mesh; thread-count determinism; errors that name files.

use std::path::{Path, PathBuf};

use mesh::asset::mesh_from_meta;
use mesh::check::compare_topology;
use mesh::{self, Topology};
use ptex::read::PtexReader;
use ptex::signal::AssetSignal;
use reference::asset::{
    asset_faces, asset_scene, open_asset_texture, render_scene, scene_mesh, write_scene_asset,
    Bounds, ASSET_VIEWS,
};
use reference::procedural::{BakeSettings, Space, TextureDesc, Wave};
use reference::{Camera, Face, RenderSettings, Rendered, Scene};
use testkit::{fixtures, Scratch};

fn generated(name: &str) -> PathBuf {
    fixtures::ptex_dir().join("generated").join(name)
}
fn example_ptx() -> PathBuf {
    fixtures::example("cube.ptx")
}

const SPP_AXIS: u32 = 8;
fn settings() -> RenderSettings {
    RenderSettings {
        samples_per_axis: SPP_AXIS,
        seed: None,
    }
}

fn sized(mut s: Scene, side: u32) -> Scene {
    s.width = side;
    s.height = side;
    s
}

type V3 = [f64; 3];
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: V3) -> V3 {
    let l = dot(a, a).sqrt();
    a.map(|x| x / l)
}

/// The ray through screen point (x, y) (pixels, row 0 at the top), from the camera's fields.
fn ray(cam: &Camera, w: u32, h: u32, x: f64, y: f64) -> (V3, V3) {
    let f = norm(sub(cam.target, cam.position));
    let r = norm(cross(f, cam.up));
    let u = cross(r, f);
    let t = (cam.fov_y_deg.to_radians() * 0.5).tan();
    let (nx, ny) = (2.0 * x / w as f64 - 1.0, 1.0 - 2.0 * y / h as f64);
    let aspect = w as f64 / h as f64;
    let d = [0, 1, 2].map(|k| f[k] + r[k] * nx * t * aspect + u[k] * ny * t);
    (cam.position, d)
}

/// Barycentrics (b1, b2) of the ray's hit on triangle (a, b, c), Möller–Trumbore.
fn hit(o: V3, d: V3, a: V3, b: V3, c: V3) -> (f64, f64) {
    let (e1, e2) = (sub(b, a), sub(c, a));
    let p = cross(d, e2);
    let det = dot(e1, p);
    let s = sub(o, a);
    let b1 = dot(s, p) / det;
    let q = cross(s, e1);
    let b2 = dot(d, q) / det;
    (b1, b2)
}

/// Face uv where the ray meets the quad's triangles (v0, v1, v2) → uv (b1 + b2, b2) and
/// (v0, v2, v3) → uv (b1, b1 + b2): the one the point lies inside (least violation).
fn face_uv(face: &Face, o: V3, d: V3) -> [f64; 2] {
    let [v0, v1, v2, v3] = face.corners;
    let outside = |b1: f64, b2: f64| (-b1).max(-b2).max(b1 + b2 - 1.0);
    let (a1, a2) = hit(o, d, v0, v1, v2);
    let (c1, c2) = hit(o, d, v0, v2, v3);
    let uv = if outside(a1, a2) <= outside(c1, c2) {
        [a1 + a2, a2]
    } else {
        [c1, c1 + c2]
    };
    uv.map(|x| x.clamp(0.0, 1.0))
}

/// Sample positions of the regular grid (the raster convention: 1/256-pixel steps, stratum
/// centres rounded).
fn samples(px: usize, py: usize, n: u32) -> Vec<(f64, f64)> {
    let cell = 256.0 / n as f64;
    let mut out = Vec::new();
    for b in 0..n {
        for a in 0..n {
            let sx = ((a as f64 + 0.5) * cell).round();
            let sy = ((b as f64 + 0.5) * cell).round();
            out.push((px as f64 + sx / 256.0, py as f64 + sy / 256.0));
        }
    }
    out
}

/// Pixels whose every sample hit one face: (pixel index, face index in the scene).
fn interior_pixels(img: &Rendered, scene: &Scene) -> Vec<(usize, usize)> {
    let spp = img.coverage.samples_per_pixel;
    (0..img.alpha.len())
        .filter_map(|i| match img.coverage.pixel(i) {
            [c] if c.count == spp => scene
                .faces
                .iter()
                .position(|f| f.id == c.face)
                .map(|fi| (i, fi)),
            _ => None,
        })
        .collect()
}

/// Checks up to `max` interior pixels, spread over the image, against the asset signal
/// (read straight from `AssetSignal`, channels mapped here) averaged over the pixel's sample
/// rays; returns how many faces the checked pixels covered.
fn check_interior_pixels(scene: &Scene, img: &Rendered, ptx: &Path, max: usize) -> usize {
    let r = PtexReader::open(ptx).unwrap();
    assert_eq!(r.info().alpha_channel, None, "test textures have no alpha");
    let sig = AssetSignal::new(&r);
    let nch = r.info().nchannels;
    let pix = interior_pixels(img, scene);
    assert!(pix.len() >= max, "only {} interior pixels", pix.len());
    let step = pix.len() / max;
    let mut faces = std::collections::BTreeSet::new();
    let mut worst = 0f64;
    for &(i, fi) in pix.iter().step_by(step).take(max) {
        let (px, py) = (i % img.width as usize, i / img.width as usize);
        let face = &scene.faces[fi];
        let mut acc = [0f64; 3];
        let ss = samples(px, py, SPP_AXIS);
        for &(x, y) in &ss {
            let (o, d) = ray(&scene.camera, img.width, img.height, x, y);
            let [u, v] = face_uv(face, o, d);
            let mut c = vec![0f32; nch];
            sig.eval(face.id as usize, u as f32, v as f32, &mut c)
                .unwrap();
            let rgb = match nch {
                1 => [c[0]; 3],
                2 => [c[0], c[1], 0.0],
                _ => [c[0], c[1], c[2]],
            };
            for (a, x) in acc.iter_mut().zip(rgb) {
                *a += x as f64;
            }
        }
        for (k, a) in acc.iter().enumerate() {
            let want = a / ss.len() as f64;
            let got = img.rgb[3 * i + k] as f64;
            worst = worst.max((got - want).abs());
            assert!(
                (got - want).abs() < 2e-5,
                "pixel ({px}, {py}) face {} channel {k}: rendered {got}, signal average {want}",
                face.id
            );
        }
        assert_eq!(img.alpha[i], 1.0);
        faces.insert(face.id);
    }
    eprintln!(
        "{}: {} interior pixels checked on {} faces, worst |diff| {worst:.2e}",
        ptx.display(),
        max,
        faces.len()
    );
    faces.len()
}

fn covered(img: &Rendered) -> usize {
    img.alpha.iter().filter(|&&a| a > 0.0).count()
}

#[test]
fn fixture_cube_with_obj_from_scene_json_matches_the_signal_at_interior_pixels() {
    if fixtures::shared_fixtures("renders the reference cube with its .obj").is_none() {
        return;
    }
    // A scene file next to its asset, paths relative to it.
    let dir = Scratch::new("reference-asset-json");
    for f in ["cube_rgb8.ptx", "cube.obj"] {
        std::fs::copy(generated(f), dir.join(f)).unwrap();
    }
    let json = dir.join("cube_asset.json");
    std::fs::write(
        &json,
        r#"{ "width": 96, "height": 96, "view": 0,
             "mesh": { "file": "cube.obj" },
             "texture": { "type": "ptex", "file": "cube_rgb8.ptx" } }"#,
    )
    .unwrap();
    let scene = Scene::load(json.to_str().unwrap()).unwrap();
    assert_eq!(scene.name, "cube_asset");
    assert_eq!((scene.width, scene.height, scene.faces.len()), (96, 96, 6));
    let ptx = dir.join("cube_rgb8.ptx");
    assert_eq!(scene.texture, TextureDesc::Ptex { file: ptx.clone() });
    // The faces carry the file's resolutions.
    let r = PtexReader::open(&ptx).unwrap();
    for (f, info) in scene.faces.iter().zip(r.face_infos()) {
        assert_eq!(
            f.res,
            [info.res.ulog2 as u8, info.res.vlog2 as u8],
            "face {}",
            f.id
        );
    }
    let img = render_scene(&scene, &settings()).unwrap();
    // A cube framed by its bounding sphere covers a good part of the image.
    assert!(covered(&img) > 96 * 96 / 5, "covered {}", covered(&img));
    assert!(img.rgb.iter().all(|x| x.is_finite() && *x >= 0.0));
    // Three faces are visible from a 30° orbit view.
    assert!(check_interior_pixels(&scene, &img, &ptx, 24) >= 3);

    // The scene's JSON (faces inline, texture file absolute) reads back to the same scene.
    let again = dir.join("again.json");
    std::fs::write(&again, scene.to_json()).unwrap();
    let mut back = Scene::load(again.to_str().unwrap()).unwrap();
    back.name = scene.name.clone();
    assert_eq!(back, scene);
}

#[test]
fn example_cube_from_meta_keys_every_view() {
    let ptx = example_ptx();
    let mut seen = std::collections::BTreeSet::new();
    for view in 0..ASSET_VIEWS.len() {
        let scene = sized(asset_scene(&ptx, None, view).unwrap(), 64);
        let img = render_scene(&scene, &settings()).unwrap();
        assert!(covered(&img) > 64 * 64 / 5, "view {view}");
        for i in 0..img.alpha.len() {
            seen.insert(img.coverage.dominant(i));
        }
        if view == 0 || view == 3 {
            check_interior_pixels(&scene, &img, &ptx, 12);
        }
    }
    // Together the views (all from above the equator, +y up) see every face but the bottom
    // one, -y (polygon 2 of the example), and the background.
    let ids: Vec<u32> = seen.iter().copied().collect();
    assert_eq!(ids, [0, 1, 3, 4, 5, u32::MAX]);
    // The asset: preset syntax is the same scene.
    let spec = format!("asset:{}:2", ptx.display());
    assert_eq!(
        Scene::load(&spec).unwrap(),
        asset_scene(&ptx, None, 2).unwrap()
    );
}

#[test]
fn orbit_camera_frames_the_bounding_sphere() {
    let b = Bounds::from_box([-1.0, -2.0, 0.0], [3.0, 2.0, 2.0]);
    assert_eq!(b.radius, 3.0);
    for (az, el) in ASSET_VIEWS {
        let cam = Camera::orbit(&b, az, el, 40.0);
        let off = sub(cam.position, b.centre());
        let dist = dot(off, off).sqrt();
        // The sphere is tangent to the vertical frustum: sin(fov/2) = r / d.
        assert!((b.radius / dist - 20f64.to_radians().sin()).abs() < 1e-12);
        assert!(
            (off[1] / dist - el.to_radians().sin()).abs() < 1e-12,
            "y is up"
        );
        assert!(cam.near < dist - b.radius && cam.far > dist + b.radius);
        assert!(dot(cam.up, off).abs() < 1e-9 * dist, "up ⟂ view");
    }
    // Faces: the sphere about the box centre through the farthest corner.
    let face = Face {
        id: 0,
        res: [0, 0],
        corners: [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 2.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
    };
    let fb = Bounds::of_faces(&[face]).unwrap();
    assert_eq!((fb.centre(), fb.radius), ([1.0, 1.0, 0.0], 2f64.sqrt()));
    // A flat asset in z = 0 is seen with z up (from above its plane, not edge-on).
    let flat = Bounds::from_box([0.0, 0.0, 0.0], [1.0, 1.0, 0.0]);
    assert_eq!(flat.up_axis(), 2);
    let cam = Camera::asset_view(&flat, 2).unwrap();
    let off = sub(cam.position, flat.centre());
    assert!((off[2] / dot(off, off).sqrt() - 0.5).abs() < 1e-12);
}

/// A sines texture of wavelengths 0.4–0.7 units, i.e. 6–45 texels on the plane preset's faces
/// (0.25 units, 16–64 texels): smooth at texel scale.
fn smooth_sines() -> TextureDesc {
    let w = |k: [f64; 3], phase: f64, amplitude: [f64; 3]| Wave {
        k,
        phase,
        amplitude,
    };
    TextureDesc::Sines {
        base: [0.5, 0.5, 0.5],
        waves: vec![
            w([2.0, 0.7, 0.0], 0.3, [0.3, 0.05, 0.1]),
            w([-0.9, 1.8, 0.0], 1.1, [0.05, 0.3, 0.1]),
            w([1.3, -1.4, 0.0], 2.0, [0.1, 0.05, 0.25]),
        ],
        space: Space::World,
    }
}

/// Mean and max over pixels covered fully in both images of the largest channel error.
fn errors(a: &Rendered, b: &Rendered) -> (f64, f64, usize) {
    let (mut sum, mut max, mut n) = (0.0, 0f64, 0);
    for i in 0..a.alpha.len() {
        if a.alpha[i] < 1.0 || b.alpha[i] < 1.0 {
            continue;
        }
        let e = (0..3)
            .map(|k| (a.rgb[3 * i + k] as f64 - b.rgb[3 * i + k] as f64).abs())
            .fold(0.0, f64::max);
        sum += e;
        max = max.max(e);
        n += 1;
    }
    (sum / n.max(1) as f64, max, n)
}

#[test]
fn procedural_plane_written_as_asset_renders_like_the_procedural_scene() {
    let dir = Scratch::new("reference-asset-plane");
    let mut proc_scene = sized(Scene::preset("plane").unwrap(), 96);
    proc_scene.texture = smooth_sines();
    let written = write_scene_asset(&proc_scene, &dir, &BakeSettings::default()).unwrap();
    assert_eq!(written.obj, dir.join("plane.obj"));
    assert_eq!(written.ptx, dir.join("plane.ptx"));

    // The asset scene of the written files, seen by the procedural scene's camera.
    let mut asset = asset_scene(&written.ptx, Some(&written.obj), 0).unwrap();
    asset.camera = proc_scene.camera.clone();
    asset.width = proc_scene.width;
    asset.height = proc_scene.height;
    assert_eq!(asset.faces.len(), proc_scene.faces.len());
    for (a, p) in asset.faces.iter().zip(&proc_scene.faces) {
        assert_eq!((a.id, a.res), (p.id, p.res));
        for k in 0..4 {
            for c in 0..3 {
                assert!((a.corners[k][c] - p.corners[k][c]).abs() < 1e-6);
            }
        }
    }
    let want = render_scene(&proc_scene, &settings()).unwrap();
    let got = render_scene(&asset, &settings()).unwrap();
    assert_eq!(got.coverage, want.coverage, "same geometry, same samples");
    let (mean, max, n) = errors(&got, &want);
    eprintln!("plane, smooth sines: mean {mean:.2e}, max {max:.2e} over {n} px");
    assert!(n > 96 * 96 / 2);
    // Measured 6.4e-4 mean, 2.4e-3 max (96 px, 8×8 spp): the box-average bake plus the
    // bilinear reconstruction of a signal with ≥ 6 texels per wavelength. Bounds ~2× that.
    assert!(mean < 1.5e-3 && max < 6e-3, "mean {mean}, max {max}");

    // The preset's own noise (|k| up to 12 cycles/unit: 1.3–5 texels per wavelength) is far
    // from smooth at texel scale; the asset then loses detail the bake averaged away.
    let noisy = sized(Scene::preset("plane").unwrap(), 96);
    let noise_dir = Scratch::new("reference-asset-plane-noise");
    let w2 = write_scene_asset(&noisy, &noise_dir, &BakeSettings::default()).unwrap();
    let mut asset = asset_scene(&w2.ptx, None, 0).unwrap();
    asset.camera = noisy.camera.clone();
    asset.width = 96;
    asset.height = 96;
    let (mean, max, _) = errors(
        &render_scene(&asset, &settings()).unwrap(),
        &render_scene(&noisy, &settings()).unwrap(),
    );
    eprintln!("plane, preset noise: mean {mean:.2e}, max {max:.2e}");
    // Measured 4.6e-3 mean, 2.3e-2 max.
    assert!(mean < 0.01, "mean {mean}");
}

/// The written files through the reader, the topology stage (`ptexpack check`) and the
/// meta-key mesh; every preset, at small resolutions to keep the bake fast.
#[test]
fn every_preset_writes_a_consistent_asset() {
    let dir = Scratch::new("reference-asset-presets");
    let quick = BakeSettings {
        quadrature: reference::procedural::Quadrature::GaussLegendre(1),
        ..Default::default()
    };
    for name in reference::scene::PRESETS {
        let mut scene = Scene::preset(name).unwrap();
        for f in &mut scene.faces {
            f.res = [f.res[0].min(2), f.res[1].min(3)];
        }
        let w = write_scene_asset(&scene, &dir, &quick).unwrap();
        let r = PtexReader::open(&w.ptx).unwrap();
        assert_eq!(r.nfaces(), scene.faces.len(), "{name}");
        assert_eq!(r.info().nchannels, 3);
        for (f, info) in scene.faces.iter().zip(r.face_infos()) {
            assert_eq!(
                [info.res.ulog2 as u8, info.res.vlog2 as u8],
                f.res,
                "{name}"
            );
        }
        r.read_all_faces().unwrap();
        // Adjacency: the .obj's derived topology equals the file's (what `ptexpack check`
        // compares), and every face has a neighbour (welding worked).
        let obj = mesh::load(&w.obj).unwrap();
        let topo = Topology::quad(&obj).unwrap();
        assert_eq!(compare_topology(&topo, &r), Vec::<String>::new(), "{name}");
        let interior = r
            .face_infos()
            .iter()
            .filter(|i| i.adjfaces.iter().all(|&a| a >= 0))
            .count();
        let closed = matches!(name, "cube" | "sphere" | "torus");
        if closed {
            assert_eq!(interior, scene.faces.len(), "{name}: a closed surface");
        } else {
            assert!(interior > 0, "{name}");
        }
        // The meta keys rebuild the written mesh, which is the .obj's.
        let meta = mesh_from_meta(&r).unwrap();
        assert_eq!(meta.positions(), w.mesh.positions(), "{name}");
        assert_eq!(meta.face_vertex_indices(), w.mesh.face_vertex_indices());
        assert_eq!(obj.positions(), w.mesh.positions());
        assert_eq!(obj.face_vertex_indices(), w.mesh.face_vertex_indices());
        // Welded: a closed quad surface of genus g has V = F + 2 − 2g... here checked simply
        // by vertex count against the face count (unwelded it would be 4F).
        assert!(w.mesh.vertex_count() < 2 * scene.faces.len() + 64, "{name}");
        // The asset's faces (from the file's own meta keys) are the scene's faces.
        let faces = asset_faces(&w.ptx, None).unwrap();
        for (a, b) in faces.iter().zip(&scene.faces) {
            assert_eq!((a.id, a.res), (b.id, b.res));
        }
    }
    assert_eq!(
        scene_mesh(&Scene::preset("torus").unwrap())
            .unwrap()
            .vertex_count(),
        32 * 12,
        "the torus seam at 2π welds"
    );
}

#[test]
fn asset_render_is_identical_at_one_and_two_threads() {
    if fixtures::shared_fixtures("renders the reference cube with its .obj").is_none() {
        return;
    }
    let scene = sized(
        asset_scene(&generated("cube_rgb8.ptx"), Some(&generated("cube.obj")), 1).unwrap(),
        64,
    );
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render_scene(&scene, &settings()).unwrap())
    };
    let (a, b) = (run(1), run(2));
    let bits = |r: &Rendered| r.rgb.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
}

#[test]
fn alpha_texture_renders_premultiplied_rgb() {
    if fixtures::shared_fixtures("renders the reference f16 cube with alpha").is_none() {
        return;
    }
    let ptx = generated("cube_rgba_f16.ptx");
    let scene = sized(asset_scene(&ptx, None, 0).unwrap(), 48);
    let img = render_scene(&scene, &settings()).unwrap();
    // RGB is the premultiplied colour: the premultiplied signal's first three channels.
    let r = open_asset_texture(&ptx).unwrap();
    let sig = AssetSignal::new(&r);
    let pix = interior_pixels(&img, &scene);
    let (i, fi) = pix[pix.len() / 2];
    let (px, py) = (i % 48, i / 48);
    let face = &scene.faces[fi];
    let mut acc = [0f64; 3];
    let ss = samples(px, py, SPP_AXIS);
    for &(x, y) in &ss {
        let (o, d) = ray(&scene.camera, 48, 48, x, y);
        let [u, v] = face_uv(face, o, d);
        let mut c = [0f32; 4];
        sig.eval(face.id as usize, u as f32, v as f32, &mut c)
            .unwrap();
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x as f64 / ss.len() as f64;
        }
    }
    for (k, a) in acc.iter().enumerate() {
        assert!((img.rgb[3 * i + k] as f64 - a).abs() < 2e-5);
    }
}

fn err_text<T: std::fmt::Debug>(r: reference::Result<T>) -> String {
    r.expect_err("must fail").to_string()
}

#[test]
fn mismatched_or_missing_inputs_are_errors_naming_the_files() {
    // The cases on reference files first, so that the rest runs without them.
    if fixtures::shared_fixtures("the mismatched pair and the triangle texture").is_some() {
        let (cube, grid) = (
            generated("cube.obj"),
            generated("grid5_const_tiled_rgb8.ptx"),
        );
        let e = err_text(asset_faces(&grid, Some(&cube)));
        assert!(
            e.contains(&grid.display().to_string()) && e.contains(&cube.display().to_string()),
            "{e}"
        );
        assert!(e.contains("face count"), "{e}");
        // A missing mesh beside a real texture.
        let e = err_text(asset_faces(
            &generated("cube_rgb8.ptx"),
            Some(Path::new("no/such.obj")),
        ));
        assert!(e.contains("no/such.obj"), "{e}");
        // A triangle-mesh texture has no quad faces to draw.
        let tri = fixtures::ptex_dir().join("malformed/triangle.ptx");
        let e = err_text(asset_scene(&tri, None, 0));
        assert!(e.contains("triangle.ptx") && e.contains("quad"), "{e}");
    }
    // Missing texture.
    let e = err_text(asset_scene(Path::new("no/such.ptx"), None, 0));
    assert!(e.contains("no/such.ptx"), "{e}");
    // Bad view, in the asset: syntax and in JSON.
    let e = err_text(Scene::load(&format!("asset:{}:4", example_ptx().display())));
    assert!(e.contains("view 4"), "{e}");
    let dir = Scratch::new("reference-asset-bad-json");
    let json = dir.join("bad.json");
    let ptx = example_ptx();
    std::fs::write(
        &json,
        format!(
            r#"{{ "texture": {{ "type": "ptex", "file": {:?} }}, "view": 1, "camera": {{
                "position": [0,0,4], "target": [0,0,0], "up": [0,1,0],
                "fov_y_deg": 30, "near": 0.1, "far": 100 }} }}"#,
            ptx.display().to_string()
        ),
    )
    .unwrap();
    let e = err_text(Scene::load(json.to_str().unwrap()));
    assert!(
        e.contains("bad.json") && e.contains("camera and view"),
        "{e}"
    );
    std::fs::write(
        &json,
        r#"{ "texture": { "type": "ptex", "file": "x.ptx" }, "colour": 1 }"#,
    )
    .unwrap();
    let e = err_text(Scene::load(json.to_str().unwrap()));
    assert!(e.contains("bad.json") && e.contains("colour"), "{e}");
    // Writing an asset scene as an asset is refused.
    let scene = asset_scene(&ptx, None, 0).unwrap();
    let e = err_text(write_scene_asset(&scene, &dir, &BakeSettings::default()));
    assert!(e.contains("procedural"), "{e}");
}

/// Face data that opens but does not decode: the render returns the reader's error (naming
/// the file) instead of an image, and does not panic.
#[test]
fn corrupt_face_data_is_a_render_error() {
    let src = std::fs::read(example_ptx()).unwrap();
    let dir = Scratch::new("reference-asset-corrupt");
    let bad = dir.join("corrupt.ptx");
    // Find a 16-byte run whose corruption leaves the headers readable but a face broken.
    let mut found = false;
    for at in (src.len() / 4..src.len() - 16).step_by(97) {
        let mut b = src.clone();
        for x in &mut b[at..at + 16] {
            *x ^= 0xA5;
        }
        std::fs::write(&bad, &b).unwrap();
        let Ok(r) = PtexReader::open(&bad) else {
            continue;
        };
        if r.read_all_faces().is_ok() {
            continue;
        }
        drop(r);
        // The mesh from the intact file: the corrupt one may have lost its meta keys. Only
        // the faces a view samples are read, so some view must fail, and every failure must
        // name the file.
        let mut failures = 0;
        for view in 0..ASSET_VIEWS.len() {
            let mut scene = sized(asset_scene(&example_ptx(), None, view).unwrap(), 32);
            scene.texture = TextureDesc::Ptex { file: bad.clone() };
            if let Err(e) = render_scene(&scene, &settings()) {
                assert!(e.to_string().contains("corrupt.ptx"), "{e}");
                failures += 1;
            }
        }
        assert!(failures > 0, "corrupt at byte {at}: every view rendered");
        found = true;
        break;
    }
    assert!(found, "no corruption of the example broke only face data");
}
