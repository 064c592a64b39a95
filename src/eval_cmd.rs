//! `relief eval`: accuracy and speed of every method against the mesh over a fixed view set
//! (docs/results/README.md), written as CSV, Markdown, JSON and PNG plots.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use relief_eval::crossover::{self, Crossover, CrossoverConfig, FamilyPoint};
use relief_eval::eval::{renders_per_model, Config, Method, ModelInput, Progress, Row, ViewRecord};
use relief_eval::plots::{self, SpeedPoint};
use relief_eval::report::{self, Summary};
use relief_eval::{hard, views, ViewClass, ViewSet};
use relief_render::Gpu;
use serde_json::json;

use crate::size_arg::parse_size;

#[derive(Args)]
pub struct EvalArgs {
    /// Models (OBJ, glTF, GLB). An OBJ gets the one `*texture*.png` beside it (if exactly one) for materials naming no texture.
    models: Vec<PathBuf>,
    /// Bake resolutions (texels along the box's longest side), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "128,256,512")]
    resolutions: Vec<u32>,
    /// View set: standard (26 directions × 3 distances: near, far, distant), grazing
    /// (80°–89°) or all.
    #[arg(long, default_value = "all")]
    views: ViewSet,
    /// Output size WxH in pixels.
    #[arg(long, value_parser = parse_size, default_value = "512x512")]
    size: (u32, u32),
    /// Timed frames per view and method (one untimed warm-up frame per method first).
    #[arg(long, default_value_t = 1)]
    repeats: usize,
    /// Methods, comma-separated: mesh, the pre-warp variants two-pass, asymmetric, compensated, one-pass, gpu (the one-pass warp on the GPU; a default on a hardware adapter only), and the GPU ray-march raymarch-N (N equal linear steps, 1 to 4096) or raymarch-texel (steps of a texel where the ray can meet the surface); raymarch = raymarch-32. The ray-march is drawn at the greatest of --resolutions only. Default: mesh, two-pass, one-pass, raymarch-32 (and gpu on a hardware adapter), the ray-march on the standard views only; asymmetric and compensated, and the ray-march on grazing views, only when named.
    #[arg(long, value_delimiter = ',', value_parser = parse_method)]
    methods: Vec<Method>,
    /// Depth layers baked per face, as `relief bake --layers`: auto (its default: up to 8,
    /// each behind the first over 0.1 % of its face, from the fifth on of surface an eye
    /// outside sees and no other face samples) or a count from 1 to 8.
    #[arg(long, default_value = "auto", value_parser = relief_bake::parse_layers)]
    layers: (u32, f64),
    /// Samples per output pixel along each axis (2: 2×2 supersampling, anti-aliased edges),
    /// the same for the mesh and every method.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=4))]
    supersample: u32,
    /// Samples per pixel along each axis of the ground truth (the mesh), when it should be
    /// finer than --supersample: 4 compares every method, the mesh at --supersample
    /// included, with an anti-aliased image of the mesh (default: as --supersample).
    /// Normals and depths are still compared with the mesh's at --supersample.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=8))]
    reference_supersample: Option<u32>,
    /// Level of detail of the relief faces for the pre-warp methods: auto (per face and
    /// frame, the coarsest level whose texels' diagonal spans at most one pixel) or a level number.
    #[arg(long, default_value = "auto")]
    lod: String,
    /// With --lod auto: levels added to the automatic choice (negative: finer).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    lod_bias: f64,
    /// Also measure the crossover: per view class, the triangle count above which the
    /// one-pass relief (auto level of detail, the cheapest bias meeting 30 dB over the common
    /// pixels against the mesh at 4×4 samples) draws faster than the mesh, on the bumpy
    /// sphere at 5k to 1M triangles (crossover.csv, crossover.png).
    #[arg(long)]
    crossover: bool,
    /// Also run the hard cases (generated shapes, extreme views) at the lowest resolution.
    #[arg(long)]
    hard: bool,
    /// Also run the development set (generated models with depth complexity: thin parts,
    /// lattices, nested shells, open sheets, alpha; `relief_mesh::devset`) at the highest
    /// resolution and the standard views, reported apart (dev_set.csv, contact_dev-*.png).
    #[arg(long)]
    dev: bool,
    /// Measure the assets `relief build` made for this scene file from the scene's own
    /// views, and say whether each object meets its target (scene.csv); no models needed.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// With --scene: where the built assets are (relief build's --out).
    #[arg(long, default_value = "relief-build")]
    build_dir: PathBuf,
    /// With --scene: degrees between the sampled eyes of a view region.
    #[arg(long, default_value_t = 45.0)]
    scene_step: f64,
    /// Output directory (created if missing).
    #[arg(long, default_value = "relief-eval")]
    out: PathBuf,
    /// Print the rows as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Refuse an eval whose plan for any model (targets, mesh, every resolution's relief and
    /// warped textures, the largest bake) is estimated above this many MiB. The plan bounds
    /// every face at the most layers a bake may keep (8 with auto), so it runs well above
    /// what an eval holds (a 512² Stanford bunny plans 4.3 GiB, holds under 2.1).
    #[arg(long, default_value_t = 2 * (relief_core::DEFAULT_MEMORY_CAP >> 20))]
    max_memory_mib: u64,
}

