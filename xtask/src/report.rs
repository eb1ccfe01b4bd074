//! Rendering of an evaluation from its typed tables: `metrics.json`,
//! `report.md` (the paper's tables with its numbers beside ours), the
//! SVG plots (the curves of Fig. 6, azimuth-error histograms, Table 3's
//! confusion matrices, I/U and cells expanded per image), `index.html`
//! (the report through a Markdown renderer) and the overlays.

use std::path::Path;
use std::time::Instant;

use datasets::Sample;
use experiments::{
    at, paper_table1, paper_table3, summarize, BoxPrior, ImageRecord, PoseModel, PoseRunSpec,
    SegRun, Tables, Timing, ViewRecord, AZIMUTH8_RUNS, JOINT_RUNS, PAPER_UP_CAR, POSE_RUNS,
    SEG_RUNS,
};
use experiments::{kitti_table, KittiFrameRecord, KittiTable, KITTI_RUNS};
use image::RgbImage;
use pipeline::overlay::{
    draw_pixels, side_by_side, tinted, wireframe_pixels, BLUE, GREEN, RED, YELLOW,
};
use pipeline::Estimator;
use serde::Serialize;

use crate::common::{write_atomic, Result};
use crate::eval::{Context, Counts, LeafArg, MixtureArg, ModelSummary, Partial, Settings};
use crate::plot::{Axes, Series};

/// The real-photo section of `metrics.json` (`real`).
#[derive(Serialize)]
struct Real {
    /// KITTI cars given their true box.
    #[serde(skip_serializing_if = "Option::is_none")]
    kitti: Option<KittiTable>,
    /// IG02 segmentation.
    #[serde(skip_serializing_if = "Option::is_none")]
    ig02: Option<experiments::Ig02Table>,
    /// Stanford-Cars-3D 8-way azimuth, by run.
    #[serde(skip_serializing_if = "Option::is_none")]
    stanford_cars_3d: Option<std::collections::BTreeMap<String, experiments::StanfordRow>>,
}

/// `metrics.json`.
#[derive(Serialize)]
struct Metrics<'a> {
    #[serde(flatten)]
    tables: &'a Tables,
    real: Real,
    timing: Timing,
    counts: &'a Counts,
    data: &'a str,
    model: &'a ModelSummary,
    settings: &'a Settings,
}

/// The four-panel overlay of a validation image: the image, the true
/// mask, the Volume model's segmentation given the true pose, and the
/// projected volume with the visible wireframe at the true pose.
pub(crate) fn overlay(
    est: &Estimator,
    s: &Sample,
    camera: geometry::Camera,
    volume_mask: &[bool],
    hull: &[bool],
) -> Result<RgbImage> {
    let (w, h) = s.image.dimensions();
    let e = |e: pipeline::Error| format!("{}: overlay: {e}", s.id);
    let cm = est.car_model(camera).map_err(e)?;
    let mut volume = tinted(&s.image, hull, BLUE, true).map_err(e)?;
    draw_pixels(&mut volume, &wireframe_pixels(&cm, &s.pose, w, h), YELLOW);
    side_by_side(&[
        s.image.clone(),
        tinted(&s.image, &s.mask, RED, true).map_err(e)?,
        tinted(&s.image, volume_mask, GREEN, true).map_err(e)?,
        volume,
    ])
    .map_err(e)
}

/// A KITTI frame with every evaluated car's wireframe at its true pose
/// (cyan) and at the pose AM Volume found (yellow), and the detector's
/// three best boxes (magenta).
pub(crate) fn kitti_overlay(
    est: &Estimator,
    dir: &Path,
    id: &str,
    frames: &[KittiFrameRecord],
) -> Result<RgbImage> {
    let root = datasets::kitti::KittiRoot::under(dir);
    let f = root.frame(id).map_err(|e| e.to_string())?;
    let (w, h) = f.image.dimensions();
    let camera = f.calibration.camera(2, w, h).map_err(|e| format!("{id}: {e}"))?;
    let cm = est.car_model(camera).map_err(|e| format!("{id}: {e}"))?;
    let mut img = f.image.clone();
    let Some(rec) = frames.iter().find(|r| r.frame == id) else {
        return Ok(img);
    };
    for d in rec.detections.iter().take(3) {
        pipeline::overlay::draw_box(&mut img, d.bbox, [255, 0, 255], 2);
    }
    let err = |e: String| format!("{id}: {e}");
    // A pose seen through a view turned towards `towards` (none: camera 2),
    // as pixels of the frame.
    let wire =
        |pose: &geometry::Pose, towards: Option<geometry::TurnedView>| -> Result<Vec<(u32, u32)>> {
            let Some(view) = towards else {
                return Ok(wireframe_pixels(&cm, pose, w, h));
            };
            let cm = est.car_model(*view.view()).map_err(|e| err(e.to_string()))?;
            Ok(wireframe_pixels(&cm, pose, w, h)
                .into_iter()
                .filter_map(|(x, y)| {
                    view.to_real(pipeline::glam::DVec2::new(f64::from(x), f64::from(y)))
                })
                .filter(|p| p.x >= 0.0 && p.y >= 0.0 && p.x < f64::from(w) && p.y < f64::from(h))
                .map(|p| (p.x as u32, p.y as u32))
                .collect())
        };
    for c in &rec.cars {
        let o = &f.objects[c.object];
        let (view, truth) =
            o.turned_view(&f.calibration, 2, w, h).map_err(|e| err(e.to_string()))?;
        draw_pixels(&mut img, &wire(&truth, Some(view))?, [0, 255, 255]);
        if let Some(r) = c.runs.get("volume") {
            let view = match &c.view {
                Some(t) => {
                    Some(experiments::kitti_view(&camera, t).map_err(|e| err(e.to_string()))?)
                }
                None => None,
            };
            draw_pixels(&mut img, &wire(&r.pose, view)?, YELLOW);
        }
    }
    Ok(img)
}

