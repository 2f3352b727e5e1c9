//! Benchmarks behind `ptexpack bench`: full-resolution decode throughput, and the generated
//! input it is measured on. Timings are reported, never asserted.

use std::fmt;
use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;

use crate::ptex::read::PtexReader;
use crate::ptex::PtexError;
use crate::synth;

/// Result of `read`: texel bytes decoded per run and the run times.
#[derive(Debug, Clone)]
pub struct ReadReport {
    pub file: String,
    pub faces: usize,
    pub texel_bytes: u64,
    pub threads: usize,
    /// Seconds per run, sorted.
    pub seconds: Vec<f64>,
}

impl ReadReport {
    pub fn median(&self) -> f64 {
        let n = self.seconds.len();
        if n == 0 {
            return f64::NAN;
        }
        if n % 2 == 1 {
            self.seconds[n / 2]
        } else {
            0.5 * (self.seconds[n / 2 - 1] + self.seconds[n / 2])
        }
    }
    fn mbps(&self, s: f64) -> f64 {
        self.texel_bytes as f64 / 1e6 / s
    }
}

impl fmt::Display for ReadReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (lo, hi) = (self.seconds[0], self.seconds[self.seconds.len() - 1]);
        write!(
            f,
            "{}: {} faces, {:.1} MB of texels, {} runs on {} threads: median {:.1} MB/s \
             ({:.1} ms), min {:.1} MB/s, max {:.1} MB/s",
            self.file,
            self.faces,
            self.texel_bytes as f64 / 1e6,
            self.seconds.len(),
            self.threads,
            self.mbps(self.median()),
            self.median() * 1e3,
            self.mbps(hi),
            self.mbps(lo),
        )
    }
}

/// Opens `path` and decodes every face at full resolution, in parallel, `runs` times.
/// Each run includes opening the file (headers and face info), as a pipeline step would.
pub fn read(path: &Path, runs: usize) -> Result<ReadReport, PtexError> {
    let mut seconds = Vec::with_capacity(runs);
    let mut texel_bytes = 0u64;
    let mut faces = 0;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let r = PtexReader::open(path)?;
        faces = r.info().nfaces;
        texel_bytes = (0..faces)
            .into_par_iter()
            .map(|f| r.face_data(f).map(|d| d.len() as u64))
            .try_reduce(|| 0, |a, b| Ok(a + b))?;
        seconds.push(t.elapsed().as_secs_f64());
    }
    seconds.sort_by(f64::total_cmp);
    Ok(ReadReport {
        file: path.display().to_string(),
        faces,
        texel_bytes,
        threads: rayon::current_num_threads(),
        seconds,
    })
}

/// Writes the benchmark input: `faces` RGB8 faces of `res`² on a near-square grid, smooth
/// content plus noise (so it compresses like real paint), with the standard mesh meta keys.
/// Returns the file size.
pub fn make_input(path: &Path, faces: usize, res: usize) -> Result<u64, PtexError> {
    synth::write_grid_asset(path, faces, res)
}

/// Result of `convert`: the conversion's run times beside a decode-only pass over the same file.
#[derive(Debug, Clone)]
pub struct ConvertReport {
    pub read: ReadReport,
    /// Seconds per conversion run (open, decode, encode, write, commit), sorted.
    pub seconds: Vec<f64>,
    pub output_bytes: u64,
    pub runtimes: String,
    /// Seconds to write `output_bytes` (a buffer already in memory) to a file beside the output:
    /// with the decode, the physical floor of a conversion (DESIGN §8).
    pub write_seconds: f64,
}

impl ConvertReport {
    pub fn median(&self) -> f64 {
        ReadReport {
            seconds: self.seconds.clone(),
            ..self.read.clone()
        }
        .median()
    }
}

impl fmt::Display for ConvertReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "read:    {}", self.read)?;
        let (m, r) = (self.median(), self.read.median());
        write!(
            f,
            "convert: {} runs ({}), {:.1} MB written: median {:.1} ms, min {:.1} ms, max {:.1} \
             ms\nwrite-only floor: {:.1} ms for the same bytes; decode + write {:.1} ms\nratio \
             convert / decode-only (medians): {:.2}; convert / (decode + write): {:.2}",
            self.seconds.len(),
            self.runtimes,
            self.output_bytes as f64 / 1e6,
            m * 1e3,
            self.seconds[0] * 1e3,
            self.seconds[self.seconds.len() - 1] * 1e3,
            self.write_seconds * 1e3,
            (r + self.write_seconds) * 1e3,
            m / r,
            m / (r + self.write_seconds)
        )
    }
}

