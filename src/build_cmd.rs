//! `relief build`: a scene file in, the relief assets its views need out (docs/pipeline.md).
//!
//! For each object: skip it when its build record's key still matches (the scene's part for
//! it and every input file's content); otherwise import, find the faces some eye may see and
//! the resolution bound (relief-scene's `needs`), bake rungs of the ladder from the bound
//! down and measure each against the mesh at the eyes where the object is largest
//! (relief-eval's `shots`), keep the smallest that meets the target, write the asset and its
//! record atomically. Objects run on `--jobs` workers; one failure does not stop the others.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use relief_bake::{BakeOptions, AUTO_LAYERS, AUTO_LAYER_MIN_FRACTION};
use relief_core::{DepthPrecision, Face, ReliefBox, ReliefObject, SourceRecord, WriteOptions, MANIFEST_FILE};
use relief_eval::shots::{measure, Shot};
use relief_mesh::LoadOptions;
use relief_render::glam::{DMat4, DVec3};
use relief_render::{Bounds, Gpu};
use relief_scene::record::{self, BuildRecord, InputRecord, Measured};
use relief_scene::{Eye, Layers, Needs, Object, Scene};
use serde::Serialize;

/// Going up the ladder stops when a finer rung gains less than this over the best so far.
const MIN_GAIN_DB: f64 = 0.25;

#[derive(Args)]
pub struct BuildArgs {
    /// The scene file (TOML; docs/pipeline.md).
    scene: PathBuf,
    /// Directory for the assets (NAME.relief/) and their build records (NAME.build.json).
    #[arg(long, default_value = "relief-build")]
    out: PathBuf,
    /// Objects built at once (each bake also uses every worker thread).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=256))]
    jobs: u32,
    /// Write a Make-format dependency file: each asset's manifest depends on the scene file
    /// and every input file its model read.
    #[arg(long)]
    depfile: Option<PathBuf>,
    /// Print one JSON document on stdout instead of the summary.
    #[arg(long)]
    json: bool,
    /// Build every object even when its record says it is up to date.
    #[arg(long)]
    force: bool,
    /// Bake at the resolution bound without measuring (needs no GPU; never fewer texels
    /// than auto LOD draws from the scene's nearest view, often more than the target needs).
    #[arg(long)]
    no_measure: bool,
    /// Worker threads (default: all cores). The output does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Refuse bakes estimated to need more memory than this many MiB.
    #[arg(long, default_value_t = relief_bake::DEFAULT_MEMORY_CAP >> 20)]
    max_memory_mib: u64,
}

/// What happened to one face of an object.
#[derive(Serialize)]
struct FaceReport {
    face: Face,
    baked: bool,
    /// Sampled eyes (of those whose view holds the object) that may see its relief.
    seen_by: usize,
    why: String,
}

#[derive(Serialize, Default)]
struct ObjectReport {
    name: String,
    model: PathBuf,
    asset: PathBuf,
    /// "baked", "up-to-date", "not-seen" or "failed".
    status: &'static str,
    /// The object's error target, dB over the pixels both cover.
    target_psnr_db: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    /// Why this resolution.
    #[serde(skip_serializing_if = "String::is_empty")]
    why: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    resolution: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    resolution_bound: Option<u64>,
    faces: Vec<FaceReport>,
    measured: Vec<Measured>,
    warnings: Vec<String>,
    /// Sampled eyes whose view holds the object.
    eyes_seeing: usize,
    /// The eyes the resolution was measured at.
    critical_eyes: Vec<CriticalEye>,
    bakes: u32,
    seconds: f64,
    #[serde(skip)]
    inputs: Vec<PathBuf>,
}

/// A camera the resolution was measured from.
#[derive(Serialize)]
struct CriticalEye {
    eye: [f64; 3],
    target: [f64; 3],
    fov_y_deg: f64,
    size: [u32; 2],
}

/// Everything the workers share.
struct Shared<'a> {
    args: &'a BuildArgs,
    scene: &'a Scene,
    eyes: Vec<Eye>,
    tool: String,
    gpu: Mutex<Option<Arc<Gpu>>>,
}

