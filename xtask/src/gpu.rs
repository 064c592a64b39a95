//! GPU set-up for `cargo xtask test` and `demo`, and the demo's rendering steps.
//!
//! [`ensure_adapter`] makes sure a Vulkan driver is present without linking wgpu (xtask
//! stays quick to build): it looks for a Vulkan ICD manifest and the loader
//! (`libvulkan.so.1`). When either is missing on Linux it installs Mesa's software driver
//! (lavapipe) itself if it runs as root with apt-get, saying so; otherwise it prints the
//! exact command and fails. It also gives child processes a private `XDG_RUNTIME_DIR`, which
//! silences Mesa's "XDG_RUNTIME_DIR is invalid" warning.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};

const PACKAGES: [&str; 2] = ["mesa-vulkan-drivers", "libvulkan1"];
const ICD_DIRS: [&str; 4] = [
    "/usr/share/vulkan/icd.d",
    "/etc/vulkan/icd.d",
    "/usr/local/share/vulkan/icd.d",
    "/usr/lib/x86_64-linux-gnu/vulkan/icd.d",
];

/// Vulkan ICD manifests found on this machine.
fn icd_files() -> Vec<PathBuf> {
    let mut found = Vec::new();
    for var in ["VK_DRIVER_FILES", "VK_ICD_FILENAMES"] {
        if let Some(v) = std::env::var_os(var) {
            found.extend(std::env::split_paths(&v).filter(|p| p.is_file()));
        }
    }
    for dir in ICD_DIRS {
        if let Ok(entries) = std::fs::read_dir(dir) {
            found.extend(
                entries
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|e| e == "json")),
            );
        }
    }
    found
}

fn has_vulkan_loader() -> bool {
    if let Ok(out) = Command::new("ldconfig").arg("-p").output() {
        if String::from_utf8_lossy(&out.stdout).contains("libvulkan.so.1") {
            return true;
        }
    }
    [
        "/usr/lib/x86_64-linux-gnu/libvulkan.so.1",
        "/usr/lib/aarch64-linux-gnu/libvulkan.so.1",
        "/usr/lib64/libvulkan.so.1",
        "/usr/lib/libvulkan.so.1",
    ]
    .iter()
    .any(|p| Path::new(p).exists())
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

fn has_apt() -> bool {
    Command::new("apt-get")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn adapter_present() -> bool {
    !icd_files().is_empty() && has_vulkan_loader()
}

/// Make sure rendering can find an adapter (see the module docs).
pub fn ensure_adapter() -> Result<()> {
    set_runtime_dir();
    if !cfg!(target_os = "linux") || std::env::var("WGPU_BACKEND").is_ok_and(|b| b.eq_ignore_ascii_case("gl")) {
        return Ok(());
    }
    if adapter_present() {
        return Ok(());
    }
    let install = format!("apt-get install -y {}", PACKAGES.join(" "));
    if is_root() && has_apt() {
        eprintln!("xtask: no Vulkan driver found; installing Mesa's software Vulkan driver (lavapipe):");
        for args in [vec!["update"], ["install", "-y"].into_iter().chain(PACKAGES).collect()] {
            eprintln!("+ apt-get {}", args.join(" "));
            let status = Command::new("apt-get")
                .args(&args)
                .env("DEBIAN_FRONTEND", "noninteractive")
                .status()
                .context("running apt-get")?;
            if !status.success() {
                bail!(
                    "`apt-get {}` failed with {status}; run `apt-get update && {install}` yourself",
                    args.join(" ")
                );
            }
        }
        if !adapter_present() {
            bail!(
                "installed {} but still found no Vulkan driver (looked in {})",
                PACKAGES.join(" "),
                ICD_DIRS.join(", ")
            );
        }
        return Ok(());
    }
    eprintln!(
        "xtask: no graphics adapter: no Vulkan driver (ICD in {}) or no Vulkan loader (libvulkan.so.1).",
        ICD_DIRS[0]
    );
    eprintln!("On a machine without a GPU, install Mesa's software Vulkan driver. On Debian or Ubuntu run:");
    eprintln!();
    eprintln!("    sudo apt-get update && sudo {install}");
    eprintln!();
    bail!("no graphics adapter; install {} and rerun", PACKAGES.join(" "));
}

/// A private, valid XDG_RUNTIME_DIR for child processes unless one is set and usable.
fn set_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).is_dir()) {
        return;
    }
    let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
    let dir = std::env::temp_dir().join(format!("relief-xdg-{user}"));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        // Single-threaded at this point: nothing else reads the environment concurrently.
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

