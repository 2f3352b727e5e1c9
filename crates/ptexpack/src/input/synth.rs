//! Synthetic inputs made by code: the benchmark grid, the long-strip asset and the project's example asset
//! (`fixtures/example/`). Meshes go through the same topology stage as user meshes, and
//! textures through the project's .ptx writer, so these are real assets on disk.

use std::path::Path;

use rayon::prelude::*;

use mesh::{Mesh, MeshError, Topology};
use ptex::format::{BorderMode, DataType, EdgeFilterMode, MeshType, Res};
use ptex::write::{self, FaceInput, TextureSpec};
use ptex::PtexError;

/// Smooth paint as a function of the surface point, each channel in [0, 1]. Continuous across
/// faces, so seams in a rendering are the renderer's, not the asset's.
pub fn paint(p: [f32; 3]) -> [f32; 3] {
    let [x, y, z] = p;
    [
        0.5 + 0.4 * (3.1 * x + 1.7 * y + 0.3).sin() * (2.3 * z - 0.4).cos(),
        0.5 + 0.4 * (4.3 * y - 2.1 * z + 1.1 + 0.7 * x).sin(),
        0.5 + 0.4 * (2.9 * z + 1.3 * x - 0.6 * y + 2.0).sin(),
    ]
}

/// Deterministic per-texel noise in [−1, 1] (a 32-bit integer hash; no RNG state).
fn noise(face: u32, i: u32, j: u32, c: u32) -> f32 {
    let mut h = face.wrapping_mul(0x9E37_79B1)
        ^ i.wrapping_mul(0x85EB_CA77)
        ^ j.wrapping_mul(0xC2B2_AE3D)
        ^ c.wrapping_mul(0x27D4_EB2F);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    (h as f32 / u32::MAX as f32) * 2.0 - 1.0
}

fn bilerp(c: &[[f32; 3]; 4], u: f32, v: f32) -> [f32; 3] {
    let mut p = [0f32; 3];
    for (k, pk) in p.iter_mut().enumerate() {
        let bottom = c[0][k] + (c[1][k] - c[0][k]) * u;
        let top = c[3][k] + (c[2][k] - c[3][k]) * u;
        *pk = bottom + (top - bottom) * v;
    }
    p
}

/// RGB8 texels of one face: paint at texel centres, plus `noise_amp` (in 8-bit units) of noise.
fn paint_face(face: u32, corners: &[[f32; 3]; 4], res: Res, noise_amp: f32) -> Vec<u8> {
    let (w, h) = (res.u(), res.v());
    let mut out = Vec::with_capacity(w * h * 3);
    for j in 0..h {
        for i in 0..w {
            let u = (i as f32 + 0.5) / w as f32;
            let v = (j as f32 + 0.5) / h as f32;
            let c = paint(bilerp(corners, u, v));
            for (k, ck) in c.iter().enumerate() {
                let n = noise_amp * noise(face, i as u32, j as u32, k as u32);
                out.push((ck * 255.0 + n + 0.5).clamp(0.0, 255.0) as u8);
            }
        }
    }
    out
}

/// Writer input for every face of `topo`: painted texels at the resolution `res_of(face)`.
fn paint_faces(
    topo: &Topology,
    res_of: impl Fn(usize) -> Res,
    noise_amp: f32,
) -> Vec<FaceInput<'static>> {
    topo.faces
        .iter()
        .enumerate()
        .map(|(f, face)| {
            let mut info = face.info;
            info.res = res_of(f);
            FaceInput::texels(
                info,
                paint_face(f as u32, &face.corners, info.res, noise_amp),
            )
        })
        .collect()
}

fn rgb8_spec() -> TextureSpec {
    TextureSpec {
        mesh_type: MeshType::Quad,
        data_type: DataType::U8,
        nchannels: 3,
        alpha_channel: None,
        u_border: BorderMode::Clamp,
        v_border: BorderMode::Clamp,
        edge_filter: EdgeFilterMode::None,
        mipmaps: true,
    }
}

