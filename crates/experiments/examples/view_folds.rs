//! The viewpoint classifier alone on Stanford-Cars-3D crops, by K-fold
//! cross-validation (crop `i` in fold `i mod K`): each fold's crops are
//! classified by a classifier learnt from the other folds' crops, with the
//! settings given, and the 8-way accuracy of its most probable sector is
//! printed.
//!
//! `cargo run --release -p experiments --example view_folds -- ROOT [--folds 5] [--iterations 400] [--l2 0.02] [--cells-x 16] [--cells-y 8]`
//! prints last `name=view_folds value=<accuracy %> seconds=…`.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use datasets::stanford3d::Stanford3dRoot;
use detector::{view_bin, ViewClassifier, ViewExample, ViewParams};

#[derive(Parser)]
struct Args {
    /// The Stanford-Cars-3D folder.
    root: PathBuf,
    #[arg(long, default_value_t = 5)]
    folds: usize,
    #[arg(long, default_value_t = ViewParams::default().iterations)]
    iterations: usize,
    #[arg(long, default_value_t = ViewParams::default().l2)]
    l2: f64,
    #[arg(long, default_value_t = ViewParams::default().cells_x)]
    cells_x: usize,
    #[arg(long, default_value_t = ViewParams::default().cells_y)]
    cells_y: usize,
}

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
    let args = Args::parse();
    if args.folds < 2 {
        return Err("--folds: at least 2".into());
    }
    let start = Instant::now();
    let root = Stanford3dRoot::new(&args.root);
    let poses = root.poses()?;
    let mut crops = Vec::new();
    for c in root.crops()? {
        let p = root.crop_path(&c);
        let truth = poses.get(&c).ok_or_else(|| format!("{}: no pose annotation", p.display()))?;
        crops.push((
            image::open(&p).map_err(|e| format!("{}: {e}", p.display()))?.to_rgb8(),
            truth.paper_azimuth(),
        ));
    }
    let params = ViewParams {
        iterations: args.iterations,
        l2: args.l2,
        cells_x: args.cells_x,
        cells_y: args.cells_y,
        ..ViewParams::default()
    };
    let whole = |im: &image::RgbImage| {
        [0.0, 0.0, f64::from(im.width()) - 1.0, f64::from(im.height()) - 1.0]
    };
    let mut right = 0;
    for f in 0..args.folds {
        let train: Vec<ViewExample<'_>> = crops
            .iter()
            .enumerate()
            .filter(|(i, _)| i % args.folds != f)
            .map(|(_, (im, a))| ViewExample { image: im, bbox: whole(im), azimuth: *a })
            .collect();
        let clf = ViewClassifier::train(&train, &params)?;
        for (_, (im, a)) in crops.iter().enumerate().filter(|(i, _)| i % args.folds == f) {
            let lp = clf.log_probs(im, whole(im))?;
            let best = (0..lp.len()).max_by(|&x, &y| lp[x].total_cmp(&lp[y])).unwrap_or(0);
            right += usize::from(best == view_bin(*a, params.bins));
        }
    }
    let acc = 100.0 * right as f64 / crops.len() as f64;
    println!("name=view_folds value={acc:.2} seconds={:.2}", start.elapsed().as_secs_f64());
    Ok(())
}
