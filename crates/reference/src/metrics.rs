//! Image metrics against a reference (DESIGN.md §7.3), in linear units.
//!
//! Definitions, fixed here:
//! - **Pixel error** e = max over R, G, B of |test − reference|. Evaluated pixels: those
//!   covered in either image (A > 0) when an image has alpha, else all; pixels where either
//!   image is NaN or ±Inf are left out of every statistic and counted instead.
//! - **Percentiles**: p99.9 = x such that at least ⌈N/1000⌉ of the N evaluated pixels have
//!   e ≥ x (the ⌈N/1000⌉-th largest error); p99 likewise with ⌈N/100⌉.
//! - **Edge pixels** M: the projected face-edge mask (the renderer's: a face edge or a
//!   silhouette crosses the pixel). These are the pixels "within one pixel of a projected face
//!   edge".
//! - **Seam excess** = mean e over evaluated edge pixels ÷ mean e over the other evaluated
//!   pixels. **Face-normalised**: the mean over edge pixels of e ÷ (mean e over the non-edge
//!   pixels of the pixel's dominant face); edge pixels whose face has no non-edge pixels or a
//!   zero interior error are skipped (and counted).
//! - **Step ratio**: for 4-neighbour pairs (p, q) of evaluated pixels, δ = max over channels of
//!   |d(p) − d(q)| with d = test − reference (signed); mean δ over pairs with p or q in M ÷
//!   mean δ over pairs with neither in M. A blur spreads the error (ratio ≈ 1); a step makes
//!   the pairs across the edge jump (ratio ≫ 1).
//! - **Distance to the edge**: exact Euclidean distance transform of M (Felzenszwalb &
//!   Huttenlocher 2012), pixel centre to the nearest edge-pixel centre, minus half a pixel
//!   (the edge lies somewhere inside that pixel), 0 on M itself. The profile bins are
//!   [0, 0.5), [0.5, 1), [1, 2), [2, 4), [4, 8), [8, ∞): M, then its 4- and 8-neighbours, ...
//!   Without a mask every pixel is at ∞.

use serde::Serialize;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

use super::conventions::NO_FACE;
use super::error::{ReferenceError, Result};
use super::image_io::{self, FloatImage};

/// Lower bounds of the distance bins, in pixels.
pub const PROFILE_BINS: [f64; 6] = [0.0, 0.5, 1.0, 2.0, 4.0, 8.0];

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProfileBin {
    /// Distance range [from, to) in pixels; `to` = null for the last bin.
    pub from: f64,
    pub to: Option<f64>,
    pub pixels: usize,
    pub mean_error: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    pub test: String,
    pub reference: String,
    pub width: usize,
    pub height: usize,
    /// Evaluated pixels (covered, finite in both).
    pub pixels: usize,
    pub mean: f64,
    pub rmse: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    /// Pixels of the test image with a NaN, an ±Inf, or a finite negative value (−0 is not) in
    /// any channel.
    pub nan_pixels: usize,
    pub inf_pixels: usize,
    pub negative_pixels: usize,
    /// Pixels of the reference with NaN or ±Inf (should be 0).
    pub reference_non_finite_pixels: usize,
    /// Where the edge mask came from: "png", "reference", "test" or "none".
    pub edge_source: String,
    pub edge_pixels: usize,
    pub seam_excess: Option<f64>,
    pub face_normalised_seam_excess: Option<f64>,
    pub face_normalised_skipped: usize,
    pub step_ratio: Option<f64>,
    pub profile: Vec<ProfileBin>,
    /// Mean LDR-FLIP (NVIDIA's perceptual difference, 0 = identical) of the two images
    /// composited over black, encoded to sRGB 8-bit, at the default 67 pixels per degree.
    /// An extra column beside the linear metrics; `None` when an image has no pixels.
    pub flip_mean: Option<f64>,
    pub heatmap: Option<PathBuf>,
    /// Error at the top of the heatmap's colour bar.
    pub heatmap_scale: Option<f64>,
}

/// Options of `ptexpack compare`.
#[derive(Debug, Clone, Default)]
pub struct CompareOptions {
    /// Edge mask PNG; default: the reference's (then the test's) `edge` channel.
    pub edges: Option<PathBuf>,
    /// Write an error heatmap PNG here.
    pub heatmap: Option<PathBuf>,
    /// Error at the top of the colour bar; default: the largest error (at least 1e-6).
    pub heatmap_scale: Option<f64>,
}

/// Per-pixel inputs of [`compare`] beyond the two images.
#[derive(Debug, Clone, Copy, Default)]
pub struct Annotations<'a> {
    pub edges: Option<&'a [bool]>,
    /// Dominant face id per pixel (`NO_FACE` where none).
    pub faces: Option<&'a [u32]>,
}

