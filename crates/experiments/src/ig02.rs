//! The real-photo experiment on IG02 street photos: car / background I/U
//! pooled over the pixels of a split (occluded car parts void) for the
//! Unary and Unary+Pairwise models and for joint inference (B1, AM Shape,
//! AM Volume) inside the box prior of the detector's best box, with the
//! model's default camera; and the pixel precision = recall point of the
//! car class (the measure Graz-02 papers report), from the unaries.
//!
//! Beside them, the GrabCut-comparable runs ([`BOX_RUNS`]): joint
//! inference inside a car box with the image's own colour term, the box
//! as a constraint and the pixel-level boundary
//! ([`pipeline::Estimator::joint_in_box`]), given the detector's box on
//! every photo, and given the true box (the box of the car's visible and
//! occluded pixels, as `peer_grabcut.py` draws it) on the photos of one
//! car; with the boundary recall of each run.

use std::collections::BTreeMap;
use std::time::Instant;

use datasets::ig02::Ig02Image;
use pipeline::metrics::IouCounts;
use pipeline::{
    segment_given_pose, Estimator, JointMethod, ModelKind, PixelMask, SuperpixelLabels,
};
use serde::{Deserialize, Serialize};

use crate::error::{on, Result};

/// A run of the IG02 table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Ig02Run {
    /// A model without the pose (Unary, Unary+Pairwise): one graph cut.
    Bottom(ModelKind),
    /// Joint inference inside the detector's box prior.
    Joint(JointMethod, ModelKind),
}

impl Ig02Run {
    /// The run's key in `metrics.json`.
    pub fn key(self) -> String {
        match self {
            Ig02Run::Bottom(k) => k.name().to_string(),
            Ig02Run::Joint(m, k) => crate::spec::JointRunSpec { method: m, kind: k }.key(),
        }
    }
}

/// The runs of the IG02 table.
pub const IG02_RUNS: &[Ig02Run] = &[
    Ig02Run::Bottom(ModelKind::Unary),
    Ig02Run::Bottom(ModelKind::UnaryPairwise),
    Ig02Run::Joint(JointMethod::B1, ModelKind::Volume),
    Ig02Run::Joint(JointMethod::Alternating, ModelKind::Shape),
    Ig02Run::Joint(JointMethod::Alternating, ModelKind::Volume),
];

/// The GrabCut-comparable runs, by key: joint inference (AM Volume)
/// inside the detector's best box on every photo; and on the photos of
/// one car, given its true box: the colour term and the box constraint
/// alone (a Unary+Pairwise cut after the colour fit, no pose), AM Volume
/// with superpixel boundaries, and AM Volume with the pixel-level
/// boundary.
pub const BOX_RUNS: &[&str] = &[
    "detector_box/am_volume_superpixels",
    "detector_box/am_volume",
    "true_box/colour_up",
    "true_box/am_volume_superpixels",
    "true_box/am_volume",
];

/// Chessboard distance (pixels) within which a true boundary pixel counts
/// as recalled.
pub const BOUNDARY_TOLERANCE: u32 = 2;

/// One IG02 photo's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ig02Record {
    /// The photo's id.
    pub id: String,
    /// Pixel counts of each run against the visible car (void excluded).
    pub seg: BTreeMap<String, IouCounts>,
    /// The detector's best box (the joint runs' box prior), if any.
    pub detection: Option<[f64; 4]>,
    /// The pose AM Volume found (the model's default camera).
    pub volume_pose: geometry::Pose,
    /// Per unary score bin (see [`SCORE_BINS`]): car pixels and
    /// background pixels whose superpixel's car score falls in it.
    pub score_hist: Vec<[u64; 2]>,
    /// Seconds.
    pub seconds: f64,
    /// Boundary recall counts `[hits, true boundary pixels]` per run
    /// (every run of `seg`).
    #[serde(default)]
    pub boundary: BTreeMap<String, [u64; 2]>,
    /// Seconds of the true-box run from the image
    /// ([`pipeline::Estimator::car_in_box`]: the crop's frame and the
    /// inference), on photos of one car.
    #[serde(default)]
    pub true_box_seconds: Option<f64>,
}

/// Bins of the unaries' car probability over `[0, 1]` for the precision =
/// recall point.
pub const SCORE_BINS: usize = 1000;

