//! `cargo xtask eval`: arguments, data loading, the calls of the
//! `experiments` crate over a split (or a shard of it), `partial.json` and
//! `--merge`. The tables come from `experiments::summarize`; rendering is
//! in `report.rs`.
//!
//! `--shard K/N` computes the records of the K-th of N slices (images `i`
//! with `i mod N = K − 1`) and writes them to `partial.json`; `--merge
//! DIR…` reads the slices back and writes the same `metrics.json` (up to
//! its `timing` section) as one run over everything.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use datasets::{object3d, Sample, Split};
use experiments::{ImageRecord, Plan, ViewRecord};
use pipeline::{Estimator, EstimatorParams, JointParams, LeafValue, Model, PoseParams, Weights};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::common::{bar, read_text, workspace_root, write_atomic, write_jpeg, write_png, Result};
use crate::data::{load, roots, DataArgs};
use crate::modelfile::ModelDir;

/// What a leaf of the pose grid is worth to the search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum LeafArg {
    /// The paper's: a leaf is worth its bound (the search stops at the
    /// first leaf).
    Bound,
    /// The shape term's leaf bound plus the exact volume terms.
    Pooled,
    /// The exact score at the leaf centre: the grid's optimum, far more
    /// cells.
    Exact,
}

impl LeafArg {
    pub(crate) fn value(self) -> LeafValue {
        match self {
            LeafArg::Bound => LeafValue::Bound,
            LeafArg::Pooled => LeafValue::PooledShape,
            LeafArg::Exact => LeafValue::CentreScore,
        }
    }
}

/// How a search over a mixture of models ranks them
/// ([`pipeline::MixtureSearch`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum MixtureArg {
    /// One branch and bound over (model, cell).
    Joint,
    /// A search per model; their answers compared by exact score.
    PerModel,
}

/// Which pose searches run over the model's mixture of 3-D models.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum MixtureUse {
    /// Those `model.json`'s `mixture_kinds` names (every search when it
    /// names none).
    #[default]
    Model,
    /// Every pose search, No-Seg's and Shape's too.
    All,
    /// None: the model's one wireframe (the mixture dropped).
    None,
}

impl MixtureUse {
    fn is_model(&self) -> bool {
        *self == MixtureUse::Model
    }
}

/// The projected volume of the volume terms ([`pipeline::VolumeHull`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum HullArg {
    /// The paper's alpha shape of the projected points.
    Alpha,
    /// Their convex hull: the outside term gets a real bound.
    Convex,
}

impl HullArg {
    pub(crate) fn value(self) -> pipeline::VolumeHull {
        match self {
            HullArg::Alpha => pipeline::VolumeHull::AlphaShape,
            HullArg::Convex => pipeline::VolumeHull::Convex,
        }
    }
}

impl MixtureArg {
    pub(crate) fn value(self) -> pipeline::MixtureSearch {
        match self {
            MixtureArg::Joint => pipeline::MixtureSearch::Joint,
            MixtureArg::PerModel => pipeline::MixtureSearch::PerModel,
        }
    }
}

/// The IG02 split lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Ig02Split {
    /// `cars_val.txt` (40 photos).
    Val,
    /// `cars_train.txt` (197 photos).
    Train,
    /// Both.
    All,
}

impl Ig02Split {
    fn lists(self) -> &'static [&'static str] {
        match self {
            Ig02Split::Val => &["cars_val.txt"],
            Ig02Split::Train => &["cars_train.txt"],
            Ig02Split::All => &["cars_train.txt", "cars_val.txt"],
        }
    }
}

/// A fold of the KITTI frames, by their index in the sorted list: the
/// detector of a model trained on one fold is measured on the other.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum KittiFold {
    /// Every frame.
    All,
    /// Frames 0, 2, 4, …
    Even,
    /// Frames 1, 3, 5, …
    Odd,
}

impl KittiFold {
    /// Whether the fold holds the frame of index `i`.
    pub(crate) fn holds(self, i: usize) -> bool {
        match self {
            KittiFold::All => true,
            KittiFold::Even => i % 2 == 0,
            KittiFold::Odd => i % 2 == 1,
        }
    }
}