/// Converts `path` (mesh from its meta keys) `runs` times into a scratch directory (removed
/// afterwards), and runs `read` on the same file in the same process for the ratio.
pub fn convert(
    path: &Path,
    runs: usize,
    runtimes: &[crate::Runtime],
) -> Result<ConvertReport, crate::ConvertError> {
    let read_report = read(path, runs).map_err(|e| crate::ConvertError::Input(e.into()))?;
    let out = std::env::temp_dir().join(format!("ptexpack-bench-convert-{}", std::process::id()));
    let mut s = crate::Settings::new(None, path.to_path_buf(), out.clone());
    s.runtimes = runtimes.to_vec();
    let mut seconds = Vec::with_capacity(runs);
    let mut output_bytes = 0;
    let result = (|| -> Result<(), crate::ConvertError> {
        for _ in 0..runs.max(1) {
            let t = Instant::now();
            let rep = crate::convert(&s)?;
            seconds.push(t.elapsed().as_secs_f64());
            output_bytes = rep.files.iter().map(|f| f.file_bytes).sum();
        }
        Ok(())
    })();
    // The floor: the same number of bytes written from memory (in 8 MiB pieces).
    let floor = out.with_extension("floor");
    let write_seconds = (|| -> std::io::Result<f64> {
        use std::io::Write;
        let buf = vec![1u8; 8 << 20];
        let t = Instant::now();
        let mut f = std::fs::File::create(&floor)?;
        let mut left = output_bytes as usize;
        while left > 0 {
            let n = left.min(buf.len());
            f.write_all(&buf[..n])?;
            left -= n;
        }
        drop(f);
        Ok(t.elapsed().as_secs_f64())
    })()
    .unwrap_or(f64::NAN);
    let _ = std::fs::remove_file(&floor);
    let _ = std::fs::remove_dir_all(&out);
    result?;
    seconds.sort_by(f64::total_cmp);
    Ok(ConvertReport {
        read: read_report,
        seconds,
        output_bytes,
        runtimes: runtimes
            .iter()
            .map(|r| r.name())
            .collect::<Vec<_>>()
            .join(","),
        write_seconds,
    })
}

/// One preset's reference-render timing (`ptexpack bench reference`).
#[derive(Debug, Clone)]
pub struct ReferenceTiming {
    pub scene: String,
    pub faces: usize,
    pub triangles: usize,
    /// Seconds per render, sorted.
    pub seconds: Vec<f64>,
}

impl fmt::Display for ReferenceTiming {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.seconds.len();
        write!(
            f,
            "{:<10} {:>5} faces {:>6} triangles: median {:.1} ms (min {:.1}, max {:.1}, {n} runs)",
            self.scene,
            self.faces,
            self.triangles,
            self.seconds[n / 2] * 1e3,
            self.seconds[0] * 1e3,
            self.seconds[n - 1] * 1e3
        )
    }
}

/// Renders every procedural preset at `size`² with `spp`² jittered samples per pixel, `runs`
/// times each, with its own texture: what the verifier's ground truth costs.
pub fn reference(
    size: u32,
    spp: u32,
    runs: usize,
) -> Result<Vec<ReferenceTiming>, crate::reference::ReferenceError> {
    use crate::reference::raster::{render, RenderSettings};
    use crate::reference::scene::{Scene, PRESETS};
    let settings = RenderSettings {
        samples_per_axis: spp,
        seed: Some(1),
    };
    PRESETS
        .iter()
        .map(|name| {
            let mut scene = Scene::load(name)?;
            scene.width = size;
            scene.height = size;
            let signal = scene.texture.build();
            let mut seconds = Vec::with_capacity(runs.max(1));
            let mut triangles = 0;
            for _ in 0..runs.max(1) {
                let t = Instant::now();
                triangles = render(&scene, &*signal, &settings)?.triangles;
                seconds.push(t.elapsed().as_secs_f64());
            }
            seconds.sort_by(f64::total_cmp);
            Ok(ReferenceTiming {
                scene: name.to_string(),
                faces: scene.faces.len(),
                triangles,
                seconds,
            })
        })
        .collect()
}

/// Median of sorted `seconds` (NaN when empty).
fn median_of(seconds: &[f64]) -> f64 {
    let n = seconds.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => seconds[n / 2],
        _ => 0.5 * (seconds[n / 2 - 1] + seconds[n / 2]),
    }
}

/// One runtime's conversion times of the long-strip asset (`ptexpack bench strips`).
#[derive(Debug, Clone)]
pub struct StripTiming {
    pub runtime: String,
    /// Seconds per conversion (open, decode, encode, write, commit), sorted.
    pub seconds: Vec<f64>,
}

impl fmt::Display for StripTiming {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.seconds.len();
        write!(
            f,
            "{:<14} median {:.1} ms (min {:.1}, max {:.1}, {n} runs)",
            self.runtime,
            median_of(&self.seconds) * 1e3,
            self.seconds[0] * 1e3,
            self.seconds[n - 1] * 1e3
        )
    }
}

/// Writes the long-strip asset (2^`log2` × 1 beside 1 × 2^`log2`, [`synth::write_strip_asset`])
/// to a scratch directory and converts it `runs` times for each runtime alone: the case whose
/// boundary averages were quadratic in the strip length.
pub fn strips(
    log2: i8,
    runs: usize,
    runtimes: &[crate::Runtime],
) -> Result<Vec<StripTiming>, crate::ConvertError> {
    let dir = std::env::temp_dir().join(format!("ptexpack-bench-strips-{}", std::process::id()));
    let result = (|| {
        std::fs::create_dir_all(&dir).map_err(|source| crate::ConvertError::Io {
            path: dir.clone(),
            source,
        })?;
        let ptx = dir.join("strips.ptx");
        synth::write_strip_asset(&ptx, log2).map_err(|e| crate::ConvertError::Input(e.into()))?;
        let mut s = crate::Settings::new(None, ptx, dir.join("out"));
        s.force = true;
        runtimes
            .iter()
            .map(|&r| {
                s.runtimes = vec![r];
                let mut seconds = Vec::with_capacity(runs.max(1));
                for _ in 0..runs.max(1) {
                    let t = Instant::now();
                    crate::convert(&s)?;
                    seconds.push(t.elapsed().as_secs_f64());
                }
                seconds.sort_by(f64::total_cmp);
                Ok(StripTiming {
                    runtime: r.name().to_string(),
                    seconds,
                })
            })
            .collect()
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result
}
