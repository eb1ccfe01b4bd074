//! Trains the appearance unaries on synthetic scenes and evaluates the
//! Unary and Unary+Pairwise segmentations on the validation scenes (the
//! first rows of the paper's Table 1, on our data).
//!
//! `cargo run --release -p pipeline --example unaries -- [--train N] [--val M] [--rounds R] [--out DIR]`
//!
//! With `--out`, writes three panels (image | P(car) | segmentation with the
//! true outline in red) as `DIR/unaries_K.jpg` and `.png`.
//!
//! The unaries (superpixels included in the training time) are trained on
//! the first four fifths of the training scenes; the pairwise weight is
//! chosen on the last fifth (grid, best car I/U), never on the validation
//! scenes. Prints last
//! `unary_car_iou=… unary_pairwise_car_iou=… train_seconds=… features_ms=…`.

#![allow(clippy::print_stdout)]

use std::process::ExitCode;
use std::time::Instant;

use appearance::UnaryParams;
use pipeline::metrics::IouCounts;
use pipeline::{segment_given_pose, train_unaries, Frame, FrameParams, Weights};
use rayon::prelude::*;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The unaries trained and measured on synthetic scenes.
#[derive(clap::Parser)]
struct Args {
    /// Training scenes.
    #[arg(long, default_value_t = 60)]
    train: usize,
    /// Validation scenes.
    #[arg(long, default_value_t = 30)]
    val: usize,
    /// Boosting rounds.
    #[arg(long, default_value_t = 200)]
    rounds: usize,
    /// A folder for example panels (image | P(car) | Unary+Pairwise).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = clap::Parser::parse();
    let (n_train, n_val, rounds) = (args.train, args.val, args.rounds);
    let fp = FrameParams::default();
    let t = Instant::now();
    let (train, val) = synth::split(n_train, n_val, &synth::SceneParams::default())?;
    eprintln!(
        "rendered {} + {} scenes in {:.1} s",
        train.len(),
        val.len(),
        t.elapsed().as_secs_f64()
    );
    // The last fifth of the training scenes is kept from the unaries to
    // choose the pairwise weight on out-of-sample unaries.
    let n_fit = (train.len() * 4).div_ceil(5).max(1);
    let imgs: Vec<&image::RgbImage> = train[..n_fit].iter().map(|s| &s.image).collect();
    let masks: Vec<&[bool]> = train[..n_fit].iter().map(|s| s.mask.as_slice()).collect();
    let t = Instant::now();
    let (model, info) = train_unaries(
        &imgs,
        &masks,
        None,
        &fp,
        &UnaryParams { rounds, ..UnaryParams::default() },
        || {},
    )?;
    let train_seconds = t.elapsed().as_secs_f64();
    eprintln!("unary model: {info:?}");
    // Frames of both splits.
    let frames = |scenes: &[synth::Scene]| -> Result<Vec<Frame>, pipeline::Error> {
        scenes.par_iter().map(|s| Frame::new(s.image.clone(), &model, &fp)).collect()
    };
    let tune = &train[n_fit..];
    let (ftune, fval) = (frames(tune)?, frames(&val)?);
    let evaluate = |frames: &[Frame],
                    scenes: &[synth::Scene],
                    w: &Weights|
     -> Result<IouCounts, pipeline::Error> {
        let mut c = IouCounts::default();
        for (f, s) in frames.iter().zip(scenes) {
            let (x, _) = segment_given_pose(f, None, w, None)?;
            c.add(&f.paint(&x)?, &s.mask, None);
        }
        Ok(c)
    };
    let unary = Weights::paper([1.0, 0.0, 0.0, 0.0, 0.0]);
    let mut best = (f64::NEG_INFINITY, 0.0);
    for w2 in [0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0] {
        let car = evaluate(&ftune, tune, &Weights::paper([1.0, w2, 0.0, 0.0, 0.0]))?.iou().car;
        eprintln!("  w2 = {w2}: tuning car I/U {car:.1}");
        if car > best.0 {
            best = (car, w2);
        }
    }
    let u = evaluate(&fval, &val, &unary)?.iou();
    let up = evaluate(&fval, &val, &Weights::paper([1.0, best.1, 0.0, 0.0, 0.0]))?.iou();
    // Example panels: image | P(car) heat map | Unary+Pairwise segmentation.
    if let Some(dir) = args.out {
        std::fs::create_dir_all(&dir)?;
        for (k, (f, s)) in fval.iter().zip(&val).take(3).enumerate() {
            let p = model.predict(&f.image, &f.segmentation, &f.graph)?;
            let (x, _) =
                segment_given_pose(f, None, &Weights::paper([1.0, best.1, 0.0, 0.0, 0.0]), None)?;
            let heat = f.segmentation.paint(&p)?;
            let mask = f.paint(&x)?;
            let (w, h) = f.image.dimensions();
            let panel = image::RgbImage::from_fn(3 * w, h, |px, py| {
                let (c, x0) = (px / w, px % w);
                let i = (py * w + x0) as usize;
                let o = f.image.get_pixel(x0, py).0;
                match c {
                    0 => image::Rgb(o),
                    1 => {
                        let v = heat[i];
                        image::Rgb([
                            (255.0 * v) as u8,
                            (255.0 * (1.0 - (2.0 * v - 1.0).abs())) as u8 / 2,
                            (255.0 * (1.0 - v)) as u8,
                        ])
                    }
                    _ => {
                        // Our mask tinted green, the truth's outline red.
                        let edge = s.mask[i]
                            && (x0 == 0
                                || !s.mask[i - 1]
                                || x0 + 1 == w
                                || !s.mask[i + 1]
                                || py == 0
                                || !s.mask[i - w as usize]
                                || py + 1 == h
                                || !s.mask[i + w as usize]);
                        if edge {
                            image::Rgb([255, 0, 0])
                        } else if mask[i] {
                            image::Rgb([o[0] / 2, o[1] / 2 + 127, o[2] / 2])
                        } else {
                            image::Rgb([o[0] / 2, o[1] / 2, o[2] / 2])
                        }
                    }
                }
            });
            let path = dir.join(format!("unaries_{k}.jpg"));
            let mut bytes = Vec::new();
            panel.write_with_encoder(image::codecs::jpeg::JpegEncoder::new_with_quality(
                &mut bytes, 80,
            ))?;
            std::fs::write(&path, bytes)?;
            panel.save(dir.join(format!("unaries_{k}.png")))?;
            eprintln!("wrote {}", path.display());
        }
    }
    let mut ms: Vec<f64> = fval.iter().map(|f| 1000.0 * f.timings.unaries).collect();
    ms.sort_by(f64::total_cmp);
    let median = ms.get(ms.len() / 2).copied().unwrap_or(0.0);
    println!("val (n = {}): unary bg {:.1} car {:.1} mean {:.1}", val.len(), u.bg, u.car, u.mean);
    println!(
        "val (n = {}): unary+pairwise (w2 = {}) bg {:.1} car {:.1} mean {:.1}",
        val.len(),
        best.1,
        up.bg,
        up.car,
        up.mean
    );
    println!(
        "unary_car_iou={:.1} unary_pairwise_car_iou={:.1} train_seconds={train_seconds:.1} features_ms={median:.1}",
        u.car, up.car
    );
    Ok(())
}
