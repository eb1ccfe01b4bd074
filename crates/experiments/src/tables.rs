//! The tables of the paper's experiments, computed from per-image records.
//! Their serde form is the `metrics.json` layout (the keys users and the
//! report read).

use std::collections::BTreeMap;

use pipeline::metrics::{average_precision, detection_accuracy, oriented_accuracy, Iou, IouCounts};
use serde::Serialize;

use crate::run::{ImageRecord, JointRecord, PoseRecord, ViewRecord};
use crate::spec::{azimuth8_key, AZIMUTH8_RUNS};

/// The IoU thresholds of the detection tables.
pub const THRESHOLDS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

/// Points of the curves over the IoU threshold (0, 0.05, …, 1).
pub const CURVE_POINTS: usize = 21;

/// A value at each of [`THRESHOLDS`], keyed `"0.1"`, `"0.3"`, ….
pub type AtThresholds = BTreeMap<String, f64>;

fn at_thresholds(f: impl Fn(f64) -> f64) -> AtThresholds {
    THRESHOLDS.iter().map(|&t| (format!("{t}"), f(t))).collect()
}

/// The value at threshold `t` of a table made by [`THRESHOLDS`].
pub fn at(values: &AtThresholds, t: f64) -> Option<f64> {
    values.get(&format!("{t}")).copied()
}

fn curve(f: impl Fn(f64) -> f64) -> Vec<f64> {
    (0..CURVE_POINTS).map(|k| f(k as f64 / (CURVE_POINTS - 1) as f64)).collect()
}

/// The median (upper median for even counts: the element at `n / 2` of
/// the sorted values); NaN for none.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Table 1: I/U of each run, by key.
pub type SegTable = BTreeMap<String, Iou>;

/// A row of Table 4 (and the curves of Fig. 6).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseRow {
    /// Images.
    pub images: usize,
    /// Per cent with box overlap ≥ 0.5 and azimuth error < 20°.
    pub oriented_accuracy: f64,
    /// Median azimuth error, degrees.
    pub azimuth_median_error_deg: f64,
    /// Detection accuracy (%) at each threshold.
    pub detection_accuracy: AtThresholds,
    /// VOC AP (%) at each threshold.
    pub ap: AtThresholds,
    /// Detection accuracy over thresholds 0, 0.05, …, 1.
    pub detection_accuracy_curve: Vec<f64>,
    /// AP over thresholds 0, 0.05, …, 1.
    pub ap_curve: Vec<f64>,
    /// Median cells expanded.
    pub expanded_median: f64,
    /// How many images' poses belong to each model of the mixture, in its
    /// order (not written for one model).
    #[serde(skip_serializing_if = "one_model")]
    pub models: Vec<usize>,
}

fn one_model(counts: &[usize]) -> bool {
    counts.len() <= 1
}

/// The detector's own best box, as a row beside Table 4.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DetectorRow {
    /// Images.
    pub images: usize,
    /// Detection accuracy (%) at each threshold.
    pub detection_accuracy: AtThresholds,
    /// VOC AP (%) at each threshold.
    pub ap: AtThresholds,
}

/// Table 4: each pose run by key, and the detector's row (`status` says
/// why the experiment did not run, if it did not).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PoseTable {
    /// The runs.
    #[serde(flatten)]
    pub runs: BTreeMap<String, PoseRow>,
    /// The detector's best box.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detector: Option<DetectorRow>,
    /// Why there are no rows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status: Option<String>,
}

/// Table 3: per cent of views whose 8-way azimuth class is right, by key.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Azimuth8Table {
    /// The runs.
    #[serde(flatten)]
    pub runs: BTreeMap<String, f64>,
    /// Views evaluated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub images: Option<usize>,
    /// Views chosen in all (over every shard).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen: Option<usize>,
    /// Per run, the views whose search ended on its proof of optimality
    /// over the grid rather than on its budget (views recording it only).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub proved_optimal: BTreeMap<String, usize>,
    /// Why there are no rows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status: Option<String>,
}

