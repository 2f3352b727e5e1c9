//! The report's charts, one set per scene, as SVG files in `REPORTDIR/charts/`: error against
//! frame time for every runtime × MSAA point with the Pareto front, error against MSAA rate, GPU
//! memory per runtime by part, error against GPU bytes over a budget sweep, and block
//! compression (`verify --compress`): GPU memory, seam excess, error and frame time of each
//! runtime baked, in 8 bits and compressed.
//!
//! plotters' SVG backend without its font features: labels are SVG `<text>` elements that the
//! browser lays out (plotters only estimates their extent), so no font file is read or shipped.
//! Error axes are logarithmic; an error of exactly 0 (a constant texture rendered exactly) is
//! drawn at the axis floor.

use std::path::Path;

use plotters::coord::combinators::WithKeyPoints;
use plotters::prelude::*;

use super::tradeoff::{CompressionPoint, RuntimeMemory, SweepPoint, U8_VARIANT};
use super::{file_safe, Report, Run, Runtime, VerifyError};

/// The charts' directory inside the report directory.
pub const CHART_DIR: &str = "charts";

/// One chart written for a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// "time", "msaa", "memory", "sweep" or "compress".
    pub kind: &'static str,
    /// Path relative to the report directory.
    pub file: String,
    pub title: String,
}

/// The error measures drawn side by side (report field, axis name).
const MEASURES: [(&str, &str); 2] = [("p999", "p99.9 error"), ("mean", "mean error")];
/// The runs' charts add the edge error (within 1 px of a face edge), the seam measure that
/// compares runtimes.
const RUN_MEASURES: [(&str, &str); 3] = [
    ("p999", "p99.9 error"),
    ("mean", "mean error"),
    ("edge", "edge error (≤ 1 px from an edge)"),
];

const FONT: &str = "sans-serif";
const PANEL_W: u32 = 440;
const LEGEND_W: u32 = 170;
const CHART_H: u32 = 380;
const MESH: RGBColor = RGBColor(225, 225, 225);

/// A fixed colour per runtime (grey for a name that is none).
fn runtime_colour(name: &str) -> RGBColor {
    match name.parse::<Runtime>() {
        Ok(Runtime::Naive) => RGBColor(214, 39, 40),
        Ok(Runtime::Bordered) => RGBColor(255, 127, 14),
        Ok(Runtime::Traverse) => RGBColor(31, 119, 180),
        Ok(Runtime::TraverseCorners) => RGBColor(23, 190, 207),
        Ok(Runtime::DiscardPlain) => RGBColor(148, 103, 189),
        Ok(Runtime::Discard) => RGBColor(44, 160, 44),
        Ok(Runtime::Banded) => RGBColor(227, 119, 194),
        Ok(Runtime::Atlas) => RGBColor(140, 86, 75),
        Err(_) => RGBColor(127, 127, 127),
    }
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;
type Axis = WithKeyPoints<LogCoord<f64>>;
type Plot<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<Axis, Axis>>;
type DrawError = DrawingAreaErrorKind<std::io::Error>;

/// Draws `pts` (x, y, MSAA rate) with the marker of each rate: ● 1x, ▲ 2x, ✚ 4x, ■ 8x and
/// above.
fn markers(chart: &mut Plot, pts: &[(f64, f64, u32)], colour: RGBColor) -> Result<(), DrawError> {
    let mut rates: Vec<u32> = pts.iter().map(|p| p.2).collect();
    rates.sort_unstable();
    rates.dedup();
    for m in rates {
        let at = pts.iter().filter(|p| p.2 == m).map(|p| (p.0, p.1));
        match m {
            1 => chart.draw_series(at.map(|p| Circle::new(p, 4, colour.filled())))?,
            2 => chart.draw_series(at.map(|p| TriangleMarker::new(p, 5, colour.filled())))?,
            4 => chart.draw_series(at.map(|p| Cross::new(p, 4, colour.stroke_width(2))))?,
            _ => chart.draw_series(at.map(|p| {
                EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], colour.filled())
            }))?,
        };
    }
    Ok(())
}

