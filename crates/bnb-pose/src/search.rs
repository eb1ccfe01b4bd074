//! Best-first branch and bound over pose cells.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::{Duration, Instant};

use geometry::{Pose, PoseCell, PoseSpace};

use crate::code::CellCode;
use crate::error::{Error, Result};
use crate::objective::Objective;

/// How a search is run.
///
/// `Default` is the paper's plain best-first search (§6.2): no budgets, the
/// whole space, run to the optimal leaf, one cell expanded at a time.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchParams {
    /// Stop after this many cell expansions (`None` = no limit).
    pub max_expansions: Option<u64>,
    /// Stop after this much time (`None` = no limit). A time budget makes
    /// the result depend on the machine; the node budget does not.
    pub time_budget: Option<Duration>,
    /// Search only inside this box (intersected with the space's root), for
    /// example the depth and `u, v` ranges a detection box implies.
    pub restrict: Option<PoseCell>,
    /// The refinement rule of the alternating minimisation (paper §6.3):
    /// stop as soon as the best centre score found exceeds this target
    /// (in score terms, `−τ · E_prev`); `None` runs to the optimal leaf.
    pub stop_above: Option<f64>,
    /// Cells expanded per step: the `batch` best non-leaf cells are split
    /// together (in parallel with the `parallel` feature). The result
    /// depends on `batch` but never on the number of threads. 1 = the
    /// classical sequential best-first order. Parallel batches pay off when
    /// an objective call costs more than a few microseconds (the pipeline's
    /// HOG and mask bounds do); batch 1 never touches the thread pool.
    pub batch: usize,
    /// Drop children whose bound is below the best centre score found (they
    /// cannot hold a better pose). Changes memory, not the answer.
    pub prune: bool,
    /// Return [`Error::UnsoundBound`] when a centre score exceeds its
    /// cell's bound (beyond a relative 1e-9); otherwise only count it in
    /// [`SearchInfo::bound_violations`]. Defaults to on in debug builds.
    pub fail_on_unsound_bound: bool,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams {
            max_expansions: None,
            time_budget: None,
            restrict: None,
            stop_above: None,
            batch: 1,
            prune: true,
            fail_on_unsound_bound: cfg!(debug_assertions),
        }
    }
}

/// Why a search stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The best cell is a leaf: its bound is the largest of all cells left.
    Optimal,
    /// A centre score beat [`SearchParams::stop_above`].
    Target,
    /// [`SearchParams::max_expansions`] was reached.
    NodeBudget,
    /// [`SearchParams::time_budget`] was reached.
    TimeBudget,
    /// Every cell was pruned (only possible with unsound bounds).
    Exhausted,
}

/// The answer of a search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution {
    /// The best cell: the optimal leaf, or the top of the queue when a
    /// budget or the target stopped the search.
    pub cell: PoseCell,
    /// The bound of [`Solution::cell`].
    pub cell_bound: f64,
    /// The best pose seen: the cell centre with the highest score.
    pub pose: Pose,
    /// The score of [`Solution::pose`].
    pub score: f64,
}

/// A centre score above its cell's bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundViolation {
    /// The cell.
    pub cell: PoseCell,
    /// The score at its centre.
    pub score: f64,
    /// Its bound.
    pub bound: f64,
}

/// Diagnostics of a search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchInfo {
    /// Cells split.
    pub expanded: u64,
    /// Calls of [`Objective::bound`].
    pub bounds_evaluated: u64,
    /// Calls of [`Objective::score`].
    pub scores_evaluated: u64,
    /// Children dropped because their bound was below the best score.
    pub pruned: u64,
    /// Largest number of queued cells.
    pub queue_peak: usize,
    /// Bytes of one queued cell.
    pub queued_cell_bytes: usize,
    /// Final gap: bound of the returned cell minus the best score (≥ 0 for
    /// sound bounds; the search proves the best pose within this of optimal
    /// only when it stopped at [`StopReason::Optimal`]).
    pub gap: f64,
    /// Wall time.
    pub elapsed: Duration,
    /// Why it stopped.
    pub stop: StopReason,
    /// Centre scores found above their cell's bound.
    pub bound_violations: u64,
    /// The first of them.
    pub first_violation: Option<BoundViolation>,
}