/// A row of Table 5.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointRow {
    /// Images.
    pub images: usize,
    /// Background I/U (%).
    pub bg: f64,
    /// Car I/U (%).
    pub car: f64,
    /// Their mean.
    pub mean: f64,
    /// Detection accuracy at 0.5 (%).
    pub detection: f64,
    /// Oriented accuracy (%).
    pub oriented: f64,
    /// Mean alternation steps.
    pub iterations_mean: f64,
    /// Median cells expanded.
    pub expanded_median: f64,
}

/// Table 5: each joint run by key.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct JointTable {
    /// The runs.
    #[serde(flatten)]
    pub runs: BTreeMap<String, JointRow>,
    /// Why there are no rows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status: Option<String>,
}

/// Every table of an evaluation.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Tables {
    /// Table 1.
    pub seg_given_gt_pose: SegTable,
    /// Table 4 and Fig. 6.
    pub pose_given_gt_seg: PoseTable,
    /// Table 3.
    pub azimuth8: Azimuth8Table,
    /// Table 5.
    pub joint: JointTable,
}

/// The runs of `key` across images, in image order.
fn runs_of<'a, T>(
    images: &[&'a ImageRecord],
    key: &str,
    get: impl Fn(&'a ImageRecord) -> &'a BTreeMap<String, T>,
) -> Vec<&'a T> {
    images.iter().filter_map(|r| get(r).get(key)).collect()
}

fn pose_row(runs: &[&PoseRecord]) -> PoseRow {
    let ovs: Vec<f64> = runs.iter().map(|p| p.overlap).collect();
    let dets: Vec<(f64, f64, bool)> = runs.iter().map(|p| (p.score, p.overlap, false)).collect();
    let n = runs.len();
    PoseRow {
        images: n,
        oriented_accuracy: oriented_accuracy(
            &runs.iter().map(|p| (p.overlap, p.azimuth_error_deg)).collect::<Vec<_>>(),
        ),
        azimuth_median_error_deg: median(runs.iter().map(|p| p.azimuth_error_deg).collect()),
        detection_accuracy: at_thresholds(|t| detection_accuracy(&ovs, t)),
        ap: at_thresholds(|t| average_precision(&dets, n, t)),
        detection_accuracy_curve: curve(|t| detection_accuracy(&ovs, t)),
        ap_curve: curve(|t| average_precision(&dets, n, t)),
        expanded_median: median(runs.iter().map(|p| p.expanded as f64).collect()),
        models: model_counts(runs.iter().map(|p| p.model)),
    }
}

/// Counts of each model index, up to the largest one seen.
fn model_counts(models: impl Iterator<Item = usize>) -> Vec<usize> {
    let mut counts = Vec::new();
    for m in models {
        if counts.len() <= m {
            counts.resize(m + 1, 0);
        }
        counts[m] += 1;
    }
    counts
}

fn joint_row(runs: &[&JointRecord]) -> JointRow {
    let mut c = IouCounts::default();
    for r in runs {
        c.merge(&r.counts);
    }
    let iou = c.iou();
    let ovs: Vec<f64> = runs.iter().map(|p| p.overlap).collect();
    JointRow {
        images: runs.len(),
        bg: iou.bg,
        car: iou.car,
        mean: iou.mean,
        detection: detection_accuracy(&ovs, 0.5),
        oriented: oriented_accuracy(
            &runs.iter().map(|p| (p.overlap, p.azimuth_error_deg)).collect::<Vec<_>>(),
        ),
        iterations_mean: runs.iter().map(|p| p.iterations as f64).sum::<f64>() / runs.len() as f64,
        expanded_median: median(runs.iter().map(|p| p.expanded as f64).collect()),
    }
}

