//! The seed environments the fuzzer mutates: small valid inputs, each a folder of files.
//!
//! * Asset: a small relief asset written in-process with [`relief_core::write_asset`]
//!   (three faces, two layers behind one of them, levels of detail), in f32 and in f16,
//!   and a version-1 copy (no stored levels).
//! * OBJ: a textured cube with an MTL library and a PNG texture, a part of
//!   `assets/spot` (its first vertices and the faces that use only them), and a file with
//!   vertex colours, negative indices, groups, points and polylines.
//! * glTF: every glTF and GLB file in `assets/` (they are small), and `BoxTextured`
//!   rewritten as a `.gltf` with an external `.bin`.
//!
//! The files are bytes here; [`crate::targets`] writes them to disk and runs the readers.

use std::path::{Path, PathBuf};

use relief_core::{DepthPrecision, WriteOptions};

/// One file of an environment: its path relative to the environment root
/// (`ENV/NAME`), its bytes, and whether the fuzzer mutates it.
#[derive(Clone, Debug)]
pub struct SeedFile {
    pub rel: String,
    pub bytes: Vec<u8>,
    pub mutable: bool,
}

/// A folder of files and the one the reader is given (a relief asset directory, or a
/// model file). All paths are relative to the root the files are written under, and
/// start with the environment's name.
#[derive(Clone, Debug)]
pub struct Env {
    pub name: String,
    pub entry: String,
    pub files: Vec<SeedFile>,
}

/// The repository's `assets/` folder.
pub fn assets_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