/// `cargo xtask eval`.
#[derive(Args, Clone, Debug)]
pub(crate) struct EvalArgs {
    #[command(flatten)]
    pub(crate) data: DataArgs,
    /// Model folder of the synthetic tables (default: the committed
    /// fixtures/models/default, learnt from synthetic scenes).
    #[arg(long)]
    pub(crate) model: Option<PathBuf>,
    /// Model folder of the real-photo tables (default: the committed
    /// fixtures/models/real, learnt from real photos; `--model` when that
    /// folder is absent).
    #[arg(long, value_name = "DIR")]
    pub(crate) real_model: Option<PathBuf>,
    /// Output folder (default target/eval).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Overlays to draw (the first validation images).
    #[arg(long, default_value_t = 6)]
    pub(crate) overlays: usize,
    /// Experiment 2 (pose given the true segmentation) on the first N
    /// validation images only (0: not run; default: every image).
    #[arg(long, value_name = "N")]
    pub(crate) pose_images: Option<usize>,
    /// Experiment 3 (joint inference) on the first N validation images
    /// only (0: not run; default: every image).
    #[arg(long, value_name = "N")]
    pub(crate) joint_images: Option<usize>,
    /// The 8-way azimuth experiment (Table 3) on N views spread over the
    /// 3DObject-layout set found as `3DObject/` beside `VOCdevkit/` (0: not
    /// run; skipped when there is no such set).
    #[arg(long, default_value_t = 48)]
    pub(crate) azimuth8_images: usize,
    /// Table 3 by the paper's protocol: each view's pose searched over the
    /// whole pose space, not inside the box prior of its mask's box
    /// (with `--azimuth8-images 480`, every view of the set).
    #[arg(long)]
    pub(crate) table3_no_box: bool,
    /// Branch-and-bound budget of each pose search, per model of a mixture
    /// (cells expanded; 3000 until 2026-12-21: the Volume search with exact
    /// leaves orients more cars with more cells, docs/experiments.md).
    #[arg(long, default_value_t = 10_000)]
    pub(crate) max_expansions: u64,
    /// First poses of every alternation: `T⁰` and the No-Seg pose of each
    /// other of N equal azimuth sectors; the lowest energy wins (1: the
    /// paper's single start).
    #[arg(long, value_name = "N", default_value_t = EstimatorParams::default().joint.starts)]
    pub(crate) starts: usize,
    /// With a model that searches the pose again after the alternation
    /// (`repose`): cut the azimuth range into N sectors by bisection (a
    /// power of two from 4 to 1024) and search only the two nearest the
    /// alternation's azimuth and the two nearest its half turn (0: the
    /// whole box prior).
    #[arg(long, value_name = "N", default_value_t = crate::infer::default_repose_sectors())]
    pub(crate) repose_sectors: u32,
    /// With the detector's box: superpixels mostly outside it grown by R
    /// times its width and height on every side are background (default:
    /// nothing is forbidden).
    #[arg(long, value_name = "R")]
    pub(crate) detector_reach: Option<f64>,
    /// The weight of the viewpoint classifier's log-probabilities in the
    /// pose score, for a model that has one (`view.json`) and a known box
    /// (0: the paper's pose terms alone).
    #[arg(long, value_name = "W", default_value_t = EstimatorParams::default().view_weight)]
    pub(crate) view_weight: f64,
    /// What a leaf of the pose grid is worth to every search. Without it:
    /// the paper's (a leaf is worth its bound), except in the pose
    /// experiment's runs of a model whose pose weights were learnt with
    /// another leaf value (`model.json`'s `pose_leaf_values`), which search
    /// with that one.
    #[arg(long, value_enum)]
    pub(crate) leaf_value: Option<LeafArg>,
    /// One search per 45° azimuth sector, each answer refined by local
    /// search on the exact score, the best kept — instead of the paper's
    /// one search and its leaf centre — in every search. Without it: in
    /// the searches of the kinds `model.json`'s `pose_refine` names (the
    /// committed default: Volume's; see docs/experiments.md).
    #[arg(long)]
    pub(crate) refine: bool,
    /// Ignore `model.json`'s `pose_refine`: no search refines unless
    /// `--refine` is given.
    #[arg(long, conflicts_with = "refine")]
    pub(crate) no_model_refine: bool,
    /// Which pose searches run over the model's mixture of 3-D models
    /// (`mixture.json`): those `model.json`'s `mixture_kinds` names (the
    /// committed default: Volume's), all, or none.
    #[arg(long, value_enum, default_value_t = MixtureUse::Model)]
    pub(crate) mixture: MixtureUse,
    /// With exact leaves, bound cells over their leaves' centres
    /// (`PoseParams::centre_bounds`; off: the whole cell).
    #[arg(long)]
    pub(crate) centre_bounds: bool,
    /// Every N expansions, dive from the best open cell to a leaf and
    /// value it (`PoseParams::dive_every`; the same answer for a search run
    /// to its end, more leaves valued under the budget).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub(crate) dive_every: Option<u64>,
    /// How a search over a mixture of models ranks them. Without it: one
    /// branch and bound over (model, cell) (`PoseParams::mixture_search`).
    #[arg(long, value_enum)]
    pub(crate) mixture_search: Option<MixtureArg>,
    /// Read a primitive's segment label this many pixels inside the
    /// model's silhouette instead of the model's own setting (0: the
    /// paper's `f_seg`).
    #[arg(long, value_name = "PX", value_parser = crate::train::parse_inset)]
    pub(crate) segment_inset: Option<f64>,
    /// The projected volume of the volume terms instead of the models'
    /// own (`model.json`'s `frame.volume_hull`; the weights stay the
    /// models'). With `convex`, `--centre-bounds` and about 40 000 cells
    /// the Volume search given the mask reaches its proven optimum over
    /// the whole space (docs/experiments.md).
    #[arg(long, value_enum)]
    pub(crate) volume_hull: Option<HullArg>,
    /// Alternation steps of the joint inference.
    #[arg(long, default_value_t = 5)]
    pub(crate) joint_iterations: usize,
    /// Evaluate only the K-th of N slices and write `partial.json`
    /// (for job arrays; combine with `--merge`).
    #[arg(long, value_name = "K/N", conflicts_with = "merge")]
    pub(crate) shard: Option<String>,
    /// A KITTI object folder (holding `training/` or `image_2/`,
    /// `label_2/`, `calib/`) for the real-photo table: every Moderate or
    /// easier car given its true box (default: the committed 4-frame sample
    /// `fixtures/kitti`).
    #[arg(long, value_name = "DIR")]
    pub(crate) kitti: Option<PathBuf>,
    /// An IG02 folder (holding `cars/`, `cars_info.txt` and the split
    /// lists) for the real-photo segmentation table.
    #[arg(long, value_name = "DIR")]
    pub(crate) ig02: Option<PathBuf>,
    /// The IG02 split: `val` (`cars_val.txt`), `train` (`cars_train.txt`)
    /// or `all` (both).
    #[arg(long, value_enum, default_value_t = Ig02Split::Val)]
    pub(crate) ig02_split: Ig02Split,
    /// A Stanford-Cars-3D folder (holding `cars_train/`, `Anno3D/`) for
    /// the real-photo 8-way azimuth table: every crop given as the car's
    /// box.
    #[arg(long, value_name = "DIR")]
    pub(crate) stanford_cars_3d: Option<PathBuf>,
    /// Leave out the real-photo KITTI table.
    #[arg(long, conflicts_with = "kitti")]
    pub(crate) no_kitti: bool,
    /// The KITTI frames of the table: all, or one fold (a model whose
    /// detector trained on the even frames is measured on the odd ones).
    #[arg(long, value_enum, default_value_t = KittiFold::All)]
    pub(crate) kitti_fold: KittiFold,
    /// The detector's best boxes per KITTI frame scored by the benchmark's
    /// AP and AOS (each gets a No-Seg pose search for its `α`; 0 leaves
    /// the detection measures out).
    #[arg(long, value_name = "N", default_value_t = experiments::KittiParams::default().detections)]
    pub(crate) kitti_detections: usize,
    /// Search KITTI boxes in the frame's own camera instead of a virtual
    /// camera turned towards each box (where the paper's image shift is
    /// exact; docs/datasets.md).
    #[arg(long)]
    pub(crate) kitti_own_camera: bool,
    /// Combine the `partial.json` of these shard folders into the report.
    #[arg(long, num_args = 1.., value_name = "DIR")]
    pub(crate) merge: Vec<PathBuf>,
}

