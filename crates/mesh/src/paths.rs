//! The output-path rule every command of the workspace follows: **no output may be, or be
//! inside, an input or another output of the same command**, and nothing the command names may
//! be inside an output directory that it replaces whole (the old tree is deleted). A command declares what it reads and writes in one
//! [`Paths`] and calls [`Paths::check`] once, before any work; the error names both paths, so a
//! `--report` aimed at the input .ptx is refused instead of silently replacing it.
//!
//! Paths are compared as the file system resolves them: the longest existing prefix through
//! [`fs::canonicalize`] (symlinks followed), the rest lexically; two existing files are also
//! the same when they are one inode (a hard link).

use std::fmt;
use std::fs;
use std::path::{Component, Path, PathBuf};

/// What a declared path is to the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// Read.
    Input,
    /// Must outlive the command (the current directory): only a replaced directory may not
    /// hold it.
    Kept,
    /// Written in place: a file replaced atomically, or a directory files are added to.
    Output,
    /// A directory replaced whole.
    Replaced,
    /// A file written once the other outputs are complete (a depfile, a report): it may sit
    /// directly in a replaced directory, as long as it is none of that directory's own files.
    After,
}

#[derive(Debug, Clone)]
struct Entry {
    what: String,
    shown: PathBuf,
    resolved: PathBuf,
    role: Role,
    /// (device, inode) of an existing file.
    id: Option<(u64, u64)>,
    /// Replaced directories: the names and extensions of the files the command puts there.
    own_names: &'static [&'static str],
    own_extensions: &'static [&'static str],
}

/// The paths one command reads and writes; see the module documentation.
#[derive(Debug, Clone, Default)]
pub struct Paths {
    entries: Vec<Entry>,
}

/// How an output clashes with another path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClashKind {
    /// The output is that path.
    Is,
    /// The output is inside that path.
    Inside,
    /// The output (a directory replaced whole) holds that path.
    Holds,
}

/// An output that would overwrite, write into or delete another path of the same command: a
/// usage error, found before any work.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PathClash {
    /// The flag (or argument) of the output, and its path as given.
    pub output: String,
    pub output_path: PathBuf,
    /// The other path's flag and path as given, and what it is to the command.
    pub other: String,
    pub other_path: PathBuf,
    pub other_role: OtherRole,
    pub kind: ClashKind,
}

/// What the path an output clashes with is to the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OtherRole {
    Input,
    /// A path that must outlive the command ([`Paths::kept`]).
    Kept,
    Output,
}

impl fmt::Display for PathClash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (op, pp) = (self.output_path.display(), self.other_path.display());
        let (ow, pw) = (&self.output, &self.other);
        let other = match self.other_role {
            OtherRole::Input => format!("the input {pw} {pp}"),
            OtherRole::Kept => format!("{pw} ({pp})"),
            OtherRole::Output => format!("the output {pw} {pp}"),
        };
        match (self.kind, self.other_role) {
            (ClashKind::Is, OtherRole::Output) => {
                write!(f, "{op}: {ow} and {pw} ({pp}) would both write it")
            }
            (ClashKind::Is, _) => {
                write!(f, "{op}: {ow} would overwrite {other}; name another file")
            }
            (ClashKind::Inside, _) => {
                write!(
                    f,
                    "{op}: {ow} is inside {other}, which it must not write into"
                )
            }
            (ClashKind::Holds, _) => write!(
                f,
                "{op}: {ow} holds {other}, which replacing the output directory whole would delete"
            ),
        }
    }
}

impl std::error::Error for PathClash {}

impl Paths {
    pub fn new() -> Paths {
        Paths::default()
    }

    fn push(&mut self, what: &str, path: &Path, role: Role) -> &mut Entry {
        let resolved = resolve(path);
        let id = file_id(&resolved);
        self.entries.push(Entry {
            what: what.to_string(),
            shown: path.to_path_buf(),
            resolved,
            role,
            id,
            own_names: &[],
            own_extensions: &[],
        });
        self.entries.last_mut().expect("just pushed")
    }

    /// A file or directory the command reads, named by `what` (its flag).
    pub fn input(&mut self, what: &str, path: &Path) -> &mut Self {
        self.push(what, path, Role::Input);
        self
    }

    /// A path that must outlive the command (the current directory): only a directory the
    /// command replaces whole may not hold it. `what` describes it ("the current directory").
    pub fn kept(&mut self, what: &str, path: &Path) -> &mut Self {
        self.push(what, path, Role::Kept);
        self
    }

