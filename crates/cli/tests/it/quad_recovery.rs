//! Quad recovery against a .ptx, through `ptexpack check` and the converter's face set: the
//! triangulated teapot (GLB, written here from the quads) recovers teapot.ptx's adjacency; an
//! icosphere's triangles all stay triangles (3 subfaces each), and a .ptx made from the
//! icosphere's OBJ passes `check` against its GLB; a .ptx authored on a glTF's triangles still
//! matches it; where recovery cannot reproduce a .ptx the error says so and points to the OBJ.
//! (Recovery itself: crates/mesh/tests/it/quad_recovery.rs.)

use std::path::Path;

use mesh::{self, quads, Mesh, Topology};
use ptex::format::{DataType, MeshType, Res};
use ptex::write::{write_ptex, FaceInput, TextureSpec};
use testkit::{fixtures, model, Scratch};

use crate::exe;

/// A constant-colour .ptx on `mesh`'s quad-mesh Ptex faces, with its meta keys.
fn write_constant_ptx(path: &Path, mesh: &Mesh) {
    let topo = Topology::quad(mesh).unwrap();
    let faces: Vec<FaceInput> = topo
        .faces
        .iter()
        .map(|f| {
            let mut info = f.info;
            info.res = Res::new(1, 1);
            FaceInput::constant(info, vec![128u8, 64, 32])
        })
        .collect();
    let spec = TextureSpec::new(MeshType::Quad, DataType::U8, 3);
    write_ptex(path, &spec, &faces, &mesh.ptex_meta()).unwrap();
}

