//! Asset scenes (DESIGN.md §7.1 "asset", §7.2 "Ptex assets"): the faces come from a mesh and a
//! .ptx that agree, and the texture is the asset's continuous signal
//! ([`AssetSignal`]); and the reverse, every procedural scene
//! written out as a real asset (`NAME.obj` + `NAME.ptx`) so the converter can be run on it.
//!
//! **Loading.** [`Scene::load`], [`Scene::from_json_file`] and [`Scene::from_json_str`] are
//! defined here, not in [`super::scene`]: a name or file may be a preset, `asset:PTX[:VIEW]`
//! or either JSON form, and only this module knows the asset form.
//!
//! **Channels → RGB.** The colour channels are the texture's channels without its alpha
//! channel; 1 colour channel renders grey (c, c, c), 2 render (c0, c1, 0), 3 or more the first
//! three. Integer data is normalised as the signal returns it (uint8 → [0, 1]). A texture with
//! alpha is opened **premultiplied** (what renderers filter), so RGB is the colour times alpha —
//! the asset composited over black — and alpha itself is not shown (the image's A stays the
//! geometric coverage).
//!
//! **Errors.** [`Signal::eval`] cannot fail, but face data is decoded on demand and can be
//! corrupt. [`PtexSignal`] returns NaN for that sample and keeps the error; [`render_scene`]
//! returns it after the render instead of the image. (Reading every face and reduction up
//! front would cost as much as the render on a large asset and still not cover every
//! reduction the filter reads.)
//!
//! Scene JSON of an asset scene (recognised by `"texture": {"type": "ptex"}`; paths are
//! relative to the scene file; unknown fields are errors):
//! ```json
//! { "name": "mine",                                  // optional: the file stem
//!   "width": 256, "height": 256,                     // optional: 256 × 256
//!   "texture": { "type": "ptex", "file": "x.ptx" },
//!   "mesh": { "file": "x.obj" },                     // optional: the .ptx's mesh meta keys
//!   "view": 0,                                       // optional orbit view 0..=3 (ASSET_VIEWS)
//!   "camera": { ... },                               // optional, instead of "view"
//!   "faces": [ ... ] }                               // optional, instead of "mesh" (what
//!                                                    // Scene::to_json writes)
//! ```

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use serde::Deserialize;

use mesh::{self, Mesh, Topology};
use ptex::format::MeshType;
use ptex::read::{PtexReader, ReadOptions};
use ptex::signal::AssetSignal;
use ptex::PtexError;

use super::error::{ReferenceError, Result};
use super::procedural::{bake, BakeSettings, Signal, SurfacePoint, TextureDesc};
use super::raster::{render, RenderSettings, Rendered};
use super::scene::{scene_origin, Camera, Face, Scene, PRESETS};
use super::vec::{add, dot, scale, sub};

/// Image side of an asset scene unless the scene file says otherwise.
pub const ASSET_IMAGE_SIDE: u32 = 256;
/// Vertical field of view of the orbit views, degrees.
pub const ASSET_FOV_Y_DEG: f64 = 35.0;
/// The orbit views of an asset scene, (azimuth, elevation) in degrees: three around the
/// asset 30° above its equator, 120° apart, and one from straight above (turned 60° so that
/// axis-aligned edges do not run along pixel rows).
pub const ASSET_VIEWS: [(f64, f64); 4] = [(30.0, 30.0), (150.0, 30.0), (270.0, 30.0), (60.0, 90.0)];

/// An axis-aligned box around a mesh and a sphere about the box's centre that holds the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// Radius of the bounding sphere about [`Bounds::centre`].
    pub radius: f64,
}

impl Bounds {
    /// A box and the sphere through its corners.
    pub fn from_box(min: [f64; 3], max: [f64; 3]) -> Bounds {
        let d = sub(max, min);
        Bounds {
            min,
            max,
            radius: 0.5 * dot(d, d).sqrt(),
        }
    }

