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

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |name: &str, d: u64| -> u64 {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let get_f = |name: &str, d: f64| -> f64 {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let (n, seed) = (get("--scenes", 5) as usize, get("--seed", 1));
    // `--body NAME`: the mean car of another body type (sedan by default).
    let body = match args.iter().position(|a| a == "--body").and_then(|i| args.get(i + 1)) {
        None => synth::BodyType::Sedan,
        Some(name) => *synth::BodyType::ALL
            .iter()
            .find(|b| b.name() == name)
            .ok_or_else(|| format!("unknown body type {name:?}"))?,
    };
    let car = CarParams::mean(body).build()?;
    let wf = Wireframe::from_mesh(&car.mesh, &ExtractParams::default())?;
    let d = SceneParams::default();
    let params = SceneParams {
        width: get("--width", u64::from(d.width)) as u32,
        height: get("--height", u64::from(d.height)) as u32,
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
    model.shape = model.shape.with_inset(get_f("--inset", 0.0))?;
    // `--fine K`: leaves 2^K times finer in azimuth, u and v.
    let space = {
        let d = PoseSpace::default();
        let k = get("--fine", 0) as i32;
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
        let w =
            Weights::paper([0.0, 0.0, get_f("--w3", 1.0), get_f("--w4", 4.0), get_f("--w5", 4.0)]);
        let leaf_value = if args.iter().any(|a| a == "--exact-leaves") {
            pipeline::LeafValue::CentreScore
        } else if args.iter().any(|a| a == "--pooled") {
            pipeline::LeafValue::PooledShape
        } else {
            pipeline::LeafValue::Bound
        };
        let pp = PoseParams {
            max_expansions: Some(get("--max-expansions", 200_000)),
            leaf_value,
            paper_volume_bound: args.iter().any(|a| a == "--paper-volume"),
            ..PoseParams::default()
        };
        let obj = PoseObjective::new(&frame, &model, &w, Some(&labels), &pp)?;
        let t = Instant::now();
        let restrict = if args.iter().any(|a| a == "--box") {
            let b = s.bbox.ok_or("scene without a box")?.map(f64::from);
            Some(pipeline::box_prior(&model, &space, b, &pipeline::BoxPriorParams::default())?)
        } else {
            None
        };
        let (pose, score, info) = if args.iter().any(|a| a == "--sectors") {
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
        if args.iter().any(|a| a == "--profile") {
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
        if args.iter().any(|a| a == "--explain") {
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
