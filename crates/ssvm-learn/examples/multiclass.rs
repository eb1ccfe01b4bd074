//! Trains the Crammer–Singer multiclass SVM with BCFW on a text file of
//! `label f1 … fd` lines (as `../shared/peers/gen_inputs.py` writes
//! `ssvm_train.txt`).
//!
//! ```text
//! cargo run --release -p ssvm-learn --example multiclass -- TRAIN.txt \
//!     [--lambda L] [--passes N] [--gap G] [--nonneg] [--sampling perm|uniform]
//!     [--no-averaging] [--minibatch B] [--seed S] [--weights-out W.json]
//! ```
//! Defaults: λ = 1/n, 700 passes, permutation sampling (on this problem it
//! reaches a given primal in fewer passes than uniform sampling), a gap
//! check every 10 passes, stop at gap ≤ 1e-3. `MULTICLASS_VERBOSE=1`
//! prints every gap check to stderr.
//! Last line: `primal=<P> dual=<D> gap=<G> seconds=<training time>`. The
//! weights file is a JSON `classes × features` matrix, written to a
//! temporary name and renamed.
#![allow(clippy::print_stdout)]

use std::ops::ControlFlow;
use std::process::ExitCode;

use ssvm_learn::{bcfw, BcfwParams, Multiclass, Sampling};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// BCFW on a multiclass SVM problem.
#[derive(clap::Parser)]
struct Args {
    /// The training file (`label f1 … fd` lines).
    path: String,
    /// λ (default 1/n).
    #[arg(long)]
    lambda: Option<f64>,
    /// Passes at most.
    #[arg(long, default_value_t = 700)]
    passes: usize,
    /// Stop at this duality gap.
    #[arg(long, default_value_t = 1e-3)]
    gap: f64,
    /// Examples per block step.
    #[arg(long)]
    minibatch: Option<usize>,
    /// The sampling seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Keep w ≥ 0.
    #[arg(long)]
    nonneg: bool,
    /// The order of the examples.
    #[arg(long, default_value = "perm", value_parser = ["perm", "uniform"])]
    sampling: String,
    /// No weighted averaging of the iterates.
    #[arg(long)]
    no_averaging: bool,
    /// Write the weights (JSON, classes × features) here.
    #[arg(long)]
    weights_out: Option<String>,
}

fn run() -> Result<(), String> {
    let args: Args = clap::Parser::parse();
    let d = BcfwParams::default();
    let params = BcfwParams {
        max_passes: args.passes,
        sampling: if args.sampling == "uniform" {
            Sampling::Uniform
        } else {
            Sampling::Permutation
        },
        gap_check: 10,
        gap_threshold: args.gap,
        lambda: args.lambda,
        minibatch: args.minibatch.unwrap_or(d.minibatch),
        seed: args.seed.unwrap_or(d.seed),
        nonneg: args.nonneg,
        weighted_averaging: !args.no_averaging,
        ..d
    };
    let (path, out) = (args.path, args.weights_out);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    let (model, data) = Multiclass::read_text(&text).map_err(|e| format!("{path}: {e}"))?;
    let verbose = std::env::var_os("MULTICLASS_VERBOSE").is_some();
    let (w, info) = bcfw(&model, &data, &params, |p| {
        if let (true, Some(r)) = (verbose, p.report) {
            eprintln!(
                "pass {:4} primal {:.6} dual {:.6} gap {:.3e}",
                p.pass, r.primal, r.dual, r.gap
            );
        }
        ControlFlow::Continue(())
    })
    .map_err(|e| e.to_string())?;
    let seconds = info.elapsed.as_secs_f64();
    let direct = model.primal(&w, &data, info.lambda);
    println!(
        "info: n={} d={} k={} lambda={} passes={} oracle_calls={} stop={:?} train_acc={:.4} primal_recomputed={direct:.6}",
        data.len(),
        model.features(),
        model.classes(),
        info.lambda,
        info.passes,
        info.oracle_calls,
        info.stop,
        model.accuracy(&w, &data)
    );
    if let Some(out) = out {
        let rows: Vec<&[f64]> = w.chunks_exact(model.features()).collect();
        let json = serde_json::to_string(&rows).map_err(|e| e.to_string())?;
        let tmp = format!("{out}.tmp");
        std::fs::write(&tmp, json).map_err(|e| format!("{tmp}: {e}"))?;
        std::fs::rename(&tmp, &out).map_err(|e| format!("{out}: {e}"))?;
    }
    println!(
        "primal={:.6} dual={:.6} gap={:.3e} seconds={seconds:.3}",
        info.last.primal, info.last.dual, info.last.gap
    );
    Ok(())
}
