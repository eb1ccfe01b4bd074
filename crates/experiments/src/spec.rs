//! What each run of an experiment is: typed specs (model, box prior, leaf
//! value), their keys in `metrics.json`, and the lists of runs each table
//! is made of. Adding a run to a table is one line in one of the lists
//! below.

use pipeline::{JointMethod, LeafValue, Model, ModelKind, PoseParams, Weights};
use serde::{Deserialize, Serialize};

use crate::error::Result;

/// A row of Table 1: segmentation given the true pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SegRun {
    /// One of the paper's models (graph cut with its learnt weights).
    Model(ModelKind),
    /// The projected volume `π(T)` of the true pose as the segmentation.
    ProjectedWireframe,
}

impl SegRun {
    /// The run's key in `metrics.json`.
    pub fn key(self) -> &'static str {
        match self {
            SegRun::Model(k) => k.name(),
            SegRun::ProjectedWireframe => "projected_wireframe",
        }
    }
}

/// Table 1's rows, in the paper's order.
pub const SEG_RUNS: &[SegRun] = &[
    SegRun::Model(ModelKind::Unary),
    SegRun::Model(ModelKind::UnaryPairwise),
    SegRun::ProjectedWireframe,
    SegRun::Model(ModelKind::Shape),
    SegRun::Model(ModelKind::Volume),
];

/// The pose terms a pose run scores with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PoseModel {
    /// `f_det` alone, no segmentation (the paper's No-Seg).
    NoSeg,
    /// The shape term given the true segmentation.
    Shape,
    /// The shape and volume terms given the true segmentation.
    Volume,
}

impl PoseModel {
    /// The model kind whose pose weights and search settings these terms
    /// use (`None` for No-Seg, which has neither).
    pub fn kind(self) -> Option<ModelKind> {
        match self {
            PoseModel::NoSeg => None,
            PoseModel::Shape => Some(ModelKind::Shape),
            PoseModel::Volume => Some(ModelKind::Volume),
        }
    }
}

/// Where a pose search looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BoxPrior {
    /// The whole pose space.
    Whole,
    /// The box prior of the detector's best box (the paper's "-DPM" rows).
    Detector,
}

/// A run of the pose experiment (Table 4, Fig. 6) and of Table 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PoseRunSpec {
    /// The pose terms.
    pub model: PoseModel,
    /// Where the search looks.
    pub prior: BoxPrior,
    /// What a leaf is worth (`None`: the evaluation's setting).
    pub leaf: Option<LeafValue>,
}

impl PoseRunSpec {
    /// The run's key in `metrics.json`: `no_seg`, `shape`, `volume`, with
    /// `_box` inside the box prior and `_pooled`/`_exact`/`_bound` for a
    /// leaf value of its own.
    pub fn key(&self) -> String {
        let mut k = String::from(match self.model {
            PoseModel::NoSeg => "no_seg",
            PoseModel::Shape => "shape",
            PoseModel::Volume => "volume",
        });
        if self.prior == BoxPrior::Detector {
            k += "_box";
        }
        if let Some(l) = self.leaf {
            k += match l {
                LeafValue::Bound => "_bound",
                LeafValue::PooledShape => "_pooled",
                LeafValue::CentreScore => "_exact",
            };
        }
        k
    }

    /// Whether the run is given the true segmentation.
    pub fn with_segmentation(&self) -> bool {
        self.model != PoseModel::NoSeg
    }

    /// The weights it scores with: No-Seg's, or the pose experiment's
    /// learnt pose terms (the Shape model's shape weight kept above 0 so
    /// that the search has something to maximise).
    ///
    /// # Errors
    /// The model's, when it lacks the pose weights.
    pub fn weights(&self, model: &Model) -> Result<Weights> {
        Ok(match self.model {
            PoseModel::NoSeg => Weights::NO_SEG,
            PoseModel::Shape => Weights {
                shape: model.pose_weights(ModelKind::Shape)?.shape.max(1e-6),
                ..Weights::default()
            },
            PoseModel::Volume => model.pose_weights(ModelKind::Volume)?.pose_part(),
        })
    }

    /// The search settings of the run: the model's settings for its kind
    /// (the leaf value its pose weights were learnt with and whether it
    /// refines, [`Model::pose_search`]; No-Seg has no pose weights of its
    /// own, so `base`), with the run's own leaf value in place of the
    /// model's when it has one. Only the leaf changes, so such a run
    /// compares leaf values under the model's refinement.
    pub fn search(&self, model: &Model, base: &PoseParams) -> PoseParams {
        let p = match self.kind() {
            Some(k) => model.pose_search(k, base),
            None => base.clone(),
        };
        match self.leaf {
            Some(leaf_value) => PoseParams { leaf_value, ..p },
            None => p,
        }
    }

