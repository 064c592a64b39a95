//! `relief render`: a still of a relief asset (and optionally of the source mesh with the
//! same camera), with a JSON report of the camera, timings and adapter.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::Args;
use relief_render::glam::{DMat4, DVec3};
use relief_render::{
    memory, metrics, output, parse_vec3, Bounds, Camera, FrameReport, FrameSpec, Gpu, Light, Lod, Material, RayMarch, Renderer, Schedule,
    Search, Target, Variant,
};
use serde_json::json;

use crate::size_arg::parse_size;

#[derive(Args)]
pub struct RenderArgs {
    /// The relief asset directory (NAME.relief).
    #[arg(required_unless_present = "scene", conflicts_with = "scene")]
    asset: Option<PathBuf>,
    /// Render every object of a scene file as `relief build` left it in --build-dir,
    /// each placed by its transform, instead of one asset.
    #[arg(long, conflicts_with_all = ["mesh"])]
    scene: Option<PathBuf>,
    /// With --scene: where the built assets are (relief build's --out).
    #[arg(long, default_value = "relief-build", requires = "scene")]
    build_dir: PathBuf,
    /// With --scene: look from a view region (the middle of its angles, its nearest
    /// distance) or camera keyframe of the scene, by name; its size and field of view
    /// replace --size and --fov.
    #[arg(long, requires = "scene", conflicts_with_all = ["eye", "orbit"])]
    view: Option<String>,
    /// With --scene: also render every object's model directly into OUT.mesh.png.
    #[arg(long, requires = "scene")]
    meshes: bool,
    /// Eye position X,Y,Z in object space (exclusive with --orbit).
    #[arg(long, value_parser = parse_vec, conflicts_with = "orbit", allow_hyphen_values = true)]
    eye: Option<DVec3>,
    /// Orbit camera AZIMUTH,ELEVATION[,DISTANCE] in degrees (azimuth from +z toward +x,
    /// elevation up from the xz-plane); the distance defaults to framing the box.
    #[arg(long, value_parser = parse_orbit, allow_hyphen_values = true)]
    orbit: Option<(f64, f64, Option<f64>)>,
    /// Point looked at, X,Y,Z (default: the box centre).
    #[arg(long, value_parser = parse_vec, allow_hyphen_values = true)]
    target: Option<DVec3>,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 40.0, value_parser = parse_fov, allow_negative_numbers = true)]
    fov: f64,
    /// A light: dir:X,Y,Z[:R,G,B] (direction toward the light) or point:X,Y,Z[:R,G,B]
    /// (position); repeat for up to four. Default: a white key light above-left of the eye.
    #[arg(long, value_parser = parse_light, allow_hyphen_values = true)]
    light: Vec<Light>,
    /// Blinn-Phong material ka,kd,ks,shininess.
    #[arg(long, value_parser = parse_material, default_value = "0.15,0.85,0.2,32")]
    material: Material,
    /// How the relief is drawn: a CPU pre-warp variant (two-pass, asymmetric, compensated,
    /// one-pass, reference), gpu (the one-pass warp on the GPU), or raymarch (GPU per-pixel
    /// relief mapping of the baked faces). Default: gpu on a hardware adapter, else one-pass,
    /// the most accurate CPU variant by the eval (docs/results).
    #[arg(long, value_parser = parse_method)]
    variant: Option<RenderMethod>,
    /// With --variant raymarch: N equal linear search steps through the box per ray (default
    /// 32), or `texel`: steps of at most a texel, taken only where the ray can meet the
    /// surface (thin parts are not stepped over; docs/render.md).
    #[arg(long, value_name = "N|texel", value_parser = parse_search)]
    steps: Option<Search>,
    /// With --variant raymarch: binary refinement steps after the linear search.
    #[arg(long, value_name = "M")]
    binary_steps: Option<u32>,
    /// Level of detail of the relief faces: auto (per face and frame, the coarsest level
    /// whose texels' diagonal spans at most one pixel) or a level number (0: the bake's own texels;
    /// each level halves them per axis).
    #[arg(long, default_value = "auto")]
    lod: String,
    /// With --lod auto: levels added to the automatic choice (negative: finer, positive:
    /// coarser).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    lod_bias: f64,
    /// Reuse a face's warped image in the next frames while the eye has moved so little that
    /// no point of the relief moves more than PX pixels (0: warp every frame).
    #[arg(long, value_name = "PX", default_value_t = 0.5)]
    reuse_tolerance: f64,
    /// Output size WxH in pixels.
    #[arg(long, value_parser = parse_size, default_value = "512x512")]
    size: (u32, u32),
    /// Samples per pixel along each axis: 2 draws 2×2 samples per pixel and averages them
    /// (anti-aliased edges, 4× the fill cost). The mesh render gets the same.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=4))]
    supersample: u32,
    /// Also render this model (OBJ/glTF) directly with the same camera into OUT.mesh.png.
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Base-colour texture for the --mesh model when its files name none (default: the texture the asset was baked with).
    #[arg(long, requires = "mesh")]
    mesh_texture: Option<PathBuf>,
    /// Write world-space normal (RGB) and eye depth (A) as a float EXR (and OUT.mesh.exr
    /// beside it with --mesh).
    #[arg(long)]
    gbuffer: Option<PathBuf>,
    /// Opaque background colour R,G,B (linear, 0 to 1) instead of transparency.
    #[arg(long, value_parser = parse_vec, allow_hyphen_values = true)]
    background: Option<DVec3>,
    /// Output PNG (alpha = coverage).
    #[arg(short, long)]
    output: PathBuf,
    /// Also time N frames of a turntable around the target, sequential and overlapped,
    /// with a static and a moving eye; medians go to the report.
    #[arg(long, value_name = "N")]
    bench: Option<usize>,
    /// Print a machine-readable JSON report on stdout.
    #[arg(long)]
    json: bool,
    /// Refuse renders estimated to need more memory than this many MiB (the target at
    /// its samples, the relief textures and the meshes).
    #[arg(long, default_value_t = relief_core::DEFAULT_MEMORY_CAP >> 20)]
    max_memory_mib: u64,
}

