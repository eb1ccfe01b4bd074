//! `cargo xtask infer`: one image (or, with `--images`, many, in
//! parallel, resumable) through `pipeline::Estimator` (the
//! library's one entry point, with its defaults). With `--pose`, the
//! segmentation given that pose; with `--mask`, the pose given that
//! segmentation (inside the box prior of the mask's box); with neither,
//! joint inference (alternating minimisation, at most 5 steps) inside the
//! box prior of the detector's best box (or of `--box`; `--no-box`: the
//! whole pose space). The Volume model's weights are used throughout (the
//! pose experiment's for `--mask`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use geometry::{Camera, Pose, PoseSpace};
use image::GrayImage;
use pipeline::{Estimator, EstimatorParams, Given, PixelMask};
use serde::{Deserialize, Serialize};

use crate::common::{read_text, workspace_root, write_atomic, write_png, Result};
use crate::modelfile::ModelDir;

/// `cargo xtask infer`.
#[derive(Args, Clone, Debug)]
pub(crate) struct InferArgs {
    /// The image (PNG, JPEG or WebP; grey, RGBA, palette and 16-bit PNGs
    /// and CMYK JPEGs are read as RGB).
    #[arg(long, required_unless_present = "images", conflicts_with = "images")]
    pub(crate) image: Option<PathBuf>,
    /// Many photos: image files and folders (every `.png`, `.jpg` and
    /// `.jpeg` in a folder, by name). Each gets `OUT/<name>/` with its
    /// mask, pose and overlay; `OUT/results.jsonl` has one line per photo
    /// (file, car, box, pose, seconds, error). A photo that fails is
    /// reported on its line and the others go on; run again with the same
    /// arguments, the photos already done are skipped. Exits non-zero when
    /// any photo failed.
    #[arg(long, num_args = 1.., value_name = "PATH")]
    pub(crate) images: Vec<PathBuf>,
    /// The working resolution: a photo whose longer side is above this is
    /// processed scaled down to it (the camera scaled with it); the mask,
    /// overlay, boxes and camera written are at the input's size.
    #[arg(long, default_value_t = 1280, value_parser = clap::value_parser!(u32).range(64..))]
    pub(crate) max_side: u32,
    /// The working resolution's pixel count: a photo of more pixels is
    /// processed scaled down to at most this many (as with `--max-side`,
    /// whichever scales more). The default keeps a KITTI frame (1242×375,
    /// 0.47 MP) and IG02 photos at their own size and brings a 12 MP phone
    /// photo to about 894×670 (docs/benchmarks.md).
    #[arg(long, default_value_t = 600_000, value_parser = clap::value_parser!(u64).range(4096..))]
    pub(crate) max_pixels: u64,
    /// Every car in the frame: the detector's boxes (after its non-maximum
    /// suppression) scoring at least its threshold, each car estimated
    /// inside its box (the box a constraint, as with `--box`); writes
    /// `instances.png` (0 background, k car k; a pixel two cars claim is
    /// the nearer one's), `cars.json` (each car's box, score, pose, pixel
    /// count and energy) and one overlay with every car.
    #[arg(long, conflicts_with_all = ["mask", "pose", "box", "no_box"])]
    pub(crate) all_cars: bool,
    /// Threads for `--images` (photos in parallel; default: every core).
    #[arg(long, requires = "images")]
    pub(crate) threads: Option<usize>,
    /// A car mask (PNG, 0/255, the image's size): estimate the pose given it.
    #[arg(long, conflicts_with_all = ["pose", "images"])]
    pub(crate) mask: Option<PathBuf>,
    /// A pose (JSON as written by infer): segment given it.
    #[arg(long, conflicts_with = "images")]
    pub(crate) pose: Option<PathBuf>,
    /// Model folder (default: the committed fixtures/models/real, learnt
    /// from real photos; fixtures/models/default, learnt from synthetic
    /// scenes, when that folder is absent).
    #[arg(long)]
    pub(crate) model: Option<PathBuf>,
    /// Output folder (default target/infer).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Branch-and-bound budget per pose search, per model of a mixture
    /// (cells expanded; default: the estimator's, 3 000).
    #[arg(long)]
    pub(crate) max_expansions: Option<u64>,
    /// First poses of the alternation: `T⁰` and the No-Seg pose of each
    /// other of N equal azimuth sectors; the lowest energy wins (1: the
    /// paper's single start; at most 64).
    #[arg(long, value_name = "N", default_value_t = EstimatorParams::default().joint.starts)]
    pub(crate) starts: usize,
    /// With a model that searches the pose again after the alternation
    /// (`repose`): cut the azimuth range into N sectors by bisection (a
    /// power of two from 4 to 1024) and search only the two nearest the
    /// alternation's azimuth and the two nearest its half turn (0: the
    /// whole box prior).
    #[arg(long, value_name = "N", default_value_t = default_repose_sectors())]
    pub(crate) repose_sectors: u32,
    /// With the detector's box: superpixels mostly outside it grown by R
    /// times its width and height on every side are background (default:
    /// nothing is forbidden).
    #[arg(long, value_name = "R")]
    pub(crate) detector_reach: Option<f64>,
    /// The weight of the viewpoint classifier's log-probabilities in the
    /// pose score, for a model that has one (`view.json`) and a car box
    /// (given or the detector's; 0: the paper's pose terms alone).
    #[arg(long, value_name = "W", default_value_t = EstimatorParams::default().view_weight)]
    pub(crate) view_weight: f64,
    /// A car box `x0,y0,x1,y1` (pixels, inclusive): search poses inside its
    /// box prior. Without it, joint inference uses the model's detector's
    /// best box.
    #[arg(long, value_name = "X0,Y0,X1,Y1")]
    pub(crate) r#box: Option<String>,
    /// Search the whole pose space (no box prior, no detector).
    #[arg(long, conflicts_with = "box")]
    pub(crate) no_box: bool,
    /// A KITTI calibration file: the camera is its `P2` (the left colour
    /// camera), and the depth range 4–60 m (street scenes).
    #[arg(long, value_name = "CALIB.txt", conflicts_with_all = ["focal", "hfov"])]
    pub(crate) calib: Option<PathBuf>,
    /// The focal length in pixels (fx = fy; principal point at the
    /// image's centre).
    #[arg(long, value_name = "PX", conflicts_with = "hfov")]
    pub(crate) focal: Option<f64>,
    /// The horizontal field of view in degrees (principal point at the
    /// centre). Without --calib, --focal or --hfov: the photo's EXIF 35 mm
    /// equivalent focal length when it has one, else the model's (55°, the
    /// paper's). A photo's EXIF orientation is always applied: the mask
    /// and overlay are of the upright photo.
    #[arg(long, value_name = "DEG")]
    pub(crate) hfov: Option<f64>,
}

