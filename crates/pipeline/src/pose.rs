//! Pose given a segmentation: the pose-dependent part of the energy as a
//! `bnb_pose::Objective` (its score is `−E` up to terms without the pose)
//! and its search.

use bnb_pose::{CellValue, Objective, SearchInfo, SearchParams};
use geometry::{Pose, PoseCell, PoseSpace};
use hog3d::MatchMap;
use serde::{Deserialize, Serialize};
use volume_bounds::{BoundKind, Mask, Segment};

use crate::energy::{Features, Scale, Weights};
use crate::error::{invalid, Result};
use crate::frame::Frame;
use crate::labels::SuperpixelLabels;
use crate::shape::CarModel3d;

/// How poses are searched.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseParams {
    /// Certified volume bounds (default) or the paper's recipe.
    pub paper_volume_bound: bool,
    /// Stop after this many cell expansions (`None`: to the optimal leaf).
    /// A budget per model: a search over a mixture of `K` models
    /// ([`best_pose_models`], [`search_pose_models`]) may expand `K` times
    /// as many cells in all, so that a mixture does not starve each model
    /// of the cells one model would get (\[DESIGN\]).
    pub max_expansions: Option<u64>,
    /// Cells expanded together (in parallel); the result does not depend
    /// on the thread count.
    pub batch: usize,
    /// Score only the leaf cells (the others' centres cost an alpha shape
    /// each and matter only for pruning and for a budgeted search's best
    /// pose). The optimal leaf is the same either way.
    pub score_leaves_only: bool,
    /// What a leaf cell is worth to the search.
    pub leaf_value: LeafValue,
    /// Search each azimuth sector and refine each sector's answer by local
    /// search on the exact score ([`best_pose_by_sectors`]; \[DESIGN\], not
    /// the paper's): used by [`search_pose`] and the joint inference.
    /// `None` (the default): one search, its leaf centre. On the model's
    /// own car it finds the azimuth far more often; on other cars it
    /// lowers the detection accuracy (docs/experiments.md).
    #[serde(default)]
    pub refine: Option<RefineParams>,
    /// Make a centre score above its cell's bound an error
    /// ([`bnb_pose::Error::UnsoundBound`]) instead of a count in the
    /// search's statistics. On in debug builds (every test's search), off
    /// in release builds, as [`bnb_pose::SearchParams`]'s default.
    #[serde(default = "debug_build")]
    pub fail_on_unsound_bound: bool,
    /// Value every leaf when it is made, even a costly one
    /// ([`LeafValue::is_costly`]; by default those are valued lazily, when
    /// they reach the top of the queue). For measuring what the lazy
    /// valuation saves.
    #[serde(default)]
    pub eager_leaves: bool,
    /// With [`LeafValue::CentreScore`], bound a cell over the box of its
    /// leaves' centres ([`geometry::PoseSpace::centre_hull`]) rather than
    /// over the whole cell: tighter, so a search run to its end expands
    /// fewer cells, but leaves are then bounded at their centre, nearly at
    /// their value, and a search stopped by its budget spends it on large
    /// cells and values few leaves (measured worse on the default `eval`,
    /// docs/experiments.md). Off by default (and then not written).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub centre_bounds: bool,
    /// Every this many expansions, dive from the best open cell to a leaf
    /// and value it ([`bnb_pose::SearchParams::dive_every`]; \[DESIGN\]):
    /// the same answer for a search run to its end, more leaves valued
    /// under a budget. `None` (the default, and then not written): never;
    /// `Some(0)` (say, written by hand into a model file): the search's
    /// [`bnb_pose::Error::InvalidParams`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dive_every: Option<u64>,
    /// How a search over a mixture of models ranks the models
    /// ([`MixtureSearch`]; the default, and then not written:
    /// [`MixtureSearch::Joint`]).
    #[serde(default, skip_serializing_if = "MixtureSearch::is_joint")]
    pub mixture_search: MixtureSearch,
}