    /// The box around every corner of `faces`; `None` for no faces.
    pub fn of_faces(faces: &[Face]) -> Option<Bounds> {
        let mut it = faces.iter().flat_map(|f| f.corners.iter());
        let first = *it.next()?;
        let (mut min, mut max) = (first, first);
        for c in it {
            min = [0, 1, 2].map(|k| min[k].min(c[k]));
            max = [0, 1, 2].map(|k| max[k].max(c[k]));
        }
        // The farthest corner: tighter than the box's half-diagonal (a sphere asset fills
        // its views instead of a third of them).
        let c = scale(add(min, max), 0.5);
        let radius = faces
            .iter()
            .flat_map(|f| f.corners.iter())
            .map(|&p| {
                let d = sub(p, c);
                dot(d, d)
            })
            .fold(0.0, f64::max)
            .sqrt();
        Some(Bounds { min, max, radius })
    }
    pub fn centre(&self) -> [f64; 3] {
        scale(add(self.min, self.max), 0.5)
    }
    /// The up axis of the orbit views: y, unless the box is flat (one extent under 1% of the
    /// largest), then the flat axis — a planar asset is seen from above its plane, not edge-on.
    pub fn up_axis(&self) -> usize {
        let e = sub(self.max, self.min);
        let largest = e[0].max(e[1]).max(e[2]);
        let (flat, thin) =
            (0..3)
                .map(|k| (k, e[k]))
                .fold((1, e[1]), |best, x| if x.1 < best.1 { x } else { best });
        if thin < 0.01 * largest {
            flat
        } else {
            1
        }
    }
}

impl Camera {
    /// A camera on a sphere around `bounds` that frames the bounding sphere exactly in
    /// the vertical field of view (so fully when width ≥ height). **+y is up** (the glTF and
    /// usual OBJ convention): azimuth 0 looks from +z, 90 from +x; elevation 90 looks straight
    /// down. The camera's up is the tangent towards +y along its meridian, defined at every
    /// elevation, so the view from above is no special case.
    pub fn orbit(bounds: &Bounds, azimuth_deg: f64, elevation_deg: f64, fov_y_deg: f64) -> Camera {
        Camera::orbit_about(bounds, 1, azimuth_deg, elevation_deg, fov_y_deg)
    }

    /// [`Camera::orbit`] with world axis `up_axis` (0 = x, 1 = y, 2 = z) as up; the axes are
    /// permuted cyclically (y → up), so the handedness and the views' layout stay the same.
    pub fn orbit_about(
        bounds: &Bounds,
        up_axis: usize,
        azimuth_deg: f64,
        elevation_deg: f64,
        fov_y_deg: f64,
    ) -> Camera {
        let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        let r = bounds.radius;
        // A single point still gets a usable camera.
        let r = if r > 0.0 && r.is_finite() { r } else { 1.0 };
        let d = r / (0.5 * fov_y_deg.to_radians()).sin();
        // Local frame: y up; world[(k + shift) % 3] = local[k].
        let shift = (up_axis % 3 + 2) % 3;
        let world = |l: [f64; 3]| {
            let mut w = [0.0; 3];
            for (k, x) in l.into_iter().enumerate() {
                w[(k + shift) % 3] = x;
            }
            w
        };
        let dir = world([el.cos() * az.sin(), el.sin(), el.cos() * az.cos()]);
        let up = world([-el.sin() * az.sin(), el.cos(), -el.sin() * az.cos()]);
        let c = bounds.centre();
        Camera {
            position: add(c, scale(dir, d)),
            target: c,
            up,
            fov_y_deg,
            near: ((d - r) * 0.5).max(d * 1e-3),
            far: (d + r) * 2.0,
        }
    }

    /// Orbit view `view` of [`ASSET_VIEWS`] around `bounds`, up = [`Bounds::up_axis`].
    pub fn asset_view(bounds: &Bounds, view: usize) -> Option<Camera> {
        let &(az, el) = ASSET_VIEWS.get(view)?;
        Some(Camera::orbit_about(
            bounds,
            bounds.up_axis(),
            az,
            el,
            ASSET_FOV_Y_DEG,
        ))
    }
}

