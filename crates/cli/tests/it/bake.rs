//! `ptexpack bake` (input/bake.rs): a texture of a known smooth function, written here as an
//! 8-bit sRGB PNG, baked onto a UV-mapped plane (OBJ + MTL) and a UV-mapped sphere (GLB, quad
//! recovery on the way) gives texels within a stated tolerance of the function's analytic area
//! average over each texel's footprint; a checker shows no jump across the baked faces' shared
//! edges beyond its tolerance; the result converts without a mesh argument; bad input fails with
//! one line naming the file and face, exit 1, nothing written.
//!
//! Tolerances. Smooth source: the PNG holds sRGB codes of the linear function at the pixel
//! centres, so each pixel is off by at most half a code; the function stays in [0.05, 0.6],
//! where half a code is at most 0.0034 in linear. Bilinear reconstruction and the 4×4 samples
//! add under 1e-4 for the frequencies used. Tolerance 0.004. Checker: a bilinear lookup turns
//! each step into a 1-pixel ramp; a texel edge on a step misses a quarter of the ramp's
//! contrast over half a pixel, 1/8 pixel of contrast c in all, twice at a corner, over a texel
//! W pixels wide: 2c/(8W), plus the quantisation above.

use std::f64::consts::PI;
use std::path::Path;

use mesh::{self, quads, Topology};
use ptex::format::MetaValue;
use ptex::read::PtexReader;
use testkit::model;
use testkit::Scratch;

