// A relief face: the quad of one pre-warped face, lit per pixel in the face's tangent space.
//
// The quad spans corner + [0,1]·edge_u + [0,1]·edge_v in object space: the part of the
// placement the warp returned that holds coverage (texel_rect). Each fragment samples the warped colour and normal-depth (bilinear,
// weighted by coverage; empty texels carry none), and writes the depth of the relief
// point it shows: X = Ct + (1 + k3·s)(P − Ct), i.e. X_view = (1 + k3·s)·P_view (docs/prewarp.md §1).

// Extra depth-test push of skin fragments, in units of the oblique bias (face.params.w).
const SKIN_DEPTH_BIAS: f32 = 8.0;
// Extra depth-test push of fragments whose normal faces away from the eye (the other side
// of a sheet than the one this face's rays saw), in the same units.
const BACK_DEPTH_BIAS: f32 = 8.0;

struct Face {
    model: mat4x4<f32>,
    corner: vec4<f32>,
    edge_u: vec4<f32>,
    edge_v: vec4<f32>,
    // World-space orthonormal tangent frame (x, y, z) = (â, n × â, n).
    tangent: vec4<f32>,
    bitangent: vec4<f32>,
    normal: vec4<f32>,
    // k3, target width, target height (texels), oblique depth bias (world units per 1 − n_z).
    params: vec4<f32>,
    // The part of the target the quad covers, in target texels: x0, y0, x1, y1; corner and
    // edges span it.
    texel_rect: vec4<f32>,
    // The row bands of texel_rect the quad is drawn in, one instance each (same form).
    bands: array<vec4<f32>, 32>,
};

@group(1) @binding(0) var<uniform> face: Face;
@group(1) @binding(1) var color_tex: texture_2d<f32>;
// The compact texel encoding (relief_core::texel_codec): the octahedral normal, u in 16 bits
// and v in bits 1–15 with the skin flag in bit 0 (encode_target_normal), and the depth as
// unorm16 (decoders in texel_codec.wgsl).
@group(1) @binding(2) var normal_tex: texture_2d<u32>;
@group(1) @binding(3) var depth_tex: texture_2d<u32>;


struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) texel: vec2<f32>,
    @location(1) view_pos: vec3<f32>,
    // Tangent space: toward the eye, and toward each light, from the quad point.
    @location(2) v_ts: vec3<f32>,
    @location(3) l0: vec3<f32>,
    @location(4) l1: vec3<f32>,
    @location(5) l2: vec3<f32>,
    @location(6) l3: vec3<f32>,
};

fn to_tangent(d: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(d, face.tangent.xyz), dot(d, face.bitangent.xyz), dot(d, face.normal.xyz));
}

fn light_ts(i: u32, world: vec3<f32>) -> vec3<f32> {
    let p = globals.lights[i].position;
    return to_tangent(p.xyz - p.w * world);
}

@vertex
fn vs(@builtin(vertex_index) index: u32, @builtin(instance_index) band: u32) -> VOut {
    // Triangle strip: (0,0) (1,0) (0,1) (1,1), over this instance's band of texel_rect.
    let corner = vec2<f32>(f32(index & 1u), f32(index >> 1u));
    let rect = face.bands[band];
    let texel = mix(rect.xy, rect.zw, corner);
    let st = (texel - face.texel_rect.xy) / max(face.texel_rect.zw - face.texel_rect.xy, vec2<f32>(1e-6));
    let p_obj = face.corner.xyz + st.x * face.edge_u.xyz + st.y * face.edge_v.xyz;
    let world = (face.model * vec4<f32>(p_obj, 1.0)).xyz;
    var o: VOut;
    o.clip = globals.view_proj * vec4<f32>(world, 1.0);
    // The fragment writes the depth of the relief point it shows, so the quad's own depth
    // only decides clipping. A quad point P showing relief point X at depth s has view depth
    // depth(X) / (1 + k3·s) (k3 ≥ 0 for an eye outside the box), so where X is beyond the
    // near plane, P is beyond near / (1 + k3), and never beyond X. Deep samples slide toward
    // the epipole and put P nearer than the near plane (eye close to a face at an oblique
    // angle): clip the quad at near / (1 + k3) and far instead, which keeps every such P and
    // still cuts the empty parts of the quad that reach toward the eye.
    let r = globals.proj[2][2];
    let rn = globals.proj[3][2];
    let near = rn / r;
    let far = rn / (1.0 + r);
    let near_quad = near / (1.0 + max(face.params.x, 0.0));
    o.clip.z = (o.clip.w - near_quad) * far / (far - near_quad);
    o.texel = texel;
    o.view_pos = (globals.view * vec4<f32>(world, 1.0)).xyz;
    o.v_ts = to_tangent(globals.eye.xyz - world);
    o.l0 = light_ts(0u, world);
    o.l1 = light_ts(1u, world);
    o.l2 = light_ts(2u, world);
    o.l3 = light_ts(3u, world);
    return o;
}

