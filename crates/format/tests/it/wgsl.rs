//! The runtime WGSL library (`crates/format/wgsl/ptex.wgsl`): its record structs are the ones
//! generated from the typed records (so a layout change cannot leave the shaders behind), and
//! it parses and validates with naga on its own — no bindings, no placeholders.

#[test]
fn the_librarys_records_are_the_generated_ones() {
    let in_file = format::wgsl::library_records().expect("the records section's markers");
    let generated = format::wgsl::records();
    if std::env::var_os("UPDATE_WGSL").is_some() && in_file != generated {
        // UPDATE_WGSL=1 rewrites the section in place (then rebuild: the library is include_str!).
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/wgsl/ptex.wgsl");
        let text = format::wgsl::LIBRARY.replacen(in_file, &generated, 1);
        std::fs::write(path, text).expect("rewrite wgsl/ptex.wgsl");
        return;
    }
    assert_eq!(
        in_file, generated,
        "crates/format/wgsl/ptex.wgsl's records section is stale: run this test with UPDATE_WGSL=1"
    );
}

#[test]
fn the_library_validates_alone() {
    let module = naga::front::wgsl::parse_str(format::wgsl::LIBRARY)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(format::wgsl::LIBRARY)));
    let mut v = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    );
    v.validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(format::wgsl::LIBRARY)));
    // Every runtime's entry function is there.
    for f in [
        "ptex_discard",
        "ptex_discard_plain",
        "ptex_banded",
        "ptex_traverse",
        "ptex_bordered",
        "ptex_naive",
    ] {
        assert!(
            module
                .functions
                .iter()
                .any(|(_, x)| x.name.as_deref() == Some(f)),
            "{f} missing"
        );
    }
}
