//! What the search maximises: a score at a pose and an upper bound of it
//! over a cell.

use geometry::{Dim, Pose, PoseCell};
use std::f64::consts::{PI, TAU};

use crate::error::{Error, Result};

/// A function of the pose to maximise, with an upper bound over cells.
///
/// # Contract
/// For every cell `C` and every pose `T ∈ C`: `bound(C) ≥ score(T)`. For
/// branch and bound to return the leaf of largest bound, bounds should
/// also be monotone (`bound(child) ≤ bound(parent)`), which interval
/// arithmetic gives. NaN is reported as an error by the search.
pub trait Objective: Sync {
    /// The score at one pose (higher is better).
    fn score(&self, pose: &Pose) -> f64;
    /// An upper bound of [`Objective::score`] over every pose of the cell.
    fn bound(&self, cell: &PoseCell) -> f64;
    /// The score [`search`](crate::search) records for a new cell: by
    /// default the score of its centre. An objective whose scores are
    /// costly may return `−∞` for cells it does not want scored (all but
    /// the leaves, say): the search then tracks its best pose among the
    /// scored cells only, which weakens pruning and the refinement target
    /// but never the result when the search runs to the optimal leaf.
    fn score_cell(&self, cell: &PoseCell) -> f64 {
        self.score(&cell.centre())
    }
}

impl<O: Objective + ?Sized> Objective for &O {
    fn score(&self, pose: &Pose) -> f64 {
        (**self).score(pose)
    }
    fn bound(&self, cell: &PoseCell) -> f64 {
        (**self).bound(cell)
    }
    fn score_cell(&self, cell: &PoseCell) -> f64 {
        (**self).score_cell(cell)
    }
}

impl<O: Objective + ?Sized> Objective for Box<O> {
    fn score(&self, pose: &Pose) -> f64 {
        (**self).score(pose)
    }
    fn bound(&self, cell: &PoseCell) -> f64 {
        (**self).bound(cell)
    }
    fn score_cell(&self, cell: &PoseCell) -> f64 {
        (**self).score_cell(cell)
    }
}

/// `Σ_k w_k · f_k` with weights `w_k ≥ 0`; its bound is `Σ_k w_k · bound_k`,
/// sound because every weight is non-negative. The pipeline uses it for
/// `w3·f_seg + w4·|X∩π| + w5·|Xᶜ∩πᶜ|` (+ the azimuth loss).
#[derive(Default)]
pub struct WeightedSum<'a> {
    terms: Vec<(f64, &'a dyn Objective)>,
}

impl<'a> WeightedSum<'a> {
    /// An empty sum (score and bound 0).
    pub fn new() -> Self {
        WeightedSum { terms: Vec::new() }
    }

    /// Adds `weight · objective`.
    ///
    /// # Errors
    /// [`Error::BadWeight`] if the weight is negative, NaN or infinite.
    pub fn with(mut self, weight: f64, objective: &'a dyn Objective) -> Result<Self> {
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(Error::BadWeight { term: self.terms.len(), weight });
        }
        self.terms.push((weight, objective));
        Ok(self)
    }

    /// Number of terms.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// Whether there are no terms.
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }
}

impl Objective for WeightedSum<'_> {
    fn score(&self, pose: &Pose) -> f64 {
        self.terms.iter().filter(|t| t.0 != 0.0).map(|(w, f)| w * f.score(pose)).sum()
    }
    fn bound(&self, cell: &PoseCell) -> f64 {
        self.terms.iter().filter(|t| t.0 != 0.0).map(|(w, f)| w * f.bound(cell)).sum()
    }
    fn score_cell(&self, cell: &PoseCell) -> f64 {
        self.terms.iter().filter(|t| t.0 != 0.0).map(|(w, f)| w * f.score_cell(cell)).sum()
    }
}

/// The azimuth loss of loss-augmented inference (specs/05 §4):
/// `Δ2(a) = d(a, a*) / 2π`, the circular distance to the true azimuth as a
/// fraction of a turn, in `[0, ½]`. Its bound over a cell is exact: ½ if
/// the antipode `a* + π` lies in the azimuth interval, otherwise the larger
/// of the two end values (the loss is monotone between `a*` and its
/// antipode).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AzimuthLoss {
    /// The true azimuth `a*`, radians.
    pub target: f64,
}

impl AzimuthLoss {
    /// The loss at azimuth `a` (radians).
    pub fn loss(&self, a: f64) -> f64 {
        let d = (a - self.target).rem_euclid(TAU);
        d.min(TAU - d) / TAU
    }
}

impl Objective for AzimuthLoss {
    fn score(&self, pose: &Pose) -> f64 {
        self.loss(pose.azimuth)
    }

    fn bound(&self, cell: &PoseCell) -> f64 {
        let iv = cell.get(Dim::Azimuth);
        if iv.width() >= TAU {
            return 0.5;
        }
        // Is some antipode a* + π + 2kπ inside [lo, hi]?
        let anti = self.target + PI;
        let k = ((iv.lo() - anti) / TAU).ceil();
        if anti + k * TAU <= iv.hi() {
            return 0.5;
        }
        self.loss(iv.lo()).max(self.loss(iv.hi()))
    }
}
