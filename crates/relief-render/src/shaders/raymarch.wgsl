// GPU per-pixel relief mapping (after Policarpo, Oliveira and Comba 2005): the baked faces'
// height fields ray-marched in the fragment shader, straight from the baked textures (no
// pre-warp, nothing uploaded per frame). Every depth layer of a face is marched (after
// Policarpo and Oliveira 2006, several layers per texel): a layer stores only the depth of the
// surface its rays enter, not where they leave the solid again, so each layer is a height
// field of its own (behind its surface is "below"), and the nearest hit over every face and
// layer wins; a hit on a layer behind the first must face the ray (`faces_ray`).
//
// One draw per relief object covers the box's sides that face the eye (36 vertices; the sides
// facing away collapse to nothing). Per fragment, the ray from the eye through the fragment's
// point on the box is clipped to the box and tested against the height field of every baked
// face whose rays run its way (at most three), the face that looks most directly along the
// ray first, and per face its layers nearest first; once a layer has a hit, the others only
// search the part of the ray in front of it. So every ray through the box can show a surface
// point any visible face's layer sampled, also through another side of the box or beside
// (under) the surface of a layer in front, and the nearest one wins.
//
// Per face and layer, in the face's texture space (u, v in texels, depth s in [0, 1]; the box
// is [0, W] x [0, H] x [0, 1] there): a linear search in equal steps of 1/N of the clipped
// segment finds the first sample at or below the surface after one above it, then M bisection
// steps refine the bracket. The search takes only the steps where the ray lies within the
// layer's covered rectangle and depth range (widened by what the reconstruction and the
// on-surface test allow): the same samples a search of the whole segment would find a hit at. The depth map is sampled between texel centres (texel (i, j)
// holds the surface at u = i + 0.5, v = j + 0.5, docs/format.md): bilinear and weighted by
// coverage where the 2x2 footprint is smooth, less than half covered meaning "no surface";
// across a depth discontinuity only the nearest texel, as a patch in its tangent plane (see
// `surface_depth`). A refined hit more than one texel below the surface is the ray entering
// the height field through a side, not a surface sample: it is dropped and the search goes on.

struct FaceData {
    // Object space to face coordinates: u = dot(to_u.xyz, x) + to_u.w (texels), v likewise,
    // s (depth: 0 on the face plane, 1 on the opposite side of the box).
    to_u: vec4<f32>,
    to_v: vec4<f32>,
    to_s: vec4<f32>,
    // World-space orthonormal tangent frame (x, y, z) = (â, n × â, n) of the baked normals.
    tangent: vec4<f32>,
    bitangent: vec4<f32>,
    normal: vec4<f32>,
    // Width and height (texels), one texel in depth units, number of baked layers (0: not
    // baked).
    params: vec4<f32>,
    // Object-space outward normal (xyz) and plane offset (w): the eye is outside the face
    // when dot(plane.xyz, eye) > plane.w.
    plane: vec4<f32>,
};

struct Slot {
    // Texture array layer, least and greatest depth of the layer's covered texels, unused.
    layer_depths: vec4<f32>,
    // The (u, v) rectangle (u0, v0, u1, v1) the surface reconstructed from the covered texels
    // can reach.
    rect: vec4<f32>,
};

struct MarchObject {
    model: mat4x4<f32>,
    inverse: mat4x4<f32>,
    // The relief box, object space; box_min.w = one texel's object-space length, box_max.w
    // the side of a tile of `tile_tex` in texels.
    box_min: vec4<f32>,
    box_max: vec4<f32>,
    faces: array<FaceData, 6>,
    // Per face k, its layer l at k * 8 + l (8 = MAX_LAYERS).
    slots: array<Slot, 48>,
};

struct March {
    // Linear steps, binary steps, unused, unused.
    steps: vec4<u32>,
};

