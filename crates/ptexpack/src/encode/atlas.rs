//! The conventional-atlas baseline's texture: the faces unwrapped by [`crate::atlas`] at the
//! Ptex data's own texel density, each atlas texel centre inside a triangle baked from the
//! face's planned cells (bilinear, clamped to the face: what an ordinary bake tool does), the
//! padding and the rest of the atlas dilated from the nearest charts so that mips and the
//! bilinear filter never blend in black, and a box mip chain. Its sides are whole 4×4 blocks,
//! so `--compress` stores it as BC7 / BC1 / BC5 like a page: the reference point of the
//! compressed runtimes, whose block edges are seams too.

use rayon::prelude::*;

use super::signal::planned_cells;
use super::{store_chain, ArrayKind, Px, TextureArray};
use crate::atlas::{self, AtlasError, AtlasOptions, Unwrapped};
use crate::input::faceset::{Decoder, FaceSet};
use crate::plan::{full_levels, Plan};

/// The unwrap and what the bake found, for the manifest and the glb's atlas uvs.
#[derive(Debug, Clone, PartialEq)]
pub struct AtlasBake {
    pub unwrapped: Unwrapped,
    pub padding: u32,
    pub texels_per_unit: f32,
    /// Share of the atlas's texels that no triangle covers (padding and gaps), before
    /// dilation.
    pub empty_share: f64,
}

/// The atlas texel density that spends as many texels as the planned Ptex faces hold:
/// √(Σ texels / Σ area).
pub fn ptex_density(set: &FaceSet, plan: &Plan) -> f32 {
    let (mut texels, mut area) = (0f64, 0f64);
    for (f, p) in set.faces.iter().zip(&plan.faces) {
        texels += p.res.size() as f64;
        area += quad_area(&f.corners);
    }
    if area > 0.0 {
        (texels / area).sqrt() as f32
    } else {
        0.0
    }
}