fn parse_method(s: &str) -> Result<Method, String> {
    Method::parse(s).ok_or_else(|| format!("unknown method `{s}` (expected mesh, two-pass, asymmetric, compensated, one-pass, or raymarch-N with N linear steps from 1 to 4096, or raymarch-texel)"))
}

/// The `*texture*.png` beside an OBJ, if there is exactly one.
fn obj_texture(path: &Path) -> Option<PathBuf> {
    if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")) {
        return None;
    }
    let dir = path.parent()?;
    let found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
            n.contains("texture") && n.ends_with(".png")
        })
        .collect();
    (found.len() == 1).then(|| found[0].clone())
}

const CONTACT_VIEWS: [&str; 3] = ["near +00", "near +++", "grazing +y 86°"];

pub fn run(args: EvalArgs) -> Result<ExitCode> {
    if let Some(scene) = &args.scene {
        if !(args.scene_step.is_finite() && args.scene_step >= 1.0) {
            eprintln!("error: --scene-step must be at least 1 degree, not {}", args.scene_step);
            return Ok(ExitCode::from(2));
        }
        return crate::eval_scene::run(scene, &args.build_dir, args.scene_step, &args.out, args.json);
    }
    if args.models.is_empty() && !args.hard && !args.crossover && !args.dev {
        anyhow::bail!("give at least one model (or --hard, --dev or --crossover)");
    }
    let start = Instant::now();
    let mut cfg = Config::new(args.resolutions.clone(), views::select(args.views), args.size.0, args.size.1);
    cfg.repeats = args.repeats.max(1);
    cfg.layers = args.layers;
    cfg.supersample = args.supersample;
    cfg.reference_supersample = args.reference_supersample;
    cfg.lod = match relief_render::Lod::parse(&args.lod, args.lod_bias) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: --lod/--lod-bias: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let gpu = Gpu::headless()?;
    cfg.methods = if args.methods.is_empty() {
        // With the default methods the ray-march skips the grazing views (a seventh of the
        // eval's time); named with --methods, every method draws every view.
        let m = Method::defaults(gpu.summary.is_software());
        cfg.skip_on_grazing = m.iter().copied().filter(|m| matches!(m, Method::RayMarch(_))).collect();
        m
    } else {
        args.methods.clone()
    };
    cfg.contact_views = CONTACT_VIEWS.iter().map(|s| s.to_string()).collect();
    if cfg.resolutions.is_empty() || cfg.resolutions.contains(&0) {
        anyhow::bail!("--resolutions must be positive integers");
    }
    let mut inputs: Vec<ModelInput> = Vec::new();
    for m in &args.models {
        let tex = obj_texture(m);
        let mut input = relief_eval::load_model(m, tex.as_deref())?;
        if inputs.iter().any(|i| i.name == input.name) {
            input.name = format!("{}-{}", input.name, inputs.len());
        }
        inputs.push(input);
    }
    let hard_models = if args.hard { hard::models() } else { Vec::new() };
    let mut hard_cfg = Config::new(
        vec![*cfg.resolutions.iter().min().unwrap()],
        hard::views(),
        256.min(args.size.0),
        256.min(args.size.1),
    );
    hard_cfg.methods = cfg.methods.clone();
    hard_cfg.layers = cfg.layers;
    hard_cfg.supersample = cfg.supersample;
    hard_cfg.reference_supersample = cfg.reference_supersample;
    hard_cfg.lod = cfg.lod;
    let dev_models: Vec<ModelInput> = if args.dev {
        relief_mesh::devset::models()
            .into_iter()
            .map(|d| ModelInput::generated(d.name, d.mesh))
            .collect()
    } else {
        Vec::new()
    };
    let mut dev_cfg = cfg.clone();
    dev_cfg.resolutions = vec![*cfg.resolutions.iter().max().unwrap()];
    dev_cfg.views = views::select(ViewSet::Standard);

    let cross_cfg = CrossoverConfig {
        width: args.size.0,
        height: args.size.1,
        ..CrossoverConfig::default()
    };
    let total: u64 = inputs.len() as u64 * renders_per_model(&cfg)
        + hard_models.len() as u64 * renders_per_model(&hard_cfg)
        + dev_models.len() as u64 * renders_per_model(&dev_cfg)
        + if args.crossover { crossover::renders(&cross_cfg) } else { 0 };
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} renders, eta {eta}  {msg}")
            .unwrap()
            .progress_chars("=> "),
    );
    // The plan of every model against the cap, before anything is baked or drawn.
    let plans = inputs
        .iter()
        .map(|i| (i, &cfg))
        .chain(dev_models.iter().map(|i| (i, &dev_cfg)))
        .chain(hard_models.iter().map(|i| (i, &hard_cfg)));
    for (input, c) in plans {
        let what = format!("evaluating {} at {:?}² on {}x{}", input.name, c.resolutions, c.width, c.height);
        crate::render_cmd::check_memory(&what, relief_eval::plan_bytes(input, c), args.max_memory_mib)?;
    }
    let mut rows: Vec<Row> = Vec::new();
    let mut records: Vec<ViewRecord> = Vec::new();
    let mut contacts = Vec::new();
    let mut on_progress = |p: Progress| match p {
        Progress::Baking { model, resolution } => bar.set_message(format!("{model}: baking {resolution}²")),
        Progress::Rendered { model, view } => {
            bar.set_message(format!("{model}: {view}"));
            bar.inc(1);
        }
    };
    for input in &inputs {
        let r = relief_eval::run_model(&gpu, input, &cfg, &mut on_progress, None)?;
        rows.extend(r.rows);
        records.extend(r.views);
        if !r.contact.is_empty() {
            contacts.push((input.name.clone(), r.contact));
        }
    }
    let mut dev_rows = Vec::new();
    let mut dev_records = Vec::new();
    for input in &dev_models {
        let r = relief_eval::run_model(&gpu, input, &dev_cfg, &mut on_progress, None)?;
        dev_rows.extend(r.rows);
        dev_records.extend(r.views);
        contacts.push((input.name.clone(), r.contact));
    }
    let (mut hard_rows, mut hard_records) = (Vec::new(), Vec::new());
    for input in &hard_models {
        let r = relief_eval::run_model(&gpu, input, &hard_cfg, &mut on_progress, None)?;
        hard_rows.extend(r.rows);
        hard_records.extend(r.views);
    }
    let cross = if args.crossover {
        Some(crossover::run(&gpu, &cross_cfg, &mut on_progress)?)
    } else {
        None
    };
    bar.finish_and_clear();

    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let standard = |v: &ViewRecord| matches!(v.class, ViewClass::Near | ViewClass::Far | ViewClass::Distant);
    let std_summary = report::summarize(&records, standard);
    let grazing_summary = report::summarize(&records, |v| v.class == ViewClass::Grazing);
    write_out(&args.out.join("results.csv"), report::csv(&rows))?;
    let mut md = String::new();
    md.push_str(&format!(
        "# Eval results\n\nGenerated by `relief eval` ({} models; resolutions {:?}; {}; output {}×{}, {}×{} samples per pixel, ground truth {}×{}; level of detail {}; {} repeats; {:.0} s).\n\n",
        inputs.len(),
        cfg.resolutions,
        match cfg.layers {
            (n, f) if f > 0.0 => format!("up to {n} depth layers, each behind the first over {} % of its face", f * 100.0),
            (n, _) => format!("up to {n} depth layer(s)"),
        },
        cfg.width,
        cfg.height,
        cfg.supersample,
        cfg.supersample,
        cfg.reference_supersample.unwrap_or(cfg.supersample),
        cfg.reference_supersample.unwrap_or(cfg.supersample),
        match cfg.lod {
            relief_render::Lod::Auto { bias: 0.0 } => "auto".to_string(),
            relief_render::Lod::Auto { bias } => format!("auto, bias {bias:+}"),
            relief_render::Lod::Level(k) => format!("level {k}"),
        },
        cfg.repeats,
        start.elapsed().as_secs_f64()
    ));
    if !std_summary.is_empty() {
        md.push_str("## Standard views, pooled over models\n\n");
        md.push_str(&report::markdown_summary(&std_summary));
        md.push_str("\nWhere the holes come from (fractions of the union; `relief_eval::holes`):\n\n");
        md.push_str(&report::markdown_hole_causes(&std_summary));
    }
    for class in [ViewClass::Near, ViewClass::Far, ViewClass::Distant] {
        let summary = report::summarize(&records, |v| v.class == class);
        if !summary.is_empty() {
            md.push_str(&format!("\n## {} views, pooled over models\n\n", class.name()));
            md.push_str(&report::markdown_summary(&summary));
        }
    }
    if !grazing_summary.is_empty() {
        md.push_str("\n## Grazing views, pooled over models\n\n");
        md.push_str(&report::markdown_summary(&grazing_summary));
    }
    md.push_str("\n## Per model, resolution, method and view class\n\n");
    md.push_str(&report::markdown_rows(&rows));
    if !dev_rows.is_empty() {
        md.push_str(&format!(
            "\n## Development set ({}² faces, standard views), pooled over its {} models\n\n",
            dev_cfg.resolutions[0],
            dev_models.len()
        ));
        let dev_summary = report::summarize(&dev_records, |_| true);
        md.push_str(&report::markdown_summary(&dev_summary));
        md.push_str("\nWhere the holes come from (fractions of the union; `relief_eval::holes`):\n\n");
        md.push_str(&report::markdown_hole_causes(&dev_summary));
        md.push_str("\n### Development set, per model and view class\n\n");
        md.push_str(&report::markdown_rows(&dev_rows));
        write_out(&args.out.join("dev_set.csv"), report::csv(&dev_rows))?;
    }
    if !hard_rows.is_empty() {
        let sane = hard_rows.iter().all(|r| r.metrics.is_sane());
        md.push_str(&format!(
            "\n## Hard cases (all figures finite, no NaN: {})\n\n",
            if sane { "yes" } else { "NO" }
        ));
        md.push_str(&report::markdown_rows(&hard_rows));
        write_out(&args.out.join("hard_cases.csv"), report::csv(&hard_rows))?;
        write_view_csv(&args.out.join("hard_views.csv"), &hard_records)?;
    }
    if let Some((points, crossings)) = &cross {
        md.push_str(&crossover_markdown(&cross_cfg, points, crossings));
        write_out(&args.out.join("crossover.csv"), crossover_csv(points))?;
        plots::crossover(
            points,
            crossings,
            &format!(
                "Mesh against relief ({}² bake, the cheapest of {} meeting {} dB, auto LOD), bumpy sphere",
                cross_cfg.resolution,
                cross_cfg.variant_names(),
                cross_cfg.psnr_target_db
            ),
            &args.out.join("crossover.png"),
        )?;
    }
    write_out(&args.out.join("results.md"), &md)?;
    write_view_csv(&args.out.join("views.csv"), &records)?;

    // Plots.
    let points: Vec<SpeedPoint> = std_summary
        .iter()
        .filter(|s| s.method != "mesh" || s.resolution == *cfg.resolutions.iter().max().unwrap())
        .map(|s| SpeedPoint {
            method: s.method.to_string(),
            label: if s.method == "mesh" {
                String::new()
            } else {
                format!(" {}", s.resolution)
            },
            frame_ms: s.timing_ms.total,
            error: s.metrics.rmse,
        })
        .collect();
    if !points.is_empty() {
        plots::speed_error(
            &points,
            "Error against time per frame (standard views; labels: bake resolution)",
            &args.out.join("speed_error.png"),
        )?;
        let top = *cfg.resolutions.iter().max().unwrap();
        let mut by_angle = Vec::new();
        for m in methods_of(&std_summary) {
            let mut angles: Vec<f32> = records
                .iter()
                .filter(|v| v.method == m && matches!(v.class, ViewClass::Near | ViewClass::Grazing))
                .map(|v| v.angle_deg)
                .collect();
            angles.sort_by(|a, b| a.total_cmp(b));
            angles.dedup_by(|a, b| (*a - *b).abs() < 0.05);
            let pts = angles
                .iter()
                .filter_map(|&a| {
                    let s = report::summarize(&records, |v| {
                        v.method == m
                            && v.resolution == top
                            && matches!(v.class, ViewClass::Near | ViewClass::Grazing)
                            && (v.angle_deg - a).abs() < 0.05
                    });
                    s.first().map(|s| (a as f64, s.metrics.rmse))
                })
                .collect();
            by_angle.push((m.to_string(), pts));
        }
        plots::lines(
            &by_angle,
            &format!("Error against view angle ({top}² faces, near and grazing views)"),
            "angle between view direction and face normal (°)",
            "RMS colour error",
            &args.out.join("error_vs_angle.png"),
        )?;
        let by_res: Vec<(String, Vec<(f64, f64)>)> = methods_of(&std_summary)
            .into_iter()
            .map(|m| {
                (
                    m.to_string(),
                    std_summary
                        .iter()
                        .filter(|s| s.method == m)
                        .map(|s| (s.resolution as f64, s.metrics.rmse))
                        .collect(),
                )
            })
            .collect();
        plots::lines(
            &by_res,
            "Error against bake resolution (standard views)",
            "bake resolution (texels along the longest side)",
            "RMS colour error",
            &args.out.join("error_vs_resolution.png"),
        )?;
    }
    for (name, views) in &contacts {
        let path = args.out.join(format!("contact_{name}.png"));
        plots::contact_sheet(views, 200, 4.0)
            .save(&path)
            .with_context(|| format!("writing {}", path.display()))?;
    }

    let top = *cfg.resolutions.iter().max().unwrap();
    if let Some(best) = report::best_variant(&std_summary, top) {
        let mesh = std_summary.iter().find(|s| s.method == "mesh" && s.resolution == top);
        eprintln!(
            "best pre-warp variant at {top}², standard views: {} — PSNR {:.2} dB, IoU {:.4}, {:.1} ms/frame (mesh {:.1} ms)",
            best.method,
            best.metrics.psnr_db,
            best.metrics.iou,
            best.timing_ms.total,
            mesh.map_or(f64::NAN, |m| m.timing_ms.total)
        );
    }
    eprintln!("wrote {} in {:.0} s", args.out.display(), start.elapsed().as_secs_f64());
    if args.json {
        let v = json!({ "rows": rows, "standard": std_summary, "grazing": grazing_summary, "hard": hard_rows,
            "crossover": cross.as_ref().map(|(p, c)| json!({ "points": p, "crossovers": c })) });
        println!("{}", serde_json::to_string_pretty(&v)?);
        write_out(&args.out.join("results.json"), serde_json::to_string_pretty(&v)?)?;
    }
    let insane = rows
        .iter()
        .chain(&hard_rows)
        .chain(&dev_rows)
        .filter(|r| !r.metrics.is_sane())
        .count();
    if insane > 0 {
        eprintln!("error: {insane} rows have non-finite figures");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

fn methods_of(s: &[Summary]) -> Vec<&'static str> {
    let mut m: Vec<&'static str> = s.iter().map(|s| s.method).collect();
    m.sort_by_key(|n| Method::parse(n));
    m.dedup();
    m
}