/// How a pose search over a mixture of models ([`best_pose_models`], the
/// pose SSVM's oracle) decides between the models (\[DESIGN\]; the
/// paper has one model).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum MixtureSearch {
    /// One branch and bound over (model, cell): the leaf of largest leaf
    /// value over all models, the cells spent on the models whose bounds
    /// are highest (the default).
    #[default]
    Joint,
    /// A search per model, each with the whole budget of one model; the
    /// answers are compared by their exact scores. With leaves worth their
    /// bound the joint search compares the models' bounds, whose slack
    /// differs between models; this compares what they score. (Measured on
    /// the blueprint mixture it does not help Shape: docs/experiments.md.)
    PerModel,
}

impl MixtureSearch {
    /// Whether this is [`MixtureSearch::Joint`].
    pub fn is_joint(&self) -> bool {
        *self == MixtureSearch::Joint
    }
}

fn debug_build() -> bool {
    cfg!(debug_assertions)
}

/// The value branch and bound gives a leaf cell of the pose grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LeafValue {
    /// The paper's search (§6.2): a leaf is worth its bound, so the search
    /// stops at the first leaf it pops and returns that leaf's centre (the
    /// leaf of largest bound). Fast, and the reported score is re-computed
    /// exactly at the returned pose.
    Bound,
    /// A leaf is worth the exact score at its centre: the search returns the
    /// best leaf centre of the grid, what exhaustive search over the leaf
    /// centres would, at the price of expanding every cell whose bound
    /// exceeds that score.
    CentreScore,
    /// The shape term's bound over the leaf (the best match of every
    /// primitive within the leaf's reach: the HOG max-pooled at the grid's
    /// scale) plus the volume terms' exact value at the centre. Every
    /// ancestor's bound is at least this, so branch and bound returns the
    /// leaf of largest such value.
    PooledShape,
}

impl LeafValue {
    /// Whether valuing a leaf costs far more than bounding it (an exact
    /// volume term at the centre: an alpha shape): the search then values
    /// leaves lazily ([`bnb_pose::SearchParams::lazy_leaves`]), only those
    /// that reach the top of its queue.
    pub fn is_costly(self) -> bool {
        matches!(self, LeafValue::CentreScore | LeafValue::PooledShape)
    }
}

impl Default for PoseParams {
    fn default() -> Self {
        PoseParams {
            paper_volume_bound: false,
            max_expansions: Some(200_000),
            batch: 8,
            score_leaves_only: true,
            leaf_value: LeafValue::Bound,
            refine: None,
            fail_on_unsound_bound: debug_build(),
            eager_leaves: false,
            centre_bounds: false,
            dive_every: None,
            mixture_search: MixtureSearch::Joint,
        }
    }
}

/// What a car box's appearance says of the azimuth
/// ([`detector::ViewClassifier`]): `weight · ln p(sector | box)` added to the
/// pose score, with its sectors' maximum over a cell's azimuth range as the
/// bound (sound: a cell's poses lie in those sectors). \[DESIGN\], not the
/// paper's (docs/experiments.md); a frame without one
/// ([`crate::Frame::view`]) scores poses as the paper does.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewPrior {
    scores: Vec<f64>,
    probabilities: Vec<f64>,
}

