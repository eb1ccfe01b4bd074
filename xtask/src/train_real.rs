//! `cargo xtask train --ig02 DIR [--kitti DIR] [--stanford-cars-3d DIR]
//! [--synthetic N]`: a model learnt from real photos.
//!
//! - The unaries from IG02's training split (visible car pixels against
//!   background, occluded parts void). The weights are learnt on two
//!   images in five with unaries trained on the other three (so they see
//!   unaries as good as on a new photo); the model's unaries are then
//!   trained on every image.
//! - The detector from real positives — IG02's cars (the box of each car's
//!   visible pixels), Stanford-Cars-3D's crops (the whole crop; no
//!   negatives drawn from it), KITTI's cars of one fold of the frames — and
//!   negatives drawn, then mined, from the photos' car-free windows (other
//!   cars, Vans and `DontCare` regions ignored).
//! - The unaries' prior shift: the change of their log-odds that gives the
//!   best pooled car I/U of the unaries alone on the weight images.
//! - The segmentation weights of the four models by BCFW on the weight
//!   images, loss weighted by each superpixel's non-void area; Shape and
//!   Volume need a pose, and IG02 has none: each image's largest car gets
//!   the pose searched given its true mask (a pseudo-truth).
//! - The detector's "no car" threshold: the score that best separates
//!   its best box on IG02's validation photos (each shows a car) from its
//!   best box on their car-free strips.
//! - The pose weights are the base model's (learnt on synthetic scenes with
//!   their true poses): none of these sets gives both a mask and a pose.
//!   With `--kitti-poses repose` the pose experiment's Shape and Volume
//!   weights are learnt on the KITTI fold's cars instead (each car in a view
//!   turned towards it, given the Unary+Pairwise segmentation of that view),
//!   and the model searches the pose once more given the joint
//!   segmentation with them (`Model::repose`); with `--kitti-poses joint`
//!   the Volume weights learn from IG02's segmentations and KITTI's poses in
//!   one BCFW run ([`pipeline::learn_mixed_weights`]).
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
    learn_mixed_weights, search_pose, train_unaries, CarModels, Frame, Labelling, MixedExample,
    MixedTruth, Model, ModelInfo, ModelKind, PixelMask, PoseObjective, PoseTerms, SegExample,
    SuperpixelLabels, Weights,
};
use rayon::prelude::*;
use std::sync::Arc;

use crate::common::{bar, workspace_root, Result};
use crate::modelfile::ModelDir;
use crate::train::{Stages, TrainArgs};

/// A box with a known azimuth for the viewpoint classifier: the car's crop,
/// its azimuth (the paper's convention) and, for a Stanford-Cars-3D crop,
/// its index among the crops sorted by name (for cross-fitting by folds).
pub(crate) struct ViewBox {
    pub(crate) image: image::RgbImage,
    pub(crate) azimuth: f64,
    pub(crate) stanford_index: Option<usize>,
}

/// The boxes with known azimuths the viewpoint classifier learns from, as
/// crops of the car's box: every Stanford-Cars-3D crop, whole; then the
/// KITTI `Car`s that fit Moderate in the frames `fold` holds, at `α` (what
/// the image shows; `KittiObject::pose`'s azimuth).
pub(crate) fn view_examples(
    stanford: Option<&Path>,
    kitti: Option<&Path>,
    fold: crate::eval::KittiFold,
) -> Result<Vec<ViewBox>> {
    let mut out = Vec::new();
    if let Some(dir) = stanford {
        let root = Stanford3dRoot::new(dir);
        let poses = root.poses().map_err(|e| e.to_string())?;
        for (i, c) in root.crops().map_err(|e| e.to_string())?.iter().enumerate() {
            let p = root.crop_path(c);
            let truth =
                poses.get(c).ok_or_else(|| format!("{}: no pose annotation", p.display()))?;
            let img = image::open(&p).map_err(|e| format!("{}: {e}", p.display()))?.to_rgb8();
            out.push(ViewBox {
                image: img,
                azimuth: truth.paper_azimuth(),
                stanford_index: Some(i),
            });
        }
    }
    if let Some(dir) = kitti {
        let root = KittiRoot::under(dir);
        for (i, id) in root.ids().map_err(|e| e.to_string())?.iter().enumerate() {
            if !fold.holds(i) {
                continue;
            }
            let f = root.frame(id).map_err(|e| e.to_string())?;
            let (w, h) = f.image.dimensions();
            for o in &f.objects {
                if o.kind != ObjectType::Car || !o.fits(Difficulty::Moderate) {
                    continue;
                }
                let b = o.bbox;
                let x0 = b[0].round().clamp(0.0, f64::from(w) - 2.0) as u32;
                let y0 = b[1].round().clamp(0.0, f64::from(h) - 2.0) as u32;
                let x1 = (b[2].round() as u32).clamp(x0 + 1, w - 1);
                let y1 = (b[3].round() as u32).clamp(y0 + 1, h - 1);
                let crop = image::imageops::crop_imm(&f.image, x0, y0, x1 - x0 + 1, y1 - y0 + 1);
                out.push(ViewBox {
                    image: crop.to_image(),
                    azimuth: o.pose(&f.calibration, 2).azimuth,
                    stanford_index: None,
                });
            }
        }
    }
    Ok(out)
}

/// Trains the viewpoint classifier on boxes of [`view_examples`].
pub(crate) fn train_view<'a>(
    examples: impl IntoIterator<Item = &'a ViewBox>,
    params: &detector::ViewParams,
) -> Result<detector::ViewClassifier> {
    let ex: Vec<detector::ViewExample<'_>> = examples
        .into_iter()
        .map(|b| detector::ViewExample {
            image: &b.image,
            bbox: [0.0, 0.0, f64::from(b.image.width()) - 1.0, f64::from(b.image.height()) - 1.0],
            azimuth: b.azimuth,
        })
        .collect();
    detector::ViewClassifier::train(&ex, params).map_err(|e| format!("train view classifier: {e}"))
}

/// The default folder of a model learnt from real photos.
pub(crate) fn default_out() -> PathBuf {
    workspace_root().join("target").join("carseg3d").join("model-real")
}

/// The unaries' context rings on real photos (measured on IG02's
/// validation split: docs/experiments.md).
const REAL_CONTEXT_RINGS: usize = 3;

