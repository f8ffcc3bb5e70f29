//! svdist: synthetic surround-view fisheye datasets with exact ground truth, and distance
//! networks trained on them. This binary is a thin CLI over the workspace crates.

mod cli;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "svdist",
    version,
    about = "Synthetic surround-view fisheye datasets with exact ground truth"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a calibration file: model, size, principal point, θ_max, fields of view.
    Calib(cli::calib::CalibArgs),
    /// Write a generated scene at one instant as a .glb (classes and instance ids in node extras).
    ExportScene(cli::export_scene::ExportSceneArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Calib(args) => cli::calib::run(args),
        Command::ExportScene(args) => cli::export_scene::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