fn one() -> usize {
    1
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

/// Version of `partial.json`.
const PARTIAL_VERSION: u32 = 3;

/// Data, model and settings of an evaluation: the shards of one evaluation
/// share it (and `metrics.json` reports it as `settings`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Settings {
    pub(crate) data: String,
    pub(crate) val: usize,
    pub(crate) model: String,
    /// The model of the real-photo tables.
    #[serde(default)]
    pub(crate) real_model: String,
    pub(crate) model_command: String,
    pub(crate) pose_images: usize,
    pub(crate) joint_images: usize,
    pub(crate) azimuth8_images: usize,
    /// Table 3 searched over the whole space (the paper's protocol).
    #[serde(default)]
    pub(crate) table3_no_box: bool,
    pub(crate) max_expansions: u64,
    pub(crate) joint_iterations: usize,
    /// `--starts` (1 before it existed).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub(crate) starts: usize,
    /// `--repose-sectors` (0: the whole box prior, as before it existed).
    #[serde(default)]
    pub(crate) repose_sectors: u32,
    /// `--detector-reach`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) detector_reach: Option<f64>,
    pub(crate) overlays: usize,
    pub(crate) leaf_value: Option<LeafArg>,
    pub(crate) refine: bool,
    /// `--no-model-refine`.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub(crate) no_model_refine: bool,
    /// `--mixture`.
    #[serde(default, skip_serializing_if = "MixtureUse::is_model")]
    pub(crate) mixture_use: MixtureUse,
    /// `--centre-bounds`.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub(crate) centre_bounds: bool,
    /// `--dive-every`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) dive_every: Option<u64>,
    /// `--mixture-search`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) mixture_search: Option<MixtureArg>,
    /// `--volume-hull`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) volume_hull: Option<HullArg>,
    /// The names of the synthetic tables' model mixture (empty: the model's
    /// one wireframe).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(crate) mixture: Vec<String>,
    /// … and of the real-photo tables' model.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(crate) real_mixture: Vec<String>,
    pub(crate) segment_inset: f64,
    /// The KITTI folder of the real-photo table, if it ran.
    pub(crate) kitti: Option<String>,
    /// Detections per KITTI frame scored by AP and AOS.
    #[serde(default)]
    pub(crate) kitti_detections: usize,
    /// KITTI boxes searched in the frame's own camera (not turned views).
    #[serde(default)]
    pub(crate) kitti_own_camera: bool,
    /// The KITTI frames of the table.
    #[serde(default = "all_frames")]
    pub(crate) kitti_fold: KittiFold,
    /// The IG02 folder and split of the real-photo table, if it ran.
    pub(crate) ig02: Option<(String, Ig02Split)>,
    /// The Stanford-Cars-3D folder of the real-photo table, if it ran.
    #[serde(default)]
    pub(crate) stanford_cars_3d: Option<String>,
}

fn all_frames() -> KittiFold {
    KittiFold::All
}

/// The paper's join counts of the split, as `metrics.json` reports them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Counts {
    pub(crate) val: usize,
    pub(crate) listed: usize,
    pub(crate) with_record: usize,
    pub(crate) one_car: usize,
    pub(crate) fine_viewpoint: usize,
    pub(crate) in_sbd: usize,
}

