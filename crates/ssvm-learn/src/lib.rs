//! Structural SVM learning by block-coordinate Frank–Wolfe (BCFW).
//!
//! The paper learns the weights of its energies (unary, pairwise, shape,
//! volume) by max-margin with `w ≥ 0` (§5). This crate holds the learner:
//!
//! - [`StructuredModel`]: joint feature `Ψ(x, y)` in energy form, task loss
//!   `Δ`, and the loss-augmented oracle `argmin_y wᵀΨ(x, y) − Δ(y*, y)`
//!   (which may be approximate);
//! - [`bcfw`]: the algorithm of Lacoste-Julien et al. (ICML 2013) as in
//!   the authors' `solverBCFW.m` — per-block iterates, exact line search,
//!   weighted averaging, duality-gap checks — with the non-negativity of
//!   `specs/05` §3 done on the dual (the recursion on `w̃` unchanged, every
//!   model used is `max(0, w̃)`, the line search projected and exact);
//! - progress through a callback, and checkpoints ([`BcfwState`], serde)
//!   from which [`bcfw_resume`] continues bit-identically;
//! - [`Multiclass`]: the Crammer–Singer multiclass SVM as the toy model.
//!
//! The crate knows nothing of vision. Dense `Vec<f64>` vectors are enough
//! for the O(d) work per step (d is 5 for the paper's models), so no
//! linear-algebra crate is used.
//!
//! # Example
//!
//! ```
//! use ssvm_learn::{bcfw, BcfwParams, Multiclass};
//! use std::ops::ControlFlow;
//!
//! // Two classes on one feature: x > 0 is class 1.
//! let data = vec![(vec![1.0], 1), (vec![2.0], 1), (vec![-1.0], 0), (vec![-3.0], 0)];
//! let model = Multiclass::new(2, 1)?;
//! let params = BcfwParams { lambda: Some(0.1), gap_threshold: 1e-6, ..BcfwParams::default() };
//! let (w, info) = bcfw(&model, &data, &params, |_| ControlFlow::Continue(()))?;
//! assert_eq!(model.accuracy(&w, &data), 1.0);
//! assert!(info.last.gap <= 1e-6);
//! # Ok::<(), ssvm_learn::Error>(())
//! ```
//!
//! # References
//! S. Lacoste-Julien, M. Jaggi, M. Schmidt, P. Pletscher, "Block-Coordinate
//! Frank-Wolfe Optimization for Structural SVMs", ICML 2013.

mod bcfw;
mod error;
mod linalg;
mod model;
mod multiclass;
mod rng;
mod support;

pub use bcfw::{
    bcfw, bcfw_resume, initial_state, BcfwParams, BcfwState, GapReport, Progress, Sampling,
    StopReason, TrainInfo,
};
pub use error::{Error, Result};
pub use model::StructuredModel;
pub use multiclass::{Example, Multiclass};
