//! Scene description: camera, image size, Ptex quad faces and a procedural texture; read from a
//! small JSON file or built by code as the presets of DESIGN.md §7.1.
//!
//! JSON layout (all fields required unless noted; unknown fields are errors):
//! ```json
//! { "name": "mine",                       // optional
//!   "width": 256, "height": 256,
//!   "camera": { "position": [0,0,4], "target": [0,0,0], "up": [0,1,0],
//!               "fov_y_deg": 30, "near": 0.1, "far": 100 },
//!   "faces": [ { "id": 0, "res": [5, 5],   // ulog2, vlog2
//!                "corners": [[-1,-1,0], [1,-1,0], [1,1,0], [-1,1,0]] } ],  // v0..v3
//!   "texture": { "type": "noise", "seed": 1, "cutoff": 8, "waves": 6,
//!                "base": [0.5,0.5,0.5], "amplitude": 0.4 } }
//! ```
//! Texture types are those of [`TextureDesc`]: a pure description, evaluated by
//! [`super::procedural`] (`TextureDesc::build`) or, for a Ptex file, by [`super::asset`].
//!
//! This module knows only the procedural form; loading by name or file (presets,
//! `asset:PTX[:VIEW]`, either JSON form) is [`Scene::load`], defined in [`super::asset`] so that
//! imports run one way (module comment of [`super`]).

use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use super::conventions::{CORNER_UV, MAX_IMAGE_SIDE, NO_FACE};
use super::error::{ReferenceError, Result};
use super::vec::{add, cross, dot, finite3, normalize, scale, sub};

/// Largest ulog2 + vlog2 of a face (16 M texels): keeps a bake's allocation bounded.
pub const MAX_FACE_TEXELS_LOG2: u32 = 24;
/// Largest ulog2 or vlog2 (the Ptex limit).
pub const MAX_RES_LOG2: u8 = 15;

/// A perspective camera (conventions in [`super::conventions`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub position: [f64; 3],
    pub target: [f64; 3],
    pub up: [f64; 3],
    /// Vertical field of view in degrees.
    pub fov_y_deg: f64,
    pub near: f64,
    pub far: f64,
}

/// One Ptex face: a quad with corners v0..v3 at uv (0,0), (1,0), (1,1), (0,1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Face {
    pub id: u32,
    /// (ulog2, vlog2).
    pub res: [u8; 2],
    pub corners: [[f64; 3]; 4],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default)]
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub camera: Camera,
    pub faces: Vec<Face>,
    pub texture: TextureDesc,
}

/// Which coordinates a procedural texture reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Space {
    /// The world-space point: continuous across face edges.
    #[default]
    World,
    /// Face uv as the point (u, v, 0): shows each face's frame; discontinuous across edges.
    Uv,
}

/// One sinusoid: `amplitude[c] · sin(2π k·x + phase)` added to channel c.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wave {
    /// Wave vector in cycles per unit.
    pub k: [f64; 3],
    #[serde(default)]
    pub phase: f64,
    pub amplitude: [f64; 3],
}

/// A texture as the scene file names it (`"type": ...`): data only, checked by
/// [`TextureDesc::validate`]; `TextureDesc::build` (in [`super::procedural`]) makes it
/// evaluable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TextureDesc {
    Constant {
        color: [f64; 3],
    },
    /// `base[c] + gradient[c] · x`.
    Linear {
        base: [f64; 3],
        gradient: [[f64; 3]; 3],
        #[serde(default)]
        space: Space,
    },
    /// `base + Σ waves`.
    Sines {
        base: [f64; 3],
        waves: Vec<Wave>,
        #[serde(default)]
        space: Space,
    },
    /// Cells of side 1/frequency, alternating `colors[0]`, `colors[1]`. Cell boundaries sit a
    /// quarter cell off the integer lattice, so planes at integer coordinates (the presets'
    /// z = 0, the cube's sides) do not lie on a discontinuity.
    Checker {
        frequency: f64,
        colors: [[f64; 3]; 2],
        #[serde(default)]
        space: Space,
    },
    /// Band-limited noise: per channel `waves` sinusoids with random directions, |k| in
    /// [cutoff/4, cutoff] cycles per unit, random phases, amplitudes summing to at most
    /// `amplitude`, from a deterministic `seed`.
    Noise {
        seed: u64,
        cutoff: f64,
        waves: u32,
        base: [f64; 3],
        amplitude: f64,
        #[serde(default)]
        space: Space,
    },
    /// A Ptex asset's continuous signal (`file`: the .ptx; relative to the scene file in
    /// JSON). Not procedural: it is evaluated through [`super::asset`], which owns the reader.
    Ptex {
        file: std::path::PathBuf,
    },
}

