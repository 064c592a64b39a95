//! glTF import: node transforms, primitive modes, attributes, materials and samplers.

use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use relief_mesh::{srgb_to_linear, Wrap};

use crate::common::{base64, close, geometric_normal, load_ok, png, Gltf};

/// One counter-clockwise triangle facing +Z, with +Z normals.
fn triangle(f: &mut Gltf) -> (usize, usize) {
    let positions = f.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let normals = f.vec3(&[[0.0, 0.0, 1.0]; 3]);
    (positions, normals)
}

#[test]
fn node_transforms_accumulate_down_the_hierarchy() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    triangle(&mut f); // accessors 0, 1
                      // Root: translation + rotation (90° about Z); child: non-uniform scale, then the mesh.
                      // A second root with a matrix places the mesh again.
    let r = std::f32::consts::FRAC_1_SQRT_2;
    let rest = format!(
        r#"{{"scene":0,"scenes":[{{"nodes":[0,2]}}],
        "nodes":[{{"translation":[1,2,3],"rotation":[0,0,{r},{r}],"children":[1]}},
                 {{"scale":[2,3,1],"mesh":0}},
                 {{"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 10,0,0,1],"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}}}}]}}]}}"#
    );
    let (mesh, report) = load_ok(&f.write(dir.path(), "tree.gltf", &rest));
    assert_eq!(report.triangles_read, 2);
    let world = Mat4::from_rotation_translation(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2), Vec3::new(1.0, 2.0, 3.0))
        * Mat4::from_scale(Vec3::new(2.0, 3.0, 1.0));
    let local = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let [a, b, c] = mesh.triangles[0].map(|i| mesh.positions[i as usize]);
    for (got, p) in [a, b, c].into_iter().zip(local) {
        assert!(close(got, world.transform_point3(p)), "{got} vs {}", world.transform_point3(p));
    }
    let [a, b, c] = mesh.triangles[1].map(|i| mesh.positions[i as usize]);
    assert_eq!([a, b, c], local.map(|p| p + Vec3::new(10.0, 0.0, 0.0)));
    for t in 0..2 {
        for &i in &mesh.triangles[t] {
            assert!(close(mesh.normals[i as usize], Vec3::Z));
        }
        assert!(close(geometric_normal(&mesh, t), Vec3::Z));
    }
}

#[test]
fn normals_use_the_inverse_transpose() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    // A slanted triangle in the plane x + y = 1, with its normal (1, 1, 0)/√2.
    f.vec3(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]]);
    let n = std::f32::consts::FRAC_1_SQRT_2;
    f.vec3(&[[n, n, 0.0]; 3]);
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"scale":[4,1,1],"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1}}]}]}"#;
    let (mesh, _) = load_ok(&f.write(dir.path(), "slant.gltf", rest));
    let expected = Vec3::new(0.25, 1.0, 0.0).normalize();
    assert!(close(mesh.normals[0], expected), "{}", mesh.normals[0]);
    assert!(close(geometric_normal(&mesh, 0), expected));
}

#[test]
fn a_mirroring_transform_flips_the_winding() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    triangle(&mut f);
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"scale":[-1,1,1],"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1}}]}]}"#;
    let (mesh, _) = load_ok(&f.write(dir.path(), "mirror.gltf", rest));
    let g = geometric_normal(&mesh, 0);
    assert!(close(g, Vec3::Z), "{g}");
    for &i in &mesh.triangles[0] {
        assert!(
            mesh.normals[i as usize].dot(g) > 0.99,
            "vertex normal {} disagrees with {g}",
            mesh.normals[i as usize]
        );
    }
    assert!(mesh.positions.iter().all(|p| p.x <= 0.0));
}

#[test]
fn strips_and_fans_become_counter_clockwise_triangles() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    // A zig-zag strip 0-1-2-3-4 along x, and a fan around the origin, all facing +Z.
    f.vec3(&[[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]]); // 0
    f.indices_u16(&[1, 0, 3, 2, 4]); // 1: strip starting with (1, 0, 3)
    f.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.5, 0.0]]); // 2
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":5},
                                 {"attributes":{"POSITION":2},"mode":6}]}]}"#;
    let (mesh, report) = load_ok(&f.write(dir.path(), "strip.gltf", rest));
    assert_eq!(report.triangles_read, 3 + 3);
    assert_eq!(mesh.triangle_count(), 6);
    assert!(report.normals_generated);
    for t in 0..6 {
        assert!(
            close(geometric_normal(&mesh, t), Vec3::Z),
            "triangle {t}: {}",
            geometric_normal(&mesh, t)
        );
    }
    assert!(mesh.normals.iter().all(|&n| close(n, Vec3::Z)));
}

#[test]
fn points_and_lines_are_ignored_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    triangle(&mut f);
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0},"mode":0},
                                 {"attributes":{"POSITION":0},"mode":1},
                                 {"attributes":{"POSITION":0},"mode":3},
                                 {"attributes":{"POSITION":0,"NORMAL":1}}]}]}"#;
    let (mesh, report) = load_ok(&f.write(dir.path(), "points.gltf", rest));
    assert_eq!(report.non_triangle_primitives_ignored, 3);
    assert_eq!(report.triangles_read, 1);
    assert_eq!(mesh.triangle_count(), 1);
}