// The search, fixed per pipeline: texel steps with tile skipping (`march_face_texels`), or
// equal linear steps through the box (`march_face`). A branch on a uniform here left both
// searches in the shader, and the one not taken made lavapipe's equal-step march 1.45x slower.
override TEXEL_SEARCH: bool = false;

@group(1) @binding(0) var<uniform> obj: MarchObject;
// One array layer per baked (face, layer), padded to the largest face: colour, tangent normal
// and depth as baked, and (coverage · depth, coverage).
@group(1) @binding(1) var color_tex: texture_2d_array<f32>;
// The octahedral normal, two 16-bit components (texel_codec.wgsl).
@group(1) @binding(2) var normal_tex: texture_2d_array<u32>;
@group(1) @binding(3) var height_tex: texture_2d_array<f32>;
// Per tile of box_max.w² texels and array layer: the least and greatest depth of the covered
// texels whose 2x2 footprint reaches into the tile (2, -1 where none does); each mip level the
// union of the four cells below it, up to one cell (`tile_pyramid` in raymarch.rs).
@group(1) @binding(4) var tile_tex: texture_2d_array<f32>;
@group(2) @binding(0) var<uniform> march: March;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    // Object-space point on the box surface.
    @location(0) pos: vec3<f32>,
};

@vertex
fn vs(@builtin(vertex_index) index: u32) -> VOut {
    var corners = array<u32, 6>(0u, 1u, 2u, 0u, 2u, 3u);
    let side = index / 6u;
    let c = corners[index % 6u];
    let axis = side / 2u;
    let positive = (side & 1u) == 0u;
    let i1 = (axis + 1u) % 3u;
    let i2 = (axis + 2u) % 3u;
    let lo = obj.box_min.xyz;
    let hi = obj.box_max.xyz;
    var p = lo;
    p[axis] = select(lo[axis], hi[axis], positive);
    p[i1] = select(lo[i1], hi[i1], c == 1u || c == 2u);
    p[i2] = select(lo[i2], hi[i2], c >= 2u);
    let eye = (obj.inverse * globals.eye).xyz;
    // Only the sides the eye is outside of: the ray enters the box there.
    let facing = select(eye[axis] < lo[axis], eye[axis] > hi[axis], positive);
    var o: VOut;
    o.pos = p;
    o.clip = select(vec4<f32>(0.0, 0.0, 0.0, 1.0), globals.view_proj * (obj.model * vec4<f32>(p, 1.0)), facing);
    return o;
}

fn to_face(k: u32, x: vec3<f32>) -> vec3<f32> {
    let f = obj.faces[k];
    return vec3<f32>(dot(f.to_u.xyz, x) + f.to_u.w, dot(f.to_v.xyz, x) + f.to_v.w, dot(f.to_s.xyz, x) + f.to_s.w);
}

