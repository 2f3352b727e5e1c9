//! The **bundle**: one fuzz input that holds several files (a model with its MTL and texture,
//! a faces directory, a converter output directory), and a scratch directory per process to
//! write it into. Plain `std`, so the regression tests of the main workspace include this same
//! file (`testkit::bundle`) to replay kept inputs.
//!
//! A bundle is a head (free bytes the target reads as options) followed by files, each
//! introduced by the marker [`MARK`], its name and a newline:
//!
//! ```text
//! <head bytes>\n%%FILE manifest.json\n<bytes>\n%%FILE faces.bin\n<bytes>...
//! ```
//!
//! No lengths: a mutation inside one file cannot shift the others, and the marker is in every
//! target's dictionary so libFuzzer can add and remove files. Names are sanitised to at most
//! [`MAX_DEPTH`] plain components (`[A-Za-z0-9._-]`, no leading dot), so a bundle can only
//! write inside its scratch directory. [`pack`] is the inverse of [`split`]; the seed
//! generator (`examples/seeds.rs`) uses it.

use std::path::{Path, PathBuf};

/// Separates the files of a bundle.
pub const MARK: &[u8] = b"\n%%FILE ";
/// Longest file name kept (longer ones are cut).
const MAX_NAME: usize = 64;
/// Most path components of a name (`faces/0.png` has 2).
pub const MAX_DEPTH: usize = 2;
/// Most files one bundle may hold (further ones are dropped).
pub const MAX_FILES: usize = 64;

/// A bundle split into its head and its files, in order (a later file of the same name
/// replaces an earlier one when written).
#[derive(Debug)]
pub struct Bundle<'a> {
    pub head: &'a [u8],
    pub files: Vec<(String, &'a [u8])>,
}

impl<'a> Bundle<'a> {
    /// The content of the last file called `name`.
    pub fn file(&self, name: &str) -> Option<&'a [u8]> {
        self.files
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, d)| *d)
    }

    /// Writes every file under `dir` (which must exist and be empty); directories are made as
    /// needed. A name that collides with a directory is skipped.
    pub fn write_to(&self, dir: &Path) {
        for (name, data) in &self.files {
            let path = dir.join(name);
            if let Some(parent) = path.parent() {
                if std::fs::create_dir_all(parent).is_err() {
                    continue;
                }
            }
            let _ = std::fs::write(&path, data);
        }
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// A name as written: plain components only, at most [`MAX_DEPTH`] of them.
pub fn sanitize(raw: &[u8], index: usize) -> String {
    let raw = &raw[..raw.len().min(MAX_NAME)];
    let parts: Vec<String> = raw
        .split(|&b| b == b'/')
        .map(|c| {
            let s: String = c
                .iter()
                .filter(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
                .map(|&b| b as char)
                .collect();
            s.trim_start_matches('.').to_string()
        })
        .filter(|c| !c.is_empty())
        .collect();
    if parts.is_empty() {
        return format!("file{index}");
    }
    let keep = parts.len().min(MAX_DEPTH);
    parts[parts.len() - keep..].join("/")
}

/// Splits a fuzz input into its head and files.
pub fn split(data: &[u8]) -> Bundle<'_> {
    let (head, mut rest) = match find(data, MARK) {
        Some(p) => (&data[..p], Some(&data[p + MARK.len()..])),
        None => (data, None),
    };
    let mut files = Vec::new();
    while let Some(r) = rest {
        let (section, next) = match find(r, MARK) {
            Some(p) => (&r[..p], Some(&r[p + MARK.len()..])),
            None => (r, None),
        };
        rest = next;
        let (name, body) = match section.iter().position(|&b| b == b'\n') {
            Some(p) => (&section[..p], &section[p + 1..]),
            None => (section, &section[section.len()..]),
        };
        if files.len() < MAX_FILES {
            files.push((sanitize(name, files.len()), body));
        }
    }
    Bundle { head, files }
}

/// The bundle of `head` and `files` (names must already be sanitised; content must not
/// contain [`MARK`]).
pub fn pack(head: &[u8], files: &[(&str, &[u8])]) -> Vec<u8> {
    let mut out = head.to_vec();
    for (name, data) in files {
        assert_eq!(
            sanitize(name.as_bytes(), 0),
            *name,
            "unsanitised name {name}"
        );
        assert!(
            find(data, MARK).is_none(),
            "{name} contains the bundle marker"
        );
        out.extend_from_slice(MARK);
        out.extend_from_slice(name.as_bytes());
        out.push(b'\n');
        out.extend_from_slice(data);
    }
    out
}

/// An empty scratch directory for this process and `target`, emptied on every call: on tmpfs
/// (`/dev/shm`) where there is one, else the temp dir; `PTEXPACK_FUZZ_TMP` overrides.
pub fn scratch(target: &str) -> PathBuf {
    let base = std::env::var_os("PTEXPACK_FUZZ_TMP")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            let shm = Path::new("/dev/shm");
            if shm.is_dir() {
                shm.to_path_buf()
            } else {
                std::env::temp_dir()
            }
        });
    let dir = base.join(format!("ptexpack-fuzz-{target}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory");
    dir
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_split_roundtrip() {
        let b = pack(
            b"opts",
            &[("a.obj", b"v 0 0 0\n"), ("faces/0.png", b"\x89PNG")],
        );
        let s = split(&b);
        assert_eq!(s.head, b"opts");
        assert_eq!(s.files.len(), 2);
        assert_eq!(s.file("a.obj"), Some(&b"v 0 0 0\n"[..]));
        assert_eq!(s.file("faces/0.png"), Some(&b"\x89PNG"[..]));
    }

    #[test]
    fn names_stay_inside() {
        assert_eq!(sanitize(b"../../etc/passwd", 0), "etc/passwd");
        assert_eq!(sanitize(b"/abs/x/y/z", 0), "y/z");
        assert_eq!(sanitize(b"..", 3), "file3");
        assert_eq!(sanitize(b".hidden", 0), "hidden");
    }
}
