//! The corner-sampled arrays of the discard runtime (Purnomo et al., §4.2): level 0 from the
//! 4-tap kernels, and the boundary agreement after every face is done: each vertex group's
//! value, the coarser side's knots along every shared edge, and the agreed edge samples
//! stored over each face's level 0.

use ptex::format::Res;

use super::scratch;
use super::signal::{planned_cells, Extended, Px, RING};
use super::texel::{clamp_unit, store, store_all, stored};
use super::Ctx;

/// The face signal along each edge at the edge's corner-sample positions (t = i/n), kept for
/// the boundary agreement after every face is done.
pub(super) type Boundary = [Vec<Px>; 4];

pub(super) fn edge_len(res: Res, e: usize) -> usize {
    if e.is_multiple_of(2) {
        res.u()
    } else {
        res.v()
    }
}

/// Corner-grid index of sample i along edge e (grid (U+1) × (V+1)).
pub(super) fn edge_sample_index(res: Res, e: usize, i: usize) -> usize {
    let (u, v) = (res.u(), res.v());
    let (x, y) = match e {
        0 => (i, 0),
        1 => (u, i),
        2 => (u - i, v),
        _ => (0, v - i),
    };
    y * (u + 1) + x
}

pub(super) fn mean(v: &[Px]) -> Option<Px> {
    if v.is_empty() {
        return None;
    }
    let mut a = [0f32; 4];
    for p in v {
        for c in 0..4 {
            a[c] += p[c];
        }
    }
    Some(a.map(|x| x / v.len() as f32))
}

