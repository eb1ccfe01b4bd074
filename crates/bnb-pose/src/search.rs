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
    /// Value leaves lazily: a new leaf is queued with its
    /// [`Objective::bound`], and its leaf value
    /// ([`Objective::evaluate`] with `leaf = true`) is computed only when
    /// it reaches the top of the queue (then it is queued again with that
    /// value). Leaves that are pruned, or never reached before a budget
    /// stops the search, are never valued. The answer of a search run to
    /// its end is the same leaf; for objectives whose leaf value costs far
    /// more than a bound (an exact score at the centre) it is much
    /// cheaper. Requires `leaf value ≤ bound(leaf)`, as soundness already
    /// does. Off by default (a leaf is valued when it is made). Resolving a
    /// leaf is not an expansion: the budget counts splits.
    pub lazy_leaves: bool,
    /// Every this many expansions, dive: take the top cell and split it
    /// down to a leaf, following the child of larger bound (ties: the
    /// larger centre score, then the first half) and queueing the other,
    /// then value that leaf. A best-first search with loose bounds on large
    /// cells and tight ones near the leaves spends a budget on the large
    /// cells and values few leaves; dives give it leaves, hence a best
    /// score to return and to prune by, early. Dives change the order, not
    /// the answer of a search run to its end: every cell made is queued or
    /// pruned by the same rule. (Among leaves of equal value the returned
    /// [`Solution::cell`] is the canonical one either way, while
    /// [`Solution::pose`], the first best centre scored, may be a
    /// dive's.) Their splits count against
    /// [`SearchParams::max_expansions`]. `None` (the default): never;
    /// `Some(0)` is an error.
    pub dive_every: Option<u64>,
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
            lazy_leaves: false,
            dive_every: None,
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
    /// The model [`Solution::cell`] belongs to (its index in the models of
    /// [`search_models`]; 0 for [`search`]).
    pub model: usize,
    /// The model [`Solution::pose`] belongs to.
    pub pose_model: usize,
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
    /// Leaves valued when they reached the top of the queue
    /// ([`SearchParams::lazy_leaves`]; 0 otherwise), or at a dive's end.
    pub leaves_resolved: u64,
    /// Dives made ([`SearchParams::dive_every`]).
    pub dives: u64,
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

    /// The diagnostics of this search and `other` run one after the
    /// other, as one: counts and times added, the larger queue peak and
    /// gap, the first violation of either; the stop is a budget's if
    /// either search ended on one (the node budget's first), otherwise
    /// this search's.
    pub fn then(&self, other: &SearchInfo) -> SearchInfo {
        let either = |s: StopReason| self.stop == s || other.stop == s;
        let stop = if either(StopReason::NodeBudget) {
            StopReason::NodeBudget
        } else if either(StopReason::TimeBudget) {
            StopReason::TimeBudget
        } else {
            self.stop
        };
        SearchInfo {
            expanded: self.expanded + other.expanded,
            bounds_evaluated: self.bounds_evaluated + other.bounds_evaluated,
            scores_evaluated: self.scores_evaluated + other.scores_evaluated,
            leaves_resolved: self.leaves_resolved + other.leaves_resolved,
            dives: self.dives + other.dives,
            pruned: self.pruned + other.pruned,
            queue_peak: self.queue_peak.max(other.queue_peak),
            queued_cell_bytes: self.queued_cell_bytes.max(other.queued_cell_bytes),
            gap: self.gap.max(other.gap),
            elapsed: self.elapsed + other.elapsed,
            stop,
            bound_violations: self.bound_violations + other.bound_violations,
            first_violation: self.first_violation.or(other.first_violation),
        }
    }
}

/// A queued cell: its bound, its model, its code and whether it is a
/// leaf still to be valued (48 bytes).
#[derive(Clone, Copy, Debug)]
struct Entry {
    bound: f64,
    model: u32,
    code: CellCode,
    pending: bool,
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
    /// Larger bound first; among equal bounds the model of smaller index,
    /// then the canonically smaller cell, then a valued leaf before a
    /// pending one.
    fn cmp(&self, other: &Self) -> Ordering {
        self.bound
            .total_cmp(&other.bound)
            .then_with(|| other.model.cmp(&self.model))
            .then_with(|| other.code.canonical_cmp(&self.code))
            .then_with(|| other.pending.cmp(&self.pending))
    }
}