/// The camera of `infer`: from `--calib`, `--focal` or `--hfov` (with
/// where it came from and its depth range), or `None` for the model's.
fn camera(args: &InferArgs, w: u32, h: u32) -> Result<Option<(Camera, &'static str, [f64; 2])>> {
    let paper_depth = [4.0, 50.0];
    if let Some(p) = &args.calib {
        let c = datasets::kitti::parse_calibration(&read_text(p)?)
            .map_err(|e| format!("{}: {e}", p.display()))?;
        let cam = c.camera(2, w, h).map_err(|e| format!("{}: {e}", p.display()))?;
        return Ok(Some((cam, "calib", [4.0, 60.0])));
    }
    if let Some(f) = args.focal {
        let cam = Camera::pinhole(w, h, f, f, f64::from(w) / 2.0, f64::from(h) / 2.0)
            .map_err(|e| format!("--focal {f}: {e}"))?;
        return Ok(Some((cam, "focal", paper_depth)));
    }
    if let Some(deg) = args.hfov {
        let cam =
            Camera::with_hfov(w, h, deg.to_radians()).map_err(|e| format!("--hfov {deg}: {e}"))?;
        return Ok(Some((cam, "hfov", paper_depth)));
    }
    Ok(None)
}

/// The camera a result was computed with, in `pose.json`.
#[derive(Serialize, Deserialize, Debug)]
pub(crate) struct CameraFile {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    /// `calib`, `focal`, `hfov`, `exif` (the photo's 35 mm equivalent focal
    /// length) or `model` (the model's default).
    from: String,
}

/// Parses `x0,y0,x1,y1`.
fn parse_box(s: &str) -> Result<[f64; 4]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("--box {s}: expected four numbers x0,y0,x1,y1"))?;
    match *v.as_slice() {
        [a, b, c, d] if [a, b, c, d].iter().all(|v| v.is_finite()) && a <= c && b <= d => {
            Ok([a, b, c, d])
        }
        [_, _, _, _] => Err(format!("--box {s}: expected finite x0 ≤ x1 and y0 ≤ y1")),
        _ => Err(format!("--box {s}: expected four numbers x0,y0,x1,y1")),
    }
}

/// `pose.json`.
#[derive(Serialize, Deserialize, Debug)]
pub(crate) struct PoseFile {
    /// Whether the photo shows a car (false: the detector's best box
    /// scored below its threshold; the pose is then the one inside that
    /// box, were it a car).
    #[serde(default = "yes")]
    car: bool,
    /// The detector's best box and its score, when it was asked.
    #[serde(default)]
    detection: Option<([f64; 4], f64)>,
    #[serde(flatten)]
    pose: PoseFields,
    #[serde(default)]
    score: Option<f64>,
    #[serde(default)]
    energy: Option<f64>,
    #[serde(default)]
    iterations: Option<usize>,
    #[serde(default)]
    seconds: Option<f64>,
    #[serde(default)]
    camera: Option<CameraFile>,
    /// The viewpoint classifier's probability of each azimuth sector of
    /// the box (sector `k` centred on `k·360°/K`), when the model has one
    /// and a box was known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    view_probabilities: Option<Vec<f64>>,
    /// The name of the model of the mixture (`mixture.json`) the pose
    /// belongs to, when the model has a mixture and the pose came from it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    car_model: Option<String>,
}

fn yes() -> bool {
    true
}

/// The name of mixture model `k` of the estimator's model.
fn mixture_name(est: &Estimator, k: Option<usize>) -> Option<String> {
    k.and_then(|k| est.model().mixture.get(k)).map(|m| m.name.clone())
}

/// A pose as `pose.json` and `cars.json` write it: angles in degrees,
/// lengths in metres.
#[derive(Serialize, Deserialize, Debug, Clone, Copy)]
pub(crate) struct PoseFields {
    azimuth_deg: f64,
    elevation_m: f64,
    tilt_deg: f64,
    depth_m: f64,
    u_deg: f64,
    v_deg: f64,
}

impl PoseFields {
    fn of(p: &Pose) -> PoseFields {
        PoseFields {
            azimuth_deg: p.azimuth.to_degrees(),
            elevation_m: p.elevation,
            tilt_deg: p.tilt.to_degrees(),
            depth_m: p.depth,
            u_deg: p.u.to_degrees(),
            v_deg: p.v.to_degrees(),
        }
    }

