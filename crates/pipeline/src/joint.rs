//! Joint inference by alternating minimisation (paper §6.3) and the B1 / B2
//! baselines (the procedure stopped after one step).

use std::time::Instant;

use geometry::{Pose, PoseCell, PoseSpace};
use serde::{Deserialize, Serialize};

use crate::energy::{energy, segment_given_pose, ModelKind, PoseTerms, Weights};
use crate::error::{invalid, Result};
use crate::frame::Frame;
use crate::labels::SuperpixelLabels;
use crate::pose::{best_pose, search_pose, PoseObjective, PoseParams};
use crate::shape::CarModel3d;

/// Settings of the alternation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointParams {
    /// Pose search settings.
    pub pose: PoseParams,
    /// Most alternation steps.
    pub max_iterations: usize,
    /// Converged when successive segmentations overlap with an I/U above
    /// this (the paper's 0.98).
    pub convergence_iou: f64,
    /// The refinement threshold τ: a pose search may stop as soon as it
    /// finds a pose whose score beats the current pose's by `τ·(1 + |S|)`
    /// (0: search to the optimal leaf).
    pub tau: f64,
    /// First poses the alternation runs from (1 to [`MAX_STARTS`]). With 1, the
    /// paper's: the No-Seg pose `T⁰`. With `k > 1`, the azimuth range (of
    /// the restriction, or of the space) is cut into `k` equal sectors, and
    /// besides `T⁰` the No-Seg pose of every sector that does not hold
    /// `T⁰` is a start too; the alternation that ends at the lowest energy
    /// wins (the earliest start on a tie). Every start's energy is the same
    /// function (same image, weights and colour model), so the winner's is
    /// never above the single start's. \[DESIGN\]: alternation is a local
    /// method, and a car's outline is nearly the same under a half turn.
    #[serde(default = "one_start")]
    pub starts: usize,
}

/// The most starts [`JointParams::starts`] may ask for.
pub const MAX_STARTS: usize = 64;

fn one_start() -> usize {
    1
}

impl Default for JointParams {
    fn default() -> Self {
        JointParams {
            pose: PoseParams::default(),
            max_iterations: 10,
            convergence_iou: 0.98,
            tau: 0.0,
            starts: 1,
        }
    }
}

/// Which procedure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum JointMethod {
    /// `X⁰` from Unary+Pairwise, then the pose given `X⁰`.
    B1,
    /// `T⁰` from No-Seg, then the segmentation given `T⁰`.
    B2,
    /// Alternating minimisation from `(X⁰, T⁰)`.
    Alternating,
}

/// One step of the alternation, for the record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Energy after the step.
    pub energy: f64,
    /// I/U of the segmentation with the previous one.
    pub iou_with_previous: f64,
    /// B&B cells expanded in the step.
    pub expanded: u64,
}

/// The result of joint inference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointResult {
    /// Superpixel labels (car = true).
    pub labels: SuperpixelLabels,
    /// The pose.
    pub pose: Pose,
    /// `E(X, T)`.
    pub energy: f64,
    /// Alternation steps taken.
    pub iterations: usize,
    /// The energies after each step (never increasing).
    pub steps: Vec<Step>,
    /// B&B cells expanded in all.
    pub expanded: u64,
    /// Seconds in segmentation and in pose search.
    pub seconds: [f64; 2],
    /// The model of the estimator's mixture the pose belongs to, when the
    /// last pose search ([`crate::Model::repose`]) searched a mixture;
    /// `None`: the 3-D model the alternation used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<usize>,
}

fn iou(a: &[bool], b: &[bool], area: &[u32]) -> f64 {
    let (mut i, mut u) = (0u64, 0u64);
    for ((&x, &y), &s) in a.iter().zip(b).zip(area) {
        if x && y {
            i += s as u64;
        }
        if x || y {
            u += s as u64;
        }
    }
    if u == 0 {
        1.0
    } else {
        i as f64 / u as f64
    }
}

/// The start `T⁰` of B2 and of the alternation: the No-Seg pose, the
/// argmax of `f_det` alone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointStart {
    /// The pose.
    pub pose: Pose,
    /// Its score `f_det(T⁰)`.
    pub score: f64,
    /// B&B cells its search expanded.
    pub expanded: u64,
    /// Seconds of its search.
    pub seconds: f64,
}

