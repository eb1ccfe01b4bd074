//! The experiments on one image (or one view): from a prepared sample to
//! its record. The tables are computed from the records
//! ([`crate::summarize`]), so that slices of a dataset evaluated apart
//! merge into the tables of one run.

use std::collections::BTreeMap;
use std::time::Instant;

use datasets::Sample;
use geometry::Pose;
use pipeline::metrics::{azimuth8, azimuth_error_deg, voc_overlap, IouCounts};
use pipeline::{
    model_box, segment_given_pose, CarModel3d, CarModels, Estimator, Frame, FrameParams,
    JointMethod, Labelling, PixelMask, PoseObjective, PoseParams, PoseTerms, SegExample,
};
use serde::{Deserialize, Serialize};

use crate::error::{on, Error, Result};
use crate::spec::{
    BoxPrior, JointRunSpec, PoseModel, PoseRunSpec, SegRun, AZIMUTH8_RUNS, SEG_RUNS,
};

/// The detector's best box on an image and its overlap with the truth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectionRecord {
    /// `[x0, y0, x1, y1]`.
    pub bbox: [f64; 4],
    /// The detector's score.
    pub score: f64,
    /// VOC overlap with the true box.
    pub overlap: f64,
}

/// One pose search's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    /// The azimuth found, degrees.
    pub azimuth_deg: f64,
    /// Overlap of the model's projected box at the pose with the true box.
    pub overlap: f64,
    /// Circular azimuth error, degrees.
    pub azimuth_error_deg: f64,
    /// The pose's exact score.
    pub score: f64,
    /// Cells expanded.
    pub expanded: u64,
    /// Seconds.
    pub seconds: f64,
    /// The model of the estimator's mixture the pose belongs to (its
    /// index; 0 without a mixture).
    #[serde(default)]
    pub model: usize,
}

/// One joint-inference run's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointRecord {
    /// Pixel counts of the segmentation against the truth.
    pub counts: IouCounts,
    /// Overlap of the model's projected box at the pose with the true box.
    pub overlap: f64,
    /// Circular azimuth error, degrees.
    pub azimuth_error_deg: f64,
    /// `E(X, T)`.
    pub energy: f64,
    /// Alternation steps.
    pub iterations: usize,
    /// Cells expanded (its `T⁰`'s included).
    pub expanded: u64,
    /// Seconds (its `T⁰`'s included).
    pub seconds: f64,
}

/// Everything one validation image contributes to the tables.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    /// Index of the image in the split.
    pub index: usize,
    /// Its id.
    pub id: String,
    /// Table 1: pixel counts of each run, by key.
    pub seg: BTreeMap<String, IouCounts>,
    /// The detector's best box.
    pub detection: Option<DetectionRecord>,
    /// Table 4: each pose run, by key.
    pub pose: BTreeMap<String, PoseRecord>,
    /// Table 5: each joint run, by key.
    pub joint: BTreeMap<String, JointRecord>,
    /// Seconds to prepare the frame (the split's mean).
    pub frame_seconds: f64,
}

/// One 3DObject view's result (Table 3).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ViewRecord {
    /// Index among the chosen views.
    pub index: usize,
    /// Its true 8-way azimuth class.
    pub label: usize,
    /// The class found by each run, by key.
    pub found: BTreeMap<String, usize>,
    /// Whether each run's search ended on its proof of optimality over the
    /// grid (not on its budget), by key. Empty in records written before
    /// it was kept.
    #[serde(default)]
    pub proved: BTreeMap<String, bool>,
}

/// Which experiments run on an image, and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Experiment 2's runs (Table 4).
    pub pose_runs: Vec<PoseRunSpec>,
    /// Experiment 3's runs (Table 5).
    pub joint_runs: Vec<JointRunSpec>,
    /// Experiment 2 on the images of index below this.
    pub pose_images: usize,
    /// Experiment 3 on the images of index below this.
    pub joint_images: usize,
}