/// An IG02 photo: the image, the true car (red; occluded parts, void, in
/// grey), AM Volume's segmentation inside the detector's box with the
/// colour term and the pixel-level boundary (green) with its wireframe
/// (yellow) and the box (magenta), and, on photos of one car, the same
/// given the true box (cyan).
pub(crate) fn ig02_overlay(
    est: &Estimator,
    img: &datasets::ig02::Ig02Image,
    r: &experiments::Ig02Result,
) -> Result<RgbImage> {
    let e = |e: pipeline::Error| format!("IG02 {}: overlay: {e}", img.id);
    let (w, h) = img.image.dimensions();
    let cm = est.car_model(r.camera).map_err(e)?;
    let truth = tinted(&img.image, &img.car, RED, false).map_err(e)?;
    let truth = tinted(&truth, &img.void, [60, 60, 60], false).map_err(e)?;
    let (mask, pose) = &r.detector_box;
    let mut ours = tinted(&img.image, mask, GREEN, true).map_err(e)?;
    let thick = (w.max(h) / 400).max(1);
    pipeline::overlay::draw_dots(&mut ours, &wireframe_pixels(&cm, pose, w, h), YELLOW, thick);
    if let Some(b) = r.record.detection {
        pipeline::overlay::draw_box(&mut ours, b, [255, 0, 255], 2);
    }
    let mut panels = vec![img.image.clone(), truth, ours];
    if let (Some(m), Some(b)) = (&r.true_box_mask, r.true_box) {
        let mut given = tinted(&img.image, m, GREEN, true).map_err(e)?;
        pipeline::overlay::draw_box(&mut given, b, [0, 220, 255], 2);
        panels.push(given);
    }
    side_by_side(&panels).map_err(e)
}

/// A Stanford-Cars-3D crop with the wireframe at the pose No-Seg found
/// and, beside it, at the one AM Volume found (the crop is the box).
pub(crate) fn stanford_overlay(
    est: &Estimator,
    img: &RgbImage,
    r: &experiments::StanfordRecord,
) -> Result<RgbImage> {
    let e = |e: pipeline::Error| format!("Stanford-Cars-3D {}: overlay: {e}", r.fname);
    let (w, h) = img.dimensions();
    let cm = est.car_model(est.default_camera(w, h).map_err(e)?).map_err(e)?;
    let mut panels = Vec::new();
    for key in experiments::STANFORD_RUNS {
        let mut p = img.clone();
        if let Some(pose) = r.poses.get(*key) {
            let dots = wireframe_pixels(&cm, pose, w, h);
            pipeline::overlay::draw_dots(&mut p, &dots, YELLOW, (w.max(h) / 400).max(1));
        }
        panels.push(p);
    }
    side_by_side(&panels).map_err(e)
}

/// The colour of a pose run in the plots: grey No-Seg, blue Shape, red
/// Volume; paler inside the box prior.
fn colour(run: &PoseRunSpec) -> [u8; 3] {
    match (run.model, run.prior) {
        (PoseModel::NoSeg, BoxPrior::Whole) => [140, 140, 140],
        (PoseModel::Shape, BoxPrior::Whole) => [40, 90, 220],
        (PoseModel::Volume, BoxPrior::Whole) => [220, 40, 40],
        (PoseModel::NoSeg, BoxPrior::Detector) => [200, 200, 200],
        (PoseModel::Shape, BoxPrior::Detector) => [140, 180, 250],
        (PoseModel::Volume, BoxPrior::Detector) => [250, 150, 150],
    }
}

fn or_dash(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => "—".into(),
    }
}

/// What a search whose leaves are worth `l` is, in the report's words.
fn leaf_words(l: pipeline::LeafValue) -> &'static str {
    match l {
        pipeline::LeafValue::PooledShape => "a branch and bound whose leaves are worth their shape bound plus their exact volume terms",
        pipeline::LeafValue::CentreScore => "a branch and bound whose leaves are worth their centre's exact score (the grid's optimum)",
        pipeline::LeafValue::Bound => "the paper's (a leaf is worth its bound)",
    }
}

