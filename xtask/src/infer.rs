//! `cargo xtask infer`: one image. With `--pose`, the segmentation given
//! that pose; with `--mask`, the pose given that segmentation; with
//! neither, joint inference (alternating minimisation) inside the box prior
//! of the detector's best box (or of `--box`). The Volume model's weights
//! are used throughout (the pose experiment's for `--mask`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use geometry::{Pose, PoseSpace};
use image::{GrayImage, Luma, Rgb};
use pipeline::{
    joint, search_pose, segment_given_pose, CarModel3d, Frame, JointMethod, JointParams, ModelKind,
    PoseObjective, PoseParams, PoseTerms,
};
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
    /// Model folder (default: the committed fixtures/models/default).
    #[arg(long)]
    pub(crate) model: Option<PathBuf>,
    /// Output folder (default target/infer).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Branch-and-bound budget per pose search (cells expanded).
    #[arg(long, default_value_t = 20_000)]
    pub(crate) max_expansions: u64,
    /// A car box `x0,y0,x1,y1` (pixels, inclusive): search poses inside its
    /// box prior. Without it, joint inference uses the model's detector's
    /// best box.
    #[arg(long, value_name = "X0,Y0,X1,Y1")]
    pub(crate) r#box: Option<String>,
    /// Search the whole pose space (no box prior, no detector).
    #[arg(long, conflicts_with = "box")]
    pub(crate) no_box: bool,
}

/// Parses `x0,y0,x1,y1`.
fn parse_box(s: &str) -> Result<[f64; 4]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("--box {s}: expected four numbers x0,y0,x1,y1"))?;
    match v.as_slice() {
        &[a, b, c, d] => Ok([a, b, c, d]),
        _ => Err(format!("--box {s}: expected four numbers x0,y0,x1,y1")),
    }
}

/// `pose.json`.
#[derive(Serialize, Deserialize, Debug)]
pub(crate) struct PoseFile {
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

fn read_mask(path: &Path, w: u32, h: u32) -> Result<Vec<bool>> {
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
    Ok(g.pixels().map(|p| p[0] == 255).collect())
}

pub(crate) fn run(args: &InferArgs) -> Result<()> {
    let start = Instant::now();
    let model_dir = args.model.clone().unwrap_or_else(crate::modelfile::default_model_dir);
    let model = ModelDir::load(&model_dir)?;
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
    let frame = Frame::new(img.clone(), &model.unary, &model.frame)
        .map_err(|e| format!("{}: {e}", args.image.display()))?;
    let cm = CarModel3d::for_frames(&model.wireframe, frame.camera, &model.frame)
        .map_err(|e| e.to_string())?;
    let w_vol = model.weights_of(ModelKind::Volume)?;
    let space = PoseSpace::default();
    let pp = PoseParams { max_expansions: Some(args.max_expansions), ..PoseParams::default() };
    let user_box = args.r#box.as_deref().map(parse_box).transpose()?;
    let bbox = match (user_box, args.no_box, &given_pose, &given_mask) {
        (Some(b), _, _, _) => Some(b),
        (None, false, None, None) => {
            model.detector.best(&img).map_err(|e| format!("detector: {e}"))?.map(|d| {
                eprintln!(
                    "infer: detector box {:?} (score {:.2})",
                    d.bbox.map(f64::round),
                    d.score
                );
                d.bbox
            })
        }
        _ => None,
    };
    let restrict = bbox
        .map(|b| pipeline::box_prior(&cm, &space, b, &pipeline::BoxPriorParams::default()))
        .transpose()
        .map_err(|e| format!("--box: {e}"))?;
    let (labels, pose, score, energy, iterations) = if let Some(pose) = given_pose {
        let terms = PoseTerms::new(&frame, &cm, &pose).map_err(|e| e.to_string())?;
        let (x, e) =
            segment_given_pose(&frame, Some(&terms), &w_vol, None).map_err(|e| e.to_string())?;
        (x, pose, None, Some(e), 1)
    } else if let Some(mask) = &given_mask {
        let labels = frame.majority(mask).map_err(|e| e.to_string())?;
        // The pose experiment's weights (learnt given true segmentations).
        let w_pose = model.pose_weights_of(ModelKind::Volume)?;
        let obj = PoseObjective::new(&frame, &cm, &w_pose, Some(&labels), &pp)
            .map_err(|e| e.to_string())?;
        let (pose, s, expanded) =
            search_pose(&obj, &space, &pp, restrict).map_err(|e| e.to_string())?;
        eprintln!("infer: pose search, {expanded} cells expanded");
        (labels, pose, Some(s), None, 1)
    } else {
        let jp = JointParams { pose: pp, max_iterations: 3, ..JointParams::default() };
        let r = joint(&frame, &cm, &w_vol, JointMethod::Alternating, &space, restrict, &jp)
            .map_err(|e| e.to_string())?;
        eprintln!("infer: {} alternation steps, {} cells expanded", r.iterations, r.expanded);
        (r.labels, r.pose, None, Some(r.energy), r.iterations)
    };
    let mask = frame.paint(&labels).map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();
    let car_pixels = mask.iter().filter(|&&c| c).count();
    let pf = PoseFile {
        azimuth_deg: pose.azimuth.to_degrees(),
        elevation_m: pose.elevation,
        tilt_deg: pose.tilt.to_degrees(),
        depth_m: pose.depth,
        u_deg: pose.u.to_degrees(),
        v_deg: pose.v.to_degrees(),
        score,
        energy,
        iterations: Some(iterations),
        seconds: Some(seconds),
    };
    let m_img =
        GrayImage::from_fn(w, h, |x, y| Luma([if mask[(y * w + x) as usize] { 255 } else { 0 }]));
    let wire: Vec<(u32, u32)> = cm
        .shape
        .project(&pose)
        .into_iter()
        .flatten()
        .filter(|p| {
            p.visible
                && p.pixel.x >= 0.0
                && p.pixel.y >= 0.0
                && p.pixel.x < w as f64
                && p.pixel.y < h as f64
        })
        .map(|p| (p.pixel.x as u32, p.pixel.y as u32))
        .collect();
    let mut ov = image::RgbImage::from_fn(w, h, |x, y| {
        let o = img.get_pixel(x, y).0;
        if mask[(y * w + x) as usize] {
            Rgb([o[0] / 2, o[1] / 2 + 127, o[2] / 2])
        } else {
            Rgb(o)
        }
    });
    for (x, y) in wire {
        ov.put_pixel(x, y, Rgb([255, 255, 0]));
    }
    write_png(&out.join("mask.png"), &m_img)?;
    write_png(&out.join("overlay.png"), &ov)?;
    write_atomic(
        &out.join("pose.json"),
        serde_json::to_string_pretty(&pf).map_err(|e| e.to_string())?.as_bytes(),
    )?;
    println!(
        "azimuth_deg={:.1} depth_m={:.2} car_pixels={car_pixels} seconds={seconds:.2}",
        pf.azimuth_deg, pf.depth_m
    );
    Ok(())
}
