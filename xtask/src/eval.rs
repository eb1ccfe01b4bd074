//! `cargo xtask eval`: the paper's experiments on a split, `metrics.json`,
//! `report.md`, plots, overlays and `index.html`.
//!
//! 1. Segmentation given the true pose (Table 1: Unary, Unary+Pairwise,
//!    projected wireframe, Shape, Volume), on every validation image.
//! 2. Pose given the true segmentation (Table 4, Fig. 6): No-Seg, Shape,
//!    Volume, each also inside the box prior of the detector's best box,
//!    on every image (or the first `--pose-images`); and the 8-way azimuth of Table 3 on
//!    `--azimuth8-images` views of the 3DObject-layout set.
//! 3. Joint inference (Table 5): B1, B2 and the alternation for Shape and
//!    Volume, on every image (or the first `--joint-images`).
//!
//! Every image's results are kept as records; the tables are computed from
//! the records. `--shard K/N` computes the records of the K-th of N slices
//! (images `i` with `i mod N = K − 1`) and writes them to `partial.json`;
//! `--merge DIR…` reads the slices back and writes the same `metrics.json`
//! (up to its `timing` section) as one run over everything.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use datasets::{object3d, Sample, Split};
use geometry::{Pose, PoseCell, PoseSpace};
use image::{Rgb, RgbImage};
use pipeline::metrics::{
    average_precision, azimuth8, azimuth_error_deg, detection_accuracy, oriented_accuracy,
    voc_overlap, IouCounts,
};
use pipeline::{
    box_prior, joint_from, model_box, no_seg_start, search_pose, segment_given_pose,
    BoxPriorParams, CarModel3d, Frame, JointMethod, JointParams, LeafValue, ModelKind,
    PoseObjective, PoseParams, Weights,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::common::{bar, read_text, workspace_root, write_atomic, write_jpeg, write_png, Result};
use crate::data::{load, roots, DataArgs};
use crate::modelfile::ModelDir;
use crate::train::{examples, CarModels};

/// `cargo xtask eval`.
#[derive(Args, Clone, Debug)]
pub(crate) struct EvalArgs {
    #[command(flatten)]
    pub(crate) data: DataArgs,
    /// Model folder (default: the committed fixtures/models/default).
    #[arg(long)]
    pub(crate) model: Option<PathBuf>,
    /// Output folder (default target/eval).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Overlays to draw (the first validation images).
    #[arg(long, default_value_t = 6)]
    pub(crate) overlays: usize,
    /// Experiment 2 (pose given the true segmentation) on the first N
    /// validation images only (0: not run; default: every image).
    #[arg(long, value_name = "N")]
    pub(crate) pose_images: Option<usize>,
    /// Experiment 3 (joint inference) on the first N validation images
    /// only (0: not run; default: every image).
    #[arg(long, value_name = "N")]
    pub(crate) joint_images: Option<usize>,
    /// The 8-way azimuth experiment (Table 3) on N views spread over the
    /// 3DObject-layout set found as `3DObject/` beside `VOCdevkit/` (0: not
    /// run; skipped when there is no such set).
    #[arg(long, default_value_t = 48)]
    pub(crate) azimuth8_images: usize,
    /// Branch-and-bound budget of each pose search (cells expanded).
    #[arg(long, default_value_t = 3000)]
    pub(crate) max_expansions: u64,
    /// What a leaf of the pose grid is worth to the search: `bound` (the
    /// paper's: the search stops at the first leaf), `pooled` (the shape
    /// term's leaf bound plus the exact volume terms) or `exact` (the exact
    /// score at the leaf centre: the grid's optimum, far more cells).
    #[arg(long, default_value = "bound", value_parser = ["bound", "pooled", "exact"])]
    pub(crate) leaf_value: String,
    /// One search per 45° azimuth sector, each answer refined by local
    /// search on the exact score, the best kept — instead of the paper's
    /// one search and its leaf centre (see docs/experiments.md).
    #[arg(long)]
    pub(crate) refine: bool,
    /// Read a primitive's segment label this many pixels inside the
    /// model's silhouette instead of the model's own setting (0: the
    /// paper's `f_seg`).
    #[arg(long, value_name = "PX", value_parser = crate::train::parse_inset)]
    pub(crate) segment_inset: Option<f64>,
    /// Alternation steps of the joint inference.
    #[arg(long, default_value_t = 5)]
    pub(crate) joint_iterations: usize,
    /// Evaluate only the K-th of N slices and write `partial.json`
    /// (for job arrays; combine with `--merge`).
    #[arg(long, value_name = "K/N", conflicts_with = "merge")]
    pub(crate) shard: Option<String>,
    /// Combine the `partial.json` of these shard folders into the report.
    #[arg(long, num_args = 1.., value_name = "DIR")]
    pub(crate) merge: Vec<PathBuf>,
}

/// Version of `partial.json`.
const PARTIAL_VERSION: u32 = 1;

/// One pose search's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct PoseRun {
    azimuth_deg: f64,
    overlap: f64,
    azimuth_error_deg: f64,
    score: f64,
    expanded: u64,
    seconds: f64,
}

/// One joint-inference run's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct JointRun {
    counts: IouCounts,
    overlap: f64,
    azimuth_error_deg: f64,
    energy: f64,
    iterations: usize,
    expanded: u64,
    seconds: f64,
}

/// Everything one validation image contributes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct ImageRecord {
    index: usize,
    id: String,
    seg: BTreeMap<String, IouCounts>,
    /// The detector's best box and score, and its overlap with the truth.
    detection: Option<([f64; 4], f64, f64)>,
    pose: BTreeMap<String, PoseRun>,
    joint: BTreeMap<String, JointRun>,
    frame_seconds: f64,
}

