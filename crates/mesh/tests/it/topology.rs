//! Topology against the reference data: the generated meshes' expected adjacency and corners
//! (`*.mesh.json`), the adjacency stored in real .ptx files (`*.dump.json`) for their shipped
//! meshes and for the meshes in their standard meta data keys; the adjacency properties on all
//! of them; and the input validation of the OBJ and meta data paths.

use std::path::Path;

use mesh::obj::{load_obj, parse_obj};
use mesh::{
    BadEdgeKind, DegeneratePolicy, Mesh, MeshErrorKind, Topology, TopologyOptions, VertexKind,
};
use ptex::format::MeshType;
use serde_json::Value;

use crate::common::{assert_adjacency_properties, fixtures, read_json, shared_fixtures};

fn ints(v: &Value) -> Vec<i64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_i64().expect("int"))
        .collect()
}

fn mesh_type(name: &str) -> MeshType {
    match name {
        "triangle" => MeshType::Triangle,
        "quad" => MeshType::Quad,
        other => panic!("unknown meshtype {other}"),
    }
}

fn build(mesh: &Mesh, mesh_type: MeshType) -> Topology {
    let opts = TopologyOptions {
        mesh_type,
        ..Default::default()
    };
    Topology::build(mesh, &opts).unwrap_or_else(|e| panic!("{e}"))
}

/// Compares derived adjacency and subface flags with a dump's `faces`.
fn compare_with_dump(name: &str, t: &Topology, dump: &Value) -> usize {
    let faces = dump["faces"].as_array().expect("faces");
    assert_eq!(t.faces.len(), faces.len(), "{name}: face count");
    for (i, (ours, theirs)) in t.faces.iter().zip(faces).enumerate() {
        let adjfaces = ints(&theirs["adjfaces"]);
        let adjedges = ints(&theirs["adjedges"]);
        let ours_f: Vec<i64> = ours.info.adjfaces.iter().map(|&x| x as i64).collect();
        let ours_e: Vec<i64> = (0..4).map(|e| ours.info.adjedge(e) as i64).collect();
        assert_eq!(ours_f, adjfaces, "{name}: face {i} adjfaces");
        assert_eq!(ours_e, adjedges, "{name}: face {i} adjedges");
        assert_eq!(
            ours.info.is_subface(),
            theirs["subface"].as_bool().expect("subface"),
            "{name}: face {i} subface flag"
        );
        let byte = theirs["adjedges_byte"].as_u64().expect("adjedges_byte");
        assert_eq!(
            ours.info.adjedges as u64, byte,
            "{name}: face {i} adjedges byte"
        );
    }
    faces.len()
}

