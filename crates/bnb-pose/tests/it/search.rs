//! Branch and bound against the exhaustive oracle, and the search options.

use crate::toys::{circ, space_1d, space_6d, Bumps1d, Coupled, Lipschitz, Rng, Separable, Unsound};
use bnb_pose::{
    exhaustive, search, AzimuthLoss, CellValue, Error, Objective, SearchInfo, SearchParams,
    Solution, StopReason, WeightedSum,
};
use geometry::{Dim, Interval, PoseSpace};
use std::f64::consts::{PI, TAU};

fn strict() -> SearchParams {
    SearchParams { fail_on_unsound_bound: true, ..SearchParams::default() }
}

/// Runs the search and checks it against the exhaustive oracle.
fn agree(
    obj: &dyn Objective<Error = Error>,
    space: &PoseSpace,
    params: &SearchParams,
    what: &str,
) -> (Solution, SearchInfo) {
    let (sol, info) = search(obj, space, params).unwrap();
    let ex = exhaustive(obj, space, 1 << 20).unwrap();
    assert_eq!(info.stop, StopReason::Optimal, "{what}");
    assert_eq!(sol.cell, ex.cell, "{what}: B&B leaf differs from the exhaustive leaf");
    assert_eq!(sol.cell_bound, ex.bound, "{what}");
    assert!(sol.score <= ex.bound, "{what}: a score above the best leaf bound");
    assert!(info.gap >= 0.0, "{what}: negative gap {}", info.gap);
    assert_eq!(ex.bound_violations, 0, "{what}");
    (sol, info)
}

#[test]
fn one_dimensional_multimodal_equals_exhaustive() {
    let space = space_1d();
    for seed in 1..=200u64 {
        let obj = Bumps1d::random(&mut Rng(seed));
        let (sol, info) = agree(&obj, &space, &strict(), &format!("1-D seed {seed}"));
        // The bound is exact, so the leaf holds the global maximum.
        let ex = exhaustive(&obj, &space, 1 << 20).unwrap();
        assert!(sol.score >= ex.score - 1e-12, "seed {seed}");
        assert!(info.expanded < space.leaf_count(), "seed {seed}: no pruning at all");
    }
}

#[test]
fn separable_six_d_equals_exhaustive() {
    let space = space_6d();
    for seed in 1..=60u64 {
        let obj = Separable::random(&mut Rng(seed), &space);
        agree(&obj, &space, &strict(), &format!("separable seed {seed}"));
        let batched = SearchParams { batch: 5, ..strict() };
        agree(&obj, &space, &batched, &format!("separable seed {seed}, batch 5"));
    }
}

#[test]
fn coupled_six_d_equals_exhaustive() {
    let space = space_6d();
    for seed in 1..=60u64 {
        let obj = Coupled::random(&mut Rng(1000 + seed), &space);
        agree(&obj, &space, &strict(), &format!("coupled seed {seed}"));
        let unpruned = SearchParams { prune: false, ..strict() };
        agree(&obj, &space, &unpruned, &format!("coupled seed {seed}, no pruning"));
    }
}

#[test]
fn same_result_on_one_thread_or_many() {
    let space = space_6d();
    for seed in 1..=10u64 {
        let obj = Coupled::random(&mut Rng(77 + seed), &space);
        for batch in [1, 3, 8] {
            let params = SearchParams { batch, ..strict() };
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| search(&obj, &space, &params).unwrap())
            };
            let (s1, i1) = run(1);
            for t in [2, 4] {
                let (s, mut i) = run(t);
                assert_eq!(s, s1, "seed {seed} batch {batch} threads {t}");
                i.elapsed = i1.elapsed;
                assert_eq!(i, i1, "seed {seed} batch {batch} threads {t}");
            }
        }
        let e1 = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let a = e1.install(|| exhaustive(&obj, &space, 1 << 20).unwrap());
        let e3 = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let b = e3.install(|| exhaustive(&obj, &space, 1 << 20).unwrap());
        assert_eq!(a, b, "exhaustive, seed {seed}");
    }
}

