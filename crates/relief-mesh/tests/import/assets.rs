//! The real models in `assets/` (and the spider from the shared development set, when
//! it is there). Expected numbers are from `assets/README.md`.

use std::path::Path;

use glam::Vec3;
use relief_mesh::{load, LoadOptions, Mesh};

use crate::common::{close, load_ok};

macro_rules! asset {
    ($name:literal) => {
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/", $name))
    };
}

fn assert_bounds(mesh: &Mesh, lo: Vec3, hi: Vec3, tolerance: f32) {
    let (l, h) = mesh.bounds();
    assert!(
        (l - lo).abs().max_element() < tolerance && (h - hi).abs().max_element() < tolerance,
        "bounds {l} – {h}"
    );
}

/// Every mesh invariant the other crates rely on.
fn assert_well_formed(mesh: &Mesh) {
    let n = mesh.positions.len();
    assert_eq!(mesh.normals.len(), n);
    assert_eq!(mesh.uvs.len(), n);
    assert_eq!(mesh.colors.len(), n);
    assert_eq!(mesh.triangle_materials.len(), mesh.triangles.len());
    assert!(!mesh.materials.is_empty());
    assert!(mesh.triangle_materials.iter().all(|&m| (m as usize) < mesh.materials.len()));
    assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < n));
    assert!(mesh.normals.iter().all(|v| (v.length() - 1.0).abs() < 1e-5), "unit normals");
}

#[test]
fn box_textured() {
    let (mesh, report) = load_ok(asset!("box_textured/BoxTextured.glb"));
    assert_well_formed(&mesh);
    assert_eq!(report.triangles_read, 12);
    assert_eq!(mesh.triangle_count(), 12);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert!(!report.normals_generated);
    assert_bounds(&mesh, Vec3::splat(-0.5), Vec3::splat(0.5), 1e-5);
    let texture = mesh.materials[0].base_color_texture.as_ref().expect("embedded PNG");
    assert_eq!((texture.width, texture.height), (211, 211));
    assert!(report.source_hash.starts_with("blake3:") && report.source_hash.len() == 7 + 64);
    // After the root's Z-up to Y-up matrix, each face's vertex normals agree with its winding.
    for t in 0..12 {
        let [a, b, c] = mesh.triangles[t].map(|i| mesh.positions[i as usize]);
        let g = (b - a).cross(c - a).normalize();
        assert!(mesh.triangles[t].iter().all(|&i| mesh.normals[i as usize].dot(g) > 0.99));
    }
}

#[test]
fn box_vertex_colors() {
    let (mesh, report) = load_ok(asset!("box_vertex_colors/BoxVertexColors.gltf"));
    assert_well_formed(&mesh);
    assert_eq!(mesh.triangle_count(), 12);
    assert_eq!(report.warnings, Vec::<String>::new());
    assert_bounds(&mesh, Vec3::ZERO, Vec3::ONE, 1e-5);
    assert_eq!(mesh.materials.len(), 1, "the glTF default material");
    assert_eq!(mesh.materials[0].base_color_factor, glam::Vec4::ONE);
    // The colour equals the position.
    for (p, c) in mesh.positions.iter().zip(&mesh.colors) {
        assert!(close(c.truncate(), *p), "colour {c} at {p}");
        assert_eq!(c.w, 1.0);
    }
}

#[test]
fn orientation_test() {
    let (mesh, report) = load_ok(asset!("orientation_test/OrientationTest.glb"));
    assert_well_formed(&mesh);
    assert_eq!(report.triangles_read, 524);
    assert_bounds(&mesh, Vec3::splat(-5.3307), Vec3::splat(5.3307), 1e-3);
    assert_eq!(mesh.materials.len(), 7);
}

#[test]
fn kenney_alien() {
    let (mesh, report) = load_ok(asset!("kenney_alien/alien.glb"));
    assert_well_formed(&mesh);
    assert_eq!(report.triangles_read, 292);
    assert_eq!(report.degenerate_dropped, 7);
    assert_eq!(mesh.triangle_count(), 285);
    assert_bounds(&mesh, Vec3::new(-0.2416, 0.0, -0.13), Vec3::new(0.2416, 0.8432, 0.2), 1e-3);
    assert_eq!(mesh.materials.len(), 5);
    assert!(mesh.materials.iter().all(|m| m.base_color_texture.is_none()));
}

#[test]
fn spot() {
    let path = asset!("spot/spot_triangulated.obj");
    let (mesh, report) = load_ok(path);
    assert_well_formed(&mesh);
    assert_eq!(report.triangles_read, 5856);
    assert_eq!(mesh.triangle_count(), 5856);
    assert!(report.normals_generated);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_bounds(&mesh, Vec3::new(-0.4716, -0.7368, -0.6689), Vec3::new(0.4716, 0.9536, 1.049), 1e-3);
    // A few of spot's `vt` lie just outside the unit square (down to -0.052).
    assert!(mesh
        .uvs
        .iter()
        .all(|uv| (-0.1..=1.1).contains(&uv.x) && (-0.1..=1.1).contains(&uv.y)));
    // A closed genus-0 surface: the generated normals point away from the centroid
    // on the whole, and agree with the winding of each triangle.
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangles[t].map(|i| mesh.positions[i as usize]);
        let g = (b - a).cross(c - a);
        let agree = mesh.triangles[t].iter().filter(|&&i| mesh.normals[i as usize].dot(g) > 0.0).count();
        assert!(agree >= 2, "triangle {t}");
    }

    // spot has no .mtl; the texture is named on the command line.
    let options = LoadOptions {
        texture: Some(asset!("spot/spot_texture.png").to_path_buf()),
    };
    let (mesh, _) = load(path, &options).unwrap();
    let texture = mesh.materials[0].base_color_texture.as_ref().expect("texture option");
    assert_eq!((texture.width, texture.height), (1024, 1024));
}

#[test]
fn spider() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/assets/spider"));
    if !dir.is_dir() {
        println!("skipped: {} is absent (the spider is not kept in this repository)", dir.display());
        return;
    }
    let (mesh, report) = load_ok(&dir.join("spider.obj"));
    assert_well_formed(&mesh);
    assert_eq!(report.triangles_read, 1368);
    assert_eq!(report.degenerate_dropped, 56);
    assert!(!report.normals_generated);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_bounds(
        &mesh,
        Vec3::new(-92.6552, -42.2338, -106.6912),
        Vec3::new(57.9362, 37.504, 86.6912),
        1e-3,
    );
    assert_eq!(mesh.materials.len(), 4, "4 of the 5 MTL materials are used");
    for m in &mesh.materials {
        assert!(
            m.base_color_texture.is_some(),
            "material {} has its texture despite the .\\ path",
            m.name
        );
    }
}