pub fn run(args: BuildArgs) -> Result<ExitCode> {
    let scene = relief_scene::load(&args.scene)?;
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("setting the thread count")?;
    }
    let shared = Shared {
        args: &args,
        scene: &scene,
        eyes: relief_scene::sample(&scene),
        tool: format!("relief {}", env!("CARGO_PKG_VERSION")),
        gpu: Mutex::new(None),
    };
    let n = scene.objects.len();
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} objects {elapsed}")
            .unwrap()
            .progress_chars("=> "),
    );
    bar.set_message(format!("building {}", args.scene.display()));
    let next = AtomicUsize::new(0);
    let reports: Mutex<Vec<Option<ObjectReport>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..(args.jobs as usize).min(n) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let report = build_object(&shared, &scene.objects[i]);
                bar.inc(1);
                reports.lock().unwrap()[i] = Some(report);
            });
        }
    });
    bar.finish_and_clear();
    let reports: Vec<ObjectReport> = reports.into_inner().unwrap().into_iter().flatten().collect();

    if let Some(depfile) = &args.depfile {
        let rules: Vec<(PathBuf, Vec<PathBuf>)> = reports
            .iter()
            .filter(|r| matches!(r.status, "baked" | "up-to-date"))
            .map(|r| {
                let mut prerequisites = vec![args.scene.clone()];
                prerequisites.extend(r.inputs.iter().cloned());
                (r.asset.join(MANIFEST_FILE), prerequisites)
            })
            .collect();
        relief_core::write_file_atomic(depfile, record::depfile(&rules).as_bytes())
            .with_context(|| format!("{}: cannot write the depfile", depfile.display()))?;
    }
    let failed = reports.iter().any(|r| r.status == "failed");
    if args.json {
        let doc = serde_json::json!({
            "scene": args.scene,
            "out": args.out,
            "target_psnr_db": scene.psnr_db,
            "views": relief_scene::view_names(&scene),
            "eyes_sampled": shared.eyes.len(),
            "objects": reports,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        for (r, o) in reports.iter().zip(&scene.objects) {
            print_report(r, o.psnr_db);
        }
    }
    Ok(if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

/// The scene's part for one object: what its asset depends on besides its files.
fn description(shared: &Shared, object: &Object) -> serde_json::Value {
    let s = shared.scene;
    serde_json::json!({
        "object": object,
        "max_resolution": s.max_resolution,
        "regions": s.regions,
        "keyframes": s.keyframes,
        "measured": !shared.args.no_measure,
    })
}

fn build_object(shared: &Shared, object: &Object) -> ObjectReport {
    let started = Instant::now();
    let asset = shared.args.out.join(format!("{}.relief", object.name));
    let mut report = ObjectReport {
        name: object.name.clone(),
        model: object.model.clone(),
        asset: asset.clone(),
        status: "failed",
        target_psnr_db: object.psnr_db,
        ..ObjectReport::default()
    };
    match build_one(shared, object, &asset, &mut report) {
        Ok(status) => report.status = status,
        Err(e) => {
            let msg = format!("{e:#}");
            eprintln!("error: {msg}");
            report.error = Some(msg);
        }
    }
    report.seconds = started.elapsed().as_secs_f64();
    report
}

fn build_one(shared: &Shared, object: &Object, asset: &Path, report: &mut ObjectReport) -> Result<&'static str> {
    let scene = shared.scene;
    let desc = description(shared, object);
    let record_path = record::record_path(&shared.args.out, &object.name);
    if !shared.args.force {
        if let Some(old) = record::read_record(&record_path) {
            if asset.join(MANIFEST_FILE).is_file() && record::still_valid(&old, &scene.dir, &shared.tool, &desc) {
                report.resolution = Some(old.resolution);
                report.why = "up to date: the scene's part and every input are unchanged".into();
                report.inputs = old.inputs.iter().map(|i| scene.dir.join(&i.path)).collect();
                report.measured = old.measured;
                report.faces = old
                    .faces
                    .iter()
                    .map(|&face| FaceReport {
                        face,
                        baked: true,
                        seen_by: 0,
                        why: "kept".into(),
                    })
                    .collect();
                return Ok("up-to-date");
            }
        }
    }

    let (mesh, import) = relief_mesh::load(
        &object.model,
        &LoadOptions {
            texture: object.bake.texture.clone(),
        },
    )?;
    report.warnings = import.warnings.clone();
    report.inputs = import.inputs.clone();
    let inputs: Vec<InputRecord> = record::records(&scene.dir, &import.inputs);
    let missing: Vec<InputRecord> = record::records(&scene.dir, &import.missing);
    let key = record::object_key(&shared.tool, &desc, &inputs, &missing);

    let (lo, hi) = mesh.bounds();
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    // The scene places the model file's coordinates; the mesh's local frame sits at its
    // origin in them (the renderer composes the same two for the measurement).
    let model_file = object.transform.matrix();
    let model = model_file * DMat4::from_translation(mesh.origin);
    // The faces a bake at `resolution` needs (its box is padded by a texel or so).
    let needs_at = |resolution: u32| relief_scene::needs(lo, hi, &ReliefBox::fit(lo, hi, resolution), model, &shared.eyes);
    let first = needs_at(256);
    report.eyes_seeing = first.eyes_seeing;
    if first.eyes_seeing == 0 {
        report.why = "no view of the scene holds this object: nothing baked".into();
        report.faces = Face::ALL
            .iter()
            .map(|&face| FaceReport {
                face,
                baked: false,
                seen_by: 0,
                why: "no view holds the object".into(),
            })
            .collect();
        return Ok("not-seen");
    }
    // One writer per asset: a second build writing the same asset is refused at once.
    let lock = relief_core::AssetLock::acquire(asset)?;
    report.resolution_bound = Some(first.resolution_bound);
    let capped = first.resolution_bound > scene.max_resolution as u64;
    let ladder = relief_scene::candidates(first.resolution_bound, scene.max_resolution);
    let bound_text = if capped {
        format!(
            "the bound {} from the nearest view exceeds max_resolution {}",
            if first.resolution_bound == u64::MAX {
                "∞ (an eye touches the box)".to_owned()
            } else {
                first.resolution_bound.to_string()
            },
            scene.max_resolution
        )
    } else {
        format!("bound {} from the nearest view", first.resolution_bound)
    };

    let world = bounds_world(lo, hi, model);
    let shots = shots_for(&first.critical, world);
    report.critical_eyes = first
        .critical
        .iter()
        .map(|e| CriticalEye {
            eye: e.eye.to_array(),
            target: e.target.to_array(),
            fov_y_deg: e.fov_y_deg,
            size: [e.width, e.height],
        })
        .collect();

    let options_at = |resolution: u32, faces: &[Face]| -> BakeOptions {
        let (layers, layer_min_fraction) = match object.bake.layers {
            Layers::Auto => (AUTO_LAYERS, AUTO_LAYER_MIN_FRACTION),
            Layers::Count(n) => (n, 0.0),
        };
        BakeOptions {
            resolution,
            samples: object.bake.samples,
            faces: faces.to_vec(),
            memory_cap: shared.args.max_memory_mib.saturating_mul(1 << 20),
            layers,
            layer_min_fraction,
            ..BakeOptions::default()
        }
    };
    let bake_at = |resolution: u32, faces: &[Face]| -> Result<ReliefObject> {
        let source = SourceRecord {
            file: object.model.file_name().unwrap_or_default().to_string_lossy().into_owned(),
            hash: import.source_hash.clone(),
            triangles: 0,
        };
        let (mut baked, _) = relief_bake::bake(&mesh, source, &options_at(resolution, faces), &|_| {})
            .map_err(|e| anyhow!("{}: {e}", object.model.display()))?;
        baked.bake.texture = object.bake.texture_written.clone();
        Ok(baked)
    };
    // Rungs whose bake would exceed the memory cap are out of the ladder.
    let fits = |r: u32| relief_bake::check_options(&mesh, &options_at(r, &needs_at(r).faces)).is_ok();
    let all_rungs = ladder.len();
    let ladder: Vec<u32> = ladder.into_iter().filter(|&r| fits(r)).collect();
    if ladder.is_empty() {
        let r = relief_scene::LADDER[0];
        relief_bake::check_options(&mesh, &options_at(r, &needs_at(r).faces)).map_err(|e| anyhow!("{}: {e}", object.model.display()))?;
    }
    let bound_text = if ladder.len() < all_rungs {
        format!("{bound_text}; rungs over {}² exceed the memory cap (--max-memory-mib)", ladder[0])
    } else {
        bound_text
    };

    let mut chosen: Option<(u32, Needs, ReliefObject)> = None;
    if shared.args.no_measure {
        let r = ladder[0];
        let n = needs_at(r);
        let baked = bake_at(r, &n.faces)?;
        report.bakes = 1;
        report.why = format!("{bound_text}; not measured (--no-measure)");
        chosen = Some((r, n, baked));
    } else {
        let gpu = {
            let mut g = shared.gpu.lock().unwrap();
            if g.is_none() {
                *g = Some(Arc::new(
                    Gpu::headless().context("relief build measures its bakes on a GPU adapter (or run with --no-measure)")?,
                ));
            }
            g.clone().unwrap()
        };
        // From the rung at the bound: down while the target is met, or, where it is not,
        // up (a finer bake's coarser levels are filtered from more rays) until it is.
        let finer: Vec<u32> = relief_scene::LADDER
            .iter()
            .copied()
            .filter(|&r| r > ladder[0] && r <= scene.max_resolution && fits(r))
            .collect();
        let mut measure_at = |r: u32| -> Result<(f64, Option<(Needs, ReliefObject)>)> {
            let n = needs_at(r);
            let baked = Arc::new(bake_at(r, &n.faces)?);
            report.bakes += 1;
            let m = {
                // One measurement at a time on the shared device.
                let _one = shared.gpu.lock().unwrap();
                measure(&gpu, &mesh, baked.clone(), model_file, &shots)?
            };
            let meets = m.relief.psnr_both_db >= object.psnr_db;
            report.measured.push(Measured {
                resolution: r,
                psnr_common_db: m.relief.psnr_both_db.min(200.0),
                iou: m.relief.iou,
                meets,
                mesh_psnr_common_db: m.mesh.psnr_both_db.min(200.0),
            });
            let baked = Arc::try_unwrap(baked).map_err(|_| anyhow!("internal: the measured bake is still shared"))?;
            Ok((m.relief.psnr_both_db, meets.then_some((n, baked))))
        };
        match measure_at(ladder[0])? {
            (_, Some((n, baked))) => {
                chosen = Some((ladder[0], n, baked));
                for &r in &ladder[1..] {
                    match measure_at(r)? {
                        (_, Some((n, baked))) => chosen = Some((r, n, baked)),
                        (_, None) => break,
                    }
                }
            }
            (mut best, None) => {
                for &r in &finer {
                    match measure_at(r)? {
                        (_, Some((n, baked))) => {
                            chosen = Some((r, n, baked));
                            break;
                        }
                        // Finer bakes that no longer help: the target is out of reach.
                        (psnr, None) if psnr.is_nan() || psnr < best + MIN_GAIN_DB => break,
                        (psnr, None) => best = psnr,
                    }
                }
            }
        }
        let Some((r, _, _)) = &chosen else {
            let m = report.measured.last().expect("measured at least once");
            bail!(
                "object {:?}: the target {} dB is out of reach: up to {}² ({bound_text}; finer rungs stopped helping or max_resolution) the relief measures at best {:.1} dB over the pixels both cover (the mesh itself at one sample per pixel {:.1} dB); lower psnr_db",
                object.name,
                object.psnr_db,
                m.resolution,
                report.measured.iter().map(|m| m.psnr_common_db).fold(f64::MIN, f64::max),
                m.mesh_psnr_common_db
            );
        };
        // The next smaller rung measured, which missed.
        let smaller = report
            .measured
            .iter()
            .filter(|m| !m.meets && m.resolution < *r)
            .max_by_key(|m| m.resolution);
        report.why = match smaller {
            Some(s) => format!(
                "smallest rung meeting {} dB at the {} nearest views ({bound_text}; {}² measures {:.1} dB)",
                object.psnr_db,
                shots.len(),
                s.resolution,
                s.psnr_common_db
            ),
            None => format!("{r}² is the ladder's smallest rung and meets {} dB ({bound_text})", object.psnr_db),
        };
    }
    let (resolution, n, baked) = chosen.expect("chosen above");
    report.resolution = Some(resolution);
    report.faces = Face::ALL
        .iter()
        .zip(n.seen_by)
        .map(|(&face, seen_by)| FaceReport {
            face,
            baked: seen_by > 0,
            seen_by,
            why: if seen_by > 0 {
                format!(
                    "{:.0} % of the eyes that see the object may see it",
                    100.0 * seen_by as f64 / n.eyes_seeing.max(1) as f64
                )
            } else {
                "no eye of the scene can see it".into()
            },
        })
        .collect();
    let precision = if object.bake.half {
        DepthPrecision::F16
    } else {
        DepthPrecision::F32
    };
    std::fs::create_dir_all(&shared.args.out)
        .with_context(|| format!("{}: cannot create the output directory", shared.args.out.display()))?;
    relief_core::write_asset_locked(&lock, &baked, WriteOptions { precision })?;
    let rec = BuildRecord {
        tool: shared.tool.clone(),
        key,
        inputs,
        missing,
        resolution,
        faces: n.faces.clone(),
        measured: report.measured.clone(),
    };
    let text = serde_json::to_string_pretty(&rec)? + "\n";
    relief_core::write_file_atomic(&record_path, text.as_bytes())
        .with_context(|| format!("{}: cannot write the build record", record_path.display()))?;
    Ok("baked")
}

/// The measuring shots of sampled eyes, clip planes around `world`.
pub(crate) fn shots_for(eyes: &[Eye], world: Bounds) -> Vec<Shot> {
    eyes.iter()
        .map(|e| Shot::look_at(e.eye, e.target, e.fov_y_deg, (e.width, e.height), world))
        .collect()
}

/// A bounding sphere of the object's box `[lo, hi]` (local frame) placed by `model`.
pub(crate) fn bounds_world(lo: DVec3, hi: DVec3, model: DMat4) -> Bounds {
    let mut bounds = Bounds::of_box(&model, lo, hi);
    // The relief box is the mesh's box padded by a texel or so.
    bounds.radius *= 1.1;
    bounds
}

fn print_report(r: &ObjectReport, target: f64) {
    let faces: Vec<&str> = r.faces.iter().filter(|f| f.baked).map(|f| f.face.name()).collect();
    let skipped: Vec<&str> = r.faces.iter().filter(|f| !f.baked).map(|f| f.face.name()).collect();
    match r.status {
        "failed" => println!("{}: failed", r.name),
        "not-seen" => println!("{}: not baked: {}", r.name, r.why),
        status => {
            println!(
                "{}: {status} at {}² -> {} ({:.1} s)",
                r.name,
                r.resolution.unwrap_or(0),
                r.asset.display(),
                r.seconds
            );
            println!("  why: {}", r.why);
            if status == "baked" {
                let skipped = if skipped.is_empty() {
                    String::new()
                } else {
                    format!("; skipped {} (no eye of the scene can see them)", skipped.join(" "))
                };
                println!("  faces: {}{skipped}", faces.join(" "));
            }
            if !r.measured.is_empty() {
                let m: Vec<String> = r
                    .measured
                    .iter()
                    .map(|m| {
                        format!(
                            "{}² {:.1} dB{}",
                            m.resolution,
                            m.psnr_common_db,
                            if m.meets { "" } else { " (misses)" }
                        )
                    })
                    .collect();
                println!("  measured against {target} dB: {}", m.join(", "));
                if let Some(first) = r.measured.first() {
                    println!("  the mesh itself at one sample per pixel: {:.1} dB", first.mesh_psnr_common_db);
                }
            }
        }
    }
}