fn ptexpack(args: &[&str]) -> std::process::Output {
    crate::exe().run(args)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Writes a W×H 8-bit sRGB RGB PNG whose pixel (x, y) (row 0 at the top) holds the sRGB code
/// of `f(s, t)` at the pixel centre, s = (x + ½)/W, t = (y + ½)/H.
fn write_png(path: &Path, w: u32, h: u32, f: impl Fn(f64, f64) -> [f64; 3]) {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let c = f((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
        image::Rgb(c.map(|l| format::srgb::encode_reference(l as f32)))
    });
    img.save(path).unwrap();
}

/// The smooth test function in linear light, periodic in s and t (image coordinates, t down).
fn smooth(s: f64, t: f64) -> [f64; 3] {
    let a = (2.0 * PI * s).sin();
    let b = (2.0 * PI * t).cos();
    [
        0.3 + 0.25 * a * b,
        0.3 + 0.25 * (2.0 * PI * (s + t)).cos(),
        0.2 + 0.1 * (4.0 * PI * s).sin(),
    ]
}

/// The area average of `f` over the footprint of texel (iu, iv) of a face whose corners
/// (0,0), (1,0), (1,1), (0,1) map to the image-space points `c` (s, t in [0, 1] units), by a
/// fine Jacobian-weighted quadrature of `f` itself (independent of the source image).
fn expected(
    c: [[f64; 2]; 4],
    iu: usize,
    iv: usize,
    nu: usize,
    nv: usize,
    f: &dyn Fn(f64, f64) -> [f64; 3],
) -> [f64; 3] {
    let n = 24;
    let (mut sum, mut wsum) = ([0.0; 3], 0.0);
    for b in 0..n {
        let v = (iv as f64 + (b as f64 + 0.5) / n as f64) / nv as f64;
        for a in 0..n {
            let u = (iu as f64 + (a as f64 + 0.5) / n as f64) / nu as f64;
            let mut p = [0.0; 2];
            let (mut du, mut dv) = ([0.0; 2], [0.0; 2]);
            for d in 0..2 {
                p[d] = (1.0 - u) * (1.0 - v) * c[0][d]
                    + u * (1.0 - v) * c[1][d]
                    + u * v * c[2][d]
                    + (1.0 - u) * v * c[3][d];
                du[d] = (1.0 - v) * (c[1][d] - c[0][d]) + v * (c[2][d] - c[3][d]);
                dv[d] = (1.0 - u) * (c[3][d] - c[0][d]) + u * (c[2][d] - c[1][d]);
            }
            let j = (du[0] * dv[1] - du[1] * dv[0]).abs();
            let x = f(p[0].rem_euclid(1.0), p[1].rem_euclid(1.0));
            for k in 0..3 {
                sum[k] += j * x[k];
            }
            wsum += j;
        }
    }
    sum.map(|x| x / wsum)
}

/// Per Ptex face of `model` (loaded as bake loads it): the image-space corners of its uv frame.
fn face_corners(model: &Path) -> Vec<[[f64; 2]; 4]> {
    let t = mesh::load_textured(model).unwrap();
    let m = if mesh::is_gltf(model) {
        quads::recover(&t.mesh, &Default::default()).mesh
    } else {
        t.mesh
    };
    let topo = Topology::quad(&m).unwrap();
    topo.faces
        .iter()
        .map(|f| {
            let uv: Vec<[f64; 2]> = m
                .polygon_uvs(f.polygon as usize)
                .iter()
                .map(|x| {
                    let x = x.unwrap();
                    [
                        x[0] as f64,
                        if t.v_up {
                            1.0 - x[1] as f64
                        } else {
                            x[1] as f64
                        },
                    ]
                })
                .collect();
            let n = uv.len();
            match f.subface {
                None => [uv[0], uv[1], uv[2], uv[3]],
                Some(i) => {
                    let i = i as usize;
                    let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                    let c = uv.iter().fold([0.0; 2], |s, x| {
                        [s[0] + x[0] / n as f64, s[1] + x[1] / n as f64]
                    });
                    [
                        uv[i],
                        mid(uv[i], uv[(i + 1) % n]),
                        c,
                        mid(uv[(i + n - 1) % n], uv[i]),
                    ]
                }
            }
        })
        .collect()
}

/// Largest |baked − expected| over every texel (float32 output, linear), and the texel counts.
fn max_error(ptx: &Path, model: &Path, f: &dyn Fn(f64, f64) -> [f64; 3]) -> (f64, usize) {
    let r = PtexReader::open(ptx).unwrap();
    let corners = face_corners(model);
    assert_eq!(corners.len(), r.nfaces());
    let mut worst: f64 = 0.0;
    let mut texels = 0;
    for (fi, c) in corners.iter().enumerate() {
        let res = r.face_infos()[fi].res;
        let data = r.face_data_at(fi, res).unwrap().into_vec(12);
        for iv in 0..res.v() {
            for iu in 0..res.u() {
                let e = expected(*c, iu, iv, res.u(), res.v(), f);
                let k = (iv * res.u() + iu) * 12;
                for ch in 0..3 {
                    let b =
                        f32::from_le_bytes(data[k + 4 * ch..k + 4 * ch + 4].try_into().unwrap());
                    worst = worst.max((b as f64 - e[ch]).abs());
                }
                texels += 1;
            }
        }
    }
    (worst, texels)
}

fn write_plane_obj(dir: &Path, n: usize, png: &str) -> std::path::PathBuf {
    std::fs::write(
        dir.join("plane.mtl"),
        format!("newmtl paint\nKd 1 1 1\nmap_Kd {png}\n"),
    )
    .unwrap();
    let obj = dir.join("plane.obj");
    std::fs::write(&obj, model::grid(n).obj(Some("plane.mtl"))).unwrap();
    obj
}

#[test]
fn plane_bake_matches_the_analytic_area_average() {
    let d = Scratch::new("bake-plane");
    write_png(&d.path().join("smooth.png"), 128, 128, smooth);
    let obj = write_plane_obj(d.path(), 4, "smooth.png");
    // --res 8: each texel covers 4×4 source pixels (an area average, not a point sample).
    for (flags, want_res) in [(vec!["--res", "8"], 8), (vec![], 32)] {
        let out = d.path().join("plane.ptx");
        let mut args = vec!["bake", s(&obj), "-o", s(&out), "--data-type", "float32"];
        args.extend(flags.iter());
        let o = ptexpack(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r = PtexReader::open(&out).unwrap();
        assert_eq!(r.nfaces(), 16);
        // Density 1: a face spans 32 source pixels, so 32 texels.
        assert!(r
            .face_infos()
            .iter()
            .all(|f| f.res.u() == want_res && f.res.v() == want_res));
        let (err, n) = max_error(&out, &obj, &smooth);
        eprintln!("plane {flags:?}: {n} texels, max error {err:.5}");
        assert!(err <= 0.004, "max error {err}");
    }
}

#[test]
fn sphere_gltf_bake_matches_the_analytic_area_average() {
    let d = Scratch::new("bake-sphere");
    write_png(&d.path().join("smooth.png"), 128, 64, smooth);
    let sphere = model::uv_sphere(12, 6);
    let (pos, uv, tris) = sphere.triangulated(false);
    let glb = d.path().join("sphere.glb");
    model::write_glb(&glb, &pos, Some(&uv), &tris, Some(("smooth.png", 10497)));
    let out = d.path().join("sphere.ptx");
    let o = ptexpack(&[
        "bake",
        s(&glb),
        "-o",
        s(&out),
        "--res",
        "8",
        "--data-type",
        "float32",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 48 quads recovered (the seam keeps none apart: its vertices are split in uv, not within a
    // quad), 24 pole triangles as 3 subfaces each.
    assert!(stdout.contains("120 faces (48 quads recovered"), "{stdout}");
    let (err, n) = max_error(&out, &glb, &smooth);
    eprintln!("sphere: {n} texels, max error {err:.5}");
    assert!(err <= 0.004, "max error {err}");
    // The meta keys rebuild the mesh: check the GLB against the file, and convert with no mesh.
    let o = ptexpack(&["check", s(&glb), "--ptex", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let r = PtexReader::open(&out).unwrap();
    assert!(
        matches!(r.meta_value("PtexFaceVertCounts"), Some(MetaValue::Int32(c)) if c.len() == 72)
    );
}

#[test]
fn checker_is_continuous_across_face_edges() {
    let d = Scratch::new("bake-checker");
    // 8×8 checker of 0.2 / 0.7 on 128 px: steps every 16 px; 4×4 faces of 32 px, --res 4 gives
    // texels 8 px wide whose edges fall on steps.
    let (lo, hi) = (0.2, 0.7);
    let checker = |s: f64, t: f64| {
        let c = if ((s * 8.0).floor() as i64 + (t * 8.0).floor() as i64) % 2 == 0 {
            lo
        } else {
            hi
        };
        [c, c, c]
    };
    write_png(&d.path().join("checker.png"), 128, 128, checker);
    let obj = write_plane_obj(d.path(), 4, "checker.png");
    let out = d.path().join("checker.ptx");
    let o = ptexpack(&[
        "bake",
        s(&obj),
        "-o",
        s(&out),
        "--res",
        "4",
        "--data-type",
        "float32",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tol = 2.0 * (hi - lo) / (8.0 * 8.0) + 0.004;
    let (err, _) = max_error(&out, &obj, &checker);
    assert!(err <= tol, "max error {err} > {tol}");
    // Across each shared edge: the jump between the two faces' edge texels is the analytic
    // jump (so no seam of its own) within twice the tolerance.
    let r = PtexReader::open(&out).unwrap();
    let corners = face_corners(&obj);
    let texel = |f: usize, iu: usize, iv: usize| {
        let d = r
            .face_data_at(f, r.face_infos()[f].res)
            .unwrap()
            .into_vec(12);
        let k = (iv * 4 + iu) * 12;
        f32::from_le_bytes(d[k..k + 4].try_into().unwrap()) as f64
    };
    let mut worst: f64 = 0.0;
    let mut edges = 0;
    for f in 0..16 {
        // The grid's +u neighbour (face f + 1 in the row), across edge 1.
        if f % 4 == 3 {
            continue;
        }
        assert_eq!(r.face_infos()[f].adjfaces[1], f as i32 + 1);
        for iv in 0..4 {
            let got = texel(f, 3, iv) - texel(f + 1, 0, iv);
            let want = expected(corners[f], 3, iv, 4, 4, &checker)[0]
                - expected(corners[f + 1], 0, iv, 4, 4, &checker)[0];
            worst = worst.max((got - want).abs());
            edges += 1;
        }
    }
    eprintln!("checker: {edges} edge texel pairs, max excess jump {worst:.5}, tolerance {tol:.5}");
    assert!(worst <= 2.0 * tol);
}

#[test]
fn bake_output_is_deterministic_and_converts_without_a_mesh() {
    let d = Scratch::new("bake-determinism");
    write_png(&d.path().join("smooth.png"), 64, 64, smooth);
    let obj = write_plane_obj(d.path(), 2, "smooth.png");
    let (a, b) = (d.path().join("a.ptx"), d.path().join("b.ptx"));
    let o = ptexpack(&["bake", s(&obj), "-o", s(&a)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = crate::exe()
        .command()
        .args(["bake", s(&obj), "-o", s(&b)])
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // uint8 output is sRGB-encoded: a texel decodes to the analytic average within a code.
    let r = PtexReader::open(&a).unwrap();
    let corners = face_corners(&obj);
    let res = r.face_infos()[0].res;
    let data = r.face_data_at(0, res).unwrap().into_vec(3);
    let e = expected(corners[0], 5, 7, res.u(), res.v(), &smooth);
    let k = (7 * res.u() + 5) * 3;
    assert!((format::srgb::decode(data[k]) as f64 - e[0]).abs() <= 0.008);
    let out = d.path().join("conv");
    let o = ptexpack(&[
        "convert",
        "--ptex",
        s(&a),
        "-o",
        s(&out),
        "--color-space",
        "srgb",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("manifest.json").is_file());
}

#[test]
fn bad_input_names_the_file_and_face_and_writes_nothing() {
    let d = Scratch::new("bake-errors");
    let out = d.path().join("out.ptx");
    let run = |model: &Path, extra: &[&str]| {
        let mut args = vec!["bake", s(model), "-o", s(&out)];
        args.extend(extra);
        let o = ptexpack(&args);
        assert!(!out.exists(), "nothing written");
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    // Missing texture file.
    let obj = write_plane_obj(d.path(), 2, "nowhere.png");
    let (code, err) = run(&obj, &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("nowhere.png") && err.contains("face 0"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // A corner without a texture coordinate.
    write_png(&d.path().join("smooth.png"), 16, 16, smooth);
    let mut text = model::grid(2).obj(Some("plane.mtl"));
    std::fs::write(
        d.path().join("plane.mtl"),
        "newmtl paint\nmap_Kd smooth.png\n",
    )
    .unwrap();
    text = text.replacen(" 5/13", " 5", 1); // polygon 3's first corner
    let holey = d.path().join("holey.obj");
    std::fs::write(&holey, text).unwrap();
    let (code, err) = run(&holey, &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("holey.obj")
            && err.contains("face 3 (polygon 3): corner 0 has no texture coordinate"),
        "{err}"
    );
    // A mesh without UVs at all.
    let bare = d.path().join("bare.obj");
    std::fs::write(&bare, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    let (code, err) = run(&bare, &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("bare.obj") && err.contains("no texture coordinates"),
        "{err}"
    );
    // Usage errors before any work.
    let (code, _) = run(&obj, &["--res", "3"]);
    assert_eq!(code, Some(2));
    let (code, _) = run(&obj, &["--samples", "0"]);
    assert_eq!(code, Some(2));
}

#[test]
fn embedded_texture_and_clamp_sampler() {
    use base64::encode;
    let d = Scratch::new("bake-embedded");
    let png = d.path().join("smooth.png");
    write_png(&png, 32, 32, smooth);
    let g = model::grid(2);
    let (pos, uv, tris) = g.triangulated(false);
    let bake_glb = |name: &str, uri: &str, wrap: u32| {
        let glb = d.path().join(format!("{name}.glb"));
        model::write_glb(&glb, &pos, Some(&uv), &tris, Some((uri, wrap)));
        let out = d.path().join(format!("{name}.ptx"));
        let o = ptexpack(&["bake", s(&glb), "-o", s(&out), "--res", "16"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r = PtexReader::open(&out).unwrap();
        (0..r.nfaces())
            .map(|f| {
                r.face_data_at(f, r.face_infos()[f].res)
                    .unwrap()
                    .into_vec(3)
            })
            .collect::<Vec<_>>()
    };
    let file = bake_glb("file", "smooth.png", 10497);
    let data_uri = format!(
        "data:image/png;base64,{}",
        encode(std::fs::read(&png).unwrap())
    );
    // The same image from a data URI bakes to the same texels.
    assert_eq!(bake_glb("datauri", &data_uri, 10497), file);
    // Clamp differs from repeat only where a lookup reaches past the image's outer pixel
    // centres: the texels along the model's border (the plane spans the whole image).
    let clamp = bake_glb("clamp", "smooth.png", 33071);
    let mut inner_same = true;
    let mut border_differs = false;
    for (f, (a, b)) in file.iter().zip(&clamp).enumerate() {
        let (fx, fy) = (f % 2, f / 2);
        for iv in 0..16 {
            for iu in 0..16 {
                let border = (fx == 0 && iu == 0)
                    || (fx == 1 && iu == 15)
                    || (fy == 0 && iv == 0)
                    || (fy == 1 && iv == 15);
                let k = (iv * 16 + iu) * 3;
                if border {
                    border_differs |= a[k..k + 3] != b[k..k + 3];
                } else {
                    inner_same &= a[k..k + 3] == b[k..k + 3];
                }
            }
        }
    }
    assert!(inner_same && border_differs);
}

/// Texel `k` (in the edge's direction, corner e → e + 1) along edge `e` of an N×N face.
fn edge_texel(e: usize, k: usize, n: usize) -> (usize, usize) {
    match e {
        0 => (k, 0),
        1 => (n - 1, k),
        2 => (n - 1 - k, n - 1),
        _ => (0, n - 1 - k),
    }
}

#[test]
fn checker_on_the_sphere_is_continuous_across_every_shared_edge() {
    // Every edge between two faces of one kind (quad–quad across the uv seam too, subface–
    // subface at the poles): the jump between the two edge texels facing each other exceeds
    // the analytic jump by at most the checker tolerance (texels 512/12/8 ≈ 5.3 px wide).
    let d = Scratch::new("bake-sphere-checker");
    let (lo, hi) = (0.2, 0.7);
    let checker = |s: f64, t: f64| {
        let c = if ((s * 8.0).floor() as i64 + (t * 4.0).floor() as i64) % 2 == 0 {
            lo
        } else {
            hi
        };
        [c, c, c]
    };
    write_png(&d.path().join("checker.png"), 512, 256, checker);
    let (pos, uv, tris) = model::uv_sphere(12, 6).triangulated(false);
    let glb = d.path().join("sphere.glb");
    model::write_glb(&glb, &pos, Some(&uv), &tris, Some(("checker.png", 10497)));
    let out = d.path().join("sphere.ptx");
    let o = ptexpack(&[
        "bake",
        s(&glb),
        "-o",
        s(&out),
        "--res",
        "8",
        "--data-type",
        "float32",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tol = 2.0 * (hi - lo) / (8.0 * (512.0 / 12.0 / 8.0)) + 0.004;
    let r = PtexReader::open(&out).unwrap();
    let corners = face_corners(&glb);
    let data: Vec<Vec<u8>> = (0..r.nfaces())
        .map(|f| {
            r.face_data_at(f, r.face_infos()[f].res)
                .unwrap()
                .into_vec(12)
        })
        .collect();
    let texel = |f: usize, (iu, iv): (usize, usize)| {
        let k = (iv * 8 + iu) * 12;
        f32::from_le_bytes(data[f][k..k + 4].try_into().unwrap()) as f64
    };
    let (mut worst, mut pairs, mut seam) = (0.0f64, 0, 0);
    for f in 0..r.nfaces() {
        let fi = r.face_infos()[f];
        for e in 0..4 {
            let g = fi.adjfaces[e];
            if g < 0 || fi.is_subface() != r.face_infos()[g as usize].is_subface() {
                continue;
            }
            let (g, ge) = (g as usize, fi.adjedge(e));
            for k in 0..8 {
                let (a, b) = (edge_texel(e, k, 8), edge_texel(ge, 7 - k, 8));
                let got = texel(f, a) - texel(g, b);
                let want = expected(corners[f], a.0, a.1, 8, 8, &checker)[0]
                    - expected(corners[g], b.0, b.1, 8, 8, &checker)[0];
                // A seam adds to the jump; blur (sub-pixel texels at the poles) only takes
                // from it, so the excess over the analytic jump is what is bounded, and the
                // jump keeps its sign where the checker steps.
                worst = worst.max(got.abs() - want.abs());
                if want.abs() > 0.25 {
                    assert_eq!(got.signum(), want.signum(), "face {f} edge {e} texel {k}");
                }
                pairs += 1;
            }
            // The uv seam: the two faces' corners lie at u = 1 and u = 0.
            if (corners[f][1][0] - corners[g][0][0]).abs() > 0.5 {
                seam += 1;
            }
        }
    }
    eprintln!("sphere checker: {pairs} edge texel pairs ({seam} face edges on the uv seam), max excess jump {worst:.5}, tolerance {tol:.5}");
    assert!(seam > 0 && pairs > 1000);
    assert!(worst <= tol, "{worst} > {tol}");
}
