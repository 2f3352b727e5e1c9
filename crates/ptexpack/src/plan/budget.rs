//! Stage **budget** (DESIGN §6): the resolution each face needs, from the views the scene will
//! be seen from (`convert --views VIEWS.json`), for `plan` to cap the faces with.
//!
//! Every view is rasterised with the reference renderer's rules (`reference::raster`: the same
//! cameras, snapping, fill rule and depth test, at 2×2 samples per pixel as 4× MSAA takes), so
//! a face is seen only where it is nearest: a face behind another, or outside every view, is
//! seen by none and becomes 1×1 (its average). At every sample that sees a face, the
//! screen-space derivatives of its uv, scaled to the face's source texels, give the pixel's
//! footprint (the singular values σ_max ≥ σ_min of the texel-space Jacobian: the footprint
//! ellipse's axes). A sampler with anisotropy A reads the mip level of its probe, of size
//! p = max(σ_min, σ_max / A) source texels: the **minor** axis while the footprint is at most
//! A times longer than wide, as 16× anisotropic filtering does. The face keeps the levels from
//! the finest any of its pixels reads on: L = ⌊log2(min p / K)⌋ levels come off (none where
//! L ≤ 0), so each axis is the smallest power of two that still gives K texels per pixel
//! along the probe there, never above the source, and the face's chain of mips is the tail of
//! the source's. The pixel with the smallest p decides, and is reported.
//!
//! **Across edges.** The runtimes read a face's neighbours near its edges: traverse samples
//! the neighbour where the footprint reaches across, bordered copies its edge texels, and the
//! corner-sampled boundary of discard is the mean of both sides (the finer side's edge row
//! follows the coarser side), its corners the mean of every face at the vertex. A neighbour
//! at 1×1, or much coarser than the face it borders, would change the pixels of the face that
//! is seen. So a sample within reach of an edge (3 footprint lengths plus 2 source texels:
//! traverse's reach with the planned texel) also asks for the face across it what it asks
//! for its own (its derivatives turned into the neighbour's frame, ×2 into a subface), and a
//! sample within reach of a corner asks it of every face around the vertex. Only the faces
//! no view sees nor reaches this way are 1×1.

use std::cmp::Ordering;
use std::collections::HashMap;
use std::path::Path;

use serde::Serialize;

use ptex::format::Res;
use reference::raster::{visit_samples, UvSample};
use reference::scene::TextureDesc;
use reference::views::Views;
use reference::{Face as SceneFace, ReferenceError, Scene};

use crate::input::faceset::FaceSet;
use crate::settings::ViewBudgetSettings;

/// Samples per pixel axis of the rasterisation that finds what each view sees.
pub const SAMPLES_PER_AXIS: u32 = 2;

#[derive(Debug, thiserror::Error)]
pub enum BudgetError {
    /// VIEWS.json cannot be read or holds a bad view (a usage error; the message names the
    /// file and the camera).
    #[error(transparent)]
    Views(ReferenceError),
    /// The faces cannot be drawn (a face with non-finite corners).
    #[error("{}: {source}", path.display())]
    Faces {
        path: std::path::PathBuf,
        #[source]
        source: ReferenceError,
    },
}

impl BudgetError {
    pub fn is_usage(&self) -> bool {
        matches!(self, BudgetError::Views(_))
    }
}

/// Reads the budget's views: called before any other input (its options were checked by
/// `Settings::validate`).
pub fn load(settings: &ViewBudgetSettings) -> Result<Views, BudgetError> {
    Views::read(&settings.file).map_err(BudgetError::Views)
}

/// The pixel that set a face's need: the one whose probe is the finest in every view.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Decider {
    /// Index in VIEWS.json's `views`.
    pub view: u32,
    /// The face the pixel sees: this one, or a neighbour whose filter reaches across an edge
    /// or a corner into this one.
    pub seen_face: u32,
    /// The pixel (row 0 at the top).
    pub x: u32,
    pub y: u32,
    /// Source texels per pixel along the probe there (p of the module comment).
    pub texels_per_pixel: f64,
}

impl Decider {
    /// Finest first; ties go to the first view, row and column, so the choice does not
    /// depend on the order the samples were visited in.
    fn cmp_key(&self, o: &Decider) -> Ordering {
        self.texels_per_pixel
            .total_cmp(&o.texels_per_pixel)
            .then(self.view.cmp(&o.view))
            .then(self.y.cmp(&o.y))
            .then(self.x.cmp(&o.x))
            .then(self.seen_face.cmp(&o.seen_face))
    }
}

