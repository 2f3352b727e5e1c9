//! The triangle-mesh filter (§17.8, PtexTriangleFilter/Kernel): an elliptical gaussian in
//! barycentric space, split across the three edges and accumulated over the even (upright)
//! and odd (inverted) texels of each face.

use super::cache::Texels;
use super::{calc_res, fmax, fmin, PtexFilter, Query};
use crate::error::PtexError;
use crate::format::Res;

/// Recursion bound for edge crossings (each crossing shrinks the kernel; broken adjacency
/// must not overflow the stack).
const MAX_DEPTH: u32 = 32;

#[derive(Debug, Clone, Copy)]
struct TriKernel {
    l: i32,
    u: f32,
    v: f32,
    u1: f32,
    v1: f32,
    w1: f32,
    u2: f32,
    v2: f32,
    w2: f32,
    a: f32,
    b: f32,
    c: f32,
}

pub(super) fn eval(f: &PtexFilter<'_>, out: &mut [f32], q: &Query) -> Result<(), PtexError> {
    let Some(fi) = f.face_info(q.face as i32) else {
        return Ok(());
    };
    if fi.is_nb_constant() {
        f.write_constant(out, q.face, q.first);
        return Ok(());
    }
    let u = q.u.clamp(0.0, 1.0);
    let v = q.v.clamp(0.0, 1.0);
    let k = build(u, v, q, fi.res.u() as f32);
    let mut cx = Ctx {
        f,
        first: q.first,
        acc: vec![0.0; out.len()],
        weight: 0.0,
    };
    cx.split_and_apply(k, q.face as i32, 0)?;
    // W = 0 (no texel reached) gives NaN, as in the reference.
    let s = 1.0 / (cx.weight * f.one);
    for (o, a) in out.iter_mut().zip(&cx.acc) {
        *o = a * s;
    }
    Ok(())
}

fn build(u: f32, v: f32, q: &Query, rface: f32) -> TriKernel {
    let sqrt3 = 1.732_050_807_568_877_2_f64 as f32;
    let (uw1, vw1, uw2, vw2) = (q.uw1, q.vw1, q.uw2, q.vw2);
    let s_ac = 0.25 * q.width * q.width;
    let s_b = -2.0 * s_ac;
    let a = (vw1 * vw1 + vw2 * vw2) * s_ac;
    let b = (uw1 * vw1 + uw2 * vw2) * s_b;
    let c = (uw1 * uw1 + uw2 * uw2) * s_ac;
    // The ellipse in the equilateral frame.
    let mut ac = 0.75 * a;
    let bc = (sqrt3 / 2.0) * (b - a);
    let mut cc = 0.25 * a - 0.5 * b + c;
    let ecc_ratio = (15.0f32 * 15.0 + 1.0) / (15.0f32 * 15.0 - 1.0);
    let x = ((ac - cc) * (ac - cc) + bc * bc).sqrt();
    let b_e = 0.5 * (ecc_ratio * x - (ac + cc));
    let t = 0.5 / rface;
    let b_t = t * t;
    let b_b = 0.25 * q.blur * q.blur;
    let bb = fmax(b_b, fmax(b_e, b_t));
    ac += bb;
    cc += bb;
    let m = ((2.0 * (ac * cc - 0.25 * bc * bc)) / (ac + cc + x)).sqrt();
    let l = calc_res(2.0 * m).max(0);
    // Back to barycentric (u, v), scaled to the kernel width 3.5.
    let a = (4.0f32 / 3.0) * ac;
    let b = (2.0 / sqrt3) * bc + a;
    let c = -0.25 * a + 0.5 * b + cc;
    let (a, b, c) = (a * 12.25, b * 12.25, c * 12.25);
    let eu = fmin(c.sqrt(), 1.0);
    let ev = fmin(a.sqrt(), 1.0);
    let ew = fmin((a - b + c).sqrt(), 1.0);
    let w = 1.0 - u - v;
    TriKernel {
        l,
        u,
        v,
        u1: u - eu,
        v1: v - ev,
        w1: w - ew,
        u2: u + eu,
        v2: v + ev,
        w2: w + ew,
        a,
        b,
        c,
    }
}

