// banded (docs/output-format.md §7): the face's own cell-centred slice through clamp-to-edge, and within half
// a texel of each edge (of the level sampled, at most level PTEX_BAND_MAX_LEVEL's) a blend towards
// the edge's shared function B, stored once per edge in `band`: the faces meeting at an edge
// blend towards the same values, so the lookup is continuous across every edge and vertex at
// any mix of resolutions, and the interior is exactly the cell-centred bilinear. Corner
// squares take the Coons (boolean-sum) blend with the vertex value. One colour lookup, plus
// one band lookup per band the sample lies in and the vertex value in a corner square.
// Bound per class; table: bands.bin (7 words per face: class, slice, res and flags, then the
// four packed edges of the manifest's `band_edge`).

@group(1) @binding(0) var colour: texture_2d_array<f32>;
@group(1) @binding(1) var band: texture_2d_array<f32>;

// The band and its edge functions are the runtime library's (format's ptex.wgsl, prepended by
// render.rs): the class layout's banded differs from the page layout's only in its lookup of
// the face's own texels.
fn band_at(e: u32, t: f32, dt: f32) -> vec4<f32> {
    count_fetch();
    return ptex_band_at(band, e, t, dt, GREY);
}

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let uv = in.uv;
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    let slice = i32(word(in.face, 7u, 1u));
    let s = texel(textureSampleGrad(colour, samp_edge, uv, slice, dx, dy));
    count_fetch();
    let size = vec2<f32>(textureDimensions(colour, 0));
    let rho = max(length(dx * size), length(dy * size));
    let level = clamp(log2(max(rho, 1e-20)), 0.0, PTEX_BAND_MAX_LEVEL);
    let half = min(0.5 * exp2(level) / size, vec2<f32>(0.5));
    // Per edge e: the distance to it, the own parameter along it, the band's half-width.
    let d = vec4<f32>(uv.y, 1.0 - uv.x, 1.0 - uv.y, uv.x);
    let t = vec4<f32>(uv.x, uv.y, 1.0 - uv.x, 1.0 - uv.y);
    // The footprint along each edge (its chain level: both faces see the same parameter).
    let du = max(abs(dx.x), abs(dy.x));
    let dv = max(abs(dx.y), abs(dy.y));
    let dt = vec4<f32>(du, dv, du, dv);
    let h = vec4<f32>(half.y, half.x, half.y, half.x);
    // Edges marked mode 7 read no band (the face's lookup is B there: a constant region).
    let edges = vec4<u32>(word(in.face, 7u, 3u), word(in.face, 7u, 4u), word(in.face, 7u, 5u), word(in.face, 7u, 6u));
    let banded = vec4<f32>((edges >> vec4<u32>(29u)) != vec4<u32>(7u));
    let beta = banded * clamp(vec4<f32>(1.0) - d / h, vec4<f32>(0.0), vec4<f32>(1.0));
    var out = s;
    for (var e = 0u; e < 4u; e++) {
        if beta[e] > 0.0 {
            out += beta[e] * (band_at(edges[e], t[e], dt[e]) - s);
        }
    }
    // Corner c joins edge c (which starts there) and edge c - 1; V is edge c's B at t = 0
    // (both edges hold it; where edge c reads no band, V is the face's own value: no term).
    for (var c = 0u; c < 4u; c++) {
        let bb = beta[c] * beta[(c + 3u) % 4u];
        if bb > 0.0 {
            out -= bb * (band_at(edges[c], 0.0, dt[c]) - s);
        }
    }
    return shade(out.rgb);
}
