// The GPU pre-warp (variant `gpu`): the one-pass warp's rules (docs/prewarp.md, "One-pass")
// run as a render pass into a face's warped target.
//
// The source is the face's prepared grid (relief_warp::prepared_grid): (w + 2) × (h + 2)
// texels, the texture one texel wider on every side, each covered, a ghost beside covered
// texels (feathered silhouettes), or unusable. Every texel moves to
// x = (i + 0.5 + k·s) · scale / (1 + k3·s) − offset along each axis (target texel c has its
// centre at x = c). A cell, the square between four neighbouring texels, is two triangles
// (00, 10, 11) and (00, 11, 01) with every channel interpolated, when its four corners are
// usable, not all ghosts, and joined along its four edges (the join rule); otherwise its
// covered corners are splatted into the target texel that holds them (the second entry
// point, one point per texel). Occlusion: a depth test on the interpolated depth s (nearer
// the plane is nearer the eye along a ray), in place of the CPU's occlusion-compatible
// order. Feathered cells (a ghost corner) write below half coverage only over emptier
// texels: such fragments test at depths above every solid one, ordered by coverage.
// Triangles that fold over (negative area: back faces) are culled by the pipeline.

struct Warp {
    // Per axis: k, k3, scale, offset (relief_warp::AxisTerms).
    map_u: vec4<f32>,
    map_v: vec4<f32>,
    // tear_u, tear_v, depth_u, depth_v (relief_warp::JoinTerms).
    joins: vec4<f32>,
    // sine2, target width, target height, unused.
    params: vec4<f32>,
    // Source width and height in texels (the grid is two wider).
    size: vec4<u32>,
    // The covered texels' rectangle c0, r0, c1, r1 (inclusive): what is drawn.
    rect: vec4<u32>,
    // Skins (relief_warp::SkinTerms): the plane's axes per texel and per unit depth (w of
    // skin_a: skins on; of skin_b: k3), their tangent-space lengths, the carving faces.
    skin_a: vec4<f32>,
    skin_b: vec4<f32>,
    skin_f: vec4<f32>,
    skin_texel: vec4<f32>,
    carvers: array<Carver, 5>,
};

// A face that may see past a skin point (relief_warp::CarverTerms): offset (w: tolerance),
// du (w: width, 0 when absent), dv (w: height), df.
struct Carver {
    offset: vec4<f32>,
    du: vec4<f32>,
    dv: vec4<f32>,
    df: vec4<f32>,
};

@group(0) @binding(0) var<uniform> warp: Warp;
// Raw sRGB bytes (an Rgba8Unorm view), alpha = coverage.
@group(0) @binding(1) var grid_color: texture_2d<f32>;
// Octahedral normal u, v (texel_codec::encode_oct), unorm16 depth, flags.
@group(0) @binding(2) var grid_data: texture_2d<u32>;
// The carving faces' grids, in the order of warp.carvers.
@group(0) @binding(3) var carver0: texture_2d<u32>;
@group(0) @binding(4) var carver1: texture_2d<u32>;
@group(0) @binding(5) var carver2: texture_2d<u32>;
@group(0) @binding(6) var carver3: texture_2d<u32>;
@group(0) @binding(7) var carver4: texture_2d<u32>;

const FLAG_OK: u32 = 1u;
const FLAG_GHOST: u32 = 2u;
const FLAG_ISOLATED: u32 = 4u;
const FLAG_BEHIND: u32 = 8u;
// relief_warp::SKIN_NORMAL_LENGTH.
const SKIN_NORMAL_LENGTH: f32 = 2.0;

struct Texel {
    nd: vec4<f32>,
    color: vec4<f32>,
    flags: u32,
};

// Texel (i, j) of the source, i and j from −1 to w (h): grid texel (i + 1, j + 1).
fn texel(i: i32, j: i32) -> Texel {
    let q = vec2<i32>(i + 1, j + 1);
    let d = textureLoad(grid_data, q, 0);
    var t: Texel;
    t.nd = vec4<f32>(decode_oct16(d.xy), decode_depth16(d.z));
    t.color = textureLoad(grid_color, q, 0);
    t.flags = d.w;
    return t;
}

fn axis_pos(m: vec4<f32>, coord: f32, s: f32) -> f32 {
    return (coord + m.x * s) * (m.z / (1.0 + m.y * s)) - m.w;
}