fn write_view_csv(path: &Path, records: &[ViewRecord]) -> Result<()> {
    write_out(path, report::view_csv(records))
}

/// Write one of the eval's output files; a failure names it.
fn write_out(path: &Path, contents: impl AsRef<[u8]>) -> Result<()> {
    std::fs::write(path, contents).with_context(|| format!("writing {}", path.display()))
}

fn crossover_csv(points: &[FamilyPoint]) -> String {
    let mut s = String::from("triangles,view_class,mesh_ms,relief_ms,variant,lod_bias,relief_psnr_both_db,mesh_psnr_both_db\n");
    for p in points {
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.2}"));
        s.push_str(&format!(
            "{},{},{:.2},{},{},{},{:.2},{:.2}\n",
            p.triangles,
            p.class.name(),
            p.mesh_ms,
            opt(p.relief_ms),
            p.variant.unwrap_or(""),
            opt(p.lod_bias),
            p.relief_psnr_both_db,
            p.mesh_psnr_both_db
        ));
    }
    s
}

fn crossover_markdown(cfg: &CrossoverConfig, points: &[FamilyPoint], crossings: &[Crossover]) -> String {
    let mut md = format!(
        "\n## Crossover (bumpy sphere, {}² bake, the cheapest of {} at auto LOD with biases {:?}, {}×{} output, ground truth {}×{} samples; relief counted where PSNR over the common pixels ≥ {} dB)\n\n",
        cfg.resolution,
        cfg.variant_names(),
        cfg.lod_biases,
        cfg.width,
        cfg.height,
        cfg.reference_supersample,
        cfg.reference_supersample,
        cfg.psnr_target_db
    );
    md.push_str("| view class | relief cheaper above (triangles) |\n|---|---:|\n");
    for c in crossings {
        let t = c.triangles.map_or("never in the family".to_string(), |t| format!("{t:.0}"));
        md.push_str(&format!("| {} | {t} |\n", c.class.name()));
    }
    md.push_str("\n| triangles | view class | mesh ms | relief ms | variant | LOD bias | relief PSNR ∩ dB | mesh PSNR ∩ dB | mesh / relief |\n|---:|---|---:|---:|---|---:|---:|---:|---:|\n");
    for p in points {
        let opt = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |v| format!("{v:.d$}"));
        md.push_str(&format!(
            "| {} | {} | {:.1} | {} | {} | {} | {:.2} | {:.2} | {} |\n",
            p.triangles,
            p.class.name(),
            p.mesh_ms,
            opt(p.relief_ms, 1),
            p.variant.unwrap_or("—"),
            opt(p.lod_bias, 1),
            p.relief_psnr_both_db,
            p.mesh_psnr_both_db,
            p.relief_ms.map_or("—".to_string(), |r| format!("{:.1}×", p.mesh_ms / r))
        ));
    }
    md
}