/// Per-pixel error map of a comparison (for heatmaps): `None` = not evaluated, NaN = a
/// non-finite pixel.
pub struct ErrorMap {
    pub width: usize,
    pub height: usize,
    pub error: Vec<Option<f64>>,
}

/// Compares `test` against `reference` (same size; checked by the caller or `compare_files`).
pub fn compare(
    test: &FloatImage,
    reference: &FloatImage,
    ann: Annotations,
) -> (CompareReport, ErrorMap) {
    let (w, h) = (reference.width, reference.height);
    let n = w * h;
    let any_alpha = test.has_alpha || reference.has_alpha;
    let (t, r) = (&test.rgba, &reference.rgba);
    let mut nan = 0;
    let mut inf = 0;
    let mut neg = 0;
    let mut ref_bad = 0;
    let mut err: Vec<Option<f64>> = vec![None; n];
    let mut signed = vec![[0.0f64; 3]; n];
    for i in 0..n {
        let tp = &t[4 * i..4 * i + 4];
        let rp = &r[4 * i..4 * i + 4];
        let t_nan = tp.iter().any(|x| x.is_nan());
        let t_inf = tp.iter().any(|x| x.is_infinite());
        nan += t_nan as usize;
        inf += t_inf as usize;
        neg += tp.iter().any(|&x| x.is_finite() && x < 0.0) as usize;
        let r_bad = rp.iter().any(|x| !x.is_finite());
        ref_bad += r_bad as usize;
        let covered = !any_alpha || tp[3] > 0.0 || rp[3] > 0.0 || t_nan || t_inf;
        if !covered {
            continue;
        }
        if t_nan || t_inf || r_bad {
            err[i] = Some(f64::NAN);
            continue;
        }
        let mut e = 0.0f64;
        for c in 0..3 {
            let d = tp[c] as f64 - rp[c] as f64;
            signed[i][c] = d;
            e = e.max(d.abs());
        }
        err[i] = Some(e);
    }
    let finite = |i: usize| err[i].filter(|e| e.is_finite());
    let mut values: Vec<f64> = (0..n).filter_map(finite).collect();
    let count = values.len();
    let (mut mean, mut rmse, mut max) = (0.0, 0.0, 0.0);
    if count > 0 {
        mean = values.iter().sum::<f64>() / count as f64;
        rmse = (values.iter().map(|e| e * e).sum::<f64>() / count as f64).sqrt();
        max = values.iter().copied().fold(0.0, f64::max);
    }
    values.sort_by(|a, b| b.total_cmp(a));
    let pct = |den: usize| -> f64 {
        if count == 0 {
            return 0.0;
        }
        // ⌈N/den⌉-th largest, in integers so that N = 1000 gives exactly the largest.
        values[count.div_ceil(den) - 1]
    };
    let (p99, p999) = (pct(100), pct(1000));

    let edges = ann.edges.filter(|m| m.len() == n);
    let in_m = |i: usize| edges.is_some_and(|m| m[i]);
    let mean_of = |it: &mut dyn Iterator<Item = f64>| {
        let (s, k) = it.fold((0.0, 0usize), |(s, k), e| (s + e, k + 1));
        (k > 0).then(|| s / k as f64)
    };
    let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) if b > 0.0 => Some(a / b),
        _ => None,
    };
    let mut seam_excess = None;
    let mut face_norm = None;
    let mut skipped = 0;
    let mut step_ratio = None;
    let dist = edges.map(|m| edge_distance(w, h, m));
    if edges.is_some() {
        let seam = mean_of(&mut (0..n).filter(|&i| in_m(i)).filter_map(finite));
        let other = mean_of(&mut (0..n).filter(|&i| !in_m(i)).filter_map(finite));
        seam_excess = ratio(seam, other);

        if let Some(faces) = ann.faces.filter(|f| f.len() == n) {
            let mut interior: HashMap<u32, (f64, usize)> = HashMap::new();
            for i in (0..n).filter(|&i| !in_m(i) && faces[i] != NO_FACE) {
                if let Some(e) = finite(i) {
                    let s = interior.entry(faces[i]).or_default();
                    s.0 += e;
                    s.1 += 1;
                }
            }
            let mut ratios = Vec::new();
            for i in (0..n).filter(|&i| in_m(i)) {
                let Some(e) = finite(i) else { continue };
                match interior.get(&faces[i]) {
                    Some(&(s, k)) if s > 0.0 => ratios.push(e / (s / k as f64)),
                    _ => skipped += 1,
                }
            }
            face_norm = mean_of(&mut ratios.into_iter());
        }

        let (mut near, mut far) = ((0.0, 0usize), (0.0, 0usize));
        for y in 0..h {
            for x in 0..w {
                let p = y * w + x;
                for q in [(x + 1 < w).then(|| p + 1), (y + 1 < h).then(|| p + w)]
                    .into_iter()
                    .flatten()
                {
                    if finite(p).is_none() || finite(q).is_none() {
                        continue;
                    }
                    let d = (0..3)
                        .map(|c| (signed[p][c] - signed[q][c]).abs())
                        .fold(0.0, f64::max);
                    let acc = if in_m(p) || in_m(q) {
                        &mut near
                    } else {
                        &mut far
                    };
                    acc.0 += d;
                    acc.1 += 1;
                }
            }
        }
        let m = |(s, k): (f64, usize)| (k > 0).then(|| s / k as f64);
        step_ratio = ratio(m(near), m(far));
    }

    let mut bins: Vec<(f64, usize)> = vec![(0.0, 0); PROFILE_BINS.len()];
    for i in 0..n {
        if let Some(e) = finite(i) {
            let d = dist.as_ref().map_or(f64::INFINITY, |d| d[i]);
            let b = PROFILE_BINS.iter().rposition(|&lo| d >= lo).unwrap_or(0);
            bins[b].0 += e;
            bins[b].1 += 1;
        }
    }
    let profile = bins
        .iter()
        .enumerate()
        .map(|(b, &(s, k))| ProfileBin {
            from: PROFILE_BINS[b],
            to: PROFILE_BINS.get(b + 1).copied(),
            pixels: k,
            mean_error: (k > 0).then(|| s / k as f64),
        })
        .collect();

    let report = CompareReport {
        test: String::new(),
        reference: String::new(),
        width: w,
        height: h,
        pixels: count,
        mean,
        rmse,
        p99,
        p999,
        max,
        nan_pixels: nan,
        inf_pixels: inf,
        negative_pixels: neg,
        reference_non_finite_pixels: ref_bad,
        edge_source: if edges.is_some() { "given" } else { "none" }.to_string(),
        edge_pixels: edges.map_or(0, |m| m.iter().filter(|&&e| e).count()),
        seam_excess,
        face_normalised_seam_excess: face_norm,
        face_normalised_skipped: skipped,
        step_ratio,
        profile,
        flip_mean: flip_mean(test, reference),
        heatmap: None,
        heatmap_scale: None,
    };
    (
        report,
        ErrorMap {
            width: w,
            height: h,
            error: err,
        },
    )
}