/// The model, as `metrics.json` reports it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ModelSummary {
    pub(crate) folder: String,
    pub(crate) command: String,
    pub(crate) primitives: usize,
    pub(crate) weights: std::collections::BTreeMap<String, Weights>,
    pub(crate) pose_weights: std::collections::BTreeMap<String, Weights>,
    /// The leaf value each kind's pose weights search with, when not the
    /// evaluation's ([`pipeline::Model::pose_leaf`]; empty with
    /// `--leaf-value`).
    #[serde(default)]
    pub(crate) pose_leaf_values: std::collections::BTreeMap<String, pipeline::LeafValue>,
    /// The kinds whose searches refine by sectors ([`pipeline::Model::pose_refine`]).
    #[serde(default)]
    pub(crate) pose_refine: std::collections::BTreeSet<pipeline::ModelKind>,
    /// The kinds whose searches run over the mixture
    /// ([`pipeline::Model::mixture_kinds`]; `None`: every search).
    #[serde(default)]
    pub(crate) mixture_kinds: Option<std::collections::BTreeSet<pipeline::ModelKind>>,
}

impl ModelSummary {
    /// Whether the searches of `kind` (`None`: No-Seg's) run over the
    /// mixture, when there is one (as [`pipeline::Model::uses_mixture`]).
    pub(crate) fn mixture_for(&self, kind: Option<pipeline::ModelKind>) -> bool {
        pipeline::Model::mixture_serves(self.mixture_kinds.as_ref(), kind)
    }
}

/// What the report needs beside the records.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Context {
    pub(crate) counts: Counts,
    pub(crate) model: ModelSummary,
}

/// What a run (or a shard of one) computed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Partial {
    pub(crate) version: u32,
    pub(crate) fingerprint: Settings,
    pub(crate) shard: [usize; 2],
    pub(crate) images: Vec<ImageRecord>,
    pub(crate) views: Vec<ViewRecord>,
    /// Views the Table 3 experiment chose in all (0: not run).
    pub(crate) views_total: usize,
    pub(crate) overlays: Vec<String>,
    /// The real-photo KITTI frames of this slice.
    pub(crate) kitti: Vec<experiments::KittiFrameRecord>,
    /// KITTI frames in all (over every shard).
    pub(crate) kitti_frames: usize,
    /// The real-photo IG02 photos of this slice.
    pub(crate) ig02: Vec<experiments::Ig02Record>,
    /// The real-photo Stanford-Cars-3D crops of this slice.
    pub(crate) stanford: Vec<experiments::StanfordRecord>,
    pub(crate) seconds: f64,
}

/// `partial.json`.
#[derive(Serialize, Deserialize)]
struct PartialFile {
    partial: Partial,
    context: Context,
}

fn parse_shard(s: Option<&str>) -> Result<[usize; 2]> {
    let Some(s) = s else { return Ok([1, 1]) };
    let bad = || format!("--shard {s}: expected K/N with 1 ≤ K ≤ N");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) =
        (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if k == 0 || n == 0 || k > n {
        return Err(bad());
    }
    Ok([k, n])
}

/// The model settings the evaluation's arguments replace
/// (`--segment-inset`, `--volume-hull`), for the synthetic and the
/// real-photo models alike.
fn overrides(args: &EvalArgs, model: &mut Model) {
    if let Some(px) = args.segment_inset {
        model.frame.segment_inset = px;
    }
    if let Some(h) = args.volume_hull {
        model.frame.volume_hull = h.value();
    }
    if args.no_model_refine {
        model.pose_refine.clear();
    }
    match args.mixture {
        MixtureUse::Model => {}
        MixtureUse::All => model.mixture_kinds = None,
        MixtureUse::None => model.mixture.clear(),
    }
}

/// The estimator of the evaluation: the model with the evaluation's search
/// settings.
fn estimator(args: &EvalArgs, mut model: Model) -> Result<Estimator> {
    if args.leaf_value.is_some() {
        // An explicit leaf value is every search's.
        model.pose_leaf.clear();
    }
    let pose = PoseParams {
        max_expansions: Some(args.max_expansions),
        leaf_value: args.leaf_value.unwrap_or(LeafArg::Bound).value(),
        refine: args.refine.then(pipeline::RefineParams::default),
        centre_bounds: args.centre_bounds,
        dive_every: args.dive_every,
        mixture_search: args.mixture_search.map_or(Default::default(), MixtureArg::value),
        ..PoseParams::default()
    };
    let params = EstimatorParams {
        joint: JointParams {
            pose,
            max_iterations: args.joint_iterations,
            starts: args.starts,
            ..JointParams::default()
        },
        view_weight: args.view_weight,
        repose_sectors: crate::infer::repose_sectors_of(args.repose_sectors),
        colour: pipeline::ColourStageParams {
            detector_reach: args.detector_reach,
            ..Default::default()
        },
        ..EstimatorParams::default()
    };
    Estimator::new(model, params).map_err(|e| e.to_string())
}