/// Whether a score breaks the bound beyond rounding.
pub(crate) fn violates(score: f64, bound: f64) -> bool {
    score > bound + 1e-9 * (1.0 + bound.abs())
}

/// One evaluated cell.
#[derive(Clone, Copy)]
struct Evaluated {
    model: u32,
    code: CellCode,
    cell: PoseCell,
    bound: f64,
    centre: Pose,
    score: f64,
    /// A leaf bounded but not yet valued (lazy leaves).
    pending: bool,
}

impl Evaluated {
    /// The queue entry of this cell.
    fn entry(&self) -> Entry {
        Entry { bound: self.bound, model: self.model, code: self.code, pending: self.pending }
    }
}

/// How a cell is evaluated.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    /// As the search makes it: [`Objective::evaluate`], except that with
    /// lazy leaves a leaf gets only its bound.
    New { lazy: bool },
    /// A pending leaf reaching the top: its leaf value.
    Resolve,
}

fn evaluate<O: Objective + ?Sized>(
    obj: &O,
    space: &PoseSpace,
    model: u32,
    code: CellCode,
    cell: PoseCell,
    mode: Mode,
) -> Result<Evaluated, O::Error> {
    let leaf = !can_split(space, &cell, &code);
    let centres = space.centre_hull(&cell);
    if leaf && mode == (Mode::New { lazy: true }) {
        let bound = obj.bound_with_centres(&cell, &centres)?;
        if bound.is_nan() {
            return Err(Error::NotANumber { what: "bound", cell: Box::new(cell) }.into());
        }
        let (centre, score) = (cell.centre(), f64::NEG_INFINITY);
        return Ok(Evaluated { model, code, cell, bound, centre, score, pending: true });
    }
    let v = obj.evaluate_with_centres(&cell, &centres, leaf)?;
    if v.bound.is_nan() {
        return Err(Error::NotANumber { what: "bound", cell: Box::new(cell) }.into());
    }
    if v.score.is_nan() {
        return Err(Error::NotANumber { what: "score", cell: Box::new(cell) }.into());
    }
    let (bound, centre, score) = (v.bound, cell.centre(), v.score);
    Ok(Evaluated { model, code, cell, bound, centre, score, pending: false })
}

/// What a step does with a cell taken from the queue.
#[derive(Clone, Copy)]
enum Work {
    /// Split it and evaluate both halves.
    Split(u32, CellCode),
    /// Value a pending leaf (queued with this bound).
    Resolve(u32, CellCode, f64),
}

/// Does each step's work — splits a cell and evaluates both children, or
/// values a pending leaf — the cells in parallel when the feature is on and
/// there are several; results keep the input order.
fn expand_all<O: Objective + ?Sized>(
    models: &[Root<'_, O>],
    space: &PoseSpace,
    work: &[Work],
    lazy: bool,
) -> Result<Vec<Vec<Evaluated>>, O::Error> {
    let one = |w: &Work| -> Result<Vec<Evaluated>, O::Error> {
        let (Work::Split(m, code) | Work::Resolve(m, code, _)) = *w;
        let Root { objective, cell: root } = &models[m as usize];
        let cell = code.decode(root);
        if let Work::Resolve(..) = w {
            return Ok(vec![evaluate(*objective, space, m, code, cell, Mode::Resolve)?]);
        }
        let dim = space.split_dim(&cell).expect("only non-leaf cells are expanded");
        let (ca, cb) = code.split(dim);
        let (a, b) = cell.split(dim);
        // The two children of one cell are evaluated in turn: handing them to
        // the pool costs microseconds, more than a cheap objective. Batches
        // of several cells are what runs in parallel.
        let mode = Mode::New { lazy };
        Ok(vec![
            evaluate(*objective, space, m, ca, a, mode)?,
            evaluate(*objective, space, m, cb, b, mode)?,
        ])
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if work.len() > 1 {
            return work.par_iter().map(one).collect();
        }
    }
    work.iter().map(one).collect()
}

/// A model's objective and the root cell it is searched over.
struct Root<'a, O: ?Sized> {
    objective: &'a O,
    cell: PoseCell,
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
    search_models(&[(objective, None)], space, params)
}

