//! Draws the committed model's wireframe on Stanford-Cars-3D crops at the
//! annotation's pose converted to the paper's convention
//! (`CarPose3d::paper_azimuth`), the depth chosen so that the model's box
//! spans the crop: a picture to check the conversion by eye.
//!
//! `cargo run --release -p experiments --example stanford_views -- ROOT OUT.png [FNAME…]`
//! prints last `crops=… seconds=…`.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use datasets::stanford3d::Stanford3dRoot;
use geometry::{Camera, Pose};
use pipeline::overlay::{draw_pixels, side_by_side, wireframe_pixels, YELLOW};
use pipeline::{model_box, CarModel3d, FrameParams, Model, MODEL_FILES};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [root, out, names @ ..] = args.as_slice() else {
        return Err("usage: stanford_views ROOT OUT.png [FNAME…]".into());
    };
    let start = Instant::now();
    let names: Vec<String> = if names.is_empty() {
        ["00004.jpg", "00014.jpg", "00002.jpg", "00001.jpg"].map(String::from).to_vec()
    } else {
        names.to_vec()
    };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/default");
    let read = |f: &str| std::fs::read_to_string(dir.join(f));
    let [m, w, u, _] = MODEL_FILES;
    let (model, _): (Model, _) = Model::from_files(&read(m)?, &read(w)?, &read(u)?, None)?;
    let st = Stanford3dRoot::new(&PathBuf::from(root));
    let poses = st.poses()?;
    let mut panels = Vec::new();
    for n in &names {
        let img = image::open(st.crop_path(n))?.to_rgb8();
        let h = 200u32;
        let w = (img.width() * h / img.height()).max(16);
        let mut img = image::imageops::resize(&img, w, h, image::imageops::FilterType::Triangle);
        let cam = Camera::new(w, h)?;
        let cm = CarModel3d::for_frames(&model.wireframe, cam, &FrameParams::default())?;
        let truth = poses.get(n).ok_or_else(|| format!("{n}: no pose"))?;
        let phi = truth.elevation;
        // The depth whose model box is as wide as the crop, by bisection
        // on the box width (it shrinks with depth).
        let pose_at = |d: f64| Pose {
            azimuth: truth.paper_azimuth(),
            elevation: d * phi.tan(),
            tilt: 0.0,
            depth: d,
            u: 0.0,
            v: 0.0,
        };
        let width = |d: f64| model_box(&cm, &pose_at(d)).map_or(0.0, |b| b[2] - b[0]);
        let (mut lo, mut hi) = (1.0, 80.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if width(mid) > f64::from(w) * 0.95 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mut pose = pose_at(0.5 * (lo + hi));
        // Centre the model's box on the crop.
        if let Some(b) = model_box(&cm, &pose) {
            let f = cam.focal();
            let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
            pose.u = ((f64::from(w) / 2.0 - cx) / f.x).atan();
            pose.v = ((f64::from(h) / 2.0 - cy) / f.y).atan();
        }
        draw_pixels(&mut img, &wireframe_pixels(&cm, &pose, w, h), YELLOW);
        println!(
            "{n}: annotation azimuth {:.1}°, ours {:.1}°",
            truth.azimuth.to_degrees(),
            truth.paper_azimuth().to_degrees()
        );
        panels.push(img);
    }
    side_by_side(&panels)?.save(out)?;
    println!("crops={} seconds={:.2}", panels.len(), start.elapsed().as_secs_f64());
    Ok(())
}