// The depth of face k's surface at (u, v); 2 (below the box: never hit) where there is none.
//
// The 2x2 footprint of texel centres around (u, v): where its covered texels lie within three
// texels of depth of each other, the depth is bilinear weighted by coverage (a smooth
// surface), none where less than half covered. Otherwise the footprint straddles a depth
// discontinuity (an occluding contour, or a part this face sees too steeply) and only the
// nearest texel counts, as a patch in its tangent plane (with tangent-space normal (x, y, z)
// depth changes by (x·du − y·dv)/z texels of depth per texel, v running down the image and y
// up; the slope capped at 4), so no "rubber sheet" is stretched across the gap.
// `fc` is the face's (last texel u, last texel v, layer) and `tz` one texel in depth units.
fn surface_depth(fc: vec3<i32>, tz: f32, uv: vec2<f32>) -> f32 {
    let layer = fc.z;
    let size = fc.xy;
    let p = uv - vec2<f32>(0.5);
    let p0 = floor(p);
    let fr = p - p0;
    let i0 = vec2<i32>(p0);
    let q00 = clamp(i0, vec2<i32>(0), size);
    let q11 = clamp(i0 + vec2<i32>(1), vec2<i32>(0), size);
    let h00 = textureLoad(height_tex, q00, layer, 0).rg;
    let h10 = textureLoad(height_tex, vec2<i32>(q11.x, q00.y), layer, 0).rg;
    let h01 = textureLoad(height_tex, vec2<i32>(q00.x, q11.y), layer, 0).rg;
    let h11 = textureLoad(height_tex, q11, layer, 0).rg;
    let cv = vec4<f32>(h00.y, h10.y, h01.y, h11.y);
    let d = vec4<f32>(h00.x, h10.x, h01.x, h11.x) / max(cv, vec4<f32>(1e-6));
    let covered = cv > vec4<f32>(0.0);
    let dl = select(vec4<f32>(2.0), d, covered);
    let dh = select(vec4<f32>(-1.0), d, covered);
    let lo = min(min(dl.x, dl.y), min(dl.z, dl.w));
    let hi = max(max(dh.x, dh.y), max(dh.z, dh.w));
    if (hi - lo > 3.0 * tz) {
        let right = fr.x > 0.5;
        let down = fr.y > 0.5;
        let hk = select(select(h00, h10, right), select(h01, h11, right), down);
        if (hk.y < 0.5) {
            return 2.0;
        }
        let qk = vec2<i32>(select(q00.x, q11.x, right), select(q00.y, q11.y, down));
        let n = decode_oct16(textureLoad(normal_tex, qk, layer, 0).xy);
        let slope = vec2<f32>(n.x, -n.y) / max(n.z, 0.25);
        return hk.x / hk.y + tz * dot(slope, uv - (vec2<f32>(qk) + vec2<f32>(0.5)));
    }
    let w = vec4<f32>((1.0 - fr.x) * (1.0 - fr.y), fr.x * (1.0 - fr.y), (1.0 - fr.x) * fr.y, fr.x * fr.y);
    let cov = dot(w, cv);
    if (cov < 0.5) {
        return 2.0;
    }
    return dot(w, vec4<f32>(h00.x, h10.x, h01.x, h11.x)) / cov;
}

// Whether `surface_depth` used the nearest texel alone (a discontinuity under the footprint).
fn is_patch(fc: vec3<i32>, tz: f32, uv: vec2<f32>) -> bool {
    let layer = fc.z;
    let size = fc.xy;
    let i0 = vec2<i32>(floor(uv - vec2<f32>(0.5)));
    var lo = 2.0;
    var hi = -1.0;
    for (var j = 0; j < 4; j = j + 1) {
        let h = textureLoad(height_tex, clamp(i0 + vec2<i32>(j & 1, j >> 1u), vec2<i32>(0), size), layer, 0).rg;
        if (h.y > 0.0) {
            lo = min(lo, h.x / h.y);
            hi = max(hi, h.x / h.y);
        }
    }
    return hi - lo > 3.0 * tz;
}

// Whether the baked normal of the texel nearest to (u, v) faces the ray (direction dp in face
// coordinates): in the tangent frame (x along u, y against v, z out of the face, texels), the
// ray runs along (du, −dv, −ds/tz). A hit on a layer behind that does not is the other side
// of what the layer holds: a ray that came over the crest of an open sheet and slipped under
// the next layer's surface within the on-surface tolerance (dark seams along the crests).
fn faces_ray(fc: vec3<i32>, tz: f32, uv: vec2<f32>, dp: vec3<f32>) -> bool {
    let q = clamp(vec2<i32>(floor(uv)), vec2<i32>(0), fc.xy);
    let n = decode_oct16(textureLoad(normal_tex, q, fc.z, 0).xy);
    let d = vec3<f32>(dp.x, -dp.y, -dp.z / tz);
    return dot(n, d) <= 0.0;
}

