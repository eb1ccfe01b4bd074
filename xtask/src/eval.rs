//! `cargo xtask eval`: the paper's experiments on a split, `metrics.json`,
//! `report.md`, overlays and `index.html`.
//!
//! Today: experiment 1, segmentation given the true pose (Table 1: Unary,
//! Unary+Pairwise, projected wireframe, Shape, Volume). The pose
//! experiments (2, 3) need pose inference at the paper's grid, which is not
//! yet fast enough here (see docs/benchmarks.md); the report says so.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use image::{Rgb, RgbImage};
use pipeline::datasets::{Sample, Split};
use pipeline::metrics::IouCounts;
use pipeline::{segment_given_pose, ModelKind};
use rayon::prelude::*;
use serde_json::json;

use crate::common::{bar, workspace_root, write_atomic, write_jpeg, write_png, Result};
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
    /// Overlays to draw.
    #[arg(long, default_value_t = 6)]
    pub(crate) overlays: usize,
    /// Run the pose experiment (pose given the true segmentation: No-Seg,
    /// Shape, Volume) on the first N validation images (0: not run; each
    /// search takes tens of seconds).
    #[arg(long, default_value_t = 0)]
    pub(crate) pose_images: usize,
    /// Branch-and-bound budget of each pose search (cells expanded).
    #[arg(long, default_value_t = 20_000)]
    pub(crate) max_expansions: u64,
    /// Run the 8-way azimuth experiment (Table 3) on N views of the
    /// 3DObject-layout set found as `3DObject/` beside `VOCdevkit/` (the
    /// synthetic turntable set, or a real one renamed into the layout of
    /// docs/datasets.md), spread over the set (0: not run).
    #[arg(long, default_value_t = 0)]
    pub(crate) azimuth8_images: usize,
}

/// Table 3: the 8-way azimuth class of the pose found given the view's
/// mask, for No-Seg, Shape and Volume, on `n` views spread over the set.
fn azimuth8_experiment(
    models: &CarModels<'_>,
    root: &std::path::Path,
    model: &ModelDir,
    n: usize,
    max_expansions: u64,
) -> Result<serde_json::Value> {
    use pipeline::datasets::object3d;
    use pipeline::geometry::PoseSpace;
    use pipeline::metrics::azimuth8;
    use pipeline::{best_pose, Frame, PoseObjective, PoseParams, Weights};
    let views = object3d::list(root).map_err(|e| e.to_string())?;
    if views.is_empty() {
        return Err(format!("{}: no 3DObject views", root.display()));
    }
    let step = (views.len() / n.max(1)).max(1);
    let chosen: Vec<_> = views.iter().step_by(step).take(n).collect();
    let space = PoseSpace::default();
    let pp = PoseParams { max_expansions: Some(max_expansions), ..PoseParams::default() };
    let (sw, vw) = (model.weights_of(ModelKind::Shape)?, model.weights_of(ModelKind::Volume)?);
    let runs: [(&str, Weights, bool); 3] = [
        ("no_seg", Weights([0.0, 0.0, 1.0, 0.0, 0.0]), false),
        ("shape", Weights([0.0, 0.0, sw.0[2].max(1e-6), 0.0, 0.0]), true),
        ("volume", Weights([0.0, 0.0, vw.0[2], vw.0[3], vw.0[4]]), true),
    ];
    let b = bar(chosen.len(), "azimuth8");
    let mut correct = [0usize; 3];
    for v in &chosen {
        let img =
            image::open(&v.image).map_err(|e| format!("{}: {e}", v.image.display()))?.to_rgb8();
        let mask_path = v.mask.as_ref().ok_or_else(|| format!("{}: no mask", v.image.display()))?;
        let (_, _, mask) = object3d::read_mask(mask_path).map_err(|e| e.to_string())?;
        let frame = Frame::new(img, &model.unary, &model.frame)
            .map_err(|e| format!("{}: {e}", v.image.display()))?;
        let cm = models.get(frame.camera)?;
        let labels = frame.majority(&mask).map_err(|e| e.to_string())?;
        for (k, (_, w, with_seg)) in runs.iter().enumerate() {
            let seg = with_seg.then_some(labels.as_slice());
            let obj =
                PoseObjective::new(&frame, &cm, w, seg, &space, &pp).map_err(|e| e.to_string())?;
            let (pose, _, _) =
                best_pose(&obj, &space, &pp, None, None).map_err(|e| e.to_string())?;
            if azimuth8(pose.azimuth) == v.azimuth {
                correct[k] += 1;
            }
        }
        b.inc(1);
    }
    b.finish_and_clear();
    let mut out = serde_json::Map::new();
    for (k, (name, _, _)) in runs.iter().enumerate() {
        out.insert((*name).into(), json!(100.0 * correct[k] as f64 / chosen.len() as f64));
    }
    out.insert("images".into(), json!(chosen.len()));
    out.insert("max_expansions".into(), json!(max_expansions));
    eprintln!("eval: azimuth8 {}", serde_json::Value::Object(out.clone()));
    Ok(serde_json::Value::Object(out))
}

