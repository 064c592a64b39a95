//! Hostile model files: what a header or an index merely claims is never allocated, and
//! every refusal is one line naming the file (docs/hostile_input.md). The shared counting
//! allocator (`relief_core::testing::alloc`) in this test binary measures the largest
//! single allocation of each load.

use std::path::Path;

use relief_core::testing::alloc::{self, CountingAlloc};
use relief_core::testing::png_claiming;
use relief_mesh::{load, LoadOptions};

use crate::common::{base64, load_ok, png, write};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// No load of these small files may allocate more than this at once (other tests in this
/// binary load real models too, and stay well below it).
const MAX_ALLOCATION: usize = 128 << 20;

/// Load `path` under `catch_unwind`: the result, or the panic as an error to fail on.
fn guarded(path: &Path) -> Result<relief_mesh::Result<(relief_mesh::Mesh, relief_mesh::ImportReport)>, String> {
    alloc::reset();
    let result = std::panic::catch_unwind(|| load(path, &LoadOptions::default())).map_err(|_| format!("{}: panicked", path.display()));
    let largest = alloc::usage().largest;
    assert!(largest <= MAX_ALLOCATION, "{}: allocated {largest} bytes at once", path.display());
    result
}

/// Expect a one-line refusal naming `path`; returns the message.
fn refused(path: &Path) -> String {
    match guarded(path).unwrap_or_else(|e| panic!("{e}")) {
        Ok(_) => panic!("{}: loaded, though hostile", path.display()),
        Err(e) => {
            let message = e.to_string();
            assert!(
                message.contains(&*path.to_string_lossy()),
                "{message:?} does not name {}",
                path.display()
            );
            assert!(!message.contains('\n') && !message.contains('\r'), "{message:?} is not one line");
            message
        }
    }
}

/// A glTF with one triangle in a data-URI buffer; `patch` edits its JSON first.
fn triangle_gltf(dir: &Path, name: &str, patch: impl FnOnce(&mut gltf::json::Value)) -> std::path::PathBuf {
    let bin: Vec<u8> = [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]]
        .iter()
        .flatten()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let mut v: gltf::json::Value = gltf::json::deserialize::from_str(&format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
        "bufferViews":[{{"buffer":0,"byteLength":36}}],
        "buffers":[{{"byteLength":36,"uri":"data:application/octet-stream;base64,{}"}}]}}"#,
        base64(&bin)
    ))
    .unwrap();
    patch(&mut v);
    write(dir, name, gltf::json::serialize::to_string(&v).unwrap())
}

#[test]
fn the_triangle_gltf_loads() {
    let dir = tempfile::tempdir().unwrap();
    let (mesh, _) = load_ok(&triangle_gltf(dir.path(), "ok.gltf", |_| {}));
    assert_eq!(mesh.triangle_count(), 1);
}

#[test]
fn an_accessor_claiming_a_billion_elements_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for count in [1_000_000_000u64, 4_294_967_295, 1 << 40] {
        let path = triangle_gltf(dir.path(), "count.gltf", |v| v["accessors"][0]["count"] = count.into());
        let message = refused(&path);
        assert!(message.contains("runs past the end of buffer view"), "{message}");
    }
    // A view claiming more than its buffer.
    let path = triangle_gltf(dir.path(), "view.gltf", |v| {
        v["bufferViews"][0]["byteLength"] = 1_000_000_000_000u64.into()
    });
    assert!(refused(&path).contains("runs past the end of buffer 0"));
}

#[test]
fn a_buffer_claiming_a_terabyte_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = triangle_gltf(dir.path(), "buffer.gltf", |v| {
        v["buffers"][0]["byteLength"] = 1_000_000_000_000u64.into()
    });
    assert!(refused(&path).contains("declares 1000000000000"));
    // The same in a GLB's BIN chunk: the container's own lengths claim a terabyte.
    let json = br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":1000000000000}]}"#;
    let mut glb = b"glTF".to_vec();
    let json_len = json.len().next_multiple_of(4);
    glb.extend(2u32.to_le_bytes());
    glb.extend(u32::MAX.to_le_bytes());
    glb.extend((json_len as u32).to_le_bytes());
    glb.extend(b"JSON");
    glb.extend(json);
    glb.resize(20 + json_len, b' ');
    glb.extend(u32::MAX.to_le_bytes());
    glb.extend(b"BIN\0");
    glb.extend([0u8; 16]);
    refused(&write(dir.path(), "huge.glb", glb));
}

