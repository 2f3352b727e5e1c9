//! Pipeline stage **bake** (`ptexpack bake`): a UV-mapped model with a colour texture (OBJ +
//! MTL `map_Kd`, glTF / GLB `baseColorTexture`) → a .ptx whose faces are the model's Ptex faces,
//! each texel the area average of the texture over the texel's footprint mapped through the
//! face's texture coordinates.
//!
//! * Faces: glTF triangles go through quad recovery ([`mesh::quads`]) first; then the
//!   quad-mesh Ptex faces of [`Topology`] (a quad is a face; an N-gon, N ≠ 4 — an unpaired
//!   triangle — N subfaces). A face's uv frame is its corners' texture coordinates, bilinearly
//!   interpolated; a subface's corners are the polygon corner, the two edge midpoints and the
//!   centroid, in texture space as [`Topology`] takes them in 3-D.
//! * Resolution: `--res N` gives every face N×N. Otherwise texel density D (default 1): each
//!   side of a face gets the next power of two ≥ D × the longer of its two edges of that
//!   direction measured in source pixels (so D = 1 keeps the source's pixel pitch), clamped to
//!   [1, 2^[`MAX_LOG2`]].
//! * Texels: K×K sample points per texel on a regular grid in the face's (u, v), each a
//!   bilinear lookup in the source (pixel centres at (i + ½) / W, the material's wrap mode per
//!   axis, glTF's default repeat), weighted by the Jacobian of the face's uv → texture map at
//!   that point, so the mean is the area average over the footprint in the texture, also where
//!   the map is not affine. Colour is averaged as linear light: the source is sRGB-encoded (glTF
//!   base colour by definition, OBJ `map_Kd` by convention) and decoded with the EOTF first;
//!   alpha is linear.
//! * Stored: `uint8` (default) re-encodes colour with the sRGB OETF, as the source declares it
//!   (convert the result with `--color-space srgb`); `float32` stores linear values. RGBA when
//!   some texture used has alpha, else RGB. The file carries the standard mesh meta keys of the
//!   (recovered) polygons, so `convert OUT.ptx` needs no mesh.
//!
//! Everything is checked before any texel is baked (texture coordinates on every corner, a
//! colour texture on every material used, every image readable), errors naming the model or
//! image file and the face; the .ptx is written atomically. Output is deterministic: each face
//! is baked alone, in a fixed order of f64 sums.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use mesh::{self, quads, ImageSource, MeshError, Topology, Wrap};
use ptex::format::{DataType, MeshType, Res};
use ptex::write::{write_ptex, FaceInput, TextureSpec};
use ptex::PtexError;

/// Largest face side: 2^12 texels.
pub const MAX_LOG2: i8 = 12;
/// Largest total of texels one bake may make (a guard against a density or a UV layout that
/// would ask for more memory than any texture should take).
pub const MAX_TEXELS: u64 = 1 << 28;
/// Largest samples per axis (`--samples`).
pub const MAX_SAMPLES: u32 = 16;

/// How large each face is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Resolution {
    /// Texels per source pixel along each face edge (see the module comment).
    Density(f64),
    /// Every face 2^log2 × 2^log2.
    Fixed { log2: i8 },
}

/// What the texels are stored as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// 8-bit, colour sRGB-encoded (as the source), alpha linear.
    Srgb8,
    /// 32-bit float, linear.
    Linear32,
}

/// Options of [`bake`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BakeOptions {
    pub resolution: Resolution,
    /// Sample points per texel and axis (K in K×K), 1..=[`MAX_SAMPLES`].
    pub samples: u32,
    pub storage: Storage,
    /// Most texels the bake may make, all faces together ([`MAX_TEXELS`] by default): checked
    /// face by face before anything is baked, so a caller with less memory to give sets less.
    pub max_texels: u64,
}

/// Largest texels per source pixel (`--texel-density`).
pub const MAX_DENSITY: f64 = 64.0;