/// Distance of each pixel to the edge mask as defined in the module comment (∞ without any
/// mask pixel).
pub fn edge_distance(w: usize, h: usize, mask: &[bool]) -> Vec<f64> {
    // Squared distances; a large finite value stands for "no site" so the envelope stays finite.
    const FAR: f64 = 1e20;
    let mut f: Vec<f64> = mask.iter().map(|&m| if m { 0.0 } else { FAR }).collect();
    let mut col = vec![0.0; h];
    let mut out = vec![0.0; h.max(w)];
    for x in 0..w {
        for y in 0..h {
            col[y] = f[y * w + x];
        }
        dt1d(&col, &mut out[..h]);
        for y in 0..h {
            f[y * w + x] = out[y];
        }
    }
    for y in 0..h {
        let row = f[y * w..(y + 1) * w].to_vec();
        dt1d(&row, &mut out[..w]);
        f[y * w..(y + 1) * w].copy_from_slice(&out[..w]);
    }
    f.into_iter()
        .map(|d2| {
            if d2 >= FAR * 0.5 {
                f64::INFINITY
            } else if d2 == 0.0 {
                0.0
            } else {
                d2.sqrt() - 0.5
            }
        })
        .collect()
}

/// 1-D squared distance transform: d[q] = min_p (q − p)² + f[p] (lower envelope of parabolas).
fn dt1d(f: &[f64], d: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let sq = |q: usize| (q * q) as f64;
    for q in 1..n {
        let mut s;
        loop {
            let p = v[k];
            s = ((f[q] + sq(q)) - (f[p] + sq(p))) / (2.0 * (q as f64 - p as f64));
            // z[0] = −∞ stops the walk at k = 0.
            if s <= z[k] {
                k -= 1;
            } else {
                break;
            }
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    let mut k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dx = q as f64 - p as f64;
        *dq = dx * dx + f[p];
    }
}

/// Colour of error fraction t ∈ [0, 1]: an inferno-like ramp (dark → purple → orange → pale).
fn ramp(t: f64) -> [u8; 3] {
    const KEYS: [[f64; 3]; 5] = [
        [0.0, 0.0, 4.0],
        [87.0, 16.0, 110.0],
        [188.0, 55.0, 84.0],
        [249.0, 142.0, 9.0],
        [252.0, 255.0, 164.0],
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    [0, 1, 2].map(|c| (KEYS[i][c] + (KEYS[i + 1][c] - KEYS[i][c]) * f).round() as u8)
}

/// Heatmap: the error map coloured by [`ramp`] up to `scale`, NaN/Inf pixels magenta, pixels
/// not evaluated dark grey; a colour bar (0 at the bottom, `scale` at the top, ticks at
/// quarters) 16 px to the right. Returns the RGB8 image and its width.
pub fn heatmap(map: &ErrorMap, scale: f64) -> (Vec<u8>, usize) {
    let (w, h) = (map.width, map.height);
    let bar = 16;
    // Tick labels need 5 rows each at 5 ticks; smaller images keep the bare bar.
    let labels = h >= 5 * (GLYPH_H + 1);
    let label_w = if labels {
        1 + LABEL_CHARS * (GLYPH_W + 1)
    } else {
        0
    };
    let ww = w + bar + label_w;
    let mut rgb = vec![0u8; 3 * ww * h];
    for y in 0..h {
        for x in 0..w {
            let c = match map.error[y * w + x] {
                None => [32, 32, 32],
                Some(e) if !e.is_finite() => [255, 0, 255],
                Some(e) => ramp(e / scale),
            };
            rgb[3 * (y * ww + x)..3 * (y * ww + x) + 3].copy_from_slice(&c);
        }
        let t = if h > 1 {
            1.0 - y as f64 / (h - 1) as f64
        } else {
            1.0
        };
        let tick = h > 4 && (0..=4).any(|k| y == (k * (h - 1)) / 4);
        for x in w + 4..w + bar {
            let c = if tick && x >= w + bar - 4 {
                [255, 255, 255]
            } else {
                ramp(t)
            };
            rgb[3 * (y * ww + x)..3 * (y * ww + x) + 3].copy_from_slice(&c);
        }
    }
    if labels {
        for k in 0..=4usize {
            let y_tick = (k * (h - 1)) / 4;
            let value = scale * (1.0 - k as f64 / 4.0);
            // Centred on the tick, kept inside the image.
            let top = y_tick.saturating_sub(GLYPH_H / 2).min(h - GLYPH_H);
            draw_text(&mut rgb, ww, w + bar + 1, top, &tick_label(value));
        }
    }
    (rgb, ww)
}

const GLYPH_W: usize = 3;
const GLYPH_H: usize = 5;
#[doc(hidden)] // pub for the tests (tests/it/metrics.rs), not an API
pub const LABEL_CHARS: usize = 7;

/// A tick value in at most `LABEL_CHARS` characters: fixed point where it fits, else `1e-6`.
#[doc(hidden)] // pub for the tests (tests/it/metrics.rs), not an API
pub fn tick_label(v: f64) -> String {
    let fixed = format!("{v:.4}");
    let fixed = fixed.trim_end_matches('0').trim_end_matches('.');
    let fixed = if fixed.is_empty() { "0" } else { fixed };
    if fixed.len() <= LABEL_CHARS && (v == 0.0 || v >= 1e-3) {
        fixed.to_string()
    } else {
        let e = format!("{v:.0e}");
        e.chars().take(LABEL_CHARS).collect()
    }
}

/// 3×5 bitmap glyphs (rows top to bottom, bit 2 = left column) for the tick labels.
fn glyph(c: char) -> [u8; GLYPH_H] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        'e' => [0, 7, 7, 4, 7],
        _ => [0; GLYPH_H],
    }
}