/// [`search`] over a mixture of models: the model index is one more,
/// discrete, dimension of the search, split first. `models[k]` is model
/// `k`'s objective with an optional restriction of its own (a box prior
/// depends on the model's size), intersected with the space's root and
/// [`SearchParams::restrict`]. Every model's root cell is bounded and
/// queued, and from there the search is [`search`]'s over one queue of
/// (model, cell) entries, ties broken by the smaller model index: the
/// result is the (model, leaf) of largest bound over all models, the one
/// [`exhaustive_models`](crate::exhaustive_models) finds. A model whose
/// restriction is empty is left out.
///
/// # Example
/// Two peaks of different heights, one per model: the search returns the
/// higher one's model.
/// ```
/// use bnb_pose::{search_models, Objective, SearchParams};
/// use geometry::{Dim, Interval, Pose, PoseCell, PoseSpace};
///
/// struct Peak { at: f64, height: f64 }
/// impl Objective for Peak {
///     type Error = bnb_pose::Error;
///     fn score(&self, p: &Pose) -> bnb_pose::Result<f64> {
///         Ok(self.height - (p.depth - self.at).abs())
///     }
///     fn bound(&self, c: &PoseCell) -> bnb_pose::Result<f64> {
///         let d = c.get(Dim::Depth);
///         Ok(self.height - (self.at.clamp(d.lo(), d.hi()) - self.at).abs())
///     }
/// }
/// let (near, far) = (Peak { at: 6.0, height: 1.0 }, Peak { at: 15.0, height: 2.0 });
/// let models: [(&dyn Objective<Error = bnb_pose::Error>, Option<PoseCell>); 2] =
///     [(&near, None), (&far, None)];
/// let (sol, _) = search_models(&models, &PoseSpace::default(), &SearchParams::default())?;
/// assert_eq!(sol.model, 1);
/// assert!(sol.cell.get(Dim::Depth).contains(15.0));
/// # Ok::<(), bnb_pose::Error>(())
/// ```
///
/// # Errors
/// As [`search`]; [`Error::InvalidParams`] for no models,
/// [`Error::EmptyRestriction`] when every model's restriction is empty.
pub fn search_models<O: Objective + ?Sized>(
    models: &[(&O, Option<PoseCell>)],
    space: &PoseSpace,
    params: &SearchParams,
) -> Result<(Solution, SearchInfo), O::Error> {
    let start = Instant::now();
    if params.batch == 0 {
        return Err(
            Error::InvalidParams { what: "batch", message: "must be at least 1".into() }.into()
        );
    }
    if params.dive_every == Some(0) {
        return Err(Error::InvalidParams {
            what: "dive_every",
            message: "must be at least 1 expansion (or none)".into(),
        }
        .into());
    }
    if models.is_empty() || models.len() > u32::MAX as usize {
        return Err(Error::InvalidParams {
            what: "models",
            message: format!("{} (at least 1)", models.len()),
        }
        .into());
    }
    // Each model's root; a model whose restriction leaves nothing keeps its
    // index (and a placeholder cell that is never decoded) but is not
    // queued.
    let mut roots = Vec::with_capacity(models.len());
    let mut active = Vec::with_capacity(models.len());
    let mut empty = None;
    for &(objective, own) in models {
        let mut cell = Some(space.root());
        for r in [params.restrict, own].into_iter().flatten() {
            cell = cell.and_then(|c| c.intersect(&r));
            if cell.is_none() && empty.is_none() {
                empty = Some(r);
            }
        }
        active.push(cell.is_some());
        roots.push(Root { objective, cell: cell.unwrap_or_else(|| space.root()) });
    }
    if !active.contains(&true) {
        let r = empty.expect("an empty root comes from a restriction");
        return Err(Error::EmptyRestriction { restrict: Box::new(r) }.into());
    }
    let mut info = SearchInfo {
        expanded: 0,
        bounds_evaluated: 0,
        scores_evaluated: 0,
        leaves_resolved: 0,
        dives: 0,
        pruned: 0,
        queue_peak: 0,
        queued_cell_bytes: std::mem::size_of::<Entry>(),
        gap: 0.0,
        elapsed: Duration::ZERO,
        stop: StopReason::Optimal,
        bound_violations: 0,
        first_violation: None,
    };
    let mut first_best: Option<Best> = None;
    let mut heap = BinaryHeap::new();
    for (m, r) in roots.iter().enumerate().filter(|(m, _)| active[*m]) {
        let mode = Mode::New { lazy: params.lazy_leaves };
        let first = evaluate(r.objective, space, m as u32, CellCode::ROOT, r.cell, mode)?;
        info.bounds_evaluated += 1;
        info.scores_evaluated += u64::from(!first.pending);
        check_violation(&first, params, &mut info)?;
        if first_best.as_ref().is_none_or(|b| first.score > b.score) {
            first_best = Some(Best { score: first.score, pose: first.centre, model: m as u32 });
        }
        heap.push(first.entry());
    }
    let mut best = first_best.expect("a model is searched");
    let mut next_dive = params.dive_every.unwrap_or(0);
    info.queue_peak = heap.len();

    let mut batch: Vec<Work> = Vec::with_capacity(params.batch);
    let finish = |top: Option<(PoseCell, f64, u32)>,
                  stop: StopReason,
                  info: &mut SearchInfo,
                  (pose, score, pose_model): (Pose, f64, u32)| {
        let (cell, bound, model) = top.unwrap_or((PoseCell::from_pose(&pose), score, pose_model));
        info.stop = stop;
        info.gap = bound - score;
        info.elapsed = start.elapsed();
        let (model, pose_model) = (model as usize, pose_model as usize);
        (Solution { cell, cell_bound: bound, pose, score, model, pose_model }, *info)
    };
    let decode = |e: &Entry| e.code.decode(&roots[e.model as usize].cell);
    loop {
        let best_now = (best.pose, best.score, best.model);
        let Some(&top) = heap.peek() else {
            return Ok(finish(None, StopReason::Exhausted, &mut info, best_now));
        };
        let stop = if params.stop_above.is_some_and(|t| best.score > t) {
            Some(StopReason::Target)
        } else if params.max_expansions.is_some_and(|m| info.expanded >= m) {
            Some(StopReason::NodeBudget)
        } else if params.time_budget.is_some_and(|t| start.elapsed() >= t) {
            Some(StopReason::TimeBudget)
        } else {
            None
        };
        let top_cell = decode(&top);
        let top_is_leaf = !can_split(space, &top_cell, &top.code);
        let top_at = Some((top_cell, top.bound, top.model));
        if let Some(stop) = stop {
            return Ok(finish(top_at, stop, &mut info, best_now));
        }
        if top_is_leaf && !top.pending {
            return Ok(finish(top_at, StopReason::Optimal, &mut info, best_now));
        }
        // Take up to `batch` cells from the top: cells to split and
        // pending leaves to value, up to the first valued leaf.
        batch.clear();
        let mut splits = 0u64;
        while batch.len() < params.batch {
            let Some(&e) = heap.peek() else { break };
            let work = if e.pending {
                Work::Resolve(e.model, e.code, e.bound)
            } else if can_split(space, &decode(&e), &e.code) {
                splits += 1;
                Work::Split(e.model, e.code)
            } else {
                break;
            };
            heap.pop();
            batch.push(work);
            if let Some(m) = params.max_expansions {
                if info.expanded + splits >= m {
                    break;
                }
            }
        }
        let results = expand_all(&roots, space, &batch, params.lazy_leaves)?;
        for (work, evaluated) in batch.iter().zip(results) {
            for child in evaluated {
                let child = take(work, child, params, &mut info, &mut best)?;
                queue(child, params, &mut info, best.score, &mut heap);
            }
            count(work, &mut info);
        }
        info.queue_peak = info.queue_peak.max(heap.len());
        if let Some(every) = params.dive_every {
            if info.expanded >= next_dive {
                dive(&roots, space, params, &mut info, &mut best, &mut heap)?;
                next_dive = info.expanded + every;
                info.queue_peak = info.queue_peak.max(heap.len());
            }
        }
    }
}

