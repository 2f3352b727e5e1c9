//! Output stage, **output directory transaction**: OUTDIR is replaced whole, at one moment, or
//! not at all.
//!
//! [`OutputDir::begin`] creates a hidden staging directory beside OUTDIR
//! (`<parent>/.<name>.ptexpack-staging.<pid>`: same file system, so the final rename is
//! atomic, and outside OUTDIR, so OUTDIR never shows a half-written state); [`OutputDir::write`]
//! puts each file into it; [`OutputDir::commit`] swaps the staging directory and OUTDIR in one
//! `renameat2(RENAME_EXCHANGE)` (or renames it into place where OUTDIR did not exist) and then
//! removes the old tree. A process killed at any moment leaves OUTDIR as the old complete
//! output or the new one; the staging directory it leaves behind is removed by the next run
//! into the same OUTDIR (its pid is no longer a live process). Dropped without a commit (an
//! error on the way), it removes the staging directory and every parent directory `begin`
//! created, so everything is as it was.
//!
//! Because the commit deletes OUTDIR's old contents, `begin` refuses a non-empty OUTDIR that
//! ptexpack did not write (no `manifest.json` of format "ptexpack-manifest") unless forced.

use std::ffi::OsStr;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use format::manifest::{MANIFEST_FILE, MANIFEST_FORMAT, MAX_MANIFEST_BYTES};

use super::{OutputError, OutputErrorKind};

/// Tag in a staging directory's name: `.<name>.ptexpack-staging.<pid>[.<n>]`.
pub const STAGING_TAG: &str = "ptexpack-staging";
/// Tag in the name of an old OUTDIR moved aside on a file system without
/// `RENAME_EXCHANGE`: `.<name>.ptexpack-trash.<pid>[.<n>]`.
pub const TRASH_TAG: &str = "ptexpack-trash";

/// The most bytes one write hands the kernel. A write of many MiB into a new part of a file
/// takes its page-cache folios whole from the page allocator, and on this machine class (a VM
/// whose freed memory goes back to the host in large blocks) zeroing such a fresh folio cost
/// more than the copy: the 4,096-face benchmark input's 358 MB array, written in its batches
/// of tens of MB, took 0.87–1.06 s of system time, and in 1 MiB pieces 0.27–0.33 s. A piece
/// this size is still far above the cost of a system call.
const WRITE_PIECE: usize = 1 << 20;

/// A file whose writes go to the kernel in pieces of at most [`WRITE_PIECE`] bytes.
struct Pieces<'a>(&'a mut File);

impl Write for Pieces<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.write(&buf[..buf.len().min(WRITE_PIECE)])
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}

/// `file.write_all_at(bytes, offset)` in pieces of at most [`WRITE_PIECE`] bytes.
pub fn write_all_at(file: &File, bytes: &[u8], offset: u64) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    let mut at = offset;
    for piece in bytes.chunks(WRITE_PIECE) {
        file.write_all_at(piece, at)?;
        at += piece.len() as u64;
    }
    Ok(())
}

/// Staging and trash directories of this process that still exist: what a SIGINT/SIGTERM
/// handler removes ([`remove_live_staging`]). The commit holds the lock while it swaps, so a
/// signal's clean-up never runs between the two halves of a swap.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic elsewhere while holding the lock leaves a list that is still right.
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

fn unregister(list: &mut Vec<PathBuf>, p: &Path) {
    list.retain(|q| q != p);
}

/// Removes this process's staging (and trash) directories; for a signal handler that is about
/// to end the process. Takes the lock for good, so no commit starts afterwards.
pub fn remove_live_staging() {
    let mut list = live();
    remove_all(&mut list);
    // Keep the lock: the process is about to exit, and a commit must not start now.
    std::mem::forget(list);
}

/// Removes every directory of `list` and empties it.
fn remove_all(list: &mut Vec<PathBuf>) {
    for p in list.drain(..) {
        // A worker thread may still be creating files there: try again a few times.
        for _ in 0..3 {
            if fs::remove_dir_all(&p).is_ok() || !p.exists() {
                break;
            }
        }
    }
}