#[test]
fn unsound_bounds_are_detected() {
    let space = space_6d();
    let obj = Unsound(Separable::random(&mut Rng(5), &space));
    match search(&obj, &space, &strict()) {
        Err(Error::UnsoundBound { score, bound, .. }) => assert!(score > bound),
        other => panic!("expected an unsound-bound error, got {other:?}"),
    }
    let lenient = SearchParams { fail_on_unsound_bound: false, ..SearchParams::default() };
    let (_, info) = search(&obj, &space, &lenient).unwrap();
    assert!(info.bound_violations > 0);
    let v = info.first_violation.unwrap();
    assert!(v.score > v.bound && v.cell.get(Dim::Azimuth).lo() >= 0.0);
    assert!(exhaustive(&obj, &space, 1 << 20).unwrap().bound_violations > 0);
}

#[test]
fn budgets_targets_and_restrictions() {
    let space = PoseSpace::default();
    let obj = Lipschitz { c: [0.3, 1.2, 0.0, 20.0, 0.1, -0.1], l: [1.0, 1.0, 1.0, 0.2, 3.0, 3.0] };
    let p = SearchParams { max_expansions: Some(25), ..strict() };
    let (sol, info) = search(&obj, &space, &p).unwrap();
    assert_eq!(info.stop, StopReason::NodeBudget);
    assert!(info.budget_hit());
    assert_eq!(info.expanded, 25);
    assert!(sol.cell_bound >= sol.score);

    let p = SearchParams { max_expansions: Some(7), batch: 4, ..strict() };
    let (_, info) = search(&obj, &space, &p).unwrap();
    assert_eq!(info.expanded, 7, "the batch is cut at the budget");

    // The refinement rule: stop as soon as a centre beats the target.
    let target = -0.5;
    let p = SearchParams { stop_above: Some(target), ..strict() };
    let (sol, info) = search(&obj, &space, &p).unwrap();
    assert_eq!(info.stop, StopReason::Target);
    assert!(sol.score > target);
    let (full, full_info) = search(&obj, &space, &strict()).unwrap();
    assert!(info.expanded < full_info.expanded);
    assert!(full.score >= sol.score);

    // A box prior on depth and u.
    let restrict = space
        .root()
        .with(Dim::Depth, Interval::new(30.0, 40.0).unwrap())
        .with(Dim::U, Interval::new(-0.2, 0.0).unwrap());
    let p = SearchParams { restrict: Some(restrict), ..strict() };
    let (sol, _) = search(&obj, &space, &p).unwrap();
    assert!(restrict.contains_cell(&sol.cell) && restrict.contains(&sol.pose));
    assert!((sol.pose.depth - 30.0).abs() < 1.5, "nearest feasible depth to 20 m is 30 m");

    let outside = space.root().with(Dim::Depth, Interval::new(60.0, 70.0).unwrap());
    let p = SearchParams { restrict: Some(outside), ..strict() };
    assert!(matches!(search(&obj, &space, &p), Err(Error::EmptyRestriction { .. })));
    let p = SearchParams { batch: 0, ..strict() };
    assert!(matches!(search(&obj, &space, &p), Err(Error::InvalidParams { .. })));
    let p = SearchParams { dive_every: Some(0), ..strict() };
    assert!(matches!(
        search(&obj, &space, &p),
        Err(Error::InvalidParams { what: "dive_every", .. })
    ));
    assert!(matches!(exhaustive(&obj, &space, 1000), Err(Error::TooManyLeaves { .. })));
}

#[test]
fn nan_objectives_are_errors() {
    struct Nan;
    impl Objective for Nan {
        type Error = Error;
        fn score(&self, _: &geometry::Pose) -> bnb_pose::Result<f64> {
            Ok(f64::NAN)
        }
        fn bound(&self, _: &geometry::PoseCell) -> bnb_pose::Result<f64> {
            Ok(1.0)
        }
    }
    let r = search(&Nan, &space_1d(), &strict());
    assert!(matches!(r, Err(Error::NotANumber { what: "score", .. })), "{r:?}");
    assert!(matches!(exhaustive(&Nan, &space_1d(), 1 << 20), Err(Error::NotANumber { .. })));
}