    fn pose(&self) -> Pose {
        Pose {
            azimuth: self.azimuth_deg.to_radians(),
            elevation: self.elevation_m,
            tilt: self.tilt_deg.to_radians(),
            depth: self.depth_m,
            u: self.u_deg.to_radians(),
            v: self.v_deg.to_radians(),
        }
    }
}

impl PoseFile {
    /// A bare pose record (no detection, score, energy or camera).
    fn of(p: &geometry::Pose, car: bool) -> PoseFile {
        PoseFile {
            car,
            detection: None,
            pose: PoseFields::of(p),
            score: None,
            energy: None,
            iterations: None,
            seconds: None,
            camera: None,
            view_probabilities: None,
            car_model: None,
        }
    }
}

/// What a photo's EXIF block says (through `kamadak-exif`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct ExifFacts {
    /// The orientation tag, 1–8 (1: stored upright).
    orientation: u32,
    /// The 35 mm equivalent focal length, millimetres.
    focal_35mm: Option<f64>,
}

/// The EXIF facts of an image file's bytes (orientation 1 and no focal
/// length when there is no EXIF block or it does not parse).
fn exif_facts(bytes: &[u8]) -> ExifFacts {
    let none = ExifFacts { orientation: 1, focal_35mm: None };
    let Ok(exif) = exif::Reader::new().read_from_container(&mut std::io::Cursor::new(bytes)) else {
        return none;
    };
    let uint = |t| exif.get_field(t, exif::In::PRIMARY).and_then(|f| f.value.get_uint(0));
    ExifFacts {
        orientation: uint(exif::Tag::Orientation).filter(|o| (1..=8).contains(o)).unwrap_or(1),
        focal_35mm: uint(exif::Tag::FocalLengthIn35mmFilm).filter(|&f| f > 0).map(f64::from),
    }
}

/// An image turned upright by its EXIF orientation (the tag's eight
/// cases: mirrors and quarter turns).
fn upright(img: image::DynamicImage, orientation: u32) -> image::DynamicImage {
    match orientation {
        2 => img.fliph(),
        3 => img.rotate180(),
        4 => img.flipv(),
        5 => img.rotate90().fliph(),
        6 => img.rotate90(),
        7 => img.rotate270().fliph(),
        8 => img.rotate270(),
        _ => img,
    }
}

/// The focal length in pixels of a 35 mm equivalent focal length for a
/// `w × h` image (the equivalence is by the diagonal, 43.27 mm on 35 mm
/// film).
fn focal_px_of_35mm(f35: f64, w: u32, h: u32) -> f64 {
    f35 / 36f64.hypot(24.0) * f64::from(w).hypot(f64::from(h))
}

/// Reads a photo, upright by its EXIF orientation, with its EXIF facts.
fn read_image(path: &Path) -> Result<(image::RgbImage, ExifFacts)> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if bytes.is_empty() {
        return Err(format!("{}: empty file", path.display()));
    }
    let facts = exif_facts(&bytes);
    let img = image::load_from_memory(&bytes)
        .map_err(|e| format!("{}: not an image ({e})", path.display()))?;
    Ok((upright(img, facts.orientation).to_rgb8(), facts))
}

fn read_mask(path: &Path, w: u32, h: u32) -> Result<PixelMask> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let g = image::load_from_memory(&bytes)
        .map_err(|e| format!("{}: not an image ({e})", path.display()))?
        .to_luma8();
    if g.dimensions() != (w, h) {
        return Err(format!(
            "{}: mask is {}x{}, the image is {w}x{h}",
            path.display(),
            g.width(),
            g.height()
        ));
    }
    if let Some(p) = g.pixels().find(|p| p[0] != 0 && p[0] != 255) {
        return Err(format!(
            "{}: mask is not binary (value {}; use 0 and 255)",
            path.display(),
            p[0]
        ));
    }
    PixelMask::new(w, h, g.pixels().map(|p| p[0] == 255).collect())
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// What one photo gave (a line of `results.jsonl`).
#[derive(Serialize, Deserialize, Debug)]
struct ResultLine {
    /// The photo.
    file: String,
    /// Its result folder's name.
    name: String,
    /// Whether a car was found (`None` after an error).
    car: Option<bool>,
    /// The box the searches used and the detector's score.
    #[serde(rename = "box")]
    bbox: Option<[f64; 4]>,
    /// The detector's score of that box.
    score: Option<f64>,
    /// The pose (with `car: true`).
    pose: Option<PoseFile>,
    /// Car pixels of the mask.
    car_pixels: Option<usize>,
    /// Seconds.
    seconds: f64,
    /// What went wrong.
    error: Option<String>,
}

/// The photos of `--images`: files as given, folders' images by name.
fn list_images(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let is_image = |p: &Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
    };
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| format!("{}: {e}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && is_image(f))
                .collect();
            v.sort();
            if v.is_empty() {
                return Err(format!("{}: no .png, .jpg or .jpeg files", p.display()));
            }
            out.extend(v);
        } else if p.exists() {
            out.push(p.clone());
        } else {
            return Err(format!("{}: no such file or folder", p.display()));
        }
    }
    Ok(out)
}

/// Each photo's result folder name: its file stem, with `_2`, `_3`, … for
/// repeated stems.
fn result_names(files: &[PathBuf]) -> Vec<String> {
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    files
        .iter()
        .map(|f| {
            let stem = f.file_stem().map_or("image".into(), |s| s.to_string_lossy().into_owned());
            let n = seen.entry(stem.clone()).or_insert(0);
            *n += 1;
            if *n == 1 {
                stem
            } else {
                format!("{stem}_{n}")
            }
        })
        .collect()
}

