//! Stage **plan** (DESIGN §2, §6): decides what is emitted before anything is encoded — each
//! face's resolution after budgeting (`--max-res`, `--texel-density` from the face's size in
//! world units, constant faces to 1×1, `--views`: what the views need, measured by
//! [`crate::plan::budget`]), the resolution classes (ulog2, vlog2) with one array
//! slice per face, the mip counts (only as far as asked), the output texel format, and what
//! each saving bought in bytes.

pub mod budget;

use ptex::format::{DataType, Res};

use crate::input::faceset::FaceSet;
use crate::plan::budget::ViewBudget;
use crate::settings::{ColorSpace, Compression, FloatFormat, Runtime, Settings};

/// Largest face the converter accepts after budgeting (texels): bounds every allocation.
pub const MAX_PLANNED_TEXELS: usize = 1 << 26;

/// log2 of the most texels a side a constant face keeps when the banded runtime is asked for
/// (its band is half a texel of the face wide: at 16 a side, a 32nd of the face).
pub const BANDED_CONSTANT_LOG2: i8 = 4;

#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("{path}: face {face}: {res} texels is over the converter's limit of {limit} texels per face (use --max-res)")]
    TooLarge {
        path: String,
        face: usize,
        res: String,
        limit: usize,
    },
    /// The naive atlas's pages are square and at least as wide as the longest face side, so a
    /// long strip (e.g. 2^15 × 1, valid Ptex) would need a page of 2^30 texels.
    #[error("{path}: face {face}: {res} texels needs a naive atlas page of {side}x{side} texels, over the converter's limit of {limit} texels per page (use --max-res, or leave out the naive runtime)")]
    NaivePage {
        path: String,
        face: usize,
        res: String,
        side: usize,
        limit: usize,
    },
    #[error("{0}")]
    Settings(String),
}

/// Storage format of the arrays: the format crate's one vocabulary.
pub use format::vocab::TexelFormat;

/// A face after budgeting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannedFace {
    pub res: Res,
    pub class: u32,
    pub slice: u32,
}

/// One resolution class: the faces stored in one texture array per runtime.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResClass {
    pub res: Res,
    /// Face ids in slice order (ascending).
    pub faces: Vec<u32>,
    /// Mip levels of the cell-centred (2^u × 2^v) arrays.
    pub levels: u32,
    /// Mip levels of the corner-sampled ((2^u+1) × (2^v+1)) arrays.
    pub corner_levels: u32,
    /// Mip levels of the bordered ((2^u+2) × (2^v+2)) arrays.
    pub bordered_levels: u32,
}

/// What one budgeting step bought, in texel bytes of the cell-centred layout with its mips
/// (one runtime's worth; the per-runtime figures are in the report).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Saving {
    pub what: String,
    pub faces_changed: usize,
    pub bytes_before: u64,
    pub bytes_after: u64,
}

#[derive(Debug, Clone)]
pub struct Plan {
    pub faces: Vec<PlannedFace>,
    pub classes: Vec<ResClass>,
    pub format: TexelFormat,
    pub separate_coverage: bool,
    pub savings: Vec<Saving>,
}

/// Mip levels of a `w × h` texture's full chain (down to 1×1, as a GPU counts them).
pub fn full_levels(w: usize, h: usize) -> u32 {
    usize::BITS - w.max(h).max(1).leading_zeros()
}

/// Size of level `l` of a `n`-texel axis.
pub fn level_size(n: usize, l: u32) -> usize {
    (n >> l).max(1)
}

fn chain_texels(w: usize, h: usize, levels: u32) -> u64 {
    (0..levels)
        .map(|l| (level_size(w, l) * level_size(h, l)) as u64)
        .sum()
}

fn length(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d: f64 = (0..3).map(|k| ((a[k] - b[k]) as f64).powi(2)).sum();
    d.sqrt()
}

/// Largest log2 with 2^l ≤ x (0 for x < 2).
fn floor_log2(x: f64) -> i8 {
    if x.is_nan() || x < 2.0 {
        return 0;
    }
    (x.log2() + 1e-9)
        .floor()
        .min(ptex::format::MAX_RES_LOG2 as f64) as i8
}