impl ViewPrior {
    /// The prior of sector log-probabilities (sector `k` centred on
    /// `k·2π/K`, as [`detector::view_bin`]) at a weight.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for fewer than two sectors, a
    /// log-probability that is NaN or above 0, or a weight that is negative
    /// or not finite.
    pub fn new(log_probs: &[f64], weight: f64) -> Result<ViewPrior> {
        if log_probs.len() < 2 || log_probs.iter().any(|v| v.is_nan() || *v > 1e-9) {
            return Err(invalid("view log-probabilities", format!("{log_probs:?}")));
        }
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(invalid("view weight", format!("{weight} (need finite ≥ 0)")));
        }
        // A sector of probability 0 costs as much as a finite floor, so
        // the pose score stays finite.
        let scores = log_probs.iter().map(|&l| weight * l.max(-50.0)).collect();
        let probabilities = log_probs.iter().map(|&l| l.exp()).collect();
        Ok(ViewPrior { scores, probabilities })
    }

    /// The classifier's probability of each sector (sector `k` centred on
    /// `k·360°/K`), as given to [`ViewPrior::new`].
    pub fn probabilities(&self) -> &[f64] {
        &self.probabilities
    }

    /// The score of an azimuth (radians).
    pub fn score(&self, azimuth: f64) -> f64 {
        self.scores[detector::view_bin(azimuth, self.scores.len())]
    }

    /// The largest score over an azimuth range (a superset of the sectors it
    /// meets, so never below [`ViewPrior::score`] inside it).
    pub fn bound(&self, azimuth: geometry::Interval) -> f64 {
        let k = self.scores.len();
        let sector = std::f64::consts::TAU / k as f64;
        let t0 = (azimuth.lo() / sector + 0.5 - 1e-9).floor();
        let t1 = (azimuth.hi() / sector + 0.5 + 1e-9).floor();
        if !(t0.is_finite() && t1.is_finite()) || t1 - t0 >= k as f64 - 1.0 {
            return self.scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        }
        let (t0, t1) = (t0 as i64, t1 as i64);
        (t0..=t1)
            .map(|t| self.scores[t.rem_euclid(k as i64) as usize])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The segmentation the pose is scored against.
struct SegState {
    /// Car superpixels.
    labels: SuperpixelLabels,
    /// The matching map with background cells zeroed (bounds `f_seg`).
    masked: MatchMap,
    /// The volume model's view of the mask.
    segment: Segment,
}

/// `S(T) = w_shape·f(X, T)/M + w_in·|X ∩ π(T)|/|I| + w_out·|Xᶜ ∩ πᶜ(T)|/|I|`,
/// where `f` is `f_seg` for a given segmentation and `f_det` without one
/// (the No-Seg model; then only `w_shape` counts). Minimising `E(X, ·)` is maximising
/// `S`.
///
/// The search is over the leaves of the search's [`PoseSpace`] (the
/// paper's discrete pose grid; the search tells the objective which cells
/// are leaves): a leaf cell is worth its [`LeafValue`], every larger cell's
/// bound is the sound interval bound, so branch and bound returns the leaf
/// of largest value — what exhaustive search over the grid would.
pub struct PoseObjective<'a> {
    frame: &'a Frame,
    model: &'a CarModel3d,
    w: Weights,
    seg: Option<SegState>,
    kind: BoundKind,
    leaves_only: bool,
    leaf_value: LeafValue,
    /// Bound cells over their leaves' centres ([`PoseParams::centre_bounds`]).
    centre_bounds: bool,
    /// The shape bound's work that does not depend on a cell's `u`, `v`:
    /// this objective's own, or the frame's ([`PoseObjective::sharing`]).
    parts: std::sync::Arc<hog3d::BoundCache>,
}