/// What a legend entry shows beside its text.
#[derive(Clone, Copy)]
enum Key {
    Fill(RGBColor),
    Line(RGBColor),
    Dashed(RGBColor),
    Marker(u32),
}

/// The legend, drawn in its own column right of the panels so that it never hides a point.
fn legend(area: &Area, entries: &[(String, Key)]) -> Result<(), DrawError> {
    let x = 8;
    for (i, (text, key)) in entries.iter().enumerate() {
        let y = 44 + 18 * i as i32;
        match *key {
            Key::Fill(c) => {
                area.draw(&Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()))?
            }
            Key::Line(c) => area.draw(&PathElement::new(
                vec![(x, y), (x + 14, y)],
                c.stroke_width(2),
            ))?,
            Key::Dashed(c) => {
                for k in 0..3 {
                    area.draw(&PathElement::new(
                        vec![(x + 5 * k, y), (x + 5 * k + 3, y)],
                        c.stroke_width(2),
                    ))?;
                }
            }
            Key::Marker(m) => {
                let at = (x + 6, y);
                match m {
                    1 => area.draw(&Circle::new(at, 4, BLACK.filled()))?,
                    2 => area.draw(&TriangleMarker::new(at, 5, BLACK.filled()))?,
                    4 => area.draw(&Cross::new(at, 4, BLACK.stroke_width(2)))?,
                    _ => area.draw(&Rectangle::new(
                        [(at.0 - 4, y - 4), (at.0 + 4, y + 4)],
                        BLACK.filled(),
                    ))?,
                }
            }
        }
        area.draw(&Text::new(
            text.clone(),
            (x + 22, y - 6),
            (FONT, 15).into_font().color(&BLACK),
        ))?;
    }
    Ok(())
}

/// Legend entries for the MSAA markers of `rates`.
fn rate_keys(rates: impl Iterator<Item = u32>) -> Vec<(String, Key)> {
    let mut r: Vec<u32> = rates.collect();
    r.sort_unstable();
    r.dedup();
    r.into_iter()
        .map(|m| (format!("{m}x MSAA"), Key::Marker(m)))
        .collect()
}

/// A number with three significant digits, exponent form outside [0.001, 10000).
pub fn fmt_num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if !(1e-3..1e4).contains(&a) {
        return format!("{v:.1e}");
    }
    let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Bytes in B, KiB, MiB or GiB.
pub fn fmt_bytes(b: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b;
    let mut u = 0;
    while v.abs() >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    format!("{} {}", fmt_num(v), units[u])
}

/// A logarithmic axis range around the positive values of `v` (and `floor` for zeros).
#[doc(hidden)] // pub for the tests (tests/it/chart.rs), not an API
pub fn log_range(v: impl Iterator<Item = f64>) -> (f64, f64, f64) {
    let v: Vec<f64> = v.filter(|x| x.is_finite() && *x >= 0.0).collect();
    let pos = v.iter().cloned().filter(|&x| x > 0.0);
    let lo = pos.clone().fold(f64::INFINITY, f64::min);
    let hi = pos.fold(0.0f64, f64::max);
    let (lo, hi) = if lo.is_finite() {
        (lo, hi)
    } else {
        (1e-6, 1e-6)
    };
    // Zeros sit at the floor, a step below the smallest positive value.
    let floor = if v.contains(&0.0) { lo / 4.0 } else { lo };
    let (mut a, mut b) = (floor / 1.3, hi * 1.3);
    if b < a * 4.0 {
        let mid = (a * b).sqrt();
        a = mid / 2.0;
        b = mid * 2.0;
    }
    (a, b, floor)
}

/// Ticks of a decimal log axis over [lo, hi]: 1, 2 and 5 times powers of ten (every digit
/// where those give fewer than three).
fn decimal_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let pick = |ms: &[f64]| -> Vec<f64> {
        let mut t = Vec::new();
        let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        for k in k0..=k1 {
            for &m in ms {
                let v = m * 10f64.powi(k);
                if v >= lo && v <= hi {
                    t.push(v);
                }
            }
        }
        t
    };
    let t = pick(&[1.0, 2.0, 5.0]);
    if t.len() >= 3 {
        t
    } else {
        pick(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    }
}

