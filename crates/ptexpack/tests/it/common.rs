//! Shared helpers of the convert tests: fixture paths, converting into memory, and reading the
//! discard (corner-sampled) level 0 of one face back from the arrays.
#![allow(dead_code)]

use std::path::PathBuf;

use ptexpack::convert::{prepare, Converted};
use ptexpack::encode::{load, ArrayKind, TextureArray};
use ptexpack::settings::{Runtime, Settings};
use testkit::{fixtures, Scratch};

/// A test that reads `shared()` calls this first: `None` (after a line saying the test skips)
/// where the fixtures are missing; a panic instead under CI.
pub fn shared_fixtures(why: &str) -> Option<PathBuf> {
    fixtures::shared_fixtures(why)
}

/// `../shared/fixtures`; see [`shared_fixtures`].
pub fn shared() -> PathBuf {
    fixtures::shared_dir()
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

/// Converts into a scratch directory, then returns the stages' in-memory results with every
/// array's levels replaced by what the written KTX2 file holds (read with the `ktx2` crate,
/// whose header must declare the array's format, size, layers and level count): the tests
/// check the written data.
pub fn run(s: &Settings) -> Converted {
    let mut s = s.clone();
    let stem = s.ptex.file_stem().unwrap().to_string_lossy().to_string();
    let out = Scratch::new(&format!("run-{stem}"));
    s.out_dir = out.to_path_buf();
    ptexpack::convert(&s).unwrap_or_else(|e| panic!("convert: {e}"));
    let mut c = prepare(&s).unwrap_or_else(|e| panic!("convert: {e}"));
    for a in c.encoded.arrays.iter_mut() {
        let bytes = std::fs::read(s.out_dir.join(format!("{}.ktx2", a.name))).unwrap();
        let r = ktx2::Reader::new(&bytes[..]).expect("ktx2 parses");
        let h = r.header();
        assert_eq!(
            h.format,
            ktx2::Format::new(vk_format(a.format)),
            "{}",
            a.name
        );
        assert_eq!(
            (h.pixel_width, h.pixel_height),
            (a.width, a.height),
            "{}",
            a.name
        );
        assert_eq!(h.layer_count.max(1), a.layers, "{}", a.name);
        assert_eq!(h.level_count as usize, a.levels.len(), "{}", a.name);
        let levels: Vec<Vec<u8>> = r.levels().map(|l| l.data.to_vec()).collect();
        assert_eq!(levels, a.levels, "{}: file and memory differ", a.name);
        a.levels = levels;
    }
    let _ = std::fs::remove_dir_all(&s.out_dir);
    c
}

pub fn vk_format(f: ptexpack::plan::TexelFormat) -> u32 {
    use ptexpack::plan::TexelFormat as T;
    match f {
        T::R8Unorm => 9,
        T::Rgba8Unorm => 37,
        T::Rgba8Srgb => 43,
        T::Rgba16Float => 97,
        T::Rgba32Float => 109,
        T::Rg8Unorm => 16,
        T::Rg16Float => 83,
        T::Rg32Float => 103,
        T::Rgba16Unorm => 91,
        T::Bc1Unorm => 133,
        T::Bc1Srgb => 134,
        T::Bc4Unorm => 139,
        T::Bc5Unorm => 141,
        T::Bc6hUfloat => 143,
        T::Bc7Unorm => 145,
        T::Bc7Srgb => 146,
    }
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

use mesh::Mesh;
use ptex::format::{DataType, MeshType, Res};
use ptex::write::TextureSpec;

pub fn bilerp(c: &[[f32; 3]; 4], u: f64, v: f64) -> [f64; 3] {
    let mut p = [0f64; 3];
    for (k, pk) in p.iter_mut().enumerate() {
        let (a, b, cc, d) = (
            c[0][k] as f64,
            c[1][k] as f64,
            c[2][k] as f64,
            c[3][k] as f64,
        );
        let bottom = a + (b - a) * u;
        let top = d + (cc - d) * u;
        *pk = bottom + (top - bottom) * v;
    }
    p
}

/// Writes `mesh` with per-face resolutions `res` as an f32 RGB .ptx whose texels are the
/// area averages (4×4 Gauss-Legendre per texel) of `f(face, uv, 3-D point)`; returns its path.
pub fn write_baked(
    dir: &std::path::Path,
    mesh: &Mesh,
    res: &[Res],
    f: &dyn Fn(usize, [f64; 2], [f64; 3]) -> [f64; 3],
) -> PathBuf {
    let g = [
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
    ];
    let path = dir.join("baked.ptx");
    let mut spec = TextureSpec::new(MeshType::Quad, DataType::F32, 3);
    spec.mipmaps = false;
    testkit::source::write_ptx(&path, mesh, &spec, &|fi| res[fi], &|t, data| {
        let (i, j, w, h) = (t.i, t.j, t.w, t.h);
        let mut acc = [0f64; 3];
        for &(x, wx) in &g {
            for &(y, wy) in &g {
                let u = (i as f64 + 0.5 + 0.5 * x) / w as f64;
                let v = (j as f64 + 0.5 + 0.5 * y) / h as f64;
                let val = f(t.face, [u, v], bilerp(t.corners, u, v));
                for c in 0..3 {
                    acc[c] += val[c] * wx * wy * 0.25;
                }
            }
        }
        for a in acc {
            data.extend_from_slice(&(a as f32).to_le_bytes());
        }
    });
    path
}

/// Small deterministic noise in [−1, 1] (a hash of the texel), so that the blocks hold
/// something like real paint rather than a pure gradient.
fn noise(f: usize, i: usize, j: usize, c: usize) -> f32 {
    let mut z = (f as u64) << 48 ^ (i as u64) << 32 ^ (j as u64) << 16 ^ c as u64;
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) % 2001) as f32 / 1000.0 - 1.0
}

/// `dir/mixed{channels}.ptx`: a 3 × 2 grid of 8-bit faces (`channels` 3, RGB, or 1, grey) at
/// the resolutions `res` (log2, by face), painted with `synth::paint` at each texel's point
/// of the plane plus ±3 steps of noise.
pub fn write_mixed_grid(dir: &std::path::Path, channels: usize, res: [(i8, i8); 6]) -> PathBuf {
    use ptex::format::{DataType, MeshType, Res};
    use ptex::write::TextureSpec;
    let mesh = ptexpack::input::synth::grid_mesh(6).expect("grid");
    let path = dir.join(format!("mixed{channels}.ptx"));
    let mut spec = TextureSpec::new(MeshType::Quad, DataType::U8, channels);
    spec.mipmaps = false;
    let res = |f: usize| Res::new(res[f].0, res[f].1);
    testkit::source::write_ptx(&path, &mesh, &spec, &res, &|t, data| {
        let (f, i, j, w, h) = (t.face, t.i, t.j, t.w, t.h);
        // grid_mesh(6): face f spans [f % 3, f % 3 + 1] × [f / 3, f / 3 + 1] / 3, u along x.
        let (x0, y0) = ((f % 3) as f32, (f / 3) as f32);
        let p = [
            (x0 + (i as f32 + 0.5) / w as f32) / 3.0 * 2.0,
            (y0 + (j as f32 + 0.5) / h as f32) / 3.0 * 2.0,
            0.3,
        ];
        let rgb = ptexpack::input::synth::paint(p);
        for (c, x) in rgb.iter().enumerate().take(channels) {
            let v = x * 255.0 + 3.0 * noise(f, i, j, c);
            data.push(v.round().clamp(0.0, 255.0) as u8);
        }
    });
    path
}