impl Default for Plan {
    /// Every run of the paper's tables on every image.
    fn default() -> Self {
        Plan {
            pose_runs: crate::spec::POSE_RUNS.to_vec(),
            joint_runs: crate::spec::JOINT_RUNS.to_vec(),
            pose_images: usize::MAX,
            joint_images: usize::MAX,
        }
    }
}

/// A sample prepared for the experiments: its frame with the terms of the
/// true pose, and the true segmentation on its superpixels.
pub type Prepared = (SegExample, Labelling);

/// Prepares samples (frames, the true pose's terms, the true labelling) in
/// parallel; `progress` is called once per sample.
///
/// # Errors
/// The first sample's error, naming its id.
pub fn prepare<S: std::borrow::Borrow<Sample> + Sync>(
    models: &CarModels,
    samples: &[S],
    unary: &pipeline::appearance::UnaryModel,
    fp: &FrameParams,
    progress: impl Fn() + Sync,
) -> Result<Vec<Prepared>> {
    let one = |s: &S| -> Result<Prepared> {
        let s: &Sample = s.borrow();
        let r = (|| -> pipeline::Result<Prepared> {
            let frame = Frame::new(s.image.clone(), unary, fp)?;
            let model = models.get(frame.camera)?;
            let terms = PoseTerms::new(&frame, &model, &s.pose)?;
            let (w, h) = s.image.dimensions();
            let mask = PixelMask::new(w, h, s.mask.clone())?;
            let truth = Labelling::new(&frame, frame.majority(&mask)?);
            Ok((SegExample { frame, terms: Some(terms) }, truth))
        })();
        progress();
        on(&s.id, r)
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        samples.par_iter().map(one).collect()
    }
    #[cfg(not(feature = "parallel"))]
    samples.iter().map(one).collect()
}

/// The model's projected box at a pose, clipped to the image, and its
/// overlap with the true box (0 when the car projects outside the image).
pub fn pose_overlap(model: &CarModel3d, pose: &Pose, truth: [f64; 4], w: u32, h: u32) -> f64 {
    model_box(model, pose).map_or(0.0, |b| {
        let c = [b[0].max(0.0), b[1].max(0.0), b[2].min(w as f64 - 1.0), b[3].min(h as f64 - 1.0)];
        if c[0] > c[2] || c[1] > c[3] {
            0.0
        } else {
            voc_overlap(c, truth)
        }
    })
}

/// An image's record.
#[derive(Clone, Debug)]
pub struct ImageResult {
    /// The record.
    pub record: ImageRecord,
    /// The Volume model's segmentation given the true pose.
    pub volume_mask: PixelMask,
    /// The projected volume at the true pose.
    pub hull: PixelMask,
}

/// The three experiments on one prepared image: Table 1 (every run), and
/// Tables 4 and 5 when the image's index is within the plan's limits.
/// `frame_seconds` is recorded as given.
///
/// # Errors
/// The first failing stage's error, naming the image.
pub fn evaluate_image(
    est: &Estimator,
    index: usize,
    sample: &Sample,
    prepared: &Prepared,
    plan: &Plan,
    frame_seconds: f64,
) -> Result<ImageResult> {
    on(&sample.id, image_experiments(est, index, sample, prepared, plan, frame_seconds))
}

