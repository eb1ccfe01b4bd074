//! `cargo xtask train`: the unary model, the detector, the wireframe, the
//! weights of the four models for the segmentation experiment (given the
//! true pose) and of Shape and Volume for the pose experiment (given the
//! true segmentation), learnt by BCFW with `w ≥ 0`. Killed and run again
//! with the same arguments, it resumes from its finished stages.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use datasets::{Sample, Split};
use detector::{Detector, DetectorImage, DetectorParams};
use geometry::PoseSpace;
use pipeline::appearance::{UnaryModel, UnaryParams};
use pipeline::hog3d::{ExtractParams, Wireframe};
use pipeline::{
    learn_pose_weights, learn_seg_weights, train_unaries, BoxPriorParams, CarModels, FrameParams,
    Labelling, Model, ModelInfo, ModelKind, PoseExample, PoseLabel, PoseParams, SegExample,
    Weights,
};

use crate::common::{bar, workspace_root, Result};
use crate::data::{load, roots, DataArgs};
use crate::modelfile::ModelDir;

/// `cargo xtask train`.
#[derive(Args, Clone, Debug)]
pub(crate) struct TrainArgs {
    #[command(flatten)]
    pub(crate) data: DataArgs,
    /// Model folder to write.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Boosting rounds of the unary classifier.
    #[arg(long, default_value_t = 200)]
    pub(crate) rounds: usize,
    /// Context rings of the unaries' features (1: the adjacent
    /// superpixels; more adds the superpixels within 2, 3, … hops).
    #[arg(long, value_name = "N")]
    pub(crate) context_rings: Option<usize>,
    /// BCFW passes per model.
    #[arg(long, default_value_t = 40)]
    pub(crate) passes: usize,
    /// BCFW regularisation λ (below about 0.01 the w ≥ 0 solver has been
    /// seen to stall at w = 0 for the Unary model within 40 passes).
    #[arg(long, default_value_t = 0.1)]
    pub(crate) lambda: f64,
    /// Fraction of the training images that train the unaries; the rest
    /// learn the weights (on unaries they were not trained on).
    #[arg(long, default_value_t = 0.6)]
    pub(crate) unary_fraction: f64,
    /// Examples (of the weight images) of the pose experiment's learning.
    #[arg(long, default_value_t = 120)]
    pub(crate) pose_examples: usize,
    /// BCFW passes of the pose experiment (each oracle call is a search).
    #[arg(long, default_value_t = 4)]
    pub(crate) pose_passes: usize,
    /// Branch-and-bound budget (cells) of each loss-augmented search, per
    /// model of a mixture.
    #[arg(long, default_value_t = 3000)]
    pub(crate) pose_budget: u64,
    /// What a leaf is worth to the loss-augmented searches (`exact`: the
    /// leaf centre's exact score, so that the oracle maximises the function
    /// whose features it returns).
    #[arg(long, value_enum, default_value_t = crate::eval::LeafArg::Bound)]
    pub(crate) pose_leaf_value: crate::eval::LeafArg,
    /// What a leaf is worth to the Volume model's loss-augmented searches
    /// (default: `--pose-leaf-value`'s). A leaf value other than the
    /// paper's bound is stored in the model (`model.json`'s
    /// `pose_leaf_values`), and the searches with those weights use it.
    #[arg(long, value_enum)]
    pub(crate) volume_pose_leaf_value: Option<crate::eval::LeafArg>,
    /// Learn only the pose experiment's weights; every other part of the
    /// model (frames, unaries, detector, wireframe, segmentation weights,
    /// mixture) is the model folder `FROM`'s, unchanged. With a mixture
    /// (`mixture.json`), the oracle searches its models, with one set of
    /// weights for them all; an example's true model is the one whose
    /// volume fits its true mask best at its true pose.
    #[arg(
        long,
        value_name = "FROM",
        conflicts_with_all = ["ig02", "match_norm", "segment_inset", "rounds", "context_rings", "passes", "detector_c"]
    )]
    pub(crate) pose_only: Option<PathBuf>,
    /// HOG matching map of the frames (`zero-mean`: each bin's excess over
    /// its cell's mean); stored in the model.
    #[arg(long, value_enum, default_value_t = MatchArg::Plain)]
    pub(crate) match_norm: MatchArg,
    /// SVM cost C of the detector.
    #[arg(long, default_value_t = 0.1)]
    pub(crate) detector_c: f64,
    /// Read a primitive's segment label this many pixels inside the
    /// model's silhouette (0: the paper's `f_seg`); stored in the model.
    #[arg(long, default_value_t = 0.0, value_parser = parse_inset)]
    pub(crate) segment_inset: f64,
    /// Learn from real photos: an IG02 folder (unaries, segmentation
    /// weights, detector positives; see `train_real.rs`). Without it the
    /// model learns from the synthetic (or `--data`) set.
    #[arg(long, value_name = "DIR")]
    pub(crate) ig02: Option<PathBuf>,
    /// With `--ig02`: KITTI cars of one fold of the frames as detector
    /// positives.
    #[arg(long, value_name = "DIR", requires = "ig02")]
    pub(crate) kitti: Option<PathBuf>,
    /// The KITTI frames the detector learns from (measure on the others).
    #[arg(long, value_enum, default_value_t = crate::eval::KittiFold::Even)]
    pub(crate) kitti_fold: crate::eval::KittiFold,
    /// With `--ig02`: Stanford-Cars-3D crops as detector positives.
    #[arg(long, value_name = "DIR", requires = "ig02")]
    pub(crate) stanford_cars_3d: Option<PathBuf>,
    /// With `--ig02`: the poses the Shape and Volume weights learn with.
    #[arg(long, value_enum, default_value_t = crate::train_real::RealPoses::Pseudo)]
    pub(crate) real_poses: crate::train_real::RealPoses,
    /// With `--ig02`: add the first N synthetic training scenes to the
    /// unaries' and the detector's training.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "ig02")]
    pub(crate) synthetic: usize,
    /// With `--synthetic N`: the synthetic scenes train the detector only
    /// (they help it on KITTI and hurt the unaries on IG02).
    #[arg(long, requires = "synthetic")]
    pub(crate) synthetic_detector_only: bool,
    /// With `--synthetic N`: each synthetic scene's car is pasted, with its
    /// exact mask, box and pose, over a car-free window of an IG02 training
    /// photo scaled to the scene's size (the RenderForCNN recipe) instead of
    /// its rendered street.
    #[arg(long, requires = "synthetic")]
    pub(crate) synthetic_on_real: bool,
    /// With `--ig02 … --kitti DIR`: what the fold's KITTI cars and their
    /// true poses teach (docs/experiments.md).
    #[arg(long, value_enum, default_value_t = crate::train_real::KittiPoses::Off, requires = "kitti")]
    pub(crate) kitti_poses: crate::train_real::KittiPoses,
}