/// `report.md` from the tables.
fn markdown(
    t: &Tables,
    timing: &Timing,
    images: usize,
    (fp, model): (&Settings, &ModelSummary),
    overlays: &[String],
    plots: &Plots,
) -> String {
    let mut md = String::from("# Evaluation report\n\n");
    md += &format!(
        "Data: {}, {images} validation images. Model: `{}`{}.\n\n",
        fp.data,
        fp.model,
        mixture_words(
            &searches_of("its pose experiments' searches (Tables 3 and 4)", model),
            &fp.mixture,
            fp.mixture_search
        )
    );
    if fp.kitti.is_some() || fp.ig02.is_some() || fp.stanford_cars_3d.is_some() {
        md += &format!(
            "The real-photo tables use the model `{}`{}.\n\n",
            fp.real_model,
            mixture_words(
                "its pose given a mask, and the last pose search of joint inference when the model re-searches it (`repose`),",
                &fp.real_mixture,
                fp.mixture_search
            )
        );
    }
    md += "## Table 1 — segmentation given the ground-truth pose (I/U, %)\n\n";
    md += "| model | Bg. | Car | Mean | paper Bg. | paper Car | paper Mean |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n";
    for &run in SEG_RUNS {
        let ours = match t.seg_given_gt_pose.get(run.key()) {
            Some(r) => format!("{:.1} | {:.1} | {:.1}", r.bg, r.car, r.mean),
            None => "— | — | —".into(),
        };
        let theirs = match (paper_table1(run), run) {
            (Some(p), _) => format!("{:.2} | {:.2} | {:.2}", p[0], p[1], p[2]),
            (None, SegRun::Model(pipeline::ModelKind::UnaryPairwise)) => {
                format!("— | {PAPER_UP_CAR:.1} | —")
            }
            (None, _) => "— | — | —".into(),
        };
        md += &format!("| {} | {ours} | {theirs} |\n", run.key());
    }
    md += "\nThe paper's values are on VOC 2011 with SBD masks; ours on the data above, so only the orderings compare. \
           Paper values shown as — are not in the sources this project has.\n\n";
    md += &plots.seg;
    md += "## Table 4 / Fig. 6 — pose given the ground-truth segmentation\n\n";
    let pose = &t.pose_given_gt_seg;
    if pose.status.is_none() {
        let leaf = leaf_words(fp.leaf_value.unwrap_or(LeafArg::Bound).value());
        let own: Vec<String> = model
            .pose_leaf_values
            .iter()
            .map(|(k, &l)| {
                format!(
                    " except {k}'s, which is {} (its pose weights were learnt so)",
                    leaf_words(l)
                )
            })
            .collect();
        let mut leaf = format!("{leaf}{}", own.join(";"));
        if !fp.refine && !model.pose_refine.is_empty() {
            leaf += &format!(
                "; {}'s searches run once per 45° azimuth sector, the best answer by exact score after a local refinement kept (`model.json`'s `pose_refine`)",
                names(&model.pose_refine).join("'s and ")
            );
        }
        let n = pose.runs.values().next().map_or(0, |r| r.images);
        md += &format!(
            "First {n} validation images; every search is {leaf}, {} cells at most per model{}. \
             `_box` rows search inside the box prior of the built-in detector's best box (our stand-in for the paper's DPM). \
             Shape and Volume use the pose experiment's learnt weights. \
             \"median cells\" is the median over the images of the cells expanded, summed over a mixture's models and a refined search's sectors.\n\n",
            fp.max_expansions,
            search_options(fp)
        );
        md += "| model | det. acc. @0.5 | AP @0.5 | oriented acc. | median azimuth error (°) | median cells | paper oriented acc. |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n";
        for run in POSE_RUNS {
            let key = run.key();
            let Some(r) = pose.runs.get(&key) else { continue };
            md += &format!(
                "| {key} | {} | {} | {:.1} | {:.1} | {:.0} | {} |\n",
                or_dash(at(&r.detection_accuracy, 0.5), 1),
                or_dash(at(&r.ap, 0.5), 1),
                r.oriented_accuracy,
                r.azimuth_median_error_deg,
                r.expanded_median,
                or_dash(run.paper_oriented(), 2),
            );
        }
        let per_model: Vec<String> = POSE_RUNS
            .iter()
            .filter_map(|run| {
                let key = run.key();
                let r = pose
                    .runs
                    .get(&key)
                    .filter(|_| fp.mixture.len() > 1 && model.mixture_for(run.kind()))?;
                // The counts stop at the last model that answered.
                let counts: Vec<String> = (0..fp.mixture.len().max(r.models.len()))
                    .map(|m| r.models.get(m).copied().unwrap_or(0).to_string())
                    .collect();
                Some(format!("{key} {}", counts.join(" / ")))
            })
            .collect();
        if !per_model.is_empty() {
            md += &format!(
                "\nImages whose pose belongs to each model of the mixture ({}): {}.\n",
                code_list(&fp.mixture, " / "),
                per_model.join("; ")
            );
        }
        if let Some(d) = &pose.detector {
            md += &format!(
                "\nThe detector's own best box: detection accuracy @0.5 {}, AP @0.5 {}.\n\n",
                or_dash(at(&d.detection_accuracy, 0.5), 1),
                or_dash(at(&d.ap, 0.5), 1)
            );
        }
        md += &plots.pose;
    } else {
        md += "Not run (`--pose-images N`).\n\n";
    }
    md += "## Table 3 — 8-way azimuth on the 3DObject-layout set (%)\n\n";
    let a = &t.azimuth8;
    if let Some(views) = a.images {
        let searched = if fp.table3_no_box {
            "over the whole pose space (the paper's protocol)"
        } else {
            "inside the box prior of the mask's box"
        };
        md += &format!(
            "{views} views spread over the set; the pose given the view's mask, searched {searched}, at most {} cells per model{}.\n\n",
            fp.max_expansions,
            search_options(fp)
        );
        md += "| model | ours | paper | searches ended at their proven optimum |\n| --- | ---: | ---: | ---: |\n";
        for &run in AZIMUTH8_RUNS {
            let key = experiments::azimuth8_key(run);
            // A refined search answers a refined pose, never a proven
            // optimum of the grid: its count says nothing.
            let refined = fp.refine || run.kind().is_some_and(|k| model.pose_refine.contains(&k));
            let proved = match a.proved_optimal.get(&key) {
                _ if refined => "— (refined by sectors)".to_string(),
                Some(n) => format!("{n} of {views}"),
                None => "—".to_string(),
            };
            md += &format!(
                "| {key} | {} | {:.2} | {proved} |\n",
                or_dash(a.runs.get(&key).copied(), 1),
                paper_table3(run)
            );
        }
        md += "\nA search that ends on its budget answers the best leaf it reached, not the grid's optimum.\n\n";
        md += &plots.azimuth8;
    } else {
        md += "Not run (no 3DObject-layout set beside the data, or `--azimuth8-images 0`).\n\n";
    }
    md += "## Table 5 — joint inference\n\n";
    let j = &t.joint;
    if j.status.is_none() {
        let n = j.runs.values().next().map_or(0, |r| r.images);
        md += &format!(
            "First {n} validation images; B1: the pose given the Unary+Pairwise segmentation; B2: the segmentation given the No-Seg pose; \
             AM: alternating minimisation from both (at most {} steps); every search inside the box prior of the detector's best box. Detection: projected box I/U ≥ 0.5; oriented: and azimuth error < 20°.\n\n",
            fp.joint_iterations
        );
        md += "| run | Bg. | Car | Mean | detection | oriented | steps | median s |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
        for run in JOINT_RUNS {
            let key = run.key();
            let Some(r) = j.runs.get(&key) else { continue };
            md += &format!(
                "| {key} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} |\n",
                r.bg,
                r.car,
                r.mean,
                r.detection,
                r.oriented,
                r.iterations_mean,
                or_dash(timing.runs.get(&format!("joint_{key}_s_median")).copied(), 1)
            );
        }
        md += "\n";
    } else {
        md += "Not run (`--joint-images N`).\n\n";
    }
    md += &format!(
        "## Timing\n\nFrames (superpixels, unaries, HOG, pose terms): {:.2} s per image; pose search: median {} s; \
         {} shard(s); total {:.1} s.\n\n",
        timing.per_image_frame_s,
        or_dash(Some(timing.pose_search_s_median), 2),
        timing.shards,
        timing.total_s
    );
    let real: Vec<String> = timing
        .runs
        .iter()
        .filter(|(k, _)| {
            k.starts_with("ig02_") || k.starts_with("stanford_") || k.starts_with("kitti_")
        })
        .map(|(k, v)| format!("`{k}` {}", or_dash(Some(*v), 2)))
        .collect();
    if !real.is_empty() {
        md += &format!("Real photos, median seconds: {}.\n\n", real.join(", "));
    }
    md += "## Overlays\n\nimage | ground truth | Volume model given the true pose | projected volume and wireframe at the true pose\n\n";
    let real = |f: &str| {
        ["overlays/kitti_", "overlays/ig02_", "overlays/stanford_"].iter().any(|p| f.starts_with(p))
    };
    for f in overlays.iter().filter(|f| !real(f)) {
        md += &format!("![{f}]({f})\n\n");
    }
    md
}

