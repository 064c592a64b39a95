//! Hostile asset directories: each case the reader must refuse with one line naming the
//! file, without panicking and without allocating what a header merely claims (docs/
//! hostile_input.md). The shared counting allocator (`relief_core::testing::alloc`) in
//! this test binary measures the largest single allocation of each read.

use std::path::{Path, PathBuf};

use relief_core::glam::DVec3;
use relief_core::testing::alloc::{self, CountingAlloc};
use relief_core::testing::png_claiming;
use relief_core::testing::sample_object;
use relief_core::{read_asset, write_asset, AssetError, DepthPrecision, Face, ReliefBox, WriteOptions};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// No read of a hostile asset may allocate more than this at once (the whole sample
/// asset is a few kilobytes; other tests of this binary stay far below it too).
const MAX_ALLOCATION: usize = 64 << 20;

fn written(precision: DepthPrecision) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("thing.relief");
    write_asset(&path, &sample_object(), WriteOptions { precision }).unwrap();
    (dir, path)
}

/// Read `path`, expect a refusal of one line that names `file` (a path below the asset),
/// made without a large allocation. Returns the message.
fn refused(path: &Path, file: &str) -> String {
    alloc::reset();
    let result = std::panic::catch_unwind(|| read_asset(path));
    let largest = alloc::usage().largest;
    let message = match result {
        Ok(Ok(_)) => panic!("{}: read, though hostile", path.display()),
        Ok(Err(e)) => e.to_string(),
        Err(_) => panic!("{}: the reader panicked", path.display()),
    };
    let named = path.join(file);
    assert!(
        message.contains(&*named.to_string_lossy()),
        "{message:?} does not name {}",
        named.display()
    );
    assert!(!message.contains('\n'), "{message:?} is not one line");
    assert!(largest <= MAX_ALLOCATION, "{message}: allocated {largest} bytes at once");
    message
}

fn manifest(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path.join("relief.json")).unwrap()).unwrap()
}

fn set_manifest(path: &Path, v: &serde_json::Value) {
    std::fs::write(path.join("relief.json"), serde_json::to_vec(v).unwrap()).unwrap();
}

fn edit(path: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let mut v = manifest(path);
    f(&mut v);
    set_manifest(path, &v);
}

#[test]
fn bad_json_is_a_manifest_error() {
    let (_d, path) = written(DepthPrecision::F32);
    let good = std::fs::read(path.join("relief.json")).unwrap();
    for bad in [
        &b"{ \"format\": "[..],
        b"",
        b"\xff\xfe",
        b"[1, 2",
        b"{\"format\": \"relief-texture\", \"version\": 3,}",
        &good[..good.len() / 2],
    ] {
        std::fs::write(path.join("relief.json"), bad).unwrap();
        let message = refused(&path, "relief.json");
        assert!(
            message.contains("malformed manifest") || message.contains("valid UTF-8"),
            "{message}"
        );
    }
    // Deeply nested JSON: serde_json's recursion limit answers, not the stack.
    std::fs::write(path.join("relief.json"), "[".repeat(100_000)).unwrap();
    refused(&path, "relief.json");
}

#[test]
fn wrong_versions_are_refused_as_versions() {
    let (_d, path) = written(DepthPrecision::F32);
    for version in [
        serde_json::json!(0),
        (relief_core::FORMAT_VERSION + 1).into(),
        99.into(),
        // Past u32: it used to wrap round to the supported version.
        ((1u64 << 32) + relief_core::FORMAT_VERSION as u64).into(),
        (-1).into(),
        2.5.into(),
        "3".into(),
    ] {
        edit(&path, |v| v["version"] = version.clone());
        let message = refused(&path, "relief.json");
        assert!(message.contains("unsupported format version"), "{version}: {message}");
        assert!(matches!(read_asset(&path), Err(AssetError::Version { .. })));
    }
    edit(&path, |v| v["format"] = "relief-textures".into());
    assert!(refused(&path, "relief.json").contains("\"format\""));
}

#[test]
fn a_missing_face_file_is_named() {
    let (_d, path) = written(DepthPrecision::F32);
    std::fs::remove_file(path.join("ny.normal_depth.exr")).unwrap();
    refused(&path, "ny.normal_depth.exr");
    let (_d, path) = written(DepthPrecision::F32);
    std::fs::remove_file(path.join("pz.lod1.color.png")).unwrap();
    refused(&path, "pz.lod1.color.png");
    // A manifest entry naming a file that is not there, and one escaping the directory.
    let (_d, path) = written(DepthPrecision::F32);
    edit(&path, |v| v["faces"][0]["color"] = "elsewhere.png".into());
    refused(&path, "elsewhere.png");
    edit(&path, |v| v["faces"][0]["color"] = "../thing.relief/px.color.png".into());
    assert!(refused(&path, "relief.json").contains("plain name"));
}

