// discard on pages: table corner_pages.bin.
@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    return out(ptex_discard(page_tex, samp_edge, page_of(in.face), in.uv, dx, dy, w_min(), GREY));
}
