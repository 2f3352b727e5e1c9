//! Speed and memory against accuracy over a scene's runs: the Pareto front of (frame time,
//! error), the iso-time table (the lowest error each runtime reaches within the time of
//! traverse at 1x), each runtime's GPU memory by part (from the manifest), and the points of a
//! budget sweep (error against GPU bytes).

use serde::Serialize;

use super::{Asset, Run, RuntimeKind};

/// Indices of the points on the Pareto front of `(time, error)`, both minimised, in order of
/// time (then error, then index). A point is on the front when no other point is at least as
/// good in both and better in one; equal points are all on it. Non-finite points never are.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let mut idx: Vec<usize> = (0..points.len()).filter(|&i| ok(&points[i])).collect();
    idx.sort_by(|&a, &b| {
        let (pa, pb) = (points[a], points[b]);
        pa.0.total_cmp(&pb.0)
            .then(pa.1.total_cmp(&pb.1))
            .then(a.cmp(&b))
    });
    let mut front = Vec::new();
    // Sweeping by time: a point is dominated iff an earlier point has a smaller error, or the
    // same error at a smaller time.
    let mut best: Option<(f64, f64)> = None;
    for i in idx {
        let p = points[i];
        let keep = match best {
            None => true,
            Some((t, e)) => p.1 < e || (p.1 == e && p.0 == t),
        };
        if keep {
            front.push(i);
            if best.is_none_or(|(_, e)| p.1 < e) {
                best = Some(p);
            }
        }
    }
    front
}

/// One scene's front, by the runs' `runtime@msaa` names, fastest first.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Front {
    pub scene: String,
    /// Error measure the front is over ("p999" or "mean").
    pub error: String,
    pub runs: Vec<String>,
}

/// One runtime's best within a scene's time budget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IsoTimeEntry {
    pub runtime: String,
    /// The rate of the run that reaches the lowest p99.9 within the budget (`None`: no run of
    /// this runtime is that fast).
    pub msaa: Option<u32>,
    pub time_ms: Option<f64>,
    pub p999: Option<f64>,
    pub mean: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IsoTime {
    pub scene: String,
    /// The time of traverse at 1x.
    pub budget_ms: f64,
    pub entries: Vec<IsoTimeEntry>,
    /// Discard at 4x against traverse at 1x: time ratio and p99.9 ratio.
    pub discard4_vs_traverse1_time: Option<f64>,
    pub discard4_vs_traverse1_p999: Option<f64>,
}

fn timed(r: &Run) -> Option<(f64, f64, f64)> {
    Some((r.time_ms?, r.p999?, r.mean?))
}

/// Per scene (in order of first appearance) and error measure: the Pareto front of its timed
/// runs.
pub fn fronts(runs: &[Run]) -> Vec<Front> {
    let mut out = Vec::new();
    for scene in scenes(runs) {
        let rs = timed_runs(runs, &scene);
        for (name, pick) in [("p999", 1usize), ("mean", 2)] {
            let pts: Vec<(f64, f64)> = rs
                .iter()
                .filter_map(|r| timed(r))
                .map(|(t, p, m)| (t, if pick == 1 { p } else { m }))
                .collect();
            let runs = pareto_front(&pts)
                .into_iter()
                .map(|i| format!("{}@{}x", rs[i].runtime, rs[i].msaa))
                .collect();
            out.push(Front {
                scene: scene.clone(),
                error: name.into(),
                runs,
            });
        }
    }
    out
}

/// The runs of `scene` that were timed and measured.
fn timed_runs<'a>(runs: &'a [Run], scene: &str) -> Vec<&'a Run> {
    runs.iter()
        .filter(|r| r.scene == scene && timed(r).is_some())
        .collect()
}

/// The scenes of `runs` in order of first appearance.
pub fn scenes(runs: &[Run]) -> Vec<String> {
    let mut s: Vec<String> = Vec::new();
    for r in runs {
        if !s.contains(&r.scene) {
            s.push(r.scene.clone());
        }
    }
    s
}