#[test]
fn teapot_gltf_recovers_the_ptx_adjacency() {
    let Some(shared) = fixtures::shared_fixtures("the teapot OBJ and .ptx") else {
        return;
    };
    let dir = shared.join("ptex/disney/teapot");
    let obj = mesh::load(&dir.join("teapot.obj")).unwrap();
    let s = Scratch::new("quads-teapot");
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    for p in obj.polygons() {
        let b = pos.len() as u32;
        pos.extend(p.iter().map(|&v| obj.positions()[v as usize]));
        tris.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
    }
    let glb = s.path().join("teapot.glb");
    model::write_glb(&glb, &pos, None, &tris, None);
    let ptx = dir.join("teapot.ptx");
    let out = exe().run([
        "check",
        glb.to_str().unwrap(),
        "--ptex",
        ptx.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("consistent (448 faces)"), "{stdout}");
    let r = quads::recover(&mesh::load(&glb).unwrap(), &Default::default());
    assert_eq!((r.quads, r.triangles), (448, 0));
    // And the converter's join of mesh and texels (what failed with "the mesh gives 2688 Ptex
    // faces, the file has 448" before recovery).
    let set =
        ptexpack::input::faceset::FaceSet::load(Some(&glb), &ptx).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(set.faces.len(), 448);
}

#[test]
fn icosphere_triangles_all_become_subfaces() {
    let s = Scratch::new("quads-ico");
    let (pos, tris) = model::icosphere();
    let glb = s.path().join("ico.glb");
    model::write_glb(&glb, &pos, None, &tris, None);
    let r = quads::recover(&mesh::load(&glb).unwrap(), &Default::default());
    assert_eq!((r.quads, r.triangles), (0, 80));
    // A .ptx made on the OBJ's triangles (3 subfaces each, no recovery for OBJ): `check`
    // passes against the GLB, which went through recovery.
    let polys: Vec<Vec<u32>> = tris.iter().map(|t| t.to_vec()).collect();
    let obj_mesh = Mesh::from_polygons(pos.clone(), &polys).unwrap();
    let ptx = s.path().join("ico.ptx");
    write_constant_ptx(&ptx, &obj_mesh);
    let out = exe().run([
        "check",
        glb.to_str().unwrap(),
        "--ptex",
        ptx.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("consistent (240 faces)"), "{stdout}");
}

#[test]
fn a_ptx_authored_on_the_triangles_still_matches_its_gltf() {
    // A .ptx made on the grid's triangles (3 subfaces each): recovery would pair them, so the
    // triangles as they are are tried too, and they match.
    let s = Scratch::new("quads-authored-tris");
    let g = model::grid(3);
    let (pos, _, tris) = g.triangulated(false);
    // The same triangles on the grid's shared vertices (the GLB's are welded on load).
    let polys: Vec<Vec<u32>> = g
        .polygons
        .iter()
        .flat_map(|q| [vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]])
        .collect();
    let ptx = s.path().join("tris.ptx");
    write_constant_ptx(
        &ptx,
        &Mesh::from_polygons(g.positions.clone(), &polys).unwrap(),
    );
    let glb = s.path().join("tris.glb");
    model::write_glb(&glb, &pos, None, &tris, None);
    assert_eq!(
        quads::recover(&mesh::load(&glb).unwrap(), &Default::default()).quads,
        9
    );
    let out = exe().run([
        "check",
        glb.to_str().unwrap(),
        "--ptex",
        ptx.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains("consistent (54 faces)"), "{stdout}");
    let set =
        ptexpack::input::faceset::FaceSet::load(Some(&glb), &ptx).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(set.faces.len(), 54);
}

#[test]
fn unrecoverable_gltf_says_so_and_suggests_the_obj() {
    let s = Scratch::new("quads-hint");
    // A quad grid's .ptx, but the GLB folds every quad along its diagonal (z alternates), so
    // no pair is near-planar and recovery leaves triangles.
    let g = model::grid(3);
    let quads = Mesh::from_polygons(g.positions.clone(), &g.polygons).unwrap();
    let ptx = s.path().join("grid.ptx");
    write_constant_ptx(&ptx, &quads);
    let mut folded = g.clone();
    for (k, p) in folded.positions.iter_mut().enumerate() {
        p[2] = if (k + k / 4) % 2 == 0 { 0.0 } else { 0.3 };
    }
    let (pos, _, tris) = folded.triangulated(false);
    let glb = s.path().join("grid.glb");
    model::write_glb(&glb, &pos, None, &tris, None);
    let err = ptexpack::input::faceset::FaceSet::load(Some(&glb), &ptx)
        .expect_err("the folded GLB cannot match")
        .to_string();
    assert!(err.contains("quad recovery paired them into"), "{err}");
    assert!(err.contains("does not reproduce the file's faces"), "{err}");
    assert!(err.contains("its OBJ"), "{err}");
    let out = exe().run([
        "check",
        glb.to_str().unwrap(),
        "--ptex",
        ptx.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("its OBJ"));
}

/// The whole tool chain on a triangulated glTF of a quad asset: `convert` joins it with its
/// .ptx through quad recovery, and `verify --asset OUT --ptex P.ptx --mesh it.glb` draws the
/// reference from the same mesh through the same loader (it used to take the triangles as
/// they are, 3 subfaces each, and refuse the asset). The .ptx has no mesh meta keys, so the
/// verifier's mesh is the glTF. Skips without a GPU adapter, except under `CI=true`.
#[cfg(feature = "verify")]
#[test]
fn triangulated_gltf_converts_and_verifies() {
    let gpu_ok = match verify::Gpu::new() {
        Ok(_) => true,
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true and no GPU adapter: {e}")
        }
        Err(e) => {
            eprintln!("skipped the verify step: no GPU adapter ({e})");
            false
        }
    };
    let s = Scratch::new("quads-verify");
    let g = model::grid(3);
    let quads = Mesh::from_polygons(g.positions.clone(), &g.polygons).unwrap();
    // One colour per face, so that the renders show which face is where.
    let topo = Topology::quad(&quads).unwrap();
    let texels: Vec<Vec<u8>> = (0..topo.faces.len())
        .map(|i| {
            [
                40 + 20 * i as u8,
                200 - 15 * i as u8,
                90 + 10 * (i % 3) as u8,
            ]
            .repeat(16)
        })
        .collect();
    let faces: Vec<FaceInput> = topo
        .faces
        .iter()
        .zip(&texels)
        .map(|(f, t)| {
            let mut info = f.info;
            info.res = Res::new(2, 2);
            FaceInput::texels(info, t)
        })
        .collect();
    let ptx = s.path().join("grid.ptx");
    let spec = TextureSpec::new(MeshType::Quad, DataType::U8, 3);
    write_ptex(&ptx, &spec, &faces, &[]).unwrap();
    let (pos, _, tris) = g.triangulated(false);
    let glb = s.path().join("grid.glb");
    model::write_glb(&glb, &pos, None, &tris, None);

    // The same quads as an OBJ: the ground truth the glTF's recovered quads must equal.
    let obj = s.path().join("grid.obj");
    std::fs::write(&obj, g.obj(None)).unwrap();

    let convert = |mesh: &Path, out: &str| {
        let out = s.path().join(out);
        let o = exe().run([
            "convert",
            mesh.to_str().unwrap(),
            "--ptex",
            ptx.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "-q",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let (out, out_obj) = (convert(&glb, "out"), convert(&obj, "out-obj"));
    let m = format::manifest::Manifest::read(&out).unwrap();
    assert_eq!(
        m.faces, 9,
        "the recovered quads, not 18 triangles' subfaces"
    );

    // The reference's own join of the same files: the OBJ's faces.
    let scene_faces = reference::asset::asset_faces(&ptx, Some(&glb)).unwrap();
    assert_eq!(
        scene_faces,
        reference::asset::asset_faces(&ptx, Some(&obj)).unwrap()
    );

    if !gpu_ok {
        return;
    }
    let verify = |out: &Path, mesh: Option<&Path>, report: &str| {
        let mut c = exe().command();
        c.env("NODEVICE_SELECT", "1")
            .args(["verify", "--views", "0", "--size", "32x32", "--spp", "2"])
            .args(["--msaa", "1", "--frames", "0", "--asset"])
            .arg(out)
            .arg("--ptex")
            .arg(&ptx)
            .arg("-o")
            .arg(s.path().join(report));
        if let Some(m) = mesh {
            c.arg("--mesh").arg(m);
        }
        c.output().expect("runs")
    };
    let runs = |report: &str| -> Vec<serde_json::Value> {
        let json: serde_json::Value = serde_json::from_slice(
            &std::fs::read(s.path().join(report).join("report.json")).unwrap(),
        )
        .unwrap();
        json["runs"].as_array().expect("runs").clone()
    };
    for (out, mesh, report) in [(&out, &glb, "report"), (&out_obj, &obj, "report-obj")] {
        let o = verify(out, Some(mesh), report);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let ok = |runs: Vec<serde_json::Value>| -> Vec<serde_json::Value> {
        runs.into_iter().filter(|r| r["status"] == "ok").collect()
    };
    let (got, want) = (ok(runs("report")), ok(runs("report-obj")));
    assert_eq!(got.len(), 1, "the default runtime (banded) at 1x: {got:?}");
    assert_eq!(want.len(), 1, "{want:?}");
    for (r, w) in got.iter().zip(&want) {
        assert_eq!(
            (r["nan"].as_u64(), r["inf"].as_u64()),
            (Some(0), Some(0)),
            "{r}"
        );
        assert!(r["mean"].as_f64().is_some_and(|e| e < 0.1), "{r}");
        // Drawn from the glTF, measured against a reference drawn from the glTF: the same
        // numbers as from the OBJ.
        for k in ["runtime", "mean", "p999", "pixels", "seam_pixels"] {
            assert_eq!(r[k], w[k], "{k}: {r} against the OBJ's {w}");
        }
    }
    // Without --mesh there is no mesh to draw: the .ptx carries none.
    let o = verify(&out, None, "report-no-mesh");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("grid.ptx") && err.contains("meta data"),
        "{err}"
    );
}
