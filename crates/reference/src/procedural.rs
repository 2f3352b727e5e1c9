//! What the reference evaluates at a surface point, and the analytic textures of the
//! procedural scenes (evaluating [`TextureDesc`], which [`super::scene`] defines); plus their
//! bake into per-face Ptex texels.
//!
//! The seam: the renderer asks a [`Signal`] for the linear RGB at a [`SurfacePoint`] (face
//! id, face-local uv, 3-D point). The procedural textures here depend on the 3-D point (or,
//! with `space: "uv"`, on face uv); a Ptex asset's continuous signal will implement the same
//! trait from the reader and the mesh, with no change to the renderer.
//!
//! The bake gives each texel the average of the signal over the texel's uv square (DESIGN.md
//! §3.1), integrated with an n×n Gauss–Legendre or midpoint rule per texel.

use rayon::prelude::*;
use std::f64::consts::TAU;

use super::rng::SplitMix64;
use super::scene::Face;
use super::vec::dot;

// The description of a texture (what a scene file names) lives with the scene, which must not
// depend on this evaluator; re-exported so `procedural::TextureDesc` keeps working.
pub use super::scene::{Space, TextureDesc, Wave, MAX_NOISE_WAVES};

/// A point on the surface where the signal is evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// Ptex face id.
    pub face: u32,
    /// Index of the face in the scene's face list.
    pub index: usize,
    /// Face-local (u, v) in [0, 1]².
    pub uv: [f64; 2],
    /// World-space position.
    pub p: [f64; 3],
}

/// The ideal surface signal: linear RGB at a point, with no filtering. Must be a pure
/// function (the renderer calls it from many threads in any order).
pub trait Signal: Sync {
    fn eval(&self, at: &SurfacePoint) -> [f64; 3];
}

impl<F: Fn(&SurfacePoint) -> [f64; 3] + Sync> Signal for F {
    fn eval(&self, at: &SurfacePoint) -> [f64; 3] {
        self(at)
    }
}

// Defined here, not beside the type in `scene`: building needs the evaluator (`Procedural`),
// and `scene` sits below this module.
impl TextureDesc {
    /// The evaluable texture (noise waves drawn here, once). A `Ptex` texture has no analytic
    /// function: it builds an all-NaN signal (loud in every metric); render it with
    /// [`super::asset::render_scene`].
    pub fn build(&self) -> Box<Procedural> {
        let (kind, space) = match self {
            TextureDesc::Ptex { .. } => (Kind::Linear([f64::NAN; 3], [[0.0; 3]; 3]), Space::World),
            TextureDesc::Constant { color } => (Kind::Linear(*color, [[0.0; 3]; 3]), Space::World),
            TextureDesc::Linear {
                base,
                gradient,
                space,
            } => (Kind::Linear(*base, *gradient), *space),
            TextureDesc::Sines { base, waves, space } => {
                (Kind::Sines(*base, waves.clone()), *space)
            }
            TextureDesc::Checker {
                frequency,
                colors,
                space,
            } => (Kind::Checker(*frequency, *colors), *space),
            TextureDesc::Noise {
                seed,
                cutoff,
                waves,
                base,
                amplitude,
                space,
            } => (
                Kind::Sines(*base, noise_waves(*seed, *cutoff, *waves, *amplitude)),
                *space,
            ),
        };
        Box::new(Procedural { kind, space })
    }
}

fn noise_waves(seed: u64, cutoff: f64, n: u32, amplitude: f64) -> Vec<Wave> {
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::with_capacity(3 * n as usize);
    for c in 0..3 {
        let weights: Vec<f64> = (0..n).map(|_| 0.5 + 0.5 * rng.next_f64()).collect();
        let total: f64 = weights.iter().sum::<f64>().max(f64::MIN_POSITIVE);
        for w in weights {
            // Uniform direction on the sphere (Archimedes: z uniform, azimuth uniform).
            let z = 2.0 * rng.next_f64() - 1.0;
            let az = TAU * rng.next_f64();
            let rxy = (1.0 - z * z).max(0.0).sqrt();
            let f = cutoff * (0.25 + 0.75 * rng.next_f64());
            let mut a = [0.0; 3];
            a[c] = amplitude * w / total;
            out.push(Wave {
                k: [f * rxy * az.cos(), f * rxy * az.sin(), f * z],
                phase: TAU * rng.next_f64(),
                amplitude: a,
            });
        }
    }
    out
}

#[derive(Debug, Clone)]
enum Kind {
    Linear([f64; 3], [[f64; 3]; 3]),
    Sines([f64; 3], Vec<Wave>),
    Checker(f64, [[f64; 3]; 2]),
}

/// An analytic texture, ready to evaluate.
#[derive(Debug, Clone)]
pub struct Procedural {
    kind: Kind,
    space: Space,
}

impl Signal for Procedural {
    fn eval(&self, at: &SurfacePoint) -> [f64; 3] {
        let x = match self.space {
            Space::World => at.p,
            Space::Uv => [at.uv[0], at.uv[1], 0.0],
        };
        match &self.kind {
            Kind::Linear(base, g) => [0, 1, 2].map(|c| base[c] + dot(g[c], x)),
            Kind::Sines(base, waves) => {
                let mut out = *base;
                for w in waves {
                    let s = (TAU * dot(w.k, x) + w.phase).sin();
                    for (o, a) in out.iter_mut().zip(w.amplitude) {
                        *o += a * s;
                    }
                }
                out
            }
            Kind::Checker(f, colors) => {
                let cell: i64 = x.iter().map(|&xi| (f * xi + 0.25).floor() as i64).sum();
                colors[cell.rem_euclid(2) as usize]
            }
        }
    }
}