/// `Err` with the one-line refusal when `needed` bytes exceed the `--max-memory-mib` cap.
pub(crate) fn check_memory(what: &str, needed: u64, cap_mib: u64) -> Result<()> {
    match relief_core::over_cap(what, needed, cap_mib.saturating_mul(1 << 20)) {
        Some(message) => bail!("{message} (--max-memory-mib raises the cap)"),
        None => Ok(()),
    }
}

/// A vertical field of view in degrees: finite, strictly between 0 and 180.
pub(crate) fn parse_fov(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(f) if f > 0.0 && f < 180.0 => Ok(f),
        _ => Err(format!("expected degrees strictly between 0 and 180, got `{s}`")),
    }
}

fn parse_vec(s: &str) -> Result<DVec3, String> {
    parse_vec3(s).ok_or_else(|| format!("expected X,Y,Z (three finite numbers), got `{s}`"))
}

fn parse_orbit(s: &str) -> Result<(f64, f64, Option<f64>), String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("expected AZIMUTH,ELEVATION[,DISTANCE], got `{s}`"))?;
    match v[..] {
        [a, e] if a.is_finite() && e.is_finite() => Ok((a, e, None)),
        [a, e, d] if a.is_finite() && e.is_finite() && d.is_finite() && d > 0.0 => Ok((a, e, Some(d))),
        _ => Err(format!("expected AZIMUTH,ELEVATION[,DISTANCE] with a positive distance, got `{s}`")),
    }
}

fn parse_light(s: &str) -> Result<Light, String> {
    s.parse()
}

fn parse_material(s: &str) -> Result<Material, String> {
    s.parse()
}

/// A pre-warp variant or the GPU ray-march.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RenderMethod {
    Warp(Variant),
    RayMarch,
}

impl RenderMethod {
    fn name(self) -> &'static str {
        match self {
            RenderMethod::Warp(v) => v.name(),
            RenderMethod::RayMarch => "raymarch",
        }
    }
}

/// `--steps`: a linear step count, or `texel`.
fn parse_search(s: &str) -> Result<Search, String> {
    if s == "texel" {
        return Ok(Search::Texels);
    }
    s.parse::<u32>()
        .map(Search::Steps)
        .map_err(|_| format!("`{s}`: expected a number of linear steps or `texel`"))
}

