//! `relief bake`: one or many models to relief assets, incrementally, with a JSON report.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use relief_bake::{BakeError, BakeOptions, BakeReport};
use relief_core::{DepthPrecision, Face, SourceRecord, WriteOptions};
use relief_mesh::{ImportReport, LoadOptions};
use serde::Serialize;

#[derive(Args)]
pub struct BakeArgs {
    /// Model files (.obj, .gltf, .glb).
    #[arg(required = true)]
    models: Vec<PathBuf>,
    /// Output asset directory (only with a single model). Default: MODEL's stem + `.relief`
    /// beside the model, or inside --out-dir.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Directory for the assets of several models.
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Texels along the longest side of the bounding box (texels are square).
    #[arg(short, long, default_value_t = 256)]
    resolution: u32,
    /// K for K×K stratified sub-samples per texel.
    #[arg(short, long, default_value_t = 2)]
    samples: u32,
    /// Faces to bake, comma-separated: +x,-x,+y,-y,+z,-z (default all six).
    #[arg(long, value_delimiter = ',', value_parser = parse_face)]
    faces: Option<Vec<Face>>,
    /// Depth layers per face: the first surface each texel's ray meets, and behind it the
    /// next surfaces it enters (kept only for faces where there are any). auto: up to 8,
    /// stopping at a layer that would cover under 0.1 % of its face, and from the fifth on
    /// keeping only surface an eye outside can see, stopping where under 0.1 % of the face
    /// is surface no other face's first four layers sample; N (1 to 8): every layer found,
    /// up to N; 1 bakes the first only.
    #[arg(long, default_value = "auto", value_parser = relief_bake::parse_layers)]
    layers: (u32, f64),
    /// Base-colour texture for a model whose files name none (such as an OBJ without .mtl).
    #[arg(long)]
    texture: Option<PathBuf>,
    /// Store the normal-depth EXR as f16 instead of f32.
    #[arg(long, conflicts_with = "compact")]
    half: bool,
    /// Store normal-depth in the compact encoding instead of an EXR: a 16-bit RGB PNG,
    /// octahedral normal and unorm16 depth (docs/format.md, "The compact encoding").
    #[arg(long)]
    compact: bool,
    /// Bake even when the asset is already up to date.
    #[arg(long)]
    force: bool,
    /// Worker threads (default: all cores). The output does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Refuse bakes estimated to need more memory than this many MiB.
    #[arg(long, default_value_t = relief_bake::DEFAULT_MEMORY_CAP >> 20)]
    max_memory_mib: u64,
    /// Print a machine-readable JSON report on stdout.
    #[arg(long)]
    json: bool,
}

fn parse_face(s: &str) -> Result<Face, String> {
    Face::from_name(s.trim()).ok_or_else(|| format!("unknown face {s:?}; use +x, -x, +y, -y, +z or -z"))
}

#[derive(Serialize)]
struct ModelResult {
    model: PathBuf,
    output: PathBuf,
    /// "baked", "up-to-date" or "failed".
    status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    warnings: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    import: Option<ImportSummary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    bake: Option<BakeReport>,
    /// Reading and importing the model (parse, normals, hash).
    #[serde(skip_serializing_if = "Option::is_none")]
    import_seconds: Option<f64>,
    /// Encoding and writing the asset.
    #[serde(skip_serializing_if = "Option::is_none")]
    write_seconds: Option<f64>,
    /// The whole model, import to written asset.
    seconds: f64,
}

#[derive(Serialize)]
struct ImportSummary {
    triangles_read: u64,
    degenerate_dropped: u64,
    non_triangle_primitives_ignored: u64,
    normals_generated: bool,
    source_hash: String,
}

impl From<&ImportReport> for ImportSummary {
    fn from(r: &ImportReport) -> Self {
        ImportSummary {
            triangles_read: r.triangles_read,
            degenerate_dropped: r.degenerate_dropped,
            non_triangle_primitives_ignored: r.non_triangle_primitives_ignored,
            normals_generated: r.normals_generated,
            source_hash: r.source_hash.clone(),
        }
    }
}

