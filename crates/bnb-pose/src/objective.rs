//! What the search maximises: a score at a pose and an upper bound of it
//! over a cell.

use geometry::{Dim, Pose, PoseCell};
use std::f64::consts::{PI, TAU};

use crate::error::{Error, Result};

/// What the search records for a cell: its upper bound and the value of
/// its centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellValue {
    /// An upper bound of the score over every pose of the cell.
    pub bound: f64,
    /// The value the search records for the cell's centre: its score, or
    /// `−∞` for a cell the objective does not want scored (then the search
    /// tracks its best pose among the scored cells only, which weakens
    /// pruning and the refinement target but never the result when the
    /// search runs to the optimal leaf).
    pub score: f64,
}

/// A function of the pose to maximise, with an upper bound over cells.
///
/// Every method is fallible: an objective whose evaluation fails (a model
/// that cannot be projected, a mask of the wrong size) returns its own
/// error, and [`search`](crate::search) stops and returns it. The error
/// type must hold the search's own errors too (`From<bnb_pose::Error>`),
/// so that one `Result` type comes back.
///
/// # Contract
/// For every cell `C` and every pose `T ∈ C`: `bound(C) ≥ score(T)`. For
/// branch and bound to return the leaf of largest bound, bounds should
/// also be monotone (`bound(child) ≤ bound(parent)`), which interval
/// arithmetic gives. NaN is reported as an error by the search.
pub trait Objective: Sync {
    /// What an evaluation can fail with (and what the search returns).
    type Error: From<Error> + Send;

    /// The score at one pose (higher is better).
    ///
    /// # Errors
    /// The objective's own.
    fn score(&self, pose: &Pose) -> Result<f64, Self::Error>;

    /// An upper bound of [`Objective::score`] over every pose of the cell.
    ///
    /// # Errors
    /// The objective's own.
    fn bound(&self, cell: &PoseCell) -> Result<f64, Self::Error>;

    /// The bound and centre value the search records for a new cell;
    /// `leaf` says whether the cell is a leaf of the search's space. By
    /// default the bound and the centre's score. An objective may give a
    /// leaf a *leaf value* as both (what branch and bound then maximises
    /// over the leaves), or skip scoring the centres of larger cells
    /// (`score = −∞`) when scores are costly.
    ///
    /// # Errors
    /// The objective's own.
    fn evaluate(&self, cell: &PoseCell, leaf: bool) -> Result<CellValue, Self::Error> {
        let _ = leaf;
        Ok(CellValue { bound: self.bound(cell)?, score: self.score(&cell.centre())? })
    }

    /// [`Objective::evaluate`] of a cell of the search's space, given also
    /// `centres`, the box of its leaves' centres
    /// ([`geometry::PoseSpace::centre_hull`]). By default `evaluate(cell,
    /// leaf)`. An objective whose leaves are worth a function of their
    /// centre alone may bound the cell over `centres` instead: branch and
    /// bound maximises over the leaves, so a bound need only hold at their
    /// centres.
    ///
    /// # Errors
    /// The objective's own.
    fn evaluate_with_centres(
        &self,
        cell: &PoseCell,
        centres: &PoseCell,
        leaf: bool,
    ) -> Result<CellValue, Self::Error> {
        let _ = centres;
        self.evaluate(cell, leaf)
    }

    /// [`Objective::bound`] of a cell of the search's space, given the box
    /// of its leaves' centres (as [`Objective::evaluate_with_centres`]). By
    /// default `bound(cell)`.
    ///
    /// # Errors
    /// The objective's own.
    fn bound_with_centres(&self, cell: &PoseCell, centres: &PoseCell) -> Result<f64, Self::Error> {
        let _ = centres;
        self.bound(cell)
    }
}

