//! `relief`: bake polygon models into relief textures, inspect the result.
//!
//! Exit codes: 0 success, 1 a model or asset failed (the message names the file), 2 bad
//! command-line usage.

mod bake_cmd;
mod info_cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "relief", version, about = "Bake polygon models into six-face relief textures and inspect them")]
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(args) => bake_cmd::run(args),
        Command::Info(args) => info_cmd::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