impl SearchInfo {
    /// Whether a node or time budget ended the search.
    pub fn budget_hit(&self) -> bool {
        matches!(self.stop, StopReason::NodeBudget | StopReason::TimeBudget)
    }
}

/// A queued cell: its bound and its code (40 bytes).
#[derive(Clone, Copy, Debug)]
struct Entry {
    bound: f64,
    code: CellCode,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    /// Larger bound first; among equal bounds the canonically smaller cell.
    fn cmp(&self, other: &Self) -> Ordering {
        self.bound.total_cmp(&other.bound).then_with(|| other.code.canonical_cmp(&self.code))
    }
}

/// Whether a score breaks the bound beyond rounding.
pub(crate) fn violates(score: f64, bound: f64) -> bool {
    score > bound + 1e-9 * (1.0 + bound.abs())
}

/// One evaluated cell.
struct Evaluated {
    code: CellCode,
    cell: PoseCell,
    bound: f64,
    centre: Pose,
    score: f64,
}

fn evaluate<O: Objective + ?Sized>(
    obj: &O,
    space: &PoseSpace,
    code: CellCode,
    cell: PoseCell,
) -> Result<Evaluated, O::Error> {
    let leaf = !can_split(space, &cell, &code);
    let v = obj.evaluate(&cell, leaf)?;
    if v.bound.is_nan() {
        return Err(Error::NotANumber { what: "bound", cell: Box::new(cell) }.into());
    }
    if v.score.is_nan() {
        return Err(Error::NotANumber { what: "score", cell: Box::new(cell) }.into());
    }
    Ok(Evaluated { code, cell, bound: v.bound, centre: cell.centre(), score: v.score })
}

/// Splits each cell and evaluates both children, the cells in parallel when
/// the feature is on and there are several; results keep the input order.
fn expand_all<O: Objective + ?Sized>(
    obj: &O,
    space: &PoseSpace,
    root: &PoseCell,
    cells: &[CellCode],
) -> Result<Vec<[Evaluated; 2]>, O::Error> {
    let one = |code: &CellCode| -> Result<[Evaluated; 2], O::Error> {
        let cell = code.decode(root);
        let dim = space.split_dim(&cell).expect("only non-leaf cells are expanded");
        let (ca, cb) = code.split(dim);
        let (a, b) = cell.split(dim);
        // The two children of one cell are evaluated in turn: handing them to
        // the pool costs microseconds, more than a cheap objective. Batches
        // of several cells are what runs in parallel.
        Ok([evaluate(obj, space, ca, a)?, evaluate(obj, space, cb, b)?])
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if cells.len() > 1 {
            return cells.par_iter().map(one).collect();
        }
    }
    cells.iter().map(one).collect()
}

