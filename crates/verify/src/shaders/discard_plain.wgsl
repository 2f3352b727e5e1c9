// discard-plain (Toth 2013 without boundary data): the face's own cell-centred slice through a
// zero border, divided by the filtered coverage. Magnified, two faces meet with a step: the
// method's Achilles heel, kept to show it. Bound per class; table: faces.bin.

@group(1) @binding(0) var colour: texture_2d_array<f32>;
@group(1) @binding(1) var one: texture_2d_array<f32>;

override SEPARATE_COVERAGE: bool = false;

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let s = in.uv;
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    let slice = i32(word(in.face, 3u, 1u));
    return divided(colour, one, SEPARATE_COVERAGE, s, slice, dx, dy);
}