fn ptex_err(e: PtexError) -> ReferenceError {
    ReferenceError::Ptex(e)
}

/// Opens `ptx` as the asset signal reads it: premultiplied when it has alpha.
pub fn open_asset_texture(ptx: &Path) -> Result<PtexReader> {
    let r = PtexReader::open(ptx).map_err(ptex_err)?;
    if r.info().alpha_channel.is_none() {
        return Ok(r);
    }
    PtexReader::open_with(ptx, ReadOptions { premultiply: true }).map_err(ptex_err)
}

/// The faces of an asset: the Ptex faces of the mesh (`mesh`, or the .ptx's meta keys when
/// `None`) with the file's resolutions, loaded and checked by the mesh crate's one loader
/// ([`mesh::asset`]: quad recovery of a glTF, face count, subface flags, adjacency), so an
/// asset that `convert` takes draws here too. Face id = Ptex face id.
pub fn asset_faces(ptx: &Path, mesh_path: Option<&Path>) -> Result<Vec<Face>> {
    let r = PtexReader::open(ptx).map_err(ptex_err)?;
    if r.info().mesh_type != MeshType::Quad {
        return Err(ReferenceError::scene(
            ptx,
            format!(
                "a {} mesh texture: asset scenes draw Ptex quad faces only",
                r.info().mesh_type.name()
            ),
        ));
    }
    let topo = mesh::load_asset(mesh_path, &r)?.topology;
    let infos = r.face_infos();
    let mut faces = Vec::with_capacity(topo.faces.len());
    for (i, (f, info)) in topo.faces.iter().zip(infos).enumerate() {
        let id = u32::try_from(i).map_err(|_| ReferenceError::scene(ptx, "too many faces"))?;
        // The reader has range-checked every resolution (0..=15).
        let res = [info.res.ulog2.max(0) as u8, info.res.vlog2.max(0) as u8];
        faces.push(Face {
            id,
            res,
            corners: f.corners.map(|c| c.map(f64::from)),
        });
    }
    Ok(faces)
}

/// The built-in asset scene: the faces of `ptx` (with `mesh`, or the file's meta keys) seen
/// from orbit view `view` (an index into [`ASSET_VIEWS`]) at 256 × 256.
pub fn asset_scene(ptx: &Path, mesh: Option<&Path>, view: usize) -> Result<Scene> {
    if view >= ASSET_VIEWS.len() {
        return Err(ReferenceError::Usage(format!(
            "asset view {view}: the views are 0..={}",
            ASSET_VIEWS.len() - 1
        )));
    }
    let faces = asset_faces(ptx, mesh)?;
    let camera = Bounds::of_faces(&faces)
        .and_then(|b| Camera::asset_view(&b, view))
        .ok_or_else(|| ReferenceError::scene(ptx, "the texture has no faces"))?;
    let stem = ptx
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let scene = Scene {
        name: format!("{stem}_view{view}"),
        width: ASSET_IMAGE_SIDE,
        height: ASSET_IMAGE_SIDE,
        camera,
        faces,
        texture: TextureDesc::Ptex {
            file: ptx.to_path_buf(),
        },
    };
    scene.validate(ptx)?;
    Ok(scene)
}

/// `asset:PTX[:VIEW]` (the text after `asset:`): the mesh comes from the file's meta keys;
/// VIEW defaults to 0. Use a scene file to name a mesh.
pub fn asset_scene_from_spec(spec: &str) -> Result<Scene> {
    let (ptx, view) = match spec.rsplit_once(':') {
        Some((p, v)) if !p.is_empty() && !v.is_empty() && v.bytes().all(|b| b.is_ascii_digit()) => {
            let view = v
                .parse::<usize>()
                .map_err(|_| ReferenceError::Usage(format!("asset:{spec}: bad view {v:?}")))?;
            (p, view)
        }
        _ => (spec, 0),
    };
    if ptx.is_empty() {
        return Err(ReferenceError::Usage(
            "asset: scene needs a file: asset:PATH.ptx[:VIEW]".into(),
        ));
    }
    asset_scene(Path::new(ptx), None, view)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileRef {
    file: PathBuf,
}

/// The JSON form of an asset scene (module comment).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AssetSceneFile {
    #[serde(default)]
    name: String,
    width: Option<u32>,
    height: Option<u32>,
    camera: Option<Camera>,
    view: Option<usize>,
    mesh: Option<FileRef>,
    faces: Option<Vec<Face>>,
    texture: TextureDesc,
}

