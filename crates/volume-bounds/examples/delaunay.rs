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

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mut path = None;
    let mut runs = 5usize;
    let mut alpha: Option<(u32, u32)> = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--runs" => {
                runs = args.next().and_then(|v| v.parse().ok()).ok_or("--runs needs a count")?
            }
            "--alpha-shape" => {
                let w =
                    args.next().and_then(|v| v.parse().ok()).ok_or("--alpha-shape needs W H")?;
                let h =
                    args.next().and_then(|v| v.parse().ok()).ok_or("--alpha-shape needs W H")?;
                alpha = Some((w, h));
            }
            _ if path.is_none() => path = Some(a),
            _ => return Err(format!("unexpected argument `{a}`")),
        }
    }
    let path = path.ok_or("usage: delaunay POINTS.txt [--runs N] [--alpha-shape W H]")?;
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
    let runs = runs.max(1);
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