impl TriKernel {
    /// Re-expresses the kernel in the frame of the face across edge e (shared edge ae there).
    /// False for an edge pair a triangle mesh cannot have.
    fn reorient(&mut self, e: usize, ae: usize) -> bool {
        let k = *self;
        let w = 1.0 - k.u - k.v;
        let n = |x: f32| 1.0 - x;
        // (u, v, u1, v1, w1, u2, v2, w2)
        let p = match (e, ae) {
            (0, 0) => [
                n(k.u),
                -k.v,
                n(k.u2),
                -k.v2,
                n(k.w2),
                n(k.u1),
                -k.v1,
                n(k.w1),
            ],
            (0, 1) => [
                n(w),
                n(k.u),
                n(k.w2),
                n(k.u2),
                -k.v2,
                n(k.w1),
                n(k.u1),
                -k.v1,
            ],
            (0, 2) => [-k.v, n(w), -k.v2, n(k.w2), n(k.u2), -k.v1, n(k.w1), n(k.u1)],
            (1, 0) => [n(k.v), -w, n(k.v2), -k.w2, n(k.u2), n(k.v1), -k.w1, n(k.u1)],
            (1, 1) => [
                n(k.u),
                n(k.v),
                n(k.u2),
                n(k.v2),
                -k.w2,
                n(k.u1),
                n(k.v1),
                -k.w1,
            ],
            (1, 2) => [-w, n(k.u), -k.w2, n(k.u2), n(k.v2), -k.w1, n(k.u1), n(k.v1)],
            (2, 0) => [n(w), -k.u, n(k.w2), -k.u2, n(k.v2), n(k.w1), -k.u1, n(k.v1)],
            (2, 1) => [
                n(k.v),
                n(w),
                n(k.v2),
                n(k.w2),
                -k.u2,
                n(k.v1),
                n(k.w1),
                -k.u1,
            ],
            (2, 2) => [
                -k.u,
                n(k.v),
                -k.u2,
                n(k.v2),
                n(k.w2),
                -k.u1,
                n(k.v1),
                n(k.w1),
            ],
            _ => return false,
        };
        [
            self.u, self.v, self.u1, self.v1, self.w1, self.u2, self.v2, self.w2,
        ] = p;
        // The ellipse turns with the frame: rot1 for (0,1) (1,2) (2,0), rot2 for the rest of
        // the mixed pairs.
        let (a, b, c) = (k.a, k.b, k.c);
        match (e, ae) {
            (0, 1) | (1, 2) | (2, 0) => {
                self.a = c;
                self.b = 2.0 * c - b;
                self.c = a + c - b;
            }
            (0, 2) | (1, 0) | (2, 1) => {
                self.a = a + c - b;
                self.b = 2.0 * a - b;
                self.c = a;
            }
            _ => {}
        }
        true
    }
}

struct Ctx<'f, 'a> {
    f: &'f PtexFilter<'a>,
    first: usize,
    acc: Vec<f32>,
    weight: f32,
}

/// One of the two texel iterators of §17.8 step 2 (even or odd texels).
#[derive(Debug, Clone, Copy)]
struct Iter {
    cu: f32,
    cv: f32,
    u1: i32,
    v1: i32,
    w1: i32,
    u2: i32,
    v2: i32,
    w2: i32,
    a: f32,
    b: f32,
    c: f32,
    /// Row length (R for the whole face, the tile width for a tile).
    rowlen: i32,
    wscale: f32,
}

impl Iter {
    fn valid(&self) -> bool {
        self.u2 > self.u1 && self.v2 > self.v1 && self.w2 > self.w1
    }
}

impl Ctx<'_, '_> {
    fn split_and_apply(
        &mut self,
        mut k: TriKernel,
        face: i32,
        depth: u32,
    ) -> Result<(), PtexError> {
        let Some(fi) = self.f.face_info(face).copied() else {
            return Ok(());
        };
        if depth > MAX_DEPTH {
            return Ok(());
        }
        if k.u1 < 0.0 && fi.adjfaces[2] >= 0 {
            let mut ka = k;
            k.u1 = 0.0;
            ka.u2 = 0.0;
            self.apply_across_edge(ka, face, 2, depth)?;
        }
        if k.v1 < 0.0 && fi.adjfaces[0] >= 0 {
            let mut ka = k;
            k.v1 = 0.0;
            ka.v2 = 0.0;
            self.apply_across_edge(ka, face, 0, depth)?;
        }
        if k.w1 < 0.0 && fi.adjfaces[1] >= 0 {
            let mut ka = k;
            k.w1 = 0.0;
            ka.w2 = 0.0;
            self.apply_across_edge(ka, face, 1, depth)?;
        }
        self.apply(k, face)
    }

    fn apply_across_edge(
        &mut self,
        mut k: TriKernel,
        face: i32,
        e: usize,
        depth: u32,
    ) -> Result<(), PtexError> {
        let Some(fi) = self.f.face_info(face).copied() else {
            return Ok(());
        };
        let g = fi.adjfaces[e];
        if !k.reorient(e, fi.adjedge(e)) {
            return Ok(());
        }
        self.split_and_apply(k, g, depth + 1)
    }

