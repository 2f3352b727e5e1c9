// traverse (McDonald 2013, "borderless Ptex"): the own face's cell-centred slice through a zero
// border, plus each edge neighbour the filter footprint reaches, sampled at the point mapped
// into its frame with rotated (and, across subface halves, scaled) gradients; colour and
// coverage are summed and divided. traverse-corners (CORNERS) also adds the diagonal face at
// regular valence-4 corners. Every class is reachable from one draw: the verifier generates
// `class_sample`, `class_sample_edge`, `class_cover` and `class_size` (a switch over per-class
// bindings) in front of this file.
//
// Tables: traverse.bin (56 bytes, 14 words: class, slice, then per edge e at word 2 + 3e:
// neighbour face i32 (-1: border), class u16 | rot u8 << 16 | flags u8 << 24, slice) and, for
// CORNERS, corners.bin (48 bytes, 12 words: per corner c at word 3c: diagonal face i32,
// class u16 | rot u8 << 16 | corner u8 << 24, slice).

@group(0) @binding(4) var<storage, read> corners: array<u32>;

override SEPARATE_COVERAGE: bool = false;
override CORNERS: bool = false;

const TRAVERSE_WORDS: u32 = 14u;
const SUBFACE_HALF: u32 = 1u;
const FIRST_HALF_OF_NEIGHBOUR: u32 = 2u;
const SECOND_HALF_OF_NEIGHBOUR: u32 = 4u;

// Edge e of the unit face frame: its start corner, its direction, the inward normal.
fn edge_start(e: u32) -> vec2<f32> {
    switch e {
        case 0u: { return vec2<f32>(0.0, 0.0); }
        case 1u: { return vec2<f32>(1.0, 0.0); }
        case 2u: { return vec2<f32>(1.0, 1.0); }
        default: { return vec2<f32>(0.0, 1.0); }
    }
}
fn edge_dir(e: u32) -> vec2<f32> {
    switch e {
        case 0u: { return vec2<f32>(1.0, 0.0); }
        case 1u: { return vec2<f32>(0.0, 1.0); }
        case 2u: { return vec2<f32>(-1.0, 0.0); }
        default: { return vec2<f32>(0.0, -1.0); }
    }
}
fn edge_in(e: u32) -> vec2<f32> {
    switch e {
        case 0u: { return vec2<f32>(0.0, 1.0); }
        case 1u: { return vec2<f32>(-1.0, 0.0); }
        case 2u: { return vec2<f32>(0.0, -1.0); }
        default: { return vec2<f32>(1.0, 0.0); }
    }
}

// (du, dv) -> (-dv, du), k times: the quarter turns of DESIGN §3.2 applied to a vector.
fn turn(v: vec2<f32>, k: u32) -> vec2<f32> {
    var r = v;
    for (var i = 0u; i < (k & 3u); i++) {
        r = vec2<f32>(-r.y, r.x);
    }
    return r;
}

// Colour (premultiplied where there is alpha) and coverage of class `c`, slice `slice`.
fn tap(c: u32, slice: i32, p: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>) -> vec4<f32> {
    let s = class_sample(c, p, slice, dx, dy);
    count_fetch();
    var w = s.a;
    if SEPARATE_COVERAGE {
        w = class_cover(c, p, slice, dx, dy);
        count_fetch();
    }
    return vec4<f32>(s.rgb, w);
}

// A texel of class `c` across its edge `e`, in uv units of that face.
fn texel_across(c: u32, e: u32) -> f32 {
    let n = class_size(c);
    if (e & 1u) == 0u {
        return 1.0 / n.y;
    }
    return 1.0 / n.x;
}

fn rec(f: u32, w: u32) -> u32 {
    return table[f * TRAVERSE_WORDS + w];
}

