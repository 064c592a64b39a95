//! Project chores: `cargo xtask demo | test | bench`.
//!
//! * `demo`: build the `relief` command, run the pipeline step on the bundled scene
//!   (`relief build assets/scene.toml`: what each object's views need, and why), write a
//!   contact sheet of spot's faces (colour and normal side by side), render the scene's views
//!   as relief beside mesh (`contact_sheet.png`) and a turntable GIF, all to `out/demo/`.
//! * `test`: check formatting, lints (warnings denied), docs (warnings denied) and a build
//!   with the declared minimum Rust version (when rustup can install it), then run the
//!   whole test suite (the README's test command; `.ci/run` calls it).
//!
//! * `fuzz [--seconds N] [--seed S] [--targets asset,obj,gltf]`: build `relief-fuzz` in
//!   release and run it for N seconds (default 60) split over the targets: the asset
//!   reader and the OBJ and glTF importers fed mutated files (docs/hostile_input.md).
//!   Crashes go to `target/fuzz-crashes/`; keep each under `crates/relief-fuzz/regressions/`.
//!   Not part of `test` (the regression cases it found are).
//!
//! `demo` and `test` first make sure a graphics adapter exists (`gpu::ensure_adapter`), installing
//! Mesa's software Vulkan driver when run as root with apt-get.
//! * `bench`: run the benchmarks.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};

