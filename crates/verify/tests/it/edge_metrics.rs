//! The absolute seam measures of report.json (DESIGN §7.3): edge and interior error from the
//! profile bins, and the edge error over the best interior of any runtime on the same scene
//! and rate — checked against values worked out by hand.

use reference::metrics::ProfileBin;
use verify::{edge_vs_best_interior, profile_mean, Run};

fn bin(from: f64, to: Option<f64>, pixels: usize, mean: Option<f64>) -> ProfileBin {
    ProfileBin {
        from,
        to,
        pixels,
        mean_error: mean,
    }
}

fn profile() -> Vec<ProfileBin> {
    vec![
        bin(0.0, Some(0.5), 10, Some(0.4)),
        bin(0.5, Some(1.0), 30, Some(0.2)),
        bin(1.0, Some(2.0), 50, Some(0.1)),
        bin(2.0, Some(4.0), 70, Some(0.05)),
        bin(4.0, Some(8.0), 100, Some(0.02)),
        bin(8.0, None, 300, Some(0.01)),
    ]
}

#[test]
fn edge_and_interior_errors_weigh_their_bins_by_pixels() {
    let p = profile();
    // (10·0.4 + 30·0.2) / 40 = 0.25; (100·0.02 + 300·0.01) / 400 = 0.0125.
    let edge = profile_mean(&p, 0.0, Some(1.0)).unwrap();
    let interior = profile_mean(&p, 4.0, None).unwrap();
    assert!((edge - 0.25).abs() < 1e-12, "{edge}");
    assert!((interior - 0.0125).abs() < 1e-12, "{interior}");
    // A bin without pixels does not count; no pixels at all is no value.
    let mut q = p.clone();
    q[1] = bin(0.5, Some(1.0), 0, None);
    assert!((profile_mean(&q, 0.0, Some(1.0)).unwrap() - 0.4).abs() < 1e-12);
    assert_eq!(profile_mean(&[], 0.0, Some(1.0)), None);
}

fn run(scene: &str, rt: &str, msaa: u32, edge: f64, interior: f64) -> Run {
    let mut r = Run::skipped(scene, rt, msaa, 8, 8, String::new());
    r.status = "ok".into();
    r.edge_error = Some(edge);
    r.interior_error = Some(interior);
    r
}

#[test]
fn edge_over_best_interior_compares_runtimes_on_one_scene_and_rate() {
    let mut runs = vec![
        // A blurring runtime: its edges are no worse than its interior (ratio 1 to itself),
        // but four times the best interior of the scene.
        run("a", "blur", 4, 0.08, 0.08),
        run("a", "sharp", 4, 0.04, 0.02),
        run("a", "sharp", 1, 0.05, 0.03),
        // Another scene: its own best.
        run("b", "blur", 4, 0.3, 0.1),
    ];
    edge_vs_best_interior(&mut runs);
    let got: Vec<f64> = runs
        .iter()
        .map(|r| r.edge_vs_best_interior.unwrap())
        .collect();
    let want = [0.08 / 0.02, 0.04 / 0.02, 0.05 / 0.03, 0.3 / 0.1];
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-12, "{got:?} vs {want:?}");
    }
}
