//! Block-coordinate Frank–Wolfe for the structural SVM (Lacoste-Julien,
//! Jaggi, Schmidt & Pletscher, ICML 2013), as in the authors'
//! `solverBCFW.m`, with the non-negativity of specs/05 §3.

use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::model::StructuredModel;
use crate::rng::SplitMix64;

/// How blocks (training examples) are picked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sampling {
    /// With replacement, uniformly (`solverBCFW.m`'s default).
    Uniform,
    /// A fresh random permutation every pass.
    Permutation,
}

/// Settings of [`bcfw`]. `Default` is `solverBCFW.m`'s defaults, plus
/// `nonneg = false`; the paper's models need `nonneg = true` (§5: w ≥ 0
/// keeps the energies submodular).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BcfwParams {
    /// Regularisation weight λ; `None` = 1/n.
    pub lambda: Option<f64>,
    /// Largest number of passes over the data (200).
    pub max_passes: usize,
    /// Exact line search (on) or the step `2n/(k + 2n)` (off).
    pub line_search: bool,
    /// Output the weighted average `w̄` (on) or the last iterate.
    pub weighted_averaging: bool,
    /// Block sampling (uniform with replacement).
    pub sampling: Sampling,
    /// Passes between duality-gap checks (10); 0 = only at the end.
    pub gap_check: usize,
    /// Stop when the gap is at most this (0.1).
    pub gap_threshold: f64,
    /// Seed of the sampling (1).
    pub seed: u64,
    /// Stop at the first pass boundary after this much training time.
    pub time_budget: Option<Duration>,
    /// Constrain the weights to `w ≥ 0` (specs/05 §3): the BCFW recursion
    /// runs unchanged on `w̃`, every model used (oracle, line search, gap,
    /// output) is `max(0, w̃)`, and the line search minimises the projected
    /// dual exactly.
    pub nonneg: bool,
    /// Oracle calls per step. 1 is BCFW. With `b > 1`, `b` blocks are
    /// picked, their oracles evaluated **at the same weights** (in parallel
    /// with the `parallel` feature), then the `b` block updates applied in
    /// turn, each with its own line search. This is a different algorithm
    /// (stale oracles): every step still improves the dual, but the
    /// iterates differ from sequential BCFW. The result does not depend on
    /// the number of threads.
    pub minibatch: usize,
}

impl Default for BcfwParams {
    fn default() -> Self {
        BcfwParams {
            lambda: None,
            max_passes: 200,
            line_search: true,
            weighted_averaging: true,
            sampling: Sampling::Uniform,
            gap_check: 10,
            gap_threshold: 0.1,
            seed: 1,
            time_budget: None,
            nonneg: false,
            minibatch: 1,
        }
    }
}

/// Primal and dual objective and their gap at one model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GapReport {
    /// `λ/2·‖w‖² + (1/n)·Σ_i max(0, Δ_i(y*_i) − wᵀψ_i(y*_i))`.
    pub primal: f64,
    /// `ℓ − λ/2·‖w‖²`.
    pub dual: f64,
    /// The Frank–Wolfe duality gap `λ·wᵀ(w̃ − w_S) − ℓ + ℓ_S` (equal to
    /// primal − dual when the oracle is exact).
    pub gap: f64,
}

/// What the progress callback sees after every pass.
#[derive(Debug)]
pub struct Progress<'a> {
    /// Passes done.
    pub pass: usize,
    /// Block updates done.
    pub iterations: u64,
    /// The gap report, on passes where it was computed.
    pub report: Option<GapReport>,
    /// Training time so far (across resumed runs).
    pub elapsed: Duration,
    /// The full state: serialise it to checkpoint the run.
    pub state: &'a BcfwState,
}

/// Why training stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// The duality gap reached the threshold.
    Gap,
    /// The pass limit was reached.
    MaxPasses,
    /// The time budget was used up.
    TimeBudget,
    /// The progress callback asked to stop.
    Callback,
}

