//! End-to-end: `relief render --mesh` on a bundled model (needs a Vulkan adapter; under
//! `cargo xtask test` that is Mesa's software driver when there is no GPU).

use std::path::Path;
use std::process::{Command, Output};

fn relief_in(dir: &Path, args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_relief"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("relief runs");
    assert!(o.status.success(), "relief {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    o
}

/// `relief ARGS` in `dir`, whatever its exit status.
fn relief_any(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relief"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("relief runs")
}

fn mesh_report(o: &Output) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    v["mesh"].clone()
}

/// An OBJ without a material library, baked with `--texture`: `--mesh` without
/// `--mesh-texture` renders the mesh with the texture the asset was baked with (found
/// relative to the working directory the bake ran in), the same as passing it explicitly.
#[test]
fn the_mesh_gets_the_texture_the_asset_was_baked_with() {
    let dir = tempfile::tempdir().unwrap();
    let spot = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/spot");
    for f in ["spot_triangulated.obj", "spot_texture.png"] {
        std::fs::copy(spot.join(f), dir.path().join(f)).unwrap();
    }
    let d = dir.path();
    relief_in(
        d,
        &[
            "bake",
            "spot_triangulated.obj",
            "-r",
            "64",
            "--texture",
            "spot_texture.png",
            "-o",
            "spot.relief",
        ],
    );
    let render = |extra: &[&str]| {
        let mut args = vec![
            "render",
            "spot.relief",
            "--orbit",
            "30,20",
            "--size",
            "128x128",
            "--mesh",
            "spot_triangulated.obj",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", "out.png", "--json"]);
        relief_in(d, &args)
    };
    let default = mesh_report(&render(&[]));
    let explicit = mesh_report(&render(&["--mesh-texture", "spot_texture.png"]));
    let psnr = |v: &serde_json::Value| v["psnr_db"].as_f64().expect("psnr_db");
    assert_eq!(psnr(&default), psnr(&explicit), "default {default} explicit {explicit}");

    // Without the texture file the mesh falls back to its base colour (white): the render
    // still succeeds, warns, and no longer matches the textured relief as well.
    std::fs::remove_file(d.join("spot_texture.png")).unwrap();
    let o = render(&[]);
    let warning = String::from_utf8_lossy(&o.stderr);
    assert!(warning.contains("spot_texture.png, which is not found"), "{warning}");
    let untextured = mesh_report(&o);
    assert!(
        psnr(&untextured) < psnr(&default) - 1.0,
        "untextured {untextured} textured {default}"
    );
}

/// A temporary directory holding `spot.relief`, spot baked at `resolution` texels; and the
/// path of spot's OBJ.
fn baked_spot(resolution: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let spot = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/spot/spot_triangulated.obj");
    relief_in(dir.path(), &["bake", spot.to_str().unwrap(), "-r", resolution, "-o", "spot.relief"]);
    (dir, spot)
}

/// `--lod`: a pinned level the asset has is drawn (and reported); one it lacks fails naming
/// the asset (exit 1); malformed values are usage errors (exit 2), never a panic.
#[test]
fn lod_levels_are_checked_and_reported() {
    let (dir, _) = baked_spot("64");
    let d = dir.path();
    let run = |extra: &[&str]| {
        let mut args = vec!["render", "spot.relief", "--size", "96x96", "-o", "out.png", "--json"];
        args.extend_from_slice(extra);
        Command::new(env!("CARGO_BIN_EXE_relief"))
            .current_dir(d)
            .args(&args)
            .output()
            .unwrap()
    };
    let o = run(&["--lod", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["lod_range"], serde_json::json!([2, 2]), "{v}");
    // 64 texels: levels 0 to 3 (64, 32, 16, 8).
    let o = run(&["--lod", "4"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("spot.relief") && err.contains("levels 0 to 3"), "{err}");
    for bad in [&["--lod", "fine"][..], &["--lod-bias", "nan"], &["--lod", "1", "--lod-bias", "1"]] {
        let o = run(bad);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // A negative bias is a value, not a flag.
    let o = run(&["--lod-bias", "-1.5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A headless render prints nothing on stderr on success, also where there is no display
/// session (no XDG_RUNTIME_DIR: Mesa's device-selection layer used to complain twice).
#[test]
fn a_headless_render_is_quiet() {
    let (dir, _) = baked_spot("32");
    let d = dir.path();
    let o = Command::new(env!("CARGO_BIN_EXE_relief"))
        .current_dir(d)
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .args(["render", "spot.relief", "--size", "64x64", "--eye=-2,0.5,1.5", "-o", "out.png"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stderr), "", "stderr on success");
}

/// The text summary prints figures with sensible precision (PSNR to two decimals).
#[test]
fn the_text_summary_rounds_its_figures() {
    let (dir, spot) = baked_spot("32");
    let d = dir.path();
    let o = relief_in(
        d,
        &[
            "render",
            "spot.relief",
            "--size",
            "64x64",
            "--mesh",
            spot.to_str().unwrap(),
            "-o",
            "out.png",
        ],
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text
        .lines()
        .find(|l| l.contains("PSNR"))
        .unwrap_or_else(|| panic!("no PSNR line: {text}"));
    let psnr = line.split("PSNR ").nth(1).and_then(|r| r.split(' ').next()).unwrap();
    let decimals = psnr.split('.').nth(1).map_or(0, str::len);
    assert!(psnr == "inf" || decimals == 2, "{line}");
}

/// Memory caps: a render, a viewer and an eval whose plan is over `--max-memory-mib` are
/// refused in one line naming what and how much, exit 1, before anything is allocated or
/// written; the same plan under a raised cap goes on (render) or is not refused (view and
/// eval, checked by their error no longer being the cap's).
#[test]
fn plans_over_the_memory_cap_are_refused() {
    let (dir, spot) = baked_spot("32");
    let d = dir.path();
    let run = |args: &[&str]| relief_any(d, args);
    let refused = |o: &Output, names: &str| {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.contains(names) && err.contains("memory cap") && err.contains("--max-memory-mib"),
            "{err}"
        );
    };
    // 20000² at one sample: about 6 GiB against the default 4 GiB, whatever the device allows.
    let o = run(&["render", "spot.relief", "--size", "20000x20000", "-o", "big.png"]);
    refused(&o, "20000x20000");
    // 4K at 4×4 samples with a G-buffer against 1000 MiB.
    let o = run(&[
        "render",
        "spot.relief",
        "--size",
        "3840x2160",
        "--supersample",
        "4",
        "--gbuffer",
        "g.exr",
        "-o",
        "big.png",
        "--max-memory-mib",
        "1000",
    ]);
    refused(&o, "4×4 samples");
    // The asset's textures count too.
    let small = |cap: &str| {
        run(&[
            "render",
            "spot.relief",
            "--size",
            "64x64",
            "-o",
            "small.png",
            "--max-memory-mib",
            cap,
        ])
    };
    refused(&small("1"), "spot.relief");
    assert!(!d.join("big.png").exists() && !d.join("small.png").exists() && !d.join("g.exr").exists());
    let o = small("64");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&["view", "spot.relief", "--max-memory-mib", "1"]);
    refused(&o, "viewing spot.relief");
    // An eval at 2048² plans about 29 GiB.
    let o = run(&["eval", spot.to_str().unwrap(), "--resolutions", "2048", "--out", "ev"]);
    refused(&o, "evaluating spot_triangulated");
    assert!(!d.join("ev").exists(), "the refused eval wrote its output folder");
}

/// Non-finite or out-of-range values are usage errors (exit 2, one `error:` line naming
/// the flag), for render and view alike; negative values where they may be negative are
/// values, not flags.
#[test]
fn non_finite_values_are_usage_errors() {
    let (dir, _) = baked_spot("16");
    let d = dir.path();
    let run = |args: &[&str]| relief_any(d, args);
    let base = ["render", "spot.relief", "--size", "32x32", "-o", "out.png"];
    for bad in [
        &["--fov", "nan"][..],
        &["--fov", "180"],
        &["--fov", "-5"],
        &["--eye", "nan,0,0"],
        &["--eye", "1,inf,0"],
        &["--target", "0,0,NaN"],
        &["--orbit", "0,inf"],
        &["--reuse-tolerance", "inf"],
        &["--lod-bias", "nan"],
        &["--background", "0,0,inf"],
    ] {
        let o = run(&[&base[..], bad].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {err}");
        let flag = bad[0];
        assert!(
            err.lines().next().is_some_and(|l| l.starts_with("error:") && l.contains(flag)),
            "{bad:?}: {err}"
        );
    }
    assert!(!d.join("out.png").exists());
    let o = run(&["view", "spot.relief", "--fov", "nan"]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&[&base[..], &["--eye", "-1.5,-0.25,2", "--target", "-0.1,0,0"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `--variant gpu` renders and is reported; with no `--variant` the adapter's default is
/// (one-pass on a software adapter such as lavapipe, gpu on a hardware one); an opaque
/// `--background` fills the pixels the relief does not cover (it used to panic in the
/// argument parser).
#[test]
fn the_gpu_variant_the_default_variant_and_the_background() {
    let (dir, _) = baked_spot("32");
    let d = dir.path();
    let run = |extra: &[&str]| {
        let mut args = vec!["render", "spot.relief", "--size", "64x64", "-o", "out.png", "--json"];
        args.extend_from_slice(extra);
        let o = relief_in(d, &args);
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let v = run(&["--variant", "gpu"]);
    assert_eq!(v["variant"], "gpu", "{v}");
    assert!(v["faces_drawn"].as_u64().unwrap() >= 1, "{v}");
    let v = run(&[]);
    let software = v["adapter"]["device_type"] == "Cpu";
    assert_eq!(v["variant"], if software { "one-pass" } else { "gpu" }, "{v}");
    run(&["--background", "0.2,0.4,0.6"]);
    let img = image::open(d.join("out.png")).unwrap().to_rgba8();
    let corner = img.get_pixel(0, 0);
    assert_eq!(corner[3], 255, "{corner:?}");
    assert!(corner[2] > corner[1] && corner[1] > corner[0], "{corner:?}");
}
