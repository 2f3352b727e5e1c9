// banded on pages: table pages.bin, bands.bin at binding 4, the band array at group 1 binding 1.
@group(0) @binding(4) var<storage, read> bands: array<u32>;
@group(1) @binding(1) var band_tex: texture_2d_array<f32>;

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    let f = in.face;
    var w: array<u32, 7>;
    for (var i = 0u; i < 7u; i++) {
        w[i] = bands[7u * f + i];
    }
    let b = ptex_bands(w);
    return out(ptex_banded(page_tex, band_tex, samp_edge, page_of(in.face), b, in.uv, dx, dy, GREY));
}