/// Searches `T⁰` (with `params.pose`, inside `restrict`). Its argmax does
/// not depend on the No-Seg model's weight, so one search serves B2 and
/// the alternation of every model on an image ([`joint_from`]); it is also
/// the No-Seg row of the pose experiment with the same restriction.
///
/// # Errors
/// The search's errors.
pub fn no_seg_start(
    frame: &Frame,
    model: &CarModel3d,
    space: &PoseSpace,
    restrict: Option<PoseCell>,
    params: &JointParams,
) -> Result<JointStart> {
    let t = Instant::now();
    let obj = PoseObjective::new(frame, model, &Weights::NO_SEG, None, &params.pose)?.sharing();
    let (pose, score, expanded) = search_pose(&obj, space, &params.pose, restrict)?;
    Ok(JointStart { pose, score, expanded, seconds: t.elapsed().as_secs_f64() })
}

/// Runs B1, B2 or the alternating minimisation with weights `w` (the
/// Shape or Volume model's); `T⁰` is searched by [`no_seg_start`].
///
/// # Errors
/// The stages' errors.
pub fn joint(
    frame: &Frame,
    model: &CarModel3d,
    w: &Weights,
    method: JointMethod,
    space: &PoseSpace,
    restrict: Option<PoseCell>,
    params: &JointParams,
) -> Result<JointResult> {
    joint_from(frame, model, w, method, space, restrict, params, None)
}