/// `infer --images`: every photo through one estimator, in parallel, with
/// a progress bar, one result folder and line each, resumable.
fn run_many(args: &InferArgs, model: pipeline::Model, out: &Path) -> Result<()> {
    let files = list_images(&args.images)?;
    let names = result_names(&files);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .map_err(|e| format!("--threads: {e}"))?;
    let base = estimator_params(args);
    let est = Estimator::new(model, base).map_err(|e| e.to_string())?;
    let b = crate::common::bar(files.len(), "infer");
    let lines: Vec<ResultLine> = pool.install(|| {
        use rayon::prelude::*;
        files
            .par_iter()
            .zip(&names)
            .map(|(f, name)| {
                let dir = out.join(name);
                let done = dir.join("result.json");
                if let Some(line) = std::fs::read_to_string(&done)
                    .ok()
                    .and_then(|t| serde_json::from_str::<ResultLine>(&t).ok())
                    .filter(|l| l.error.is_none() && l.file == f.display().to_string())
                {
                    b.inc(1);
                    return line;
                }
                let t = Instant::now();
                let line = match infer_one(args, &est, f, &dir, true) {
                    Ok(r) => ResultLine {
                        file: f.display().to_string(),
                        name: name.clone(),
                        car: Some(r.car),
                        bbox: r.bbox,
                        score: r.score,
                        pose: r.car.then_some(r.pose),
                        car_pixels: Some(r.car_pixels),
                        seconds: t.elapsed().as_secs_f64(),
                        error: None,
                    },
                    Err(e) => ResultLine {
                        file: f.display().to_string(),
                        name: name.clone(),
                        car: None,
                        bbox: None,
                        score: None,
                        pose: None,
                        car_pixels: None,
                        seconds: t.elapsed().as_secs_f64(),
                        error: Some(e),
                    },
                };
                // The line is written last: a photo killed half-way is
                // done again on the next run.
                if line.error.is_none() {
                    if let Err(e) = serde_json::to_string(&line)
                        .map_err(|e| e.to_string())
                        .and_then(|t| write_atomic(&done, t.as_bytes()))
                    {
                        b.inc(1);
                        return ResultLine { error: Some(e), ..line };
                    }
                }
                b.inc(1);
                line
            })
            .collect()
    });
    b.finish_and_clear();
    let mut text = String::new();
    for l in &lines {
        text += &serde_json::to_string(l).map_err(|e| e.to_string())?;
        text.push('\n');
        if let Some(e) = &l.error {
            eprintln!("infer: {e}");
        }
    }
    write_atomic(&out.join("results.jsonl"), text.as_bytes())?;
    let failed = lines.iter().filter(|l| l.error.is_some()).count();
    let cars = lines.iter().filter(|l| l.car == Some(true)).count();
    println!(
        "images={} cars={cars} failed={failed} results={}",
        lines.len(),
        out.join("results.jsonl").display()
    );
    if failed > 0 {
        return Err(format!("{failed} of {} images failed (see results.jsonl)", lines.len()));
    }
    Ok(())
}

/// `--repose-sectors`' default: the estimator's (0 for none).
pub(crate) fn default_repose_sectors() -> u32 {
    EstimatorParams::default().repose_sectors.unwrap_or(0)
}

/// The estimator's `repose_sectors` of the `--repose-sectors` flag (0:
/// none, the whole box prior).
pub(crate) fn repose_sectors_of(flag: u32) -> Option<u32> {
    (flag > 0).then_some(flag)
}

/// The estimator settings of the arguments (the camera's pose space is
/// set per photo).
fn estimator_params(args: &InferArgs) -> EstimatorParams {
    let mut params = EstimatorParams {
        use_detector: !args.no_box,
        view_weight: args.view_weight,
        ..EstimatorParams::default()
    };
    if let Some(n) = args.max_expansions {
        params.joint.pose.max_expansions = Some(n);
    }
    params.joint.starts = args.starts;
    params.colour.detector_reach = args.detector_reach;
    params.repose_sectors = repose_sectors_of(args.repose_sectors);
    params
}

/// What one photo gave.
struct OneResult {
    car: bool,
    bbox: Option<[f64; 4]>,
    score: Option<f64>,
    pose: PoseFile,
    car_pixels: usize,
    seconds: f64,
}

pub(crate) fn run(args: &InferArgs) -> Result<()> {
    let model_dir = args.model.clone().unwrap_or_else(|| {
        let real = crate::modelfile::real_model_dir();
        if real.is_dir() {
            real
        } else {
            crate::modelfile::default_model_dir()
        }
    });
    let ModelDir { model, .. } = ModelDir::load(&model_dir)?;
    let out = args.out.clone().unwrap_or_else(|| workspace_root().join("target").join("infer"));
    let Some(image) = &args.image else {
        return run_many(args, model, &out);
    };
    let est = Estimator::new(model, estimator_params(args)).map_err(|e| e.to_string())?;
    let r = infer_one(args, &est, image, &out, false)?;
    if !r.car {
        let score = r.score.unwrap_or(f64::NEG_INFINITY);
        let threshold = est.model().detector.as_ref().and_then(|d| d.threshold).unwrap_or(f64::NAN);
        eprintln!("infer: no car (the detector's best score {score:.3} is below its threshold {threshold:.3})");
        println!("car=false score={score:.3} threshold={threshold:.3} seconds={:.2}", r.seconds);
        return Ok(());
    }
    println!(
        "car=true azimuth_deg={:.1} depth_m={:.2} car_pixels={} seconds={:.2}",
        r.pose.pose.azimuth_deg, r.pose.pose.depth_m, r.car_pixels, r.seconds
    );
    Ok(())
}