#[test]
fn azimuth_loss_bound_is_exact() {
    let mut rng = Rng(3);
    for _ in 0..2000 {
        let target = rng.range(-PI, PI);
        let loss = AzimuthLoss { target };
        let lo = rng.range(-PI, PI);
        let w = rng.range(0.0, 1.5) * rng.f64();
        let cell = space_1d().root().with(Dim::Azimuth, Interval::new(lo, lo + w).unwrap());
        let b = loss.bound(&cell).unwrap();
        assert_eq!(b, loss.max_over(&cell));
        let mut max = 0.0f64;
        for k in 0..=2000 {
            let a = lo + w * k as f64 / 2000.0;
            let l = loss.loss(a);
            assert!(l <= b + 1e-12, "loss {l} above bound {b}");
            assert!((l - circ(a, target) / TAU).abs() < 1e-12);
            max = max.max(l);
        }
        assert!(b - max <= w / TAU / 2000.0 + 1e-12, "bound {b} not exact (sampled max {max})");
    }
    let loss = AzimuthLoss { target: 0.0 };
    assert_eq!(loss.max_over(&space_1d().root()), 0.5);
    assert!((loss.loss(PI / 2.0) - 0.25).abs() < 1e-15);
}

#[test]
fn loss_augmented_sum_equals_exhaustive() {
    let space = space_6d();
    for seed in 1..=20u64 {
        let mut rng = Rng(500 + seed);
        let a = Separable::random(&mut rng, &space);
        let b = Coupled::random(&mut rng, &space);
        let loss = AzimuthLoss { target: rng.range(-PI, PI) };
        let sum = WeightedSum::new()
            .with(0.7, &a)
            .unwrap()
            .with(0.2, &b)
            .unwrap()
            .with(1.0, &loss)
            .unwrap();
        assert_eq!(sum.len(), 3);
        agree(&sum, &space, &strict(), &format!("weighted sum seed {seed}"));
    }
    let a = Separable::random(&mut Rng(1), &space);
    assert!(matches!(WeightedSum::new().with(-1.0, &a), Err(Error::BadWeight { term: 0, .. })));
    assert!(matches!(WeightedSum::new().with(f64::NAN, &a), Err(Error::BadWeight { .. })));
}

/// An objective that scores only the leaves (the centre value is −∞
/// elsewhere) finds the same leaf as exhaustive search, and its best pose is
/// a leaf centre. The search tells the objective which cells are leaves.
#[test]
fn scoring_only_the_leaves_finds_the_same_leaf() {
    let leaves_only = |o: &Coupled, c: &geometry::PoseCell, leaf: bool| {
        let score = if leaf { o.s(&c.centre()) } else { f64::NEG_INFINITY };
        CellValue { bound: o.b(c), score }
    };
    let space = space_6d();
    for seed in 1..=30u64 {
        let obj = Valued(Coupled::random(&mut Rng(seed), &space), leaves_only);
        let (sol, _) = agree(&obj, &space, &strict(), &format!("leaves only, seed {seed}"));
        assert!(space.split_dim(&sol.cell).is_none());
        assert!(sol.score.is_finite(), "seed {seed}: the best pose is a scored leaf centre");
    }
}

/// An objective whose evaluation fails part-way through a search: the
/// search stops and returns that very error (not a bound of ±∞), for batch
/// 1 and for parallel batches, and so does the exhaustive oracle.
#[test]
fn an_objective_error_stops_the_search_with_that_error() {
    #[derive(Debug, PartialEq)]
    enum ToyError {
        Search(Error),
        Broken { width: f64 },
    }
    impl From<Error> for ToyError {
        fn from(e: Error) -> Self {
            ToyError::Search(e)
        }
    }
    /// `Coupled`, but its bound fails on cells at most a quarter turn wide
    /// in azimuth — met only after a few splits.
    struct Failing(Coupled);
    impl Objective for Failing {
        type Error = ToyError;
        fn score(&self, p: &geometry::Pose) -> Result<f64, ToyError> {
            Ok(self.0.s(p))
        }
        fn bound(&self, c: &geometry::PoseCell) -> Result<f64, ToyError> {
            let a = c.get(Dim::Azimuth);
            if a.width() <= std::f64::consts::FRAC_PI_2 + 1e-12 {
                return Err(ToyError::Broken { width: a.width() });
            }
            Ok(self.0.b(c))
        }
    }
    let space = space_6d();
    let obj = Failing(Coupled::random(&mut Rng(7), &space));
    for batch in [1, 4] {
        let p = SearchParams { batch, prune: false, ..strict() };
        match search(&obj, &space, &p) {
            Err(ToyError::Broken { width }) => assert!(width < 2.0),
            other => panic!("batch {batch}: expected the objective's error, got {other:?}"),
        }
    }
    assert!(matches!(exhaustive(&obj, &space, 1 << 22), Err(ToyError::Broken { .. })));
    // The search's own errors arrive converted into the objective's type.
    let p = SearchParams { batch: 0, ..strict() };
    assert!(matches!(search(&obj, &space, &p), Err(ToyError::Search(Error::InvalidParams { .. }))));
}

