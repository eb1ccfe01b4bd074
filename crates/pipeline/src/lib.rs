//! The paper itself (§3–§6): the models on superpixels, segmentation given
//! a pose, pose given a segmentation, their alternation, the learning glue
//! and the metrics — wiring the other crates together.
//!
//! Built so far:
//! - [`Frame`]: an image prepared once (Quick shift superpixels, their
//!   graph, the unaries of an `appearance::UnaryModel`, the pairwise weights
//!   `ψ_ij = L_ij/(1 + γ‖I_i − I_j‖)`, the HOG matching map).
//! - [`CarModel3d`]: a wireframe's shape and volume models for a camera.
//! - [`energy`]: the joint features `Ψ`, the weights of the four models,
//!   the pose's per-superpixel terms ([`PoseTerms`]: `H2(i)`, `|S_i ∩ π|`,
//!   `|S_i ∩ πᶜ|`) and [`segment_given_pose`], the exact graph cut.
//! - [`metrics`]: dataset-level I/U.
//! - [`synthetic`]: the default synthetic data (train/val scenes).
//!
//! To come (issue 11): pose given segmentation by branch and bound, the
//! alternating minimisation, the box prior, the structured-SVM models, the
//! pose metrics and `segment_and_estimate`.

pub mod energy;
mod error;
mod frame;
pub mod metrics;
mod shape;
pub mod synthetic;

pub use energy::{segment_given_pose, ModelKind, PoseTerms, Weights};
pub use error::{Error, Result};
pub use frame::{pairwise, superpixels, Frame, FrameParams, FrameTimings};
pub use shape::CarModel3d;
