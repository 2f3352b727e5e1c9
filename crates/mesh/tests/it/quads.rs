//! Quad recovery's own cases: both triangulations of a quad, a uv seam, folded and concave
//! pairs.

use mesh::quads::{recover, RecoverOptions};
use mesh::Mesh;

#[test]
fn both_triangulations_give_the_quad_back() {
    let pos = vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
    for tris in [[[0, 1, 2], [0, 2, 3]], [[0, 1, 3], [1, 2, 3]]] {
        let m =
            Mesh::from_polygons(pos.clone(), &tris.map(|t| t.to_vec())).expect("a valid test mesh");
        let r = recover(&m, &RecoverOptions::default());
        assert_eq!((r.quads, r.triangles), (1, 0));
        assert_eq!(r.mesh.polygon(0), &[0, 1, 2, 3]);
    }
}

#[test]
fn uv_seam_keeps_triangles_apart() {
    let pos = vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
    let m = Mesh::from_polygons(pos, &[vec![0, 1, 2], vec![0, 2, 3]]).expect("a valid test mesh");
    let uv = |u: f32, v: f32| Some([u, v]);
    let cont = vec![
        uv(0., 0.),
        uv(1., 0.),
        uv(1., 1.),
        uv(0., 0.),
        uv(1., 1.),
        uv(0., 1.),
    ];
    let mut seam = cont.clone();
    seam[4] = uv(0.5, 1.0); // vertex 2 has another uv in the second triangle
    let r = recover(
        &m.clone().with_corner_uvs(cont).expect("a valid test mesh"),
        &Default::default(),
    );
    assert_eq!(r.quads, 1);
    assert_eq!(
        r.mesh.polygon_uvs(0),
        vec![uv(0., 0.), uv(1., 0.), uv(1., 1.), uv(0., 1.)]
    );
    let r = recover(
        &m.with_corner_uvs(seam).expect("a valid test mesh"),
        &Default::default(),
    );
    assert_eq!((r.quads, r.triangles), (0, 2));
}

#[test]
fn a_folded_or_concave_pair_stays_triangles() {
    // Folded 90° along the diagonal: warp far over the limit.
    let folded = vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 0., 1.]];
    // A dart: vertex 3 pushed past the diagonal makes the quad concave.
    let dart = vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0.7, 0.3, 0.]];
    for pos in [folded, dart] {
        let m =
            Mesh::from_polygons(pos, &[vec![0, 1, 2], vec![0, 2, 3]]).expect("a valid test mesh");
        let r = recover(&m, &RecoverOptions::default());
        assert_eq!((r.quads, r.triangles), (0, 2));
    }
}