impl<'a> PoseObjective<'a> {
    /// The objective for a superpixel labelling (`None`: No-Seg).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for negative weights or a
    /// labelling of the wrong length; the volume model's errors.
    pub fn new(
        frame: &'a Frame,
        model: &'a CarModel3d,
        w: &Weights,
        labels: Option<&SuperpixelLabels>,
        params: &PoseParams,
    ) -> Result<PoseObjective<'a>> {
        w.validate()?;
        let seg = match labels {
            None => None,
            Some(l) => {
                let pixels = frame.paint(l)?;
                let (wd, ht) = (frame.image.width(), frame.image.height());
                let masked = model.shape.masked_map(&frame.map, &pixels)?;
                let segment = Segment::new(Mask::from_bools(wd, ht, &pixels)?);
                Some(SegState { labels: l.clone(), masked, segment })
            }
        };
        let kind = if params.paper_volume_bound { BoundKind::Paper } else { BoundKind::Certified };
        Ok(PoseObjective {
            frame,
            model,
            w: *w,
            seg,
            kind,
            leaves_only: params.score_leaves_only,
            leaf_value: params.leaf_value,
            centre_bounds: params.centre_bounds && params.leaf_value == LeafValue::CentreScore,
            parts: Default::default(),
        })
    }

    /// The objective with the frame's parts cache ([`Frame::parts`])
    /// instead of its own, so that the searches of one image (the
    /// alternation's, its No-Seg start's) share their cells' parts. The
    /// values are the same to the bit; the frame keeps the parts as long as
    /// it lives, so this is for frames that live for one image's inference,
    /// not for the many frames a training holds.
    pub fn sharing(mut self) -> PoseObjective<'a> {
        self.parts = self.frame.parts.clone();
        self
    }

    fn scale(&self) -> Scale {
        Scale::new(self.frame, self.model.primitives())
    }

    /// The exact score `S(T)` at a pose.
    ///
    /// # Errors
    /// The shape and volume models' errors.
    pub fn score(&self, pose: &Pose) -> Result<f64> {
        let scale = self.scale();
        let view = self.frame.view_score(pose.azimuth);
        Ok(view
            + match &self.seg {
                None => {
                    let f = self.model.shape.f_det(&self.frame.map, pose);
                    self.w.dot(&Features::pose_score(&scale, f, 0.0, 0.0))
                }
                Some(s) => {
                    let f = self.model.shape.f_seg(
                        &self.frame.map,
                        pose,
                        self.frame.segmentation.labels(),
                        &s.labels,
                    )?;
                    let v = if self.uses_volume() {
                        self.model.volume.terms(&s.segment, pose)?
                    } else {
                        volume_bounds::VolumeTerms { inside: 0.0, outside: 0.0 }
                    };
                    self.w.dot(&Features::pose_score(&scale, f, v.inside, v.outside))
                }
            })
    }

    /// The box a cell's bound is taken over: its leaves' centres with
    /// [`PoseParams::centre_bounds`] (and exact leaves), else the cell.
    fn bounded_box<'c>(&self, cell: &'c PoseCell, centres: &'c PoseCell) -> &'c PoseCell {
        if self.centre_bounds {
            centres
        } else {
            cell
        }
    }

    fn uses_volume(&self) -> bool {
        self.w.volume_in > 0.0 || self.w.volume_out > 0.0
    }

    /// The sound interval bound of `S` over a cell.
    ///
    /// # Errors
    /// The volume model's errors.
    pub fn bound(&self, cell: &PoseCell) -> Result<f64> {
        let view = self.frame.view_bound(cell.get(geometry::Dim::Azimuth));
        Ok(view
            + self
                .shape_bound_plus(cell, |s| self.model.volume.bound(&s.segment, cell, self.kind))?)
    }

    /// The view prior at a leaf's centre: a leaf is worth it rather than
    /// its bound over the leaf, since the search returns the leaf's centre
    /// (a leaf across two sectors would otherwise carry the better sector's
    /// value to a centre in the other). Never above an ancestor's bound.
    fn view_at_centre(&self, cell: &PoseCell) -> f64 {
        self.frame.view_score(cell.get(geometry::Dim::Azimuth).mid())
    }

    /// What a leaf cell of the pose grid is worth ([`PoseParams::leaf_value`]).
    ///
    /// # Errors
    /// The shape and volume models' errors.
    pub fn leaf_value(&self, cell: &PoseCell) -> Result<f64> {
        match self.leaf_value {
            LeafValue::Bound => Ok(self.view_at_centre(cell)
                + self.shape_bound_plus(cell, |s| {
                    self.model.volume.bound(&s.segment, cell, self.kind)
                })?),
            LeafValue::CentreScore => self.score(&cell.centre()),
            LeafValue::PooledShape => Ok(self.view_at_centre(cell)
                + self.shape_bound_plus(cell, |s| {
                    self.model.volume.terms(&s.segment, &cell.centre())
                })?),
        }
    }

    /// `w_shape·B/M + w_in·V.inside/|I| + w_out·V.outside/|I|` (the view
    /// prior is the caller's) with `B` the shape
    /// term's interval bound over the cell and `V = volume(segmentation)`
    /// (the volume bound over the cell, or the exact terms at a pose).
    fn shape_bound_plus(
        &self,
        cell: &PoseCell,
        volume: impl Fn(&SegState) -> volume_bounds::Result<volume_bounds::VolumeTerms>,
    ) -> Result<f64> {
        let scale = self.scale();
        Ok(match &self.seg {
            None => {
                let b = self.model.shape.bound_det_cached(&self.frame.map, cell, &self.parts);
                self.w.dot(&Features::pose_score(&scale, b, 0.0, 0.0))
            }
            Some(s) => {
                let shape = if self.w.shape > 0.0 {
                    self.model.shape.bound_det_cached(&s.masked, cell, &self.parts)
                } else {
                    0.0
                };
                let v = if self.uses_volume() {
                    volume(s)?
                } else {
                    volume_bounds::VolumeTerms { inside: 0.0, outside: 0.0 }
                };
                self.w.dot(&Features::pose_score(&scale, shape, v.inside, v.outside))
            }
        })
    }
}

