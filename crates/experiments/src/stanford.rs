//! The real-photo experiment on Stanford-Cars-3D crops: the crop is the
//! car's box, so the pose is searched inside the box prior of the whole
//! crop (the model's default camera: the crops' own cameras are not
//! known), by No-Seg (`T⁰`) and by alternating minimisation with the Volume
//! model; the 8-way azimuth class and the azimuth error against the
//! annotation (converted to the paper's convention).

use std::collections::BTreeMap;

use datasets::stanford3d::CarPose3d;
use pipeline::metrics::{azimuth8, azimuth_error_deg};
use pipeline::{Estimator, JointMethod, ModelKind};
use serde::{Deserialize, Serialize};

use crate::error::{on, Result};
use crate::tables::median;

/// One crop's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StanfordRecord {
    /// The crop's file name.
    pub fname: String,
    /// The true azimuth in the paper's convention, degrees.
    pub azimuth_deg: f64,
    /// Its 8-way class.
    pub label: usize,
    /// Each run's azimuth found, degrees, by key (`no_seg`, `am_volume`).
    pub found_deg: BTreeMap<String, f64>,
    /// Each run's pose (the model's default camera), by key.
    pub poses: BTreeMap<String, geometry::Pose>,
    /// Seconds for the crop (both runs).
    pub seconds: f64,
}

/// The runs of the Stanford table.
pub const STANFORD_RUNS: &[&str] = &["no_seg", "am_volume"];

/// The experiment on one crop.
///
/// # Errors
/// The stages' errors, naming the crop.
pub fn stanford_crop(
    est: &Estimator,
    fname: &str,
    image: image::RgbImage,
    truth: &CarPose3d,
) -> Result<StanfordRecord> {
    on(
        &format!("Stanford-Cars-3D {fname}"),
        (|| -> Result<StanfordRecord> {
            let t = std::time::Instant::now();
            let (w, h) = image.dimensions();
            let mut frame = est.frame(image)?;
            let whole = [0.0, 0.0, f64::from(w) - 1.0, f64::from(h) - 1.0];
            let restrict = Some(est.prior(&frame, whole)?);
            est.view_prior(&mut frame, whole)?;
            let start = est.start_on(&frame, restrict)?;
            let am = est.joint_on(
                &frame,
                ModelKind::Volume,
                JointMethod::Alternating,
                restrict,
                Some(&start),
            )?;
            let a = truth.paper_azimuth();
            let found_deg = BTreeMap::from([
                ("no_seg".to_string(), start.pose.azimuth.to_degrees()),
                ("am_volume".to_string(), am.pose.azimuth.to_degrees()),
            ]);
            let poses = BTreeMap::from([
                ("no_seg".to_string(), start.pose),
                ("am_volume".to_string(), am.pose),
            ]);
            Ok(StanfordRecord {
                fname: fname.to_owned(),
                azimuth_deg: a.to_degrees(),
                label: azimuth8(a),
                found_deg,
                poses,
                seconds: t.elapsed().as_secs_f64(),
            })
        })(),
    )
}

/// A row of the Stanford table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StanfordRow {
    /// Crops.
    pub crops: usize,
    /// Per cent in the right 8-way azimuth class.
    pub azimuth8_accuracy: f64,
    /// Median azimuth error, degrees.
    pub azimuth_median_error_deg: f64,
}

/// The table of the records, by run.
pub fn stanford_table(records: &[StanfordRecord]) -> BTreeMap<String, StanfordRow> {
    STANFORD_RUNS
        .iter()
        .map(|&k| {
            let found: Vec<(f64, usize, f64)> = records
                .iter()
                .filter_map(|r| r.found_deg.get(k).map(|&f| (f, r.label, r.azimuth_deg)))
                .collect();
            let ok = found.iter().filter(|(f, l, _)| azimuth8(f.to_radians()) == *l).count();
            let n = found.len();
            let errs = found
                .iter()
                .map(|(f, _, t)| azimuth_error_deg(f.to_radians(), t.to_radians()))
                .collect();
            (
                k.to_string(),
                StanfordRow {
                    crops: n,
                    azimuth8_accuracy: if n == 0 { 0.0 } else { 100.0 * ok as f64 / n as f64 },
                    azimuth_median_error_deg: median(errs),
                },
            )
        })
        .collect()
}