/// Diagnostics of a training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainInfo {
    /// Passes done.
    pub passes: usize,
    /// Block updates done.
    pub iterations: u64,
    /// Oracle calls (block updates plus gap passes).
    pub oracle_calls: u64,
    /// Primal, dual and gap at the returned weights.
    pub last: GapReport,
    /// Every gap check: (pass, report).
    pub history: Vec<(usize, GapReport)>,
    /// Training time (across resumed runs).
    pub elapsed: Duration,
    /// Why it stopped.
    pub stop: StopReason,
    /// The λ used.
    pub lambda: f64,
}

/// The complete state of a run at a pass boundary. Resuming from it gives
/// bit-identical results to a run that was never interrupted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BcfwState {
    version: u32,
    n: usize,
    dim: usize,
    lambda: f64,
    /// `w̃ = Σ_i w̃_i`.
    w: Vec<f64>,
    /// The blocks `w̃_i`, row-major `n × dim`.
    w_blocks: Vec<f64>,
    ell: f64,
    ell_blocks: Vec<f64>,
    /// `Q = Σ_s s(s−1)·Δw_s` over the updates `s = 1..k`: the weighted
    /// average is then `w̄ = w̃ − Q/(k(k+1))` (see [`BcfwState::averaged`]).
    w_q: Vec<f64>,
    ell_q: f64,
    k: u64,
    passes: usize,
    rng: SplitMix64,
    oracle_calls: u64,
    history: Vec<(usize, GapReport)>,
    elapsed_secs: f64,
}

const STATE_VERSION: u32 = 1;

impl BcfwState {
    /// Passes done.
    pub fn passes(&self) -> usize {
        self.passes
    }

    /// Block updates done.
    pub fn iterations(&self) -> u64 {
        self.k
    }

    /// The current (not averaged) unconstrained iterate `w̃`.
    pub fn current(&self) -> &[f64] {
        &self.w
    }

    /// The weighted average `(w̄, ℓ̄)` of the iterates with `ρ_k = 2/(k+2)`
    /// (`solverBCFW.m`). The recursion `w̄ ← (1−ρ)·w̄ + ρ·w̃` unrolls to
    /// `k(k+1)·w̄_k = Σ_t 2t·w̃_t = k(k+1)·w̃_k − Σ_s s(s−1)·Δw_s`, so only
    /// the changes `Δw_s` of each update are accumulated, in the same sweep
    /// as the update itself.
    pub fn averaged(&self) -> (Vec<f64>, f64) {
        if self.k == 0 {
            return (vec![0.0; self.dim], 0.0);
        }
        let c = 1.0 / (self.k as f64 * (self.k as f64 + 1.0));
        let w = self.w.iter().zip(&self.w_q).map(|(w, q)| w - c * q).collect();
        (w, self.ell - c * self.ell_q)
    }
}

/// `max(0, x)` element-wise when `nonneg`, else a copy.
fn model_of(w: &[f64], nonneg: bool) -> Vec<f64> {
    if nonneg {
        w.iter().map(|&x| x.max(0.0)).collect()
    } else {
        w.to_vec()
    }
}

use crate::linalg::{dot, dot_masked, DiffAcc};
use crate::support;