/// Integration rule per texel (per axis point count).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quadrature {
    /// n-point Gauss–Legendre per axis: exact for polynomials of degree ≤ 2n − 1 in (u, v).
    GaussLegendre(u32),
    /// Midpoint rule on an n×n grid (robust for discontinuous signals such as checkers).
    Midpoint(u32),
}

/// How a bake maps face uv to the 3-D point it evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FaceMap {
    /// The two triangles the rasterisers draw (default): a texel then holds the signal of the
    /// surface the GPU shows at that uv, so a perfect runtime matches the reference even on
    /// curved, non-parallelogram faces.
    #[default]
    Triangles,
    /// The bilinear patch through the four corners.
    Bilinear,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BakeSettings {
    pub quadrature: Quadrature,
    pub map: FaceMap,
}

impl Default for BakeSettings {
    fn default() -> Self {
        Self {
            quadrature: Quadrature::GaussLegendre(4),
            map: FaceMap::Triangles,
        }
    }
}

/// One face's baked texels: f32 RGB, channel-interleaved, v-major (row j = v index, row 0 at
/// v = 0), 2^ulog2 × 2^vlog2.
#[derive(Debug, Clone, PartialEq)]
pub struct BakedFace {
    pub id: u32,
    pub res: [u8; 2],
    pub texels: Vec<f32>,
}

impl BakedFace {
    pub fn width(&self) -> usize {
        1 << self.res[0]
    }
    pub fn height(&self) -> usize {
        1 << self.res[1]
    }
    /// Texel (i, j) = (u index, v index).
    pub fn texel(&self, i: usize, j: usize) -> [f32; 3] {
        let k = 3 * (j * self.width() + i);
        [self.texels[k], self.texels[k + 1], self.texels[k + 2]]
    }
    /// The texels as little-endian f32 bytes: the layout of `ptex::write::FaceTexels`.
    pub fn to_le_bytes(&self) -> Vec<u8> {
        self.texels.iter().flat_map(|x| x.to_le_bytes()).collect()
    }
    /// The writer's input for this face. `info` carries adjacency from the mesh stage; its
    /// resolution is replaced by the baked one.
    pub fn face_input(&self, mut info: ptex::format::FaceInfo) -> ptex::write::FaceInput<'static> {
        info.res = ptex::format::Res::new(self.res[0] as i8, self.res[1] as i8);
        ptex::write::FaceInput::texels(info, self.to_le_bytes())
    }
}

impl BakedFace {
    /// The writer's input with the texels quantised to 8 bits (each clamped to [0, 1]): the
    /// same signal as an 8-bit asset, for what only 8-bit data can take (BC7, BC1).
    pub fn face_input_u8(
        &self,
        mut info: ptex::format::FaceInfo,
    ) -> ptex::write::FaceInput<'static> {
        info.res = ptex::format::Res::new(self.res[0] as i8, self.res[1] as i8);
        let bytes: Vec<u8> = self
            .texels
            .iter()
            .map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect();
        ptex::write::FaceInput::texels(info, bytes)
    }
}

/// The `TextureSpec` of baked faces: quad mesh, f32, RGB, no alpha.
pub fn baked_texture_spec() -> ptex::write::TextureSpec {
    use ptex::format::{DataType, MeshType};
    ptex::write::TextureSpec::new(MeshType::Quad, DataType::F32, 3)
}

/// Nodes and weights of the n-point Gauss–Legendre rule on [0, 1] (weights sum to 1).
pub fn gauss_legendre(n: u32) -> Vec<(f64, f64)> {
    let n = n.max(1) as usize;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Newton on P_n from the Chebyshev guess; converges in a few steps to full precision.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            // p1 = P_n(x), p0 = P_{n-1}(x) (also for n = 1, where the loop is empty).
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push(((1.0 - x) * 0.5, w * 0.5));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

fn rule(q: Quadrature) -> Vec<(f64, f64)> {
    match q {
        Quadrature::GaussLegendre(n) => gauss_legendre(n),
        Quadrature::Midpoint(n) => {
            let n = n.max(1);
            (0..n)
                .map(|i| ((i as f64 + 0.5) / n as f64, 1.0 / n as f64))
                .collect()
        }
    }
}

/// Bakes one face (`index` = its position in the scene's face list, passed to the signal).
pub fn bake_face(
    face: &Face,
    index: usize,
    signal: &dyn Signal,
    settings: &BakeSettings,
) -> BakedFace {
    let (w, h) = (1usize << face.res[0], 1usize << face.res[1]);
    let nodes = rule(settings.quadrature);
    let mut texels = vec![0f32; 3 * w * h];
    for j in 0..h {
        for i in 0..w {
            let mut acc = [0.0f64; 3];
            for &(sv, wv) in &nodes {
                for &(su, wu) in &nodes {
                    let u = (i as f64 + su) / w as f64;
                    let v = (j as f64 + sv) / h as f64;
                    let p = match settings.map {
                        FaceMap::Triangles => face.point_triangles(u, v),
                        FaceMap::Bilinear => face.point_bilinear(u, v),
                    };
                    let c = signal.eval(&SurfacePoint {
                        face: face.id,
                        index,
                        uv: [u, v],
                        p,
                    });
                    for k in 0..3 {
                        acc[k] += wu * wv * c[k];
                    }
                }
            }
            let t = 3 * (j * w + i);
            for k in 0..3 {
                texels[t + k] = acc[k] as f32;
            }
        }
    }
    BakedFace {
        id: face.id,
        res: face.res,
        texels,
    }
}

/// Bakes every face, in parallel over faces; the result is in face order.
pub fn bake(faces: &[Face], signal: &dyn Signal, settings: &BakeSettings) -> Vec<BakedFace> {
    faces
        .par_iter()
        .enumerate()
        .map(|(i, f)| bake_face(f, i, signal, settings))
        .collect()
}
