//! OBJ import: attributes, the v flip, groups and MTL materials.

use glam::{Vec2, Vec3, Vec4};
use relief_mesh::{load, srgb_to_linear, LoadOptions, MeshError, Wrap};

use crate::common::{close, geometric_normal, load_ok, png, write};

const QUAD: &str = "\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
";

#[test]
fn normals_and_uvs_are_read_and_v_is_flipped() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{QUAD}vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 2\nf 1/1/1 2/2/1 3/3/1 4/4/1\n");
    let path = write(dir.path(), "quad.obj", &text);
    let (mesh, report) = load_ok(&path);
    assert_eq!(mesh.triangle_count(), 2);
    assert_eq!(report.triangles_read, 2);
    assert!(!report.normals_generated);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_eq!(report.source_hash, format!("blake3:{}", blake3::hash(text.as_bytes()).to_hex()));
    for (i, p) in mesh.positions.iter().enumerate() {
        // vt (u, v) with v up becomes (u, 1 - v); here vt = (x, y) of the position.
        assert_eq!(mesh.uvs[i], Vec2::new(p.x, 1.0 - p.y));
        assert_eq!(mesh.normals[i], Vec3::Z, "normals are normalised");
        assert_eq!(mesh.colors[i], Vec4::ONE);
    }
    assert!(close(geometric_normal(&mesh, 0), Vec3::Z));
    assert_eq!(mesh.materials.len(), 1);
    assert_eq!(mesh.materials[0].base_color_factor, Vec4::ONE);
}

#[test]
fn missing_normals_are_generated_smooth_and_outward() {
    let dir = tempfile::tempdir().unwrap();
    // A tetrahedron, counter-clockwise from outside, no vn and no vt.
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    let (mesh, report) = load_ok(&write(dir.path(), "tet.obj", text));
    assert!(report.normals_generated);
    assert_eq!(mesh.triangle_count(), 4);
    let centre = Vec3::splat(0.25);
    for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
        assert!((n.length() - 1.0).abs() < 1e-6);
        assert!(n.dot(*p - centre) > 0.0, "normal {n} at {p} points inward");
    }
    assert!(mesh.uvs.iter().all(|&uv| uv == Vec2::ZERO));
    // Area-weighted: at (1, 0, 0) the two axis-aligned faces (area 1/2 each, normals -Y
    // and -Z) and the slanted face (area √3/2, normal (1, 1, 1)/√3) sum to +X.
    let i = mesh.positions.iter().position(|&p| p == Vec3::X).unwrap();
    assert!(close(mesh.normals[i], Vec3::X), "{}", mesh.normals[i]);
}

#[test]
fn polygons_are_fan_triangulated_and_points_and_lines_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let text = "v 0 0 0\nv 2 0 0\nv 3 1 0\nv 1 2 0\nv -1 1 0\nf 1 2 3 4 5\nl 1 2 3\nl 1 2\np 1\n";
    let (mesh, report) = load_ok(&write(dir.path(), "pentagon.obj", text));
    assert_eq!(report.triangles_read, 3);
    assert_eq!(mesh.triangle_count(), 3);
    assert!(
        report.warnings.iter().any(|w| w.contains("3 point and line elements ignored")),
        "{:?}",
        report.warnings
    );
    for t in 0..3 {
        assert!(close(geometric_normal(&mesh, t), Vec3::Z));
    }
}

