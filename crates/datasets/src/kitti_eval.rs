//! The KITTI object benchmark's 2-D detection measures for cars: average
//! precision (AP) over recall sampled at 41 points and the average
//! orientation similarity (AOS), with the devkit's rules
//! (`cpp/evaluate_object.cpp` of the object development kit):
//!
//! - a true car counts when it fits the difficulty class; a car that does
//!   not, and every `Van` (the "neighbouring class"), is *ignored*: a
//!   detection matched to it is neither a true nor a false positive;
//! - a detection lower than the class's minimum box height is ignored the
//!   same way (it may still be matched, but never counts);
//! - a detection is a true positive when its box overlaps a counted car by
//!   IoU above the threshold (0.7 for cars in the benchmark; 0.5 is the
//!   common second figure); each car takes at most one detection: the
//!   highest scoring one when collecting the recall thresholds, the most
//!   overlapping one when counting;
//! - an unmatched detection whose area lies more than the threshold inside
//!   a `DontCare` region (intersection over the *detection's* area) is not
//!   a false positive;
//! - precision `TP / (TP + FP)` and orientation similarity (`(1 + cos Δα)/2`
//!   summed over true positives, over `TP + FP`) are computed with the
//!   detections scoring at least each threshold, and each of the 41 recall
//!   points `0, 1/40, …, 1` takes the best value at a recall at least as
//!   high (the interpolation that makes the curve monotone).
//!
//! \[DESIGN\] The devkit takes as thresholds only the matched scores whose
//! recall lies nearest each sample point and stores the *k*-th one's
//! precision at point *k*; with fewer than 40 counted cars (our 4-frame
//! sample has 12, the 40 frames 31 Easy ones) every matched score becomes a
//! threshold and the curve is squeezed into the first points, so a perfect
//! detector scores 30/40. Here every matched score is a threshold and each
//! sample point reads the curve at its own recall: the same interpolation,
//! equal to the devkit's up to its nearest-score rounding on large sets, and
//! right on small ones.
//!
//! Two averages of the 41 values are reported: `r40`, the mean of the 40
//! points above recall 0 (the benchmark's figure since 2019), and `r11`,
//! the mean of every fourth point from 0 (its original 11-point figure).
//!
//! # Example
//!
//! ```
//! use datasets::kitti::{parse_labels};
//! use datasets::kitti::Difficulty;
//! use datasets::kitti_eval::{evaluate_cars, EvalFrame, KittiDetection};
//!
//! let truth = parse_labels(
//!     "Car 0.00 0 1.50 100.00 100.00 300.00 200.00 1.5 1.6 4.0 1.0 1.6 12.0 1.57\n",
//! )
//! .unwrap();
//! let dets = [KittiDetection { bbox: [102.0, 101.0, 298.0, 199.0], score: 2.0, alpha: Some(1.5) }];
//! let eval = evaluate_cars(&[EvalFrame { id: "000000", truth: &truth, detections: &dets }], Difficulty::Easy, 0.7)
//!     .unwrap();
//! assert_eq!(eval.cars, 1);
//! assert!((eval.ap_r40 - 1.0).abs() < 1e-12);
//! assert!((eval.aos_r40.unwrap() - 1.0).abs() < 1e-12);
//! ```

use crate::kitti::{Difficulty, KittiObject, ObjectType};

/// Recall sample points (the devkit's `N_SAMPLE_PTS`).
pub const SAMPLE_POINTS: usize = 41;

/// A detection of a car in one frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KittiDetection {
    /// `[x1, y1, x2, y2]`, pixels.
    pub bbox: [f64; 4],
    /// Confidence; higher is surer.
    pub score: f64,
    /// The observation angle found, radians; AOS needs it on every
    /// detection.
    pub alpha: Option<f64>,
}

/// One frame: its labels and its detections.
#[derive(Clone, Copy, Debug)]
pub struct EvalFrame<'a> {
    /// The frame's id, for errors.
    pub id: &'a str,
    /// Its `label_2` objects (every class: `Van` and `DontCare` matter).
    pub truth: &'a [KittiObject],
    /// The car detections.
    pub detections: &'a [KittiDetection],
}

/// A detection the evaluation cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A box or score that is NaN or infinite, or a box with `x2 < x1` or
    /// `y2 < y1`.
    #[error("frame {frame}, detection {index}: {what}")]
    BadDetection {
        /// The frame's id.
        frame: String,
        /// The detection's index in the frame.
        index: usize,
        /// What is wrong.
        what: String,
    },
    /// An overlap threshold outside `(0, 1)`.
    #[error("overlap threshold {0} is not in (0, 1)")]
    BadThreshold(f64),
}

