//! Segmentation and pose of the car in one image with a model folder (as
//! `cargo xtask train` writes it: `model.json`, `wireframe.json`,
//! `unary.json`; the committed `fixtures/models/default` by default).
//!
//! `cargo run --release -p pipeline --example segment_and_estimate -- IMG.png [--model DIR] [--max-expansions N]`
//! prints last `azimuth_deg=… depth_m=… car_pixels=… iterations=… seconds=…`.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;

use pipeline::{Estimator, EstimatorParams, Given, Model, MODEL_FILES};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Joint segmentation and pose of one image.
#[derive(clap::Parser)]
struct Args {
    /// The image.
    image: String,
    /// The model folder (default: the committed model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// The pose search's cell budget (default: the model's).
    #[arg(long)]
    max_expansions: Option<u64>,
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = clap::Parser::parse();
    let image = &args.image;
    let dir = args.model.unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/default")
    });
    let budget = args.max_expansions;
    let read = |name: &str| {
        std::fs::read_to_string(dir.join(name))
            .map_err(|e| format!("{}: {e}", dir.join(name).display()))
    };
    let [m, w, u, d] = MODEL_FILES;
    // The model folder's detector, if it has one (its box narrows the pose
    // searches).
    let detector = read(d).ok();
    let (model, _) = Model::from_files(&read(m)?, &read(w)?, &read(u)?, detector.as_deref())?;
    let img = image::open(image).map_err(|e| format!("{image}: {e}"))?.to_rgb8();
    let mut params = EstimatorParams::default();
    if budget.is_some() {
        params.joint.pose.max_expansions = budget;
    }
    let est = Estimator::new(model, params)?;
    let e = est.estimate(&img, Given::Nothing)?;
    eprintln!("times: {:?}; {} cells expanded", e.times, e.expanded);
    println!(
        "azimuth_deg={:.1} depth_m={:.2} car_pixels={} iterations={} seconds={:.2}",
        e.pose.azimuth.to_degrees(),
        e.pose.depth,
        e.mask.iter().filter(|&&m| m).count(),
        e.iterations,
        e.times.total
    );
    Ok(())
}