fn draw_text(rgb: &mut [u8], stride: usize, x0: usize, y0: usize, text: &str) {
    for (i, c) in text.chars().enumerate() {
        for (row, bits) in glyph(c).iter().enumerate() {
            for col in 0..GLYPH_W {
                if bits & (4 >> col) != 0 {
                    let (x, y) = (x0 + i * (GLYPH_W + 1) + col, y0 + row);
                    if x < stride {
                        let o = 3 * (y * stride + x);
                        if let Some(px) = rgb.get_mut(o..o + 3) {
                            px.copy_from_slice(&[255, 255, 255]);
                        }
                    }
                }
            }
        }
    }
}

/// `ptexpack compare TEST.exr REFERENCE.exr [--edges MASK.png] [--heatmap OUT.png]`: the first
/// file is measured against the second.
pub fn compare_files(
    test: &Path,
    reference: &Path,
    opts: &CompareOptions,
) -> Result<CompareReport> {
    let t = image_io::read_exr(test)?;
    let r = image_io::read_exr(reference)?;
    if (t.width, t.height) != (r.width, r.height) {
        return Err(ReferenceError::image(
            test,
            format!(
                "{}x{} does not match {} ({}x{})",
                t.width,
                t.height,
                reference.display(),
                r.width,
                r.height
            ),
        ));
    }
    let png_mask;
    let (edges, source) = match &opts.edges {
        Some(p) => {
            let (w, h, m) = image_io::read_mask_png(p)?;
            if (w, h) != (r.width, r.height) {
                return Err(ReferenceError::image(
                    p,
                    format!("mask is {w}x{h}, the images are {}x{}", r.width, r.height),
                ));
            }
            png_mask = m;
            (Some(png_mask.as_slice()), "png")
        }
        None => match (&r.edge, &t.edge) {
            (Some(m), _) => (Some(m.as_slice()), "reference"),
            (None, Some(m)) => (Some(m.as_slice()), "test"),
            _ => (None, "none"),
        },
    };
    let faces = r.face.as_deref().or(t.face.as_deref());
    let (mut report, map) = compare(&t, &r, Annotations { edges, faces });
    report.test = test.display().to_string();
    report.reference = reference.display().to_string();
    report.edge_source = source.to_string();
    if let Some(p) = &opts.heatmap {
        let scale = opts.heatmap_scale.unwrap_or(report.max).max(1e-6);
        let (rgb, ww) = heatmap(&map, scale);
        image_io::write_rgb_png(p, ww, map.height, &rgb)?;
        report.heatmap = Some(p.clone());
        report.heatmap_scale = Some(scale);
    }
    Ok(report)
}