/// True when `text` is a scene whose texture is a Ptex file (the asset form).
fn is_asset_json(text: &str) -> bool {
    // Only the texture type matters; anything unparsable goes the procedural way and gets
    // that parser's error message.
    serde_json::from_str::<serde_json::Value>(text)
        .ok()
        .and_then(|v| {
            v.get("texture")
                .and_then(|t| t.get("type"))
                .and_then(|t| t.as_str())
                .map(|t| t == "ptex")
        })
        .unwrap_or(false)
}

/// Parses the asset form of a scene file; `origin` is the file (relative paths start at its
/// directory) and is named in errors.
fn asset_scene_from_json(text: &str, origin: &Path) -> Result<Scene> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let f: AssetSceneFile = serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        ReferenceError::scene(origin, format!("{field}: {}", e.into_inner()))
    })?;
    let base = origin.parent().unwrap_or(Path::new(""));
    let TextureDesc::Ptex { file } = &f.texture else {
        return Err(ReferenceError::scene(
            origin,
            "texture.type: must be \"ptex\"",
        ));
    };
    let ptx = base.join(file);
    let mesh = f.mesh.as_ref().map(|m| base.join(&m.file));
    let faces = match (f.faces, &mesh) {
        (Some(_), Some(_)) => {
            return Err(ReferenceError::scene(
                origin,
                "faces and mesh: give one of them (faces come from the mesh)",
            ))
        }
        (Some(faces), None) => faces,
        (None, m) => asset_faces(&ptx, m.as_deref())?,
    };
    let camera = match (f.camera, f.view) {
        (Some(_), Some(_)) => {
            return Err(ReferenceError::scene(
                origin,
                "camera and view: give one of them",
            ))
        }
        (Some(c), None) => c,
        (None, view) => {
            let view = view.unwrap_or(0);
            let bounds = Bounds::of_faces(&faces)
                .ok_or_else(|| ReferenceError::scene(origin, "faces: none"))?;
            Camera::asset_view(&bounds, view).ok_or_else(|| {
                ReferenceError::scene(
                    origin,
                    format!("view: {view} is outside 0..={}", ASSET_VIEWS.len() - 1),
                )
            })?
        }
    };
    let name = if f.name.is_empty() {
        origin
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    } else {
        f.name
    };
    let scene = Scene {
        name,
        width: f.width.unwrap_or(ASSET_IMAGE_SIDE),
        height: f.height.unwrap_or(ASSET_IMAGE_SIDE),
        camera,
        faces,
        texture: TextureDesc::Ptex { file: ptx },
    };
    scene.validate(origin)?;
    Ok(scene)
}

// Loading by name or file. Defined here rather than beside `Scene` because a name or file can
// be either form and only this module knows the asset form; `scene` stays below this module,
// so the imports run one way.
impl Scene {
    /// A preset by name, an asset view `asset:PTX[:VIEW]` ([`asset_scene_from_spec`]), or a
    /// JSON file (either form) when `name_or_path` names an existing file or ends in `.json`.
    pub fn load(name_or_path: &str) -> Result<Scene> {
        if let Some(spec) = name_or_path.strip_prefix("asset:") {
            return asset_scene_from_spec(spec);
        }
        let path = Path::new(name_or_path);
        if name_or_path.ends_with(".json") || path.is_file() {
            return Scene::from_json_file(path);
        }
        Scene::preset(name_or_path).ok_or_else(|| {
            ReferenceError::Usage(format!(
                "unknown scene {name_or_path:?}: not a file, and the presets are {} and \
                 asset:PATH.ptx[:VIEW]",
                PRESETS.join(", ")
            ))
        })
    }

