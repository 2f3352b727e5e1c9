//! One file per subcommand (KTX-Software's `ktx` shape): each declares its flags (`Args`, with
//! their help as doc comments) and a `run` that checks what only the flags decide, calls the
//! crate that does the work and prints. What the commands share is here: the exit code a
//! failure earns, the checks of the paths a user names, stdout.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use anyhow::{anyhow, Context};

pub mod bake;
pub mod batch;
pub mod bench;
pub mod check;
pub mod compare;
pub mod convert;
pub mod export;
pub mod filter;
pub mod info;
pub mod pack;
pub mod reference;
#[cfg(feature = "verify")]
pub mod verify;

/// A failure and the exit code it earns: 2 for usage (bad flags, a missing file, a directory
/// where a file is expected, an output that cannot be written), 1 for bad input (a file that
/// is not what it claims, a mesh and texture that disagree).
pub enum Failure {
    Usage(anyhow::Error),
    Input(anyhow::Error),
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Input(e.into())
    }
}

impl Failure {
    /// A usage error with this message.
    pub fn usage(message: impl Into<String>) -> Self {
        Failure::Usage(anyhow!(message.into()))
    }
}

pub type Outcome = Result<ExitCode, Failure>;

/// The error types of the crates below that know whether the request is to blame (usage,
/// exit 2) or an input (exit 1): the one classifier, [`classified`], asks them.
pub trait Blame: Into<anyhow::Error> {
    fn is_usage(&self) -> bool;
}

macro_rules! blame {
    ($($t:ty),+) => {
        $(impl Blame for $t {
            fn is_usage(&self) -> bool {
                <$t>::is_usage(self)
            }
        })+
    };
}

blame!(
    ptexpack::ConvertError,
    ptexpack::batch::BatchError,
    ptexpack::input::faces_export::ExportError,
    ::reference::ReferenceError
);
#[cfg(feature = "verify")]
blame!(ptexpack_cli::suite::SuiteError);

/// `e` with the exit code its type gives it.
pub fn classified<E: Blame>(e: E) -> Failure {
    if e.is_usage() {
        Failure::Usage(e.into())
    } else {
        Failure::Input(e.into())
    }
}

/// A path the user named must be an existing file; anything else is a usage error.
pub fn input_file(p: &Path) -> Result<(), Failure> {
    match std::fs::metadata(p) {
        Ok(m) if m.is_dir() => Err(Failure::usage(format!("{}: is a directory", p.display()))),
        Ok(_) => Ok(()),
        Err(e) => Err(Failure::usage(format!("{}: {e}", p.display()))),
    }
}

/// A directory the user named must exist; anything else is a usage error.
pub fn input_dir(p: &Path) -> Result<(), Failure> {
    match std::fs::metadata(p) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(Failure::usage(format!(
            "{}: is not a directory",
            p.display()
        ))),
        Err(e) => Err(Failure::usage(format!("{}: {e}", p.display()))),
    }
}

/// The directory a file `p` goes into ("." for a bare name).
fn parent_dir(p: &Path) -> &Path {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// A file the command is to write: its directory must exist and take a new file, the path
/// must not be a directory, and its extension must be `ext` (when given). Checked before any
/// work, so a usage error costs nothing and leaves nothing behind.
pub fn output_file(p: &Path, flag: &str, ext: Option<&str>) -> Result<(), Failure> {
    let usage = |m: String| Err(Failure::usage(format!("{}: {m}", p.display())));
    if let Some(ext) = ext {
        let has = p
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if has.as_deref() != Some(ext) {
            return usage(format!(
                "{flag} writes .{ext}; give a file name ending in .{ext}"
            ));
        }
    }
    if p.is_dir() {
        return usage(format!("{flag}: is a directory"));
    }
    let dir = parent_dir(p);
    if !dir.is_dir() {
        return usage(format!(
            "{flag}: the directory {} does not exist",
            dir.display()
        ));
    }
    // Outputs are written to a temporary file beside the target and renamed: the directory
    // must take a new file.
    let probe = dir.join(format!(".ptexpack-probe.{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => usage(format!("{flag}: cannot write in {}: {e}", dir.display())),
    }
}

/// An output file's directory must exist, checked before any work (a usage error).
pub fn writable_dir_of(p: &Path, what: &str) -> Result<(), Failure> {
    if parent_dir(p).is_dir() {
        Ok(())
    } else {
        Err(Failure::usage(format!(
            "{}: the {what}'s directory does not exist",
            p.display()
        )))
    }
}

/// Writes `s` to stdout; a closed pipe (`| head`) is not an error worth a message.
pub fn print(s: &str) -> Outcome {
    let mut out = std::io::stdout().lock();
    match out.write_all(s.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        r => r.context("writing to stdout")?,
    }
    Ok(ExitCode::SUCCESS)
}

/// `WIDTHxHEIGHT`, both at least 1.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or("expected WIDTHxHEIGHT, e.g. 256x256")?;
    let p = |t: &str| {
        t.parse::<u32>()
            .ok()
            .filter(|&v| v > 0)
            .ok_or(format!("bad size {s:?}"))
    };
    Ok((p(w)?, p(h)?))
}

/// A face resolution limit: a power of two, never rounded silently.
pub fn parse_power_of_two(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number (a power of two, e.g. 512)"))?;
    if n.is_power_of_two() {
        return Ok(n);
    }
    if n == 0 {
        return Err("0 is not a power of two (the smallest is 1)".into());
    }
    let below = 1u32 << (31 - n.leading_zeros());
    match below.checked_mul(2) {
        Some(above) => Err(format!(
            "{n} is not a power of two (the nearest are {below} and {above})"
        )),
        None => Err(format!(
            "{n} is not a power of two (the nearest is {below})"
        )),
    }
}
