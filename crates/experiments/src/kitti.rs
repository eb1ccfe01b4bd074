//! The real-photo experiment on KITTI frames: for every car of Moderate
//! difficulty or easier, the pose given its true 2-D box (inside the box
//! prior of that box, with the frame's own camera and a pose space spanning
//! its image), by No-Seg (`T⁰`) and by joint inference with the Shape and
//! Volume models; the azimuth error against KITTI's `α` and the depth
//! error against the converted true pose. And the benchmark's 2-D
//! detection measures of the model's own detector: its best boxes, each
//! with the `α` of the No-Seg pose inside its box prior, scored by AP and
//! AOS ([`datasets::kitti_eval`]).

use std::collections::BTreeMap;
use std::time::Instant;

use datasets::kitti::{Difficulty, KittiFrame, KittiObject, ObjectType};
use datasets::kitti_eval::{evaluate_cars, EvalFrame, KittiDetection};
use geometry::PoseSpace;
use pipeline::metrics::azimuth_error_deg;
use pipeline::{Estimator, EstimatorParams, JointMethod, ModelKind};
use serde::{Deserialize, Serialize};

use crate::error::{on, Result};
use crate::tables::median;

/// The depth range of KITTI's pose space, metres (its cars are 4–60 m
/// away; the paper's space stops at 50 m).
pub const KITTI_DEPTH: [f64; 2] = [4.0, 60.0];

/// A run of the KITTI experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum KittiRun {
    /// `T⁰`: `f_det` alone inside the box prior.
    NoSeg,
    /// Alternating minimisation with the model's weights of this kind.
    Joint(ModelKind),
}

impl KittiRun {
    /// The run's key in `metrics.json`.
    pub fn key(self) -> &'static str {
        match self {
            KittiRun::NoSeg => "no_seg",
            KittiRun::Joint(k) => k.name(),
        }
    }
}

/// The runs of the KITTI table.
pub const KITTI_RUNS: &[KittiRun] =
    &[KittiRun::NoSeg, KittiRun::Joint(ModelKind::Shape), KittiRun::Joint(ModelKind::Volume)];

/// One run's answer on one car.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KittiPoseRecord {
    /// The pose found (for the car's view: see [`KittiCarRecord::view`]).
    pub pose: geometry::Pose,
    /// The azimuth found, degrees.
    pub azimuth_deg: f64,
    /// Circular error against KITTI's `α`, degrees.
    pub azimuth_error_deg: f64,
    /// `|d − d*|`, metres.
    pub depth_error_m: f64,
    /// Cells expanded.
    pub expanded: u64,
    /// Seconds.
    pub seconds: f64,
}

/// Settings of the KITTI experiment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct KittiParams {
    /// The detector's best boxes kept per frame for AP and AOS (each gets
    /// a pose search; 0 skips the detection measures).
    pub detections: usize,
    /// Search each box's pose in a virtual camera turned towards the box's
    /// centre ([`geometry::TurnedView`], the frame resampled into it), where
    /// the paper's image shift is exact for a car on the new axis; `false`
    /// searches in the frame's own camera.
    pub turn: bool,
    /// A turned view spans this many box widths and heights (\[DESIGN\]:
    /// context for the superpixels and the pose space, a small image)…
    pub view_context: f64,
    /// … and at least this many pixels a side (at most the frame's).
    pub view_min: f64,
}

impl Default for KittiParams {
    fn default() -> Self {
        KittiParams { detections: 10, turn: true, view_context: 3.0, view_min: 96.0 }
    }
}

/// Where a box's pose is searched: the frame itself with its camera's
/// estimator (shared by the frame's boxes), or a view turned towards the
/// box with its own estimator and frame.
enum Searched<'a> {
    Own(&'a (Estimator, pipeline::Frame)),
    Turned(Box<(Estimator, pipeline::Frame)>, Turn),
}

/// A box's search setting and its box prior.
struct BoxSetting<'a> {
    searched: Searched<'a>,
    restrict: geometry::PoseCell,
}

impl BoxSetting<'_> {
    fn est(&self) -> &Estimator {
        match &self.searched {
            Searched::Own(o) => &o.0,
            Searched::Turned(t, _) => &t.0,
        }
    }

    fn frame(&self) -> &pipeline::Frame {
        match &self.searched {
            Searched::Own(o) => &o.1,
            Searched::Turned(t, _) => &t.1,
        }
    }

    fn view(&self) -> Option<Turn> {
        match &self.searched {
            Searched::Own(_) => None,
            Searched::Turned(_, turn) => Some(*turn),
        }
    }
}