/// The real-photo KITTI section of the report.
fn kitti_markdown(k: &KittiTable, fp: &Settings, timing: &Timing, overlays: &[String]) -> String {
    let mut md = String::from("## Real photos — KITTI cars given their true box\n\n");
    md += &format!(
        "{} frames of `{}`; every car of Moderate difficulty or easier, the pose searched inside the box prior of its true \
         2-D box, {}, with a pose space spanning that view (depth 4–60 m); No-Seg is `T⁰`, \
         Shape and Volume alternating minimisation with the model's weights. Azimuth error against KITTI's `α`; depth \
         error against the converted true pose.\n\n",
        k.frames,
        fp.kitti.as_deref().unwrap_or("?"),
        if fp.kitti_own_camera {
            "in the frame's own camera (`P2`)"
        } else {
            "in a virtual camera turned from `P2` towards the box's centre (a perspective crop where the paper's image shift is exact)"
        }
    );
    let shots: Vec<&String> =
        overlays.iter().filter(|f| f.starts_with("overlays/kitti_")).collect();
    if !shots.is_empty() {
        md += "Every evaluated car's wireframe at its true pose (cyan) and at the pose AM Volume found (yellow); the detector's three best boxes in magenta:\n\n";
        for f in shots {
            md += &format!("![{f}]({f})\n\n");
        }
    }
    for (name, rows) in [("Easy", &k.easy), ("Moderate (Easy included)", &k.moderate)] {
        md += &format!(
            "**{name}**\n\n| model | cars | median azimuth error (°) | within 30° (%) | median depth error (m) | median s |\n\
             | --- | ---: | ---: | ---: | ---: | ---: |\n"
        );
        for run in KITTI_RUNS {
            if let Some(r) = rows.get(run.key()) {
                md += &format!(
                    "| {} | {} | {} | {:.1} | {} | {} |
",
                    run.key(),
                    r.cars,
                    or_dash(Some(r.azimuth_median_error_deg), 1),
                    r.within_30_deg,
                    or_dash(Some(r.depth_median_error_m), 2),
                    or_dash(timing.runs.get(&format!("kitti_{}_s_median", run.key())).copied(), 2)
                );
            }
        }
        md += "
";
    }
    if !k.detection.is_empty() {
        md += &format!(
            "**2-D detection** — the detector's {} best boxes per frame ({} in all), each with the `α` of the No-Seg pose \
             inside its box prior ({} s median per box); KITTI's rules (Vans and cars of harder classes neither true nor \
             false, boxes inside `DontCare` regions not false, boxes below the class's height ignored), precision read at \
             41 recall points (R40 = the 40 above 0, the benchmark's figure; R11 = every fourth, its original one):\n\n\
             | class | IoU | cars | AP R40 (%) | AOS R40 (%) | AP R11 (%) | AOS R11 (%) |\n\
             | --- | ---: | ---: | ---: | ---: | ---: | ---: |\n",
            fp.kitti_detections,
            k.detections,
            or_dash(timing.runs.get("kitti_detection_s_median").copied(), 2)
        );
        for r in &k.detection {
            md += &format!(
                "| {:?} | {:.1} | {} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
                r.difficulty, r.min_overlap, r.cars, r.ap_r40, r.aos_r40, r.ap_r11, r.aos_r11
            );
        }
        md += "\n";
    }
    md
}