/// Makes SIGINT and SIGTERM remove this process's staging directories
/// ([`remove_live_staging`]) before they end it, as if there were no handler; without it a
/// Ctrl-C would leave a staging directory as large as the output behind. The signals go to
/// one thread (blocked everywhere else; threads inherit the mask, so call this before any
/// other thread exists, first thing in `main`), which then ends the process by the same
/// signal. Where that thread cannot be started, the signals act as they would without it.
pub fn clean_up_on_signals() {
    // SAFETY: sigset_t is plain data that sigemptyset initialises; the calls only read and
    // write that set and this thread's signal mask.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        let spawned = std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                let mut sig: libc::c_int = 0;
                if libc::sigwait(&set, &mut sig) != 0 {
                    return;
                }
                remove_live_staging();
                libc::signal(sig, libc::SIG_DFL);
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
                libc::raise(sig);
                // Not reached; in case the signal is ignored after all.
                libc::_exit(128 + sig);
            });
        if spawned.is_err() {
            libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
        }
    }
}

/// The sibling names that belong to OUTDIR `name`: `.<name>.<tag>.`.
fn sibling_prefix(name: &OsStr, tag: &str) -> String {
    format!(".{}.{tag}.", name.to_string_lossy())
}

/// Whether `pid` is a live process (one we may not even signal is live too).
fn alive(pid: i32) -> bool {
    if pid <= 0 {
        return false;
    }
    // SAFETY: kill with signal 0 only checks that the process exists; it sends nothing.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Whether `dir` holds a manifest that ptexpack wrote (any version: an older output is ours
/// to replace too). A file too large to be a manifest is not one.
fn written_by_ptexpack(dir: &Path) -> bool {
    let path = dir.join(MANIFEST_FILE);
    match fs::metadata(&path) {
        Ok(m) if m.is_file() && m.len() <= MAX_MANIFEST_BYTES => {}
        _ => return false,
    }
    let Ok(bytes) = fs::read(&path) else {
        return false;
    };
    serde_json::from_slice::<serde_json::Value>(&bytes)
        .ok()
        .and_then(|v| v.get("format")?.as_str().map(|f| f == MANIFEST_FORMAT))
        .unwrap_or(false)
}

/// Swaps two existing paths atomically. `Unsupported` where the system or the file system
/// cannot (the caller falls back to two renames).
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    // Miri does not model renameat2: there the two-rename fallback runs, as on a file system
    // without RENAME_EXCHANGE.
    #[cfg(all(target_os = "linux", not(miri)))]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = |p: &Path| {
            std::ffi::CString::new(p.as_os_str().as_bytes())
                .map_err(|_| std::io::Error::from(std::io::ErrorKind::InvalidInput))
        };
        let (ca, cb) = (c(a)?, c(b)?);
        // SAFETY: two NUL-terminated paths that outlive the call; no memory is handed over.
        let r = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                ca.as_ptr(),
                libc::AT_FDCWD,
                cb.as_ptr(),
                libc::RENAME_EXCHANGE,
            )
        };
        if r == 0 {
            return Ok(());
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::ENOTSUP) => {
                Err(std::io::ErrorKind::Unsupported.into())
            }
            _ => Err(e),
        }
    }
    #[cfg(any(not(target_os = "linux"), miri))]
    {
        let _ = (a, b);
        Err(std::io::ErrorKind::Unsupported.into())
    }
}

