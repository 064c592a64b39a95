//! `relief export`: a relief asset as one glTF 2.0 binary an engine can load (relief-core's
//! `export`; docs/format.md "glTF export").

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;

#[derive(Args)]
pub struct ExportArgs {
    /// The relief asset (NAME.relief/).
    asset: PathBuf,
    /// The GLB file to write (replaced atomically).
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(args: ExportArgs) -> Result<ExitCode> {
    let object = relief_core::read_asset(&args.asset)?;
    let bytes = relief_core::export::to_glb(&object);
    relief_core::write_file_atomic(&args.output, &bytes).with_context(|| format!("{}: cannot write", args.output.display()))?;
    println!(
        "{} -> {} ({} faces and layers, {:.1} KiB)",
        args.asset.display(),
        args.output.display(),
        object.bases().count(),
        bytes.len() as f64 / 1024.0
    );
    Ok(ExitCode::SUCCESS)
}
