// atlas: the conventional baseline. The faces unwrapped into one UV atlas (xatlas charts at the
// Ptex texel density, padding dilated from the charts), sampled once through the mesh's atlas
// uv (mesh.glb TEXCOORD_1, passed in the uv slot), clamp-to-edge, no normalisation: what an
// engine does with an ordinary texture. Reads no table.

@group(1) @binding(0) var atlas: texture_2d_array<f32>;

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    let c = textureSampleGrad(atlas, samp_edge, in.uv, 0, dx, dy);
    count_fetch();
    return shade(texel(c).rgb);
}
