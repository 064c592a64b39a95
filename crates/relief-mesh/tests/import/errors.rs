//! Bad input: each error is one line that names the file and the problem.

use relief_mesh::{load, LoadOptions, MeshError};

use crate::common::{load_err, load_ok, write, Gltf};

macro_rules! asset {
    ($name:literal) => {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/", $name)
    };
}

fn single_line(message: &str) {
    assert!(!message.contains('\n'), "{message:?}");
}

#[test]
fn a_missing_file_is_an_io_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nothing.glb");
    let error = load(&path, &LoadOptions::default()).unwrap_err();
    assert!(matches!(&error, MeshError::Io { path: p, error: source } if *p == path && source.kind() == std::io::ErrorKind::NotFound));
    assert!(error.to_string().contains("nothing.glb"));
}

#[test]
fn an_unknown_extension_lists_the_supported_ones() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "model.stl", "solid x");
    let error = load(&path, &LoadOptions::default()).unwrap_err();
    assert!(matches!(error, MeshError::Unsupported { .. }));
    let message = error.to_string();
    assert!(
        message.contains("model.stl") && message.contains(".obj") && message.contains(".gltf") && message.contains(".glb"),
        "{message}"
    );
    assert!(load_err(&write(dir.path(), "README", "x")).contains("no file extension"));
    // Extensions are not case-sensitive.
    let (mesh, _) = load_ok(&write(dir.path(), "UPPER.OBJ", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
    assert_eq!(mesh.triangle_count(), 1);
}

#[test]
fn a_truncated_glb_is_malformed() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(asset!("box_textured/BoxTextured.glb")).unwrap();
    for cut in [10, 100, bytes.len() / 2, bytes.len() - 1] {
        let path = write(dir.path(), "cut.glb", &bytes[..cut]);
        let error = load(&path, &LoadOptions::default()).unwrap_err();
        assert!(matches!(error, MeshError::Malformed { .. }), "cut at {cut}: {error}");
        single_line(&error.to_string());
    }
    let error = load_err(&write(dir.path(), "garbage.gltf", "{\"asset\": "));
    assert!(error.contains("garbage.gltf: malformed file:"), "{error}");
}

#[test]
fn a_malformed_obj_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let message = load_err(&write(dir.path(), "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 zero\nf 1 2 3\n"));
    assert!(message.contains("bad.obj: malformed file: line 3"), "{message}");
    let message = load_err(&write(dir.path(), "bad2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0\nf 1 2 3\n"));
    assert!(message.contains("line 4"), "{message}");
}

#[test]
fn out_of_range_indices_are_invalid() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 3\nf 3 2 900\n";
    let error = load(&write(dir.path(), "far.obj", obj), &LoadOptions::default()).unwrap_err();
    assert!(matches!(error, MeshError::Invalid { .. }));
    assert!(
        error
            .to_string()
            .ends_with("far.obj: line 6: triangle 2 refers to vertex 900 but there are 3 vertices"),
        "{error}"
    );

    let mut f = Gltf::default();
    f.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    f.indices_u16(&[0, 1, 2, 2, 1, 5]);
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}]}"#;
    let message = load_err(&f.write(dir.path(), "far.gltf", rest));
    assert!(
        message.ends_with("far.gltf: node 0 mesh 0 primitive 0: triangle 1 refers to vertex 5 but there are 3 vertices"),
        "{message}"
    );
}

#[test]
fn non_finite_positions_used_by_a_triangle_are_invalid() {
    let dir = tempfile::tempdir().unwrap();
    let message = load_err(&write(dir.path(), "nan.obj", "v 0 0 0\nv NaN 0 0\nv 0 1 0\nv inf 0 0\nf 1 2 3\n"));
    assert!(
        message.ends_with("nan.obj: line 5: triangle 0 uses vertex 2, whose position is not finite"),
        "{message}"
    );
    // An unused non-finite vertex is harmless.
    let (mesh, _) = load_ok(&write(dir.path(), "unused.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv inf 0 0\nf 1 2 3\n"));
    assert_eq!(mesh.triangle_count(), 1);

    let mut f = Gltf::default();
    f.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, f32::NAN, 0.0]]);
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
    let message = load_err(&f.write(dir.path(), "nan.gltf", rest));
    assert!(
        message.contains("nan.gltf: node 0 mesh 0 primitive 0: triangle 0 uses vertex 2, whose position (0, NaN, 0) is not finite"),
        "{message}"
    );
}

#[test]
fn empty_meshes_are_invalid() {
    let dir = tempfile::tempdir().unwrap();
    let message = load_err(&write(dir.path(), "empty.obj", "# nothing\nv 0 0 0\n"));
    assert!(message.ends_with("empty.obj: no triangles"), "{message}");
    let message = load_err(&write(
        dir.path(),
        "empty.gltf",
        r#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[]}]}"#,
    ));
    assert!(message.ends_with("empty.gltf: no triangles"), "{message}");
}

#[test]
fn all_degenerate_is_invalid() {
    let dir = tempfile::tempdir().unwrap();
    let message = load_err(&write(dir.path(), "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n"));
    assert!(message.ends_with("flat.obj: all 2 triangles are degenerate"), "{message}");

    let mut f = Gltf::default();
    f.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let rest =
        r#"{"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0,"scale":[1,0,1]}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
    let message = load_err(&f.write(dir.path(), "squashed.gltf", rest));
    assert!(message.ends_with("squashed.gltf: all 1 triangles are degenerate"), "{message}");
}

#[test]
fn bad_accessors_and_buffers_are_malformed_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    f.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]); // 0
    f.vec2(&[[0.0, 0.0]; 3]); // 1
    let scene = r#""scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}]"#;
    // NORMAL with the wrong type (gltf's reader would hit a debug assertion).
    let rest = format!(r#"{{{scene},"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}}}}]}}]}}"#);
    let message = load_err(&f.write(dir.path(), "type.gltf", &rest));
    assert!(message.contains("NORMAL accessor 1: unsupported type Vec2 of F32"), "{message}");
    // NORMAL count differs from POSITION.
    let mut g = Gltf::default();
    g.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    g.vec3(&[[0.0, 0.0, 1.0]; 2]);
    let rest = format!(r#"{{{scene},"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}}}}]}}]}}"#);
    let message = load_err(&g.write(dir.path(), "count.gltf", &rest));
    assert!(message.contains("NORMAL has 2 elements but POSITION has 3"), "{message}");
    // A missing external buffer names the buffer file.
    let rest = format!(r#"{{{scene},"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}]}}"#);
    let path = f.write_external(dir.path(), "ext.gltf", "ext.bin", &rest);
    std::fs::remove_file(dir.path().join("ext.bin")).unwrap();
    let error = load(&path, &LoadOptions::default()).unwrap_err();
    assert!(matches!(&error, MeshError::Io { path, .. } if path.ends_with("ext.bin")), "{error}");
    // A cycle in the node hierarchy.
    let rest = r#"{"scenes":[{"nodes":[0]}],"nodes":[{"children":[1]},{"children":[0],"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
    let message = load_err(&f.write(dir.path(), "cycle.gltf", rest));
    assert!(message.contains("cycle"), "{message}");
}

#[test]
fn obj_index_overflow_does_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/-4611686018427387904 2/1 3/1\n";
    let message = load_err(&write(dir.path(), "huge.obj", text));
    assert!(message.contains("line 6: triangle 0 refers to texture coordinate"), "{message}");
    let message = load_err(&write(
        dir.path(),
        "huge2.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//99999999999999999999\n",
    ));
    assert!(message.contains("line 5"), "{message}");
}
