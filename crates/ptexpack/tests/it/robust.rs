//! Robustness of `convert` on odd-but-valid and malformed inputs: extreme resolutions, every
//! data type and channel layout, alpha = 0 and NaN/Inf texels, constant and nbconstant
//! regions, edits, subfaces, high valence, borders, isolated and bow-tie faces, degenerate
//! polygons; then triangle-mesh files, the malformed fixtures, truncated and byte-flipped
//! copies. Every case runs with all runtimes, KTX2 and PNG, and budget flags; a panic is
//! caught and reported as the case's failure; an error must leave no output directory; a
//! success must write files that agree with the manifest and a continuous discard level 0.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use format::manifest::{
    BandRecord, CornersRecord, FaceRecord, Manifest, NaiveRect, Record, TraverseRecord,
};
use mesh::{Mesh, Topology};
use ptex::format::{DataType, MeshType, Res};
use ptex::utils::f32_to_half;
use ptex::write::TextureSpec;
use ptexpack::convert::{convert, prepare};
use ptexpack::encode::ArrayKind;
use ptexpack::settings::{OutputFormat, Runtime, Settings};
use testkit::source::write_ptx;
use testkit::Scratch;

use crate::common::{shared, shared_fixtures};

/// Budget variations each successful case is converted with (max-res, mip-levels, density).
const VARIATIONS: [(Option<u32>, Option<u32>, Option<f64>); 6] = [
    (None, None, None),
    (Some(1), None, None),
    (Some(3), Some(2), None),
    (None, Some(1), None),
    (None, None, Some(0.7)),
    (Some(1 << 20), None, Some(1e9)),
];

fn out_dir(tag: &str) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "robust-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn base_settings(mesh: Option<&Path>, ptx: &Path, out: PathBuf) -> Settings {
    let mut s = Settings::new(mesh.map(Path::to_path_buf), ptx.to_path_buf(), out);
    s.runtimes = Runtime::per_face();
    s
}

/// Runs `convert` with the panic caught: Ok(Ok) success, Ok(Err(msg)) a clean error,
/// Err(msg) a panic.
fn guarded(s: &Settings) -> Result<Result<(), String>, String> {
    catch_unwind(AssertUnwindSafe(|| {
        convert(s).map(|_| ()).map_err(|e| e.to_string())
    }))
    .map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "panic".into())
    })
}

