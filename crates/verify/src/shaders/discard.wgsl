// discard (Toth 2013) with Purnomo boundary data: the face's own corner-sampled slice through a
// zero border, divided by the filtered coverage; the MSAA resolve blends across edges.
// Bound per resolution class (faces are drawn grouped by class), so any class count works.
// Table: faces.bin (12 bytes: class u32, slice u32, ulog2 u8, vlog2 u8, flags u8, pad u8).

@group(1) @binding(0) var colour: texture_2d_array<f32>;
// Coverage "one" array of the class (one slice); bound to `colour` when coverage is in A.
@group(1) @binding(1) var one: texture_2d_array<f32>;

override SEPARATE_COVERAGE: bool = false;

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    // Corner-sampled level 0: N = 2^u + 1 samples, uv 0 and 1 on texel centres (DESIGN §4.2).
    // N from the face's record, not the texture: a block-compressed array is padded to P
    // texels (a multiple of 4) beyond the N it holds, and the padding is never sampled.
    let res = word(in.face, 3u, 2u);
    let n = vec2<f32>(f32((1u << byte_of(res, 0u)) + 1u), f32((1u << byte_of(res, 1u)) + 1u));
    let p = vec2<f32>(textureDimensions(colour, 0));
    let k = (n - 1.0) / p;
    let s = in.uv * k + 0.5 / p;
    let dx = dpdx(in.uv_grad) * k;
    let dy = dpdy(in.uv_grad) * k;
    let slice = i32(word(in.face, 3u, 1u));
    return divided(colour, one, SEPARATE_COVERAGE, s, slice, dx, dy);
}