/// One 3DObject view's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct ViewRecord {
    index: usize,
    label: usize,
    found: BTreeMap<String, usize>,
}

/// What a run (or a shard of one) computed.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Partial {
    version: u32,
    /// Data, model and settings: shards of one evaluation share it.
    fingerprint: serde_json::Value,
    shard: [usize; 2],
    images: Vec<ImageRecord>,
    views: Vec<ViewRecord>,
    /// Views the Table 3 experiment chose in all (0: not run).
    views_total: usize,
    overlays: Vec<String>,
    seconds: f64,
}

fn parse_shard(s: Option<&str>) -> Result<[usize; 2]> {
    let Some(s) = s else { return Ok([1, 1]) };
    let bad = || format!("--shard {s}: expected K/N with 1 ≤ K ≤ N");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) =
        (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if k == 0 || n == 0 || k > n {
        return Err(bad());
    }
    Ok([k, n])
}

fn overlay(s: &Sample, ours: &[bool], hull: &[bool], wire: &[(f64, f64)]) -> RgbImage {
    let (w, h) = s.image.dimensions();
    let mut img = RgbImage::from_fn(4 * w, h, |px, py| {
        let (c, x) = (px / w, px % w);
        let i = (py * w + x) as usize;
        let o = s.image.get_pixel(x, py).0;
        let dim = |o: [u8; 3]| [o[0] / 2, o[1] / 2, o[2] / 2];
        match c {
            0 => Rgb(o),
            1 => Rgb(if s.mask[i] { [o[0] / 2 + 127, o[1] / 2, o[2] / 2] } else { dim(o) }),
            2 => Rgb(if ours[i] { [o[0] / 2, o[1] / 2 + 127, o[2] / 2] } else { dim(o) }),
            _ => Rgb(if hull[i] { [o[0] / 2, o[1] / 2, o[2] / 2 + 100] } else { dim(o) }),
        }
    });
    // The visible wireframe points on the fourth panel.
    for &(x, y) in wire {
        if x >= 0.0 && y >= 0.0 && (x as u32) < w && (y as u32) < h {
            img.put_pixel(3 * w + x as u32, y as u32, Rgb([255, 255, 0]));
        }
    }
    img
}

/// The model's projected box at a pose, clipped to the image, and its
/// overlap with the true box.
fn pose_overlap(model: &CarModel3d, pose: &Pose, truth: [f64; 4], w: u32, h: u32) -> f64 {
    model_box(model, pose).map_or(0.0, |b| {
        let c = [b[0].max(0.0), b[1].max(0.0), b[2].min(w as f64 - 1.0), b[3].min(h as f64 - 1.0)];
        if c[0] > c[2] || c[1] > c[3] {
            0.0
        } else {
            voc_overlap(c, truth)
        }
    })
}

/// The pose runs of experiment 2: name, weights, with the segmentation,
/// with the box prior.
fn pose_runs(model: &ModelDir) -> Result<Vec<(String, Weights, bool, bool)>> {
    let sw = model.pose_weights_of(ModelKind::Shape)?;
    let vw = model.pose_weights_of(ModelKind::Volume)?;
    let base = [
        ("no_seg", Weights::NO_SEG, false),
        ("shape", Weights { shape: sw.shape.max(1e-6), ..Weights::default() }, true),
        ("volume", vw.pose_part(), true),
    ];
    let mut out = Vec::new();
    for with_box in [false, true] {
        for (n, w, seg) in &base {
            let name = if with_box { format!("{n}_box") } else { (*n).to_string() };
            out.push((name, *w, *seg, with_box));
        }
    }
    Ok(out)
}

