//! `cargo xtask train`: the unary model, the wireframe, and the weights of
//! the four models for the segmentation experiment (given the true pose),
//! learnt by BCFW with `w ≥ 0`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use pipeline::appearance::{UnaryModel, UnaryParams};
use pipeline::datasets::{Sample, Split};
use pipeline::hog3d::{ExtractParams, Wireframe};
use pipeline::{
    learn_seg_weights, train_unaries, CarModel3d, Frame, FrameParams, Labelling, ModelKind,
    PoseTerms, SegExample,
};
use rayon::prelude::*;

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
}

/// The default model folder of `train`.
pub(crate) fn default_out() -> PathBuf {
    workspace_root().join("target").join("carseg3d").join("model")
}

/// The model's car: the mean sedan's wireframe.
pub(crate) fn default_wireframe() -> Result<Wireframe> {
    let car = pipeline::synth::CarParams::mean_sedan().build().map_err(|e| e.to_string())?;
    Wireframe::from_mesh(&car.mesh, &ExtractParams::default()).map_err(|e| e.to_string())
}

/// The wireframe's shape and volume models, built once per image size
/// (building one computes the model's 3-D hull; a dataset has few sizes).
pub(crate) struct CarModels<'a> {
    wireframe: &'a Wireframe,
    cell_size: usize,
    built: std::sync::Mutex<std::collections::HashMap<(u32, u32), std::sync::Arc<CarModel3d>>>,
}

impl<'a> CarModels<'a> {
    pub(crate) fn new(wireframe: &'a Wireframe, cell_size: usize) -> CarModels<'a> {
        CarModels { wireframe, cell_size, built: Default::default() }
    }

    /// The models for a camera.
    pub(crate) fn get(
        &self,
        camera: pipeline::geometry::Camera,
    ) -> Result<std::sync::Arc<CarModel3d>> {
        let key = (camera.width(), camera.height());
        let mut built = self.built.lock().map_err(|_| "car model cache poisoned".to_string())?;
        if let Some(m) = built.get(&key) {
            return Ok(m.clone());
        }
        let m = std::sync::Arc::new(
            CarModel3d::new(self.wireframe, camera, self.cell_size, Default::default())
                .map_err(|e| e.to_string())?,
        );
        built.insert(key, m.clone());
        Ok(m)
    }
}

/// Frames of samples with the terms of their true poses, in parallel.
pub(crate) fn examples(
    models: &CarModels<'_>,
    samples: &[Sample],
    unary: &UnaryModel,
    fp: &FrameParams,
    what: &str,
) -> Result<Vec<(SegExample, Labelling)>> {
    let b = bar(samples.len(), what);
    let out: std::result::Result<Vec<_>, String> = samples
        .par_iter()
        .map(|s| {
            let frame =
                Frame::new(s.image.clone(), unary, fp).map_err(|e| format!("{}: {e}", s.id))?;
            let model = models.get(frame.camera)?;
            let terms =
                PoseTerms::new(&frame, &model, &s.pose).map_err(|e| format!("{}: {e}", s.id))?;
            let truth = Labelling::new(
                &frame,
                frame.majority(&s.mask).map_err(|e| format!("{}: {e}", s.id))?,
            );
            b.inc(1);
            Ok((SegExample { frame, terms: Some(terms) }, truth))
        })
        .collect();
    b.finish_and_clear();
    out
}

pub(crate) fn run(args: &TrainArgs) -> Result<()> {
    let start = Instant::now();
    if !(args.unary_fraction > 0.0 && args.unary_fraction < 1.0) {
        return Err(format!("--unary-fraction {} must lie in (0, 1)", args.unary_fraction));
    }
    let (roots, conv, desc) = roots(&args.data)?;
    let (train, counts) = load(&roots, &conv, Split::Train)?;
    eprintln!("train: {} samples from {desc} ({counts:?})", train.len());
    if train.len() < 2 {
        return Err("train: at least 2 training samples are needed".into());
    }
    let n_unary =
        ((train.len() as f64 * args.unary_fraction).round() as usize).clamp(1, train.len() - 1);
    let (for_unary, for_weights) = train.split_at(n_unary);
    let fp = FrameParams::default();
    let b = bar(for_unary.len(), "superpixels");
    let t = Instant::now();
    let imgs: Vec<&image::RgbImage> = for_unary.iter().map(|s| &s.image).collect();
    let masks: Vec<&[bool]> = for_unary.iter().map(|s| s.mask.as_slice()).collect();
    let (unary, uinfo) = train_unaries(
        &imgs,
        &masks,
        &fp,
        &UnaryParams { rounds: args.rounds, ..UnaryParams::default() },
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
    let wf = default_wireframe()?;
    let data = examples(&CarModels::new(&wf, fp.cell_size), for_weights, &unary, &fp, "frames")?;
    let m = wf.primitives.len();
    let mut weights = BTreeMap::new();
    let mut report = serde_json::Map::new();
    for kind in [ModelKind::Unary, ModelKind::UnaryPairwise, ModelKind::Shape, ModelKind::Volume] {
        let b = bar(args.passes, kind.name());
        let params = pipeline::ssvm_learn::BcfwParams {
            lambda: Some(args.lambda),
            max_passes: args.passes,
            gap_check: 5,
            gap_threshold: 1e-4,
            ..Default::default()
        };
        let (w, info) = learn_seg_weights(&data, kind, m, &params, |p| {
            b.set_position(p.pass as u64);
            std::ops::ControlFlow::Continue(())
        })
        .map_err(|e| format!("train {}: {e}", kind.name()))?;
        b.finish_and_clear();
        eprintln!(
            "train: {} weights {:?} ({} passes, primal {:.4}, gap {:.2e})",
            kind.name(),
            w.0,
            info.passes,
            info.last.primal,
            info.last.gap
        );
        report.insert(
            kind.name().into(),
            serde_json::json!({ "passes": info.passes, "primal": info.last.primal, "gap": info.last.gap, "seconds": info.elapsed.as_secs_f64() }),
        );
        weights.insert(kind.name().to_string(), w);
    }
    let out = args.out.clone().unwrap_or_else(default_out);
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let training = serde_json::json!({
        "data": desc,
        "samples": train.len(),
        "unary_images": for_unary.len(),
        "weight_images": for_weights.len(),
        "unary": { "rounds": uinfo.rounds, "train_accuracy": uinfo.train_accuracy, "holdout_accuracy": uinfo.holdout_accuracy, "seconds": uinfo.seconds },
        "bcfw": report,
        "seconds": start.elapsed().as_secs_f64(),
    });
    ModelDir { frame: fp, weights, wireframe: wf, unary, command, training }.save(&out)?;
    eprintln!(
        "train: model written to {} in {:.0} s",
        out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
