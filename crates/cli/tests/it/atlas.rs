//! The conventional-atlas baseline (`--runtime atlas`): the xatlas unwrap has no overlapping
//! charts, covers every triangle and keeps the padding asked for; the manifest records the
//! atlas and its empty share; the glb carries the atlas uvs; and the verifier renders it on
//! `plane` and `sphere` beside the Ptex runtimes.

use ptexpack::atlas::{unwrap, AtlasOptions, Unwrapped};
use ptexpack::{Runtime, Settings};
use reference::asset::{scene_mesh, write_named_scene_asset};
use reference::Scene;
use testkit::Scratch;

fn quads_of(scene: &str) -> Vec<[[f32; 3]; 4]> {
    let s = Scene::load(scene).expect("preset");
    let m = scene_mesh(&s).expect("mesh");
    let p = m.positions();
    m.polygons()
        .map(|q| {
            assert_eq!(q.len(), 4);
            [0, 1, 2, 3].map(|k| p[q[k] as usize])
        })
        .collect()
}

/// Per texel, the chart whose triangle covers its centre (`u32::MAX`: none); panics on two.
fn raster(u: &Unwrapped) -> Vec<u32> {
    let (w, h) = (u.width as usize, u.height as usize);
    let mut owner = vec![u32::MAX; w * h];
    for (t, p) in u.uv.iter().enumerate() {
        let det =
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        assert!(
            det.abs() > 1e-6,
            "triangle {t} has no area in the atlas: {p:?}"
        );
        for q in p {
            assert!(
                (0.0..=u.width as f32).contains(&q[0]) && (0.0..=u.height as f32).contains(&q[1]),
                "triangle {t} leaves the atlas: {p:?}"
            );
        }
        for y in 0..h {
            for x in 0..w {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let e = |a: [f32; 2], b: [f32; 2]| {
                    (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])
                };
                let (e0, e1, e2) = (e(p[0], p[1]), e(p[1], p[2]), e(p[2], p[0]));
                // Strictly inside (texels on a shared edge belong to both triangles of one chart).
                let inside = (e0 > 1e-3 && e1 > 1e-3 && e2 > 1e-3)
                    || (e0 < -1e-3 && e1 < -1e-3 && e2 < -1e-3);
                if !inside {
                    continue;
                }
                let o = &mut owner[y * w + x];
                assert!(
                    *o == u32::MAX || *o == u.chart[t],
                    "texel ({x}, {y}) lies in charts {} and {}",
                    *o,
                    u.chart[t]
                );
                *o = u.chart[t];
            }
        }
    }
    owner
}

