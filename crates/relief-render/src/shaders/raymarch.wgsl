// GPU per-pixel relief mapping (after Policarpo, Oliveira and Comba 2005): one baked face's
// height field ray-marched in the fragment shader, straight from the baked textures (no
// pre-warp, nothing uploaded per frame).
//
// One draw per visible baked face covers the box's sides that face the eye (36 vertices, the
// sides facing away collapse to nothing), so every ray through the box is tested against
// this face's height field, also rays that enter the box through another side: a surface
// point seen by this face is drawn wherever it shows, and the depth test merges the faces
// (like the pre-warp path's enlarged quads).
//
// Per fragment: the ray from the eye through the fragment's point on the box, clipped to the
// box, is expressed in the face's texture space (u, v in texels, depth s in [0, 1]; the box
// is [0, W] x [0, H] x [0, 1] there). A linear search of `steps.x` equal steps along the
// clipped segment finds the first sample at or below the surface, then `steps.y` bisection
// steps refine it. The depth map is sampled bilinearly between texel centres (texel (i, j)
// holds the surface at u = i + 0.5, v = j + 0.5, docs/format.md), weighted by coverage;
// less than half covered means "no surface" (never hit). A hit whose refined point lies more
// than two texels (plus the final bracket) below the surface is the ray entering the face's
// height field through its side, not crossing the surface: it is discarded, since the
// surface there is what another face saw. Rays that reach the far side of the box without a
// hit are discarded.

struct MarchFace {
    model: mat4x4<f32>,
    inverse: mat4x4<f32>,
    // Object space to face coordinates: u = dot(to_u.xyz, x) + to_u.w (texels), v likewise,
    // s (depth, 0 on the face plane, 1 on the opposite side of the box).
    to_u: vec4<f32>,
    to_v: vec4<f32>,
    to_s: vec4<f32>,
    // The relief box, object space.
    box_min: vec4<f32>,
    box_max: vec4<f32>,
    // World-space orthonormal tangent frame (x, y, z) = (â, n × â, n) of the baked normals.
    tangent: vec4<f32>,
    bitangent: vec4<f32>,
    normal: vec4<f32>,
    // Face width and height (texels), one texel in depth units, unused.
    params: vec4<f32>,
};

struct March {
    // Linear steps, binary steps, unused, unused.
    steps: vec4<u32>,
};

@group(1) @binding(0) var<uniform> face: MarchFace;
@group(1) @binding(1) var color_tex: texture_2d<f32>;
@group(1) @binding(2) var normal_tex: texture_2d<f32>;
// rg = (coverage · depth, coverage).
@group(1) @binding(3) var height_tex: texture_2d<f32>;
@group(2) @binding(0) var<uniform> march: March;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    // Object-space point on the box surface.
    @location(0) obj: vec3<f32>,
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
    let lo = face.box_min.xyz;
    let hi = face.box_max.xyz;
    var p = lo;
    p[axis] = select(lo[axis], hi[axis], positive);
    p[i1] = select(lo[i1], hi[i1], c == 1u || c == 2u);
    p[i2] = select(lo[i2], hi[i2], c >= 2u);
    let eye = (face.inverse * globals.eye).xyz;
    // Only the sides the eye is outside of: the ray enters the box there.
    let facing = select(eye[axis] < lo[axis], eye[axis] > hi[axis], positive);
    var o: VOut;
    o.obj = p;
    o.clip = select(vec4<f32>(0.0, 0.0, 0.0, 1.0), globals.view_proj * (face.model * vec4<f32>(p, 1.0)), facing);
    return o;
}

fn to_face(x: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(face.to_u.xyz, x) + face.to_u.w, dot(face.to_v.xyz, x) + face.to_v.w, dot(face.to_s.xyz, x) + face.to_s.w);
}

fn texel_size() -> vec2<i32> {
    return vec2<i32>(i32(face.params.x), i32(face.params.y));
}

// The 2×2 texel footprint of (u, v) (texel centres at i + 0.5) with the weights that
// reconstruct the surface there, and its depth. Where the covered texels of the footprint lie
// within three texels of depth of each other, the weights are bilinear times coverage (a
// smooth surface); otherwise the footprint straddles a depth discontinuity (an occluding
// contour, or a part this face sees too steeply) and only the nearest texel counts, as a
// patch in its tangent plane, so no "rubber sheet" is stretched across the gap: the patch is
// a surface sample, the sides of the column below it are not (see the hit test in `fs`).
// The depth is 2 (below the box: never hit) where less than half covered.
struct Footprint {
    q: array<vec2<i32>, 4>,
    w: array<f32, 4>,
    depth: f32,
    // Whether only the nearest texel counts (a depth discontinuity under the footprint).
    single: bool,
};