/// One photo through the estimator, its results written to `out`.
fn infer_one(
    args: &InferArgs,
    est: &Estimator,
    image: &Path,
    out: &Path,
    quiet: bool,
) -> Result<OneResult> {
    let start = Instant::now();
    let (full, exif) = read_image(image)?;
    let (fw, fh) = full.dimensions();
    // The working resolution: the longer side at most --max-side, the
    // pixels at most --max-pixels.
    let by_pixels = (args.max_pixels as f64 / (f64::from(fw) * f64::from(fh))).sqrt();
    let scale = (f64::from(args.max_side) / f64::from(fw.max(fh))).min(by_pixels).min(1.0);
    let (w, h) = if scale < 1.0 {
        (
            (f64::from(fw) * scale).round().max(1.0) as u32,
            (f64::from(fh) * scale).round().max(1.0) as u32,
        )
    } else {
        (fw, fh)
    };
    let (sx, sy) = (f64::from(w) / f64::from(fw), f64::from(h) / f64::from(fh));
    let img = if (w, h) == (fw, fh) { full.clone() } else { downscale_area(&full, w, h) };
    // A full-size camera seen at the working size, and back.
    let rescale = |c: &Camera, ax: f64, ay: f64, cw: u32, ch: u32| {
        let (f, p) = (c.focal(), c.principal_point());
        Camera::pinhole(cw, ch, f.x * ax, f.y * ay, p.x * ax, p.y * ay).map_err(|e| e.to_string())
    };
    let given_mask = match &args.mask {
        Some(p) => {
            let m = read_mask(p, fw, fh)?;
            let px = resample_nearest(&m[..], (fw, fh), (w, h));
            Some(PixelMask::new(w, h, px).map_err(|e| format!("{}: {e}", p.display()))?)
        }
        None => None,
    };
    let given_pose = match &args.pose {
        Some(p) => {
            let f: PoseFile = serde_json::from_str(&read_text(p)?)
                .map_err(|e| format!("{}: {e}", p.display()))?;
            let pose = f.pose.pose();
            pose.validate().map_err(|e| format!("{}: {e}", p.display()))?;
            Some(pose)
        }
        None => None,
    };
    let cam = match camera(args, fw, fh)? {
        Some(c) => Some(c),
        // No camera given: the photo's own focal length, when its EXIF
        // block has one.
        None => match exif.focal_35mm {
            Some(f35) => {
                let f = focal_px_of_35mm(f35, fw, fh);
                let cam = Camera::pinhole(fw, fh, f, f, f64::from(fw) / 2.0, f64::from(fh) / 2.0)
                    .map_err(|e| {
                    format!("{}: EXIF focal length {f35} mm: {e}", image.display())
                })?;
                Some((cam, "exif", [4.0, 50.0]))
            }
            None => None,
        },
    };
    let cam = match cam {
        Some((c, from, depth)) if (w, h) != (fw, fh) => {
            Some((rescale(&c, sx, sy, w, h)?, from, depth))
        }
        c => c,
    };
    let own;
    let est = match &cam {
        Some((c, _, depth)) => {
            let space = PoseSpace::for_camera(c, *depth).map_err(|e| e.to_string())?;
            own = est
                .with_params(EstimatorParams { space, ..est.params().clone() })
                .map_err(|e| e.to_string())?;
            &own
        }
        None => est,
    };
    if args.all_cars {
        return all_cars(est, (&img, &full), cam.map(|c| c.0), out, image, start);
    }
    let user_box = args
        .r#box
        .as_deref()
        .map(parse_box)
        .transpose()?
        .map(|b| [b[0] * sx, b[1] * sy, b[2] * sx, b[3] * sy]);
    let given = match (&given_pose, &given_mask, user_box) {
        (Some(p), _, _) => Given::Pose(*p),
        (None, Some(m), _) => Given::Mask(m),
        (None, None, Some(b)) => Given::Box(b),
        (None, None, None) => Given::Nothing,
    };
    let e = est.estimate_with(&img, cam.map(|c| c.0), given).map_err(|e| {
        let what = match given {
            Given::Box(_) => "--box",
            Given::Mask(_) => "--mask",
            Given::Pose(_) => "--pose",
            Given::Nothing => "infer",
        };
        format!("{}: {what}: {e}", image.display())
    })?;
    if let (false, Some((b, score))) = (quiet, e.bbox) {
        let from = match (given, score) {
            (Given::Nothing, Some(s)) => format!("the detector's box (score {s:.2})"),
            (Given::Mask(_), _) => "the mask's box".to_string(),
            _ => "the given box".to_string(),
        };
        eprintln!("infer: searching inside the box prior of {from} {:?}", b.map(f64::round));
    }
    let t = &e.times;
    if !quiet {
        eprintln!("infer: {} step(s), {} cells expanded", e.iterations, e.expanded);
        eprintln!(
        "infer: seconds: superpixels {:.3}, unaries {:.3}, HOG {:.3}, detector {:.3}, segmentation {:.3}, pose {:.3}",
            t.superpixels, t.unaries, t.hog, t.detection, t.segmentation, t.pose
        );
    }
    let pose = e.pose;
    // Back to the input's size: the mask (nearest working pixel), the
    // boxes and the camera.
    let full_box = |b: [f64; 4]| [b[0] / sx, b[1] / sy, b[2] / sx, b[3] / sy];
    let detection = e.bbox.and_then(|(b, s)| Some((full_box(b), s?)));
    let camera_full = rescale(&e.camera, 1.0 / sx, 1.0 / sy, fw, fh)?;
    let car = resample_nearest(&e.mask[..], (w, h), (fw, fh));
    let m_img = GrayImage::from_raw(fw, fh, car.iter().map(|&c| if c { 255 } else { 0 }).collect())
        .ok_or("mask: the input's size overflows")?;
    let car_pixels = car.iter().filter(|&&c| c).count();
    let seconds = start.elapsed().as_secs_f64();
    let pf = PoseFile {
        detection,
        score: e.score,
        energy: e.energy,
        iterations: Some(e.iterations),
        seconds: Some(seconds),
        camera: Some(CameraFile {
            fx: camera_full.focal().x,
            fy: camera_full.focal().y,
            cx: camera_full.principal_point().x,
            cy: camera_full.principal_point().y,
            from: cam.map_or("model", |c| c.1).to_string(),
        }),
        view_probabilities: e.view.clone(),
        car_model: mixture_name(est, e.model),
        ..PoseFile::of(&pose, e.car)
    };
    let cm = est.pose_model(e.camera, e.model).map_err(|e| e.to_string())?;
    let ov = if e.car {
        let dots = pipeline::overlay::wireframe_pixels(&cm, &pose, w, h);
        full_size_overlay(&full, &car, &dots, (sx, sy))?
    } else {
        full
    };
    write_png(&out.join("mask.png"), &m_img)?;
    write_png(&out.join("overlay.png"), &ov)?;
    // The time of the whole photo: reading it, the inference, the mask
    // and overlay at the input's size, written.
    let seconds = start.elapsed().as_secs_f64();
    let pf = PoseFile { seconds: Some(seconds), ..pf };
    write_atomic(
        &out.join("pose.json"),
        serde_json::to_string_pretty(&pf).map_err(|e| e.to_string())?.as_bytes(),
    )?;
    Ok(OneResult {
        car: e.car,
        bbox: e.bbox.map(|b| full_box(b.0)),
        score: detection.map(|d| d.1),
        pose: pf,
        car_pixels,
        seconds,
    })
}