/// sRGB 8-bit encoding of a linear value (non-finite values become 0: FLIP sees them as black).
fn srgb8(x: f32) -> u8 {
    if x.is_finite() {
        format::srgb::encode(x)
    } else {
        0
    }
}

/// Mean LDR-FLIP of the RGB (already premultiplied over black) of two equal-size images.
fn flip_mean(test: &FloatImage, reference: &FloatImage) -> Option<f64> {
    let (w, h) = (reference.width, reference.height);
    if w == 0 || h == 0 || test.width != w || test.height != h {
        return None;
    }
    let rgb = |img: &FloatImage| -> Vec<u8> {
        img.rgba
            .chunks_exact(4)
            .flat_map(|p| [srgb8(p[0]), srgb8(p[1]), srgb8(p[2])])
            .collect()
    };
    let (a, b) = (rgb(test), rgb(reference));
    let ia = nv_flip::FlipImageRgb8::with_data(w as u32, h as u32, &a);
    let ib = nv_flip::FlipImageRgb8::with_data(w as u32, h as u32, &b);
    let map = nv_flip::flip(ib, ia, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    Some(nv_flip::FlipPool::from_image(&map).mean() as f64)
}

impl fmt::Display for CompareReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.4}"));
        writeln!(
            f,
            "{} vs {} ({}x{}, {} px evaluated)",
            self.test, self.reference, self.width, self.height, self.pixels
        )?;
        writeln!(
            f,
            "error: mean {:.6}  rmse {:.6}  p99 {:.6}  p99.9 {:.6}  max {:.6}",
            self.mean, self.rmse, self.p99, self.p999, self.max
        )?;
        writeln!(
            f,
            "test pixels with NaN {}, Inf {}, negative {}; reference non-finite {}",
            self.nan_pixels,
            self.inf_pixels,
            self.negative_pixels,
            self.reference_non_finite_pixels
        )?;
        writeln!(
            f,
            "edges ({}): {} px; seam excess {}, face-normalised {} ({} skipped), step ratio {}",
            self.edge_source,
            self.edge_pixels,
            opt(self.seam_excess),
            opt(self.face_normalised_seam_excess),
            self.face_normalised_skipped,
            opt(self.step_ratio)
        )?;
        writeln!(
            f,
            "FLIP (LDR, sRGB over black): mean {}",
            opt(self.flip_mean)
        )?;
        write!(f, "error by distance to the nearest edge:")?;
        for b in &self.profile {
            let range = match b.to {
                Some(to) => format!("{}-{}", b.from, to),
                None => format!(">{}", b.from),
            };
            write!(f, "  {range} px: {} ({} px)", opt(b.mean_error), b.pixels)?;
        }
        if let (Some(p), Some(s)) = (&self.heatmap, self.heatmap_scale) {
            write!(f, "\nheatmap: {} (colour bar 0..{s:.6})", p.display())?;
        }
        Ok(())
    }
}