mod gpu;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root();
    std::env::set_current_dir(&root)?;
    match args.first().map(String::as_str) {
        Some("demo") => demo(&root),
        Some("test") => test(&args[1..]),
        Some("bench") => bench(&args[1..]),
        Some("eval") => eval(&root, &args[1..]),
        Some("fuzz") => fuzz(&root, &args[1..]),
        _ => {
            eprintln!("usage: cargo xtask <demo|test|bench|eval|fuzz> [args]");
            eprintln!("  demo   build the bundled scene (assets/scene.toml) and render its views under out/demo/");
            eprintln!("  test   run the whole test suite");
            eprintln!("  bench  run the benchmarks (extra args go to criterion)");
            eprintln!("  eval   run `relief eval` on the bundled (and ../shared/assets) models into docs/results/");
            eprintln!("  fuzz   [--seconds N] [--seed S] [--targets asset,obj,gltf]: fuzz the file readers (default 60 s)");
            std::process::exit(2);
        }
    }
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn run(cmd: &mut Command) -> Result<()> {
    eprintln!("+ {cmd:?}");
    let status = cmd.status().with_context(|| format!("running {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

/// The habits CI checks before the tests: formatting, lints with warnings denied, and docs
/// that build without warnings (broken links included). A component the toolchain lacks
/// is said, not silently passed.
fn habits() -> Result<()> {
    let has = |tool: &str| cargo().args([tool, "--version"]).output().is_ok_and(|o| o.status.success());
    for (tool, args) in [
        ("fmt", vec!["fmt", "--all", "--check"]),
        ("clippy", vec!["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]),
    ] {
        if has(tool) {
            run(cargo().args(args))?;
        } else {
            eprintln!(
                "warning: cargo {tool} is not installed; its check is skipped (rustup component add {})",
                if tool == "fmt" { "rustfmt" } else { "clippy" }
            );
        }
    }
    run(cargo().args(["doc", "--no-deps", "--workspace"]).env("RUSTDOCFLAGS", "-D warnings"))?;
    msrv()
}

/// The workspace's declared `rust-version` from the root Cargo.toml.
fn declared_msrv() -> Result<String> {
    let text = std::fs::read_to_string("Cargo.toml").context("reading Cargo.toml")?;
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("rust-version"))
        .context("Cargo.toml declares no rust-version")?;
    let version = line.split('"').nth(1).context("rust-version is not a quoted string")?;
    Ok(version.to_string())
}

/// Check the workspace (every target) with the declared minimum Rust version, when rustup
/// can install that toolchain; where it cannot (no rustup, no network), say so and go on.
/// Its own target directory keeps the two toolchains' artifacts apart.
fn msrv() -> Result<()> {
    let version = declared_msrv()?;
    let toolchain = format!("{version}.0");
    let installed = Command::new("rustup")
        .args(["toolchain", "install", &toolchain, "--profile", "minimal"])
        .output();
    match installed {
        Ok(o) if o.status.success() => {}
        Ok(o) => {
            let why = String::from_utf8_lossy(&o.stderr);
            let why = why.lines().rfind(|l| !l.trim().is_empty()).unwrap_or("unknown");
            eprintln!("warning: Rust {toolchain} (the declared rust-version) is not installable, so the MSRV check is skipped: {why}");
            return Ok(());
        }
        Err(e) => {
            eprintln!("warning: no rustup ({e}), so the MSRV check (Rust {toolchain}) is skipped");
            return Ok(());
        }
    }
    run(Command::new("cargo")
        .arg(format!("+{toolchain}"))
        .args(["check", "--workspace", "--all-targets", "--locked"])
        .env("CARGO_TARGET_DIR", "target/msrv")
        .env_remove("RUSTC")
        .env_remove("RUSTUP_TOOLCHAIN")
        .env_remove("CARGO"))
}

fn test(extra: &[String]) -> Result<()> {
    gpu::ensure_adapter()?;
    habits()?;
    run(cargo().args(["test", "--workspace"]).args(extra))
}

fn bench(extra: &[String]) -> Result<()> {
    run(cargo().args(["bench", "--workspace"]).args(["--"]).args(extra))
}

/// `relief-fuzz` in release, run by time budget on the asset reader and the importers;
/// extra args go to it (`--seconds N`, `--seed S`, `--targets …`). Fails when it found a
/// crash (saved under `target/fuzz-crashes/`).
fn fuzz(root: &Path, extra: &[String]) -> Result<()> {
    run(cargo().args(["build", "--release", "-p", "relief-fuzz"]))?;
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target"));
    let fuzzer = root
        .join(&target)
        .join("release")
        .join(format!("relief-fuzz{}", std::env::consts::EXE_SUFFIX));
    let coverage = extra.iter().all(|a| a != "--no-libfuzzer")
        && Command::new("cargo")
            .args(["+nightly", "fuzz", "--version"])
            .env_remove("RUSTUP_TOOLCHAIN")
            .output()
            .is_ok_and(|o| o.status.success());
    let extra: Vec<String> = extra.iter().filter(|a| *a != "--no-libfuzzer").cloned().collect();
    if !coverage {
        eprintln!("(no nightly toolchain with cargo-fuzz: the coverage-free fuzzer runs instead)");
        return run(Command::new(fuzzer)
            .arg("--crashes")
            .arg(root.join(&target).join("fuzz-crashes"))
            .args(&extra));
    }
    // Coverage-guided: libFuzzer through cargo-fuzz, each target for its share of the
    // seconds, from relief-fuzz's seeds (in the pick-byte form the targets read).
    let seconds: u64 = match extra.iter().position(|a| a == "--seconds") {
        Some(i) => extra
            .get(i + 1)
            .and_then(|s| s.parse().ok())
            .context("--seconds takes a whole number")?,
        None => 60,
    };
    for name in ["asset", "obj", "gltf"] {
        let corpus = root.join(&target).join("fuzz-corpus").join(name);
        run(Command::new(&fuzzer).arg("corpus").arg(name).arg(&corpus))?;
        run(Command::new("cargo")
            .current_dir(root.join("fuzz"))
            .env_remove("RUSTUP_TOOLCHAIN")
            .args(["+nightly", "fuzz", "run", "-O", name])
            .arg(&corpus)
            .arg("--")
            .arg(format!("-max_total_time={}", (seconds / 3).max(1)))
            .arg("-rss_limit_mb=4096")
            // Leaks are no hostile-input bug (and the sanitizer counts a thread's
            // thread-local destructor list as one); the targets' checks decide.
            .arg("-detect_leaks=0"))?;
    }
    Ok(())
}

/// The release `relief` that `cargo build --release` just built, wherever the target
/// directory is (`CARGO_TARGET_DIR`, relative to the workspace root, or `target/`).
fn release_relief(root: &Path) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target"));
    root.join(target)
        .join("release")
        .join(format!("relief{}", std::env::consts::EXE_SUFFIX))
}

/// `relief eval` on the bundled models (and the models in ../shared/assets when present);
/// extra args go to `relief eval` (e.g. `--resolutions 128,256`). `--quick` (first): 512²
/// bakes, standard views, the mesh, two-pass and one-pass only, no hard cases or crossover,
/// into `out/eval-quick/` (a check that the eval runs, in about two minutes).
fn eval(root: &Path, extra: &[String]) -> Result<()> {
    let quick = extra.first().is_some_and(|a| a == "--quick");
    let extra = if quick { &extra[1..] } else { extra };
    gpu::ensure_adapter()?;
    run(cargo().args(["build", "--release", "--bin", "relief"]))?;
    let relief = release_relief(root);
    let mut models: Vec<PathBuf> = [
        "spot/spot_triangulated.obj",
        "kenney_alien/alien.glb",
        "box_textured/BoxTextured.glb",
        "box_vertex_colors/BoxVertexColors.gltf",
        "orientation_test/OrientationTest.glb",
    ]
    .iter()
    .map(|m| root.join("assets").join(m))
    .collect();
    let shared = root.join("../shared/assets");
    for m in ["spider/spider.obj", "stanford_bunny/stanford-bunny.obj"] {
        if shared.join(m).is_file() {
            models.push(shared.join(m));
        }
    }
    if quick {
        return run(Command::new(&relief)
            .arg("eval")
            .args(&models)
            .args(["--resolutions", "512", "--views", "standard", "--methods", "mesh,two-pass,one-pass"])
            .args(["--reference-supersample", "4", "--out"])
            .arg(root.join("out/eval-quick"))
            .args(extra));
    }
    run(Command::new(&relief)
        .arg("eval")
        .args(&models)
        // The ground truth anti-aliased (the mesh at 4×4 samples), so that neither the mesh
        // at one sample nor a relief drawn from a coarse level is scored against aliasing;
        // the development set; and the crossover of the bumpy-sphere family
        // (docs/results/README.md).
        .args(["--hard", "--dev", "--crossover", "--reference-supersample", "4", "--out"])
        .arg(root.join("docs/results"))
        .args(extra))
}

fn demo(root: &Path) -> Result<()> {
    gpu::ensure_adapter()?;
    run(cargo().args(["build", "--release", "--bin", "relief"]))?;
    let relief = release_relief(root);
    let out = root.join("out/demo");
    std::fs::create_dir_all(&out)?;
    // The pipeline step: build the bundled scene (what each object's views need, and why).
    let scene = root.join("assets/scene.toml");
    let build_dir = out.join("scene");
    run(Command::new(&relief).arg("build").arg(&scene).arg("--out").arg(&build_dir))?;
    let asset = build_dir.join("spot.relief");
    run(Command::new(&relief).arg("info").arg(&asset))?;
    let sheet = out.join("faces.png");
    contact_sheet(&asset, &sheet)?;
    let (renders, gif) = gpu::render_demo(&relief, &scene, &build_dir, &out)?;
    println!("asset:         {}", asset.display());
    println!("contact sheet: {}", sheet.display());
    println!("relief | mesh: {}", renders.display());
    println!("turntable:     {}", gif.display());
    Ok(())
}

/// Six rows, one per face: colour over a checkerboard (so coverage shows) and the normal
/// map (tangent normal mapped from [−1, 1] to [0, 255]) shaded by depth; then the same two
/// for each layer behind the first the face has.
fn contact_sheet(asset: &Path, out: &Path) -> Result<()> {
    let object = relief_core::read_asset(asset)?;
    let pad = 8u32;
    let cell_w = object.faces.values().map(|t| t.width).max().unwrap_or(1);
    let cell_h = object.faces.values().map(|t| t.height).max().unwrap_or(1);
    let rows = object.faces.len() as u32;
    let cols = 2 * object.faces.keys().map(|&f| object.layer_count(f)).max().unwrap_or(1);
    let (w, h) = (cols * cell_w + (cols + 1) * pad, rows * (cell_h + pad) + pad);
    let mut img = image::RgbaImage::from_pixel(w, h, image::Rgba([40, 40, 40, 255]));
    let mut cell = |col: u32, y0: u32, tex: &relief_core::ReliefTexture| {
        let x0 = pad + col * (cell_w + pad);
        for y in 0..tex.height {
            for x in 0..tex.width {
                let i = tex.index(x, y);
                let c = tex.color[i];
                let checker = if ((x / 8) + (y / 8)) % 2 == 0 { 90.0 } else { 130.0 };
                let a = c[3] as f32 / 255.0;
                let mix = |v: u8| (v as f32 * a + checker * (1.0 - a)) as u8;
                img.put_pixel(x0 + x, y0 + y, image::Rgba([mix(c[0]), mix(c[1]), mix(c[2]), 255]));
                let nd = tex.normal_depth[i];
                let px = if c[3] == 0 {
                    image::Rgba([checker as u8, checker as u8, checker as u8, 255])
                } else {
                    let shade = 1.0 - 0.6 * nd[3];
                    let m = |v: f32| ((v * 0.5 + 0.5) * 255.0 * shade) as u8;
                    image::Rgba([m(nd[0]), m(nd[1]), m(nd[2]), 255])
                };
                img.put_pixel(x0 + cell_w + pad + x, y0 + y, px);
            }
        }
    };
    for (row, (face, tex)) in object.faces.iter().enumerate() {
        let y0 = pad + row as u32 * (cell_h + pad);
        cell(0, y0, tex);
        for (k, layer) in object.layers.get(face).into_iter().flatten().enumerate() {
            cell(2 * (k as u32 + 1), y0, layer);
        }
    }
    img.save(out).with_context(|| format!("writing {}", out.display()))?;
    Ok(())
}