/// Computes the records of the images and views of one slice.
#[allow(clippy::too_many_lines)]
fn compute(args: &EvalArgs, shard: [usize; 2]) -> Result<(Partial, Context)> {
    let start = Instant::now();
    let model_dir = args.model.clone().unwrap_or_else(crate::modelfile::default_model_dir);
    let mut model = ModelDir::load(&model_dir)?;
    if let Some(px) = args.segment_inset {
        model.frame.segment_inset = px;
    }
    let (roots, conv, desc) = roots(&args.data)?;
    let (val, counts) = load(&roots, &conv, Split::Val)?;
    let [k, n] = shard;
    let mine = |i: usize| i % n == k - 1;
    eprintln!(
        "eval: {} val samples from {desc}{}",
        val.len(),
        if n > 1 { format!(", shard {k}/{n}") } else { String::new() }
    );
    let idx: Vec<usize> = (0..val.len()).filter(|&i| mine(i)).collect();
    let chosen: Vec<&Sample> = idx.iter().map(|&i| &val[i]).collect();
    let models = CarModels::new(&model.wireframe, &model.frame);
    let t = Instant::now();
    let data = examples(&models, &chosen, &model.unary, &model.frame, "frames")?;
    let frame_s = t.elapsed().as_secs_f64() / chosen.len().max(1) as f64;
    let m = model.wireframe.primitives.len();
    let space = PoseSpace::default();
    let kinds = [ModelKind::Unary, ModelKind::UnaryPairwise, ModelKind::Shape, ModelKind::Volume];
    let weights: Vec<_> = kinds.iter().map(|&k| model.weights_of(k)).collect::<Result<_>>()?;
    let leaf_value = match args.leaf_value.as_str() {
        "pooled" => LeafValue::PooledShape,
        "exact" => LeafValue::CentreScore,
        _ => LeafValue::Bound,
    };
    let pp = PoseParams {
        max_expansions: Some(args.max_expansions),
        leaf_value,
        refine: args.refine.then(pipeline::RefineParams::default),
        ..PoseParams::default()
    };
    let runs = pose_runs(&model)?;
    let (pose_images, joint_images) =
        (args.pose_images.unwrap_or(usize::MAX), args.joint_images.unwrap_or(usize::MAX));
    let joint_params = JointParams {
        pose: pp.clone(),
        max_iterations: args.joint_iterations,
        ..JointParams::default()
    };
    let joint_runs: Vec<(String, Weights, JointMethod)> = {
        let mut v = Vec::new();
        for (mname, method) in
            [("b1", JointMethod::B1), ("b2", JointMethod::B2), ("am", JointMethod::Alternating)]
        {
            for kind in [ModelKind::Shape, ModelKind::Volume] {
                v.push((format!("{mname}_{}", kind.name()), model.weights_of(kind)?, method));
            }
        }
        v
    };
    // Experiment 1 on every image of the slice, 2 and 3 on every one too
    // unless limited to the first ones.
    let b = bar(data.len(), "images");
    /// An image's record, its Volume mask and the projected volume.
    type Done = (ImageRecord, Vec<bool>, Vec<bool>);
    let records: Result<Vec<Done>> = data
        .par_iter()
        .zip(&idx)
        .map(|((x, y), &i)| {
            let s = &val[i];
            let frame = &x.frame;
            let cm = models.get(frame.camera)?;
            let (w, h) = frame.image.dimensions();
            let mut rec = ImageRecord {
                index: i,
                id: s.id.clone(),
                frame_seconds: frame_s,
                ..ImageRecord::default()
            };
            let mut volume_mask = Vec::new();
            for (kind, wt) in kinds.iter().zip(&weights) {
                let terms = if wt.uses_pose() { x.terms.as_ref() } else { None };
                let (l, _) = segment_given_pose(frame, terms, wt, None)
                    .map_err(|e| format!("{}: {e}", s.id))?;
                let mask = frame.paint(&l).map_err(|e| e.to_string())?;
                rec.seg.entry(kind.name().into()).or_default().add(&mask, &s.mask, None);
                if *kind == ModelKind::Volume {
                    volume_mask = mask;
                }
            }
            let hull = x.terms.as_ref().map(|t| t.hull.clone()).unwrap_or_default();
            rec.seg.entry("projected_wireframe".into()).or_default().add(&hull, &s.mask, None);
            // The detector's best box and its prior, for the `_box` runs of
            // experiment 2 and for every run of experiment 3.
            let mut restrict: Option<PoseCell> = None;
            if i < pose_images.max(joint_images) {
                let det =
                    model.detector.best(&frame.image).map_err(|e| format!("{}: {e}", s.id))?;
                if let Some(d) = det {
                    rec.detection = Some((d.bbox, d.score, voc_overlap(d.bbox, s.bbox)));
                    restrict = Some(
                        box_prior(&cm, &space, d.bbox, &BoxPriorParams::default())
                            .map_err(|e| format!("{}: {e}", s.id))?,
                    );
                }
            }
            // No-Seg inside the detector's prior: the `no_seg_box` run of
            // experiment 2 and T⁰ of every B2 and AM run of experiment 3
            // (one search for all of them; see `pipeline::no_seg_start`).
            let start = if i < pose_images || i < joint_images {
                Some(
                    no_seg_start(frame, &cm, &space, restrict, &joint_params)
                        .map_err(|e| format!("{}: {e}", s.id))?,
                )
            } else {
                None
            };
            if i < pose_images {
                for (name, wt, with_seg, with_box) in &runs {
                    let seg = with_seg.then_some(y.labels.as_slice());
                    // No-Seg inside the prior is exactly the search of T⁰.
                    let is_start = *wt == Weights::NO_SEG && seg.is_none() && *with_box;
                    let (pose, score, expanded, seconds) = match start {
                        Some(st) if is_start => (st.pose, st.score, st.expanded, st.seconds),
                        _ => {
                            let t = Instant::now();
                            let obj = PoseObjective::new(frame, &cm, wt, seg, &pp)
                                .map_err(|e| format!("{}: {e}", s.id))?;
                            let r = if *with_box { restrict } else { None };
                            let (pose, score, expanded) = search_pose(&obj, &space, &pp, r)
                                .map_err(|e| format!("{}: {e}", s.id))?;
                            (pose, score, expanded, t.elapsed().as_secs_f64())
                        }
                    };
                    rec.pose.insert(
                        name.clone(),
                        PoseRun {
                            azimuth_deg: pose.azimuth.to_degrees(),
                            overlap: pose_overlap(&cm, &pose, s.bbox, w, h),
                            azimuth_error_deg: azimuth_error_deg(pose.azimuth, s.pose.azimuth),
                            score,
                            expanded,
                            seconds,
                        },
                    );
                }
            }
            if i < joint_images {
                for (name, wt, method) in &joint_runs {
                    let t = Instant::now();
                    let r = joint_from(
                        frame,
                        &cm,
                        wt,
                        *method,
                        &space,
                        restrict,
                        &joint_params,
                        start.as_ref(),
                    )
                    .map_err(|e| format!("{}: {name}: {e}", s.id))?;
                    // A run's time includes its T⁰ (searched once, above).
                    let shared = if *method == JointMethod::B1 {
                        0.0
                    } else {
                        start.map_or(0.0, |st| st.seconds)
                    };
                    let mut counts = IouCounts::default();
                    counts.add(&frame.paint(&r.labels).map_err(|e| e.to_string())?, &s.mask, None);
                    rec.joint.insert(
                        name.clone(),
                        JointRun {
                            counts,
                            overlap: pose_overlap(&cm, &r.pose, s.bbox, w, h),
                            azimuth_error_deg: azimuth_error_deg(r.pose.azimuth, s.pose.azimuth),
                            energy: r.energy,
                            iterations: r.iterations,
                            expanded: r.expanded,
                            seconds: t.elapsed().as_secs_f64() + shared,
                        },
                    );
                }
            }
            b.inc(1);
            Ok((rec, volume_mask, hull))
        })
        .collect();
    b.finish_and_clear();
    let records = records?;
    let out = out_dir(args);
    // Overlays of the first validation images in this slice.
    std::fs::create_dir_all(out.join("overlays")).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut overlays = Vec::new();
    for ((rec, ours, hull), (x, _)) in records.iter().zip(&data) {
        if rec.index >= args.overlays {
            continue;
        }
        let s = &val[rec.index];
        let cm = models.get(x.frame.camera)?;
        let wire: Vec<(f64, f64)> = cm
            .shape
            .project(&s.pose)
            .into_iter()
            .flatten()
            .filter(|p| p.visible)
            .map(|p| (p.pixel.x, p.pixel.y))
            .collect();
        let img = overlay(s, ours, hull, &wire);
        write_png(&out.join(format!("overlays/{}.png", s.id)), &img)?;
        let jname = format!("overlays/{}.jpg", s.id);
        write_jpeg(&out.join(&jname), &img, 85)?;
        overlays.push(jname);
    }
    let images: Vec<ImageRecord> = records.into_iter().map(|r| r.0).collect();
    // Table 3 on the 3DObject-layout set.
    let root = roots.voc.parent().and_then(|p| p.parent()).map(|p| p.join("3DObject"));
    let (views, views_total) = match root.filter(|r| r.is_dir() && args.azimuth8_images > 0) {
        Some(r) => azimuth8_views(&models, &r, &model, args.azimuth8_images, &pp, shard)?,
        None => (Vec::new(), 0),
    };
    let fingerprint = json!({
        "data": desc, "val": val.len(), "model": model_dir.display().to_string(), "model_command": model.command,
        "pose_images": pose_images.min(val.len()), "joint_images": joint_images.min(val.len()),
        "azimuth8_images": args.azimuth8_images, "max_expansions": args.max_expansions,
        "joint_iterations": args.joint_iterations, "overlays": args.overlays, "leaf_value": args.leaf_value, "refine": args.refine, "segment_inset": model.frame.segment_inset,
    });
    let partial = Partial {
        version: PARTIAL_VERSION,
        fingerprint,
        shard,
        images,
        views,
        views_total,
        overlays,
        seconds: start.elapsed().as_secs_f64(),
    };
    let ctx = Context {
        counts: json!({ "val": val.len(), "listed": counts.listed, "with_record": counts.with_record, "one_car": counts.one_car,
                        "fine_viewpoint": counts.fine_viewpoint, "in_sbd": counts.in_sbd }),
        model: json!({ "folder": model_dir.display().to_string(), "command": model.command, "primitives": m,
                       "weights": model.weights.iter().map(|(k, w)| (k.clone(), json!(w))).collect::<serde_json::Map<_, _>>(),
                       "pose_weights": model.pose_weights.iter().map(|(k, w)| (k.clone(), json!(w))).collect::<serde_json::Map<_, _>>() }),
    };
    Ok((partial, ctx))
}