// The neighbour across our edge `e` (class `c`, `slice`, its edge `edge`) at the point `t2`
// along its edge, `sc` of its uv units per own unit, for a point `out_d` beyond our edge
// (negative inside): zero when the footprint (`reach`) does not get across.
fn across(
    e: u32,
    c: u32,
    slice: i32,
    edge: u32,
    t2: f32,
    sc: f32,
    out_d: f32,
    reach: f32,
    dx: vec2<f32>,
    dy: vec2<f32>,
) -> vec4<f32> {
    if -out_d > reach {
        return vec4<f32>(0.0);
    }
    let a = edge_dir(e);
    let b = edge_in(e);
    let a2 = edge_dir(edge);
    let b2 = edge_in(edge);
    let p = edge_start(edge) + t2 * a2 + (sc * out_d) * b2;
    // Along the edge the direction reverses; across it our outward is their inward.
    let gx = -sc * dot(dx, a) * a2 - sc * dot(dx, b) * b2;
    let gy = -sc * dot(dy, a) * a2 - sc * dot(dy, b) * b2;
    return tap(c, slice, p, gx, gy);
}

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let uv = in.uv;
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    let f = in.face;
    let own_class = rec(f, 0u);
    let own_slice = i32(rec(f, 1u));
    var acc = tap(own_class, own_slice, uv, dx, dy);
    // Outward distance beyond each edge (negative inside) and the footprint's reach across it.
    var out_d: array<f32, 4>;
    var reach: array<f32, 4>;
    for (var e = 0u; e < 4u; e++) {
        let b = edge_in(e);
        out_d[e] = -dot(uv - edge_start(e), b);
        // The footprint plus one texel of the own level 0 (neighbours add theirs). The mip
        // level follows the longer gradient, so a footprint along the edge still reaches
        // across it by that much.
        reach[e] = 2.0 * max(length(dx), length(dy)) + texel_across(own_class, e);
    }
    for (var e = 0u; e < 4u; e++) {
        let nf = bitcast<i32>(rec(f, 2u + 3u * e));
        if nf < 0 {
            continue;
        }
        let packed = rec(f, 3u + 3u * e);
        let cls = packed & 0xffffu;
        let rot = byte_of(packed, 2u);
        let flags = byte_of(packed, 3u);
        let slice = i32(rec(f, 4u + 3u * e));
        let edge = (e + rot + 2u) & 3u;
        let t = dot(uv - edge_start(e), edge_dir(e));
        if (flags & SUBFACE_HALF) != 0u {
            // Two subfaces cover this edge, each half of it at twice our uv units. Near the
            // midpoint the footprint reaches both, so each is sampled where it can reach.
            let r = reach[e] + texel_across(cls, edge) / 2.0;
            if t <= 0.5 + r {
                acc += across(e, cls, slice, edge, 1.0 - 2.0 * t, 2.0, out_d[e], r, dx, dy);
            }
            if t >= 0.5 - r {
                // The second half: the first subface's neighbour across its edge (e' + 3) mod
                // 4; the edge facing us follows the shared one (subface rule, DESIGN §3.3).
                let g = u32(nf);
                let eg = (edge + 3u) & 3u;
                let hf = bitcast<i32>(rec(g, 2u + 3u * eg));
                if hf >= 0 {
                    let hp = rec(g, 3u + 3u * eg);
                    let ehg = (eg + byte_of(hp, 2u) + 2u) & 3u;
                    let hs = i32(rec(g, 4u + 3u * eg));
                    let he = (ehg + 3u) & 3u;
                    let hc = hp & 0xffffu;
                    let hr = reach[e] + texel_across(hc, he) / 2.0;
                    acc += across(e, hc, hs, he, 2.0 - 2.0 * t, 2.0, out_d[e], hr, dx, dy);
                }
            }
        } else if (flags & FIRST_HALF_OF_NEIGHBOUR) != 0u {
            let r = reach[e] + texel_across(cls, edge) / 0.5;
            acc += across(e, cls, slice, edge, 0.5 * (1.0 - t), 0.5, out_d[e], r, dx, dy);
        } else if (flags & SECOND_HALF_OF_NEIGHBOUR) != 0u {
            let r = reach[e] + texel_across(cls, edge) / 0.5;
            acc += across(e, cls, slice, edge, 1.0 - 0.5 * t, 0.5, out_d[e], r, dx, dy);
        } else {
            let r = reach[e] + texel_across(cls, edge);
            acc += across(e, cls, slice, edge, 1.0 - t, 1.0, out_d[e], r, dx, dy);
        }
    }
    if CORNERS {
        for (var c = 0u; c < 4u; c++) {
            let df = bitcast<i32>(corners[f * 12u + 3u * c]);
            if df < 0 {
                continue;
            }
            let packed = corners[f * 12u + 3u * c + 1u];
            let cls = packed & 0xffffu;
            let rot = byte_of(packed, 2u);
            let dc = byte_of(packed, 3u);
            let slice = i32(corners[f * 12u + 3u * c + 2u]);
            // Corner c is where edge (c + 3) mod 4 ends and edge c starts.
            let ea = c;
            let eb = (c + 3u) & 3u;
            let ra = reach[ea] + texel_across(cls, 0u) + texel_across(cls, 1u);
            let rb = reach[eb] + texel_across(cls, 0u) + texel_across(cls, 1u);
            if -out_d[ea] > ra || -out_d[eb] > rb {
                continue;
            }
            let p = turn(uv - edge_start(c), rot) + edge_start(dc);
            acc += tap(cls, slice, p, turn(dx, rot), turn(dy, rot));
        }
    }
    if acc.a < w_min() {
        count_fetch();
        return edge_fallback(class_sample_edge(own_class, uv, own_slice, dx, dy), SEPARATE_COVERAGE);
    }
    return shade(acc.rgb / acc.a);
}