/// Largest number of noise waves per channel accepted.
pub const MAX_NOISE_WAVES: u32 = 256;

impl TextureDesc {
    /// Checks the numbers; the error starts with the field name.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let fin = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            TextureDesc::Constant { color } if !fin(color) => Err("color: must be finite".into()),
            TextureDesc::Linear { base, gradient, .. }
                if !fin(base) || !gradient.iter().all(|g| fin(g)) =>
            {
                Err("base/gradient: must be finite".into())
            }
            TextureDesc::Sines { base, waves, .. } => {
                if !fin(base) {
                    return Err("base: must be finite".into());
                }
                for (i, w) in waves.iter().enumerate() {
                    if !fin(&w.k) || !w.phase.is_finite() || !fin(&w.amplitude) {
                        return Err(format!("waves[{i}]: must be finite"));
                    }
                }
                Ok(())
            }
            TextureDesc::Checker {
                frequency, colors, ..
            } => {
                if !(*frequency > 0.0 && frequency.is_finite()) {
                    Err("frequency: must be finite and > 0".into())
                } else if !colors.iter().all(|c| fin(c)) {
                    Err("colors: must be finite".into())
                } else {
                    Ok(())
                }
            }
            TextureDesc::Noise {
                cutoff,
                waves,
                base,
                amplitude,
                ..
            } => {
                if !(*cutoff >= 0.0 && cutoff.is_finite()) {
                    Err("cutoff: must be finite and >= 0".into())
                } else if *waves > MAX_NOISE_WAVES {
                    Err(format!("waves: {waves} is above {MAX_NOISE_WAVES}"))
                } else if !fin(base) || !amplitude.is_finite() {
                    Err("base/amplitude: must be finite".into())
                } else {
                    Ok(())
                }
            }
            TextureDesc::Ptex { file } if file.as_os_str().is_empty() => {
                Err("file: must name a .ptx file".into())
            }
            _ => Ok(()),
        }
    }
}

/// The built-in scenes of DESIGN.md §7.1 (the asset scenes are `asset:PTX[:VIEW]`, made by
/// [`super::asset::asset_scene`]).
pub const PRESETS: [&str; 8] = [
    "plane",
    "magnify",
    "minify",
    "grazing",
    "cube",
    "sphere",
    "torus",
    "stretched",
];

impl Camera {
    /// Row-major 4×4 matrix M with clip = M · (x, y, z, 1): right-handed look-at view followed
    /// by a perspective projection with depth in [0, 1]. Transpose it for WGSL (column-major).
    pub fn view_projection(&self, aspect: f64) -> [[f64; 4]; 4] {
        let f = normalize(sub(self.target, self.position));
        let r = normalize(cross(f, self.up));
        let u = cross(r, f);
        let e = self.position;
        // View rows: x = r, y = u, z = −f (the camera looks down −z).
        let view = [
            [r[0], r[1], r[2], -dot(r, e)],
            [u[0], u[1], u[2], -dot(u, e)],
            [-f[0], -f[1], -f[2], dot(f, e)],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let t = 1.0 / (self.fov_y_deg.to_radians() * 0.5).tan();
        let (n, fa) = (self.near, self.far);
        let proj = [
            [t / aspect, 0.0, 0.0, 0.0],
            [0.0, t, 0.0, 0.0],
            [0.0, 0.0, fa / (n - fa), n * fa / (n - fa)],
            [0.0, 0.0, -1.0, 0.0],
        ];
        let mut m = [[0.0; 4]; 4];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..4).map(|k| proj[i][k] * view[k][j]).sum();
            }
        }
        m
    }

    /// Checks the camera (finite vectors, a view direction and an up that are not zero nor
    /// parallel, fov in (0, 180), 0 < near < far); errors name `origin` and the field.
    pub fn validate(&self, origin: &Path) -> Result<()> {
        let bad = |field: &str, msg: &str| {
            ReferenceError::scene(origin, format!("camera.{field}: {msg}"))
        };
        for (name, v) in [
            ("position", &self.position),
            ("target", &self.target),
            ("up", &self.up),
        ] {
            if !finite3(v) {
                return Err(bad(name, "must be finite"));
            }
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return Err(bad("fov_y_deg", "must be in (0, 180) degrees"));
        }
        if !(self.near > 0.0 && self.near.is_finite()) {
            return Err(bad("near", "must be > 0"));
        }
        if !(self.far > self.near && self.far.is_finite()) {
            return Err(bad("far", "must be finite and > near"));
        }
        let f = sub(self.target, self.position);
        let fl = dot(f, f).sqrt();
        if fl.is_nan() || fl <= 0.0 {
            return Err(bad(
                "target",
                "equals position (a zero-length view direction)",
            ));
        }
        let ul = dot(self.up, self.up).sqrt();
        let c = cross(f, self.up);
        if dot(c, c).sqrt() <= 1e-9 * fl * ul {
            return Err(bad("up", "is zero or parallel to the view direction"));
        }
        Ok(())
    }
}