/// The incumbent: the best centre scored so far, and its model.
struct Best {
    score: f64,
    pose: Pose,
    model: u32,
}

/// Counts a finished piece of work.
fn count(work: &Work, info: &mut SearchInfo) {
    match work {
        Work::Split(..) => info.expanded += 1,
        Work::Resolve(..) => info.leaves_resolved += 1,
    }
}

/// Checks and counts a cell the work made, and keeps its centre if it is
/// the best so far; returns it for queueing.
fn take(
    work: &Work,
    child: Evaluated,
    params: &SearchParams,
    info: &mut SearchInfo,
    best: &mut Best,
) -> Result<Evaluated> {
    match *work {
        Work::Split(..) => info.bounds_evaluated += 1,
        // A leaf's value must not exceed the bound it was queued with
        // (else a leaf ranked below it might be worth more).
        Work::Resolve(.., queued) => {
            check_violation(&Evaluated { bound: queued, ..child }, params, info)?
        }
    }
    info.scores_evaluated += u64::from(!child.pending);
    check_violation(&child, params, info)?;
    if child.score > best.score {
        *best = Best { score: child.score, pose: child.centre, model: child.model };
    }
    Ok(child)
}

/// Queues a cell, or drops it when it cannot beat the best score.
fn queue(
    child: Evaluated,
    params: &SearchParams,
    info: &mut SearchInfo,
    best_score: f64,
    heap: &mut BinaryHeap<Entry>,
) {
    if params.prune && child.bound < best_score {
        info.pruned += 1;
    } else {
        heap.push(child.entry());
    }
}

