//! The development set: generated models with the depth complexity that public models have
//! and the bundled ones lack — thin parts over a base, lattices, parts inside parts, deep
//! concavities between limbs, open sheets, flat-shaded non-indexed files without normals,
//! separate overlapping meshes, alpha-masked and blended materials. The evaluation reports
//! it apart from the bundled models (`relief eval --dev`), and tests draw from it.
//!
//! Every model is deterministic, a few thousand to some tens of thousands of triangles, and
//! sits in about [−1, 1]³. The shapes come from [`crate::shapes`]; this file only places
//! them. The low-poly model goes through the glTF importer (from a GLB written here) so that
//! it arrives as a user's file would: no normals, no indices.

use std::f64::consts::PI;
use std::path::Path;
use std::sync::Arc;

use glam::{DVec3, Vec4};

use crate::shapes::{cuboid, cylinder, disc, ellipsoid, sheet, sphere, torus, tube, unweld};
use crate::{AlphaMode, Material, Mesh, Texture};

/// One model of the development set.
pub struct DevModel {
    /// `dev-…`, used in reports.
    pub name: &'static str,
    /// What the model is there to test.
    pub purpose: &'static str,
    pub mesh: Mesh,
}

fn colour(r: f32, g: f32, b: f32) -> Material {
    Material {
        name: format!("rgb {r} {g} {b}"),
        base_color_factor: Vec4::new(r, g, b, 1.0),
        ..Material::default()
    }
}

/// A checker texture (linear RGBA), `n`×`n` squares of 8 texels, alternating `a` and `b`.
fn checker(n: u32, a: Vec4, b: Vec4) -> Arc<Texture> {
    let size = n * 8;
    let texels = (0..size * size)
        .map(|k| {
            if ((k % size) / 8 + (k / size) / 8).is_multiple_of(2) {
                a
            } else {
                b
            }
        })
        .collect();
    Arc::new(Texture {
        width: size,
        height: size,
        texels,
        source: "generated:checker".into(),
    })
}

fn textured(texture: Arc<Texture>) -> Material {
    Material {
        name: "checker".into(),
        base_color_texture: Some(texture),
        ..Material::default()
    }
}

/// A quad (open sheet) spanning `origin + s·u + t·v`, s, t ∈ [0, 1].
fn quad(origin: DVec3, u: DVec3, v: DVec3, n: usize, material: Material) -> Mesh {
    sheet(n, n, material, |s, t| origin + u * s + v * t)
}

/// A hose coiled three times over a checkered plinth, its lowest turn 3 % of the box above it.
pub fn hose() -> Mesh {
    let mut m = cuboid(
        DVec3::new(-0.8, -0.2, -0.8),
        DVec3::new(0.8, 0.0, 0.8),
        textured(checker(8, Vec4::new(0.8, 0.8, 0.75, 1.0), Vec4::new(0.25, 0.3, 0.35, 1.0))),
    );
    let coil = |t: f64| {
        let a = 3.0 * 2.0 * PI * t;
        DVec3::new(0.5 * a.cos(), 0.12 + 0.7 * t, 0.5 * a.sin())
    };
    m.append(tube(coil, 0.07, 20, 360, colour(0.9, 0.35, 0.1)));
    m
}

/// A lattice cage of thin square bars with a ball inside.
pub fn cage() -> Mesh {
    let mut m = sphere(DVec3::ZERO, 0.35, 48, 24, colour(0.2, 0.6, 0.9));
    let bar = colour(0.7, 0.7, 0.72);
    let (w, l) = (0.02, 0.65);
    let grid = [-0.6, -0.2, 0.2, 0.6];
    for axis in 0..3 {
        for &p in &grid {
            for &q in &grid {
                let mut lo = DVec3::splat(0.0);
                let mut hi = DVec3::splat(0.0);
                lo[axis] = -l;
                hi[axis] = l;
                lo[(axis + 1) % 3] = p - w;
                hi[(axis + 1) % 3] = p + w;
                lo[(axis + 2) % 3] = q - w;
                hi[(axis + 2) % 3] = q + w;
                m.append(cuboid(lo, hi, bar.clone()));
            }
        }
    }
    m
}