pub fn run(args: BakeArgs) -> Result<ExitCode> {
    if args.output.is_some() && args.models.len() > 1 {
        bail!("-o/--output names one asset; use --out-dir for several models");
    }
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("setting the thread count")?;
    }
    let mut results = Vec::new();
    for model in &args.models {
        let output = output_path(&args, model);
        let started = Instant::now();
        let mut result = ModelResult {
            model: model.clone(),
            output: output.clone(),
            status: "failed",
            error: None,
            warnings: vec![],
            import: None,
            bake: None,
            import_seconds: None,
            write_seconds: None,
            seconds: 0.0,
        };
        match bake_one(&args, model, &output, &mut result) {
            Ok(status) => result.status = status,
            Err(e) => {
                let msg = format!("{e:#}");
                eprintln!("error: {msg}");
                result.error = Some(msg);
            }
        }
        result.seconds = started.elapsed().as_secs_f64();
        results.push(result);
    }
    let failed = results.iter().any(|r| r.status == "failed");
    if args.json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "results": results }))?);
    }
    Ok(if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

fn output_path(args: &BakeArgs, model: &Path) -> PathBuf {
    if let Some(o) = &args.output {
        return o.clone();
    }
    let stem = model
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    let dir = args
        .out_dir
        .clone()
        .unwrap_or_else(|| model.parent().map(Path::to_path_buf).unwrap_or_default());
    dir.join(format!("{stem}.relief"))
}

fn bake_one(args: &BakeArgs, model: &Path, output: &Path, result: &mut ModelResult) -> Result<&'static str> {
    // One writer per output: a second bake to the same path is refused at once.
    let lock = relief_core::AssetLock::acquire(output)?;
    let options = BakeOptions {
        resolution: args.resolution,
        samples: args.samples,
        faces: args.faces.clone().unwrap_or_else(|| Face::ALL.to_vec()),
        memory_cap: args.max_memory_mib.saturating_mul(1 << 20),
        layers: args.layers.0,
        layer_min_fraction: args.layers.1,
        ..BakeOptions::default()
    };
    let import_started = Instant::now();
    let (mesh, import) = relief_mesh::load(
        model,
        &LoadOptions {
            texture: args.texture.clone(),
        },
    )?;
    result.import_seconds = Some(import_started.elapsed().as_secs_f64());
    for w in &import.warnings {
        eprintln!("warning: {w}");
    }
    result.warnings = import.warnings.clone();
    result.import = Some(ImportSummary::from(&import));
    let texture = args.texture.as_ref().map(|t| t.display().to_string());

    let precision = if args.compact {
        DepthPrecision::Oct16
    } else if args.half {
        DepthPrecision::F16
    } else {
        DepthPrecision::F32
    };
    if !args.force && up_to_date(output, &import.source_hash, &options, texture.as_deref(), precision) {
        if !args.json {
            eprintln!("{}: up to date ({})", output.display(), model.display());
        }
        return Ok("up-to-date");
    }

    let relief_box = relief_bake::check_options(&mesh, &options).map_err(|e| anyhow!("{}: {}", model.display(), flag_message(&e)))?;
    let rows = relief_bake::total_rows(&relief_box, &options.faces);
    let bar = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {percent}% {eta}")
            .unwrap()
            .progress_chars("=> "),
    );
    bar.set_message(format!("baking {}", model.display()));
    let source = SourceRecord {
        file: model.file_name().unwrap_or_default().to_string_lossy().into_owned(),
        hash: import.source_hash.clone(),
        triangles: 0,
    };
    let (mut object, report) =
        relief_bake::bake(&mesh, source, &options, &|n| bar.inc(n)).map_err(|e| anyhow!("{}: {}", model.display(), flag_message(&e)))?;
    bar.finish_and_clear();
    object.bake.texture = texture;
    let write_started = Instant::now();
    relief_core::write_asset_locked(&lock, &object, WriteOptions { precision })?;
    result.write_seconds = Some(write_started.elapsed().as_secs_f64());
    if !args.json {
        print_summary(model, output, &import, &report, result);
    }
    result.bake = Some(report);
    Ok("baked")
}

/// An existing asset is up to date when it was baked from the same bytes with the same options
/// and stores its normal-depth at the precision asked for.
fn up_to_date(output: &Path, hash: &str, options: &BakeOptions, texture: Option<&str>, precision: DepthPrecision) -> bool {
    if relief_core::stored_precision(output) != Some(precision) {
        return false;
    }
    let Ok(existing) = relief_core::read_asset(output) else {
        return false;
    };
    let mut faces = options.faces.clone();
    faces.sort();
    faces.dedup();
    existing.source.hash == hash
        && existing.bake.resolution == options.resolution
        && existing.bake.samples == options.samples
        && existing.bake.faces == faces
        && existing.bake.layers == options.layers
        && existing.bake.layer_min_fraction == options.layer_min_fraction
        && existing.bake.texture.as_deref() == texture
        && existing.bake.tool == format!("relief {}", env!("CARGO_PKG_VERSION"))
}

fn print_summary(model: &Path, output: &Path, import: &ImportReport, r: &BakeReport, result: &ModelResult) {
    println!("baked {} -> {}", model.display(), output.display());
    println!(
        "  triangles {} (read {}, degenerate dropped {}{})",
        r.triangles,
        import.triangles_read,
        import.degenerate_dropped,
        if import.normals_generated { ", normals generated" } else { "" }
    );
    println!(
        "  BVH build {:.1} ms, tracing {:.1} ms, total {:.1} ms on {} threads",
        r.bvh_build_seconds * 1e3,
        r.trace_seconds * 1e3,
        r.total_seconds * 1e3,
        r.threads
    );
    println!("  rays {} ({:.2} M rays/s)", r.rays, r.rays_per_second / 1e6);
    println!(
        "  import {:.1} ms, write {:.1} ms",
        result.import_seconds.unwrap_or_default() * 1e3,
        result.write_seconds.unwrap_or_default() * 1e3
    );
    for f in &r.faces {
        let layer: String = f
            .layer_coverage
            .iter()
            .enumerate()
            .map(|(k, c)| format!(", layer {} {:5.1}%", k + 1, c * 100.0))
            .collect();
        println!(
            "  face {:>2}: {:>4}x{:<4} coverage {:5.1}%{layer}",
            f.face.name(),
            f.width,
            f.height,
            f.coverage * 100.0
        );
    }
}

/// A bake's refusal in the words of `relief bake`'s flags: the library speaks of the options
/// (the resolution, the sample count), which this command sets from `--resolution`,
/// `--samples` and `--layers`; the same words as before the library stopped naming flags.
fn flag_message(e: &BakeError) -> String {
    match e {
        BakeError::ZeroResolution => "invalid option: --resolution must be at least 1".into(),
        BakeError::ZeroSamples => "invalid option: --samples must be at least 1".into(),
        BakeError::Layers { layers } => {
            format!(
                "invalid option: --layers must be auto or 1 to {}, not {layers}",
                relief_core::MAX_LAYERS
            )
        }
        BakeError::TooBig { what, needed, cap } => {
            format!("a {what} bake would need about {needed}, over the memory cap of {cap}; lower --resolution or --samples")
        }
        BakeError::LayerFraction { .. } | BakeError::NoFaces | BakeError::EmptyMesh => e.to_string(),
    }
}