impl Objective for PoseObjective<'_> {
    type Error = crate::Error;

    fn score(&self, pose: &Pose) -> Result<f64> {
        PoseObjective::score(self, pose)
    }

    fn bound(&self, cell: &PoseCell) -> Result<f64> {
        PoseObjective::bound(self, cell)
    }

    /// A leaf is worth its leaf value (as bound and as centre value); a
    /// larger cell has its interval bound and, unless only leaves are
    /// scored, its centre's exact score.
    fn evaluate(&self, cell: &PoseCell, leaf: bool) -> Result<CellValue> {
        self.evaluate_with_centres(cell, cell, leaf)
    }

    /// With [`LeafValue::CentreScore`] a leaf is worth the exact score at
    /// its centre, so with [`PoseParams::centre_bounds`] a larger cell is
    /// bounded over the box of its leaves' centres only (half a leaf in from
    /// each side): a cell of two leaves along a parameter is bounded over
    /// the segment between their centres, not over both leaves. Otherwise
    /// over the whole cell.
    fn evaluate_with_centres(
        &self,
        cell: &PoseCell,
        centres: &PoseCell,
        leaf: bool,
    ) -> Result<CellValue> {
        if leaf {
            let v = self.leaf_value(cell)?;
            return Ok(CellValue { bound: v, score: v });
        }
        let bound = PoseObjective::bound(self, self.bounded_box(cell, centres))?;
        let score = if self.leaves_only { f64::NEG_INFINITY } else { self.score(&cell.centre())? };
        Ok(CellValue { bound, score })
    }

    fn bound_with_centres(&self, cell: &PoseCell, centres: &PoseCell) -> Result<f64> {
        PoseObjective::bound(self, self.bounded_box(cell, centres))
    }
}

/// The best pose by branch and bound over `space` (optionally restricted
/// and with the refinement target `stop_above`), with its exact score.
/// When the node budget stops the search, the pose is the better of the
/// best leaf seen and the leaf a greedy descent from the best open cell
/// reaches.
///
/// # Errors
/// The search's errors.
pub fn best_pose<O: Objective<Error = crate::Error> + ?Sized>(
    objective: &O,
    space: &PoseSpace,
    params: &PoseParams,
    restrict: Option<PoseCell>,
    stop_above: Option<f64>,
) -> Result<(Pose, f64, SearchInfo)> {
    let (_, pose, info) = search_and_descend(&[(objective, restrict)], space, params, stop_above)?;
    // With `LeafValue::Bound` the search's value of a leaf is its bound:
    // report the exact score of the returned pose.
    let score = objective.score(&pose)?;
    Ok((pose, score, info))
}

