//! The one call a user makes on an image: `segment_and_estimate`.

use std::time::Instant;

use appearance::UnaryModel;
use geometry::{Pose, PoseSpace};
use hog3d::Wireframe;
use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::boxprior::{box_prior, BoxPriorParams};
use crate::detector::Detector;
use crate::energy::Weights;
use crate::error::Result;
use crate::frame::{Frame, FrameParams};
use crate::joint::{joint, JointMethod, JointParams};
use crate::shape::CarModel3d;

/// What inference needs: the frame settings, the unary model, the
/// wireframe and the weights of the model to use (the Volume model's, say).
#[derive(Clone, Debug)]
pub struct Model {
    /// How frames are prepared.
    pub frame: FrameParams,
    /// The bottom-up unaries.
    pub unary: UnaryModel,
    /// The 3-D car model.
    pub wireframe: Wireframe,
    /// The energy's weights.
    pub weights: Weights,
    /// A car detector: its best box restricts the pose searches to the box
    /// prior (`None`: the whole pose space).
    pub detector: Option<Detector>,
}

/// How [`segment_and_estimate`] searches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimateParams {
    /// The alternation and its pose searches.
    pub joint: JointParams,
    /// B1, B2 or the alternating minimisation.
    pub method: JointMethod,
    /// The pose space (the paper's by default).
    pub space: PoseSpace,
    /// How a detection box restricts the searches.
    pub box_prior: BoxPriorParams,
}

impl Default for EstimateParams {
    fn default() -> Self {
        EstimateParams {
            joint: JointParams::default(),
            method: JointMethod::Alternating,
            space: PoseSpace::default(),
            box_prior: BoxPriorParams::default(),
        }
    }
}

/// Wall time of each stage, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Superpixels and their graph.
    pub superpixels: f64,
    /// The unaries.
    pub unaries: f64,
    /// HOG.
    pub hog: f64,
    /// The detector (0 without one).
    pub detection: f64,
    /// Segmentation steps.
    pub segmentation: f64,
    /// Pose searches.
    pub pose: f64,
    /// Everything.
    pub total: f64,
}

/// The result of [`segment_and_estimate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Car pixels (row-major, the image's size).
    pub mask: Vec<bool>,
    /// The pose.
    pub pose: Pose,
    /// `E(X, T)`.
    pub energy: f64,
    /// Alternation steps.
    pub iterations: usize,
    /// B&B cells expanded in all.
    pub expanded: u64,
    /// The detector's best box `[x0, y0, x1, y1]` and score, if a detector
    /// was given and found one.
    pub detection: Option<([f64; 4], f64)>,
    /// Per-stage timings.
    pub times: StageTimes,
}

/// Segmentation and pose of the car in `image`: the frame, the detector's
/// best box (when the model has a detector), then joint inference with
/// `model`'s weights inside that box's prior.
///
/// # Errors
/// Every stage's error, wrapped in [`crate::Error`].
pub fn segment_and_estimate(
    image: &RgbImage,
    model: &Model,
    params: &EstimateParams,
) -> Result<Estimate> {
    let start = Instant::now();
    let frame = Frame::new(image.clone(), &model.unary, &model.frame)?;
    let cm = CarModel3d::for_frames(&model.wireframe, frame.camera, &model.frame)?;
    let t_det = Instant::now();
    let detection = match &model.detector {
        Some(d) => d.best(image)?.map(|d| (d.bbox, d.score)),
        None => None,
    };
    let restrict =
        detection.map(|(b, _)| box_prior(&cm, &params.space, b, &params.box_prior)).transpose()?;
    let detection_s = if model.detector.is_some() { t_det.elapsed().as_secs_f64() } else { 0.0 };
    let r =
        joint(&frame, &cm, &model.weights, params.method, &params.space, restrict, &params.joint)?;
    let mask = frame.paint(&r.labels)?;
    let t = frame.timings;
    Ok(Estimate {
        mask,
        pose: r.pose,
        energy: r.energy,
        iterations: r.iterations,
        expanded: r.expanded,
        detection,
        times: StageTimes {
            superpixels: t.superpixels,
            unaries: t.unaries,
            hog: t.hog,
            detection: detection_s,
            segmentation: r.seconds[0],
            pose: r.seconds[1],
            total: start.elapsed().as_secs_f64(),
        },
    })
}
