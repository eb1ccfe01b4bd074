//! Evaluation measures (specs/09): dataset-level intersection over union
//! for background and car; the VOC box overlap, detection accuracy and
//! average precision (`VOCap`); the circular azimuth error, oriented
//! detection accuracy and the 8-way azimuth class.

use serde::{Deserialize, Serialize};

use crate::labels::PixelMask;

/// Intersection and union pixel counts of both classes, summed over a
/// dataset (the VOC measure: I/U of the sums, not the mean of per-image
/// ratios).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IouCounts {
    /// `[bg, car]` intersections.
    pub intersection: [u64; 2],
    /// `[bg, car]` unions.
    pub union: [u64; 2],
}

/// I/U in per cent, as the paper's tables.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Iou {
    /// Background.
    pub bg: f64,
    /// Car.
    pub car: f64,
    /// Their mean.
    pub mean: f64,
}

impl IouCounts {
    /// Adds one image: `predicted` and `truth` car masks; pixels where
    /// `void` is true are ignored.
    ///
    /// # Panics
    /// If the masks differ in length (a programming error).
    pub fn add(&mut self, predicted: &[bool], truth: &[bool], void: Option<&[bool]>) {
        assert_eq!(predicted.len(), truth.len(), "masks of one image");
        for (k, (&p, &t)) in predicted.iter().zip(truth).enumerate() {
            if void.is_some_and(|v| v[k]) {
                continue;
            }
            for (c, want) in [(0usize, false), (1, true)] {
                let (pc, tc) = (p == want, t == want);
                if pc && tc {
                    self.intersection[c] += 1;
                }
                if pc || tc {
                    self.union[c] += 1;
                }
            }
        }
    }

    /// Adds the counts of another set.
    pub fn merge(&mut self, o: &IouCounts) {
        for c in 0..2 {
            self.intersection[c] += o.intersection[c];
            self.union[c] += o.union[c];
        }
    }

    /// The I/U of both classes in per cent (100 for a class absent from
    /// both predictions and truth).
    pub fn iou(&self) -> Iou {
        let r = |c: usize| {
            if self.union[c] == 0 {
                100.0
            } else {
                100.0 * self.intersection[c] as f64 / self.union[c] as f64
            }
        };
        let (bg, car) = (r(0), r(1));
        Iou { bg, car, mean: 0.5 * (bg + car) }
    }
}

pub use detector::voc_overlap;

/// Per cent of images whose estimate overlaps the truth by at least `t`
/// (the paper's detection accuracy; one car and one estimate per image).
pub fn detection_accuracy(overlaps: &[f64], t: f64) -> f64 {
    if overlaps.is_empty() {
        return 0.0;
    }
    100.0 * overlaps.iter().filter(|&&o| o >= t).count() as f64 / overlaps.len() as f64
}

/// VOC 2010+ average precision (`VOCap`) in per cent of detections given
/// as `(confidence, overlap with the image's one ground truth, difficult)`
/// for `npos` non-difficult ground truths: detections sorted by confidence
/// (descending; ties keep their order), TP if the overlap is ≥ `t` and the
/// image's truth is not difficult, difficult ones ignored; precision made
/// non-increasing from the right and summed over the recall steps.
pub fn average_precision(detections: &[(f64, f64, bool)], npos: usize, t: f64) -> f64 {
    if npos == 0 {
        return 0.0;
    }
    let mut order: Vec<usize> = (0..detections.len()).collect();
    order.sort_by(|&a, &b| detections[b].0.total_cmp(&detections[a].0).then(a.cmp(&b)));
    let (mut tp, mut fp) = (0.0, 0.0);
    let (mut rec, mut prec) = (vec![0.0], vec![0.0]);
    for i in order {
        let (_, ov, difficult) = detections[i];
        if difficult && ov >= t {
            continue; // "don't care"
        }
        if ov >= t {
            tp += 1.0;
        } else {
            fp += 1.0;
        }
        rec.push(tp / npos as f64);
        prec.push(tp / (tp + fp));
    }
    rec.push(1.0);
    prec.push(0.0);
    for i in (0..prec.len() - 1).rev() {
        prec[i] = prec[i].max(prec[i + 1]);
    }
    let mut ap = 0.0;
    for i in 1..rec.len() {
        if rec[i] != rec[i - 1] {
            ap += (rec[i] - rec[i - 1]) * prec[i];
        }
    }
    100.0 * ap
}