/// One oracle call for block `i` at weights `wm`: writes `ψ_i(y*)` into
/// `psi` and returns `Δ_i(y*)`; writes `ψ = 0` and returns 0 (the ground
/// truth) when `y*` is less violated than it. `truth` is scratch space.
/// (`Ψ(x_i, y_i)` is recomputed rather than cached: a cache of `n × dim`
/// values does not stay in cache, and reading it back costs more.)
fn block_oracle_into<M: StructuredModel>(
    model: &M,
    data: &[(M::Input, M::Output)],
    i: usize,
    wm: &[f64],
    psi: &mut [f64],
    psi_mask: &mut [u64],
    truth: &mut [f64],
) -> Result<f64, M::Error> {
    let (x, y) = &data[i];
    let y_star = model.oracle(wm, x, y)?;
    model.joint_feature(x, &y_star, psi)?;
    model.joint_feature(x, y, truth)?;
    let mut finite = true;
    for (p, t) in psi.iter_mut().zip(truth.iter()) {
        *p -= t;
        finite &= p.is_finite();
    }
    support::mask_of(psi, psi_mask);
    let wpsi = dot_masked(wm, psi, psi_mask);
    if !finite {
        let v = psi.iter().copied().find(|v| !v.is_finite()).unwrap_or(f64::NAN);
        return Err(Error::NotFinite { what: "joint feature".into(), example: i, value: v }.into());
    }
    let loss = model.loss(y, &y_star);
    if !loss.is_finite() || loss < 0.0 {
        return Err(Error::NotFinite {
            what: "loss (finite, ≥ 0)".into(),
            example: i,
            value: loss,
        }
        .into());
    }
    // The ground truth has ψ = 0 and Δ = 0: keep it if it is more violated.
    if loss - wpsi < 0.0 {
        psi.fill(0.0);
        psi_mask.fill(0);
        return Ok(0.0);
    }
    Ok(loss)
}

/// [`block_oracle_into`] with fresh buffers (for parallel calls).
fn block_oracle<M: StructuredModel>(
    model: &M,
    data: &[(M::Input, M::Output)],
    i: usize,
    wm: &[f64],
) -> Result<(Vec<f64>, Vec<u64>, f64), M::Error> {
    let mut psi = vec![0.0; wm.len()];
    let mut mask = vec![0u64; support::words(wm.len())];
    let mut truth = vec![0.0; wm.len()];
    let loss = block_oracle_into(model, data, i, wm, &mut psi, &mut mask, &mut truth)?;
    Ok((psi, mask, loss))
}

/// Runs `f(i)` for every index, in parallel when the feature is on; the
/// results keep the order of `idx`.
fn map_blocks<T: Send, E: Send>(
    idx: &[usize],
    f: impl Fn(usize) -> Result<T, E> + Sync,
) -> Result<Vec<T>, E> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if idx.len() > 1 {
            return idx.par_iter().map(|&i| f(i)).collect();
        }
    }
    idx.iter().map(|&i| f(i)).collect()
}

/// The duality gap and objectives at the model `(w̃, ℓ)` (a full pass of
/// oracle calls at `wm = max(0, w̃)` or `w̃`).
fn gap_report<M: StructuredModel>(
    model: &M,
    data: &[(M::Input, M::Output)],
    lambda: f64,
    w_tilde: &[f64],
    ell: f64,
    nonneg: bool,
) -> Result<GapReport, M::Error> {
    let n = data.len();
    let wm = model_of(w_tilde, nonneg);
    let all: Vec<usize> = (0..n).collect();
    let results = map_blocks(&all, |i| block_oracle(model, data, i, &wm))?;
    let mut w_s = vec![0.0; wm.len()];
    let mut ell_s = 0.0;
    let mut hinge = 0.0;
    for (psi, _, loss) in &results {
        for (a, p) in w_s.iter_mut().zip(psi) {
            *a += p;
        }
        ell_s += loss;
        hinge += (loss - dot(&wm, psi)).max(0.0);
    }
    let scale = 1.0 / (lambda * n as f64);
    w_s.iter_mut().for_each(|v| *v *= scale);
    ell_s /= n as f64;
    let norm2 = dot(&wm, &wm);
    let diff: Vec<f64> = w_tilde.iter().zip(&w_s).map(|(a, b)| a - b).collect();
    Ok(GapReport {
        primal: 0.5 * lambda * norm2 + hinge / n as f64,
        dual: ell - 0.5 * lambda * norm2,
        gap: lambda * dot(&wm, &diff) - ell + ell_s,
    })
}