// Target position (texel centres at integers) of texel (i, j) at depth s.
fn target_pos(i: i32, j: i32, s: f32) -> vec2<f32> {
    return vec2<f32>(axis_pos(warp.map_u, f32(i) + 0.5, s), axis_pos(warp.map_v, f32(j) + 0.5, s));
}

// relief_warp's Joins::chord_fits: both normals' (axis, z) parts agree with the chord t.
fn chord_fits(mp: vec2<f32>, mq: vec2<f32>, t: vec2<f32>) -> bool {
    let t2 = dot(t, t);
    let s2 = warp.params.x;
    let fp = dot(mp, mp) >= 0.25 && dot(mp, t) * dot(mp, t) <= s2 * dot(mp, mp) * t2;
    let fq = dot(mq, mq) >= 0.25 && dot(mq, t) * dot(mq, t) <= s2 * dot(mq, mq) * t2;
    return fp && fq;
}

// q right of p.
fn joined_u(p: vec4<f32>, q: vec4<f32>) -> bool {
    let ds = q.w - p.w;
    return abs(ds) <= warp.joins.x || chord_fits(p.xz, q.xz, vec2<f32>(1.0, -ds * warp.joins.z));
}

// q below p (v grows downward, the tangent's y upward).
fn joined_v(p: vec4<f32>, q: vec4<f32>) -> bool {
    let ds = q.w - p.w;
    return abs(ds) <= warp.joins.y || chord_fits(p.yz, q.yz, vec2<f32>(-1.0, -ds * warp.joins.w));
}

struct Cell {
    c: array<Texel, 4>,
    valid: bool,
    soft: bool,
};

// The cell whose corner 00 is texel (i, j): corners 00, 10, 01, 11.
fn cell(i: i32, j: i32) -> Cell {
    var k: Cell;
    k.c[0] = texel(i, j);
    k.c[1] = texel(i + 1, j);
    k.c[2] = texel(i, j + 1);
    k.c[3] = texel(i + 1, j + 1);
    let f = vec4<u32>(k.c[0].flags, k.c[1].flags, k.c[2].flags, k.c[3].flags);
    let ok = all((f & vec4<u32>(FLAG_OK)) != vec4<u32>(0u));
    let ghost = (f & vec4<u32>(FLAG_GHOST)) != vec4<u32>(0u);
    k.valid = ok && !all(ghost)
        && joined_u(k.c[0].nd, k.c[1].nd) && joined_u(k.c[2].nd, k.c[3].nd)
        && joined_v(k.c[0].nd, k.c[2].nd) && joined_v(k.c[1].nd, k.c[3].nd);
    k.soft = any(ghost);
    return k;
}

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(linear) nd: vec4<f32>,
    @location(1) @interpolate(linear) color: vec4<f32>,
    @location(2) @interpolate(flat) soft: u32,
};

fn to_clip(p: vec2<f32>) -> vec4<f32> {
    // Target texel c spans framebuffer [c, c + 1): its centre is at p = c.
    let fb = p + vec2<f32>(0.5);
    return vec4<f32>(2.0 * fb.x / warp.params.y - 1.0, 1.0 - 2.0 * fb.y / warp.params.z, 0.5, 1.0);
}

// Outside the clip volume: the primitive draws nothing.
const CULLED: vec4<f32> = vec4<f32>(-4.0, -4.0, -4.0, 1.0);

// The cell (its corner 00) of vertex `index` of the cells and skins draws: cells over
// (i, j) in [c0 − 1, c1] × [r0 − 1, r1] (a corner on a covered texel or a ghost beside one),
// six vertices each.
fn cell_of(index: u32) -> vec2<i32> {
    let cw = warp.rect.z - warp.rect.x + 2u;
    let id = index / 6u;
    return vec2<i32>(i32(warp.rect.x + id % cw) - 1, i32(warp.rect.y + id / cw) - 1);
}

@vertex
fn vs_cell(@builtin(vertex_index) index: u32) -> VOut {
    let ij = cell_of(index);
    let i = ij.x;
    let j = ij.y;
    let k = cell(i, j);
    var o: VOut;
    o.soft = select(0u, 1u, k.soft);
    if !k.valid {
        o.clip = CULLED;
        return o;
    }
    // Triangles (00, 10, 11) and (00, 11, 01).
    let corners = array<u32, 6>(0u, 1u, 3u, 0u, 3u, 2u);
    let n = corners[index % 6u];
    let t = k.c[n];
    o.clip = to_clip(target_pos(i + i32(n & 1u), j + i32(n >> 1u), t.nd.w));
    o.nd = t.nd;
    o.color = t.color;
    return o;
}

