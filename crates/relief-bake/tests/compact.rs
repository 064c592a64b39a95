//! What the compact texel encoding (`relief_core::texel_codec`) costs against f32, on an
//! analytic sphere and torus baked at 256²: every covered texel's normal and depth encoded
//! and decoded, the normal's angle error in degrees and the depth error in texels
//! (`|Δs| · |f| / |a|`) must stay under 0.5° and 0.1 texel. docs/format.md ("The compact
//! encoding") lists the figures this prints:
//!
//! ```text
//! cargo nextest run -p relief-bake --test compact --no-capture
//! ```

mod common;

use glam::DVec3;
use relief_bake::{bake, BakeOptions};
use relief_core::texel_codec::{
    decode_depth, decode_oct, decode_oct_bits, decode_target_normal, encode_depth, encode_oct, encode_oct_bits, encode_target_normal,
};
use relief_core::ReliefObject;
use relief_mesh::{shapes, Material, Mesh};

const RESOLUTION: u32 = 256;

fn run(mesh: &Mesh) -> ReliefObject {
    let options = BakeOptions {
        resolution: RESOLUTION,
        samples: 2,
        ..BakeOptions::default()
    };
    bake(mesh, common::source(), &options, &|_| {}).unwrap().0
}

fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
    let (a, b) = (DVec3::from(a.map(|c| c as f64)), DVec3::from(b.map(|c| c as f64)));
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Max and mean of the normal error (degrees) and the depth error (texels) over every
/// covered texel of every face, with `codec` turning a normal and depth into their decoded
/// values.
#[derive(Debug, Default)]
struct Errors {
    texels: usize,
    normal_max: f64,
    normal_mean: f64,
    depth_max: f64,
    depth_mean: f64,
}

fn measure(obj: &ReliefObject, codec: impl Fn([f32; 3], f32) -> ([f32; 3], f32)) -> Errors {
    let mut e = Errors::default();
    for (&face, tex) in &obj.faces {
        let frame = obj.frame(face);
        // Depth 1 spans |f| / |a| texels.
        let texels_per_depth = frame.f.length() / frame.a.length();
        for (c, nd) in tex.color.iter().zip(&tex.normal_depth) {
            if c[3] == 0 {
                continue;
            }
            let n = [nd[0], nd[1], nd[2]];
            let (back, s) = codec(n, nd[3]);
            let angle = angle_deg(n, back);
            let depth = (s as f64 - nd[3] as f64).abs() * texels_per_depth;
            e.texels += 1;
            e.normal_max = e.normal_max.max(angle);
            e.normal_mean += angle;
            e.depth_max = e.depth_max.max(depth);
            e.depth_mean += depth;
        }
    }
    e.normal_mean /= e.texels.max(1) as f64;
    e.depth_mean /= e.texels.max(1) as f64;
    e
}

fn compact(n: [f32; 3], s: f32) -> ([f32; 3], f32) {
    (decode_oct(encode_oct(n)), decode_depth(encode_depth(s)))
}

fn target(n: [f32; 3], s: f32) -> ([f32; 3], f32) {
    (
        decode_target_normal(encode_target_normal(n, false)).0,
        decode_depth(encode_depth(s)),
    )
}

fn check(name: &str, obj: &ReliefObject) {
    for (what, e) in [("asset", measure(obj, compact)), ("GPU target", measure(obj, target))] {
        eprintln!(
            "{name} {RESOLUTION}² {what}: {} covered texels; normal error max {:.5}° mean {:.5}°; depth error max {:.5} mean {:.5} texel",
            e.texels, e.normal_max, e.normal_mean, e.depth_max, e.depth_mean
        );
        assert!(e.texels > 10_000, "{name}: only {} texels", e.texels);
        assert!(e.normal_max < 0.5, "{name} {what}: normal error {}°", e.normal_max);
        assert!(e.depth_max < 0.1, "{name} {what}: depth error {} texel", e.depth_max);
    }
    // Fewer bits, for the record: what each octahedral width would cost.
    for bits in [6, 8, 10, 12, 14] {
        let e = measure(obj, |n, s| (decode_oct_bits(encode_oct_bits(n, bits), bits), s));
        eprintln!(
            "{name} {RESOLUTION}² octahedral {bits} bits: normal error max {:.4}° mean {:.4}°",
            e.normal_max, e.normal_mean
        );
    }
}

#[test]
fn compact_encoding_costs_under_half_a_degree_and_a_tenth_of_a_texel_on_a_sphere() {
    let mesh = shapes::sphere(DVec3::new(0.3, -0.2, 0.1), 1.0, 512, 256, Material::default());
    check("sphere", &run(&mesh));
}

#[test]
fn compact_encoding_costs_under_half_a_degree_and_a_tenth_of_a_texel_on_a_torus() {
    let mesh = shapes::torus(1.0, 0.35, 512, 256, Material::default());
    check("torus", &run(&mesh));
}
