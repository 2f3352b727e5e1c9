//! Speed and memory against accuracy over a scene's runs: the Pareto front of (frame time,
//! error), the iso-time table (the lowest error each runtime reaches within the time of
//! traverse at 1x), each runtime's GPU memory by part (from the manifest), the points of a
//! budget sweep (error against GPU bytes), and block-compressed runs against their
//! uncompressed 8-bit baseline (`verify --compress`).

use serde::Serialize;

use super::{Asset, Run, Runtime};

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
    /// Error measure the front is over ("p999", "mean" or "edge": the edge error).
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

/// A run's value of one error measure.
type Measure = fn(&Run) -> Option<f64>;

/// The error measures the fronts are over: (report field, the run's value).
const FRONT_MEASURES: [(&str, Measure); 3] = [
    ("p999", |r| r.p999),
    ("mean", |r| r.mean),
    ("edge", |r| r.edge_error),
];

/// Per scene (in order of first appearance) and error measure: the Pareto front of its timed
/// runs.
pub fn fronts(runs: &[Run]) -> Vec<Front> {
    let mut out = Vec::new();
    for scene in scenes(runs) {
        let rs = timed_runs(runs, &scene);
        for (name, pick) in FRONT_MEASURES {
            // Runs without the measure (no edge pixels) stay off that front.
            let rs: Vec<&Run> = rs.iter().copied().filter(|r| pick(r).is_some()).collect();
            let pts: Vec<(f64, f64)> = rs
                .iter()
                .filter_map(|r| Some((r.time_ms?, pick(r)?)))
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
/// One runtime at one rate, block-compressed (scene `NAME+MODE`) against the same texels
/// uncompressed: the 8-bit bake (`NAME+u8`) for the 8-bit modes, the scene's own run for
/// BC6H, which compresses the float bake. What compression costs in seams, error and frame
/// time, and what it saves on the GPU.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompressionPoint {
    /// The scene (`NAME`).
    pub scene: String,
    /// The `--compress` mode (`MODE`).
    pub mode: String,
    /// The baseline run's scene label (`NAME+u8` or `NAME`).
    pub baseline: String,
    pub runtime: String,
    pub msaa: u32,
    pub gpu_bytes_base: u64,
    pub gpu_bytes: u64,
    pub seam_excess_base: Option<f64>,
    pub seam_excess: Option<f64>,
    pub mean_base: Option<f64>,
    pub mean: Option<f64>,
    pub p999_base: Option<f64>,
    pub p999: Option<f64>,
    pub time_ms_base: Option<f64>,
    pub time_ms: Option<f64>,
}

/// The suffix of the uncompressed 8-bit baseline's scene label.
pub const U8_VARIANT: &str = "u8";

/// The scene label of the uncompressed run that `mode` on `scene` is measured against.
pub fn baseline_of(scene: &str, mode: &str) -> String {
    if mode == format::Compression::Bc6h.name() {
        scene.to_string()
    } else {
        format!("{scene}+{U8_VARIANT}")
    }
}

/// Every run of a scene `NAME+MODE` (MODE not `u8`) that has a baseline run
/// ([`baseline_of`]) with the same runtime and rate, both measured: the pair, in the runs'
/// order.
pub fn compression(runs: &[Run]) -> Vec<CompressionPoint> {
    let ok = |r: &&Run| r.status == "ok";
    runs.iter()
        .filter(ok)
        .filter_map(|r| {
            let (scene, mode) = r.scene.rsplit_once('+')?;
            if mode == U8_VARIANT {
                return None;
            }
            let base = baseline_of(scene, mode);
            let b = runs
                .iter()
                .filter(ok)
                .find(|b| b.scene == base && b.runtime == r.runtime && b.msaa == r.msaa)?;
            Some(CompressionPoint {
                scene: scene.to_string(),
                mode: mode.to_string(),
                baseline: base,
                runtime: r.runtime.clone(),
                msaa: r.msaa,
                gpu_bytes_base: b.gpu_bytes,
                gpu_bytes: r.gpu_bytes,
                seam_excess_base: b.seam_excess,
                seam_excess: r.seam_excess,
                mean_base: b.mean,
                mean: r.mean,
                p999_base: b.p999,
                p999: r.p999,
                time_ms_base: b.time_ms,
                time_ms: r.time_ms,
            })
        })
        .collect()
}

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
pub fn memory(asset: &Asset, scene: &str, runtimes: &[Runtime]) -> Vec<RuntimeMemory> {
    runtimes
        .iter()
        .filter_map(|r| asset.manifest.memory_of(*r))
        .map(|m| RuntimeMemory {
            scene: scene.to_string(),
            runtime: m.runtime.to_string(),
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

/// The rule by which [`verdicts`] recommends a runtime, as the page and report.json state it.
pub const VERDICT_RULE: &str = "recommended: the fastest runtime whose mean error is at most \
     1.1 times the most accurate one's (on the Pareto front of frame time and mean error: \
     nothing is both faster and more accurate); without timings, the most accurate";

/// How far above the lowest mean error a recommended runtime may be ([`VERDICT_RULE`]).
pub const VERDICT_TOLERANCE: f64 = 1.1;

/// One runtime picked by [`verdicts`], with what it costs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pick {
    pub runtime: String,
    pub mean: f64,
    pub time_ms: Option<f64>,
    pub gpu_bytes: u64,
}

/// Which runtime to use on one scene at one rate: the most accurate (lowest mean error), the
/// fastest (lowest median frame time; `None` untimed) and the recommended one
/// ([`VERDICT_RULE`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    pub scene: String,
    pub msaa: u32,
    pub most_accurate: Pick,
    pub fastest: Option<Pick>,
    pub recommended: Pick,
}

fn pick(r: &Run) -> Option<Pick> {
    Some(Pick {
        runtime: r.runtime.clone(),
        mean: r.mean?,
        time_ms: r.time_ms,
        gpu_bytes: r.gpu_bytes,
    })
}

/// One [`Verdict`] per scene and rate with a measured run, in the runs' order.
pub fn verdicts(runs: &[Run]) -> Vec<Verdict> {
    let mut out = Vec::new();
    for scene in scenes(runs) {
        let mut rates: Vec<u32> = Vec::new();
        for r in runs.iter().filter(|r| r.scene == scene) {
            if !rates.contains(&r.msaa) {
                rates.push(r.msaa);
            }
        }
        for msaa in rates {
            let rs: Vec<&Run> = runs
                .iter()
                .filter(|r| r.scene == scene && r.msaa == msaa && r.status == "ok")
                .filter(|r| r.mean.is_some_and(f64::is_finite))
                .collect();
            let by_mean = |a: &&&Run, b: &&&Run| {
                let (a, b) = (
                    a.mean.unwrap_or(f64::INFINITY),
                    b.mean.unwrap_or(f64::INFINITY),
                );
                a.total_cmp(&b)
            };
            let by_time = |a: &&&Run, b: &&&Run| {
                let t = |r: &Run| r.time_ms.unwrap_or(f64::INFINITY);
                t(a).total_cmp(&t(b)).then(by_mean(a, b))
            };
            let Some(best) = rs.iter().min_by(by_mean) else {
                continue;
            };
            let timed: Vec<&&Run> = rs.iter().filter(|r| r.time_ms.is_some()).collect();
            let fastest = timed.iter().copied().min_by(by_time);
            let limit = best.mean.unwrap_or(0.0) * VERDICT_TOLERANCE;
            let recommended = if timed.is_empty() {
                best
            } else {
                timed
                    .iter()
                    .copied()
                    .filter(|r| r.mean.is_some_and(|m| m <= limit))
                    .min_by(by_time)
                    .unwrap_or(best)
            };
            let (Some(most_accurate), Some(recommended)) = (pick(best), pick(recommended)) else {
                continue;
            };
            out.push(Verdict {
                scene: scene.clone(),
                msaa,
                most_accurate,
                fastest: fastest.and_then(|r| pick(r)),
                recommended,
            });
        }
    }
    out
}