/// What the views need of one face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceNeed {
    /// `None`: no view sees the face nor reaches into it across an edge.
    pub decider: Option<Decider>,
    /// Some view sees the face itself (not only through a neighbour).
    pub seen: bool,
    /// The resolution the views need (per axis at most the source's; 1×1 when no view sees
    /// or reaches it).
    pub res: Res,
}

/// The views' needs, per face id.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewBudget {
    pub faces: Vec<FaceNeed>,
    pub views: usize,
    pub texels_per_pixel: f64,
    pub anisotropy: u32,
}

/// Size of the probe a sampler of `anisotropy` reads where face uv has the screen-space
/// derivatives `dx`, `dy`, in texels of a face of `res` (module comment):
/// max(σ_min, σ_max / anisotropy) of the texel-space Jacobian. Infinite where the derivatives
/// are not finite (at the horizon: nothing is needed there).
pub fn probe_texels(dx: [f64; 2], dy: [f64; 2], res: Res, anisotropy: f64) -> f64 {
    let (w, h) = (res.u() as f64, res.v() as f64);
    // Texel-space Jacobian [[p, q], [r, t]]: columns ∂/∂x and ∂/∂y.
    let (p, q) = (w * dx[0], w * dy[0]);
    let (r, t) = (h * dx[1], h * dy[1]);
    let s = p * p + q * q + r * r + t * t;
    let det = (p * t - q * r).abs();
    if !(s.is_finite() && det.is_finite()) {
        return f64::INFINITY;
    }
    // σ² = (s ± √(s² − 4 det²)) / 2; σ_min from det / σ_max, which does not cancel.
    let disc = (s * s - 4.0 * det * det).max(0.0).sqrt();
    let major = ((s + disc) * 0.5).sqrt();
    let minor = if major > 0.0 { det / major } else { 0.0 };
    minor.max(major / anisotropy)
}

/// The resolution that keeps every pixel at `k` texels per pixel or more along its probe,
/// when the finest pixel has `p` source texels per pixel: L = ⌊log2(p / k)⌋ levels off each
/// axis (none where L ≤ 0), no axis below 1 texel.
pub fn needed_res(source: Res, p: f64, k: f64) -> Res {
    let l = (p / k).log2().floor();
    if l.is_nan() || l <= 0.0 {
        return source;
    }
    let l = l.min(64.0) as i32;
    let cut = |x: i8| (x as i32 - l).max(0) as i8;
    Res::new(cut(source.ulog2), cut(source.vlog2))
}

/// What a face's neighbours are, for reaching across its edges.
#[derive(Clone, Copy)]
struct Adjacency {
    faces: [i32; 4],
    edges: [u8; 4],
    subface: bool,
}

/// The derivatives (dx, dy) of one face's uv, in a neighbour's frame.
type Jacobian = ([f64; 2], [f64; 2]);

/// `j` across edge `e` of a face into the neighbour's edge `e2`: turned by
/// k = (e2 − e + 2) mod 4 quarter turns ((du, dv) → (−dv, du)), scaled by the ratio of uv
/// units (a subface's are twice a quad's).
fn across(j: Jacobian, e: usize, e2: usize, scale: f64) -> Jacobian {
    let turn = |mut d: [f64; 2]| {
        for _ in 0..(e2 + 6 - e) % 4 {
            d = [-d[1], d[0]];
        }
        [d[0] * scale, d[1] * scale]
    };
    (turn(j.0), turn(j.1))
}

/// Most faces visited around one vertex (a valence above this is not followed further).
const MAX_VALENCE: usize = 64;

impl Adjacency {
    /// The face across edge `e` and its edge there, with `j` in its frame.
    fn cross(
        adj: &[Adjacency],
        f: usize,
        e: usize,
        j: Jacobian,
    ) -> Option<(usize, usize, Jacobian)> {
        let a = adj[f];
        let g = usize::try_from(a.faces[e])
            .ok()
            .filter(|&g| g < adj.len())?;
        let e2 = a.edges[e] as usize;
        let scale = match (a.subface, adj[g].subface) {
            (false, true) => 2.0,
            (true, false) => 0.5,
            _ => 1.0,
        };
        Some((g, e2, across(j, e, e2, scale)))
    }

