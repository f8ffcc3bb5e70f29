//! svdist: synthetic surround-view fisheye datasets with exact ground truth, and distance
//! networks trained on them. This binary is a thin CLI over the workspace crates.

mod cli;
mod experiment;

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
    /// Render a WoodScape-compatible dataset: images, distance, semantics, calibration, splits.
    Generate(cli::generate::GenerateArgs),
    /// Validate a dataset and summarise it; `--preview` writes a contact sheet of one frame.
    Inspect(cli::inspect::InspectArgs),
    /// Train the distance network (with C_t, or without as the baseline) on a dataset's train split.
    Train(cli::train::TrainArgs),
    /// Evaluate a run on a split: the seven metrics per camera, as a table and JSON.
    Eval(cli::eval::EvalArgs),
    /// Predict distance for one image and its calibration: an EXR and a colour-mapped PNG.
    Predict(cli::predict::PredictArgs),
    /// The experiments svdist exists for.
    #[command(subcommand)]
    Experiment(cli::experiment::ExperimentCommand),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Calib(args) => cli::calib::run(args),
        Command::ExportScene(args) => cli::export_scene::run(args),
        Command::Generate(args) => cli::generate::run(args),
        Command::Inspect(args) => cli::inspect::run(args),
        Command::Train(args) => cli::train::run(args),
        Command::Eval(args) => cli::eval::run(args),
        Command::Predict(args) => cli::predict::run(args),
        Command::Experiment(command) => cli::experiment::run(command),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each once: many errors already print their cause, and `{:#}` would
/// print it again.
fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if !text.contains(&part) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&part);
        }
    }
    text
}