    pub fn from_json_file(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| ReferenceError::io(path, e))?;
        Scene::from_json_str(&text, path)
    }

    /// Parses and validates either form of a scene file; errors name `origin` and the field.
    pub fn from_json_str(text: &str, origin: &Path) -> Result<Scene> {
        // A Ptex texture makes it an asset scene: faces from the mesh, camera from a view.
        if is_asset_json(text) {
            return asset_scene_from_json(text, origin);
        }
        Scene::from_procedural_json_str(text, origin)
    }
}

/// A Ptex asset's continuous signal as the renderer's [`Signal`]: channels mapped to RGB and
/// read errors kept (module comment). Face id = Ptex face id; uv is evaluated in f32.
pub struct PtexSignal<'a> {
    signal: AssetSignal<'a>,
    path: PathBuf,
    /// Channels shown as R, G, B (`None` = 0).
    rgb: [Option<usize>; 3],
    /// Channels to read: 0..read.
    read: usize,
    failed: AtomicBool,
    error: Mutex<Option<PtexError>>,
}

impl<'a> PtexSignal<'a> {
    /// The signal of `tex` as opened (use [`open_asset_texture`] for the premultiplied view).
    pub fn new(tex: &'a PtexReader) -> Self {
        let info = tex.info();
        let colour: Vec<usize> = (0..info.nchannels)
            .filter(|&c| Some(c) != info.alpha_channel)
            .take(3)
            .collect();
        let rgb = match colour.as_slice() {
            [] => [None; 3],
            [c] => [Some(*c); 3],
            [a, b] => [Some(*a), Some(*b), None],
            [a, b, c, ..] => [Some(*a), Some(*b), Some(*c)],
        };
        let read = rgb.iter().flatten().map(|&c| c + 1).max().unwrap_or(0);
        Self {
            signal: AssetSignal::new(tex),
            path: tex.path().to_path_buf(),
            rgb,
            read,
            failed: AtomicBool::new(false),
            error: Mutex::new(None),
        }
    }

    /// RGB of face `face` at (u, v), or the read error.
    pub fn rgb(&self, face: usize, u: f32, v: f32) -> std::result::Result<[f32; 3], PtexError> {
        // At most 4 channels are read: three colour channels and an alpha before them.
        let mut buf = [0f32; 4];
        self.signal.eval(face, u, v, &mut buf[..self.read])?;
        Ok(self.rgb.map(|c| c.map_or(0.0, |c| buf[c])))
    }

    /// The first read error met (the one on the lowest face, so it does not depend on thread
    /// timing), taken out.
    pub fn take_error(&self) -> Option<PtexError> {
        if !self.failed.load(Ordering::Acquire) {
            return None;
        }
        self.error.lock().ok().and_then(|mut e| e.take())
    }

