//! Reads every file of the real-photo folder (KITTI, IG02,
//! Stanford-Cars-3D, laid out as `../shared/data/real/README.md` says) with
//! this crate's readers and checks what it finds against the counts that
//! README gives. CI runs it when the folder is there.
//!
//! `cargo run --release -p datasets --example real_counts -- ROOT` prints
//! one line per set and last `ig02_train=… ig02_val=… kitti_frames=… kitti_cars=… stanford_crops=… seconds=…`;
//! it exits non-zero on a reader error or a count that differs.

#![allow(clippy::print_stdout)]

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use datasets::ig02::Ig02Root;
use datasets::kitti::{KittiRoot, ObjectType};
use datasets::stanford3d::Stanford3dRoot;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The upper median.
fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The overlap of two boxes `[x0, y0, x1, y1]` (continuous coordinates).
fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let area = |r: [f64; 4]| (r[2] - r[0]) * (r[3] - r[1]);
    let i = iw * ih;
    i / (area(a) + area(b) - i)
}

/// The extent `[x0, y0, x1, y1]` of image points.
fn extent(p: &[[f64; 2]]) -> [f64; 4] {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for q in p {
        b = [b[0].min(q[0]), b[1].min(q[1]), b[2].max(q[0]), b[3].max(q[1])];
    }
    b
}