/// The search of [`best_pose`] and [`best_pose_models`]: branch and bound
/// over (model, cell), or over each model in turn with the answers
/// compared by exact score ([`PoseParams::mixture_search`]); when the node
/// budget stops a search, a descent from the best open cell to a leaf,
/// always into the child of larger bound (about 21 bisections), whose
/// centre is kept if it is worth more than the best leaf seen. Returns the
/// model and pose.
pub(crate) fn search_and_descend<O: Objective<Error = crate::Error> + ?Sized>(
    models: &[(&O, Option<PoseCell>)],
    space: &PoseSpace,
    params: &PoseParams,
    stop_above: Option<f64>,
) -> Result<(usize, Pose, SearchInfo)> {
    if params.batch == 0 {
        return Err(invalid("batch", "0 (at least 1)"));
    }
    // A model whose restriction leaves nothing of the space takes no part
    // (as in the joint search, which errs only when every model is empty).
    let per_model = models.len() > 1 && params.mixture_search == MixtureSearch::PerModel;
    let searched: Vec<usize> = if per_model {
        (0..models.len())
            .filter(|&k| models[k].1.is_none_or(|r| space.root().intersect(&r).is_some()))
            .collect()
    } else {
        Vec::new()
    };
    if !searched.is_empty() {
        // Each model searched on its own; the answers compared by exact
        // score (ties to the smaller index).
        let mut best: Option<(usize, Pose, f64)> = None;
        let mut all: Option<SearchInfo> = None;
        for (k, m) in searched.into_iter().map(|k| (k, &models[k])) {
            let (_, pose, info) = search_and_descend(&[*m], space, params, stop_above)?;
            let score = m.0.score(&pose)?;
            if best.as_ref().is_none_or(|b| score > b.2) {
                best = Some((k, pose, score));
            }
            all = Some(all.map_or(info, |a| a.then(&info)));
        }
        let (k, pose, _) = best.expect("at least one model");
        return Ok((k, pose, all.expect("at least one model")));
    }
    let sp = SearchParams {
        // The budget is per model ([`PoseParams::max_expansions`]).
        max_expansions: params.max_expansions.map(|m| m.saturating_mul(models.len() as u64)),
        stop_above,
        batch: params.batch,
        fail_on_unsound_bound: params.fail_on_unsound_bound,
        // A leaf worth an exact score at its centre costs an alpha shape
        // (about ten bounds): value it only when it reaches the top.
        lazy_leaves: params.leaf_value.is_costly() && !params.eager_leaves,
        dive_every: params.dive_every,
        ..SearchParams::default()
    };
    let (sol, info) = bnb_pose::search_models(models, space, &sp)?;
    let (mut model, mut pose) = (sol.pose_model, sol.pose);
    if info.budget_hit() {
        // A budget stopped the search, perhaps before any leaf was scored.
        let obj = models[sol.model].0;
        let mut cell = sol.cell;
        let leaf = |c: &PoseCell| space.split_dim(c).is_none();
        while let Some((_, a, b)) = space.bisect(&cell) {
            let (va, vb) = (obj.evaluate(&a, leaf(&a))?, obj.evaluate(&b, leaf(&b))?);
            cell = if va.bound >= vb.bound { a } else { b };
        }
        if obj.evaluate(&cell, true)?.score > sol.score || !sol.score.is_finite() {
            (model, pose) = (sol.model, cell.centre());
        }
    }
    Ok((model, pose, info))
}

/// Settings of [`refine_pose`] and [`best_pose_by_sectors`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefineParams {
    /// Azimuth sectors searched separately (each gives one candidate).
    pub sectors: usize,
    /// Halvings of the local steps (the first step is half a leaf).
    pub rounds: usize,
}

impl Default for RefineParams {
    fn default() -> Self {
        RefineParams { sectors: 8, rounds: 4 }
    }
}

/// Local refinement of a pose by pattern search on the exact score: in
/// each round, every parameter but the tilt is moved by ± its step while
/// that improves the score; the steps start at half the leaf resolution and
/// halve every round. Stays inside `within` (the space's root when
/// `None`; the azimuth may leave it, as it wraps). Returns the refined
/// pose and its score (never below the start's).
///
/// # Errors
/// The objective's errors.
pub fn refine_pose(
    objective: &PoseObjective<'_>,
    start: &Pose,
    space: &PoseSpace,
    within: Option<&PoseCell>,
    params: &RefineParams,
) -> Result<(Pose, f64)> {
    let root = within.copied().unwrap_or_else(|| space.root());
    let res = space.resolution();
    let mut pose = *start;
    let mut best = objective.score(&pose)?;
    let dims = [
        geometry::Dim::U,
        geometry::Dim::V,
        geometry::Dim::Depth,
        geometry::Dim::Azimuth,
        geometry::Dim::Elevation,
    ];
    let mut step: Vec<f64> = dims.iter().map(|&d| 0.5 * res[d as usize]).collect();
    for _ in 0..params.rounds {
        for (k, &d) in dims.iter().enumerate() {
            for _ in 0..4 {
                let mut moved = false;
                for sign in [1.0, -1.0] {
                    let mut a = pose.to_array();
                    let i = d as usize;
                    a[i] += sign * step[k];
                    let iv = root.get(d);
                    if d != geometry::Dim::Azimuth && !(a[i] >= iv.lo() && a[i] <= iv.hi()) {
                        continue;
                    }
                    let cand = Pose::from_array(a);
                    let s = objective.score(&cand)?;
                    if s > best {
                        best = s;
                        pose = cand;
                        moved = true;
                        break;
                    }
                }
                if !moved {
                    break;
                }
            }
        }
        for s in &mut step {
            *s *= 0.5;
        }
    }
    Ok((pose, best))
}