/// A chair: seat, four thin legs with stretchers, a back of five slats between two posts.
pub fn chair() -> Mesh {
    let wood = colour(0.55, 0.35, 0.2);
    let seat = colour(0.7, 0.5, 0.3);
    let b = |lo: [f64; 3], hi: [f64; 3], m: &Material| cuboid(DVec3::from(lo), DVec3::from(hi), m.clone());
    let mut m = b([-0.4, 0.0, -0.4], [0.4, 0.06, 0.4], &seat);
    for (x, z) in [(-0.36, -0.36), (0.36, -0.36), (0.36, 0.36), (-0.36, 0.36)] {
        m.append(b([x - 0.02, -0.8, z - 0.02], [x + 0.02, 0.0, z + 0.02], &wood));
    }
    m.append(b([-0.36, -0.5, -0.375], [0.36, -0.47, -0.345], &wood));
    m.append(b([-0.36, -0.5, 0.345], [0.36, -0.47, 0.375], &wood));
    m.append(b([-0.375, -0.45, -0.36], [-0.345, -0.42, 0.36], &wood));
    m.append(b([0.345, -0.45, -0.36], [0.375, -0.42, 0.36], &wood));
    for x in [-0.36, 0.36] {
        m.append(b([x - 0.025, 0.06, -0.4], [x + 0.025, 0.8, -0.35], &wood));
    }
    m.append(b([-0.36, 0.72, -0.4], [0.36, 0.8, -0.35], &wood));
    for k in 0..5 {
        let x = -0.24 + 0.12 * k as f64;
        m.append(b([x - 0.02, 0.06, -0.39], [x + 0.02, 0.72, -0.36], &seat));
    }
    m
}

/// A camera on a tripod: three splayed legs much thinner than a texel's width at 128²,
/// a centre column, a head and a lens.
pub fn tripod() -> Mesh {
    let metal = colour(0.3, 0.3, 0.32);
    let top = DVec3::new(0.0, 0.4, 0.0);
    let mut m = Mesh::default();
    for k in 0..3 {
        let a = 2.0 * PI * k as f64 / 3.0 + 0.3;
        let foot = DVec3::new(0.75 * a.cos(), -0.9, 0.75 * a.sin());
        m.append(cylinder(top, foot, 0.015, 10, metal.clone()));
    }
    m.append(cylinder(
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.0, 0.6, 0.0),
        0.025,
        12,
        metal.clone(),
    ));
    m.append(cuboid(
        DVec3::new(-0.2, 0.6, -0.12),
        DVec3::new(0.2, 0.85, 0.12),
        colour(0.15, 0.15, 0.17),
    ));
    m.append(cylinder(
        DVec3::new(0.0, 0.72, 0.12),
        DVec3::new(0.0, 0.72, 0.35),
        0.08,
        32,
        colour(0.1, 0.1, 0.1),
    ));
    m.append(disc(DVec3::new(0.0, 0.72, 0.351), DVec3::Z, 0.06, 32, colour(0.4, 0.6, 0.9)));
    m
}

/// Nested shells: a cube standing inside an open box (thin walls, no lid).
pub fn nested() -> Mesh {
    let wall = colour(0.75, 0.72, 0.65);
    let b = |lo: [f64; 3], hi: [f64; 3], m: &Material| cuboid(DVec3::from(lo), DVec3::from(hi), m.clone());
    let (r, t, h) = (0.7, 0.03, 0.5);
    let mut m = b([-r, -h, -r], [r, -h + t, r], &wall);
    m.append(b([-r, -h + t, -r], [-r + t, h, r], &wall));
    m.append(b([r - t, -h + t, -r], [r, h, r], &wall));
    m.append(b([-r + t, -h + t, -r], [r - t, h, -r + t], &wall));
    m.append(b([-r + t, -h + t, r - t], [r - t, h, r], &wall));
    m.append(b([-0.3, -h + t, -0.3], [0.3, 0.1, 0.3], &colour(0.8, 0.2, 0.2)));
    m
}