fn footprint(uv: vec2<f32>) -> Footprint {
    let size = texel_size();
    let p = uv - vec2<f32>(0.5);
    let p0 = floor(p);
    let fr = p - p0;
    let i0 = vec2<i32>(p0);
    var f: Footprint;
    f.single = false;
    var h: array<vec2<f32>, 4>;
    var lo = 2.0;
    var hi = -1.0;
    let nearest = select(0, 1, fr.x > 0.5) + select(0, 2, fr.y > 0.5);
    for (var k = 0; k < 4; k = k + 1) {
        let o = vec2<i32>(k & 1, k >> 1u);
        f.q[k] = clamp(i0 + o, vec2<i32>(0), size - vec2<i32>(1));
        let w = select(1.0 - fr.x, fr.x, o.x == 1) * select(1.0 - fr.y, fr.y, o.y == 1);
        h[k] = textureLoad(height_tex, f.q[k], 0).rg;
        f.w[k] = w * h[k].y;
        if (h[k].y > 0.0) {
            let d = h[k].x / h[k].y;
            lo = min(lo, d);
            hi = max(hi, d);
        }
    }
    if (hi - lo > 3.0 * face.params.z) {
        // The nearest texel alone, as a small patch in its tangent plane: with tangent-space
        // normal (x, y, z), depth changes by (x·du − y·dv)/z texels of depth per texel (v runs
        // down the image, y up), the slope capped at 4.
        for (var k = 0; k < 4; k = k + 1) {
            f.w[k] = select(0.0, h[k].y, k == nearest);
        }
        let c = h[nearest];
        let n = textureLoad(normal_tex, f.q[nearest], 0).xyz;
        let slope = vec2<f32>(n.x, -n.y) / max(n.z, 0.25);
        let offset = uv - (vec2<f32>(f.q[nearest]) + vec2<f32>(0.5));
        f.depth = select(c.x / max(c.y, 1e-6) + face.params.z * dot(slope, offset), 2.0, c.y < 0.5);
        f.single = true;
        return f;
    }
    var acc = vec2<f32>(0.0);
    for (var k = 0; k < 4; k = k + 1) {
        acc = acc + f.w[k] * vec2<f32>(h[k].x / max(h[k].y, 1e-6), 1.0);
    }
    // acc.y is the bilinear coverage.
    f.depth = select(acc.x / max(acc.y, 1e-6), 2.0, acc.y < 0.5);
    return f;
}

// `footprint(uv).depth` without the arrays (the march's inner loop).
fn surface_depth(uv: vec2<f32>) -> f32 {
    let size = texel_size() - vec2<i32>(1);
    let p = uv - vec2<f32>(0.5);
    let p0 = floor(p);
    let fr = p - p0;
    let i0 = vec2<i32>(p0);
    let q00 = clamp(i0, vec2<i32>(0), size);
    let q11 = clamp(i0 + vec2<i32>(1), vec2<i32>(0), size);
    let h00 = textureLoad(height_tex, q00, 0).rg;
    let h10 = textureLoad(height_tex, vec2<i32>(q11.x, q00.y), 0).rg;
    let h01 = textureLoad(height_tex, vec2<i32>(q00.x, q11.y), 0).rg;
    let h11 = textureLoad(height_tex, q11, 0).rg;
    let d = vec4<f32>(h00.x, h10.x, h01.x, h11.x) / max(vec4<f32>(h00.y, h10.y, h01.y, h11.y), vec4<f32>(1e-6));
    let covered = vec4<f32>(h00.y, h10.y, h01.y, h11.y) > vec4<f32>(0.0);
    let lo = min(min(select(2.0, d.x, covered.x), select(2.0, d.y, covered.y)), min(select(2.0, d.z, covered.z), select(2.0, d.w, covered.w)));
    let hi = max(max(select(-1.0, d.x, covered.x), select(-1.0, d.y, covered.y)), max(select(-1.0, d.z, covered.z), select(-1.0, d.w, covered.w)));
    if (hi - lo > 3.0 * face.params.z) {
        // The nearest texel's tangent-plane patch (as in `footprint`).
        let k = select(0, 1, fr.x > 0.5) + select(0, 2, fr.y > 0.5);
        let hk = select(select(h00, h10, k == 1), select(h01, h11, k == 3), k >= 2);
        let qk = vec2<i32>(select(q00.x, q11.x, fr.x > 0.5), select(q00.y, q11.y, fr.y > 0.5));
        if (hk.y < 0.5) {
            return 2.0;
        }
        let n = textureLoad(normal_tex, qk, 0).xyz;
        let slope = vec2<f32>(n.x, -n.y) / max(n.z, 0.25);
        return hk.x / hk.y + face.params.z * dot(slope, uv - (vec2<f32>(qk) + vec2<f32>(0.5)));
    }
    let w = vec4<f32>((1.0 - fr.x) * (1.0 - fr.y), fr.x * (1.0 - fr.y), (1.0 - fr.x) * fr.y, fr.x * fr.y);
    let cov = dot(w, vec4<f32>(h00.y, h10.y, h01.y, h11.y));
    if (cov < 0.5) {
        return 2.0;
    }
    return dot(w, vec4<f32>(h00.x, h10.x, h01.x, h11.x)) / cov;
}

