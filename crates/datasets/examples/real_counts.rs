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
    for id in &ids {
        let f = kitti.frame(id)?;
        for o in &f.objects {
            *by_type.entry(o.kind.name()).or_default() += 1;
            if o.kind == ObjectType::Car {
                let d = o.difficulty().map_or("none".to_string(), |d| format!("{d:?}"));
                *by_difficulty.entry(d).or_default() += 1;
            }
        }
    }
    println!(
        "kitti: {} frames, objects {by_type:?}, cars by difficulty {by_difficulty:?}",
        ids.len()
    );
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