/// A four-legged creature: body, neck, head, ears and a curled tail, deep concavities
/// between the legs and under the body.
pub fn creature() -> Mesh {
    let skin = colour(0.6, 0.45, 0.3);
    let dark = colour(0.35, 0.25, 0.18);
    let mut m = ellipsoid(DVec3::new(0.0, 0.25, 0.0), DVec3::new(0.55, 0.22, 0.25), 64, 32, skin.clone());
    for (x, z) in [(0.35, 0.14), (0.35, -0.14), (-0.35, 0.14), (-0.35, -0.14)] {
        m.append(cylinder(
            DVec3::new(x, 0.2, z),
            DVec3::new(x * 1.1, -0.55, z * 1.25),
            0.05,
            16,
            dark.clone(),
        ));
    }
    m.append(cylinder(
        DVec3::new(0.45, 0.3, 0.0),
        DVec3::new(0.65, 0.55, 0.0),
        0.08,
        20,
        skin.clone(),
    ));
    m.append(sphere(DVec3::new(0.7, 0.6, 0.0), 0.15, 32, 16, skin.clone()));
    for z in [0.07, -0.07] {
        m.append(ellipsoid(
            DVec3::new(0.68, 0.78, z),
            DVec3::new(0.03, 0.07, 0.025),
            16,
            8,
            dark.clone(),
        ));
    }
    let tail = |t: f64| {
        let a = PI * 1.2 * t;
        DVec3::new(-0.5 - 0.25 * a.sin(), 0.3 + 0.3 * (1.0 - a.cos()), 0.0)
    };
    m.append(tube(tail, 0.035, 12, 48, dark));
    m
}

/// Several separate closed meshes that pass through each other (never merged into one
/// surface): two balls, a box and a ring.
pub fn overlapping() -> Mesh {
    let mut m = sphere(DVec3::new(-0.3, 0.0, 0.0), 0.45, 48, 24, colour(0.85, 0.25, 0.2));
    m.append(sphere(DVec3::new(0.3, 0.1, 0.1), 0.4, 48, 24, colour(0.2, 0.4, 0.85)));
    m.append(cuboid(
        DVec3::new(-0.2, -0.6, -0.45),
        DVec3::new(0.6, -0.15, 0.35),
        colour(0.3, 0.7, 0.3),
    ));
    let mut ring = torus(0.6, 0.06, 64, 16, colour(0.9, 0.8, 0.2));
    for p in &mut ring.positions {
        p.y += 0.1;
    }
    m.append(ring);
    m
}

/// An open, curled sheet of zero thickness: seen from both sides, and over itself.
pub fn curl() -> Mesh {
    sheet(96, 192, colour(0.3, 0.65, 0.55), |s, t| {
        let a = 1.6 * PI * t;
        let r = 0.75 - 0.45 * t;
        let x = 1.6 * s - 0.8;
        DVec3::new(x, r * a.cos() + 0.05 * (4.0 * PI * s).sin(), r * a.sin())
    })
}

/// A plinth with a fence whose bars are cut out of a quad by an alpha mask, a ball behind
/// it, a clear glass pane (blended, alpha 0.3: gone under the alpha rule) and a tinted
/// panel (blended, alpha 0.8: kept).
pub fn alpha() -> Mesh {
    let mut m = cuboid(DVec3::new(-0.7, -0.1, -0.5), DVec3::new(0.7, 0.0, 0.5), colour(0.5, 0.5, 0.45));
    // Bars: 8 opaque columns and 2 rails across a 64² alpha texture.
    let n = 64u32;
    let texels = (0..n * n)
        .map(|k| {
            let (x, y) = (k % n, k / n);
            let solid = x % 8 < 3 || (8..12).contains(&y) || (52..56).contains(&y);
            Vec4::new(0.35, 0.2, 0.1, if solid { 1.0 } else { 0.0 })
        })
        .collect();
    let fence = Material {
        name: "fence".into(),
        base_color_texture: Some(Arc::new(Texture {
            width: n,
            height: n,
            texels,
            source: "generated:fence".into(),
        })),
        alpha_mode: AlphaMode::Mask { cutoff: 0.5 },
        ..Material::default()
    };
    m.append(quad(DVec3::new(-0.6, 0.0, 0.25), DVec3::X * 1.2, DVec3::Y * 0.6, 8, fence));
    m.append(sphere(DVec3::new(0.0, 0.2, 0.0), 0.2, 48, 24, colour(0.9, 0.9, 0.2)));
    let blended = |rgb: [f32; 3], a: f32| Material {
        name: format!("blend {a}"),
        base_color_factor: Vec4::new(rgb[0], rgb[1], rgb[2], a),
        alpha_mode: AlphaMode::Blend,
        ..Material::default()
    };
    m.append(quad(
        DVec3::new(-0.6, 0.0, -0.25),
        DVec3::X * 0.55,
        DVec3::Y * 0.7,
        4,
        blended([0.7, 0.85, 0.9], 0.3),
    ));
    m.append(quad(
        DVec3::new(0.05, 0.0, -0.25),
        DVec3::X * 0.55,
        DVec3::Y * 0.7,
        4,
        blended([0.2, 0.5, 0.3], 0.8),
    ));
    m
}