#[test]
fn generated_meshes_match_mesh_json() {
    if shared_fixtures("compares with the reference meshes and their JSON").is_none() {
        return;
    }
    let dir = fixtures().join("ptex/generated");
    let mut checked = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .expect("generated dir")
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    for json_path in entries
        .iter()
        .filter(|p| p.to_string_lossy().ends_with(".mesh.json"))
    {
        let name = json_path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .trim_end_matches(".mesh.json")
            .to_string();
        let expected = read_json(json_path);
        let mesh = load_obj(dir.join(format!("{name}.obj"))).unwrap_or_else(|e| panic!("{e}"));
        let t = build(&mesh, mesh_type(expected["meshtype"].as_str().unwrap()));
        assert_eq!(
            mesh.polygon_count() as i64,
            expected["npolys"].as_i64().unwrap(),
            "{name}"
        );
        assert_eq!(
            t.faces.len() as i64,
            expected["nptexfaces"].as_i64().unwrap(),
            "{name}"
        );
        let first: Vec<i64> = t.poly_first_ptex_face.iter().map(|&x| x as i64).collect();
        assert_eq!(
            first,
            ints(&expected["poly_first_ptex_face"]),
            "{name}: poly_first_ptex_face"
        );
        for (face, exp) in t
            .faces
            .iter()
            .zip(expected["ptex_faces"].as_array().unwrap())
        {
            let id = exp["id"].as_i64().unwrap();
            assert_eq!(
                face.polygon as i64,
                exp["poly"].as_i64().unwrap(),
                "{name} face {id}: poly"
            );
            let sub = exp["sub"].as_i64().unwrap();
            assert_eq!(
                face.subface.map_or(-1, |s| s as i64),
                sub,
                "{name} face {id}: sub"
            );
            assert_eq!(
                face.info.is_subface(),
                sub >= 0,
                "{name} face {id}: subface flag"
            );
            let adjfaces: Vec<i64> = face.info.adjfaces.iter().map(|&x| x as i64).collect();
            let adjedges: Vec<i64> = (0..4).map(|e| face.info.adjedge(e) as i64).collect();
            assert_eq!(
                adjfaces,
                ints(&exp["expected_adjfaces"]),
                "{name} face {id}: adjfaces"
            );
            assert_eq!(
                adjedges,
                ints(&exp["expected_adjedges"]),
                "{name} face {id}: adjedges"
            );
            for (k, c) in exp["corners"].as_array().unwrap().iter().enumerate() {
                for (axis, x) in c.as_array().unwrap().iter().enumerate() {
                    let want = x.as_f64().unwrap();
                    let got = face.corners[k][axis] as f64;
                    assert!(
                        (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                        "{name} face {id} corner {k}: {got} vs {want}"
                    );
                }
            }
        }
        assert_adjacency_properties(&name, &t);
        checked += 1;
    }
    assert_eq!(checked, 6, "cube, grid3, grid5, house, icosphere, pyramid");
}

/// The shipped meshes of the real files, with the dumps they belong to.
const SHIPPED: &[(&str, &[&str])] = &[
    (
        "disney/envcube/envcube.obj",
        &[
            "disney/envcube/envcube.dump.json",
            "disney/envcube/hdrenv.dump.json",
        ],
    ),
    (
        "disney/holeycube/holeycube.obj",
        &["disney/holeycube/holeycube.dump.json"],
    ),
    (
        "disney/holeycube/holeycube.from_metadata.obj",
        &["disney/holeycube/holeycube.dump.json"],
    ),
    (
        "disney/nonquad/nonquad.obj",
        &["disney/nonquad/nonquad.dump.json"],
    ),
    (
        "disney/nonquad/nonquad.from_metadata.obj",
        &["disney/nonquad/nonquad.dump.json"],
    ),
    (
        "disney/pentagon/pentagon.obj",
        &["disney/pentagon/pentagon.dump.json"],
    ),
    (
        "disney/pentagon/pentagon.from_metadata.obj",
        &["disney/pentagon/pentagon.dump.json"],
    ),
    (
        "disney/teapot/teapot.obj",
        &["disney/teapot/teapot.dump.json"],
    ),
    (
        "disney/teapot/teapot.from_metadata.obj",
        &["disney/teapot/teapot.dump.json"],
    ),
    (
        "disney/triangle/triangle.obj",
        &["disney/triangle/triangle.dump.json"],
    ),
    (
        "openusd/imaging__hdSt__testHdStPtexTetrahedron__tetrahedron.obj",
        &["openusd/imaging__hdSt__testHdStPtexTetrahedron__tetrahedron.dump.json"],
    ),
    (
        "openusd/imaging__hdSt__testHdStPtexTetrahedron__tetrahedron_quads.obj",
        &["openusd/imaging__hdSt__testHdStPtexTetrahedron__tetrahedron_quads.dump.json"],
    ),
    (
        "openusd/imaging__hdSt__testHdStPtex__test.from_metadata.obj",
        &["openusd/imaging__hdSt__testHdStPtex__test.dump.json"],
    ),
    (
        "openusd/usdImaging__usdImagingGL__testUsdImagingGLInstancing__test.from_metadata.obj",
        &["openusd/usdImaging__usdImagingGL__testUsdImagingGLInstancing__test.dump.json"],
    ),
];

#[test]
fn shipped_meshes_match_ptx_adjacency() {
    if shared_fixtures("compares with the adjacency of reference .ptx dumps").is_none() {
        return;
    }
    let root = fixtures().join("ptex");
    let mut faces = 0;
    let mut pairs = 0;
    for (obj, dumps) in SHIPPED {
        let mesh = load_obj(root.join(obj)).unwrap_or_else(|e| panic!("{e}"));
        for dump_name in *dumps {
            let dump = read_json(&root.join(dump_name));
            let mt = if dump["header"]["meshtype"].as_u64() == Some(0) {
                MeshType::Triangle
            } else {
                MeshType::Quad
            };
            let t = build(&mesh, mt);
            faces += compare_with_dump(&format!("{obj} vs {dump_name}"), &t, &dump);
            assert_adjacency_properties(obj, &t);
            pairs += 1;
        }
    }
    assert_eq!(pairs, 15);
    assert!(faces > 900, "{faces}");
}

fn meta_values(dump: &Value, key: &str) -> Option<Vec<f64>> {
    let item = dump["metadata"]
        .as_array()?
        .iter()
        .find(|m| m["key"] == key)?;
    Some(
        item["values"]
            .as_array()?
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect(),
    )
}

fn dumps() -> Vec<std::path::PathBuf> {
    let root = fixtures().join("ptex");
    let mut out = Vec::new();
    for dir in [
        "generated",
        "openusd",
        "disney/envcube",
        "disney/holeycube",
        "disney/nonquad",
        "disney/pentagon",
        "disney/teapot",
        "disney/triangle",
    ] {
        for e in std::fs::read_dir(root.join(dir)).expect("dir").flatten() {
            if e.path().to_string_lossy().ends_with(".dump.json") {
                out.push(e.path());
            }
        }
    }
    out.sort();
    out
}

/// Every dump with the standard meta keys: the mesh rebuilt from them reproduces the file's
/// adjacency. The `_force_quads` file is the triangle file with its meshtype word flipped
/// (fixtures SOURCE.md): its stored adjacency is the triangle one, so it is derived as a
/// triangle mesh (as a quad mesh its 4 triangles would be 12 subfaces, not its 4 faces).
#[test]
fn meta_data_meshes_match_ptx_adjacency() {
    if shared_fixtures("compares with the meta-data meshes of reference dumps").is_none() {
        return;
    }
    let mut checked = 0;
    for path in dumps() {
        let dump = read_json(&path);
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (Some(counts), Some(indices), Some(positions)) = (
            meta_values(&dump, "PtexFaceVertCounts"),
            meta_values(&dump, "PtexFaceVertIndices"),
            meta_values(&dump, "PtexVertPositions"),
        ) else {
            continue;
        };
        let counts: Vec<i32> = counts.iter().map(|&x| x as i32).collect();
        let indices: Vec<i32> = indices.iter().map(|&x| x as i32).collect();
        let positions: Vec<f32> = positions.iter().map(|&x| x as f32).collect();
        let mesh = Mesh::from_ptex_meta(&counts, &indices, &positions)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut mt = if dump["header"]["meshtype"].as_u64() == Some(0) {
            MeshType::Triangle
        } else {
            MeshType::Quad
        };
        if name.contains("_force_quads") {
            assert_eq!(build(&mesh, MeshType::Quad).faces.len(), 12);
            mt = MeshType::Triangle;
        }
        let t = build(&mesh, mt);
        compare_with_dump(&name, &t, &dump);
        assert_adjacency_properties(&name, &t);
        checked += 1;
    }
    // 11 generated files with meta data (wtest has none), 5 OpenUSD, 4 Disney.
    assert_eq!(checked, 20);
}

/// The `from_metadata.obj` files are the meta data meshes written out: same positions (to
/// the 9 printed digits), same polygons.
#[test]
fn from_metadata_obj_equals_meta_keys() {
    if shared_fixtures("compares reference .obj files with their dumps").is_none() {
        return;
    }
    let root = fixtures().join("ptex");
    for (obj, dumps) in SHIPPED.iter().filter(|(o, _)| o.contains("from_metadata")) {
        let from_obj = load_obj(root.join(obj)).unwrap_or_else(|e| panic!("{e}"));
        let dump = read_json(&root.join(dumps[0]));
        let counts: Vec<i32> = meta_values(&dump, "PtexFaceVertCounts")
            .unwrap()
            .iter()
            .map(|&x| x as i32)
            .collect();
        let indices: Vec<i32> = meta_values(&dump, "PtexFaceVertIndices")
            .unwrap()
            .iter()
            .map(|&x| x as i32)
            .collect();
        let positions: Vec<f32> = meta_values(&dump, "PtexVertPositions")
            .unwrap()
            .iter()
            .map(|&x| x as f32)
            .collect();
        let from_meta = Mesh::from_ptex_meta(&counts, &indices, &positions).unwrap();
        assert_eq!(
            from_obj.face_vertex_counts(),
            from_meta.face_vertex_counts(),
            "{obj}"
        );
        assert_eq!(
            from_obj.face_vertex_indices(),
            from_meta.face_vertex_indices(),
            "{obj}"
        );
        assert_eq!(from_obj.positions(), from_meta.positions(), "{obj}");
    }
}

/// `house_subfaces.obj` / `pyramid_subfaces.obj` hold one quad per Ptex face with its corners
/// in uv order (unshared vertices, so no adjacency to derive): they must be our corners.
#[test]
fn subface_corners_match_the_subfaces_objs() {
    if shared_fixtures("compares with the reference subface .obj files").is_none() {
        return;
    }
    for name in ["house", "pyramid"] {
        let dir = fixtures().join("ptex/generated");
        let t = Topology::quad(&load_obj(dir.join(format!("{name}.obj"))).unwrap()).unwrap();
        let quads = load_obj(dir.join(format!("{name}_subfaces.obj"))).unwrap();
        assert_eq!(quads.polygon_count(), t.faces.len(), "{name}");
        for (i, face) in t.faces.iter().enumerate() {
            for (k, &v) in quads.polygon(i).iter().enumerate() {
                let want = quads.positions()[v as usize];
                for axis in 0..3 {
                    let d = (face.corners[k][axis] - want[axis]).abs();
                    assert!(
                        d <= 1e-6,
                        "{name} face {i} corner {k}: {:?} vs {want:?}",
                        face.corners[k]
                    );
                }
            }
        }
    }
}

#[test]
fn house_subfaces_follow_section_15_2() {
    if shared_fixtures("reads the reference house mesh").is_none() {
        return;
    }
    // House: poly 0 is the floor quad, polys 1 and 2 the pentagon gables (faces 1-5, 6-10).
    let mesh = load_obj(fixtures().join("ptex/generated/house.obj")).unwrap();
    let t = Topology::quad(&mesh).unwrap();
    assert_eq!(t.poly_first_ptex_face, [0, 1, 6, 11, 12, 13, 14]);
    // Quad 0 edge 3 borders pentagon 1 edge j = 0: it records G.sub[(j+1)%5] = face 2, edge 3.
    assert_eq!(
        (t.faces[0].info.adjfaces[3], t.faces[0].info.adjedge(3)),
        (2, 3)
    );
    // ... and the other half is G.sub[j] = face 1, edge 0, reached across face 2's edge 2.
    assert_eq!(
        (t.faces[2].info.adjfaces[2], t.faces[2].info.adjedge(2)),
        (1, 1)
    );
    assert_eq!(
        (t.faces[1].info.adjfaces[0], t.faces[1].info.adjedge(0)),
        (0, 3)
    );
    for f in 1..=10 {
        assert!(t.faces[f].info.is_subface());
    }
    let text = t.to_string();
    assert!(text.contains("15 Ptex faces"), "{text}");
}

#[test]
fn catmark_car_derives_every_face() {
    if shared_fixtures("reads the OpenSubdiv car mesh").is_none() {
        return;
    }
    let path = fixtures().join("meshes/opensubdiv/catmark_car.obj");
    let mesh = load_obj(&path).unwrap();
    let t = Topology::quad(&mesh).unwrap();
    assert_eq!(t.faces.len(), 1575);
}

// ---- OBJ input ---------------------------------------------------------------------------

#[test]
fn obj_keeps_file_vertex_numbers_across_groups() {
    // Two quads in different groups and materials sharing the edge 2–3 (1-based), an unused
    // vertex 7 and negative (relative) indices.
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nv 9 9 9\n\
                vt 0 0\nvn 0 0 1\no a\ng left\nusemtl red\nf 1/1/1 2/1/1 3/1/1 4/1/1\n\
                g right\nusemtl blue\ns 1\nf 2//1 -3//1 -2//1 3//1\nl 1 2 3\n";
    let mesh = parse_obj(text.as_bytes()).unwrap();
    assert_eq!(mesh.vertex_count(), 7);
    assert_eq!(mesh.polygon(0), [0, 1, 2, 3]);
    assert_eq!(mesh.polygon(1), [1, 4, 5, 2]);
    assert_eq!(mesh.positions()[6], [9.0, 9.0, 9.0]);
    let t = Topology::quad(&mesh).unwrap();
    assert_eq!(
        (t.faces[0].info.adjfaces[1], t.faces[0].info.adjedge(1)),
        (1, 3)
    );
    assert_eq!(
        (t.faces[1].info.adjfaces[3], t.faces[1].info.adjedge(3)),
        (0, 1)
    );
    assert_eq!(t.analysis.stats.unused_vertices, 1);
    assert_eq!(t.analysis.vertex_kind[6], VertexKind::Unused);
}

#[test]
fn obj_keeps_ngons_and_order() {
    let text = "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nv 3 0 0\nf 1 2 3 4 5\nf 2 6 3\n";
    let mesh = parse_obj(text.as_bytes()).unwrap();
    assert_eq!(mesh.face_vertex_counts(), [5, 3]);
    let t = Topology::quad(&mesh).unwrap();
    assert_eq!(t.faces.len(), 8);
    assert_eq!(t.poly_first_ptex_face, [0, 5]);
    assert_adjacency_properties("pentagon+triangle", &t);
}

#[test]
fn obj_errors_are_errors_not_panics() {
    let cases: &[(&str, &str)] = &[
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 4\n", "out of bounds"),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", "polygon 0 has 2 vertices"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 0\n", "out of bounds"),
        ("v 0 0 zero\n", "position"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 x\n", "face"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf -9 1 2\n", "out of bounds"),
        (
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 99999999999999999999\n",
            "face",
        ),
        ("v 0 0 0 0\n", "scaling"),
        ("v nan 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", "not finite"),
        ("f\n", "polygon 0 has 0 vertices"),
    ];
    for (text, needle) in cases {
        let err = parse_obj(text.as_bytes()).expect_err(text).to_string();
        assert!(err.to_lowercase().contains(needle), "{text:?}: {err}");
    }
    // Binary noise and an empty file.
    let noise: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    let _ = parse_obj(&noise);
    assert_eq!(parse_obj(b"").unwrap().polygon_count(), 0);
    let err = load_obj("/nonexistent/x.obj").unwrap_err().to_string();
    assert!(err.starts_with("/nonexistent/x.obj: cannot read"), "{err}");
}

// ---- meta data input ---------------------------------------------------------------------

#[test]
fn meta_data_is_validated() {
    let pos = [0.0f32, 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.];
    assert!(Mesh::from_ptex_meta(&[4], &[0, 1, 2, 3], &pos).is_ok());
    type Case<'a> = (&'a [i32], &'a [i32], &'a [f32], &'a str);
    let cases: &[Case] = &[
        (&[4], &[0, 1, 2, 3], &pos[..11], "not a multiple of 3"),
        (&[2], &[0, 1], &pos, "PtexFaceVertCounts[0] = 2"),
        (&[-4], &[0, 1, 2, 3], &pos, "PtexFaceVertCounts[0] = -4"),
        (&[4, 3], &[0, 1, 2, 3], &pos, "sum to 7"),
        (&[3], &[0, 1, 2, 3], &pos, "sum to 3"),
        (
            &[3, 3],
            &[0, 1, 2, 0, 2, 4],
            &pos,
            "PtexFaceVertIndices[5] = 4 (polygon 1, corner 2)",
        ),
        (&[3], &[0, -1, 2], &pos, "PtexFaceVertIndices[1] = -1"),
        (&[i32::MAX, i32::MAX, 4], &[0, 1, 2, 3], &pos, "sum to"),
    ];
    for (counts, indices, positions, needle) in cases {
        let err = Mesh::from_ptex_meta(counts, indices, positions)
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{err}");
    }
}

// ---- topology errors and repairs ----------------------------------------------------------

fn grid_positions(n: usize) -> Vec<[f32; 3]> {
    (0..n)
        .map(|i| [i as f32, (i * i % 7) as f32, 0.0])
        .collect()
}

#[test]
fn non_manifold_edges_are_refused_with_polygons_and_vertices() {
    // Three quads on the edge 0–1.
    let m = Mesh::from_polygons(
        grid_positions(8),
        &[vec![0, 1, 2, 3], vec![1, 0, 4, 5], vec![0, 1, 6, 7]],
    )
    .unwrap();
    let err = Topology::quad(&m.with_source("fan.obj")).unwrap_err();
    let MeshErrorKind::NonManifoldEdges(edges) = &err.kind else {
        panic!("{err}")
    };
    assert_eq!(edges.len(), 1);
    assert_eq!(edges[0].vertices, [0, 1]);
    assert_eq!(edges[0].polygons, [0, 1, 2]);
    assert_eq!(edges[0].kind, BadEdgeKind::OverUsed);
    let msg = err.to_string();
    assert!(msg.starts_with("fan.obj: 1 non-manifold edge"), "{msg}");
    assert!(
        msg.contains("edge 0–1 is used by 3 polygons (0, 1, 2)"),
        "{msg}"
    );

    // Two quads sharing edge 1–2 in the same direction.
    let m = Mesh::from_polygons(grid_positions(6), &[vec![0, 1, 2, 3], vec![4, 1, 2, 5]]).unwrap();
    let err = Topology::quad(&m).unwrap_err().to_string();
    assert!(
        err.contains("edge 1–2 is used in the same direction by polygons 0, 1"),
        "{err}"
    );
}

#[test]
fn degenerate_polygons_kept_reported_or_refused() {
    // Quad 1 repeats vertex 5: kept as one Ptex face, no neighbour across the collapsed edge.
    let m = Mesh::from_polygons(grid_positions(6), &[vec![0, 1, 2, 3], vec![3, 2, 5, 5]]).unwrap();
    let t = Topology::quad(&m).unwrap();
    assert_eq!(t.faces.len(), 2);
    assert_eq!(t.kept_degenerate().len(), 1);
    assert_eq!(t.kept_degenerate()[0].polygon, 1);
    assert_eq!(t.faces[1].info.adjfaces, [0, -1, -1, -1]);
    assert!(
        t.to_string().contains("1 polygon with a collapsed edge"),
        "{t}"
    );
    let reject = TopologyOptions {
        degenerate: DegeneratePolicy::Reject,
        ..Default::default()
    };
    let err = Topology::build(&m, &reject).unwrap_err().to_string();
    assert!(
        err.contains("polygon 1 (vertices 3, 2, 5, 5) repeats a vertex"),
        "{err}"
    );

    // Fewer than 3 distinct vertices: never usable.
    let m = Mesh::from_polygons(grid_positions(4), &[vec![0, 1, 2], vec![3, 3, 1, 1]]).unwrap();
    let err = Topology::quad(&m).unwrap_err().to_string();
    assert!(
        err.contains("polygon 1 (vertices 3, 3, 1, 1) has fewer than 3 distinct vertices"),
        "{err}"
    );
}

#[test]
fn triangle_mesh_type_needs_triangles() {
    let m = Mesh::from_polygons(grid_positions(5), &[vec![0, 1, 2], vec![0, 2, 3, 4]]).unwrap();
    let err = Topology::triangle(&m).unwrap_err().to_string();
    assert!(err.contains("polygon 1 has 4 vertices"), "{err}");
}

#[test]
fn mesh_constructor_validates() {
    let e = Mesh::new(grid_positions(3), vec![3], vec![0, 1, 3])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("polygon 0, corner 2: vertex index 3 is out of range (3 vertices)"),
        "{e}"
    );
    let e = Mesh::new(grid_positions(3), vec![3, 3], vec![0, 1, 2])
        .unwrap_err()
        .to_string();
    assert!(e.contains("sum to"), "{e}");
    let e = Mesh::new(grid_positions(3), vec![u32::MAX, 3], vec![0, 1, 2])
        .unwrap_err()
        .to_string();
    assert!(e.contains("sum to"), "{e}");
    let e = Mesh::new(vec![[f32::INFINITY, 0.0, 0.0]], vec![], vec![])
        .unwrap_err()
        .to_string();
    assert!(e.contains("vertex 0"), "{e}");
}

