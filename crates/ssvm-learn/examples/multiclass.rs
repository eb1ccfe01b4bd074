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

fn value<T: std::str::FromStr>(flag: &str, v: Option<String>) -> Result<T, String> {
    let v = v.ok_or(format!("{flag} needs a value"))?;
    v.parse().map_err(|_| format!("{flag}: `{v}` is not valid"))
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mut path = None;
    let mut params = BcfwParams {
        max_passes: 700,
        sampling: Sampling::Permutation,
        gap_check: 10,
        gap_threshold: 1e-3,
        ..BcfwParams::default()
    };
    let mut out = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--lambda" => params.lambda = Some(value(&a, args.next())?),
            "--passes" => params.max_passes = value(&a, args.next())?,
            "--gap" => params.gap_threshold = value(&a, args.next())?,
            "--minibatch" => params.minibatch = value(&a, args.next())?,
            "--seed" => params.seed = value(&a, args.next())?,
            "--nonneg" => params.nonneg = true,
            "--sampling" => {
                params.sampling = match args.next().as_deref() {
                    Some("perm") => Sampling::Permutation,
                    Some("uniform") => Sampling::Uniform,
                    other => return Err(format!("--sampling: {other:?} is not perm or uniform")),
                }
            }
            "--no-averaging" => params.weighted_averaging = false,
            "--weights-out" => out = Some(args.next().ok_or("--weights-out needs a path")?),
            "-h" | "--help" => {
                println!(
                    "usage: multiclass TRAIN.txt [--lambda L] [--passes N] [--gap G] [--nonneg] \
                     [--sampling perm|uniform] [--no-averaging] [--minibatch B] [--seed S] \
                     [--weights-out W.json]"
                );
                return Ok(());
            }
            _ if path.is_none() => path = Some(a),
            _ => return Err(format!("unexpected argument `{a}`")),
        }
    }
    let path = path.ok_or("usage: multiclass TRAIN.txt [options] (see --help)")?;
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
