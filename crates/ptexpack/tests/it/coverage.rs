//! Coverage (DESIGN §4.1): a CPU emulation of bilinear and trilinear sampling with a
//! clamp-to-border transparent-black sampler on the written arrays returns W = 1 inside a face
//! and W = the exact footprint fraction near edges and corners — from A where it holds
//! coverage, from the "one" arrays where the source has a real alpha.

use ptexpack::encode::{ArrayKind, TextureArray};
use ptexpack::settings::Runtime;

use crate::common::*;

/// Bilinear sample of channel `ch` of layer `layer`, level `l`, at texture coordinate (s, t)
/// with transparent black outside.
fn bilinear(a: &TextureArray, layer: usize, l: usize, s: f64, t: f64, ch: usize) -> f64 {
    let (w, h) = a.level_dims(l);
    let (x, y) = (s * w as f64 - 0.5, t * h as f64 - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let mut acc = 0.0;
    for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
            let (xi, yi) = (x0 as i64 + dx, y0 as i64 + dy);
            if xi < 0 || yi < 0 || xi >= w as i64 || yi >= h as i64 {
                continue;
            }
            acc += wx * wy * a.texel(l, layer, xi as usize, yi as usize)[ch] as f64;
        }
    }
    acc
}

/// The exact fraction of a one-texel box footprint at level l that lies on the texture.
fn fraction(n: usize, s: f64) -> f64 {
    let x = s * n as f64;
    ((x + 0.5).min(n as f64) - (x - 0.5).max(0.0)).clamp(0.0, 1.0)
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Checks every coverage array of `kind` (channel `ch`), returns (samples, interior samples,
/// max |W − expected|).
fn check(arrays: Vec<&TextureArray>, ch: usize) -> (usize, usize, f64) {
    let mut rng = Lcg(7);
    let (mut n, mut inner, mut max) = (0, 0, 0f64);
    for a in arrays {
        let levels = a.levels.len();
        for _ in 0..400 {
            let (s, t) = (rng.next() * 1.4 - 0.2, rng.next() * 1.4 - 0.2);
            let lod = rng.next() * (levels - 1) as f64;
            let layer = (rng.next() * a.layers as f64) as usize % a.layers as usize;
            let (l0, fr) = (lod.floor() as usize, lod.fract());
            let l1 = (l0 + 1).min(levels - 1);
            let w_at = |l: usize| bilinear(a, layer, l, s, t, ch);
            let want_at = |l: usize| {
                let (w, h) = a.level_dims(l);
                fraction(w, s) * fraction(h, t)
            };
            // Bilinear at level 0, then trilinear.
            let e0 = (w_at(0) - want_at(0)).abs();
            let got = (1.0 - fr) * w_at(l0) + fr * w_at(l1);
            let want = (1.0 - fr) * want_at(l0) + fr * want_at(l1);
            let e = e0.max((got - want).abs());
            assert!(
                e < 1e-3,
                "{}: W {got} vs {want} at ({s}, {t}) lod {lod}",
                a.name
            );
            let (w, h) = a.level_dims(0);
            if fraction(w, s) == 1.0 && fraction(h, t) == 1.0 {
                assert!((w_at(0) - 1.0).abs() < 1e-3);
                inner += 1;
            }
            max = max.max(e);
            n += 1;
        }
    }
    (n, inner, max)
}

#[test]
fn coverage_in_alpha_is_the_footprint_fraction() {
    if shared_fixtures("converts the reference cube").is_none() {
        return;
    }
    let c = run(&settings(
        Some(generated("cube.obj")),
        generated("cube_rgb8.ptx"),
        &[Runtime::Discard, Runtime::DiscardPlain],
    ));
    assert_eq!(
        c.encoded.arrays_of(ArrayKind::CornerOne).count(),
        0,
        "no one-arrays without alpha"
    );
    for kind in [ArrayKind::Corner, ArrayKind::Cell] {
        let (n, inner, max) = check(c.encoded.arrays_of(kind).collect(), 3);
        eprintln!("{kind:?} (W in A): {n} samples, {inner} interior, max |W - fraction| {max:.1e}");
    }
}

#[test]
fn coverage_from_one_arrays_with_real_alpha() {
    if shared_fixtures("converts the reference f16 cube with alpha").is_none() {
        return;
    }
    let c = run(&settings(
        Some(generated("cube.obj")),
        generated("cube_rgba_f16.ptx"),
        &[Runtime::Discard, Runtime::Traverse],
    ));
    assert!(c.plan.separate_coverage);
    for kind in [ArrayKind::CornerOne, ArrayKind::CellOne] {
        let arrays: Vec<_> = c.encoded.arrays_of(kind).collect();
        assert_eq!(arrays.len(), c.plan.classes.len());
        assert!(arrays.iter().all(|a| a.layers == 1));
        let (n, inner, max) = check(arrays, 0);
        eprintln!("{kind:?}: {n} samples, {inner} interior, max |W - fraction| {max:.1e}");
    }
}