impl BakeOptions {
    /// The options `bake`'s flags ask for, checked; an error names the flag (a usage error):
    /// every face `res` × `res` (a power of two from 1 to 2^[`MAX_LOG2`]), else `density`
    /// texels per source pixel (over 0, at most [`MAX_DENSITY`]; default 1); `samples` per
    /// texel axis (1 to [`MAX_SAMPLES`]); `data_type` uint8 (colour sRGB-encoded as the
    /// source) or float32 (linear).
    pub fn from_flags(
        res: Option<u32>,
        density: Option<f64>,
        samples: u32,
        data_type: format::DataType,
    ) -> Result<Self, String> {
        let resolution = match (res, density) {
            (Some(n), _) => {
                if !n.is_power_of_two() || n > 1 << MAX_LOG2 {
                    return Err(format!(
                        "--res {n}: give a power of two from 1 to {}",
                        1u32 << MAX_LOG2
                    ));
                }
                Resolution::Fixed {
                    log2: n.trailing_zeros() as i8,
                }
            }
            (None, Some(d)) if !(d.is_finite() && d > 0.0 && d <= MAX_DENSITY) => {
                return Err(format!(
                    "--texel-density {d}: give a number over 0, at most {MAX_DENSITY}"
                ));
            }
            (None, d) => Resolution::Density(d.unwrap_or(1.0)),
        };
        if !(1..=MAX_SAMPLES).contains(&samples) {
            return Err(format!("--samples {samples}: give 1 to {MAX_SAMPLES}"));
        }
        let storage = match data_type {
            format::DataType::Uint8 => Storage::Srgb8,
            format::DataType::Float32 => Storage::Linear32,
            t => return Err(format!("--data-type {t}: bake writes uint8 or float32")),
        };
        Ok(Self {
            resolution,
            samples,
            storage,
            max_texels: MAX_TEXELS,
        })
    }
}

