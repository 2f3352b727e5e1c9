//! Output stage, **output directory transaction**: the converter's files appear in OUTDIR all
//! together at the end, or not at all.
//!
//! [`OutputDir::begin`] creates OUTDIR where needed and a hidden staging directory inside it
//! (same file system, so the final renames are atomic); [`OutputDir::write`] puts each file
//! into the staging directory; [`OutputDir::commit`] renames them into OUTDIR in the order they
//! were written and removes the staging directory. Dropped without a commit (an error on the
//! way), it removes the staging directory and every directory `begin` created, so OUTDIR is as
//! it was. Files already in OUTDIR under another name are never touched; one under the same
//! name is replaced by the commit, atomically (a reader sees the old file or the new one).
//!
//! A commit renames file after file, so a reader watching OUTDIR during a commit can see some
//! new files beside old ones: write the manifest last, and it appears last.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::{OutputError, OutputErrorKind};

/// Prefix of the staging directory's name inside OUTDIR.
pub const STAGING_PREFIX: &str = ".ptexpack-staging";

/// An output directory being written; see the module documentation.
#[derive(Debug)]
pub struct OutputDir {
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
    /// Starts writing into `outdir`, creating it (and missing parents) where needed. Errors
    /// name `outdir`: it exists but is not a directory, it cannot be created (a parent is a
    /// regular file, a read-only or virtual file system), or nothing can be created inside it.
    pub fn begin(outdir: impl AsRef<Path>) -> Result<Self, OutputError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let root = outdir.as_ref().to_path_buf();
        let err = |what: &str, e: std::io::Error| OutputError::from(OutputErrorKind::io(what, e));
        let fail = |what: &str, e| err(what, e).in_file(&root);

        // Missing directories, outermost first, to undo exactly what we did.
        let mut created = Vec::new();
        let mut p = root.as_path();
        loop {
            match fs::symlink_metadata(p) {
                Ok(_) => break,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => created.push(p.to_path_buf()),
                // E.g. a parent that is a regular file: create_dir_all below says why.
                Err(_) => break,
            }
            match p.parent() {
                Some(parent) if !parent.as_os_str().is_empty() => p = parent,
                _ => break,
            }
        }
        created.reverse();
        // A symlink to a directory is fine; anything else that is not a directory is not.
        match fs::metadata(&root) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => {
                return Err(fail(
                    "exists and is not a directory",
                    std::io::ErrorKind::AlreadyExists.into(),
                ))
            }
            Err(_) => {
                if let Err(e) = fs::create_dir_all(&root) {
                    // Undo the part that was created before the failure.
                    for d in created.iter().rev() {
                        let _ = fs::remove_dir(d);
                    }
                    return Err(fail("cannot create the output directory", e));
                }
            }
        }

        // pid + counter keep concurrent conversions apart; create_dir (not _all) never
        // reuses a stranger's directory.
        let staging = root.join(format!(
            "{STAGING_PREFIX}.{}.{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        if let Err(e) = fs::create_dir(&staging) {
            for d in created.iter().rev() {
                let _ = fs::remove_dir(d);
            }
            return Err(fail("cannot write into the output directory", e));
        }
        Ok(Self {
            root,
            staging,
            created,
            files: Vec::new(),
            sync: false,
            done: false,
        })
    }

    /// With `sync`, each file is flushed to disk before the commit renames it, and OUTDIR
    /// after the renames (slower; for outputs that must survive a power cut).
    pub fn with_sync(mut self, sync: bool) -> Self {
        self.sync = sync;
        self
    }

    /// OUTDIR as given to [`begin`](Self::begin).
    pub fn path(&self) -> &Path {
        &self.root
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
    /// [`finish`](Self::finish). Returns the file and the final path (for errors).
    pub fn create(&mut self, name: &str) -> Result<(File, PathBuf), OutputError> {
        self.check_name(name, &[])?;
        let target = self.root.join(name);
        let file = File::options()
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
        let target = self.root.join(name);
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
        let target = self.root.join(name);
        let staged = self.staging.join(name);
        let io = |what: &str, e| OutputError::from(OutputErrorKind::io(what, e)).in_file(&target);
        let mut file = File::options()
            .write(true)
            .create_new(true)
            .open(&staged)
            .map_err(|e| io("cannot create the staged file", e))?;
        let n = f(&mut file).map_err(|e| e.in_file(&target))?;
        if self.sync {
            file.sync_all()
                .map_err(|e| io("cannot flush the staged file", e))?;
        }
        Ok(n)
    }

    /// Renames every staged file into OUTDIR, in the order written, and removes the staging
    /// directory. Returns the final paths. On an error (naming the file) the files not yet
    /// renamed are dropped with the staging directory.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        let mut out = Vec::with_capacity(self.files.len());
        for name in &self.files {
            let target = self.root.join(name);
            fs::rename(self.staging.join(name), &target).map_err(|e| {
                OutputError::from(OutputErrorKind::io("cannot move the file into place", e))
                    .in_file(&target)
            })?;
            out.push(target);
            // From the first rename on, OUTDIR holds output: never remove it on a later error.
            self.created.clear();
        }
        fs::remove_dir(&self.staging).map_err(|e| {
            OutputError::from(OutputErrorKind::io(
                "cannot remove the staging directory",
                e,
            ))
            .in_file(&self.staging)
        })?;
        self.done = true;
        if self.sync {
            File::open(&self.root)
                .and_then(|d| d.sync_all())
                .map_err(|e| {
                    OutputError::from(OutputErrorKind::io("cannot flush the directory", e))
                        .in_file(&self.root)
                })?;
        }
        Ok(out)
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if self.done {
            return;
        }
        let _ = fs::remove_dir_all(&self.staging);
        // remove_dir only removes empty directories: whatever else appeared there stays.
        for d in self.created.iter().rev() {
            let _ = fs::remove_dir(d);
        }
    }
}