/// A near-square grid of `n` unit quads in the z = 0 plane (the last row may be partial).
pub fn grid_mesh(n: usize) -> Result<Mesh, MeshError> {
    let w = (n as f64).sqrt().ceil().max(1.0) as usize;
    let rows = n.div_ceil(w);
    let mut positions = Vec::with_capacity((w + 1) * (rows + 1));
    for y in 0..=rows {
        for x in 0..=w {
            positions.push([x as f32 / w as f32, y as f32 / w as f32, 0.0]);
        }
    }
    let vid = |x: usize, y: usize| (y * (w + 1) + x) as u32;
    let polygons: Vec<Vec<u32>> = (0..n)
        .map(|f| {
            let (x, y) = (f % w, f / w);
            vec![vid(x, y), vid(x + 1, y), vid(x + 1, y + 1), vid(x, y + 1)]
        })
        .collect();
    Mesh::from_polygons(positions, &polygons)
}

/// Writes the benchmark grid asset; returns the file size.
pub fn write_grid_asset(path: &Path, faces: usize, res: usize) -> Result<u64, PtexError> {
    let bad = |e: MeshError| PtexError::usage(path, format!("benchmark mesh: {e}"));
    let mesh = grid_mesh(faces).map_err(bad)?;
    let topo = Topology::quad(&mesh).map_err(bad)?;
    let l = res.trailing_zeros() as i8;
    let inputs = paint_faces(&topo, |_| Res::new(l, l), 6.0);
    write::write_ptex(path, &rgb8_spec(), &inputs, &mesh.ptex_meta())?;
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|e| PtexError::io(path, e))
}

/// The resolution of face `f` of the mixed benchmark asset: each side 2^4 to 2^8 texels
/// (weights 25, 30, 25, 12, 8 %: a mean of about 4,300 texels, as painted assets have many
/// small faces and few large ones), the longer side at most 8× the shorter.
fn mixed_res(f: u32) -> Res {
    let side = |c: u32| {
        let x = (noise(f, 0x5eed, 0, c) + 1.0) * 0.5;
        match x {
            x if x < 0.25 => 4,
            x if x < 0.55 => 5,
            x if x < 0.80 => 6,
            x if x < 0.92 => 7,
            _ => 8,
        }
    };
    let (u, v) = (side(0), side(1));
    let (u, v) = if u > v + 3 {
        (v + 3, v)
    } else if v > u + 3 {
        (u, u + 3)
    } else {
        (u, v)
    };
    Res::new(u, v)
}

/// What kind of face `f` of the mixed asset is: 1 in 32 one constant colour, 1 in 8 (of the
/// rest) with a varying alpha, the rest opaque paint.
fn mixed_kind(f: u32) -> u32 {
    let x = (noise(f, 0xa1fa, 1, 0) + 1.0) * 0.5;
    if x < 1.0 / 32.0 {
        0
    } else if x < 1.0 / 32.0 + 1.0 / 8.0 {
        1
    } else {
        2
    }
}

/// RGBA8 texels of face `f` of the mixed asset (paint with noise; alpha per [`mixed_kind`]).
fn mixed_face(f: u32, corners: &[[f32; 3]; 4], res: Res) -> Vec<u8> {
    let rgb = paint_face(f, corners, res, 6.0);
    let (w, h) = (res.u(), res.v());
    let kind = mixed_kind(f);
    let mut out = Vec::with_capacity(w * h * 4);
    for (t, px) in rgb.chunks_exact(3).enumerate() {
        if kind == 0 {
            out.extend_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
            continue;
        }
        out.extend_from_slice(px);
        let a = if kind == 1 {
            let (u, v) = ((t % w) as f32 / w as f32, (t / w) as f32 / h as f32);
            0.65 + 0.35 * (6.0 * u + 4.0 * v + f as f32).sin()
        } else {
            1.0
        };
        out.push((a * 255.0 + 0.5) as u8);
    }
    out
}