/// A raster (`w × h`, row-major) at another size `tw × th`, the working
/// size and the input's either way round: every target pixel takes the
/// source pixel its centre falls in.
fn resample_nearest<T: Copy>(src: &[T], (w, h): (u32, u32), (tw, th): (u32, u32)) -> Vec<T> {
    let at = |v: u32, n: u32, m: u32| {
        ((f64::from(v) + 0.5) * f64::from(m) / f64::from(n)).floor().min(f64::from(m) - 1.0)
            as usize
    };
    let xs: Vec<usize> = (0..tw).map(|x| at(x, tw, w)).collect();
    let mut out = Vec::with_capacity(tw as usize * th as usize);
    for y in 0..th {
        let row = &src[at(y, th, h) * w as usize..][..w as usize];
        out.extend(xs.iter().map(|&x| row[x]));
    }
    out
}

/// `img` scaled down to `w × h` (neither above the input's side) by area
/// averaging: each working pixel is the mean of the input area it covers,
/// the input pixels it covers in part weighted by their share (OpenCV's
/// `INTER_AREA` when decimating). Separable, the rows in parallel; the
/// same result on any number of threads.
fn downscale_area(img: &image::RgbImage, w: u32, h: u32) -> image::RgbImage {
    use rayon::prelude::*;
    let (iw, ih) = img.dimensions();
    // The input pixels each output pixel covers, with their weights (the
    // weights of one output pixel sum to 1).
    let taps = |n: u32, m: u32| -> Vec<Vec<(usize, f32)>> {
        let s = f64::from(n) / f64::from(m);
        (0..m)
            .map(|o| {
                let (a, b) = (f64::from(o) * s, (f64::from(o) + 1.0) * s);
                let first = a.floor() as usize;
                let last = (b.ceil() as usize).min(n as usize);
                (first..last)
                    .filter_map(|i| {
                        let share = b.min(i as f64 + 1.0) - a.max(i as f64);
                        (share > 0.0).then_some((i, (share / s) as f32))
                    })
                    .collect()
            })
            .collect()
    };
    if w == 0 || h == 0 || iw == 0 || ih == 0 {
        return image::RgbImage::new(w, h);
    }
    let (tx, ty) = (taps(iw, w), taps(ih, h));
    let (iw, w) = (iw as usize, w as usize);
    // Per output row: the covered input rows' weighted sum (contiguous,
    // vectorised), then the columns' taps along it.
    let src = img.as_raw();
    let mut out = vec![0u8; h as usize * w * 3];
    out.par_chunks_mut(3 * w).zip(&ty).for_each(|(row, t)| {
        let mut acc = vec![0f32; 3 * iw];
        for &(i, wt) in t {
            for (a, &v) in acc.iter_mut().zip(&src[3 * iw * i..][..3 * iw]) {
                *a += wt * f32::from(v);
            }
        }
        for (px, t) in row.chunks_exact_mut(3).zip(&tx) {
            let mut sum = [0f32; 3];
            for &(i, wt) in t {
                let a = &acc[3 * i..3 * i + 3];
                for c in 0..3 {
                    sum[c] += wt * a[c];
                }
            }
            for (o, v) in px.iter_mut().zip(sum) {
                *o = v.round().clamp(0.0, 255.0) as u8;
            }
        }
    });
    image::RgbImage::from_raw(w as u32, h, out).expect("the buffer is w × h × 3")
}

