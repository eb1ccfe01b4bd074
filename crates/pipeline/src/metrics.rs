//! Evaluation measures (specs/09): dataset-level intersection over union
//! for background and car.

use serde::{Deserialize, Serialize};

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

#[cfg(test)]
mod tests {
    use super::*;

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