    /// Every other face at corner `c` of face `f` (going around the vertex one way, and the
    /// other way from a mesh border), with `j` in each one's frame.
    fn around(
        adj: &[Adjacency],
        f: usize,
        c: usize,
        j: Jacobian,
        out: &mut Vec<(usize, Jacobian)>,
    ) {
        // One way: across edge c (which starts at the corner); in the next face the vertex is
        // where the crossed edge ends, so the next edge is the one after it.
        let (mut cur, mut e, mut jc) = (f, c, j);
        for _ in 0..MAX_VALENCE {
            match Adjacency::cross(adj, cur, e, jc) {
                Some((g, e2, jg)) if g != f => {
                    out.push((g, jg));
                    (cur, e, jc) = (g, (e2 + 1) % 4, jg);
                }
                Some(_) => return,
                None => break,
            }
        }
        // A border: the other way, across edge c − 1 (which ends at the corner).
        let (mut cur, mut e, mut jc) = (f, (c + 3) % 4, j);
        for _ in 0..MAX_VALENCE {
            match Adjacency::cross(adj, cur, e, jc) {
                Some((g, e2, jg)) if g != f => {
                    out.push((g, jg));
                    (cur, e, jc) = (g, (e2 + 3) % 4, jg);
                }
                _ => return,
            }
        }
    }
}

/// The faces a sample of face `f` at `uv` reads besides `f`: those across an edge within
/// reach and around a corner within reach (module comment), with the derivatives in each
/// one's frame.
fn reached(
    adj: &[Adjacency],
    res: Res,
    f: usize,
    hit: &UvSample,
    out: &mut Vec<(usize, Jacobian)>,
) {
    let j = (hit.duv_dx, hit.duv_dy);
    let len = |d: [f64; 2]| (d[0] * d[0] + d[1] * d[1]).sqrt();
    let m = 3.0 * len(j.0).max(len(j.1));
    if !m.is_finite() {
        return;
    }
    let (tu, tv) = (2.0 / res.u() as f64, 2.0 / res.v() as f64);
    let [u, v] = hit.uv;
    // Distance to edges 0..3 (v = 0, u = 1, v = 1, u = 0) against each one's reach.
    let near = [
        v <= m + tv,
        1.0 - u <= m + tu,
        1.0 - v <= m + tv,
        u <= m + tu,
    ];
    for (e, _) in near.iter().enumerate().filter(|(_, &n)| n) {
        if let Some((g, _, jg)) = Adjacency::cross(adj, f, e, j) {
            out.push((g, jg));
        }
    }
    for c in 0..4 {
        // Corner c is where edge c − 1 ends and edge c starts.
        if near[c] && near[(c + 3) % 4] {
            Adjacency::around(adj, f, c, j, out);
        }
    }
}

impl ViewBudget {
    /// What every view of `views` needs of the faces of `set` (module comment).
    pub fn compute(
        set: &FaceSet,
        views: &Views,
        texels_per_pixel: f64,
        anisotropy: u32,
    ) -> Result<ViewBudget, BudgetError> {
        let faces: Vec<SceneFace> = set
            .faces
            .iter()
            .enumerate()
            .map(|(i, f)| SceneFace {
                id: i as u32,
                res: [0, 0],
                corners: f.corners.map(|c| c.map(f64::from)),
            })
            .collect();
        let mut scene = Scene {
            name: "views".to_string(),
            width: 1,
            height: 1,
            camera: views.views[0].camera.clone(),
            faces,
            texture: TextureDesc::Constant { color: [0.0; 3] },
        };
        let res: Vec<Res> = set.faces.iter().map(|f| f.res).collect();
        let adj: Vec<Adjacency> = set
            .faces
            .iter()
            .map(|f| Adjacency {
                faces: f.info.adjfaces,
                edges: [0, 1, 2, 3].map(|e| f.info.adjedge(e) as u8),
                subface: f.is_subface(),
            })
            .collect();
        let a = anisotropy.max(1) as f64;
        let mut best: Vec<Option<Decider>> = vec![None; res.len()];
        let mut seen = vec![false; res.len()];
        for (vi, v) in views.views.iter().enumerate() {
            scene.camera = v.camera.clone();
            scene.width = v.width;
            scene.height = v.height;
            // Per row of tiles: per face, the finest decider, and whether it was seen itself.
            type Row = (HashMap<u32, (Decider, bool)>, Vec<(usize, Jacobian)>);
            let rows = visit_samples(
                &scene,
                SAMPLES_PER_AXIS,
                || -> Row { (HashMap::new(), Vec::new()) },
                |(acc, reach): &mut Row, hit| {
                    let f = hit.face_index as usize;
                    let mut note = |g: usize, j: Jacobian, direct: bool| {
                        let mut p = probe_texels(j.0, j.1, res[g], a);
                        if p.is_nan() {
                            p = f64::INFINITY;
                        }
                        let d = Decider {
                            view: vi as u32,
                            seen_face: f as u32,
                            x: hit.x,
                            y: hit.y,
                            texels_per_pixel: p,
                        };
                        acc.entry(g as u32)
                            .and_modify(|(b, s)| {
                                *s |= direct;
                                if d.cmp_key(b) == Ordering::Less {
                                    *b = d;
                                }
                            })
                            .or_insert((d, direct));
                    };
                    note(f, (hit.duv_dx, hit.duv_dy), true);
                    reach.clear();
                    reached(&adj, res[f], f, hit, reach);
                    for &(g, j) in reach.iter() {
                        note(g, j, false);
                    }
                },
            )
            .map_err(|source| BudgetError::Faces {
                path: set.source.path().to_path_buf(),
                source,
            })?;
            for (row, _) in rows {
                for (f, (d, direct)) in row {
                    seen[f as usize] |= direct;
                    let slot = &mut best[f as usize];
                    if slot.is_none_or(|b| d.cmp_key(&b) == Ordering::Less) {
                        *slot = Some(d);
                    }
                }
            }
        }
        let faces = best
            .into_iter()
            .zip(&res)
            .zip(seen)
            .map(|((decider, &source), seen)| FaceNeed {
                decider,
                seen,
                res: match decider {
                    Some(d) => needed_res(source, d.texels_per_pixel, texels_per_pixel),
                    None => Res::new(0, 0),
                },
            })
            .collect();
        Ok(ViewBudget {
            faces,
            views: views.views.len(),
            texels_per_pixel,
            anisotropy,
        })
    }

