//! Per-face images (`export --faces`, `pack --faces`, `convert --faces`): an export → pack
//! round trip of every fixture keeps every texel (read back with the project's Ptex reader),
//! converting the images equals converting the packed file, and bad images fail with one line
//! that names the file, exit 1 and nothing written.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

use format::InputRole;
use mesh::{Mesh, Topology, TopologyOptions};
use ptex::format::MeshType;
use ptex::PtexReader;
use ptexpack::input::faces_export;
use testkit::fixtures;
use testkit::Scratch;

fn ptexpack(args: &[&Path]) -> Output {
    crate::exe().run(args)
}

fn p(s: &str) -> &Path {
    Path::new(s)
}

fn example() -> PathBuf {
    fixtures::workspace_root().join("fixtures/example")
}

/// One unconnected unit quad (or triangle) per face: a mesh for a file that has none.
fn separate_faces(n: usize, mesh_type: MeshType) -> Mesh {
    let mut pos = Vec::new();
    let mut polys = Vec::new();
    for f in 0..n {
        let x = (2 * f) as f32;
        let corners: &[[f32; 3]] = match mesh_type {
            MeshType::Quad => &[[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]],
            MeshType::Triangle => &[[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]],
        };
        let first = pos.len() as u32;
        polys.push((first..first + corners.len() as u32).collect::<Vec<u32>>());
        pos.extend(corners.iter().map(|c| [c[0] + x, c[1], c[2]]));
    }
    Mesh::from_polygons(pos, &polys).expect("separate faces")
}

/// A mesh file for `ptx` and whether its adjacency is the file's: the meta-key mesh or a
/// sibling .obj where it matches the file, else [`separate_faces`].
fn mesh_for(ptx: &Path, r: &PtexReader, dir: &Path) -> (PathBuf, bool) {
    let options = TopologyOptions {
        mesh_type: r.info().mesh_type,
        ..Default::default()
    };
    let matches = |m: &Mesh| {
        Topology::build(m, &options).is_ok_and(|t| mesh::check::compare_topology(&t, r).is_empty())
    };
    let out = dir.join("mesh.obj");
    let write =
        |m: &Mesh| std::fs::write(&out, mesh::obj::to_obj_text(m, "test mesh")).expect("obj");
    if let Ok(m) = ptexpack::input::faceset::mesh_from_meta(r) {
        if matches(&m) {
            write(&m);
            return (out, true);
        }
    }
    let sibling = ptx.with_extension("obj");
    if let Ok(m) = mesh::load(&sibling) {
        if matches(&m) {
            return (sibling, true);
        }
    }
    write(&separate_faces(r.nfaces(), r.info().mesh_type));
    (out, false)
}