/// The search setting of a box `bbox` of a KITTI frame seen by `camera`:
/// in the frame itself (`own`, prepared once per frame, when
/// [`KittiParams::turn`] is off), or in a view turned towards the box's
/// centre.
fn setting<'a>(
    est: &Estimator,
    camera: &geometry::Camera,
    own: Option<&'a (Estimator, pipeline::Frame)>,
    image: &image::RgbImage,
    bbox: [f64; 4],
    params: &KittiParams,
) -> Result<BoxSetting<'a>> {
    if let Some(own) = own {
        let restrict = own.0.prior(&own.1, bbox)?;
        return Ok(BoxSetting { searched: Searched::Own(own), restrict });
    }
    let turn = Turn::for_box(bbox, [camera.width(), camera.height()], params);
    let view = kitti_view(camera, &turn)?;
    let vcam = *view.view();
    let space = PoseSpace::for_camera(&vcam, KITTI_DEPTH).map_err(pipeline::Error::from)?;
    let est = est.with_params(EstimatorParams { space, ..est.params().clone() })?;
    let mut frame = est.frame_with(pipeline::warp_to_view(image, &view)?, Some(vcam))?;
    let (w, h) = (f64::from(vcam.width()), f64::from(vcam.height()));
    let b = view.box_to_view(bbox).ok_or_else(|| crate::Error::InvalidInput {
        what: "KITTI box",
        message: format!("{bbox:?} does not map into the turned view"),
    })?;
    let b = [b[0].max(0.0), b[1].max(0.0), b[2].min(w - 1.0), b[3].min(h - 1.0)];
    let restrict = est.prior(&frame, b)?;
    est.view_prior(&mut frame, b)?;
    Ok(BoxSetting { searched: Searched::Turned(Box::new((est, frame)), turn), restrict })
}

/// A turned view of a KITTI frame: the pixel it looks towards and its
/// size ([`kitti_view`] rebuilds it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Turn {
    /// The frame's pixel on the view's axis (the box's centre).
    pub towards: [f64; 2],
    /// The view's width and height, pixels.
    pub size: [u32; 2],
}

impl Turn {
    /// The turn for a box: towards its centre, `context` boxes wide and
    /// high, at least `min` pixels, at most the frame.
    pub fn for_box(bbox: [f64; 4], frame: [u32; 2], params: &KittiParams) -> Turn {
        let side = |s: f64, max: u32| {
            (s * params.view_context).max(params.view_min).min(f64::from(max)).round().max(1.0)
                as u32
        };
        Turn {
            towards: [(bbox[0] + bbox[2]) / 2.0, (bbox[1] + bbox[3]) / 2.0],
            size: [
                side(bbox[2] - bbox[0] + 1.0, frame[0]),
                side(bbox[3] - bbox[1] + 1.0, frame[1]),
            ],
        }
    }
}

/// The view of `camera` of a [`Turn`].
///
/// # Errors
/// A non-finite pixel or an empty size.
pub fn kitti_view(camera: &geometry::Camera, turn: &Turn) -> Result<geometry::TurnedView> {
    let [x, y] = turn.towards;
    let view = geometry::TurnedView::towards_pixel(camera, pipeline::glam::DVec2::new(x, y))
        .and_then(|v| v.with_view_size(turn.size[0], turn.size[1]))
        .map_err(pipeline::Error::from)?;
    Ok(view)
}

/// One detection of the model's detector on a KITTI frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KittiDetectionRecord {
    /// `[x1, y1, x2, y2]`, pixels.
    pub bbox: [f64; 4],
    /// The detector's score.
    pub score: f64,
    /// The view the search looked through (none: camera 2 itself).
    pub view: Option<Turn>,
    /// The No-Seg pose inside the box's prior (for that view).
    pub pose: geometry::Pose,
    /// Its observation angle `α` (the pose's azimuth), degrees.
    pub alpha_deg: f64,
    /// Cells expanded.
    pub expanded: u64,
    /// Seconds of the pose search.
    pub seconds: f64,
}

/// Everything measured on one KITTI frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KittiFrameRecord {
    /// The frame's id.
    pub frame: String,
    /// Its labels (every class: the detection measures need `Van`s and
    /// `DontCare` regions).
    pub truth: Vec<KittiObject>,
    /// The cars of Moderate difficulty or easier, given their true box.
    pub cars: Vec<KittiCarRecord>,
    /// The detector's best boxes (none when the model has no detector or
    /// [`KittiParams::detections`] is 0).
    pub detections: Vec<KittiDetectionRecord>,
}

/// One car of a KITTI frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KittiCarRecord {
    /// The frame's id.
    pub frame: String,
    /// The car's line in the label file (0-based).
    pub object: usize,
    /// Its devkit class (the easiest it fits).
    pub difficulty: Difficulty,
    /// KITTI's `α`, degrees.
    pub alpha_deg: f64,
    /// The true depth of the converted pose, metres.
    pub depth_m: f64,
    /// The view the searches looked through (none: camera 2 itself); the
    /// runs' poses are for it.
    pub view: Option<Turn>,
    /// Each run's answer, by key.
    pub runs: BTreeMap<String, KittiPoseRecord>,
}

