//! Shared helpers of the convert tests: fixture paths, converting into memory, and reading the
//! discard (corner-sampled) level 0 of one face back from the arrays.
#![allow(dead_code)]

use std::path::PathBuf;

use ptexpack::convert::{prepare, Converted};
use ptexpack::encode::{load, ArrayKind, TextureArray};
use ptexpack::settings::{Runtime, Settings};

pub fn shared() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures")
}

pub fn have_shared() -> bool {
    shared().is_dir()
}

pub fn generated(name: &str) -> PathBuf {
    shared().join("ptex/generated").join(name)
}

pub fn disney(dir: &str, name: &str) -> PathBuf {
    shared().join("ptex/disney").join(dir).join(name)
}

pub fn settings(mesh: Option<PathBuf>, ptx: PathBuf, runtimes: &[Runtime]) -> Settings {
    let mut s = Settings::new(mesh, ptx, std::env::temp_dir().join("ptexpack-unused"));
    s.runtimes = runtimes.to_vec();
    s
}

pub fn run(s: &Settings) -> Converted {
    prepare(s).unwrap_or_else(|e| panic!("convert: {e}"))
}

/// Level `l` of face `f` in the array of `kind`: (width, height, texels as f32, raw bytes per
/// texel).
pub struct FaceImage {
    pub w: usize,
    pub h: usize,
    pub px: Vec<[f32; 4]>,
    pub raw: Vec<Vec<u8>>,
}

impl FaceImage {
    pub fn at(&self, x: usize, y: usize) -> [f32; 4] {
        self.px[y * self.w + x]
    }
    pub fn raw_at(&self, x: usize, y: usize) -> &[u8] {
        &self.raw[y * self.w + x]
    }
}

pub fn array_of(c: &Converted, kind: ArrayKind, f: usize) -> &TextureArray {
    let class = c.plan.faces[f].class;
    c.encoded
        .arrays_of(kind)
        .find(|a| a.class == Some(class))
        .expect("array of the face's class")
}

pub fn face_image(c: &Converted, kind: ArrayKind, f: usize, l: usize) -> FaceImage {
    let a = array_of(c, kind, f);
    let slice = c.plan.faces[f].slice as usize;
    let (w, h) = a.level_dims(l);
    let b = a.format.bytes();
    let base = slice * w * h * b;
    let bytes = &a.levels[l][base..base + w * h * b];
    FaceImage {
        w,
        h,
        px: bytes.chunks_exact(b).map(|t| load(a.format, t)).collect(),
        raw: bytes.chunks_exact(b).map(|t| t.to_vec()).collect(),
    }
}
