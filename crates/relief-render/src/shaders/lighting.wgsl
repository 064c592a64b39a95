// Shared by mesh.wgsl and relief.wgsl (prepended to both): the per-frame globals and the
// Blinn-Phong model. Every vector handed to `shade` is in one orthonormal frame (world
// space for meshes, the face's tangent space for relief quads).

struct Light {
    // xyz: direction toward the light (w = 0) or its position (w = 1).
    position: vec4<f32>,
    color: vec4<f32>,
};

struct Globals {
    view: mat4x4<f32>,
    proj: mat4x4<f32>,
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // rgb: ka * ambient colour.
    ambient: vec4<f32>,
    // kd, ks, shininess, unused (the light count is LIGHTS, below).
    material: vec4<f32>,
    lights: array<Light, 4>,
};

@group(0) @binding(0) var<uniform> globals: Globals;

// The number of lights, fixed per pipeline (`Pipelines` are built per light count): a loop
// bounded by a uniform makes Mesa's lavapipe recompile the shader with the value inlined
// whenever the uniform buffer is written, every frame, and keep every copy (about 3 MB a
// frame for the ray-march; docs/render.md), and evaluating all four and selecting the unused
// ones away cost a sixth of a relief frame's draw.
override LIGHTS: u32 = 4u;

fn safe_normalize(x: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len2 = dot(x, x);
    if (len2 > 1e-30) {
        return x * inverseSqrt(len2);
    }
    return fallback;
}

// Light i's vector toward the light at a point, given the vector from the point to the
// light's position (for point lights) in the same frame as the direction `toward`.
fn blinn_phong(albedo: vec3<f32>, n: vec3<f32>, v: vec3<f32>, l_raw: vec3<f32>, color: vec3<f32>) -> vec3<f32> {
    let l = safe_normalize(l_raw, n);
    let ndl = max(dot(n, l), 0.0);
    if (ndl <= 0.0) {
        return vec3<f32>(0.0);
    }
    let h = safe_normalize(l + v, n);
    let spec = pow(max(dot(n, h), 0.0), globals.material.z);
    return color * (globals.material.x * albedo * ndl + globals.material.y * spec);
}

// Ambient plus the lights; `l[i]` is light i's (unnormalised) vector toward the light.
fn shade(albedo: vec3<f32>, n: vec3<f32>, v: vec3<f32>, l: array<vec3<f32>, 4>) -> vec3<f32> {
    var c = globals.ambient.rgb * albedo;
    for (var i = 0u; i < min(LIGHTS, 4u); i = i + 1u) {
        c = c + blinn_phong(albedo, n, v, l[i], globals.lights[i].color.rgb);
    }
    return c;
}