/// Exact minimiser over `γ ∈ [0, 1]` of
/// `h(γ) = λ/2·‖max(0, a + γ·δ)‖² − γ·c`: `h′` is continuous, piecewise
/// linear and non-decreasing, so a sweep over its breakpoints finds the
/// root.
fn projected_line_search(a: &[f64], delta: &[f64], c: f64, lambda: f64) -> f64 {
    // Slope S and intercept C of h′(γ) = S·γ + C on the current segment.
    let mut s = 0.0;
    let mut cc = -c;
    let mut events: Vec<(f64, f64, f64)> = Vec::new();
    for (&aj, &dj) in a.iter().zip(delta) {
        if dj == 0.0 {
            continue;
        }
        let active_at_0 = aj > 0.0 || (aj == 0.0 && dj > 0.0);
        if active_at_0 {
            s += lambda * dj * dj;
            cc += lambda * dj * aj;
        }
        let b = -aj / dj;
        if b > 0.0 && b < 1.0 {
            // Joins (δ > 0, a < 0) or leaves (δ < 0, a > 0) the active set.
            let sign = if dj > 0.0 { 1.0 } else { -1.0 };
            events.push((b, sign * lambda * dj * dj, sign * lambda * dj * aj));
        }
    }
    if cc >= 0.0 {
        return 0.0;
    }
    events.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut lo = 0.0;
    for (b, ds, dc) in events {
        if s * b + cc >= 0.0 {
            return if s > 0.0 { (-cc / s).clamp(lo, b) } else { lo };
        }
        s += ds;
        cc += dc;
        lo = b;
    }
    if s + cc >= 0.0 && s > 0.0 {
        (-cc / s).clamp(lo, 1.0)
    } else {
        1.0
    }
}