/// `index.html`: the report rendered by a Markdown engine (tables on).
fn html(md: &str) -> String {
    let parser = pulldown_cmark::Parser::new_ext(md, pulldown_cmark::Options::ENABLE_TABLES);
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, parser);
    format!(
        "<!doctype html><meta charset=\"utf-8\"><title>carseg3d evaluation</title>\
         <style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto}}table{{border-collapse:collapse}}\
         td,th{{border:1px solid #ccc;padding:4px 8px;text-align:right}}img{{max-width:100%}}</style>\n{body}"
    )
}

/// Writes `metrics.json`, `report.md`, the plots and `index.html` from the
/// records of all slices, and prints the summary line.
pub(crate) fn write(out: &Path, parts: &[Partial], ctx: &Context, start: Instant) -> Result<()> {
    let mut images: Vec<ImageRecord> =
        parts.iter().flat_map(|p| p.images.iter().cloned()).collect();
    images.sort_by_key(|r| r.index);
    let mut views: Vec<ViewRecord> = parts.iter().flat_map(|p| p.views.iter().cloned()).collect();
    views.sort_by_key(|v| v.index);
    let mut overlays: Vec<String> = parts.iter().flat_map(|p| p.overlays.iter().cloned()).collect();
    overlays.sort();
    let fp = &parts[0].fingerprint;
    let tables = summarize(&images, &views, parts[0].views_total);
    let mut timing = Timing::of(&images);
    timing.shards = parts.len();
    timing.shard_seconds = parts.iter().map(|p| p.seconds).collect();
    timing.total_s = start.elapsed().as_secs_f64()
        + if parts.len() > 1 { parts.iter().map(|p| p.seconds).sum::<f64>() } else { 0.0 };
    let mut kitti: Vec<KittiFrameRecord> =
        parts.iter().flat_map(|p| p.kitti.iter().cloned()).collect();
    kitti.sort_by(|a, b| a.frame.cmp(&b.frame));
    let kitti_table = match fp.kitti {
        Some(_) => Some(kitti_table(&kitti, parts[0].kitti_frames).map_err(|e| e.to_string())?),
        None => None,
    };
    let ig02: Vec<experiments::Ig02Record> =
        parts.iter().flat_map(|p| p.ig02.iter().cloned()).collect();
    let ig02_table = fp.ig02.as_ref().map(|_| experiments::ig02_table(&ig02));
    let mut stanford: Vec<experiments::StanfordRecord> =
        parts.iter().flat_map(|p| p.stanford.iter().cloned()).collect();
    stanford.sort_by(|a, b| a.fname.cmp(&b.fname));
    let stanford_table =
        fp.stanford_cars_3d.as_ref().map(|_| experiments::stanford_table(&stanford));
    if fp.kitti.is_some() {
        timing.runs.extend(experiments::kitti_timing(&kitti));
    }
    if fp.ig02.is_some() {
        let s = ig02.iter().map(|r| r.seconds).collect();
        timing.runs.insert("ig02_per_image_s_median".into(), experiments::median(s));
    }
    if fp.stanford_cars_3d.is_some() {
        let s = stanford.iter().map(|r| r.seconds).collect();
        timing.runs.insert("stanford_cars_3d_per_crop_s_median".into(), experiments::median(s));
    }
    let metrics = Metrics {
        tables: &tables,
        real: Real {
            kitti: kitti_table.clone(),
            ig02: ig02_table.clone(),
            stanford_cars_3d: stanford_table.clone(),
        },
        timing: timing.clone(),
        counts: &ctx.counts,
        data: &fp.data,
        model: &ctx.model,
        settings: fp,
    };
    write_atomic(
        &out.join("metrics.json"),
        serde_json::to_string_pretty(&metrics).map_err(|e| e.to_string())?.as_bytes(),
    )?;
    // The real-photo tables' per-image records (what the tables sum).
    if fp.kitti.is_some() || fp.ig02.is_some() || fp.stanford_cars_3d.is_some() {
        let records =
            serde_json::json!({ "kitti": kitti, "ig02": ig02, "stanford_cars_3d": stanford });
        write_atomic(
            &out.join("real_records.json"),
            serde_json::to_string(&records).map_err(|e| e.to_string())?.as_bytes(),
        )?;
    }
    let plots = plots(out, &tables, &images, &views)?;
    let mut md = String::new();
    if let Some(k) = &kitti_table {
        md += &kitti_markdown(k, fp, &timing, &overlays);
    }
    if let (Some(t), Some((dir, split))) = (&ig02_table, &fp.ig02) {
        md += &format!(
            "## Real photos — IG02 segmentation\n\n{} photos of `{dir}` ({split:?} split), the model's default camera; \
             I/U pooled over pixels, occluded car parts void; B1 and AM inside the box prior of the detector's best box. \
             The unaries' pixel precision = recall point for the car class: {:.1} %.\n",
            t.images, t.unary_precision_recall_eer
        );
        md += &format!(
            "\nGrabCut-comparable runs: AM Volume inside a car box with the image's own colour term, the box as a \
             constraint and (without `_superpixels`) the pixel-level boundary; `true_box` on the photos of one car, \
             box = the car's visible and occluded pixels (as `peer_grabcut.py --ig02` draws it; its masks are in \
             `ig02_true_box/`, for `--ours-masks`). Boundary recall: true boundary pixels within {} px of ours. \
             Median seconds per true-box photo (frame and inference): {}.\n\n\
             | run | photos | Bg. | Car | Mean | boundary recall |\n| --- | ---: | ---: | ---: | ---: | ---: |\n",
            experiments::BOUNDARY_TOLERANCE,
            or_dash(t.true_box_seconds_median, 2)
        );
        let keys = experiments::IG02_RUNS.iter().map(|r| r.key());
        for k in keys.chain(experiments::BOX_RUNS.iter().map(|k| k.to_string())) {
            if let Some(r) = t.runs.get(&k) {
                md += &format!(
                    "| {k} | {} | {:.1} | {:.1} | {:.1} | {:.1} |\n",
                    r.images, r.bg, r.car, r.mean, r.boundary_recall
                );
            }
        }
        md += "\n";
        let shots: Vec<&String> =
            overlays.iter().filter(|f| f.starts_with("overlays/ig02_")).collect();
        if !shots.is_empty() {
            md += "The split's first photos: image | true car (red; occluded parts, void, grey) | AM Volume inside the \
                   detector's box (magenta) with the colour term and the pixel-level boundary (green) and its wireframe \
                   (yellow) | the same given the true box (cyan; photos of one car):\n\n";
            for f in shots {
                md += &format!("![{f}]({f})\n\n");
            }
        }
    }
    if let (Some(t), Some(dir)) = (&stanford_table, &fp.stanford_cars_3d) {
        md += &format!(
            "## Real photos — Stanford-Cars-3D 8-way azimuth\n\n{} crops of `{dir}`, each given as the car's box (the \
             model's default camera); the annotation's azimuth converted to the paper's (`π − azimuth`, docs/datasets.md).\n\n\
             | run | crops | 8-way azimuth (%) | median azimuth error (°) |\n| --- | ---: | ---: | ---: |\n",
            stanford.len()
        );
        for (k, r) in t {
            md += &format!(
                "| {k} | {} | {:.1} | {} |
",
                r.crops,
                r.azimuth8_accuracy,
                or_dash(Some(r.azimuth_median_error_deg), 1)
            );
        }
        md += "
";
        for f in overlays.iter().filter(|f| f.starts_with("overlays/stanford_")) {
            let name = f.trim_start_matches("overlays/stanford_");
            let r = stanford
                .iter()
                .find(|r| r.fname.trim_end_matches(".jpg") == name.trim_end_matches(".jpg"));
            let caption = match r {
                Some(r) => format!(
                    "{}: true azimuth {:.0}°; No-Seg (left) {:.0}°, AM Volume (right) {:.0}°",
                    r.fname,
                    r.azimuth_deg,
                    r.found_deg.get("no_seg").copied().unwrap_or(f64::NAN),
                    r.found_deg.get("am_volume").copied().unwrap_or(f64::NAN)
                ),
                None => f.clone(),
            };
            md += &format!("![{caption}]({f})\n\n*{caption}*\n\n");
        }
    }
    // The real-photo sections go before the timing and the overlays.
    let md = markdown(&tables, &timing, images.len(), (fp, &ctx.model), &overlays, &plots)
        .replacen("## Timing", &format!("{md}## Timing"), 1);
    write_atomic(&out.join("report.md"), md.as_bytes())?;
    write_atomic(&out.join("index.html"), html(&md).as_bytes())?;
    let car = |k: &str| tables.seg_given_gt_pose.get(k).map_or(f64::NAN, |r| r.car);
    let volume_oriented =
        tables.pose_given_gt_seg.runs.get("volume").map_or(f64::NAN, |r| r.oriented_accuracy);
    let am_car = tables.joint.runs.get("am_volume").map_or(f64::NAN, |r| r.car);
    println!(
        "unary_car={:.1} unary_pairwise_car={:.1} projected_wireframe_car={:.1} shape_car={:.1} volume_car={:.1} volume_oriented={volume_oriented:.1} am_volume_car={am_car:.1} images={} seconds={:.1}",
        car("unary"),
        car("unary_pairwise"),
        car("projected_wireframe"),
        car("shape"),
        car("volume"),
        images.len(),
        start.elapsed().as_secs_f64()
    );
    eprintln!("eval: report in {}", out.join("report.md").display());
    Ok(())
}