/// [`joint`] with `T⁰` given (from [`no_seg_start`] with the same space,
/// restriction and parameters, or `None` to search it here); its cells and
/// seconds are counted in the result's.
///
/// # Errors
/// The stages' errors.
#[allow(clippy::too_many_arguments)]
pub fn joint_from(
    frame: &Frame,
    model: &CarModel3d,
    w: &Weights,
    method: JointMethod,
    space: &PoseSpace,
    restrict: Option<PoseCell>,
    params: &JointParams,
    start: Option<&JointStart>,
) -> Result<JointResult> {
    w.validate()?;
    let (mut seg_s, mut pose_s, mut expanded) = (0.0, 0.0, 0u64);
    let t = Instant::now();
    let up = w.restricted(ModelKind::UnaryPairwise);
    let (x0, _) = segment_given_pose(frame, None, &up, None)?;
    seg_s += t.elapsed().as_secs_f64();
    let objective = |labels: Option<&SuperpixelLabels>| {
        PoseObjective::new(frame, model, w, labels, &params.pose).map(PoseObjective::sharing)
    };
    let pose_for = |obj: &PoseObjective<'_>,
                    stop: Option<f64>,
                    exp: &mut u64,
                    secs: &mut f64|
     -> Result<(Pose, f64)> {
        let t = Instant::now();
        let (p, s) = if params.pose.refine.is_some() {
            // Sector searches with refinement (the refinement target does
            // not apply: every sector runs to its leaf or budget).
            let (p, s, e) = search_pose(obj, space, &params.pose, restrict)?;
            *exp += e;
            (p, s)
        } else {
            let (p, s, info) = best_pose(obj, space, &params.pose, restrict, stop)?;
            *exp += info.expanded;
            (p, s)
        };
        *secs += t.elapsed().as_secs_f64();
        Ok((p, s))
    };
    let seg_for = |pose: &Pose, secs: &mut f64| -> Result<(SuperpixelLabels, PoseTerms)> {
        let t = Instant::now();
        let terms = PoseTerms::new(frame, model, pose)?;
        let (x, _) = segment_given_pose(frame, Some(&terms), w, None)?;
        *secs += t.elapsed().as_secs_f64();
        Ok((x, terms))
    };
    let finish = |labels: SuperpixelLabels,
                  pose: Pose,
                  terms: &PoseTerms,
                  steps: Vec<Step>,
                  it: usize,
                  expanded: u64,
                  secs: [f64; 2]|
     -> Result<JointResult> {
        let e = energy(frame, &labels, Some(terms), w)?;
        Ok(JointResult {
            labels,
            pose,
            energy: e,
            iterations: it,
            steps,
            expanded,
            seconds: secs,
            model: None,
        })
    };
    let t0 = |expanded: &mut u64, secs: &mut f64| -> Result<Pose> {
        let s = match start {
            Some(s) => *s,
            None => no_seg_start(frame, model, space, restrict, params)?,
        };
        *expanded += s.expanded;
        *secs += s.seconds;
        Ok(s.pose)
    };
    match method {
        JointMethod::B1 => {
            let (pose, _) = pose_for(&objective(Some(&x0))?, None, &mut expanded, &mut pose_s)?;
            let terms = PoseTerms::new(frame, model, &pose)?;
            finish(x0, pose, &terms, Vec::new(), 1, expanded, [seg_s, pose_s])
        }
        JointMethod::B2 => {
            let t0 = t0(&mut expanded, &mut pose_s)?;
            let (x, terms) = seg_for(&t0, &mut seg_s)?;
            finish(x, t0, &terms, Vec::new(), 1, expanded, [seg_s, pose_s])
        }
        JointMethod::Alternating => {
            if !(1..=MAX_STARTS).contains(&params.starts) {
                let n = params.starts;
                return Err(invalid("alternation starts", format!("{n} (need 1 to {MAX_STARTS})")));
            }
            let first = t0(&mut expanded, &mut pose_s)?;
            let mut poses = vec![first];
            if params.starts > 1 {
                for cell in crate::pose::azimuth_sectors(space, restrict, params.starts)? {
                    if cell.get(geometry::Dim::Azimuth).contains(first.azimuth) {
                        continue;
                    }
                    let s = no_seg_start(frame, model, space, Some(cell), params)?;
                    expanded += s.expanded;
                    pose_s += s.seconds;
                    poses.push(s.pose);
                }
            }
            // One alternation from a start: (labels, pose, terms, energy,
            // steps, iterations).
            let alternate = |mut pose: Pose,
                             expanded: &mut u64,
                             seg_s: &mut f64,
                             pose_s: &mut f64|
             -> Result<Alternation> {
                let mut labels = x0.clone();
                let mut terms = PoseTerms::new(frame, model, &pose)?;
                let mut e = energy(frame, &labels, Some(&terms), w)?;
                let mut steps = Vec::new();
                let mut it = 0;
                while it < params.max_iterations {
                    it += 1;
                    // Segmentation given the pose: exact, so E cannot rise.
                    let (x, t) = seg_for(&pose, seg_s)?;
                    let overlap = iou(&x, &labels, &frame.graph.area);
                    let same = x == labels;
                    labels = x;
                    terms = t;
                    if same && it > 1 {
                        // The segmentation the pose was searched for, again:
                        // the same search would return the same pose.
                        steps.push(Step { energy: e, iou_with_previous: overlap, expanded: 0 });
                        break;
                    }
                    // Pose given the segmentation: keep the current pose
                    // unless the search finds a better one (refinement: E
                    // never rises).
                    let obj = objective(Some(&labels))?;
                    let current = obj.score(&pose)?;
                    let stop =
                        (params.tau > 0.0).then(|| current + params.tau * (1.0 + current.abs()));
                    let before = *expanded;
                    let (p, s) = pose_for(&obj, stop, expanded, pose_s)?;
                    if s > current {
                        pose = p;
                        terms = PoseTerms::new(frame, model, &pose)?;
                    }
                    let e_new = energy(frame, &labels, Some(&terms), w)?;
                    debug_assert!(
                        e_new <= e + 1e-9 * (1.0 + e.abs()),
                        "energy rose from {e} to {e_new}"
                    );
                    e = e_new;
                    steps.push(Step {
                        energy: e,
                        iou_with_previous: overlap,
                        expanded: *expanded - before,
                    });
                    if overlap > params.convergence_iou {
                        break;
                    }
                }
                Ok(Alternation { labels, pose, terms, energy: e, steps, iterations: it })
            };
            let mut a = alternate(first, &mut expanded, &mut seg_s, &mut pose_s)?;
            for p in poses.into_iter().skip(1) {
                let b = alternate(p, &mut expanded, &mut seg_s, &mut pose_s)?;
                if b.energy < a.energy {
                    a = b;
                }
            }
            finish(a.labels, a.pose, &a.terms, a.steps, a.iterations, expanded, [seg_s, pose_s])
        }
    }
}

/// What one alternation ends with.
struct Alternation {
    labels: SuperpixelLabels,
    pose: Pose,
    terms: PoseTerms,
    energy: f64,
    steps: Vec<Step>,
    iterations: usize,
}
