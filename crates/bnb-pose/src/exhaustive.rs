//! The exhaustive oracle: every leaf cell of the space, bounded and scored.

use std::cmp::Ordering;

use geometry::{Pose, PoseCell, PoseSpace};

use crate::code::CellCode;
use crate::error::{Error, Result};
use crate::objective::Objective;
use crate::search::violates;

/// The result of [`exhaustive`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExhaustiveResult {
    /// The leaf of largest bound (ties: the canonically smallest leaf, the
    /// same rule as [`search`](crate::search)).
    pub cell: PoseCell,
    /// Its bound.
    pub bound: f64,
    /// The leaf centre of highest score.
    pub pose: Pose,
    /// Its score.
    pub score: f64,
    /// Number of leaves visited.
    pub leaves: u64,
    /// Leaves whose centre score exceeds their bound.
    pub bound_violations: u64,
    /// The model [`ExhaustiveResult::cell`] belongs to
    /// ([`exhaustive_models`]; 0 for [`exhaustive`]).
    pub model: usize,
    /// The model [`ExhaustiveResult::pose`] belongs to.
    pub pose_model: usize,
}

/// Per-leaf values folded by the reduction.
#[derive(Clone, Copy)]
struct Best {
    bound: f64,
    bound_code: CellCode,
    score: f64,
    score_code: CellCode,
    violations: u64,
}

impl Best {
    fn merge(self, o: Best) -> Best {
        // Larger value wins; ties go to the canonically smaller code, so the
        // merge is associative and commutative and the parallel reduction
        // is deterministic.
        let pick = |a: f64, ac: CellCode, b: f64, bc: CellCode| match a.total_cmp(&b) {
            Ordering::Greater => (a, ac),
            Ordering::Less => (b, bc),
            Ordering::Equal => {
                if ac.canonical_cmp(&bc) != Ordering::Greater {
                    (a, ac)
                } else {
                    (b, bc)
                }
            }
        };
        let (bound, bound_code) = pick(self.bound, self.bound_code, o.bound, o.bound_code);
        let (score, score_code) = pick(self.score, self.score_code, o.score, o.score_code);
        Best { bound, bound_code, score, score_code, violations: self.violations + o.violations }
    }
}

/// Evaluates every leaf of `space` ([`Objective::evaluate`] with
/// `leaf = true` for its bound — a leaf value where the objective has
/// one — and [`Objective::score`] at its centre) (in parallel with the `parallel` feature) and
/// returns the leaf of largest bound and the best centre. This is the
/// oracle branch and bound is tested against; it is practical for spaces of
/// up to a few million leaves with a cheap objective.
///
/// # Errors
/// The objective's own errors, and, converted into its error type:
/// [`Error::TooManyLeaves`] if the space has more than `max_leaves` leaves,
/// [`Error::NotANumber`] for a NaN score or bound.
pub fn exhaustive<O: Objective + ?Sized>(
    objective: &O,
    space: &PoseSpace,
    max_leaves: u64,
) -> Result<ExhaustiveResult, O::Error> {
    let leaves = space.leaf_count();
    if leaves > max_leaves {
        return Err(Error::TooManyLeaves { leaves, limit: max_leaves }.into());
    }
    let depths = space.leaf_depths().map(|d| d as u8);
    let counts = space.leaf_counts();
    let root = space.root();
    let visit = |i: u64| -> Result<Best, O::Error> {
        let mut idx = [0u32; 6];
        let mut r = i;
        for k in (0..6).rev() {
            idx[k] = (r % counts[k]) as u32;
            r /= counts[k];
        }
        let code = CellCode::from_parts(depths, idx);
        let cell = code.decode(&root);
        let bound = objective.evaluate(&cell, true)?.bound;
        if bound.is_nan() {
            return Err(Error::NotANumber { what: "bound", cell: Box::new(cell) }.into());
        }
        let score = objective.score(&cell.centre())?;
        if score.is_nan() {
            return Err(Error::NotANumber { what: "score", cell: Box::new(cell) }.into());
        }
        Ok(Best {
            bound,
            bound_code: code,
            score,
            score_code: code,
            violations: u64::from(violates(score, bound)),
        })
    };
    #[cfg(feature = "parallel")]
    let best = {
        use rayon::prelude::*;
        (0..leaves)
            .into_par_iter()
            .map(visit)
            .try_reduce_with(|a, b| Ok(a.merge(b)))
            .expect("a space has at least one leaf")?
    };
    #[cfg(not(feature = "parallel"))]
    let best = {
        let mut acc = visit(0)?;
        for i in 1..leaves {
            acc = acc.merge(visit(i)?);
        }
        acc
    };
    Ok(ExhaustiveResult {
        cell: best.bound_code.decode(&root),
        bound: best.bound,
        pose: best.score_code.decode(&root).centre(),
        score: best.score,
        leaves,
        bound_violations: best.violations,
        model: 0,
        pose_model: 0,
    })
}

/// [`exhaustive`] over a mixture of models: every leaf of every model,
/// the (model, leaf) of largest bound with ties to the smaller model index
/// and then the canonically smaller leaf (the order of
/// [`search_models`](crate::search_models)), and the best centre likewise.
/// `max_leaves` limits the leaves of all models together.
///
/// # Errors
/// As [`exhaustive`]; [`Error::InvalidParams`] for no models.
pub fn exhaustive_models<O: Objective + ?Sized>(
    models: &[&O],
    space: &PoseSpace,
    max_leaves: u64,
) -> Result<ExhaustiveResult, O::Error> {
    if models.is_empty() {
        return Err(
            Error::InvalidParams { what: "models", message: "0 (at least 1)".into() }.into()
        );
    }
    let total = space.leaf_count().saturating_mul(models.len() as u64);
    if total > max_leaves {
        return Err(Error::TooManyLeaves { leaves: total, limit: max_leaves }.into());
    }
    let mut acc: Option<ExhaustiveResult> = None;
    for (k, m) in models.iter().enumerate() {
        let r = exhaustive(*m, space, max_leaves)?;
        acc = Some(match acc {
            None => r,
            // Strictly larger values only: on ties the earlier model stays.
            Some(mut a) => {
                if r.bound > a.bound {
                    (a.cell, a.bound, a.model) = (r.cell, r.bound, k);
                }
                if r.score > a.score {
                    (a.pose, a.score, a.pose_model) = (r.pose, r.score, k);
                }
                a.leaves += r.leaves;
                a.bound_violations += r.bound_violations;
                a
            }
        });
    }
    Ok(acc.expect("at least one model"))
}
