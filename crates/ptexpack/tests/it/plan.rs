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

/// `Settings::validate` refuses each option that is wrong whatever the input, with a message
/// naming the flag, and `convert` / `prepare` call it before they open anything: the inputs
/// here do not exist, so an input error would mean a file was read first.
#[test]
fn options_are_checked_before_any_input() {
    use ptexpack::settings::{Compression, OutputFormat, Settings, ViewBudgetSettings};
    use ptexpack::ConvertError;
    let missing = std::path::Path::new("/nonexistent/ptexpack");
    let base = Settings::new(
        Some(missing.join("big.obj")),
        missing.join("big.ptx"),
        missing.join("out"),
    );
    assert_eq!(base.validate(), Ok(()));
    type Edit = fn(&mut Settings);
    let cases: [(Edit, &str); 10] = [
        (|s| s.max_res = Some(0), "--max-res"),
        (|s| s.mip_levels = Some(0), "--mip-levels"),
        (|s| s.texel_density = Some(0.0), "--texel-density"),
        (|s| s.texel_density = Some(f64::NAN), "--texel-density"),
        (|s| s.zstd = Some(23), "--zstd 23"),
        (|s| s.bc_agree_passes = 33, "--bc-agree-passes 33"),
        (|s| s.atlas_padding = 65, "--atlas-padding 65"),
        (
            |s| {
                s.compress = Compression::Bc7;
                s.format = OutputFormat::Png;
            },
            "--format ktx2",
        ),
        (
            |s| {
                let mut v = ViewBudgetSettings::new("v.json".into());
                v.anisotropy = 17;
                s.views = Some(v);
            },
            "--anisotropy 17",
        ),
        (
            |s| {
                s.faces = Some("faces".into());
                s.mesh = None;
            },
            "need the mesh",
        ),
    ];
    for (edit, needle) in cases {
        let mut s = base.clone();
        edit(&mut s);
        let e = s.validate().expect_err(needle);
        assert!(e.to_string().contains(needle), "{needle}: {e}");
        for r in [
            ptexpack::convert(&s).map(|_| ()),
            ptexpack::convert::prepare(&s).map(|_| ()),
        ] {
            match r {
                Err(e @ ConvertError::Settings(_)) => assert!(e.is_usage(), "{e}"),
                r => panic!("{needle}: {:?}", r.err()),
            }
        }
    }
}