/// Creates a fresh sibling directory `<prefix><pid>[.<n>]` in `parent`.
fn create_sibling(parent: &Path, prefix: &str) -> std::io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let pid = std::process::id();
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let name = if n == 0 {
            format!("{prefix}{pid}")
        } else {
            format!("{prefix}{pid}.{n}")
        };
        let p = parent.join(name);
        // create_dir (not _all) never reuses a stranger's directory.
        match fs::create_dir(&p) {
            Ok(()) => return Ok(p),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// The pid in a sibling's name after its prefix (`<pid>` or `<pid>.<n>`).
fn sibling_pid(rest: &str) -> Option<i32> {
    rest.split('.').next()?.parse().ok()
}

/// Removes the staging and trash siblings of OUTDIR left by processes that are gone. A trash
/// directory is an old complete output moved aside by a run killed before it put the new one
/// in place: where OUTDIR is missing it goes back.
fn clean_stale(parent: &Path, root: &Path, name: &OsStr) {
    let Ok(rd) = fs::read_dir(parent) else {
        return;
    };
    let staging = sibling_prefix(name, STAGING_TAG);
    let trash = sibling_prefix(name, TRASH_TAG);
    for e in rd.flatten() {
        let file_name = e.file_name();
        let n = file_name.to_string_lossy();
        let (rest, is_trash) = if let Some(r) = n.strip_prefix(&staging) {
            (r, false)
        } else if let Some(r) = n.strip_prefix(&trash) {
            (r, true)
        } else {
            continue;
        };
        match sibling_pid(rest) {
            Some(pid) if !alive(pid) => {}
            _ => continue,
        }
        let p = e.path();
        if is_trash && fs::symlink_metadata(root).is_err() && fs::rename(&p, root).is_ok() {
            continue;
        }
        let _ = fs::remove_dir_all(&p);
    }
}

/// The directory that is swapped for `shown`, its parent and its name. A symlink OUTDIR
/// keeps pointing where it points: the directory it names is swapped. A path without a last
/// name (".", "..") is swapped under its real name.
fn locate(shown: &Path) -> Result<(PathBuf, PathBuf, std::ffi::OsString), OutputError> {
    let fail = |what: &str, e| OutputError::from(OutputErrorKind::io(what, e)).in_file(shown);
    let root =
        match fs::symlink_metadata(shown) {
            Ok(m) if m.file_type().is_symlink() => fs::canonicalize(shown)
                .map_err(|e| fail("cannot resolve the output directory", e))?,
            _ if shown.file_name().is_none() => fs::canonicalize(shown)
                .map_err(|e| fail("cannot resolve the output directory", e))?,
            _ => shown.to_path_buf(),
        };
    let Some(name) = root.file_name().map(OsStr::to_os_string) else {
        return Err(fail(
            "cannot replace the root directory",
            std::io::ErrorKind::InvalidInput.into(),
        ));
    };
    let parent = match root.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((root, parent, name))
}

/// Refuses an `outdir` that [`OutputDir::begin_with`] would refuse, without creating
/// anything: one that is not a directory, or (without `force`) a non-empty one that ptexpack
/// did not write. A missing `outdir` is fine. For a caller that wants to say so before any work
/// (and may then find nothing to do): it also removes the stale siblings of `outdir` that
/// dead runs left (see [`clean_stale`]).
pub fn preflight(outdir: &Path, force: bool) -> Result<(), OutputError> {
    let fail = |what: &str, e| OutputError::from(OutputErrorKind::io(what, e)).in_file(outdir);
    if let Ok((root, parent, name)) = locate(outdir) {
        clean_stale(&parent, &root, &name);
    }
    match fs::metadata(outdir) {
        Ok(m) if m.is_dir() => {
            let nonempty = fs::read_dir(outdir)
                .map_err(|e| fail("cannot read the output directory", e))?
                .next()
                .is_some();
            if nonempty && !force && !written_by_ptexpack(outdir) {
                return Err(OutputError::from(OutputErrorKind::NotOurs).in_file(outdir));
            }
            Ok(())
        }
        Ok(_) => Err(fail(
            "exists and is not a directory",
            std::io::ErrorKind::AlreadyExists.into(),
        )),
        // Missing, or a parent is not a directory: creating it says which.
        Err(_) => Ok(()),
    }
}

/// An output directory being written; see the module documentation.
#[derive(Debug)]
pub struct OutputDir {
    /// OUTDIR as given (for [`path`](Self::path) and errors).
    shown: PathBuf,
    /// The directory that is swapped: OUTDIR, or what it links to.
    root: PathBuf,
    staging: PathBuf,
    /// Directories that `begin` created, outermost first: removed (deepest first) on abort.
    created: Vec<PathBuf>,
    /// File names in the order written.
    files: Vec<String>,
    sync: bool,
    done: bool,
}

impl OutputDir {
    /// Starts writing `outdir` (see [`begin_with`](Self::begin_with)), refusing a non-empty
    /// directory that ptexpack did not write.
    pub fn begin(outdir: impl AsRef<Path>) -> Result<Self, OutputError> {
        Self::begin_with(outdir, false)
    }

    /// Starts writing `outdir`, creating missing parents. With `force`, a non-empty `outdir`
    /// that ptexpack did not write is replaced too. Errors name `outdir`: it exists but is not
    /// a directory, it is not ours ([`OutputErrorKind::NotOurs`]), or nothing can be created
    /// beside it (a parent is a regular file, a read-only or virtual file system).
    pub fn begin_with(outdir: impl AsRef<Path>, force: bool) -> Result<Self, OutputError> {
        let shown = outdir.as_ref().to_path_buf();
        let err = |what: &str, e: std::io::Error| OutputError::from(OutputErrorKind::io(what, e));
        let fail = |what: &str, e| err(what, e).in_file(&shown);

        let (root, parent, name) = locate(&shown)?;

        // Missing parents, outermost first, to undo exactly what we did.
        let mut created = Vec::new();
        let mut p = parent.as_path();
        loop {
            match fs::symlink_metadata(p) {
                Ok(_) => break,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => created.push(p.to_path_buf()),
                // E.g. a parent that is a regular file: create_dir_all below says why.
                Err(_) => break,
            }
            match p.parent() {
                Some(q) if !q.as_os_str().is_empty() => p = q,
                _ => break,
            }
        }
        created.reverse();
        let undo = |created: &[PathBuf]| {
            for d in created.iter().rev() {
                let _ = fs::remove_dir(d);
            }
        };

        preflight(&shown, force)?;
        if let Err(e) = fs::create_dir_all(&parent) {
            undo(&created);
            return Err(fail("cannot create the output directory", e));
        }

        let staging = match create_sibling(&parent, &sibling_prefix(&name, STAGING_TAG)) {
            Ok(s) => s,
            Err(e) => {
                undo(&created);
                return Err(fail("cannot create the output directory", e));
            }
        };
        live().push(staging.clone());
        Ok(Self {
            shown,
            root,
            staging,
            created,
            files: Vec::new(),
            sync: false,
            done: false,
        })
    }

    /// With `sync`, each file is flushed to disk before the commit swaps the directories, and
    /// the parent after the swap (slower; for outputs that must survive a power cut).
    pub fn with_sync(mut self, sync: bool) -> Self {
        self.sync = sync;
        self
    }

    /// OUTDIR as given to [`begin`](Self::begin).
    pub fn path(&self) -> &Path {
        &self.shown
    }

    /// The names written so far, in order.
    pub fn files(&self) -> &[String] {
        &self.files
    }

    /// Stages `bytes` as OUTDIR/`name`. `name` is a plain file name (no directory part, no
    /// leading dot, not written before). Errors name the file.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        self.write_with(name, |w| {
            w.write_all(bytes)
                .map_err(|e| OutputErrorKind::io("cannot write the staged file", e))?;
            Ok(bytes.len() as u64)
        })
        .map(|_| ())
    }

    /// Stages OUTDIR/`name` (as [`write`](Self::write)) with the bytes that `f` writes into it:
    /// large files go to the file as they are made, with no copy in memory. `f` returns the
    /// bytes it wrote, returned here.
    pub fn write_with<F>(&mut self, name: &str, f: F) -> Result<u64, OutputError>
    where
        F: FnOnce(&mut dyn Write) -> Result<u64, OutputError>,
    {
        self.check_name(name, &[])?;
        let n = self.stage(name, f)?;
        self.files.push(name.to_string());
        Ok(n)
    }

    /// Stages several files at once, written in parallel (each `f` on its own thread; the page
    /// cache copy of a large file is worth a core), recorded in the order given. On an error
    /// (the first in that order) nothing of the batch is recorded.
    pub fn write_parallel<F>(&mut self, files: Vec<(String, F)>) -> Result<Vec<u64>, OutputError>
    where
        F: FnOnce(&mut dyn Write) -> Result<u64, OutputError> + Send,
    {
        use rayon::prelude::*;
        let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        for (i, n) in names.iter().enumerate() {
            self.check_name(n, &names[..i])?;
        }
        let this = &*self;
        let names: Vec<String> = names.into_iter().map(String::from).collect();
        // Collected in order, so the error reported does not depend on the thread timing.
        let results: Vec<Result<u64, OutputError>> = files
            .into_par_iter()
            .map(|(name, f)| this.stage(&name, f))
            .collect();
        let sizes = results.into_iter().collect::<Result<Vec<u64>, _>>()?;
        self.files.extend(names);
        Ok(sizes)
    }

    /// Stages OUTDIR/`name` (as [`write`](Self::write)) as an empty file that the caller fills,
    /// e.g. with positioned writes from several threads, then hands to
    /// [`finish`](Self::finish). Returns the file (open for reading back, too) and the final
    /// path (for errors).
    pub fn create(&mut self, name: &str) -> Result<(File, PathBuf), OutputError> {
        self.check_name(name, &[])?;
        let target = self.shown.join(name);
        let file = File::options()
            .read(true)
            .write(true)
            .create_new(true)
            .open(self.staging.join(name))
            .map_err(|e| {
                OutputError::from(OutputErrorKind::io("cannot create the staged file", e))
                    .in_file(&target)
            })?;
        self.files.push(name.to_string());
        Ok((file, target))
    }

    /// A scratch file for data on its way into the output (e.g. levels staged before they are
    /// compressed): open for reading and writing, already unlinked from the staging directory,
    /// so it is never part of the output and its space is freed when it is dropped, whatever
    /// ends the run. `name` (a plain file name) is only for errors.
    pub fn scratch(&self, name: &str) -> Result<File, OutputError> {
        let target = self.shown.join(name);
        let path = self
            .staging
            .join(format!(".scratch-{}-{name}", self.files.len()));
        let io = |what: &str, e| OutputError::from(OutputErrorKind::io(what, e)).in_file(&target);
        let file = File::options()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| io("cannot create a scratch file", e))?;
        fs::remove_file(&path).map_err(|e| io("cannot unlink a scratch file", e))?;
        Ok(file)
    }

    /// Ends a file from [`create`](Self::create): flushes it to disk with `sync`.
    pub fn finish(&self, file: File, target: &Path) -> Result<(), OutputError> {
        if self.sync {
            file.sync_all().map_err(|e| {
                OutputError::from(OutputErrorKind::io("cannot flush the staged file", e))
                    .in_file(target)
            })?;
        }
        Ok(())
    }

    /// Checks that `name` is a plain file name not written before (nor in `batch`).
    fn check_name(&self, name: &str, batch: &[&str]) -> Result<(), OutputError> {
        let target = self.shown.join(name);
        let invalid = |why: &str| {
            OutputError::from(OutputErrorKind::InvalidName(format!("{name:?} {why}")))
                .in_file(&target)
        };
        if name.is_empty() {
            return Err(invalid("is empty"));
        }
        if name.contains(['/', '\\', '\0']) {
            return Err(invalid("has a directory part or a NUL"));
        }
        if name.starts_with('.') {
            // Also keeps "." / ".." and the staging directory's own name out.
            return Err(invalid("starts with a dot"));
        }
        if self.files.iter().any(|f| f == name) || batch.contains(&name) {
            return Err(invalid("was already written"));
        }
        Ok(())
    }

    /// Creates the staged file and lets `f` write it (then flushes it with `sync`).
    fn stage<F>(&self, name: &str, f: F) -> Result<u64, OutputError>
    where
        F: FnOnce(&mut dyn Write) -> Result<u64, OutputError>,
    {
        let target = self.shown.join(name);
        let staged = self.staging.join(name);
        let io = |what: &str, e| OutputError::from(OutputErrorKind::io(what, e)).in_file(&target);
        let mut file = File::options()
            .write(true)
            .create_new(true)
            .open(&staged)
            .map_err(|e| io("cannot create the staged file", e))?;
        let n = f(&mut Pieces(&mut file)).map_err(|e| e.in_file(&target))?;
        if self.sync {
            file.sync_all()
                .map_err(|e| io("cannot flush the staged file", e))?;
        }
        Ok(n)
    }

    /// Puts the staged directory in OUTDIR's place in one step and removes the old tree.
    /// Returns the final paths. On an error (naming OUTDIR) OUTDIR is as it was and the staged
    /// files are dropped with the staging directory.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        let io =
            |what: &str, e, p: &Path| OutputError::from(OutputErrorKind::io(what, e)).in_file(p);
        if self.sync {
            File::open(&self.staging)
                .and_then(|d| d.sync_all())
                .map_err(|e| io("cannot flush the directory", e, &self.staging))?;
        }
        let old = {
            let mut list = live();
            let old = if fs::symlink_metadata(&self.root).is_err() {
                fs::rename(&self.staging, &self.root)
                    .map_err(|e| io("cannot move the output into place", e, &self.shown))?;
                unregister(&mut list, &self.staging);
                None
            } else {
                match exchange(&self.staging, &self.root) {
                    // The staging path now holds the old tree (still listed: removed below).
                    Ok(()) => Some(self.staging.clone()),
                    Err(e) if e.kind() == std::io::ErrorKind::Unsupported => {
                        Some(self.swap_by_two_renames(&mut list)?)
                    }
                    Err(e) => return Err(io("cannot move the output into place", e, &self.shown)),
                }
            };
            // From here OUTDIR holds the new output: never remove it or its parents.
            self.done = true;
            self.created.clear();
            old
        };
        if self.sync {
            let parent = match self.root.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            File::open(parent)
                .and_then(|d| d.sync_all())
                .map_err(|e| io("cannot flush the directory", e, parent))?;
        }
        if let Some(old) = old {
            // A failure leaves garbage, not a wrong output: the next run into OUTDIR removes
            // it (this pid is gone by then), so it is not an error of this conversion.
            let _ = fs::remove_dir_all(&old);
            unregister(&mut live(), &old);
        }
        Ok(self.files.iter().map(|n| self.shown.join(n)).collect())
    }

    /// The swap where the file system has no `RENAME_EXCHANGE`: OUTDIR to a trash sibling,
    /// the staging directory to OUTDIR. A kill between the two leaves OUTDIR missing and the
    /// old output in the trash, which the next run puts back ([`clean_stale`]). Returns the
    /// trash directory.
    fn swap_by_two_renames(&self, list: &mut Vec<PathBuf>) -> Result<PathBuf, OutputError> {
        let io =
            |what: &str, e| OutputError::from(OutputErrorKind::io(what, e)).in_file(&self.shown);
        let parent = self.staging.parent().unwrap_or(Path::new("."));
        let name = self.root.file_name().unwrap_or(OsStr::new("out"));
        // A fresh name (created, then replaced by the rename: renaming a directory onto an
        // empty one is allowed).
        let trash = create_sibling(parent, &sibling_prefix(name, TRASH_TAG))
            .map_err(|e| io("cannot move the old output aside", e))?;
        list.push(trash.clone());
        if let Err(e) = fs::rename(&self.root, &trash) {
            let _ = fs::remove_dir(&trash);
            unregister(list, &trash);
            return Err(io("cannot move the old output aside", e));
        }
        if let Err(e) = fs::rename(&self.staging, &self.root) {
            // Put the old output back: OUTDIR is as it was.
            let _ = fs::rename(&trash, &self.root);
            unregister(list, &trash);
            return Err(io("cannot move the output into place", e));
        }
        unregister(list, &self.staging);
        Ok(trash)
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if self.done {
            return;
        }
        let _ = fs::remove_dir_all(&self.staging);
        unregister(&mut live(), &self.staging);
        // remove_dir only removes empty directories: whatever else appeared there stays.
        for d in self.created.iter().rev() {
            let _ = fs::remove_dir(d);
        }
    }
}

