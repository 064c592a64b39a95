// The compact texel encoding (relief_core::texel_codec, docs/format.md "The compact
// encoding"): the decoders the relief and ray-march shaders read with, and the encoders the
// GPU warp writes with.

// The unit direction of an octahedral square point p in [-1, 1]^2: unfold the lower half.
fn oct_direction(p: vec2<f32>) -> vec3<f32> {
    let z = 1.0 - abs(p.x) - abs(p.y);
    let t = max(-z, 0.0);
    let xy = p + select(vec2<f32>(t), vec2<f32>(-t), p >= vec2<f32>(0.0));
    return normalize(vec3<f32>(xy, z));
}

// texel_codec::decode_oct: two 16-bit components centred on 32767.
fn decode_oct16(q: vec2<u32>) -> vec3<f32> {
    return oct_direction((min(vec2<f32>(q), vec2<f32>(65534.0)) - 32767.0) / 32767.0);
}

// texel_codec::decode_target_normal: u in 16 bits, v in bits 1-15 (centred on 16383); the
// flag in bit 0 is read by the caller.
fn decode_target_normal(q: vec2<u32>) -> vec3<f32> {
    let p = vec2<f32>(
        (min(f32(q.x), 65534.0) - 32767.0) / 32767.0,
        (min(f32(q.y >> 1u), 32766.0) - 16383.0) / 16383.0,
    );
    return oct_direction(p);
}

// texel_codec::decode_depth: unorm16.
fn decode_depth16(q: u32) -> f32 {
    return f32(q) / 65535.0;
}

// texel_codec::encode_target_normal: the octahedral point of n (zero: +z's), u in 16 bits,
// v in bits 1-15, the flag in bit 0.
fn encode_target_normal(n: vec3<f32>, flag: bool) -> vec2<u32> {
    let l1 = abs(n.x) + abs(n.y) + abs(n.z);
    var p = vec2<f32>(0.0);
    if l1 > 0.0 {
        let r = n.xy / l1;
        let sgn = select(vec2<f32>(-1.0), vec2<f32>(1.0), r >= vec2<f32>(0.0));
        p = select((vec2<f32>(1.0) - abs(r.yx)) * sgn, r, n.z >= 0.0);
    }
    let c = clamp(p, vec2<f32>(-1.0), vec2<f32>(1.0));
    let u = u32(c.x * 32767.0 + 32767.5);
    let v = u32(c.y * 16383.0 + 16383.5);
    return vec2<u32>(u, (v << 1u) | select(0u, 1u, flag));
}

// texel_codec::encode_depth: unorm16 of s in [0, 1], rounded to nearest (ties up).
fn encode_depth16(s: f32) -> u32 {
    return u32(clamp(s, 0.0, 1.0) * 65535.0 + 0.5);
}
