//! Integration tests of the experiments: the tables of hand-built records
//! with known answers, the run specs' keys, and the three experiments on a
//! small rendered scene end to end.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;

use experiments::{
    at, median, summarize, DetectionRecord, ImageRecord, JointRecord, PoseRecord, ViewRecord,
    JOINT_RUNS, POSE_RUNS, SEG_RUNS,
};
use pipeline::metrics::IouCounts;

fn pose_record(overlap: f64, azimuth_error_deg: f64, score: f64, expanded: u64) -> PoseRecord {
    PoseRecord {
        azimuth_deg: 0.0,
        overlap,
        azimuth_error_deg,
        score,
        expanded,
        seconds: 0.1,
        model: 0,
    }
}

/// Four images whose Table 4 and Table 5 figures are worked out by hand.
fn records() -> Vec<ImageRecord> {
    let runs = [
        (0.6, 10.0, 4.0, 10u64),
        (0.4, 5.0, 3.0, 20),
        (0.8, 25.0, 2.0, 30),
        (0.55, 19.99, 1.0, 40),
    ];
    runs.iter()
        .enumerate()
        .map(|(i, &(ov, err, score, cells))| {
            let mut r = ImageRecord { index: i, id: format!("img{i}"), ..ImageRecord::default() };
            r.seg.insert(
                "volume".into(),
                IouCounts { intersection: [100, 10 * i as u64], union: [110, 20 * i as u64 + 5] },
            );
            r.pose.insert("volume".into(), pose_record(ov, err, score, cells));
            r.detection = Some(DetectionRecord { bbox: [0.0; 4], score, overlap: ov });
            r.joint.insert(
                "am_volume".into(),
                JointRecord {
                    counts: IouCounts { intersection: [50, 5], union: [60, 10] },
                    overlap: ov,
                    azimuth_error_deg: err,
                    energy: -1.0,
                    iterations: i + 1,
                    expanded: cells,
                    seconds: 1.0,
                },
            );
            r
        })
        .collect()
}

#[test]
fn the_tables_of_hand_built_records_are_the_worked_answers() {
    let mut images = records();
    // The order of the records does not matter.
    images.reverse();
    let views = vec![
        ViewRecord {
            index: 0,
            label: 2,
            found: BTreeMap::from([("volume".into(), 2)]),
            ..ViewRecord::default()
        },
        ViewRecord {
            index: 1,
            label: 3,
            found: BTreeMap::from([("volume".into(), 4)]),
            ..ViewRecord::default()
        },
    ];
    let t = summarize(&images, &views, 5);
    // Table 1: pooled counts, 0+10+20+30 over 5+25+45+65.
    let car = t.seg_given_gt_pose["volume"].car;
    assert!((car - 100.0 * 60.0 / 140.0).abs() < 1e-12, "{car}");
    // Table 4: detection accuracy @0.5 counts overlaps ≥ 0.5 (3 of 4);
    // oriented needs overlap > 0.5 and an error < 20° (images 0 and 3).
    let v = &t.pose_given_gt_seg.runs["volume"];
    assert_eq!(v.images, 4);
    assert_eq!(at(&v.detection_accuracy, 0.5), Some(75.0));
    assert_eq!(v.oriented_accuracy, 50.0);
    // AP @0.5 by confidence 4 (TP), 3 (FP), 2 (TP), 1 (TP) of 4 cars:
    // 0.25·1 + 0.25·0.75 + 0.25·0.75 = 0.625.
    assert!((at(&v.ap, 0.5).unwrap() - 62.5).abs() < 1e-9);
    // Medians of even counts are upper medians.
    assert_eq!(v.azimuth_median_error_deg, 19.99);
    assert_eq!(v.expanded_median, 30.0);
    assert_eq!(v.detection_accuracy_curve.len(), experiments::CURVE_POINTS);
    assert_eq!(v.detection_accuracy_curve[0], 100.0);
    let d = t.pose_given_gt_seg.detector.as_ref().unwrap();
    assert_eq!(at(&d.detection_accuracy, 0.5), Some(75.0));
    // Table 5.
    let j = &t.joint.runs["am_volume"];
    assert_eq!((j.images, j.car, j.detection, j.oriented), (4, 50.0, 75.0, 50.0));
    assert_eq!(j.iterations_mean, 2.5);
    // Table 3: one of two views in the right class.
    assert_eq!(t.azimuth8.runs["volume"], 50.0);
    assert_eq!((t.azimuth8.images, t.azimuth8.chosen), (Some(2), Some(5)));
    assert!(median(vec![]).is_nan());
}

#[test]
fn tables_of_experiments_that_did_not_run_say_so() {
    let mut images = records();
    for r in &mut images {
        r.pose.clear();
        r.joint.clear();
    }
    let t = summarize(&images, &[], 0);
    assert!(t.pose_given_gt_seg.runs.is_empty() && t.pose_given_gt_seg.status.is_some());
    assert!(t.joint.runs.is_empty() && t.joint.status.is_some());
    assert!(t.azimuth8.status.is_some());
    // The serde form is the metrics.json layout: a status key, no rows.
    let v = serde_json::to_value(&t).unwrap();
    assert!(v["pose_given_gt_seg"]["status"].is_string());
    assert!(v["pose_given_gt_seg"].get("detector").is_none());
}