#[cfg(test)]
mod tests {
    //! The transaction's guarantees on a real file system, and the clean-up the SIGINT/SIGTERM
    //! handler runs (`remove_live_staging`). These run under Miri too (fuzz/README.md), with
    //! the two-rename swap in place of `renameat2`.
    use super::*;

    /// The tests' failures (an I/O error or an OutputError) travel up through `?`.
    type R = Result<(), Box<dyn std::error::Error>>;

    /// A scratch directory, removed when dropped.
    struct Tmp(PathBuf);

    impl Tmp {
        fn new(tag: &str) -> std::io::Result<Tmp> {
            let p = std::env::temp_dir()
                .join(format!("ptexpack-output-dir-{tag}-{}", std::process::id()));
            let _ = fs::remove_dir_all(&p);
            fs::create_dir_all(&p)?;
            Ok(Tmp(p))
        }
    }

    impl Drop for Tmp {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    fn names(dir: &Path) -> std::io::Result<Vec<String>> {
        let mut v = fs::read_dir(dir)?
            .map(|e| Ok(e?.file_name().to_string_lossy().into_owned()))
            .collect::<std::io::Result<Vec<String>>>()?;
        v.sort();
        Ok(v)
    }

    /// The last component of `p`, as text.
    fn file_name(p: &Path) -> String {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    fn listed(p: &Path) -> bool {
        live().iter().any(|q| q == p)
    }

    const MANIFEST: &[u8] = br#"{"format": "ptexpack-manifest"}"#;

    fn output(out: &Path, files: &[(&str, &[u8])]) -> R {
        let mut d = OutputDir::begin(out)?;
        for (n, b) in files {
            d.write(n, b)?;
        }
        d.commit()?;
        Ok(())
    }

    #[test]
    fn commit_puts_the_files_in_place_and_leaves_no_staging() -> R {
        let t = Tmp::new("commit")?;
        let out = t.0.join("a/b/out");
        let mut d = OutputDir::begin(&out)?;
        let staging = d.staging.clone();
        assert!(listed(&staging));
        d.write("manifest.json", MANIFEST)?;
        d.write("x.bin", &[1, 2, 3])?;
        for bad in ["x.bin", ".hidden", "a/b", ""] {
            assert!(d.write(bad, &[]).is_err(), "{bad:?}");
        }
        assert!(!out.exists(), "nothing shows before the commit");
        let files = d.commit()?;
        assert_eq!(files, vec![out.join("manifest.json"), out.join("x.bin")]);
        assert_eq!(fs::read(out.join("x.bin"))?, [1, 2, 3]);
        assert_eq!(names(&t.0.join("a/b"))?, ["out"]);
        assert!(!listed(&staging));
        Ok(())
    }

    /// Files of several write pieces come out whole, through a staged write and through
    /// `write_all_at` at an offset (each piece at its own place).
    #[test]
    #[cfg_attr(miri, ignore = "megabytes through the interpreter")]
    fn writes_of_several_pieces_keep_every_byte_in_place() -> R {
        let t = Tmp::new("pieces")?;
        let out = t.0.join("out");
        let n = 2 * WRITE_PIECE + 12_345;
        let bytes: Vec<u8> = (0..n).map(|k| (k % 251) as u8).collect();
        let mut d = OutputDir::begin(&out)?;
        d.write("big.bin", &bytes)?;
        let scratch = d.scratch("at.bin")?;
        write_all_at(&scratch, &bytes, 3)?;
        let mut back = vec![0u8; n + 3];
        std::os::unix::fs::FileExt::read_exact_at(&scratch, &mut back, 0)?;
        assert_eq!(&back[..3], [0, 0, 0], "nothing before the offset");
        assert!(back[3..] == bytes[..], "write_all_at's pieces in place");
        d.commit()?;
        assert!(
            fs::read(out.join("big.bin"))? == bytes,
            "the staged write whole"
        );
        Ok(())
    }

    #[test]
    fn a_second_commit_replaces_the_first_whole() -> R {
        let t = Tmp::new("replace")?;
        let out = t.0.join("out");
        output(&out, &[("manifest.json", MANIFEST), ("old.bin", b"old")])?;
        output(&out, &[("manifest.json", MANIFEST), ("new.bin", b"new")])?;
        assert_eq!(names(&out)?, ["manifest.json", "new.bin"]);
        assert_eq!(names(&t.0)?, ["out"], "no staging or trash left");
        assert!(!live().iter().any(|p| p.starts_with(&t.0)));
        Ok(())
    }

    #[test]
    fn the_two_rename_swap_moves_the_old_output_aside() -> R {
        let t = Tmp::new("swap")?;
        let out = t.0.join("out");
        output(&out, &[("manifest.json", MANIFEST), ("old.bin", b"old")])?;
        let mut d = OutputDir::begin(&out)?;
        d.write("new.bin", b"new")?;
        let trash = {
            let mut list = live();
            let trash = d.swap_by_two_renames(&mut list)?;
            assert!(list.contains(&trash) && !list.contains(&d.staging));
            trash
        };
        d.done = true;
        assert_eq!(names(&out)?, ["new.bin"]);
        assert_eq!(names(&trash)?, ["manifest.json", "old.bin"]);
        let name = file_name(&trash);
        assert!(name.starts_with(".out.ptexpack-trash."), "{name}");
        fs::remove_dir_all(&trash)?;
        unregister(&mut live(), &trash);
        Ok(())
    }

    #[test]
    fn dropped_without_commit_everything_is_as_it_was() -> R {
        let t = Tmp::new("drop")?;
        // Missing parents: created by begin, removed again.
        let deep = t.0.join("x/y/out");
        let mut d = OutputDir::begin(&deep)?;
        let staging = d.staging.clone();
        d.write("a.bin", b"a")?;
        drop(d);
        assert_eq!(names(&t.0)?, Vec::<String>::new());
        assert!(!listed(&staging));
        // An existing output stays as it was.
        let out = t.0.join("out");
        output(&out, &[("manifest.json", MANIFEST), ("old.bin", b"old")])?;
        let mut d = OutputDir::begin(&out)?;
        d.write("new.bin", b"new")?;
        drop(d);
        assert_eq!(names(&out)?, ["manifest.json", "old.bin"]);
        assert_eq!(names(&t.0)?, ["out"]);
        Ok(())
    }

    #[test]
    fn refuses_a_directory_it_did_not_write() -> R {
        let t = Tmp::new("notours")?;
        let out = t.0.join("out");
        fs::create_dir(&out)?;
        fs::write(out.join("keep.txt"), b"mine")?;
        let e = OutputDir::begin(&out).unwrap_err();
        assert!(matches!(e.kind, OutputErrorKind::NotOurs), "{e}");
        assert!(preflight(&out, false).is_err());
        assert!(preflight(&out, true).is_ok());
        drop(OutputDir::begin_with(&out, true)?);
        assert_eq!(names(&out)?, ["keep.txt"]);
        assert_eq!(names(&t.0)?, ["out"]);
        // A regular file is not an output directory, forced or not.
        fs::write(t.0.join("file"), b"")?;
        assert!(OutputDir::begin_with(t.0.join("file"), true).is_err());
        Ok(())
    }

    /// What the signal handler runs on the process's list of staging and trash directories.
    #[test]
    fn removing_the_live_staging_leaves_nothing() -> R {
        let t = Tmp::new("signal")?;
        let a = t.0.join(".out.ptexpack-staging.1");
        let b = t.0.join(".out.ptexpack-trash.1");
        fs::create_dir_all(a.join("deep/er"))?;
        fs::write(a.join("deep/er/f.bin"), b"x")?;
        fs::create_dir_all(&b)?;
        fs::write(b.join("manifest.json"), MANIFEST)?;
        let missing = t.0.join("gone");
        let mut list = vec![a.clone(), b.clone(), missing];
        remove_all(&mut list);
        assert!(list.is_empty());
        assert_eq!(names(&t.0)?, Vec::<String>::new());
        Ok(())
    }

    #[test]
    #[cfg_attr(
        miri,
        ignore = "kill(2), which tells a dead run's staging from a live one's, is a system call Miri does not model"
    )]
    fn a_dead_runs_staging_goes_and_its_trash_comes_back() -> R {
        let t = Tmp::new("stale")?;
        let out = t.0.join("out");
        // No process has pid i32::MAX (pid_max is at most 2^22).
        let dead = i32::MAX;
        let staging = t.0.join(format!(".out.ptexpack-staging.{dead}"));
        let trash = t.0.join(format!(".out.ptexpack-trash.{dead}.3"));
        let ours =
            t.0.join(format!(".out.ptexpack-staging.{}.999", std::process::id()));
        for d in [&staging, &trash, &ours] {
            fs::create_dir(d)?;
        }
        fs::write(trash.join("manifest.json"), MANIFEST)?;
        preflight(&out, false)?;
        assert_eq!(names(&out)?, ["manifest.json"], "the old output is back");
        let mut left = names(&t.0)?;
        left.sort();
        let ours_name = file_name(&ours);
        assert_eq!(left, [ours_name, "out".to_string()]);
        Ok(())
    }
}
