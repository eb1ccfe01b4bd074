//! Max-flow of a DIMACS file, timed like the PyMaxflow peer
//! (`../shared/peers/peer_maxflow.py`): the graph is rebuilt before every
//! run (untimed) and only `maxflow()` is timed; the median of the timed runs
//! is printed.
//!
//! ```text
//! cargo run --release -p maxflow --example dimacs -- FILE.max [--runs 5] [--warmup 1]
//! ```
//! Last line: `flow=<value> seconds=<median max-flow time>`.
#![allow(clippy::print_stdout)]

use std::fs::File;
use std::io::BufReader;
use std::process::ExitCode;
use std::time::Instant;

use maxflow::{Capacity, Dimacs, Segment};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Max-flow of a DIMACS file, timed.
#[derive(clap::Parser)]
struct Args {
    /// The DIMACS max-flow problem.
    path: String,
    /// Timed runs (the median is printed).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    runs: u32,
    /// Untimed runs before them.
    #[arg(long, default_value_t = 1)]
    warmup: u32,
}

fn run() -> Result<(), String> {
    let args: Args = clap::Parser::parse();
    let (path, runs, warmup) = (args.path, args.runs as usize, args.warmup as usize);
    let file = File::open(&path).map_err(|e| format!("{path}: {e}"))?;
    let problem = Dimacs::read(BufReader::new(file)).map_err(|e| format!("{path}: {e}"))?;

    // 32-bit capacities are exact when the total capacity fits (no flow or
    // residual can exceed it) and make arcs 12 bytes instead of 16.
    if i32::try_from(problem.total_capacity()).is_ok() {
        measure::<i32>(&path, &problem, runs, warmup)
    } else {
        measure::<i64>(&path, &problem, runs, warmup)
    }
}

fn measure<T: Capacity>(
    path: &str,
    problem: &Dimacs,
    runs: usize,
    warmup: usize,
) -> Result<(), String> {
    let mut times = Vec::with_capacity(runs);
    let mut flows = Vec::with_capacity(runs);
    let mut last = None;
    for k in 0..warmup + runs {
        let mut g = problem.to_graph_as::<T>().map_err(|e| format!("{path}: {e}"))?;
        let t0 = Instant::now();
        let f = g.maxflow();
        let dt = t0.elapsed().as_secs_f64();
        if k >= warmup {
            times.push(dt);
            flows.push(f);
        }
        last = Some(g);
    }
    if flows.windows(2).any(|w| w[0] != w[1]) {
        return Err(format!("runs disagree on the flow: {flows:?}"));
    }
    let g = last.ok_or("no run")?;
    let sink_side =
        (0..g.graph.node_count()).filter(|&i| g.graph.what_segment(i) == Segment::Sink).count();
    let info = g.graph.info();
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    println!(
        "info: capacity={} nodes={} edges={} source_side_nodes={} growths={} augmentations={} orphans={} min={:.6} max={:.6}",
        std::any::type_name::<T>(),
        g.graph.node_count() + 2,
        g.graph.edge_count(),
        g.graph.node_count() - sink_side,
        info.growths,
        info.augmentations,
        info.orphans,
        times[0],
        times[times.len() - 1]
    );
    println!("flow={} seconds={median:.6}", flows[0]);
    Ok(())
}