/// `--segment-inset PX`: a finite number of pixels ≥ 0.
pub(crate) fn parse_inset(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(px) if px.is_finite() && px >= 0.0 => Ok(px),
        _ => Err(format!("{s:?} is not a finite number of pixels ≥ 0")),
    }
}

/// The default model folder of `train`.
pub(crate) fn default_out() -> PathBuf {
    workspace_root().join("target").join("carseg3d").join("model")
}

/// The model's car: the mean sedan's wireframe.
pub(crate) fn default_wireframe() -> Result<Wireframe> {
    let car = synth::CarParams::mean_sedan().build().map_err(|e| e.to_string())?;
    Wireframe::from_mesh(&car.mesh, &ExtractParams::default()).map_err(|e| e.to_string())
}

/// How HOG becomes the matching map (`hog3d::MatchNorm`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum MatchArg {
    /// The paper's rescaled channels.
    Plain,
    /// Each bin's excess over its cell's mean.
    ZeroMean,
}

impl MatchArg {
    pub(crate) fn value(self) -> pipeline::hog3d::MatchNorm {
        match self {
            MatchArg::Plain => pipeline::hog3d::MatchNorm::Plain,
            MatchArg::ZeroMean => pipeline::hog3d::MatchNorm::ZeroMean,
        }
    }
}