    /// A file the command replaces (atomically), or a directory it writes files into.
    pub fn output(&mut self, what: &str, path: &Path) -> &mut Self {
        self.push(what, path, Role::Output);
        self
    }

    /// A directory the command replaces whole, holding files named `own_names` or ending in
    /// `own_extensions` (what a later [`output_after`](Self::output_after) may not be).
    pub fn replaced_dir(
        &mut self,
        what: &str,
        path: &Path,
        own_names: &'static [&'static str],
        own_extensions: &'static [&'static str],
    ) -> &mut Self {
        let e = self.push(what, path, Role::Replaced);
        e.own_names = own_names;
        e.own_extensions = own_extensions;
        self
    }

    /// A file written once the other outputs are complete (a depfile, a report): it may sit
    /// directly inside a replaced directory (ninja's `$out.d`), but not be one of its files.
    pub fn output_after(&mut self, what: &str, path: &Path) -> &mut Self {
        self.push(what, path, Role::After);
        self
    }

    /// The first clash of an output with another declared path, in declaration order.
    pub fn check(&self) -> Result<(), PathClash> {
        for (i, o) in self.entries.iter().enumerate() {
            if matches!(o.role, Role::Input | Role::Kept) {
                continue;
            }
            for (j, p) in self.entries.iter().enumerate() {
                if i == j {
                    continue;
                }
                if let Some(kind) = clash(o, p) {
                    return Err(PathClash {
                        output: o.what.clone(),
                        output_path: o.shown.clone(),
                        other: p.what.clone(),
                        other_path: p.shown.clone(),
                        other_role: match p.role {
                            Role::Input => OtherRole::Input,
                            Role::Kept => OtherRole::Kept,
                            _ => OtherRole::Output,
                        },
                        kind,
                    });
                }
            }
        }
        Ok(())
    }
}

/// How output `o` clashes with `p`, if it does.
fn clash(o: &Entry, p: &Entry) -> Option<ClashKind> {
    let same = o.resolved == p.resolved || (o.id.is_some() && o.id == p.id);
    if same {
        // The current directory may be written into, not replaced.
        return match p.role {
            Role::Kept if o.role != Role::Replaced => None,
            Role::Kept => Some(ClashKind::Holds),
            _ => Some(ClashKind::Is),
        };
    }
    if o.resolved.starts_with(&p.resolved) {
        return match p.role {
            Role::Kept => None,
            // A directory written into (not replaced) may take other outputs.
            Role::Output | Role::After => None,
            // A depfile or report directly in a replaced directory, not one of its files.
            Role::Replaced if o.role == Role::After => {
                let direct = o.resolved.parent() == Some(p.resolved.as_path());
                let name = o.resolved.file_name().map(|n| n.to_string_lossy());
                let ext = o.resolved.extension().map(|e| e.to_string_lossy());
                let own = name.as_deref().is_some_and(|n| p.own_names.contains(&n))
                    || ext
                        .as_deref()
                        .is_some_and(|e| p.own_extensions.contains(&e));
                if direct && !own {
                    None
                } else if own {
                    Some(ClashKind::Is)
                } else {
                    Some(ClashKind::Inside)
                }
            }
            _ => Some(ClashKind::Inside),
        };
    }
    if o.role == Role::Replaced && p.resolved.starts_with(&o.resolved) {
        // What a replaced directory's own later files are is checked from their side.
        return (p.role != Role::After).then_some(ClashKind::Holds);
    }
    None
}

/// `p` as the file system resolves it: absolute, every existing prefix canonicalised
/// (symlinks followed, in order, as the kernel does), the rest taken lexically.
pub fn resolve(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        match std::env::current_dir() {
            Ok(d) => d.join(p),
            Err(_) => p.to_path_buf(),
        }
    };
    let mut cur = PathBuf::new();
    // Once a component does not exist, nothing below it does: no more symlinks to follow.
    let mut exists = true;
    for c in abs.components() {
        match c {
            Component::Prefix(_) | Component::RootDir => cur.push(c.as_os_str()),
            Component::CurDir => {}
            Component::ParentDir => {
                cur.pop();
            }
            Component::Normal(n) => {
                cur.push(n);
                if exists {
                    match fs::canonicalize(&cur) {
                        Ok(c) => cur = c,
                        Err(_) => exists = false,
                    }
                }
            }
        }
    }
    cur
}

#[cfg(unix)]
fn file_id(p: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn file_id(_: &Path) -> Option<(u64, u64)> {
    None
}
