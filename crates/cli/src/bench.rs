//! Benchmarks behind `ptexpack bench`: full-resolution decode throughput, the parts of a
//! conversion measured apart (each in a child process, for its own peak RSS), their scaling
//! with the face count, the long-strip case, and the generated inputs they are measured on. Timings are reported, never asserted.

use std::fmt;
use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;

use ptex::read::PtexReader;
use ptex::PtexError;
use ptexpack::input::synth;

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

/// Renders every procedural preset at `size` (width, height) with `spp`² jittered samples per
/// pixel, `runs` times each, with its own texture: what the verifier's ground truth costs.
pub fn reference(
    size: (u32, u32),
    spp: u32,
    runs: usize,
) -> Result<Vec<ReferenceTiming>, reference::ReferenceError> {
    use reference::raster::{render, RenderSettings};
    use reference::scene::{Scene, PRESETS};
    let settings = RenderSettings {
        samples_per_axis: spp,
        seed: Some(1),
    };
    PRESETS
        .iter()
        .map(|name| {
            let mut scene = Scene::load(name)?;
            (scene.width, scene.height) = size;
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
    runtimes: &[ptexpack::Runtime],
) -> Result<Vec<StripTiming>, ptexpack::ConvertError> {
    let dir = std::env::temp_dir().join(format!("ptexpack-bench-strips-{}", std::process::id()));
    let result = (|| {
        std::fs::create_dir_all(&dir).map_err(|source| ptexpack::ConvertError::Io {
            path: dir.clone(),
            source,
        })?;
        let ptx = dir.join("strips.ptx");
        synth::write_strip_asset(&ptx, log2)
            .map_err(|e| ptexpack::ConvertError::Input(e.into()))?;
        let mut s = ptexpack::Settings::new(None, ptx, dir.join("out"));
        s.force = true;
        runtimes
            .iter()
            .map(|&r| {
                s.runtimes = vec![r];
                let mut seconds = Vec::with_capacity(runs.max(1));
                for _ in 0..runs.max(1) {
                    let t = Instant::now();
                    ptexpack::convert(&s)?;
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

/// One part of a conversion, measured alone (`bench convert`, `bench scale`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Open and decode every face at full resolution ([`read`]).
    Decode,
    /// Load, plan and encode into a sink that drops the bytes: encode without the page cache.
    Discard,
    /// The whole conversion to a directory on disk.
    Disk,
    /// Write as many bytes as a disk conversion's files, file by file, in the same layout.
    Floor,
}

impl Part {
    pub const ALL: [Part; 4] = [Part::Decode, Part::Discard, Part::Disk, Part::Floor];
    pub fn name(self) -> &'static str {
        match self {
            Part::Decode => "decode",
            Part::Discard => "discard-sink",
            Part::Disk => "disk",
            Part::Floor => "write-floor",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// The discarding sink: every level put is dropped (kept observable so it is not optimised
/// away).
struct Discard;

impl ptexpack::encode::LevelSink for Discard {
    fn open(
        &mut self,
        _: &[ptexpack::encode::TextureArray],
    ) -> Result<(), ptexpack::output::OutputError> {
        Ok(())
    }
    fn put(
        &self,
        _: usize,
        _: usize,
        _: u64,
        bytes: &[u8],
    ) -> Result<(), ptexpack::output::OutputError> {
        std::hint::black_box(bytes);
        Ok(())
    }
}

/// CPU seconds this process has used, user and system (getrusage): what a part costs
/// whatever else the machine runs (on a shared 2-core VM the wall-clock times of one binary
/// spread by a third from run to run).
pub fn cpu_seconds() -> Option<f64> {
    let mut u = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage fills the rusage it is given; RUSAGE_SELF is always valid.
    let r = unsafe { libc::getrusage(libc::RUSAGE_SELF, u.as_mut_ptr()) };
    if r != 0 {
        return None;
    }
    // SAFETY: initialised by the successful call (and zeroed before it).
    let u = unsafe { u.assume_init() };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    Some(t(u.ru_utime) + t(u.ru_stime))
}

/// Peak resident set of this process in bytes (`VmHWM` of /proc/self/status; Linux).
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ptexpack::ConvertError + '_ {
    move |source| ptexpack::ConvertError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Runs `part` once in this process on `file`: seconds taken. `out` is where [`Part::Disk`]
/// writes (replaced) and what [`Part::Floor`] copies the layout of (into `out` + ".floor",
/// removed afterwards).
pub fn run_part(
    part: Part,
    file: &Path,
    runtimes: &[ptexpack::Runtime],
    out: &Path,
) -> Result<f64, ptexpack::ConvertError> {
    let mut s = ptexpack::Settings::new(None, file.to_path_buf(), out.to_path_buf());
    s.runtimes = runtimes.to_vec();
    s.force = true;
    let t = Instant::now();
    match part {
        Part::Decode => {
            let r = PtexReader::open(file).map_err(|e| ptexpack::ConvertError::Input(e.into()))?;
            (0..r.info().nfaces)
                .into_par_iter()
                .map(|f| r.face_data(f).map(|d| d.len() as u64))
                .try_reduce(|| 0, |a, b| Ok(a + b))
                .map_err(|e| ptexpack::ConvertError::Input(e.into()))?;
        }
        Part::Discard => {
            let set = ptexpack::input::faceset::FaceSet::load_for(&s)?;
            let plan = ptexpack::plan::Plan::new(&set, &s, None)?;
            let e = ptexpack::encode::encode_streamed(&set, &plan, &s, &|| {}, &mut Discard)?;
            std::hint::black_box(&e);
            // Over the budget: how often a face left in the file was decoded (1.0: once each).
            if let Some((peak, reads)) = set.cache_stats() {
                eprintln!(
                    "  faces decoded while encoding: {reads} of {} ({:.2} each), cache peak {:.1} MB",
                    set.faces.len(),
                    reads as f64 / set.faces.len().max(1) as f64,
                    peak as f64 / 1e6
                );
            }
        }
        Part::Disk => {
            ptexpack::convert(&s)?;
        }
        Part::Floor => {
            use std::io::Write;
            let floor = out.with_extension("floor");
            let _ = std::fs::remove_dir_all(&floor);
            let buf = vec![1u8; 8 << 20];
            let t = Instant::now();
            std::fs::create_dir_all(&floor).map_err(io_err(&floor))?;
            let mut entries: Vec<_> = std::fs::read_dir(out)
                .map_err(io_err(out))?
                .filter_map(|e| e.ok())
                .collect();
            entries.sort_by_key(|e| e.file_name());
            for e in entries {
                let len = e.metadata().map_err(io_err(&e.path()))?.len() as usize;
                let p = floor.join(e.file_name());
                let mut f = std::fs::File::create(&p).map_err(io_err(&p))?;
                let mut left = len;
                while left > 0 {
                    let n = left.min(buf.len());
                    f.write_all(&buf[..n]).map_err(io_err(&p))?;
                    left -= n;
                }
            }
            let secs = t.elapsed().as_secs_f64();
            let _ = std::fs::remove_dir_all(&floor);
            return Ok(secs);
        }
    }
    Ok(t.elapsed().as_secs_f64())
}

fn median_unsorted(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    median_of(&v)
}

/// One part's runs, each in its own child process: seconds, peak RSS (bytes) and the
/// process's CPU seconds (user + system) per run.
#[derive(Debug, Clone)]
pub struct PartRuns {
    pub part: Part,
    pub seconds: Vec<f64>,
    pub peak_rss: Vec<u64>,
    pub cpu: Vec<f64>,
}

impl PartRuns {
    pub fn median(&self) -> f64 {
        median_unsorted(&self.seconds)
    }
    pub fn cpu_median(&self) -> f64 {
        median_unsorted(&self.cpu)
    }
    pub fn max_rss(&self) -> u64 {
        self.peak_rss.iter().copied().max().unwrap_or(0)
    }
}

/// Every [`Part`] of converting `file`, `runs` times each, each run in a child process of
/// `exe` (`exe bench part PART FILE --runtime LIST --out DIR`, which prints its seconds and
/// peak RSS), so that each peak RSS is that part's alone. The disk output stays for the floor
/// and is removed at the end.
pub fn parts(
    exe: &Path,
    file: &Path,
    runs: usize,
    runtimes: &[ptexpack::Runtime],
) -> Result<Vec<PartRuns>, ptexpack::ConvertError> {
    let out = std::env::temp_dir().join(format!("ptexpack-bench-parts-{}", std::process::id()));
    let list = runtimes
        .iter()
        .map(|r| r.name())
        .collect::<Vec<_>>()
        .join(",");
    let result = Part::ALL
        .iter()
        .map(|&part| {
            let mut r = PartRuns {
                part,
                seconds: Vec::new(),
                peak_rss: Vec::new(),
                cpu: Vec::new(),
            };
            for _ in 0..runs.max(1) {
                let o = std::process::Command::new(exe)
                    .args(["bench", "part", part.name()])
                    .arg(file)
                    .args(["--runtime", &list, "--out"])
                    .arg(&out)
                    .stderr(std::process::Stdio::inherit())
                    .output()
                    .map_err(io_err(exe))?;
                let text = String::from_utf8_lossy(&o.stdout);
                let mut w = text.split_whitespace();
                match (
                    o.status.success(),
                    w.next().and_then(|x| x.parse().ok()),
                    w.next().and_then(|x| x.parse().ok()),
                    w.next().and_then(|x| x.parse().ok()),
                ) {
                    (true, Some(s), Some(rss), Some(cpu)) => {
                        r.seconds.push(s);
                        r.peak_rss.push(rss);
                        r.cpu.push(cpu);
                    }
                    _ => {
                        return Err(io_err(exe)(std::io::Error::other(format!(
                            "`bench part {}` failed ({}): {}",
                            part.name(),
                            o.status,
                            text.trim()
                        ))))
                    }
                }
            }
            Ok(r)
        })
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    result
}

/// The parts side by side: median seconds, max peak RSS, and the two ratios.
pub fn format_parts(label: &str, p: &[PartRuns]) -> String {
    let mut s = String::new();
    let of = |k: Part, m: fn(&PartRuns) -> f64| p.iter().find(|r| r.part == k).map_or(f64::NAN, m);
    let med = |k: Part| of(k, PartRuns::median);
    let cpu = |k: Part| of(k, PartRuns::cpu_median);
    for r in p {
        s.push_str(&format!(
            "{label}{:<13} median {:>9.1} ms  cpu {:>8.1} ms  peak RSS {:>7.1} MB  ({} runs: {})\n",
            r.part.name(),
            r.median() * 1e3,
            r.cpu_median() * 1e3,
            r.max_rss() as f64 / 1e6,
            r.seconds.len(),
            r.seconds
                .iter()
                .map(|x| format!("{:.0}", x * 1e3))
                .collect::<Vec<_>>()
                .join(" ")
        ));
    }
    s.push_str(&format!(
        "{label}discard-sink / decode {:.2} (cpu {:.2}); disk / (decode + write-floor) {:.2}\n",
        med(Part::Discard) / med(Part::Decode),
        cpu(Part::Discard) / cpu(Part::Decode),
        med(Part::Disk) / (med(Part::Decode) + med(Part::Floor))
    ));
    s
}

/// What `bench scale` generates at each size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// [`make_input`]'s grid of RGB8 faces of this resolution.
    Grid(usize),
    /// [`synth::write_mixed_asset`]'s mixed RGBA8 asset.
    Mixed,
}

impl Input {
    pub fn describe(self) -> String {
        match self {
            Input::Grid(r) => format!("{r}x{r} RGB8"),
            Input::Mixed => "mixed 16x16 to 256x256 RGBA8".into(),
        }
    }
    fn write(self, path: &Path, faces: usize) -> Result<u64, PtexError> {
        match self {
            Input::Grid(r) => make_input(path, faces, r),
            Input::Mixed => synth::write_mixed_asset(path, faces),
        }
    }
}

/// One size of `bench scale`.
#[derive(Debug, Clone)]
pub struct ScaleRuns {
    pub faces: usize,
    /// Texels at full resolution, every face.
    pub texels: u64,
    pub parts: Vec<PartRuns>,
}

/// The median CPU seconds of `part` among `parts` (NaN where it was not run).
pub fn cpu_median_of(parts: &[PartRuns], part: Part) -> f64 {
    parts
        .iter()
        .find(|r| r.part == part)
        .map_or(f64::NAN, PartRuns::cpu_median)
}

/// `bench scale`: for each face count, writes `input` with that many faces to a scratch file,
/// measures its [`parts`], and removes it.
pub fn scale(
    exe: &Path,
    sizes: &[usize],
    input: Input,
    runs: usize,
    runtimes: &[ptexpack::Runtime],
) -> Result<Vec<ScaleRuns>, ptexpack::ConvertError> {
    sizes
        .iter()
        .map(|&n| {
            let ptx = std::env::temp_dir().join(format!(
                "ptexpack-bench-scale-{}-{n}.ptx",
                std::process::id()
            ));
            let input_err = |e: PtexError| ptexpack::ConvertError::Input(e.into());
            let r = input
                .write(&ptx, n)
                .map_err(input_err)
                .and_then(|_| {
                    let r = PtexReader::open(&ptx).map_err(input_err)?;
                    Ok(r.face_infos().iter().map(|f| f.res.size() as u64).sum())
                })
                .and_then(|texels| {
                    Ok(ScaleRuns {
                        faces: n,
                        texels,
                        parts: parts(exe, &ptx, runs, runtimes)?,
                    })
                });
            let _ = std::fs::remove_file(&ptx);
            r
        })
        .collect()
}

/// `bench bc`: block-encoder throughput on FILE's discard (corner-sampled) arrays, each
/// format and effort on one thread (MB/s of RGBA8 texels in, padded level 0 of every layer;
/// BC6H of the same texels as RGBA16F),
/// and the whole `--compress` step (every array and level, the agreement passes) on all
/// threads. Timings only.
pub fn bc(path: &Path, runs: usize) -> Result<Vec<String>, ptexpack::ConvertError> {
    use format::TexelFormat;
    use ptexpack::encode::bc as bcm;
    use ptexpack::settings::{BcQuality, Compression, Runtime, Settings};
    let mut s = Settings::new(
        None,
        path.to_path_buf(),
        std::env::temp_dir().join("unused"),
    );
    s.runtimes = vec![Runtime::Discard];
    let c = ptexpack::convert::prepare(&s)?;
    // Level 0 of every corner array's layers, padded to whole blocks, RGBA8.
    let images: Vec<(Vec<u8>, usize, usize)> = c
        .encoded
        .arrays
        .iter()
        .filter(|a| a.kind == ptexpack::encode::ArrayKind::Corner && a.format.bytes() == 4)
        .flat_map(|a| {
            let (w, h) = (a.width as usize, a.height as usize);
            let (pw, ph) = (w.next_multiple_of(4), h.next_multiple_of(4));
            (0..a.layers as usize).map(move |l| {
                let src = &a.levels[0][l * w * h * 4..(l + 1) * w * h * 4];
                let mut img = vec![0u8; pw * ph * 4];
                for y in 0..ph {
                    for x in 0..pw {
                        let o = (y.min(h - 1) * w + x.min(w - 1)) * 4;
                        img[(y * pw + x) * 4..(y * pw + x) * 4 + 4].copy_from_slice(&src[o..o + 4]);
                    }
                }
                (img, pw, ph)
            })
        })
        .collect();
    let bytes: usize = images.iter().map(|i| i.0.len()).sum();
    let mut out = vec![format!(
        "{}: {} faces, {:.1} MB of RGBA8 (padded corner-sampled level 0)",
        path.display(),
        c.set.faces.len(),
        bytes as f64 / 1e6
    )];
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut cases: Vec<(TexelFormat, BcQuality)> = BcQuality::ALL
        .iter()
        .map(|&q| (TexelFormat::Bc7Unorm, q))
        .collect();
    cases.push((TexelFormat::Bc1Unorm, BcQuality::Fast));
    for (f, q) in cases {
        let t = median(
            (0..runs.max(1))
                .map(|_| {
                    let t0 = Instant::now();
                    for (img, w, h) in &images {
                        std::hint::black_box(bcm::encode_image(f, q, false, img, *w, *h));
                    }
                    t0.elapsed().as_secs_f64()
                })
                .collect(),
        );
        let name = if f == TexelFormat::Bc1Unorm {
            "bc1"
        } else {
            q.name()
        };
        out.push(format!(
            "  {:<12} 1 thread: {:7.1} MB/s ({:.0} ms)",
            if f == TexelFormat::Bc1Unorm {
                name.to_string()
            } else {
                format!("bc7 {name}")
            },
            bytes as f64 / 1e6 / t,
            t * 1e3
        ));
    }
    // BC6H on the same texels as RGBA half floats (what an HDR source's arrays hold): MB/s of
    // that input, twice the RGBA8 bytes.
    let halves: Vec<(Vec<u8>, usize, usize)> = images
        .iter()
        .map(|(img, w, h)| {
            let f16: Vec<u8> = img
                .iter()
                .flat_map(|&b| ptex::utils::f32_to_half(b as f32 / 255.0).to_le_bytes())
                .collect();
            (f16, *w, *h)
        })
        .collect();
    for q in [BcQuality::VeryFast, BcQuality::Fast, BcQuality::Basic] {
        let t = median(
            (0..runs.max(1))
                .map(|_| {
                    let t0 = Instant::now();
                    for (img, w, h) in &halves {
                        std::hint::black_box(bcm::encode_bc6h(q, img, *w, *h));
                    }
                    t0.elapsed().as_secs_f64()
                })
                .collect(),
        );
        out.push(format!(
            "  {:<12} 1 thread: {:7.1} MB/s of RGBA16F ({:.0} ms)",
            format!("bc6h {}", q.name()),
            2.0 * bytes as f64 / 1e6 / t,
            t * 1e3
        ));
    }
    for passes in [0, ptexpack::settings::DEFAULT_BC_AGREE_PASSES] {
        let mut s2 = s.clone();
        s2.compress = Compression::Bc7;
        s2.bc_agree_passes = passes;
        let mut agreement = None;
        let t = median(
            (0..runs.max(1))
                .map(|_| {
                    let t0 = Instant::now();
                    let o = bcm::compress(&c.encoded, &c.set, &c.plan, &s2);
                    let t = t0.elapsed().as_secs_f64();
                    agreement = o.agreement;
                    t
                })
                .collect(),
        );
        // The residuals the manifest would report (mean and max, storage steps).
        let resid = agreement.map_or(String::new(), |a| {
            format!(
                "; edges {:.4} (max {}), vertices {:.4} (max {})",
                a.edges.mean, a.edges.max, a.vertices.mean, a.vertices.max
            )
        });
        out.push(format!(
            "  --compress bc7 --bc-quality {} --bc-agree-passes {passes}, every level, {} threads: {:.0} ms{resid}",
            s2.bc_quality.name(),
            rayon::current_num_threads(),
            t * 1e3
        ));
    }
    Ok(out)
}
