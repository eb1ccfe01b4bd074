//! `cargo xtask train --ig02 DIR [--kitti DIR] [--stanford-cars-3d DIR]
//! [--synthetic N]`: a model learnt from real photos.
//!
//! - The unaries from IG02's training split (visible car pixels against
//!   background, occluded parts void), on three images in five; the other
//!   two learn the weights on unaries that never saw them (cross-fitting).
//! - The detector from real positives — IG02's cars (the box of each car's
//!   visible pixels), Stanford-Cars-3D's crops (the whole crop; no
//!   negatives drawn from it), KITTI's cars of one fold of the frames — and
//!   negatives drawn, then mined, from the photos' car-free windows (other
//!   cars, Vans and `DontCare` regions ignored).
//! - The segmentation weights of the four models by BCFW on the weight
//!   images, loss weighted by each superpixel's non-void area; Shape and
//!   Volume need a pose, and IG02 has none: each image's largest car gets
//!   the pose searched given its true mask (a pseudo-truth).
//! - The pose weights are the base model's (learnt on synthetic scenes with
//!   their true poses): none of these sets gives both a mask and a pose.
//!
//! `--synthetic N` adds the first N synthetic training scenes to the
//! unaries' and the detector's training. Killed and run again with the same
//! arguments it resumes from its finished stages.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use datasets::ig02::{Ig02Image, Ig02Root};
use datasets::kitti::{Difficulty, KittiRoot, ObjectType};
use datasets::stanford3d::Stanford3dRoot;
use detector::{Detector, DetectorImage, DetectorParams};
use pipeline::appearance::{UnaryModel, UnaryParams};
use pipeline::{
    learn_seg_weights, search_pose, train_unaries, CarModels, Frame, Labelling, Model, ModelInfo,
    ModelKind, PixelMask, PoseObjective, PoseTerms, SegExample, SuperpixelLabels, Weights,
};
use rayon::prelude::*;
use std::sync::Arc;

use crate::common::{bar, workspace_root, Result};
use crate::modelfile::ModelDir;
use crate::train::{Stages, TrainArgs};

/// The default folder of a model learnt from real photos.
pub(crate) fn default_out() -> PathBuf {
    workspace_root().join("target").join("carseg3d").join("model-real")
}

/// Whether IG02 training image `i` (of the split's list) trains the
/// unaries (three in five) or the weights.
fn for_unaries(i: usize) -> bool {
    i % 5 < 3
}

/// The boxes of an IG02 image's cars, and whether each is a clean positive
/// (not marked difficult, at least `min_side` pixels each way).
fn ig02_boxes(img: &Ig02Image, min_side: f64) -> Vec<([f64; 4], bool)> {
    img.cars
        .iter()
        .filter_map(|(_, visible, flags)| {
            let b = img.car_box(visible)?;
            let ok =
                !flags.difficult && b[2] - b[0] + 1.0 >= min_side && b[3] - b[1] + 1.0 >= min_side;
            Some((b, ok))
        })
        .collect()
}

/// The training labelling of an IG02 frame: each superpixel's majority
/// among its known (non-void) pixels, its loss weighted by their share of
/// the image (an all-void superpixel weighs nothing).
fn labelling(frame: &Frame, img: &Ig02Image) -> Result<Labelling> {
    let seg = &frame.segmentation;
    let known: Vec<bool> = img.void.iter().map(|&v| !v).collect();
    let car_known: Vec<bool> = img.car.iter().zip(&img.void).map(|(&c, &v)| c && !v).collect();
    let k = seg.counts_in_mask(&known).map_err(|e| format!("{}: {e}", img.id))?;
    let c = seg.counts_in_mask(&car_known).map_err(|e| format!("{}: {e}", img.id))?;
    let n = frame.pixels() as f64;
    let labels =
        SuperpixelLabels::new(c.iter().zip(&k).map(|(&c, &k)| k > 0 && 2 * c >= k).collect());
    let area: Arc<[f64]> = k.iter().map(|&k| f64::from(k) / n).collect();
    Ok(Labelling { labels, area })
}

