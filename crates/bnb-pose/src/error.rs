//! The error type of the crate.

use geometry::PoseCell;

/// Everything that can go wrong in a search.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The restriction box does not meet the search space.
    #[error("the restriction {restrict:?} does not intersect the search space")]
    EmptyRestriction {
        /// The restriction that was given.
        restrict: Box<PoseCell>,
    },
    /// The objective returned NaN.
    #[error("the objective's {what} is NaN on cell {cell:?}")]
    NotANumber {
        /// `score` or `bound`.
        what: &'static str,
        /// The cell (for a score: the cell whose centre was scored).
        cell: Box<PoseCell>,
    },
    /// A score at a cell's centre exceeds the cell's upper bound: the bound
    /// is unsound, so the search could miss the optimum.
    #[error("unsound bound: score {score} at the centre of {cell:?} exceeds its bound {bound}")]
    UnsoundBound {
        /// The cell.
        cell: Box<PoseCell>,
        /// The score at its centre.
        score: f64,
        /// Its bound.
        bound: f64,
    },
    /// A weight of a weighted sum is negative or not finite (a negative
    /// weight would turn an upper bound into a lower bound).
    #[error("weight {weight} of term {term} must be finite and non-negative")]
    BadWeight {
        /// Index of the term.
        term: usize,
        /// The weight.
        weight: f64,
    },
    /// A search parameter is out of range.
    #[error("invalid search parameter {what}: {message}")]
    InvalidParams {
        /// Which parameter.
        what: &'static str,
        /// Why.
        message: String,
    },
    /// The space has too many leaves for an exhaustive search.
    #[error("exhaustive search over {leaves} leaves exceeds the limit {limit}")]
    TooManyLeaves {
        /// Leaf count of the space.
        leaves: u64,
        /// The limit given.
        limit: u64,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