/// What the report needs beside the records.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Context {
    counts: serde_json::Value,
    model: serde_json::Value,
}

/// Table 3: the 8-way azimuth class found given each chosen view's mask.
fn azimuth8_views(
    models: &CarModels<'_>,
    root: &Path,
    model: &ModelDir,
    n: usize,
    pp: &PoseParams,
    [k, shards]: [usize; 2],
) -> Result<(Vec<ViewRecord>, usize)> {
    let views = object3d::list(root).map_err(|e| e.to_string())?;
    if views.is_empty() {
        return Err(format!("{}: no 3DObject views", root.display()));
    }
    let step = (views.len() / n.max(1)).max(1);
    let chosen: Vec<(usize, &object3d::ObjectView)> =
        views.iter().step_by(step).take(n).enumerate().collect();
    let total = chosen.len();
    let mine: Vec<_> = chosen.into_iter().filter(|(i, _)| i % shards == k - 1).collect();
    let space = PoseSpace::default();
    let runs: Vec<_> = pose_runs(model)?.into_iter().filter(|r| !r.3).collect();
    let b = bar(mine.len(), "azimuth8");
    let out: std::result::Result<Vec<ViewRecord>, String> = mine
        .par_iter()
        .map(|(i, v)| {
            let img =
                image::open(&v.image).map_err(|e| format!("{}: {e}", v.image.display()))?.to_rgb8();
            let mask_path =
                v.mask.as_ref().ok_or_else(|| format!("{}: no mask", v.image.display()))?;
            let (_, _, mask) = object3d::read_mask(mask_path).map_err(|e| e.to_string())?;
            let frame = Frame::new(img, &model.unary, &model.frame)
                .map_err(|e| format!("{}: {e}", v.image.display()))?;
            let cm = models.get(frame.camera)?;
            let labels = frame.majority(&mask).map_err(|e| e.to_string())?;
            // Given the segmentation, its box is known: search inside its
            // box prior.
            let width = frame.image.width() as usize;
            let restrict = match synth::mask_bbox(&mask, width) {
                Some(b) => Some(
                    box_prior(&cm, &space, b.map(f64::from), &BoxPriorParams::default())
                        .map_err(|e| format!("{}: {e}", v.image.display()))?,
                ),
                None => None,
            };
            let mut found = BTreeMap::new();
            for (name, w, with_seg, _) in &runs {
                let seg = with_seg.then_some(labels.as_slice());
                let obj = PoseObjective::new(&frame, &cm, w, seg, pp).map_err(|e| e.to_string())?;
                let (pose, _, _) =
                    search_pose(&obj, &space, pp, restrict).map_err(|e| e.to_string())?;
                found.insert(name.clone(), azimuth8(pose.azimuth));
            }
            b.inc(1);
            Ok(ViewRecord { index: *i, label: v.azimuth, found })
        })
        .collect();
    b.finish_and_clear();
    Ok((out?, total))
}