/// The tables from the records (in any order; they are sorted by index).
/// `views_total` is the number of Table 3 views chosen over all shards.
pub fn summarize(images: &[ImageRecord], views: &[ViewRecord], views_total: usize) -> Tables {
    let mut sorted: Vec<&ImageRecord> = images.iter().collect();
    sorted.sort_by_key(|r| r.index);
    let mut seg: BTreeMap<String, IouCounts> = BTreeMap::new();
    for r in &sorted {
        for (k, c) in &r.seg {
            seg.entry(k.clone()).or_default().merge(c);
        }
    }
    let seg_given_gt_pose = seg.iter().map(|(k, c)| (k.clone(), c.iou())).collect();
    // Experiment 2.
    let pose_images: Vec<&ImageRecord> =
        sorted.iter().copied().filter(|r| !r.pose.is_empty()).collect();
    let mut pose = PoseTable::default();
    if let Some(first) = pose_images.first() {
        for key in first.pose.keys() {
            pose.runs.insert(key.clone(), pose_row(&runs_of(&pose_images, key, |r| &r.pose)));
        }
        let dets: Vec<(f64, f64, bool)> = pose_images
            .iter()
            .filter_map(|r| r.detection.map(|d| (d.score, d.overlap, false)))
            .collect();
        let ovs: Vec<f64> =
            pose_images.iter().map(|r| r.detection.map_or(0.0, |d| d.overlap)).collect();
        let n = pose_images.len();
        pose.detector = Some(DetectorRow {
            images: n,
            detection_accuracy: at_thresholds(|t| detection_accuracy(&ovs, t)),
            ap: at_thresholds(|t| average_precision(&dets, n, t)),
        });
    } else {
        pose.status = Some("not run (--pose-images 0)".into());
    }
    // Experiment 3.
    let joint_images: Vec<&ImageRecord> =
        sorted.iter().copied().filter(|r| !r.joint.is_empty()).collect();
    let mut joint = JointTable::default();
    if let Some(first) = joint_images.first() {
        for key in first.joint.keys() {
            joint.runs.insert(key.clone(), joint_row(&runs_of(&joint_images, key, |r| &r.joint)));
        }
    } else {
        joint.status = Some("not run (--joint-images 0)".into());
    }
    // Table 3.
    let mut azimuth8 = Azimuth8Table::default();
    if views.is_empty() {
        azimuth8.status = Some("not run (no 3DObject-layout set, or --azimuth8-images 0)".into());
    } else {
        for &model in AZIMUTH8_RUNS {
            let key = azimuth8_key(model);
            let ok = views.iter().filter(|v| v.found.get(&key) == Some(&v.label)).count();
            azimuth8.runs.insert(key.clone(), 100.0 * ok as f64 / views.len() as f64);
            if views.iter().any(|v| v.proved.contains_key(&key)) {
                let n = views.iter().filter(|v| v.proved.get(&key) == Some(&true)).count();
                azimuth8.proved_optimal.insert(key, n);
            }
        }
        azimuth8.images = Some(views.len());
        azimuth8.chosen = Some(views_total);
    }
    Tables { seg_given_gt_pose, pose_given_gt_seg: pose, azimuth8, joint }
}

/// Medians of the records' times, for the report.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timing {
    /// Median seconds of each pose run (`pose_<key>_s_median`) and joint
    /// run (`joint_<key>_s_median`).
    pub runs: BTreeMap<String, f64>,
    /// Seconds to prepare a frame.
    pub per_image_frame_s: f64,
    /// Median seconds of a pose search (all runs).
    pub pose_search_s_median: f64,
    /// Median cells of a pose search (all runs).
    pub pose_search_expanded_median: f64,
    /// Median seconds of a joint run (all runs).
    pub joint_run_s_median: f64,
    /// Shards merged.
    pub shards: usize,
    /// Seconds of each shard.
    pub shard_seconds: Vec<f64>,
    /// Seconds in all.
    pub total_s: f64,
}