/// The experiment on one frame: every car of Moderate difficulty or
/// easier given its box, and the detector's best boxes.
///
/// # Errors
/// The stages' errors, naming the frame.
pub fn kitti_frame(
    est: &Estimator,
    frame: &KittiFrame,
    params: &KittiParams,
) -> Result<KittiFrameRecord> {
    on(&format!("KITTI {}", frame.id), kitti_inner(est, frame, params))
}

fn kitti_inner(est: &Estimator, f: &KittiFrame, params: &KittiParams) -> Result<KittiFrameRecord> {
    let (w, h) = f.image.dimensions();
    let camera = f.calibration.camera(2, w, h).map_err(pipeline::Error::from)?;
    let space = PoseSpace::for_camera(&camera, KITTI_DEPTH).map_err(pipeline::Error::from)?;
    // The frame itself is prepared only when its boxes are searched in it.
    let own = if params.turn {
        None
    } else {
        let own_est = est.with_params(EstimatorParams { space, ..est.params().clone() })?;
        let own_frame = own_est.frame_with(f.image.clone(), Some(camera))?;
        Some((own_est, own_frame))
    };
    let mut out = Vec::new();
    for (i, o) in f.objects.iter().enumerate() {
        if o.kind != ObjectType::Car {
            continue;
        }
        let Some(difficulty) = o.difficulty().filter(|&d| d <= Difficulty::Moderate) else {
            continue;
        };
        let truth = o.pose(&f.calibration, 2);
        let t = Instant::now();
        let set = setting(est, &camera, own.as_ref(), &f.image, o.bbox, params)?;
        let (est, frame, restrict, view) = (set.est(), set.frame(), set.restrict, set.view());
        let restrict = Some(restrict);
        let start = est.start_on(frame, restrict)?;
        let t0_s = t.elapsed().as_secs_f64();
        let mut runs = BTreeMap::new();
        for &run in KITTI_RUNS {
            let t = Instant::now();
            let (pose, expanded, seconds) = match run {
                KittiRun::NoSeg => (start.pose, start.expanded, t0_s),
                KittiRun::Joint(kind) => {
                    let r = est.joint_on(
                        frame,
                        kind,
                        JointMethod::Alternating,
                        restrict,
                        Some(&start),
                    )?;
                    (r.pose, r.expanded, t.elapsed().as_secs_f64() + t0_s)
                }
            };
            runs.insert(
                run.key().to_string(),
                KittiPoseRecord {
                    pose,
                    azimuth_deg: pose.azimuth.to_degrees(),
                    azimuth_error_deg: azimuth_error_deg(pose.azimuth, o.alpha),
                    depth_error_m: (pose.depth - truth.depth).abs(),
                    expanded,
                    seconds,
                },
            );
        }
        out.push(KittiCarRecord {
            frame: f.id.clone(),
            object: i,
            difficulty,
            alpha_deg: o.alpha.to_degrees(),
            depth_m: truth.depth,
            view,
            runs,
        });
    }
    let mut detections = Vec::new();
    if params.detections > 0 {
        for d in est.detections(&f.image)?.into_iter().take(params.detections) {
            let t = Instant::now();
            let set = setting(est, &camera, own.as_ref(), &f.image, d.bbox, params)?;
            let (est, frame, restrict, view) = (set.est(), set.frame(), set.restrict, set.view());
            let start = est.start_on(frame, Some(restrict))?;
            detections.push(KittiDetectionRecord {
                bbox: d.bbox,
                score: d.score,
                view,
                pose: start.pose,
                alpha_deg: wrap_deg(start.pose.azimuth.to_degrees()),
                expanded: start.expanded,
                seconds: t.elapsed().as_secs_f64(),
            });
        }
    }
    Ok(KittiFrameRecord { frame: f.id.clone(), truth: f.objects.clone(), cars: out, detections })
}

/// An angle in degrees in `(−180, 180]`.
fn wrap_deg(a: f64) -> f64 {
    let r = a.rem_euclid(360.0);
    if r > 180.0 {
        r - 360.0
    } else {
        r
    }
}

/// A row of the KITTI table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KittiRow {
    /// Cars.
    pub cars: usize,
    /// Median azimuth error against `α`, degrees.
    pub azimuth_median_error_deg: f64,
    /// Per cent of cars within 30° of `α`.
    pub within_30_deg: f64,
    /// Median depth error, metres.
    pub depth_median_error_m: f64,
}

