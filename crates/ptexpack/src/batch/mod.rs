//! The `batch` verb: many assets through [`convert`](crate::convert()) with one [`Settings`]
//! template. This stage owns finding the assets (.ptx files, directories, `@list` files),
//! pairing each .ptx with its mesh, placing each output under one root, running the
//! conversions (one after another, or a few at once) so that one bad asset fails alone
//! (DESIGN §9), and the batch's summary and JSON report.
//!
//! Choices, each made so that a batch is predictable before it runs:
//! - **Mesh**: a sibling `STEM.obj`, `STEM.gltf` or `STEM.glb` (first found, in that order)
//!   wins over the .ptx's mesh meta keys. It is the authored file, the pair converts exactly as
//!   `convert STEM.obj --ptex STEM.ptx` would, and the .ptx's adjacency is checked against it,
//!   so a stale sibling fails loudly instead of being silently ignored.
//! - **Output**: each asset goes to `OUTROOT/<stem>/`. Two assets with the same stem (compared
//!   case-insensitively, as some file systems do) are a usage error before anything runs:
//!   output paths stay what a build rule can name.
//! - **Lists**: `@FILE` holds one asset per line, `PTEX` or `MESH PTEX`, paths relative to the
//!   list's directory; blank lines and `#` comments are skipped. A missing file on a line is
//!   that asset's failure; a missing list, input or directory is a usage error.
//! - **Order**: inputs in the order given, a directory's .ptx files (recursively; symlinked
//!   directories are not followed) sorted by path. Results and the report keep that order at
//!   any `jobs`; each output is byte-identical at any `jobs`.

use std::collections::HashMap;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde_json::{json, Value};

use crate::convert::{ConvertError, Report};
use crate::settings::Settings;

pub mod progress;

/// Mesh extensions looked for beside a .ptx, in order of preference.
pub const SIBLING_MESHES: [&str; 3] = ["obj", "gltf", "glb"];

