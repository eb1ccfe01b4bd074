//! Pose given the true segmentation on synthetic scenes of the mean sedan
//! (the model's own car, so the pose is exactly recoverable): prints the
//! found and the true pose, the cells expanded and the time.
//!
//! `cargo run --release -p pipeline --example pose_given_mask -- [--scenes N] [--seed S] [--max-expansions K] [--exact-leaves | --pooled] [--paper-volume] [--explain] [--box] [--fine K] [--profile] [--sectors] [--body sedan|hatchback|wagon|suv] [--width W --height H] [--w3 A --w4 B --w5 C]`
//! prints last `azimuth_err_deg=… depth_err_m=… expanded=… seconds=…` (medians).

#![allow(clippy::print_stdout)]

use std::process::ExitCode;
use std::time::Instant;

use appearance::{TrainingImage, UnaryModel, UnaryParams};
use geometry::PoseSpace;
use hog3d::{ExtractParams, Wireframe};
use pipeline::{
    best_pose, superpixels, CarModel3d, Frame, FrameParams, PoseObjective, PoseParams, Weights,
};
use synth::{CarParams, SceneOverrides, SceneParams};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Pose given the true mask on synthetic scenes of a mean car.
#[derive(clap::Parser)]
struct Args {
    /// Scenes.
    #[arg(long, default_value_t = 5)]
    scenes: usize,
    /// The first scene's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The search's cell budget.
    #[arg(long, default_value_t = 200_000)]
    max_expansions: u64,
    /// Leaves are worth their exact score.
    #[arg(long, conflicts_with = "pooled")]
    exact_leaves: bool,
    /// Leaves are worth their pooled value.
    #[arg(long)]
    pooled: bool,
    /// The paper's volume bound instead of the certified one.
    #[arg(long)]
    paper_volume: bool,
    /// Explain the answer's score term by term.
    #[arg(long)]
    explain: bool,
    /// Search inside the mask's box prior.
    #[arg(long = "box")]
    in_box: bool,
    /// Finer leaves: halve the resolution this many times.
    #[arg(long, default_value_t = 0)]
    fine: i32,
    /// Profile the score along the azimuth at the true pose.
    #[arg(long)]
    profile: bool,
    /// Search each 45° azimuth sector.
    #[arg(long)]
    sectors: bool,
    /// The mean car of this body type (`synth::BodyType::ALL`'s names).
    #[arg(long, default_value = "sedan", value_parser = body_type)]
    body: synth::BodyType,
    /// Image width (default: the scenes').
    #[arg(long)]
    width: Option<u32>,
    /// Image height (default: the scenes').
    #[arg(long)]
    height: Option<u32>,
    /// The shape bound's inset (pixels).
    #[arg(long, default_value_t = 0.0)]
    inset: f64,
    /// Weight of the shape term.
    #[arg(long, default_value_t = 1.0)]
    w3: f64,
    /// Weight of the inside-volume term.
    #[arg(long, default_value_t = 4.0)]
    w4: f64,
    /// Weight of the outside-volume term.
    #[arg(long, default_value_t = 4.0)]
    w5: f64,
}