/// The measures of one difficulty class at one overlap threshold.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DetectionEval {
    /// The class.
    pub difficulty: Difficulty,
    /// The IoU a true positive needs (strictly above).
    pub min_overlap: f64,
    /// Counted cars (the recall's denominator).
    pub cars: usize,
    /// Detections given.
    pub detections: usize,
    /// Interpolated precision at the 41 recall points.
    pub precision: Vec<f64>,
    /// Interpolated orientation similarity at the 41 recall points, when
    /// every detection has an `alpha`.
    pub orientation: Option<Vec<f64>>,
    /// Mean of `precision[1..41]`.
    pub ap_r40: f64,
    /// Mean of `precision[0, 4, …, 40]`.
    pub ap_r11: f64,
    /// Mean of `orientation[1..41]`.
    pub aos_r40: Option<f64>,
    /// Mean of `orientation[0, 4, …, 40]`.
    pub aos_r11: Option<f64>,
}

/// Intersection over union of two boxes in the devkit's continuous
/// convention (`(x2 − x1)(y2 − y1)`, no +1).
pub fn kitti_iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let inter = intersection(a, b);
    let union = area(a) + area(b) - inter;
    if union <= 0.0 {
        0.0
    } else {
        inter / union
    }
}

fn area(a: [f64; 4]) -> f64 {
    (a[2] - a[0]).max(0.0) * (a[3] - a[1]).max(0.0)
}

fn intersection(a: [f64; 4], b: [f64; 4]) -> f64 {
    let w = a[2].min(b[2]) - a[0].max(b[0]);
    let h = a[3].min(b[3]) - a[1].max(b[1]);
    if w <= 0.0 || h <= 0.0 {
        0.0
    } else {
        w * h
    }
}

/// How a true object or a detection takes part in one class's evaluation.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Role {
    /// Counts (a car of the class, or a detection tall enough).
    Counted,
    /// May be matched, never counts.
    Ignored,
    /// Not part of it at all.
    Absent,
}

struct Prepared<'a> {
    truth: Vec<(&'a KittiObject, Role)>,
    dont_care: Vec<[f64; 4]>,
    dets: Vec<(&'a KittiDetection, Role)>,
}

fn prepare<'a>(f: &EvalFrame<'a>, difficulty: Difficulty) -> Prepared<'a> {
    let (min_h, _, _) = difficulty.limits();
    let truth = f
        .truth
        .iter()
        .map(|o| {
            let role = match o.kind {
                ObjectType::Car if o.fits(difficulty) => Role::Counted,
                ObjectType::Car | ObjectType::Van => Role::Ignored,
                _ => Role::Absent,
            };
            (o, role)
        })
        .collect();
    let dont_care =
        f.truth.iter().filter(|o| o.kind == ObjectType::DontCare).map(|o| o.bbox).collect();
    let dets = f
        .detections
        .iter()
        .map(|d| (d, if d.bbox[3] - d.bbox[1] < min_h { Role::Ignored } else { Role::Counted }))
        .collect();
    Prepared { truth, dont_care, dets }
}

#[derive(Default)]
struct Stats {
    tp: usize,
    fp: usize,
    fn_: usize,
    /// Σ (1 + cos Δα)/2 over true positives.
    similarity: f64,
    /// The true positives' scores (recall thresholds pass).
    scores: Vec<f64>,
}