/// A batch that cannot start (every variant but [`Report`](BatchError::Report) is found before
/// any asset runs).
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error("no inputs (name .ptx files, directories holding them, or @LIST files)")]
    NoInputs,
    #[error("--jobs must be at least 1")]
    Jobs,
    #[error("{}: {source}", path.display())]
    Input {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    #[error("{}:{line}: {what}", list.display())]
    List {
        list: PathBuf,
        line: usize,
        what: String,
    },
    #[error("{} and {} would both be written to {}", first.display(), second.display(), out_dir.display())]
    Clash {
        first: PathBuf,
        second: PathBuf,
        out_dir: PathBuf,
    },
    #[error("{}: {what}", path.display())]
    OutRoot {
        path: PathBuf,
        what: String,
        #[source]
        source: io::Error,
    },
    /// A file named as an asset that is not a .ptx (a mesh given where its .ptx goes).
    #[error("{}: not a .ptx file: batch takes .ptx files (a sibling STEM.obj/.gltf/.glb is found \
             beside each), directories holding them, or @LIST files", path.display())]
    NotPtex { path: PathBuf },
    /// An output that is, or is inside, an input or another output ([`check_paths`]).
    #[error(transparent)]
    Paths(#[from] mesh::paths::PathClash),
    #[error("{}: cannot write the batch report", path.display())]
    Report {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
}

impl BatchError {
    /// Bad flags or inputs that stop the batch before it runs (exit code 2).
    pub fn is_usage(&self) -> bool {
        !matches!(self, BatchError::Report { .. })
    }
}

/// One conversion of the batch.
#[derive(Debug, Clone, PartialEq)]
pub struct Asset {
    /// `None`: the mesh comes from the .ptx's meta keys.
    pub mesh: Option<PathBuf>,
    pub ptex: PathBuf,
    pub out_dir: PathBuf,
}

/// `--shard I/N`: this run's share of the assets, one of N disjoint shares that together
/// cover them all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("{s:?} is not I/N (shard I of N, 0 <= I < N)");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u64 = i.trim().parse().map_err(|_| bad())?;
        let count: u64 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 {
            return Err(format!("{s:?}: the shard count N must be at least 1"));
        }
        if index >= count {
            return Err(format!(
                "{s:?}: the shard index must be below {count} (shards are 0 to {})",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Whether `asset` belongs to this shard: FNV-1a (64-bit) of its output directory's name
    /// (the `<stem>` of OUTROOT/<stem>, unique within a batch), modulo N. A hash of the name
    /// rather than a position in the list, so an asset keeps its shard when the library grows
    /// or shrinks (a machine's own OUTROOT stays up to date) and whatever directory the
    /// library is mounted at on each machine; FNV rather than std's hasher, whose algorithm
    /// may change between Rust releases and so between machines.
    pub fn holds(&self, asset: &Asset) -> bool {
        let name = asset
            .out_dir
            .file_name()
            .unwrap_or(asset.out_dir.as_os_str());
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in name.as_encoded_bytes() {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h % self.count == self.index
    }
}

/// The sibling mesh of a .ptx, if any ([`SIBLING_MESHES`] order).
pub fn sibling_mesh(ptex: &Path) -> Option<PathBuf> {
    SIBLING_MESHES
        .iter()
        .map(|ext| ptex.with_extension(ext))
        .find(|p| p.is_file())
}

fn is_ptx(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ptx"))
}

/// Every .ptx under `dir`, sorted.
fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), BatchError> {
    let err = |source| BatchError::Input {
        path: dir.to_path_buf(),
        source,
    };
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let rd = fs::read_dir(&d).map_err(|source| BatchError::Input {
            path: d.clone(),
            source,
        })?;
        for e in rd {
            let e = e.map_err(err)?;
            let p = e.path();
            let t = e.file_type().map_err(err)?;
            if t.is_dir() {
                stack.push(p);
            } else if is_ptx(&p) && p.is_file() {
                found.push(p);
            }
        }
    }
    found.sort();
    out.extend(found);
    Ok(())
}

/// (mesh, ptex) pairs of a list file.
fn read_list(list: &Path) -> Result<Vec<(Option<PathBuf>, PathBuf)>, BatchError> {
    let text = fs::read_to_string(list).map_err(|source| BatchError::Input {
        path: list.to_path_buf(),
        source,
    })?;
    let base = list.parent().unwrap_or(Path::new(""));
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        match words[..] {
            [ptex] => {
                let ptex = base.join(ptex);
                out.push((sibling_mesh(&ptex), ptex));
            }
            [mesh, ptex] => out.push((Some(base.join(mesh)), base.join(ptex))),
            _ => {
                return Err(BatchError::List {
                    list: list.to_path_buf(),
                    line: i + 1,
                    what: format!(
                        "expected `PTEX` or `MESH PTEX`, found {} words",
                        words.len()
                    ),
                })
            }
        }
    }
    Ok(out)
}

/// The assets named by `inputs` (a .ptx, a directory, or `@LIST`), each with its output
/// directory under `out_root`. Fails before anything runs on a missing input, a bad list line,
/// no assets at all, or two assets bound for the same directory.
pub fn collect(inputs: &[PathBuf], out_root: &Path) -> Result<Vec<Asset>, BatchError> {
    let mut pairs: Vec<(Option<PathBuf>, PathBuf)> = Vec::new();
    for input in inputs {
        if let Some(list) = input.to_str().and_then(|s| s.strip_prefix('@')) {
            pairs.extend(read_list(Path::new(list))?);
            continue;
        }
        let m = fs::metadata(input).map_err(|source| BatchError::Input {
            path: input.clone(),
            source,
        })?;
        if m.is_dir() {
            let mut found = Vec::new();
            walk(input, &mut found)?;
            pairs.extend(found.into_iter().map(|p| (sibling_mesh(&p), p)));
        } else if is_ptx(input) || mesh::is_ptex_file(input) {
            pairs.push((sibling_mesh(input), input.clone()));
        } else {
            return Err(BatchError::NotPtex {
                path: input.clone(),
            });
        }
    }
    if pairs.is_empty() {
        return Err(BatchError::NoInputs);
    }
    let mut seen: HashMap<String, PathBuf> = HashMap::new();
    let mut assets = Vec::with_capacity(pairs.len());
    for (mesh, ptex) in pairs {
        let stem = ptex.file_stem().unwrap_or(ptex.as_os_str());
        let out_dir = out_root.join(stem);
        let key = stem.to_string_lossy().to_lowercase();
        if let Some(first) = seen.get(&key) {
            return Err(BatchError::Clash {
                first: first.clone(),
                second: ptex,
                out_dir,
            });
        }
        seen.insert(key, ptex.clone());
        assets.push(Asset {
            mesh,
            ptex,
            out_dir,
        });
    }
    Ok(assets)
}

/// The output-path rule ([`mesh::paths`]) for a batch, before any work: each asset's output
/// directory (replaced whole) may hold no input, and the report and the ninja file may be no
/// input nor inside an asset's output directory (OUTROOT itself may hold them).
pub fn check_paths(
    assets: &[Asset],
    report: Option<&Path>,
    ninja: Option<&Path>,
) -> Result<(), BatchError> {
    use crate::settings::{OUTDIR_EXTENSIONS, OUTDIR_FILES};
    let mut p = mesh::paths::Paths::new();
    for a in assets {
        p.input("an asset's .ptx", &a.ptex);
        if let Some(m) = &a.mesh {
            p.input("an asset's mesh", m);
        }
    }
    if let Ok(cwd) = std::env::current_dir() {
        p.kept("the current directory", &cwd);
    }
    for a in assets {
        p.replaced_dir(
            "an asset's output",
            &a.out_dir,
            OUTDIR_FILES,
            OUTDIR_EXTENSIONS,
        );
    }
    if let Some(r) = report {
        p.output("--report", r);
    }
    if let Some(n) = ninja {
        p.output("--emit-ninja", n);
    }
    Ok(p.check()?)
}

/// Creates `out_root` (and parents) and checks that files can be made in it. Returns whether
/// it was created here (so an empty root can be removed at the end).
pub fn prepare_out_root(out_root: &Path) -> Result<bool, BatchError> {
    let fail = |what: &str, source| BatchError::OutRoot {
        path: out_root.to_path_buf(),
        what: what.to_string(),
        source,
    };
    let existed = match fs::metadata(out_root) {
        Ok(m) if m.is_dir() => true,
        Ok(_) => {
            return Err(fail(
                "exists and is not a directory",
                io::ErrorKind::AlreadyExists.into(),
            ))
        }
        Err(_) => false,
    };
    if !existed {
        fs::create_dir_all(out_root).map_err(|e| fail("cannot create the output directory", e))?;
    }
    let probe = out_root.join(format!(".ptexpack-batch-probe.{}", std::process::id()));
    match fs::File::options()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = fs::remove_file(&probe);
            Ok(!existed)
        }
        Err(e) => {
            if !existed {
                let _ = fs::remove_dir(out_root);
            }
            Err(fail("cannot write in the output directory", e))
        }
    }
}