// Face k's last texel (u, v) and the texture array layer of its layer l.
fn face_coords(k: u32, l: u32) -> vec3<i32> {
    let f = obj.faces[k].params;
    return vec3<i32>(i32(f.x) - 1, i32(f.y) - 1, i32(obj.slots[k * 8u + l].layer_depths.x));
}

// The part [x, y] of the ray p0 + τ·dp within the box [lo3, hi3] (y < x where it misses it);
// an axis the ray does not move along is either inside or never.
fn clip_to_box(p0: vec3<f32>, dp: vec3<f32>, lo3: vec3<f32>, hi3: vec3<f32>) -> vec2<f32> {
    let moving = abs(dp) > vec3<f32>(1e-7);
    let inv = 1.0 / select(vec3<f32>(1.0), dp, moving);
    let ta = (lo3 - p0) * inv;
    let tb = (hi3 - p0) * inv;
    let inside = (p0 >= lo3) & (p0 <= hi3);
    let t_in = select(select(vec3<f32>(2.0), vec3<f32>(-1.0), inside), min(ta, tb), moving);
    let t_out = select(select(vec3<f32>(-1.0), vec3<f32>(2.0), inside), max(ta, tb), moving);
    return vec2<f32>(max(max(t_in.x, t_in.y), t_in.z), min(min(t_out.x, t_out.y), t_out.z));
}

// The hit in the bracket [a0, b0] of the search along p0 + τ·dp (a0 above layer fc's surface,
// b0 at or below it), after `march.steps.y` bisections where `bisect`, or −1. A hit is on the
// sampled surface: not more than a texel (tz, plus the bracket left) below it. Deeper, the ray
// entered the height field through a side (a silhouette, or the side of a patch): what shows
// there is a part this face did not see. Behind the first layer (l > 0) the surface must also
// face the ray (`faces_ray`).
//
// With `slab` > 0 the bracket starts deeper than `slab` below the surface under it (the ray
// passed beneath a nearer part of the layer), and the bisection counts a point as below the
// surface only within `slab` of it: the bracket's start is then outside, as it must be.
fn refine(fc: vec3<i32>, tz: f32, l: u32, p0: vec3<f32>, dp: vec3<f32>, a0: f32, b0: f32, bisect: bool, slab: f32) -> f32 {
    var a = a0;
    var b = b0;
    if (bisect) {
        for (var j = 0u; j < march.steps.y; j = j + 1u) {
            let mid = 0.5 * (a + b);
            let pm = p0 + mid * dp;
            let below = pm.z - surface_depth(fc, tz, pm.xy);
            if (below >= 0.0 && (slab <= 0.0 || below <= slab)) {
                b = mid;
            } else {
                a = mid;
            }
        }
    }
    let ph = p0 + b * dp;
    if (ph.z - surface_depth(fc, tz, ph.xy) <= tz + abs(dp.z) * (b - a) && (l == 0u || faces_ray(fc, tz, ph.xy, dp))) {
        return b;
    }
    return -1.0;
}

