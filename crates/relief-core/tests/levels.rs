//! The level-of-detail rule against independent computations: an analytic sphere (depth
//! and normal of each coarse texel against the sphere at its centre), a silhouette over a
//! far background (depth never averaged across it; colour averaged premultiplied in linear
//! light, computed here in f64 with the sRGB formula written out again).

use std::collections::BTreeMap;

use relief_core::glam::DVec3;
use relief_core::{BakeRecord, Face, ReliefBox, ReliefObject, ReliefTexture, SourceRecord};

fn object(relief_box: ReliefBox, faces: BTreeMap<Face, ReliefTexture>) -> ReliefObject {
    let mut o = ReliefObject {
        origin: glam::DVec3::ZERO,
        relief_box,
        source: SourceRecord {
            file: "analytic".into(),
            hash: "blake3:00".into(),
            triangles: 0,
        },
        bake: BakeRecord {
            resolution: relief_box.texels[0],
            samples: 1,
            faces: faces.keys().copied().collect(),
            layers: 1,
            layer_min_fraction: 0.0,
            texture: None,
            tool: "test".into(),
        },
        faces,
        layers: BTreeMap::new(),
        levels: BTreeMap::new(),
    };
    o.build_levels();
    o
}

/// The +z face of a unit sphere's box, each texel the sphere's surface under its centre.
fn sphere(resolution: u32) -> (ReliefObject, f64) {
    let r = 1.0;
    let b = ReliefBox::fit(DVec3::splat(-r), DVec3::splat(r), resolution);
    let frame = b.frame(Face::PosZ);
    let mut t = ReliefTexture::empty(frame.width, frame.height);
    for y in 0..frame.height {
        for x in 0..frame.width {
            if let Some((s, n)) = sphere_at(&frame, x as f64 + 0.5, y as f64 + 0.5, r) {
                let i = t.index(x, y);
                t.color[i] = [200, 100, 50, 255];
                t.normal_depth[i] = [n.x as f32, n.y as f32, n.z as f32, s as f32];
            }
        }
    }
    (object(b, BTreeMap::from([(Face::PosZ, t)])), r)
}

/// Depth and tangent-space normal of the sphere (centre 0, radius r) under texel point (u, v).
fn sphere_at(frame: &relief_core::FaceFrame, u: f64, v: f64, r: f64) -> Option<(f64, DVec3)> {
    let p = frame.point(u, v, 0.0);
    let d2 = p.x * p.x + p.y * p.y;
    if d2 >= r * r {
        return None;
    }
    let z = (r * r - d2).sqrt();
    let s = (p.z - z) / frame.depth_extent();
    let n = DVec3::new(p.x, p.y, z) / r;
    Some((s, frame.to_tangent(n)))
}