/// A body type by its name.
fn body_type(name: &str) -> Result<synth::BodyType, String> {
    synth::BodyType::ALL.into_iter().find(|b| b.name() == name).ok_or_else(|| {
        let names: Vec<&str> = synth::BodyType::ALL.iter().map(|b| b.name()).collect();
        format!("unknown body type (one of {})", names.join(", "))
    })
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = clap::Parser::parse();
    let (n, seed) = (args.scenes, args.seed);
    let body = args.body;
    let car = CarParams::mean(body).build()?;
    let wf = Wireframe::from_mesh(&car.mesh, &ExtractParams::default())?;
    let d = SceneParams::default();
    let params = SceneParams {
        width: args.width.unwrap_or(d.width),
        height: args.height.unwrap_or(d.height),
        occluder_probability: 0.0,
        truncation_probability: 0.0,
        ..SceneParams::default()
    };
    let fixed = SceneOverrides {
        car: Some((car.clone(), Some(CarParams::mean(body)))),
        ..SceneOverrides::default()
    };
    let scenes: Vec<_> = (0..n as u64)
        .map(|k| synth::render_scene_with(&params, seed + k, &fixed))
        .collect::<Result<_, _>>()?;
    // A throw-away unary model (the pose search does not use the unaries).
    let fp = FrameParams::default();
    let (seg, graph) = superpixels(&scenes[0].image, &fp)?;
    let t = TrainingImage {
        image: &scenes[0].image,
        segmentation: &seg,
        graph: &graph,
        mask: &scenes[0].mask,
        void: None,
    };
    let (unary, _) = UnaryModel::train(
        &[t],
        &UnaryParams { rounds: 5, holdout_fraction: 0.0, ..UnaryParams::default() },
    )?;
    let camera = params.camera()?;
    let mut model = CarModel3d::new(&wf, camera, 8, volume_bounds::AlphaParams::default())?;
    model.shape = model.shape.with_inset(args.inset)?;
    // `--fine K`: leaves 2^K times finer in azimuth, u and v.
    let space = {
        let d = PoseSpace::default();
        let k = args.fine;
        let mut res = d.resolution();
        for i in [0usize, 4, 5] {
            res[i] /= 2f64.powi(k);
        }
        PoseSpace::new(d.root(), res)?
    };
    let (mut az, mut dp, mut ex, mut secs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for s in &scenes {
        let frame = Frame::new(s.image.clone(), &unary, &fp)?;
        let labels = frame.majority(&frame.pixel_mask(s.mask.clone())?)?;
        let w = Weights::paper([0.0, 0.0, args.w3, args.w4, args.w5]);
        let leaf_value = if args.exact_leaves {
            pipeline::LeafValue::CentreScore
        } else if args.pooled {
            pipeline::LeafValue::PooledShape
        } else {
            pipeline::LeafValue::Bound
        };
        let pp = PoseParams {
            max_expansions: Some(args.max_expansions),
            leaf_value,
            paper_volume_bound: args.paper_volume,
            ..PoseParams::default()
        };
        let obj = PoseObjective::new(&frame, &model, &w, Some(&labels), &pp)?;
        let t = Instant::now();
        let restrict = if args.in_box {
            let b = s.bbox.ok_or("scene without a box")?.map(f64::from);
            Some(pipeline::box_prior(&model, &space, b, &pipeline::BoxPriorParams::default())?)
        } else {
            None
        };
        let (pose, score, info) = if args.sectors {
            let (p, s, e) = pipeline::best_pose_by_sectors(
                &obj,
                &space,
                &pp,
                restrict,
                &pipeline::RefineParams::default(),
            )?;
            let (_, _, mut info) = best_pose(
                &obj,
                &space,
                &PoseParams { max_expansions: Some(1), ..pp.clone() },
                restrict,
                None,
            )?;
            info.expanded = e;
            (p, s, info)
        } else {
            best_pose(&obj, &space, &pp, restrict, None)?
        };
        let dt = t.elapsed().as_secs_f64();
        let truth = obj.score(&s.pose)?;
        let da = geometry::Pose::wrap_angle(pose.azimuth - s.pose.azimuth).to_degrees().abs();
        println!(
            "seed {}: found a {:.1}° b {:.2} d {:.2} u {:.1}° v {:.1}° (score {score:.4}); true a {:.1}° b {:.2} d {:.2} u {:.1}° v {:.1}° (score {truth:.4}); {} expanded, {:?}, {dt:.2} s",
            s.seed,
            pose.azimuth.to_degrees(),
            pose.elevation,
            pose.depth,
            pose.u.to_degrees(),
            pose.v.to_degrees(),
            s.pose.azimuth.to_degrees(),
            s.pose.elevation,
            s.pose.depth,
            s.pose.u.to_degrees(),
            s.pose.v.to_degrees(),
            info.expanded,
            info.stop
        );
        if args.profile {
            // The shape term over the azimuth, the other parameters true.
            let ws = Weights { shape: 1.0, ..Weights::default() };
            let o = PoseObjective::new(&frame, &model, &ws, Some(&labels), &pp)?;
            let mut line = String::new();
            let mut best = (f64::NEG_INFINITY, 0.0);
            for k in 0..72 {
                let a = s.pose.azimuth + (k as f64 * 5.0).to_radians();
                let v = o.score(&geometry::Pose { azimuth: a, ..s.pose })?;
                if v > best.0 {
                    best = (v, k as f64 * 5.0);
                }
                if k % 6 == 0 {
                    line += &format!(" {:+}°:{v:.3}", k * 5);
                }
            }
            println!("  shape over azimuth offset from the truth:{line}; best at +{:.0}°", best.1);
        }
        if args.explain {
            // The bound and exact score of the found leaf and of the true
            // pose's leaf, per term.
            let found_leaf = space.leaf_containing(&pose).ok_or("found pose off the grid")?;
            let true_leaf = space.leaf_containing(&s.pose).ok_or("true pose off the grid")?;
            let parts = [
                ("shape", Weights { shape: w.shape, ..Weights::default() }),
                ("inside", Weights { volume_in: w.volume_in, ..Weights::default() }),
                ("outside", Weights { volume_out: w.volume_out, ..Weights::default() }),
            ];
            for (name, wk) in parts {
                let o = PoseObjective::new(&frame, &model, &wk, Some(&labels), &pp)?;
                println!(
                    "  {name:8} found leaf: bound {:.4} centre {:.4} found {:.4} | true leaf: bound {:.4} centre {:.4} truth {:.4}",
                    o.leaf_value(&found_leaf)?,
                    o.score(&found_leaf.centre())?,
                    o.score(&pose)?,
                    o.leaf_value(&true_leaf)?,
                    o.score(&true_leaf.centre())?,
                    o.score(&s.pose)?,
                );
            }
        }
        az.push(da);
        dp.push((pose.depth - s.pose.depth).abs());
        ex.push(info.expanded as f64);
        secs.push(dt);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "azimuth_err_deg={:.1} depth_err_m={:.2} expanded={:.0} seconds={:.2}",
        med(&mut az),
        med(&mut dp),
        med(&mut ex),
        med(&mut secs)
    );
    Ok(())
}
