//! Which unary features matter on IG02, by leaving each group out: the
//! unaries are trained on IG02's training split with one feature group held
//! at 0 ([`pipeline::appearance::UnaryParams::without`]) and scored on the
//! validation split, as the unaries alone (no pairwise or top-down term):
//! the pooled car I/U of the superpixels with `P(car) ≥ ½`, and at the
//! best threshold on the validation photos themselves (an upper figure
//! that does not depend on the calibration).
//!
//! `cargo run --release -p experiments --example unary_ablation -- IG02_DIR [--rounds 500] [--rings 3] [--groups all,colour,texture,gradient,place]`
//! prints one line per run and last `name=unary_ablation value=<full model's I/U at ½> seconds=…`.

#![allow(clippy::print_stdout)]

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use datasets::ig02::{Ig02Image, Ig02Root, ImageInfo};
use pipeline::appearance::{FeatureGroup, UnaryParams};
use pipeline::{Frame, FrameParams};

#[derive(Parser)]
struct Args {
    /// The IG02 folder.
    root: PathBuf,
    #[arg(long, default_value_t = 500)]
    rounds: usize,
    #[arg(long, default_value_t = 3)]
    rings: usize,
    /// The runs: `all` (nothing left out) and the groups to leave out.
    #[arg(long, value_delimiter = ',', default_value = "all,colour,texture,gradient,place")]
    groups: Vec<String>,
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn load(
    root: &Ig02Root,
    info: &BTreeMap<String, ImageInfo>,
    list: &str,
) -> Result<Vec<Ig02Image>, Box<dyn std::error::Error>> {
    let ids = root.split(list)?;
    ids.iter().map(|id| Ok(root.load(id, info.get(id))?)).collect()
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let start = Instant::now();
    let root = Ig02Root::new(&args.root);
    let info = root.info()?;
    let train = load(&root, &info, "cars_train.txt")?;
    let val = load(&root, &info, "cars_val.txt")?;
    let fp = FrameParams::default();
    let mut first = None;
    for g in &args.groups {
        let without = match g.as_str() {
            "all" => vec![],
            "colour" => vec![FeatureGroup::Colour],
            "texture" => vec![FeatureGroup::Texture],
            "gradient" => vec![FeatureGroup::Gradient],
            "place" => vec![FeatureGroup::Place],
            other => return Err(format!("--groups: unknown group {other:?}").into()),
        };
        let t = Instant::now();
        let imgs: Vec<&image::RgbImage> = train.iter().map(|i| &i.image).collect();
        let masks: Vec<&[bool]> = train.iter().map(|i| i.car.as_slice()).collect();
        let voids: Vec<&[bool]> = train.iter().map(|i| i.void.as_slice()).collect();
        let params = UnaryParams {
            rounds: args.rounds,
            context_rings: args.rings,
            without,
            ..Default::default()
        };
        let (unary, _) = pipeline::train_unaries(&imgs, &masks, Some(&voids), &fp, &params, || {})?;
        // (log-odds, known car pixels, known pixels) per validation superpixel.
        let mut sp: Vec<(f64, f64, f64)> = Vec::new();
        for im in &val {
            let frame = Frame::new(im.image.clone(), &unary, &fp)?;
            let known_car: Vec<bool> =
                im.car.iter().zip(&im.void).map(|(&c, &v)| c && !v).collect();
            let car = frame.segmentation.counts_in_mask(&known_car)?;
            let void = frame.segmentation.counts_in_mask(&im.void)?;
            for (((u, &a), &c), &v) in
                frame.unaries.iter().zip(&frame.graph.area).zip(&car).zip(&void)
            {
                let n = f64::from(a.max(1));
                sp.push((u[0] / n - u[1] / n, f64::from(c), f64::from(a - v.min(a))));
            }
        }
        let total: f64 = sp.iter().map(|s| s.1).sum();
        let iou = |keep: &dyn Fn(f64) -> bool| {
            let (mut tp, mut fp_px) = (0.0, 0.0);
            for s in &sp {
                if keep(s.0) {
                    tp += s.1;
                    fp_px += s.2 - s.1;
                }
            }
            100.0 * tp / (total + fp_px).max(1.0)
        };
        let half = iou(&|l| l >= 0.0);
        sp.sort_by(|a, b| b.0.total_cmp(&a.0));
        let (mut tp, mut fp_px, mut best) = (0.0, 0.0, 0.0f64);
        for s in &sp {
            tp += s.1;
            fp_px += s.2 - s.1;
            best = best.max(100.0 * tp / (total + fp_px).max(1.0));
        }
        println!(
            "run={g} unary_car_iou_at_half={half:.1} best_threshold_iou={best:.1} seconds={:.0}",
            t.elapsed().as_secs_f64()
        );
        first.get_or_insert(half);
    }
    println!(
        "name=unary_ablation value={:.1} seconds={:.1}",
        first.unwrap_or(f64::NAN),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