fn quad_area(c: &[[f32; 3]; 4]) -> f64 {
    let d = |a: [f32; 3], b: [f32; 3]| [0, 1, 2].map(|k| (b[k] - a[k]) as f64);
    let (p, q) = (d(c[0], c[2]), d(c[1], c[3]));
    let x = [
        p[1] * q[2] - p[2] * q[1],
        p[2] * q[0] - p[0] * q[2],
        p[0] * q[1] - p[1] * q[0],
    ];
    0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

/// Bilinear lookup of a face's cells (w × h, cell-centred) at face uv, clamped to the face.
fn bilinear(cells: &[Px], w: usize, h: usize, u: f32, v: f32) -> Px {
    let x = (u * w as f32 - 0.5).clamp(0.0, (w - 1) as f32);
    let y = (v * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |i: usize, j: usize| cells[j * w + i];
    std::array::from_fn(|c| {
        let a = at(x0, y0)[c] * (1.0 - fx) + at(x1, y0)[c] * fx;
        let b = at(x0, y1)[c] * (1.0 - fx) + at(x1, y1)[c] * fx;
        a * (1.0 - fy) + b * fy
    })
}

/// Unwraps and bakes; the array holds one layer with a full (or `mip_cap`) box chain.
pub fn bake(
    set: &FaceSet,
    plan: &Plan,
    dec: &Decoder,
    padding: u32,
    mip_cap: u32,
) -> Result<(TextureArray, AtlasBake), AtlasError> {
    let texels_per_unit = ptex_density(set, plan);
    // The atlas the density asks for, before xatlas packs it (with no area, none).
    let area: f64 = set.faces.iter().map(|f| quad_area(&f.corners)).sum();
    let want = area * (texels_per_unit as f64).powi(2);
    if !(texels_per_unit > 0.0 && texels_per_unit.is_finite() && area > 0.0) {
        return Err(AtlasError::Unwrap(
            "the faces have no area to unwrap".into(),
        ));
    }
    if want > (atlas::MAX_ATLAS_SIDE as f64).powi(2) {
        let side = want.sqrt().ceil() as u32;
        return Err(AtlasError::TooLarge {
            width: side,
            height: side,
            limit: atlas::MAX_ATLAS_SIDE,
        });
    }
    let quads: Vec<[[f32; 3]; 4]> = set.faces.iter().map(|f| f.corners).collect();
    let mut u = atlas::unwrap(
        &quads,
        &AtlasOptions {
            texels_per_unit,
            padding,
        },
    )?;
    // Whole 4×4 blocks, so that `--compress` can store the atlas as BC without padding or a
    // used size: the added columns and rows are dilated like any other gap, and the uvs (in
    // texels) are unchanged.
    u.width = u.width.next_multiple_of(4);
    u.height = u.height.next_multiple_of(4);
    let (w, h) = (u.width as usize, u.height as usize);
    // Per face, the texels its two triangles cover and their baked values (in face order,
    // so the image is the same at any thread count).
    let baked: Vec<Vec<(usize, Px)>> = (0..set.faces.len())
        .into_par_iter()
        .map(|f| {
            let res = plan.faces[f].res;
            let cells = planned_cells(&set.faces[f], dec, res);
            let (cw, ch) = (res.u(), res.v());
            let mut out = Vec::new();
            if cells.len() != cw * ch {
                return out;
            }
            for t in [2 * f, 2 * f + 1] {
                let p = u.uv[t];
                let fuv = atlas::triangle_face_uv(t);
                let (x0, x1) = (
                    p.iter().map(|q| q[0]).fold(f32::INFINITY, f32::min),
                    p.iter().map(|q| q[0]).fold(f32::NEG_INFINITY, f32::max),
                );
                let (y0, y1) = (
                    p.iter().map(|q| q[1]).fold(f32::INFINITY, f32::min),
                    p.iter().map(|q| q[1]).fold(f32::NEG_INFINITY, f32::max),
                );
                let det = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                    - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
                if det.abs() < 1e-12 {
                    continue;
                }
                let xa = (x0 - 0.5).floor().max(0.0) as usize;
                let xb = ((x1 - 0.5).ceil().max(0.0) as usize).min(w - 1);
                let ya = (y0 - 0.5).floor().max(0.0) as usize;
                let yb = ((y1 - 0.5).ceil().max(0.0) as usize).min(h - 1);
                for y in ya..=yb {
                    for x in xa..=xb {
                        let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                        let l1 = ((p[1][0] - px) * (p[2][1] - py)
                            - (p[2][0] - px) * (p[1][1] - py))
                            / det;
                        let l2 = ((p[2][0] - px) * (p[0][1] - py)
                            - (p[0][0] - px) * (p[2][1] - py))
                            / det;
                        let l3 = 1.0 - l1 - l2;
                        let eps = -1e-4;
                        if l1 < eps || l2 < eps || l3 < eps {
                            continue;
                        }
                        let fu = l1 * fuv[0][0] + l2 * fuv[1][0] + l3 * fuv[2][0];
                        let fv = l1 * fuv[0][1] + l2 * fuv[1][1] + l3 * fuv[2][1];
                        out.push((y * w + x, bilinear(&cells, cw, ch, fu, fv)));
                    }
                }
            }
            out
        })
        .collect();
    let mut img = vec![[0f32; 4]; w * h];
    let mut covered = vec![false; w * h];
    for (i, p) in baked.into_iter().flatten() {
        img[i] = p;
        covered[i] = true;
    }
    let empty = covered.iter().filter(|&&c| !c).count();
    dilate(&mut img, &mut covered, w, h);
    let levels = full_levels(w, h).min(mip_cap.max(1));
    let mut a = TextureArray::new(
        format!("atlas_{w}x{h}"),
        ArrayKind::Atlas,
        None,
        plan.format,
        w,
        h,
        1,
        levels,
    );
    let mut outs: Vec<&mut [u8]> = a.levels.iter_mut().map(|l| l.as_mut_slice()).collect();
    // Sampled as it is: no coverage division (A is the source alpha, or 1).
    store_chain(plan.format, img, w, h, false, &mut outs);
    let bake = AtlasBake {
        unwrapped: u,
        padding,
        texels_per_unit,
        empty_share: empty as f64 / (w * h) as f64,
    };
    Ok((a, bake))
}

/// Fills every uncovered texel from the nearest covered one (breadth first over the four
/// neighbours, in a fixed order), as atlas tools dilate their padding.
fn dilate(img: &mut [Px], covered: &mut [bool], w: usize, h: usize) {
    let mut queue: std::collections::VecDeque<usize> = (0..w * h).filter(|&i| covered[i]).collect();
    while let Some(i) = queue.pop_front() {
        let (x, y) = (i % w, i / w);
        let mut visit = |j: usize| {
            if !covered[j] {
                covered[j] = true;
                img[j] = img[i];
                queue.push_back(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < w {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - w);
        }
        if y + 1 < h {
            visit(i + w);
        }
    }
}
