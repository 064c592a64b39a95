// The direct mesh renderer (ground truth): lit per pixel in world space.

struct Object {
    model: mat4x4<f32>,
    // Inverse transpose of the model matrix's linear part (in a mat4 for alignment).
    normal_matrix: mat4x4<f32>,
};

struct MaterialU {
    base_color: vec4<f32>,
    // x: the alpha cutoff of a mask or blend material (AlphaMode::cutoff), negative when
    // the material is opaque.
    alpha: vec4<f32>,
};

@group(1) @binding(0) var<uniform> object: Object;
@group(2) @binding(0) var<uniform> material: MaterialU;
@group(2) @binding(1) var base_tex: texture_2d<f32>;
@group(2) @binding(2) var base_sampler: sampler;

struct VIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) color: vec4<f32>,
};

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) color: vec4<f32>,
    @location(4) view_z: f32,
};

@vertex
fn vs(v: VIn) -> VOut {
    var o: VOut;
    let world = object.model * vec4<f32>(v.position, 1.0);
    o.world = world.xyz;
    o.clip = globals.view_proj * world;
    o.normal = (object.normal_matrix * vec4<f32>(v.normal, 0.0)).xyz;
    o.uv = v.uv;
    o.color = v.color;
    o.view_z = (globals.view * world).z;
    return o;
}

struct FOut {
    @location(0) color: vec4<f32>,
    // World-space normal and eye depth (distance along the view axis).
    @location(1) gbuffer: vec4<f32>,
};

@fragment
fn fs(in: VOut, @builtin(front_facing) front: bool) -> FOut {
    let base = material.base_color * textureSample(base_tex, base_sampler, in.uv) * in.color;
    // The baker's alpha rule: below the cutoff the surface is not there.
    if material.alpha.x >= 0.0 && base.a < material.alpha.x {
        discard;
    }
    let albedo = base.rgb;
    var n = safe_normalize(in.normal, vec3<f32>(0.0, 0.0, 1.0));
    let v = safe_normalize(globals.eye.xyz - in.world, n);
    // Open meshes seen from behind: a back face whose normal faces away is lit from the
    // side the eye sees, as the baker turns such a normal toward the ray that saw it. (A
    // front face keeps its normal, even turned away at a silhouette; so does a mesh wound
    // inward throughout, whose normals face the eye.)
    if !front && dot(n, v) < 0.0 {
        n = -n;
    }
    var l: array<vec3<f32>, 4>;
    for (var i = 0u; i < 4u; i = i + 1u) {
        let p = globals.lights[i].position;
        l[i] = p.xyz - p.w * in.world;
    }
    var o: FOut;
    o.color = vec4<f32>(shade(albedo, n, v, l), 1.0);
    o.gbuffer = vec4<f32>(n, -in.view_z);
    return o;
}