    /// The model kind whose pose weights and search settings the run uses
    /// ([`PoseModel::kind`]).
    pub fn kind(&self) -> Option<ModelKind> {
        self.model.kind()
    }

    /// The paper's oriented detection accuracy for the run (Table 4), where
    /// the paper has one.
    pub fn paper_oriented(&self) -> Option<f64> {
        if self.leaf.is_some() {
            return None;
        }
        PAPER_TABLE4.iter().find(|(m, p, _)| *m == self.model && *p == self.prior).map(|r| r.2)
    }
}

const fn pose_run(model: PoseModel, prior: BoxPrior) -> PoseRunSpec {
    PoseRunSpec { model, prior, leaf: None }
}

/// Table 4's runs, in the paper's order (experiment 2).
pub const POSE_RUNS: &[PoseRunSpec] = &[
    pose_run(PoseModel::NoSeg, BoxPrior::Whole),
    pose_run(PoseModel::Shape, BoxPrior::Whole),
    pose_run(PoseModel::Volume, BoxPrior::Whole),
    pose_run(PoseModel::NoSeg, BoxPrior::Detector),
    pose_run(PoseModel::Shape, BoxPrior::Detector),
    pose_run(PoseModel::Volume, BoxPrior::Detector),
];

/// Table 3's runs (given the view's mask, inside the mask's box prior).
pub const AZIMUTH8_RUNS: &[PoseModel] = &[PoseModel::NoSeg, PoseModel::Shape, PoseModel::Volume];

/// A run of joint inference (Table 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct JointRunSpec {
    /// B1, B2 or the alternation.
    pub method: JointMethod,
    /// Whose weights (Shape or Volume).
    pub kind: ModelKind,
}

impl JointRunSpec {
    /// The run's key in `metrics.json`: `b1_shape`, …, `am_volume`.
    pub fn key(&self) -> String {
        let m = match self.method {
            JointMethod::B1 => "b1",
            JointMethod::B2 => "b2",
            JointMethod::Alternating => "am",
        };
        format!("{m}_{}", self.kind.name())
    }
}

const fn joint_run(method: JointMethod, kind: ModelKind) -> JointRunSpec {
    JointRunSpec { method, kind }
}

/// Table 5's runs, in the paper's order (experiment 3).
pub const JOINT_RUNS: &[JointRunSpec] = &[
    joint_run(JointMethod::B1, ModelKind::Shape),
    joint_run(JointMethod::B1, ModelKind::Volume),
    joint_run(JointMethod::B2, ModelKind::Shape),
    joint_run(JointMethod::B2, ModelKind::Volume),
    joint_run(JointMethod::Alternating, ModelKind::Shape),
    joint_run(JointMethod::Alternating, ModelKind::Volume),
];

/// The paper's Table 1 (VOC 2011 val, bg / car / mean I/U), where our
/// sources give it.
pub fn paper_table1(run: SegRun) -> Option<[f64; 3]> {
    match run {
        SegRun::Model(ModelKind::Unary) => Some([87.53, 51.51, 69.52]),
        _ => None,
    }
}

/// The paper's Unary+Pairwise car I/U (specs/09).
pub const PAPER_UP_CAR: f64 = 54.6;

/// The paper's oriented detection accuracy (Table 4; specs/09 §3).
pub const PAPER_TABLE4: [(PoseModel, BoxPrior, f64); 6] = [
    (PoseModel::NoSeg, BoxPrior::Whole, 11.45),
    (PoseModel::Shape, BoxPrior::Whole, 13.86),
    (PoseModel::Volume, BoxPrior::Whole, 27.11),
    (PoseModel::NoSeg, BoxPrior::Detector, 19.28),
    (PoseModel::Shape, BoxPrior::Detector, 23.49),
    (PoseModel::Volume, BoxPrior::Detector, 28.31),
];

/// The paper's 8-way azimuth accuracy on 3DObject (Table 3).
pub fn paper_table3(model: PoseModel) -> f64 {
    match model {
        PoseModel::NoSeg => 78.13,
        PoseModel::Shape => 85.42,
        PoseModel::Volume => 91.67,
    }
}

/// The key of a Table 3 run.
pub fn azimuth8_key(model: PoseModel) -> String {
    pose_run(model, BoxPrior::Whole).key()
}