/// One IG02 photo's record and what its overlay needs.
#[derive(Clone, Debug)]
pub struct Ig02Result {
    /// The record.
    pub record: Ig02Record,
    /// AM Volume's segmentation.
    pub volume_mask: PixelMask,
    /// The camera the photo was seen with.
    pub camera: geometry::Camera,
    /// The true-box run's mask (photos of one car).
    pub true_box_mask: Option<PixelMask>,
    /// The detector-box run's mask and pose.
    pub detector_box: (PixelMask, geometry::Pose),
    /// The true box (photos of one car).
    pub true_box: Option<[f64; 4]>,
}

/// The experiment on one photo.
///
/// # Errors
/// The stages' errors, naming the photo.
pub fn ig02_image(est: &Estimator, img: &Ig02Image) -> Result<Ig02Result> {
    on(&format!("IG02 {}", img.id), ig02_inner(est, img))
}

fn ig02_inner(est: &Estimator, img: &Ig02Image) -> Result<Ig02Result> {
    let t = Instant::now();
    let mut frame = est.frame(img.image.clone())?;
    let model = est.model();
    let mut seg = BTreeMap::new();
    let mut boundary = BTreeMap::new();
    let recall = |m: &PixelMask| {
        pipeline::metrics::boundary_recall_counts(m, &img.car, Some(&img.void), BOUNDARY_TOLERANCE)
    };
    // The detector's best box and its prior, and T⁰ in it, for the joint runs.
    let detection = est.detect(&frame.image)?.map(|(b, _)| b);
    let restrict = match detection {
        Some(b) => {
            // The box's view prior too, as `infer` sets it (every run here
            // that searches a pose has the box).
            est.view_prior(&mut frame, b)?;
            Some(est.prior(&frame, b)?)
        }
        None => None,
    };
    let frame = frame;
    let start = est.start_on(&frame, restrict)?;
    let mut volume = None;
    for &run in IG02_RUNS {
        let labels: SuperpixelLabels = match run {
            Ig02Run::Bottom(kind) => {
                segment_given_pose(&frame, None, &model.weights(kind)?, None)?.0
            }
            Ig02Run::Joint(m, kind) => {
                let r = est.joint_on(&frame, kind, m, restrict, Some(&start))?;
                if (m, kind) == (JointMethod::Alternating, ModelKind::Volume) {
                    volume = Some((r.pose, frame.paint(&r.labels)?));
                }
                r.labels
            }
        };
        let mask = frame.paint(&labels)?;
        boundary.insert(run.key(), recall(&mask)?);
        seg.entry(run.key()).or_insert_with(IouCounts::default).add(
            &mask,
            &img.car,
            Some(&img.void),
        );
    }
    let (volume_pose, volume_mask) = match volume {
        Some(v) => v,
        None => {
            let r = est.joint_on(
                &frame,
                ModelKind::Volume,
                JointMethod::Alternating,
                restrict,
                Some(&start),
            )?;
            (r.pose, frame.paint(&r.labels)?)
        }
    };
    // The unaries' car probability per superpixel (`φ(car) = −|S| ln P`),
    // binned per pixel (void left out).
    // The GrabCut-comparable runs, on copies of the frame (the colour fit
    // changes it).
    let mut masks: Vec<(&str, PixelMask)> = Vec::new();
    let mut f = frame.clone();
    let d = est.joint_in_box(
        &mut f,
        ModelKind::Volume,
        JointMethod::Alternating,
        detection.map(|b| (b, est.params().colour.detector_box)),
        restrict,
        Some(&start),
    )?;
    masks.push((BOX_RUNS[0], f.paint(&d.joint.labels)?));
    masks.push((BOX_RUNS[1], d.mask.clone()));
    let detector_box = (d.mask, d.joint.pose);
    let mut true_box_mask = None;
    let mut true_box_seconds = None;
    if let (1, Some(b)) = (img.cars.len(), img.full_box()) {
        let mut f = frame.clone();
        let w = model.weights(ModelKind::Volume)?;
        if w.colour > 0.0 {
            pipeline::fit_colour_in_box(&mut f, b, &w, &est.params().colour)?;
        }
        let (x, _) = segment_given_pose(&f, None, &w.restricted(ModelKind::UnaryPairwise), None)?;
        masks.push((BOX_RUNS[2], f.paint(&x)?));
        // From the image, as `infer --box` runs: the frame of the box's
        // crop, the box a constraint.
        let tj = Instant::now();
        let r = est.car_in_box(
            &frame.image,
            Some(frame.camera),
            b,
            ModelKind::Volume,
            JointMethod::Alternating,
        )?;
        true_box_seconds = Some(tj.elapsed().as_secs_f64());
        masks.push((BOX_RUNS[3], r.superpixels));
        masks.push((BOX_RUNS[4], r.joint.mask.clone()));
        true_box_mask = Some(r.joint.mask);
    }
    for (key, m) in &masks {
        seg.entry((*key).to_string()).or_insert_with(IouCounts::default).add(
            m,
            &img.car,
            Some(&img.void),
        );
    }
    for (key, m) in &masks {
        boundary.insert((*key).to_string(), recall(m)?);
    }
    let mut score_hist = vec![[0u64; 2]; SCORE_BINS];
    let score: Vec<usize> = frame
        .unaries
        .iter()
        .zip(&frame.graph.area)
        .map(|(u, &a)| {
            let p = (-u[1] / f64::from(a.max(1))).exp();
            ((p * SCORE_BINS as f64) as usize).min(SCORE_BINS - 1)
        })
        .collect();
    for (i, &l) in frame.segmentation.labels().iter().enumerate() {
        if !img.void[i] {
            score_hist[score[l as usize]][usize::from(!img.car[i])] += 1;
        }
    }
    let record = Ig02Record {
        id: img.id.clone(),
        seg,
        detection,
        volume_pose,
        score_hist,
        seconds: t.elapsed().as_secs_f64(),
        boundary,
        true_box_seconds,
    };
    Ok(Ig02Result {
        record,
        volume_mask,
        camera: frame.camera,
        true_box_mask,
        detector_box,
        true_box: img.full_box().filter(|_| img.cars.len() == 1),
    })
}