    /// Faces some view sees.
    pub fn seen(&self) -> usize {
        self.faces.iter().filter(|f| f.seen).count()
    }

    /// Faces no view sees but some reaches into across an edge or a corner.
    pub fn reached(&self) -> usize {
        self.faces
            .iter()
            .filter(|f| !f.seen && f.decider.is_some())
            .count()
    }
}

/// One row of the `--report` table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaceRow {
    pub face: u32,
    /// "WxH".
    pub source_res: String,
    /// What the views need (1x1 for a face no view sees).
    pub view_res: String,
    /// What was planned after every rule.
    pub planned_res: String,
    /// Some view sees the face itself.
    pub seen: bool,
    /// The view and pixel that decided `view_res`, the face that pixel sees (this one, or a
    /// neighbour whose filter reaches into it), and the source texels per pixel along the
    /// probe there; null for a face no view sees nor reaches.
    pub view: Option<u32>,
    pub pixel: Option<[u32; 2]>,
    pub seen_face: Option<u32>,
    pub texels_per_pixel: Option<f64>,
}

/// The budget in the conversion's report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetReport {
    /// VIEWS.json's file name.
    pub views_file: String,
    pub views: usize,
    pub texels_per_pixel: f64,
    pub anisotropy: u32,
    pub faces_seen: usize,
    /// Faces no view sees whose seen neighbours' filters reach into them (kept as those
    /// pixels need).
    pub faces_reached: usize,
    /// Seen or reached faces whose need is below their source resolution.
    pub faces_capped: usize,
    /// Faces no view sees nor reaches: 1x1.
    pub faces_unseen: usize,
    pub faces: Vec<FaceRow>,
}

impl BudgetReport {
    /// `source[i]` and `planned[i]` are face i's source and planned resolutions.
    pub fn new(budget: &ViewBudget, file: &Path, source: &[Res], planned: &[Res]) -> Self {
        let faces: Vec<FaceRow> = budget
            .faces
            .iter()
            .enumerate()
            .map(|(i, n)| FaceRow {
                face: i as u32,
                source_res: source.get(i).map(|r| r.to_string()).unwrap_or_default(),
                view_res: n.res.to_string(),
                planned_res: planned.get(i).map(|r| r.to_string()).unwrap_or_default(),
                seen: n.seen,
                view: n.decider.map(|d| d.view),
                pixel: n.decider.map(|d| [d.x, d.y]),
                seen_face: n.decider.map(|d| d.seen_face),
                texels_per_pixel: n.decider.map(|d| d.texels_per_pixel),
            })
            .collect();
        let seen = budget.seen();
        let reached = budget.reached();
        BudgetReport {
            views_file: file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            views: budget.views,
            texels_per_pixel: budget.texels_per_pixel,
            anisotropy: budget.anisotropy,
            faces_seen: seen,
            faces_reached: reached,
            faces_capped: budget
                .faces
                .iter()
                .zip(source)
                .filter(|(n, &s)| n.decider.is_some() && n.res != s)
                .count(),
            faces_unseen: budget.faces.len() - seen - reached,
            faces,
        }
    }
}