    fn apply(&mut self, mut k: TriKernel, face: i32) -> Result<(), PtexError> {
        let Some(fi) = self.f.face_info(face).copied() else {
            return Ok(());
        };
        let l = k.l.min(fi.res.ulog2 as i32).min(fi.res.vlog2 as i32).max(0);
        k.u1 = fmax(k.u1, 0.0);
        k.v1 = fmax(k.v1, 0.0);
        k.w1 = fmax(k.w1, 0.0);
        k.u2 = fmin(k.u2, 1.0 - (k.v1 + k.w1));
        k.v2 = fmin(k.v2, 1.0 - (k.w1 + k.u1));
        k.w2 = fmin(k.w2, 1.0 - (k.u1 + k.v1));
        let r = 1i32 << l;
        let t = (1.0f64 / 3.0) as f32;
        let rf = r as f32;
        let fi_ = 1.0 / ((rf * rf) * (k.a * k.c - 0.25 * k.b * k.b));
        let (ak, bk, ck) = (k.a * fi_, k.b * fi_, k.c * fi_);
        let wscale = 1.0 / (rf * rf);
        let ic = |x: f32| (x * rf - t).ceil() as i32;
        let even = Iter {
            cu: k.u * rf - t,
            cv: k.v * rf - t,
            u1: ic(k.u1),
            v1: ic(k.v1),
            w1: ic(k.w1),
            u2: ic(k.u2),
            v2: ic(k.v2),
            w2: ic(k.w2),
            a: ak,
            b: bk,
            c: ck,
            rowlen: r,
            wscale,
        };
        let odd = Iter {
            cu: (1.0 - k.v) * rf - t,
            cv: (1.0 - k.u) * rf - t,
            u1: ic(1.0 - k.v2),
            v1: ic(1.0 - k.u2),
            w1: ic(-k.w2),
            u2: ic(1.0 - k.v1),
            v2: ic(1.0 - k.u1),
            w2: ic(-k.w1),
            a: ck,
            b: bk,
            c: ak,
            rowlen: r,
            wscale,
        };
        if !even.valid() && !odd.valid() {
            return Ok(());
        }
        let d = self.f.texels(face as usize, Res::new(l as i8, l as i8))?;
        for it in [even, odd] {
            if it.valid() {
                self.run(&d, &it);
            }
        }
        Ok(())
    }

    fn run(&mut self, d: &Texels, it: &Iter) {
        match d {
            Texels::Tiled { tu, tv, ntu, tiles } => {
                let (tu, tv) = (*tu as i32, *tv as i32);
                if tu <= 0 || tv <= 0 || it.u1 < 0 || it.v1 < 0 {
                    return;
                }
                for ty in it.v1 / tv..=(it.v2 - 1) / tv {
                    for tx in it.u1 / tu..=(it.u2 - 1) / tu {
                        let vo = ty * tv;
                        let uo = tx * tu;
                        let wo = (it.rowlen - tu) - uo - vo;
                        let ti = Iter {
                            cu: it.cu - uo as f32,
                            cv: it.cv - vo as f32,
                            u1: (it.u1 - uo).max(0),
                            u2: (it.u2 - uo).min(tu),
                            v1: (it.v1 - vo).max(0),
                            v2: (it.v2 - vo).min(tv),
                            w1: it.w1 - wo,
                            w2: it.w2 - wo,
                            rowlen: tu,
                            ..*it
                        };
                        if tx < 0 || tx as usize >= *ntu {
                            continue;
                        }
                        if let Some(t) = tiles.get(ty as usize * ntu + tx as usize) {
                            self.run_one(t, &ti);
                        }
                    }
                }
            }
            t => self.run_one(t, it),
        }
    }

    /// The texel loop of §17.8 step 3 over one array (face or tile).
    fn run_one(&mut self, d: &Texels, it: &Iter) {
        let (a, b, c) = (it.a, it.b, it.c);
        let mut wsum = 0.0f32;
        let ddq = 2.0 * a;
        let first = self.first;
        for y in it.v1..it.v2 {
            let xw = it.rowlen - y;
            let x1 = it.u1.max(xw - it.w2);
            let x2 = it.u2.min(xw - it.w1);
            let uo = x1 as f32 - it.cu;
            let vo = y as f32 - it.cv;
            let mut dq = a * (2.0 * uo + 1.0) + b * vo;
            let mut q = a * uo * uo + (b * uo + c * vo) * vo;
            for x in x1..x2 {
                if q < 1.0 {
                    let g = (-6.125 * q).exp() * it.wscale;
                    wsum += g;
                    if let Texels::Packed { .. } = d {
                        if x >= 0 && y >= 0 {
                            for (i, acc) in self.acc.iter_mut().enumerate() {
                                if let Some(p) = d.get(x as usize, y as usize, first + i) {
                                    *acc += p * g;
                                }
                            }
                        }
                    }
                }
                q += dq;
                dq += ddq;
            }
        }
        if let Texels::Constant(px) = d {
            for (i, acc) in self.acc.iter_mut().enumerate() {
                *acc += px.get(first + i).copied().unwrap_or(0.0) * wsum;
            }
        }
        self.weight += wsum;
    }
}