fn out_dir(args: &EvalArgs) -> PathBuf {
    args.out.clone().unwrap_or_else(|| workspace_root().join("target").join("eval"))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

const THRESHOLDS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

fn at_thresholds(f: impl Fn(f64) -> f64) -> serde_json::Value {
    serde_json::Value::Object(THRESHOLDS.iter().map(|&t| (format!("{t}"), json!(f(t)))).collect())
}

fn curve(f: impl Fn(f64) -> f64) -> Vec<f64> {
    (0..=20).map(|k| f(k as f64 / 20.0)).collect()
}

/// The tables of `metrics.json` from the records (sorted by image).
#[allow(clippy::too_many_lines)]
fn summarize(
    images: &[ImageRecord],
    views: &[ViewRecord],
    views_total: usize,
) -> serde_json::Value {
    let mut seg: BTreeMap<String, IouCounts> = BTreeMap::new();
    for r in images {
        for (k, c) in &r.seg {
            seg.entry(k.clone()).or_default().merge(c);
        }
    }
    let seg_table: serde_json::Map<String, serde_json::Value> = seg
        .iter()
        .map(|(k, c)| {
            let r = c.iou();
            (k.clone(), json!({ "bg": r.bg, "car": r.car, "mean": r.mean }))
        })
        .collect();
    let pose_images: Vec<&ImageRecord> = images.iter().filter(|r| !r.pose.is_empty()).collect();
    let mut pose = serde_json::Map::new();
    if !pose_images.is_empty() {
        let names: Vec<String> = pose_images[0].pose.keys().cloned().collect();
        for name in names {
            let runs: Vec<&PoseRun> =
                pose_images.iter().filter_map(|r| r.pose.get(&name)).collect();
            let ovs: Vec<f64> = runs.iter().map(|p| p.overlap).collect();
            let dets: Vec<(f64, f64, bool)> =
                runs.iter().map(|p| (p.score, p.overlap, false)).collect();
            let n = runs.len();
            pose.insert(
                name,
                json!({
                    "images": n,
                    "oriented_accuracy": oriented_accuracy(&runs.iter().map(|p| (p.overlap, p.azimuth_error_deg)).collect::<Vec<_>>()),
                    "azimuth_median_error_deg": median(runs.iter().map(|p| p.azimuth_error_deg).collect()),
                    "detection_accuracy": at_thresholds(|t| detection_accuracy(&ovs, t)),
                    "ap": at_thresholds(|t| average_precision(&dets, n, t)),
                    "detection_accuracy_curve": curve(|t| detection_accuracy(&ovs, t)),
                    "ap_curve": curve(|t| average_precision(&dets, n, t)),
                    "expanded_median": median(runs.iter().map(|p| p.expanded as f64).collect()),
                }),
            );
        }
        let dets: Vec<(f64, f64, bool)> =
            pose_images.iter().filter_map(|r| r.detection.map(|d| (d.1, d.2, false))).collect();
        let ovs: Vec<f64> = pose_images.iter().map(|r| r.detection.map_or(0.0, |d| d.2)).collect();
        pose.insert(
            "detector".into(),
            json!({ "images": pose_images.len(), "detection_accuracy": at_thresholds(|t| detection_accuracy(&ovs, t)),
                    "ap": at_thresholds(|t| average_precision(&dets, pose_images.len(), t)) }),
        );
    } else {
        pose.insert("status".into(), json!("not run (--pose-images 0)"));
    }
    let joint_images: Vec<&ImageRecord> = images.iter().filter(|r| !r.joint.is_empty()).collect();
    let mut jt = serde_json::Map::new();
    if !joint_images.is_empty() {
        let names: Vec<String> = joint_images[0].joint.keys().cloned().collect();
        for name in names {
            let runs: Vec<&JointRun> =
                joint_images.iter().filter_map(|r| r.joint.get(&name)).collect();
            let mut c = IouCounts::default();
            for r in &runs {
                c.merge(&r.counts);
            }
            let iou = c.iou();
            let ovs: Vec<f64> = runs.iter().map(|p| p.overlap).collect();
            jt.insert(
                name,
                json!({
                    "images": runs.len(), "bg": iou.bg, "car": iou.car, "mean": iou.mean,
                    "detection": detection_accuracy(&ovs, 0.5),
                    "oriented": oriented_accuracy(&runs.iter().map(|p| (p.overlap, p.azimuth_error_deg)).collect::<Vec<_>>()),
                    "iterations_mean": runs.iter().map(|p| p.iterations as f64).sum::<f64>() / runs.len() as f64,
                    "expanded_median": median(runs.iter().map(|p| p.expanded as f64).collect()),
                }),
            );
        }
    } else {
        jt.insert("status".into(), json!("not run (--joint-images 0)"));
    }
    let mut az8 = serde_json::Map::new();
    if views.is_empty() {
        az8.insert(
            "status".into(),
            json!("not run (no 3DObject-layout set, or --azimuth8-images 0)"),
        );
    } else {
        for name in ["no_seg", "shape", "volume"] {
            let ok = views.iter().filter(|v| v.found.get(name) == Some(&v.label)).count();
            az8.insert(name.into(), json!(100.0 * ok as f64 / views.len() as f64));
        }
        az8.insert("images".into(), json!(views.len()));
        az8.insert("chosen".into(), json!(views_total));
    }
    json!({
        "seg_given_gt_pose": seg_table,
        "pose_given_gt_seg": pose,
        "azimuth8": az8,
        "joint": jt,
    })
}

pub(crate) fn run(args: &EvalArgs) -> Result<()> {
    let start = Instant::now();
    let out = out_dir(args);
    if !args.merge.is_empty() {
        return merge(args, &out, start);
    }
    let shard = parse_shard(args.shard.as_deref())?;
    let (partial, ctx) = compute(args, shard)?;
    if args.shard.is_some() {
        let text = serde_json::to_string(&json!({ "partial": partial, "context": ctx }))
            .map_err(|e| e.to_string())?;
        write_atomic(&out.join("partial.json"), text.as_bytes())?;
        eprintln!(
            "eval: shard {}/{} ({} images, {} views) in {}",
            shard[0],
            shard[1],
            partial.images.len(),
            partial.views.len(),
            out.join("partial.json").display()
        );
        return Ok(());
    }
    report(&out, &[partial], &ctx, start)
}

/// `--merge`: reads the shards, checks they are the slices of one
/// evaluation, and writes the report.
fn merge(args: &EvalArgs, out: &Path, start: Instant) -> Result<()> {
    let mut parts = Vec::new();
    let mut ctx = None;
    for dir in &args.merge {
        let p = dir.join("partial.json");
        let v: serde_json::Value =
            serde_json::from_str(&read_text(&p)?).map_err(|e| format!("{}: {e}", p.display()))?;
        let part: Partial = serde_json::from_value(v["partial"].clone())
            .map_err(|e| format!("{}: {e}", p.display()))?;
        if part.version != PARTIAL_VERSION {
            return Err(format!(
                "{}: partial version {}, this build reads {PARTIAL_VERSION}",
                p.display(),
                part.version
            ));
        }
        let c: Context = serde_json::from_value(v["context"].clone())
            .map_err(|e| format!("{}: {e}", p.display()))?;
        ctx.get_or_insert(c);
        // Overlays travel with their shard.
        for jpg in &part.overlays {
            for f in [jpg.clone(), jpg.replace(".jpg", ".png")] {
                let (src, dst) = (dir.join(&f), out.join(&f));
                if src != dst && src.is_file() {
                    let bytes =
                        std::fs::read(&src).map_err(|e| format!("{}: {e}", src.display()))?;
                    write_atomic(&dst, &bytes)?;
                }
            }
        }
        parts.push((p, part));
    }
    let (first_path, first) = &parts[0];
    let n = first.shard[1];
    let mut seen = vec![false; n];
    for (p, part) in &parts {
        if part.fingerprint != first.fingerprint {
            return Err(format!(
                "{}: not a shard of the same evaluation as {} (data, model or settings differ)",
                p.display(),
                first_path.display()
            ));
        }
        if part.shard[1] != n {
            return Err(format!(
                "{}: shard {}/{} among shards of {n}",
                p.display(),
                part.shard[0],
                part.shard[1]
            ));
        }
        if std::mem::replace(&mut seen[part.shard[0] - 1], true) {
            return Err(format!("{}: shard {}/{n} given twice", p.display(), part.shard[0]));
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(format!("--merge: shard {}/{n} is missing", missing + 1));
    }
    let parts: Vec<Partial> = parts.into_iter().map(|(_, p)| p).collect();
    let ctx = ctx.ok_or("--merge: no shards")?;
    report(out, &parts, &ctx, start)
}

/// The paper's Table 1 (VOC 2011 val), where our sources give it.
const PAPER_TABLE1: [(&str, Option<[f64; 3]>); 5] = [
    ("unary", Some([87.53, 51.51, 69.52])),
    ("unary_pairwise", None),
    ("projected_wireframe", None),
    ("shape", None),
    ("volume", None),
];

/// The paper's Unary+Pairwise car I/U (the floor).
const PAPER_UP_CAR: f64 = 54.6;

/// The paper's oriented detection accuracy (Table 4; specs/09 §3).
const PAPER_TABLE4: [(&str, f64); 6] = [
    ("no_seg", 11.45),
    ("shape", 13.86),
    ("volume", 27.11),
    ("no_seg_box", 19.28),
    ("shape_box", 23.49),
    ("volume_box", 28.31),
];

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// Writes `metrics.json`, `report.md`, the plots and `index.html` from the
/// records of all slices.
#[allow(clippy::too_many_lines)]
fn report(out: &Path, parts: &[Partial], ctx: &Context, start: Instant) -> Result<()> {
    let mut images: Vec<ImageRecord> =
        parts.iter().flat_map(|p| p.images.iter().cloned()).collect();
    images.sort_by_key(|r| r.index);
    let mut views: Vec<ViewRecord> = parts.iter().flat_map(|p| p.views.iter().cloned()).collect();
    views.sort_by_key(|v| v.index);
    let mut overlays: Vec<String> = parts.iter().flat_map(|p| p.overlays.iter().cloned()).collect();
    overlays.sort();
    let fp = &parts[0].fingerprint;
    let mut metrics = summarize(&images, &views, parts[0].views_total);
    let frame_s = median(images.iter().map(|r| r.frame_seconds).collect());
    let searches: Vec<f64> =
        images.iter().flat_map(|r| r.pose.values().map(|p| p.seconds)).collect();
    let expanded: Vec<f64> =
        images.iter().flat_map(|r| r.pose.values().map(|p| p.expanded as f64)).collect();
    let joint_s: Vec<f64> =
        images.iter().flat_map(|r| r.joint.values().map(|p| p.seconds)).collect();
    let mut per_run = serde_json::Map::new();
    if let Some(first) = images.iter().find(|r| !r.pose.is_empty()) {
        for name in first.pose.keys() {
            let v: Vec<f64> =
                images.iter().filter_map(|r| r.pose.get(name)).map(|p| p.seconds).collect();
            per_run.insert(format!("pose_{name}_s_median"), json!(median(v)));
        }
    }
    if let Some(first) = images.iter().find(|r| !r.joint.is_empty()) {
        for name in first.joint.keys() {
            let v: Vec<f64> =
                images.iter().filter_map(|r| r.joint.get(name)).map(|p| p.seconds).collect();
            per_run.insert(format!("joint_{name}_s_median"), json!(median(v)));
        }
    }
    metrics["timing"] = json!({
        "runs": per_run,
        "per_image_frame_s": frame_s,
        "pose_search_s_median": median(searches.clone()),
        "pose_search_expanded_median": median(expanded),
        "joint_run_s_median": median(joint_s),
        "shards": parts.len(),
        "shard_seconds": parts.iter().map(|p| p.seconds).collect::<Vec<_>>(),
        "total_s": start.elapsed().as_secs_f64() + if parts.len() > 1 { parts.iter().map(|p| p.seconds).sum::<f64>() } else { 0.0 },
    });
    metrics["counts"] = ctx.counts.clone();
    metrics["data"] = fp["data"].clone();
    metrics["model"] = ctx.model.clone();
    metrics["settings"] = fp.clone();
    write_atomic(
        &out.join("metrics.json"),
        serde_json::to_string_pretty(&metrics).map_err(|e| e.to_string())?.as_bytes(),
    )?;
    // report.md
    let seg = &metrics["seg_given_gt_pose"];
    let mut md = String::from("# Evaluation report\n\n");
    md += &format!(
        "Data: {}, {} validation images. Model: `{}`.\n\n",
        fp["data"].as_str().unwrap_or("?"),
        images.len(),
        fp["model"].as_str().unwrap_or("?")
    );
    md += "## Table 1 — segmentation given the ground-truth pose (I/U, %)\n\n";
    md += "| model | Bg. | Car | Mean | paper Bg. | paper Car | paper Mean |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n";
    for (name, paper) in PAPER_TABLE1 {
        let r = &seg[name];
        let ours = if r.is_object() {
            format!("{:.1} | {:.1} | {:.1}", num(&r["bg"]), num(&r["car"]), num(&r["mean"]))
        } else {
            "— | — | —".into()
        };
        let theirs = match paper {
            Some(p) => format!("{:.2} | {:.2} | {:.2}", p[0], p[1], p[2]),
            None if name == "unary_pairwise" => format!("— | {PAPER_UP_CAR:.1} | —"),
            None => "— | — | —".into(),
        };
        md += &format!("| {name} | {ours} | {theirs} |\n");
    }
    md += "\nThe paper's values are on VOC 2011 with SBD masks; ours on the data above, so only the orderings compare. \
           Paper values shown as — are not in the sources this project has.\n\n";
    md += "## Table 4 / Fig. 6 — pose given the ground-truth segmentation\n\n";
    let pose = &metrics["pose_given_gt_seg"];
    if pose.get("volume").is_some() {
        md += &format!(
            "First {} validation images; every search is {}, {} cells at most{}. \
             `_box` rows search inside the box prior of the built-in detector's best box (our stand-in for the paper's DPM). \
             Shape and Volume use the pose experiment's learnt weights.\n\n",
            pose["volume"]["images"],
            match fp["leaf_value"].as_str() {
                Some("pooled") => "a branch and bound whose leaves are worth their shape bound plus their exact volume terms",
                Some("exact") => "a branch and bound whose leaves are worth their centre's exact score (the grid's optimum)",
                _ => "the paper's (a leaf is worth its bound)",
            },
            fp["max_expansions"],
            if fp["refine"].as_bool() == Some(true) {
                ", run once per 45° azimuth sector, the best answer by exact score after a local refinement kept"
            } else {
                ""
            }
        );
        md += "| model | det. acc. @0.5 | AP @0.5 | oriented acc. | median azimuth error (°) | median cells | paper oriented acc. |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n";
        for (name, paper) in PAPER_TABLE4 {
            let r = &pose[name];
            md += &format!(
                "| {name} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0} | {paper:.2} |\n",
                num(&r["detection_accuracy"]["0.5"]),
                num(&r["ap"]["0.5"]),
                num(&r["oriented_accuracy"]),
                num(&r["azimuth_median_error_deg"]),
                num(&r["expanded_median"])
            );
        }
        md += &format!(
            "\nThe detector's own best box: detection accuracy @0.5 {:.1}, AP @0.5 {:.1}.\n\n",
            num(&pose["detector"]["detection_accuracy"]["0.5"]),
            num(&pose["detector"]["ap"]["0.5"])
        );
        let series = |key: &str| -> Vec<(Vec<f64>, [u8; 3])> {
            [
                ("no_seg", [140, 140, 140]),
                ("shape", [40, 90, 220]),
                ("volume", [220, 40, 40]),
                ("no_seg_box", [200, 200, 200]),
                ("shape_box", [140, 180, 250]),
                ("volume_box", [250, 150, 150]),
            ]
            .iter()
            .map(|(n, c)| {
                let v = pose[*n][key]
                    .as_array()
                    .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
                    .unwrap_or_default();
                (v, *c)
            })
            .collect()
        };
        for (key, file) in
            [("detection_accuracy_curve", "detection_accuracy.png"), ("ap_curve", "ap.png")]
        {
            let s = series(key);
            let refs: Vec<(&[f64], [u8; 3])> = s.iter().map(|(v, c)| (v.as_slice(), *c)).collect();
            write_png(&out.join(file), &crate::plot::curves(&refs))?;
        }
        md += "![detection accuracy over IoU thresholds](detection_accuracy.png) ![AP over IoU thresholds](ap.png)\n\n\
               *Left: detection accuracy, right: AP (%, y, 0–100) over the IoU threshold (x, 0–1): grey No-Seg, blue Shape, red Volume; \
               the paler colour of each is its box-prior variant (the paper's Fig. 6).*\n\n";
    } else {
        md += "Not run (`--pose-images N`).\n\n";
    }
    md += "## Table 3 — 8-way azimuth on the 3DObject-layout set (%)\n\n";
    let a = &metrics["azimuth8"];
    if a.get("volume").is_some() {
        md += &format!(
            "{} views spread over the set; the pose given the view's mask, searched inside the box prior of the mask's box, at most {} cells.\n\n",
            a["images"], fp["max_expansions"]
        );
        md += "| model | ours | paper |\n| --- | ---: | ---: |\n";
        for (name, paper) in [("no_seg", 78.13), ("shape", 85.42), ("volume", 91.67)] {
            md += &format!("| {name} | {:.1} | {paper:.2} |\n", num(&a[name]));
        }
        md += "\n";
    } else {
        md += "Not run (no 3DObject-layout set beside the data, or `--azimuth8-images 0`).\n\n";
    }
    md += "## Table 5 — joint inference\n\n";
    let j = &metrics["joint"];
    if j.get("am_volume").is_some() {
        md += &format!(
            "First {} validation images; B1: the pose given the Unary+Pairwise segmentation; B2: the segmentation given the No-Seg pose; \
             AM: alternating minimisation from both (at most {} steps); every search inside the box prior of the detector's best box. Detection: projected box I/U ≥ 0.5; oriented: and azimuth error < 20°.\n\n",
            j["am_volume"]["images"], fp["joint_iterations"]
        );
        md += "| run | Bg. | Car | Mean | detection | oriented | steps | median s |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
        for name in ["b1_shape", "b1_volume", "b2_shape", "b2_volume", "am_shape", "am_volume"] {
            let r = &j[name];
            md += &format!(
                "| {name} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |\n",
                num(&r["bg"]),
                num(&r["car"]),
                num(&r["mean"]),
                num(&r["detection"]),
                num(&r["oriented"]),
                num(&r["iterations_mean"]),
                num(&metrics["timing"]["runs"][format!("joint_{name}_s_median")])
            );
        }
        md += "\n";
    } else {
        md += "Not run (`--joint-images N`).\n\n";
    }
    md += &format!(
        "## Timing\n\nFrames (superpixels, unaries, HOG, pose terms): {frame_s:.2} s per image; pose search: median {:.2} s; \
         {} shard(s); total {:.1} s.\n\n",
        median(searches),
        parts.len(),
        num(&metrics["timing"]["total_s"])
    );
    md += "## Overlays\n\nimage | ground truth | Volume model given the true pose | projected volume and wireframe at the true pose\n\n";
    for f in &overlays {
        md += &format!("![{f}]({f})\n\n");
    }
    write_atomic(&out.join("report.md"), md.as_bytes())?;
    // index.html: the same tables, rendered without a Markdown engine.
    let mut html = String::from("<!doctype html><meta charset=\"utf-8\"><title>carseg3d evaluation</title>\
        <style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}img{max-width:100%}</style>");
    let mut in_table = false;
    for line in md.lines() {
        if line.starts_with('|') {
            if line.contains("---") {
                continue;
            }
            if !in_table {
                html += "<table>";
                in_table = true;
            }
            html += "<tr>";
            for cell in line.trim_matches('|').split('|') {
                html += &format!("<td>{}", cell.trim().replace('<', "&lt;"));
            }
            continue;
        }
        if in_table {
            html += "</table>";
            in_table = false;
        }
        if let Some(h) = line.strip_prefix("## ") {
            html += &format!("<h2>{h}</h2>");
        } else if let Some(h) = line.strip_prefix("# ") {
            html += &format!("<h1>{h}</h1>");
        } else if line.starts_with("![") {
            for part in line.split("![").skip(1) {
                if let Some(src) = part.split("](").nth(1).and_then(|r| r.split(')').next()) {
                    html += &format!("<p><img src=\"{src}\"></p>");
                }
            }
        } else if !line.is_empty() {
            html += &format!("<p>{}</p>", line.replace('<', "&lt;").replace('`', ""));
        }
    }
    if in_table {
        html += "</table>";
    }
    write_atomic(&out.join("index.html"), html.as_bytes())?;
    let car = |k: &str| num(&seg[k]["car"]);
    println!(
        "unary_car={:.1} unary_pairwise_car={:.1} projected_wireframe_car={:.1} shape_car={:.1} volume_car={:.1} volume_oriented={:.1} am_volume_car={:.1} images={} seconds={:.1}",
        car("unary"),
        car("unary_pairwise"),
        car("projected_wireframe"),
        car("shape"),
        car("volume"),
        num(&pose["volume"]["oriented_accuracy"]),
        num(&j["am_volume"]["car"]),
        images.len(),
        start.elapsed().as_secs_f64()
    );
    eprintln!("eval: report in {}", out.join("report.md").display());
    Ok(())
}