/// Export → pack of every fixture the reader opens: the same texture settings, resolutions
/// and texels, face by face (and the same adjacency where the mesh is the file's).
#[test]
fn export_then_pack_keeps_every_texel_of_every_fixture() {
    if fixtures::shared_fixtures("the round trip runs over the reference-library files").is_none() {
        return;
    }
    let mut done = Vec::new();
    let mut refused_non_square = false;
    for ptx in fixtures::ptex_files(&[".ptx"]) {
        let Ok(r) = PtexReader::open(&ptx) else {
            continue; // the malformed fixtures
        };
        let s = Scratch::new("faces-rt");
        let dir = s.0.join("faces");
        faces_export::export(&ptx, &dir).unwrap_or_else(|e| panic!("{}: {e}", ptx.display()));
        let (mesh, authored) = mesh_for(&ptx, &r, &s.0);
        let out = s.0.join("packed.ptx");
        let info = r.info();
        faces_export::pack(&mesh, &dir, &out).unwrap_or_else(|e| panic!("{}: {e}", ptx.display()));
        let q = PtexReader::open(&out).expect("read the packed file");
        let qi = q.info();
        let name = ptx.display();
        assert_eq!(
            (qi.mesh_type, qi.data_type, qi.nchannels, qi.alpha_channel),
            (
                info.mesh_type,
                info.data_type,
                info.nchannels,
                info.alpha_channel
            ),
            "{name}"
        );
        assert_eq!(
            (qi.u_border_mode, qi.v_border_mode, qi.edge_filter_mode),
            (
                info.u_border_mode,
                info.v_border_mode,
                info.edge_filter_mode
            ),
            "{name}"
        );
        assert_eq!(q.nfaces(), r.nfaces(), "{name}");
        for f in 0..r.nfaces() {
            let (a, b) = (r.face_infos()[f], q.face_infos()[f]);
            assert_eq!(a.res, b.res, "{name} face {f}");
            assert!(
                r.face_data(f).expect("face") == q.face_data(f).expect("face"),
                "{name} face {f}: texels differ"
            );
            if authored {
                assert_eq!(
                    (a.adjfaces, a.adjedges, a.is_subface()),
                    (b.adjfaces, b.adjedges, b.is_subface()),
                    "{name} face {f}"
                );
            }
        }
        if info.mesh_type == MeshType::Triangle
            && info.data_type == ptex::format::DataType::U8
            && !refused_non_square
        {
            // A triangle face is square: a 4x8 image for face 0 is refused, naming it.
            let bad = dir.join(format!(
                "{:0w$}.png",
                0,
                w = r.nfaces().saturating_sub(1).to_string().len()
            ));
            image::RgbImage::new(4, 8).save(&bad).expect("png");
            let out = s.0.join("refused.ptx");
            let e = faces_export::pack(&mesh, &dir, &out)
                .err()
                .map(|e| e.to_string());
            let e = e.unwrap_or_else(|| panic!("{}: a 4x8 triangle face packed", ptx.display()));
            assert!(
                e.contains(&bad.display().to_string()) && e.contains("square"),
                "{e}"
            );
            assert!(!out.exists());
            refused_non_square = true;
        }
        done.push((ptx, info.data_type, authored));
    }
    println!("round trips: {done:#?}");
    assert!(refused_non_square, "no triangle-mesh fixture");
    use ptex::format::DataType as D;
    let count = |t: &[D]| done.iter().filter(|d| t.contains(&d.1)).count();
    // The 19 8- and 16-bit files the reader opens (all but the malformed ones and
    // `_force_tris`, whose non-square triangle faces it refuses), and the 6 half/float ones.
    assert_eq!(count(&[D::U8, D::U16]), 19, "{done:?}");
    assert_eq!(count(&[D::Half, D::F32]), 6, "{done:?}");
}

/// Every file under `dir`, by relative path.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).expect("read_dir").flatten() {
        let path = e.path();
        let rel = path.strip_prefix(dir).expect("under dir").to_path_buf();
        out.insert(rel, std::fs::read(&path).expect("read"));
    }
    out
}