// One point per source texel of the covered rectangle: a covered texel in a cell that is
// not drawn, or with no covered 4-neighbour, lands in the target texel holding it.
@vertex
fn vs_splat(@builtin(vertex_index) index: u32) -> VOut {
    let w = warp.rect.z - warp.rect.x + 1u;
    let i = i32(warp.rect.x + index % w);
    let j = i32(warp.rect.y + index / w);
    let t = texel(i, j);
    var o: VOut;
    o.soft = 0u;
    let real = (t.flags & FLAG_OK) != 0u && (t.flags & FLAG_GHOST) == 0u;
    var splat = (t.flags & FLAG_ISOLATED) != 0u;
    if real && !splat {
        splat = !(cell(i - 1, j - 1).valid && cell(i, j - 1).valid && cell(i - 1, j).valid && cell(i, j).valid);
    }
    if !(real && splat) {
        o.clip = CULLED;
        return o;
    }
    o.clip = to_clip(target_pos(i, j, t.nd.w));
    o.nd = t.nd;
    o.color = t.color;
    return o;
}

// Skins (relief_warp's skins.rs): a torn cell whose four corners are covered, none of them
// covered by the layer behind, drawn as the wall between them: two triangles, flat-shaded
// with their own normal (stored at SKIN_NORMAL_LENGTH), depth and colour interpolated
// perspective-correctly (clip w = 1 + k3·s), into texels nothing else wrote (they test
// behind every other fragment), except where another face sees past the wall (carving).
struct SkinOut {
    @builtin(position) clip: vec4<f32>,
    // Source coordinates u, v and depth s of the point.
    @location(0) q: vec3<f32>,
    @location(1) color: vec4<f32>,
    @location(2) @interpolate(flat) normal: vec3<f32>,
};

// relief_warp's Skins::normal: the tangent-space unit normal of the triangle through the
// source points p0, p1, p2, facing out of the face.
fn skin_normal(p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>) -> vec3<f32> {
    let t = vec3<f32>(warp.skin_texel.x, -warp.skin_texel.y, -warp.skin_texel.z);
    let e1 = (p1 - p0) * t;
    let e2 = (p2 - p0) * t;
    var n = cross(e1, e2);
    if n.z < 0.0 {
        n = -n;
    }
    let l = length(n);
    if l > 0.0 {
        return n / l;
    }
    return vec3<f32>(0.0, 0.0, 1.0);
}

@vertex
fn vs_skin(@builtin(vertex_index) index: u32) -> SkinOut {
    let ij = cell_of(index);
    let i = ij.x;
    let j = ij.y;
    let k = cell(i, j);
    var o: SkinOut;
    let f = vec4<u32>(k.c[0].flags, k.c[1].flags, k.c[2].flags, k.c[3].flags);
    let real = all((f & vec4<u32>(FLAG_OK)) != vec4<u32>(0u)) && all((f & vec4<u32>(FLAG_GHOST)) == vec4<u32>(0u));
    let behind = any((f & vec4<u32>(FLAG_BEHIND)) != vec4<u32>(0u));
    if k.valid || !real || behind {
        o.clip = CULLED;
        return o;
    }
    // Triangles (00, 10, 11) and (00, 11, 01).
    var tris = array<vec3<u32>, 2>(vec3<u32>(0u, 1u, 3u), vec3<u32>(0u, 3u, 2u));
    let tri = tris[(index % 6u) / 3u];
    let n = tri[index % 3u];
    o.normal = skin_normal(skin_corner(i, j, tri.x, k), skin_corner(i, j, tri.y, k), skin_corner(i, j, tri.z, k));
    let q = skin_corner(i, j, n, k);
    let w = 1.0 + warp.skin_b.w * q.z;
    let c = to_clip(target_pos(i + i32(n & 1u), j + i32(n >> 1u), q.z));
    o.clip = vec4<f32>(c.xy * w, c.z * w, w);
    o.q = q;
    o.color = k.c[n].color;
    return o;
}