#[test]
fn the_metrics_layout_keeps_its_keys() {
    let t = summarize(&records(), &[], 0);
    let v = serde_json::to_value(&t).unwrap();
    let volume = &v["pose_given_gt_seg"]["volume"];
    for k in [
        "images",
        "oriented_accuracy",
        "azimuth_median_error_deg",
        "detection_accuracy",
        "ap",
        "detection_accuracy_curve",
        "ap_curve",
        "expanded_median",
    ] {
        assert!(volume.get(k).is_some(), "pose row lacks {k}");
    }
    assert_eq!(volume["detection_accuracy"]["0.5"], 75.0);
    assert!(v["pose_given_gt_seg"]["detector"]["ap"]["0.9"].is_number());
    assert!(v["seg_given_gt_pose"]["volume"]["mean"].is_number());
    assert!(v["joint"]["am_volume"]["iterations_mean"].is_number());
}

#[test]
fn run_keys_are_the_paper_tables_rows() {
    let keys: Vec<String> = POSE_RUNS.iter().map(|r| r.key()).collect();
    assert_eq!(keys, ["no_seg", "shape", "volume", "no_seg_box", "shape_box", "volume_box"]);
    let keys: Vec<String> = JOINT_RUNS.iter().map(|r| r.key()).collect();
    assert_eq!(keys, ["b1_shape", "b1_volume", "b2_shape", "b2_volume", "am_shape", "am_volume"]);
    let keys: Vec<&str> = SEG_RUNS.iter().map(|r| r.key()).collect();
    assert_eq!(keys, ["unary", "unary_pairwise", "projected_wireframe", "shape", "volume"]);
    let exact =
        experiments::PoseRunSpec { leaf: Some(pipeline::LeafValue::CentreScore), ..POSE_RUNS[5] };
    assert_eq!(exact.key(), "volume_box_exact");
    assert_eq!(exact.paper_oriented(), None);
    assert_eq!(POSE_RUNS[5].paper_oriented(), Some(28.31));
}

/// A run with a leaf value of its own changes the leaf alone: the model's
/// refinement of that kind stays (so the run compares leaf values, not
/// leaf values and refinement at once), and No-Seg keeps `base`.
#[test]
fn a_runs_own_leaf_keeps_the_models_refinement() {
    use pipeline::{LeafValue, ModelKind, PoseParams, RefineParams};
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/default");
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let [m, w, u, d] = pipeline::MODEL_FILES;
    let mut model =
        pipeline::Model::from_files(&read(m), &read(w), &read(u), Some(&read(d))).unwrap().0;
    model.pose_refine = [ModelKind::Volume].into();
    let base = PoseParams { leaf_value: LeafValue::Bound, ..PoseParams::default() };
    for (run, refined) in [(2, true), (5, true), (1, false), (0, false)] {
        let own = experiments::PoseRunSpec { leaf: Some(LeafValue::PooledShape), ..POSE_RUNS[run] };
        let p = own.search(&model, &base);
        assert_eq!(p.leaf_value, LeafValue::PooledShape, "{}", own.key());
        assert_eq!(p.refine, refined.then(RefineParams::default), "{}", own.key());
        // Without a leaf of its own the run has the model's leaf, refined alike.
        let plain = POSE_RUNS[run].search(&model, &base);
        assert_eq!(plain.refine, p.refine, "{}", POSE_RUNS[run].key());
    }
    model.pose_refine.clear();
    let own = experiments::PoseRunSpec { leaf: Some(LeafValue::CentreScore), ..POSE_RUNS[5] };
    assert_eq!(own.search(&model, &base).refine, None);
}

mod end_to_end;

