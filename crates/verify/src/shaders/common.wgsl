// Shared by every runtime (prepended to each runtime's file): the camera, the samplers, the
// vertex stage and the helpers. Face id is flat; face uv is centroid-interpolated, so an MSAA
// pixel never evaluates a point outside its own face (DESIGN §4.1).

struct Frame {
    // Column-major clip-from-world matrix (reference::Camera::view_projection, transposed).
    view_proj: mat4x4<f32>,
    // x: W_min, the coverage below which a runtime falls back to a clamp-to-edge sample.
    params: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
// Clamp-to-border (transparent black), trilinear, anisotropic: what the Ptex runtimes sample.
@group(0) @binding(1) var samp_border: sampler;
// Clamp-to-edge, trilinear, anisotropic: the baselines, and the runtimes' W < W_min fallback.
@group(0) @binding(2) var samp_edge: sampler;
// The runtime's table exactly as on disk (little-endian records, 4-byte words).
@group(0) @binding(3) var<storage, read> table: array<u32>;

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) uv: vec2<f32>,
    // The glb's `_FACEID` is FLOAT (glTF forbids integer attributes): exact up to 2^24.
    @location(2) face: f32,
}

// INTERPOLATION is `centroid` (DESIGN §4.1), or `sample` (per-sample shading, which also never
// evaluates outside the primitive) on adapters whose centroid is unusable; render.rs fills it.
struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(perspective, INTERPOLATION) uv: vec2<f32>,
    @location(1) @interpolate(flat) face: u32,
    // The same uv at the pixel centre, for the gradients only: derivatives of a centroid
    // input differ by the centroid shifts along a triangle edge (the quad diagonal too), which
    // selects a wrong mip level there.
    @location(2) uv_grad: vec2<f32>,
}

@vertex
fn vs(v: VsIn) -> VsOut {
    var o: VsOut;
    o.clip = frame.view_proj * vec4<f32>(v.position, 1.0);
    o.uv = v.uv;
    o.uv_grad = v.uv;
    o.face = u32(round(v.face));
    return o;
}

// Lookup and invocation counters of the instrumented variant (render.rs fills this in: empty
// functions in the timed and measured variant).
COUNTERS_PRELUDE

fn w_min() -> f32 {
    return frame.params.x;
}

// NaN and Inf never leave the shader (bit test: immune to fast-math folding of x != x).
fn finite1(x: f32) -> f32 {
    if (bitcast<u32>(x) & 0x7f800000u) == 0x7f800000u {
        return 0.0;
    }
    return x;
}

// Grey arrays (rg8unorm, rg16float, rg32float: one-channel sources) hold the value in R and
// what A holds in the RGBA formats in G; render.rs sets GREY from the array format.
override GREY: bool = false;

// A colour lookup as RGBA, whatever the array's channel layout.
fn texel(c: vec4<f32>) -> vec4<f32> {
    if GREY {
        return vec4<f32>(c.r, c.r, c.r, c.g);
    }
    return c;
}

fn shade(c: vec3<f32>) -> vec4<f32> {
    return vec4<f32>(finite1(c.x), finite1(c.y), finite1(c.z), 1.0);
}

// Word `w` of record `r` of a table with `words` 4-byte words per record.
fn word(r: u32, words: u32, w: u32) -> u32 {
    return table[r * words + w];
}

fn byte_of(x: u32, b: u32) -> u32 {
    return (x >> (8u * b)) & 0xffu;
}

// The discard runtimes' lookup (Toth 2013): the own face's slice through the zero border,
// divided by the filtered coverage — in A, or from the class's one-array when `separate` —
// and where that coverage is below W_min a clamp-to-edge sample of the own face instead.
fn divided(
    colour: texture_2d_array<f32>,
    one: texture_2d_array<f32>,
    separate: bool,
    s: vec2<f32>,
    slice: i32,
    dx: vec2<f32>,
    dy: vec2<f32>,
) -> vec4<f32> {
    let c = texel(textureSampleGrad(colour, samp_border, s, slice, dx, dy));
    count_fetch();
    var w = c.a;
    if separate {
        w = textureSampleGrad(one, samp_border, s, 0, dx, dy).r;
        count_fetch();
    }
    if w < w_min() {
        count_fetch();
        return edge_fallback(texel(textureSampleGrad(colour, samp_edge, s, slice, dx, dy)), separate);
    }
    return shade(c.rgb / w);
}

// Where the filtered coverage is below W_min: the clamp-to-edge sample `e` of the own face
// (its coverage is 1 there, or A where coverage is in alpha).
fn edge_fallback(e: vec4<f32>, separate: bool) -> vec4<f32> {
    var we = e.a;
    if separate {
        we = 1.0;
    }
    return shade(e.rgb / max(we, 1e-6));
}