#[test]
fn a_mixture_of_models_equals_exhaustive_over_models_and_leaves() {
    use bnb_pose::{exhaustive_models, search_models};
    let space = space_6d();
    for seed in 1..=30u64 {
        let mut rng = Rng(5000 + seed);
        let k = 2 + (seed % 3) as usize;
        let objs: Vec<Coupled> = (0..k).map(|_| Coupled::random(&mut rng, &space)).collect();
        let dyns: Vec<&dyn Objective<Error = Error>> =
            objs.iter().map(|o| o as &dyn Objective<Error = Error>).collect();
        let models: Vec<_> = dyns.iter().map(|&o| (o, None)).collect();
        let ex = exhaustive_models(&dyns, &space, 1 << 22).unwrap();
        assert_eq!(ex.leaves, space.leaf_count() * k as u64);
        for params in [strict(), SearchParams { batch: 4, ..strict() }] {
            let (sol, info) = search_models(&models, &space, &params).unwrap();
            let what = format!("seed {seed}, {k} models, batch {}", params.batch);
            assert_eq!(info.stop, StopReason::Optimal, "{what}");
            assert_eq!((sol.model, sol.cell), (ex.model, ex.cell), "{what}: (model, leaf)");
            assert_eq!(sol.cell_bound, ex.bound, "{what}");
            // The model found is the best model's own search's answer.
            let (alone, _) = search(dyns[sol.model], &space, &params).unwrap();
            assert_eq!((alone.cell, alone.cell_bound), (sol.cell, sol.cell_bound), "{what}");
            // And no other model's own best leaf is worth more.
            for (m, o) in dyns.iter().enumerate() {
                let (other, _) = search(*o, &space, &params).unwrap();
                assert!(
                    other.cell_bound < sol.cell_bound
                        || (other.cell_bound == sol.cell_bound && m >= sol.model),
                    "{what}: model {m} has a better leaf"
                );
            }
        }
    }
}

#[test]
fn a_mixture_skips_models_whose_restriction_is_empty() {
    use bnb_pose::search_models;
    let space = space_6d();
    let (a, b) = (Separable::random(&mut Rng(77), &space), Separable::random(&mut Rng(78), &space));
    let root = space.root();
    // A depth range outside the space: model 0 cannot be searched.
    let off = root.with(Dim::Depth, Interval::new(100.0, 120.0).unwrap());
    let models: [(&dyn Objective<Error = Error>, _); 2] = [(&a, Some(off)), (&b, None)];
    let (sol, _) = search_models(&models, &space, &strict()).unwrap();
    assert_eq!((sol.model, sol.pose_model), (1, 1));
    let (alone, _) = search(&b, &space, &strict()).unwrap();
    assert_eq!(sol.cell, alone.cell);
    let none: [(&dyn Objective<Error = Error>, _); 1] = [(&a, Some(off))];
    assert!(matches!(search_models(&none, &space, &strict()), Err(Error::EmptyRestriction { .. })));
    let empty: [(&dyn Objective<Error = Error>, Option<geometry::PoseCell>); 0] = [];
    assert!(matches!(search_models(&empty, &space, &strict()), Err(Error::InvalidParams { .. })));
}

/// `Coupled` with its own [`Objective::evaluate`]: what the search records
/// for a cell, given whether it is a leaf.
struct Valued<F>(Coupled, F);

impl<F: Fn(&Coupled, &geometry::PoseCell, bool) -> CellValue + Sync> Objective for Valued<F> {
    type Error = Error;
    fn score(&self, p: &geometry::Pose) -> bnb_pose::Result<f64> {
        Ok(self.0.s(p))
    }
    fn bound(&self, c: &geometry::PoseCell) -> bnb_pose::Result<f64> {
        Ok(self.0.b(c))
    }
    fn evaluate(&self, c: &geometry::PoseCell, leaf: bool) -> bnb_pose::Result<CellValue> {
        Ok((self.1)(&self.0, c, leaf))
    }
}