// The first hit of face k's layer l along p0 + τ·dp with τ at most `tau_max`, or −1: linear
// search in steps of 1/n, binary refinement, hits below the sampled surface (and, behind the
// first layer, hits on a surface facing away from the ray) skipped.
//
// Only the steps where the ray can meet the layer are taken, within the box
// [u0, u1] x [v0, v1] x [s_lo, s_hi] of face coordinates: outside the slot's rectangle no
// covered texel is under the footprint (no surface there); the reconstructed surface lies
// within 4 texels of depth of the layer's covered depths (a patch's slope is at most 4 over
// half a texel each way), and a hit is kept at most a texel plus a step's bracket below it, so
// s_lo is the least covered depth less 5 texels and s_hi the greatest plus 6 texels and a
// step. Every sample in front of that box is above the surface (the search would only move
// its bracket on), and no sample a step beyond it can end a kept bracket, so the search gives
// what it would over the whole segment. The bracket's refinement and on-surface test are
// `refine`'s.
fn march_face(k: u32, l: u32, p0: vec3<f32>, dp: vec3<f32>, n: u32, tau_max: f32) -> f32 {
    let fc = face_coords(k, l);
    let tz = obj.faces[k].params.z;
    let slot = obj.slots[k * 8u + l];
    let nf = f32(n);
    let lo3 = vec3<f32>(slot.rect.xy, slot.layer_depths.y - 5.0 * tz);
    let hi3 = vec3<f32>(slot.rect.zw, slot.layer_depths.z + 6.0 * tz + abs(dp.z) / nf);
    let clipped = clip_to_box(p0, dp, lo3, hi3);
    let t_lo = clipped.x;
    let t_hi = clipped.y;
    if (t_hi < max(t_lo, 0.0) || t_lo > tau_max) {
        return -1.0;
    }
    let first = u32(clamp(floor(t_lo * nf), 0.0, nf));
    let last = min(min(n, u32(ceil(tau_max * nf))), u32(clamp(ceil(t_hi * nf), 0.0, nf)) + 1u);
    var lo = f32(first) / nf;
    var searching = true;
    // A sample deeper than `slab` below the surface under it cannot end a kept bracket of
    // that surface (the margins above): the ray has passed beneath a nearer part of the
    // layer (what lies behind a layer's surface is not solid to the back of the box), and a
    // surface of the layer it meets further on may still be crossed from above. There the
    // search re-arms (`deep`), and that bracket is bisected within the slab.
    let slab = 6.0 * tz + abs(dp.z) / nf;
    var deep = false;
    for (var i = first; i <= last; i = i + 1u) {
        let t = f32(i) / f32(n);
        let p = p0 + t * dp;
        let below = p.z - surface_depth(fc, tz, p.xy);
        if (below < 0.0) {
            searching = true;
            deep = false;
            lo = t;
            continue;
        }
        if (deep && below > slab) {
            // Still beneath: the bracket's start moves on.
            lo = t;
            continue;
        }
        if (searching) {
            let hit = refine(fc, tz, l, p0, dp, lo, t, i > first, select(0.0, slab, deep));
            if (hit >= 0.0) {
                return hit;
            }
            searching = false;
        }
        if (below > slab) {
            searching = true;
            deep = true;
            lo = t;
        }
    }
    return -1.0;
}