/// Where the Shape and Volume weights' poses come from on IG02 (which has
/// no poses).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub(crate) enum RealPoses {
    /// Searched given the largest car's true mask.
    Pseudo,
    /// Searched given the Unary+Pairwise segmentation (what joint
    /// inference starts from) inside the true box's prior.
    Inferred,
    /// Searched given the Unary+Pairwise segmentation inside the prior of
    /// the detector's best box, as joint inference sees a photo.
    Detector,
}

/// What `train --ig02 … --kitti DIR` learns from the fold's KITTI cars and
/// their true poses.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub(crate) enum KittiPoses {
    /// Nothing: the pose weights are the synthetic base model's.
    Off,
    /// The Volume weights, in one BCFW run with IG02's segmentations
    /// ([`pipeline::learn_mixed_weights`]).
    Joint,
    /// The pose experiment's Shape and Volume weights, used for a last
    /// pose search given the joint segmentation ([`Model::repose`]); the
    /// segmentation weights stay IG02's.
    Repose,
}

/// Whether IG02 training image `i` (of the split's list) trains the
/// unaries (three in five) or the weights.
fn for_unaries(i: usize) -> bool {
    i % 5 < 3
}

/// The boxes of an IG02 image's cars (of their visible pixels), and
/// whether each is a positive: at least `min_side` pixels each way
/// (cars marked difficult included: leaving them out lost 120 of 316
/// positives and 12 points of KITTI AP).
fn ig02_boxes(img: &Ig02Image, min_side: f64) -> Vec<([f64; 4], bool)> {
    img.cars
        .iter()
        .filter_map(|(_, visible, _)| {
            let b = img.car_box(visible)?;
            let ok = b[2] - b[0] + 1.0 >= min_side && b[3] - b[1] + 1.0 >= min_side;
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

/// The strips of an IG02 photo free of car and void pixels: the widest
/// full-height one and the tallest full-width one, if at least `min`
/// pixels across.
fn car_free_strips(im: &Ig02Image, min: u32) -> Vec<image::RgbImage> {
    let (w, h) = im.image.dimensions();
    let taken = |x: u32, y: u32| {
        let i = (y * w + x) as usize;
        im.car[i] || im.void[i]
    };
    let longest = |free: Vec<bool>| -> Option<(u32, u32)> {
        let (mut best, mut run_start) = (None::<(u32, u32)>, None::<u32>);
        for (i, &f) in free.iter().chain(std::iter::once(&false)).enumerate() {
            match (f, run_start) {
                (true, None) => run_start = Some(i as u32),
                (false, Some(a)) => {
                    let len = i as u32 - a;
                    if best.is_none_or(|(_, l)| len > l) {
                        best = Some((a, len));
                    }
                    run_start = None;
                }
                _ => {}
            }
        }
        best
    };
    let mut out = Vec::new();
    let cols: Vec<bool> = (0..w).map(|x| (0..h).all(|y| !taken(x, y))).collect();
    if let Some((x, len)) = longest(cols).filter(|&(_, l)| l >= min) {
        out.push(image::imageops::crop_imm(&im.image, x, 0, len, h).to_image());
    }
    let rows: Vec<bool> = (0..h).map(|y| (0..w).all(|x| !taken(x, y))).collect();
    if let Some((y, len)) = longest(rows).filter(|&(_, l)| l >= min) {
        out.push(image::imageops::crop_imm(&im.image, 0, y, w, len).to_image());
    }
    out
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
        let scenes: Vec<_> = train.into_iter().take(args.synthetic).collect();
        if args.synthetic_on_real {
            on_real_backgrounds(scenes, &images, args.data.seed)?
        } else {
            scenes
        }
    } else {
        Vec::new()
    };
    let stages = Stages::open(
        &out,
        &serde_json::json!({
            "recipe": "real", "ig02": ig02.display().to_string(), "ig02_images": images.len(),
            "kitti": args.kitti.as_ref().map(|p| p.display().to_string()), "kitti_fold": args.kitti_fold,
            "stanford_cars_3d": args.stanford_cars_3d.as_ref().map(|p| p.display().to_string()),
            "synthetic": synthetic.len(), "synthetic_detector_only": args.synthetic_detector_only, "synthetic_on_real": args.synthetic_on_real, "rounds": args.rounds, "context_rings": args.context_rings, "real_poses": args.real_poses, "passes": args.passes,
            "lambda": args.lambda, "detector_c": args.detector_c, "segment_inset": args.segment_inset, "kitti_poses": args.kitti_poses,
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
    // Stage 1: the unaries, on three photos in five (for the weights) and
    // on every photo (the model's).
    let unaries = |name: &str, photos: &[&Ig02Image]| -> Result<(UnaryModel, serde_json::Value)> {
        if let Some(t) = stages.done(&format!("{name}.json")) {
            let u = UnaryModel::from_json(&t).map_err(|e| format!("stages/{name}.json: {e}"))?;
            let info = stages
                .done(&format!("{name}_info.json"))
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or(serde_json::Value::Null);
            return Ok((u, info));
        }
        let t = Instant::now();
        let mut imgs: Vec<&image::RgbImage> = photos.iter().map(|i| &i.image).collect();
        let mut masks: Vec<&[bool]> = photos.iter().map(|i| i.car.as_slice()).collect();
        let synthetic = if args.synthetic_detector_only { &[][..] } else { &synthetic[..] };
        let no_void: Vec<Vec<bool>> = synthetic.iter().map(|s| vec![false; s.mask.len()]).collect();
        let mut voids: Vec<&[bool]> = photos.iter().map(|i| i.void.as_slice()).collect();
        for (s, v) in synthetic.iter().zip(&no_void) {
            imgs.push(&s.image);
            masks.push(&s.mask);
            voids.push(v);
        }
        let b = bar(imgs.len(), name);
        let (unary, ui) = train_unaries(
            &imgs,
            &masks,
            Some(&voids),
            &fp,
            &UnaryParams {
                rounds: args.rounds,
                context_rings: args.context_rings.unwrap_or(REAL_CONTEXT_RINGS),
                ..UnaryParams::default()
            },
            || b.inc(1),
        )
        .map_err(|e| format!("train unaries: {e}"))?;
        b.finish_and_clear();
        eprintln!(
            "train: {name} on {} photos (+{} synthetic) in {:.1} s (holdout accuracy {:.3})",
            photos.len(),
            synthetic.len(),
            t.elapsed().as_secs_f64(),
            ui.holdout_accuracy
        );
        let info = serde_json::json!({ "photos": photos.len(), "synthetic": synthetic.len(), "rounds": ui.rounds, "train_accuracy": ui.train_accuracy, "holdout_accuracy": ui.holdout_accuracy, "seconds": ui.seconds });
        stages.save(&format!("{name}_info.json"), &info.to_string())?;
        stages.save(&format!("{name}.json"), &unary.to_json())?;
        Ok((unary, info))
    };
    let (unary, _) = unaries("unaries_for_weights", &unary_imgs)?;
    let all: Vec<&Ig02Image> = images.iter().collect();
    let (final_unary, uinfo) = unaries("unaries", &all)?;
    // Stage 1b: the prior shift of the unaries' log-odds that gives the best
    // pooled car I/U of the unaries alone on the weight images (cars cover
    // a tenth of a street photo: at P = 1/2 the unaries favour background).
    let shift = match stages
        .done("prior_shift.json")
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    {
        Some(v) => v["shift"].as_f64().unwrap_or(0.0),
        None => {
            let b = bar(weight_imgs.len(), "prior shift");
            // (log-odds, known car pixels, known pixels) per superpixel.
            let sp: Vec<Vec<(f64, f64, f64)>> = weight_imgs
                .par_iter()
                .map(|im| -> Result<Vec<(f64, f64, f64)>> {
                    let e = |e: pipeline::Error| format!("{}: {e}", im.id);
                    let frame = Frame::new(im.image.clone(), &unary, &fp).map_err(e)?;
                    let y = labelling(&frame, im)?;
                    let known_car: Vec<bool> =
                        im.car.iter().zip(&im.void).map(|(&c, &v)| c && !v).collect();
                    let car =
                        frame.segmentation.counts_in_mask(&known_car).map_err(|e| e.to_string())?;
                    let n = frame.pixels() as f64;
                    let out = frame
                        .unaries
                        .iter()
                        .zip(&frame.graph.area)
                        .zip(car.iter().zip(y.area.iter()))
                        .map(|((u, &a), (&c, &k))| {
                            // u = [−|S| ln(1 − P), −|S| ln P].
                            let a = f64::from(a.max(1));
                            (u[0] / a - u[1] / a, f64::from(c), k * n)
                        })
                        .collect();
                    b.inc(1);
                    Ok(out)
                })
                .collect::<Result<_>>()?;
            b.finish_and_clear();
            let mut all: Vec<(f64, f64, f64)> = sp.into_iter().flatten().collect();
            all.sort_by(|a, b| b.0.total_cmp(&a.0));
            let total_car: f64 = all.iter().map(|s| s.1).sum();
            let (mut tp, mut fp_px) = (0.0, 0.0);
            let mut best = (0.0, f64::INFINITY);
            for (i, s) in all.iter().enumerate() {
                tp += s.1;
                fp_px += s.2 - s.1;
                let last = i + 1 == all.len() || all[i + 1].0 < s.0;
                let iou = tp / (fp_px + total_car).max(1.0);
                if last && iou > best.0 {
                    // Threshold between this log-odds and the next.
                    let next = all.get(i + 1).map_or(s.0 - 1.0, |n| n.0);
                    best = (iou, (s.0 + next) / 2.0);
                }
            }
            let shift = if best.1.is_finite() { -best.1 } else { 0.0 };
            eprintln!("train: prior shift {shift:.3} of the unaries' log-odds (unary car I/U {:.1} % on the weight images)", 100.0 * best.0);
            stages.save(
                "prior_shift.json",
                &serde_json::json!({ "shift": shift, "iou": best.0 }).to_string(),
            )?;
            shift
        }
    };
    let unary = unary.with_prior_shift(shift).map_err(|e| e.to_string())?;
    let final_unary = final_unary.with_prior_shift(shift).map_err(|e| e.to_string())?;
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
            let min_side = (dp.cell_size * 3) as f64;
            // Photos read here: the image, its positives, its ignored regions.
            type Owned = (image::RgbImage, Vec<[f64; 4]>, Vec<[f64; 4]>);
            let mut owned: Vec<Owned> = Vec::new();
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
            // Hard negatives from every photo that can hold one (the street
            // frames and IG02's; a Stanford crop is all car): with the
            // default 60 spread over the set, KITTI gave two frames and the
            // held-out frames' Easy AP@0.5 was 58.8 instead of 78.8
            // (docs/experiments.md).
            let dp = DetectorParams { hard_negative_images: dimgs.len(), ..dp };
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
    // Stage 2b: the detector's "no car" threshold, learnt on IG02's
    // validation photos (each has a car) and their car-free strips.
    let (detector, tinfo) = match stages.done("threshold.json") {
        Some(t) => {
            let v: serde_json::Value =
                serde_json::from_str(&t).map_err(|e| format!("stages/threshold.json: {e}"))?;
            let mut d = detector;
            d.threshold = v["threshold"].as_f64();
            (d, v)
        }
        None => {
            let val = root.split("cars_val.txt").map_err(|e| e.to_string())?;
            let b = bar(val.len(), "threshold");
            let scores: Vec<(Option<f64>, Vec<f64>)> = val
                .par_iter()
                .map(|id| -> Result<(Option<f64>, Vec<f64>)> {
                    let im = root.load(id, info.get(id)).map_err(|e| e.to_string())?;
                    let best = |img: &image::RgbImage| -> Result<Option<f64>> {
                        Ok(detector.best(img).map_err(|e| format!("{id}: {e}"))?.map(|d| d.score))
                    };
                    let pos = best(&im.image)?;
                    let mut neg = Vec::new();
                    for crop in car_free_strips(&im, 128) {
                        if let Some(s) = best(&crop)? {
                            neg.push(s);
                        }
                    }
                    b.inc(1);
                    Ok((pos, neg))
                })
                .collect::<Result<_>>()?;
            b.finish_and_clear();
            let pos: Vec<f64> = scores.iter().filter_map(|s| s.0).collect();
            let neg: Vec<f64> = scores.iter().flat_map(|s| s.1.iter().copied()).collect();
            let t = Detector::learn_threshold(&pos, &neg);
            let right = t.map_or(0, |t| {
                pos.iter().filter(|&&p| p >= t).count() + neg.iter().filter(|&&n| n < t).count()
            });
            eprintln!(
                "train: no-car threshold {t:?} from {} photos with a car and {} car-free strips ({right} of {} right)",
                pos.len(),
                neg.len(),
                pos.len() + neg.len()
            );
            let v = serde_json::json!({ "threshold": t, "photos": pos.len(), "car_free_strips": neg.len(), "right": right });
            stages.save("threshold.json", &v.to_string())?;
            let mut d = detector;
            d.threshold = t;
            (d, v)
        }
    };
    // Stage 3: the segmentation weights on the weight images.
    let wf = base.wireframe.clone();
    let models = CarModels::new(&wf, &fp);
    let pose_w = base.pose_weights(ModelKind::Volume).map_err(|e| e.to_string())?;
    let pp = pipeline::PoseParams::default();
    let space = geometry::PoseSpace::default();
    let b = bar(weight_imgs.len(), "frames");
    // Each weight image's frame, its true labelling and its largest car's
    // mask and box (the car whose pose the Shape and Volume terms use).
    type Prepared = (SegExample, Labelling, Option<(PixelMask, [f64; 4])>);
    let prepared: Vec<Prepared> = weight_imgs
        .par_iter()
        .map(|im| -> Result<Prepared> {
            let e = |e: pipeline::Error| format!("{}: {e}", im.id);
            let mut frame = Frame::new(im.image.clone(), &unary, &fp).map_err(e)?;
            // The colour term in the box of every car, initialised without
            // the weights being learnt: on the box, then on the unaries'
            // car superpixels inside it.
            if let Some(bx) = im.full_box() {
                let (iw, ih) = im.image.dimensions();
                if pipeline::colour::box_splits_image(&bx, iw, ih) {
                    let cs = pipeline::ColourStageParams { rounds: 1, ..Default::default() };
                    let unary_only = Weights::paper([1.0, 0.0, 0.0, 0.0, 0.0]);
                    pipeline::fit_colour_in_box(&mut frame, bx, &unary_only, &cs).map_err(e)?;
                }
            }
            let truth = labelling(&frame, im)?;
            let (w, h) = im.image.dimensions();
            let largest = im.cars.iter().max_by_key(|(_, v, _)| v.iter().filter(|&&x| x).count());
            let car = match largest.and_then(|(_, v, _)| Some((v, im.car_box(v)?))) {
                Some((v, bx)) => Some((PixelMask::new(w, h, v.clone()).map_err(e)?, bx)),
                None => None,
            };
            b.inc(1);
            Ok((SegExample { frame, terms: None }, truth, car))
        })
        .collect::<Result<_>>()?;
    b.finish_and_clear();
    let (mut data, cars): (Vec<(SegExample, Labelling)>, Vec<_>) =
        prepared.into_iter().map(|(x, y, c)| ((x, y), c)).unzip();
    let mut weights = BTreeMap::new();
    let mut report = serde_json::Map::new();
    let mut learn = |kind: ModelKind, data: &[(SegExample, Labelling)]| -> Result<Weights> {
        let (w, info) = crate::train::seg_weights_stage(&stages, args, kind, data)?;
        report.insert(kind.name().into(), info);
        Ok(w)
    };
    // Unary and Unary+Pairwise need no pose.
    for kind in [ModelKind::Unary, ModelKind::UnaryPairwise] {
        weights.insert(kind, learn(kind, &data)?);
    }
    // Shape and Volume: each image's pose, searched inside its largest
    // car's box prior given that car's true mask (`pseudo`) or given the
    // Unary+Pairwise segmentation, as joint inference first sees it
    // (`inferred`).
    let up = weights[&ModelKind::UnaryPairwise];
    let b = bar(data.len(), "poses");
    let terms: Vec<Option<PoseTerms>> = data
        .par_iter()
        .zip(&cars)
        .map(|((x, _), car)| -> Result<Option<PoseTerms>> {
            let Some((mask, bx)) = car else { return Ok(None) };
            let e = |e: pipeline::Error| e.to_string();
            let frame = &x.frame;
            let cm = models.get(frame.camera).map_err(e)?;
            let labels = match args.real_poses {
                RealPoses::Pseudo => frame.majority(mask).map_err(e)?,
                RealPoses::Inferred | RealPoses::Detector => {
                    pipeline::segment_given_pose(frame, None, &up, None).map_err(e)?.0
                }
            };
            let bx = match args.real_poses {
                RealPoses::Detector => {
                    detector.best(&frame.image).map_err(|e| e.to_string())?.map_or(*bx, |d| d.bbox)
                }
                _ => *bx,
            };
            let prior = pipeline::box_prior(&cm, &space, bx, &pipeline::BoxPriorParams::default())
                .map_err(e)?;
            let obj = PoseObjective::new(frame, &cm, &pose_w, Some(&labels), &pp).map_err(e)?;
            let (pose, _, _) = search_pose(&obj, &space, &pp, Some(prior)).map_err(e)?;
            b.inc(1);
            Ok(Some(PoseTerms::new(frame, &cm, &pose).map_err(e)?))
        })
        .collect::<Result<_>>()?;
    b.finish_and_clear();
    for ((x, _), t) in data.iter_mut().zip(terms) {
        x.terms = t;
    }
    data.retain(|(x, _)| x.terms.is_some());
    weights.insert(ModelKind::Shape, learn(ModelKind::Shape, &data)?);
    // The Volume weights: from the same segmentations and, with
    // `--kitti-poses joint`, from the fold's cars and their true poses too (IG02 has no poses;
    // its pseudo-true ones came from the synthetic pose weights), each car
    // given the Unary+Pairwise segmentation as joint inference first sees
    // a frame.
    let mut kitti_pose = serde_json::Value::Null;
    match (&args.kitti, args.kitti_poses) {
        (Some(dir), KittiPoses::Joint) => {
            let (w, info) =
                mixed_volume_stage(&stages, args, dir, data, (&final_unary, &fp, &models, &up))?;
            report.insert(ModelKind::Volume.name().into(), info.clone());
            weights.insert(ModelKind::Volume, w);
            kitti_pose = info;
        }
        _ => {
            let (w, info) =
                crate::train::seg_weights_stage(&stages, args, ModelKind::Volume, &data)?;
            report.insert(ModelKind::Volume.name().into(), info);
            weights.insert(ModelKind::Volume, w);
        }
    }
    // The pose experiment's weights from KITTI's cars, for the last pose
    // search given the joint segmentation.
    let mut pose_weights = base.pose_weights.clone();
    let repose = match (&args.kitti, args.kitti_poses) {
        (Some(dir), KittiPoses::Repose) => {
            kitti_pose = kitti_pose_stages(
                &stages,
                args,
                dir,
                (&final_unary, &fp, &models, &up),
                |_| true,
                &mut pose_weights,
            )?;
            true
        }
        _ => false,
    };
    let t_view = Instant::now();
    let view_ex =
        view_examples(args.stanford_cars_3d.as_deref(), args.kitti.as_deref(), args.kitti_fold)?;
    let view = if view_ex.is_empty() {
        None
    } else {
        Some(train_view(&view_ex, &detector::ViewParams::default())?)
    };
    eprintln!(
        "train: viewpoint classifier on {} boxes in {:.1} s",
        view_ex.len(),
        t_view.elapsed().as_secs_f64()
    );
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let training = serde_json::json!({
        "recipe": "real photos",
        "ig02": ig02.display().to_string(),
        "ig02_unary_images": unary_imgs.len(),
        "ig02_weight_images": weight_imgs.len(),
        "unary": uinfo,
        "prior_shift": shift,
        "detector": dinfo,
        "no_car_threshold": tinfo,
        "bcfw": report,
        "pose_weights": if repose { "from KITTI (--kitti-poses repose)".to_string() } else { format!("from {}", base_dir.display()) },
        "volume_kitti_poses": kitti_pose,
        "shape_volume_poses": args.real_poses,
        "view_boxes": view_ex.len(),
        "seconds": start.elapsed().as_secs_f64(),
    });
    let model = Model {
        frame: fp,
        unary: final_unary,
        wireframe: wf,
        detector: Some(detector),
        weights,
        pose_weights,
        repose,
        pose_leaf: if repose {
            crate::train::pose_leaf_values(args)
        } else {
            base.pose_leaf.clone()
        },
        // A mixture.json already in the folder stays and is read with it.
        // Freshly learnt: no search refines, a mixture (when one is added
        // later) serves every search.
        pose_refine: Default::default(),
        mixture_kinds: None,
        mixture: Vec::new(),
        view,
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

/// The pose experiment's Shape and Volume weights from the KITTI cars of
/// `--kitti-fold` ([`kitti_pose_examples`], made only for a stage not yet
/// done; stages `kitti_pose_<kind>.json`), written into `pose_weights`.
/// A kind for which `on_mixture` is false learns on the model's own
/// wireframe even when `models` has a mixture (as it will search, the
/// model's `mixture_kinds`). Gives the stages' reports by kind.
fn kitti_pose_stages(
    stages: &Stages,
    args: &TrainArgs,
    dir: &Path,
    (unary, fp, models, up): PoseSetting<'_>,
    on_mixture: impl Fn(ModelKind) -> bool,
    pose_weights: &mut BTreeMap<ModelKind, Weights>,
) -> Result<serde_json::Value> {
    let mut data = None;
    let mut infos = serde_json::Map::new();
    for kind in [ModelKind::Shape, ModelKind::Volume] {
        let name = format!("kitti_pose_{}.json", kind.name());
        let (w, info) = match stages.weights_done(&name)? {
            Some(done) => done,
            None => {
                if data.is_none() {
                    data = Some(kitti_pose_examples(dir, args.kitti_fold, unary, fp, models, up)?);
                }
                let data = data.as_deref_mut().unwrap_or(&mut []);
                // A kind that does not search the mixture learns without it.
                let lend = models.has_mixture() && !on_mixture(kind);
                crate::train::with_mixture_lent(data, lend, |data| {
                    let mut extra = serde_json::json!({ "kitti_poses": data.len(), "kitti_fold": args.kitti_fold, "azimuth_half_deg": KITTI_POSE_AZIMUTH_HALF.to_degrees() });
                    if models.has_mixture() && !lend {
                        extra["truth_models"] = crate::train::truth_counts(data);
                    }
                    crate::train::pose_weights_stage(
                        stages,
                        args,
                        &name,
                        kind,
                        data,
                        KITTI_POSE_PASSES,
                        extra,
                    )
                })?
            }
        };
        pose_weights.insert(kind, w);
        infos.insert(kind.name().into(), info);
    }
    Ok(serde_json::Value::Object(infos))
}

/// `train --pose-only FROM --kitti DIR`: only the pose experiment's Shape
/// and Volume weights, learnt from the KITTI cars of `--kitti-fold` as
/// `--kitti-poses repose` learns them ([`kitti_pose_examples`] with FROM's
/// unaries, frame settings and Unary+Pairwise weights), over FROM's
/// mixture when it has one (one set of weights for every model). The model
/// then re-searches the pose after joint inference ([`Model::repose`]);
/// every file of FROM but `model.json` is copied byte for byte.
pub(crate) fn kitti_pose_only(
    args: &TrainArgs,
    from: &Path,
    base: ModelDir,
    dir: &Path,
) -> Result<()> {
    let start = Instant::now();
    if !dir.is_dir() {
        return Err(format!("--kitti {}: no such folder", dir.display()));
    }
    let out = args.out.clone().unwrap_or_else(crate::train::default_out);
    let stages = Stages::open(
        &out,
        &serde_json::json!({
            "pose_only": from, "kitti": dir, "kitti_fold": args.kitti_fold,
            "pose_budget": args.pose_budget, "pose_leaf_value": args.pose_leaf_value,
            "volume_pose_leaf_value": args.volume_pose_leaf_value, "lambda": args.lambda,
        }),
    )?;
    let m = &base.model;
    let up = m
        .weights
        .get(&ModelKind::UnaryPairwise)
        .copied()
        .ok_or("--pose-only: that model has no Unary+Pairwise weights")?;
    let models = CarModels::of_model(m);
    let mut pose_weights = m.pose_weights.clone();
    let infos = kitti_pose_stages(
        &stages,
        args,
        dir,
        (&m.unary, &m.frame, &models, &up),
        |k| m.uses_mixture(Some(k)),
        &mut pose_weights,
    )?;
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let mut training = base.info.training.clone();
    if let Some(t) = training.as_object_mut() {
        t.insert("volume_kitti_poses".into(), infos);
        t.insert("pose_weights".into(), "from KITTI (train --pose-only --kitti)".into());
        t.insert("pose_only".into(), serde_json::json!({ "from": base.info.command, "kitti": dir, "seconds": start.elapsed().as_secs_f64() }));
    }
    let model = Model {
        pose_weights,
        repose: true,
        pose_leaf: crate::train::pose_leaf_values(args),
        ..base.model
    };
    crate::train::save_pose_only(
        &ModelDir { model, info: ModelInfo { command, training } },
        from,
        &out,
    )?;
    std::fs::remove_dir_all(stages.path("")).map_err(|e| format!("{}: {e}", out.display()))?;
    eprintln!(
        "train: pose weights from KITTI written with the other parts of the given model to {} in {:.0} s",
        out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// How far from the true azimuth the loss-augmented searches of the KITTI
/// pose stage look (each side, radians): at inference the viewpoint
/// classifier's sector decides the rough view, so the pose terms have to
/// rank the poses around it, not tell front from back.
const KITTI_POSE_AZIMUTH_HALF: f64 = std::f64::consts::FRAC_PI_4;

/// The pose experiment's examples from KITTI: every `Car` that fits
/// Moderate in the frames of `fold`, seen by a virtual camera turned
/// towards its centre and sized as the evaluation sizes a box's view
/// ([`experiments::Turn::for_box`]), its true pose in that view, the
/// Unary+Pairwise segmentation of the view (`up`) as the labels, searched
/// inside its box's prior and within [`KITTI_POSE_AZIMUTH_HALF`] of its
/// azimuth. A fold without such a car is an error naming the folder.
pub(crate) fn kitti_pose_examples(
    dir: &Path,
    fold: crate::eval::KittiFold,
    unary: &UnaryModel,
    fp: &pipeline::FrameParams,
    models: &CarModels,
    up: &Weights,
) -> Result<Vec<(pipeline::PoseExample, pipeline::PoseLabel)>> {
    let root = KittiRoot::under(dir);
    let ids: Vec<String> = root
        .ids()
        .map_err(|e| e.to_string())?
        .into_iter()
        .enumerate()
        .filter(|(i, _)| fold.holds(*i))
        .map(|(_, id)| id)
        .collect();
    if ids.is_empty() {
        return Err(format!("{}: no KITTI frames in the {fold:?} fold", dir.display()));
    }
    let kp = experiments::KittiParams::default();
    let b = bar(ids.len(), "kitti poses");
    let per_frame: Vec<Vec<(pipeline::PoseExample, pipeline::PoseLabel)>> = ids
        .par_iter()
        .map(|id| -> Result<Vec<(pipeline::PoseExample, pipeline::PoseLabel)>> {
            let f = root.frame(id).map_err(|e| e.to_string())?;
            let e = |e: String| format!("KITTI {id}: {e}");
            let (w, h) = f.image.dimensions();
            let mut out = Vec::new();
            for o in &f.objects {
                if o.kind != ObjectType::Car || !o.fits(Difficulty::Moderate) {
                    continue;
                }
                let (view, truth) =
                    o.turned_view(&f.calibration, 2, w, h).map_err(|x| e(x.to_string()))?;
                let turn = experiments::Turn::for_box(o.bbox, [w, h], &kp);
                let view = view
                    .with_view_size(turn.size[0], turn.size[1])
                    .map_err(|x| e(x.to_string()))?;
                let vcam = *view.view();
                let (vw, vh) = (f64::from(vcam.width()), f64::from(vcam.height()));
                let Some(bx) = view.box_to_view(o.bbox) else { continue };
                let bx = [bx[0].max(0.0), bx[1].max(0.0), bx[2].min(vw - 1.0), bx[3].min(vh - 1.0)];
                if bx[2] <= bx[0] || bx[3] <= bx[1] {
                    continue;
                }
                let pe = |x: pipeline::Error| e(x.to_string());
                let image = pipeline::warp_to_view(&f.image, &view).map_err(pe)?;
                let frame = Frame::with_camera(image, vcam, unary, fp).map_err(pe)?;
                let space = geometry::PoseSpace::for_camera(&vcam, experiments::KITTI_DEPTH)
                    .map_err(|x| e(x.to_string()))?;
                let cm = models.get(vcam).map_err(pe)?;
                let labels = pipeline::segment_given_pose(&frame, None, up, None).map_err(pe)?.0;
                let prior =
                    pipeline::box_prior(&cm, &space, bx, &pipeline::BoxPriorParams::default())
                        .map_err(pe)?;
                let a = truth.azimuth;
                let near = geometry::Interval::new(
                    a - KITTI_POSE_AZIMUTH_HALF,
                    a + KITTI_POSE_AZIMUTH_HALF,
                )
                .map_err(|x| e(x.to_string()))?;
                let Some(az) = prior.get(geometry::Dim::Azimuth).intersect(near) else {
                    continue;
                };
                let restrict = prior.with(geometry::Dim::Azimuth, az);
                // With a mixture, each model inside its own box prior and
                // the same azimuths.
                let mut mixture = Vec::new();
                if models.has_mixture() {
                    for m in models.mixture(vcam).map_err(pe)?.iter() {
                        let p = pipeline::box_prior(
                            m,
                            &space,
                            bx,
                            &pipeline::BoxPriorParams::default(),
                        )
                        .map_err(pe)?;
                        mixture.push((m.clone(), Some(p.with(geometry::Dim::Azimuth, az))));
                    }
                }
                let example = pipeline::PoseExample {
                    frame,
                    model: cm,
                    labels,
                    space,
                    restrict: Some(restrict),
                    mixture,
                };
                let truth = example.truth(truth).map_err(pe)?;
                out.push((example, truth));
            }
            b.inc(1);
            Ok(out)
        })
        .collect::<Result<_>>()?;
    b.finish_and_clear();
    let out: Vec<_> = per_frame.into_iter().flatten().collect();
    if out.is_empty() {
        return Err(format!(
            "{}: no KITTI car of the {fold:?} fold to learn poses from",
            dir.display()
        ));
    }
    Ok(out)
}

/// BCFW passes over KITTI's cars for the pose experiment's weights (each
/// oracle call is a search; 10 passes over the 34 cars of a fold take
/// about 20 s).
const KITTI_POSE_PASSES: usize = 10;

/// What the KITTI pose examples are prepared with: the unaries, the frame
/// settings, the car models and the Unary+Pairwise weights.
type PoseSetting<'a> = (&'a UnaryModel, &'a pipeline::FrameParams, &'a CarModels, &'a Weights);

/// The stage that learns the Volume weights from IG02's segmentations
/// (`seg`) and KITTI's poses ([`kitti_pose_examples`]) at once
/// ([`pipeline::learn_mixed_weights`]), or reads them back.
fn mixed_volume_stage(
    stages: &Stages,
    args: &TrainArgs,
    dir: &Path,
    seg: Vec<(SegExample, Labelling)>,
    (unary, fp, models, up): PoseSetting<'_>,
) -> Result<(Weights, serde_json::Value)> {
    const NAME: &str = "mixed_volume.json";
    if let Some(done) = stages.weights_done(NAME)? {
        return Ok(done);
    }
    let poses = kitti_pose_examples(dir, args.kitti_fold, unary, fp, models, up)?;
    let (n_seg, n_pose) = (seg.len(), poses.len());
    let data: Vec<(MixedExample, MixedTruth)> = seg
        .into_iter()
        .map(|(x, y)| (MixedExample::Seg(x), MixedTruth::Labels(y)))
        .chain(poses.into_iter().map(|(x, y)| (MixedExample::Pose(x), MixedTruth::Pose(y))))
        .collect();
    let b = bar(args.passes, "volume (IG02 masks, KITTI poses)");
    let params = crate::train::fixed_passes(args, args.passes);
    let search = crate::train::oracle_search(args, ModelKind::Volume);
    let (w, info) = learn_mixed_weights(&data, ModelKind::Volume, &search, &params, |p| {
        b.set_position(p.pass as u64);
        std::ops::ControlFlow::Continue(())
    })
    .map_err(|e| format!("train volume: {e}"))?;
    b.finish_and_clear();
    eprintln!(
        "train: volume weights {w:?} from {n_seg} IG02 segmentations and {n_pose} KITTI poses ({} passes, primal {:.4}, {:.0} s)",
        info.passes,
        info.last.primal,
        info.elapsed.as_secs_f64()
    );
    let info = serde_json::json!({ "examples": n_seg, "kitti_poses": n_pose, "kitti_fold": args.kitti_fold, "passes": info.passes, "primal": info.last.primal, "gap": info.last.gap, "azimuth_half_deg": KITTI_POSE_AZIMUTH_HALF.to_degrees(), "seconds": info.elapsed.as_secs_f64() });
    stages.save_weights(NAME, &w, &info)?;
    Ok((w, info))
}

/// `--synthetic-on-real`: each scene's car (its visible pixels, exact) over
/// a window of an IG02 photo that holds no car or void pixel, the window
/// scaled to the scene's size; the mask, box and pose stay the scene's. The
/// photo and window are drawn from `seed` (the same scenes every run).
///
/// # Errors
/// No IG02 photo with a car-free window of at least a quarter of its height
/// at the scene's aspect.
pub(crate) fn on_real_backgrounds(
    scenes: Vec<datasets::Sample>,
    photos: &[Ig02Image],
    seed: u64,
) -> Result<Vec<datasets::Sample>> {
    let mut rng = synth::Rng::stream(seed, 0x0b5e);
    let mut out = Vec::with_capacity(scenes.len());
    for (k, mut s) in scenes.into_iter().enumerate() {
        let (sw, sh) = s.image.dimensions();
        let mut found = None;
        for _ in 0..20 {
            let im = &photos[rng.below(photos.len())];
            let (w, h) = im.image.dimensions();
            // Car or void pixels in any window by four lookups.
            let busy: Vec<bool> = im.car.iter().zip(&im.void).map(|(&c, &v)| c || v).collect();
            let busy = volume_bounds::Mask::from_bools(w, h, &busy)
                .map(|m| volume_bounds::IntegralImage::new(&m))
                .map_err(|e| format!("--synthetic-on-real: photo {}: {e}", im.id))?;
            let aspect = f64::from(sw) / f64::from(sh);
            for _ in 0..50 {
                let wh = rng.range(f64::from(h) / 4.0, f64::from(h));
                let ww = wh * aspect;
                if ww > f64::from(w) || wh < 8.0 {
                    continue;
                }
                let x0 = rng.range(0.0, f64::from(w) - ww) as usize;
                let y0 = rng.range(0.0, f64::from(h) - wh) as usize;
                let (x1, y1) = (x0 + ww as usize, y0 + wh as usize);
                if busy.count(x0 as i64, y0 as i64, x1 as i64, y1 as i64) == 0 {
                    found = Some((&im.image, x0, y0, x1 - x0, y1 - y0));
                    break;
                }
            }
            if found.is_some() {
                break;
            }
        }
        let Some((img, x0, y0, ww, wh)) = found else {
            return Err(format!(
                "--synthetic-on-real: no car-free window found for synthetic scene {k} in 20 IG02 photos"
            ));
        };
        let window =
            image::imageops::crop_imm(img, x0 as u32, y0 as u32, ww as u32, wh as u32).to_image();
        let mut bg =
            image::imageops::resize(&window, sw, sh, image::imageops::FilterType::Triangle);
        for ((px, car), &m) in bg.pixels_mut().zip(s.image.pixels()).zip(&s.mask) {
            if m {
                *px = *car;
            }
        }
        s.image = bg;
        out.push(s);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::on_real_backgrounds;
    use datasets::ig02::Ig02Image;
    use image::{Rgb, RgbImage};

    /// The pose examples of the committed KITTI sample: one per car that
    /// fits Moderate, its true pose in a view turned towards it (on the
    /// axis: u = v = 0, the azimuth KITTI's `α` to a few degrees),
    /// searched within 45° of
    /// it, its labels one per superpixel; the odd fold holds a frame less.
    #[test]
    fn kitti_cars_become_pose_examples_in_their_own_views() {
        use super::*;
        let root = crate::common::workspace_root();
        let kitti = root.join("fixtures").join("kitti");
        let m = ModelDir::load(&root.join("fixtures").join("models").join("real")).unwrap().model;
        let models = CarModels::new(&m.wireframe, &m.frame);
        let up = m.weights[&ModelKind::UnaryPairwise];
        let all = crate::eval::KittiFold::All;
        let ex = kitti_pose_examples(&kitti, all, &m.unary, &m.frame, &models, &up).unwrap();
        let kroot = KittiRoot::under(&kitti);
        let mut alphas = Vec::new();
        for id in kroot.ids().unwrap() {
            for o in kroot.frame(&id).unwrap().objects {
                if o.kind == ObjectType::Car && o.fits(Difficulty::Moderate) {
                    alphas.push(o.alpha);
                }
            }
        }
        assert!(!alphas.is_empty());
        assert_eq!(ex.len(), alphas.len());
        for ((x, label), alpha) in ex.iter().zip(&alphas) {
            assert!(x.mixture.is_empty() && label.model == 0);
            let truth = &label.pose;
            assert!(truth.u == 0.0 && truth.v == 0.0, "{truth:?}");
            // The pose's azimuth is camera 2's view of the car (from the
            // yaw and the location); the file's α, written with two
            // decimals, agrees to a few degrees.
            assert!((truth.azimuth - alpha).abs() < 0.05, "{} vs {alpha}", truth.azimuth);
            let r = x.restrict.unwrap();
            let az = r.get(geometry::Dim::Azimuth);
            assert!(az.lo() <= truth.azimuth && truth.azimuth <= az.hi(), "{az:?}");
            assert!(az.width() <= 2.0 * KITTI_POSE_AZIMUTH_HALF + 1e-9, "{az:?}");
            assert_eq!(x.labels.len(), x.frame.graph.area.len());
            assert_eq!(
                (x.frame.camera.width(), x.frame.camera.height()),
                x.frame.image.dimensions()
            );
        }
        let odd = kitti_pose_examples(
            &kitti,
            crate::eval::KittiFold::Odd,
            &m.unary,
            &m.frame,
            &models,
            &up,
        )
        .unwrap();
        assert!(odd.len() < ex.len());
        // With a mixture (the wireframe and the same car 20 % longer): each
        // model inside its own box prior, at the same azimuths; the truth
        // names one of them.
        let mut long = m.wireframe.clone();
        for p in &mut long.primitives {
            p.p.x *= 1.2;
        }
        let mixed = CarModels::with_mixture(&m.wireframe, &[m.wireframe.clone(), long], &m.frame);
        let mx = kitti_pose_examples(
            &kitti,
            crate::eval::KittiFold::Odd,
            &m.unary,
            &m.frame,
            &mixed,
            &up,
        )
        .unwrap();
        assert_eq!(mx.len(), odd.len());
        for ((x, label), (y, plain)) in mx.iter().zip(&odd) {
            assert_eq!(x.mixture.len(), 2);
            assert!(label.model < 2 && label.pose == plain.pose);
            let az = |r: &Option<geometry::PoseCell>| r.unwrap().get(geometry::Dim::Azimuth);
            assert_eq!(az(&x.mixture[0].1), az(&y.restrict));
            assert_eq!(az(&x.mixture[1].1), az(&y.restrict));
            // The same wireframe: the same prior as without a mixture.
            assert_eq!(x.mixture[0].1, y.restrict);
        }
        // A kind off the mixture sees these examples as the plain ones
        // (no mixture, truth on the own wireframe, the same poses), and
        // they come back as they were, after an error too.
        let mut mx = mx;
        let before: Vec<(usize, usize)> =
            mx.iter().map(|(x, l)| (x.mixture.len(), l.model)).collect();
        for fail in [false, true] {
            let seen = crate::train::with_mixture_lent(&mut mx, true, |d| {
                for ((x, label), (y, plain)) in d.iter().zip(&odd) {
                    assert!(x.mixture.is_empty() && label.model == 0);
                    assert_eq!((label.pose, x.restrict), (plain.pose, y.restrict));
                }
                if fail {
                    Err("the stage failed".to_string())
                } else {
                    Ok(d.len())
                }
            });
            assert_eq!(seen, if fail { Err("the stage failed".into()) } else { Ok(odd.len()) });
            let after: Vec<(usize, usize)> =
                mx.iter().map(|(x, l)| (x.mixture.len(), l.model)).collect();
            assert_eq!(after, before);
        }
        // Not lent: the examples as they are.
        crate::train::with_mixture_lent(&mut mx, false, |d| {
            assert!(d.iter().all(|(x, _)| x.mixture.len() == 2));
            Ok(())
        })
        .unwrap();
        let err = kitti_pose_examples(&root.join("nowhere"), all, &m.unary, &m.frame, &models, &up)
            .err()
            .unwrap();
        assert!(err.contains("nowhere"), "{err}");
    }

    /// A photo whose left `car_cols` columns are a red car, the rest green.
    fn photo(car_cols: u32) -> Ig02Image {
        let (w, h) = (80, 60);
        let image =
            RgbImage::from_fn(
                w,
                h,
                |x, _| {
                    if x < car_cols {
                        Rgb([255, 0, 0])
                    } else {
                        Rgb([0, 200, 0])
                    }
                },
            );
        let car = (0..w * h).map(|p| p % w < car_cols).collect();
        Ig02Image {
            id: "p".into(),
            image,
            car,
            void: vec![false; (w * h) as usize],
            cars: Vec::new(),
        }
    }

    fn scene(seed: u64) -> datasets::Sample {
        let (w, h) = (40, 30);
        let mask: Vec<bool> = (0..w * h)
            .map(|p| (10..25).contains(&(p % w)) && (12..20).contains(&(p / w)))
            .collect();
        datasets::Sample {
            id: format!("s{seed}"),
            image: RgbImage::from_pixel(w, h, Rgb([0, 0, 255])),
            mask,
            pose: geometry::Pose {
                azimuth: 0.3,
                elevation: 1.0,
                tilt: 0.0,
                depth: 9.0,
                u: 0.0,
                v: 0.0,
            },
            bbox: [10.0, 12.0, 24.0, 19.0],
            truncated: false,
            occluded: false,
            difficult: false,
        }
    }

    #[test]
    fn a_scene_s_car_lands_on_a_car_free_window_with_its_mask_box_and_pose() {
        let photos = [photo(30), photo(50)];
        let scenes: Vec<_> = (0..6).map(scene).collect();
        let out = on_real_backgrounds(scenes.clone(), &photos, 7).unwrap();
        assert_eq!(out.len(), 6);
        for (a, b) in scenes.iter().zip(&out) {
            assert_eq!((&a.mask, a.bbox, a.pose), (&b.mask, b.bbox, b.pose));
            assert_eq!(a.image.dimensions(), b.image.dimensions());
            for (p, px) in b.image.pixels().enumerate() {
                if a.mask[p] {
                    assert_eq!(px.0, [0, 0, 255], "a car pixel is the scene's");
                } else {
                    // The window held no car pixel: only the green
                    // background (scaled, so no red at all).
                    assert_eq!(px.0[0], 0, "background pixel {p} shows the photo's car");
                    assert!(px.0[1] > 0);
                }
            }
        }
        // The same seed, the same windows.
        assert_eq!(on_real_backgrounds(scenes.clone(), &photos, 7).unwrap()[3].image, out[3].image);
        // A photo that is all car has no window: a named error.
        let err = on_real_backgrounds(scenes, &[photo(80)], 7).unwrap_err();
        assert!(err.contains("no car-free window"), "{err}");
    }
}
