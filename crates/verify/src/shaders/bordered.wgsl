// bordered (McDonald & Burley 2011): per-class arrays of (2^u+2) x (2^v+2) with a one-texel
// border copied from the neighbours, clamp-to-edge, s = (u*2^u + 1)/(2^u + 2). One lookup, no
// normalisation (the border is the neighbours' colour). Bound per class; table: faces.bin.

@group(1) @binding(0) var colour: texture_2d_array<f32>;

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    // N = 2^u + 2 from the face's record; P, the texture's size, is larger where a
    // block-compressed array was padded to whole blocks (the padding is never sampled).
    let res = word(in.face, 3u, 2u);
    let n = vec2<f32>(f32((1u << byte_of(res, 0u)) + 2u), f32((1u << byte_of(res, 1u)) + 2u));
    let p = vec2<f32>(textureDimensions(colour, 0));
    let k = (n - 2.0) / p;
    let s = in.uv * k + 1.0 / p;
    let dx = dpdx(in.uv_grad) * k;
    let dy = dpdy(in.uv_grad) * k;
    let slice = i32(word(in.face, 3u, 1u));
    let c = textureSampleGrad(colour, samp_edge, s, slice, dx, dy);
    count_fetch();
    return shade(texel(c).rgb);
}
