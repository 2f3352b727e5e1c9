//! Quad recovery (src/quads.rs): a triangulated quad grid (GLB, written here from the quads)
//! gets every quad back, in the quads' order and corner order, so that its Ptex adjacency is
//! the quad mesh's, also when the triangles are scattered. The cases checked against a .ptx
//! with `ptexpack check` and the converter's face set are crates/cli/tests/it/quad_recovery.rs.

use mesh::{self, quads, Mesh, Topology};
use ptex::format::MeshType;
use testkit::{model, Scratch};

#[test]
fn triangulated_grid_recovers_every_quad_in_order() {
    let s = Scratch::new("quads-grid");
    let g = model::grid(6);
    let quads = Mesh::from_polygons(g.positions.clone(), &g.polygons).unwrap();
    let want = Topology::quad(&quads).unwrap().face_infos();
    // Both diagonal directions (alternating), with and without texture coordinates.
    for with_uv in [false, true] {
        let (pos, uv, tris) = g.triangulated(true);
        let path = s.path().join(format!("grid{with_uv}.glb"));
        model::write_glb(&path, &pos, with_uv.then_some(&uv[..]), &tris, None);
        let tri_mesh = mesh::load(&path).unwrap();
        assert_eq!(tri_mesh.polygon_count(), 72);
        let r = quads::recover(&tri_mesh, &Default::default());
        assert_eq!((r.quads, r.triangles), (36, 0), "uv {with_uv}");
        // Same polygons, corner for corner, by position (the GLB's vertices are renumbered).
        for (p, q) in g.polygons.iter().enumerate() {
            let got: Vec<[f32; 3]> = r
                .mesh
                .polygon(p)
                .iter()
                .map(|&v| r.mesh.positions()[v as usize])
                .collect();
            let exp: Vec<[f32; 3]> = q.iter().map(|&v| g.positions[v as usize]).collect();
            assert_eq!(got, exp, "polygon {p}");
        }
        let topo = Topology::quad(&mesh::load_for(&path, MeshType::Quad).unwrap()).unwrap();
        assert_eq!(topo.face_infos(), want, "uv {with_uv}");
    }
}

#[test]
fn grid_recovers_by_shape_alone_when_triangles_are_scattered() {
    // All first triangles, then all second ones: no quad's two triangles follow each other,
    // so only the shape ranks the pairs.
    let s = Scratch::new("quads-scattered");
    let g = model::grid(6);
    let (pos, _, tris) = g.triangulated(true);
    let scattered: Vec<[u32; 3]> = tris
        .iter()
        .step_by(2)
        .chain(tris.iter().skip(1).step_by(2))
        .copied()
        .collect();
    let path = s.path().join("scattered.glb");
    model::write_glb(&path, &pos, None, &scattered, None);
    let r = quads::recover(&mesh::load(&path).unwrap(), &Default::default());
    assert_eq!((r.quads, r.triangles), (36, 0));
    // Each recovered quad is a grid quad, its corner cycle the same (any start).
    let key = |q: Vec<[f32; 3]>| -> Vec<[u32; 3]> {
        let k: Vec<[u32; 3]> = q.iter().map(|p| p.map(f32::to_bits)).collect();
        (0..4)
            .map(|r| {
                let mut c = k.clone();
                c.rotate_left(r);
                c
            })
            .min()
            .unwrap()
    };
    let mut want: Vec<_> = g
        .polygons
        .iter()
        .map(|p| key(p.iter().map(|&v| g.positions[v as usize]).collect()))
        .collect();
    let mut got: Vec<_> = r
        .mesh
        .polygons()
        .map(|p| key(p.iter().map(|&v| r.mesh.positions()[v as usize]).collect()))
        .collect();
    want.sort();
    got.sort();
    assert_eq!(got, want);
}
