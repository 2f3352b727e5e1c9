//! Stage **atlas** (the conventional baseline the verifier measures the Ptex runtimes
//! against): unwraps the Ptex faces' triangles into one UV atlas with xatlas, at a texel
//! density given by the caller (the Ptex data's own), with padding between the charts. The
//! encode stage bakes the face signal into it (`encode::atlas`); this stage only owns the
//! unwrap. xatlas packs with its own fixed-seed random search, single-threaded, so the same
//! triangles give the same atlas. The library is compiled from `vendor/xatlas/` (build.rs):
//! xatlas-rs 0.1.3's copy with speed-ups that give the same charts and packing, bit for bit
//! (`vendor/xatlas/README.md`; a test below pins five unwraps to the unpatched library's).

mod ffi;

use std::collections::HashMap;

#[derive(Debug, thiserror::Error)]
pub enum AtlasError {
    #[error("atlas: {0}")]
    Unwrap(String),
    #[error("atlas: {width}x{height} texels is over the limit of {limit} per side (lower the texel density: --max-res or --texel-density)")]
    TooLarge { width: u32, height: u32, limit: u32 },
}

/// How [`unwrap`] lays the charts out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtlasOptions {
    /// Atlas texels per world unit.
    pub texels_per_unit: f32,
    /// Texels between charts (xatlas' conservative padding).
    pub padding: u32,
}

/// The largest atlas side accepted (a GPU's usual 2D limit).
pub const MAX_ATLAS_SIDE: u32 = 16384;

/// The unwrapped atlas. Triangle t is face t / 2's triangle t % 2: corners (0, 1, 2) or
/// (0, 2, 3) of the face (uv (0,0), (1,0), (1,1), (0,1)).
#[derive(Debug, Clone, PartialEq)]
pub struct Unwrapped {
    pub width: u32,
    pub height: u32,
    /// Per triangle, its corners' atlas positions in texels (x right, y down the rows).
    pub uv: Vec<[[f32; 2]; 3]>,
    /// Per triangle, its chart.
    pub chart: Vec<u32>,
    pub charts: u32,
    /// Share of the atlas the charts cover, as xatlas measures it.
    pub utilization: f32,
}

/// The face-frame uv of triangle `t`'s corners.
pub fn triangle_face_uv(t: usize) -> [[f32; 2]; 3] {
    if t.is_multiple_of(2) {
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    } else {
        [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    }
}

/// Owns an `xatlas::Atlas` for the length of one unwrap.
struct Handle(*mut ffi::Atlas);

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: made by ffi::Create, destroyed once.
        unsafe { ffi::Destroy(self.0) }
    }
}