#[test]
fn color_0_and_the_default_material() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    triangle(&mut f);
    f.rgba_u8(&[[255, 0, 0, 255], [0, 255, 0, 128], [0, 0, 255, 0]]); // 2
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1,"COLOR_0":2}}]}]}"#;
    let (mesh, _) = load_ok(&f.write(dir.path(), "colors.gltf", rest));
    let colors: Vec<Vec4> = mesh.triangles[0].iter().map(|&i| mesh.colors[i as usize]).collect();
    assert_eq!(
        colors,
        [
            Vec4::new(1.0, 0.0, 0.0, 1.0),
            Vec4::new(0.0, 1.0, 0.0, 128.0 / 255.0),
            Vec4::new(0.0, 0.0, 1.0, 0.0)
        ]
    );
    assert_eq!(mesh.materials.len(), 1);
    assert_eq!(mesh.materials[0].base_color_factor, Vec4::ONE);
    assert!(mesh.materials[0].base_color_texture.is_none());
}

#[test]
fn base_colour_texture_sampler_and_uv_set() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    triangle(&mut f);
    f.vec2(&[[9.0, 9.0]; 3]); // 2: TEXCOORD_0, not used by the material
    f.vec2(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]); // 3: TEXCOORD_1
    let view = f.image_view(&png(3, 2, [128, 64, 32, 255]));
    let rest = format!(
        r#"{{"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2,"TEXCOORD_1":3}},"material":0}},
                                  {{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2,"TEXCOORD_1":3}},"material":0}}]}}],
        "materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.5,1,1,1],"baseColorTexture":{{"index":0,"texCoord":1}}}}}}],
        "textures":[{{"source":0,"sampler":0}}],
        "samplers":[{{"wrapS":33071,"wrapT":33648}}],
        "images":[{{"bufferView":{view},"mimeType":"image/png"}}]}}"#
    );
    let (mesh, report) = load_ok(&f.write(dir.path(), "textured.gltf", &rest));
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_eq!(mesh.materials.len(), 1, "one material per glTF material");
    let m = &mesh.materials[0];
    assert_eq!(m.base_color_factor, Vec4::new(0.5, 1.0, 1.0, 1.0));
    assert_eq!((m.wrap_s, m.wrap_t), (Wrap::ClampToEdge, Wrap::MirroredRepeat));
    let t = m.base_color_texture.as_ref().expect("texture");
    assert_eq!((t.width, t.height), (3, 2));
    assert_eq!(
        t.texel(2, 1),
        Vec4::new(srgb_to_linear(128), srgb_to_linear(64), srgb_to_linear(32), 1.0)
    );
    let uvs: Vec<Vec2> = mesh.triangles[0].iter().map(|&i| mesh.uvs[i as usize]).collect();
    assert_eq!(uvs, [Vec2::ZERO, Vec2::X, Vec2::Y], "TEXCOORD_1, not flipped");
}

#[test]
fn data_uri_images_decode_and_missing_images_are_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    triangle(&mut f);
    f.vec2(&[[0.0, 0.0]; 3]); // 2
    let uri = format!("data:image/png;base64,{}", base64(&png(1, 1, [255, 255, 255, 255])));
    let rest = format!(
        r#"{{"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2}},"material":0}},
                                  {{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2}},"material":1}}]}}],
        "materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}},
                     {{"pbrMetallicRoughness":{{"baseColorFactor":[0.2,0.3,0.4,1],"baseColorTexture":{{"index":1}}}}}}],
        "textures":[{{"source":0}},{{"source":1}}],
        "images":[{{"uri":"{uri}"}},{{"uri":"missing%20file.png"}}]}}"#
    );
    let (mesh, report) = load_ok(&f.write(dir.path(), "images.gltf", &rest));
    assert!(mesh.materials[0].base_color_texture.is_some());
    assert_eq!((mesh.materials[0].wrap_s, mesh.materials[0].wrap_t), (Wrap::Repeat, Wrap::Repeat));
    assert!(mesh.materials[1].base_color_texture.is_none());
    assert_eq!(mesh.materials[1].base_color_factor, Vec4::new(0.2, 0.3, 0.4, 1.0));
    assert_eq!(report.warnings.len(), 1, "{:?}", report.warnings);
    assert!(report.warnings[0].contains("missing file.png"), "{}", report.warnings[0]);
    // A data URI is inside the model; the missing file is named for a build to look again.
    assert_eq!(report.inputs, vec![dir.path().join("images.gltf")]);
    assert_eq!(report.missing, vec![dir.path().join("missing file.png")]);
}

#[test]
fn external_buffers_and_u32_indices() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    f.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
    f.indices_u32(&[0, 1, 2, 0, 2, 3]);
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}]}"#;
    let path = f.write_external(dir.path(), "quad.gltf", "quad data.bin", rest);
    let (mesh, report) = load_ok(&path);
    assert_eq!(mesh.triangle_count(), 2);
    assert!(report.normals_generated);
    assert_eq!(mesh.bounds(), (Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)));
    assert_eq!(report.inputs, vec![path.clone(), dir.path().join("quad data.bin")]);
    assert!(report.missing.is_empty());
}

#[test]
fn without_a_scene_every_root_node_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    triangle(&mut f);
    let rest = r#"{"nodes":[{"children":[1]},{"mesh":0,"translation":[0,0,1]},{"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1}}]}]}"#;
    let (mesh, report) = load_ok(&f.write(dir.path(), "noscene.gltf", rest));
    assert_eq!(mesh.triangle_count(), 2);
    assert_eq!(report.warnings.len(), 1, "{:?}", report.warnings);
}