impl<O: Objective + ?Sized> Objective for &O {
    type Error = O::Error;
    fn score(&self, pose: &Pose) -> Result<f64, O::Error> {
        (**self).score(pose)
    }
    fn bound(&self, cell: &PoseCell) -> Result<f64, O::Error> {
        (**self).bound(cell)
    }
    fn evaluate(&self, cell: &PoseCell, leaf: bool) -> Result<CellValue, O::Error> {
        (**self).evaluate(cell, leaf)
    }
    fn evaluate_with_centres(
        &self,
        cell: &PoseCell,
        centres: &PoseCell,
        leaf: bool,
    ) -> Result<CellValue, O::Error> {
        (**self).evaluate_with_centres(cell, centres, leaf)
    }
    fn bound_with_centres(&self, cell: &PoseCell, centres: &PoseCell) -> Result<f64, O::Error> {
        (**self).bound_with_centres(cell, centres)
    }
}

impl<O: Objective + ?Sized> Objective for Box<O> {
    type Error = O::Error;
    fn score(&self, pose: &Pose) -> Result<f64, O::Error> {
        (**self).score(pose)
    }
    fn bound(&self, cell: &PoseCell) -> Result<f64, O::Error> {
        (**self).bound(cell)
    }
    fn evaluate(&self, cell: &PoseCell, leaf: bool) -> Result<CellValue, O::Error> {
        (**self).evaluate(cell, leaf)
    }
    fn evaluate_with_centres(
        &self,
        cell: &PoseCell,
        centres: &PoseCell,
        leaf: bool,
    ) -> Result<CellValue, O::Error> {
        (**self).evaluate_with_centres(cell, centres, leaf)
    }
    fn bound_with_centres(&self, cell: &PoseCell, centres: &PoseCell) -> Result<f64, O::Error> {
        (**self).bound_with_centres(cell, centres)
    }
}

/// `Σ_k w_k · f_k` with weights `w_k ≥ 0`; its bound is `Σ_k w_k · bound_k`,
/// sound because every weight is non-negative. The pipeline uses it for
/// `w3·f_seg + w4·|X∩π| + w5·|Xᶜ∩πᶜ|` (+ the azimuth loss).
pub struct WeightedSum<'a, E = Error> {
    terms: Vec<(f64, &'a dyn Objective<Error = E>)>,
}

impl<E> Default for WeightedSum<'_, E> {
    fn default() -> Self {
        WeightedSum { terms: Vec::new() }
    }
}

impl<'a, E> WeightedSum<'a, E> {
    /// An empty sum (score and bound 0).
    pub fn new() -> Self {
        WeightedSum { terms: Vec::new() }
    }

    /// Adds `weight · objective`.
    ///
    /// # Errors
    /// [`Error::BadWeight`] if the weight is negative, NaN or infinite.
    pub fn with(mut self, weight: f64, objective: &'a dyn Objective<Error = E>) -> Result<Self> {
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

impl<E: From<Error> + Send> Objective for WeightedSum<'_, E> {
    type Error = E;
    fn score(&self, pose: &Pose) -> Result<f64, E> {
        let mut s = 0.0;
        for (w, f) in self.terms.iter().filter(|t| t.0 != 0.0) {
            s += w * f.score(pose)?;
        }
        Ok(s)
    }
    fn bound(&self, cell: &PoseCell) -> Result<f64, E> {
        let mut s = 0.0;
        for (w, f) in self.terms.iter().filter(|t| t.0 != 0.0) {
            s += w * f.bound(cell)?;
        }
        Ok(s)
    }
    fn evaluate(&self, cell: &PoseCell, leaf: bool) -> Result<CellValue, E> {
        let mut v = CellValue { bound: 0.0, score: 0.0 };
        for (w, f) in self.terms.iter().filter(|t| t.0 != 0.0) {
            let c = f.evaluate(cell, leaf)?;
            v.bound += w * c.bound;
            v.score += w * c.score;
        }
        Ok(v)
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
    type Error = Error;
    fn score(&self, pose: &Pose) -> Result<f64> {
        Ok(self.loss(pose.azimuth))
    }

    fn bound(&self, cell: &PoseCell) -> Result<f64> {
        Ok(self.max_over(cell))
    }
}

impl AzimuthLoss {
    /// The largest loss over the cell's azimuth interval (exact).
    pub fn max_over(&self, cell: &PoseCell) -> f64 {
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