/// Computes the records of the images and views of one slice.
fn compute(args: &EvalArgs, shard: [usize; 2]) -> Result<(Partial, Context)> {
    let start = Instant::now();
    // The real-photo folders are checked before any work is done.
    for (flag, dir) in [
        ("--kitti", &args.kitti),
        ("--ig02", &args.ig02),
        ("--stanford-cars-3d", &args.stanford_cars_3d),
    ] {
        if let Some(d) = dir.as_ref().filter(|d| !d.is_dir()) {
            return Err(format!("{}: no such folder ({flag})", d.display()));
        }
    }
    let model_dir = args.model.clone().unwrap_or_else(crate::modelfile::default_model_dir);
    let ModelDir { mut model, info } = ModelDir::load(&model_dir)?;
    overrides(args, &mut model);
    let (roots, conv, desc) = roots(&args.data)?;
    let (val, counts) = load(&roots, &conv, Split::Val)?;
    let [k, n] = shard;
    eprintln!(
        "eval: {} val samples from {desc}{}",
        val.len(),
        if n > 1 { format!(", shard {k}/{n}") } else { String::new() }
    );
    let idx: Vec<usize> = (0..val.len()).filter(|&i| i % n == k - 1).collect();
    let chosen: Vec<&Sample> = idx.iter().map(|&i| &val[i]).collect();
    let est = estimator(args, model)?;
    // The model as the evaluation searches with it.
    let model = est.model();
    let summary = ModelSummary {
        folder: model_dir.display().to_string(),
        command: info.command.clone(),
        primitives: model.wireframe.primitives.len(),
        weights: model.weights.iter().map(|(k, w)| (k.name().to_string(), *w)).collect(),
        pose_weights: model.pose_weights.iter().map(|(k, w)| (k.name().to_string(), *w)).collect(),
        pose_leaf_values: model.pose_leaf.iter().map(|(k, l)| (k.name().to_string(), *l)).collect(),
        pose_refine: model.pose_refine.clone(),
        mixture_kinds: model.mixture_kinds.clone(),
    };
    let real_dir = args.real_model.clone().unwrap_or_else(|| {
        let d = crate::modelfile::real_model_dir();
        if d.is_dir() {
            d
        } else {
            model_dir.clone()
        }
    });
    let est_real = if real_dir == model_dir {
        est.with_params(est.params().clone()).map_err(|e| e.to_string())?
    } else {
        let ModelDir { mut model, .. } = ModelDir::load(&real_dir)?;
        overrides(args, &mut model);
        estimator(args, model)?
    };
    let t = Instant::now();
    let b = bar(chosen.len(), "frames");
    let data = experiments::prepare(
        est.car_models(),
        &chosen,
        &est.model().unary,
        &est.model().frame,
        || b.inc(1),
    )
    .map_err(|e| e.to_string())?;
    b.finish_and_clear();
    let frame_s = t.elapsed().as_secs_f64() / chosen.len().max(1) as f64;
    let plan = Plan {
        pose_images: args.pose_images.unwrap_or(usize::MAX),
        joint_images: args.joint_images.unwrap_or(usize::MAX),
        ..Plan::default()
    };
    let b = bar(data.len(), "images");
    let results: std::result::Result<Vec<_>, _> = data
        .par_iter()
        .zip(&idx)
        .map(|(x, &i)| {
            let r = experiments::evaluate_image(&est, i, &val[i], x, &plan, frame_s);
            b.inc(1);
            r
        })
        .collect();
    b.finish_and_clear();
    let results = results.map_err(|e| e.to_string())?;
    let out = out_dir(args);
    // Overlays of the first validation images in this slice.
    let mut overlays = Vec::new();
    for (r, (x, _)) in results.iter().zip(&data).filter(|(r, _)| r.record.index < args.overlays) {
        let s = &val[r.record.index];
        let img = crate::report::overlay(&est, s, x.frame.camera, &r.volume_mask, &r.hull)?;
        write_png(&out.join(format!("overlays/{}.png", s.id)), &img)?;
        let jname = format!("overlays/{}.jpg", s.id);
        write_jpeg(&out.join(&jname), &img, 85)?;
        overlays.push(jname);
    }
    let images: Vec<ImageRecord> = results.into_iter().map(|r| r.record).collect();
    // Table 3 on the 3DObject-layout set.
    let root = roots.voc.parent().and_then(|p| p.parent()).map(|p| p.join("3DObject"));
    let (views, views_total) = match root.filter(|r| r.is_dir() && args.azimuth8_images > 0) {
        Some(r) => azimuth8_views(&est, &r, args.azimuth8_images, !args.table3_no_box, shard)?,
        None => (Vec::new(), 0),
    };
    // The real-photo KITTI table.
    let kitti_dir = (!args.no_kitti).then(|| {
        args.kitti.clone().unwrap_or_else(|| workspace_root().join("fixtures").join("kitti"))
    });
    let (kitti, kitti_frames) = match &kitti_dir {
        Some(d) => {
            let params = experiments::KittiParams {
                detections: args.kitti_detections,
                turn: !args.kitti_own_camera,
                ..experiments::KittiParams::default()
            };
            kitti_frames_of(&est_real, d, &params, args.kitti_fold, shard)?
        }
        None => (Vec::new(), 0),
    };
    // Overlays of the first KITTI frames with an evaluated car (at most
    // two; each drawn by the shard that evaluated it).
    if let Some(d) = &kitti_dir {
        let root = datasets::kitti::KittiRoot::under(d);
        let mut first = Vec::new();
        for (i, id) in root.ids().map_err(|e| e.to_string())?.into_iter().enumerate() {
            if first.len() >= args.overlays.min(2) {
                break;
            }
            if !args.kitti_fold.holds(i) {
                continue;
            }
            let labels = root.labels(&id).map_err(|e| e.to_string())?;
            let moderate = |o: &datasets::kitti::KittiObject| {
                o.kind == datasets::kitti::ObjectType::Car
                    && o.fits(datasets::kitti::Difficulty::Moderate)
            };
            if labels.iter().any(moderate) {
                first.push(id);
            }
        }
        let mine = first.iter().filter(|id| kitti.iter().any(|c| &c.frame == *id));
        for id in mine {
            let img = crate::report::kitti_overlay(&est_real, d, id, &kitti)?;
            let name = format!("overlays/kitti_{id}.jpg");
            write_jpeg(&out.join(&name), &img, 85)?;
            overlays.push(name);
        }
    }
    let (ig02, ig02_overlays) = match &args.ig02 {
        Some(d) => ig02_records(&est_real, d, args.ig02_split, shard, args.overlays.min(3), &out)?,
        None => (Vec::new(), Vec::new()),
    };
    overlays.extend(ig02_overlays);
    let (stanford, stanford_overlays) = match &args.stanford_cars_3d {
        Some(d) => stanford_records(
            &est_real,
            d,
            args.kitti.as_deref(),
            shard,
            args.overlays.min(3),
            &out,
        )?,
        None => (Vec::new(), Vec::new()),
    };
    overlays.extend(stanford_overlays);
    let fingerprint = Settings {
        data: desc,
        val: val.len(),
        model: model_dir.display().to_string(),
        real_model: real_dir.display().to_string(),
        model_command: info.command,
        pose_images: plan.pose_images.min(val.len()),
        joint_images: plan.joint_images.min(val.len()),
        azimuth8_images: args.azimuth8_images,
        table3_no_box: args.table3_no_box,
        max_expansions: args.max_expansions,
        joint_iterations: args.joint_iterations,
        starts: args.starts,
        repose_sectors: args.repose_sectors,
        detector_reach: args.detector_reach,
        overlays: args.overlays,
        leaf_value: args.leaf_value,
        refine: args.refine,
        no_model_refine: args.no_model_refine,
        mixture_use: args.mixture,
        centre_bounds: args.centre_bounds,
        dive_every: args.dive_every,
        mixture_search: args.mixture_search,
        volume_hull: args.volume_hull,
        mixture: est.model().mixture.iter().map(|m| m.name.clone()).collect(),
        real_mixture: est_real.model().mixture.iter().map(|m| m.name.clone()).collect(),
        segment_inset: est.model().frame.segment_inset,
        kitti: kitti_dir.as_ref().map(|d| d.display().to_string()),
        kitti_detections: args.kitti_detections,
        kitti_own_camera: args.kitti_own_camera,
        kitti_fold: args.kitti_fold,
        ig02: args.ig02.as_ref().map(|d| (d.display().to_string(), args.ig02_split)),
        stanford_cars_3d: args.stanford_cars_3d.as_ref().map(|d| d.display().to_string()),
    };
    let partial = Partial {
        version: PARTIAL_VERSION,
        fingerprint,
        shard,
        images,
        views,
        views_total,
        overlays,
        kitti,
        kitti_frames,
        ig02,
        stanford,
        seconds: start.elapsed().as_secs_f64(),
    };
    let ctx = Context {
        counts: Counts {
            val: val.len(),
            listed: counts.listed,
            with_record: counts.with_record,
            one_car: counts.one_car,
            fine_viewpoint: counts.fine_viewpoint,
            in_sbd: counts.in_sbd,
        },
        model: summary,
    };
    Ok((partial, ctx))
}