/// The devkit's `computeStatistics` on one frame. With `threshold` `None`
/// it collects the matched scores; with `Some(t)` it counts TP, FP and FN
/// among detections scoring at least `t`.
fn statistics(p: &Prepared<'_>, min_overlap: f64, threshold: Option<f64>) -> Stats {
    let mut s = Stats::default();
    let mut assigned = vec![false; p.dets.len()];
    let below: Vec<bool> =
        p.dets.iter().map(|(d, _)| threshold.is_some_and(|t| d.score < t)).collect();
    for &(gt, role) in &p.truth {
        if role == Role::Absent {
            continue;
        }
        let mut chosen: Option<usize> = None;
        let mut best_score = f64::NEG_INFINITY;
        let mut best_overlap = 0.0;
        let mut chosen_ignored = false;
        for (j, &(d, drole)) in p.dets.iter().enumerate() {
            if assigned[j] || below[j] {
                continue;
            }
            let overlap = kitti_iou(d.bbox, gt.bbox);
            if overlap <= min_overlap {
                continue;
            }
            match threshold {
                None => {
                    if d.score > best_score {
                        best_score = d.score;
                        chosen = Some(j);
                    }
                }
                Some(_) => {
                    if drole == Role::Counted && (overlap > best_overlap || chosen_ignored) {
                        best_overlap = overlap;
                        chosen = Some(j);
                        chosen_ignored = false;
                    } else if chosen.is_none() && drole == Role::Ignored {
                        chosen = Some(j);
                        chosen_ignored = true;
                    }
                }
            }
        }
        match chosen {
            None => {
                if role == Role::Counted {
                    s.fn_ += 1;
                }
            }
            Some(j) if role == Role::Ignored || p.dets[j].1 == Role::Ignored => assigned[j] = true,
            Some(j) => {
                let d = p.dets[j].0;
                s.tp += 1;
                s.scores.push(d.score);
                if let Some(a) = d.alpha {
                    s.similarity += (1.0 + (gt.alpha - a).cos()) / 2.0;
                }
                assigned[j] = true;
            }
        }
    }
    if threshold.is_some() {
        let free =
            |j: usize, assigned: &[bool]| !assigned[j] && !below[j] && p.dets[j].1 == Role::Counted;
        s.fp = (0..p.dets.len()).filter(|&j| free(j, &assigned)).count();
        for dc in &p.dont_care {
            for j in 0..p.dets.len() {
                if !free(j, &assigned) {
                    continue;
                }
                let d = p.dets[j].0.bbox;
                let a = area(d);
                if a > 0.0 && intersection(d, *dc) / a > min_overlap {
                    assigned[j] = true;
                    s.fp -= 1;
                }
            }
        }
    }
    s
}

fn check(frames: &[EvalFrame<'_>], min_overlap: f64) -> Result<(), EvalError> {
    if !(min_overlap > 0.0 && min_overlap < 1.0) {
        return Err(EvalError::BadThreshold(min_overlap));
    }
    for f in frames {
        for (index, d) in f.detections.iter().enumerate() {
            let bad =
                |what: String| EvalError::BadDetection { frame: f.id.to_string(), index, what };
            if !d.score.is_finite() || d.bbox.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("a non-finite box or score ({:?}, {})", d.bbox, d.score)));
            }
            if d.bbox[2] < d.bbox[0] || d.bbox[3] < d.bbox[1] {
                return Err(bad(format!("an inverted box {:?}", d.bbox)));
            }
            if d.alpha.is_some_and(|a| !a.is_finite()) {
                return Err(bad("a non-finite alpha".into()));
            }
        }
    }
    Ok(())
}

