// The example's own shader: its bindings, camera and vertex stage, then one fragment entry per
// runtime, each a call into format's library (prepended by lib.rs: format::wgsl::LIBRARY).

struct Camera {
    view_proj: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;
@group(0) @binding(1) var samp: sampler; // linear, clamp-to-edge
@group(0) @binding(2) var<storage, read> pages: array<u32>; // the runtime's page table
@group(0) @binding(3) var<storage, read> bands: array<u32>; // banded: bands.bin
@group(0) @binding(4) var page_tex: texture_2d_array<f32>;
@group(0) @binding(5) var band_tex: texture_2d_array<f32>;

override GREY: bool = false;
const W_MIN: f32 = 1.0 / 64.0;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    // Centroid: an MSAA sample never evaluates a point outside its face.
    @location(0) @interpolate(perspective, centroid) uv: vec2<f32>,
    @location(1) @interpolate(flat) face: u32,
    // The derivatives come from the pixel-centre uv (centroid uv jumps along triangle edges).
    @location(2) uv_grad: vec2<f32>,
}

@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) uv: vec2<f32>, @location(2) face: f32) -> VsOut {
    return VsOut(camera.view_proj * vec4<f32>(p, 1.0), uv, u32(round(face)), uv);
}

fn page(f: u32) -> PtexPage {
    return ptex_page(array<u32, 3>(pages[3u * f], pages[3u * f + 1u], pages[3u * f + 2u]));
}

fn band_record(f: u32) -> PtexBands {
    var w: array<u32, 7>;
    for (var i = 0u; i < 7u; i++) {
        w[i] = bands[7u * f + i];
    }
    return ptex_bands(w);
}

@fragment
fn fs_banded(in: VsOut) -> @location(0) vec4<f32> {
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    let c = ptex_banded(page_tex, band_tex, samp, page(in.face), band_record(in.face), in.uv, dx, dy, GREY);
    return vec4<f32>(c.rgb, 1.0);
}

@fragment
fn fs_discard_plain(in: VsOut) -> @location(0) vec4<f32> {
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    return vec4<f32>(ptex_discard_plain(page_tex, samp, page(in.face), in.uv, dx, dy, W_MIN, GREY).rgb, 1.0);
}