/// `n` of `len` indices spread evenly, in order: `⌊i·len/n⌋` (all of
/// them when `n ≥ len`). Unlike every `⌊len/n⌋`-th index, this does not
/// fall on one phase of the set's layout when `len/n` is not whole (144 of
/// the 480 turntable views, every third, would all be at one distance).
fn spread(len: usize, n: usize) -> Vec<usize> {
    let n = n.min(len);
    (0..n).map(|i| i * len / n).collect()
}

/// Table 3: the views of this shard, read and evaluated.
fn azimuth8_views(
    est: &Estimator,
    root: &Path,
    n: usize,
    boxed: bool,
    [k, shards]: [usize; 2],
) -> Result<(Vec<ViewRecord>, usize)> {
    let views = object3d::list(root).map_err(|e| e.to_string())?;
    if views.is_empty() {
        return Err(format!("{}: no 3DObject views", root.display()));
    }
    let chosen: Vec<(usize, &object3d::ObjectView)> =
        spread(views.len(), n).into_iter().map(|i| &views[i]).enumerate().collect();
    let total = chosen.len();
    let mine: Vec<_> = chosen.into_iter().filter(|(i, _)| i % shards == k - 1).collect();
    let b = bar(mine.len(), "azimuth8");
    let out: Result<Vec<ViewRecord>> = mine
        .par_iter()
        .map(|(i, v)| {
            let img =
                image::open(&v.image).map_err(|e| format!("{}: {e}", v.image.display()))?.to_rgb8();
            let mask_path =
                v.mask.as_ref().ok_or_else(|| format!("{}: no mask", v.image.display()))?;
            let (mw, mh, mask) = object3d::read_mask(mask_path).map_err(|e| e.to_string())?;
            let mask = pipeline::PixelMask::new(mw as u32, mh as u32, mask)
                .map_err(|e| format!("{}: {e}", mask_path.display()))?;
            let r = experiments::azimuth8_view_in(est, *i, v.azimuth, img, &mask, boxed)
                .map_err(|e| format!("{}: {e}", v.image.display()))?;
            b.inc(1);
            Ok(r)
        })
        .collect();
    b.finish_and_clear();
    Ok((out?, total))
}