fn image_experiments(
    est: &Estimator,
    index: usize,
    s: &Sample,
    (x, y): &Prepared,
    plan: &Plan,
    frame_seconds: f64,
) -> Result<ImageResult> {
    let frame = &x.frame;
    let model = est.model();
    let cm = est.car_model(frame.camera)?;
    let (w, h) = frame.image.dimensions();
    let mut rec = ImageRecord { index, id: s.id.clone(), frame_seconds, ..ImageRecord::default() };
    // Experiment 1: segmentation given the true pose.
    let hull = x.terms.as_ref().map_or_else(|| PixelMask::empty(w, h), |t| t.hull.clone());
    let mut volume_mask = PixelMask::empty(w, h);
    for &run in SEG_RUNS {
        let mask = match run {
            SegRun::ProjectedWireframe => hull.clone(),
            SegRun::Model(kind) => {
                let wt = model.weights(kind)?;
                let terms = if wt.uses_pose() { x.terms.as_ref() } else { None };
                let (l, _) = segment_given_pose(frame, terms, &wt, None)?;
                frame.paint(&l)?
            }
        };
        rec.seg.entry(run.key().into()).or_default().add(&mask, &s.mask, None);
        if run == SegRun::Model(pipeline::ModelKind::Volume) {
            volume_mask = mask;
        }
    }
    let (pose_on, joint_on) = (index < plan.pose_images, index < plan.joint_images);
    // The detector's best box and its prior, for the box-prior runs of
    // experiment 2 and for every run of experiment 3.
    let mut restrict = None;
    if pose_on || joint_on {
        if let Some((bbox, score)) = est.detect(&frame.image)? {
            rec.detection =
                Some(DetectionRecord { bbox, score, overlap: voc_overlap(bbox, s.bbox) });
            restrict = Some(est.prior(frame, bbox)?);
        }
    }
    // No-Seg inside the detector's prior: the `no_seg_box` run of
    // experiment 2 and `T⁰` of every B2 and AM run of experiment 3 (one
    // search for all of them; see `pipeline::no_seg_start`).
    let start = if pose_on || joint_on { Some(est.start_on(frame, restrict)?) } else { None };
    if pose_on {
        let base = &est.params().joint.pose;
        for run in &plan.pose_runs {
            let wt = run.weights(model)?;
            let seg = run.with_segmentation().then_some(&y.labels);
            let pp = run.search(model, base);
            // No-Seg inside the prior with the shared settings is exactly
            // the search of T⁰.
            let is_start =
                run.model == PoseModel::NoSeg && run.prior == BoxPrior::Detector && pp == *base;
            let bbox = match run.prior {
                BoxPrior::Whole => None,
                BoxPrior::Detector => rec.detection.as_ref().map(|d| d.bbox),
            };
            let models = est.search_models(frame.camera, run.kind())?;
            let (k, pose, score, expanded, seconds) = match start {
                Some(st) if is_start && models.len() == 1 => {
                    (0, st.pose, st.score, st.expanded, st.seconds)
                }
                _ => {
                    let t = Instant::now();
                    let m = search_mixture(est, frame, &models, &wt, seg, &pp, bbox)?;
                    (m.model, m.pose, m.score, m.expanded, t.elapsed().as_secs_f64())
                }
            };
            rec.pose.insert(
                run.key(),
                PoseRecord {
                    azimuth_deg: pose.azimuth.to_degrees(),
                    overlap: pose_overlap(&models[k], &pose, s.bbox, w, h),
                    azimuth_error_deg: azimuth_error_deg(pose.azimuth, s.pose.azimuth),
                    score,
                    expanded,
                    seconds,
                    model: k,
                },
            );
        }
    }
    if joint_on {
        for run in &plan.joint_runs {
            let t = Instant::now();
            let r = est.joint_on(frame, run.kind, run.method, restrict, start.as_ref())?;
            // A run's time includes its T⁰ (searched once, above).
            let shared = if run.method == JointMethod::B1 {
                0.0
            } else {
                start.map_or(0.0, |st| st.seconds)
            };
            let mut counts = IouCounts::default();
            counts.add(&frame.paint(&r.labels)?, &s.mask, None);
            rec.joint.insert(
                run.key(),
                JointRecord {
                    counts,
                    overlap: pose_overlap(&cm, &r.pose, s.bbox, w, h),
                    azimuth_error_deg: azimuth_error_deg(r.pose.azimuth, s.pose.azimuth),
                    energy: r.energy,
                    iterations: r.iterations,
                    expanded: r.expanded,
                    seconds: t.elapsed().as_secs_f64() + shared,
                },
            );
        }
    }
    Ok(ImageResult { record: rec, volume_mask, hull })
}