impl Timing {
    /// The medians of the records (shards and totals left to the caller).
    pub fn of(images: &[ImageRecord]) -> Timing {
        let mut runs = BTreeMap::new();
        if let Some(first) = images.iter().find(|r| !r.pose.is_empty()) {
            for name in first.pose.keys() {
                let v = images.iter().filter_map(|r| r.pose.get(name)).map(|p| p.seconds);
                runs.insert(format!("pose_{name}_s_median"), median(v.collect()));
            }
        }
        if let Some(first) = images.iter().find(|r| !r.joint.is_empty()) {
            for name in first.joint.keys() {
                let v = images.iter().filter_map(|r| r.joint.get(name)).map(|p| p.seconds);
                runs.insert(format!("joint_{name}_s_median"), median(v.collect()));
            }
        }
        let pose = || images.iter().flat_map(|r| r.pose.values());
        Timing {
            runs,
            per_image_frame_s: median(images.iter().map(|r| r.frame_seconds).collect()),
            pose_search_s_median: median(pose().map(|p| p.seconds).collect()),
            pose_search_expanded_median: median(pose().map(|p| p.expanded as f64).collect()),
            joint_run_s_median: median(
                images.iter().flat_map(|r| r.joint.values().map(|p| p.seconds)).collect(),
            ),
            ..Timing::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::DetectionRecord;

    fn counts(i: [u64; 2], u: [u64; 2]) -> IouCounts {
        IouCounts { intersection: i, union: u }
    }

    fn pose(overlap: f64, err: f64, score: f64, expanded: u64) -> PoseRecord {
        PoseRecord {
            azimuth_deg: 0.0,
            overlap,
            azimuth_error_deg: err,
            score,
            expanded,
            seconds: 0.1,
            model: 0,
        }
    }

    /// The tables of hand-built records, every value worked out by hand:
    /// pooled I/U, the pose row's oriented accuracy, median (upper, for
    /// an even count), detection accuracy and AP, the detector's row, the
    /// joint row, Table 3, and the order of the records not mattering.
    #[test]
    fn summarize_gives_the_tables_worked_out_by_hand() {
        let key = "shape".to_string();
        let joint = |c: IouCounts, overlap: f64, err: f64, it: usize| JointRecord {
            counts: c,
            overlap,
            azimuth_error_deg: err,
            energy: -1.0,
            iterations: it,
            expanded: 10 * it as u64,
            seconds: 0.2,
        };
        let mut a = ImageRecord { index: 0, id: "a".into(), ..ImageRecord::default() };
        a.seg.insert("volume".into(), counts([90, 10], [100, 20]));
        a.pose.insert(key.clone(), pose(0.8, 10.0, 0.9, 100));
        a.joint.insert("am".into(), joint(counts([50, 30], [60, 40]), 0.6, 5.0, 2));
        a.detection = Some(DetectionRecord { bbox: [0.0; 4], score: 2.0, overlap: 0.7 });
        let mut b = ImageRecord { index: 1, id: "b".into(), ..ImageRecord::default() };
        b.seg.insert("volume".into(), counts([10, 30], [20, 80]));
        // b's pose belongs to the third model of a mixture.
        b.pose.insert(key.clone(), PoseRecord { model: 2, ..pose(0.4, 30.0, 0.95, 300) });
        b.joint.insert("am".into(), joint(counts([20, 10], [40, 10]), 0.5, 1.0, 4));
        b.detection = Some(DetectionRecord { bbox: [0.0; 4], score: 1.0, overlap: 0.2 });
        let views = [
            ViewRecord { index: 0, label: 3, ..ViewRecord::default() },
            ViewRecord { index: 1, label: 5, ..ViewRecord::default() },
        ];
        let mut views = views.to_vec();
        let k8 = azimuth8_key(AZIMUTH8_RUNS[0]);
        views[0].found.insert(k8.clone(), 3);
        views[1].found.insert(k8.clone(), 4);
        views[0].proved.insert(k8.clone(), true);
        views[1].proved.insert(k8.clone(), false);
        let t = summarize(&[b.clone(), a.clone()], &views, 5);
        // Table 1 pools the counts: bg (90+10)/(100+20), car (10+30)/(20+80).
        let v = t.seg_given_gt_pose["volume"];
        assert!((v.bg - 100.0 * 100.0 / 120.0).abs() < 1e-9);
        assert!((v.car - 40.0).abs() < 1e-9);
        assert!((v.mean - 0.5 * (v.bg + v.car)).abs() < 1e-12);
        // Table 4: one of two oriented (a: 0.8 > 0.5 and 10° < 20°), the
        // upper median of {10, 30} is 30, one of two at overlap ≥ 0.5.
        let p = &t.pose_given_gt_seg.runs[&key];
        assert_eq!(p.images, 2);
        assert_eq!(p.oriented_accuracy, 50.0);
        assert_eq!(p.azimuth_median_error_deg, 30.0);
        assert_eq!(at(&p.detection_accuracy, 0.5), Some(50.0));
        assert_eq!(at(&p.detection_accuracy, 0.3), Some(100.0));
        // AP at 0.5 ranks b (0.95, a miss) above a (0.9, a hit): rec 0, ½;
        // prec 0, ½ → ½·½ = 25.
        assert!((at(&p.ap, 0.5).unwrap() - 25.0).abs() < 1e-9);
        assert!((at(&p.ap, 0.3).unwrap() - 100.0).abs() < 1e-9);
        assert_eq!(p.expanded_median, 300.0);
        // One pose of the first model, none of the second, one of the third.
        assert_eq!(p.models, [1, 0, 1]);
        assert_eq!(model_counts([0, 0].into_iter()), [2]);
        assert!(model_counts(std::iter::empty()).is_empty());
        assert_eq!(p.detection_accuracy_curve.len(), CURVE_POINTS);
        assert_eq!(p.detection_accuracy_curve[0], 100.0);
        assert_eq!(p.detection_accuracy_curve[CURVE_POINTS - 1], 0.0);
        // The detector's row: its boxes overlap 0.7 and 0.2, a scoring
        // above b: AP at 0.5 is ½ (found first, half the positives).
        let d = t.pose_given_gt_seg.detector.as_ref().unwrap();
        assert_eq!(at(&d.detection_accuracy, 0.5), Some(50.0));
        assert!((at(&d.ap, 0.5).unwrap() - 50.0).abs() < 1e-9);
        // Table 5 pools counts: bg 70/100, car 40/50; detection at 0.5
        // counts b's 0.5, oriented does not (> 0.5).
        let j = &t.joint.runs["am"];
        assert!((j.bg - 70.0).abs() < 1e-9 && (j.car - 80.0).abs() < 1e-9);
        assert_eq!((j.detection, j.oriented), (100.0, 50.0));
        assert_eq!((j.iterations_mean, j.expanded_median), (3.0, 40.0));
        // Table 3: one view of two right, five chosen in all.
        assert_eq!(t.azimuth8.runs[&k8], 50.0);
        assert_eq!((t.azimuth8.images, t.azimuth8.chosen), (Some(2), Some(5)));
        // One of the two searches ended on its proof; records without the
        // field count nothing.
        assert_eq!(t.azimuth8.proved_optimal, BTreeMap::from([(k8.clone(), 1)]));
        let old: Vec<ViewRecord> =
            views.iter().map(|v| ViewRecord { proved: BTreeMap::new(), ..v.clone() }).collect();
        assert!(summarize(&[], &old, 5).azimuth8.proved_optimal.is_empty());
        // The same tables whatever the records' order.
        assert_eq!(summarize(&[a, b], &views, 5), t);
        // Medians: upper for even counts, NaN for none.
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(median(vec![2.0, 1.0, 3.0]), 2.0);
        assert!(median(Vec::new()).is_nan());
        // Nothing run: each table says why.
        let empty = summarize(&[], &[], 0);
        assert!(empty.pose_given_gt_seg.status.is_some() && empty.joint.status.is_some());
        assert!(empty.azimuth8.status.is_some() && empty.seg_given_gt_pose.is_empty());
    }
}