/// The pose by one search per azimuth sector (inside `restrict` when
/// given), each result refined by [`refine_pose`]; the best refined pose
/// wins. The sectors keep the search from returning only the view its
/// bound favours; the refinement compares the candidates by their exact
/// score near their own optimum rather than at a grid point. Returns the
/// pose, its exact score and the cells expanded in all.
///
/// # Errors
/// The search's and the objective's errors; `sectors == 0`.
pub fn best_pose_by_sectors(
    objective: &PoseObjective<'_>,
    space: &PoseSpace,
    params: &PoseParams,
    restrict: Option<PoseCell>,
    refine: &RefineParams,
) -> Result<(Pose, f64, u64)> {
    if refine.sectors == 0 {
        return Err(invalid("sectors", "0 (at least 1)"));
    }
    let mut best: Option<(Pose, f64)> = None;
    let mut expanded = 0;
    // The budget is shared between the sectors.
    let per = PoseParams {
        max_expansions: params.max_expansions.map(|m| (m / refine.sectors as u64).max(1)),
        ..params.clone()
    };
    let params = &per;
    let sectors = azimuth_sectors(space, restrict, refine.sectors)?;
    let base = sectors_base(space, restrict)?;
    for cell in sectors {
        let (p, _, info) = best_pose(objective, space, params, Some(cell), None)?;
        expanded += info.expanded;
        let (p, s) = refine_pose(objective, &p, space, Some(&base), refine)?;
        if best.is_none_or(|b| s > b.1) {
            best = Some((p, s));
        }
    }
    let (p, s) = best.ok_or_else(|| invalid("sectors", "no candidate"))?;
    Ok((p, s, expanded))
}

/// The part of the space `restrict` leaves (the whole root without one).
pub(crate) fn sectors_base(space: &PoseSpace, restrict: Option<PoseCell>) -> Result<PoseCell> {
    match restrict {
        Some(r) => {
            r.intersect(&space.root()).ok_or_else(|| invalid("restrict", "outside the space"))
        }
        None => Ok(space.root()),
    }
}

/// The `k` equal azimuth sectors of `restrict` (inside the space) or of
/// the space's root, as cells, in order of azimuth.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for a restriction outside the space.
pub(crate) fn azimuth_sectors(
    space: &PoseSpace,
    restrict: Option<PoseCell>,
    k: usize,
) -> Result<Vec<PoseCell>> {
    let base = sectors_base(space, restrict)?;
    let az = base.get(geometry::Dim::Azimuth);
    (0..k)
        .map(|i| {
            let lo = az.lo() + az.width() * i as f64 / k as f64;
            let hi = az.lo() + az.width() * (i + 1) as f64 / k as f64;
            Ok(base.with(geometry::Dim::Azimuth, geometry::Interval::new(lo, hi)?))
        })
        .collect()
}

/// The pose search the pipeline runs: [`best_pose_by_sectors`] when
/// `params.refine` is set, otherwise [`best_pose`] (its leaf centre).
/// Returns the pose, its exact score and the cells expanded.
///
/// # Errors
/// The search's and the objective's errors.
pub fn search_pose(
    objective: &PoseObjective<'_>,
    space: &PoseSpace,
    params: &PoseParams,
    restrict: Option<PoseCell>,
) -> Result<(Pose, f64, u64)> {
    match &params.refine {
        Some(r) => best_pose_by_sectors(objective, space, params, restrict, r),
        None => {
            let (p, s, info) = best_pose(objective, space, params, restrict, None)?;
            Ok((p, s, info.expanded))
        }
    }
}

/// The answer of a search over a mixture of models.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelPose {
    /// Index of the model in the mixture.
    pub model: usize,
    /// The pose.
    pub pose: Pose,
    /// Its exact score under that model.
    pub score: f64,
    /// Cells expanded in all.
    pub expanded: u64,
    /// Whether the branch and bound ended on its proof that no leaf of the
    /// grid (in any model searched) is worth more than the answer's
    /// ([`bnb_pose::StopReason::Optimal`]). False when a budget stopped a
    /// search, and always with [`PoseParams::refine`], whose refined pose
    /// is not a grid leaf's.
    pub proved: bool,
}

