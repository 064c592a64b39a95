//! End-to-end: the built `relief` binary on the models in `assets/`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn relief(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relief")).args(args).output().expect("relief runs")
}

fn asset(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(rel).display().to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", String::from_utf8_lossy(&o.stdout)))
}

fn tmp_path(dir: &tempfile::TempDir, name: &str) -> String {
    dir.path().join(name).display().to_string()
}

#[test]
fn bakes_a_textured_obj_then_info_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "spot.relief");
    let o = relief(&[
        "bake",
        &asset("spot/spot_triangulated.obj"),
        "--texture",
        &asset("spot/spot_texture.png"),
        "-r",
        "64",
        "-o",
        &out,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = json(&o);
    let r = &report["results"][0];
    assert_eq!(r["status"], "baked");
    assert_eq!(r["bake"]["triangles"], 5856);
    assert_eq!(r["import"]["normals_generated"], true);
    assert!(r["bake"]["rays"].as_u64().unwrap() > 6 * 32 * 32 * 4);
    for f in ["relief.json", "pz.color.png", "pz.normal_depth.exr", "nx.color.png"] {
        assert!(Path::new(&out).join(f).is_file(), "{f} missing");
    }
    // The texture made it into the colours: spot is not uniformly white.
    let img = image::open(Path::new(&out).join("pz.color.png")).unwrap().to_rgba8();
    let covered: Vec<_> = img.pixels().filter(|p| p[3] == 255).collect();
    assert!(covered.len() > 500);
    assert!(covered.iter().any(|p| p[0] != covered[0][0] || p[1] != covered[0][1]));

    let info = relief(&["info", &out, "--json"]);
    assert!(info.status.success(), "{}", stderr(&info));
    let info = json(&info);
    assert_eq!(info["source"]["triangles"], 5856);
    assert_eq!(info["faces"].as_array().unwrap().len(), 6);
    // Spot's legs and ears hide surface from every face: each face has a second layer (auto
    // keeps up to 8, each over 0.1 % of its face, nearest first).
    assert_eq!(info["bake"]["layers"], 8);
    assert_eq!(info["bake"]["layer_min_fraction"], 0.001);
    let layers = info["layers"].as_array().unwrap();
    let second: Vec<_> = layers.iter().filter(|l| l["layer"] == 1).collect();
    assert_eq!(second.len(), 6);
    assert!(layers
        .iter()
        .all(|l| (1..=3).contains(&l["layer"].as_u64().unwrap()) && l["coverage"].as_f64().unwrap() > 0.0));
    assert!(Path::new(&out).join("px.layer1.color.png").is_file());
    // Levels of detail for every face and layer, halving until the longer side is at most 8
    // (the 64-texel sides: 64, 32, 16, 8).
    for f in info["faces"].as_array().unwrap().iter().chain(layers) {
        let side = f["width"].as_u64().unwrap().max(f["height"].as_u64().unwrap());
        let levels = f["levels"].as_u64().unwrap();
        assert!(side.div_ceil(1 << (levels - 1)) <= 8 && side.div_ceil(1 << (levels - 2)) > 8, "{f}");
    }
    assert!(Path::new(&out).join("px.layer1.lod1.normal_depth.exr").is_file() && Path::new(&out).join("nz.lod2.color.png").is_file());
    assert!(info["source"]["hash"].as_str().unwrap().starts_with("blake3:"));
    let text = relief(&["info", &out]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("coverage"));
}

#[test]
fn compact_bakes_store_a_16_bit_png_that_info_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "spot.relief");
    let o = relief(&["bake", &asset("spot/spot_triangulated.obj"), "-r", "32", "--compact", "-o", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let nd = Path::new(&out).join("pz.normal_depth.png");
    assert!(nd.is_file() && !Path::new(&out).join("pz.normal_depth.exr").exists());
    assert_eq!(image::open(&nd).unwrap().color(), image::ColorType::Rgb16);
    let info = relief(&["info", &out, "--json"]);
    assert!(info.status.success(), "{}", stderr(&info));
    assert_eq!(json(&info)["source"]["triangles"], 5856);
    // --compact and --half say different things.
    let o = relief(&["bake", &asset("spot/spot_triangulated.obj"), "--compact", "--half", "-o", &out]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn rebakes_only_when_something_changed() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "alien.relief");
    let model = asset("kenney_alien/alien.glb");
    let status = |extra: &[&str]| {
        let mut args = vec!["bake", model.as_str(), "-r", "32", "-o", out.as_str(), "--json"];
        args.extend_from_slice(extra);
        let o = relief(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        json(&o)["results"][0]["status"].as_str().unwrap().to_string()
    };
    assert_eq!(status(&[]), "baked");
    assert_eq!(status(&[]), "up-to-date");
    assert_eq!(status(&["--force"]), "baked");
    assert_eq!(status(&["-s", "3"]), "baked");
    assert_eq!(status(&["--faces", "+x,-y"]), "baked");
    let info = json(&relief(&["info", &out, "--json"]));
    assert_eq!(info["faces"].as_array().unwrap().len(), 2);
    assert_eq!(status(&["--faces", "+x,-y"]), "up-to-date");
    assert_eq!(status(&["--faces", "+x,-y", "--layers", "1"]), "baked");
    let info = json(&relief(&["info", &out, "--json"]));
    assert_eq!(info["layers"].as_array().unwrap().len(), 0);
    assert_eq!(info["bake"]["layers"], 1);
    // The stored precision is an option too: the same bake asked compact or half rebakes.
    let same = ["--faces", "+x,-y", "--layers", "1"];
    assert_eq!(status(&[&same[..], &["--compact"]].concat()), "baked");
    assert_eq!(status(&[&same[..], &["--compact"]].concat()), "up-to-date");
    assert_eq!(status(&[&same[..], &["--half"]].concat()), "baked");
    assert_eq!(status(&same), "baked");
    assert_eq!(status(&same), "up-to-date");
}

#[test]
fn batch_bakes_into_an_out_dir_and_reports_each_model() {
    let dir = tempfile::tempdir().unwrap();
    let outdir = tmp_path(&dir, "assets");
    let o = relief(&[
        "bake",
        &asset("box_textured/BoxTextured.glb"),
        &asset("box_vertex_colors/BoxVertexColors.gltf"),
        "-r",
        "16",
        "--out-dir",
        &outdir,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = json(&o);
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);
    assert!(Path::new(&outdir).join("BoxTextured.relief/relief.json").is_file());
    assert!(Path::new(&outdir).join("BoxVertexColors.relief/relief.json").is_file());
}

#[test]
fn a_failing_model_in_a_batch_fails_the_run_but_not_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let outdir = tmp_path(&dir, "out");
    let missing = tmp_path(&dir, "missing.obj");
    let o = relief(&[
        "bake",
        &missing,
        &asset("box_textured/BoxTextured.glb"),
        "-r",
        "16",
        "--out-dir",
        &outdir,
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let report = json(&o);
    assert_eq!(report["results"][0]["status"], "failed");
    assert!(report["results"][0]["error"].as_str().unwrap().contains("missing.obj"));
    assert_eq!(report["results"][1]["status"], "baked");
}

/// Each bad input: exit code 1, one line on stderr naming the file, no output left behind.
fn assert_clean_failure(model: &str, extra: &[&str], expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "x.relief");
    let mut args = vec!["bake", model, "-o", out.as_str()];
    if !extra.contains(&"-r") {
        args.extend(["-r", "16"]);
    }
    args.extend_from_slice(extra);
    let o = relief(&args);
    assert_eq!(o.status.code(), Some(1), "{model}: {}", stderr(&o));
    let err = stderr(&o);
    let lines: Vec<_> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{model}: expected one line, got {err:?}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(lines[0].contains(expect), "{model}: {err:?} does not mention {expect:?}");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "{model}: something was left on disk"
    );
}

fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> String {
    let p = dir.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    p.display().to_string()
}

#[test]
fn bad_inputs_fail_with_one_line_naming_the_file() {
    let inputs = tempfile::tempdir().unwrap();
    let missing = tmp_path(&inputs, "nope.obj");
    assert_clean_failure(&missing, &[], "nope.obj");
    let ext = write(&inputs, "model.stl", b"solid x");
    assert_clean_failure(&ext, &[], "model.stl");
    let glb = std::fs::read(asset("box_textured/BoxTextured.glb")).unwrap();
    let truncated = write(&inputs, "truncated.glb", &glb[..glb.len() / 2]);
    assert_clean_failure(&truncated, &[], "truncated.glb");
    let range = write(&inputs, "range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    assert_clean_failure(&range, &[], "range.obj");
    let nan = write(&inputs, "nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_clean_failure(&nan, &[], "nan.obj");
    let empty = write(&inputs, "empty.obj", b"# nothing\n");
    assert_clean_failure(&empty, &[], "empty.obj");
    let degenerate = write(&inputs, "degenerate.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    assert_clean_failure(&degenerate, &[], "degenerate.obj");
    let model = asset("box_textured/BoxTextured.glb");
    assert_clean_failure(&model, &["-r", "200000"], "memory cap");
    assert_clean_failure(&model, &["-s", "0"], "samples");
    assert_clean_failure(&model, &["--texture", &missing], "nope.obj");
}

#[test]
fn a_failed_bake_leaves_the_existing_asset_intact() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "box.relief");
    let o = relief(&["bake", &asset("box_textured/BoxTextured.glb"), "-r", "16", "-o", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = std::fs::read(Path::new(&out).join("relief.json")).unwrap();
    let bad = write(&dir, "bad.obj", b"v 0 0 0\nf 1 2 3\n");
    let o = relief(&["bake", &bad, "-r", "16", "-o", &out]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read(Path::new(&out).join("relief.json")).unwrap(), before);
    assert!(relief(&["info", &out]).status.success());
    let entries: Vec<PathBuf> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(entries.len(), 2, "{entries:?}");
}

#[test]
fn missing_texture_is_a_warning_and_the_factor_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let obj = write(
        &dir,
        "m.obj",
        b"mtllib m.mtl\nusemtl red\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
    );
    write(&dir, "m.mtl", b"newmtl red\nKd 1 0 0\nmap_Kd gone.png\n");
    let out = tmp_path(&dir, "m.relief");
    let o = relief(&["bake", &obj, "-r", "16", "-o", &out, "--faces", "+z"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning") && stderr(&o).contains("gone.png"), "{}", stderr(&o));
    let img = image::open(Path::new(&out).join("pz.color.png")).unwrap().to_rgba8();
    let p = img.get_pixel(8, 8);
    assert_eq!((p[0], p[1], p[2], p[3]), (255, 0, 0, 255));
}

#[test]
fn every_command_has_help_and_usage_errors_exit_2() {
    // Every subcommand's help, with an option of its own in it (so a help that lost its
    // options, or a subcommand that lost its help, fails).
    for (cmd, option) in [
        (vec!["--help"], "eval"),
        (vec!["bake", "--help"], "--layers"),
        (vec!["build", "--help"], "--depfile"),
        (vec!["export", "--help"], "--output"),
        (vec!["info", "--help"], "--json"),
        (vec!["render", "--help"], "--lod"),
        (vec!["render", "--help"], "--scene"),
        (vec!["view", "--help"], "--mesh"),
        (vec!["eval", "--help"], "--reference-supersample"),
        (vec!["eval", "--help"], "--build-dir"),
    ] {
        let o = relief(&cmd);
        assert!(o.status.success(), "{cmd:?}");
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains("Usage") && out.contains(option), "{cmd:?} lacks {option}: {out}");
    }
    let o = relief(&["bake"]);
    assert_eq!(o.status.code(), Some(2));
    let o = relief(&["bake", "x.obj", "--faces", "+w"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("+w"));
    // Layer counts: auto or 1 to 8, for bake and eval alike.
    for (cmd, bad) in [("bake", "0"), ("bake", "9"), ("bake", "two"), ("eval", "0")] {
        let o = relief(&[cmd, "x.obj", "--layers", bad]);
        assert_eq!(o.status.code(), Some(2), "{cmd} --layers {bad}");
        assert!(
            stderr(&o).contains("expected auto or a layer count from 1 to 8"),
            "{cmd} --layers {bad}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn info_on_a_broken_asset_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "b.relief");
    assert!(relief(&["bake", &asset("box_textured/BoxTextured.glb"), "-r", "8", "-o", &out])
        .status
        .success());
    std::fs::write(Path::new(&out).join("px.normal_depth.exr"), b"junk").unwrap();
    let o = relief(&["info", &out]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("px.normal_depth.exr"), "{}", stderr(&o));
}

#[test]
fn errors_do_not_repeat_their_cause() {
    let o = relief(&["info", "/nonexistent/x.relief"]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(stderr(&o).matches("no such asset directory").count(), 1, "{}", stderr(&o));
    let o = relief(&["bake", "/nonexistent/x.obj"]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(stderr(&o).matches("No such file").count(), 1, "{}", stderr(&o));
    // An output that names a directory says so, and how to bake into one.
    let o = relief(&["bake", &asset("box_textured/BoxTextured.glb"), "-r", "16", "-o", ".."]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("names a directory") && stderr(&o).contains("--out-dir"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_reader_that_stops_early_ends_the_command_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "s.relief");
    assert!(relief(&["bake", &asset("box_textured/BoxTextured.glb"), "-r", "16", "-o", &out])
        .status
        .success());
    // `relief info A --json | head -c 1`, with the pipe closed before relief writes.
    let mut child = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["info", &out, "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{err}");
}

/// The entries of a directory, names only, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_bake_killed_at_any_moment_leaves_the_old_asset_or_the_new_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "s.relief");
    let model = asset("spot/spot_triangulated.obj");
    assert!(relief(&["bake", &model, "-r", "24", "-o", &out]).status.success());
    let bake = || {
        Command::new(env!("CARGO_BIN_EXE_relief"))
            .args(["bake", &model, "-r", "96", "--force", "-o", &out])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    // How long a whole bake takes here, to kill at fractions of it.
    let t0 = std::time::Instant::now();
    assert!(bake().wait().unwrap().success());
    let whole = t0.elapsed();
    assert!(relief(&["bake", &model, "-r", "24", "--force", "-o", &out]).status.success());
    let mut seen = std::collections::BTreeSet::new();
    for k in 0..16u32 {
        let mut child = bake();
        std::thread::sleep(whole.mul_f64(k as f64 / 13.0));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let object = relief_core::read_asset(Path::new(&out)).unwrap_or_else(|e| panic!("after a kill at {k}/13: {e}"));
        assert!([24, 96].contains(&object.bake.resolution), "{}", object.bake.resolution);
        seen.insert(object.bake.resolution);
        // Only the asset, its lock file and temporaries of killed runs are there.
        for name in entries(dir.path()) {
            assert!(
                name == "s.relief" || name == ".s.relief.lock" || name.starts_with(".s.relief.tmp-"),
                "{name}"
            );
        }
        if object.bake.resolution == 96 {
            // Back to the old one for the next kill.
            assert!(relief(&["bake", &model, "-r", "24", "--force", "-o", &out]).status.success());
        }
    }
    // Killed early the old asset stays; killed late (or not at all) the new one is there.
    eprintln!(
        "whole bake {whole:?}; resolutions found after the kills: {seen:?}; leftovers: {:?}",
        entries(dir.path())
    );
    assert!(seen.contains(&24), "{seen:?}");
    // The next complete bake sweeps the temporaries killed runs left.
    assert!(relief(&["bake", &model, "-r", "24", "--force", "-o", &out]).status.success());
    assert_eq!(entries(dir.path()), ["s.relief"]);
}

#[test]
fn two_bakes_to_one_output_end_with_one_asset_and_a_clear_refusal() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "s.relief");
    let model = asset("spot/spot_triangulated.obj");
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_relief"))
            .args(["bake", &model, "-r", "256", "-o", &out])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    // The second starts once the first holds the lock (and has its whole bake still to do).
    let a = spawn();
    let lock = dir.path().join(".s.relief.lock");
    let t0 = std::time::Instant::now();
    while !lock.exists() && t0.elapsed() < std::time::Duration::from_secs(20) {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let b = spawn();
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let ok = [&a, &b].iter().filter(|o| o.status.success()).count();
    assert_eq!(ok, 1, "one bake completes, the other is refused");
    let refused = if a.status.success() { &b } else { &a };
    assert_eq!(refused.status.code(), Some(1));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains(&out) && err.contains("another relief process is writing this asset"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert_eq!(relief_core::read_asset(Path::new(&out)).unwrap().bake.resolution, 256);
    assert_eq!(entries(dir.path()), ["s.relief"], "no lock file or temporaries left");
}

/// `NO_COLOR` wins over `CLICOLOR_FORCE` (no-color.org): a usage error carries no escape
/// codes. Forced colour alone does colour the same error, so the check would see colour
/// where there is some.
#[test]
fn no_color_wins_over_forced_colour() {
    let run = |env: &[(&str, &str)]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_relief"));
        c.args(["bake", "--bogus"]).env_remove("NO_COLOR").env_remove("CLICOLOR_FORCE");
        for (k, v) in env {
            c.env(k, v);
        }
        let o = c.output().expect("relief runs");
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        stderr(&o)
    };
    let escape = "\x1b[";
    let forced = run(&[("CLICOLOR_FORCE", "1")]);
    assert!(forced.contains(escape), "forced colour is not coloured: {forced:?}");
    for env in [&[("NO_COLOR", "1"), ("CLICOLOR_FORCE", "1")][..], &[("NO_COLOR", "1")]] {
        let e = run(env);
        assert!(!e.contains(escape), "{env:?}: escape codes in {e:?}");
        assert!(e.contains("--bogus"), "{env:?}: {e:?}");
    }
}

/// A bake whose stderr is not a terminal (here a pipe) draws no progress bar: no carriage
/// returns, escape codes, bar or bar message on stderr (the summary goes to stdout).
#[test]
fn no_progress_bar_when_stderr_is_not_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp_path(&dir, "spot.relief");
    let o = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["bake", &asset("spot/spot_triangulated.obj"), "-r", "32", "-o", &out])
        .env("TERM", "xterm-256color")
        .env("CLICOLOR_FORCE", "1")
        .output()
        .expect("relief runs");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("baked "), "no summary on stdout");
    let e = stderr(&o);
    for bad in ["\r", "\x1b[", "[=", "baking ", "%"] {
        assert!(!e.contains(bad), "{bad:?} on stderr: {e:?}");
    }
}