// Source coordinates and depth of corner c (0: 00, 1: 10, 2: 01, 3: 11) of cell (i, j).
fn skin_corner(i: i32, j: i32, c: u32, k: Cell) -> vec3<f32> {
    return vec3<f32>(f32(i + i32(c & 1u)) + 0.5, f32(j + i32(c >> 1u)) + 0.5, k.c[c].nd.w);
}

// Carver n's grid texel (i, j) (texel coordinates of its face, −1 to size): flags and depth.
fn carver_texel(n: u32, q: vec2<i32>) -> vec4<u32> {
    let g = q + vec2<i32>(1);
    switch n {
        case 0u: { return textureLoad(carver0, g, 0); }
        case 1u: { return textureLoad(carver1, g, 0); }
        case 2u: { return textureLoad(carver2, g, 0); }
        case 3u: { return textureLoad(carver3, g, 0); }
        default: { return textureLoad(carver4, g, 0); }
    }
}

// relief_warp's Skins::carved: some other face sees past the point at source coordinates
// (u, v), depth s — it projects inside that face and none of the 2 × 2 covered texels
// around it there is deeper than its depth plus the tolerance.
fn carved(q: vec3<f32>) -> bool {
    let x = q.x * warp.skin_a.xyz + q.y * warp.skin_b.xyz + q.z * warp.skin_f.xyz;
    for (var n = 0u; n < 5u; n++) {
        let c = warp.carvers[n];
        let size = vec2<f32>(c.du.w, c.dv.w);
        if size.x <= 0.0 {
            continue;
        }
        let p = x + c.offset.xyz;
        let cu = dot(p, c.du.xyz);
        let cv = dot(p, c.dv.xyz);
        let cs = dot(p, c.df.xyz);
        if !(cu >= 0.0 && cv >= 0.0 && cu < size.x && cv < size.y) {
            continue;
        }
        let q0 = vec2<i32>(floor(vec2<f32>(cu, cv) - vec2<f32>(0.5)));
        let last = vec2<i32>(size) - vec2<i32>(1);
        var seen_past = true;
        for (var t = 0u; t < 4u; t++) {
            let g = clamp(q0 + vec2<i32>(i32(t & 1u), i32(t >> 1u)), vec2<i32>(0), last);
            let d = carver_texel(n, g);
            let covered = (d.w & FLAG_OK) != 0u && (d.w & FLAG_GHOST) == 0u;
            if covered && decode_depth16(d.z) <= cs + c.offset.w {
                seen_past = false;
            }
        }
        if seen_past {
            return true;
        }
    }
    return false;
}

@fragment
fn fs_skin(in: SkinOut) -> FOut {
    var o: FOut;
    let s = clamp(in.q.z, 0.0, 1.0);
    if carved(vec3<f32>(in.q.xy, s)) {
        discard;
    }
    var color = in.color;
    if color.a * 255.0 < 0.5 {
        color.a = 1.0 / 255.0;
    }
    o.color = color;
    o.normal = encode_target_normal(in.normal * SKIN_NORMAL_LENGTH, true);
    o.depth = encode_depth16(s);
    // Behind every fragment of the cells and splats (at most 0.99): skins fill empty texels.
    o.test_depth = 0.995 + 0.004 * s;
    return o;
}

struct FOut {
    @location(0) color: vec4<f32>,
    @location(1) normal: vec2<u32>,
    @location(2) depth: u32,
    @builtin(frag_depth) test_depth: f32,
};

@fragment
fn fs(in: VOut) -> FOut {
    var o: FOut;
    let s = clamp(in.nd.w, 0.0, 1.0);
    var color = in.color;
    // Interpolated coverage between covered texels stays at least 1/255.
    if color.a * 255.0 < 0.5 {
        color.a = 1.0 / 255.0;
    }
    o.color = color;
    o.normal = encode_target_normal(in.nd.xyz, false);
    o.depth = encode_depth16(s);
    let alpha = round(color.a * 255.0);
    if in.soft != 0u && alpha < 128.0 {
        // Below half coverage in a feathered cell: behind every solid fragment, the fuller
        // of two such fragments in front.
        o.test_depth = 0.99 - 0.45 * alpha / 128.0;
    } else {
        o.test_depth = 0.5 * s;
    }
    return o;
}
