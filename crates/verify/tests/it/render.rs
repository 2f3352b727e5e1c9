//! Every runtime's generated WGSL parses and validates with naga.

use verify::render::{shader_source, COUNTERS, NO_COUNTERS};
use verify::Runtime;

/// Every runtime's shader as generated — both interpolations, counted or not, separate
/// coverage or not, and for traverse both binding modes — parses and validates with naga
/// (the binding-array form cannot run on the CI driver, which has no binding arrays, so
/// this is what checks it there).
#[test]
fn generated_shaders_validate() {
    use wgpu::naga;
    let mut cases = Vec::new();
    for rt in Runtime::ALL {
        for arrays in [false, true]
            .into_iter()
            .filter(|&a| !a || rt.is_traverse())
        {
            for separate in [false, true] {
                for counters in [NO_COUNTERS, COUNTERS] {
                    for interpolation in ["centroid", "sample"] {
                        cases.push((rt, arrays, separate, counters, interpolation));
                    }
                }
            }
        }
    }
    assert_eq!(cases.len(), Runtime::ALL.len() * 8 + 2 * 8);
    for (rt, arrays, separate, counters, interpolation) in cases {
        {
            let source = shader_source(rt, interpolation, counters, 5, separate, arrays);
            let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| {
                panic!(
                    "{}, arrays {arrays}: {}",
                    rt.name(),
                    e.emit_to_string(&source)
                )
            });
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::all(),
            )
            .validate(&module)
            .unwrap_or_else(|e| {
                panic!("{}, arrays {arrays}, separate {separate}: {e:?}", rt.name())
            });
        }
    }
}

/// The page layout's shaders (the format crate's library under each runtime's thin wrapper)
/// validate with both counter variants and interpolations, with no capabilities beyond
/// WebGPU's.
#[test]
fn page_layout_shaders_validate() {
    use wgpu::naga;
    for rt in Runtime::ALL {
        for counters in [NO_COUNTERS, COUNTERS] {
            for interpolation in ["centroid", "sample"] {
                let source = verify::render::pages::shader_source(rt, interpolation, counters);
                let module = naga::front::wgsl::parse_str(&source)
                    .unwrap_or_else(|e| panic!("{}: {}", rt.name(), e.emit_to_string(&source)));
                // Per-sample interpolation (the CI driver's) is naga's multisampled shading.
                let caps = match interpolation {
                    "sample" => naga::valid::Capabilities::MULTISAMPLED_SHADING,
                    _ => naga::valid::Capabilities::empty(),
                };
                naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
                    .validate(&module)
                    .unwrap_or_else(|e| panic!("{}: {}", rt.name(), e.emit_to_string(&source)));
            }
        }
    }
}