/// Ticks of a binary log axis over [lo, hi]: powers of two, at most six.
fn binary_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (k0, k1) = (lo.log2().ceil() as i32, hi.log2().floor() as i32);
    let step = ((k1 - k0 + 1) as f64 / 6.0).ceil().max(1.0) as i32;
    (k0..=k1)
        .filter(|k| (k - k0) % step == 0)
        .map(|k| 2f64.powi(k))
        .collect()
}

fn decimal_axis(lo: f64, hi: f64) -> Axis {
    (lo..hi).log_scale().with_key_points(decimal_ticks(lo, hi))
}

fn binary_axis(lo: f64, hi: f64) -> Axis {
    (lo..hi)
        .log_scale()
        .base(2.0)
        .with_key_points(binary_ticks(lo, hi))
}

fn error_of(r: &Run, measure: &str) -> Option<f64> {
    match measure {
        "p999" => r.p999,
        "edge" => r.edge_error,
        _ => r.mean,
    }
}

fn sweep_error_of(p: &SweepPoint, measure: &str) -> Option<f64> {
    match measure {
        "p999" => p.p999,
        _ => p.mean,
    }
}

/// Runtimes in order of first appearance.
fn runtimes_of<'a>(names: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let mut v: Vec<&str> = Vec::new();
    for n in names {
        if !v.contains(&n) {
            v.push(n);
        }
    }
    v
}

/// An SVG `width` panels (`PANEL_W`) wide under `title`, split into `panels` panels, with the
/// legend `keys` in a column to their right; `draw` fills panel i.
fn svg(
    title: &str,
    width: u32,
    panels: usize,
    keys: &[(String, Key)],
    draw: impl FnMut(usize, &Area) -> Result<(), DrawError>,
) -> Result<String, DrawError> {
    let each = width * PANEL_W / panels.max(1) as u32;
    svg_panels(title, &vec![each; panels], keys, draw)
}

/// [`svg`] with panels of the given widths in pixels.
fn svg_panels(
    title: &str,
    widths: &[u32],
    keys: &[(String, Key)],
    mut draw: impl FnMut(usize, &Area) -> Result<(), DrawError>,
) -> Result<String, DrawError> {
    let total: u32 = widths.iter().sum();
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (total + LEGEND_W, CHART_H)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, (FONT, 20))?;
        let (mut rest, side) = root.split_horizontally(total);
        legend(&side, keys)?;
        for (i, &w) in widths.iter().enumerate() {
            let (panel, r) = rest.split_horizontally(w);
            draw(i, &panel)?;
            rest = r;
        }
        root.present()?;
    }
    Ok(svg)
}

/// A log-log chart on `area` with the given axes and their descriptions.
fn log_chart<'a, 'b>(
    area: &'a Area<'b>,
    x: Axis,
    y: Axis,
    x_desc: &str,
    y_desc: &str,
    x_fmt: &dyn Fn(&f64) -> String,
) -> Result<Plot<'a, 'b>, DrawError> {
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .bold_line_style(MESH)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(x_fmt)
        .y_label_formatter(&|v| fmt_num(*v))
        .label_style((FONT, 14))
        .draw()?;
    Ok(chart)
}