#[test]
fn the_kitti_table_of_hand_built_cars() {
    use datasets::kitti::Difficulty;
    use experiments::{kitti_table, KittiCarRecord, KittiPoseRecord};
    let car = |i: usize, d: Difficulty, err: f64, depth_err: f64| KittiCarRecord {
        frame: "000001".into(),
        object: i,
        difficulty: d,
        alpha_deg: 0.0,
        depth_m: 20.0,
        view: None,
        runs: BTreeMap::from([(
            "volume".to_string(),
            KittiPoseRecord {
                pose: geometry::Pose {
                    azimuth: 0.0,
                    elevation: 1.0,
                    tilt: 0.0,
                    depth: 20.0,
                    u: 0.0,
                    v: 0.0,
                },
                azimuth_deg: err,
                azimuth_error_deg: err,
                depth_error_m: depth_err,
                expanded: 10,
                seconds: 0.5,
            },
        )]),
    };
    let cars = [
        car(0, Difficulty::Easy, 10.0, 1.0),
        car(1, Difficulty::Easy, 30.0, 2.0),
        car(2, Difficulty::Easy, 170.0, 5.0),
        car(3, Difficulty::Moderate, 90.0, 8.0),
    ];
    let truth = datasets::kitti::parse_labels(concat!(
        "Car 0.00 0 0.10 100.00 100.00 300.00 200.00 1.5 1.6 4.0 1.0 1.6 12.0 1.57\n",
        "Car 0.00 0 -1.20 500.00 100.00 700.00 200.00 1.5 1.6 4.0 -3.0 1.6 12.0 -1.5\n",
    ))
    .unwrap();
    let det = |bbox: [f64; 4], score: f64, alpha_deg: f64| experiments::KittiDetectionRecord {
        bbox,
        score,
        view: None,
        pose: cars[0].runs["volume"].pose,
        alpha_deg,
        expanded: 5,
        seconds: 0.1,
    };
    let frame = experiments::KittiFrameRecord {
        frame: "000001".into(),
        truth,
        cars: cars.to_vec(),
        detections: vec![
            // The first car, its α found back to front.
            det([101.0, 101.0, 299.0, 199.0], 3.0, 0.10f64.to_degrees() + 180.0),
            // A false positive between the two.
            det([320.0, 90.0, 480.0, 210.0], 2.0, 0.0),
            // The second car, 62 % IoU: a hit at 0.5 only, α right.
            det([500.0, 100.0, 700.0, 162.0], 1.0, -1.2f64.to_degrees()),
        ],
    };
    let t = kitti_table(std::slice::from_ref(&frame), 1).unwrap();
    assert_eq!(t.detections, 3);
    let row = |o: f64| {
        t.detection.iter().find(|r| r.difficulty == Difficulty::Easy && r.min_overlap == o).unwrap()
    };
    // IoU 0.7: one car of two found, first in rank: precision 1 to recall
    // 1/2 (21 of 41 points, 20 of the 40 above 0).
    let r = row(0.7);
    assert_eq!(r.cars, 2);
    assert!((r.ap_r40 - 50.0).abs() < 1e-9, "{r:?}");
    assert!(r.aos_r40.abs() < 1e-9, "the found car's α is 180° off: {r:?}");
    // IoU 0.5: then the second at rank 3: precision 2/3 at recall 1.
    let r = row(0.5);
    assert!((r.ap_r40 - 100.0 * (20.0 + 20.0 * 2.0 / 3.0) / 40.0).abs() < 1e-9, "{r:?}");
    // Orientation: 0 at the first threshold, (0 + 1)/3 at the second; each
    // point takes the best at a recall at least its own.
    assert!((r.aos_r40 - 100.0 / 3.0).abs() < 1e-9, "{r:?}");
    let t =
        kitti_table(&[experiments::KittiFrameRecord { detections: vec![], ..frame }], 1).unwrap();
    assert!(t.detection.is_empty());
    let e = &t.easy["volume"];
    // 30° itself counts as within 30°.
    assert_eq!((e.cars, e.azimuth_median_error_deg, e.depth_median_error_m), (3, 30.0, 2.0));
    assert!((e.within_30_deg - 200.0 / 3.0).abs() < 1e-12);
    let m = &t.moderate["volume"];
    assert_eq!((m.cars, m.within_30_deg, m.azimuth_median_error_deg), (4, 50.0, 90.0));
    assert_eq!(t.easy["no_seg"].cars, 0, "a run the records lack has no cars");
}

#[test]
fn the_precision_recall_point_of_worked_histograms() {
    use experiments::precision_recall_point;
    // Perfect separation: every car pixel scores above every background.
    assert_eq!(precision_recall_point(&[[0, 10], [10, 0]]), 100.0);
    // No information: precision and recall meet at the car share, 50 %.
    assert_eq!(precision_recall_point(&[[5, 5], [5, 5]]), 50.0);
    // 8 of 10 car pixels in the top bin with 2 background ones: P = R = 0.8.
    assert!((precision_recall_point(&[[2, 38], [8, 2]]) - 80.0).abs() < 1e-12);
    assert_eq!(precision_recall_point(&[[0, 4]]), 0.0, "no car pixels");
}

#[test]
fn the_stanford_table_of_hand_built_crops() {
    use experiments::{stanford_table, StanfordRecord};
    let crop = |truth: f64, found: f64| StanfordRecord {
        fname: String::new(),
        azimuth_deg: truth,
        label: pipeline::metrics::azimuth8(truth.to_radians()),
        found_deg: BTreeMap::from([("am_volume".to_string(), found)]),
        poses: BTreeMap::new(),
        seconds: 1.0,
    };
    // 22° off is the same class; 23° off is the next; the 8-way bins are
    // centred on multiples of 45°.
    let t = stanford_table(&[
        crop(0.0, 22.0),
        crop(90.0, 113.0),
        crop(180.0, -175.0),
        crop(-90.0, 90.0),
    ]);
    let r = t["am_volume"];
    assert_eq!((r.crops, r.azimuth8_accuracy), (4, 50.0));
    assert!((r.azimuth_median_error_deg - 23.0).abs() < 1e-9);
    assert_eq!(t["no_seg"].crops, 0);
}