/// The low-poly animal's triangles before they are written to a file: a faceted body, head
/// and snout, four legs and a tail, flat-shaded in three colours.
fn lowpoly_parts() -> Mesh {
    let fur = colour(0.85, 0.45, 0.15);
    let pale = colour(0.95, 0.9, 0.8);
    let dark = colour(0.2, 0.15, 0.12);
    let mut m = ellipsoid(DVec3::new(0.0, 0.2, 0.0), DVec3::new(0.5, 0.2, 0.22), 8, 5, fur.clone());
    m.append(ellipsoid(
        DVec3::new(0.55, 0.45, 0.0),
        DVec3::new(0.17, 0.15, 0.15),
        7,
        4,
        fur.clone(),
    ));
    m.append(cylinder(
        DVec3::new(0.65, 0.42, 0.0),
        DVec3::new(0.85, 0.38, 0.0),
        0.06,
        5,
        pale.clone(),
    ));
    for (x, z) in [(0.3, 0.12), (0.3, -0.12), (-0.3, 0.12), (-0.3, -0.12)] {
        m.append(cylinder(DVec3::new(x, 0.1, z), DVec3::new(x, -0.5, z), 0.05, 5, dark.clone()));
    }
    m.append(cylinder(DVec3::new(-0.45, 0.25, 0.0), DVec3::new(-0.85, 0.45, 0.0), 0.08, 6, pale));
    for z in [0.08, -0.08] {
        m.append(cylinder(
            DVec3::new(0.55, 0.55, z),
            DVec3::new(0.52, 0.72, z * 1.3),
            0.035,
            4,
            dark.clone(),
        ));
    }
    unweld(&m)
}

/// The low-poly animal as a GLB file: one primitive per material, positions only (no
/// normals, no indices, so every triangle has its own three vertices).
pub fn lowpoly_glb() -> Vec<u8> {
    let m = lowpoly_parts();
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut primitives, mut materials) = (vec![], vec![], vec![], vec![]);
    for (k, mat) in m.materials.iter().enumerate() {
        let corners: Vec<[f32; 3]> = m
            .triangles
            .iter()
            .zip(&m.triangle_materials)
            .filter(|(_, &tm)| tm as usize == k)
            .flat_map(|(t, _)| t.map(|i| m.positions[i as usize].to_array()))
            .collect();
        if corners.is_empty() {
            continue;
        }
        let lo = corners
            .iter()
            .fold([f32::INFINITY; 3], |a, p| std::array::from_fn(|i| a[i].min(p[i])));
        let hi = corners
            .iter()
            .fold([f32::NEG_INFINITY; 3], |a, p| std::array::from_fn(|i| a[i].max(p[i])));
        let offset = bin.len();
        bin.extend(corners.iter().flatten().flat_map(|c| c.to_le_bytes()));
        let index = accessors.len();
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            bin.len() - offset
        ));
        accessors.push(format!(
            r#"{{"bufferView":{index},"componentType":5126,"count":{},"type":"VEC3","min":[{},{},{}],"max":[{},{},{}]}}"#,
            corners.len(),
            lo[0],
            lo[1],
            lo[2],
            hi[0],
            hi[1],
            hi[2]
        ));
        let c = mat.base_color_factor;
        materials.push(format!(
            r#"{{"name":"{}","pbrMetallicRoughness":{{"baseColorFactor":[{},{},{},{}]}}}}"#,
            mat.name, c.x, c.y, c.z, c.w
        ));
        primitives.push(format!(r#"{{"attributes":{{"POSITION":{index}}},"material":{index}}}"#));
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0","generator":"relief devset"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0,"name":"lowpoly animal"}}],"meshes":[{{"primitives":[{}]}}],"materials":[{}],"buffers":[{{"byteLength":{}}}],"bufferViews":[{}],"accessors":[{}]}}"#,
        primitives.join(","),
        materials.join(","),
        bin.len(),
        views.join(","),
        accessors.join(",")
    );
    relief_core::export::glb(json.as_bytes(), bin)
}

