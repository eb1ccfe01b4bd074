//! The project's commands: `cargo xtask <command>`.
//!
//! - `synth`: render the default synthetic dataset in the VOC / SBD /
//!   PASCAL3D+ layout (and the 3DObject-shaped turntable set), cached under
//!   `target/carseg3d/`;
//! - `train`: the unary model and the learnt weights of the four models;
//! - `eval`: the experiments, `metrics.json`, `report.md`, overlays and
//!   `index.html` in `target/eval/`;
//! - `infer`: one image — segmentation given a pose, pose given a mask,
//!   or both by alternating minimisation;
//! - `model`: a mixture of 3-D car models (`mixture.json`) from car meshes
//!   (a mean shape and k-medoids exemplars) or the blueprints' mean cars;
//! - `tidy`: the dependency rules (also a unit test).
#![allow(clippy::print_stdout)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod common;
mod data;
mod eval;
mod infer;
mod model;
mod modelfile;
mod plot;
mod report;
mod tidy;
mod train;
mod train_real;

/// The project's commands.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about)]
struct Cli {
    /// Worker threads (0: one per core).
    #[arg(long, global = true, default_value_t = 0)]
    threads: usize,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render the synthetic dataset (VOC/SBD/PASCAL3D+ layout, turntable).
    Synth(data::SynthArgs),
    /// Train the unaries and learn the models' weights.
    Train(train::TrainArgs),
    /// Run the experiments and write the report.
    Eval(eval::EvalArgs),
    /// Segmentation and pose of one image (mask.png, pose.json, overlay.png).
    Infer(infer::InferArgs),
    /// Build a mixture of 3-D car models (mixture.json) from meshes.
    Model(model::ModelArgs),
    /// Check crate dependencies against the table in docs/architecture.md.
    Tidy,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = common::set_threads(cli.threads) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let result = match cli.command {
        Command::Synth(a) => data::synth(&a).map(|_| ()),
        Command::Train(a) => train::run(&a),
        Command::Eval(a) => eval::run(&a),
        Command::Infer(a) => infer::run(&a),
        Command::Model(a) => model::run(&a),
        Command::Tidy => {
            let problems = tidy::check(&tidy::workspace_root());
            if problems.is_empty() {
                println!("tidy: ok");
                Ok(())
            } else {
                for p in &problems {
                    eprintln!("{p}");
                }
                Err(format!("tidy: {} problem(s)", problems.len()))
            }
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
