// naive: the faces packed edge to edge into atlas pages with no border and no normalisation,
// each sampled through its rectangle, so filter taps bleed into whatever face lies beside it.
// Bound per page (faces drawn grouped by page). Table: naive_rects.bin (20 bytes: page, x, y,
// w, h as u32 texels, row 0 = v 0).

@group(1) @binding(0) var page: texture_2d_array<f32>;

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let size = vec2<f32>(textureDimensions(page, 0));
    let origin = vec2<f32>(f32(word(in.face, 5u, 1u)), f32(word(in.face, 5u, 2u)));
    let extent = vec2<f32>(f32(word(in.face, 5u, 3u)), f32(word(in.face, 5u, 4u)));
    let k = extent / size;
    let s = origin / size + in.uv * k;
    let dx = dpdx(in.uv_grad) * k;
    let dy = dpdy(in.uv_grad) * k;
    let c = textureSampleGrad(page, samp_edge, s, 0, dx, dy);
    count_fetch();
    return shade(texel(c).rgb);
}