/// An error and its causes as one line, a cause its wrapper already shows not repeated.
pub fn error_line(e: &dyn std::error::Error) -> String {
    let mut msg = String::new();
    let mut cur: Option<&dyn std::error::Error> = Some(e);
    while let Some(c) = cur {
        let t = c.to_string();
        if !msg.contains(&t) {
            if !msg.is_empty() {
                msg.push_str(": ");
            }
            msg.push_str(&t);
        }
        cur = c.source();
    }
    msg.replace('\n', " ")
}

/// What became of one asset.
#[derive(Debug)]
pub struct Outcome {
    pub asset: Asset,
    pub result: Result<Report, ConvertError>,
    pub seconds: f64,
}

impl Outcome {
    /// Bytes written (0 on failure: nothing is left behind).
    pub fn bytes(&self) -> u64 {
        match &self.result {
            Ok(r) => r.files.iter().map(|f| f.file_bytes).sum(),
            Err(_) => 0,
        }
    }

    /// Skipped: the asset's OUTDIR already held this output.
    pub fn up_to_date(&self) -> bool {
        self.result.as_ref().is_ok_and(|r| r.up_to_date)
    }

    /// The failure as one line that names the input.
    pub fn error_line(&self) -> Option<String> {
        let e = self.result.as_ref().err()?;
        let msg = error_line(e);
        let ptex = self.asset.ptex.display().to_string();
        Some(if msg.contains(&ptex) {
            msg
        } else {
            format!("{ptex}: {msg}")
        })
    }
}

/// The whole batch, in input order.
#[derive(Debug)]
pub struct Summary {
    pub outcomes: Vec<Outcome>,
    pub seconds: f64,
}

