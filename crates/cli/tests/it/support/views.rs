//! The view-budget tests' scene (issue 13): a plane of 8×8 faces of 128², one camera that
//! sees its near half from close and its far half from far (and misses the faces beside the
//! near rows), and one that sees none of it; written as a real asset (.obj + baked .ptx) and
//! the views as a VIEWS.json.

#![allow(dead_code)] // each test binary uses part of this

use std::path::{Path, PathBuf};

use reference::procedural::{BakeSettings, TextureDesc};
use reference::views::{ViewSpec, Views};
use reference::{Camera, Face, Scene};

/// Image side of the views (small, so CI stays fast).
pub const SIDE: u32 = 128;

/// `n × n` faces of resolution 2^res over [-1, 1]² at z = 0, face frames rotated per face
/// (neighbours meet in every rotation) and a band-limited noise texture.
pub fn plane(n: usize, res: u8, cutoff: f64) -> Scene {
    let mut faces = Vec::new();
    let s = 2.0 / n as f64;
    for j in 0..n {
        for i in 0..n {
            let (x0, y0) = (-1.0 + i as f64 * s, -1.0 + j as f64 * s);
            let q = [
                [x0, y0, 0.0],
                [x0 + s, y0, 0.0],
                [x0 + s, y0 + s, 0.0],
                [x0, y0 + s, 0.0],
            ];
            let k = (3 * i + 5 * j + i * j) % 4;
            faces.push(Face {
                id: faces.len() as u32,
                res: [res, res],
                corners: [q[k], q[(k + 1) % 4], q[(k + 2) % 4], q[(k + 3) % 4]],
            });
        }
    }
    Scene {
        name: "plane64".into(),
        width: SIDE,
        height: SIDE,
        camera: near_far_camera(),
        faces,
        texture: TextureDesc::Noise {
            seed: 11,
            cutoff,
            waves: 6,
            base: [0.5, 0.5, 0.5],
            amplitude: 0.4,
            space: Default::default(),
        },
    }
}

/// Low over the near edge of the plane, looking across it: the nearest faces about a texel
/// per pixel (those beside them outside the view), the far rows a few pixels per face.
pub fn near_far_camera() -> Camera {
    Camera {
        position: [0.0, -1.2, 0.25],
        target: [0.0, 0.3, 0.0],
        up: [0.0, 0.0, 1.0],
        fov_y_deg: 50.0,
        near: 0.05,
        far: 20.0,
    }
}

/// Below the plane, looking down and away from it: sees none of it.
pub fn away_camera() -> Camera {
    Camera {
        position: [0.0, 0.0, -0.5],
        target: [0.0, 0.0, -3.0],
        up: [0.0, 1.0, 0.0],
        fov_y_deg: 40.0,
        near: 0.05,
        far: 20.0,
    }
}

pub fn views_of(cameras: &[Camera], side: u32) -> Views {
    Views {
        views: cameras
            .iter()
            .map(|c| ViewSpec {
                camera: c.clone(),
                width: side,
                height: side,
            })
            .collect(),
    }
}

/// Writes `views` as `path`.
pub fn write_views(path: &Path, views: &Views) {
    std::fs::write(path, views.to_json()).expect("views file");
}

/// Writes `scene` as an asset in `dir`: (obj, ptx).
pub fn write_asset(scene: &Scene, dir: &Path) -> (PathBuf, PathBuf) {
    let w = reference::asset::write_scene_asset(scene, dir, &BakeSettings::default())
        .expect("scene asset");
    (w.obj, w.ptx)
}
