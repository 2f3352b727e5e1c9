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