    fn keep(&self, e: PtexError) {
        self.failed.store(true, Ordering::Release);
        if let Ok(mut slot) = self.error.lock() {
            let lower = match slot.as_ref() {
                None => true,
                Some(old) => e.face.unwrap_or(usize::MAX) < old.face.unwrap_or(usize::MAX),
            };
            if lower {
                *slot = Some(e);
            }
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Signal for PtexSignal<'_> {
    fn eval(&self, at: &SurfacePoint) -> [f64; 3] {
        match self.rgb(at.face as usize, at.uv[0] as f32, at.uv[1] as f32) {
            Ok(c) => c.map(f64::from),
            Err(e) => {
                self.keep(e);
                [f64::NAN; 3]
            }
        }
    }
}

/// Renders an asset scene (texture `Ptex`) with its asset signal; a read error is returned,
/// not drawn.
pub fn render_asset(scene: &Scene, ptx: &Path, settings: &RenderSettings) -> Result<Rendered> {
    let r = open_asset_texture(ptx)?;
    if r.info().mesh_type != MeshType::Quad {
        return Err(ReferenceError::scene(
            ptx,
            "not a quad mesh texture: asset scenes draw Ptex quad faces only",
        ));
    }
    let n = r.nfaces();
    if let Some(f) = scene.faces.iter().find(|f| f.id as usize >= n) {
        return Err(ReferenceError::scene(
            scene_origin(scene),
            format!(
                "face id {} is not a face of {} ({n} faces)",
                f.id,
                ptx.display()
            ),
        ));
    }
    let signal = PtexSignal::new(&r);
    let img = render(scene, &signal, settings)?;
    match signal.take_error() {
        Some(e) => Err(ptex_err(e)),
        None => Ok(img),
    }
}

/// Renders any scene with its own texture: the procedural function, or the Ptex asset signal.
pub fn render_scene(scene: &Scene, settings: &RenderSettings) -> Result<Rendered> {
    match &scene.texture {
        TextureDesc::Ptex { file } => render_asset(scene, file, settings),
        t => render(scene, &*t.build(), settings),
    }
}

/// What [`write_scene_asset`] wrote.
#[derive(Debug, Clone)]
pub struct SceneAsset {
    pub obj: PathBuf,
    pub ptx: PathBuf,
    /// The welded mesh (what the .obj and the .ptx meta keys hold).
    pub mesh: Mesh,
}

impl std::fmt::Display for SceneAsset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "asset: {} ({} faces, {} vertices) and {} (f32 RGB)",
            self.obj.display(),
            self.mesh.polygon_count(),
            self.mesh.vertex_count(),
            self.ptx.display()
        )
    }
}

/// `ptexpack reference --scene NAME|FILE.json --write-asset DIR`: loads the scene as
/// [`Scene::load`] does and writes it with [`write_scene_asset`] (default bake settings).
pub fn write_named_scene_asset(scene: &str, dir: &Path) -> Result<SceneAsset> {
    write_scene_asset(&Scene::load(scene)?, dir, &BakeSettings::default())
}

/// The scene's faces as a polygon mesh, coincident corners welded into shared vertices so
/// that neighbouring faces share edges (polygon i = face i, vertex order = corners v0..v3).
/// Corners closer than 1e-9 of the scene's size weld: presets built in code are exact up to
/// rounding (e.g. the torus seam at 2π, the sphere's cube edges after normalising).
pub fn scene_mesh(scene: &Scene) -> Result<Mesh> {
    let origin = scene_origin(scene);
    let bounds = Bounds::of_faces(&scene.faces)
        .ok_or_else(|| ReferenceError::scene(&origin, "faces: none"))?;
    let eps = (2.0 * bounds.radius).max(f64::MIN_POSITIVE) * 1e-9;
    // Cells of side eps: a match lies in the corner's own cell or a neighbouring one.
    let cell = |p: [f64; 3]| p.map(|x| (x / eps).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut polygons = Vec::with_capacity(scene.faces.len());
    for face in &scene.faces {
        let mut poly = Vec::with_capacity(4);
        for &p in &face.corners {
            let c = cell(p);
            let mut found = None;
            'search: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let key = [c[0] + dx, c[1] + dy, c[2] + dz];
                        for &v in grid.get(&key).map(Vec::as_slice).unwrap_or(&[]) {
                            let q = positions[v as usize];
                            if (0..3).all(|k| (q[k] - p[k]).abs() <= eps) {
                                found = Some(v);
                                break 'search;
                            }
                        }
                    }
                }
            }
            let v = match found {
                Some(v) => v,
                None => {
                    let v = u32::try_from(positions.len())
                        .map_err(|_| ReferenceError::scene(&origin, "too many vertices"))?;
                    positions.push(p);
                    grid.entry(c).or_default().push(v);
                    v
                }
            };
            poly.push(v);
        }
        polygons.push(poly);
    }
    let positions = positions.into_iter().map(|p| p.map(|x| x as f32)).collect();
    Mesh::from_polygons(positions, &polygons)
        .map(|m| m.with_source(&origin))
        .map_err(|e| e.with_path(Some(&origin)).into())
}

/// Characters kept in an asset file name; others become `_`.
fn file_stem_of(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with('.') {
        format!("scene{s}")
    } else {
        s
    }
}