/// AP and AOS of car detections over `frames` for one difficulty class and
/// IoU threshold, by the devkit's rules (see the module's notes). AOS is
/// given when every detection has an `alpha`.
///
/// # Errors
/// [`EvalError`] for a non-finite or inverted detection, or a threshold
/// outside `(0, 1)`.
pub fn evaluate_cars(
    frames: &[EvalFrame<'_>],
    difficulty: Difficulty,
    min_overlap: f64,
) -> Result<DetectionEval, EvalError> {
    check(frames, min_overlap)?;
    let prepared: Vec<Prepared<'_>> = frames.iter().map(|f| prepare(f, difficulty)).collect();
    let cars: usize =
        prepared.iter().map(|p| p.truth.iter().filter(|(_, r)| *r == Role::Counted).count()).sum();
    let detections: usize = frames.iter().map(|f| f.detections.len()).sum();
    let with_alpha = frames.iter().all(|f| f.detections.iter().all(|d| d.alpha.is_some()));
    let mut scores: Vec<f64> =
        prepared.iter().flat_map(|p| statistics(p, min_overlap, None).scores).collect();
    scores.sort_by(|a, b| b.total_cmp(a));
    scores.dedup();
    // (recall, precision, orientation similarity) at every matched score.
    let curve: Vec<(f64, f64, f64)> = if cars == 0 {
        Vec::new()
    } else {
        scores
            .iter()
            .map(|&t| {
                let (mut tp, mut fp, mut sim) = (0usize, 0usize, 0.0);
                for p in &prepared {
                    let s = statistics(p, min_overlap, Some(t));
                    tp += s.tp;
                    fp += s.fp;
                    sim += s.similarity;
                }
                let n = (tp + fp).max(1) as f64;
                (tp as f64 / cars as f64, tp as f64 / n, sim / n)
            })
            .collect()
    };
    let at = |k: usize, pick: fn(&(f64, f64, f64)) -> f64| {
        let r = k as f64 / (SAMPLE_POINTS - 1) as f64;
        curve.iter().filter(|c| c.0 >= r - 1e-12).map(pick).fold(0.0, f64::max)
    };
    let precision: Vec<f64> = (0..SAMPLE_POINTS).map(|k| at(k, |c| c.1)).collect();
    let orientation: Vec<f64> = (0..SAMPLE_POINTS).map(|k| at(k, |c| c.2)).collect();
    let r40 = |v: &[f64]| v[1..].iter().sum::<f64>() / (SAMPLE_POINTS - 1) as f64;
    let r11 = |v: &[f64]| v.iter().step_by(4).sum::<f64>() / 11.0;
    let (aos_r40, aos_r11) =
        if with_alpha { (Some(r40(&orientation)), Some(r11(&orientation))) } else { (None, None) };
    Ok(DetectionEval {
        difficulty,
        min_overlap,
        cars,
        detections,
        ap_r40: r40(&precision),
        ap_r11: r11(&precision),
        aos_r40,
        aos_r11,
        orientation: with_alpha.then_some(orientation),
        precision,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kitti::parse_labels;

    fn car(bbox: [f64; 4], alpha: f64, occluded: i32) -> String {
        format!(
            "Car 0.00 {occluded} {alpha:.4} {:.2} {:.2} {:.2} {:.2} 1.5 1.6 4.0 1.0 1.6 12.0 1.57\n",
            bbox[0], bbox[1], bbox[2], bbox[3]
        )
    }

    fn det(bbox: [f64; 4], score: f64, alpha: f64) -> KittiDetection {
        KittiDetection { bbox, score, alpha: Some(alpha) }
    }

    fn eval(truth: &str, dets: &[KittiDetection], d: Difficulty, o: f64) -> DetectionEval {
        let t = parse_labels(truth).unwrap();
        evaluate_cars(&[EvalFrame { id: "f", truth: &t, detections: dets }], d, o).unwrap()
    }

    const A: [f64; 4] = [100.0, 100.0, 300.0, 200.0];
    const B: [f64; 4] = [500.0, 100.0, 700.0, 200.0];

    #[test]
    fn perfect_detections_score_one_and_reversed_alpha_zero() {
        let truth = car(A, 0.5, 0) + &car(B, -2.0, 0);
        let e = eval(&truth, &[det(A, 1.0, 0.5), det(B, 0.5, -2.0)], Difficulty::Easy, 0.7);
        assert_eq!(e.cars, 2);
        assert!((e.ap_r40 - 1.0).abs() < 1e-12 && (e.ap_r11 - 1.0).abs() < 1e-12);
        assert!((e.aos_r40.unwrap() - 1.0).abs() < 1e-12);
        let flipped = [det(A, 1.0, 0.5 + std::f64::consts::PI), det(B, 0.5, -2.0 + 3.0)];
        let e = eval(&truth, &flipped, Difficulty::Easy, 0.7);
        assert!((e.ap_r40 - 1.0).abs() < 1e-12);
        // (1 + cos π)/2 = 0 for the first, (1 + cos 3)/2 for the second.
        // At threshold 1.0 (recall 1/2) the similarity is 0/1; at 0.5
        // (recall 1) it is (0 + s)/2; every point takes the best at a
        // recall at least its own.
        let s = (1.0 + 3f64.cos()) / 2.0;
        let o = e.orientation.unwrap();
        assert!(o.iter().all(|&v| (v - s / 2.0).abs() < 1e-12), "{o:?}");
        assert!((e.aos_r40.unwrap() - s / 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_better_scored_false_positive_halves_precision_at_every_recall() {
        let e = eval(&car(A, 0.0, 0), &[det(B, 2.0, 0.0), det(A, 1.0, 0.0)], Difficulty::Easy, 0.7);
        // One car: the only threshold is 1.0, where TP 1 and FP 1.
        assert!((e.ap_r40 - 0.5).abs() < 1e-12, "{}", e.ap_r40);
        assert!((e.ap_r11 - 0.5).abs() < 1e-12);
        // Below the threshold the false positive does not count.
        let e = eval(&car(A, 0.0, 0), &[det(B, 0.5, 0.0), det(A, 1.0, 0.0)], Difficulty::Easy, 0.7);
        assert!((e.ap_r40 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_overlap_must_exceed_the_threshold() {
        // IoU of [100,100,300,200] with [100,100,300,170]: 0.7 exactly.
        let shifted = [100.0, 100.0, 300.0, 170.0];
        assert!((kitti_iou(A, shifted) - 0.7).abs() < 1e-12);
        let e = eval(&car(A, 0.0, 0), &[det(shifted, 1.0, 0.0)], Difficulty::Easy, 0.7);
        assert_eq!(e.ap_r40, 0.0);
        let e = eval(&car(A, 0.0, 0), &[det(shifted, 1.0, 0.0)], Difficulty::Easy, 0.5);
        assert!((e.ap_r40 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn vans_dont_care_regions_small_boxes_and_harder_cars_are_neither_true_nor_false() {
        let van = format!("Van 0.00 0 0.0 {} {} {} {} 2 2 5 0 1.6 10 0\n", B[0], B[1], B[2], B[3]);
        let dc = "DontCare -1 -1 -10 800.00 100.00 1000.00 200.00 -1 -1 -1 -1000 -1000 -1000 -10\n";
        let occluded = car([1100.0, 100.0, 1200.0, 200.0], 0.0, 2);
        let truth = car(A, 0.0, 0) + &van + dc + &occluded;
        let dets = [
            det(B, 5.0, 0.0),                              // on the van
            det([820.0, 110.0, 990.0, 190.0], 4.0, 0.0),   // inside DontCare
            det([1100.0, 100.0, 1200.0, 200.0], 3.0, 0.0), // on a Hard-only car
            det([10.0, 10.0, 30.0, 30.0], 6.0, 0.0),       // 20 px tall: below Easy's 40
            det(A, 1.0, 0.0),
        ];
        let e = eval(&truth, &dets, Difficulty::Easy, 0.7);
        assert_eq!(e.cars, 1);
        assert!((e.ap_r40 - 1.0).abs() < 1e-12, "{:?}", e.precision);
        // At Hard the occluded car counts and is found: still all right.
        let e = eval(&truth, &dets, Difficulty::Hard, 0.7);
        assert_eq!(e.cars, 2);
        assert!((e.ap_r40 - 1.0).abs() < 1e-12, "{:?}", e.precision);
        // A box of medium height (30 px) counts at Moderate but not at Easy.
        let mid = [det([10.0, 10.0, 60.0, 40.0], 6.0, 0.0), det(A, 1.0, 0.0)];
        assert!((eval(&car(A, 0.0, 0), &mid, Difficulty::Easy, 0.7).ap_r40 - 1.0).abs() < 1e-12);
        assert!(
            (eval(&car(A, 0.0, 0), &mid, Difficulty::Moderate, 0.7).ap_r40 - 0.5).abs() < 1e-12
        );
    }

    #[test]
    fn precision_is_read_at_each_sample_points_recall() {
        // 80 cars, found by 40 detections of falling score: recall reaches
        // 1/2, and precision is 1 up to it.
        let mut truth = String::new();
        let mut dets = Vec::new();
        for i in 0..80 {
            let x = 10.0 * i as f64;
            let b = [x, 0.0, x + 8.0, 50.0];
            truth += &car(b, 0.0, 0);
            if i % 2 == 0 {
                dets.push(det(b, 100.0 - i as f64, 0.0));
            }
        }
        let e = eval(&truth, &dets, Difficulty::Easy, 0.7);
        assert_eq!(e.cars, 80);
        assert!(e.precision[..=20].iter().all(|&p| (p - 1.0).abs() < 1e-12), "{:?}", e.precision);
        assert!(e.precision[21..].iter().all(|&p| p == 0.0));
        assert!((e.ap_r40 - 20.0 / 40.0).abs() < 1e-12);
        assert!((e.ap_r11 - 6.0 / 11.0).abs() < 1e-12);
    }

    #[test]
    fn no_alpha_no_aos_and_bad_detections_are_errors() {
        let d = [KittiDetection { bbox: A, score: 1.0, alpha: None }];
        let e = eval(&car(A, 0.0, 0), &d, Difficulty::Easy, 0.7);
        assert!(e.aos_r40.is_none() && e.orientation.is_none());
        let t = parse_labels(&car(A, 0.0, 0)).unwrap();
        let run = |d: KittiDetection, o: f64| {
            evaluate_cars(
                &[EvalFrame { id: "007", truth: &t, detections: &[d] }],
                Difficulty::Easy,
                o,
            )
        };
        let err = run(det([5.0, 0.0, 1.0, 9.0], 1.0, 0.0), 0.7).unwrap_err();
        assert!(
            err.to_string().contains("frame 007, detection 0")
                && err.to_string().contains("inverted")
        );
        assert!(run(det(A, f64::NAN, 0.0), 0.7).is_err());
        assert!(run(det(A, 1.0, f64::INFINITY), 0.7).is_err());
        assert_eq!(run(det(A, 1.0, 0.0), 1.0).unwrap_err(), EvalError::BadThreshold(1.0));
        // No cars at all: zero, not NaN.
        let e = evaluate_cars(&[], Difficulty::Easy, 0.7).unwrap();
        assert_eq!((e.cars, e.ap_r40), (0, 0.0));
    }
}