/// The pose experiments' search over the models of a run (`mixture`,
/// from [`Estimator::search_models`]): one branch and bound
/// over (model, cell), each model inside its own box prior of `bbox` when
/// given.
///
/// # Errors
/// The search's and the box prior's errors.
fn search_mixture(
    est: &Estimator,
    frame: &Frame,
    mixture: &[std::sync::Arc<CarModel3d>],
    w: &pipeline::Weights,
    seg: Option<&pipeline::SuperpixelLabels>,
    pp: &PoseParams,
    bbox: Option<[f64; 4]>,
) -> Result<pipeline::ModelPose> {
    let space = &est.params().space;
    let objs = mixture
        .iter()
        .map(|m| PoseObjective::new(frame, m, w, seg, pp))
        .collect::<pipeline::Result<Vec<_>>>()?;
    let restricts = mixture
        .iter()
        .map(|m| {
            bbox.map(|b| pipeline::box_prior(m, space, b, &est.params().box_prior)).transpose()
        })
        .collect::<pipeline::Result<Vec<_>>>()?;
    let refs: Vec<&PoseObjective<'_>> = objs.iter().collect();
    Ok(pipeline::search_pose_models(&refs, &restricts, space, pp)?)
}

/// Table 3 on one view: the 8-way azimuth class each run finds given the
/// view's mask (row-major, the image's size), searched inside the box
/// prior of the mask's box (over the model's mixture when it has one).
///
/// # Errors
/// The stages' errors, naming the view; an empty or mis-sized mask.
pub fn azimuth8_view(
    est: &Estimator,
    index: usize,
    label: usize,
    image: image::RgbImage,
    mask: &PixelMask,
) -> Result<ViewRecord> {
    azimuth8_view_in(est, index, label, image, mask, true)
}

/// [`azimuth8_view`], searched inside the box prior of the mask's box
/// (`boxed`) or over the whole pose space, as the paper's Table 3 is.
///
/// # Errors
/// As [`azimuth8_view`].
pub fn azimuth8_view_in(
    est: &Estimator,
    index: usize,
    label: usize,
    image: image::RgbImage,
    mask: &PixelMask,
    boxed: bool,
) -> Result<ViewRecord> {
    let view = || -> Result<ViewRecord> {
        let (w, h) = image.dimensions();
        if (mask.width(), mask.height()) != (w, h) {
            return Err(Error::InvalidInput {
                what: "mask",
                message: format!("{}×{} for a {w}×{h} image", mask.width(), mask.height()),
            });
        }
        let frame = est.frame(image)?;
        let labels = frame.majority(mask)?;
        // Given the segmentation, its box is known: search inside its prior
        // (unless the whole space is asked for).
        let bbox = mask.bbox().filter(|_| boxed);
        let pp = &est.params().joint.pose;
        let (mut found, mut proved) = (BTreeMap::new(), BTreeMap::new());
        for &model in AZIMUTH8_RUNS {
            let run = PoseRunSpec { model, prior: BoxPrior::Whole, leaf: None };
            let seg = run.with_segmentation().then_some(&labels);
            let w = run.weights(est.model())?;
            let pp = &run.search(est.model(), pp);
            let models = est.search_models(frame.camera, run.kind())?;
            let m = search_mixture(est, &frame, &models, &w, seg, pp, bbox)?;
            found.insert(crate::spec::azimuth8_key(model), azimuth8(m.pose.azimuth));
            proved.insert(crate::spec::azimuth8_key(model), m.proved);
        }
        Ok(ViewRecord { index, label, found, proved })
    };
    on(&format!("view {index}"), view())
}