/// Leaves worth their centre's score (below their bound), as an exact-leaf
/// pose search values them; larger cells' centres are not scored (they are
/// not grid poses).
fn leaf_scored(o: &Coupled, c: &geometry::PoseCell, leaf: bool) -> CellValue {
    if leaf {
        let s = o.s(&c.centre());
        return CellValue { bound: s, score: s };
    }
    CellValue { bound: o.b(c), score: f64::NEG_INFINITY }
}

/// Lazy leaves: the same leaf as exhaustive search over the leaf values
/// and as the eager search, with fewer leaves valued, for batches of 1 and
/// 4, on one thread or several; over a mixture of models too.
#[test]
fn lazy_leaves_find_the_leaf_of_largest_value() {
    use bnb_pose::{exhaustive_models, search_models};
    let space = space_6d();
    for seed in 1..=40u64 {
        let obj = Valued(Coupled::random(&mut Rng(9000 + seed), &space), leaf_scored);
        for batch in [1, 4] {
            let eager = SearchParams { batch, ..strict() };
            let lazy = SearchParams { lazy_leaves: true, ..eager.clone() };
            let what = format!("seed {seed}, batch {batch}");
            let (e, ei) = agree(&obj, &space, &eager, &format!("{what}, eager"));
            let (l, li) = agree(&obj, &space, &lazy, &format!("{what}, lazy"));
            assert_eq!((l.cell, l.cell_bound), (e.cell, e.cell_bound), "{what}");
            assert_eq!(ei.leaves_resolved, 0, "{what}");
            assert!(li.leaves_resolved >= 1, "{what}: the answer is a valued leaf");
            // Every leaf made was valued by the eager search; the lazy one
            // valued only those that reached the top.
            assert!(
                li.scores_evaluated < ei.scores_evaluated,
                "{what}: lazy {} vs eager {} values",
                li.scores_evaluated,
                ei.scores_evaluated
            );
            let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
            let (l3, mut i3) = pool.install(|| search(&obj, &space, &lazy).unwrap());
            i3.elapsed = li.elapsed;
            assert_eq!((l3, i3), (l, li), "{what}: threads");
        }
    }
    // Over models: the (model, leaf) of largest value.
    let objs: Vec<_> =
        (0..3).map(|k| Valued(Coupled::random(&mut Rng(9500 + k), &space), leaf_scored)).collect();
    let dyns: Vec<&dyn Objective<Error = Error>> =
        objs.iter().map(|o| o as &dyn Objective<Error = Error>).collect();
    let models: Vec<_> = dyns.iter().map(|&o| (o, None)).collect();
    let ex = exhaustive_models(&dyns, &space, 1 << 22).unwrap();
    let lazy = SearchParams { lazy_leaves: true, batch: 4, ..strict() };
    let (sol, info) = search_models(&models, &space, &lazy).unwrap();
    assert_eq!(info.stop, StopReason::Optimal);
    assert_eq!((sol.model, sol.cell, sol.cell_bound), (ex.model, ex.cell, ex.bound));
}

/// A leaf value above the bound the leaf was queued with is an unsound
/// bound, found when the leaf is valued.
#[test]
fn lazy_leaves_catch_a_leaf_value_above_its_bound() {
    let over = |o: &Coupled, c: &geometry::PoseCell, leaf: bool| {
        let b = o.b(c) + if leaf { 1.0 } else { 0.0 };
        CellValue { bound: b, score: if leaf { b } else { o.s(&c.centre()) } }
    };
    let space = space_6d();
    let obj = Valued(Coupled::random(&mut Rng(3), &space), over);
    let lazy = SearchParams { lazy_leaves: true, ..strict() };
    assert!(matches!(search(&obj, &space, &lazy), Err(Error::UnsoundBound { .. })));
}

/// Leaves worth their centre's score, bounded over the box of the leaves'
/// centres ([`Objective::evaluate_with_centres`]).
struct CentreBounded(Coupled);