/// The IG02 records of this shard's photos (photos `i` of the split with
/// `i mod N = K − 1`).
/// The IG02 records of this shard's photos (photos `i` of the split with
/// `i mod N = K − 1`), and the overlays of the split's first `overlays`
/// photos written under `out` (each by the shard that evaluated it).
fn ig02_records(
    est: &Estimator,
    dir: &Path,
    split: Ig02Split,
    [k, shards]: [usize; 2],
    overlays: usize,
    out: &Path,
) -> Result<(Vec<experiments::Ig02Record>, Vec<String>)> {
    let root = datasets::ig02::Ig02Root::new(dir);
    let info = root.info().map_err(|e| e.to_string())?;
    let mut ids = Vec::new();
    for list in split.lists() {
        ids.extend(root.split(list).map_err(|e| e.to_string())?);
    }
    let mine: Vec<(usize, &String)> =
        ids.iter().enumerate().filter(|(i, _)| i % shards == k - 1).collect();
    let b = bar(mine.len(), "ig02");
    let res: Result<Vec<(experiments::Ig02Record, Option<String>)>> = mine
        .par_iter()
        .map(|&(i, id)| {
            let img = root.load(id, info.get(id)).map_err(|e| e.to_string())?;
            let r = experiments::ig02_image(est, &img).map_err(|e| e.to_string())?;
            // The true-box masks, for `peer_grabcut.py --ours-masks`.
            if let Some(m) = &r.true_box_mask {
                let png = image::GrayImage::from_fn(m.width(), m.height(), |x, y| {
                    image::Luma([if m[(y * m.width() + x) as usize] { 255 } else { 0 }])
                });
                write_png(&out.join("ig02_true_box").join(id).join("mask.png"), &png)?;
            }
            let shot = if i < overlays {
                let name = format!("overlays/ig02_{id}.jpg");
                write_jpeg(&out.join(&name), &crate::report::ig02_overlay(est, &img, &r)?, 85)?;
                Some(name)
            } else {
                None
            };
            b.inc(1);
            Ok((r.record, shot))
        })
        .collect();
    b.finish_and_clear();
    let (records, shots): (Vec<_>, Vec<_>) = res?.into_iter().unzip();
    Ok((records, shots.into_iter().flatten().collect()))
}

/// The Stanford-Cars-3D records of this shard's crops (crops `i`, sorted
/// by name, with `i mod N = K − 1`), and the overlays of the first
/// `overlays` crops written under `out`.
///
/// A model with a viewpoint classifier learnt from these crops would be
/// scored on what it learnt from: each crop is searched instead with a
/// classifier of the model's settings learnt from the crops of the other
/// folds (`i mod 5`) and, when `kitti` is given, the KITTI cars of the even
/// frames (as `train` learns it) — five-fold cross-fitting.
fn stanford_records(
    est: &Estimator,
    dir: &Path,
    kitti: Option<&Path>,
    [k, shards]: [usize; 2],
    overlays: usize,
    out: &Path,
) -> Result<(Vec<experiments::StanfordRecord>, Vec<String>)> {
    const FOLDS: usize = 5;
    let folds: Option<Vec<Estimator>> = match &est.model().view {
        Some(v) if est.params().view_weight > 0.0 => {
            // Read once; each fold learns from the others' crops and KITTI.
            let boxes = crate::train_real::view_examples(Some(dir), kitti, KittiFold::Even)?;
            let fold = |f: usize| -> Result<Estimator> {
                let others =
                    boxes.iter().filter(|b| b.stanford_index.is_none_or(|i| i % FOLDS != f));
                let view = crate::train_real::train_view(others, &v.params)?;
                let model = pipeline::Model { view: Some(view), ..est.model().clone() };
                Estimator::new(model, est.params().clone()).map_err(|e| e.to_string())
            };
            eprintln!("eval: Stanford-Cars-3D viewpoint classifiers for {FOLDS} folds");
            Some((0..FOLDS).map(fold).collect::<Result<_>>()?)
        }
        _ => None,
    };
    let root = datasets::stanford3d::Stanford3dRoot::new(dir);
    let poses = root.poses().map_err(|e| e.to_string())?;
    let crops = root.crops().map_err(|e| e.to_string())?;
    let mine: Vec<(usize, &String)> =
        crops.iter().enumerate().filter(|(i, _)| i % shards == k - 1).collect();
    let b = bar(mine.len(), "stanford");
    let res: Result<Vec<(experiments::StanfordRecord, Option<String>)>> = mine
        .par_iter()
        .map(|&(i, c)| {
            let path = root.crop_path(c);
            let truth =
                poses.get(c).ok_or_else(|| format!("{}: no pose annotation", path.display()))?;
            let img = image::open(&path).map_err(|e| format!("{}: {e}", path.display()))?.to_rgb8();
            let est = folds.as_ref().map_or(est, |f| &f[i % FOLDS]);
            let r = experiments::stanford_crop(est, c, img.clone(), truth)
                .map_err(|e| e.to_string())?;
            let shot = if i < overlays {
                let stem = c.trim_end_matches(".jpg");
                let name = format!("overlays/stanford_{stem}.jpg");
                write_jpeg(&out.join(&name), &crate::report::stanford_overlay(est, &img, &r)?, 85)?;
                Some(name)
            } else {
                None
            };
            b.inc(1);
            Ok((r, shot))
        })
        .collect();
    b.finish_and_clear();
    let (records, shots): (Vec<_>, Vec<_>) = res?.into_iter().unzip();
    Ok((records, shots.into_iter().flatten().collect()))
}