/// The shipped example (mixed resolutions, rotated face frames): its images pack back to its
/// texels, `convert --faces` writes what converting the packed file writes (but for the
/// manifest's input record), is then up to date, converts again when an image changes, and its
/// depfile names every image.
#[test]
fn convert_from_images_is_convert_of_the_packed_file() {
    let s = Scratch::new("faces-conv");
    let (obj, ptx) = (example().join("cube.obj"), example().join("cube.ptx"));
    let dir = s.0.join("faces");
    let o = ptexpack(&[p("export"), &ptx, p("--faces"), &dir]);
    assert!(o.status.success(), "{o:?}");
    let packed = s.0.join("packed.ptx");
    let o = ptexpack(&[p("pack"), &obj, p("--faces"), &dir, p("-o"), &packed]);
    assert!(o.status.success(), "{o:?}");
    let (r, q) = (
        PtexReader::open(&ptx).expect("example"),
        PtexReader::open(&packed).expect("packed"),
    );
    for f in 0..r.nfaces() {
        assert_eq!(r.face_data(f).ok(), q.face_data(f).ok(), "face {f}");
    }

    let (a, b) = (s.0.join("a"), s.0.join("b"));
    let dep = s.0.join("a.d");
    let o = ptexpack(&[
        p("convert"),
        &obj,
        p("--faces"),
        &dir,
        p("-o"),
        &a,
        p("--depfile"),
        &dep,
    ]);
    assert!(o.status.success(), "{o:?}");
    let o = ptexpack(&[p("convert"), &obj, p("--ptex"), &packed, p("-o"), &b]);
    assert!(o.status.success(), "{o:?}");
    let (ta, tb) = (tree(&a), tree(&b));
    assert_eq!(ta.len(), tb.len());
    for (k, v) in &ta {
        if k != Path::new("manifest.json") {
            assert!(tb.get(k) == Some(v), "{k:?} differs");
        }
    }
    let ma = format::manifest::Manifest::read(&a).expect("manifest a");
    let mb = format::manifest::Manifest::read(&b).expect("manifest b");
    let faces_input = ma.input(InputRole::Faces).expect("a faces input");
    assert_eq!(faces_input.file, "faces");
    assert!(ma.input(InputRole::Ptex).is_none());
    let (mut ma2, mut mb2) = (ma.clone(), mb.clone());
    ma2.inputs.clear();
    mb2.inputs.clear();
    assert_eq!(ma2, mb2, "the manifests differ beyond their inputs");
    let deps = std::fs::read_to_string(&dep).expect("depfile");
    for f in 0..r.nfaces() {
        assert!(
            deps.contains(&dir.join(format!("{f}.png")).display().to_string()),
            "{deps}"
        );
    }
    assert!(
        deps.contains("faces.json") && deps.contains("cube.obj"),
        "{deps}"
    );

    // Up to date; then one image changed (same size, other texels): converted again.
    let again = || {
        let o = ptexpack(&[p("convert"), &obj, p("--faces"), &dir, p("-o"), &a]);
        assert!(o.status.success(), "{o:?}");
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    assert!(again().contains("up to date"));
    let img = dir.join("2.png");
    let mut im = image::open(&img).expect("face image").into_rgb8();
    im.put_pixel(0, 0, image::Rgb([1, 2, 3]));
    let old = std::fs::metadata(&img)
        .and_then(|m| m.modified())
        .expect("mtime");
    im.save(&img).expect("save");
    // An old mtime: the hash over the images tells.
    std::fs::File::options()
        .append(true)
        .open(&img)
        .and_then(|f| f.set_modified(old))
        .expect("mtime");
    assert!(!again().contains("up to date"));
    assert_ne!(
        format::manifest::Manifest::read(&a)
            .expect("manifest")
            .input(InputRole::Faces)
            .map(|i| i.sha256.clone()),
        Some(faces_input.sha256.clone())
    );
}

/// Export's images: the bottom row is v = 0 (the first texel row of the face).
#[test]
fn the_bottom_row_is_v_0() {
    let s = Scratch::new("faces-rows");
    let ptx = example().join("cube.ptx");
    let dir = s.0.join("faces");
    faces_export::export(&ptx, &dir).expect("export");
    let r = PtexReader::open(&ptx).expect("example");
    let ps = r.pixel_size();
    for f in 0..r.nfaces() {
        let res = r.face_infos()[f].res;
        let data = r.face_data(f).expect("face");
        let im = image::open(dir.join(format!("{f}.png")))
            .expect("image")
            .into_rgb8();
        assert_eq!(
            (im.width() as usize, im.height() as usize),
            (res.u(), res.v())
        );
        for (u, v) in [(0, 0), (res.u() - 1, 0), (0, res.v() - 1)] {
            let texel = &data[(v * res.u() + u) * ps..][..ps];
            let px = im.get_pixel(u as u32, (res.v() - 1 - v) as u32);
            assert_eq!(&px.0[..], texel, "face {f} texel ({u}, {v})");
        }
    }
}

/// Export writes through the output transaction: the staging a SIGKILLed export left beside
/// DIR (its pid no longer alive) is removed by the next export into DIR, and nothing but DIR
/// is left beside it.
#[test]
fn an_export_removes_the_staging_a_killed_export_left() {
    let s = Scratch::new("faces-stale");
    let ptx = example().join("cube.ptx");
    let dir = s.0.join("faces");
    // No live process has this pid (Linux pids stay below 2^22).
    let stale = s.0.join(".faces.ptexpack-staging.2147480000");
    std::fs::create_dir(&stale).expect("stale staging");
    std::fs::write(stale.join("0.png"), b"half-written").expect("stale file");
    let o = ptexpack(&[p("export"), &ptx, p("--faces"), &dir]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let left: Vec<_> = std::fs::read_dir(&s.0)
        .expect("scratch")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(
        left,
        [std::ffi::OsString::from("faces")],
        "beside DIR: {left:?}"
    );
    assert!(dir.join("faces.json").is_file());
}

/// Bad images: one line naming the file, exit 1, no output written (`pack`, `convert`).
#[test]
fn bad_face_images_name_the_file_and_write_nothing() {
    let s = Scratch::new("faces-bad");
    let obj = example().join("cube.obj");
    let good = s.0.join("good");
    let o = ptexpack(&[
        p("export"),
        &example().join("cube.ptx"),
        p("--faces"),
        &good,
    ]);
    assert!(o.status.success(), "{o:?}");
    let copy = |name: &str| {
        let d = s.0.join(name);
        std::fs::create_dir(&d).expect("mkdir");
        for (k, v) in tree(&good) {
            std::fs::write(d.join(k), v).expect("copy");
        }
        d
    };
    let rgb = |w: u32, h: u32| image::RgbImage::from_pixel(w, h, image::Rgb([9, 9, 9]));
    let cases: Vec<(PathBuf, PathBuf, &str)> = vec![
        {
            let d = copy("npot");
            rgb(6, 8).save(d.join("3.png")).expect("png");
            let f = d.join("3.png");
            (d, f, "width 6 is not a power of two")
        },
        {
            let d = copy("deep");
            image::DynamicImage::ImageRgb16(image::ImageBuffer::from_pixel(
                8,
                8,
                image::Rgb([1u16, 2, 3]),
            ))
            .save(d.join("4.png"))
            .expect("png");
            let f = d.join("4.png");
            (
                d,
                f,
                "uint16 with 3 channels, but faces.json says uint8 with 3",
            )
        },
        {
            let d = copy("missing");
            std::fs::remove_file(d.join("2.png")).expect("rm");
            let f = d.join("2.png");
            (d, f, "missing: the image of face 2")
        },
        {
            let d = copy("garbage");
            std::fs::write(d.join("1.png"), b"not a png").expect("write");
            let f = d.join("1.png");
            (d, f, "not a readable PNG")
        },
        {
            let d = copy("beyond");
            rgb(4, 4).save(d.join("6.png")).expect("png");
            let f = d.join("6.png");
            (d, f, "face 6, but")
        },
        {
            let d = copy("named");
            rgb(4, 4).save(d.join("preview.png")).expect("png");
            let f = d.join("preview.png");
            (d, f, "named by its face id")
        },
    ];
    for (dir, file, what) in cases {
        let out = s.0.join("out.ptx");
        let o = ptexpack(&[p("pack"), &obj, p("--faces"), &dir, p("-o"), &out]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", dir.display());
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(&file.display().to_string()), "{err}");
        assert!(err.contains(what), "{what:?} not in {err}");
        assert!(!out.exists(), "{} wrote {}", dir.display(), out.display());
        let conv = s.0.join("conv");
        let o = ptexpack(&[p("convert"), &obj, p("--faces"), &dir, p("-o"), &conv]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(&file.display().to_string()), "{err}");
        assert!(!conv.exists());
        let leftovers: Vec<_> = std::fs::read_dir(&s.0)
            .expect("scratch")
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
            .map(|e| e.file_name())
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }

    // Export refuses a non-empty directory before any work (exit 2), and leaves it alone;
    // --faces needs MESH (exit 2).
    let o = ptexpack(&[
        p("export"),
        &example().join("cube.ptx"),
        p("--faces"),
        &good,
    ]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("not empty"));
    assert_eq!(tree(&good).len(), 7);
    let o = ptexpack(&[p("convert"), p("--faces"), &good, p("-o"), &s.0.join("x")]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
}

/// An EXR whose header claims a 32768x32768 face (a few hundred bytes on disk) is refused
/// from its header, naming it, before anything is allocated for it.
#[test]
fn a_huge_exr_header_is_refused_before_decoding() {
    use exr::prelude::*;
    let s = Scratch::new("faces-huge");
    let obj = s.0.join("quad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").expect("obj");
    let dir = s.0.join("faces");
    std::fs::create_dir(&dir).expect("mkdir");
    let img = Image::from_channels(
        (1, 1),
        SpecificChannels::rgb(|_: Vec2<usize>| (1.0f32, 0.5f32, 0.25f32)),
    );
    let exr = dir.join("0.exr");
    img.write().to_file(&exr).expect("exr");
    // Both windows' max corner (after the attribute's name, type and 4-byte size) → 32767.
    let mut bytes = std::fs::read(&exr).expect("read");
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = bytes
            .windows(name.len())
            .position(|w| w == name)
            .expect("window attribute")
            + name.len()
            + 4;
        for k in [8, 12] {
            bytes[at + k..at + k + 4].copy_from_slice(&32767i32.to_le_bytes());
        }
    }
    std::fs::write(&exr, &bytes).expect("write");
    let out = s.0.join("out.ptx");
    let o = ptexpack(&[p("pack"), &obj, p("--faces"), &dir, p("-o"), &out]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&exr.display().to_string()), "{err}");
    assert!(
        err.contains("32768x32768") && err.contains("limit"),
        "{err}"
    );
    assert!(!out.exists());
}
