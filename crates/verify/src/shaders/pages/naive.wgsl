// naive on pages: its pages as the layers of one array; table naive_rects.bin.
@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    let f = in.face;
    let r = ptex_naive_rect(array<u32, 5>(table[5u * f], table[5u * f + 1u], table[5u * f + 2u], table[5u * f + 3u], table[5u * f + 4u]));
    return out(ptex_naive(page_tex, samp_edge, r, in.uv, dx, dy, GREY));
}
