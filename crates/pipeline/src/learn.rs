//! The structured-SVM glue: the segmentation experiment of the paper
//! (segmentation given the ground-truth pose) as an
//! `ssvm_learn::StructuredModel`, with the area-weighted Hamming loss and
//! its exact loss-augmented oracle (a graph cut).

use std::sync::Arc;

use ssvm_learn::StructuredModel;

use crate::energy::{features, segment_given_pose, ModelKind, PoseTerms, Weights, FEATURES};
use crate::frame::Frame;

/// One training example: a frame and the terms of its ground-truth pose
/// (`None` for the models that do not use the pose).
#[derive(Debug)]
pub struct SegExample {
    /// The image, prepared.
    pub frame: Frame,
    /// The terms of the true pose.
    pub terms: Option<PoseTerms>,
}

/// A superpixel labelling with the area fraction `|S_i|/|I|` of every
/// superpixel (shared), so that the loss can be area-weighted.
#[derive(Clone, Debug, PartialEq)]
pub struct Labelling {
    /// Car = true.
    pub labels: Vec<bool>,
    /// `|S_i| / |I|`.
    pub area: Arc<[f64]>,
}

impl Labelling {
    /// The labels of a frame's superpixels.
    pub fn new(frame: &Frame, labels: Vec<bool>) -> Labelling {
        let n = frame.pixels() as f64;
        Labelling { labels, area: frame.graph.area.iter().map(|&a| a as f64 / n).collect() }
    }
}

/// Segmentation given the true pose, for one of the paper's models. Its
/// weights are the 5 of [`Weights`]; the features a model does not use are
/// 0, so their weights stay 0.
#[derive(Clone, Copy, Debug)]
pub struct SegExperiment {
    /// Which model.
    pub kind: ModelKind,
    /// Primitives `M` of the wireframe (the shape feature's scale).
    pub primitives: usize,
}

impl StructuredModel for SegExperiment {
    type Input = SegExample;
    type Output = Labelling;

    fn dim(&self) -> usize {
        FEATURES
    }

    fn joint_feature(&self, x: &SegExample, y: &Labelling, out: &mut [f64]) {
        let mask = self.kind.mask();
        let psi = features(&x.frame, &y.labels, x.terms.as_ref(), self.primitives)
            .unwrap_or([0.0; FEATURES]);
        for k in 0..FEATURES {
            out[k] = if mask[k] { psi[k] } else { 0.0 };
        }
    }

    /// `Δ(y, ŷ) = Σ_i (|S_i|/|I|)·[y_i ≠ ŷ_i]` (specs/05 §4).
    fn loss(&self, y_true: &Labelling, y: &Labelling) -> f64 {
        y_true
            .labels
            .iter()
            .zip(&y.labels)
            .zip(y_true.area.iter())
            .filter(|((a, b), _)| a != b)
            .map(|(_, &s)| s)
            .sum()
    }

    fn oracle(&self, w: &[f64], x: &SegExample, y_true: &Labelling) -> Labelling {
        let mut ww = [0.0; FEATURES];
        for (k, m) in self.kind.mask().iter().enumerate() {
            ww[k] = if *m { w[k].max(0.0) } else { 0.0 };
        }
        // −Δ as unaries: the label that differs from the truth gets
        // −|S_i|/|I|; exact, since the loss is a sum over superpixels.
        let extra: Vec<[f64; 2]> = y_true
            .labels
            .iter()
            .zip(y_true.area.iter())
            .map(|(&t, &a)| {
                let c = -a;
                if t {
                    [c, 0.0]
                } else {
                    [0.0, c]
                }
            })
            .collect();
        segment_given_pose(&x.frame, x.terms.as_ref(), self.primitives, &Weights(ww), Some(&extra))
            .map(|(l, _)| Labelling { labels: l, area: y_true.area.clone() })
            .unwrap_or_else(|_| y_true.clone())
    }
}

/// Learns the weights of a model for the segmentation experiment by BCFW
/// with `w ≥ 0` (`params.nonneg` is forced on), reporting every pass to
/// `progress`.
///
/// # Errors
/// [`crate::Error::Learn`].
pub fn learn_seg_weights(
    data: &[(SegExample, Labelling)],
    kind: ModelKind,
    primitives: usize,
    params: &ssvm_learn::BcfwParams,
    progress: impl FnMut(&ssvm_learn::Progress<'_>) -> std::ops::ControlFlow<()>,
) -> crate::Result<(Weights, ssvm_learn::TrainInfo)> {
    let model = SegExperiment { kind, primitives };
    let p = ssvm_learn::BcfwParams { nonneg: true, ..params.clone() };
    let (w, info) = ssvm_learn::bcfw(&model, data, &p, progress)?;
    let mut out = [0.0; FEATURES];
    for (k, m) in kind.mask().iter().enumerate() {
        out[k] = if *m { w[k].max(0.0) } else { 0.0 };
    }
    Ok((Weights(out), info))
}