/// A row of the detection table: one difficulty class at one IoU.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KittiDetectionRow {
    /// The class.
    pub difficulty: Difficulty,
    /// The IoU a true positive exceeds.
    pub min_overlap: f64,
    /// Counted cars.
    pub cars: usize,
    /// AP over 40 recall points (per cent).
    pub ap_r40: f64,
    /// AP over 11 recall points (per cent).
    pub ap_r11: f64,
    /// AOS over 40 recall points (per cent).
    pub aos_r40: f64,
    /// AOS over 11 recall points (per cent).
    pub aos_r11: f64,
}

/// The KITTI table: for Easy cars and for Moderate ones (Easy included, as
/// the devkit counts them), each run's row; and the detector's AP and AOS.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct KittiTable {
    /// Frames.
    pub frames: usize,
    /// Easy cars, by run.
    pub easy: BTreeMap<String, KittiRow>,
    /// Moderate cars (Easy ones included), by run.
    pub moderate: BTreeMap<String, KittiRow>,
    /// Detections scored (over the frames evaluated).
    pub detections: usize,
    /// Easy and Moderate at IoU 0.7 and 0.5 (empty without detections).
    pub detection: Vec<KittiDetectionRow>,
}

fn row(cars: &[&KittiCarRecord], key: &str) -> KittiRow {
    let runs: Vec<&KittiPoseRecord> = cars.iter().filter_map(|c| c.runs.get(key)).collect();
    let n = runs.len();
    let within = runs.iter().filter(|r| r.azimuth_error_deg <= 30.0).count();
    KittiRow {
        cars: n,
        azimuth_median_error_deg: median(runs.iter().map(|r| r.azimuth_error_deg).collect()),
        within_30_deg: if n == 0 { 0.0 } else { 100.0 * within as f64 / n as f64 },
        depth_median_error_m: median(runs.iter().map(|r| r.depth_error_m).collect()),
    }
}

/// The median seconds per car of each run (`kitti_<key>_s_median`) and
/// per detection (`kitti_detection_s_median`), for the timing section
/// (times are not part of the table: they differ from run to run).
pub fn kitti_timing(frames: &[KittiFrameRecord]) -> BTreeMap<String, f64> {
    let cars: Vec<&KittiCarRecord> = frames.iter().flat_map(|f| &f.cars).collect();
    let mut out: BTreeMap<String, f64> = KITTI_RUNS
        .iter()
        .map(|r| {
            let s = cars.iter().filter_map(|c| c.runs.get(r.key())).map(|p| p.seconds);
            (format!("kitti_{}_s_median", r.key()), median(s.collect()))
        })
        .collect();
    let det: Vec<f64> = frames.iter().flat_map(|f| &f.detections).map(|d| d.seconds).collect();
    if !det.is_empty() {
        out.insert("kitti_detection_s_median".into(), median(det));
    }
    out
}

/// The table of the records of the frames evaluated, out of `frames`
/// frames in all (shards see some of them).
///
/// # Errors
/// [`crate::Error::KittiEval`] when a detection cannot be scored (a
/// non-finite box).
pub fn kitti_table(records: &[KittiFrameRecord], frames: usize) -> Result<KittiTable> {
    let cars: Vec<&KittiCarRecord> = records.iter().flat_map(|f| &f.cars).collect();
    let easy: Vec<&KittiCarRecord> =
        cars.iter().copied().filter(|c| c.difficulty == Difficulty::Easy).collect();
    let by = |cars: &[&KittiCarRecord]| {
        KITTI_RUNS.iter().map(|r| (r.key().to_string(), row(cars, r.key()))).collect()
    };
    let detections: usize = records.iter().map(|f| f.detections.len()).sum();
    let mut detection = Vec::new();
    if detections > 0 {
        let dets: Vec<Vec<KittiDetection>> = records
            .iter()
            .map(|f| {
                f.detections
                    .iter()
                    .map(|d| KittiDetection {
                        bbox: d.bbox,
                        score: d.score,
                        alpha: Some(d.alpha_deg.to_radians()),
                    })
                    .collect()
            })
            .collect();
        let eval: Vec<EvalFrame<'_>> = records
            .iter()
            .zip(&dets)
            .map(|(f, d)| EvalFrame { id: &f.frame, truth: &f.truth, detections: d })
            .collect();
        for difficulty in [Difficulty::Easy, Difficulty::Moderate] {
            for min_overlap in [0.7, 0.5] {
                let e = evaluate_cars(&eval, difficulty, min_overlap)?;
                detection.push(KittiDetectionRow {
                    difficulty,
                    min_overlap,
                    cars: e.cars,
                    ap_r40: 100.0 * e.ap_r40,
                    ap_r11: 100.0 * e.ap_r11,
                    aos_r40: 100.0 * e.aos_r40.unwrap_or(0.0),
                    aos_r11: 100.0 * e.aos_r11.unwrap_or(0.0),
                });
            }
        }
    }
    Ok(KittiTable { frames, easy: by(&easy), moderate: by(&cars), detections, detection })
}
