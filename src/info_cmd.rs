//! `relief info`: summarise an asset.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct InfoArgs {
    /// The asset directory (NAME.relief).
    asset: PathBuf,
    /// Print a machine-readable JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: InfoArgs) -> Result<ExitCode> {
    let object = relief_core::read_asset(&args.asset)?;
    let b = &object.relief_box;
    let summarise = |layer: u32, face: &relief_core::Face, tex: &relief_core::ReliefTexture| {
        let depths: Vec<f32> = tex
            .normal_depth
            .iter()
            .zip(&tex.color)
            .filter(|(_, c)| c[3] > 0)
            .map(|(n, _)| n[3])
            .collect();
        let (lo, hi) = depths
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &d| (lo.min(d), hi.max(d)));
        serde_json::json!({
            "face": face.name(), "layer": layer, "width": tex.width, "height": tex.height, "coverage": tex.coverage(),
            "levels": object.level_count(*face, layer),
            "depth_min": if depths.is_empty() { None } else { Some(lo) },
            "depth_max": if depths.is_empty() { None } else { Some(hi) },
        })
    };
    let faces: Vec<_> = object.faces.iter().map(|(f, t)| summarise(0, f, t)).collect();
    let layers: Vec<_> = object
        .bases()
        .filter(|&(_, l, _)| l > 0)
        .map(|(f, l, t)| summarise(l, &f, t))
        .collect();
    let summary = serde_json::json!({
        "asset": args.asset,
        "source": object.source,
        "bake": object.bake,
        "box": { "min": b.min, "max": b.max(), "texel_size": b.texel_size, "texels": b.texels },
        "texture_bytes": object.byte_size(),
        "faces": faces,
        "layers": layers,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!("{}", args.asset.display());
    println!(
        "  source   {} ({} triangles, {})",
        object.source.file, object.source.triangles, object.source.hash
    );
    println!(
        "  bake     resolution {}, {}×{} samples, {} layer(s), {}",
        object.bake.resolution, object.bake.samples, object.bake.samples, object.bake.layers, object.bake.tool
    );
    println!(
        "  box      {:?} – {:?}, texel {:.6}, {:?} texels",
        b.min.to_array(),
        b.max().to_array(),
        b.texel_size,
        b.texels
    );
    for f in faces.iter().chain(&layers) {
        println!(
            "  {} {:>2}  {:>4}x{:<4} coverage {:5.1}%  depth {}  {} levels",
            match f["layer"].as_u64() {
                Some(l) if l > 0 => format!("layer {l}"),
                _ => "face".into(),
            },
            f["face"].as_str().unwrap_or(""),
            f["width"],
            f["height"],
            f["coverage"].as_f64().unwrap_or(0.0) * 100.0,
            match (f["depth_min"].as_f64(), f["depth_max"].as_f64()) {
                (Some(lo), Some(hi)) => format!("{lo:.3}–{hi:.3}"),
                _ => "empty".into(),
            },
            f["levels"]
        );
    }
    println!("  memory   {:.1} MiB of textures", object.byte_size() as f64 / (1 << 20) as f64);
    Ok(ExitCode::SUCCESS)
}
