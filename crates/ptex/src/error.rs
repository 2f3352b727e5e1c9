//! The Ptex layer's one error type: every failure names the file, the face where there is
//! one, and what is wrong, in one line.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

#[derive(Debug)]
pub enum ErrorKind {
    /// The file could not be opened, read or written.
    Io(io::Error),
    /// The file's content is not a valid Ptex file (or not one this reader supports).
    Format(String),
    /// The caller asked for something the file cannot give (face out of range, enlargement,
    /// inconsistent writer input, ...).
    Usage(String),
}

#[derive(Debug)]
pub struct PtexError {
    pub path: PathBuf,
    pub face: Option<usize>,
    pub kind: ErrorKind,
}

impl PtexError {
    pub fn io(path: &Path, e: io::Error) -> Self {
        Self {
            path: path.to_path_buf(),
            face: None,
            kind: ErrorKind::Io(e),
        }
    }
    pub fn format(path: &Path, msg: impl Into<String>) -> Self {
        Self {
            path: path.to_path_buf(),
            face: None,
            kind: ErrorKind::Format(msg.into()),
        }
    }
    pub fn usage(path: &Path, msg: impl Into<String>) -> Self {
        Self {
            path: path.to_path_buf(),
            face: None,
            kind: ErrorKind::Usage(msg.into()),
        }
    }
    /// Attaches the face the error is about.
    pub fn at_face(mut self, face: usize) -> Self {
        self.face = Some(face);
        self
    }
    /// True for bad file content (as opposed to I/O or caller errors).
    pub fn is_format(&self) -> bool {
        matches!(self.kind, ErrorKind::Format(_))
    }
}

impl fmt::Display for PtexError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: ", self.path.display())?;
        if let Some(face) = self.face {
            write!(f, "face {face}: ")?;
        }
        match &self.kind {
            ErrorKind::Io(e) => write!(f, "{e}"),
            ErrorKind::Format(m) | ErrorKind::Usage(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for PtexError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            ErrorKind::Io(e) => Some(e),
            _ => None,
        }
    }
}

pub type Result<T, E = PtexError> = std::result::Result<T, E>;