/// One dive ([`SearchParams::dive_every`]): from the top of the queue down
/// to a leaf, queueing every other child on the way, then the leaf valued
/// and queued. Stops early at the node budget (the cell reached goes back
/// into the queue) or when the followed cell is pruned.
fn dive<O: Objective + ?Sized>(
    roots: &[Root<'_, O>],
    space: &PoseSpace,
    params: &SearchParams,
    info: &mut SearchInfo,
    best: &mut Best,
    heap: &mut BinaryHeap<Entry>,
) -> Result<(), O::Error> {
    let Some(mut at) = heap.pop() else { return Ok(()) };
    info.dives += 1;
    loop {
        let cell = at.code.decode(&roots[at.model as usize].cell);
        let work = if at.pending {
            Work::Resolve(at.model, at.code, at.bound)
        } else if can_split(space, &cell, &at.code)
            && params.max_expansions.is_none_or(|m| info.expanded < m)
        {
            Work::Split(at.model, at.code)
        } else {
            // A valued leaf, or out of budget: back where it was.
            heap.push(at);
            return Ok(());
        };
        let mut made = expand_all(roots, space, &[work], params.lazy_leaves)?
            .pop()
            .expect("one result per piece of work");
        count(&work, info);
        if let Work::Resolve(..) = work {
            let leaf = made.pop().expect("a resolved leaf");
            let leaf = take(&work, leaf, params, info, best)?;
            queue(leaf, params, info, best.score, heap);
            return Ok(());
        }
        let (b, a) = (made.pop().expect("two halves"), made.pop().expect("two halves"));
        let (a, b) = (take(&work, a, params, info, best)?, take(&work, b, params, info, best)?);
        // Follow the larger bound, then the larger centre score, then `a`.
        let b_first = b.bound.total_cmp(&a.bound).then(b.score.total_cmp(&a.score)).is_gt();
        let (follow, other) = if b_first { (b, a) } else { (a, b) };
        queue(other, params, info, best.score, heap);
        if params.prune && follow.bound < best.score {
            info.pruned += 1;
            return Ok(());
        }
        at = follow.entry();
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