/// The plots' Markdown, by the report section they go in.
#[derive(Default)]
struct Plots {
    /// Table 1: car I/U per image.
    seg: String,
    /// Table 4 / Fig. 6: the curves over IoU thresholds, the azimuth
    /// errors, the cells expanded.
    pose: String,
    /// Table 3: the confusion matrices of the 8 azimuth classes.
    azimuth8: String,
}

/// The colour of a Table 1 run in the plots.
fn seg_colour(run: SegRun) -> [u8; 3] {
    match run {
        SegRun::Model(pipeline::ModelKind::Unary) => [150, 150, 150],
        SegRun::Model(pipeline::ModelKind::UnaryPairwise) => [40, 160, 90],
        SegRun::ProjectedWireframe => [230, 160, 30],
        SegRun::Model(pipeline::ModelKind::Shape) => [40, 90, 220],
        SegRun::Model(pipeline::ModelKind::Volume) => [220, 40, 40],
    }
}

/// Writes the SVG plots of the synthetic experiments that ran and returns
/// their Markdown.
fn plots(out: &Path, t: &Tables, images: &[ImageRecord], views: &[ViewRecord]) -> Result<Plots> {
    let mut p = Plots::default();
    let put = |file: &str, svg: String, alt: &str| -> Result<String> {
        write_atomic(&out.join(file), svg.as_bytes())?;
        Ok(format!("![{alt}]({file})\n\n"))
    };
    let iou: Vec<Series> = SEG_RUNS
        .iter()
        .map(|&run| Series {
            name: run.key().to_string(),
            colour: seg_colour(run),
            points: images
                .iter()
                .filter_map(|r| {
                    // Images without car pixels in prediction or truth are
                    // left out (their I/U, 100 by convention, says nothing).
                    let c = r.seg.get(run.key())?;
                    (c.union[1] > 0).then(|| (r.index as f64, c.iou().car))
                })
                .collect(),
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    if !iou.is_empty() {
        let (lo, hi) = crate::plot::span(iou.iter().flat_map(|s| &s.points).map(|q| q.0));
        let axes = Axes {
            title: "Car I/U per image, given the true pose",
            x: "validation image",
            y: "car I/U (%)",
        };
        let svg = crate::plot::xy(&axes, (lo - 0.5, hi + 0.5), (0.0, 100.0), &iou, true)?;
        p.seg += &put("iou_per_image.svg", svg, "car I/U per image")?;
    }
    let pose = &t.pose_given_gt_seg;
    if pose.status.is_none() {
        for (file, curve, name) in [
            ("detection_accuracy.svg", true, "Detection accuracy"),
            ("ap.svg", false, "Average precision"),
        ] {
            let series: Vec<Series> = POSE_RUNS
                .iter()
                .filter_map(|run| {
                    let r = pose.runs.get(&run.key())?;
                    let v = if curve { &r.detection_accuracy_curve } else { &r.ap_curve };
                    let n = (v.len().max(2) - 1) as f64;
                    Some(Series {
                        name: run.key(),
                        colour: colour(run),
                        points: v.iter().enumerate().map(|(k, &y)| (k as f64 / n, y)).collect(),
                    })
                })
                .collect();
            let (title, y) = (
                format!("{name} over the IoU threshold (Fig. 6)"),
                format!("{} (%)", name.to_lowercase()),
            );
            let axes = Axes { title: &title, x: "IoU threshold", y: &y };
            let svg = crate::plot::xy(&axes, (0.0, 1.0), (0.0, 100.0), &series, false)?;
            p.pose += &put(file, svg, name)?;
        }
        let per_run = |f: &dyn Fn(&experiments::PoseRecord) -> f64| -> Vec<Series> {
            POSE_RUNS
                .iter()
                .map(|run| Series {
                    name: run.key(),
                    colour: colour(run),
                    points: images
                        .iter()
                        .filter_map(|r| Some((r.index as f64, f(r.pose.get(&run.key())?))))
                        .collect(),
                })
                .filter(|s| !s.points.is_empty())
                .collect()
        };
        let errors = per_run(&|r| r.azimuth_error_deg);
        let axes =
            Axes {
                title: "Azimuth error per run (15° bins)", x: "azimuth error (°)", y: "images"
            };
        p.pose += &put(
            "azimuth_errors.svg",
            crate::plot::histograms(&axes, &errors, 15.0, 180.0)?,
            "azimuth error histograms",
        )?;
        let axes = Axes {
            title: "Branch-and-bound cells expanded per image",
            x: "validation image",
            y: "cells expanded (log)",
        };
        p.pose += &put(
            "cells_expanded.svg",
            crate::plot::xy_log(&axes, &per_run(&|r| r.expanded as f64))?,
            "cells expanded per image",
        )?;
    }
    if !views.is_empty() {
        let panels: Vec<(String, Vec<Vec<u32>>)> = AZIMUTH8_RUNS
            .iter()
            .map(|&m| {
                let key = experiments::azimuth8_key(m);
                let mut c = vec![vec![0u32; 8]; 8];
                for v in views {
                    if let Some(&f) = v.found.get(&key) {
                        if v.label < 8 && f < 8 {
                            c[v.label][f] += 1;
                        }
                    }
                }
                (key, c)
            })
            .collect();
        p.azimuth8 += &put(
            "azimuth8_confusion.svg",
            crate::plot::confusions(
                "8-way azimuth: true class (rows) against the answer (columns)",
                &panels,
            )?,
            "8-way azimuth confusion matrices",
        )?;
    }
    Ok(p)
}

/// The kinds' `model.json` names.
fn names<'a>(kinds: impl IntoIterator<Item = &'a pipeline::ModelKind>) -> Vec<&'static str> {
    kinds.into_iter().map(|k| k.name()).collect()
}

