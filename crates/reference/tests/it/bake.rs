//! The bake against closed forms: texels of a linear signal are its values at texel centres,
//! texels of a quadratic one its exact analytic averages (planar affine faces, where the uv →
//! 3-D map is affine and both face maps agree).

use reference::procedural::{bake, bake_face, gauss_legendre, BakeSettings, FaceMap, Quadrature};
use reference::{Face, SurfacePoint};

/// A tilted, skewed parallelogram in 3-D: p(u, v) = o + u·a + v·b, with 8×4 texels.
fn parallelogram() -> (Face, [f64; 3], [f64; 3], [f64; 3]) {
    let (o, a, b) = ([0.3, -0.2, 0.5], [1.2, 0.3, -0.4], [0.25, 0.9, 0.6]);
    let add = |p: [f64; 3], q: [f64; 3]| [p[0] + q[0], p[1] + q[1], p[2] + q[2]];
    let face = Face {
        id: 42,
        res: [3, 2],
        corners: [o, add(o, a), add(add(o, a), b), add(o, b)],
    };
    (face, o, a, b)
}

#[test]
fn linear_signal_bakes_to_its_texel_centre_values() {
    let (face, o, a, b) = parallelogram();
    let g = [[0.7, -0.3, 0.2], [0.1, 0.5, -0.6], [-0.4, 0.2, 0.9]];
    let f = |at: &SurfacePoint| {
        [0, 1, 2].map(|c| 0.5 + g[c][0] * at.p[0] + g[c][1] * at.p[1] + g[c][2] * at.p[2])
    };
    for map in [FaceMap::Triangles, FaceMap::Bilinear] {
        for quadrature in [
            Quadrature::GaussLegendre(1),
            Quadrature::GaussLegendre(3),
            Quadrature::Midpoint(4),
        ] {
            let baked = bake_face(&face, 0, &f, &BakeSettings { quadrature, map });
            assert_eq!((baked.width(), baked.height(), baked.id), (8, 4, 42));
            for j in 0..4 {
                for i in 0..8 {
                    let (u, v) = ((i as f64 + 0.5) / 8.0, (j as f64 + 0.5) / 4.0);
                    let p = [0, 1, 2].map(|k| o[k] + u * a[k] + v * b[k]);
                    let want = f(&SurfacePoint {
                        face: 42,
                        index: 0,
                        uv: [u, v],
                        p,
                    });
                    let got = baked.texel(i, j);
                    for c in 0..3 {
                        assert!(
                            (got[c] as f64 - want[c]).abs() < 1e-6,
                            "{map:?} {quadrature:?} texel ({i},{j})"
                        );
                    }
                }
            }
        }
    }
}

/// Mean over [u0,u1]×[v0,v1] of the product of two affine functions l = c + α u + β v.
fn mean_product(l1: [f64; 3], l2: [f64; 3], u: [f64; 2], v: [f64; 2]) -> f64 {
    let mu = (u[0] + u[1]) / 2.0;
    let mv = (v[0] + v[1]) / 2.0;
    let uu = (u[0] * u[0] + u[0] * u[1] + u[1] * u[1]) / 3.0;
    let vv = (v[0] * v[0] + v[0] * v[1] + v[1] * v[1]) / 3.0;
    let [c1, a1, b1] = l1;
    let [c2, a2, b2] = l2;
    c1 * c2
        + c1 * (a2 * mu + b2 * mv)
        + c2 * (a1 * mu + b1 * mv)
        + a1 * a2 * uu
        + (a1 * b2 + a2 * b1) * mu * mv
        + b1 * b2 * vv
}

#[test]
fn quadratic_signal_bakes_to_its_exact_texel_averages() {
    let (face, o, a, b) = parallelogram();
    // f = (x², y·z + x, z² − 2 x·y): quadratic in (u, v) through the affine map.
    let f = |at: &SurfacePoint| {
        let [x, y, z] = at.p;
        [x * x, y * z + x, z * z - 2.0 * x * y]
    };
    let coord = |k: usize| [o[k], a[k], b[k]]; // x, y, z as affine functions of (u, v)
    let one = [1.0, 0.0, 0.0];
    // Gauss–Legendre with 2 points is exact to degree 3; Midpoint is not (it must differ).
    let settings = BakeSettings {
        quadrature: Quadrature::GaussLegendre(2),
        map: FaceMap::Triangles,
    };
    let baked = bake(std::slice::from_ref(&face), &f, &settings);
    let midpoint = bake_face(
        &face,
        0,
        &f,
        &BakeSettings {
            quadrature: Quadrature::Midpoint(2),
            map: FaceMap::Bilinear,
        },
    );
    let mut midpoint_err = 0.0f64;
    for j in 0..4 {
        for i in 0..8 {
            let u = [i as f64 / 8.0, (i + 1) as f64 / 8.0];
            let v = [j as f64 / 4.0, (j + 1) as f64 / 4.0];
            let (x, y, z) = (coord(0), coord(1), coord(2));
            let want = [
                mean_product(x, x, u, v),
                mean_product(y, z, u, v) + mean_product(x, one, u, v),
                mean_product(z, z, u, v) - 2.0 * mean_product(x, y, u, v),
            ];
            let got = baked[0].texel(i, j);
            let mid = midpoint.texel(i, j);
            for c in 0..3 {
                assert!(
                    (got[c] as f64 - want[c]).abs() < 2e-6,
                    "texel ({i},{j}) channel {c}: {} vs {}",
                    got[c],
                    want[c]
                );
                midpoint_err = midpoint_err.max((mid[c] as f64 - want[c]).abs());
            }
        }
    }
    assert!(
        midpoint_err > 1e-5,
        "the check must be able to tell an inexact rule"
    );
}

#[test]
fn gauss_legendre_integrates_polynomials_exactly() {
    for n in 1..=8u32 {
        let rule = gauss_legendre(n);
        assert!((rule.iter().map(|r| r.1).sum::<f64>() - 1.0).abs() < 1e-14);
        for deg in 0..2 * n {
            let got: f64 = rule.iter().map(|&(x, w)| w * x.powi(deg as i32)).sum();
            assert!(
                (got - 1.0 / (deg + 1) as f64).abs() < 1e-13,
                "n {n} degree {deg}"
            );
        }
    }
}

#[test]
fn baked_faces_feed_the_ptex_writer() {
    use ptex::format::FaceInfo;
    let (face, ..) = parallelogram();
    let f = |at: &SurfacePoint| [at.uv[0], at.uv[1], 0.25];
    let baked = bake_face(&face, 0, &f, &BakeSettings::default());
    let input = baked.face_input(FaceInfo::default());
    assert_eq!((input.info.res.ulog2, input.info.res.vlog2), (3, 2));
    let spec = reference::procedural::baked_texture_spec();
    let bytes = ptex::write::encode_ptex(&spec, &[input], &[]).unwrap();
    assert!(bytes.starts_with(b"Ptex"));
}