fn parse_method(s: &str) -> Result<RenderMethod, String> {
    if s == "raymarch" {
        return Ok(RenderMethod::RayMarch);
    }
    s.parse::<Variant>().map(RenderMethod::Warp).map_err(|_| {
        format!("unknown variant `{s}` (expected one of: two-pass, asymmetric, compensated, one-pass, reference, gpu, raymarch)")
    })
}

/// A command-line usage error: one line, exit code 2 (like clap's own).
fn usage_error(message: &str) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::from(2)
}

/// `out.png` -> `out.mesh.png`.
fn sibling(path: &Path, infix: &str) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    let ext = path
        .extension()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "png".into());
    path.with_file_name(format!("{stem}.{infix}.{ext}"))
}

fn ms(s: f64) -> f64 {
    (s * 1e6).round() / 1e3
}

fn timings_json(r: &FrameReport) -> serde_json::Value {
    let t = r.timings;
    json!({ "warp_ms": ms(t.warp_s), "upload_ms": ms(t.upload_s), "draw_ms": ms(t.draw_s), "frame_ms": ms(t.frame_s) })
}

pub fn run(args: RenderArgs) -> Result<ExitCode> {
    let scene = match &args.scene {
        Some(path) => Some(relief_scene::load(path)?),
        None => None,
    };
    let named_view = match (&scene, &args.view) {
        (Some(s), Some(name)) => Some(crate::scene_arg::view(s, name)?),
        _ => None,
    };
    let (width, height) = named_view.map_or(args.size, |v| v.3);
    let fov = named_view.map_or(args.fov, |v| v.2);
    let target_bytes = memory::target_bytes(width, height, args.gbuffer.is_some(), args.supersample);
    let samples = format!("{width}x{height} at {0}×{0} samples per pixel", args.supersample);
    check_memory(&format!("a target of {samples}"), target_bytes, args.max_memory_mib)?;
    let raymarch = match args.variant {
        Some(RenderMethod::RayMarch) => {
            let m = RayMarch {
                search: args.steps.unwrap_or(RayMarch::default().search),
                binary_steps: args.binary_steps.unwrap_or(RayMarch::DEFAULT_BINARY_STEPS),
            };
            if let Err(e) = m.check() {
                return Ok(usage_error(&format!("--steps/--binary-steps: {e}")));
            }
            Some(m)
        }
        _ => {
            if args.steps.is_some() || args.binary_steps.is_some() {
                return Ok(usage_error("--steps and --binary-steps apply to --variant raymarch only"));
            }
            None
        }
    };
    let lod = match Lod::parse(&args.lod, args.lod_bias) {
        Ok(l) => l,
        Err(e) => return Ok(usage_error(&format!("--lod/--lod-bias: {e}"))),
    };
    if !(args.reuse_tolerance >= 0.0 && args.reuse_tolerance.is_finite()) {
        return Ok(usage_error(&format!(
            "--reuse-tolerance {}: expected a finite number of pixels, 0 or more",
            args.reuse_tolerance
        )));
    }
    // The objects: one asset (and its --mesh) or a built scene's.
    let source = args
        .scene
        .clone()
        .or(args.asset.clone())
        .expect("clap requires an asset or --scene");
    let placed = match &scene {
        Some(s) => crate::scene_arg::load(s, &args.build_dir, args.meshes)?,
        None => {
            let asset = args.asset.clone().expect("clap requires an asset or --scene");
            let relief = Arc::new(relief_core::read_asset(&asset)?);
            let mesh = match &args.mesh {
                Some(path) => Some(crate::mesh_arg::load(path, args.mesh_texture.as_deref(), &asset, &relief)?),
                None => None,
            };
            vec![crate::scene_arg::Placed {
                name: asset.display().to_string(),
                relief,
                mesh,
                model: DMat4::IDENTITY,
            }]
        }
    };
    if let Lod::Level(k) = lod {
        for p in &placed {
            let most = p.relief.bases().map(|(f, l, _)| p.relief.level_count(f, l)).max().unwrap_or(1);
            if k >= most {
                bail!("{}: --lod {k}: the asset's faces have levels 0 to {}", p.name, most - 1);
            }
        }
    }
    let with_mesh = placed.iter().any(|p| p.mesh.is_some());
    let objects: u64 = placed
        .iter()
        .map(|p| memory::relief_bytes(&p.relief) + p.mesh.as_ref().map_or(0, memory::mesh_bytes))
        .sum();
    check_memory(
        &format!("rendering {source} at {samples}", source = source.display()),
        target_bytes + objects,
        args.max_memory_mib,
    )?;
    let gpu = Gpu::headless()?;
    let method = args.variant.unwrap_or(RenderMethod::Warp(gpu.default_variant()));
    let target = Target::supersampled(&gpu, width, height, args.gbuffer.is_some(), args.supersample)?;
    let mut renderer = Renderer::new(&gpu);
    for p in &placed {
        renderer.add_relief(p.relief.clone(), p.model)?;
        if let Some(m) = &p.mesh {
            renderer.add_mesh(m, p.model);
        }
    }
    let relief_bounds = renderer.relief_bounds().context("empty scene")?;
    let scene_bounds = renderer.bounds().unwrap_or(relief_bounds);
    let look_at = named_view.map(|v| v.1).or(args.target).unwrap_or(relief_bounds.centre);
    let aspect = width as f64 / height as f64;
    if !(fov > 0.0 && fov < 180.0) {
        bail!("the view's field of view {fov}° is not between 0 and 180 degrees");
    }
    let (az, el, dist) = args.orbit.unwrap_or((30.0, 20.0, None));
    let frame_radius = Bounds {
        centre: relief_bounds.centre,
        radius: relief_bounds.radius,
    };
    let camera = match named_view.map(|v| v.0).or(args.eye) {
        Some(eye) => {
            if eye == look_at {
                bail!("--eye equals the target {look_at:?}; the camera needs a direction");
            }
            Camera::look_at(eye, look_at, fov, scene_bounds)
        }
        None => {
            let mut c = Camera::orbit(look_at, az, el, dist, fov, aspect, frame_radius);
            c.fit_clip(scene_bounds);
            c
        }
    };
    let mut spec = FrameSpec::new(camera);
    if !args.light.is_empty() {
        spec.lights = args.light.clone();
    }
    spec.material = args.material;
    if let RenderMethod::Warp(v) = method {
        spec.variant = v;
    }
    spec.raymarch = raymarch;
    spec.lod = lod;
    spec.reuse_tolerance_px = args.reuse_tolerance;
    spec.background = match args.background {
        Some(c) => [c.x, c.y, c.z, 1.0],
        None => [0.0; 4],
    };
    spec.draw_meshes = false;
    // The first frame compiles the pipelines (the software rasterizer JITs its shaders):
    // report the second, warped afresh (from the same eye it would reuse the first's images).
    let mut fresh = spec.clone();
    fresh.reuse_tolerance_px = 0.0;
    renderer.render(&target, &fresh)?;
    let relief_report = renderer.render(&target, &fresh)?;
    for w in &relief_report.warnings {
        eprintln!("warning: {w}");
    }
    let relief_img = target.read_color(&gpu)?;
    output::write_png(&args.output, &relief_img)?;
    let mut outputs = vec![args.output.clone()];
    if let Some(g) = &args.gbuffer {
        let texels = target.read_gbuffer(&gpu)?.unwrap_or_default();
        output::write_gbuffer_exr(g, width, height, &texels)?;
        outputs.push(g.clone());
    }
    let mut mesh_json = serde_json::Value::Null;
    if with_mesh {
        let mut ms_spec = spec.clone();
        ms_spec.draw_meshes = true;
        ms_spec.draw_reliefs = false;
        renderer.render(&target, &ms_spec)?;
        let report = renderer.render(&target, &ms_spec)?;
        let img = target.read_color(&gpu)?;
        let path = sibling(&args.output, "mesh");
        output::write_png(&path, &img)?;
        outputs.push(path.clone());
        if let Some(g) = &args.gbuffer {
            let texels = target.read_gbuffer(&gpu)?.unwrap_or_default();
            let gp = sibling(g, "mesh");
            output::write_gbuffer_exr(&gp, width, height, &texels)?;
            outputs.push(gp);
        }
        let cmp = metrics::compare(&relief_img, &img);
        mesh_json = json!({
            "output": path, "triangles": report.mesh_triangles, "timings": timings_json(&report),
            "psnr_db": if cmp.psnr_db.is_finite() { json!(cmp.psnr_db) } else { json!("inf") },
            "coverage_iou": cmp.coverage_iou,
        });
    }
    let bench = match args.bench {
        Some(n) if n > 0 => Some(bench(&mut renderer, &target, &spec, n, with_mesh)?),
        Some(_) => bail!("--bench needs at least one frame"),
        None => None,
    };
    let report = json!({
        "asset": source,
        "adapter": gpu.summary,
        "size": [width, height],
        "variant": method.name(),
        "raymarch": raymarch,
        "camera": {
            "eye": camera.eye, "target": camera.target, "up": camera.up, "fov_y_deg": camera.fov_y_deg,
            "near": camera.near, "far": camera.far,
            "view": camera.view().to_cols_array(), "projection": camera.projection(aspect).to_cols_array(),
            "matrix_layout": "column-major, right-handed, clip depth 0..1",
        },
        "lights": spec.lights,
        "material": spec.material,
        "faces_drawn": relief_report.faces_drawn,
        "lod": spec.lod,
        "lod_range": relief_report.lod_range,
        "timings": timings_json(&relief_report),
        "mesh": mesh_json,
        "bench": bench,
        "warnings": relief_report.warnings,
        "outputs": outputs,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let t = relief_report.timings;
        println!(
            "{}: {} faces (levels {}-{}), {}x{}, variant {}, {:.2} ms (warp {:.2}, upload {:.2}, draw {:.2}) on {}",
            args.output.display(),
            relief_report.faces_drawn,
            relief_report.lod_range[0],
            relief_report.lod_range[1],
            width,
            height,
            match raymarch {
                Some(m) => format!("raymarch ({m})"),
                None => method.name().to_string(),
            },
            t.frame_s * 1e3,
            t.warp_s * 1e3,
            t.upload_s * 1e3,
            t.draw_s * 1e3,
            gpu.summary
        );
        if !mesh_json.is_null() {
            println!(
                "{}: mesh, PSNR {} dB, coverage IoU {:.4}",
                mesh_json["output"].as_str().unwrap_or(""),
                // Two decimals, or "inf" for identical images, as the JSON report writes it.
                mesh_json["psnr_db"]
                    .as_f64()
                    .map_or_else(|| "inf".to_string(), |p| format!("{p:.2}")),
                mesh_json["coverage_iou"].as_f64().unwrap_or(0.0)
            );
        }
        if let Some(b) = &report.get("bench").filter(|b| !b.is_null()) {
            println!("{}", serde_json::to_string_pretty(b)?);
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn summary(reports: &[FrameReport]) -> serde_json::Value {
    let m = |f: &dyn Fn(&FrameReport) -> f64| ms(relief_core::median(&mut reports.iter().map(f).collect::<Vec<_>>()));
    let warped: usize = reports.iter().map(|r| r.faces_warped).sum();
    json!({
        "frames": reports.len(),
        "warp_ms": m(&|r| r.timings.warp_s), "upload_ms": m(&|r| r.timings.upload_s),
        "draw_ms": m(&|r| r.timings.draw_s), "frame_ms": m(&|r| r.timings.frame_s),
        "faces_warped_per_frame": warped as f64 / reports.len().max(1) as f64,
    })
}

/// `spec` with its eye turned by `angle` (radians) about the vertical through its target, at
/// the same height and distance: one frame of a turntable.
fn turned(spec: &FrameSpec, angle: f64) -> FrameSpec {
    let cam = spec.camera;
    let offset = cam.eye - cam.target;
    let radius = DVec3::new(offset.x, 0.0, offset.z).length();
    let a = offset.x.atan2(offset.z) + angle;
    let mut s = spec.clone();
    s.camera.eye = cam.target + DVec3::new(radius * a.sin(), offset.y, radius * a.cos());
    s
}

/// A slow drift: `n` frames along the turntable, 0.02° apart, rendered with the spec's reuse
/// tolerance and without reuse; the warps per frame and how far the reused frames are from
/// the fresh ones (PSNR over the common pixels and coverage IoU, worst frame).
fn reuse_drift(renderer: &mut Renderer, target: &Target, spec: &FrameSpec, n: usize) -> Result<serde_json::Value> {
    let path = |tolerance: f64| -> Vec<FrameSpec> {
        (0..n)
            .map(|i| {
                let mut s = turned(spec, (0.02 * i as f64).to_radians());
                s.reuse_tolerance_px = tolerance;
                s
            })
            .collect()
    };
    let mut images = [Vec::new(), Vec::new()];
    let mut reports = [Vec::new(), Vec::new()];
    for (k, tolerance) in [spec.reuse_tolerance_px, 0.0].into_iter().enumerate() {
        let gpu = renderer.gpu().clone();
        let imgs = &mut images[k];
        reports[k] = renderer.render_path(target, &path(tolerance), Schedule::Sequential, |_, _| {
            imgs.push(target.read_color(&gpu));
        })?;
    }
    let (mut worst_psnr, mut worst_iou) = (f64::INFINITY, 1.0f64);
    for (a, b) in images[0].iter().zip(&images[1]) {
        let (a, b) = (
            a.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?,
            b.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?,
        );
        let c = metrics::compare(a, b);
        worst_psnr = worst_psnr.min(c.psnr_db);
        worst_iou = worst_iou.min(c.coverage_iou);
    }
    Ok(json!({
        "step_deg": 0.02, "tolerance_px": spec.reuse_tolerance_px,
        "with_reuse": summary(&reports[0]), "without": summary(&reports[1]),
        "worst_psnr_db_vs_fresh": if worst_psnr.is_finite() { json!(worst_psnr) } else { json!("inf") },
        "worst_coverage_iou_vs_fresh": worst_iou,
    }))
}

/// Time `n` frames with a static eye and along a turntable, both schedules; plus the mesh.
fn bench(renderer: &mut Renderer, target: &Target, spec: &FrameSpec, n: usize, with_mesh: bool) -> Result<serde_json::Value> {
    let moving: Vec<FrameSpec> = (0..n).map(|i| turned(spec, std::f64::consts::TAU * i as f64 / n as f64)).collect();
    let still: Vec<FrameSpec> = vec![spec.clone(); n];
    // Warm up (pipelines, first-use allocations).
    renderer.render_path(target, &moving[..n.min(3)], Schedule::Sequential, |_, _| {})?;
    let mut out = serde_json::Map::new();
    for (name, path) in [("static", &still), ("moving", &moving)] {
        let seq = renderer.render_path(target, path, Schedule::Sequential, |_, _| {})?;
        let ovl = renderer.render_path(target, path, Schedule::Overlapped, |_, _| {})?;
        let (s, o) = (summary(&seq), summary(&ovl));
        let (sf, of) = (s["frame_ms"].as_f64().unwrap_or(0.0), o["frame_ms"].as_f64().unwrap_or(0.0));
        let ideal = s["warp_ms"]
            .as_f64()
            .unwrap_or(0.0)
            .max(s["upload_ms"].as_f64().unwrap_or(0.0) + s["draw_ms"].as_f64().unwrap_or(0.0));
        out.insert(
            name.into(),
            json!({
                "sequential": s, "overlapped": o,
                "gain_percent": if of > 0.0 { (sf / of - 1.0) * 100.0 } else { 0.0 },
                "ideal_frame_ms": ideal,
                "efficiency_vs_ideal": if of > 0.0 { ideal / of } else { 0.0 },
            }),
        );
    }
    out.insert("reuse".into(), reuse_drift(renderer, target, spec, n)?);
    if with_mesh {
        let meshes: Vec<FrameSpec> = moving
            .iter()
            .map(|s| {
                let mut s = s.clone();
                s.draw_meshes = true;
                s.draw_reliefs = false;
                s
            })
            .collect();
        let r = renderer.render_path(target, &meshes, Schedule::Sequential, |_, _| {})?;
        out.insert(
            "mesh".into(),
            json!({ "triangles": renderer.mesh_triangles(), "frame": summary(&r) }),
        );
    }
    Ok(serde_json::Value::Object(out))
}