/// `searches`, narrowed to the kinds the model's mixture is for
/// (`mixture_kinds`) when it names them.
fn searches_of(searches: &str, model: &ModelSummary) -> String {
    match &model.mixture_kinds {
        None => searches.to_string(),
        Some(kinds) if kinds.is_empty() => format!("none of {searches}"),
        Some(kinds) => format!(
            "the {} runs among {searches}, the others searching the model's own wireframe,",
            names(kinds).join(" and ")
        ),
    }
}

/// What a model's mixture means for `searches`, or nothing.
fn mixture_words(searches: &str, names: &[String], how: Option<MixtureArg>) -> String {
    if names.is_empty() {
        return String::new();
    }
    let ranked = match how {
        None | Some(MixtureArg::Joint) => {
            "one branch and bound over (model, pose) with each model's budget"
        }
        Some(MixtureArg::PerModel) => {
            "a search per model with its budget, the answer of best exact score kept"
        }
    };
    format!(
        "; {searches} run over a mixture of 3-D car models ({} of them: {}), {ranked}",
        names.len(),
        code_list(names, ", ")
    )
}

/// Names in backquotes, joined by `sep`.
fn code_list(names: &[String], sep: &str) -> String {
    names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(sep)
}

/// The words for the search options a run was given beyond the leaf value
/// and the budget (`--refine`, `--centre-bounds`, `--dive-every`).
fn search_options(fp: &Settings) -> String {
    let mut words = String::new();
    if fp.refine {
        words += ", run once per 45° azimuth sector, the best answer by exact score after a local refinement kept";
    }
    if fp.centre_bounds {
        words += ", exact-leaf searches bounding cells over their leaves' centres";
    }
    if let Some(n) = fp.dive_every {
        words += &format!(", diving to a leaf every {n} expansions");
    }
    match fp.volume_hull {
        Some(crate::eval::HullArg::Convex) => {
            words += ", the projected volume the convex hull of the model's points";
        }
        Some(crate::eval::HullArg::Alpha) => {
            words += ", the projected volume the paper's alpha shape";
        }
        None => {}
    }
    words
}