/// [`best_pose`] over a mixture: `objectives[k]` is model `k`'s objective
/// (the same frame, weights and segmentation) and `restricts[k]` its
/// restriction (a box prior depends on the model's size; `None`: the
/// whole space). How the models are ranked is
/// [`PoseParams::mixture_search`]: one branch and bound over (model, cell)
/// ([`bnb_pose::search_models`]), the model and leaf of largest leaf value
/// ([`MixtureSearch::Joint`], the default), or one search per model and
/// the answer of best exact score ([`MixtureSearch::PerModel`]). When the
/// node budget stops a search, a greedy descent from the best open cell in
/// its own model, as in [`best_pose`]. With one model this is
/// [`best_pose`].
///
/// # Errors
/// The search's errors; [`crate::Error::InvalidParameter`] for no models
/// or restrictions of another count.
pub fn best_pose_models(
    objectives: &[&PoseObjective<'_>],
    restricts: &[Option<PoseCell>],
    space: &PoseSpace,
    params: &PoseParams,
) -> Result<ModelPose> {
    check_mixture(objectives, restricts)?;
    let models: Vec<(&PoseObjective<'_>, Option<PoseCell>)> =
        objectives.iter().copied().zip(restricts.iter().copied()).collect();
    let (model, pose, info) = search_and_descend(&models, space, params, None)?;
    let score = objectives[model].score(&pose)?;
    let proved = info.stop == bnb_pose::StopReason::Optimal;
    Ok(ModelPose { model, pose, score, expanded: info.expanded, proved })
}

fn check_mixture(objectives: &[&PoseObjective<'_>], restricts: &[Option<PoseCell>]) -> Result<()> {
    if objectives.is_empty() || objectives.len() != restricts.len() {
        return Err(invalid(
            "mixture",
            format!("{} objectives and {} restrictions", objectives.len(), restricts.len()),
        ));
    }
    Ok(())
}

/// [`search_pose`] over a mixture: [`best_pose_models`], or with
/// `params.refine` [`best_pose_by_sectors`] per model (each with the
/// budget of one model) and the best refined exact score.
///
/// # Errors
/// As [`best_pose_models`] and [`best_pose_by_sectors`].
pub fn search_pose_models(
    objectives: &[&PoseObjective<'_>],
    restricts: &[Option<PoseCell>],
    space: &PoseSpace,
    params: &PoseParams,
) -> Result<ModelPose> {
    let Some(r) = &params.refine else {
        return best_pose_models(objectives, restricts, space, params);
    };
    check_mixture(objectives, restricts)?;
    let mut best: Option<ModelPose> = None;
    let mut expanded = 0;
    for (k, (o, restrict)) in objectives.iter().zip(restricts).enumerate() {
        let (pose, score, e) = best_pose_by_sectors(o, space, params, *restrict, r)?;
        expanded += e;
        if best.is_none_or(|b| score > b.score) {
            best = Some(ModelPose { model: k, pose, score, expanded: 0, proved: false });
        }
    }
    let b = best.expect("at least one model");
    Ok(ModelPose { expanded, ..b })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mixture ranking round-trips through JSON, the default is not
    /// written, and a file without it reads the default.
    #[test]
    fn the_mixture_search_round_trips_and_defaults_to_joint() {
        let joint = PoseParams::default();
        let text = serde_json::to_string(&joint).unwrap();
        assert!(!text.contains("mixture_search"), "{text}");
        let back: PoseParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back.mixture_search, MixtureSearch::Joint);
        let per = PoseParams { mixture_search: MixtureSearch::PerModel, ..PoseParams::default() };
        let text = serde_json::to_string(&per).unwrap();
        assert!(text.contains("\"mixture_search\":\"PerModel\""), "{text}");
        let back: PoseParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back.mixture_search, MixtureSearch::PerModel);
        let bad = text.replace("PerModel", "Sideways");
        assert!(serde_json::from_str::<PoseParams>(&bad).is_err());
    }
}