/// Error (p99.9, mean and edge) against frame time, the Pareto front as a staircase and traverse
/// 1x's time (the iso-time budget) as a dashed line.
fn time_chart(report: &Report, scene: &str) -> Result<Option<String>, DrawError> {
    let runs: Vec<&Run> = report
        .runs
        .iter()
        .filter(|r| r.scene == scene && r.time_ms.is_some_and(|t| t > 0.0))
        .filter(|r| r.p999.is_some() && r.mean.is_some())
        .collect();
    if runs.is_empty() {
        return Ok(None);
    }
    let timer = runs[0].timer.clone().unwrap_or_default();
    let budget = report
        .iso_time
        .iter()
        .find(|t| t.scene == scene)
        .map(|t| t.budget_ms)
        .filter(|b| *b > 0.0);
    let rts = runtimes_of(runs.iter().map(|r| r.runtime.as_str()));
    let mut keys: Vec<(String, Key)> = rts
        .iter()
        .map(|rt| (rt.to_string(), Key::Fill(runtime_colour(rt))))
        .collect();
    keys.extend(rate_keys(runs.iter().map(|r| r.msaa)));
    keys.push(("Pareto front".into(), Key::Line(BLACK)));
    if budget.is_some() {
        keys.push(("traverse 1x time".into(), Key::Dashed(RGBColor(90, 90, 90))));
    }
    let (t0, t1, _) = log_range(runs.iter().filter_map(|r| r.time_ms));
    let title = format!("{scene}: error against frame time ({timer})");
    let svg = svg(&title, 3, RUN_MEASURES.len(), &keys, |i, panel| {
        let (measure, axis) = RUN_MEASURES[i];
        let (y0, y1, floor) = log_range(runs.iter().filter_map(|r| error_of(r, measure)));
        let mut chart = log_chart(
            panel,
            decimal_axis(t0, t1),
            decimal_axis(y0, y1),
            "frame time (ms)",
            axis,
            &|v| fmt_num(*v),
        )?;
        let y = |r: &Run| error_of(r, measure).map_or(floor, |v| v.max(floor));
        for rt in &rts {
            let pts: Vec<(f64, f64, u32)> = runs
                .iter()
                .filter(|r| r.runtime == *rt)
                .map(|r| (r.time_ms.unwrap_or(t0), y(r), r.msaa))
                .collect();
            markers(&mut chart, &pts, runtime_colour(rt))?;
        }
        // The front, fastest first, as a staircase (each front point holds until the next,
        // better one): the boundary of the region it dominates.
        let names = report
            .pareto
            .iter()
            .find(|f| f.scene == scene && f.error == measure)
            .map(|f| f.runs.clone())
            .unwrap_or_default();
        let front: Vec<(f64, f64)> = names
            .iter()
            .filter_map(|n| {
                runs.iter()
                    .find(|r| format!("{}@{}x", r.runtime, r.msaa) == *n)
                    .map(|r| (r.time_ms.unwrap_or(t0), y(r)))
            })
            .collect();
        let mut stair = Vec::new();
        for (k, &(t, v)) in front.iter().enumerate() {
            if k > 0 {
                stair.push((t, front[k - 1].1));
            }
            stair.push((t, v));
        }
        if let Some(&(_, v)) = front.last() {
            stair.push((t1, v));
        }
        chart.draw_series(LineSeries::new(stair, BLACK.stroke_width(2)))?;
        if let Some(b) = budget {
            chart.draw_series(DashedLineSeries::new(
                vec![(b, y0), (b, y1)],
                4,
                4,
                RGBColor(90, 90, 90).stroke_width(1),
            ))?;
        }
        Ok(())
    })?;
    Ok(Some(svg))
}

/// Error (p99.9, mean and edge) against MSAA rate, one line per runtime.
fn msaa_chart(report: &Report, scene: &str) -> Result<Option<String>, DrawError> {
    let runs: Vec<&Run> = report
        .runs
        .iter()
        .filter(|r| r.scene == scene && r.status == "ok" && r.p999.is_some())
        .collect();
    if runs.is_empty() {
        return Ok(None);
    }
    let rts = runtimes_of(runs.iter().map(|r| r.runtime.as_str()));
    let keys: Vec<(String, Key)> = rts
        .iter()
        .map(|rt| (rt.to_string(), Key::Line(runtime_colour(rt))))
        .collect();
    let mlo = runs.iter().map(|r| r.msaa).min().unwrap_or(1) as f64;
    let mhi = runs.iter().map(|r| r.msaa).max().unwrap_or(1) as f64;
    let (x0, x1) = (mlo / 1.5, mhi * 1.5);
    let title = format!("{scene}: error against MSAA rate");
    let svg = svg(&title, 3, RUN_MEASURES.len(), &keys, |i, panel| {
        let (measure, axis) = RUN_MEASURES[i];
        let (y0, y1, floor) = log_range(runs.iter().filter_map(|r| error_of(r, measure)));
        let mut chart = log_chart(
            panel,
            binary_axis(x0, x1),
            decimal_axis(y0, y1),
            "MSAA samples per pixel",
            axis,
            &|v| format!("{}x", fmt_num(*v)),
        )?;
        for rt in &rts {
            let c = runtime_colour(rt);
            let mut pts: Vec<(f64, f64)> = runs
                .iter()
                .filter(|r| r.runtime == *rt)
                .map(|r| {
                    let v = error_of(r, measure).map_or(floor, |v| v.max(floor));
                    (r.msaa as f64, v)
                })
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart.draw_series(LineSeries::new(pts, c.stroke_width(2)).point_size(3))?;
        }
        Ok(())
    })?;
    Ok(Some(svg))
}