// The first hit of face k's layer l along p0 + τ·dp with τ at most `tau_max`, or −1, found
// in steps of at most a texel across the face and 8 texels of depth, taken only where the ray
// can meet the surface. Within the layer's box (as in `march_face`) the ray walks the cells of
// the tile pyramid (`tile_tex`: level 0 tiles of box_max.w² texels, each level above the
// union of four below): a cell whose depth bounds (less 5 texels, plus 6 and a step: the
// margins of `march_face`) the ray's part in it misses is skipped whole, and the walk climbs
// a level; one it meets is entered a level down; in a level-0 tile the ray is searched in
// fine steps over the part of it within the tile's bounds. In front of that part every
// sample is above the surface (the search would only move its bracket on), behind it every
// sample is more than a step's bracket below any covered texel's surface (no bracket ending
// there is kept). A skipped part ends as if its last sample were above the surface (it is,
// where no texel is covered): a bracket from there that ends on a covered texel below is
// refined and kept only when on the surface, as any other. So the walk finds what steps that
// fine over the whole segment would, at the cost of the cells it visits and the samples near
// the surface. Brackets and the on-surface test are those of `march_face` (`refine`).
fn march_face_texels(k: u32, l: u32, p0: vec3<f32>, dp: vec3<f32>, tau_max: f32) -> f32 {
    let fc = face_coords(k, l);
    let tz = obj.faces[k].params.z;
    let slot = obj.slots[k * 8u + l];
    let tile = obj.box_max.w;
    // τ per step: a texel across, 8 texels of depth (the eye is outside the face: dp.z > 0).
    let dz = max(dp.z, 1e-9);
    let step = 1.0 / max(max(abs(dp.x), abs(dp.y)), max(dz / (8.0 * tz), 1e-6));
    let below = 6.0 * tz + dz * step;
    let lo3 = vec3<f32>(slot.rect.xy, slot.layer_depths.y - 5.0 * tz);
    let hi3 = vec3<f32>(slot.rect.zw, slot.layer_depths.z + below);
    let clipped = clip_to_box(p0, dp, lo3, hi3);
    let t_start = max(clipped.x, 0.0);
    let t_end = min(clipped.y, tau_max);
    if (t_end < t_start) {
        return -1.0;
    }
    let top = i32(textureNumLevels(tile_tex)) - 1;
    let dir = select(vec2<f32>(-1.0), vec2<f32>(1.0), dp.xy > vec2<f32>(0.0));
    let flat_xy = abs(dp.xy) <= vec2<f32>(1e-7);
    let dxy = select(dp.xy, vec2<f32>(1.0), flat_xy);
    let nudge = 1e-3 / max(max(abs(dp.x), abs(dp.y)), 1e-6);
    var level = top;
    var t = t_start;
    var lo = t_start;
    var searching = true;
    for (var guard = 0u; guard < 2048u; guard = guard + 1u) {
        let size = tile * exp2(f32(level));
        // The cell the ray is in just after t (a thousandth of a texel on), and the τ where it
        // leaves it.
        let pc = p0.xy + (t + nudge) * dp.xy;
        let cell = floor(pc / size);
        let edge = (cell + max(dir, vec2<f32>(0.0))) * size;
        let t_edge = select((edge - p0.xy) / dxy, vec2<f32>(4.0), flat_xy);
        let t_next = max(min(min(t_edge.x, t_edge.y), t_end), t);
        let dims = vec2<i32>(textureDimensions(tile_tex, level).xy);
        let bounds = textureLoad(tile_tex, clamp(vec2<i32>(cell), vec2<i32>(0), dims - vec2<i32>(1)), fc.z, level).rg;
        // The part of [t, t_next] within the cell's depth bounds.
        let ta = max(t, (bounds.x - 5.0 * tz - p0.z) / dz);
        let tb = min(t_next, (bounds.y + below - p0.z) / dz);
        if (bounds.x > bounds.y || ta > tb) {
            // No surface in the cell, or the ray passes it above or below every surface point
            // in it: skip the cell. Its exit may open a bracket (`skipped`).
            searching = true;
            lo = t_next;
            if (t_next >= t_end) {
                break;
            }
            t = t_next;
            level = min(level + 1, top);
            continue;
        }
        if (level > 0) {
            level = level - 1;
            continue;
        }
        if (ta > t) {
            // Above every surface point of the tile up to ta.
            searching = true;
            lo = ta;
        }
        let n = u32(clamp(ceil((tb - ta) / step), 0.0, 4096.0));
        let dt = (tb - ta) / f32(max(n, 1u));
        var lo_covered = false;
        for (var i = 0u; i <= n; i = i + 1u) {
            var ts = ta + f32(i) * dt;
            let p = p0 + ts * dp;
            let sd = surface_depth(fc, tz, p.xy);
            if (p.z < sd && !(sd > 1.5 && lo_covered && searching)) {
                searching = true;
                lo = ts;
                lo_covered = sd < 1.5;
                continue;
            }
            if (!searching) {
                lo_covered = false;
                continue;
            }
            if (p.z < sd) {
                // Above a covered texel's surface, then off the surface's edge: the ray may
                // have crossed the surface in between, nearer than a step from its edge. Find
                // the edge; where the ray is below the surface there, the bracket ends there.
                var a = lo;
                var b = ts;
                for (var j = 0u; j < march.steps.y + 2u; j = j + 1u) {
                    let mid = 0.5 * (a + b);
                    if (surface_depth(fc, tz, (p0 + mid * dp).xy) < 1.5) {
                        a = mid;
                    } else {
                        b = mid;
                    }
                }
                let pe = p0 + a * dp;
                lo_covered = false;
                if (pe.z < surface_depth(fc, tz, pe.xy)) {
                    lo = ts;
                    continue;
                }
                ts = a;
            }
            let hit = refine(fc, tz, l, p0, dp, lo, ts, true, 0.0);
            if (hit >= 0.0) {
                return hit;
            }
            searching = false;
        }
        if (tb < t_next) {
            // Below every surface point of the tile from tb on: skipped.
            searching = true;
            lo = t_next;
        }
        if (t_next >= t_end) {
            break;
        }
        t = t_next;
    }
    return -1.0;
}