/// Writes the mixed benchmark asset: `faces` unit quads on a near-square grid, RGBA8, each
/// face's resolution and kind from its index ([`mixed_res`], [`mixed_kind`]). 65,536 faces
/// hold about 1.1 GB of texels, as a production asset does. Returns the file size.
pub fn write_mixed_asset(path: &Path, faces: usize) -> Result<u64, PtexError> {
    let bad = |e: MeshError| PtexError::usage(path, format!("benchmark mesh: {e}"));
    let mesh = grid_mesh(faces).map_err(bad)?;
    let topo = Topology::quad(&mesh).map_err(bad)?;
    let inputs: Vec<FaceInput<'static>> = topo
        .faces
        .par_iter()
        .enumerate()
        .map(|(f, face)| {
            let mut info = face.info;
            info.res = mixed_res(f as u32);
            FaceInput::texels(info, mixed_face(f as u32, &face.corners, info.res))
        })
        .collect();
    let spec = TextureSpec {
        nchannels: 4,
        alpha_channel: Some(3),
        ..rgb8_spec()
    };
    write::write_ptex(path, &spec, &inputs, &mesh.ptex_meta())?;
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|e| PtexError::io(path, e))
}

/// The long-strip asset: two unit quads side by side, face 0 of 2^`log2` × 1 texels beside
/// face 1 of 1 × 2^`log2`, so that each of face 1's 2^`log2` ghost cells along the shared edge
/// reaches across the whole length of face 0 (the worst case of the boundary area averages).
/// Returns the file size.
pub fn write_strip_asset(path: &Path, log2: i8) -> Result<u64, PtexError> {
    let bad = |e: MeshError| PtexError::usage(path, format!("strip mesh: {e}"));
    let mesh = grid_mesh(2).map_err(bad)?;
    let topo = Topology::quad(&mesh).map_err(bad)?;
    let res = [Res::new(log2, 0), Res::new(0, log2)];
    let inputs = paint_faces(&topo, |f| res[f], 6.0);
    write::write_ptex(path, &rgb8_spec(), &inputs, &mesh.ptex_meta())?;
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|e| PtexError::io(path, e))
}

/// The example asset: a unit cube whose faces have mixed resolutions (8×8 up to 64×32, one
/// non-square) and vertex orders rotated per face, so neighbours meet with every rotation.
pub fn example_cube() -> Result<(Mesh, Vec<Res>), MeshError> {
    let positions = vec![
        [-0.5, -0.5, -0.5],
        [0.5, -0.5, -0.5],
        [0.5, 0.5, -0.5],
        [-0.5, 0.5, -0.5],
        [-0.5, -0.5, 0.5],
        [0.5, -0.5, 0.5],
        [0.5, 0.5, 0.5],
        [-0.5, 0.5, 0.5],
    ];
    // Counter-clockwise seen from outside; start vertices rotated so face frames differ.
    let polygons = [
        vec![0, 3, 2, 1], // -z
        vec![5, 6, 7, 4], // +z
        vec![0, 1, 5, 4], // -y
        vec![6, 2, 3, 7], // +y
        vec![7, 3, 0, 4], // -x
        vec![2, 6, 5, 1], // +x
    ];
    let res = vec![
        Res::new(3, 3),
        Res::new(4, 4),
        Res::new(5, 4),
        Res::new(4, 5),
        Res::new(6, 5),
        Res::new(3, 4),
    ];
    Ok((Mesh::from_polygons(positions, &polygons)?, res))
}

/// Writes `cube.obj` and `cube.ptx` of the example asset into `dir`.
pub fn write_example(dir: &Path) -> Result<(), PtexError> {
    let bad = |e: MeshError| PtexError::usage(dir, format!("example mesh: {e}"));
    let (mesh, res) = example_cube().map_err(bad)?;
    let topo = Topology::quad(&mesh).map_err(bad)?;
    let inputs = paint_faces(&topo, |f| res[f], 0.0);
    let obj = dir.join("cube.obj");
    let text = mesh::obj::to_obj_text(&mesh, "ptexpack example asset: unit cube, Ptex face i = polygon i (made by `cargo run --example make_fixtures`)");
    ptex::write_atomic(&obj, text.as_bytes(), false).map_err(|e| PtexError::io(&obj, e))?;
    write::write_ptex(
        &dir.join("cube.ptx"),
        &rgb8_spec(),
        &inputs,
        &mesh.ptex_meta(),
    )
}