impl Objective for CentreBounded {
    type Error = Error;
    fn score(&self, p: &geometry::Pose) -> bnb_pose::Result<f64> {
        Ok(self.0.s(p))
    }
    fn bound(&self, c: &geometry::PoseCell) -> bnb_pose::Result<f64> {
        Ok(self.0.b(c))
    }
    fn evaluate(&self, c: &geometry::PoseCell, leaf: bool) -> bnb_pose::Result<CellValue> {
        Ok(leaf_scored(&self.0, c, leaf))
    }
    fn evaluate_with_centres(
        &self,
        c: &geometry::PoseCell,
        centres: &geometry::PoseCell,
        leaf: bool,
    ) -> bnb_pose::Result<CellValue> {
        Ok(leaf_scored(&self.0, if leaf { c } else { centres }, leaf))
    }
    fn bound_with_centres(
        &self,
        _: &geometry::PoseCell,
        centres: &geometry::PoseCell,
    ) -> bnb_pose::Result<f64> {
        Ok(self.0.b(centres))
    }
}

/// Bounding cells over their leaves' centres only: every leaf centre lies
/// in the box (`PoseSpace::centre_hull`), so the search finds the leaf of
/// largest value that exhaustive search finds, eagerly and lazily, on 1
/// and 3 threads, with fewer cells than whole-cell bounds.
#[test]
fn bounds_over_the_leaves_centres_keep_the_best_leaf() {
    let space = space_6d();
    let (mut fewer, mut runs) = (0, 0);
    for seed in 1..=40u64 {
        let whole = Valued(Coupled::random(&mut Rng(9000 + seed), &space), leaf_scored);
        let centred = CentreBounded(Coupled::random(&mut Rng(9000 + seed), &space));
        for lazy_leaves in [false, true] {
            let p = SearchParams { lazy_leaves, batch: 2, ..strict() };
            let what = format!("seed {seed}, lazy {lazy_leaves}");
            let (w, wi) = agree(&whole, &space, &p, &format!("{what}, whole cells"));
            let (c, ci) = agree(&centred, &space, &p, &format!("{what}, centres"));
            assert_eq!((c.cell, c.cell_bound), (w.cell, w.cell_bound), "{what}");
            runs += 1;
            fewer += usize::from(ci.expanded < wi.expanded);
            assert!(ci.expanded <= wi.expanded, "{what}: {} > {}", ci.expanded, wi.expanded);
            let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
            let (c3, mut i3) = pool.install(|| search(&centred, &space, &p).unwrap());
            i3.elapsed = ci.elapsed;
            assert_eq!((c3, i3), (c, ci), "{what}: threads");
        }
    }
    assert!(fewer * 2 >= runs, "fewer cells in only {fewer} of {runs} searches");
}

/// The box of a cell's leaf centres holds the centre of every leaf that
/// bisection reaches from it, and is the leaf's centre for a leaf.
#[test]
fn the_centre_hull_holds_every_leaf_centre() {
    let space = space_6d();
    let mut rng = Rng(44);
    for _ in 0..30 {
        // A random cell reached by bisection: a few random halvings.
        let mut cell = space.root();
        for _ in 0..(rng.range(0.0, 12.0) as usize) {
            let Some((_, a, b)) = space.bisect(&cell) else { break };
            cell = if rng.range(0.0, 1.0) < 0.5 { a } else { b };
        }
        let hull = space.centre_hull(&cell);
        let mut stack = vec![cell];
        let mut leaves = 0;
        while let Some(c) = stack.pop() {
            match space.bisect(&c) {
                Some((_, a, b)) if leaves + stack.len() < 4096 => stack.extend([a, b]),
                Some(_) => {}
                None => {
                    leaves += 1;
                    let p = c.centre();
                    for d in Dim::ALL {
                        let v = p.to_array()[d as usize];
                        assert!(hull.get(d).contains(v), "{d:?}: {v} outside {:?}", hull.get(d));
                    }
                }
            }
        }
        assert!(leaves > 0);
    }
}