impl Face {
    /// The point of uv on the two triangles the rasteriser draws (v0,v1,v2) and (v0,v2,v3):
    /// the same surface a GPU draws with per-vertex uv.
    pub fn point_triangles(&self, u: f64, v: f64) -> [f64; 3] {
        let [v0, v1, v2, v3] = self.corners;
        if u >= v {
            add(add(v0, scale(sub(v1, v0), u)), scale(sub(v2, v1), v))
        } else {
            add(add(v0, scale(sub(v2, v3), u)), scale(sub(v3, v0), v))
        }
    }

    /// The point of uv on the bilinear patch through the corners.
    pub fn point_bilinear(&self, u: f64, v: f64) -> [f64; 3] {
        let [v0, v1, v2, v3] = self.corners;
        let a = add(scale(v0, 1.0 - u), scale(v1, u));
        let b = add(scale(v3, 1.0 - u), scale(v2, u));
        add(scale(a, 1.0 - v), scale(b, v))
    }

    pub fn ulog2(&self) -> u32 {
        self.res[0] as u32
    }
    pub fn vlog2(&self) -> u32 {
        self.res[1] as u32
    }
}

impl Scene {
    /// Parses and validates the procedural form of a scene file (module comment: every field
    /// given); errors name `origin` and the field. Callers go through
    /// [`Scene::from_json_str`], which is defined in [`super::asset`] because it also
    /// recognises the asset form, and this module sits below that one.
    pub(super) fn from_procedural_json_str(text: &str, origin: &Path) -> Result<Scene> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let mut scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            if field.is_empty() || field == "." {
                ReferenceError::scene(origin, inner.to_string())
            } else {
                ReferenceError::scene(origin, format!("{field}: {inner}"))
            }
        })?;
        if scene.name.is_empty() {
            scene.name = origin
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
        }
        scene.validate(origin)?;
        Ok(scene)
    }

    pub fn to_json(&self) -> String {
        // Serialising plain numbers and strings cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every field a render or bake relies on; errors name `origin` and the field.
    pub fn validate(&self, origin: &Path) -> Result<()> {
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return Err(ReferenceError::scene(
                    origin,
                    format!("{name}: {v} is outside 1..={MAX_IMAGE_SIDE}"),
                ));
            }
        }
        self.camera.validate(origin)?;
        let mut ids = HashSet::with_capacity(self.faces.len());
        for (i, f) in self.faces.iter().enumerate() {
            let bad = |msg: String| {
                ReferenceError::scene(origin, format!("faces[{i}] (id {}): {msg}", f.id))
            };
            if f.id == NO_FACE {
                return Err(bad(format!("id {NO_FACE} is reserved for 'no face'")));
            }
            if !ids.insert(f.id) {
                return Err(bad("id is not unique".into()));
            }
            if f.res[0] > MAX_RES_LOG2 || f.res[1] > MAX_RES_LOG2 {
                return Err(bad(format!("res {:?}: log2 above {MAX_RES_LOG2}", f.res)));
            }
            if f.ulog2() + f.vlog2() > MAX_FACE_TEXELS_LOG2 {
                return Err(bad(format!(
                    "res {:?}: more than 2^{MAX_FACE_TEXELS_LOG2} texels",
                    f.res
                )));
            }
            if let Some(k) = f.corners.iter().position(|c| !finite3(c)) {
                return Err(bad(format!("corners[{k}] is not finite")));
            }
        }
        self.texture
            .validate()
            .map_err(|msg| ReferenceError::scene(origin, format!("texture.{msg}")))
    }

    /// A built-in scene of DESIGN.md §7.1 at its default size (256×256).
    pub fn preset(name: &str) -> Option<Scene> {
        let cam = |position: [f64; 3], target: [f64; 3], fov_y_deg: f64| Camera {
            position,
            target,
            up: [0.0, 0.0, 1.0],
            fov_y_deg,
            near: 0.05,
            far: 100.0,
        };
        let noise = |seed: u64, cutoff: f64| TextureDesc::Noise {
            seed,
            cutoff,
            waves: 6,
            base: [0.5, 0.5, 0.5],
            amplitude: 0.4,
            space: Default::default(),
        };
        // Mixed resolutions and rotated face frames on a grid (rotations keep the winding).
        let mixed = |lo: u8| {
            move |i: usize, j: usize| [lo + ((2 * i + j) % 3) as u8, lo + ((i + 2 * j) % 3) as u8]
        };
        let rotated = |i: usize, j: usize| (3 * i + 5 * j + i * j) % 4;
        let flat = |x0: f64, x1: f64, y0: f64, y1: f64| {
            move |s: f64, t: f64| [x0 + (x1 - x0) * s, y0 + (y1 - y0) * t, 0.0]
        };
        let (camera, faces, texture) = match name {
            // 8×8 faces of 0.25 units, ~30 px each at 256 px, resolutions 16..64: ~1:1 texels.
            "plane" => {
                let mut faces = Vec::new();
                param_grid(
                    &mut faces,
                    8,
                    8,
                    flat(-1.0, 1.0, -1.0, 1.0),
                    mixed(4),
                    rotated,
                );
                (
                    cam([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 30.0),
                    faces,
                    noise(1, 12.0),
                )
            }
            // The same grid, 4..16 texels per face, the camera 0.6 units above a valence-4
            // vertex: texels 12–50 px wide.
            "magnify" => {
                let mut faces = Vec::new();
                param_grid(
                    &mut faces,
                    8,
                    8,
                    flat(-1.0, 1.0, -1.0, 1.0),
                    mixed(2),
                    rotated,
                );
                (
                    cam([0.05, 0.05, 0.6], [0.05, 0.05, 0.0], 30.0),
                    faces,
                    noise(2, 12.0),
                )
            }
            // 16×16 faces of 0.5 units seen far and tilted (~23° above the plane).
            "minify" => {
                let mut faces = Vec::new();
                param_grid(
                    &mut faces,
                    16,
                    16,
                    flat(-4.0, 4.0, -4.0, 4.0),
                    mixed(5),
                    rotated,
                );
                (
                    cam([0.0, -9.0, 3.8], [0.0, 0.0, 0.0], 30.0),
                    faces,
                    noise(3, 6.0),
                )
            }
            // A long strip viewed ~3° above edge-on.
            "grazing" => {
                let mut faces = Vec::new();
                param_grid(
                    &mut faces,
                    8,
                    32,
                    flat(-2.0, 2.0, -2.0, 14.0),
                    mixed(4),
                    rotated,
                );
                (
                    cam([0.0, -2.5, 0.3], [0.0, 4.0, 0.0], 40.0),
                    faces,
                    noise(4, 8.0),
                )
            }
            // 2×2 faces per side: eight valence-3 corners, one facing the camera.
            "cube" => {
                let mut faces = Vec::new();
                for (n, a, b) in cube_sides() {
                    let side = move |s: f64, t: f64| {
                        add(n, add(scale(a, 2.0 * s - 1.0), scale(b, 2.0 * t - 1.0)))
                    };
                    param_grid(&mut faces, 2, 2, side, mixed(4), rotated);
                }
                (
                    cam([2.6, -3.2, 2.0], [0.0, 0.0, 0.0], 40.0),
                    faces,
                    noise(5, 3.0),
                )
            }
            // Quad-sphere: the cube's 6×8×8 faces pushed onto the unit sphere.
            "sphere" => {
                let mut faces = Vec::new();
                for (n, a, b) in cube_sides() {
                    let side = move |s: f64, t: f64| {
                        normalize(add(
                            n,
                            add(scale(a, 2.0 * s - 1.0), scale(b, 2.0 * t - 1.0)),
                        ))
                    };
                    param_grid(&mut faces, 8, 8, side, mixed(4), rotated);
                }
                (
                    cam([1.6, -2.4, 1.2], [0.0, 0.0, 0.0], 40.0),
                    faces,
                    noise(6, 4.0),
                )
            }
            // 32×12 quads on a torus (R = 1, r = 0.4), outward winding.
            "torus" => {
                let mut faces = Vec::new();
                let torus = |s: f64, t: f64| {
                    let (th, ph) = (2.0 * PI * s, 2.0 * PI * t);
                    let rr = 1.0 + 0.4 * ph.cos();
                    [rr * th.cos(), rr * th.sin(), 0.4 * ph.sin()]
                };
                param_grid(&mut faces, 32, 12, torus, mixed(4), rotated);
                (
                    cam([0.0, -2.6, 1.8], [0.0, 0.0, 0.0], 45.0),
                    faces,
                    noise(7, 4.0),
                )
            }
            // Columns and rows of unequal widths; ulog2 per column and vlog2 per row jump by up
            // to 3 (8:1) between neighbours; frames unrotated so ratios stay where intended.
            "stretched" => {
                let xs = [0.0, 0.1, 0.5, 0.7, 1.5, 1.65, 2.0];
                let ys = [0.0, 0.5, 0.75, 1.5, 2.0];
                let ures = [2u8, 5, 3, 6, 3, 4];
                let vres = [4u8, 1, 4, 2];
                let mut faces = Vec::new();
                for j in 0..4 {
                    for i in 0..6 {
                        let (x0, x1, y0, y1) =
                            (xs[i] - 1.0, xs[i + 1] - 1.0, ys[j] - 1.0, ys[j + 1] - 1.0);
                        faces.push(Face {
                            id: faces.len() as u32,
                            res: [ures[i], vres[j]],
                            corners: [[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]],
                        });
                    }
                }
                (
                    cam([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 30.0),
                    faces,
                    noise(8, 10.0),
                )
            }
            _ => return None,
        };
        // Top-down presets look along −z: their up is +y.
        let mut camera = camera;
        if matches!(name, "plane" | "magnify" | "stretched") {
            camera.up = [0.0, 1.0, 0.0];
        }
        Some(Scene {
            name: name.to_string(),
            width: 256,
            height: 256,
            camera,
            faces,
            texture,
        })
    }
}

/// (normal, a, b) of the cube's sides with a × b = normal, so (s, t) grids wind
/// counter-clockwise seen from outside.
fn cube_sides() -> [([f64; 3], [f64; 3], [f64; 3]); 6] {
    let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let neg = |v: [f64; 3]| scale(v, -1.0);
    [
        (x, y, z),
        (neg(x), z, y),
        (y, z, x),
        (neg(y), x, z),
        (z, x, y),
        (neg(z), y, x),
    ]
}

/// Appends an nx × ny grid of faces over the parameter square, corner (i, j) at
/// `p(i/nx, j/ny)`; face (i, j) gets resolution `res(i, j)` and its corner list rotated by
/// `rot(i, j)` quarter turns (which turns its uv frame, not the surface).
fn param_grid(
    faces: &mut Vec<Face>,
    nx: usize,
    ny: usize,
    p: impl Fn(f64, f64) -> [f64; 3],
    res: impl Fn(usize, usize) -> [u8; 2],
    rot: impl Fn(usize, usize) -> usize,
) {
    for j in 0..ny {
        for i in 0..nx {
            let q = CORNER_UV
                .map(|[du, dv]| p((i as f64 + du) / nx as f64, (j as f64 + dv) / ny as f64));
            let k = rot(i, j) % 4;
            let corners = [q[k], q[(k + 1) % 4], q[(k + 2) % 4], q[(k + 3) % 4]];
            let r = res(i, j);
            // A quarter turn swaps the face's u and v axes, so the resolution follows.
            let r = if k % 2 == 1 { [r[1], r[0]] } else { r };
            faces.push(Face {
                id: faces.len() as u32,
                res: r,
                corners,
            });
        }
    }
}

/// `origin` for errors about an in-memory scene.
pub fn scene_origin(scene: &Scene) -> PathBuf {
    PathBuf::from(format!("<scene {}>", scene.name))
}