struct FOut {
    @location(0) color: vec4<f32>,
    @location(1) gbuffer: vec4<f32>,
    @builtin(frag_depth) depth: f32,
};

@fragment
fn fs(in: VOut) -> FOut {
    let size = vec2<i32>(i32(face.params.y), i32(face.params.z));
    let p = in.texel - vec2<f32>(0.5);
    let p0 = floor(p);
    let fr = p - p0;
    let i0 = vec2<i32>(p0);
    // Colour first: most fragments of the quad outside the relief's silhouette are
    // discarded before the normal-depth texels are read.
    var q: array<vec2<i32>, 4>;
    var wa: array<f32, 4>;
    var acc_c = vec3<f32>(0.0);
    var cov = 0.0;
    for (var k = 0; k < 4; k = k + 1) {
        let o = vec2<i32>(k & 1, k >> 1u);
        let t = i0 + o;
        q[k] = clamp(t, vec2<i32>(0), size - vec2<i32>(1));
        // A tap beyond the target is empty (not the border texel again: clamping would
        // stretch a relief that touches the target's edge half a texel outward).
        let outside = any(t != q[k]);
        let w = select(1.0 - fr.x, fr.x, o.x == 1) * select(1.0 - fr.y, fr.y, o.y == 1);
        let c = textureLoad(color_tex, q[k], 0);
        wa[k] = select(w * c.a, 0.0, outside);
        acc_c = acc_c + wa[k] * c.rgb;
        cov = cov + wa[k];
    }
    // Less than half covered: outside the relief's silhouette.
    if (cov < 0.5) {
        discard;
    }
    // Normals decoded per tap, then averaged with the colour's weights and normalised. A
    // skin tap's normal counts at SKIN_NORMAL_LENGTH = 2, as the warp wrote it.
    var acc_n = vec3<f32>(0.0);
    var acc_s = 0.0;
    for (var k = 0; k < 4; k = k + 1) {
        if (wa[k] > 0.0) {
            let code = textureLoad(normal_tex, q[k], 0).xy;
            let len = select(1.0, 2.0, (code.y & 1u) == 1u);
            acc_n = acc_n + (wa[k] * len) * decode_target_normal(code);
            acc_s = acc_s + wa[k] * decode_depth16(textureLoad(depth_tex, q[k], 0).x);
        }
    }
    let albedo = acc_c / cov;
    let s = clamp(acc_s / cov, 0.0, 1.0);
    let n = safe_normalize(acc_n, vec3<f32>(0.0, 0.0, 1.0));
    let k3 = face.params.x;
    // The relief point X seen here: toward the eye the same direction as from P; toward a
    // point light, (L − X) = (L − P) + k3·s·(Ct − P).
    let v = safe_normalize(in.v_ts, vec3<f32>(0.0, 0.0, 1.0));
    let shift = k3 * s * in.v_ts;
    var l: array<vec3<f32>, 4>;
    l[0] = in.l0 + globals.lights[0].position.w * shift;
    l[1] = in.l1 + globals.lights[1].position.w * shift;
    l[2] = in.l2 + globals.lights[2].position.w * shift;
    l[3] = in.l3 + globals.lights[3].position.w * shift;
    var o: FOut;
    o.color = vec4<f32>(shade(albedo, n, v, l), 1.0);
    let x_view = in.view_pos * (1.0 + k3 * s);
    // Depth-test depth pushed back along the ray where this face sees the surface edge-on
    // (OBLIQUE_DEPTH_BIAS in relief_gpu.rs): a face that sees it squarely wins.
    // Skin texels (relief_warp::skins, flagged in the normal's bit 0) carry normals of
    // length 2: their share of this fragment, 0 to 1, pushes it back SKIN_DEPTH_BIAS times
    // further, so real surface any face saw wins over a skin within that distance behind it.
    // A normal facing away from the eye is the other side of a sheet than the one the eye
    // sees (open surfaces are baked two-sided, each side by the faces whose rays reach it):
    // pushed back BACK_DEPTH_BIAS times, it loses to the side the eye sees, and is drawn only
    // where nothing else is.
    let skin = clamp(length(acc_n) / cov - 1.0, 0.0, 1.0);
    let back = clamp(-8.0 * dot(n, v), 0.0, 1.0);
    let bias = face.params.w * (1.0 - clamp(n.z, 0.0, 1.0) + SKIN_DEPTH_BIAS * skin + BACK_DEPTH_BIAS * back);
    let x_test = x_view * (1.0 + bias / max(length(x_view), 1e-20));
    let clip = globals.proj * vec4<f32>(x_test, 1.0);
    o.depth = clamp(clip.z / clip.w, 0.0, 1.0);
    let n_world = n.x * face.tangent.xyz + n.y * face.bitangent.xyz + n.z * face.normal.xyz;
    o.gbuffer = vec4<f32>(n_world, -x_view.z);
    return o;
}