/// Circular azimuth error in degrees, in `[0, 180]`.
pub fn azimuth_error_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).to_degrees().rem_euclid(360.0);
    d.min(360.0 - d)
}

/// Per cent of images with overlap > 0.5 and azimuth error < 20° (the
/// paper's oriented detection accuracy), from `(overlap, azimuth error in
/// degrees)` pairs.
pub fn oriented_accuracy(results: &[(f64, f64)]) -> f64 {
    if results.is_empty() {
        return 0.0;
    }
    100.0 * results.iter().filter(|(o, e)| *o > 0.5 && *e < 20.0).count() as f64
        / results.len() as f64
}

/// The 8-way azimuth class of an azimuth (radians, any turn): the nearest
/// of 0°, 45°, …, 315°. An azimuth half-way between two (22.5° + k·45°)
/// goes to the larger, the same for every representation of the angle
/// (−22.5° and 337.5° are both class 0).
pub fn azimuth8(a: f64) -> usize {
    let d = a.to_degrees().rem_euclid(360.0);
    ((d / 45.0 + 0.5).floor() as i64).rem_euclid(8) as usize
}

/// Boundary recall counts `[hits, boundary pixels]`: the true car
/// boundary's pixels (a car pixel with a 4-neighbour of background, or
/// the reverse; void pixels left out) that lie within chessboard distance
/// `tolerance` of the predicted mask's boundary.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] when the masks differ in size.
pub fn boundary_recall_counts(
    predicted: &PixelMask,
    truth: &[bool],
    void: Option<&[bool]>,
    tolerance: u32,
) -> crate::Result<[u64; 2]> {
    let (w, h) = (predicted.width() as usize, predicted.height() as usize);
    if truth.len() != w * h || void.is_some_and(|v| v.len() != w * h) {
        return Err(crate::error::invalid(
            "boundary recall",
            format!("truth of {} pixels for a {w}×{h} mask", truth.len()),
        ));
    }
    let near = crate::boundary::boundary_band(predicted, tolerance);
    let mut counts = [0u64; 2];
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            if void.is_some_and(|v| v[p]) {
                continue;
            }
            let l = truth[p];
            let other = |q: usize| truth[q] != l && !void.is_some_and(|v| v[q]);
            let edge = (x + 1 < w && other(p + 1))
                || (x > 0 && other(p - 1))
                || (y + 1 < h && other(p + w))
                || (y > 0 && other(p - w));
            if edge {
                counts[1] += 1;
                counts[0] += u64::from(near[p]);
            }
        }
    }
    Ok(counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_metrics_by_hand() {
        // Identical boxes; half-overlapping boxes of 10×10 pixels.
        assert_eq!(voc_overlap([0.0, 0.0, 9.0, 9.0], [0.0, 0.0, 9.0, 9.0]), 1.0);
        let o = voc_overlap([0.0, 0.0, 9.0, 9.0], [5.0, 0.0, 14.0, 9.0]);
        assert!((o - 50.0 / 150.0).abs() < 1e-12);
        assert_eq!(voc_overlap([0.0, 0.0, 4.0, 4.0], [6.0, 6.0, 9.0, 9.0]), 0.0);
        assert_eq!(detection_accuracy(&[0.9, 0.4, 0.6, 0.1], 0.5), 50.0);
        // AP: detections (conf, overlap): TP at 0.9, FP at 0.8, TP at 0.7,
        // npos 3. rec = 1/3, 1/3, 2/3; prec = 1, 1/2, 2/3; after the
        // envelope: 1, 2/3, 2/3 → AP = 1/3·1 + 1/3·2/3 = 5/9.
        let d = [(0.9, 0.8, false), (0.8, 0.2, false), (0.7, 0.6, false)];
        assert!((average_precision(&d, 3, 0.5) - 500.0 / 9.0).abs() < 1e-9);
        // A difficult truth detected is ignored, not a false positive.
        let d2 = [(0.9, 0.8, false), (0.85, 0.9, true), (0.7, 0.6, false)];
        assert!((average_precision(&d2, 2, 0.5) - 100.0).abs() < 1e-9);
        assert!(
            (azimuth_error_deg(170f64.to_radians(), (-170f64).to_radians()) - 20.0).abs() < 1e-9
        );
        assert_eq!(oriented_accuracy(&[(0.6, 10.0), (0.6, 25.0), (0.4, 5.0), (0.51, 19.9)]), 50.0);
        assert_eq!(
            (azimuth8(0.0), azimuth8(100f64.to_radians()), azimuth8((-30f64).to_radians())),
            (0, 2, 7)
        );
    }

    /// Hand-built cases with known answers, at the edges the tables rely
    /// on.
    #[test]
    fn golden_cases_at_the_edges() {
        // AP with a three-way tie: ties keep their order (TP, FP, TP of 2
        // positives): rec ½, ½, 1; prec 1, ½, ⅔; envelope 1, ⅔, ⅔ →
        // ½·1 + ½·⅔ = ⅚.
        let tie = [(0.9, 0.8, false), (0.9, 0.1, false), (0.9, 0.7, false)];
        assert!((average_precision(&tie, 2, 0.5) - 250.0 / 3.0).abs() < 1e-9);
        // The other order of the same scores would give 100: the order is
        // the input's, not the overlaps'.
        let tie2 = [(0.9, 0.8, false), (0.9, 0.7, false), (0.9, 0.1, false)];
        assert!((average_precision(&tie2, 2, 0.5) - 100.0).abs() < 1e-9);
        // No positives, no detections, or only false ones: 0.
        assert_eq!(average_precision(&tie, 0, 0.5), 0.0);
        assert_eq!(average_precision(&[], 3, 0.5), 0.0);
        assert_eq!(average_precision(&[(0.5, 0.2, false), (0.4, 0.0, false)], 2, 0.5), 0.0);
        // Half the positives found, each first: AP ½.
        assert!((average_precision(&[(0.9, 0.9, false)], 2, 0.5) - 50.0).abs() < 1e-9);
        // An overlap exactly at the threshold counts, for AP and accuracy.
        assert_eq!(average_precision(&[(0.9, 0.5, false)], 1, 0.5), 100.0);
        assert_eq!(detection_accuracy(&[0.5, 0.4999, 0.7], 0.5), 200.0 / 3.0);
        assert_eq!(detection_accuracy(&[], 0.5), 0.0);
        // Oriented accuracy: overlap strictly above 0.5 and error strictly
        // below 20° (specs/09 §3).
        assert_eq!(oriented_accuracy(&[(0.5, 0.0)]), 0.0);
        assert_eq!(oriented_accuracy(&[(0.9, 20.0)]), 0.0);
        assert_eq!(oriented_accuracy(&[(0.5001, 19.999)]), 100.0);
        assert_eq!(oriented_accuracy(&[]), 0.0);
        // The circular error wraps at ±180°.
        assert!((azimuth_error_deg(0.0, 190f64.to_radians()) - 170.0).abs() < 1e-9);
        assert!((azimuth_error_deg(3.0 * std::f64::consts::PI, 0.0) - 180.0).abs() < 1e-9);
        // The 8-way class at the ±22.5° edges, in every turn.
        let c = |deg: f64| azimuth8(deg.to_radians());
        assert_eq!([c(22.4), c(22.6), c(-22.4), c(-22.6)], [0, 1, 0, 7]);
        assert_eq!([c(22.5), c(67.5), c(-22.5), c(337.5), c(337.4)], [1, 2, 0, 0, 7]);
        assert_eq!([c(360.0), c(720.0 + 90.0), c(-180.0), c(180.0)], [0, 2, 4, 4]);
    }

    #[test]
    fn iou_by_hand() {
        let mut c = IouCounts::default();
        // truth: car on 0..4; prediction: car on 2..6 (of 10 pixels).
        let t: Vec<bool> = (0..10).map(|i| i < 4).collect();
        let p: Vec<bool> = (0..10).map(|i| (2..6).contains(&i)).collect();
        c.add(&p, &t, None);
        // car: I = 2, U = 6; bg: I = 4 (6..10), U = 8 (0..2, 4..10).
        assert_eq!(c.intersection, [4, 2]);
        assert_eq!(c.union, [8, 6]);
        let r = c.iou();
        assert!((r.car - 100.0 / 3.0).abs() < 1e-12 && (r.bg - 50.0).abs() < 1e-12);
        // Dataset-level: sums, not means of ratios.
        let mut d = c;
        d.add(&[true; 10], &[true; 10], None);
        assert_eq!(d.intersection, [4, 12]);
        assert!((d.iou().car - 75.0).abs() < 1e-12);
        // Void pixels are skipped.
        let mut v = IouCounts::default();
        v.add(&p, &t, Some(&[true, true, true, true, false, false, false, false, false, false]));
        assert_eq!(v.union, [6, 2]);
    }
}