fn check(what: &str, got: usize, want: usize, problems: &mut Vec<String>) {
    if got != want {
        problems.push(format!("{what}: {got}, the README says {want}"));
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let root: PathBuf =
        std::env::args().nth(1).ok_or("usage: real_counts ROOT (e.g. ../shared/data/real)")?.into();
    if !root.is_dir() {
        return Err(format!("{}: no such folder", root.display()).into());
    }
    let start = Instant::now();
    let mut problems = Vec::new();

    // IG02: every listed image with its masks.
    let ig = Ig02Root::new(&root.join("ig02"));
    let info = ig.info()?;
    let mut ig_counts = Vec::new();
    for (list, images, masks) in [("cars_train.txt", 197, 423), ("cars_val.txt", 40, 45)] {
        let ids = ig.split(list)?;
        let (mut cars, mut car_px, mut void_px) = (0, 0usize, 0usize);
        for id in &ids {
            let img = ig.load(id, info.get(id))?;
            cars += img.cars.len();
            car_px += img.car.iter().filter(|&&c| c).count();
            void_px += img.void.iter().filter(|&&c| c).count();
        }
        println!(
            "ig02 {list}: {} images, {cars} car masks, {car_px} car pixels, {void_px} void pixels",
            ids.len()
        );
        check(&format!("ig02 {list} images"), ids.len(), images, &mut problems);
        check(&format!("ig02 {list} car masks"), cars, masks, &mut problems);
        ig_counts.push(ids.len());
    }

    // KITTI: every frame's image, labels and calibration.
    let kitti = KittiRoot::under(&root.join("kitti"));
    let ids = kitti.ids()?;
    let mut by_type: BTreeMap<&str, usize> = BTreeMap::new();
    let mut by_difficulty: BTreeMap<String, usize> = BTreeMap::new();
    // The conversion to the paper's pose, on the unoccluded, untruncated
    // cars: corner error between P2's projection of the 3-D box and ours
    // at the converted pose (as a fraction of the box diagonal), the IoU of
    // the projected 3-D box's extent with the 2-D label box, and |α − a|.
    let (mut corner_frac, mut iou_ours, mut iou_p2, mut alpha_err) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    // The same through a virtual camera turned towards each car: the worst
    // corner's error in pixels.
    let mut turned_px: Vec<f64> = Vec::new();
    for id in &ids {
        let f = kitti.frame(id)?;
        let (w, h) = f.image.dimensions();
        let cam = f.calibration.camera(2, w, h)?;
        for o in &f.objects {
            *by_type.entry(o.kind.name()).or_default() += 1;
            if o.kind != ObjectType::Car {
                continue;
            }
            let d = o.difficulty().map_or("none".to_string(), |d| format!("{d:?}"));
            *by_difficulty.entry(d).or_default() += 1;
            if o.occluded != 0 || o.truncated > 0.0 {
                continue;
            }
            let pose = o.pose(&f.calibration, 2);
            let theirs: Vec<[f64; 2]> =
                o.corners().iter().filter_map(|&c| f.calibration.project(2, c)).collect();
            let ours: Vec<[f64; 2]> = o
                .model_corners()
                .iter()
                .filter_map(|&m| cam.project(m, &pose).map(|p| [p.x, p.y]))
                .collect();
            if theirs.len() != 8 || ours.len() != 8 {
                continue;
            }
            let (bt, bo) = (extent(&theirs), extent(&ours));
            let diag = (bt[2] - bt[0]).hypot(bt[3] - bt[1]);
            let worst = theirs
                .iter()
                .zip(&ours)
                .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                .fold(0.0, f64::max);
            corner_frac.push(worst / diag);
            let (view, vpose) = o.turned_view(&f.calibration, 2, w, h)?;
            let worst_turned = o
                .corners()
                .iter()
                .zip(o.model_corners())
                .filter_map(|(&c, m)| {
                    let a = f.calibration.project(2, c)?;
                    let b = view.to_real(view.view().project(m, &vpose)?)?;
                    Some((a[0] - b.x).hypot(a[1] - b.y))
                })
                .fold(0.0, f64::max);
            turned_px.push(worst_turned);
            iou_ours.push(iou(bo, o.bbox));
            iou_p2.push(iou(bt, o.bbox));
            let da = (pose.azimuth - o.alpha).rem_euclid(std::f64::consts::TAU);
            alpha_err.push(da.min(std::f64::consts::TAU - da).to_degrees());
        }
    }
    println!(
        "kitti: {} frames, objects {by_type:?}, cars by difficulty {by_difficulty:?}",
        ids.len()
    );
    println!(
        "kitti pose conversion on {} unoccluded untruncated cars: worst-corner error / box diagonal median {:.3} max {:.3}; \
         IoU of the projected 3-D box with the 2-D label box: ours median {:.3}, P2's median {:.3}; |alpha - azimuth| median {:.2} max {:.2} deg",
        corner_frac.len(),
        median(&corner_frac),
        corner_frac.iter().copied().fold(0.0, f64::max),
        median(&iou_ours),
        median(&iou_p2),
        median(&alpha_err),
        alpha_err.iter().copied().fold(0.0, f64::max)
    );
    println!(
        "kitti pose conversion through a view turned towards each car: worst-corner error max {:.2e} px",
        turned_px.iter().copied().fold(0.0, f64::max)
    );
    if turned_px.iter().any(|&e| e > 1e-3) {
        problems.push("kitti: a turned view's corner off by more than 1e-3 px".to_string());
    }
    check("kitti frames", ids.len(), 40, &mut problems);
    for (t, n) in [
        ("Car", 108),
        ("Van", 11),
        ("Truck", 7),
        ("Pedestrian", 13),
        ("Cyclist", 6),
        ("Tram", 2),
        ("Misc", 2),
        ("DontCare", 117),
    ] {
        check(&format!("kitti {t}"), by_type.get(t).copied().unwrap_or(0), n, &mut problems);
    }

    // Stanford-Cars-3D: every crop has a pose and a devkit box, and decodes.
    let st = Stanford3dRoot::new(&root.join("stanford-cars-3d"));
    let poses = st.poses()?;
    let boxes = st.devkit()?;
    let crops = st.crops()?;
    for c in &crops {
        if !poses.contains_key(c) {
            problems.push(format!("stanford-cars-3d {c}: no pose"));
        }
        if !boxes.contains_key(c) {
            problems.push(format!("stanford-cars-3d {c}: no devkit box"));
        }
        let path = st.crop_path(c);
        image::open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    println!(
        "stanford-cars-3d: {} crops, {} poses, {} devkit boxes",
        crops.len(),
        poses.len(),
        boxes.len()
    );
    check("stanford-cars-3d crops", crops.len(), 480, &mut problems);

    if !problems.is_empty() {
        return Err(problems.join("; ").into());
    }
    println!(
        "ig02_train={} ig02_val={} kitti_frames={} kitti_cars={} stanford_crops={} seconds={:.2}",
        ig_counts[0],
        ig_counts[1],
        ids.len(),
        by_type.get("Car").copied().unwrap_or(0),
        crops.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
