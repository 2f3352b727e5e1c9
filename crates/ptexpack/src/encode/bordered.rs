//! The bordered arrays (§4.4): each face's cells with a one-texel border from its neighbours,
//! the corner texels from the faces around each vertex, and the diagonal ghost blocks that
//! the mapped levels (bordered and corner-sampled) reach into.

use super::corner::mean;
use super::links;
use super::signal::{box_average, Extended, Px};
use super::texel::{clamp_unit, store_all};
use super::{scratch, Ctx, Layout};
use crate::plan::level_size;

impl Ctx<'_> {
    /// A face's corner cell (of its planned res) at corner c, from its source texels.
    pub(super) fn corner_cell(&self, g: usize, c: usize) -> Option<Px> {
        let r = self.plan.faces[g].res;
        let (du, dv) = (1.0 / r.u() as f32, 1.0 / r.v() as f32);
        let (u0, v0) = match c {
            0 => (0.0, 0.0),
            1 => (1.0 - du, 0.0),
            2 => (1.0 - du, 1.0 - dv),
            _ => (0.0, 1.0 - dv),
        };
        box_average(&self.set.faces[g], &self.dec, u0, u0 + du, v0, v0 + dv)
    }

    /// The bordered texel at corner c of face f (§4.4): the diagonal face's corner cell at a
    /// regular valence-4 vertex, else the mean of the other faces' corner cells at that
    /// vertex; `None` where f is alone there.
    pub(super) fn corner_value(&self, f: usize, c: usize) -> Option<Px> {
        if let Some(d) = self.links.diagonals[f][c] {
            return self.corner_cell(d.face as usize, d.corner as usize);
        }
        let g = &self.links.groups[self.links.corner_group[f][c] as usize];
        let others: Vec<Px> = g
            .members
            .iter()
            .filter(|&&(m, _)| m as usize != f)
            .filter_map(|&(m, mc)| self.corner_cell(m as usize, mc as usize))
            .collect();
        mean(&others)
    }

    /// Face f's bordered array levels (§4.4) from its extended cells. Level 0: the cells, the
    /// ghost ring as the border (the neighbours' texels) and the corner values. Levels ≥ 1
    /// (McDonald & Burley fill every level's border from the neighbours at that level): each
    /// texel box-filters the extended signal over its footprint through the shared mapping,
    /// and the outer texels' footprints reach up to one cell past the face, where the ghosts
    /// hold the neighbour's texels in f's frame (§3.2 rotations, T-junction halves, and a
    /// neighbour of another resolution area-averaged onto f's cells). So across an edge
    /// between faces of one resolution, a texel reaching past the edge and the neighbour's
    /// texel over the same surface hold the same value: at level 1, whose outer texels are
    /// centred on the edges (from level 2 on, floor((2^u+2)/2^L) texels through one mapping
    /// no longer line up across an edge, and each side filters the same signal over its own
    /// footprints). Before, the boxes stopped at the face, so the outer texels of every level
    /// held the face's own texels only. The diagonal ghost blocks are made
    /// as level 0's corners are (see [`diagonal_ghosts`](Self::diagonal_ghosts)) — this
    /// changes `ext`, so it comes last.
    pub(super) fn encode_bordered(&self, f: usize, ext: &mut Extended, out: &mut [&mut [u8]]) {
        let res = self.plan.faces[f].res;
        let (w, h) = (res.u(), res.v());
        let fmt = self.plan.format;
        let (bw, bh) = (w + 2, h + 2);
        let mut img = scratch::take_empty(bw * bh);
        for j in -1..=h as isize {
            for i in -1..=w as isize {
                img.push(ext.at(i, j));
            }
        }
        for c in 0..4 {
            if let Some(v) = self.corner_value(f, c) {
                let (x, y) = [(0, 0), (bw - 1, 0), (bw - 1, bh - 1), (0, bh - 1)][c];
                img[y * bw + x] = v;
            }
        }
        if self.unit_range {
            clamp_unit(&mut img);
        }
        let Some((first, rest)) = out.split_first_mut() else {
            return;
        };
        store_all(fmt, &img, self.alpha_one, first);
        scratch::give(img);
        if rest.is_empty() {
            return;
        }
        // A side reaches into the ghosts only where a neighbour lies beyond it.
        let linked = [0, 1, 2, 3].map(|e| !self.links.segments[f][e].is_empty());
        self.diagonal_ghosts(f, ext, linked);
        let (open_u, open_v) = ([linked[3], linked[1]], [linked[0], linked[2]]);
        for (l, out) in rest.iter_mut().enumerate() {
            let l = l as u32 + 1;
            let (wu, wv) = (
                self.axis_weights(Layout::Bordered { open: open_u }, w, level_size(bw, l)),
                self.axis_weights(Layout::Bordered { open: open_v }, h, level_size(bh, l)),
            );
            let mut lv = ext.mapped_level_with(&wu, &wv);
            if self.unit_range {
                clamp_unit(&mut lv);
            }
            store_all(fmt, &lv, self.alpha_one, out);
            scratch::give(lv);
        }
    }

    /// Replaces face f's 2 × 2 diagonal ghost blocks, at corners whose both sides are linked,
    /// with what lies beyond the vertex as level 0's corners take it: at a regular valence-4
    /// vertex the diagonal face's source texels area-averaged over each ghost cell's
    /// footprint, carried into the diagonal face's frame by its rotation about the shared
    /// corner; elsewhere (no one face there) the mean of the other faces' corner cells. The
    /// extrapolation [`Extended::build`](super::signal::Extended::build) leaves there (g(i,j) = g(i,j') + g(i',j) − g(i',j'))
    /// knows nothing of the diagonal face and reaches −1 and 2 at a hard step. Corners with an
    /// open side keep it: the boxes stop at the face there, and the extrapolation is what
    /// level 0's border holds along that side.
    pub(super) fn diagonal_ghosts(&self, f: usize, ext: &mut Extended, linked: [bool; 4]) {
        let res = self.plan.faces[f].res;
        let (w, h) = (res.u() as isize, res.v() as isize);
        for c in 0..4 {
            // Corner c lies between edges c − 1 and c (§3.2: edge c starts at corner c).
            if !(linked[(c + 3) % 4] && linked[c]) {
                continue;
            }
            let is = if c == 0 || c == 3 {
                [-2, -1]
            } else {
                [w, w + 1]
            };
            let js = if c < 2 { [-2, -1] } else { [h, h + 1] };
            match self.links.diagonals[f][c] {
                Some(d) => {
                    let (cu, cv) = links::corner_uv(c);
                    let (du, dv) = links::corner_uv(d.corner as usize);
                    // Offsets from the shared vertex turn with the frames (a quarter turn
                    // takes (x, y) to (−y, x), §3.2).
                    let to_d = |u: f32, v: f32| {
                        let (mut x, mut y) = (u - cu, v - cv);
                        for _ in 0..d.rot {
                            (x, y) = (-y, x);
                        }
                        (du + x, dv + y)
                    };
                    let g = &self.set.faces[d.face as usize];
                    for j in js {
                        for i in is {
                            let (a0, b0) = to_d(i as f32 / w as f32, j as f32 / h as f32);
                            let (a1, b1) =
                                to_d((i + 1) as f32 / w as f32, (j + 1) as f32 / h as f32);
                            let (u0, u1, v0, v1) = (a0.min(a1), a0.max(a1), b0.min(b1), b0.max(b1));
                            if let Some(p) = box_average(g, &self.dec, u0, u1, v0, v1) {
                                ext.set(i, j, p);
                            }
                        }
                    }
                }
                None => {
                    if let Some(p) = self.corner_value(f, c) {
                        for j in js {
                            for i in is {
                                ext.set(i, j, p);
                            }
                        }
                    }
                }
            }
        }
    }
}
