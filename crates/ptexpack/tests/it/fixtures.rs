//! The shipped example asset is exactly what the code in this repository makes.

use std::path::Path;

#[test]
fn example_asset_regenerates_byte_identically() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/example");
    let tmp = std::env::temp_dir().join(format!("ptexpack-example-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    ptexpack::synth::write_example(&tmp).unwrap();
    for name in ["cube.obj", "cube.ptx"] {
        let a = std::fs::read(shipped.join(name)).unwrap();
        let b = std::fs::read(tmp.join(name)).unwrap();
        assert!(a == b, "{name}: regenerated file differs from fixtures/example/{name}; run `cargo run --release --example make_fixtures`");
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}