/// Maximises `objective` over `space` by best-first branch and bound.
///
/// The root cell (the space's root, intersected with
/// [`SearchParams::restrict`]) is bounded and queued. Each step takes the
/// queued cell of largest bound (ties: the canonically smallest cell, so the
/// result does not depend on insertion order or threads); if it is a leaf of
/// the space the search is over, otherwise it is bisected along the
/// dimension of largest width/resolution ratio
/// ([`PoseSpace::split_dim`]) and both halves are bounded, scored at their
/// centres and queued. The best centre seen is returned with the cell.
///
/// With sound, monotone bounds and no budget the returned cell is the leaf
/// of largest bound — the same leaf [`exhaustive`](crate::exhaustive) finds.
///
/// # Errors
/// The objective's own errors (the first one met stops the search), and,
/// converted into the objective's error type: [`Error::EmptyRestriction`],
/// [`Error::InvalidParams`] (`batch == 0`), [`Error::NotANumber`] for a NaN
/// score or bound, [`Error::UnsoundBound`] when
/// [`SearchParams::fail_on_unsound_bound`] is set and a centre score
/// exceeds its cell's bound.
///
/// # Complexity
/// Two bound and two score evaluations per expanded cell, plus
/// O(log queue) queue work.
pub fn search<O: Objective + ?Sized>(
    objective: &O,
    space: &PoseSpace,
    params: &SearchParams,
) -> Result<(Solution, SearchInfo), O::Error> {
    let start = Instant::now();
    if params.batch == 0 {
        return Err(
            Error::InvalidParams { what: "batch", message: "must be at least 1".into() }.into()
        );
    }
    let root = match &params.restrict {
        None => space.root(),
        Some(r) => {
            space.root().intersect(r).ok_or(Error::EmptyRestriction { restrict: Box::new(*r) })?
        }
    };
    let mut info = SearchInfo {
        expanded: 0,
        bounds_evaluated: 1,
        scores_evaluated: 1,
        pruned: 0,
        queue_peak: 1,
        queued_cell_bytes: std::mem::size_of::<Entry>(),
        gap: 0.0,
        elapsed: Duration::ZERO,
        stop: StopReason::Optimal,
        bound_violations: 0,
        first_violation: None,
    };
    let first = evaluate(objective, space, CellCode::ROOT, root)?;
    let mut best_pose = first.centre;
    let mut best_score = first.score;
    check_violation(&first, params, &mut info)?;
    let mut heap = BinaryHeap::new();
    heap.push(Entry { bound: first.bound, code: CellCode::ROOT });

    let mut batch: Vec<CellCode> = Vec::with_capacity(params.batch);
    let finish =
        |cell: PoseCell, bound: f64, stop: StopReason, info: &mut SearchInfo, pose, score| {
            info.stop = stop;
            info.gap = bound - score;
            info.elapsed = start.elapsed();
            (Solution { cell, cell_bound: bound, pose, score }, *info)
        };
    loop {
        let Some(&top) = heap.peek() else {
            let c = PoseCell::from_pose(&best_pose);
            return Ok(finish(
                c,
                best_score,
                StopReason::Exhausted,
                &mut info,
                best_pose,
                best_score,
            ));
        };
        let stop = if params.stop_above.is_some_and(|t| best_score > t) {
            Some(StopReason::Target)
        } else if params.max_expansions.is_some_and(|m| info.expanded >= m) {
            Some(StopReason::NodeBudget)
        } else if params.time_budget.is_some_and(|t| start.elapsed() >= t) {
            Some(StopReason::TimeBudget)
        } else {
            None
        };
        let top_cell = top.code.decode(&root);
        let top_is_leaf = !can_split(space, &top_cell, &top.code);
        if let Some(stop) = stop {
            return Ok(finish(top_cell, top.bound, stop, &mut info, best_pose, best_score));
        }
        if top_is_leaf {
            return Ok(finish(
                top_cell,
                top.bound,
                StopReason::Optimal,
                &mut info,
                best_pose,
                best_score,
            ));
        }
        // Take up to `batch` non-leaf cells from the top.
        batch.clear();
        while batch.len() < params.batch {
            let Some(&e) = heap.peek() else { break };
            if !batch.is_empty() {
                let c = e.code.decode(&root);
                if !can_split(space, &c, &e.code) {
                    break;
                }
            }
            heap.pop();
            batch.push(e.code);
            if let Some(m) = params.max_expansions {
                if info.expanded + batch.len() as u64 >= m {
                    break;
                }
            }
        }
        let children = expand_all(objective, space, &root, &batch)?;
        for pair in children {
            info.expanded += 1;
            for child in pair {
                info.bounds_evaluated += 1;
                info.scores_evaluated += 1;
                check_violation(&child, params, &mut info)?;
                if child.score > best_score {
                    best_score = child.score;
                    best_pose = child.centre;
                }
                if params.prune && child.bound < best_score {
                    info.pruned += 1;
                } else {
                    heap.push(Entry { bound: child.bound, code: child.code });
                }
            }
        }
        info.queue_peak = info.queue_peak.max(heap.len());
    }
}

/// Whether the code can express one more halving along the dimension the
/// space would split (a guard for absurdly fine resolutions).
fn can_split(space: &PoseSpace, cell: &PoseCell, code: &CellCode) -> bool {
    space.split_dim(cell).is_some_and(|d| code.can_split(d))
}

fn check_violation(e: &Evaluated, params: &SearchParams, info: &mut SearchInfo) -> Result<()> {
    // A centre the objective did not score (−∞) cannot break a bound.
    if violates(e.score, e.bound) {
        if params.fail_on_unsound_bound {
            return Err(Error::UnsoundBound {
                cell: Box::new(e.cell),
                score: e.score,
                bound: e.bound,
            });
        }
        info.bound_violations += 1;
        if info.first_violation.is_none() {
            info.first_violation =
                Some(BoundViolation { cell: e.cell, score: e.score, bound: e.bound });
        }
    }
    Ok(())
}