/// Frames of samples with the terms of their true poses, in parallel,
/// with a progress bar.
fn examples(
    models: &CarModels,
    samples: &[Sample],
    unary: &UnaryModel,
    fp: &FrameParams,
    what: &str,
) -> Result<Vec<(SegExample, Labelling)>> {
    let b = bar(samples.len(), what);
    let out = experiments::prepare(models, samples, unary, fp, || b.inc(1));
    b.finish_and_clear();
    out.map_err(|e| e.to_string())
}

/// The stages a killed `train` resumes from: each writes one file under
/// `OUT/stages/` atomically, beside a fingerprint of the arguments and the
/// data; a later run with the same fingerprint loads the finished stages
/// instead of redoing them (every stage is deterministic, so the model is
/// the one an uninterrupted run makes).
pub(crate) struct Stages {
    dir: PathBuf,
}

impl Stages {
    pub(crate) fn open(out: &std::path::Path, fingerprint: &serde_json::Value) -> Result<Stages> {
        let dir = out.join("stages");
        let fp_path = dir.join("fingerprint.json");
        let same = std::fs::read_to_string(&fp_path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .is_some_and(|v| &v == fingerprint);
        if !same && dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        let text = serde_json::to_string_pretty(fingerprint).map_err(|e| e.to_string())?;
        crate::common::write_atomic(&fp_path, text.as_bytes())?;
        Ok(Stages { dir })
    }

    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The finished stage's text, if any.
    pub(crate) fn done(&self, name: &str) -> Option<String> {
        let t = std::fs::read_to_string(self.path(name)).ok()?;
        eprintln!("train: resuming: {name} already done");
        Some(t)
    }

    pub(crate) fn save(&self, name: &str, text: &str) -> Result<()> {
        crate::common::write_atomic(&self.path(name), text.as_bytes())
    }

    /// A finished weights stage (`{"weights": …, "info": …}`, as
    /// [`Stages::save_weights`] writes it), if any.
    pub(crate) fn weights_done(&self, name: &str) -> Result<Option<(Weights, serde_json::Value)>> {
        let Some(t) = self.done(name) else { return Ok(None) };
        let v: serde_json::Value =
            serde_json::from_str(&t).map_err(|e| format!("stages/{name}: {e}"))?;
        let w: Weights = serde_json::from_value(v["weights"].clone())
            .map_err(|e| format!("stages/{name}: {e}"))?;
        Ok(Some((w, v["info"].clone())))
    }

    /// Saves a weights stage with what its training reported.
    pub(crate) fn save_weights(
        &self,
        name: &str,
        w: &Weights,
        info: &serde_json::Value,
    ) -> Result<()> {
        self.save(name, &serde_json::json!({ "weights": w, "info": info }).to_string())
    }
}

/// The branch-and-bound settings of the loss-augmented searches that learn
/// the pose weights of `kind` (`--pose-budget`, `--pose-leaf-value`,
/// `--volume-pose-leaf-value`).
pub(crate) fn oracle_search(args: &TrainArgs, kind: ModelKind) -> PoseParams {
    PoseParams {
        max_expansions: Some(args.pose_budget),
        leaf_value: oracle_leaf(args, kind).value(),
        ..PoseParams::default()
    }
}

/// The leaf value of the loss-augmented searches of `kind`.
fn oracle_leaf(args: &TrainArgs, kind: ModelKind) -> crate::eval::LeafArg {
    match (kind, args.volume_pose_leaf_value) {
        (ModelKind::Volume, Some(l)) => l,
        _ => args.pose_leaf_value,
    }
}

/// The model's [`Model::pose_leaf`]: the kinds whose pose weights were
/// learnt with leaves worth other than their bound (the paper's search,
/// which the estimator does by default).
pub(crate) fn pose_leaf_values(
    args: &TrainArgs,
) -> std::collections::BTreeMap<ModelKind, pipeline::LeafValue> {
    [ModelKind::Shape, ModelKind::Volume]
        .into_iter()
        .map(|k| (k, oracle_leaf(args, k).value()))
        .filter(|(_, l)| *l != pipeline::LeafValue::Bound)
        .collect()
}

/// BCFW settings for `passes` passes at `--lambda`, without duality-gap
/// checks (the pose oracles are searches, their gap is not exact).
pub(crate) fn fixed_passes(args: &TrainArgs, passes: usize) -> pipeline::ssvm_learn::BcfwParams {
    pipeline::ssvm_learn::BcfwParams {
        lambda: Some(args.lambda),
        max_passes: passes,
        gap_check: 0,
        ..Default::default()
    }
}

/// The pose experiment's weights of `kind` by BCFW on `data` over
/// `passes` passes ([`fixed_passes`], [`oracle_search`]), with a progress
/// bar, saved as stage `name` with the run's report and the fields of
/// `extra`. Gives the weights and that report.
pub(crate) fn pose_weights_stage(
    stages: &Stages,
    args: &TrainArgs,
    name: &str,
    kind: ModelKind,
    data: &[(PoseExample, PoseLabel)],
    passes: usize,
    extra: serde_json::Value,
) -> Result<(Weights, serde_json::Value)> {
    let b = bar(passes, &format!("pose {}", kind.name()));
    let (w, info) = learn_pose_weights(
        data,
        kind,
        &oracle_search(args, kind),
        &fixed_passes(args, passes),
        |p| {
            b.set_position(p.pass as u64);
            std::ops::ControlFlow::Continue(())
        },
    )
    .map_err(|e| format!("train pose {}: {e}", kind.name()))?;
    b.finish_and_clear();
    eprintln!(
        "train: pose {} weights {:?} from {} examples ({} passes, primal {:.4}, gap {:.2e}, {:.0} s)",
        kind.name(),
        w,
        data.len(),
        info.passes,
        info.last.primal,
        info.last.gap,
        info.elapsed.as_secs_f64()
    );
    let mut report = serde_json::json!({ "examples": data.len(), "passes": info.passes, "primal": info.last.primal, "gap": info.last.gap, "seconds": info.elapsed.as_secs_f64() });
    if let (Some(r), Some(e)) = (report.as_object_mut(), extra.as_object()) {
        r.extend(e.clone());
    }
    stages.save_weights(name, &w, &report)?;
    Ok((w, report))
}

/// The segmentation weights of `kind` by BCFW on `data` (`w ≥ 0`), with
/// a progress bar: stage `seg_<kind>.json`, loaded when a killed run left
/// it. Gives the weights and the stage's report.
pub(crate) fn seg_weights_stage(
    stages: &Stages,
    args: &TrainArgs,
    kind: ModelKind,
    data: &[(SegExample, Labelling)],
) -> Result<(Weights, serde_json::Value)> {
    let name = format!("seg_{}.json", kind.name());
    if let Some(done) = stages.weights_done(&name)? {
        return Ok(done);
    }
    let b = bar(args.passes, kind.name());
    let params = pipeline::ssvm_learn::BcfwParams {
        lambda: Some(args.lambda),
        max_passes: args.passes,
        gap_check: 5,
        gap_threshold: 1e-4,
        ..Default::default()
    };
    let (w, info) = learn_seg_weights(data, kind, &params, |p| {
        b.set_position(p.pass as u64);
        std::ops::ControlFlow::Continue(())
    })
    .map_err(|e| format!("train {}: {e}", kind.name()))?;
    b.finish_and_clear();
    eprintln!(
        "train: {} weights {:?} ({} passes, primal {:.4}, gap {:.2e})",
        kind.name(),
        w,
        info.passes,
        info.last.primal,
        info.last.gap
    );
    let info = serde_json::json!({ "examples": data.len(), "passes": info.passes, "primal": info.last.primal, "gap": info.last.gap, "seconds": info.elapsed.as_secs_f64() });
    stages.save_weights(&name, &w, &info)?;
    Ok((w, info))
}

/// Runs `f` on the pose examples `pd`, with `lend`: as a kind that does
/// not search the mixture sees them, every example's mixture lent out and
/// its truth naming the model's own wireframe (model 0; the true pose
/// stays, a label's pose does not depend on the model it names). The
/// examples are given back as they were, whatever `f` returns.
pub(crate) fn with_mixture_lent<T>(
    pd: &mut [(PoseExample, PoseLabel)],
    lend: bool,
    f: impl FnOnce(&[(PoseExample, PoseLabel)]) -> Result<T>,
) -> Result<T> {
    let mut lent = Vec::new();
    if lend {
        for (x, y) in pd.iter_mut() {
            lent.push((std::mem::take(&mut x.mixture), std::mem::take(&mut y.model)));
        }
    }
    let out = f(pd);
    for ((x, y), (mixture, model)) in pd.iter_mut().zip(lent) {
        x.mixture = mixture;
        y.model = model;
    }
    out
}

/// How many examples take each model of their mixture as their truth
/// (the counts, in the mixture's order).
pub(crate) fn truth_counts(data: &[(PoseExample, PoseLabel)]) -> serde_json::Value {
    let n = data.iter().map(|(x, _)| x.mixture.len()).max().unwrap_or(0);
    let mut counts = vec![0usize; n];
    for (_, y) in data {
        if let Some(c) = counts.get_mut(y.model) {
            *c += 1;
        }
    }
    serde_json::json!(counts)
}

/// Writes `model.json` of `dir` (a model that differs from the folder
/// `from`'s only there) into `out`, and every other file of `from` into
/// `out` as it is, byte for byte (nothing when `out` is `from`).
pub(crate) fn save_pose_only(
    dir: &ModelDir,
    from: &std::path::Path,
    out: &std::path::Path,
) -> Result<()> {
    let files = dir.model.to_files(&dir.info).map_err(|e| format!("{}: {e}", out.display()))?;
    let same = |a: &std::path::Path, b: &std::path::Path| matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y);
    if !same(from, out) {
        for (name, _) in files.iter().filter(|(n, _)| *n != pipeline::MODEL_FILES[0]) {
            let bytes = std::fs::read(from.join(name))
                .map_err(|e| format!("{}: {e}", from.join(name).display()))?;
            crate::common::write_atomic(&out.join(name), &bytes)?;
        }
    }
    let (name, text) = files
        .iter()
        .find(|(n, _)| *n == pipeline::MODEL_FILES[0])
        .ok_or("a model's files hold model.json")?;
    crate::common::write_atomic(&out.join(name), text.as_bytes())
}