struct FOut {
    @location(0) color: vec4<f32>,
    @location(1) gbuffer: vec4<f32>,
    @builtin(frag_depth) depth: f32,
};

fn to_tangent(d: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(d, face.tangent.xyz), dot(d, face.bitangent.xyz), dot(d, face.normal.xyz));
}

@fragment
fn fs(in: VOut) -> FOut {
    let eye = (face.inverse * globals.eye).xyz;
    let x0 = in.obj;
    let d = x0 - eye;
    // Where the ray leaves the box (ray parameter t, x = eye + t·d; the entry x0 is t = 1).
    let dd = select(d, vec3<f32>(1e-20), abs(d) < vec3<f32>(1e-20));
    let ta = (face.box_min.xyz - eye) / dd;
    let tb = (face.box_max.xyz - eye) / dd;
    let tf = max(ta, tb);
    let t_exit = max(min(tf.x, min(tf.y, tf.z)), 1.0);
    let x1 = eye + t_exit * d;
    let p0 = to_face(x0);
    let dp = to_face(x1) - p0;

    // Linear search for the first sample at or below the surface after one above it (or at
    // the entry), then binary refinement of that bracket. A refined hit that is not on the
    // sampled surface (the test below) is dropped and the search goes on once the ray is
    // above the surface again.
    let steps = max(march.steps.x, 1u);
    let tol = 1.0 * face.params.z;
    var lo = 0.0;
    var hi = -1.0;
    var searching = true;
    for (var i = 0u; i <= steps; i = i + 1u) {
        let t = f32(i) / f32(steps);
        let p = p0 + t * dp;
        if (p.z < surface_depth(p.xy)) {
            searching = true;
            lo = t;
            continue;
        }
        if (!searching) {
            continue;
        }
        var a = lo;
        var b = t;
        if (i > 0u) {
            for (var j = 0u; j < march.steps.y; j = j + 1u) {
                let mid = 0.5 * (a + b);
                let pm = p0 + mid * dp;
                if (pm.z >= surface_depth(pm.xy)) {
                    b = mid;
                } else {
                    a = mid;
                }
            }
        }
        let ph = p0 + b * dp;
        // On the sampled surface: not more than two texels (plus the bracket left) below it.
        // Deeper, the ray entered the height field through a side (a silhouette, or the side
        // of a texel column at a depth discontinuity): what it shows there is a part this
        // face did not see, drawn by a face that did.
        if (ph.z - surface_depth(ph.xy) <= tol + abs(dp.z) * (b - a)) {
            lo = a;
            hi = b;
            break;
        }
        searching = false;
    }
    if (hi < 0.0) {
        discard;
    }
    let p = p0 + hi * dp;

    // Shade the hit with the baked colour and normal, reconstructed with the same weights.
    let fp = footprint(p.xy);
    var acc_c = vec3<f32>(0.0);
    var acc_n = vec3<f32>(0.0);
    var cov = 0.0;
    for (var k = 0; k < 4; k = k + 1) {
        let w = fp.w[k];
        if (w > 0.0) {
            acc_c = acc_c + w * textureLoad(color_tex, fp.q[k], 0).rgb;
            acc_n = acc_n + w * textureLoad(normal_tex, fp.q[k], 0).xyz;
            cov = cov + w;
        }
    }
    let albedo = acc_c / max(cov, 1e-6);
    let n = safe_normalize(acc_n, vec3<f32>(0.0, 0.0, 1.0));

    let x_obj = x0 + hi * (x1 - x0);
    let world = (face.model * vec4<f32>(x_obj, 1.0)).xyz;
    let v = safe_normalize(to_tangent(globals.eye.xyz - world), vec3<f32>(0.0, 0.0, 1.0));
    var l: array<vec3<f32>, 4>;
    for (var i = 0u; i < 4u; i = i + 1u) {
        let lp = globals.lights[i].position;
        l[i] = to_tangent(lp.xyz - lp.w * world);
    }
    var o: FOut;
    o.color = vec4<f32>(shade(albedo, n, v, l), 1.0);
    // A patch (a part this face sees steeply or at a contour) loses the depth test against
    // a smooth reconstruction of the same surface by another face: its depth is pushed back
    // by a texel and a half along the ray.
    let texel_len = 1.0 / length(face.to_u.xyz);
    let x_depth = x_obj + select(0.0, 1.5 * texel_len, fp.single) * normalize(x1 - x0);
    let world_depth = (face.model * vec4<f32>(x_depth, 1.0)).xyz;
    let clip = globals.view_proj * vec4<f32>(world_depth, 1.0);
    o.depth = clamp(clip.z / clip.w, 0.0, 1.0);
    let view_z = (globals.view * vec4<f32>(world, 1.0)).z;
    let n_world = n.x * face.tangent.xyz + n.y * face.bitangent.xyz + n.z * face.normal.xyz;
    o.gbuffer = vec4<f32>(n_world, -view_z);
    return o;
}