impl Plan {
    /// The plan of `set` under `settings` (which [`Settings::validate`] accepted); `views` is
    /// what the views need ([`ViewBudget::compute`]) when `settings.views` asks for a view
    /// budget.
    pub fn new(
        set: &FaceSet,
        settings: &Settings,
        views: Option<&ViewBudget>,
    ) -> Result<Self, PlanError> {
        // The options alone were checked before any input was read (Settings::validate);
        // what is left depends on the source.
        let dt = set.format.data_type;
        if settings.color_space == ColorSpace::Srgb && dt != DataType::U8 {
            // sRGB is an 8-bit storage encoding; 16-bit and float Ptex data is linear by
            // convention and goes to float arrays, where an sRGB declaration has no meaning.
            return Err(PlanError::Settings(format!(
                "--color-space srgb applies to 8-bit sources only; {} holds {} data (leave the \
                 option out, or give --color-space linear)",
                set.source.path().display(),
                dt.name()
            )));
        }
        let format = match (dt, settings.float_format, settings.color_space) {
            (DataType::U8, _, ColorSpace::Srgb) => TexelFormat::Rgba8Srgb,
            (DataType::U8, _, ColorSpace::Linear) => TexelFormat::Rgba8Unorm,
            (_, FloatFormat::F16, _) => TexelFormat::Rgba16Float,
            (_, FloatFormat::F32, _) => TexelFormat::Rgba32Float,
        };
        // One colour channel (with or without alpha) needs two stored channels, not four.
        let pf = set.format;
        let format = if pf.nchannels - usize::from(pf.alpha.is_some()) == 1 {
            format.grey()
        } else {
            format
        };
        let px = format.bytes() as u64;
        let mip_cap = settings.mip_levels.unwrap_or(u32::MAX);
        let bytes = |rs: &[Res], capped: bool| -> u64 {
            rs.iter()
                .map(|r| {
                    let full = full_levels(r.u(), r.v());
                    let l = if capped { full.min(mip_cap) } else { full };
                    chain_texels(r.u(), r.v(), l) * px
                })
                .sum()
        };

        // Budgeting, step by step, so each step's saving can be reported.
        let mut res: Vec<Res> = set.faces.iter().map(|f| f.res).collect();
        let mut savings = Vec::new();
        let mut step = |what: String, res: &mut Vec<Res>, f: &dyn Fn(usize, Res) -> Res| {
            let before = bytes(res, false);
            let mut changed = 0;
            for (i, r) in res.iter_mut().enumerate() {
                let n = f(i, *r);
                if n != *r {
                    changed += 1;
                    *r = n;
                }
            }
            savings.push(Saving {
                what,
                faces_changed: changed,
                bytes_before: before,
                bytes_after: bytes(res, false),
            });
        };
        // The banded lookup blends within half a texel of each edge towards the edge's
        // function: a constant face kept as one texel would blend across its whole width, where
        // its source's signal is its constant up to half a source texel from the edge. With
        // banded, constant faces keep up to 2^BANDED_CONSTANT_LOG2 texels a side.
        let constant_log2 = if settings.runtime_set().contains(&Runtime::Banded) {
            BANDED_CONSTANT_LOG2
        } else {
            0
        };
        step(
            if constant_log2 == 0 {
                "constant faces to 1x1".to_string()
            } else {
                format!("constant faces to at most {0}x{0}", 1u32 << constant_log2)
            },
            &mut res,
            &|i, r| {
                if set.faces[i].constant {
                    Res::new(r.ulog2.min(constant_log2), r.vlog2.min(constant_log2))
                } else {
                    r
                }
            },
        );
        if let Some(m) = settings.max_res {
            let l = floor_log2(m as f64);
            step(format!("--max-res {m}"), &mut res, &|_, r| {
                Res::new(r.ulog2.min(l), r.vlog2.min(l))
            });
        }
        if let Some(d) = settings.texel_density {
            step(format!("--texel-density {d}"), &mut res, &|i, r| {
                let c = &set.faces[i].corners;
                let lu = length(c[0], c[1]).max(length(c[3], c[2]));
                let lv = length(c[0], c[3]).max(length(c[1], c[2]));
                Res::new(
                    r.ulog2.min(floor_log2(d * lu)),
                    r.vlog2.min(floor_log2(d * lv)),
                )
            });
        }
        if settings.views.is_some() && views.is_none() {
            return Err(PlanError::Settings(
                "--views: the view budget was not computed (budget::ViewBudget::compute)".into(),
            ));
        }
        if let (Some(vs), Some(vb)) = (&settings.views, views) {
            if vb.faces.len() != res.len() {
                return Err(PlanError::Settings(format!(
                    "the view budget has {} faces, the asset {}",
                    vb.faces.len(),
                    res.len()
                )));
            }
            let name = vs
                .file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            step(
                format!("--views {name}: faces no view sees nor reaches to 1x1"),
                &mut res,
                &|i, r| {
                    if vb.faces[i].decider.is_none() {
                        Res::new(0, 0)
                    } else {
                        r
                    }
                },
            );
            step(
                format!(
                    "--views {name}: footprints at {} texels per pixel, anisotropy {}",
                    vs.texels_per_pixel, vs.anisotropy
                ),
                &mut res,
                &|i, r| {
                    let n = vb.faces[i].res;
                    Res::new(r.ulog2.min(n.ulog2), r.vlog2.min(n.vlog2))
                },
            );
        }
        if let Some(m) = settings.mip_levels {
            let before = bytes(&res, false);
            savings.push(Saving {
                what: format!("--mip-levels {m}"),
                faces_changed: res.iter().filter(|r| full_levels(r.u(), r.v()) > m).count(),
                bytes_before: before,
                bytes_after: bytes(&res, true),
            });
        }
        for (face, r) in res.iter().enumerate() {
            if r.size() > MAX_PLANNED_TEXELS {
                return Err(PlanError::TooLarge {
                    path: set.source.path().display().to_string(),
                    face,
                    res: r.to_string(),
                    limit: MAX_PLANNED_TEXELS,
                });
            }
        }

        if settings.wants(Runtime::Naive) {
            // Bounds the page allocation of `encode::tables::pack_pages` (side ≥ the longest
            // face side): square faces are already within MAX_PLANNED_TEXELS, strips are not.
            for (face, r) in res.iter().enumerate() {
                let side = r.u().max(r.v());
                if side * side > MAX_PLANNED_TEXELS {
                    return Err(PlanError::NaivePage {
                        path: set.source.path().display().to_string(),
                        face,
                        res: r.to_string(),
                        side,
                        limit: MAX_PLANNED_TEXELS,
                    });
                }
            }
        }

        // Classes in (ulog2, vlog2) order; slices in face id order: deterministic.
        let mut keys: Vec<(i8, i8)> = res.iter().map(|r| (r.ulog2, r.vlog2)).collect();
        keys.sort();
        keys.dedup();
        let mut classes: Vec<ResClass> = keys
            .iter()
            .map(|&(u, v)| {
                let r = Res::new(u, v);
                ResClass {
                    res: r,
                    faces: Vec::new(),
                    levels: full_levels(r.u(), r.v()).min(mip_cap),
                    corner_levels: full_levels(r.u() + 1, r.v() + 1).min(mip_cap),
                    bordered_levels: full_levels(r.u() + 2, r.v() + 2).min(mip_cap),
                }
            })
            .collect();
        let mut faces = Vec::with_capacity(res.len());
        for (f, r) in res.iter().enumerate() {
            let class = keys.binary_search(&(r.ulog2, r.vlog2)).unwrap_or(0);
            let slice = classes[class].faces.len() as u32;
            classes[class].faces.push(f as u32);
            faces.push(PlannedFace {
                res: *r,
                class: class as u32,
                slice,
            });
        }
        Ok(Self {
            faces,
            classes,
            format,
            // BC6H stores no alpha: compressed HDR colour keeps coverage in one-arrays.
            separate_coverage: set.separate_coverage()
                || (matches!(settings.compress, Compression::Bc6h | Compression::Auto)
                    && matches!(format, TexelFormat::Rgba16Float | TexelFormat::Rgba32Float)),
            savings,
        })
    }
}