struct FOut {
    @location(0) color: vec4<f32>,
    @location(1) gbuffer: vec4<f32>,
    @builtin(frag_depth) depth: f32,
};

fn to_tangent(k: u32, d: vec3<f32>) -> vec3<f32> {
    let f = obj.faces[k];
    return vec3<f32>(dot(d, f.tangent.xyz), dot(d, f.bitangent.xyz), dot(d, f.normal.xyz));
}

@fragment
fn fs(in: VOut) -> FOut {
    let eye = (obj.inverse * globals.eye).xyz;
    let x0 = in.pos;
    let d = x0 - eye;
    // Where the ray leaves the box (ray parameter t, x = eye + t·d; the entry x0 is t = 1).
    let dd = select(d, vec3<f32>(1e-20), abs(d) < vec3<f32>(1e-20));
    let tf = max((obj.box_min.xyz - eye) / dd, (obj.box_max.xyz - eye) / dd);
    let t_exit = max(min(tf.x, min(tf.y, tf.z)), 1.0);
    let x1 = eye + t_exit * d;
    let seg = length(x1 - x0);

    // The baked faces whose rays run the way this one does (into the face, away from its
    // plane: at most one per axis), most directly facing the ray first. With the eye outside
    // a face's plane they are the faces it sees; with the eye between a pair of opposite
    // faces' planes, the ray starts inside the one's slab and still meets that face's layers
    // front first (a seat's underside seen from below its height, through a side of the box).
    var order = array<u32, 3>(6u, 6u, 6u);
    var align = array<f32, 3>(-2.0, -2.0, -2.0);
    let dir = normalize(d);
    for (var k = 0u; k < 6u; k = k + 1u) {
        let f = obj.faces[k];
        var a = -dot(dir, f.plane.xyz);
        if (f.params.w < 0.5 || a <= 0.0) {
            continue;
        }
        var id = k;
        for (var j = 0u; j < 3u; j = j + 1u) {
            if (a > align[j]) {
                let ta = align[j];
                let ti = order[j];
                align[j] = a;
                order[j] = id;
                a = ta;
                id = ti;
            }
        }
    }

    // The nearest hit over the faces. A patch hit (a part its face sees steeply or at a
    // contour) counts a texel and a half farther along the ray, so that it loses against a
    // smooth reconstruction of the same surface by another face.
    let n = max(march.steps.x, 1u);
    let push = 1.5 * obj.box_min.w / max(seg, 1e-30);
    // First layers first: their hits, mostly the nearest, cut short the search of the layers
    // behind.
    var best_key = 2.0;
    var best_tau = -1.0;
    var best_face = 6u;
    var best_layer = 0u;
    var layers = 0u;
    for (var j = 0u; j < 3u; j = j + 1u) {
        if (order[j] < 6u) {
            layers = max(layers, u32(obj.faces[order[j]].params.w));
        }
    }
    for (var l = 0u; l < layers; l = l + 1u) {
        for (var j = 0u; j < 3u; j = j + 1u) {
            let k = order[j];
            if (k >= 6u) {
                break;
            }
            if (l >= u32(obj.faces[k].params.w)) {
                continue;
            }
            let p0 = to_face(k, x0);
            let dp = to_face(k, x1) - p0;
            var tau = -1.0;
            if (TEXEL_SEARCH) {
                tau = march_face_texels(k, l, p0, dp, min(best_key, 1.0));
            } else {
                tau = march_face(k, l, p0, dp, n, min(best_key, 1.0));
            }
            if (tau < 0.0) {
                continue;
            }
            let key = tau + select(0.0, push, is_patch(face_coords(k, l), obj.faces[k].params.z, (p0 + tau * dp).xy));
            if (key < best_key) {
                best_key = key;
                best_tau = tau;
                best_face = k;
                best_layer = l;
            }
        }
    }
    if (best_face >= 6u) {
        discard;
    }
    let k = best_face;
    let f = obj.faces[k];
    let fc = face_coords(k, best_layer);
    let layer = fc.z;
    let p = to_face(k, x0) + best_tau * (to_face(k, x1) - to_face(k, x0));

    // Shade with the baked colour and normal, reconstructed with the depth's weights (the
    // nearest texel alone on a patch).
    let size = vec2<i32>(i32(f.params.x), i32(f.params.y)) - vec2<i32>(1);
    let q = p.xy - vec2<f32>(0.5);
    let q0 = floor(q);
    let fr = q - q0;
    let i0 = vec2<i32>(q0);
    let single = is_patch(fc, f.params.z, p.xy);
    let nearest = vec2<i32>(select(0, 1, fr.x > 0.5), select(0, 1, fr.y > 0.5));
    var acc_c = vec3<f32>(0.0);
    var acc_n = vec3<f32>(0.0);
    var cov = 0.0;
    for (var j = 0; j < 4; j = j + 1) {
        let o = vec2<i32>(j & 1, j >> 1u);
        let t = clamp(i0 + o, vec2<i32>(0), size);
        let bil = select(1.0 - fr.x, fr.x, o.x == 1) * select(1.0 - fr.y, fr.y, o.y == 1);
        let w = select(bil, select(0.0, 1.0, all(o == nearest)), single) * textureLoad(height_tex, t, layer, 0).g;
        if (w > 0.0) {
            acc_c = acc_c + w * textureLoad(color_tex, t, layer, 0).rgb;
            acc_n = acc_n + w * decode_oct16(textureLoad(normal_tex, t, layer, 0).xy);
            cov = cov + w;
        }
    }
    let albedo = acc_c / max(cov, 1e-6);
    let nt = safe_normalize(acc_n, vec3<f32>(0.0, 0.0, 1.0));

    let x_obj = x0 + best_tau * (x1 - x0);
    let world = (obj.model * vec4<f32>(x_obj, 1.0)).xyz;
    let v = safe_normalize(to_tangent(k, globals.eye.xyz - world), vec3<f32>(0.0, 0.0, 1.0));
    var l: array<vec3<f32>, 4>;
    for (var i = 0u; i < 4u; i = i + 1u) {
        let lp = globals.lights[i].position;
        l[i] = to_tangent(k, lp.xyz - lp.w * world);
    }
    var o: FOut;
    o.color = vec4<f32>(shade(albedo, nt, v, l), 1.0);
    // The depth of the hit (pushed back like its key for a patch, so that the depth test
    // against other relief objects and meshes agrees with the choice above).
    let x_depth = x0 + min(best_key, 1.0) * (x1 - x0);
    let clip = globals.view_proj * (obj.model * vec4<f32>(x_depth, 1.0));
    o.depth = clamp(clip.z / clip.w, 0.0, 1.0);
    let view_z = (globals.view * vec4<f32>(world, 1.0)).z;
    let n_world = nt.x * f.tangent.xyz + nt.y * f.bitangent.xyz + nt.z * f.normal.xyz;
    o.gbuffer = vec4<f32>(n_world, -view_z);
    return o;
}
