//! Trains the sliding-window detector on synthetic scenes and reports how
//! often its best box overlaps the car on new ones.
//!
//! `cargo run --release -p detector --example detector -- [--train N] [--test M] [--c C] [--components K]`
//! prints last `hit_rate=… mean_iou=… train_seconds=… seconds=…` (seconds: detection per image).

#![allow(clippy::print_stdout)]

use std::process::ExitCode;
use std::time::Instant;

use detector::{voc_overlap, Detector, DetectorImage, DetectorParams};
use synth::SceneParams;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The detector trained and tested on synthetic scenes.
#[derive(clap::Parser)]
struct Args {
    /// Training scenes.
    #[arg(long, default_value_t = 100)]
    train: u64,
    /// Test scenes.
    #[arg(long, default_value_t = 40)]
    test: u64,
    /// The SVM's C (default: `DetectorParams`').
    #[arg(long)]
    c: Option<f64>,
    /// Mixture components (default: `DetectorParams`').
    #[arg(long)]
    components: Option<usize>,
    /// Print every test scene's box.
    #[arg(long)]
    verbose: bool,
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = clap::Parser::parse();
    let (ntrain, ntest) = (args.train, args.test);
    let params = SceneParams::default();
    let scenes: Vec<_> = (0..ntrain + ntest)
        .map(|k| synth::render_scene(&params, 1000 + k))
        .collect::<Result<_, _>>()?;
    let (train, test) = scenes.split_at(ntrain as usize);
    let imgs: Vec<DetectorImage<'_>> = train
        .iter()
        .map(|s| DetectorImage {
            image: &s.image,
            boxes: s.bbox.map(|b| b.map(f64::from)).into_iter().collect(),
            ignore: vec![],
        })
        .collect();
    let d = DetectorParams::default();
    let dp = DetectorParams {
        c: args.c.unwrap_or(d.c),
        components: args.components.unwrap_or(d.components),
        ..d
    };
    let t = Instant::now();
    let det = Detector::train(&imgs, &dp)?;
    let train_s = t.elapsed().as_secs_f64();
    let (mut hits, mut sum, mut secs) = (0, 0.0, 0.0);
    for s in test {
        let t = Instant::now();
        let best = det.best(&s.image)?;
        secs += t.elapsed().as_secs_f64();
        let ov = match (best, s.bbox) {
            (Some(b), Some(g)) => voc_overlap(b.bbox, g.map(f64::from)),
            _ => 0.0,
        };
        if args.verbose {
            println!(
                "{}: truth {:?} best {:?} iou {ov:.2}",
                s.seed,
                s.bbox,
                best.map(|b| (b.bbox.map(|v| v.round()), b.score, b.component))
            );
        }
        hits += usize::from(ov > 0.5);
        sum += ov;
    }
    let n = test.len().max(1) as f64;
    println!(
        "hit_rate={:.3} mean_iou={:.3} train_seconds={train_s:.1} seconds={:.3}",
        hits as f64 / n,
        sum / n,
        secs / n
    );
    Ok(())
}