#[test]
fn an_extra_face_file_is_refused() {
    // A face the manifest does not list, but whose files are in the directory: a damaged
    // or mixed-up asset (a bake of another model copied over this one, say).
    let (_d, path) = written(DepthPrecision::F32);
    std::fs::copy(path.join("px.color.png"), path.join("nx.color.png")).unwrap();
    let message = refused(&path, "nx.color.png");
    assert!(message.contains("does not list"), "{message}");
    // A layer and a level the manifest does not list.
    let (_d, path) = written(DepthPrecision::F32);
    std::fs::copy(path.join("px.normal_depth.exr"), path.join("px.layer3.normal_depth.exr")).unwrap();
    refused(&path, "px.layer3.normal_depth.exr");
    let (_d, path) = written(DepthPrecision::F32);
    std::fs::copy(path.join("px.color.png"), path.join("px.lod7.color.png")).unwrap();
    refused(&path, "px.lod7.color.png");
    // A manifest entry dropped: its files become extra.
    let (_d, path) = written(DepthPrecision::F32);
    edit(&path, |v| {
        let faces = v["faces"].as_array_mut().unwrap();
        faces.retain(|f| f["face"] != "-y");
        v["bake"]["faces"] = serde_json::json!(["+x", "+z"]);
    });
    refused(&path, "ny.color.png");
    // Files that are not face files are the user's business and are left alone.
    let (_d, path) = written(DepthPrecision::F32);
    std::fs::write(path.join("README.txt"), "notes").unwrap();
    std::fs::write(path.join(".DS_Store"), "x").unwrap();
    read_asset(&path).unwrap();
}

#[test]
fn image_sizes_that_disagree_with_the_manifest() {
    let (_d, path) = written(DepthPrecision::F32);
    image::RgbaImage::new(15, 8).save(path.join("pz.color.png")).unwrap();
    assert!(refused(&path, "pz.color.png").contains("the manifest says"));
    // An EXR of another face's size.
    let (_d, path) = written(DepthPrecision::F32);
    std::fs::copy(path.join("px.normal_depth.exr"), path.join("pz.normal_depth.exr")).unwrap();
    assert!(refused(&path, "pz.normal_depth.exr").contains("the manifest says"));
    // The manifest's size changed instead: the frame no longer matches the box.
    let (_d, path) = written(DepthPrecision::F32);
    edit(&path, |v| v["faces"][0]["height"] = 9.into());
    assert!(refused(&path, "relief.json").contains("frame does not match"));
}

/// Replace every texel of the normal-depth EXR `name` with `texel`.
fn write_exr(path: &Path, name: &str, precision: DepthPrecision, texel: [f32; 4]) {
    let object = read_asset(path).unwrap();
    let tex = &object.faces[&Face::PosZ];
    let file = path.join(name);
    let (w, h) = (tex.width as usize, tex.height as usize);
    match precision {
        DepthPrecision::F32 => exr::prelude::write_rgba_file(&file, w, h, |_, _| (texel[0], texel[1], texel[2], texel[3])).unwrap(),
        DepthPrecision::F16 => {
            let h16 = |v: f32| exr::prelude::f16::from_f32(v);
            exr::prelude::write_rgba_file(&file, w, h, |_, _| (h16(texel[0]), h16(texel[1]), h16(texel[2]), h16(texel[3]))).unwrap()
        }
        DepthPrecision::Oct16 => panic!("{name}: oct16 normal-depth is a PNG, not an EXR"),
    }
}

#[test]
fn non_finite_depth_or_normals_are_refused() {
    for precision in [DepthPrecision::F32, DepthPrecision::F16] {
        let cases: [([f32; 4], &str); 6] = [
            ([0.0, 0.0, 1.0, f32::NAN], "not finite"),
            ([0.0, 0.0, 1.0, f32::INFINITY], "not finite"),
            ([0.0, 0.0, 1.0, f32::NEG_INFINITY], "not finite"),
            ([f32::NAN, 0.0, 1.0, 0.5], "not finite"),
            ([0.0, f32::INFINITY, 1.0, 0.5], "not finite"),
            ([0.0, 0.0, 1.0, -0.5], "outside [0, 1]"),
        ];
        for (texel, says) in cases {
            let (_d, path) = written(precision);
            write_exr(&path, "pz.normal_depth.exr", precision, texel);
            let message = refused(&path, "pz.normal_depth.exr");
            assert!(message.contains(says), "{texel:?}: {message}");
        }
    }
}

#[test]
fn truncated_images_are_refused() {
    for (name, precision) in [
        ("px.color.png", DepthPrecision::F32),
        ("px.normal_depth.exr", DepthPrecision::F32),
        ("px.normal_depth.exr", DepthPrecision::F16),
        ("px.normal_depth.png", DepthPrecision::Oct16),
        ("ny.lod1.normal_depth.png", DepthPrecision::Oct16),
        ("ny.lod1.color.png", DepthPrecision::F32),
    ] {
        let (_d, path) = written(precision);
        let bytes = std::fs::read(path.join(name)).unwrap();
        for cut in [0, 1, 8, 20, 33, bytes.len() / 3, bytes.len() / 2, bytes.len() - 13, bytes.len() - 1] {
            std::fs::write(path.join(name), &bytes[..cut]).unwrap();
            refused(&path, name);
        }
    }
}

