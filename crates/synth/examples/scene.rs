//! Renders the scene of a seed and writes its image and masks.
//!
//! `cargo run --release -p synth --example scene -- SEED [--out DIR]`
//! writes `DIR/scene_SEED.png`, `mask_SEED.png` (0/255) and prints last
//! `car_pixels=… azimuth_deg=… depth_m=… truncated=… occluded=… seconds=…`.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use image::GrayImage;

/// One synthetic scene, rendered.
#[derive(clap::Parser)]
struct Args {
    /// The scene's seed.
    #[arg(default_value_t = 1)]
    seed: u64,
    /// The folder to write into.
    #[arg(long, default_value = ".")]
    out: PathBuf,
}

fn main() -> ExitCode {
    let Args { seed, out } = clap::Parser::parse();
    let params = synth::SceneParams::default();
    let t = Instant::now();
    let scene = match synth::render_scene(&params, seed) {
        Ok(s) => s,
        Err(e) => return fail(&e.to_string()),
    };
    let seconds = t.elapsed().as_secs_f64();
    let (w, h) = scene.image.dimensions();
    let mask = GrayImage::from_fn(w, h, |x, y| {
        image::Luma([if scene.mask[(y * w + x) as usize] { 255 } else { 0 }])
    });
    for (name, r) in [
        (format!("scene_{seed}.png"), scene.image.save(out.join(format!("scene_{seed}.png")))),
        (format!("mask_{seed}.png"), mask.save(out.join(format!("mask_{seed}.png")))),
    ] {
        if let Err(e) = r {
            return fail(&format!("{}: {e}", out.join(name).display()));
        }
    }
    println!(
        "car_pixels={} azimuth_deg={:.1} depth_m={:.2} truncated={} occluded={} seconds={seconds:.4}",
        scene.car_pixels(),
        scene.pose.azimuth.to_degrees(),
        scene.pose.depth,
        scene.truncated,
        scene.occluded
    );
    ExitCode::SUCCESS
}

fn fail(msg: &str) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::FAILURE
}