fn read_asset_file(rel: &str) -> Vec<u8> {
    let path = assets_dir().join(rel);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn file(rel: impl Into<String>, bytes: impl Into<Vec<u8>>) -> SeedFile {
    SeedFile {
        rel: rel.into(),
        bytes: bytes.into(),
        mutable: true,
    }
}

/// The relief object the asset seeds are written from (relief-core's test sample).
pub use relief_core::testing::sample_object;

/// The files of `sample_object` written as the asset `name` with `precision`.
fn asset_env(name: &str, precision: DepthPrecision, version_1: bool) -> Env {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join(name);
    relief_core::write_asset(&path, &sample_object(), WriteOptions { precision }).expect("the seed asset writes");
    let mut files = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(&path)
        .expect("seed asset")
        .flatten()
        .map(|e| e.file_name())
        .collect();
    names.sort();
    for n in names {
        let n = n.to_string_lossy().into_owned();
        let mut bytes = std::fs::read(path.join(&n)).expect("seed asset file");
        if version_1 && n == relief_core::MANIFEST_FILE {
            bytes = to_version_1(&bytes);
        }
        // A version-1 asset has no level files (the reader refuses unlisted face files).
        if version_1 && n.contains(".lod") {
            continue;
        }
        files.push(file(format!("{name}/{n}"), bytes));
    }
    Env {
        name: name.into(),
        entry: name.into(),
        files,
    }
}

fn to_version_1(manifest: &[u8]) -> Vec<u8> {
    let mut v: serde_json::Value = serde_json::from_slice(manifest).expect("seed manifest");
    v["version"] = 1.into();
    if let Some(faces) = v["faces"].as_array_mut() {
        faces.retain(|f| f.get("level").is_none());
    }
    serde_json::to_vec_pretty(&v).expect("json")
}

/// The asset environments.
pub fn asset_envs() -> Vec<Env> {
    vec![
        asset_env("f32.relief", DepthPrecision::F32, false),
        asset_env("f16.relief", DepthPrecision::F16, false),
        asset_env("v1.relief", DepthPrecision::F32, true),
    ]
}

/// A 4×4 RGBA PNG.
pub fn tiny_png() -> Vec<u8> {
    let img = image::RgbaImage::from_fn(4, 4, |x, y| image::Rgba([(x * 60) as u8, (y * 60) as u8, 128, 255]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).expect("png");
    out.into_inner()
}

const CUBE_OBJ: &str = "# a textured cube
mtllib cube.mtl
o cube
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 -1
vn 0 0 1
vn -1 0 0
vn 1 0 0
vn 0 -1 0
vn 0 1 0
usemtl wood
f 1/1/1 4/4/1 3/3/1 2/2/1
f 5/1/2 6/2/2 7/3/2 8/4/2
f 1/1/3 5/2/3 8/3/3 4/4/3
usemtl paint
f 2/1/4 3/2/4 7/3/4 6/4/4
f 1/1/5 2/2/5 6/3/5 5/4/5
f -5/1/6 -1/2/6 -2/3/6 -6/4/6
";

const CUBE_MTL: &str = "newmtl wood
Kd 0.8 0.6 0.4
map_Kd -clamp on -s 1 1 1 tex.png
newmtl paint
  Kd 0.2 0.3 0.9
  d 0.75
";

const COLORS_OBJ: &str = "v 0 0 0 1 0 0
v 1 0 0 0 1 0
v 1 1 0 0 0 1
v 0 1 0 1 1 1
v 0 0 1 0.5 0.5 0.5
g front
f 1 2 3
f -4 -2 -1
g back
f 1 5 4
p 1
l 1 2 3
l 4 5
f 2 5
";

/// The first vertices of spot and the faces that use only them.
fn spot_part() -> String {
    let text = String::from_utf8_lossy(&read_asset_file("spot/spot_triangulated.obj")).into_owned();
    let (limit, mut counts, mut faces) = (800usize, [0usize; 2], 0);
    let mut out = String::new();
    for line in text.lines() {
        let slot = match line.split_whitespace().next() {
            Some("v") => 0,
            Some("vt") => 1,
            Some("f") => {
                let fits = line
                    .split_whitespace()
                    .skip(1)
                    .all(|c| c.split('/').all(|k| k.parse::<usize>().is_ok_and(|k| k <= limit)));
                if fits && faces < 300 {
                    out += line;
                    out.push('\n');
                    faces += 1;
                }
                continue;
            }
            _ => continue,
        };
        if counts[slot] < limit {
            counts[slot] += 1;
            out += line;
            out.push('\n');
        }
    }
    out
}

/// The OBJ environments.
pub fn obj_envs() -> Vec<Env> {
    vec![
        Env {
            name: "cube".into(),
            entry: "cube/cube.obj".into(),
            files: vec![
                file("cube/cube.obj", CUBE_OBJ),
                file("cube/cube.mtl", CUBE_MTL),
                file("cube/tex.png", tiny_png()),
            ],
        },
        Env {
            name: "spot".into(),
            entry: "spot/spot.obj".into(),
            files: vec![file("spot/spot.obj", spot_part())],
        },
        Env {
            name: "colors".into(),
            entry: "colors/colors.obj".into(),
            files: vec![file("colors/colors.obj", COLORS_OBJ)],
        },
    ]
}

/// `BoxTextured.glb` as a `.gltf` whose buffer is an external `.bin`.
fn external_box() -> Env {
    let glb = read_asset_file("box_textured/BoxTextured.glb");
    let (json, bin) = crate::mutate::split_glb(&glb).expect("BoxTextured.glb is a GLB");
    let bin = bin.expect("BoxTextured.glb has a BIN chunk").to_vec();
    let mut v: serde_json::Value = serde_json::from_slice(json).expect("GLB JSON");
    v["buffers"][0]["uri"] = "box.bin".into();
    let json = serde_json::to_vec_pretty(&v).expect("json");
    Env {
        name: "external".into(),
        entry: "external/box.gltf".into(),
        files: vec![file("external/box.gltf", json), file("external/box.bin", bin)],
    }
}

/// The glTF environments.
pub fn gltf_envs() -> Vec<Env> {
    let from_assets = |name: &str, rel: &str| {
        let file_name = Path::new(rel).file_name().unwrap().to_string_lossy().into_owned();
        Env {
            name: name.into(),
            entry: format!("{name}/{file_name}"),
            files: vec![file(format!("{name}/{file_name}"), read_asset_file(rel))],
        }
    };
    vec![
        from_assets("box_textured", "box_textured/BoxTextured.glb"),
        from_assets("box_vertex_colors", "box_vertex_colors/BoxVertexColors.gltf"),
        from_assets("alien", "kenney_alien/alien.glb"),
        from_assets("orientation", "orientation_test/OrientationTest.glb"),
        external_box(),
    ]
}
