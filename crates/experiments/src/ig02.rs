//! The real-photo experiment on IG02 street photos: car / background I/U
//! pooled over the pixels of a split (occluded car parts void) for the
//! Unary and Unary+Pairwise models and for joint inference (B1, AM Shape,
//! AM Volume) inside the box prior of the detector's best box, with the
//! model's default camera; and the pixel precision = recall point of the
//! car class (the measure Graz-02 papers report), from the unaries.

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
    let frame = est.frame(img.image.clone())?;
    let model = est.model();
    let mut seg = BTreeMap::new();
    // The detector's best box and its prior, and T⁰ in it, for the joint runs.
    let detection = est.detect(&frame.image)?.map(|(b, _)| b);
    let restrict = match detection {
        Some(b) => Some(est.prior(&frame, b)?),
        None => None,
    };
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
    };
    Ok(Ig02Result { record, volume_mask, camera: frame.camera })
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
    let mut counts: BTreeMap<String, IouCounts> = BTreeMap::new();
    let mut hist = vec![[0u64; 2]; SCORE_BINS];
    for r in records {
        for (k, c) in &r.seg {
            counts.entry(k.clone()).or_default().merge(c);
        }
        for (h, x) in hist.iter_mut().zip(&r.score_hist) {
            h[0] += x[0];
            h[1] += x[1];
        }
    }
    let runs = counts
        .iter()
        .map(|(k, c)| {
            let i = c.iou();
            (k.clone(), Ig02Row { bg: i.bg, car: i.car, mean: i.mean })
        })
        .collect();
    Ig02Table {
        images: records.len(),
        runs,
        unary_precision_recall_eer: precision_recall_point(&hist),
    }
}