#[test]
fn bow_tie_vertex_is_non_manifold_but_usable() {
    // Two triangles touching at vertex 0 only.
    let m = Mesh::from_polygons(grid_positions(5), &[vec![0, 1, 2], vec![0, 3, 4]]).unwrap();
    let t = Topology::quad(&m).unwrap();
    assert_eq!(t.analysis.vertex_kind[0], VertexKind::NonManifold);
    assert_eq!(t.analysis.stats.non_manifold_vertices, 1);
    assert_eq!(t.analysis.stats.components, 1);
    assert!(t.to_string().contains("1 non-manifold vertex: 0"), "{t}");
}

#[test]
fn info_summary_reads_well() {
    if shared_fixtures("summarises the OpenSubdiv non-quad mesh").is_none() {
        return;
    }
    let path = fixtures().join("meshes/opensubdiv/catmark_nonquads.obj");
    let t = Topology::quad(&load_obj(&path).unwrap()).unwrap();
    let s = t.to_string();
    for needle in [
        "catmark_nonquads.obj",
        "vertices      33 (0 unused)",
        "polygons      17: 7 quads, 7 triangles, 3 other (5-gon ×1, 6-gon ×2)",
        "edges",
        "26 on the boundary",
        "components    4",
        "problems      none",
    ] {
        assert!(s.contains(needle), "{needle:?} missing in\n{s}");
    }
    assert!(Path::new(&path).exists());
}