/// Per scene with a timed traverse 1x run: each runtime's lowest p99.9 within that time.
pub fn iso_time(runs: &[Run]) -> Vec<IsoTime> {
    let mut out = Vec::new();
    for scene in scenes(runs) {
        let rs = timed_runs(runs, &scene);
        let find = |rt: &str, m: u32| rs.iter().find(|r| r.runtime == rt && r.msaa == m);
        let Some(t1) = find("traverse", 1).and_then(|r| timed(r)) else {
            continue;
        };
        let budget = t1.0;
        let mut names: Vec<&str> = Vec::new();
        for r in &rs {
            if !names.contains(&r.runtime.as_str()) {
                names.push(&r.runtime);
            }
        }
        let entries = names
            .into_iter()
            .map(|rt| {
                let best = rs
                    .iter()
                    .filter(|r| r.runtime == rt)
                    .filter_map(|r| timed(r).map(|t| (r, t)))
                    .filter(|(_, t)| t.0 <= budget)
                    .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
                IsoTimeEntry {
                    runtime: rt.to_string(),
                    msaa: best.map(|(r, _)| r.msaa),
                    time_ms: best.map(|(_, t)| t.0),
                    p999: best.map(|(_, t)| t.1),
                    mean: best.map(|(_, t)| t.2),
                }
            })
            .collect();
        let d4 = find("discard", 4).and_then(|r| timed(r));
        out.push(IsoTime {
            scene,
            budget_ms: budget,
            entries,
            discard4_vs_traverse1_time: d4.map(|d| d.0 / t1.0),
            discard4_vs_traverse1_p999: d4.filter(|_| t1.1 > 0.0).map(|d| d.1 / t1.1),
        });
    }
    out
}

/// One runtime's GPU memory on one scene, by part: the manifest's split of its texel bytes
/// plus its tables (the parts sum to `total_bytes`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RuntimeMemory {
    pub scene: String,
    pub runtime: String,
    /// Level 0 of the faces' own texels.
    pub face_bytes: u64,
    /// Borders, corner samples and page padding beyond the faces' texels.
    pub border_padding_bytes: u64,
    pub mip_bytes: u64,
    /// The coverage ("one") arrays.
    pub coverage_bytes: u64,
    pub table_bytes: u64,
    pub total_bytes: u64,
}

/// The memory split of each of `runtimes` that `asset` was converted for, labelled `scene`.
pub fn memory(asset: &Asset, scene: &str, runtimes: &[RuntimeKind]) -> Vec<RuntimeMemory> {
    runtimes
        .iter()
        .filter_map(|r| asset.manifest.memory_of(r.name()))
        .map(|m| RuntimeMemory {
            scene: scene.to_string(),
            runtime: m.runtime.clone(),
            face_bytes: m.face_bytes,
            border_padding_bytes: m.border_padding_bytes,
            mip_bytes: m.mip_bytes,
            coverage_bytes: m.coverage_bytes,
            table_bytes: m.table_bytes,
            total_bytes: m.texel_bytes + m.table_bytes,
        })
        .collect()
}

/// One point of a budget sweep: a scene converted with `--max-res max_res`, one runtime at one
/// rate, what it put on the GPU and the error it reached (untimed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    pub scene: String,
    pub max_res: u32,
    pub runtime: String,
    pub msaa: u32,
    /// "ok" or "skipped" (`skip_reason` says why).
    pub status: String,
    pub skip_reason: Option<String>,
    pub gpu_bytes: u64,
    pub mean: Option<f64>,
    pub p99: Option<f64>,
    pub p999: Option<f64>,
    pub max: Option<f64>,
    pub seam_excess: Option<f64>,
}

impl SweepPoint {
    pub fn of(run: &Run, max_res: u32) -> SweepPoint {
        SweepPoint {
            scene: run.scene.clone(),
            max_res,
            runtime: run.runtime.clone(),
            msaa: run.msaa,
            status: run.status.clone(),
            skip_reason: run.skip_reason.clone(),
            gpu_bytes: run.gpu_bytes,
            mean: run.mean,
            p99: run.p99,
            p999: run.p999,
            max: run.max,
            seam_excess: run.seam_excess,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::pareto_front;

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
}