/// The KITTI records of this shard's frames (frames `i` with
/// `i mod N = K − 1`).
fn kitti_frames_of(
    est: &Estimator,
    dir: &Path,
    params: &experiments::KittiParams,
    fold: KittiFold,
    [k, shards]: [usize; 2],
) -> Result<(Vec<experiments::KittiFrameRecord>, usize)> {
    let root = datasets::kitti::KittiRoot::under(dir);
    let ids = root.ids().map_err(|e| e.to_string())?;
    if ids.is_empty() {
        return Err(format!("{}: no KITTI label files", dir.display()));
    }
    let ids: Vec<String> =
        ids.into_iter().enumerate().filter(|(i, _)| fold.holds(*i)).map(|(_, id)| id).collect();
    let mine: Vec<&String> =
        ids.iter().enumerate().filter(|(i, _)| i % shards == k - 1).map(|(_, id)| id).collect();
    let b = bar(mine.len(), "kitti");
    let out: Result<Vec<experiments::KittiFrameRecord>> = mine
        .par_iter()
        .map(|id| {
            let f = root.frame(id).map_err(|e| e.to_string())?;
            let r = experiments::kitti_frame(est, &f, params).map_err(|e| e.to_string());
            b.inc(1);
            r
        })
        .collect();
    b.finish_and_clear();
    Ok((out?, ids.len()))
}

fn out_dir(args: &EvalArgs) -> PathBuf {
    args.out.clone().unwrap_or_else(|| workspace_root().join("target").join("eval"))
}

pub(crate) fn run(args: &EvalArgs) -> Result<()> {
    let start = Instant::now();
    let out = out_dir(args);
    if !args.merge.is_empty() {
        return merge(args, &out, start);
    }
    let shard = parse_shard(args.shard.as_deref())?;
    let (partial, context) = compute(args, shard)?;
    if args.shard.is_some() {
        let (images, views) = (partial.images.len(), partial.views.len());
        let text =
            serde_json::to_string(&PartialFile { partial, context }).map_err(|e| e.to_string())?;
        write_atomic(&out.join("partial.json"), text.as_bytes())?;
        eprintln!(
            "eval: shard {}/{} ({images} images, {views} views) in {}",
            shard[0],
            shard[1],
            out.join("partial.json").display()
        );
        return Ok(());
    }
    crate::report::write(&out, &[partial], &context, start)
}

/// `--merge`: reads the shards, checks they are the slices of one
/// evaluation, and writes the report.
fn merge(args: &EvalArgs, out: &Path, start: Instant) -> Result<()> {
    let mut parts: Vec<(PathBuf, Partial)> = Vec::new();
    let mut ctx = None;
    for dir in &args.merge {
        let p = dir.join("partial.json");
        #[derive(Deserialize)]
        struct Head {
            partial: HeadPartial,
        }
        #[derive(Deserialize)]
        struct HeadPartial {
            version: u32,
        }
        let text = read_text(&p)?;
        let head: Head =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?;
        if head.partial.version != PARTIAL_VERSION {
            return Err(format!(
                "{}: partial version {}, this build reads {PARTIAL_VERSION}",
                p.display(),
                head.partial.version
            ));
        }
        let file: PartialFile =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?;
        ctx.get_or_insert(file.context);
        // Overlays travel with their shard.
        for jpg in &file.partial.overlays {
            for f in [jpg.clone(), jpg.replace(".jpg", ".png")] {
                let (src, dst) = (dir.join(&f), out.join(&f));
                if src != dst && src.is_file() {
                    let bytes =
                        std::fs::read(&src).map_err(|e| format!("{}: {e}", src.display()))?;
                    write_atomic(&dst, &bytes)?;
                }
            }
        }
        parts.push((p, file.partial));
    }
    let (first_path, first) = &parts[0];
    let n = first.shard[1];
    let mut seen = vec![false; n];
    for (p, part) in &parts {
        if part.fingerprint != first.fingerprint {
            return Err(format!(
                "{}: not a shard of the same evaluation as {} (data, model or settings differ)",
                p.display(),
                first_path.display()
            ));
        }
        if part.shard[1] != n {
            return Err(format!(
                "{}: shard {}/{} among shards of {n}",
                p.display(),
                part.shard[0],
                part.shard[1]
            ));
        }
        if std::mem::replace(&mut seen[part.shard[0] - 1], true) {
            return Err(format!("{}: shard {}/{n} given twice", p.display(), part.shard[0]));
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(format!("--merge: shard {}/{n} is missing", missing + 1));
    }
    let parts: Vec<Partial> = parts.into_iter().map(|(_, p)| p).collect();
    let ctx = ctx.ok_or("--merge: no shards")?;
    crate::report::write(out, &parts, &ctx, start)
}

#[cfg(test)]
mod tests {
    use super::spread;

    /// The turntable's 480 views are ordered by instance, azimuth, height
    /// and distance (the last fastest): 144 spread views take each of the
    /// 3 distances 48 times, 48 views are every tenth as before, and a
    /// count above the set takes it whole.
    #[test]
    fn views_are_spread_over_every_phase_of_the_layout() {
        let v = spread(480, 144);
        assert_eq!(v.len(), 144);
        assert!(v.windows(2).all(|w| w[0] < w[1]) && v[143] < 480);
        for d in 0..3 {
            assert_eq!(v.iter().filter(|&&i| i % 3 == d).count(), 48, "distance {d}");
        }
        assert_eq!(spread(480, 48), (0..48).map(|i| 10 * i).collect::<Vec<_>>());
        assert_eq!(spread(5, 9), vec![0, 1, 2, 3, 4]);
        assert!(spread(5, 0).is_empty());
    }
}
