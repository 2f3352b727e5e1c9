//! VIEWS.json: read from a file and parsed from memory (they must agree), checked as
//! `convert --views` and `verify --views` do, written back (`verify` writes this form) and
//! parsed again (it must read back equal), then the example cube's faces budgeted from it
//! (`plan::budget`: every view rasterised with the reference renderer's rules), where the views
//! ask for at most [`MAX_PIXELS`] pixels in all: their cost is the pixel count a caller can see
//! up front. The same bytes go to `--views`' own argument parser too (`ViewChoice::parse`:
//! orbit view numbers, else a file name).
//!
//! -max_len=16384 (fuzz/run.sh).
#![no_main]

use std::path::Path;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use ptexpack::input::faceset::FaceSet;
use ptexpack::plan::budget::ViewBudget;
use reference::views::{ViewChoice, Views};

/// Most pixels (all views together) budgeted per input.
const MAX_PIXELS: u64 = 1 << 16;

fn cube() -> &'static FaceSet {
    static SET: OnceLock<FaceSet> = OnceLock::new();
    SET.get_or_init(|| {
        let dir = ptexpack_fuzz::scratch("views_json");
        ptexpack::input::synth::write_example(&dir).expect("example asset");
        FaceSet::load(Some(&dir.join("cube.obj")), &dir.join("cube.ptx")).expect("example faces")
    })
}

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = std::str::from_utf8(data) {
        match ViewChoice::parse(s) {
            Ok(ViewChoice::File(p)) => assert_eq!(p, Path::new(s)),
            Ok(ViewChoice::Orbit(v)) => {
                if let ViewChoice::Orbit(all) = ViewChoice::all_orbits() {
                    assert!(v.iter().all(|n| all.contains(n)), "{s}: {v:?}");
                }
            }
            Err(_) => {}
        }
    }
    let origin = Path::new("VIEWS.json");
    let file = ptexpack_fuzz::scratch("views_json_file").join("VIEWS.json");
    std::fs::write(&file, data).expect("scratch file");
    let parsed = Views::parse(data, origin);
    let read = Views::read(&file);
    assert_eq!(
        parsed.is_ok(),
        read.is_ok(),
        "Views::read and Views::parse disagree"
    );
    let Ok(views) = parsed else {
        return;
    };
    let text = views.to_json();
    let back = Views::parse(text.as_bytes(), origin).expect("written views read back");
    assert_eq!(back, views, "views changed through to_json");

    let pixels: u64 = views
        .views
        .iter()
        .map(|v| v.width as u64 * v.height as u64)
        .sum();
    if pixels <= MAX_PIXELS {
        for (tpp, aniso) in [(1.0, 16), (0.25, 1)] {
            if let Ok(b) = ViewBudget::compute(cube(), &views, tpp, aniso) {
                assert!(b.seen() + b.reached() <= cube().faces.len());
            }
        }
    }
});