impl Summary {
    pub fn converted(&self) -> usize {
        self.outcomes
            .iter()
            .filter(|o| o.result.is_ok() && !o.up_to_date())
            .count()
    }
    /// Assets skipped because their OUTDIR already held this output.
    pub fn up_to_date(&self) -> usize {
        self.outcomes.iter().filter(|o| o.up_to_date()).count()
    }
    pub fn failed(&self) -> usize {
        self.outcomes.len() - self.converted() - self.up_to_date()
    }
    pub fn bytes(&self) -> u64 {
        self.outcomes.iter().map(Outcome::bytes).sum()
    }

    /// The JSON report: totals, then per asset its input, output directory, result, files,
    /// bytes and seconds.
    pub fn to_json(&self) -> Value {
        let assets: Vec<Value> = self
            .outcomes
            .iter()
            .map(|o| {
                let files: Vec<&str> = match &o.result {
                    Ok(r) => r.files.iter().map(|f| f.file.as_str()).collect(),
                    Err(_) => Vec::new(),
                };
                json!({
                    "input": o.asset.ptex.display().to_string(),
                    "mesh": o.asset.mesh.as_ref().map(|m| m.display().to_string()),
                    "out_dir": o.asset.out_dir.display().to_string(),
                    "ok": o.result.is_ok(),
                    "up_to_date": o.up_to_date(),
                    "error": o.error_line(),
                    "files": files,
                    "bytes": o.bytes(),
                    "seconds": o.seconds,
                })
            })
            .collect();
        json!({
            "converted": self.converted(),
            "up_to_date": self.up_to_date(),
            "failed": self.failed(),
            "bytes": self.bytes(),
            "seconds": self.seconds,
            "assets": assets,
        })
    }

    /// Writes [`to_json`](Self::to_json) to `path` atomically.
    pub fn write_report(&self, path: &Path) -> Result<(), BatchError> {
        let mut s = serde_json::to_string_pretty(&self.to_json()).unwrap_or_default();
        s.push('\n');
        ptex::write_atomic(path, s.as_bytes(), false).map_err(|source| BatchError::Report {
            path: path.to_path_buf(),
            source,
        })
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "batch: converted {}, failed {}, up to date {}, {} bytes ({:.2} MB), {:.2} s",
            self.converted(),
            self.failed(),
            self.up_to_date(),
            self.bytes(),
            self.bytes() as f64 / 1e6,
            self.seconds
        )
    }
}

/// Converts every asset with `template`'s options (its paths and report replaced per asset),
/// `jobs` at a time; `on_done` sees each outcome as it finishes. A failed asset fails alone.
/// With `template.progress`, a terminal on stderr shows the batch's progress
/// ([`progress::BatchProgress`]; each conversion's own face bar is off then), and what
/// `on_done` prints goes out with that display taken down.
pub fn run(
    template: &Settings,
    assets: &[Asset],
    jobs: usize,
    on_done: &(dyn Fn(&Outcome) + Sync),
) -> Result<Summary, BatchError> {
    if jobs == 0 {
        return Err(BatchError::Jobs);
    }
    let start = Instant::now();
    let display = progress::BatchProgress::new(assets, template.progress);
    let one = |a: &Asset| {
        let mut s = template.clone();
        s.mesh = a.mesh.clone();
        s.ptex = a.ptex.clone();
        s.out_dir = a.out_dir.clone();
        s.report = None;
        // One display on the terminal: the batch's.
        s.progress = false;
        let spinner = display.start(a);
        let t = Instant::now();
        let result = crate::convert(&s);
        let o = Outcome {
            asset: a.clone(),
            result,
            seconds: t.elapsed().as_secs_f64(),
        };
        display.finish(a, spinner);
        display.suspend(|| on_done(&o));
        o
    };
    let outcomes: Vec<Outcome> = if jobs == 1 {
        assets.iter().map(one).collect()
    } else {
        let next = AtomicUsize::new(0);
        let slots: Mutex<Vec<Option<Outcome>>> =
            Mutex::new(std::iter::repeat_with(|| None).take(assets.len()).collect());
        std::thread::scope(|scope| {
            for _ in 0..jobs.min(assets.len()) {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(a) = assets.get(i) else { break };
                    let o = one(a);
                    if let Ok(mut v) = slots.lock() {
                        v[i] = Some(o);
                    }
                });
            }
        });
        slots
            .into_inner()
            .unwrap_or_else(|e| e.into_inner())
            .into_iter()
            .flatten()
            .collect()
    };
    display.clear();
    Ok(Summary {
        outcomes,
        seconds: start.elapsed().as_secs_f64(),
    })
}