#[test]
fn a_billion_texels_in_the_manifest_allocates_nothing() {
    let (_d, path) = written(DepthPrecision::F32);
    let good = manifest(&path);
    // The box claims 1e9 texels a side: its faces no longer match the entries.
    let mut v = good.clone();
    let t = v["box"]["texel_size"].as_f64().unwrap();
    v["box"]["texels"] = serde_json::json!([1_000_000_000u32, 1_000_000_000u32, 1_000_000_000u32]);
    let min: Vec<f64> = v["box"]["min"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    v["box"]["max"] = serde_json::json!(min.iter().map(|m| m + 1e9 * t).collect::<Vec<_>>());
    set_manifest(&path, &v);
    refused(&path, "relief.json");
    // ... and the entries too, consistently: the images are then the wrong size.
    let big = ReliefBox {
        min: DVec3::new(min[0], min[1], min[2]),
        texel_size: t,
        texels: [1_000_000_000; 3],
    };
    let faces = v["faces"].as_array_mut().unwrap();
    faces.retain(|f| f.get("level").is_none());
    for f in faces.iter_mut() {
        let face: Face = serde_json::from_value(f["face"].clone()).unwrap();
        for (k, value) in serde_json::to_value(big.frame(face)).unwrap().as_object().unwrap() {
            f[k] = value.clone();
        }
    }
    v["version"] = 1.into();
    set_manifest(&path, &v);
    for lod in std::fs::read_dir(&path)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".lod"))
    {
        std::fs::remove_file(lod.path()).unwrap();
    }
    assert!(refused(&path, "px.color.png").contains("the manifest says"));
    // Counts past u32 are a type error, not a wrap-around.
    let mut v = good.clone();
    v["box"]["texels"][0] = 4294967296u64.into();
    set_manifest(&path, &v);
    refused(&path, "relief.json");
}

/// The EXR `bytes` with its data window claiming `w`×`h`.
fn exr_claiming(bytes: &[u8], w: i32, h: i32) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let key = b"dataWindow\0box2i\0";
    let at = b.windows(key.len()).position(|s| s == key).unwrap() + key.len() + 4;
    for (i, v) in [0, 0, w - 1, h - 1].into_iter().enumerate() {
        b[at + 4 * i..at + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
    }
    b
}

#[test]
fn a_billion_texels_in_an_image_header_allocates_nothing() {
    for (w, h) in [(1_000_000_000, 1_000_000_000), (16, 1_000_000_000), (100_000, 100_000), (16, 9)] {
        let (_d, path) = written(DepthPrecision::F32);
        let png = std::fs::read(path.join("pz.color.png")).unwrap();
        std::fs::write(path.join("pz.color.png"), png_claiming(&png, w, h)).unwrap();
        refused(&path, "pz.color.png");
        let (_d, path) = written(DepthPrecision::Oct16);
        let png = std::fs::read(path.join("pz.normal_depth.png")).unwrap();
        std::fs::write(path.join("pz.normal_depth.png"), png_claiming(&png, w, h)).unwrap();
        refused(&path, "pz.normal_depth.png");
        for precision in [DepthPrecision::F32, DepthPrecision::F16] {
            let (_d, path) = written(precision);
            let exr = std::fs::read(path.join("pz.normal_depth.exr")).unwrap();
            std::fs::write(path.join("pz.normal_depth.exr"), exr_claiming(&exr, w as i32, h as i32)).unwrap();
            refused(&path, "pz.normal_depth.exr");
        }
    }
}

#[test]
fn an_exr_tile_far_larger_than_its_image_allocates_nothing() {
    // Found by the fuzzer: a mutated tile description made the EXR decoder allocate
    // whole claimed tiles (1.4 GB for a 9×5 face).
    for (w, h) in [(100_000u32, 100_000u32), (1 << 30, 1), (9, 1 << 28)] {
        let (_d, path) = written(DepthPrecision::F16);
        let mut exr = std::fs::read(path.join("pz.normal_depth.exr")).unwrap();
        let key = b"tiles\0tiledesc\0";
        let at = exr.windows(key.len()).position(|s| s == key).unwrap() + key.len() + 4;
        exr[at..at + 4].copy_from_slice(&w.to_le_bytes());
        exr[at + 4..at + 8].copy_from_slice(&h.to_le_bytes());
        std::fs::write(path.join("pz.normal_depth.exr"), exr).unwrap();
        refused(&path, "pz.normal_depth.exr");
    }
}
