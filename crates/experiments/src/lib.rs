//! The paper's experiments as typed library code.
//!
//! Each experiment is a function from (a prepared sample, an
//! [`pipeline::Estimator`] holding the model and its search settings, a
//! [`Plan`]) to a per-image record ([`ImageRecord`], [`ViewRecord`]);
//! [`summarize`] turns the records of a split into typed [`Tables`]:
//!
//! 1. segmentation given the true pose (Table 1: [`SEG_RUNS`]);
//! 2. pose given the true segmentation (Table 4, Fig. 6: [`POSE_RUNS`],
//!    each a [`PoseRunSpec`] of pose terms, box prior and leaf value), and
//!    the 8-way azimuth of Table 3 ([`azimuth8_view`]);
//! 3. joint inference (Table 5: [`JOINT_RUNS`]).
//!
//! And on real photos: [`ig02_image`] (IG02 street photos: I/U with the
//! occluded parts void, and the unaries' precision = recall point),
//! summarised by [`ig02_table`]; [`stanford_crop`] (Stanford-Cars-3D
//! crops given as the box: 8-way azimuth), by [`stanford_table`];
//! [`kitti_frame`] (KITTI cars given their true box,
//! with the frame's own camera: azimuth against `α`, depth), summarised by
//! [`kitti_table`].
//!
//! A run is a typed spec whose [`key`](PoseRunSpec::key) names it in
//! `metrics.json`; adding a run to a table is one line in its list. The
//! paper's reference numbers sit beside the specs ([`paper_table1`],
//! [`PAPER_TABLE4`], [`paper_table3`]). Records merge: slices of a split
//! evaluated on different machines give the tables of one run.
//!
//! The crate knows nothing of the command line, of files (the caller reads
//! the data: a [`datasets::Sample`] is the input) or of how reports are
//! rendered.
//!
//! # Example
//!
//! Tables from two hand-made records: the pooled I/U of Table 1 is that of
//! the summed pixel counts, not the mean of the images' I/U.
//!
//! ```
//! use experiments::{summarize, ImageRecord};
//! use pipeline::metrics::IouCounts;
//!
//! let record = |index, inter: u64, union: u64| {
//!     let mut r = ImageRecord { index, ..ImageRecord::default() };
//!     r.seg.insert("volume".into(), IouCounts { intersection: [90, inter], union: [100, union] });
//!     r
//! };
//! let tables = summarize(&[record(0, 10, 20), record(1, 30, 40)], &[], 0);
//! let volume = tables.seg_given_gt_pose["volume"];
//! assert!((volume.car - 100.0 * 40.0 / 60.0).abs() < 1e-12);
//! assert!(tables.pose_given_gt_seg.status.is_some(), "experiment 2 did not run");
//! ```

mod error;
mod ig02;
mod kitti;
mod run;
mod spec;
mod stanford;
mod tables;

pub use error::{Error, Result};
pub use ig02::{
    ig02_image, ig02_table, precision_recall_point, Ig02Record, Ig02Result, Ig02Row, Ig02Run,
    Ig02Table, BOUNDARY_TOLERANCE, BOX_RUNS, IG02_RUNS, SCORE_BINS,
};
pub use kitti::{
    kitti_frame, kitti_table, kitti_timing, kitti_view, KittiCarRecord, KittiDetectionRecord,
    KittiDetectionRow, KittiFrameRecord, KittiParams, KittiPoseRecord, KittiRow, KittiRun,
    KittiTable, Turn, KITTI_DEPTH, KITTI_RUNS,
};
pub use run::{
    azimuth8_view, azimuth8_view_in, evaluate_image, pose_overlap, prepare, DetectionRecord,
    ImageRecord, ImageResult, JointRecord, Plan, PoseRecord, Prepared, ViewRecord,
};
pub use spec::{
    azimuth8_key, paper_table1, paper_table3, BoxPrior, JointRunSpec, PoseModel, PoseRunSpec,
    SegRun, AZIMUTH8_RUNS, JOINT_RUNS, PAPER_TABLE4, PAPER_UP_CAR, POSE_RUNS, SEG_RUNS,
};
pub use stanford::{stanford_crop, stanford_table, StanfordRecord, StanfordRow, STANFORD_RUNS};
pub use tables::{
    at, median, summarize, AtThresholds, Azimuth8Table, DetectorRow, JointRow, JointTable, PoseRow,
    PoseTable, SegTable, Tables, Timing, CURVE_POINTS, THRESHOLDS,
};
