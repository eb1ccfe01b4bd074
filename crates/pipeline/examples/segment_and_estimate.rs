//! Segmentation and pose of the car in one image with a model folder (as
//! `cargo xtask train` writes it: `model.json`, `wireframe.json`,
//! `unary.json`; the committed `fixtures/models/default` by default).
//!
//! `cargo run --release -p pipeline --example segment_and_estimate -- IMG.png [--model DIR] [--max-expansions N]`
//! prints last `azimuth_deg=… depth_m=… car_pixels=… iterations=… seconds=…`.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;

use pipeline::{
    segment_and_estimate, EstimateParams, FrameParams, JointParams, Model, PoseParams, Weights,
};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let image = args
        .first()
        .ok_or("usage: segment_and_estimate IMG.png [--model DIR] [--max-expansions N]")?;
    let opt = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1));
    let dir = opt("--model").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/default")
    });
    let budget: u64 = opt("--max-expansions").map(|v| v.parse()).transpose()?.unwrap_or(20_000);
    let read = |name: &str| {
        std::fs::read_to_string(dir.join(name))
            .map_err(|e| format!("{}: {e}", dir.join(name).display()))
    };
    let meta: serde_json::Value = serde_json::from_str(&read("model.json")?)?;
    let w: [f64; 5] = serde_json::from_value(meta["weights"]["volume"].clone())
        .map_err(|e| format!("model.json: weights.volume: {e}"))?;
    let frame: FrameParams = serde_json::from_value(meta["frame"].clone())
        .map_err(|e| format!("model.json: frame: {e}"))?;
    let model = Model {
        frame,
        unary: pipeline::appearance::UnaryModel::from_json(&read("unary.json")?)?,
        wireframe: pipeline::hog3d::Wireframe::from_json(&read("wireframe.json")?)?,
        weights: Weights::from_array(w),
        // The model folder's detector, if it has one (its box narrows the
        // pose searches).
        detector: match read("detector.json") {
            Ok(t) => Some(serde_json::from_str(&t).map_err(|e| format!("detector.json: {e}"))?),
            Err(_) => None,
        },
    };
    let img = image::open(image).map_err(|e| format!("{image}: {e}"))?.to_rgb8();
    let params = EstimateParams {
        joint: JointParams {
            pose: PoseParams { max_expansions: Some(budget), ..PoseParams::default() },
            max_iterations: 3,
            ..JointParams::default()
        },
        ..EstimateParams::default()
    };
    let e = segment_and_estimate(&img, &model, &params)?;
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
