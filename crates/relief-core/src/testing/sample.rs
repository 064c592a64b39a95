//! The sample relief object the workspace's tests and the fuzzer's seeds are written from.
//!
//! This file owns its contents: three faces of a 16-texel box with varied colours,
//! coverage, normals and depths, two layers behind `+x`, the levels of detail, and an
//! origin far out (so a round trip checks that the origin keeps f64 precision). Writing and
//! reading it is left to the tests that use it.

use std::collections::BTreeMap;

use glam::DVec3;

use crate::{BakeRecord, Face, ReliefBox, ReliefObject, ReliefTexture, SourceRecord};

/// A small relief object: three faces of a 16-texel box, two layers behind `+x`, levels.
pub fn sample_object() -> ReliefObject {
    let relief_box = ReliefBox::fit(DVec3::new(-1.0, 0.0, -0.5), DVec3::new(1.0, 0.5, 0.5), 16);
    let mut faces = BTreeMap::new();
    for face in [Face::PosX, Face::NegY, Face::PosZ] {
        let fr = relief_box.frame(face);
        let mut t = ReliefTexture::empty(fr.width, fr.height);
        for (i, (c, nd)) in t.color.iter_mut().zip(t.normal_depth.iter_mut()).enumerate() {
            let k = i as f32 * 0.37;
            *c = [(i * 7) as u8, (i * 13) as u8, (i * 3) as u8, if i % 3 == 0 { 0 } else { 255 }];
            let n = glam::Vec3::new(k.sin(), k.cos() * 0.5, 1.0).normalize();
            *nd = [n.x, n.y, n.z, (i % 17) as f32 / 16.0];
        }
        faces.insert(face, t);
    }
    // Two layers behind the first on one face: half its texels, then a quarter, others'
    // colours, deeper.
    let behind = |step: usize, shift: u8, deeper: f32| {
        let mut layer = faces[&Face::PosX].clone();
        for (i, (c, nd)) in layer.color.iter_mut().zip(layer.normal_depth.iter_mut()).enumerate() {
            c[0] = c[0].wrapping_add(shift);
            c[3] = if i % step == 0 { 255 } else { 0 };
            nd[3] = (nd[3] + deeper).min(1.0);
        }
        layer
    };
    let layers = vec![behind(2, 91, 0.25), behind(4, 37, 0.5)];
    let mut object = ReliefObject {
        // Far out, so the round trip checks the origin keeps f64 precision.
        origin: DVec3::new(1.0e7 + 0.125, -2.5e-3, 3.0e6 - 0.3),
        relief_box,
        source: SourceRecord {
            file: "test.obj".into(),
            hash: "blake3:00".into(),
            triangles: 12,
        },
        bake: BakeRecord {
            resolution: 16,
            samples: 2,
            faces: vec![Face::PosX, Face::NegY, Face::PosZ],
            layers: 3,
            layer_min_fraction: 0.001,
            texture: None,
            tool: "test".into(),
        },
        faces,
        layers: BTreeMap::from([(Face::PosX, layers)]),
        levels: BTreeMap::new(),
    };
    object.build_levels();
    object
}