fn median_u64(mut v: Vec<u64>) -> u64 {
    v.sort_unstable();
    v.get(v.len() / 2).copied().unwrap_or(0)
}

/// Experiment 2 on the first `n` samples: for No-Seg (`f_det`), Shape and
/// Volume, the pose given the true segmentation, its projected box against
/// the true box, and the azimuth error.
fn pose_experiment(
    models: &CarModels<'_>,
    data: &[(pipeline::SegExample, pipeline::Labelling)],
    val: &[Sample],
    model: &ModelDir,
    n: usize,
    max_expansions: u64,
) -> Result<serde_json::Value> {
    use pipeline::geometry::PoseSpace;
    use pipeline::metrics::{
        average_precision, azimuth_error_deg, detection_accuracy, oriented_accuracy, voc_overlap,
    };
    use pipeline::{best_pose, PoseObjective, PoseParams, PoseTerms, Weights};
    let space = PoseSpace::default();
    let pp = PoseParams { max_expansions: Some(max_expansions), ..PoseParams::default() };
    let shape_w = model.weights_of(ModelKind::Shape)?;
    let vol_w = model.weights_of(ModelKind::Volume)?;
    let runs: [(&str, Weights, bool); 3] = [
        ("no_seg", Weights([0.0, 0.0, 1.0, 0.0, 0.0]), false),
        ("shape", Weights([0.0, 0.0, shape_w.0[2].max(1e-6), 0.0, 0.0]), true),
        ("volume", Weights([0.0, 0.0, vol_w.0[2], vol_w.0[3], vol_w.0[4]]), true),
    ];
    let mut out = serde_json::Map::new();
    for (name, w, with_seg) in runs {
        let b = bar(n, &format!("pose {name}"));
        let per: std::result::Result<Vec<(f64, f64, f64, u64)>, String> = data[..n]
            .iter()
            .zip(&val[..n])
            .map(|((x, y), s)| {
                let frame = &x.frame;
                let cm = models.get(frame.camera)?;
                let seg = with_seg.then_some(y.labels.as_slice());
                let obj = PoseObjective::new(frame, &cm, &w, seg, &space, &pp)
                    .map_err(|e| e.to_string())?;
                let (pose, score, info) =
                    best_pose(&obj, &space, &pp, None, None).map_err(|e| e.to_string())?;
                let hull = PoseTerms::new(frame, &cm, &pose).map_err(|e| e.to_string())?.hull;
                let ov = pipeline::synth::mask_bbox(&hull, frame.image.width() as usize)
                    .map_or(0.0, |bx| voc_overlap(bx.map(f64::from), s.bbox));
                b.inc(1);
                Ok((ov, azimuth_error_deg(pose.azimuth, s.pose.azimuth), score, info.expanded))
            })
            .collect();
        b.finish_and_clear();
        let per = per?;
        let ovs: Vec<f64> = per.iter().map(|p| p.0).collect();
        let mut errs: Vec<f64> = per.iter().map(|p| p.1).collect();
        errs.sort_by(f64::total_cmp);
        let thresholds = [0.1, 0.3, 0.5, 0.7, 0.9];
        let curve: Vec<f64> = (0..=20).map(|k| detection_accuracy(&ovs, k as f64 / 20.0)).collect();
        let dets: Vec<(f64, f64, bool)> = per.iter().map(|p| (p.2, p.0, false)).collect();
        out.insert(
            name.into(),
            json!({
                "images": n,
                "oriented_accuracy": oriented_accuracy(&per.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>()),
                "azimuth_median_error_deg": errs[errs.len() / 2],
                "detection_accuracy": thresholds.iter().map(|&t| (format!("{t}"), json!(detection_accuracy(&ovs, t)))).collect::<serde_json::Map<_, _>>(),
                "ap": thresholds.iter().map(|&t| (format!("{t}"), json!(average_precision(&dets, n, t)))).collect::<serde_json::Map<_, _>>(),
                "expanded_median": median_u64(per.iter().map(|p| p.3).collect()),
                "max_expansions": max_expansions,
                "detection_accuracy_curve": curve,
            }),
        );
        eprintln!("eval: pose {name}: {}", out[name]);
    }
    Ok(serde_json::Value::Object(out))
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

pub(crate) fn run(args: &EvalArgs) -> Result<()> {
    let start = Instant::now();
    let model_dir = args.model.clone().unwrap_or_else(crate::modelfile::default_model_dir);
    let model = ModelDir::load(&model_dir)?;
    let out = args.out.clone().unwrap_or_else(|| workspace_root().join("target").join("eval"));
    let (roots, conv, desc) = roots(&args.data)?;
    let (val, counts) = load(&roots, &conv, Split::Val)?;
    eprintln!("eval: {} val samples from {desc}", val.len());
    let t = Instant::now();
    let models = CarModels::new(&model.wireframe, model.frame.cell_size);
    let data = examples(&models, &val, &model.unary, &model.frame, "frames")?;
    let frames_s = t.elapsed().as_secs_f64();
    let m = model.wireframe.primitives.len();
    let kinds = [ModelKind::Unary, ModelKind::UnaryPairwise, ModelKind::Shape, ModelKind::Volume];
    let weights: Vec<_> = kinds.iter().map(|&k| model.weights_of(k)).collect::<Result<_>>()?;
    let b = bar(data.len(), "segment");
    let t = Instant::now();
    type PerImage = (Vec<Vec<bool>>, Vec<bool>);
    let per: std::result::Result<Vec<PerImage>, String> = data
        .par_iter()
        .map(|(x, _)| {
            let masks = weights
                .iter()
                .map(|w| {
                    let terms = if w.uses_pose() { x.terms.as_ref() } else { None };
                    let (l, _) = segment_given_pose(&x.frame, terms, m, w, None)
                        .map_err(|e| e.to_string())?;
                    x.frame.paint(&l).map_err(|e| e.to_string())
                })
                .collect::<Result<Vec<_>>>()?;
            let hull = x.terms.as_ref().map(|t| t.hull.clone()).unwrap_or_default();
            b.inc(1);
            Ok((masks, hull))
        })
        .collect();
    let per = per?;
    b.finish_and_clear();
    let seg_s = t.elapsed().as_secs_f64();
    let mut iou: BTreeMap<&str, IouCounts> = BTreeMap::new();
    for ((masks, hull), s) in per.iter().zip(&val) {
        for (k, mask) in kinds.iter().zip(masks) {
            iou.entry(k.name()).or_default().add(mask, &s.mask, None);
        }
        iou.entry("projected_wireframe").or_default().add(hull, &s.mask, None);
    }
    // Overlays: image | truth | Volume | projected volume with the wireframe.
    std::fs::create_dir_all(out.join("overlays")).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut overlay_files = Vec::new();
    for (k, ((masks, hull), s)) in per.iter().zip(&val).enumerate().take(args.overlays) {
        let camera = data[k].0.frame.camera;
        let cm = models.get(camera)?;
        let wire: Vec<(f64, f64)> = cm
            .shape
            .project(&s.pose)
            .into_iter()
            .flatten()
            .filter(|p| p.visible)
            .map(|p| (p.pixel.x, p.pixel.y))
            .collect();
        let img = overlay(s, &masks[3], hull, &wire);
        write_png(&out.join(format!("overlays/{}.png", s.id)), &img)?;
        // A small JPEG beside it, for the report and the docs.
        let jname = format!("overlays/{}.jpg", s.id);
        write_jpeg(&out.join(&jname), &img, 85)?;
        overlay_files.push(jname);
    }
    let pose_given_gt_seg = if args.pose_images > 0 {
        pose_experiment(
            &models,
            &data,
            &val,
            &model,
            args.pose_images.min(val.len()),
            args.max_expansions,
        )?
    } else {
        json!({ "status": "not run (cargo xtask eval --pose-images N): pose inference at the paper's grid is too slow here yet (docs/benchmarks.md)" })
    };
    let azimuth8 = if args.azimuth8_images > 0 {
        let root = roots
            .voc
            .parent()
            .and_then(|p| p.parent())
            .map(|p| p.join("3DObject"))
            .unwrap_or_default();
        azimuth8_experiment(&models, &root, &model, args.azimuth8_images, args.max_expansions)?
    } else {
        json!({ "status": "not run (cargo xtask eval --azimuth8-images N)" })
    };
    let table: serde_json::Map<String, serde_json::Value> = iou
        .iter()
        .map(|(k, c)| {
            let r = c.iou();
            ((*k).to_string(), json!({ "bg": r.bg, "car": r.car, "mean": r.mean }))
        })
        .collect();
    let metrics = json!({
        "seg_given_gt_pose": table,
        "pose_given_gt_seg": pose_given_gt_seg,
        "azimuth8": azimuth8,
        "joint": { "status": "not run: needs pose inference" },
        "timing": { "frames_s": frames_s, "segmentation_s": seg_s, "total_s": start.elapsed().as_secs_f64(),
                    "per_image_frame_s": frames_s / val.len() as f64 },
        "counts": { "val": val.len(), "listed": counts.listed, "with_record": counts.with_record, "one_car": counts.one_car,
                    "fine_viewpoint": counts.fine_viewpoint, "in_sbd": counts.in_sbd },
        "data": desc,
        "model": { "folder": model_dir.display().to_string(), "command": model.command, "primitives": m,
                   "weights": model.weights.iter().map(|(k, w)| (k.clone(), json!(w.0))).collect::<serde_json::Map<_, _>>() },
    });
    write_atomic(
        &out.join("metrics.json"),
        serde_json::to_string_pretty(&metrics).map_err(|e| e.to_string())?.as_bytes(),
    )?;
    // report.md and index.html.
    let mut md = String::from("# Evaluation report\n\n");
    md += &format!(
        "Data: {desc}, {} validation images. Model: `{}`.\n\n",
        val.len(),
        model_dir.display()
    );
    md += "## Table 1 — segmentation given the ground-truth pose (I/U, %)\n\n";
    md += "| model | Bg. | Car | Mean | paper Bg. | paper Car | paper Mean |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n";
    for (name, paper) in PAPER_TABLE1 {
        let r = iou.get(name).map(|c| c.iou());
        let (ours, theirs) = match (r, paper) {
            (Some(r), Some(p)) => (
                format!("{:.1} | {:.1} | {:.1}", r.bg, r.car, r.mean),
                format!("{:.2} | {:.2} | {:.2}", p[0], p[1], p[2]),
            ),
            (Some(r), None) if name == "unary_pairwise" => (
                format!("{:.1} | {:.1} | {:.1}", r.bg, r.car, r.mean),
                format!("— | {PAPER_UP_CAR:.1} | —"),
            ),
            (Some(r), None) => {
                (format!("{:.1} | {:.1} | {:.1}", r.bg, r.car, r.mean), "— | — | —".into())
            }
            (None, _) => ("— | — | —".into(), "— | — | —".into()),
        };
        md += &format!("| {name} | {ours} | {theirs} |\n");
    }
    md += "\nThe paper's values are on VOC 2011 with SBD masks; ours on the data above, so only the orderings compare. \
           Paper values shown as — are not in the sources this project has.\n\n";
    md += "## Table 4 / Fig. 6 — pose given the ground-truth segmentation\n\n";
    if let Some(runs) = pose_given_gt_seg.as_object().filter(|o| o.contains_key("volume")) {
        md += "Budgeted searches (see `max_expansions`), on the first validation images only; the Shape and Volume weights are \
               the segmentation experiment's (the pose experiment's own structured model is not built yet).\n\n";
        md += "| model | images | det. acc. @0.5 | AP @0.5 | oriented acc. | median azimuth error (°) | paper oriented acc. |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n";
        for (name, paper) in [("no_seg", 11.45), ("shape", 13.86), ("volume", 27.11)] {
            let r = &runs[name];
            md += &format!(
                "| {name} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {paper:.2} |\n",
                r["images"],
                r["detection_accuracy"]["0.5"].as_f64().unwrap_or(f64::NAN),
                r["ap"]["0.5"].as_f64().unwrap_or(f64::NAN),
                r["oriented_accuracy"].as_f64().unwrap_or(f64::NAN),
                r["azimuth_median_error_deg"].as_f64().unwrap_or(f64::NAN)
            );
        }
        md += "\n";
        let curve = |n: &str| -> Vec<f64> {
            runs[n]["detection_accuracy_curve"]
                .as_array()
                .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
                .unwrap_or_default()
        };
        let (c0, c1, c2) = (curve("no_seg"), curve("shape"), curve("volume"));
        let img = crate::plot::curves(&[
            (&c0, [140, 140, 140]),
            (&c1, [40, 90, 220]),
            (&c2, [220, 40, 40]),
        ]);
        write_png(&out.join("detection_accuracy.png"), &img)?;
        md += "![detection accuracy over IoU thresholds](detection_accuracy.png)\n\n*Detection accuracy (%, y, 0–100) over the IoU threshold (x, 0–1): \
               grey No-Seg, blue Shape, red Volume (the paper's Fig. 6).*\n\n";
    } else {
        md += "Not run (`cargo xtask eval --pose-images N` runs it on N images): one search over the paper's 2.1 M-leaf grid takes \
               minutes per image here (see `docs/benchmarks.md`).\n\n";
    }
    md += "## Table 3 — 8-way azimuth on the 3DObject-layout set (%)\n\n";
    if let Some(a) = azimuth8.as_object().filter(|o| o.contains_key("volume")) {
        md += &format!(
            "{} views, every search stopped at {} cells.\n\n",
            a["images"], a["max_expansions"]
        );
        md += "| model | ours | paper |\n| --- | ---: | ---: |\n";
        for (name, paper) in [("no_seg", 78.13), ("shape", 85.42), ("volume", 91.67)] {
            md +=
                &format!("| {name} | {:.1} | {paper:.2} |\n", a[name].as_f64().unwrap_or(f64::NAN));
        }
        md += "\n";
    } else {
        md += "Not run (`cargo xtask eval --azimuth8-images N`).\n\n";
    }
    md += "## Table 5 — joint inference\n\nNot run yet (`metrics.json` marks it `not run`).\n\n";
    md += &format!("## Timing\n\nFrames (superpixels, unaries, HOG, pose terms): {frames_s:.1} s; segmentation: {seg_s:.1} s; total {:.1} s.\n\n", start.elapsed().as_secs_f64());
    md += "## Overlays\n\nimage | ground truth | Volume model | projected volume and wireframe at the true pose\n\n";
    for f in &overlay_files {
        md += &format!("![{f}]({f})\n\n");
    }
    write_atomic(&out.join("report.md"), md.as_bytes())?;
    let mut html = String::from("<!doctype html><meta charset=\"utf-8\"><title>carseg3d evaluation</title>\
        <style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}img{max-width:100%}</style>\
        <h1>Evaluation</h1>");
    html += &format!("<p>{desc}, {} validation images.</p><h2>Segmentation given the true pose (I/U, %)</h2><table><tr><th>model<th>Bg.<th>Car<th>Mean", val.len());
    for (k, c) in &iou {
        let r = c.iou();
        html += &format!(
            "<tr><td style=\"text-align:left\">{k}<td>{:.1}<td>{:.1}<td>{:.1}",
            r.bg, r.car, r.mean
        );
    }
    html += "</table>";
    if pose_given_gt_seg.get("volume").is_some() {
        html += "<h2>Detection accuracy over IoU thresholds</h2><p>grey No-Seg, blue Shape, red Volume (x: IoU threshold 0–1, y: accuracy 0–100 %)</p>\
                 <p><img src=\"detection_accuracy.png\"></p>";
    }
    html +=
        "<h2>Overlays</h2><p>image | ground truth | Volume | projected volume and wireframe</p>";
    for f in &overlay_files {
        html += &format!("<p><img src=\"{f}\"></p>");
    }
    write_atomic(&out.join("index.html"), html.as_bytes())?;
    let car = |k: &str| iou.get(k).map_or(f64::NAN, |c| c.iou().car);
    println!(
        "unary_car={:.1} unary_pairwise_car={:.1} projected_wireframe_car={:.1} shape_car={:.1} volume_car={:.1} images={} seconds={:.1}",
        car("unary"),
        car("unary_pairwise"),
        car("projected_wireframe"),
        car("shape"),
        car("volume"),
        val.len(),
        start.elapsed().as_secs_f64()
    );
    eprintln!("eval: report in {}", out.join("report.md").display());
    Ok(())
}
