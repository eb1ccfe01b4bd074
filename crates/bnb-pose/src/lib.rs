//! Best-first branch and bound over 6-D pose cells.
//!
//! The pose of the paper is found by maximising an [`Objective`] — a score
//! at a pose with an upper bound over a [`geometry::PoseCell`] — over the
//! [`geometry::PoseSpace`]: [`search`] keeps cells in a priority queue by
//! bound, splits the best one along its dimension of largest
//! width/resolution ratio, and stops when the best cell is a leaf (or a
//! budget, or the refinement target of the alternating minimisation, stops
//! it). [`exhaustive`] visits every leaf and is the oracle the search is
//! tested against. [`WeightedSum`] adds objectives with non-negative
//! weights and [`AzimuthLoss`] is the loss term of loss-augmented inference.
//!
//! The crate knows nothing of images, HOG or masks: the pipeline supplies
//! the objective.
//!
//! # Example
//!
//! A separable score with an exact bound: the peak at azimuth 1 rad, depth
//! 10 m.
//!
//! ```
//! use bnb_pose::{search, Objective, SearchParams, StopReason};
//! use geometry::{Dim, Interval, Pose, PoseCell, PoseSpace};
//!
//! struct Peak;
//! /// −|x − c| is largest at the point of the interval closest to c.
//! fn best(iv: Interval, c: f64) -> f64 { -(c.clamp(iv.lo(), iv.hi()) - c).abs() }
//! impl Objective for Peak {
//!     type Error = bnb_pose::Error;
//!     fn score(&self, p: &Pose) -> bnb_pose::Result<f64> {
//!         Ok(-(p.azimuth - 1.0).abs() - (p.depth - 10.0).abs())
//!     }
//!     fn bound(&self, c: &PoseCell) -> bnb_pose::Result<f64> {
//!         Ok(best(c.get(Dim::Azimuth), 1.0) + best(c.get(Dim::Depth), 10.0))
//!     }
//! }
//!
//! let space = PoseSpace::default();
//! let (sol, info) = search(&Peak, &space, &SearchParams::default())?;
//! assert_eq!(info.stop, StopReason::Optimal);
//! assert!(sol.cell.get(Dim::Azimuth).contains(1.0));
//! assert!(sol.cell.get(Dim::Depth).contains(10.0));
//! assert!(info.expanded < 1000, "far fewer than the {} leaves", space.leaf_count());
//! # Ok::<(), bnb_pose::Error>(())
//! ```

mod code;
mod error;
mod exhaustive;
mod objective;
mod search;

pub use error::{Error, Result};
pub use exhaustive::{exhaustive, exhaustive_models, ExhaustiveResult};
pub use objective::{AzimuthLoss, CellValue, Objective, WeightedSum};
pub use search::{
    search, search_models, BoundViolation, SearchInfo, SearchParams, Solution, StopReason,
};
