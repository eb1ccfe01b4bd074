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
//! - [`PoseObjective`] and [`best_pose`]: pose given a segmentation (or
//!   none: No-Seg) by branch and bound with the sound shape and volume
//!   bounds.
//! - [`joint`]: B1, B2 and the alternating minimisation, whose energy never
//!   rises.
//! - [`SegExperiment`]: the segmentation experiment (given the true pose)
//!   as a structured-SVM model, area-weighted Hamming loss, exact
//!   loss-augmented oracle; [`PoseExperiment`]: the pose experiment (given
//!   the true segmentation), azimuth loss, branch-and-bound oracle exact on
//!   the leaf grid, over one model or a mixture of models with shared
//!   weights ([`PoseExample::mixture`], answers [`PoseLabel`]).
//! - [`metrics`]: dataset-level I/U.
//!
//! - [`Estimator`]: the one entry point on an image, `estimate(image,
//!   Given::Nothing | Box | Mask | Pose)`, with one set of defaults
//!   ([`EstimatorParams`]) and per-stage timings; [`overlay`] draws results.
//! - [`metrics`] also holds the pose measures (VOC overlap, detection
//!   accuracy, VOCap, oriented accuracy, 8-way azimuth).
//!
//! - [`box_prior`]: the pose cell a detection box restricts the search to
//!   (the paper's "-DPM" rows), from the boxes of a
//!   [`detector::Detector`] (its own crate).

/// The crates this one wires together, re-exported so that a user (and
/// the `xtask` commands) can name their types through one dependency.
pub use {
    appearance, bnb_pose, detector, geometry, glam, hog3d, ssvm_learn, superpixel, volume_bounds,
};

pub mod boundary;
mod boxprior;
pub mod colour;
pub mod energy;
mod error;
mod estimate;
mod frame;
mod joint;
mod labels;
mod learn;
pub mod metrics;
mod modelfile;
pub mod overlay;
mod pose;
mod shape;
mod turn;

pub use boundary::{refine_boundary, refine_boundary_near, BoundaryParams, BoundaryStart};
pub use boxprior::{box_prior, model_box, BoxPriorParams};
pub use colour::{
    fit_colour_from_unaries, fit_colour_from_unaries_in, fit_colour_in_box, grown_box, BoxCrop,
    BoxUse, ColourStageParams,
};
pub use energy::{segment_given_pose, ModelKind, PoseTerms, Weights};
pub use error::{Error, Result};
pub use estimate::{
    repose_cells, BoxJoint, CarInBox, CarModels, Estimate, Estimator, EstimatorParams, Given,
    Model, NamedWireframe, StageTimes,
};
pub use frame::{
    in_box, pairwise, superpixels, train_unaries, Frame, FrameColour, FrameParams, FrameTimings,
    VolumeHull,
};
pub use joint::{
    joint, joint_from, no_seg_start, JointMethod, JointParams, JointResult, JointStart, Step,
    MAX_STARTS,
};
pub use labels::{PixelMask, SuperpixelLabels};
pub use learn::{
    learn_mixed_weights, learn_pose_weights, learn_seg_weights, Labelling, MixedExample,
    MixedTruth, PoseExample, PoseExperiment, PoseLabel, SegExample, SegExperiment,
};
pub use modelfile::{
    mixture_from_json, mixture_to_json, view_from_json, ModelInfo, MIXTURE_FILE, MODEL_FILES,
    MODEL_VERSION, VIEW_FILE,
};
pub use pose::{
    best_pose, best_pose_by_sectors, best_pose_models, refine_pose, search_pose,
    search_pose_models, LeafValue, MixtureSearch, ModelPose, PoseObjective, PoseParams,
    RefineParams, ViewPrior,
};
pub use shape::CarModel3d;
pub use turn::warp_to_view;