/// Dives ([`SearchParams::dive_every`]) change the order, not the answer:
/// run to its end, the search with dives finds the leaf exhaustive search
/// finds (whole-cell and centre bounds, eager and lazy leaves, on 1 and 3
/// threads). Under a budget too small to reach a leaf best-first, dives
/// still value leaves, so the search has a best score to return, and the
/// budget holds.
#[test]
fn dives_keep_the_answer_and_reach_leaves_under_a_budget() {
    let space = space_6d();
    let (mut starved, mut runs) = (0, 0);
    for seed in 1..=10u64 {
        let whole = Valued(Coupled::random(&mut Rng(7000 + seed), &space), leaf_scored);
        let centred = CentreBounded(Coupled::random(&mut Rng(7000 + seed), &space));
        let objectives: [(&dyn Objective<Error = Error>, &str); 2] =
            [(&whole, "whole cells"), (&centred, "centres")];
        for (obj, name) in objectives {
            for lazy_leaves in [false, true] {
                let plain = SearchParams { lazy_leaves, batch: 2, ..strict() };
                let what = format!("seed {seed}, {name}, lazy {lazy_leaves}");
                let (p, _) = agree(obj, &space, &plain, &format!("{what}, no dives"));
                for every in [1, 7] {
                    let diving = SearchParams { dive_every: Some(every), ..plain.clone() };
                    let w = format!("{what}, a dive every {every}");
                    let (d, di) = agree(obj, &space, &diving, &w);
                    assert_eq!((d.cell, d.cell_bound), (p.cell, p.cell_bound), "{w}");
                    assert!(di.dives >= 1, "{w}: no dive");
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
                    let (d3, mut i3) = pool.install(|| search(obj, &space, &diving).unwrap());
                    i3.elapsed = di.elapsed;
                    assert_eq!((d3, i3), (d, di), "{w}: threads");
                }
                // A budget of 40 splits: best-first rarely reaches a leaf
                // (the space's leaves are 21 bisections deep); the first
                // dive, after 4 splits, does.
                let depth: u32 = space.leaf_depths().iter().sum();
                assert!(depth + 4 <= 40, "leaves {depth} deep");
                let budget = SearchParams { max_expansions: Some(40), ..plain.clone() };
                let (b, bi) = search(obj, &space, &budget).unwrap();
                let diving = SearchParams { dive_every: Some(4), ..budget.clone() };
                let (d, di) = search(obj, &space, &diving).unwrap();
                assert!(bi.expanded <= 40 && di.expanded <= 40, "{what}: over the budget");
                assert!(d.score.is_finite(), "{what}: the dive valued no leaf");
                runs += 1;
                starved += usize::from(!b.score.is_finite());
            }
        }
    }
    assert!(starved * 2 >= runs, "best-first reached a leaf in {} of {runs} runs", runs - starved);
}

/// Two searches' diagnostics as one (`SearchInfo::then`): counts and times
/// add, peaks and gaps take the larger, the first violation is kept, and
/// the stop is a budget's when either search ended on one.
#[test]
fn two_searches_diagnostics_combine() {
    let space = space_6d();
    let obj = Coupled::random(&mut Rng(41), &space);
    let (_, done) = search(&obj, &space, &strict()).unwrap();
    let budget = SearchParams { max_expansions: Some(5), ..strict() };
    let (_, cut) = search(&obj, &space, &budget).unwrap();
    assert_eq!((done.stop, cut.stop), (StopReason::Optimal, StopReason::NodeBudget));
    for (a, b) in [(done, cut), (cut, done)] {
        let c = a.then(&b);
        assert_eq!(c.expanded, a.expanded + b.expanded);
        assert_eq!(c.bounds_evaluated, a.bounds_evaluated + b.bounds_evaluated);
        assert_eq!(c.scores_evaluated, a.scores_evaluated + b.scores_evaluated);
        assert_eq!(c.pruned, a.pruned + b.pruned);
        assert_eq!(c.queue_peak, a.queue_peak.max(b.queue_peak));
        assert_eq!(c.gap, a.gap.max(b.gap));
        assert_eq!(c.elapsed, a.elapsed + b.elapsed);
        assert_eq!(c.stop, StopReason::NodeBudget);
        assert!(c.budget_hit());
    }
    assert_eq!(done.then(&done).stop, StopReason::Optimal);
    let mut timed = done;
    timed.stop = StopReason::TimeBudget;
    assert_eq!(done.then(&timed).stop, StopReason::TimeBudget);
    assert_eq!(timed.then(&cut).stop, StopReason::NodeBudget);
    assert_eq!(done.then(&done).first_violation, None);
}
