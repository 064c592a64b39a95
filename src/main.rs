//! `relief`: bake polygon models into relief textures, inspect the result.
//!
//! Exit codes: 0 success, 1 a model or asset failed (the message names the file), 2 bad
//! command-line usage.

// The argument structs' doc comments are the `--help` texts, written for a terminal: their
// `[,DISTANCE]` and `[:R,G,B]` are optional parts of a value, not links.
#![allow(rustdoc::broken_intra_doc_links)]

mod bake_cmd;
mod build_cmd;
mod eval_cmd;
mod eval_scene;
mod export_cmd;
mod info_cmd;
mod mesh_arg;
mod render_cmd;
mod scene_arg;
mod size_arg;
mod view_cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "relief",
    version,
    about = "Bake polygon models into six-face relief textures and inspect them"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Parsed once per run: the size of the largest arguments does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Bake OBJ or glTF/GLB models into relief assets (NAME.relief/ directories).
    Bake(bake_cmd::BakeArgs),
    /// Build the relief assets a scene file's views need (faces, resolution), incrementally.
    Build(build_cmd::BuildArgs),
    /// Write a relief asset as one glTF 2.0 binary (GLB) for an engine: face quads with
    /// their textures, and the relief in a vendor extension.
    Export(export_cmd::ExportArgs),
    /// Summarise a relief asset.
    Info(info_cmd::InfoArgs),
    /// Render a still of a relief asset (and of its mesh with the same camera).
    Render(render_cmd::RenderArgs),
    /// Open an interactive window on a relief asset.
    View(view_cmd::ViewArgs),
    /// Evaluate accuracy and speed of every method against the mesh (into ./relief-eval/).
    Eval(eval_cmd::EvalArgs),
}

/// Headless commands render offscreen and need no display: keep Mesa's device-selection
/// layer (an implicit Vulkan layer that connects to a Wayland display to rank GPUs, and
/// prints "XDG_RUNTIME_DIR is invalid" twice where there is none) out of them, unless the
/// user set its switch. Called while the process has a single thread.
fn quiet_headless_vulkan(command: &Command) {
    let headless = matches!(command, Command::Render(_) | Command::Eval(_) | Command::Build(_));
    if headless && std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}

/// Output piped into a reader that stops early (`relief info A | head`) ends the process
/// quietly, as for other command-line tools, instead of a panic on the failed write: Rust
/// ignores SIGPIPE by default; this restores the usual action.
fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called first in main, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    default_sigpipe();
    let cli = Cli::parse();
    quiet_headless_vulkan(&cli.command);
    let result = match cli.command {
        Command::Bake(args) => bake_cmd::run(args),
        Command::Build(args) => build_cmd::run(args),
        Command::Export(args) => export_cmd::run(args),
        Command::Info(args) => info_cmd::run(args),
        Command::Render(args) => render_cmd::run(args),
        Command::View(args) => view_cmd::run(args),
        Command::Eval(args) => eval_cmd::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