/// Unwraps quads given by their corners (uv (0,0), (1,0), (1,1), (0,1)), two triangles each.
/// Corners at the same position are one vertex, so charts grow across face edges.
pub fn unwrap(quads: &[[[f32; 3]; 4]], options: &AtlasOptions) -> Result<Unwrapped, AtlasError> {
    if quads.is_empty() {
        return Err(AtlasError::Unwrap("no faces".into()));
    }
    if !(options.texels_per_unit > 0.0 && options.texels_per_unit.is_finite()) {
        return Err(AtlasError::Unwrap(format!(
            "texel density {} is not a positive number",
            options.texels_per_unit
        )));
    }
    // Positions far beyond any asset's make xatlas's float arithmetic meaningless.
    if let Some(f) = quads
        .iter()
        .position(|q| q.iter().flatten().any(|c| !c.is_finite() || c.abs() > 1e18))
    {
        return Err(AtlasError::Unwrap(format!(
            "face {f}: a corner is not finite or beyond 1e18 units"
        )));
    }
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut indices: Vec<u32> = Vec::with_capacity(quads.len() * 6);
    for q in quads {
        let mut id = |p: [f32; 3]| {
            *ids.entry(p.map(f32::to_bits)).or_insert_with(|| {
                positions.push(p);
                (positions.len() - 1) as u32
            })
        };
        let c = q.map(&mut id);
        indices.extend_from_slice(&[c[0], c[1], c[2], c[0], c[2], c[3]]);
    }
    let n_index = u32::try_from(indices.len())
        .map_err(|_| AtlasError::Unwrap(format!("{} faces are too many", quads.len())))?;
    let decl = ffi::MeshDecl {
        vertexCount: positions.len() as u32,
        vertexPositionData: positions.as_ptr().cast(),
        vertexPositionStride: 12,
        vertexNormalData: std::ptr::null(),
        vertexNormalStride: 0,
        vertexUvData: std::ptr::null(),
        vertexUvStride: 0,
        indexCount: n_index,
        indexData: indices.as_ptr().cast(),
        indexOffset: 0,
        indexFormat: ffi::INDEX_FORMAT_UINT32,
        faceIgnoreData: std::ptr::null(),
    };
    // SAFETY: Create returns a fresh atlas; decl points at live arrays of the declared sizes
    // (xatlas copies them); the options are plain values; the outputs are read before Drop.
    let atlas = Handle(unsafe { ffi::Create() });
    if atlas.0.is_null() {
        return Err(AtlasError::Unwrap("xatlas could not allocate".into()));
    }
    let err = unsafe { ffi::AddMesh(atlas.0, &decl) };
    if err != 0 {
        return Err(AtlasError::Unwrap(format!(
            "xatlas refused the mesh (error {err})"
        )));
    }
    let pack = ffi::PackOptions {
        texelsPerUnit: options.texels_per_unit,
        // Keep the density: charts are not scaled down below the atlas limit.
        maxChartSize: MAX_ATLAS_SIDE,
        conservative: true,
        padding: options.padding,
        ..Default::default()
    };
    unsafe {
        ffi::Generate(
            atlas.0,
            ffi::ChartOptions::default(),
            None,
            pack,
            None,
            std::ptr::null_mut(),
        )
    };
    // SAFETY: after Generate the atlas holds meshCount meshes with the arrays their counts
    // give; everything is copied out before `atlas` drops.
    let a = unsafe { &*atlas.0 };
    if a.meshCount != 1 || a.meshes.is_null() || a.width == 0 || a.height == 0 {
        return Err(AtlasError::Unwrap(format!(
            "xatlas made {} meshes, a {}x{} atlas",
            a.meshCount, a.width, a.height
        )));
    }
    if a.width > MAX_ATLAS_SIDE || a.height > MAX_ATLAS_SIDE {
        return Err(AtlasError::TooLarge {
            width: a.width,
            height: a.height,
            limit: MAX_ATLAS_SIDE,
        });
    }
    let m = unsafe { &*a.meshes };
    if m.indexCount != n_index || m.indexArray.is_null() || m.vertexArray.is_null() {
        return Err(AtlasError::Unwrap(format!(
            "xatlas returned {} indices for {n_index}",
            m.indexCount
        )));
    }
    let out_idx = unsafe { std::slice::from_raw_parts(m.indexArray, m.indexCount as usize) };
    let verts = unsafe { std::slice::from_raw_parts(m.vertexArray, m.vertexCount as usize) };
    let utilization = if a.utilization.is_null() {
        0.0
    } else {
        unsafe { *a.utilization }
    };

    // Charts: triangles sharing an output vertex (xatlas splits vertices at chart borders).
    let mut parent: Vec<u32> = (0..verts.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    let mut uv = Vec::with_capacity(indices.len() / 3);
    for (t, tri) in out_idx.chunks_exact(3).enumerate() {
        let mut corners = [[0f32; 2]; 3];
        for (k, &i) in tri.iter().enumerate() {
            let v = verts.get(i as usize).ok_or_else(|| {
                AtlasError::Unwrap(format!("triangle {t}: vertex {i} out of range"))
            })?;
            // xatlas leaves out triangles with no area; they keep uv (0, 0) and draw nothing.
            corners[k] = if v.atlasIndex < 0 { [0.0, 0.0] } else { v.uv };
        }
        let (a0, b0) = (find(&mut parent, tri[0]), find(&mut parent, tri[1]));
        parent[b0 as usize] = a0;
        let c0 = find(&mut parent, tri[2]);
        let a1 = find(&mut parent, tri[0]);
        parent[c0 as usize] = a1;
        uv.push(corners);
    }
    let mut chart_of_root: HashMap<u32, u32> = HashMap::new();
    let chart: Vec<u32> = out_idx
        .chunks_exact(3)
        .map(|tri| {
            let r = find(&mut parent, tri[0]);
            let n = chart_of_root.len() as u32;
            *chart_of_root.entry(r).or_insert(n)
        })
        .collect();
    Ok(Unwrapped {
        width: a.width,
        height: a.height,
        uv,
        chart,
        charts: chart_of_root.len() as u32,
        utilization,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<[[f32; 3]; 4]> {
        let mut q = Vec::new();
        for y in 0..n {
            for x in 0..n {
                let p = |i: usize, j: usize| [i as f32, j as f32, 0.0];
                q.push([p(x, y), p(x + 1, y), p(x + 1, y + 1), p(x, y + 1)]);
            }
        }
        q
    }

    /// A quad grid over (u, v) in [0, 1]², positions from `at`.
    fn surface(n: usize, m: usize, at: impl Fn(f32, f32) -> [f32; 3]) -> Vec<[[f32; 3]; 4]> {
        let p = |i: usize, j: usize| at(i as f32 / n as f32, j as f32 / m as f32);
        let mut q = Vec::new();
        for j in 0..m {
            for i in 0..n {
                q.push([p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)]);
            }
        }
        q
    }

    /// A fixed pseudo-random sequence in [0, 1) (a 64-bit LCG, high bits).
    fn lcg(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// FNV-1a over everything an unwrap returns.
    fn digest(u: &Unwrapped) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut mix = |v: u32| {
            for b in v.to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        };
        mix(u.width);
        mix(u.height);
        mix(u.charts);
        mix(u.utilization.to_bits());
        for (t, c) in u.uv.iter().zip(&u.chart) {
            for p in t {
                mix(p[0].to_bits());
                mix(p[1].to_bits());
            }
            mix(*c);
        }
        h
    }

    /// The unwraps xatlas 0.1.3 as xatlas-rs ships it made of these meshes (flat, curved,
    /// closed, many components, many small charts): the library's speed-ups
    /// (vendor/xatlas/README.md) must give the same charts and packing, bit for bit.
    #[test]
    fn the_unwraps_are_the_unpatched_librarys() {
        use std::f32::consts::PI;
        let opts = |t: f32| AtlasOptions {
            texels_per_unit: t,
            padding: 4,
        };
        type Mesh = (&'static str, Vec<[[f32; 3]; 4]>, f32);
        let mut meshes: Vec<Mesh> = vec![
            ("flat", surface(32, 32, |u, v| [u, v, 0.0]), 4096.0),
            (
                "bumps",
                surface(24, 20, |u, v| {
                    [u, v, 0.4 * (9.0 * u).sin() * (7.0 * v).cos()]
                }),
                1500.0,
            ),
            (
                "sphere",
                surface(24, 12, |u, v| {
                    [
                        (2.0 * PI * u).cos() * (PI * v).sin(),
                        (2.0 * PI * u).sin() * (PI * v).sin(),
                        (PI * v).cos(),
                    ]
                }),
                300.0,
            ),
        ];
        let mut r = lcg(7);
        let heights: Vec<f32> = (0..17 * 17).map(|_| 0.3 * r()).collect();
        meshes.push((
            "noisy",
            surface(16, 16, |u, v| {
                let (i, j) = ((u * 16.0).round() as usize, (v * 16.0).round() as usize);
                [u, v, heights[j * 17 + i]]
            }),
            1500.0,
        ));
        let mut patches = Vec::new();
        for _ in 0..12 {
            let (ox, oy, oz, a) = (10.0 * r(), 10.0 * r(), 10.0 * r(), PI * r());
            patches.extend(surface(4, 3, |u, v| {
                [ox + u * a.cos(), oy + v, oz + u * a.sin() + 0.2 * u * v]
            }));
        }
        meshes.push(("patches", patches, 200.0));
        let got: Vec<(&str, u64)> = meshes
            .iter()
            .map(|(n, q, t)| (*n, digest(&unwrap(q, &opts(*t)).expect("unwrap"))))
            .collect();
        let want: [(&str, u64); 5] = [
            ("flat", 0x5195_8355_6dd4_79d9),
            ("bumps", 0x9272_61c9_60b1_265a),
            ("sphere", 0x6a16_753a_273a_c832),
            ("noisy", 0x6aaf_faef_d69d_2f89),
            ("patches", 0xf4ce_3261_5eaf_98b2),
        ];
        assert_eq!(got, want);
    }

    #[test]
    fn a_flat_grid_unwraps_at_the_density_asked_for() {
        let u = unwrap(
            &grid(4),
            &AtlasOptions {
                texels_per_unit: 16.0,
                padding: 2,
            },
        )
        .expect("unwrap");
        assert_eq!(u.uv.len(), 32);
        // One flat chart of 4 x 4 units at 16 texels per unit, plus padding.
        assert_eq!(u.charts, 1, "{u:?}");
        assert!(
            (64..=80).contains(&u.width) && (64..=80).contains(&u.height),
            "{}x{}",
            u.width,
            u.height
        );
        let again = unwrap(
            &grid(4),
            &AtlasOptions {
                texels_per_unit: 16.0,
                padding: 2,
            },
        )
        .expect("unwrap");
        assert_eq!(u, again, "deterministic");
    }
}
