//! `ptexpack-engine-example OUTDIR [RUNTIME] [OUT.png]`: renders an OUTDIR converted with
//! `--layout pages` (default runtime banded), straight on from +z, 512x512 at
//! 4x MSAA.

use std::path::PathBuf;

fn main() -> Result<(), engine_example::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = args.first().map(PathBuf::from) else {
        return Err("usage: ptexpack-engine-example OUTDIR [RUNTIME] [OUT.png]".into());
    };
    let runtime = args.get(1).map_or("banded", |s| s.as_str()).parse()?;
    let out = args.get(2).map_or("engine.png", |s| s.as_str());
    let (v, _) = engine_example::mesh(&dir.join("mesh.glb"))?;
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in v.chunks_exact(6) {
        for k in 0..3 {
            (lo[k], hi[k]) = (lo[k].min(p[k]), hi[k].max(p[k]));
        }
    }
    // Straight on from +z, 40 degrees high: perspective (depth 0..1) times a translation.
    let c: [f32; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let r = (0..3).map(|k| hi[k] - lo[k]).fold(0f32, f32::max).max(1e-6);
    let (t, z, n, f) = (1.0 / 20f32.to_radians().tan(), c[2] + 2.5 * r, 0.01 * r, 10.0 * r);
    let (a, b) = (f / (n - f), n * f / (n - f));
    let view_proj = [
        [t, 0.0, 0.0, -t * c[0]],
        [0.0, t, 0.0, -t * c[1]],
        [0.0, 0.0, a, b - a * z],
        [0.0, 0.0, -1.0, z],
    ];
    let rgb = engine_example::render(&dir, runtime, view_proj, (512, 512), 4)?;
    image::save_buffer(out, &rgb, 512, 512, image::ExtendedColorType::Rgb8)?;
    println!("{out}");
    Ok(())
}
