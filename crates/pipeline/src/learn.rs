//! The structured-SVM glue: the segmentation experiment of the paper
//! (segmentation given the ground-truth pose) as an
//! `ssvm_learn::StructuredModel`, with the area-weighted Hamming loss and
//! its exact loss-augmented oracle (a graph cut).

use std::sync::Arc;

use ssvm_learn::StructuredModel;

use crate::energy::{features, segment_given_pose, ModelKind, PoseTerms, Weights, FEATURES};
use crate::error::Error;
use crate::frame::Frame;
use crate::labels::SuperpixelLabels;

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
    pub labels: SuperpixelLabels,
    /// `|S_i| / |I|`.
    pub area: Arc<[f64]>,
}

impl Labelling {
    /// The labels of a frame's superpixels.
    pub fn new(frame: &Frame, labels: SuperpixelLabels) -> Labelling {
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
}

impl StructuredModel for SegExperiment {
    type Error = Error;
    type Input = SegExample;
    type Output = Labelling;

    fn dim(&self) -> usize {
        FEATURES
    }

    fn joint_feature(&self, x: &SegExample, y: &Labelling, out: &mut [f64]) -> crate::Result<()> {
        let psi = features(&x.frame, &y.labels, x.terms.as_ref())?.restricted(self.kind);
        out.copy_from_slice(&psi.to_array());
        Ok(())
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

    fn oracle(&self, w: &[f64], x: &SegExample, y_true: &Labelling) -> crate::Result<Labelling> {
        let ww = nonneg(w).restricted(self.kind);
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
        let (labels, _) = segment_given_pose(&x.frame, x.terms.as_ref(), &ww, Some(&extra))?;
        Ok(Labelling { labels, area: y_true.area.clone() })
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
    params: &ssvm_learn::BcfwParams,
    progress: impl FnMut(&ssvm_learn::Progress<'_>) -> std::ops::ControlFlow<()>,
) -> crate::Result<(Weights, ssvm_learn::TrainInfo)> {
    let model = SegExperiment { kind };
    let p = ssvm_learn::BcfwParams { nonneg: true, ..params.clone() };
    let (w, info) = ssvm_learn::bcfw(&model, data, &p, progress)?;
    Ok((nonneg(&w).restricted(kind), info))
}

/// Learns the pose weights (`w3..5`) of the Shape or Volume model in the
/// pose experiment by BCFW with `w ≥ 0`; the loss-augmented oracle is the
/// branch-and-bound search of [`PoseExperiment`] (`params`). The weights of
/// the terms the model does not use are 0.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for a kind other than Shape or
/// Volume; the learner's errors.
pub fn learn_pose_weights(
    data: &[(PoseExample, PoseLabel)],
    kind: ModelKind,
    search: &crate::pose::PoseParams,
    params: &ssvm_learn::BcfwParams,
    progress: impl FnMut(&ssvm_learn::Progress<'_>) -> std::ops::ControlFlow<()>,
) -> crate::Result<(Weights, ssvm_learn::TrainInfo)> {
    shape_or_volume(kind, "the pose experiment")?;
    let model = PoseExperiment { params: search.clone(), kind };
    let p = ssvm_learn::BcfwParams { nonneg: true, ..params.clone() };
    let (w, info) = ssvm_learn::bcfw(&model, data, &p, progress)?;
    Ok((model.pose_weights(&w), info))
}

/// Learns the weights of a Shape or Volume model from two kinds of
/// example at once (\[DESIGN\], beyond the paper): segmentations given a
/// pose ([`MixedExample::Seg`], the segmentation experiment's examples,
/// loss the area-weighted Hamming loss) and poses given a segmentation
/// ([`MixedExample::Pose`], the pose experiment's, loss the azimuth loss). One weight vector, one
/// BCFW run with `w ≥ 0`: each example is a block with its own oracle, and
/// a pose example constrains only the pose terms. A set with masks but no
/// poses (IG02) and one with poses but no masks (KITTI) then learn one
/// energy, which the alternation minimises in both of its steps.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for a kind other than Shape or
/// Volume; the learner's errors.
pub fn learn_mixed_weights(
    data: &[(MixedExample, MixedTruth)],
    kind: ModelKind,
    search: &crate::pose::PoseParams,
    params: &ssvm_learn::BcfwParams,
    progress: impl FnMut(&ssvm_learn::Progress<'_>) -> std::ops::ControlFlow<()>,
) -> crate::Result<(Weights, ssvm_learn::TrainInfo)> {
    shape_or_volume(kind, "mixed examples")?;
    let model = MixedExperiment {
        seg: SegExperiment { kind },
        pose: PoseExperiment { params: search.clone(), kind },
    };
    let p = ssvm_learn::BcfwParams { nonneg: true, ..params.clone() };
    let (w, info) = ssvm_learn::bcfw(&model, data, &p, progress)?;
    Ok((nonneg(&w).restricted(kind), info))
}

/// An example of [`learn_mixed_weights`].
pub enum MixedExample {
    /// Segmentation given the true pose.
    Seg(SegExample),
    /// Pose given a segmentation.
    Pose(PoseExample),
}

/// The truth of a [`MixedExample`] (of the same kind).
#[derive(Clone, Debug, PartialEq)]
pub enum MixedTruth {
    /// The true labelling of a [`MixedExample::Seg`].
    Labels(Labelling),
    /// The true pose of a [`MixedExample::Pose`].
    Pose(PoseLabel),
}

/// Both experiments as one structured model over [`MixedExample`]s.
struct MixedExperiment {
    seg: SegExperiment,
    pose: PoseExperiment,
}

fn mismatched() -> Error {
    crate::error::invalid("mixed example", "an example with the other kind's truth")
}

impl StructuredModel for MixedExperiment {
    type Error = Error;
    type Input = MixedExample;
    type Output = MixedTruth;

    fn dim(&self) -> usize {
        FEATURES
    }

    fn joint_feature(
        &self,
        x: &MixedExample,
        y: &MixedTruth,
        out: &mut [f64],
    ) -> crate::Result<()> {
        match (x, y) {
            (MixedExample::Seg(x), MixedTruth::Labels(y)) => self.seg.joint_feature(x, y, out),
            (MixedExample::Pose(x), MixedTruth::Pose(y)) => self.pose.joint_feature(x, y, out),
            _ => Err(mismatched()),
        }
    }

    /// The example's own loss; 0 between truths of different kinds (which
    /// the learner never compares).
    fn loss(&self, y_true: &MixedTruth, y: &MixedTruth) -> f64 {
        match (y_true, y) {
            (MixedTruth::Labels(a), MixedTruth::Labels(b)) => self.seg.loss(a, b),
            (MixedTruth::Pose(a), MixedTruth::Pose(b)) => self.pose.loss(a, b),
            _ => 0.0,
        }
    }

    fn oracle(
        &self,
        w: &[f64],
        x: &MixedExample,
        y_true: &MixedTruth,
    ) -> crate::Result<MixedTruth> {
        match (x, y_true) {
            (MixedExample::Seg(x), MixedTruth::Labels(y)) => {
                Ok(MixedTruth::Labels(self.seg.oracle(w, x, y)?))
            }
            (MixedExample::Pose(x), MixedTruth::Pose(y)) => {
                Ok(MixedTruth::Pose(self.pose.oracle(w, x, y)?))
            }
            _ => Err(mismatched()),
        }
    }
}

/// One example of the pose experiment: a frame, its car model (or a
/// mixture of models) and the ground-truth segmentation (superpixel
/// labels), searched over `space`.
pub struct PoseExample {
    /// The image, prepared.
    pub frame: Frame,
    /// The wireframe's models for the frame's camera (shared between the
    /// examples of one image size).
    pub model: std::sync::Arc<crate::shape::CarModel3d>,
    /// The true segmentation.
    pub labels: SuperpixelLabels,
    /// The pose grid.
    pub space: geometry::PoseSpace,
    /// A part of the grid the oracle searches (a box prior), or `None`.
    pub restrict: Option<geometry::PoseCell>,
    /// A mixture of car models, each with its own restriction (a box prior
    /// depends on the model's size). When it is not empty the oracle
    /// searches these instead of `model`, one branch and bound over
    /// (model, cell) as inference does, and a [`PoseLabel`]'s `model`
    /// indexes it; the weights are shared by the models.
    pub mixture: Vec<(std::sync::Arc<crate::shape::CarModel3d>, Option<geometry::PoseCell>)>,
}

/// An answer of the pose experiment: a pose of one of the example's models
/// (`model` indexes [`PoseExample::mixture`]; 0, the example's own model,
/// without a mixture).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseLabel {
    /// The model of the mixture.
    pub model: usize,
    /// The pose.
    pub pose: geometry::Pose,
}

impl From<geometry::Pose> for PoseLabel {
    /// A pose of the example's own model.
    fn from(pose: geometry::Pose) -> PoseLabel {
        PoseLabel { model: 0, pose }
    }
}

impl PoseExample {
    /// The models the oracle searches, each with its restriction: the
    /// mixture, or the example's model alone.
    fn members(&self) -> Vec<(&crate::shape::CarModel3d, Option<geometry::PoseCell>)> {
        if self.mixture.is_empty() {
            vec![(&*self.model, self.restrict)]
        } else {
            self.mixture.iter().map(|(m, r)| (&**m, *r)).collect()
        }
    }

    /// The truth of a true pose: without a mixture, the pose of the
    /// example's model; with one, the model whose projected volume at that
    /// pose overlaps the true segmentation best (intersection over union
    /// of pixels; the first of equals). \[DESIGN\]: the data name a pose,
    /// not a model, and this choice does not depend on the weights, so
    /// the learning stays a plain structured SVM rather than a latent one.
    ///
    /// # Errors
    /// The volume model's errors.
    pub fn truth(&self, pose: geometry::Pose) -> crate::Result<PoseLabel> {
        if self.mixture.is_empty() {
            return Ok(pose.into());
        }
        let (w, h) = self.frame.image.dimensions();
        let car = volume_bounds::Mask::from_bools(w, h, &self.frame.paint(&self.labels)?)?;
        let n_car = car.count() as f64;
        let mut best = (f64::NEG_INFINITY, 0);
        for (k, (m, _)) in self.mixture.iter().enumerate() {
            let hull = m.volume.hull(&pose)?.mask;
            let both = hull.and_count(&car)? as f64;
            let union = n_car + hull.count() as f64 - both;
            let iou = if union > 0.0 { both / union } else { 0.0 };
            if iou > best.0 {
                best = (iou, k);
            }
        }
        Ok(PoseLabel { model: best.1, pose })
    }

    /// The model a label names.
    fn member(&self, model: usize) -> crate::Result<&crate::shape::CarModel3d> {
        if self.mixture.is_empty() && model == 0 {
            return Ok(&self.model);
        }
        self.mixture.get(model).map(|(m, _)| &**m).ok_or_else(|| {
            crate::error::invalid(
                "pose label",
                format!("model {model} of a mixture of {}", self.mixture.len().max(1)),
            )
        })
    }
}

/// Pose given the true segmentation (the paper's second experiment kind)
/// as a structured-SVM model: `Ψ(x, T)` is the pose part of the joint
/// features (`Ψ3..5`; the others are constant in `T` and left 0), the loss
/// the azimuth loss `Δ2` (bnb-pose's [`bnb_pose::AzimuthLoss`]), and the
/// oracle branch and bound over the grid's leaf centres of
/// `w·S(T) + Δ2(T)` — exact on the grid when the search finishes.
#[derive(Clone, Debug)]
pub struct PoseExperiment {
    /// Search settings of the oracle.
    pub params: crate::pose::PoseParams,
    /// Shape (only the shape term) or Volume (shape and volume terms).
    pub kind: ModelKind,
}

/// `S(T) + Δ2(T)`: exact at leaf centres with
/// [`crate::LeafValue::CentreScore`], otherwise a leaf is worth the
/// objective's leaf value plus the loss's maximum over the leaf.
struct LossAugmented<'a> {
    objective: crate::pose::PoseObjective<'a>,
    loss: bnb_pose::AzimuthLoss,
    exact_leaves: bool,
    centre_bounds: bool,
}

impl bnb_pose::Objective for LossAugmented<'_> {
    type Error = crate::Error;
    fn score(&self, pose: &geometry::Pose) -> crate::Result<f64> {
        Ok(self.objective.score(pose)? + self.loss.loss(pose.azimuth))
    }
    fn bound(&self, cell: &geometry::PoseCell) -> crate::Result<f64> {
        Ok(self.objective.bound(cell)? + self.loss.max_over(cell))
    }
    /// Only leaves are scored; a leaf is worth the objective's leaf value
    /// plus the loss at its centre (exact leaves) or the loss's maximum
    /// over it.
    fn evaluate(
        &self,
        cell: &geometry::PoseCell,
        leaf: bool,
    ) -> crate::Result<bnb_pose::CellValue> {
        if !leaf {
            let bound = self.bound(cell)?;
            return Ok(bnb_pose::CellValue { bound, score: f64::NEG_INFINITY });
        }
        let loss = if self.exact_leaves {
            self.loss.loss(cell.centre().azimuth)
        } else {
            self.loss.max_over(cell)
        };
        let v = self.objective.leaf_value(cell)? + loss;
        Ok(bnb_pose::CellValue { bound: v, score: v })
    }

    /// With exact leaves a leaf is worth a function of its centre, so with
    /// [`crate::PoseParams::centre_bounds`] a larger cell is bounded over
    /// its leaves' centres (the objective's bound and the loss's maximum
    /// there).
    fn evaluate_with_centres(
        &self,
        cell: &geometry::PoseCell,
        centres: &geometry::PoseCell,
        leaf: bool,
    ) -> crate::Result<bnb_pose::CellValue> {
        if leaf || !self.centre_bounds {
            return self.evaluate(cell, leaf);
        }
        let bound = self.bound(centres)?;
        Ok(bnb_pose::CellValue { bound, score: f64::NEG_INFINITY })
    }

    fn bound_with_centres(
        &self,
        cell: &geometry::PoseCell,
        centres: &geometry::PoseCell,
    ) -> crate::Result<f64> {
        self.bound(if self.centre_bounds { centres } else { cell })
    }
}

/// `kind` if it is Shape or Volume (the kinds `who` learns), an error
/// naming it otherwise.
fn shape_or_volume(kind: ModelKind, who: &str) -> crate::Result<()> {
    if matches!(kind, ModelKind::Shape | ModelKind::Volume) {
        return Ok(());
    }
    Err(crate::error::invalid("kind", format!("{} ({who} learns Shape or Volume)", kind.name())))
}

/// `max(0, w)` as [`Weights`] (the learner's raw weights, the model the
/// oracle uses).
fn nonneg(w: &[f64]) -> Weights {
    Weights::from_slice(w).map(|x| x.max(0.0))
}

impl PoseExperiment {
    /// The weights the oracle scores with: the pose part of `max(0, w)`,
    /// the volume terms dropped for the Shape model.
    fn pose_weights(&self, w: &[f64]) -> Weights {
        nonneg(w).restricted(self.kind).pose_part()
    }
}

impl StructuredModel for PoseExperiment {
    type Error = Error;
    type Input = PoseExample;
    type Output = PoseLabel;

    fn dim(&self) -> usize {
        FEATURES
    }

    /// The pose part of `Ψ` under the label's model (the other terms are
    /// constant in `T`; the shape term is normalised by that model's
    /// primitives).
    fn joint_feature(&self, x: &PoseExample, y: &PoseLabel, out: &mut [f64]) -> crate::Result<()> {
        let terms = PoseTerms::new(&x.frame, x.member(y.model)?, &y.pose)?;
        let psi = features(&x.frame, &x.labels, Some(&terms))?;
        out.copy_from_slice(&psi.restricted(self.kind).pose_part().to_array());
        Ok(())
    }

    /// The azimuth loss; the model is free (a pose of another model at the
    /// true azimuth costs nothing).
    fn loss(&self, y_true: &PoseLabel, y: &PoseLabel) -> f64 {
        bnb_pose::AzimuthLoss { target: y_true.pose.azimuth }.loss(y.pose.azimuth)
    }

    /// One branch and bound over (model, cell) of `w·S(T) + Δ2(T)`, each
    /// model inside its own restriction.
    fn oracle(&self, w: &[f64], x: &PoseExample, y_true: &PoseLabel) -> crate::Result<PoseLabel> {
        let weights = self.pose_weights(w);
        let exact_leaves = self.params.leaf_value == crate::pose::LeafValue::CentreScore;
        let centre_bounds = exact_leaves && self.params.centre_bounds;
        let members = x.members();
        let objectives = members
            .iter()
            .map(|&(m, _)| {
                Ok(LossAugmented {
                    objective: crate::pose::PoseObjective::new(
                        &x.frame,
                        m,
                        &weights,
                        Some(&x.labels),
                        &self.params,
                    )?,
                    loss: bnb_pose::AzimuthLoss { target: y_true.pose.azimuth },
                    exact_leaves,
                    centre_bounds,
                })
            })
            .collect::<crate::Result<Vec<_>>>()?;
        let models: Vec<(&LossAugmented<'_>, Option<geometry::PoseCell>)> =
            objectives.iter().zip(&members).map(|(o, &(_, r))| (o, r)).collect();
        let (model, pose, _) =
            crate::pose::search_and_descend(&models, &x.space, &self.params, None)?;
        Ok(PoseLabel { model, pose })
    }
}