impl Ctx<'_> {
    /// The corner-sampled level 0 of a face (§4.2) before the boundary agreement.
    pub(super) fn corner_samples(&self, ext: &Extended) -> Vec<Px> {
        let mut grid = ext.corner_grid(self.settings.reconstruction.weights());
        if self.unit_range {
            clamp_unit(&mut grid);
        }
        grid
    }

    /// Face f's corner-sampled level 0 into `buf` exactly as [`encode_face`](Self::encode_face)
    /// stores it: pass 2 makes it again where keeping every face's level 0 until the
    /// agreement would take more than the memory budget.
    pub(super) fn corner_level0(&self, f: usize, buf: &mut [u8]) {
        let res = self.plan.faces[f].res;
        let cells = planned_cells(&self.set.faces[f], &self.dec, res);
        let ext = Extended::build(
            &self.set.faces,
            &self.dec,
            &self.links,
            f,
            res,
            &cells,
            RING,
        );
        let grid = self.corner_samples(&ext);
        store_all(self.plan.format, &grid, self.alpha_one, buf);
        scratch::give(grid);
        scratch::give(ext.data);
        scratch::give(cells);
    }

    /// The agreed corner-sample value of every vertex group (§4.2): the mean of the member
    /// faces' signals at that point; a T-junction midpoint on a main-face edge without a
    /// sample there takes the edge's linear interpolation instead.
    pub(super) fn group_values(&self, b: &[Option<Boundary>]) -> Vec<Option<Px>> {
        let l = &self.links;
        let mut vals: Vec<Option<Px>> = l
            .groups
            .iter()
            .map(|g| {
                let mut sig: Vec<Px> = g
                    .members
                    .iter()
                    .filter_map(|&(f, c)| b[f as usize].as_ref().map(|x| x[c as usize][0]))
                    .collect();
                if let Some((f, e)) = g.t_junction {
                    let n = edge_len(self.plan.faces[f as usize].res, e as usize);
                    if n >= 2 {
                        if let Some(x) = &b[f as usize] {
                            sig.push(x[e as usize][n / 2]);
                        }
                    } else {
                        return None; // filled below
                    }
                }
                mean(&sig).map(|v| stored(self.plan.format, v))
            })
            .collect();
        for (gi, g) in l.groups.iter().enumerate() {
            if let Some((f, e)) = g.t_junction {
                if vals[gi].is_none() {
                    let (f, e) = (f as usize, e as usize);
                    let a = vals[l.corner_group[f][e] as usize];
                    let c = vals[l.corner_group[f][(e + 1) % 4] as usize];
                    if let (Some(a), Some(c)) = (a, c) {
                        // The main face's linear edge between its two stored corners, stored.
                        let m = [0, 1, 2, 3].map(|k| 0.5 * (a[k] + c[k]));
                        vals[gi] = Some(stored(self.plan.format, m));
                    }
                }
            }
        }
        vals
    }

    /// Face f's final edge samples (§4.2): agreed knots at the coarser side's positions, the
    /// finer side's others interpolated linearly between those knots as stored (see
    /// [`stored`](super::texel::stored)), corners from the vertex groups; on a mesh border the face's own signal.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn agreed_edges(
        &self,
        f: usize,
        b: &[Option<Boundary>],
        vals: &[Option<Px>],
    ) -> Option<Boundary> {
        let own = b[f].as_ref()?;
        let l = &self.links;
        let res = self.plan.faces[f].res;
        let mut out = own.clone();
        for e in 0..4 {
            let n = edge_len(res, e);
            let end_val = |t: f32| -> Option<Px> {
                if t == 0.0 {
                    vals[l.corner_group[f][e] as usize]
                } else if t == 1.0 {
                    vals[l.corner_group[f][(e + 1) % 4] as usize]
                } else {
                    l.mid_group[f][e].and_then(|g| vals[g as usize])
                }
            };
            for s in &l.segments[f][e] {
                let g = s.face as usize;
                let Some(gb) = b[g].as_ref() else { continue };
                let ng = edge_len(self.plan.faces[g].res, s.edge as usize);
                let na = n as f32 * s.len();
                let nb = ng as f32 * (s.s1 - s.s0).abs();
                // Intervals of the coarser side within the segment (0: neither side has an
                // inner sample, the segment is one linear piece between its ends).
                let knots_n = na.min(nb).floor().max(1.0) as usize;
                let (Some(v0), Some(v1)) = (end_val(s.t0), end_val(s.t1)) else {
                    continue;
                };
                let mut knots = Vec::with_capacity(knots_n + 1);
                knots.push(v0);
                for k in 1..knots_n {
                    let tau = k as f32 / knots_n as f32;
                    let ia = ((s.t0 + tau * s.len()) * n as f32).round() as usize;
                    let ib = ((s.s0 + tau * (s.s1 - s.s0)) * ng as f32).round() as usize;
                    let (pa, pb) = (own[e][ia], gb[s.edge as usize][ib]);
                    let m = [0, 1, 2, 3].map(|c| (pa[c] + pb[c]) * 0.5);
                    knots.push(stored(self.plan.format, m));
                }
                knots.push(v1);
                // The own samples inside the segment (dyadic positions: exact).
                let i0 = (s.t0 * n as f32).ceil() as usize;
                let i1 = (s.t1 * n as f32).floor() as usize;
                for i in i0..=i1.min(n) {
                    let tau = (i as f32 / n as f32 - s.t0) / s.len() * knots_n as f32;
                    let k = (tau.floor() as usize).min(knots_n - 1);
                    let fr = tau - k as f32;
                    let (a, c) = (knots[k], knots[k + 1]);
                    out[e][i] = if fr == 0.0 {
                        a
                    } else {
                        [0, 1, 2, 3].map(|q| a[q] + (c[q] - a[q]) * fr)
                    };
                }
            }
            // Corners always take the vertex value (borders included).
            if let Some(v) = end_val(0.0) {
                out[e][0] = v;
            }
            if let Some(v) = end_val(1.0) {
                out[e][n] = v;
            }
        }
        Some(out)
    }

    /// Stores face f's agreed edge samples (pass 2) into its corner-sampled level 0 `buf`.
    pub(super) fn store_agreed(
        &self,
        f: usize,
        boundaries: &[Option<Boundary>],
        vals: &[Option<Px>],
        buf: &mut [u8],
    ) {
        let Some(edges) = self.agreed_edges(f, boundaries, vals) else {
            return;
        };
        let fmt = self.plan.format;
        let res = self.plan.faces[f].res;
        let b = fmt.bytes();
        for (e, samples) in edges.iter().enumerate() {
            for (i, p) in samples.iter().enumerate() {
                let o = edge_sample_index(res, e, i) * b;
                store(fmt, *p, self.alpha_one, &mut buf[o..o + b]);
            }
        }
    }
}