/// Writes a procedural scene as a real asset: `DIR/NAME.obj` (the welded mesh,
/// [`scene_mesh`]) and `DIR/NAME.ptx` (the texture baked per face at the face's resolution
/// with `bake_settings`, f32 RGB with mip maps, adjacency from the welded mesh's topology, the
/// standard mesh meta keys). NAME is the scene name with unsafe characters replaced. Face ids
/// must be 0..n in order: they become the Ptex face ids.
pub fn write_scene_asset(
    scene: &Scene,
    dir: &Path,
    bake_settings: &BakeSettings,
) -> Result<SceneAsset> {
    write_scene_asset_as(scene, dir, bake_settings, false)
}

/// [`write_scene_asset`], with `eight_bit`: the .ptx holds the bake quantised to 8 bits.
pub fn write_scene_asset_as(
    scene: &Scene,
    dir: &Path,
    bake_settings: &BakeSettings,
    eight_bit: bool,
) -> Result<SceneAsset> {
    let origin = scene_origin(scene);
    scene.validate(&origin)?;
    if let TextureDesc::Ptex { file } = &scene.texture {
        return Err(ReferenceError::scene(
            &origin,
            format!(
                "texture: already the asset {}; only procedural scenes are written",
                file.display()
            ),
        ));
    }
    if let Some((i, f)) = scene
        .faces
        .iter()
        .enumerate()
        .find(|(i, f)| f.id as usize != *i)
    {
        return Err(ReferenceError::scene(
            &origin,
            format!(
                "faces[{i}]: id {} (Ptex face ids are the face order 0..n)",
                f.id
            ),
        ));
    }
    let mesh = scene_mesh(scene)?;
    let topo = Topology::quad(&mesh)?;
    // The .ptx's face i must be scene face i: one Ptex face per quad, in polygon order, with
    // the scene's corner order (that is the uv frame the bake used).
    if topo.faces.len() != scene.faces.len() {
        return Err(ReferenceError::scene(
            &origin,
            format!(
                "the welded mesh has {} Ptex faces, the scene {}",
                topo.faces.len(),
                scene.faces.len()
            ),
        ));
    }
    for (i, (pf, poly)) in topo.faces.iter().zip(mesh.polygons()).enumerate() {
        let corners = [0, 1, 2, 3].map(|k| mesh.positions()[poly[k] as usize]);
        if pf.polygon as usize != i || pf.subface.is_some() || pf.corners != corners {
            return Err(ReferenceError::scene(
                &origin,
                format!("faces[{i}]: the welded mesh's Ptex face {i} is another face"),
            ));
        }
    }
    let signal = scene.texture.build();
    let baked = bake(&scene.faces, &*signal, bake_settings);
    let inputs: Vec<_> = baked
        .iter()
        .zip(&topo.faces)
        .map(|(b, pf)| {
            if eight_bit {
                b.face_input_u8(pf.info)
            } else {
                b.face_input(pf.info)
            }
        })
        .collect();
    std::fs::create_dir_all(dir).map_err(|e| ReferenceError::io(dir, e))?;
    let stem = file_stem_of(&scene.name);
    let obj = dir.join(format!("{stem}.obj"));
    let ptx = dir.join(format!("{stem}.ptx"));
    let text = mesh::obj::to_obj_text(
        &mesh,
        &format!(
            "ptexpack reference scene {:?} as an asset: Ptex face i = polygon i",
            scene.name
        ),
    );
    ptex::write_atomic(&obj, text.as_bytes(), false).map_err(|e| ReferenceError::io(&obj, e))?;
    let mut spec = super::procedural::baked_texture_spec();
    if eight_bit {
        spec = ptex::write::TextureSpec::new(
            ptex::format::MeshType::Quad,
            ptex::format::DataType::U8,
            3,
        );
    }
    ptex::write::write_ptex(&ptx, &spec, &inputs, &mesh.ptex_meta()).map_err(ptex_err)?;
    Ok(SceneAsset { obj, ptx, mesh })
}
