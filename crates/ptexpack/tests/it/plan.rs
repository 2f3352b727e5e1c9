//! Budgeting (DESIGN §6): the texel-density cap from each face's edge lengths, constant faces to
//! 1×1, mip chains only as far as asked, and the savings each step reports.

use ptexpack::settings::Runtime;

use crate::common::*;

fn example(name: &str) -> std::path::PathBuf {
    testkit::fixtures::workspace_root()
        .join("fixtures/example")
        .join(name)
}

#[test]
fn texel_density_caps_by_world_size() {
    // The example cube has unit edges: 8 texels per unit allows 8 texels per side.
    let mut s = settings(
        Some(example("cube.obj")),
        example("cube.ptx"),
        &[Runtime::Discard],
    );
    s.texel_density = Some(8.0);
    let c = run(&s);
    for (f, p) in c.plan.faces.iter().enumerate() {
        assert!(p.res.u() <= 8 && p.res.v() <= 8, "face {f}: {}", p.res);
        assert_eq!(p.res.ulog2, c.set.faces[f].res.ulog2.min(3));
    }
    let saving = c
        .plan
        .savings
        .iter()
        .find(|s| s.what.starts_with("--texel-density"))
        .unwrap();
    assert!(saving.bytes_after < saving.bytes_before && saving.faces_changed == 5);
}

#[test]
fn constant_faces_collapse_and_mips_stop_where_asked() {
    if shared_fixtures("plans the reference constant-tiled grid").is_none() {
        return;
    }
    let mut s = settings(
        Some(generated("grid5.obj")),
        generated("grid5_const_tiled_rgb8.ptx"),
        &[Runtime::Discard, Runtime::Traverse, Runtime::Bordered],
    );
    s.mip_levels = Some(2);
    let c = run(&s);
    let mut constant = 0;
    for (f, face) in c.set.faces.iter().enumerate() {
        if face.constant {
            assert_eq!(c.plan.faces[f].res.size(), 1, "constant face {f}");
            constant += 1;
        }
    }
    assert!(constant >= 10, "{constant} constant faces");
    assert!(c.encoded.arrays.iter().all(|a| a.levels.len() <= 2));
    let names: Vec<&str> = c.plan.savings.iter().map(|s| s.what.as_str()).collect();
    assert_eq!(names, ["constant faces to 1x1", "--mip-levels 2"]);
    eprintln!("savings: {:?}", c.plan.savings);
}