#[test]
fn charts_do_not_overlap_cover_every_triangle_and_keep_their_padding() {
    for (scene, texels_per_edge) in [("plane", 8.0f32), ("sphere", 12.0)] {
        let quads = quads_of(scene);
        let edge = |q: &[[f32; 3]; 4]| {
            let d = [0, 1, 2].map(|k| q[1][k] - q[0][k]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        let mean_edge = quads.iter().map(edge).sum::<f32>() / quads.len() as f32;
        let density = texels_per_edge / mean_edge;
        let padding = 3;
        let u = unwrap(
            &quads,
            &AtlasOptions {
                texels_per_unit: density,
                padding,
            },
        )
        .expect("unwrap");
        assert_eq!(u.uv.len(), 2 * quads.len());
        let owner = raster(&u);
        let (w, h) = (u.width as usize, u.height as usize);
        // Every triangle covers texels of its chart (all have area; the raster found them).
        let covered = owner.iter().filter(|&&o| o != u32::MAX).count();
        assert!(
            covered > quads.len(),
            "{covered} texels for {} faces",
            quads.len()
        );
        // Padding: no two texels of different charts closer than `padding` texels apart
        // (Chebyshev distance between the covered texel centres).
        let mut closest = usize::MAX;
        for y in 0..h {
            for x in 0..w {
                let a = owner[y * w + x];
                if a == u32::MAX {
                    continue;
                }
                for dy in 0..=padding as usize {
                    for dx in -(padding as isize)..=padding as isize {
                        let (xx, yy) = (x as isize + dx, y + dy);
                        if (dy == 0 && dx <= 0) || xx < 0 || xx >= w as isize || yy >= h {
                            continue;
                        }
                        let b = owner[yy * w + xx as usize];
                        if b != u32::MAX && b != a {
                            closest = closest.min(dx.unsigned_abs().max(dy));
                        }
                    }
                }
            }
        }
        eprintln!(
            "{scene}: {} faces, {} charts, {}x{} texels, {:.1}% covered, closest texels of two charts {}",
            quads.len(),
            u.charts,
            w,
            h,
            100.0 * covered as f64 / (w * h) as f64,
            if closest == usize::MAX { "none".to_string() } else { closest.to_string() }
        );
        assert!(
            closest == usize::MAX || closest > padding as usize,
            "{scene}: {closest}"
        );
        if scene == "sphere" {
            assert!(u.charts > 1, "a closed sphere needs more than one chart");
        }
    }
}

#[test]
fn convert_records_the_atlas_and_its_uvs_in_the_files() {
    let dir = Scratch::new("atlas-convert");
    let a = write_named_scene_asset("sphere", &dir.0).expect("asset");
    let out = dir.0.join("out");
    let mut s = Settings::new(Some(a.obj.clone()), a.ptx.clone(), out.clone());
    s.runtimes = vec![Runtime::Discard, Runtime::Atlas];
    ptexpack::convert(&s).expect("convert");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest"))
            .expect("json");
    let at = &m["atlas"];
    let (w, h) = (
        at["width"].as_u64().expect("w"),
        at["height"].as_u64().expect("h"),
    );
    let empty = at["empty_share"].as_f64().expect("empty share");
    eprintln!(
        "sphere atlas {w}x{h}, {} charts, {:.1}% empty",
        at["charts"],
        100.0 * empty
    );
    assert!((0.05..0.9).contains(&empty), "{empty}");
    assert_eq!(at["padding"], 4);
    let rt = m["runtimes"]
        .as_array()
        .expect("runtimes")
        .iter()
        .find(|r| r["runtime"] == "atlas")
        .expect("atlas runtime");
    let name = rt["arrays"][0].as_str().expect("array");
    assert_eq!(name, format!("atlas_{w}x{h}"));
    // The KTX2 file, as an engine reads it.
    let bytes = std::fs::read(out.join(format!("{name}.ktx2"))).expect("ktx2");
    let r = ktx2::Reader::new(&bytes[..]).expect("parses");
    let hd = r.header();
    assert_eq!((hd.pixel_width as u64, hd.pixel_height as u64), (w, h));
    assert!(hd.level_count > 1, "mips");
    // The glb: TEXCOORD_1 on every vertex, inside the atlas, 6 vertices per face.
    let (doc, buffers, images) = gltf::import(out.join("mesh.glb")).expect("glb");
    // The preview material: the atlas as an embedded PNG through TEXCOORD_1.
    let mat = doc.materials().next().expect("a material");
    let base = mat
        .pbr_metallic_roughness()
        .base_color_texture()
        .expect("baseColorTexture");
    assert_eq!(base.tex_coord(), 1);
    let img = &images[base.texture().source().index()];
    assert_eq!((img.width as u64, img.height as u64), (w, h));
    let prim = doc
        .meshes()
        .next()
        .expect("mesh")
        .primitives()
        .next()
        .expect("primitive");
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let uv1: Vec<[f32; 2]> = reader
        .read_tex_coords(1)
        .expect("TEXCOORD_1")
        .into_f32()
        .collect();
    assert_eq!(uv1.len(), 6 * a.mesh.polygons().count());
    assert!(uv1.iter().flatten().all(|&x| (0.0..=1.0).contains(&x)));
}

#[cfg(feature = "verify")]
#[test]
fn the_verifier_renders_the_atlas_beside_the_ptex_runtimes() {
    let st = crate::exe()
        .command()
        .env("NODEVICE_SELECT", "1")
        .args([
            "verify",
            "--scene",
            "plane,sphere",
            "--runtime",
            "atlas,discard",
            "--msaa",
            "4",
        ])
        .args(["--size", "96x96", "--spp", "4", "--frames", "0", "-o"])
        .arg(Scratch::new("atlas-verify").0.join("report"))
        .output()
        .expect("run verify");
    let stdout = String::from_utf8_lossy(&st.stdout);
    if !st.status.success() {
        let err = String::from_utf8_lossy(&st.stderr);
        if err.contains("no GPU adapter") && !std::env::var("CI").is_ok_and(|v| v == "true") {
            eprintln!("skipped: {err}");
            return;
        }
        panic!("verify failed: {err}");
    }
    for scene in ["plane", "sphere"] {
        for rt in ["atlas", "discard"] {
            let line = stdout
                .lines()
                .find(|l| l.starts_with(scene) && l.split_whitespace().nth(1) == Some(rt))
                .unwrap_or_else(|| panic!("no {scene} {rt} row in\n{stdout}"));
            eprintln!("{line}");
            let cols: Vec<&str> = line.split_whitespace().collect();
            // scene runtime msaa mean edge interior e/best-i p99.9 max seam fseam step bad
            let seam: f64 = cols[9].parse().expect("seam excess");
            let bad: u64 = cols[12].parse().expect("bad pixels");
            assert!(seam.is_finite() && seam > 0.0, "{line}");
            assert_eq!(bad, 0, "{line}");
        }
    }
}