/// The memory parts in stacking order (name, colour, value).
fn parts(m: &RuntimeMemory) -> [(&'static str, RGBColor, u64); 5] {
    [
        ("face texels", RGBColor(31, 119, 180), m.face_bytes),
        (
            "borders / padding",
            RGBColor(255, 127, 14),
            m.border_padding_bytes,
        ),
        ("mips", RGBColor(44, 160, 44), m.mip_bytes),
        ("coverage", RGBColor(148, 103, 189), m.coverage_bytes),
        ("tables", RGBColor(214, 39, 40), m.table_bytes),
    ]
}

/// GPU memory per runtime, stacked by part, in the unit (KiB, MiB, ...) of the largest.
fn memory_chart(report: &Report, scene: &str) -> Result<Option<String>, DrawError> {
    let mem: Vec<&RuntimeMemory> = report.memory.iter().filter(|m| m.scene == scene).collect();
    if mem.is_empty() {
        return Ok(None);
    }
    let most = mem.iter().map(|m| m.total_bytes).max().unwrap_or(1).max(1) as f64;
    let (unit, scale) = [("GiB", 1u64 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)]
        .into_iter()
        .find(|&(_, s)| most >= 2.0 * s as f64)
        .unwrap_or(("B", 1));
    let scale = scale as f64;
    let top = most / scale * 1.1;
    let names: Vec<String> = mem.iter().map(|m| m.runtime.clone()).collect();
    let n = mem.len() as i32;
    let keys: Vec<(String, Key)> = parts(mem[0])
        .iter()
        .map(|p| (p.0.to_string(), Key::Fill(p.1)))
        .collect();
    let title = format!("{scene}: GPU memory per runtime");
    let svg = svg(&title, 2, 1, &keys, |_, body| {
        let mut chart = ChartBuilder::on(body)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((0..n - 1).into_segmented(), 0.0..top)?;
        let label = |v: &SegmentValue<i32>| match v {
            SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => {
                names.get(*i as usize).cloned().unwrap_or_default()
            }
            SegmentValue::Last => String::new(),
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(MESH)
            .light_line_style(WHITE)
            .x_labels(mem.len())
            .x_label_formatter(&label)
            .y_desc(format!("GPU memory ({unit})"))
            .y_label_formatter(&|v| fmt_num(*v))
            .label_style((FONT, 14))
            .draw()?;
        for k in 0..5 {
            let bars = mem.iter().enumerate().filter_map(|(i, m)| {
                let p = parts(m);
                let below: u64 = p[..k].iter().map(|x| x.2).sum();
                let v = p[k].2;
                (v > 0).then(|| {
                    let i = i as i32;
                    let mut r = Rectangle::new(
                        [
                            (SegmentValue::Exact(i), below as f64 / scale),
                            (SegmentValue::Exact(i + 1), (below + v) as f64 / scale),
                        ],
                        p[k].1.filled(),
                    );
                    r.set_margin(0, 0, 12, 12);
                    r
                })
            });
            chart.draw_series(bars)?;
        }
        Ok(())
    })?;
    Ok(Some(svg))
}

/// Error (p99.9 and mean) against GPU bytes over the budget sweep, one line per runtime and
/// rate (dashed above the lowest rate), each point a `--max-res`.
fn sweep_chart(report: &Report, scene: &str) -> Result<Option<String>, DrawError> {
    let pts: Vec<&SweepPoint> = report
        .sweep
        .iter()
        .filter(|p| p.scene == scene && p.status == "ok" && p.gpu_bytes > 0 && p.p999.is_some())
        .collect();
    if pts.is_empty() {
        return Ok(None);
    }
    let lowest = pts.iter().map(|p| p.msaa).min().unwrap_or(1);
    let mut res: Vec<u32> = pts.iter().map(|p| p.max_res).collect();
    res.sort_unstable();
    res.dedup();
    let res: Vec<String> = res.iter().map(|r| r.to_string()).collect();
    let mut lines: Vec<(&str, u32)> = Vec::new();
    for p in &pts {
        if !lines.contains(&(p.runtime.as_str(), p.msaa)) {
            lines.push((p.runtime.as_str(), p.msaa));
        }
    }
    let mut keys: Vec<(String, Key)> = lines
        .iter()
        .map(|&(rt, m)| {
            let c = runtime_colour(rt);
            let k = if m == lowest {
                Key::Line(c)
            } else {
                Key::Dashed(c)
            };
            (format!("{rt} {m}x"), k)
        })
        .collect();
    keys.extend(rate_keys(pts.iter().map(|p| p.msaa)));
    let (x0, x1, _) = log_range(pts.iter().map(|p| p.gpu_bytes as f64));
    let title = format!(
        "{scene}: error against GPU bytes, --max-res {}",
        res.join(",")
    );
    let svg = svg(&title, 2, 2, &keys, |i, panel| {
        let (measure, axis) = MEASURES[i];
        let (y0, y1, floor) = log_range(pts.iter().filter_map(|p| sweep_error_of(p, measure)));
        let mut chart = log_chart(
            panel,
            binary_axis(x0, x1),
            decimal_axis(y0, y1),
            "GPU bytes",
            axis,
            &|v| fmt_bytes(*v),
        )?;
        for &(rt, m) in &lines {
            let c = runtime_colour(rt);
            let mut line: Vec<(f64, f64, u32)> = pts
                .iter()
                .filter(|p| p.runtime == rt && p.msaa == m)
                .map(|p| {
                    let v = sweep_error_of(p, measure).map_or(floor, |v| v.max(floor));
                    (p.gpu_bytes as f64, v, p.msaa)
                })
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            let xy: Vec<(f64, f64)> = line.iter().map(|p| (p.0, p.1)).collect();
            if m == lowest {
                chart.draw_series(LineSeries::new(xy, c.stroke_width(2)))?;
            } else {
                chart.draw_series(DashedLineSeries::new(xy, 5, 3, c.stroke_width(2)))?;
            }
            markers(&mut chart, &line, c)?;
        }
        Ok(())
    })?;
    Ok(Some(svg))
}

/// Fills of the compression chart's variants: the scene as baked, its 8-bit bake, then each
/// compressed mode.
const VARIANT_FILLS: [RGBColor; 4] = [
    RGBColor(110, 110, 110),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
];

/// Block compression on a scene (`verify --compress`): per runtime, its GPU memory as baked,
/// in 8 bits (`+u8`, for the 8-bit modes) and in each mode (`+MODE`), and seam excess, mean error and (when timed)
/// frame time against those bytes, one line per runtime through its variants at one MSAA rate
/// (4x where run, else the highest).
fn compress_chart(report: &Report, scene: &str) -> Result<Option<String>, DrawError> {
    let cps: Vec<&CompressionPoint> = report
        .compression
        .iter()
        .filter(|c| c.scene == scene)
        .collect();
    if cps.is_empty() {
        return Ok(None);
    }
    let rates: Vec<u32> = cps.iter().map(|c| c.msaa).collect();
    let rate = if rates.contains(&4) {
        4
    } else {
        rates.iter().copied().max().unwrap_or(1)
    };
    let mut variants = vec![scene.to_string(), format!("{scene}+{U8_VARIANT}")];
    for c in &cps {
        let v = format!("{scene}+{}", c.mode);
        if !variants.contains(&v) {
            variants.push(v);
        }
    }
    variants.retain(|v| report.runs.iter().any(|r| &r.scene == v));
    let variants = &variants[..variants.len().min(VARIANT_FILLS.len())];
    let label = |v: &str| match v.strip_prefix(scene) {
        Some("") => "as baked".to_string(),
        Some(m) => m.trim_start_matches('+').to_string(),
        None => v.to_string(),
    };
    // Marker shape per variant (the codes `markers` draws: ●, ▲, ✚, ■).
    const SHAPES: [u32; 4] = [1, 2, 4, 8];
    let rts = runtimes_of(cps.iter().map(|c| c.runtime.as_str()));
    let run = |v: &str, rt: &str| {
        report
            .runs
            .iter()
            .find(|r| r.scene == v && r.runtime == rt && r.msaa == rate && r.status == "ok")
    };
    let timed = cps.iter().any(|c| c.time_ms.is_some());
    let mut keys: Vec<(String, Key)> = variants
        .iter()
        .zip(VARIANT_FILLS)
        .map(|(v, c)| (format!("{} bytes", label(v)), Key::Fill(c)))
        .collect();
    keys.extend(
        rts.iter()
            .map(|rt| (rt.to_string(), Key::Line(runtime_colour(rt)))),
    );
    keys.extend(
        variants
            .iter()
            .zip(SHAPES)
            .map(|(v, m)| (label(v), Key::Marker(m))),
    );
    let measures: Vec<(&str, &str)> = [
        ("seam", "seam excess"),
        ("mean", "mean error"),
        ("time", "frame time (ms)"),
    ]
    .into_iter()
    .take(if timed { 3 } else { 2 })
    .collect();
    let value = |r: &Run, m: &str| match m {
        "seam" => r.seam_excess,
        "mean" => r.mean,
        _ => r.time_ms,
    };
    let bytes_of = |v: &str, rt: &str| {
        report
            .memory
            .iter()
            .find(|m| m.scene == v && m.runtime == rt)
            .map(|m| m.total_bytes)
    };
    let most = variants
        .iter()
        .flat_map(|v| rts.iter().filter_map(move |rt| bytes_of(v, rt)))
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let (unit, scale) = [("GiB", 1u64 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)]
        .into_iter()
        .find(|&(_, s)| most >= 2.0 * s as f64)
        .unwrap_or(("B", 1));
    let scale = scale as f64;
    let all_bytes = variants
        .iter()
        .flat_map(|v| rts.iter().filter_map(move |rt| run(v, rt)))
        .map(|r| r.gpu_bytes as f64);
    let (x0, x1, _) = log_range(all_bytes);
    let title = format!("{scene}: block compression, GPU memory and error at {rate}x");
    let n = rts.len();
    // The bars get room for every runtime's name under its group.
    let mut widths = vec![(n as u32 * 110).max(PANEL_W)];
    widths.extend(measures.iter().map(|_| PANEL_W));
    let svg = svg_panels(&title, &widths, &keys, |i, panel| {
        if i == 0 {
            // One segment per (runtime, variant), a blank one after each runtime's group;
            // the runtime's name under the middle of its group.
            let group = variants.len() + 1;
            let segs = (n * group) as i32;
            let mut chart = ChartBuilder::on(panel)
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d((0..segs - 1).into_segmented(), 0.0..most / scale * 1.1)?;
            let tick = |v: &SegmentValue<i32>| match v {
                SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => {
                    let (j, k) = (*i as usize / group, *i as usize % group);
                    if k == (group - 1) / 2 {
                        rts.get(j).map(|s| s.to_string()).unwrap_or_default()
                    } else {
                        String::new()
                    }
                }
                SegmentValue::Last => String::new(),
            };
            chart
                .configure_mesh()
                .disable_x_mesh()
                .bold_line_style(MESH)
                .light_line_style(WHITE)
                .x_labels(segs as usize)
                .x_label_formatter(&tick)
                .y_desc(format!("GPU memory ({unit})"))
                .y_label_formatter(&|v| fmt_num(*v))
                .label_style((FONT, 12))
                .draw()?;
            for (k, (v, fill)) in variants.iter().zip(VARIANT_FILLS).enumerate() {
                let bars = rts.iter().enumerate().filter_map(|(j, rt)| {
                    let b = bytes_of(v, rt)? as f64 / scale;
                    let x = (j * group + k) as i32;
                    let mut r = Rectangle::new(
                        [
                            (SegmentValue::Exact(x), 0.0),
                            (SegmentValue::Exact(x + 1), b),
                        ],
                        fill.filled(),
                    );
                    r.set_margin(0, 0, 1, 1);
                    Some(r)
                });
                chart.draw_series(bars)?;
            }
            return Ok(());
        }
        let (measure, axis) = measures[i - 1];
        let ys = variants
            .iter()
            .flat_map(|v| rts.iter().filter_map(move |rt| run(v, rt)))
            .filter_map(|r| value(r, measure));
        let (y0, y1, floor) = log_range(ys);
        let mut chart = log_chart(
            panel,
            binary_axis(x0, x1),
            decimal_axis(y0, y1),
            "GPU bytes",
            axis,
            &|v| fmt_bytes(*v),
        )?;
        for rt in &rts {
            let c = runtime_colour(rt);
            let pts: Vec<(f64, f64, u32)> = variants
                .iter()
                .zip(SHAPES)
                .filter_map(|(v, m)| {
                    let r = run(v, rt)?;
                    let y = value(r, measure)?;
                    Some((r.gpu_bytes as f64, y.max(floor), m))
                })
                .collect();
            let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
            chart.draw_series(LineSeries::new(xy, c.stroke_width(2)))?;
            markers(&mut chart, &pts, c)?;
        }
        Ok(())
    })?;
    Ok(Some(svg))
}

/// Writes every chart of every scene into `DIR/charts/`; returns them per scene (in the runs'
/// scene order). A chart with nothing to draw (no timed runs, no sweep) is left out.
pub fn write_all(dir: &Path, report: &Report) -> Result<Vec<(String, Vec<Chart>)>, VerifyError> {
    type Draw = fn(&Report, &str) -> Result<Option<String>, DrawError>;
    let kinds: [(&'static str, &str, Draw); 5] = [
        ("time", "error against frame time", time_chart),
        ("msaa", "error against MSAA rate", msaa_chart),
        ("memory", "GPU memory per runtime", memory_chart),
        (
            "sweep",
            "error against GPU bytes (budget sweep)",
            sweep_chart,
        ),
        (
            "compress",
            "block compression: GPU memory, seams and error",
            compress_chart,
        ),
    ];
    let mut scenes = super::tradeoff::scenes(&report.runs);
    for p in &report.sweep {
        if !scenes.contains(&p.scene) {
            scenes.push(p.scene.clone());
        }
    }
    let cdir = dir.join(CHART_DIR);
    let mut out = Vec::new();
    for scene in scenes {
        let mut charts = Vec::new();
        for (kind, what, draw) in kinds {
            let file = format!("{CHART_DIR}/{}_{kind}.svg", file_safe(&scene));
            let path = dir.join(&file);
            let svg = draw(report, &scene)
                .map_err(|e| VerifyError::file(&path, format!("cannot draw the chart: {e}")))?;
            if let Some(svg) = svg {
                std::fs::create_dir_all(&cdir)
                    .map_err(|e| VerifyError::file(&cdir, format!("cannot create: {e}")))?;
                ptex::write_atomic(&path, svg.as_bytes(), false)
                    .map_err(|e| VerifyError::file(&path, format!("cannot write: {e}")))?;
                charts.push(Chart {
                    kind,
                    file,
                    title: format!("{scene}: {what}"),
                });
            }
        }
        out.push((scene, charts));
    }
    Ok(out)
}