/// A row of the IG02 table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ig02Row {
    /// Background I/U (%).
    pub bg: f64,
    /// Car I/U (%).
    pub car: f64,
    /// Their mean.
    pub mean: f64,
    /// Photos the run was scored on.
    pub images: usize,
    /// Boundary recall within [`BOUNDARY_TOLERANCE`] pixels (%).
    pub boundary_recall: f64,
}

/// The IG02 table.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Ig02Table {
    /// Photos.
    pub images: usize,
    /// Each run's I/U, by key.
    pub runs: BTreeMap<String, Ig02Row>,
    /// The pixel precision = recall point of the car class from the
    /// unaries' scores (%).
    pub unary_precision_recall_eer: f64,
    /// The median seconds of the true-box run per photo of one car.
    pub true_box_seconds_median: Option<f64>,
}

/// The precision = recall point (%) of a score histogram `[car,
/// background]` per bin: the threshold sweeping from the top bin down,
/// the first point where recall reaches precision (their mean there).
pub fn precision_recall_point(hist: &[[u64; 2]]) -> f64 {
    let car: u64 = hist.iter().map(|h| h[0]).sum();
    if car == 0 {
        return 0.0;
    }
    let (mut tp, mut fp) = (0u64, 0u64);
    for h in hist.iter().rev() {
        tp += h[0];
        fp += h[1];
        if tp + fp == 0 {
            continue;
        }
        let p = tp as f64 / (tp + fp) as f64;
        let r = tp as f64 / car as f64;
        if r >= p {
            return 50.0 * (p + r);
        }
    }
    100.0 * car as f64 / hist.iter().map(|h| h[0] + h[1]).sum::<u64>() as f64
}

/// The table of the records.
pub fn ig02_table(records: &[Ig02Record]) -> Ig02Table {
    let mut counts: BTreeMap<String, (IouCounts, usize, [u64; 2])> = BTreeMap::new();
    let mut hist = vec![[0u64; 2]; SCORE_BINS];
    for r in records {
        for (k, c) in &r.seg {
            let e = counts.entry(k.clone()).or_default();
            e.0.merge(c);
            e.1 += 1;
            if let Some(b) = r.boundary.get(k) {
                e.2[0] += b[0];
                e.2[1] += b[1];
            }
        }
        for (h, x) in hist.iter_mut().zip(&r.score_hist) {
            h[0] += x[0];
            h[1] += x[1];
        }
    }
    let runs = counts
        .iter()
        .map(|(k, (c, n, b))| {
            let i = c.iou();
            let boundary_recall = if b[1] == 0 { 0.0 } else { 100.0 * b[0] as f64 / b[1] as f64 };
            (k.clone(), Ig02Row { bg: i.bg, car: i.car, mean: i.mean, images: *n, boundary_recall })
        })
        .collect();
    let secs: Vec<f64> = records.iter().filter_map(|r| r.true_box_seconds).collect();
    Ig02Table {
        images: records.len(),
        runs,
        unary_precision_recall_eer: precision_recall_point(&hist),
        true_box_seconds_median: (!secs.is_empty()).then(|| crate::median(secs)),
    }
}