#[test]
fn coarse_levels_sample_the_sphere_at_their_texel_centres() {
    let (obj, r) = sphere(128);
    let mut checked = 0;
    for level in 1..obj.level_count(Face::PosZ, 0) {
        let (frame, tex) = obj.level(Face::PosZ, 0, level).unwrap();
        let texel_depth = frame.a.length() / frame.depth_extent();
        for y in 0..frame.height {
            for x in 0..frame.width {
                let i = tex.index(x, y);
                // Interior texels only: every base texel under it on the sphere, away from
                // the rim where the slope is steep.
                let corner = |du: f64, dv: f64| sphere_at(&frame, x as f64 + du, y as f64 + dv, 0.8 * r);
                if [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                    .iter()
                    .any(|&(u, v)| corner(u, v).is_none())
                {
                    continue;
                }
                let (s, n) = sphere_at(&frame, x as f64 + 0.5, y as f64 + 0.5, r).unwrap();
                let nd = tex.normal_depth[i];
                assert_eq!(tex.color[i][3], 255, "level {level} ({x}, {y})");
                let depth_err = (nd[3] as f64 - s).abs() / texel_depth;
                assert!(depth_err < 0.1, "level {level} ({x}, {y}): depth off by {depth_err} texels");
                let got = DVec3::new(nd[0] as f64, nd[1] as f64, nd[2] as f64);
                assert!((got.length() - 1.0).abs() < 1e-5, "normal not unit");
                let angle = got.angle_between(n).to_degrees();
                assert!(angle < 0.5, "level {level} ({x}, {y}): normal off by {angle}°");
                checked += 1;
            }
        }
    }
    assert!(checked > 1000, "{checked}");
}

fn srgb_decode(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn srgb_encode(c: f64) -> u8 {
    let s = if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

#[test]
fn a_silhouette_keeps_the_near_depth_and_blends_colour_by_coverage() {
    // 16×16 texels: a near plate (depth 0.1, red; its edge column 6 half covered and
    // tilted) on the left over a far wall (depth 0.9, blue) from column 7 on, so the blocks
    // of columns 6 and 7 straddle the silhouette.
    let b = ReliefBox::fit(DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0), 16);
    let frame = b.frame(Face::PosZ);
    assert_eq!((frame.width, frame.height), (16, 16));
    let mut t = ReliefTexture::empty(16, 16);
    for y in 0..16 {
        for x in 0..16 {
            let i = t.index(x, y);
            if x < 6 {
                t.color[i] = [230, 20, 20, 255];
                t.normal_depth[i] = [0.0, 0.0, 1.0, 0.1];
            } else if x == 6 {
                t.color[i] = [230, 20, 20, 128];
                t.normal_depth[i] = [0.6, 0.0, 0.8, 0.1];
            } else {
                t.color[i] = [20, 20, 230, 255];
                t.normal_depth[i] = [0.0, 0.0, 1.0, 0.9];
            }
        }
    }
    // Texel (15, 15) empty: a block with one empty texel.
    let e = t.index(15, 15);
    t.color[e] = [0, 0, 0, 0];
    t.normal_depth[e] = [0.0, 0.0, 1.0, 1.0];
    let obj = object(b, BTreeMap::from([(Face::PosZ, t.clone())]));
    let (_, l1) = obj.level(Face::PosZ, 0, 1).unwrap();
    assert_eq!((l1.width, l1.height), (8, 8));
    for y in 0..8 {
        for x in 0..8 {
            let i = l1.index(x, y);
            let under: Vec<usize> = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .map(|&(dx, dy)| t.index(2 * x + dx, 2 * y + dy))
                .collect();
            let alpha: f64 = under.iter().map(|&k| t.color[k][3] as f64).sum();
            // Coverage: the mean, rounded up.
            assert_eq!(l1.color[i][3], (alpha / 4.0).ceil() as u8, "({x}, {y})");
            // Colour: premultiplied linear mean.
            for c in 0..3 {
                let lin: f64 = under
                    .iter()
                    .map(|&k| t.color[k][3] as f64 * srgb_decode(t.color[k][c]))
                    .sum::<f64>()
                    / alpha;
                let want = srgb_encode(lin) as i32;
                assert!(
                    (l1.color[i][c] as i32 - want).abs() <= 1,
                    "({x}, {y}) channel {c}: {} vs {want}",
                    l1.color[i][c]
                );
            }
            // Depth: the near plate's wherever the block holds any of it.
            let want = if x <= 3 { 0.1 } else { 0.9 };
            assert_eq!(l1.normal_depth[i][3], want, "({x}, {y})");
        }
    }
    // The straddling block (3, y): its near cluster is the two half-covered edge texels, so
    // it takes their tilted normal, not a blend with the wall's.
    let nd = l1.normal_depth[l1.index(3, 2)];
    assert!((nd[0] - 0.6).abs() < 1e-6 && (nd[2] - 0.8).abs() < 1e-6, "{nd:?}");
    assert_eq!(l1.color[l1.index(3, 2)][3], 192);
    // Every level keeps the invariant: coverage 0 alone means empty, with depth 1.
    for level in 1..obj.level_count(Face::PosZ, 0) {
        let (_, tex) = obj.level(Face::PosZ, 0, level).unwrap();
        for (c, nd) in tex.color.iter().zip(&tex.normal_depth) {
            assert_eq!(c[3] == 0, nd[3] == 1.0 && c[..3] == [0, 0, 0]);
        }
    }
}
