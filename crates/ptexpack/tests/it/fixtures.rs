//! The shipped example asset is exactly what the code in this repository makes.

use testkit::Scratch;

#[test]
fn example_asset_regenerates_byte_identically() {
    let shipped = testkit::fixtures::workspace_root().join("fixtures/example");
    let tmp = Scratch::new("example");
    ptexpack::input::synth::write_example(&tmp).unwrap();
    for name in ["cube.obj", "cube.ptx"] {
        let a = std::fs::read(shipped.join(name)).unwrap();
        let b = std::fs::read(tmp.join(name)).unwrap();
        assert!(a == b, "{name}: regenerated file differs from fixtures/example/{name}; run `cargo run --release --example make_fixtures`");
    }
}