fn run(cmd: &mut Command) -> Result<std::process::Output> {
    eprintln!("+ {cmd:?}");
    let out = cmd.output().with_context(|| format!("running {cmd:?}"))?;
    if !out.status.success() {
        bail!("{cmd:?} failed with {}:\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    }
    Ok(out)
}

/// The pre-warp variant the demo draws: the most accurate CPU variant (docs/results).
const DEMO_VARIANT: &str = "one-pass";

/// Composite an RGBA render (alpha = coverage) over a flat grey.
fn over_grey(img: &image::RgbaImage) -> image::RgbaImage {
    let mut out = img.clone();
    for p in out.pixels_mut() {
        let a = p[3] as f32 / 255.0;
        for k in 0..3 {
            p[k] = (p[k] as f32 * a + 48.0 * (1.0 - a)).round() as u8;
        }
        p[3] = 255;
    }
    out
}

/// Render the built scene and its meshes side by side from each of the scene's views into a
/// contact sheet, and a turntable GIF of the relief scene; returns (sheet, gif).
pub fn render_demo(relief: &Path, scene: &Path, build_dir: &Path, out: &Path) -> Result<(PathBuf, PathBuf)> {
    let views = ["orbit", "hero start", "hero end"];
    let (w, h) = (640u32, 360u32);
    let pad = 8u32;
    let mut sheet = image::RgbaImage::from_pixel(
        2 * w + 3 * pad,
        views.len() as u32 * (h + pad) + pad,
        image::Rgba([24, 24, 24, 255]),
    );
    let scene_args = |cmd: &mut Command| {
        cmd.arg("render")
            .arg("--scene")
            .arg(scene)
            .arg("--build-dir")
            .arg(build_dir)
            .args(["--variant", DEMO_VARIANT]);
    };
    println!("view          relief vs mesh: PSNR (dB)   coverage IoU   relief frame (ms)   mesh frame (ms)");
    for (i, name) in views.iter().enumerate() {
        let png = out.join(format!("view{i}.png"));
        let mut cmd = Command::new(relief);
        scene_args(&mut cmd);
        cmd.args(["--view", name, "--meshes", "--supersample", "2", "--json", "-o"])
            .arg(&png);
        let o = run(&mut cmd)?;
        let report: serde_json::Value = serde_json::from_slice(&o.stdout).context("reading the render report")?;
        let m = &report["mesh"];
        println!(
            "{name:<12}  {:>26}   {:>12.4}   {:>17.1}   {:>15.1}",
            // A number to two decimals, or "inf" (identical images) as the report writes it.
            m["psnr_db"]
                .as_f64()
                .map_or_else(|| m["psnr_db"].to_string(), |p| format!("{p:.2}")),
            m["coverage_iou"].as_f64().unwrap_or(0.0),
            report["timings"]["frame_ms"].as_f64().unwrap_or(0.0),
            m["timings"]["frame_ms"].as_f64().unwrap_or(0.0)
        );
        let y = pad + i as u32 * (h + pad);
        for (k, path) in [png.clone(), png.with_file_name(format!("view{i}.mesh.png"))].iter().enumerate() {
            let img = image::open(path).with_context(|| format!("reading {}", path.display()))?.to_rgba8();
            image::imageops::overlay(&mut sheet, &over_grey(&img), (pad + k as u32 * (w + pad)) as i64, y as i64);
        }
    }
    let sheet_path = out.join("contact_sheet.png");
    sheet
        .save(&sheet_path)
        .with_context(|| format!("writing {}", sheet_path.display()))?;

    // Turntable of the relief scene, around its centre.
    let frames = 24;
    let gif_path = out.join("turntable.gif");
    let file = std::fs::File::create(&gif_path).with_context(|| format!("writing {}", gif_path.display()))?;
    let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(file, 10);
    encoder.set_repeat(image::codecs::gif::Repeat::Infinite)?;
    let frame_dir = out.join("turntable");
    std::fs::create_dir_all(&frame_dir)?;
    for i in 0..frames {
        let az = 360.0 * i as f32 / frames as f32;
        let png = frame_dir.join(format!("{i:03}.png"));
        let mut cmd = Command::new(relief);
        scene_args(&mut cmd);
        cmd.arg(format!("--orbit={az},25,5.5"))
            .args(["--target", "0,0,0", "--size", "320x180", "--supersample", "2", "-o"])
            .arg(&png);
        run(&mut cmd)?;
        let img = over_grey(&image::open(&png)?.to_rgba8());
        encoder.encode_frame(image::Frame::from_parts(img, 0, 0, image::Delay::from_numer_denom_ms(80, 1)))?;
    }
    Ok((sheet_path, gif_path))
}
