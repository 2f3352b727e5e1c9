//! No overshoot past the source's range (DESIGN §4.2): an integer source holds values in
//! [0, 1], so no stored sample of any runtime's arrays may leave [0, 1] — not where the
//! sharper corner-sample kernel's negative lobes meet a hard 0/1 step, nor where ghosts are
//! extrapolated beyond a mesh border. With f16 storage nothing clamps on the way to the file,
//! so this is checked on what the KTX2 files hold.

use ptex::format::{DataType, Res};
use ptexpack::encode::load;
use ptexpack::settings::{FloatFormat, Runtime};
use testkit::source;
use testkit::Scratch;

use crate::common::*;
use source::*;

/// Hard steps: a one-texel checker, a single bright texel in black, 4-texel blocks, and a
/// half-black half-white face, by face; channels differ so that all three kinds appear.
fn steps(f: usize, i: usize, j: usize, _uv: [f64; 2], _p: [f64; 3]) -> [f64; 3] {
    let checker = ((i + j) % 2) as f64;
    let single = f64::from(i == 3 && j == 2);
    let blocks = ((i / 4 + j / 4) % 2) as f64;
    let half = f64::from(i >= 4);
    match f % 3 {
        0 => [checker, single, blocks],
        1 => [single, blocks, half],
        _ => [blocks, half, checker],
    }
}

#[test]
fn integer_sources_stay_in_range_in_every_array() {
    let dir = Scratch::new("convert_overshoot");
    // An open grid (mesh borders, valence-4 vertices, mixed resolutions, rotated frames) and
    // the example cube (closed, valence 3).
    let grid = rotated_grid(3, 3, &|f| f % 4);
    let grid_res: Vec<Res> = (0..9)
        .map(|f| [Res::new(3, 3), Res::new(4, 3), Res::new(3, 4)][f % 3])
        .collect();
    let (cube, cube_res) = ptexpack::input::synth::example_cube().unwrap();
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    let mut checked = 0usize;
    for (dt, tag) in [(DataType::U16, "u16"), (DataType::U8, "u8")] {
        for (mesh, res, name) in [(&grid, &grid_res, "grid"), (&cube, &cube_res, "cube")] {
            let ptx = write_source(&dir, &format!("{name}_{tag}.ptx"), mesh, res, dt, &steps);
            let mut s = settings(None, ptx, &Runtime::per_face());
            s.float_format = FloatFormat::F16;
            let c = run(&s);
            // Per array kind, so that a failure says which runtime's data overshoots.
            let mut kinds: std::collections::BTreeMap<&str, (f32, f32)> = Default::default();
            for a in &c.encoded.arrays {
                let (alo, ahi) = kinds
                    .entry(a.kind.name())
                    .or_insert((f32::INFINITY, f32::NEG_INFINITY));
                let b = a.format.bytes();
                for level in &a.levels {
                    for t in level.chunks_exact(b) {
                        for v in load(a.format, t) {
                            *alo = alo.min(v);
                            *ahi = ahi.max(v);
                            checked += 1;
                        }
                    }
                }
            }
            eprintln!(
                "{name} {tag} ({:?}): stored samples in {kinds:?}",
                c.plan.format
            );
            for (alo, ahi) in kinds.values() {
                lo = lo.min(*alo);
                hi = hi.max(*ahi);
            }
        }
    }
    assert!(checked > 10_000);
    assert!(lo >= 0.0 && hi <= 1.0, "stored samples reach [{lo}, {hi}]");
}