pub(crate) fn run(args: &TrainArgs, ig02: &Path) -> Result<()> {
    let start = Instant::now();
    let root = Ig02Root::new(ig02);
    let info = root.info().map_err(|e| e.to_string())?;
    let ids = root.split("cars_train.txt").map_err(|e| e.to_string())?;
    if ids.len() < 5 {
        return Err(format!(
            "{}: {} training images; at least 5 are needed",
            ig02.display(),
            ids.len()
        ));
    }
    let b = bar(ids.len(), "ig02 photos");
    let images: Vec<Ig02Image> = ids
        .par_iter()
        .map(|id| {
            let r = root.load(id, info.get(id)).map_err(|e| e.to_string());
            b.inc(1);
            r
        })
        .collect::<Result<_>>()?;
    b.finish_and_clear();
    let base_dir = workspace_root().join("fixtures").join("models").join("default");
    let base = ModelDir::load(&base_dir)?.model;
    let out = args.out.clone().unwrap_or_else(default_out);
    let synthetic = if args.synthetic > 0 {
        let (roots, conv, desc) = crate::data::roots(&args.data)?;
        let (train, _) = crate::data::load(&roots, &conv, datasets::Split::Train)?;
        eprintln!(
            "train: {} of {} synthetic scenes from {desc} join the real photos",
            args.synthetic.min(train.len()),
            train.len()
        );
        train.into_iter().take(args.synthetic).collect()
    } else {
        Vec::new()
    };
    let stages = Stages::open(
        &out,
        &serde_json::json!({
            "recipe": "real", "ig02": ig02.display().to_string(), "ig02_images": images.len(),
            "kitti": args.kitti.as_ref().map(|p| p.display().to_string()), "kitti_fold": args.kitti_fold,
            "stanford_cars_3d": args.stanford_cars_3d.as_ref().map(|p| p.display().to_string()),
            "synthetic": synthetic.len(), "rounds": args.rounds, "passes": args.passes,
            "lambda": args.lambda, "detector_c": args.detector_c, "segment_inset": args.segment_inset,
        }),
    )?;
    let fp = pipeline::FrameParams { segment_inset: args.segment_inset, ..base.frame.clone() };
    let (unary_imgs, weight_imgs): (Vec<&Ig02Image>, Vec<&Ig02Image>) = {
        let mut u = Vec::new();
        let mut w = Vec::new();
        for (i, im) in images.iter().enumerate() {
            if for_unaries(i) {
                u.push(im)
            } else {
                w.push(im)
            }
        }
        (u, w)
    };
    // Stage 1: the unaries.
    let (unary, uinfo) = match stages.done("unary.json") {
        Some(t) => {
            let u = UnaryModel::from_json(&t).map_err(|e| format!("stages/unary.json: {e}"))?;
            let info = stages
                .done("unary_info.json")
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or(serde_json::Value::Null);
            (u, info)
        }
        None => {
            let t = Instant::now();
            let mut imgs: Vec<&image::RgbImage> = unary_imgs.iter().map(|i| &i.image).collect();
            let mut masks: Vec<&[bool]> = unary_imgs.iter().map(|i| i.car.as_slice()).collect();
            let no_void: Vec<Vec<bool>> =
                synthetic.iter().map(|s| vec![false; s.mask.len()]).collect();
            let mut voids: Vec<&[bool]> = unary_imgs.iter().map(|i| i.void.as_slice()).collect();
            for (s, v) in synthetic.iter().zip(&no_void) {
                imgs.push(&s.image);
                masks.push(&s.mask);
                voids.push(v);
            }
            let b = bar(imgs.len(), "superpixels");
            let (unary, ui) = train_unaries(
                &imgs,
                &masks,
                Some(&voids),
                &fp,
                &UnaryParams { rounds: args.rounds, ..UnaryParams::default() },
                || b.inc(1),
            )
            .map_err(|e| format!("train unaries: {e}"))?;
            b.finish_and_clear();
            eprintln!(
                "train: unaries on {} photos (+{} synthetic) in {:.1} s (holdout accuracy {:.3})",
                unary_imgs.len(),
                synthetic.len(),
                t.elapsed().as_secs_f64(),
                ui.holdout_accuracy
            );
            let info = serde_json::json!({ "photos": unary_imgs.len(), "synthetic": synthetic.len(), "rounds": ui.rounds, "train_accuracy": ui.train_accuracy, "holdout_accuracy": ui.holdout_accuracy, "seconds": ui.seconds });
            stages.save("unary_info.json", &info.to_string())?;
            stages.save("unary.json", &unary.to_json())?;
            (unary, info)
        }
    };
    // Stage 2: the detector.
    let (detector, dinfo) = match stages.done("detector.json") {
        Some(t) => {
            let d: Detector =
                serde_json::from_str(&t).map_err(|e| format!("stages/detector.json: {e}"))?;
            d.validate().map_err(|e| format!("stages/detector.json: {e}"))?;
            let info = stages
                .done("detector_info.json")
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or(serde_json::Value::Null);
            (d, info)
        }
        None => {
            let t = Instant::now();
            let dp = DetectorParams {
                c: args.detector_c,
                hard_negative_rounds: 2,
                ..DetectorParams::default()
            };
            let min_side = (dp.cell_size * 4) as f64;
            let mut owned: Vec<(image::RgbImage, Vec<[f64; 4]>, Vec<[f64; 4]>)> = Vec::new();
            let mut counts = BTreeMap::new();
            if let Some(dir) = &args.stanford_cars_3d {
                let sroot = Stanford3dRoot::new(dir);
                let crops = sroot.crops().map_err(|e| e.to_string())?;
                for c in &crops {
                    let p = sroot.crop_path(c);
                    let img =
                        image::open(&p).map_err(|e| format!("{}: {e}", p.display()))?.to_rgb8();
                    let whole =
                        [0.0, 0.0, f64::from(img.width()) - 1.0, f64::from(img.height()) - 1.0];
                    owned.push((img, vec![whole], vec![whole]));
                }
                counts.insert("stanford_crops", crops.len());
            }
            let mut kitti_frames = Vec::new();
            if let Some(dir) = &args.kitti {
                let kroot = KittiRoot::under(dir);
                let kids = kroot.ids().map_err(|e| e.to_string())?;
                for (i, id) in kids.iter().enumerate() {
                    if !args.kitti_fold.holds(i) {
                        continue;
                    }
                    let f = kroot.frame(id).map_err(|e| e.to_string())?;
                    let (mut pos, mut ignore) = (Vec::new(), Vec::new());
                    for o in &f.objects {
                        match o.kind {
                            ObjectType::Car if o.fits(Difficulty::Moderate) => pos.push(o.bbox),
                            ObjectType::Car
                            | ObjectType::Van
                            | ObjectType::Truck
                            | ObjectType::DontCare => ignore.push(o.bbox),
                            _ => {}
                        }
                    }
                    ignore.extend(pos.iter().copied());
                    kitti_frames.push(id.clone());
                    owned.push((f.image, pos, ignore));
                }
                counts.insert("kitti_frames", kitti_frames.len());
            }
            let mut dimgs: Vec<DetectorImage<'_>> = Vec::new();
            let mut ig02_pos = 0;
            for im in &images {
                let boxes = ig02_boxes(im, min_side);
                let pos: Vec<[f64; 4]> =
                    boxes.iter().filter(|(_, ok)| *ok).map(|(b, _)| *b).collect();
                ig02_pos += pos.len();
                // Every car's visible box and its occluded parts are no
                // negatives.
                let mut ignore: Vec<[f64; 4]> = boxes.iter().map(|(b, _)| *b).collect();
                if let Some(v) = im.car_box(&im.void) {
                    ignore.push(v);
                }
                dimgs.push(DetectorImage { image: &im.image, boxes: pos, ignore });
            }
            counts.insert("ig02_cars", ig02_pos);
            for (img, pos, ignore) in &owned {
                dimgs.push(DetectorImage {
                    image: img,
                    boxes: pos.clone(),
                    ignore: ignore.clone(),
                });
            }
            for s in &synthetic {
                dimgs.push(DetectorImage { image: &s.image, boxes: vec![s.bbox], ignore: vec![] });
            }
            counts.insert("synthetic", synthetic.len());
            let d = Detector::train(&dimgs, &dp).map_err(|e| format!("train detector: {e}"))?;
            eprintln!(
                "train: detector ({} templates) on {} images {counts:?} in {:.1} s",
                d.components.len(),
                dimgs.len(),
                t.elapsed().as_secs_f64()
            );
            let info = serde_json::json!({ "templates": d.components.len(), "images": dimgs.len(), "positives": counts, "kitti_frames": kitti_frames, "seconds": t.elapsed().as_secs_f64() });
            stages.save("detector_info.json", &info.to_string())?;
            stages.save(
                "detector.json",
                &serde_json::to_string(&d).map_err(|e| format!("detector.json: {e}"))?,
            )?;
            (d, info)
        }
    };
    // Stage 3: the segmentation weights on the weight images.
    let wf = base.wireframe.clone();
    let models = CarModels::new(&wf, &fp);
    let pose_w = base.pose_weights(ModelKind::Volume).map_err(|e| e.to_string())?;
    let pp = pipeline::PoseParams::default();
    let space = geometry::PoseSpace::default();
    let b = bar(weight_imgs.len(), "frames");
    let data: Vec<(SegExample, Labelling)> = weight_imgs
        .par_iter()
        .map(|im| -> Result<(SegExample, Labelling)> {
            let e = |e: pipeline::Error| format!("{}: {e}", im.id);
            let frame = Frame::new(im.image.clone(), &unary, &fp).map_err(e)?;
            let cm = models.get(frame.camera).map_err(e)?;
            let truth = labelling(&frame, im)?;
            // The pseudo-true pose: searched given the largest car's mask,
            // inside its box's prior.
            let (w, h) = im.image.dimensions();
            let largest = im.cars.iter().max_by_key(|(_, v, _)| v.iter().filter(|&&x| x).count());
            let terms = match largest.and_then(|(_, v, _)| Some((v, im.car_box(v)?))) {
                Some((v, bx)) => {
                    let mask = PixelMask::new(w, h, v.clone()).map_err(e)?;
                    let labels = frame.majority(&mask).map_err(e)?;
                    let prior =
                        pipeline::box_prior(&cm, &space, bx, &pipeline::BoxPriorParams::default())
                            .map_err(e)?;
                    let obj =
                        PoseObjective::new(&frame, &cm, &pose_w, Some(&labels), &pp).map_err(e)?;
                    let (pose, _, _) = search_pose(&obj, &space, &pp, Some(prior)).map_err(e)?;
                    Some(PoseTerms::new(&frame, &cm, &pose).map_err(e)?)
                }
                None => None,
            };
            b.inc(1);
            Ok((SegExample { frame, terms }, truth))
        })
        .collect::<Result<_>>()?;
    b.finish_and_clear();
    let data: Vec<(SegExample, Labelling)> =
        data.into_iter().filter(|(x, _)| x.terms.is_some()).collect();
    let mut weights = BTreeMap::new();
    let mut report = serde_json::Map::new();
    for kind in [ModelKind::Unary, ModelKind::UnaryPairwise, ModelKind::Shape, ModelKind::Volume] {
        let name = format!("seg_{}.json", kind.name());
        if let Some(t) = stages.done(&name) {
            let v: serde_json::Value =
                serde_json::from_str(&t).map_err(|e| format!("stages/{name}: {e}"))?;
            let w: Weights = serde_json::from_value(v["weights"].clone())
                .map_err(|e| format!("stages/{name}: {e}"))?;
            weights.insert(kind, w);
            report.insert(kind.name().into(), v["info"].clone());
            continue;
        }
        let b = bar(args.passes, kind.name());
        let params = pipeline::ssvm_learn::BcfwParams {
            lambda: Some(args.lambda),
            max_passes: args.passes,
            gap_check: 5,
            gap_threshold: 1e-4,
            ..Default::default()
        };
        let (w, info) = learn_seg_weights(&data, kind, &params, |p| {
            b.set_position(p.pass as u64);
            std::ops::ControlFlow::Continue(())
        })
        .map_err(|e| format!("train {}: {e}", kind.name()))?;
        b.finish_and_clear();
        eprintln!(
            "train: {} weights {:?} ({} passes, primal {:.4}, gap {:.2e})",
            kind.name(),
            w,
            info.passes,
            info.last.primal,
            info.last.gap
        );
        let info = serde_json::json!({ "examples": data.len(), "passes": info.passes, "primal": info.last.primal, "gap": info.last.gap, "seconds": info.elapsed.as_secs_f64() });
        stages.save(&name, &serde_json::json!({ "weights": w, "info": info }).to_string())?;
        report.insert(kind.name().into(), info);
        weights.insert(kind, w);
    }
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let training = serde_json::json!({
        "recipe": "real photos",
        "ig02": ig02.display().to_string(),
        "ig02_unary_images": unary_imgs.len(),
        "ig02_weight_images": weight_imgs.len(),
        "unary": uinfo,
        "detector": dinfo,
        "bcfw": report,
        "pose_weights": format!("from {}", base_dir.display()),
        "seconds": start.elapsed().as_secs_f64(),
    });
    let model = Model {
        frame: fp,
        unary,
        wireframe: wf,
        detector: Some(detector),
        weights,
        pose_weights: base.pose_weights.clone(),
    };
    ModelDir { model, info: ModelInfo { command, training } }.save(&out)?;
    std::fs::remove_dir_all(stages.path("")).map_err(|e| format!("{}: {e}", out.display()))?;
    eprintln!(
        "train: model written to {} in {:.0} s",
        out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