/// The overlay at the input's size: the car pixels (row-major, the
/// input's size) tinted over the photo, and the wireframe's dots (working-size
/// pixels) drawn as squares of about one working pixel, so the photo stays
/// sharp and the wireframe shows on a large photo.
fn full_size_overlay(
    full: &image::RgbImage,
    car: &[bool],
    dots: &[(u32, u32)],
    (sx, sy): (f64, f64),
) -> Result<image::RgbImage> {
    let mut ov = pipeline::overlay::tinted(full, car, pipeline::overlay::GREEN, false)
        .map_err(|e| e.to_string())?;
    let (fw, fh) = full.dimensions();
    let at = |v: u32, s: f64, side: u32| {
        (((f64::from(v) + 0.5) / s).floor() as u32).min(side.saturating_sub(1))
    };
    let full_dots: Vec<(u32, u32)> =
        dots.iter().map(|&(x, y)| (at(x, sx, fw), at(y, sy, fh))).collect();
    let r = (0.5 / sx.min(sy)).floor().max(0.0) as u32;
    if r == 0 {
        pipeline::overlay::draw_pixels(&mut ov, &full_dots, pipeline::overlay::YELLOW);
    } else {
        pipeline::overlay::draw_dots(&mut ov, &full_dots, pipeline::overlay::YELLOW, r);
    }
    Ok(ov)
}

/// `--all-cars`: the largest VOC overlap of two kept boxes (\[DESIGN\]).
const ALL_CARS_OVERLAP: f64 = 0.3;

/// `--all-cars`: the largest share of the smaller of two kept boxes that
/// may lie inside the other (\[DESIGN\]).
const ALL_CARS_INSIDE: f64 = 0.7;

/// One car of `cars.json`.
#[derive(Serialize, Debug)]
struct CarLine {
    /// Its label in `instances.png`.
    k: usize,
    /// The detector's box (input pixels).
    #[serde(rename = "box")]
    bbox: [f64; 4],
    /// The detector's score.
    score: f64,
    #[serde(flatten)]
    pose: PoseFields,
    /// Its pixels in `instances.png`.
    car_pixels: usize,
    /// `E(X, T)` of its segmentation and pose.
    energy: f64,
    /// The mixture model its pose belongs to (as `pose.json`'s).
    #[serde(skip_serializing_if = "Option::is_none")]
    car_model: Option<String>,
}

