//! Delaunay triangulation of a point file (one `x y` per line), timed like
//! the scipy peer (`../shared/peers/peer_delaunay.py`): parsing untimed,
//! the median of `--runs` triangulations printed.
//!
//! ```text
//! cargo run --release -p volume-bounds --example delaunay -- POINTS.txt [--runs 5] [--alpha-shape W H]
//! ```
//! Last line: `triangles=<n> seconds=<median time>`. With `--alpha-shape W H`
//! it also times the alpha shape (triangulation + filter + raster) on a
//! `W × H` image.
#![allow(clippy::print_stdout)]

use std::process::ExitCode;
use std::time::Instant;

use glam::DVec2;
use volume_bounds::{alpha_shape, delaunay, AlphaParams};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A triangulation (and the alpha shape) of a point file, timed.
#[derive(clap::Parser)]
struct Args {
    /// The points, one `x y` per line.
    path: String,
    /// Timed runs (the median is printed).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    runs: u32,
    /// Also time the alpha shape on a `W × H` image.
    #[arg(long, num_args = 2, value_names = ["W", "H"])]
    alpha_shape: Option<Vec<u32>>,
}

fn run() -> Result<(), String> {
    let args: Args = clap::Parser::parse();
    let (path, runs) = (args.path, args.runs as usize);
    let alpha = args.alpha_shape.map(|v| (v[0], v[1]));
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    let mut pts = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{path}:{}: {e}", k + 1))?;
        match v.as_slice() {
            [] => {}
            [x, y] => pts.push(DVec2::new(*x, *y)),
            _ => return Err(format!("{path}:{}: expected `x y`", k + 1)),
        }
    }
    let mut times = Vec::new();
    let mut tris = 0;
    for k in 0..=runs {
        let t0 = Instant::now();
        let t = delaunay(&pts).map_err(|e| format!("{path}: {e}"))?;
        let dt = t0.elapsed().as_secs_f64();
        tris = t.map_or(0, |t| t.len());
        if k > 0 {
            times.push(dt);
        }
    }
    times.sort_by(f64::total_cmp);
    if let Some((w, h)) = alpha {
        let mut at = Vec::new();
        for _ in 0..runs {
            let t0 = Instant::now();
            let hull =
                alpha_shape(&pts, w, h, &AlphaParams::default()).map_err(|e| e.to_string())?;
            at.push(t0.elapsed().as_secs_f64());
            std::hint::black_box(hull);
        }
        at.sort_by(f64::total_cmp);
        println!("info: alpha_shape_seconds={:.6}", at[at.len() / 2]);
    }
    println!("info: points={} min={:.6} max={:.6}", pts.len(), times[0], times[times.len() - 1]);
    println!("triangles={tris} seconds={:.6}", times[times.len() / 2]);
    Ok(())
}
