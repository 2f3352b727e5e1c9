// traverse (and traverse-corners, CORNERS) on pages: table pages.bin, traverse.bin at binding 4,
// corners.bin at binding 5. The neighbours are read through the same page table as the own
// face, so one draw reaches every class. This file shows how a host turns the traverse (and
// corners) records into the library's links: one per neighbour part, two where two subfaces
// share an edge (DESIGN §3.3).

@group(0) @binding(4) var<storage, read> traverse: array<u32>;
@group(0) @binding(5) var<storage, read> corners: array<u32>;

override CORNERS: bool = false;

fn traverse_of(f: u32) -> PtexTraverse {
    var w: array<u32, 14>;
    for (var i = 0u; i < 14u; i++) {
        w[i] = traverse[14u * f + i];
    }
    return ptex_traverse_record(w);
}

// Edge e's neighbour: (face, rot, flags); face < 0 at a border.
fn neighbour(r: PtexTraverse, e: u32) -> vec3<i32> {
    switch e {
        case 0u: { return vec3<i32>(r.edge0_face, i32(r.edge0_rot), i32(r.edge0_flags)); }
        case 1u: { return vec3<i32>(r.edge1_face, i32(r.edge1_rot), i32(r.edge1_flags)); }
        case 2u: { return vec3<i32>(r.edge2_face, i32(r.edge2_rot), i32(r.edge2_flags)); }
        default: { return vec3<i32>(r.edge3_face, i32(r.edge3_rot), i32(r.edge3_flags)); }
    }
}

// Corner c's diagonal face: (face, rot, corner); face < 0 where there is none.
fn diagonal(r: PtexCorners, c: u32) -> vec3<i32> {
    switch c {
        case 0u: { return vec3<i32>(r.corner0_face, i32(r.corner0_rot), i32(r.corner0_corner)); }
        case 1u: { return vec3<i32>(r.corner1_face, i32(r.corner1_rot), i32(r.corner1_corner)); }
        case 2u: { return vec3<i32>(r.corner2_face, i32(r.corner2_rot), i32(r.corner2_corner)); }
        default: { return vec3<i32>(r.corner3_face, i32(r.corner3_rot), i32(r.corner3_corner)); }
    }
}

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    count_invocation();
    let dx = dpdx(in.uv_grad);
    let dy = dpdy(in.uv_grad);
    let f = in.face;
    let r = traverse_of(f);
    var links: array<PtexLink, 8>;
    for (var e = 0u; e < 4u; e++) {
        let x = neighbour(r, e);
        if x.x < 0 {
            continue;
        }
        let nf = u32(x.x);
        let edge = (e + u32(x.y) + 2u) & 3u;
        let flags = u32(x.z);
        let np = page_of(nf);
        if (flags & PTEX_SUBFACE_HALF) != 0u {
            // Two subfaces, each half of our edge at twice our uv units; the second is the
            // first's neighbour across its edge (e' + 3) mod 4, facing us with the edge after
            // the shared one.
            links[2u * e] = PtexLink(true, np, e, edge, 1.0, -2.0, 2.0, 0.0, 0.5);
            let eg = (edge + 3u) & 3u;
            let y = neighbour(traverse_of(nf), eg);
            if y.x >= 0 {
                let he = (((eg + u32(y.y) + 2u) & 3u) + 3u) & 3u;
                links[2u * e + 1u] = PtexLink(true, page_of(u32(y.x)), e, he, 2.0, -2.0, 2.0, 0.5, 1.0);
            }
        } else if (flags & PTEX_FIRST_HALF_OF_NEIGHBOUR) != 0u {
            links[2u * e] = PtexLink(true, np, e, edge, 0.5, -0.5, 0.5, 0.0, 1.0);
        } else if (flags & PTEX_SECOND_HALF_OF_NEIGHBOUR) != 0u {
            links[2u * e] = PtexLink(true, np, e, edge, 1.0, -0.5, 0.5, 0.0, 1.0);
        } else {
            links[2u * e] = PtexLink(true, np, e, edge, 1.0, -1.0, 1.0, 0.0, 1.0);
        }
    }
    var diagonals: array<PtexDiagonal, 4>;
    if CORNERS {
        var w: array<u32, 12>;
        for (var i = 0u; i < 12u; i++) {
            w[i] = corners[12u * f + i];
        }
        let cr = ptex_corners_record(w);
        for (var c = 0u; c < 4u; c++) {
            let d = diagonal(cr, c);
            if d.x >= 0 {
                diagonals[c] = PtexDiagonal(true, page_of(u32(d.x)), u32(d.y), u32(d.z));
            }
        }
    }
    return out(ptex_traverse(page_tex, samp_edge, page_of(f), links, diagonals, in.uv, dx, dy, w_min(), GREY));
}