/// `infer --all-cars` on a prepared working-size image: every detection
/// at or above the threshold, each estimated in its own box; the outputs
/// written at the input's size `full`.
fn all_cars(
    est: &Estimator,
    (img, full): (&image::RgbImage, &image::RgbImage),
    camera: Option<Camera>,
    out: &Path,
    image: &Path,
    start: Instant,
) -> Result<OneResult> {
    let err = |e: pipeline::Error| format!("{}: --all-cars: {e}", image.display());
    let (w, h) = img.dimensions();
    let (fw, fh) = full.dimensions();
    let (sx, sy) = (f64::from(w) / f64::from(fw), f64::from(h) / f64::from(fh));
    let threshold = est.model().detector.as_ref().and_then(|d| d.threshold);
    let boxes: Vec<detector::Detection> = est
        .detections(img)
        .map_err(err)?
        .into_iter()
        .filter(|d| threshold.is_none_or(|t| d.score >= t))
        .collect();
    // One box per car: the detector's suppression keeps overlapping boxes
    // of one car (parts, other templates); a box overlapping a better one
    // by more than ALL_CARS_OVERLAP (VOC overlap), or lying mostly inside
    // it, is dropped.
    let mut kept: Vec<detector::Detection> = Vec::new();
    for d in boxes {
        let area = |b: &[f64; 4]| (b[2] - b[0] + 1.0).max(0.0) * (b[3] - b[1] + 1.0).max(0.0);
        let clash = kept.iter().any(|k| {
            let (a, b) = (&d.bbox, &k.bbox);
            let iw = (a[2].min(b[2]) - a[0].max(b[0]) + 1.0).max(0.0);
            let ih = (a[3].min(b[3]) - a[1].max(b[1]) + 1.0).max(0.0);
            let inside = iw * ih / area(a).min(area(b)).max(1.0);
            detector::voc_overlap(*a, *b) > ALL_CARS_OVERLAP || inside > ALL_CARS_INSIDE
        });
        if !clash {
            kept.push(d);
        }
    }
    let boxes = kept;
    let camera = match camera {
        Some(c) => c,
        None => est.default_camera(w, h).map_err(err)?,
    };
    let mut cars = Vec::new();
    for d in &boxes {
        // Each car from the frame of its box's crop, the box a constraint.
        let (kind, method) = (est.params().kind, est.params().method);
        let r = est.car_in_box(img, Some(camera), d.bbox, kind, method).map_err(err)?;
        cars.push((d, r.joint));
    }
    // Nearer cars claim their pixels first.
    let mut order: Vec<usize> = (0..cars.len()).collect();
    order.sort_by(|&a, &b| cars[a].1.joint.pose.depth.total_cmp(&cars[b].1.joint.pose.depth));
    let mut labels = vec![0u8; (w * h) as usize];
    for &i in &order {
        for (l, &c) in labels.iter_mut().zip(cars[i].1.mask.iter()) {
            if c && *l == 0 {
                *l = u8::try_from(i + 1).unwrap_or(u8::MAX);
            }
        }
    }
    let instances = GrayImage::from_raw(fw, fh, resample_nearest(&labels, (w, h), (fw, fh)))
        .ok_or("instances: the input's size overflows")?;
    let mut counts = vec![0usize; cars.len() + 1];
    for p in instances.pixels() {
        counts[usize::from(p[0]).min(cars.len())] += 1;
    }
    let full_box = |b: [f64; 4]| [b[0] / sx, b[1] / sy, b[2] / sx, b[3] / sy];
    // Every car in the same tint: one mask of the pixels any car claims.
    let any_car: Vec<bool> = instances.pixels().map(|p| p[0] != 0).collect();
    let mut dots: Vec<(u32, u32)> = Vec::new();
    for (_, bj) in &cars {
        let cm = est.pose_model(camera, bj.joint.model).map_err(err)?;
        dots.extend(pipeline::overlay::wireframe_pixels(&cm, &bj.joint.pose, w, h));
    }
    let mut ov = full_size_overlay(full, &any_car, &dots, (sx, sy))?;
    let thick = (1.0 / sx.min(sy)).round().max(1.0) as u32;
    for (d, _) in &cars {
        pipeline::overlay::draw_box(&mut ov, full_box(d.bbox), [255, 0, 255], thick);
    }
    let lines: Vec<CarLine> = cars
        .iter()
        .enumerate()
        .map(|(i, (d, bj))| CarLine {
            k: i + 1,
            bbox: full_box(d.bbox),
            score: d.score,
            pose: PoseFields::of(&bj.joint.pose),
            car_pixels: counts[i + 1],
            energy: bj.joint.energy,
            car_model: mixture_name(est, bj.joint.model),
        })
        .collect();
    write_png(&out.join("instances.png"), &instances)?;
    write_png(&out.join("overlay.png"), &ov)?;
    let seconds = start.elapsed().as_secs_f64();
    let json = serde_json::json!({ "file": image.display().to_string(), "threshold": threshold, "cars": lines, "seconds": seconds });
    write_atomic(
        &out.join("cars.json"),
        serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?.as_bytes(),
    )?;
    eprintln!("infer: {} car(s) at or above the threshold {threshold:?}", lines.len());
    let best = cars.first();
    let pose = best.map_or(geometry::Pose::from_array([0.0; 6]), |c| c.1.joint.pose);
    Ok(OneResult {
        car: !cars.is_empty(),
        bbox: best.map(|c| full_box(c.0.bbox)),
        score: best.map(|c| c.0.score),
        pose: PoseFile::of(&pose, !cars.is_empty()),
        car_pixels: counts[1..].iter().sum(),
        seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::{downscale_area, resample_nearest};
    use image::{Rgb, RgbImage};

    #[test]
    fn an_area_downscale_by_an_integer_factor_is_the_blocks_mean() {
        let img = RgbImage::from_fn(12, 9, |x, y| {
            Rgb([(x * 20) as u8, (y * 25) as u8, ((x * y) % 256) as u8])
        });
        let small = downscale_area(&img, 4, 3);
        for (x, y, p) in small.enumerate_pixels() {
            for c in 0..3 {
                let sum: u32 = (0..3)
                    .flat_map(|dy| (0..3).map(move |dx| (3 * x + dx, 3 * y + dy)))
                    .map(|(xx, yy)| u32::from(img.get_pixel(xx, yy)[c]))
                    .sum();
                let mean = f64::from(sum) / 9.0;
                assert!((f64::from(p[c]) - mean).abs() <= 0.5 + 1e-4, "({x}, {y}) channel {c}");
            }
        }
    }

    #[test]
    fn an_area_downscale_keeps_a_flat_image_and_the_mean() {
        let flat = RgbImage::from_pixel(37, 23, Rgb([200, 13, 77]));
        assert!(downscale_area(&flat, 10, 7).pixels().all(|p| p.0 == [200, 13, 77]));
        // A non-integer factor: every input pixel's weight sums to one
        // output pixel's area, so the mean stays within rounding.
        let img = RgbImage::from_fn(37, 23, |x, y| Rgb([((x * 7 + y * 3) % 256) as u8, 0, 255]));
        let small = downscale_area(&img, 10, 7);
        let mean = |i: &RgbImage| {
            i.pixels().map(|p| f64::from(p[0])).sum::<f64>() / f64::from(i.width() * i.height())
        };
        assert!((mean(&img) - mean(&small)).abs() < 0.5, "{} vs {}", mean(&img), mean(&small));
        assert!(small.pixels().all(|p| p[1] == 0 && p[2] == 255));
        assert_eq!(downscale_area(&img, 37, 23), img);
    }

    #[test]
    fn nearest_resampling_takes_the_pixel_under_each_centre_either_way() {
        let work = [1u8, 2, 3, 4, 5, 6]; // 3 × 2
        let full = resample_nearest(&work, (3, 2), (6, 4));
        assert_eq!(&full[..6], &[1, 1, 2, 2, 3, 3]);
        assert_eq!(&full[12..18], &[4, 4, 5, 5, 6, 6]);
        assert_eq!(resample_nearest(&work, (3, 2), (3, 2)), work.to_vec());
        assert_eq!(resample_nearest(&work, (3, 2), (7, 5)).len(), 35);
        // And back down: each 2 × 2 block's pixel under the centre.
        assert_eq!(resample_nearest(&full, (6, 4), (3, 2)), work.to_vec());
    }
}