#[test]
fn groups_materials_kd_and_map_kd_relative_to_the_mtl() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "materials/textures/red.png", png(2, 2, [255, 0, 0, 255]));
    write(
        d,
        "materials/lib.mtl",
        "newmtl red\n  Kd 0.5 0.25 1.0\n  map_Kd -bm 1.0 .\\textures\\red.png\n\nnewmtl lost\nKd 0.1 0.2 0.3\nmap_Kd textures/lost.png\n\nnewmtl plain\nKd 0.2 0.2 0.2\n",
    );
    let text = format!("mtllib materials/lib.mtl\n{QUAD}vt 0 0\ng a\nusemtl red\nf 1/1 2/1 3/1\ng b\nusemtl lost\nf 1/1 3/1 4/1\ng c\nusemtl red\nf 1/1 2/1 4/1\n");
    let (mesh, report) = load_ok(&write(d, "model.obj", &text));
    assert_eq!(mesh.triangle_count(), 3);
    assert_eq!(mesh.materials.len(), 2, "used materials only, each once");
    let red = &mesh.materials[mesh.triangle_materials[0] as usize];
    assert_eq!(red.name, "red");
    assert_eq!(red.base_color_factor, Vec4::new(0.5, 0.25, 1.0, 1.0), "Kd is taken as linear");
    let texture = red.base_color_texture.as_ref().expect("map_Kd found");
    assert_eq!((texture.width, texture.height), (2, 2));
    assert_eq!(texture.texel(1, 1), Vec4::new(srgb_to_linear(255), 0.0, 0.0, 1.0));
    assert_eq!((red.wrap_s, red.wrap_t), (Wrap::Repeat, Wrap::Repeat));
    assert_eq!(mesh.triangle_materials[2], mesh.triangle_materials[0]);

    let lost = &mesh.materials[mesh.triangle_materials[1] as usize];
    assert_eq!(lost.name, "lost");
    assert!(lost.base_color_texture.is_none());
    assert_eq!(lost.base_color_factor, Vec4::new(0.1, 0.2, 0.3, 1.0));
    assert_eq!(report.warnings.len(), 1, "{:?}", report.warnings);
    assert!(
        report.warnings[0].contains("lost.png") && report.warnings[0].contains("not found"),
        "{}",
        report.warnings[0]
    );
}

#[test]
fn a_missing_mtl_is_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("mtllib nowhere.mtl\n{QUAD}usemtl wood\nf 1 2 3\n");
    let (mesh, report) = load_ok(&write(dir.path(), "m.obj", &text));
    assert_eq!(mesh.materials.len(), 1);
    assert_eq!(mesh.materials[0].base_color_factor, Vec4::ONE);
    assert_eq!(report.warnings.len(), 1, "{:?}", report.warnings);
    assert!(report.warnings[0].contains("nowhere.mtl"), "{}", report.warnings[0]);
}

#[test]
fn the_texture_option_fills_untextured_materials_and_must_exist() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tex = write(d, "skin.png", png(4, 1, [0, 255, 0, 255]));
    let obj = write(d, "m.obj", format!("{QUAD}f 1 2 3\n"));
    let (mesh, _) = load(&obj, &LoadOptions { texture: Some(tex) }).unwrap();
    let texture = mesh.materials[0].base_color_texture.as_ref().expect("texture applied");
    assert_eq!(texture.width, 4);

    let missing = d.join("missing.png");
    let error = load(
        &obj,
        &LoadOptions {
            texture: Some(missing.clone()),
        },
    )
    .unwrap_err();
    assert!(matches!(&error, MeshError::Io { path, .. } if *path == missing), "{error}");
    let junk = write(d, "junk.png", b"not a png");
    let error = load(&obj, &LoadOptions { texture: Some(junk) }).unwrap_err();
    assert!(
        matches!(error, MeshError::Malformed { .. }) && error.to_string().contains("junk.png"),
        "{error}"
    );
}

#[test]
fn degenerate_triangles_are_dropped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    // A repeated index, three collinear points, and one good triangle.
    let text = format!("{QUAD}v 2 0 0\nf 1 1 2\nf 1 2 5\nf 1 2 3\n");
    let (mesh, report) = load_ok(&write(dir.path(), "m.obj", &text));
    assert_eq!(report.triangles_read, 3);
    assert_eq!(report.degenerate_dropped, 2);
    assert_eq!(mesh.triangle_count(), 1);
    assert_eq!(mesh.triangle_materials.len(), 1);
}

#[test]
fn every_file_read_is_an_input_and_every_file_named_but_absent_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "wood.png", png(1, 1, [200, 100, 50, 255]));
    write(dir.path(), "extra.png", png(1, 1, [9, 9, 9, 255]));
    write(dir.path(), "a.mtl", "newmtl wood\nmap_Kd wood.png\nnewmtl gone\nmap_Kd gone.png\n");
    let text = format!("mtllib a.mtl nowhere.mtl\n{QUAD}usemtl wood\nf 1 2 3\nusemtl gone\nf 1 3 4\n");
    let path = write(dir.path(), "m.obj", &text);
    let options = LoadOptions {
        texture: Some(dir.path().join("extra.png")),
    };
    let (_, report) = load(&path, &options).unwrap();
    let d = dir.path();
    assert_eq!(
        report.inputs,
        vec![path.clone(), d.join("a.mtl"), d.join("wood.png"), d.join("extra.png")]
    );
    assert_eq!(report.missing, vec![d.join("nowhere.mtl"), d.join("gone.png")]);
}
