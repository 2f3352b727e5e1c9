//! `REPORTDIR/index.html`: the report for a browser — adapter and driver, the runs table, the
//! stability matrix (scene × runtime × MSAA: NaN, Inf, black holes), the iso-time table and
//! Pareto fronts, the budget sweep, block compression against the uncompressed texels, and per scene the charts and each run's render and heatmap
//! beside the reference.
//!
//! One static file: no script, no external resource, every link relative (`images/`,
//! `charts/`), so it works opened from disk and moved with its directory. Every string from
//! the report (scene names come from user JSON files) goes through [`esc`].

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::chart::{fmt_bytes, Chart};
use super::{file_safe, reference_png, Report, Run, VerifyError};

/// The images' directory inside the report directory (where the suite writes them).
pub const IMAGE_DIR: &str = "images";

/// `s` escaped for HTML text and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

fn opt(x: Option<f64>, p: usize) -> String {
    x.map_or("–".to_string(), |v| format!("{v:.p$}"))
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}
th,td{border:1px solid #ccc;padding:2px 6px;font-size:13px}
td.n{text-align:right;font-variant-numeric:tabular-nums}
tr.skipped td{color:#888}
td.ok{background:#e6f4e6}td.bad{background:#f8d0d0;font-weight:bold}td.skip{color:#888}
img.px{height:128px;image-rendering:pixelated;border:1px solid #ccc}
img.chart{max-width:100%;display:block;margin:0.5em 0}
table.images td{vertical-align:top;font-size:12px}
";

fn heading(h: &mut String, id: &str, title: &str) {
    let _ = writeln!(h, "<h2 id=\"{}\">{}</h2>", esc(id), esc(title));
}

fn adapter(h: &mut String, report: &Report) {
    let a = &report.adapter;
    heading(h, "adapter", "Adapter and driver");
    let mut timers: Vec<&str> = report
        .runs
        .iter()
        .filter_map(|r| r.timer.as_deref())
        .collect();
    timers.sort_unstable();
    timers.dedup();
    let note = |n: &Option<String>| n.as_ref().map_or(String::new(), |n| format!(" ({n})"));
    let rows = [
        ("name", a.name.clone()),
        ("backend", a.backend.clone()),
        ("device type", a.device_type.clone()),
        ("driver", a.driver.clone()),
        (
            "anisotropy",
            format!("{}{}", a.anisotropy, note(&a.anisotropy_note)),
        ),
        (
            "interpolation",
            format!("{}{}", a.interpolation, note(&a.interpolation_note)),
        ),
        ("traverse class bindings", a.class_bindings.clone()),
        (
            "timer",
            if timers.is_empty() {
                "not timed".to_string()
            } else {
                timers.join(", ")
            },
        ),
        ("tool", report.tool.clone()),
    ];
    h.push_str("<table id=\"adapter-table\"><tbody>\n");
    for (k, v) in rows {
        let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(&v));
    }
    h.push_str("</tbody></table>\n");
}

fn runs_table(h: &mut String, report: &Report) {
    heading(h, "runs-heading", "Runs");
    h.push_str("<table id=\"runs\"><thead><tr>");
    // Each header carries its explanation (also listed under the table).
    for (c, what) in RUN_COLUMNS {
        let _ = write!(h, "<th title=\"{}\">{}</th>", esc(what), esc(c));
    }
    h.push_str("</tr></thead><tbody>\n");
    for r in &report.runs {
        let ok = r.status == "ok";
        let cells: Vec<(bool, String)> = vec![
            (false, r.scene.clone()),
            (false, r.runtime.clone()),
            (true, format!("{}x", r.msaa)),
            (false, r.status.clone()),
            (true, opt(r.mean, 6)),
            (true, opt(r.edge_error, 6)),
            (true, opt(r.interior_error, 6)),
            (true, opt(r.edge_vs_best_interior, 2)),
            (true, opt(r.p999, 5)),
            (true, opt(r.max, 4)),
            (true, opt(r.seam_excess, 3)),
            (true, opt(r.face_seam_excess, 3)),
            (true, opt(r.step_ratio, 3)),
            (true, if ok { r.nan.to_string() } else { "–".into() }),
            (true, if ok { r.inf.to_string() } else { "–".into() }),
            (
                true,
                if ok {
                    r.black.to_string()
                } else {
                    "–".into()
                },
            ),
            (
                true,
                if ok {
                    r.gpu_bytes.to_string()
                } else {
                    "–".into()
                },
            ),
            (true, opt(r.time_ms, 3)),
            (
                true,
                match (r.time_ms_min, r.time_ms_max) {
                    (Some(a), Some(b)) => format!("{a:.3}–{b:.3}"),
                    _ => "–".into(),
                },
            ),
            (false, r.timer.clone().unwrap_or_else(|| "–".into())),
            (true, opt(r.fetches_per_sample, 2)),
            (false, r.skip_reason.clone().unwrap_or_default()),
        ];
        let _ = write!(h, "<tr class=\"{}\">", if ok { "ok" } else { "skipped" });
        for (num, v) in cells {
            let _ = write!(
                h,
                "<td{}>{}</td>",
                if num { " class=\"n\"" } else { "" },
                esc(&v)
            );
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
    h.push_str("<dl id=\"runs-columns\">\n");
    for (c, what) in RUN_COLUMNS {
        let _ = writeln!(h, "<dt>{}</dt><dd>{}</dd>", esc(c), esc(what));
    }
    h.push_str("</dl>\n");
}

/// What each column of the runs table means (errors: per pixel the largest channel error
/// against the CPU reference, linear units).
pub const RUN_COLUMNS: [(&str, &str); 22] = [
    ("scene", "the scene (a preset, a scene file, or an asset's view)"),
    ("runtime", "how the converted files are sampled (docs/output-format.md §7)"),
    ("msaa", "MSAA samples per pixel"),
    ("status", "ok, or skipped (see the note)"),
    ("mean", "mean error over the measured pixels"),
    ("edge", "mean error within 1 px of a projected face edge: where seams show"),
    ("interior", "mean error at least 4 px from every face edge: how sharp the faces are"),
    ("edge / best interior", "this run's edge error over the lowest interior error of any runtime on the scene at this rate: a seam measure that compares runtimes (1: edges as good as the best interiors)"),
    ("p99.9", "the error that 1 pixel in 1000 reaches or exceeds"),
    ("max", "the largest pixel error"),
    ("seam", "seam excess: edge error over the run's own other pixels' error (a ratio: a runtime that blurs every face scores well; compare runtimes by edge and interior)"),
    ("face seam", "seam excess with each edge pixel's error over its own face's interior error"),
    ("step", "mean jump of the signed error between neighbouring pixels at edges over the same away from them: a step, not a blur"),
    ("NaN", "pixels with a NaN in any channel (must be 0)"),
    ("Inf", "pixels with an infinity in any channel (must be 0)"),
    ("black", "pixels rendered black where the reference is not (holes; must be 0)"),
    ("GPU bytes", "texel and table bytes this runtime put on the GPU"),
    ("time ms", "median frame time of the timed frames"),
    ("min–max ms", "fastest and slowest timed frame"),
    ("timer", "gpu-timestamp, or cpu (submit to wait; on a CPU adapter neither is a GPU figure)"),
    ("lookups/sample", "texture and band lookups per shaded sample, counted by an instrumented shader"),
    ("note", "why a run was skipped"),
];

/// The rates of `runs` in ascending order.
fn rates(runs: &[Run]) -> Vec<u32> {
    let mut m: Vec<u32> = runs.iter().map(|r| r.msaa).collect();
    m.sort_unstable();
    m.dedup();
    m
}

/// (scene, runtime) pairs in order of first appearance.
fn pairs(runs: &[Run]) -> Vec<(String, String)> {
    let mut p: Vec<(String, String)> = Vec::new();
    for r in runs {
        let k = (r.scene.clone(), r.runtime.clone());
        if !p.contains(&k) {
            p.push(k);
        }
    }
    p
}

fn stability(h: &mut String, report: &Report) {
    heading(h, "stability", "Stability: NaN, Inf and black holes");
    let rates = rates(&report.runs);
    h.push_str("<table id=\"stability-matrix\"><thead><tr><th>scene</th><th>runtime</th>");
    for m in &rates {
        let _ = write!(h, "<th>{m}x</th>");
    }
    h.push_str("</tr></thead><tbody>\n");
    for (scene, rt) in pairs(&report.runs) {
        let _ = write!(h, "<tr><td>{}</td><td>{}</td>", esc(&scene), esc(&rt));
        for m in &rates {
            let r = report
                .runs
                .iter()
                .find(|r| r.scene == scene && r.runtime == rt && r.msaa == *m);
            let (class, text) = match r {
                None => ("skip", "–".to_string()),
                Some(r) if r.status != "ok" => ("skip", "skipped".to_string()),
                Some(r) if r.nan + r.inf + r.black == 0 => ("ok", "0".to_string()),
                Some(r) => (
                    "bad",
                    format!("NaN {} · Inf {} · black {}", r.nan, r.inf, r.black),
                ),
            };
            let title = r.and_then(|r| r.skip_reason.clone()).unwrap_or_default();
            let _ = write!(
                h,
                "<td class=\"{class}\" title=\"{}\">{}</td>",
                esc(&title),
                esc(&text)
            );
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
}

fn iso_time(h: &mut String, report: &Report) {
    heading(
        h,
        "iso-time",
        "Iso-time: the lowest p99.9 within traverse 1x's time",
    );
    if report.iso_time.is_empty() {
        h.push_str("<p>No scene has a timed traverse 1x run.</p>\n");
        return;
    }
    h.push_str(
        "<table id=\"iso-time-table\"><thead><tr><th>scene</th><th>budget ms</th><th>runtime</th>\
         <th>best rate</th><th>time ms</th><th>p99.9</th><th>mean</th></tr></thead><tbody>\n",
    );
    for t in &report.iso_time {
        for e in &t.entries {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"n\">{:.3}</td><td>{}</td><td class=\"n\">{}</td>\
                 <td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
                esc(&t.scene),
                t.budget_ms,
                esc(&e.runtime),
                e.msaa
                    .map_or("none within".to_string(), |m| format!("{m}x")),
                opt(e.time_ms, 3),
                opt(e.p999, 5),
                opt(e.mean, 6)
            );
        }
    }
    h.push_str("</tbody></table>\n");
    h.push_str(
        "<table id=\"discard-traverse\"><thead><tr><th>scene</th><th>discard 4x / traverse 1x time\
         </th><th>discard 4x / traverse 1x p99.9</th></tr></thead><tbody>\n",
    );
    for t in &report.iso_time {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
            esc(&t.scene),
            opt(t.discard4_vs_traverse1_time, 3),
            opt(t.discard4_vs_traverse1_p999, 3)
        );
    }
    h.push_str("</tbody></table>\n");
}

fn pareto(h: &mut String, report: &Report) {
    heading(h, "pareto", "Pareto fronts (frame time against error)");
    if report.pareto.is_empty() {
        h.push_str("<p>No timed runs.</p>\n");
        return;
    }
    h.push_str(
        "<table id=\"pareto-table\"><thead><tr><th>scene</th><th>error</th><th>front, fastest \
         first</th></tr></thead><tbody>\n",
    );
    for f in &report.pareto {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&f.scene),
            esc(&f.error),
            esc(&f.runs.join(", "))
        );
    }
    h.push_str("</tbody></table>\n");
}

fn sweep(h: &mut String, report: &Report) {
    if report.sweep.is_empty() {
        return;
    }
    heading(h, "sweep", "Budget sweep (--sweep-max-res)");
    h.push_str(
        "<table id=\"sweep-table\"><thead><tr><th>scene</th><th>max-res</th><th>runtime</th>\
         <th>msaa</th><th>GPU bytes</th><th>mean</th><th>p99.9</th><th>seam</th><th>note</th>\
         </tr></thead><tbody>\n",
    );
    for p in &report.sweep {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"n\">{}</td><td>{}</td><td class=\"n\">{}x</td>\
             <td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td>{}</td></tr>",
            esc(&p.scene),
            p.max_res,
            esc(&p.runtime),
            p.msaa,
            if p.status == "ok" {
                p.gpu_bytes.to_string()
            } else {
                "–".into()
            },
            opt(p.mean, 6),
            opt(p.p999, 5),
            opt(p.seam_excess, 3),
            esc(p.skip_reason.as_deref().unwrap_or(""))
        );
    }
    h.push_str("</tbody></table>\n");
}

fn compression(h: &mut String, report: &Report) {
    if report.compression.is_empty() {
        return;
    }
    heading(
        h,
        "compression",
        "Block compression (--compress) against the same texels uncompressed",
    );
    h.push_str(
        "<table id=\"compression-table\"><thead><tr><th>scene</th><th>mode</th><th>baseline</th>\
         <th>runtime</th><th>msaa</th><th>GPU bytes base</th><th>GPU bytes</th><th>ratio</th>\
         <th>seam base</th><th>seam</th><th>mean base</th><th>mean</th><th>time ms base</th>\
         <th>time ms</th></tr>\
         </thead><tbody>\n",
    );
    for c in &report.compression {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"n\">{}x</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td class=\"n\">{:.2}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
            esc(&c.scene),
            esc(&c.mode),
            esc(&c.baseline),
            esc(&c.runtime),
            c.msaa,
            c.gpu_bytes_base,
            c.gpu_bytes,
            c.gpu_bytes_base as f64 / c.gpu_bytes.max(1) as f64,
            opt(c.seam_excess_base, 3),
            opt(c.seam_excess, 3),
            opt(c.mean_base, 6),
            opt(c.mean, 6),
            opt(c.time_ms_base, 3),
            opt(c.time_ms, 3)
        );
    }
    h.push_str("</tbody></table>\n");
}

fn img(h: &mut String, src: &str, alt: &str) {
    let _ = write!(
        h,
        "<img class=\"px\" src=\"{}\" alt=\"{}\">",
        esc(src),
        esc(alt)
    );
}

fn scene_section(h: &mut String, dir: &Path, report: &Report, scene: &str, charts: &[Chart]) {
    heading(
        h,
        &format!("scene-{}", file_safe(scene)),
        &format!("Scene {scene}"),
    );
    for c in charts {
        let _ = writeln!(
            h,
            "<img class=\"chart\" src=\"{}\" alt=\"{}\">",
            esc(&c.file),
            esc(&c.title)
        );
    }
    let mem: Vec<_> = report.memory.iter().filter(|m| m.scene == scene).collect();
    if !mem.is_empty() {
        h.push_str(
            "<table class=\"memory\"><thead><tr><th>runtime</th><th>face texels</th>\
             <th>borders / padding</th><th>mips</th><th>coverage</th><th>tables</th>\
             <th>total</th></tr></thead><tbody>\n",
        );
        for m in mem {
            let b = |v: u64| format!("<td class=\"n\">{}</td>", esc(&fmt_bytes(v as f64)));
            let _ = writeln!(
                h,
                "<tr><td>{}</td>{}{}{}{}{}{}</tr>",
                esc(&m.runtime),
                b(m.face_bytes),
                b(m.border_padding_bytes),
                b(m.mip_bytes),
                b(m.coverage_bytes),
                b(m.table_bytes),
                b(m.total_bytes)
            );
        }
        h.push_str("</tbody></table>\n");
    }
    let runs: Vec<&Run> = report.runs.iter().filter(|r| r.scene == scene).collect();
    let with_images = runs.iter().any(|r| r.render_png.is_some());
    if !with_images {
        return;
    }
    let reference = reference_png(scene);
    let has_ref = dir.join(IMAGE_DIR).join(&reference).is_file();
    let rates = {
        let mut m: Vec<u32> = runs.iter().map(|r| r.msaa).collect();
        m.sort_unstable();
        m.dedup();
        m
    };
    h.push_str("<table class=\"images\"><thead><tr><th>runtime</th><th>reference</th>");
    for m in &rates {
        let _ = write!(h, "<th>{m}x render</th><th>{m}x error (top: p99.9)</th>");
    }
    h.push_str("</tr></thead><tbody>\n");
    let mut rts: Vec<&str> = Vec::new();
    for r in &runs {
        if !rts.contains(&r.runtime.as_str()) {
            rts.push(&r.runtime);
        }
    }
    for rt in rts {
        let _ = write!(h, "<tr><th>{}</th><td>", esc(rt));
        if has_ref {
            img(
                h,
                &format!("{IMAGE_DIR}/{reference}"),
                &format!("{scene} reference"),
            );
        }
        h.push_str("</td>");
        for m in &rates {
            let r = runs.iter().find(|r| r.runtime == rt && r.msaa == *m);
            match r.map(|r| (r, &r.render_png, &r.heatmap_png)) {
                Some((r, Some(render), Some(heat))) => {
                    h.push_str("<td>");
                    img(
                        h,
                        &format!("{IMAGE_DIR}/{render}"),
                        &format!("{scene} {rt} {m}x render"),
                    );
                    h.push_str("</td><td>");
                    img(
                        h,
                        &format!("{IMAGE_DIR}/{heat}"),
                        &format!("{scene} {rt} {m}x error"),
                    );
                    let _ = write!(h, "<br>{}</td>", esc(&opt(r.p999, 4)));
                }
                Some((r, _, _)) => {
                    let _ = write!(
                        h,
                        "<td colspan=\"2\" class=\"skip\">{}</td>",
                        esc(r.skip_reason.as_deref().unwrap_or(&r.status))
                    );
                }
                None => h.push_str("<td colspan=\"2\"></td>"),
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
}

/// The command and settings, the CPU-adapter caveat and the rates the adapter lacks, once.
fn invocation(h: &mut String, report: &Report) {
    let i = &report.invocation;
    if report.cpu_adapter {
        let _ = writeln!(
            h,
            "<p id=\"cpu-adapter\"><strong>{} renders on the CPU</strong> (device type cpu): \
             its frame times are the CPU rasteriser's, not GPU figures, and rank the runtimes \
             differently from a GPU. Use the errors; time on a GPU (scripts/gpu-suite.sh).</p>",
            esc(&report.adapter.name)
        );
    }
    h.push_str("<table id=\"invocation\"><tbody>\n");
    let time = match i.time_size {
        Some([w, hh]) => format!("{w}x{hh}"),
        None => "each view's render size".to_string(),
    };
    let rates: Vec<String> = i.msaa.iter().map(|m| format!("{m}x")).collect();
    let rows = [
        (
            "command",
            if i.command.is_empty() {
                "–".to_string()
            } else {
                i.command.clone()
            },
        ),
        (
            "reference samples (--spp)",
            format!("{0}x{0} per pixel", i.spp),
        ),
        (
            "timed frames (--frames)",
            if i.frames == 0 {
                "untimed".to_string()
            } else {
                format!("{} after 3 warm-up frames, at {time}", i.frames)
            },
        ),
        ("MSAA rates asked (--msaa)", rates.join(", ")),
        ("heatmap scale (--heatmap-scale)", i.heatmap_scale.clone()),
    ];
    for (k, v) in rows {
        let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(&v));
    }
    h.push_str("</tbody></table>\n");
    if !report.skipped_rates.is_empty() {
        h.push_str("<p id=\"skipped-rates\">Not run, the adapter lacks them: ");
        let v: Vec<String> = report
            .skipped_rates
            .iter()
            .map(|s| format!("{}x ({})", s.msaa, esc(&s.reason)))
            .collect();
        h.push_str(&v.join("; "));
        h.push_str(".</p>\n");
    }
}

/// What each column of the verdict table means.
pub const VERDICT_COLUMNS: [(&str, &str); 7] = [
    (
        "scene",
        "the scene (a preset, a scene file, or an asset's view)",
    ),
    ("msaa", "MSAA samples per pixel"),
    (
        "use",
        "the recommended runtime, by the rule below the table",
    ),
    (
        "its cost",
        "the recommended runtime's median frame time and GPU bytes",
    ),
    (
        "its mean error",
        "the recommended runtime's mean error over the measured pixels",
    ),
    (
        "most accurate",
        "the runtime with the lowest mean error, and that error",
    ),
    (
        "fastest",
        "the runtime with the lowest median frame time, and that time",
    ),
];

/// Which runtime to use, per scene and rate.
fn verdicts(h: &mut String, report: &Report) {
    heading(h, "verdicts-heading", "Which runtime to use");
    let ms = |t: Option<f64>| t.map_or("untimed".to_string(), |t| format!("{t:.3} ms"));
    h.push_str("<table id=\"verdicts\"><thead><tr>");
    for (c, what) in VERDICT_COLUMNS {
        let _ = write!(h, "<th title=\"{}\">{}</th>", esc(what), esc(c));
    }
    h.push_str("</tr></thead><tbody>\n");
    for v in &report.verdicts {
        let r = &v.recommended;
        let cells = [
            v.scene.clone(),
            format!("{}x", v.msaa),
            r.runtime.clone(),
            format!("{}, {}", ms(r.time_ms), fmt_bytes(r.gpu_bytes as f64)),
            format!("{:.6}", r.mean),
            format!("{} ({:.6})", v.most_accurate.runtime, v.most_accurate.mean),
            v.fastest.as_ref().map_or("untimed".to_string(), |f| {
                format!("{} ({})", f.runtime, ms(f.time_ms))
            }),
        ];
        h.push_str("<tr class=\"verdict\">");
        for c in cells {
            let _ = write!(h, "<td>{}</td>", esc(&c));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
    let _ = writeln!(
        h,
        "<p id=\"verdict-rule\">{}.</p>",
        esc(&report.verdict_rule)
    );
    h.push_str("<dl id=\"verdicts-columns\">\n");
    for (c, what) in VERDICT_COLUMNS {
        let _ = writeln!(h, "<dt>{}</dt><dd>{}</dd>", esc(c), esc(what));
    }
    h.push_str("</dl>\n");
}

/// The page for `report` whose files are under `dir` (`images/`, `charts/`).
pub fn page(dir: &Path, report: &Report, charts: &[(String, Vec<Chart>)]) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    let _ = writeln!(h, "<title>{} verify report</title>", esc(&report.tool));
    let _ = writeln!(h, "<style>\n{STYLE}</style>\n</head>\n<body>");
    let _ = writeln!(h, "<h1>{} verify report</h1>", esc(&report.tool));
    h.push_str(
        "<p>Errors are per pixel, the largest channel error in linear units, over the pixels the \
         surface covers whole; the data is <a href=\"report.json\">report.json</a>.</p>\n<ul>",
    );
    for (scene, _) in charts {
        let _ = write!(
            h,
            "<li><a href=\"#scene-{}\">{}</a></li>",
            esc(&file_safe(scene)),
            esc(scene)
        );
    }
    h.push_str("</ul>\n");
    invocation(&mut h, report);
    verdicts(&mut h, report);
    adapter(&mut h, report);
    runs_table(&mut h, report);
    stability(&mut h, report);
    iso_time(&mut h, report);
    pareto(&mut h, report);
    sweep(&mut h, report);
    compression(&mut h, report);
    for (scene, cs) in charts {
        scene_section(&mut h, dir, report, scene, cs);
    }
    h.push_str("</body>\n</html>\n");
    h
}

/// Writes `DIR/index.html` atomically.
pub fn write(
    dir: &Path,
    report: &Report,
    charts: &[(String, Vec<Chart>)],
) -> Result<PathBuf, VerifyError> {
    let path = dir.join("index.html");
    ptex::write_atomic(&path, page(dir, report, charts).as_bytes(), false)
        .map_err(|e| VerifyError::file(&path, format!("cannot write: {e}")))?;
    Ok(path)
}

/// Writes the charts (`DIR/charts/`) and `DIR/index.html` of `report`.
pub fn write_all(dir: &Path, report: &Report) -> Result<PathBuf, VerifyError> {
    let charts = super::chart::write_all(dir, report)?;
    write(dir, report, &charts)
}
