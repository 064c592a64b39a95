//! End-to-end: `relief build` on scenes of the bundled models (needs a Vulkan adapter where
//! it measures, as every rendering test does).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

use relief_eval::shots::{measure, Shot};
use relief_render::{Bounds, Gpu};

fn relief(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relief")).args(args).output().expect("relief runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", String::from_utf8_lossy(&o.stdout)))
}

/// A scene directory with copies of spot (OBJ + texture) and the textured box.
fn scene_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    for f in [
        "spot/spot_triangulated.obj",
        "spot/spot_texture.png",
        "box_textured/BoxTextured.glb",
    ] {
        let to = dir.path().join(Path::new(f).file_name().unwrap());
        std::fs::copy(assets.join(f), to).unwrap();
    }
    dir
}

const SPOT: &str = "[[object]]\nname = \"spot\"\nmodel = \"spot_triangulated.obj\"\nbake = { texture = \"spot_texture.png\" }\n";
const BOX: &str = "[[object]]\nname = \"box\"\nmodel = \"BoxTextured.glb\"\ntranslation = [2, 0, 0]\nscale = 0.5\n";
/// Seen from above only, small images.
const ABOVE: &str = "[[view]]\nazimuth_deg = [0, 360]\nelevation_deg = [30, 80]\ndistance = [5, 7]\nsize = [160, 120]\nfov_deg = 40\n";