/// The low-poly animal as the glTF importer reads [`lowpoly_glb`] (normals generated).
pub fn lowpoly() -> Mesh {
    let (mesh, _) =
        crate::gltf_import::import(Path::new("generated:dev-lowpoly.glb"), &lowpoly_glb()).expect("the generated GLB is valid glTF");
    mesh
}

/// Every model of the development set.
pub fn models() -> Vec<DevModel> {
    let m = |name, purpose, mesh| DevModel { name, purpose, mesh };
    vec![
        m("dev-hose", "a thin tube coiled over a base: parts over parts, a narrow gap", hose()),
        m(
            "dev-cage",
            "a lattice of thin bars around a ball: depth complexity from every side",
            cage(),
        ),
        m(
            "dev-chair",
            "slats and thin legs: parts a few texels wide with the background between",
            chair(),
        ),
        m("dev-tripod", "legs thinner than a texel at low resolution", tripod()),
        m(
            "dev-nested",
            "a cube inside an open box: surfaces seen only through an opening",
            nested(),
        ),
        m(
            "dev-creature",
            "limbs with deep concavities between them and under the body",
            creature(),
        ),
        m(
            "dev-lowpoly",
            "flat-shaded, non-indexed, no normals in the file (glTF import)",
            lowpoly(),
        ),
        m(
            "dev-overlapping",
            "separate closed meshes passing through each other",
            overlapping(),
        ),
        m("dev-curl", "an open double-sided sheet curled over itself", curl()),
        m(
            "dev-alpha",
            "an alpha-masked fence, a clear blended pane (cut away) and a tinted one (kept)",
            alpha(),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_is_finite_indexed_and_about_unit_size() {
        for d in models() {
            let m = &d.mesh;
            assert!(m.triangles.len() >= 50, "{}: {} triangles", d.name, m.triangles.len());
            assert_eq!(m.triangles.len(), m.triangle_materials.len(), "{}", d.name);
            assert!(
                m.triangles.iter().flatten().all(|&i| (i as usize) < m.positions.len()),
                "{}",
                d.name
            );
            assert!(m.triangle_materials.iter().all(|&k| (k as usize) < m.materials.len()), "{}", d.name);
            assert!(
                m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-3),
                "{}: a normal is not unit",
                d.name
            );
            let (lo, hi) = m.bounds();
            let size = (hi - lo).max_element();
            assert!(
                (0.5..=2.2).contains(&size) && lo.is_finite() && hi.is_finite(),
                "{}: extent {size}",
                d.name
            );
        }
    }

    #[test]
    fn lowpoly_arrives_non_indexed_and_flat_shaded() {
        let m = lowpoly();
        // No vertex is shared between triangles, and each corner's generated normal is its
        // triangle's face normal.
        assert_eq!(m.positions.len(), 3 * m.triangles.len());
        for t in &m.triangles {
            let [p0, p1, p2] = t.map(|i| m.positions[i as usize]);
            let face = (p1 - p0).cross(p2 - p0).normalize();
            for &i in t {
                assert!(m.normals[i as usize].dot(face) > 0.999, "corner normal differs from its face");
            }
        }
        assert_eq!(m.materials.len(), lowpoly_parts().materials.len());
        assert_eq!(m.triangles.len(), lowpoly_parts().triangles.len());
    }

    #[test]
    fn alpha_model_has_a_mask_and_two_blends() {
        let m = alpha();
        let modes: Vec<AlphaMode> = m.materials.iter().map(|k| k.alpha_mode).collect();
        assert!(modes.contains(&AlphaMode::Mask { cutoff: 0.5 }));
        assert_eq!(modes.iter().filter(|&&k| k == AlphaMode::Blend).count(), 2);
    }
}
