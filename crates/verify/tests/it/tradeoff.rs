//! Pareto fronts and the pairing of compressed runs with their baselines.

use verify::tradeoff::{compression, pareto_front};
use verify::Run;

fn ok(scene: &str, rt: &str, msaa: u32, bytes: u64, seam: f64) -> Run {
    let mut r = Run::skipped(scene, rt, msaa, 8, 8, String::new());
    r.status = "ok".into();
    r.skip_reason = None;
    r.gpu_bytes = bytes;
    r.seam_excess = Some(seam);
    r
}

#[test]
fn compressed_runs_pair_with_the_u8_run_of_their_runtime_and_rate() {
    let mut skipped = ok("a+bc7", "atlas", 4, 0, 0.0);
    skipped.status = "skipped".into();
    let runs = vec![
        ok("a", "discard", 4, 900, 1.0),
        ok("a+u8", "discard", 4, 400, 1.1),
        ok("a+u8", "discard", 1, 400, 1.3),
        ok("a+bc7", "discard", 4, 100, 1.2),
        // No 8x baseline: no pair.
        ok("a+bc7", "discard", 8, 100, 1.2),
        ok("a+u8", "atlas", 4, 300, 0.9),
        skipped,
        // Another scene's baseline does not count.
        ok("b+bc1", "discard", 4, 50, 1.0),
    ];
    let c = compression(&runs);
    assert_eq!(c.len(), 1, "{c:?}");
    let p = &c[0];
    assert_eq!(
        (
            p.scene.as_str(),
            p.mode.as_str(),
            p.runtime.as_str(),
            p.msaa
        ),
        ("a", "bc7", "discard", 4)
    );
    assert_eq!(p.baseline, "a+u8");
    assert_eq!((p.gpu_bytes_base, p.gpu_bytes), (400, 100));
    assert_eq!((p.seam_excess_base, p.seam_excess), (Some(1.1), Some(1.2)));
    // BC6H compresses the float bake: its baseline is the scene's own run.
    let c = compression(&[
        ok("a", "discard", 4, 900, 1.0),
        ok("a+bc6h", "discard", 4, 300, 1.05),
    ]);
    assert_eq!(c.len(), 1, "{c:?}");
    assert_eq!((c[0].baseline.as_str(), c[0].gpu_bytes_base), ("a", 900));
}

#[test]
fn front_of_a_hand_made_set() {
    let pts = [
        (1.0, 9.0),      // 0: fastest
        (2.0, 5.0),      // 1: front
        (2.0, 6.0),      // 2: dominated by 1 (same time, more error)
        (3.0, 5.0),      // 3: dominated by 1 (same error, slower)
        (4.0, 1.0),      // 4: front
        (4.0, 1.0),      // 5: equal to 4: on the front too
        (5.0, 1.0),      // 6: dominated by 4
        (6.0, 0.5),      // 7: front
        (0.5, f64::NAN), // 8: not finite: never on it
        (7.0, 8.0),      // 9: dominated by everything before 4
    ];
    assert_eq!(pareto_front(&pts), vec![0, 1, 4, 5, 7]);
    assert_eq!(pareto_front(&[]), Vec::<usize>::new());
    assert_eq!(pareto_front(&[(1.0, 1.0)]), vec![0]);
    // A point better in both than all others is the whole front.
    assert_eq!(pareto_front(&[(2.0, 2.0), (1.0, 1.0), (3.0, 1.5)]), vec![1]);
}