impl Default for BakeOptions {
    fn default() -> Self {
        Self {
            resolution: Resolution::Density(1.0),
            samples: 4,
            storage: Storage::Srgb8,
            max_texels: MAX_TEXELS,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// Bad content: the file and what is wrong with it (face named).
    #[error("{}: {what}", path.display())]
    Bad { path: PathBuf, what: String },
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Ptex(#[from] PtexError),
}

fn bad(path: &Path, what: impl Into<String>) -> BakeError {
    BakeError::Bad {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// What [`bake`] did.
#[derive(Debug, Clone)]
pub struct BakeReport {
    pub faces: usize,
    /// Quads recovered from triangle pairs (glTF).
    pub recovered_quads: usize,
    /// Polygons that became subfaces (not quads).
    pub subface_polygons: usize,
    pub texels: u64,
    pub spec: TextureSpec,
    pub bytes: u64,
}

/// A decoded source image: linear RGBA, row 0 = the image's top row.
pub struct SourceImage {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<[f32; 4]>,
    pub has_alpha: bool,
}

fn wrap_index(i: i64, n: usize, mode: Wrap) -> usize {
    let n = n as i64;
    match mode {
        Wrap::Repeat => i.rem_euclid(n) as usize,
        Wrap::Clamp => i.clamp(0, n - 1) as usize,
        Wrap::Mirror => {
            let p = i.rem_euclid(2 * n);
            (if p < n { p } else { 2 * n - 1 - p }) as usize
        }
    }
}

impl SourceImage {
    /// Decodes an image (PNG, JPEG) and takes its colour channels from sRGB to linear.
    pub fn decode(bytes: &[u8]) -> Result<Self, String> {
        let img = image::load_from_memory(bytes).map_err(|e| e.to_string())?;
        let (width, height) = (img.width() as usize, img.height() as usize);
        if width == 0 || height == 0 {
            return Err("the image is empty".into());
        }
        let has_alpha = img.color().has_alpha();
        let eight_bit = img.color().bytes_per_pixel() == img.color().channel_count();
        let texels = if eight_bit {
            let dec = &format::srgb::tables().decode;
            img.to_rgba8()
                .pixels()
                .map(|p| {
                    [
                        dec[p[0] as usize],
                        dec[p[1] as usize],
                        dec[p[2] as usize],
                        p[3] as f32 / 255.0,
                    ]
                })
                .collect()
        } else {
            let e = |c: f32| format::srgb::eotf(c as f64) as f32;
            img.to_rgba32f()
                .pixels()
                .map(|p| [e(p[0]), e(p[1]), e(p[2]), p[3]])
                .collect()
        };
        Ok(Self {
            width,
            height,
            texels,
            has_alpha,
        })
    }

    /// Bilinear lookup at pixel coordinates (x, y) (pixel i covers [i, i + 1)), wrapped.
    pub fn bilinear(&self, x: f64, y: f64, wrap: [Wrap; 2]) -> [f64; 4] {
        let (fx, fy) = (x - 0.5, y - 0.5);
        let (x0, y0) = (fx.floor(), fy.floor());
        let (ax, ay) = (fx - x0, fy - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let xs = [
            wrap_index(x0, self.width, wrap[0]),
            wrap_index(x0.saturating_add(1), self.width, wrap[0]),
        ];
        let ys = [
            wrap_index(y0, self.height, wrap[1]),
            wrap_index(y0.saturating_add(1), self.height, wrap[1]),
        ];
        let mut out = [0.0f64; 4];
        for (j, &yy) in ys.iter().enumerate() {
            let wy = if j == 0 { 1.0 - ay } else { ay };
            for (i, &xx) in xs.iter().enumerate() {
                let w = wy * if i == 0 { 1.0 - ax } else { ax };
                let t = self.texels[yy * self.width + xx];
                for c in 0..4 {
                    out[c] += w * t[c] as f64;
                }
            }
        }
        out
    }
}

/// One face's job: its corners in source pixel coordinates ((0,0), (1,0), (1,1), (0,1) of the
/// face's uv frame), its texture and its resolution.
struct FaceJob {
    corners: [[f64; 2]; 4],
    texture: usize,
    res: Res,
}

fn next_log2(len: f64) -> i8 {
    if len.is_nan() || len <= 1.0 {
        return 0;
    }
    // ceil(log2) without float trouble at exact powers of two.
    let mut k = 0i8;
    while k < MAX_LOG2 && ((1u64 << k) as f64) < len {
        k += 1;
    }
    k
}

/// Bakes `model` into `out` (written atomically; nothing is written on any error).
pub fn bake(model: &Path, out: &Path, options: &BakeOptions) -> Result<BakeReport, BakeError> {
    let textured = mesh::load_textured(model)?;
    let (mesh, recovered_quads) = if mesh::is_gltf(model) {
        let r = quads::recover(&textured.mesh, &quads::RecoverOptions::default());
        (r.mesh, r.quads)
    } else {
        (textured.mesh, 0)
    };
    let topo = Topology::quad(&mesh)?;
    if !mesh.has_uvs() {
        return Err(bad(
            model,
            "the mesh has no texture coordinates (bake maps every face through its UVs)",
        ));
    }

    // Textures in first-use order (face order), each read once.
    let mut tex_of_material: BTreeMap<u32, usize> = BTreeMap::new();
    let mut textures: Vec<(SourceImage, [Wrap; 2])> = Vec::new();
    let mut jobs = Vec::with_capacity(topo.face_count());
    let mut total: u64 = 0;
    for (f, face) in topo.faces.iter().enumerate() {
        let p = face.polygon as usize;
        let at = |what: String| bad(model, format!("face {f} (polygon {p}): {what}"));
        let uvs = mesh.polygon_uvs(p);
        let mut poly_uv = Vec::with_capacity(uvs.len());
        for (corner, uv) in uvs.iter().enumerate() {
            match uv {
                Some(t) => poly_uv.push([t[0] as f64, t[1] as f64]),
                None => {
                    return Err(at(format!(
                        "corner {corner} has no texture coordinate (bake needs UVs on every \
                         corner)"
                    )))
                }
            }
        }
        let m = mesh.polygon_material(p).unwrap_or(u32::MAX);
        let texture = match tex_of_material.get(&m) {
            Some(&t) => t,
            None => {
                let material = textured.materials.get(m as usize);
                let name =
                    material.map_or("the polygon's material".to_string(), |m| m.name.clone());
                let Some(tr) = material.and_then(|m| m.base_color.as_ref()) else {
                    return Err(at(format!(
                        "{name} has no colour texture (map_Kd / baseColorTexture) to bake"
                    )));
                };
                if tr.tex_coord != 0 {
                    return Err(at(format!(
                        "{name}'s colour texture uses TEXCOORD_{}; only TEXCOORD_0 is read",
                        tr.tex_coord
                    )));
                }
                let img = match &tr.image {
                    ImageSource::File(path) => {
                        let bytes = std::fs::read(path).map_err(|e| {
                            bad(
                                path,
                                format!("cannot read the colour texture of {name} (used by face {f} of {}): {e}", model.display()),
                            )
                        })?;
                        SourceImage::decode(&bytes).map_err(|e| bad(path, e))?
                    }
                    ImageSource::Bytes { data, what } => {
                        SourceImage::decode(data).map_err(|e| bad(model, format!("{what}: {e}")))?
                    }
                };
                textures.push((img, tr.wrap));
                tex_of_material.insert(m, textures.len() - 1);
                textures.len() - 1
            }
        };
        let (w, h) = (
            textures[texture].0.width as f64,
            textures[texture].0.height as f64,
        );
        // Texture space: s right, t down the image rows.
        let to_px = |t: [f64; 2]| {
            let v = if textured.v_up { 1.0 - t[1] } else { t[1] };
            [t[0] * w, v * h]
        };
        let n = poly_uv.len();
        let corners = match face.subface {
            None => [0, 1, 2, 3].map(|i| poly_uv[i]),
            Some(i) => {
                let i = i as usize;
                let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5];
                let mut c = [0.0f64; 2];
                for t in &poly_uv {
                    c[0] += t[0] / n as f64;
                    c[1] += t[1] / n as f64;
                }
                [
                    poly_uv[i],
                    mid(poly_uv[i], poly_uv[(i + 1) % n]),
                    c,
                    mid(poly_uv[(i + n - 1) % n], poly_uv[i]),
                ]
            }
        }
        .map(to_px);
        let dist =
            |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        let res = match options.resolution {
            Resolution::Fixed { log2 } => Res::new(log2, log2),
            Resolution::Density(d) => {
                let lu = dist(corners[0], corners[1]).max(dist(corners[3], corners[2]));
                let lv = dist(corners[0], corners[3]).max(dist(corners[1], corners[2]));
                Res::new(next_log2(d * lu), next_log2(d * lv))
            }
        };
        total += res.size() as u64;
        if total > options.max_texels {
            return Err(bad(
                model,
                format!(
                    "the faces up to face {f} already need over {} texels: lower \
                     --texel-density or give --res",
                    options.max_texels
                ),
            ));
        }
        jobs.push(FaceJob {
            corners,
            texture,
            res,
        });
    }

    let alpha = textures.iter().any(|t| t.0.has_alpha);
    let nch = if alpha { 4 } else { 3 };
    let k = options.samples.clamp(1, MAX_SAMPLES) as usize;
    let linear: Vec<Vec<f64>> = jobs
        .par_iter()
        .map(|j| {
            let (img, wrap) = &textures[j.texture];
            bake_face(j, img, *wrap, k, nch)
        })
        .collect();

    let data_type = match options.storage {
        Storage::Srgb8 => DataType::U8,
        Storage::Linear32 => DataType::F32,
    };
    let mut spec = TextureSpec::new(MeshType::Quad, data_type, nch);
    spec.alpha_channel = alpha.then_some(3);
    let srgb = format::srgb::tables();
    let bytes: Vec<Vec<u8>> = linear
        .par_iter()
        .map(|texels| match options.storage {
            Storage::Srgb8 => texels
                .chunks_exact(nch)
                .flat_map(|px| {
                    px.iter().enumerate().map(|(c, &x)| {
                        if c < 3 {
                            srgb.encode(x as f32)
                        } else {
                            (x.clamp(0.0, 1.0) * 255.0).round() as u8
                        }
                    })
                })
                .collect(),
            Storage::Linear32 => texels
                .iter()
                .flat_map(|&x| (x as f32).to_le_bytes())
                .collect(),
        })
        .collect();
    let faces: Vec<FaceInput> = topo
        .faces
        .iter()
        .zip(&jobs)
        .zip(&bytes)
        .map(|((face, job), b)| {
            let mut info = face.info;
            info.res = job.res;
            FaceInput::texels(info, b.as_slice())
        })
        .collect();
    write_ptex(out, &spec, &faces, &mesh.ptex_meta())?;
    let written = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok(BakeReport {
        faces: faces.len(),
        recovered_quads,
        subface_polygons: mesh.polygons().filter(|p| p.len() != 4).count(),
        texels: jobs.iter().map(|j| j.res.size() as u64).sum(),
        spec,
        bytes: written,
    })
}

/// The face's texels (linear, `nch` channels, row 0 = v = 0).
fn bake_face(j: &FaceJob, img: &SourceImage, wrap: [Wrap; 2], k: usize, nch: usize) -> Vec<f64> {
    let (nu, nv) = (j.res.u(), j.res.v());
    let [c0, c1, c2, c3] = j.corners;
    let mut out = Vec::with_capacity(nu * nv * nch);
    for iv in 0..nv {
        for iu in 0..nu {
            let mut sum = [0.0f64; 4];
            let mut wsum = 0.0f64;
            for b in 0..k {
                let v = (iv as f64 + (b as f64 + 0.5) / k as f64) / nv as f64;
                for a in 0..k {
                    let u = (iu as f64 + (a as f64 + 0.5) / k as f64) / nu as f64;
                    let mut p = [0.0f64; 2];
                    let mut du = [0.0f64; 2];
                    let mut dv = [0.0f64; 2];
                    for d in 0..2 {
                        p[d] = (1.0 - u) * (1.0 - v) * c0[d]
                            + u * (1.0 - v) * c1[d]
                            + u * v * c2[d]
                            + (1.0 - u) * v * c3[d];
                        du[d] = (1.0 - v) * (c1[d] - c0[d]) + v * (c2[d] - c3[d]);
                        dv[d] = (1.0 - u) * (c3[d] - c0[d]) + u * (c2[d] - c1[d]);
                    }
                    // |Jacobian|: the texture area this sample stands for.
                    let jac = (du[0] * dv[1] - du[1] * dv[0]).abs();
                    let s = img.bilinear(p[0], p[1], wrap);
                    for c in 0..4 {
                        sum[c] += jac * s[c];
                    }
                    wsum += jac;
                }
            }
            // A face collapsed to a point or line in texture space: every sample is as good.
            let (sum, wsum) = if wsum > 0.0 {
                (sum, wsum)
            } else {
                let mut s = [0.0f64; 4];
                for b in 0..k {
                    let v = (iv as f64 + (b as f64 + 0.5) / k as f64) / nv as f64;
                    for a in 0..k {
                        let u = (iu as f64 + (a as f64 + 0.5) / k as f64) / nu as f64;
                        let x = (1.0 - u) * (1.0 - v) * c0[0]
                            + u * (1.0 - v) * c1[0]
                            + u * v * c2[0]
                            + (1.0 - u) * v * c3[0];
                        let y = (1.0 - u) * (1.0 - v) * c0[1]
                            + u * (1.0 - v) * c1[1]
                            + u * v * c2[1]
                            + (1.0 - u) * v * c3[1];
                        let t = img.bilinear(x, y, wrap);
                        for c in 0..4 {
                            s[c] += t[c];
                        }
                    }
                }
                (s, (k * k) as f64)
            };
            out.extend(sum[..nch].iter().map(|x| x / wsum));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_modes_fold_indices_as_glsl_samplers_do() {
        let idx = |m: Wrap| (-5..9).map(|i| wrap_index(i, 4, m)).collect::<Vec<_>>();
        assert_eq!(
            idx(Wrap::Repeat),
            [3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0]
        );
        assert_eq!(idx(Wrap::Clamp), [0, 0, 0, 0, 0, 0, 1, 2, 3, 3, 3, 3, 3, 3]);
        assert_eq!(
            idx(Wrap::Mirror),
            [3, 3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0]
        );
    }

    #[test]
    fn bilinear_interpolates_between_pixel_centres() {
        let img = SourceImage {
            width: 2,
            height: 1,
            texels: vec![[0.0, 0.0, 0.0, 1.0], [1.0, 0.5, 0.25, 1.0]],
            has_alpha: false,
        };
        let w = [Wrap::Clamp; 2];
        assert_eq!(img.bilinear(0.5, 0.5, w)[0], 0.0);
        assert_eq!(img.bilinear(1.0, 0.5, w)[0], 0.5);
        assert_eq!(img.bilinear(1.5, 0.5, w)[1], 0.5);
        // Repeat: half a pixel left of pixel 0's centre is half way to pixel 1 (its wrap).
        assert_eq!(img.bilinear(0.0, 0.5, [Wrap::Repeat; 2])[0], 0.5);
        assert_eq!(img.bilinear(0.0, 0.5, w)[0], 0.0);
        // A non-finite coordinate gives NaN texels, not a panic.
        assert!(img.bilinear(f64::INFINITY, 0.5, [Wrap::Repeat; 2])[0].is_nan());
    }

    #[test]
    fn density_rounds_up_to_powers_of_two() {
        assert_eq!(next_log2(0.0), 0);
        assert_eq!(next_log2(1.0), 0);
        assert_eq!(next_log2(1.01), 1);
        assert_eq!(next_log2(32.0), 5);
        assert_eq!(next_log2(33.0), 6);
        assert_eq!(next_log2(f64::INFINITY), MAX_LOG2);
        assert_eq!(next_log2(f64::NAN), 0);
    }
}