#[test]
fn a_position_accessor_that_does_not_exist_is_refused() {
    // Found by the fuzzer: gltf's validation indexed the accessor list with it first.
    let dir = tempfile::tempdir().unwrap();
    let path = triangle_gltf(dir.path(), "position.gltf", |v| {
        v["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 80359.into()
    });
    assert!(refused(&path).contains("POSITION accessor 80359 does not exist"));
}

#[test]
fn an_embedded_image_without_a_mime_type_is_a_warning() {
    // Found by the fuzzer: gltf's `Image::source` unwrapped the missing mimeType.
    let dir = tempfile::tempdir().unwrap();
    let path = triangle_gltf(dir.path(), "image.gltf", |v| {
        v["images"] = gltf::json::deserialize::from_str(r#"[{"bufferView":0}]"#).unwrap();
        v["textures"] = gltf::json::deserialize::from_str(r#"[{"source":0}]"#).unwrap();
        v["materials"] = gltf::json::deserialize::from_str(r#"[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}]"#).unwrap();
        v["meshes"][0]["primitives"][0]["material"] = 0.into();
    });
    let (_, report) = guarded(&path).unwrap().unwrap();
    assert!(
        report.warnings.iter().any(|w| w.contains("bufferView but no mimeType")),
        "{:?}",
        report.warnings
    );
}

#[test]
fn obj_indices_past_u32_and_missing_vertices_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let verts = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for (face, says) in [
        ("f 1 2 4294967296", "refers to vertex 4294967296 but there are 3 vertices"),
        ("f 1 2 4294967299", "refers to vertex 4294967299"),
        ("f 1 2 -4294967296", "(relative) but it is preceded by 3 vertices"),
        ("f 1 2 99999999999999999999999", "cannot parse face corner"),
        ("f 1 2 4", "refers to vertex 4 but there are 3 vertices"),
        ("f 1/4294967296 2/1 3/1", "texture coordinate 4294967296"),
    ] {
        let text = format!("{verts}vt 0 0\n{face}\n");
        let message = refused(&write(dir.path(), "index.obj", text));
        assert!(message.contains(says), "{face}: {message}");
    }
}

#[test]
fn non_finite_obj_positions_and_normals() {
    let dir = tempfile::tempdir().unwrap();
    for bad in ["nan", "inf", "-inf", "1e39"] {
        let message = refused(&write(dir.path(), "p.obj", format!("v 0 0 0\nv {bad} 0 0\nv 0 1 0\nf 1 2 3\n")));
        assert!(message.contains("not finite"), "{bad}: {message}");
    }
    // Non-finite normals are repaired (replaced by the face normal), not trusted.
    let (mesh, _) = load_ok(&write(
        dir.path(),
        "n.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn nan inf 0\nf 1//1 2//1 3//1\n",
    ));
    assert!(
        mesh.normals.iter().all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-4),
        "{:?}",
        mesh.normals
    );
    // The same in glTF.
    let path = triangle_gltf(dir.path(), "n.gltf", |v| {
        let normals: Vec<u8> = [[f32::NAN, 0., 1.], [0., f32::INFINITY, 0.], [0., 0., 0.]]
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let positions: Vec<u8> = [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]]
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let bin = [positions, normals].concat();
        v["buffers"][0]["byteLength"] = 72.into();
        v["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{}", base64(&bin)).into();
        v["bufferViews"] =
            gltf::json::deserialize::from_str(r#"[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":36}]"#).unwrap();
        let normal = gltf::json::deserialize::from_str(r#"{"bufferView":1,"componentType":5126,"count":3,"type":"VEC3"}"#).unwrap();
        v["accessors"].as_array_mut().unwrap().push(normal);
        v["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 1.into();
    });
    let (mesh, _) = guarded(&path).unwrap().unwrap();
    assert!(mesh.normals.iter().all(|n| n.is_finite()), "{:?}", mesh.normals);
}

#[test]
fn a_carriage_return_inside_an_obj_line_stays_on_one_line() {
    // Found by the fuzzer: the message quoted the raw line.
    let dir = tempfile::tempdir().unwrap();
    let message = refused(&write(dir.path(), "cr.obj", "v 0 0 0\nv 1\r0 zero\x01 0\nf 1 2 3\n"));
    assert!(message.contains("line 2: cannot parse vertex 'v 1\\r0 zero\\u{1} 0'"), "{message}");
    let long = format!("v 0 0 0\nv 1 0 {}\n", "x".repeat(100_000));
    assert!(refused(&write(dir.path(), "long.obj", long)).len() < 300);
}

#[test]
fn an_embedded_gltf_image_claiming_many_texels_is_a_warning_without_the_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let glb = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/box_textured/BoxTextured.glb")).unwrap();
    let at = glb.windows(8).position(|w| w == b"\x89PNG\r\n\x1a\n").unwrap();
    let mut patched = glb.clone();
    let png = png_claiming(&glb[at..at + 33], 11_000, 11_000);
    patched[at..at + 33].copy_from_slice(&png);
    let (_, report) = guarded(&write(dir.path(), "big.glb", patched)).unwrap().unwrap();
    assert!(report.warnings.iter().any(|w| w.contains("more than its")), "{:?}", report.warnings);
}

#[test]
fn a_texture_claiming_a_billion_texels_is_a_warning_without_the_allocation() {
    let dir = tempfile::tempdir().unwrap();
    // (11 000² texels fit in the image crate's own 512 MiB limit, so only the check on the
    // file's size keeps it from allocating them.)
    for (w, h) in [(1_000_000_000, 1_000_000_000), (60_000, 60_000), (16_000, 16_000), (11_000, 11_000)] {
        write(dir.path(), "big.png", png_claiming(&png(4, 4, [255, 0, 0, 255]), w, h));
        write(dir.path(), "big.mtl", "newmtl m\nmap_Kd big.png\n");
        let path = write(
            dir.path(),
            "big.obj",
            "mtllib big.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n",
        );
        let (_, report) = guarded(&path).unwrap().unwrap();
        assert!(
            report.warnings.iter().any(|w| w.contains("big.png")),
            "{w}x{h}: {:?}",
            report.warnings
        );
    }
}