/// Stage 1 of `train`: the unaries on `for_unary`, loaded when a killed
/// run left them; with the stage's report.
fn unary_stage(
    stages: &Stages,
    args: &TrainArgs,
    for_unary: &[Sample],
    fp: &FrameParams,
) -> Result<(UnaryModel, serde_json::Value)> {
    Ok(match stages.done("unary.json") {
        Some(t) => {
            let u = UnaryModel::from_json(&t).map_err(|e| format!("stages/unary.json: {e}"))?;
            let info = stages
                .done("unary_info.json")
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or(serde_json::Value::Null);
            (u, info)
        }
        None => {
            let b = bar(for_unary.len(), "superpixels");
            let t = Instant::now();
            let imgs: Vec<&image::RgbImage> = for_unary.iter().map(|s| &s.image).collect();
            let masks: Vec<&[bool]> = for_unary.iter().map(|s| s.mask.as_slice()).collect();
            let (unary, uinfo) = train_unaries(
                &imgs,
                &masks,
                None,
                fp,
                &UnaryParams {
                    rounds: args.rounds,
                    context_rings: args.context_rings.unwrap_or(1),
                    ..UnaryParams::default()
                },
                || b.inc(1),
            )
            .map_err(|e| format!("train unaries: {e}"))?;
            b.finish_and_clear();
            eprintln!(
                "train: unaries on {} images in {:.1} s (holdout accuracy {:.3})",
                imgs.len(),
                t.elapsed().as_secs_f64(),
                uinfo.holdout_accuracy
            );
            let info = serde_json::json!({ "rounds": uinfo.rounds, "train_accuracy": uinfo.train_accuracy, "holdout_accuracy": uinfo.holdout_accuracy, "seconds": uinfo.seconds });
            stages.save("unary_info.json", &info.to_string())?;
            stages.save("unary.json", &unary.to_json())?;
            (unary, info)
        }
    })
}

