//! .ptx test assets: [`write_ptx`], the one writer of a .ptx on a mesh's quad faces from a
//! function of the texel (what every test that needs its own source uses), [`write_source`]
//! on it for 8-bit, 16-bit and float RGB sources, and a flat grid of unit quads whose faces
//! start their vertex lists at different corners (so that neighbours meet in every rotation
//! of §3.2).

use std::path::{Path, PathBuf};

use mesh::{Mesh, Topology};
use ptex::format::{DataType, MeshType, Res};
use ptex::write::{write_ptex, FaceInput, TextureSpec};

/// One texel to fill: column `i` and row `j` (row 0 is v = 0) of face `face`, which is
/// `w × h` texels, and that face's corner positions (uv (0,0), (1,0), (1,1), (0,1)).
#[derive(Debug, Clone, Copy)]
pub struct Texel<'a> {
    pub face: usize,
    pub i: usize,
    pub j: usize,
    pub w: usize,
    pub h: usize,
    pub corners: &'a [[f32; 3]; 4],
}

impl Texel<'_> {
    /// The texel centre's (u, v).
    pub fn uv(&self) -> [f64; 2] {
        [
            (self.i as f64 + 0.5) / self.w as f64,
            (self.j as f64 + 0.5) / self.h as f64,
        ]
    }
}

/// Writes `path`: `mesh`'s quad-mesh Ptex faces (adjacency from the mesh, the mesh in the meta
/// data) as `spec` describes them, face f at resolution `res(f)`, each texel's values (`spec`'s
/// data type and channel count, little-endian) appended by `texel` in row order, v = 0 first.
/// Panics on a mesh without quad topology or a failed write.
pub fn write_ptx(
    path: &Path,
    mesh: &Mesh,
    spec: &TextureSpec,
    res: &dyn Fn(usize) -> Res,
    texel: &dyn Fn(&Texel<'_>, &mut Vec<u8>),
) {
    let topo = Topology::quad(mesh).expect("topology");
    let inputs: Vec<FaceInput> = topo
        .faces
        .iter()
        .enumerate()
        .map(|(fi, face)| {
            let mut info = face.info;
            info.res = res(fi);
            let (w, h) = (info.res.u(), info.res.v());
            let mut data = Vec::new();
            for j in 0..h {
                for i in 0..w {
                    let t = Texel {
                        face: fi,
                        i,
                        j,
                        w,
                        h,
                        corners: &face.corners,
                    };
                    texel(&t, &mut data);
                }
            }
            FaceInput::texels(info, data)
        })
        .collect();
    write_ptex(path, spec, &inputs, &mesh.ptex_meta()).expect("write .ptx");
}

/// A `w × h` grid of quads over [0, w/h'] × [0, 1]-ish (side 1/max(w, h)) in z = 0; face
/// f = x + w·y lists its vertices counter-clockwise starting at corner `rot(f)` of
/// (bottom-left, bottom-right, top-right, top-left).
pub fn rotated_grid(w: usize, h: usize, rot: &dyn Fn(usize) -> usize) -> Mesh {
    let s = 1.0 / w.max(h) as f32;
    let mut positions = Vec::new();
    for y in 0..=h {
        for x in 0..=w {
            positions.push([x as f32 * s, y as f32 * s, 0.0]);
        }
    }
    let vid = |x: usize, y: usize| (y * (w + 1) + x) as u32;
    let polygons: Vec<Vec<u32>> = (0..w * h)
        .map(|f| {
            let (x, y) = (f % w, f / w);
            let ccw = [vid(x, y), vid(x + 1, y), vid(x + 1, y + 1), vid(x, y + 1)];
            (0..4).map(|k| ccw[(k + rot(f)) % 4]).collect()
        })
        .collect();
    Mesh::from_polygons(positions, &polygons).expect("grid mesh")
}

/// The bilinear map of a face's corners, extended linearly outside [0, 1]².
pub fn point(c: &[[f32; 3]; 4], u: f64, v: f64) -> [f64; 3] {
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

/// The value of a texel: `(face, i, j, uv of the texel centre, 3-D point there)` → RGB.
pub type TexelFn<'a> = dyn Fn(usize, usize, usize, [f64; 2], [f64; 3]) -> [f64; 3] + 'a;

/// Writes `mesh` as an RGB .ptx of data type `dt` (U8, U16: values in [0, 1] scaled and
/// rounded; F32 as they are) with face f at resolution `res[f]`, texel (i, j) = `f(...)` at
/// its centre; returns the path `dir/name`.
pub fn write_source(
    dir: &Path,
    name: &str,
    mesh: &Mesh,
    res: &[Res],
    dt: DataType,
    f: &TexelFn<'_>,
) -> PathBuf {
    let path = dir.join(name);
    let mut spec = TextureSpec::new(MeshType::Quad, dt, 3);
    spec.mipmaps = false;
    write_ptx(&path, mesh, &spec, &|fi| res[fi], &|t, data| {
        let uv = t.uv();
        for x in f(t.face, t.i, t.j, uv, point(t.corners, uv[0], uv[1])) {
            match dt {
                DataType::U8 => data.push((x.clamp(0.0, 1.0) * 255.0).round() as u8),
                DataType::U16 => data.extend_from_slice(
                    &((x.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes(),
                ),
                DataType::F32 => data.extend_from_slice(&(x as f32).to_le_bytes()),
                DataType::Half => panic!("write_source: no half sources here"),
            }
        }
    });
    path
}

/// Deterministic noise in [−1, 1] per (face, i, j, channel): an integer hash, no RNG state.
pub fn noise(f: usize, i: usize, j: usize, c: usize) -> f64 {
    let mut h = (f as u32).wrapping_mul(0x9E37_79B1)
        ^ (i as u32).wrapping_mul(0x85EB_CA77)
        ^ (j as u32).wrapping_mul(0xC2B2_AE3D)
        ^ (c as u32).wrapping_mul(0x27D4_EB2F);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    h as f64 / u32::MAX as f64 * 2.0 - 1.0
}

/// The every-class asset: an 8 × 8 grid of unit quads (rotated vertex lists, so neighbours
/// meet in every rotation), face f = x + 8y at 2^x × 2^y texels — one face in each (ulog2,
/// vlog2) of 0..7 × 0..7, 64 resolution classes — as an RGBA8 .ptx with alpha (0.35..1, never
/// 0, so every face is seen) and a smooth colour of position, so the runtimes' errors show
/// the filtering, not the signal. Returns `dir/classes64.ptx` (the mesh in its meta data).
pub fn write_class_grid(dir: &Path) -> PathBuf {
    let mesh = rotated_grid(8, 8, &|f| (f * 3 + f / 8) % 4);
    let path = dir.join("classes64.ptx");
    let mut spec = TextureSpec::new(MeshType::Quad, DataType::U8, 4);
    spec.alpha_channel = Some(3);
    spec.mipmaps = false;
    let res = |f: usize| Res::new((f % 8) as i8, (f / 8) as i8);
    write_ptx(&path, &mesh, &spec, &res, &|t, data| {
        let uv = t.uv();
        let p = point(t.corners, uv[0], uv[1]);
        let c = [
            0.5 + 0.4 * (6.0 * p[0]).sin(),
            0.5 + 0.4 * (5.0 * p[1] + 1.0).cos(),
            0.5 + 0.4 * (4.0 * (p[0] + p[1])).sin(),
            0.675 + 0.325 * (7.0 * p[0] - 3.0 * p[1]).sin(),
        ];
        data.extend(c.iter().map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8));
    });
    path
}
