//! `cargo xtask infer`: one image through `pipeline::Estimator` (the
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
use image::{GrayImage, Luma};
use pipeline::{Estimator, EstimatorParams, Given, PixelMask};
use serde::{Deserialize, Serialize};

use crate::common::{read_text, workspace_root, write_atomic, write_png, Result};
use crate::modelfile::ModelDir;

/// `cargo xtask infer`.
#[derive(Args, Clone, Debug)]
pub(crate) struct InferArgs {
    /// The image (PNG or JPEG).
    #[arg(long)]
    pub(crate) image: PathBuf,
    /// A car mask (PNG, 0/255, the image's size): estimate the pose given it.
    #[arg(long, conflicts_with = "pose")]
    pub(crate) mask: Option<PathBuf>,
    /// A pose (JSON as written by infer): segment given it.
    #[arg(long)]
    pub(crate) pose: Option<PathBuf>,
    /// Model folder (default: the committed fixtures/models/real, learnt
    /// from real photos; fixtures/models/default, learnt from synthetic
    /// scenes, when that folder is absent).
    #[arg(long)]
    pub(crate) model: Option<PathBuf>,
    /// Output folder (default target/infer).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Branch-and-bound budget per pose search (cells expanded; default:
    /// the estimator's, 3 000, as in the evaluation).
    #[arg(long)]
    pub(crate) max_expansions: Option<u64>,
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
    /// centre). Without --calib, --focal or --hfov: the model's (55°, the
    /// paper's).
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
    /// `calib`, `focal`, `hfov` or `model` (the model's default).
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
    azimuth_deg: f64,
    elevation_m: f64,
    tilt_deg: f64,
    depth_m: f64,
    u_deg: f64,
    v_deg: f64,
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
}

fn yes() -> bool {
    true
}

impl PoseFile {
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

fn read_image(path: &Path) -> Result<image::RgbImage> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if bytes.is_empty() {
        return Err(format!("{}: empty file", path.display()));
    }
    image::load_from_memory(&bytes)
        .map(|i| i.to_rgb8())
        .map_err(|e| format!("{}: not an image ({e})", path.display()))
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

pub(crate) fn run(args: &InferArgs) -> Result<()> {
    let start = Instant::now();
    let model_dir = args.model.clone().unwrap_or_else(|| {
        let real = crate::modelfile::real_model_dir();
        if real.is_dir() {
            real
        } else {
            crate::modelfile::default_model_dir()
        }
    });
    let ModelDir { model, .. } = ModelDir::load(&model_dir)?;
    let img = read_image(&args.image)?;
    let (w, h) = img.dimensions();
    let given_mask = args.mask.as_ref().map(|p| read_mask(p, w, h)).transpose()?;
    let given_pose = match &args.pose {
        Some(p) => {
            let f: PoseFile = serde_json::from_str(&read_text(p)?)
                .map_err(|e| format!("{}: {e}", p.display()))?;
            let pose = f.pose();
            pose.validate().map_err(|e| format!("{}: {e}", p.display()))?;
            Some(pose)
        }
        None => None,
    };
    let out = args.out.clone().unwrap_or_else(|| workspace_root().join("target").join("infer"));
    let mut params = EstimatorParams { use_detector: !args.no_box, ..EstimatorParams::default() };
    if let Some(n) = args.max_expansions {
        params.joint.pose.max_expansions = Some(n);
    }
    let cam = camera(args, w, h)?;
    if let Some((c, _, depth)) = &cam {
        params.space = PoseSpace::for_camera(c, *depth).map_err(|e| e.to_string())?;
    }
    let est = Estimator::new(model, params).map_err(|e| e.to_string())?;
    let user_box = args.r#box.as_deref().map(parse_box).transpose()?;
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
        format!("{}: {what}: {e}", args.image.display())
    })?;
    if let Some((b, score)) = e.bbox {
        let from = match (given, score) {
            (Given::Nothing, Some(s)) => format!("the detector's box (score {s:.2})"),
            (Given::Mask(_), _) => "the mask's box".to_string(),
            _ => "the given box".to_string(),
        };
        eprintln!("infer: searching inside the box prior of {from} {:?}", b.map(f64::round));
    }
    eprintln!("infer: {} step(s), {} cells expanded", e.iterations, e.expanded);
    let t = &e.times;
    eprintln!(
        "infer: seconds: superpixels {:.3}, unaries {:.3}, HOG {:.3}, detector {:.3}, segmentation {:.3}, pose {:.3}",
        t.superpixels, t.unaries, t.hog, t.detection, t.segmentation, t.pose
    );
    let seconds = start.elapsed().as_secs_f64();
    let car_pixels = e.mask.iter().filter(|&&c| c).count();
    let pose = e.pose;
    let detection = e.bbox.and_then(|(b, s)| Some((b, s?)));
    let pf = PoseFile {
        car: e.car,
        detection,
        azimuth_deg: pose.azimuth.to_degrees(),
        elevation_m: pose.elevation,
        tilt_deg: pose.tilt.to_degrees(),
        depth_m: pose.depth,
        u_deg: pose.u.to_degrees(),
        v_deg: pose.v.to_degrees(),
        score: e.score,
        energy: e.energy,
        iterations: Some(e.iterations),
        seconds: Some(seconds),
        camera: Some(CameraFile {
            fx: e.camera.focal().x,
            fy: e.camera.focal().y,
            cx: e.camera.principal_point().x,
            cy: e.camera.principal_point().y,
            from: cam.map_or("model", |c| c.1).to_string(),
        }),
    };
    let m_img =
        GrayImage::from_fn(w, h, |x, y| Luma([if e.mask[(y * w + x) as usize] { 255 } else { 0 }]));
    let cm = est.car_model(e.camera).map_err(|e| e.to_string())?;
    let ov = if e.car {
        pipeline::overlay::result_overlay(&img, &e.mask, &cm, &pose).map_err(|e| e.to_string())?
    } else {
        img.clone()
    };
    write_png(&out.join("mask.png"), &m_img)?;
    write_png(&out.join("overlay.png"), &ov)?;
    write_atomic(
        &out.join("pose.json"),
        serde_json::to_string_pretty(&pf).map_err(|e| e.to_string())?.as_bytes(),
    )?;
    if !e.car {
        let score = detection.map_or(f64::NEG_INFINITY, |d| d.1);
        let threshold = est.model().detector.as_ref().and_then(|d| d.threshold).unwrap_or(f64::NAN);
        eprintln!("infer: no car (the detector's best score {score:.3} is below its threshold {threshold:.3})");
        println!("car=false score={score:.3} threshold={threshold:.3} seconds={seconds:.2}");
        return Ok(());
    }
    println!(
        "car=true azimuth_deg={:.1} depth_m={:.2} car_pixels={car_pixels} seconds={seconds:.2}",
        pf.azimuth_deg, pf.depth_m
    );
    Ok(())
}
