// Shared by the page-layout wrappers (after ../common.wgsl and format's ptex.wgsl): the page
// array and the face's page record. Every wrapper is a thin shell around one library function
// (crates/format/wgsl/ptex.wgsl); the verifier's only additions are its bindings, the face id
// from the vertex stage and the lookup counters fed from the library's returned count.
//
// Bindings: group 0 as in ../common.wgsl (binding 3 = the runtime's page table, or naive_rects),
// group 1 binding 0 = the page array.

@group(1) @binding(0) var page_tex: texture_2d_array<f32>;

fn page_of(f: u32) -> PtexPage {
    return ptex_page(array<u32, 3>(table[3u * f], table[3u * f + 1u], table[3u * f + 2u]));
}

fn out(c: PtexColour) -> vec4<f32> {
    count_fetches(c.lookups);
    return shade(c.rgb);
}