/// Stage 2 of `train`: the detector on every training image, loaded when a
/// killed run left it.
fn detector_stage(stages: &Stages, args: &TrainArgs, train: &[Sample]) -> Result<Detector> {
    Ok(match stages.done("detector.json") {
        Some(t) => {
            let d: Detector =
                serde_json::from_str(&t).map_err(|e| format!("stages/detector.json: {e}"))?;
            d.validate().map_err(|e| format!("stages/detector.json: {e}"))?;
            d
        }
        None => {
            let t = Instant::now();
            let imgs: Vec<DetectorImage<'_>> = train
                .iter()
                .map(|s| DetectorImage { image: &s.image, boxes: vec![s.bbox], ignore: vec![] })
                .collect();
            let dp = DetectorParams { c: args.detector_c, ..DetectorParams::default() };
            let d = Detector::train(&imgs, &dp).map_err(|e| format!("train detector: {e}"))?;
            stages.save(
                "detector.json",
                &serde_json::to_string(&d).map_err(|e| format!("detector.json: {e}"))?,
            )?;
            eprintln!(
                "train: detector ({} templates) on {} images in {:.1} s",
                d.components.len(),
                imgs.len(),
                t.elapsed().as_secs_f64()
            );
            d
        }
    })
}

pub(crate) fn run(args: &TrainArgs) -> Result<()> {
    if let Some(dir) = &args.ig02 {
        for (flag, d) in [
            ("--ig02", Some(dir)),
            ("--kitti", args.kitti.as_ref()),
            ("--stanford-cars-3d", args.stanford_cars_3d.as_ref()),
        ] {
            if let Some(d) = d.filter(|d| !d.is_dir()) {
                return Err(format!("{flag} {}: no such folder", d.display()));
            }
        }
        return crate::train_real::run(args, dir);
    }
    let start = Instant::now();
    if !(args.unary_fraction > 0.0 && args.unary_fraction < 1.0) {
        return Err(format!("--unary-fraction {} must lie in (0, 1)", args.unary_fraction));
    }
    // `--pose-only FROM`: every part but the pose weights is FROM's (read
    // before any data is made).
    let base = match args.pose_only.as_deref() {
        Some(from) => Some((from, ModelDir::load(from)?)),
        None => None,
    };
    // With `--kitti`: the pose weights from KITTI's cars instead.
    if let (Some((from, _)), Some(dir)) = (&base, &args.kitti) {
        let from = from.to_path_buf();
        let (_, b) = base.expect("matched above");
        return crate::train_real::kitti_pose_only(args, &from, b, dir);
    }
    let (roots, conv, desc) = roots(&args.data)?;
    let (train, counts) = load(&roots, &conv, Split::Train)?;
    eprintln!("train: {} samples from {desc} ({counts:?})", train.len());
    if train.len() < 2 {
        return Err("train: at least 2 training samples are needed".into());
    }
    let out = args.out.clone().unwrap_or_else(default_out);
    let stages = Stages::open(
        &out,
        &serde_json::json!({
            "data": desc, "samples": train.len(), "rounds": args.rounds, "context_rings": args.context_rings, "passes": args.passes,
            "lambda": args.lambda, "unary_fraction": args.unary_fraction,
            "pose_examples": args.pose_examples, "pose_passes": args.pose_passes,
            "pose_budget": args.pose_budget, "pose_leaf_value": args.pose_leaf_value,
            "volume_pose_leaf_value": args.volume_pose_leaf_value,
            "pose_only": args.pose_only,
            "match_norm": args.match_norm, "detector_c": args.detector_c,
            "segment_inset": args.segment_inset,
        }),
    )?;
    let n_unary =
        ((train.len() as f64 * args.unary_fraction).round() as usize).clamp(1, train.len() - 1);
    let (for_unary, for_weights) = train.split_at(n_unary);
    let fp = match &base {
        Some((_, b)) => b.model.frame.clone(),
        None => FrameParams {
            segment_inset: args.segment_inset,
            match_norm: args.match_norm.value(),
            ..FrameParams::default()
        },
    };
    // Stage 1: the unaries; stage 2: the detector, on every training
    // image (or FROM's).
    let (unary, uinfo) = match &base {
        Some((_, b)) => (b.model.unary.clone(), serde_json::Value::Null),
        None => unary_stage(&stages, args, for_unary, &fp)?,
    };
    let detector = match &base {
        Some((_, b)) => {
            b.model.detector.clone().ok_or("--pose-only: that model has no detector")?
        }
        None => detector_stage(&stages, args, &train)?,
    };
    let wf = match &base {
        Some((_, b)) => b.model.wireframe.clone(),
        None => default_wireframe()?,
    };
    // FROM's models, with its mixture if it has one: the pose oracle
    // searches them (one set of weights for all of them).
    let models = match &base {
        Some((_, b)) => CarModels::of_model(&b.model),
        None => CarModels::new(&wf, &fp),
    };
    let mut data = examples(&models, for_weights, &unary, &fp, "frames")?;
    let mut weights = BTreeMap::new();
    let mut report = serde_json::Map::new();
    // Stage 3: the segmentation experiment's weights, model by model.
    match &base {
        Some((_, b)) => weights = b.model.weights.clone(),
        None => {
            for kind in
                [ModelKind::Unary, ModelKind::UnaryPairwise, ModelKind::Shape, ModelKind::Volume]
            {
                let (w, info) = seg_weights_stage(&stages, args, kind, &data)?;
                report.insert(kind.name().into(), info);
                weights.insert(kind, w);
            }
        }
    }
    // Stage 4: the pose experiment's weights (pose given the true
    // segmentation, azimuth loss, branch-and-bound oracle inside the box
    // prior of the true box).
    let space = PoseSpace::default();
    let n_pose = args.pose_examples.min(data.len());
    let mut pose_weights = BTreeMap::new();
    let mut pose_report = serde_json::Map::new();
    let mut pose_data: Option<Vec<(PoseExample, PoseLabel)>> = None;
    for kind in [ModelKind::Shape, ModelKind::Volume] {
        let name = format!("pose_{}.json", kind.name());
        if let Some((w, info)) = stages.weights_done(&name)? {
            pose_weights.insert(kind, w);
            pose_report.insert(kind.name().into(), info);
            continue;
        }
        if pose_data.is_none() {
            // The segmentation stage is over: its frames move into the pose
            // examples rather than being copied.
            let mut v = Vec::new();
            for ((x, y), s) in std::mem::take(&mut data).into_iter().zip(for_weights).take(n_pose) {
                let prior = |m: &pipeline::CarModel3d| {
                    pipeline::box_prior(m, &space, s.bbox, &BoxPriorParams::default())
                        .map_err(|e| format!("{}: {e}", s.id))
                };
                let model = models.get(x.frame.camera).map_err(|e| e.to_string())?;
                let restrict = prior(&model)?;
                let members = if !models.has_mixture() {
                    Vec::new()
                } else {
                    let all = models.mixture(x.frame.camera).map_err(|e| e.to_string())?;
                    all.iter()
                        .map(|m| Ok((m.clone(), Some(prior(m)?))))
                        .collect::<Result<Vec<_>>>()?
                };
                let example = PoseExample {
                    frame: x.frame,
                    model,
                    labels: y.labels,
                    space,
                    restrict: Some(restrict),
                    mixture: members,
                };
                let truth = example.truth(s.pose).map_err(|e| format!("{}: {e}", s.id))?;
                v.push((example, truth));
            }
            pose_data = Some(v);
        }
        let pd = pose_data.as_deref_mut().unwrap_or(&mut []);
        if pd.is_empty() {
            return Err("train: no examples for the pose experiment".into());
        }
        // A kind whose searches do not use FROM's mixture (its
        // `mixture_kinds`) learns on the model's own wireframe, as it will
        // search.
        let on_mixture = base.as_ref().is_none_or(|(_, b)| b.model.uses_mixture(Some(kind)));
        let lend = models.has_mixture() && !on_mixture;
        let (w, info) = with_mixture_lent(pd, lend, |pd| {
            // With a mixture: how many examples take each model as their truth.
            let extra = if !models.has_mixture() || lend {
                serde_json::json!({})
            } else {
                serde_json::json!({ "truth_models": truth_counts(pd) })
            };
            pose_weights_stage(&stages, args, &name, kind, pd, args.pose_passes, extra)
        })?;
        pose_report.insert(kind.name().into(), info);
        pose_weights.insert(kind, w);
    }
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    if let Some((from, b)) = base {
        // FROM's model with the new pose weights; its training record
        // keeps what made the other parts.
        let mut training = b.info.training.clone();
        if let Some(t) = training.as_object_mut() {
            t.insert("pose_bcfw".into(), serde_json::Value::Object(pose_report));
            t.insert("pose_only".into(), serde_json::json!({ "from": b.info.command, "data": desc, "seconds": start.elapsed().as_secs_f64() }));
        }
        let model = Model { pose_weights, pose_leaf: pose_leaf_values(args), ..b.model };
        save_pose_only(&ModelDir { model, info: ModelInfo { command, training } }, from, &out)?;
        std::fs::remove_dir_all(&stages.dir)
            .map_err(|e| format!("{}: {e}", stages.dir.display()))?;
        eprintln!(
            "train: pose weights written with the other parts of the given model to {} in {:.0} s",
            out.display(),
            start.elapsed().as_secs_f64()
        );
        return Ok(());
    }
    let training = serde_json::json!({
        "data": desc,
        "samples": train.len(),
        "unary_images": for_unary.len(),
        "weight_images": for_weights.len(),
        "unary": uinfo,
        "detector": { "templates": detector.components.len(), "images": train.len() },
        "bcfw": report,
        "pose_bcfw": pose_report,
        "seconds": start.elapsed().as_secs_f64(),
    });
    let model = Model {
        frame: fp,
        unary,
        wireframe: wf,
        detector: Some(detector),
        weights,
        pose_weights,
        repose: false,
        pose_leaf: pose_leaf_values(args),
        // Freshly learnt: no search refines, a mixture (when one is added
        // later) serves every search.
        pose_refine: Default::default(),
        mixture_kinds: None,
        mixture: Vec::new(),
        view: None,
    };
    ModelDir { model, info: ModelInfo { command, training } }.save(&out)?;
    // The model is complete: the stages are no longer needed.
    std::fs::remove_dir_all(&stages.dir).map_err(|e| format!("{}: {e}", stages.dir.display()))?;
    eprintln!(
        "train: model written to {} in {:.0} s",
        out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
