//! DPM HOG features of a PNG image, timed like the peers
//! (`../shared/peers/peer_hog.py`): decoding untimed, the median of
//! `--runs` computations printed.
//!
//! ```text
//! cargo run --release -p hog3d --example hog -- IMG.png [--runs 5]
//! ```
//! Last line: `cells=<w>x<h> dims=31 seconds=<HOG time>`.
#![allow(clippy::print_stdout)]

use std::process::ExitCode;
use std::time::Instant;

use hog3d::{hog, HogParams};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// HOG of an image, timed.
#[derive(clap::Parser)]
struct Args {
    /// The image.
    path: String,
    /// Timed runs (the median is printed).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    runs: u32,
}

fn run() -> Result<(), String> {
    let Args { path, runs } = clap::Parser::parse();
    let img = image::open(&path).map_err(|e| format!("{path}: {e}"))?.to_rgb8();
    let p = HogParams::default();
    let mut f = hog(&img, &p).map_err(|e| e.to_string())?;
    let mut times = Vec::new();
    for _ in 0..runs {
        let t0 = Instant::now();
        f = hog(&img, &p).map_err(|e| e.to_string())?;
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let l1: f64 = f.data().iter().map(|&v| v as f64).sum();
    println!("info: size={}x{} l1={l1:.4} min={:.6}", img.width(), img.height(), times[0]);
    println!("cells={}x{} dims=31 seconds={:.6}", f.width(), f.height(), times[times.len() / 2]);
    Ok(())
}