/// The manifest reads and validates; every file it lists exists; KTX2 arrays parse with the
/// `ktx2` crate as declared and their level bytes equal the manifest's payload figure; every
/// table reads as its record type, one record per face.
fn check_files(dir: &Path, ktx: bool) -> Result<(), String> {
    // Reading validates the manifest itself (names, references, table layouts).
    let m = Manifest::read(dir).map_err(|e| e.to_string())?;
    for a in &m.arrays {
        let mut payload = 0;
        for f in &a.files {
            let name = &f.file;
            let bytes = std::fs::read(dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
            if Some(bytes.len() as u64) != f.file_bytes {
                return Err(format!("{name}: file_bytes"));
            }
            payload += f.payload_bytes.ok_or("payload")?;
            if ktx {
                let r = ktx2::Reader::new(&bytes[..]).map_err(|e| format!("{name}: {e:?}"))?;
                let h = r.header();
                if h.pixel_width != a.width
                    || h.pixel_height != a.height
                    || h.layer_count.max(1) != a.layers
                    || h.level_count != a.levels
                {
                    return Err(format!("{name}: header disagrees with the manifest"));
                }
                let p: u64 = r.levels().map(|l| l.uncompressed_byte_length).sum();
                if p != payload {
                    return Err(format!("{name}: payload {p} vs manifest {payload}"));
                }
            }
        }
        if payload != a.payload_bytes {
            return Err(format!("{}: payload sum", a.name));
        }
    }
    // Every table reads as its record type (layout and length as listed), one per face.
    fn count<R: Record>(m: &Manifest, dir: &Path) -> Result<usize, String> {
        m.read_table::<R>(dir)
            .map(|v| v.len())
            .map_err(|e| e.to_string())
    }
    for t in &m.tables {
        let len = match t.name.as_str() {
            FaceRecord::TABLE => count::<FaceRecord>(&m, dir)?,
            TraverseRecord::TABLE => count::<TraverseRecord>(&m, dir)?,
            CornersRecord::TABLE => count::<CornersRecord>(&m, dir)?,
            NaiveRect::TABLE => count::<NaiveRect>(&m, dir)?,
            BandRecord::TABLE => count::<BandRecord>(&m, dir)?,
            other => return Err(format!("table {other:?} of no known record type")),
        };
        if len != m.faces as usize {
            return Err(format!("{}: {len} records for {} faces", t.file, m.faces));
        }
    }
    Ok(())
}

/// Basic discard continuity: across every edge between two non-subfaces the corner-sampled
/// level-0 samples at the coarser side's positions are bitwise identical (the equal-res case:
/// all of them).
fn check_continuity(s: &Settings) -> Result<(), String> {
    let mut s = s.clone();
    s.runtimes = vec![Runtime::Discard];
    let c = prepare(&s).map_err(|e| e.to_string())?;
    let n = c.set.faces.len();
    let img = |f: usize| {
        let pf = c.plan.faces[f];
        let a = c
            .encoded
            .arrays_of(ArrayKind::Corner)
            .find(|a| a.class == Some(pf.class))
            .expect("corner array");
        let (w, h) = a.level_dims(0);
        let b = a.format.bytes();
        let base = pf.slice as usize * w * h * b;
        (w, h, b, &a.levels[0][base..base + w * h * b])
    };
    let edge_xy = |w: usize, h: usize, e: usize, i: usize| match e {
        0 => (i, 0),
        1 => (w, i),
        2 => (w - i, h),
        _ => (0, h - i),
    };
    for f in 0..n {
        let fi = &c.set.faces[f].info;
        for e in 0..4 {
            let g = fi.adjfaces[e];
            if g < 0 || fi.is_subface() || c.set.faces[g as usize].info.is_subface() {
                continue;
            }
            let (g, e2) = (g as usize, fi.adjedge(e));
            let (wf, hf, b, df) = img(f);
            let (wg, hg, _, dg) = img(g);
            let nf = if e % 2 == 0 { wf - 1 } else { hf - 1 };
            let ng = if e2 % 2 == 0 { wg - 1 } else { hg - 1 };
            let k = nf.min(ng);
            for t in 0..=k {
                let (xf, yf) = edge_xy(wf - 1, hf - 1, e, t * nf / k);
                let (xg, yg) = edge_xy(wg - 1, hg - 1, e2, (k - t) * ng / k);
                let a = &df[(yf * wf + xf) * b..][..b];
                let bb = &dg[(yg * wg + xg) * b..][..b];
                if a != bb {
                    return Err(format!(
                        "discard level 0: face {f} edge {e} vs face {g} edge {e2} at {t}/{k}: {a:?} vs {bb:?}"
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Converts a valid input with every runtime, both formats and the budget variations;
/// returns the failures found.
fn expect_ok(tag: &str, mesh: Option<&Path>, ptx: &Path, failures: &mut Vec<String>) {
    for format in [OutputFormat::Ktx2, OutputFormat::Png] {
        for &(max_res, mips, density) in &VARIATIONS {
            if format == OutputFormat::Png && (max_res, mips, density) != VARIATIONS[0] {
                // PNG differs from KTX2 only in the writer: one budget variation suffices.
                if max_res != Some(1) {
                    continue;
                }
            }
            let out = out_dir(tag);
            let mut s = base_settings(mesh, ptx, out.clone());
            s.format = format;
            s.max_res = max_res;
            s.mip_levels = mips;
            s.texel_density = density;
            let what = format!(
                "{tag} ({format:?}, max-res {max_res:?}, mips {mips:?}, density {density:?})"
            );
            match guarded(&s) {
                Err(p) => failures.push(format!("{what}: PANIC {p}")),
                Ok(Err(e)) => failures.push(format!("{what}: error {e}")),
                Ok(Ok(())) => {
                    if let Err(e) = check_files(&out, format == OutputFormat::Ktx2) {
                        failures.push(format!("{what}: {e}"));
                    }
                    if format == OutputFormat::Ktx2 {
                        match catch_unwind(AssertUnwindSafe(|| check_continuity(&s))) {
                            Ok(Ok(())) => {}
                            Ok(Err(e)) => failures.push(format!("{what}: {e}")),
                            Err(_) => failures.push(format!("{what}: PANIC in prepare")),
                        }
                    }
                }
            }
            let _ = std::fs::remove_dir_all(&out);
        }
    }
}

/// Bad input: a clean error (or success if the file still reads), never a panic, and no
/// output directory after an error.
fn expect_no_panic(tag: &str, mesh: Option<&Path>, ptx: &Path, failures: &mut Vec<String>) -> bool {
    let out = out_dir(tag);
    let s = base_settings(mesh, ptx, out.clone());
    let r = guarded(&s);
    if std::env::var("ROBUST_DEBUG").is_ok() {
        eprintln!("{tag}: {r:?}");
    }
    let ok = match r {
        Err(p) => {
            failures.push(format!("{tag}: PANIC {p}"));
            false
        }
        Ok(Err(e)) => {
            if out.exists() {
                failures.push(format!("{tag}: error {e} but {} exists", out.display()));
            }
            if e.is_empty() {
                failures.push(format!("{tag}: empty error message"));
            }
            false
        }
        Ok(Ok(())) => {
            if let Err(e) = check_files(&out, true) {
                failures.push(format!("{tag}: {e}"));
            }
            true
        }
    };
    let _ = std::fs::remove_dir_all(&out);
    ok
}

fn report(failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

// ---- inputs made with the project's writer ----

/// A value in [0, 1] (or anything for floats) to native bytes.
fn push_value(dt: DataType, x: f32, out: &mut Vec<u8>) {
    match dt {
        DataType::U8 => out.push((x.clamp(0.0, 1.0) * 255.0).round() as u8),
        DataType::U16 => {
            out.extend_from_slice(&((x.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes())
        }
        DataType::Half => out.extend_from_slice(&f32_to_half(x).to_le_bytes()),
        DataType::F32 => out.extend_from_slice(&x.to_le_bytes()),
    }
}

/// Writes `mesh` with per-face resolutions `res` and texels `f(face, u, v, channel)`,
/// with the mesh in the meta data; returns the path.
fn write_case(
    dir: &Path,
    name: &str,
    mesh: &Mesh,
    res: &dyn Fn(usize) -> Res,
    spec: TextureSpec,
    f: &dyn Fn(usize, f32, f32, usize) -> f32,
) -> PathBuf {
    let path = dir.join(format!("{name}.ptx"));
    write_ptx(&path, mesh, &spec, res, &|t, data| {
        let (u, v) = (
            (t.i as f32 + 0.5) / t.w as f32,
            (t.j as f32 + 0.5) / t.h as f32,
        );
        for c in 0..spec.nchannels {
            push_value(spec.data_type, f(t.face, u, v, c), data);
        }
    });
    path
}

/// An `nx × ny` grid of unit quads.
fn grid(nx: usize, ny: usize) -> Mesh {
    let mut pos = Vec::new();
    for y in 0..=ny {
        for x in 0..=nx {
            pos.push([x as f32, y as f32, 0.0]);
        }
    }
    let id = |x: usize, y: usize| (y * (nx + 1) + x) as u32;
    let polys: Vec<Vec<u32>> = (0..nx * ny)
        .map(|f| {
            let (x, y) = (f % nx, f / nx);
            vec![id(x, y), id(x + 1, y), id(x + 1, y + 1), id(x, y + 1)]
        })
        .collect();
    Mesh::from_polygons(pos, &polys).unwrap()
}

fn smooth(f: usize, u: f32, v: f32, c: usize) -> f32 {
    0.5 + 0.4 * ((3.0 * u + 2.0 * v + f as f32 + c as f32).sin())
}

fn rgb8() -> TextureSpec {
    TextureSpec::new(MeshType::Quad, DataType::U8, 3)
}

#[test]
fn extreme_resolutions() {
    let dir = Scratch::new("robust-res");
    let mut failures = Vec::new();
    let m = grid(2, 2);
    type ResOf = Box<dyn Fn(usize) -> Res>;
    let cases: Vec<(&str, ResOf)> = vec![
        ("all_1x1", Box::new(|_| Res::new(0, 0))),
        ("strip_1x256", Box::new(|_| Res::new(0, 8))),
        ("strip_512x1", Box::new(|_| Res::new(9, 0))),
        (
            "strips_mixed",
            Box::new(|f| {
                if f % 2 == 0 {
                    Res::new(0, 8)
                } else {
                    Res::new(8, 0)
                }
            }),
        ),
        (
            "mix_1_and_256",
            Box::new(|f| {
                if f == 0 {
                    Res::new(0, 0)
                } else {
                    Res::new(8, 8)
                }
            }),
        ),
        (
            "ratio_2_8",
            Box::new(|f| {
                if f == 3 {
                    Res::new(8, 8)
                } else {
                    Res::new(0, 0)
                }
            }),
        ),
    ];
    for (name, res) in &cases {
        let p = write_case(&dir, name, &m, res.as_ref(), rgb8(), &smooth);
        expect_ok(name, None, &p, &mut failures);
    }
    report(failures);
}

#[test]
fn data_types_channels_and_alpha() {
    let dir = Scratch::new("robust-types");
    let mut failures = Vec::new();
    let m = grid(2, 1);
    // Alpha 0 over half of face 0, and 0 everywhere on face 1.
    let alpha = |f: usize, u: f32, _v: f32| if f == 1 || u < 0.5 { 0.0 } else { 0.8 };
    for dt in [DataType::U8, DataType::U16, DataType::Half, DataType::F32] {
        for nch in 1..=4usize {
            for a in [None, Some(0), Some(nch - 1)] {
                // nch 1 with alpha: an alpha-only texture (colour 0).
                let mut spec = TextureSpec::new(MeshType::Quad, dt, nch);
                spec.alpha_channel = a;
                let name = format!("{}_{nch}ch_alpha{a:?}", dt.name());
                let f = |fi: usize, u: f32, v: f32, c: usize| {
                    if Some(c) == a {
                        alpha(fi, u, v)
                    } else {
                        smooth(fi, u, v, c)
                    }
                };
                let p = write_case(&dir, &name, &m, &|_| Res::new(3, 2), spec, &f);
                expect_ok(&name, None, &p, &mut failures);
            }
        }
    }
    report(failures);
}

#[test]
fn nan_and_inf_texels() {
    let dir = Scratch::new("robust-nan");
    let mut failures = Vec::new();
    let m = grid(2, 2);
    for dt in [DataType::Half, DataType::F32] {
        for (a, nch) in [(None, 3), (Some(3), 4)] {
            let mut spec = TextureSpec::new(MeshType::Quad, dt, nch);
            spec.alpha_channel = a;
            let name = format!("nan_{}_{nch}", dt.name());
            let f = |fi: usize, u: f32, v: f32, c: usize| match (fi, (u * 8.0) as usize % 4) {
                (0, 0) => f32::NAN,
                (0, 1) => f32::INFINITY,
                (1, 2) => f32::NEG_INFINITY,
                (2, _) => f32::NAN, // a whole face of NaN
                _ => smooth(fi, u, v, c),
            };
            let p = write_case(&dir, &name, &m, &|_| Res::new(3, 3), spec, &f);
            expect_ok(&name, None, &p, &mut failures);
            // What the output holds: every stored value finite.
            let mut s = base_settings(None, &p, out_dir("nan"));
            s.runtimes = Runtime::per_face();
            let c = prepare(&s).unwrap();
            for arr in &c.encoded.arrays {
                for (l, level) in arr.levels.iter().enumerate() {
                    let b = arr.format.bytes();
                    for t in level.chunks_exact(b) {
                        let px = ptexpack::encode::load(arr.format, t);
                        assert!(
                            px.iter().all(|x| x.is_finite()),
                            "{name}: {} level {l} holds {px:?}",
                            arr.name
                        );
                    }
                }
            }
        }
    }
    report(failures);
}

#[test]
fn constant_regions_and_special_meshes() {
    let dir = Scratch::new("robust-const");
    let mut failures = Vec::new();
    // All constant (one value), constant in tiles (nbconstant regions), one isolated face.
    let g = grid(3, 3);
    let p = write_case(
        &dir,
        "all_const",
        &g,
        &|_| Res::new(4, 4),
        rgb8(),
        &|_, _, _, _| 0.3,
    );
    expect_ok("all_const", None, &p, &mut failures);
    let p = write_case(
        &dir,
        "tiles",
        &g,
        &|_| Res::new(2, 3),
        rgb8(),
        &|f, u, v, c| {
            if f < 5 {
                0.2 + 0.1 * c as f32
            } else {
                smooth(f, u, v, c)
            }
        },
    );
    expect_ok("tiles", None, &p, &mut failures);
    let p = write_case(
        &dir,
        "single",
        &grid(1, 1),
        &|_| Res::new(2, 2),
        rgb8(),
        &smooth,
    );
    expect_ok("single", None, &p, &mut failures);

    // Bow-tie: two quads sharing only vertex 2.
    let bow = Mesh::from_polygons(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 1.0, 0.0],
            [2.0, 2.0, 0.0],
            [1.0, 2.0, 0.0],
        ],
        &[vec![0, 1, 2, 3], vec![2, 4, 5, 6]],
    )
    .unwrap();
    let p = write_case(
        &dir,
        "bowtie",
        &bow,
        &|f| Res::new(f as i8 + 1, 2),
        rgb8(),
        &smooth,
    );
    expect_ok("bowtie", None, &p, &mut failures);

    // A degenerate quad (repeated vertex) next to a regular one, and a pentagon (subfaces).
    let deg = Mesh::from_polygons(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [-1.0, 0.5, 0.0],
        ],
        &[vec![0, 1, 2, 2], vec![1, 4, 5, 2], vec![0, 2, 3, 6, 6]],
    );
    if let Ok(deg) = deg {
        if Topology::quad(&deg).is_ok() {
            let p = write_case(
                &dir,
                "degenerate",
                &deg,
                &|_| Res::new(2, 2),
                rgb8(),
                &smooth,
            );
            expect_ok("degenerate", None, &p, &mut failures);
        }
    }

    // High valence: a fan of 64 quads around one vertex (catmark_pole64-like).
    let n = 64;
    let mut pos = vec![[0.0f32, 0.0, 0.0]];
    for k in 0..2 * n {
        let a = k as f32 * std::f32::consts::PI / n as f32;
        let r = if k % 2 == 0 { 1.0 } else { 1.2 };
        pos.push([r * a.cos(), r * a.sin(), 0.0]);
    }
    let polys: Vec<Vec<u32>> = (0..n)
        .map(|i| {
            let b = 1 + 2 * i as u32;
            vec![0, b, b + 1, 1 + ((2 * i as u32 + 2) % (2 * n as u32))]
        })
        .collect();
    let fan = Mesh::from_polygons(pos, &polys).unwrap();
    let p = write_case(
        &dir,
        "pole64",
        &fan,
        &|f| Res::new((f % 3) as i8, 2),
        rgb8(),
        &smooth,
    );
    expect_ok("pole64", None, &p, &mut failures);

    if shared_fixtures("the OpenSubdiv pole mesh case").is_some() {
        // catmark_pole8.obj (triangles → subfaces) with its own .ptx.
        let obj = shared().join("meshes/opensubdiv/catmark_pole8.obj");
        let m = mesh::load(&obj).unwrap();
        let p = write_case(
            &dir,
            "pole8",
            &m,
            &|f| Res::new((f % 2) as i8 + 1, 2),
            rgb8(),
            &smooth,
        );
        expect_ok("pole8", Some(&obj), &p, &mut failures);
    }
    report(failures);
}

#[test]
fn shared_fixtures_with_edits_and_subfaces() {
    if shared_fixtures("converts every reference-library fixture").is_none() {
        return;
    }
    let mut failures = Vec::new();
    let gen = shared().join("ptex/generated");
    let dis = shared().join("ptex/disney");
    for (mesh, ptx) in [
        (gen.join("grid5.obj"), gen.join("grid5_edits_rgb8.ptx")),
        (gen.join("house.obj"), gen.join("house_subfaces_rgb8.ptx")),
        (
            gen.join("pyramid.obj"),
            gen.join("pyramid_subfaces_rgb8.ptx"),
        ),
        (gen.join("cube.obj"), gen.join("cube_rgba_f32.ptx")),
        (gen.join("cube.obj"), gen.join("cube_tanvec_f32.ptx")),
        (
            dis.join("pentagon/pentagon.obj"),
            dis.join("pentagon/pentagon.ptx"),
        ),
        (
            dis.join("nonquad/nonquad.obj"),
            dis.join("nonquad/nonquad.ptx"),
        ),
        (
            dis.join("holeycube/holeycube.obj"),
            dis.join("holeycube/holeycube.ptx"),
        ),
    ] {
        let tag = ptx.file_stem().unwrap().to_string_lossy().to_string();
        expect_ok(&tag, Some(&mesh), &ptx, &mut failures);
    }
    report(failures);
}

#[test]
fn triangle_meshes_are_a_clear_error() {
    if shared_fixtures("the triangle-mesh textures are reference files").is_none() {
        return;
    }
    let gen = shared().join("ptex/generated");
    for (mesh, ptx) in [
        (
            Some(gen.join("icosphere.obj")),
            gen.join("icosphere_tri_rgb8.ptx"),
        ),
        (None, gen.join("icosphere_tri_rgb8.ptx")),
        (None, shared().join("ptex/disney/triangle/triangle.ptx")),
        (None, shared().join("ptex/malformed/triangle.ptx")),
    ] {
        let out = out_dir("tri");
        let s = base_settings(mesh.as_deref(), &ptx, out.clone());
        let e = guarded(&s)
            .unwrap_or_else(|p| panic!("{}: panic {p}", ptx.display()))
            .expect_err("a triangle mesh must be refused");
        assert!(e.contains("triangle"), "{}: {e}", ptx.display());
        assert!(
            e.contains(&*ptx.file_name().unwrap().to_string_lossy()),
            "{e}"
        );
        assert!(!out.exists());
    }
}

#[test]
fn malformed_files_never_panic() {
    if shared_fixtures("the malformed files are reference fixtures").is_none() {
        return;
    }
    let mut failures = Vec::new();
    let dir = shared().join("ptex/malformed");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ptx"))
        .collect();
    names.sort();
    for p in &names {
        expect_no_panic(
            &p.file_name().unwrap().to_string_lossy(),
            None,
            p,
            &mut failures,
        );
    }

    // Truncated and byte-flipped copies of real fixtures (mesh from the meta data, and with
    // the mesh file).
    let work = Scratch::new("robust-malformed");
    let gen = shared().join("ptex/generated");
    for (mesh, src) in [
        (
            None,
            testkit::fixtures::workspace_root().join("fixtures/example/cube.ptx"),
        ),
        (
            Some(gen.join("house.obj")),
            gen.join("house_subfaces_rgb8.ptx"),
        ),
        (Some(gen.join("cube.obj")), gen.join("cube_rgba_f16.ptx")),
    ] {
        let bytes = std::fs::read(&src).unwrap();
        let stem = src.file_stem().unwrap().to_string_lossy().to_string();
        let n = bytes.len();
        for len in [0, 63, 64, 100, n / 4, n / 2, n - 100, n - 1] {
            let p = work.join(format!("{stem}-trunc{len}.ptx"));
            std::fs::write(&p, &bytes[..len]).unwrap();
            expect_no_panic(
                &format!("{stem} truncated to {len}"),
                mesh.as_deref(),
                &p,
                &mut failures,
            );
        }
        // xorshift, fixed seed: flip 1..4 bytes anywhere (header, face infos, data, meta).
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for k in 0..40 {
            let mut b = bytes.clone();
            let flips = 1 + next() % 4;
            let mut at = Vec::new();
            for _ in 0..flips {
                // Half the flips in the first 256 bytes (header and face infos).
                let pos = if next() % 2 == 0 {
                    next() as usize % 256.min(n)
                } else {
                    next() as usize % n
                };
                b[pos] ^= 1 << (next() % 8);
                at.push(pos);
            }
            let p = work.join(format!("{stem}-flip{k}.ptx"));
            std::fs::write(&p, &b).unwrap();
            expect_no_panic(
                &format!("{stem} flipped at {at:?}"),
                mesh.as_deref(),
                &p,
                &mut failures,
            );
        }
    }
    report(failures);
}

#[test]
fn odd_meshes_from_meta_data() {
    let dir = Scratch::new("robust-meta");
    let mut failures = Vec::new();
    // Huge and tiny vertex positions (texel density and normals from them; non-finite ones
    // are refused by the mesh stage).
    for (name, scale) in [("huge", 1e38f32), ("tiny", 1e-38), ("zero", 0.0)] {
        let g = grid(2, 1);
        let pos: Vec<[f32; 3]> = g.positions().iter().map(|p| p.map(|x| x * scale)).collect();
        let polys: Vec<Vec<u32>> = g.polygons().map(|p| p.to_vec()).collect();
        let m = Mesh::from_polygons(pos, &polys).unwrap();
        let p = write_case(&dir, name, &m, &|_| Res::new(3, 3), rgb8(), &smooth);
        expect_ok(name, None, &p, &mut failures);
    }
    report(failures);
}

#[test]
fn longest_strips() {
    // 2^15 × 1 is the longest face Ptex allows: the naive atlas's square pages would need
    // 2^30 texels, so that runtime refuses it by name (at the plan, before any encoding).
    let dir = Scratch::new("robust-strip");
    let m = grid(2, 1);
    let strip = |l: i8| {
        move |f: usize| {
            if f == 0 {
                Res::new(l, 0)
            } else {
                Res::new(0, l)
            }
        }
    };
    let p = write_case(&dir, "strip15", &m, &strip(15), rgb8(), &smooth);
    let out = out_dir("strip");
    let mut s = base_settings(None, &p, out.clone());
    let e = guarded(&s).unwrap().expect_err("naive page of 2^30 texels");
    assert!(e.contains("strip15.ptx") && e.contains("face 0"), "{e}");
    assert!(!out.exists());
    // The other runtimes take long strips (2^13 here: the ghost texels across the 1-texel
    // side average the whole neighbour, quadratic in the strip length).
    let p = write_case(&dir, "strip13", &m, &strip(13), rgb8(), &smooth);
    s.ptex = p;
    s.runtimes.retain(|&r| r != Runtime::Naive);
    s.mip_levels = Some(3);
    guarded(&s).unwrap().unwrap();
    check_files(&out, true).unwrap();
    check_continuity(&s).unwrap();
    let _ = std::fs::remove_dir_all(&out);
}

/// The long-strip asset (2^15 × 1 beside 1 × 2^15: each of the tall face's 2^15 ghosts along
/// the shared edge spans the whole wide face) converts with every runtime that can hold it
/// (naive only under --max-res: a 2^15-wide face needs a 2^15² page), its files agree with the
/// manifest, and the discard level 0 is continuous across the seam. Its timing is
/// `ptexpack bench strips`.
#[test]
fn long_strips() {
    let dir = Scratch::new("robust-strips");
    let ptx = dir.join("strips15.ptx");
    ptexpack::input::synth::write_strip_asset(&ptx, 15).unwrap();
    let mut failures = Vec::new();
    let all_but_naive: Vec<Runtime> = Runtime::per_face()
        .into_iter()
        .filter(|&r| r != Runtime::Naive)
        .collect();
    for (runtimes, max_res) in [(all_but_naive, None), (Runtime::per_face(), Some(1 << 10))] {
        let out = out_dir("strips");
        let mut s = base_settings(None, &ptx, out.clone());
        s.runtimes = runtimes;
        s.max_res = max_res;
        let what = format!("strips (max-res {max_res:?})");
        match guarded(&s) {
            Err(p) => failures.push(format!("{what}: PANIC {p}")),
            Ok(Err(e)) => failures.push(format!("{what}: error {e}")),
            Ok(Ok(())) => {
                if let Err(e) = check_files(&out, true) {
                    failures.push(format!("{what}: {e}"));
                }
                if let Err(e) = check_continuity(&s) {
                    failures.push(format!("{what}: {e}"));
                }
            }
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    report(failures);
}