fn write_scene(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn build(scene: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["build", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let o = relief(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    json(&o)
}

fn object<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["objects"].as_array().unwrap().iter().find(|o| o["name"] == name).unwrap()
}

fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_scene_seen_from_above_gets_no_bottom_face_and_a_second_build_bakes_nothing() {
    let dir = scene_dir();
    let scene = write_scene(dir.path(), &format!("[target]\npsnr_db = 30\n{SPOT}{BOX}{ABOVE}"));
    let out = dir.path().join("out");
    let first = build(&scene, &out, &["--no-measure"]);
    for name in ["spot", "box"] {
        let o = object(&first, name);
        assert_eq!(o["status"], "baked", "{o}");
        let faces: Vec<&str> = o["faces"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["baked"] == true)
            .map(|f| f["face"].as_str().unwrap())
            .collect();
        assert_eq!(faces, ["+x", "-x", "+y", "+z", "-z"], "{name}");
        let asset = relief_core::read_asset(&out.join(format!("{name}.relief"))).unwrap();
        assert!(!asset.faces.contains_key(&relief_core::Face::NegY));
        assert_eq!(asset.faces.len(), 5);
        // Unmeasured, the bake is the rung at the bound.
        let r = o["resolution"].as_u64().unwrap();
        assert!(r >= o["resolution_bound"].as_u64().unwrap(), "{o}");
    }
    let before = files(&out);
    let second = build(&scene, &out, &["--no-measure"]);
    for name in ["spot", "box"] {
        assert_eq!(object(&second, name)["status"], "up-to-date");
    }
    assert_eq!(files(&out), before, "a second build changes nothing on disk");
    // --force bakes again, to the same bytes.
    let forced = build(&scene, &out, &["--no-measure", "--force"]);
    assert_eq!(object(&forced, "spot")["status"], "baked");
    assert_eq!(files(&out), before);
}

#[test]
fn a_touched_texture_rebakes_only_its_model_and_the_depfile_lists_every_input() {
    let dir = scene_dir();
    let scene = write_scene(dir.path(), &format!("[target]\npsnr_db = 30\n{SPOT}{BOX}{ABOVE}"));
    let out = dir.path().join("out");
    let depfile = dir.path().join("scene.d");
    build(&scene, &out, &["--no-measure", "--depfile", depfile.to_str().unwrap()]);
    let text = std::fs::read_to_string(&depfile).unwrap();
    let rule = |target: &str| -> Vec<String> {
        let joined = text.replace("\\\n", " ");
        let line = joined
            .lines()
            .find(|l| l.starts_with(target))
            .unwrap_or_else(|| panic!("no rule for {target}:\n{text}"));
        line.split_once(':').unwrap().1.split_whitespace().map(str::to_owned).collect()
    };
    let spot_target = out.join("spot.relief/relief.json");
    let p = |f: &str| dir.path().join(f).display().to_string();
    assert_eq!(
        rule(&spot_target.display().to_string()),
        [p("scene.toml"), p("spot_triangulated.obj"), p("spot_texture.png")]
    );
    assert_eq!(
        rule(&out.join("box.relief/relief.json").display().to_string()),
        [p("scene.toml"), p("BoxTextured.glb")]
    );

    // The same pixels re-encoded: new bytes, so spot is baked again; the box is not.
    let png = image::open(dir.path().join("spot_texture.png")).unwrap();
    let mut bytes = Vec::new();
    png.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .unwrap();
    let old = std::fs::read(dir.path().join("spot_texture.png")).unwrap();
    assert_ne!(old, bytes, "re-encoding must change the bytes for this test to mean anything");
    std::fs::write(dir.path().join("spot_texture.png"), &bytes).unwrap();
    let again = build(&scene, &out, &["--no-measure"]);
    assert_eq!(object(&again, "spot")["status"], "baked");
    assert_eq!(object(&again, "box")["status"], "up-to-date");
    // Another object's entry changing leaves spot alone.
    let moved = BOX.replace("[2, 0, 0]", "[2.5, 0, 0]");
    write_scene(dir.path(), &format!("[target]\npsnr_db = 30\n{SPOT}{moved}{ABOVE}"));
    let third = build(&scene, &out, &["--no-measure"]);
    assert_eq!(object(&third, "spot")["status"], "up-to-date");
    assert_eq!(object(&third, "box")["status"], "baked");
}

#[test]
fn jobs_and_threads_do_not_change_the_bytes() {
    let dir = scene_dir();
    let scene = write_scene(
        dir.path(),
        &format!("max_resolution = 128\n[target]\npsnr_db = 15\n{SPOT}{BOX}{ABOVE}"),
    );
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    build(&scene, &a, &["--jobs", "1"]);
    build(&scene, &b, &["--jobs", "4", "--threads", "1"]);
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.len(), fb.len());
    for ((pa, ba), (pb, bb)) in fa.iter().zip(&fb) {
        assert_eq!(pa, pb);
        assert!(ba == bb, "{} differs between --jobs 1 and --jobs 4", pa.display());
    }
}

#[test]
fn the_chosen_resolution_meets_the_target_and_the_next_smaller_rung_does_not() {
    let dir = scene_dir();
    // Close enough that the bound is well above the smallest rungs.
    let near = "[[view]]\nazimuth_deg = [20, 60]\nelevation_deg = [10, 30]\ndistance = [2.6, 3]\nsize = [200, 150]\nfov_deg = 40\n";
    let scene = write_scene(dir.path(), &format!("[target]\npsnr_db = 30\n{SPOT}{near}"));
    let out = dir.path().join("out");
    let report = build(&scene, &out, &[]);
    let o = object(&report, "spot");
    let measured = o["measured"].as_array().unwrap();
    let chosen = o["resolution"].as_u64().unwrap() as u32;
    assert!(measured.len() >= 2, "{o}");
    let at = |r: u32| measured.iter().find(|m| m["resolution"] == r);
    assert_eq!(at(chosen).unwrap()["meets"], true, "{o}");
    // The next smaller rung of the ladder was measured and missed.
    let smaller = *relief_scene::LADDER.iter().rfind(|&&r| r < chosen).unwrap();
    assert_eq!(at(smaller).expect("the next smaller rung is measured")["meets"], false, "{o}");

    // Measured again here, from the scene's nearest eyes: the asset on disk meets the target
    // and a bake at the next smaller rung does not.
    let parsed = relief_scene::load(&scene).unwrap();
    let eyes = relief_scene::sample(&parsed);
    let (mesh, _) = relief_mesh::load(
        &dir.path().join("spot_triangulated.obj"),
        &relief_mesh::LoadOptions {
            texture: Some(dir.path().join("spot_texture.png")),
        },
    )
    .unwrap();
    let (lo, hi) = mesh.bounds();
    let model = parsed.objects[0].transform.matrix();
    let b = relief_core::ReliefBox::fit(lo.as_dvec3(), hi.as_dvec3(), chosen);
    let needs = relief_scene::needs(lo.as_dvec3(), hi.as_dvec3(), &b, model, &eyes);
    let bounds = Bounds::from_box(lo.as_dvec3(), hi.as_dvec3());
    let shots: Vec<Shot> = needs
        .critical
        .iter()
        .map(|e| {
            Shot::look_at(
                e.eye,
                e.target,
                e.fov_y_deg,
                (e.width, e.height),
                Bounds {
                    radius: bounds.radius * 1.1,
                    ..bounds
                },
            )
        })
        .collect();
    let gpu = Gpu::headless().expect("a Vulkan adapter (Mesa lavapipe in CI)");
    let built = Arc::new(relief_core::read_asset(&out.join("spot.relief")).unwrap());
    assert_eq!(built.bake.resolution, chosen);
    let m = measure(&gpu, &mesh, built, model, &shots).unwrap().relief;
    assert!(m.psnr_both_db >= 30.0, "the built asset measures {} dB", m.psnr_both_db);
    assert!(m.iou > 0.95, "{}", m.iou);
    let options = relief_bake::BakeOptions {
        resolution: smaller,
        faces: needs.faces.clone(),
        ..relief_bake::BakeOptions::default()
    };
    let (coarse, _) = relief_bake::bake(
        &mesh,
        relief_core::SourceRecord {
            file: "spot".into(),
            hash: String::new(),
            triangles: 0,
        },
        &options,
        &|_| {},
    )
    .unwrap();
    let m = measure(&gpu, &mesh, Arc::new(coarse), model, &shots).unwrap().relief;
    assert!(m.psnr_both_db < 30.0, "{smaller}² measures {} dB", m.psnr_both_db);
}

/// Each bad scene: exit 1, one line naming the file and place (or the object), nothing
/// written.
#[test]
fn bad_scenes_fail_in_one_line_and_write_nothing() {
    let dir = scene_dir();
    let ok_view = ABOVE;
    let cases: Vec<(String, &str)> = vec![
        (format!("[target\npsnr_db = 30\n{SPOT}{ok_view}"), "scene.toml:1:"),
        (
            format!("[target]\npsnr_db = 30\ncolour = 1\n{SPOT}{ok_view}"),
            "scene.toml:3:1: unknown field `colour`",
        ),
        (
            format!(
                "[target]\npsnr_db = 30\n{}{ok_view}",
                SPOT.replace("spot_triangulated.obj", "nope.obj")
            ),
            "scene.toml:5:9: object \"spot\": model",
        ),
        (
            format!("[target]\npsnr_db = 30\n{SPOT}{}", ok_view.replace("[5, 7]", "[-1, 7]")),
            "distance must be positive",
        ),
        (
            format!("[target]\npsnr_db = 30\n{SPOT}{}", ok_view.replace("[30, 80]", "[80, 30]")),
            "empty view region",
        ),
        (format!("[target]\npsnr_db = 30\n{SPOT}"), "says nothing about how it is seen"),
    ];
    for (text, want) in cases {
        let scene = write_scene(dir.path(), &text);
        let out = dir.path().join("out");
        let o = relief(&["build", scene.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{want}: {err}");
        assert!(err.contains(want), "want {want:?} in {err:?}");
        assert!(err.contains(&scene.display().to_string()), "names the file: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(!out.exists(), "{want}: nothing written");
    }
    // An unreachable target: the object's name, exit 1, no asset and no record.
    let scene = write_scene(dir.path(), &format!("max_resolution = 64\n[target]\npsnr_db = 95\n{SPOT}{ABOVE}"));
    let out = dir.path().join("out");
    let o = relief(&["build", scene.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("object \"spot\": the target 95 dB is out of reach"), "{err}");
    assert!(err.contains("up to 64²"), "every rung up to max_resolution was tried: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(!out.join("spot.relief").exists() && !out.join("spot.build.json").exists());

    // A model that does not import fails alone: the other object is built, exit 1.
    std::fs::write(dir.path().join("broken.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    let broken = "[[object]]\nname = \"broken\"\nmodel = \"broken.obj\"\n";
    let scene = write_scene(dir.path(), &format!("[target]\npsnr_db = 30\n{broken}{BOX}{ABOVE}"));
    let o = relief(&["build", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-measure"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("broken.obj"), "{err}");
    assert!(out.join("box.relief/relief.json").is_file() && !out.join("broken.relief").exists());
}

#[test]
fn an_exported_glb_loads_back_with_every_texture_and_the_extension() {
    let dir = scene_dir();
    let scene = write_scene(dir.path(), &format!("[target]\npsnr_db = 30\n{SPOT}{ABOVE}"));
    let out = dir.path().join("out");
    build(&scene, &out, &["--no-measure"]);
    let asset = out.join("spot.relief");
    let glb = dir.path().join("spot.glb");
    let o = relief(&["export", asset.to_str().unwrap(), "-o", glb.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let object = relief_core::read_asset(&asset).unwrap();
    let layers: usize = object.bases().count();
    assert!(layers > object.faces.len(), "spot has layers behind its first");

    let bytes = std::fs::read(&glb).unwrap();
    let (doc, _buffers, images) = gltf::import_slice(&bytes).expect("the gltf crate loads the export");
    // Three images per face and layer: colour, normal, 16-bit depth.
    assert_eq!(images.len(), 3 * layers);
    let mesh = doc.meshes().next().unwrap();
    assert_eq!(mesh.primitives().count(), object.faces.len(), "one quad per baked face");
    assert!(doc.extensions_used().any(|e| e == relief_core::export::EXTENSION));

    // The extension, read from the JSON chunk: every face and layer, with images that decode
    // to the asset's texels.
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let root: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let ext = &root["extensions"][relief_core::export::EXTENSION];
    assert_eq!(ext["box"]["texel_size"].as_f64().unwrap(), object.relief_box.texel_size);
    let faces = ext["faces"].as_array().unwrap();
    assert_eq!(faces.len(), layers);
    for (rec, (face, layer, tex)) in faces.iter().zip(object.bases()) {
        assert_eq!(rec["face"], face.name());
        assert_eq!(rec["layer"], layer);
        let frame = object.relief_box.frame(face);
        assert_eq!(rec["origin"][0].as_f64().unwrap(), frame.origin.x);
        let color = &images[rec["color"].as_u64().unwrap() as usize];
        assert_eq!((color.width, color.height), (tex.width, tex.height));
        assert_eq!(color.pixels, tex.color.as_flattened(), "colour and coverage exact");
        let depth = &images[rec["depth"].as_u64().unwrap() as usize];
        assert_eq!(depth.format, gltf::image::Format::R16);
        for (k, t) in tex.normal_depth.iter().enumerate() {
            let d = u16::from_le_bytes([depth.pixels[2 * k], depth.pixels[2 * k + 1]]) as f32 / 65535.0;
            assert!((d - t[3]).abs() <= 1.0 / 65535.0, "depth {d} vs {}", t[3]);
        }
        let normal = &images[rec["normal_map"].as_u64().unwrap() as usize];
        assert_eq!(normal.format, gltf::image::Format::R8G8B8);
        let n0 = &normal.pixels[0..3];
        let t0 = tex.normal_depth[0];
        for c in 0..3 {
            assert!((n0[c] as f32 / 255.0 * 2.0 - 1.0 - t0[c]).abs() <= 1.0 / 255.0 + 1e-6);
        }
    }
    // Our own importer reads it as a model too: the face quads, on the box's planes.
    let (quads, _) = relief_mesh::load(&glb, &relief_mesh::LoadOptions::default()).unwrap();
    assert_eq!(quads.triangle_count(), 2 * object.faces.len());
}