/// Trains the structural SVM from scratch. See [`bcfw_resume`].
///
/// # Errors
/// As [`bcfw_resume`].
pub fn bcfw<M: StructuredModel>(
    model: &M,
    data: &[(M::Input, M::Output)],
    params: &BcfwParams,
    progress: impl FnMut(&Progress<'_>) -> ControlFlow<()>,
) -> Result<(Vec<f64>, TrainInfo), M::Error> {
    let state = initial_state(model, data, params)?;
    bcfw_resume(model, data, params, state, progress)
}

/// A fresh state for `model` and `data`.
///
/// # Errors
/// [`Error::EmptyData`], [`Error::BadLambda`], [`Error::InvalidParams`].
pub fn initial_state<M: StructuredModel>(
    model: &M,
    data: &[(M::Input, M::Output)],
    params: &BcfwParams,
) -> Result<BcfwState> {
    let n = data.len();
    if n == 0 {
        return Err(Error::EmptyData);
    }
    let lambda = params.lambda.unwrap_or(1.0 / n as f64);
    if !(lambda.is_finite() && lambda > 0.0) {
        return Err(Error::BadLambda { lambda });
    }
    if params.minibatch == 0 {
        return Err(Error::InvalidParams { what: "minibatch", message: "must be ≥ 1".into() });
    }
    if params.gap_threshold.is_nan() {
        return Err(Error::InvalidParams { what: "gap_threshold", message: "is NaN".into() });
    }
    let dim = model.dim();
    Ok(BcfwState {
        version: STATE_VERSION,
        n,
        dim,
        lambda,
        w: vec![0.0; dim],
        w_blocks: vec![0.0; n * dim],
        ell: 0.0,
        ell_blocks: vec![0.0; n],
        w_q: vec![0.0; dim],
        ell_q: 0.0,
        k: 0,
        passes: 0,
        rng: SplitMix64::new(params.seed),
        oracle_calls: 0,
        history: Vec::new(),
        elapsed_secs: 0.0,
    })
}

/// Continues training from `state` (a checkpoint taken from
/// [`Progress::state`], or [`initial_state`]) until the gap threshold, the
/// pass limit, the time budget or the callback stops it. Returns the
/// weights (`max(0, ·)` of the averaged or last iterate when `nonneg`) and
/// the run's diagnostics.
///
/// `progress` is called after every pass; returning
/// `ControlFlow::Break(())` stops training there.
///
/// # Errors
/// The model's own errors (the first failing oracle or joint feature stops
/// training with it), and, converted into the model's error type:
/// [`Error::BadCheckpoint`] if the state does not fit the data or model,
/// [`Error::NotFinite`] if the model produces a NaN/∞ feature or loss.
pub fn bcfw_resume<M: StructuredModel>(
    model: &M,
    data: &[(M::Input, M::Output)],
    params: &BcfwParams,
    mut st: BcfwState,
    mut progress: impl FnMut(&Progress<'_>) -> ControlFlow<()>,
) -> Result<(Vec<f64>, TrainInfo), M::Error> {
    let fresh = initial_state(model, data, params)?;
    if st.version != STATE_VERSION
        || st.n != fresh.n
        || st.dim != fresh.dim
        || st.lambda != fresh.lambda
    {
        return Err(Error::BadCheckpoint {
            message: format!(
                "checkpoint v{} with n={}, dim={}, lambda={}; expected v{} with n={}, dim={}, lambda={}",
                st.version, st.n, st.dim, st.lambda, STATE_VERSION, fresh.n, fresh.dim, fresh.lambda
            ),
        }
        .into());
    }
    if st.w.len() != st.dim
        || st.w_blocks.len() != st.n * st.dim
        || st.ell_blocks.len() != st.n
        || st.w_q.len() != st.dim
    {
        return Err(Error::BadCheckpoint {
            message: "vector lengths do not match n and dim".into(),
        }
        .into());
    }
    let started = Instant::now();
    let base = Duration::from_secs_f64(st.elapsed_secs.max(0.0));
    let elapsed = |started: &Instant| base + started.elapsed();
    let (n, dim, lambda) = (st.n, st.dim, st.lambda);
    let nonneg = params.nonneg;
    let mut order: Vec<usize> = (0..n).collect();
    let mut stop = StopReason::MaxPasses;
    // Scratch for the sequential path, and the projected model max(0, w̃)
    // kept in step with w̃ by `update_block` when `nonneg`.
    let mut psi = vec![0.0; dim];
    let mut truth = vec![0.0; dim];
    let mut wm = model_of(&st.w, nonneg);
    // Which chunks of each w̃_i may be non-zero (derived from the state, so
    // not part of the checkpoint).
    let nw = support::words(dim);
    let mut psi_mask = vec![0u64; nw];
    let mut masks = vec![0u64; n * nw];
    for (row, m) in st.w_blocks.chunks_exact(dim.max(1)).zip(masks.chunks_exact_mut(nw)) {
        support::mask_of(row, m);
    }
    let mut last_report: Option<(usize, GapReport)> = None;

    while st.passes < params.max_passes {
        if params.sampling == Sampling::Permutation {
            order = (0..n).collect();
            st.rng.shuffle(&mut order);
        }
        if params.minibatch == 1 {
            // Sequential BCFW. (Prefetching the next block's w̃_i was tried:
            // the prefetch instructions cost more than the misses they hid.)
            for &slot in &order {
                let i = match params.sampling {
                    Sampling::Uniform => st.rng.below(n),
                    Sampling::Permutation => slot,
                };
                let w_model = if nonneg { &wm } else { &st.w };
                let loss = block_oracle_into(
                    model,
                    data,
                    i,
                    w_model,
                    &mut psi,
                    &mut psi_mask,
                    &mut truth,
                )?;
                st.oracle_calls += 1;
                update_block(&mut st, &mut masks, i, &psi, &psi_mask, loss, params, &mut wm);
            }
        } else {
            let mut done = 0usize;
            while done < n {
                let b = params.minibatch.min(n - done);
                let blocks: Vec<usize> = (0..b)
                    .map(|t| match params.sampling {
                        Sampling::Uniform => st.rng.below(n),
                        Sampling::Permutation => order[done + t],
                    })
                    .collect();
                let w_model = if nonneg { &wm } else { &st.w };
                let results = map_blocks(&blocks, |i| block_oracle(model, data, i, w_model))?;
                st.oracle_calls += b as u64;
                for (&i, (psi, mask, loss)) in blocks.iter().zip(results) {
                    update_block(&mut st, &mut masks, i, &psi, &mask, loss, params, &mut wm);
                }
                done += b;
            }
        }
        st.passes += 1;
        let mut report = None;
        if params.gap_check > 0 && st.passes % params.gap_check == 0 {
            let r = report_at(model, data, &st, params)?;
            st.oracle_calls += n as u64;
            st.history.push((st.passes, r));
            last_report = Some((st.passes, r));
            report = Some(r);
        }
        st.elapsed_secs = elapsed(&started).as_secs_f64();
        let p = Progress {
            pass: st.passes,
            iterations: st.k,
            report,
            elapsed: elapsed(&started),
            state: &st,
        };
        let flow = progress(&p);
        if report.is_some_and(|r| r.gap <= params.gap_threshold) {
            stop = StopReason::Gap;
            break;
        }
        if flow.is_break() {
            stop = StopReason::Callback;
            break;
        }
        if params.time_budget.is_some_and(|t| elapsed(&started) >= t) {
            stop = StopReason::TimeBudget;
            break;
        }
    }
    let last = match last_report {
        Some((pass, r)) if pass == st.passes => r,
        _ => {
            st.oracle_calls += n as u64;
            report_at(model, data, &st, params)?
        }
    };
    let weights = if params.weighted_averaging {
        model_of(&st.averaged().0, nonneg)
    } else {
        model_of(&st.w, nonneg)
    };
    debug_assert_eq!(weights.len(), dim);
    let info = TrainInfo {
        passes: st.passes,
        iterations: st.k,
        oracle_calls: st.oracle_calls,
        last,
        history: st.history.clone(),
        elapsed: elapsed(&started),
        stop,
        lambda,
    };
    Ok((weights, info))
}

/// The gap report at the model BCFW outputs (averaged or last iterate).
fn report_at<M: StructuredModel>(
    model: &M,
    data: &[(M::Input, M::Output)],
    st: &BcfwState,
    params: &BcfwParams,
) -> Result<GapReport, M::Error> {
    if params.weighted_averaging {
        let (w, ell) = st.averaged();
        gap_report(model, data, st.lambda, &w, ell, params.nonneg)
    } else {
        gap_report(model, data, st.lambda, &st.w, st.ell, params.nonneg)
    }
}

/// Steps 2–6 of BCFW for block `i` with oracle answer `(ψ, Δ)`; keeps
/// `wm = max(0, w̃)` up to date when `nonneg`. `w_s = ψ/(λn)` is formed on
/// the fly, the step and the averaging are fused into one sweep, and only
/// the chunks where `w̃_i` or `ψ` may be non-zero are visited (the others
/// would add exact zeros).
#[allow(clippy::too_many_arguments)]
fn update_block(
    st: &mut BcfwState,
    masks: &mut [u64],
    i: usize,
    psi: &[f64],
    psi_mask: &[u64],
    loss: f64,
    params: &BcfwParams,
    wm: &mut [f64],
) {
    let (n, dim, lambda) = (st.n, st.dim, st.lambda);
    let nw = psi_mask.len();
    let scale = 1.0 / (lambda * n as f64);
    let ell_s = loss / n as f64;
    let ell_i = st.ell_blocks[i];
    let mask_i = &mut masks[i * nw..(i + 1) * nw];
    let union: Vec<u64> = mask_i.iter().zip(psi_mask).map(|(a, b)| a | b).collect();
    let row0 = i * dim;
    let gamma = if params.line_search {
        let w_i = &st.w_blocks[row0..row0 + dim];
        if params.nonneg {
            // Coordinates outside `union` have δ = 0 and are skipped by the
            // line search anyway.
            let (mut a, mut delta) = (Vec::new(), Vec::new());
            for r in support::ranges(&union, dim) {
                a.extend_from_slice(&st.w[r.clone()]);
                delta.extend(psi[r.clone()].iter().zip(&w_i[r]).map(|(p, wi)| p * scale - wi));
            }
            projected_line_search(&a, &delta, ell_s - ell_i, lambda)
        } else {
            // γ = [w̃ᵀ(w̃_i − w_s) − (ℓ_i − ℓ_s)/λ] / (‖w̃_i − w_s‖² + eps).
            let mut acc = DiffAcc::default();
            for r in support::ranges(&union, dim) {
                acc.add(&st.w[r.clone()], &w_i[r.clone()], &psi[r], scale);
            }
            let (num, den) = acc.finish();
            ((num - (ell_i - ell_s) / lambda) / (den + f64::EPSILON)).clamp(0.0, 1.0)
        }
    } else {
        2.0 * n as f64 / (st.k as f64 + 2.0 * n as f64)
    };
    // This is update number s = k + 1; the average needs s(s−1)·Δ.
    let c = if params.weighted_averaging { st.k as f64 * (st.k as f64 + 1.0) } else { 0.0 };
    let w_i = &mut st.w_blocks[row0..row0 + dim];
    for r in support::ranges(&union, dim) {
        // w̃_i ← (1−γ)·w̃_i + γ·w_s, w̃ ← w̃ + Δ, Q ← Q + s(s−1)·Δ in one sweep.
        let (wi, w, q, p) =
            (&mut w_i[r.clone()], &mut st.w[r.clone()], &mut st.w_q[r.clone()], &psi[r.clone()]);
        for (((wi, w), q), &p) in wi.iter_mut().zip(w.iter_mut()).zip(q.iter_mut()).zip(p) {
            let new = (1.0 - gamma) * *wi + gamma * (p * scale);
            let delta = new - *wi;
            *w += delta;
            *q += c * delta;
            *wi = new;
        }
        if params.nonneg {
            for (m, &w) in wm[r.clone()].iter_mut().zip(st.w[r].iter()) {
                *m = w.max(0.0);
            }
        }
    }
    if gamma == 1.0 {
        mask_i.copy_from_slice(psi_mask);
    } else if gamma > 0.0 {
        mask_i.copy_from_slice(&union);
    }
    let new_ell = (1.0 - gamma) * ell_i + gamma * ell_s;
    let d_ell = new_ell - ell_i;
    st.ell += d_ell;
    st.ell_q += c * d_ell;
    st.ell_blocks[i] = new_ell;
    st.k += 1;
}

#[cfg(test)]
mod tests {
    use super::projected_line_search;

    /// h(γ) sampled on a fine grid: the sweep's γ must be (near) its minimum.
    #[test]
    fn projected_line_search_minimises_h() {
        let mut seed = 1u64;
        let mut r = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..500 {
            let d = 1 + (r().abs() * 8.0) as usize;
            let a: Vec<f64> = (0..d).map(|_| r()).collect();
            let delta: Vec<f64> = (0..d).map(|_| if r() > 0.7 { 0.0 } else { 2.0 * r() }).collect();
            let (c, lambda) = (r(), 0.1 + r().abs());
            let h = |g: f64| {
                let n2: f64 = a.iter().zip(&delta).map(|(x, y)| (x + g * y).max(0.0).powi(2)).sum();
                0.5 * lambda * n2 - g * c
            };
            let g = projected_line_search(&a, &delta, c, lambda);
            assert!((0.0..=1.0).contains(&g));
            let best = (0..=10_000).map(|k| h(k as f64 / 10_000.0)).fold(f64::INFINITY, f64::min);
            assert!(h(g) <= best + 1e-9, "h({g}) = {} > grid min {best}", h(g));
        }
    }
}
