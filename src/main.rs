//! `relief`: bake polygon models into relief textures, inspect the result.
//!
//! Exit codes: 0 success, 1 a model or asset failed (the message names the file), 2 bad
//! command-line usage.

mod bake_cmd;
mod eval_cmd;
mod info_cmd;
mod mesh_arg;
mod render_cmd;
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

#[derive(Subcommand)]
enum Command {
    /// Bake OBJ or glTF/GLB models into relief assets (NAME.relief/ directories).
    Bake(bake_cmd::BakeArgs),
    /// Summarise a relief asset.
    Info(info_cmd::InfoArgs),
    /// Render a still of a relief asset (and of its mesh with the same camera).
    Render(render_cmd::RenderArgs),
    /// Open an interactive window on a relief asset.
    View(view_cmd::ViewArgs),
    /// Evaluate accuracy and speed of every method against the mesh (docs/results/).
    Eval(eval_cmd::EvalArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(args) => bake_cmd::run(args),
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
