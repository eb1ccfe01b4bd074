//! Readers and writers of the datasets of the paper's experiments.
//!
//! - [`voc`]: PASCAL VOC 2011 annotations (XML), `SegmentationClass`
//!   palette PNGs (0 background, 7 car, 255 void), `ImageSets` lists.
//! - [`sbd`]: SBD `cls/*.mat` and `inst/*.mat`.
//! - [`pascal3d`]: PASCAL3D+ records (`Annotations/car_pascal/*.mat`), the
//!   toolkit's `project_3d`, and the viewpoint ↔ paper-pose conversion
//!   ([`PoseConversion`], the azimuth offset +90° determined by projecting
//!   the same points both ways).
//! - [`mat`]: an own MAT level-5 reader and writer on `flate2` (the
//!   `matrw` crate rejects scipy's files and panics on truncated ones:
//!   specs/07 §5).
//! - [`object3d`]: the 3DObject car set, in an explicit layout.
//! - Real photos: [`kitti`] (the object benchmark's labels with the
//!   devkit's difficulty rules, calibrations, frames; [`kitti_eval`] its
//!   detection AP and AOS), [`ig02`] (INRIA's
//!   Graz-02 car masks with occluded parts as void, flags, split lists),
//!   [`stanford3d`] (Stanford Cars crops with 3-D poses from a pickle and
//!   the devkit's boxes).
//! - [`paper_split`]: the paper's samples (one car, fine viewpoint, in
//!   SBD, VOC 2011 train/val), with the counts of every filter step;
//!   [`write_dataset`] writes samples (the synthetic scenes, say) in the
//!   same layout, so the synthetic data go through the real readers;
//!   [`check`] lists every problem of a dataset.
//!
//! Everything that reads a file names it in its error. It knows no
//! algorithm.
//!
//! # Example
//!
//! ```
//! use datasets::mat::{read_mat, write_mat, MatValue};
//!
//! let rec = MatValue::record(vec![("class", MatValue::text("car")), ("bbox", MatValue::doubles(vec![1, 4], vec![1.0, 2.0, 50.0, 40.0]))]);
//! let bytes = write_mat(&[("record", &rec)], true);
//! let vars = read_mat(&bytes).unwrap();
//! assert_eq!(vars[0].1.field("class").and_then(MatValue::as_str), Some("car"));
//! ```

mod error;
pub mod ig02;
pub mod kitti;
pub mod kitti_eval;
mod layout;
pub mod mat;
pub mod object3d;
pub mod pascal3d;
mod png;
pub mod sbd;
pub mod stanford3d;
pub mod voc;

pub use error::{Error, Result};
pub use layout::{
    check, paper_split, write_dataset, DatasetRoots, ImageEncoding, JoinCounts, Problem, Sample,
    SampleRef, Split, WriteParams,
};
pub use pascal3d::{P3dObject, P3dRecord, PoseConversion, Viewpoint};
