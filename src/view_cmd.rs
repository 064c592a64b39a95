//! `relief view`: an interactive window on a relief asset, optionally beside its mesh.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Result;
use clap::Args;
use relief_render::viewer::{self, ViewerOptions};
use relief_render::{Material, Variant};

#[derive(Args)]
pub struct ViewArgs {
    /// The relief asset directory (NAME.relief).
    asset: PathBuf,
    /// The source model, to toggle to the direct mesh render with `M` for comparison.
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Base-colour texture for the --mesh model when its files name none (default: the texture the asset was baked with).
    #[arg(long, requires = "mesh")]
    mesh_texture: Option<PathBuf>,
    /// Initial pre-warp variant (switch with V or 1-6): a CPU variant or gpu. Default: gpu on
    /// a hardware adapter, else one-pass, the most accurate CPU variant by the eval.
    #[arg(long, value_parser = |s: &str| s.parse::<Variant>().map_err(|e| e.to_string()))]
    variant: Option<Variant>,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 40.0, value_parser = crate::render_cmd::parse_fov, allow_negative_numbers = true)]
    fov: f64,
    /// Refuse to open an asset (and mesh) estimated to need more memory than this many MiB.
    #[arg(long, default_value_t = relief_core::DEFAULT_MEMORY_CAP >> 20)]
    max_memory_mib: u64,
}

pub fn run(args: ViewArgs) -> Result<ExitCode> {
    let object = Arc::new(relief_core::read_asset(&args.asset)?);
    let mesh = match &args.mesh {
        Some(path) => Some(crate::mesh_arg::load(path, args.mesh_texture.as_deref(), &args.asset, &object)?),
        None => None,
    };
    // The window's surface and targets (960×720, G-buffer) and what the objects hold.
    let needed = relief_render::memory::target_bytes(960, 720, true, 1)
        + relief_render::memory::relief_bytes(&object)
        + mesh.as_ref().map_or(0, relief_render::memory::mesh_bytes);
    crate::render_cmd::check_memory(&format!("viewing {}", args.asset.display()), needed, args.max_memory_mib)?;
    eprintln!("left drag: orbit · wheel: zoom · right or shift+left drag: light · V/1-6: variant · M: mesh/relief · B: both · Esc: quit");
    viewer::run(ViewerOptions {
        object,
        mesh,
        variant: args.variant,
        material: Material::default(),
        fov_y_deg: args.fov,
        size: (960, 720),
    })?;
    Ok(ExitCode::SUCCESS)
}
