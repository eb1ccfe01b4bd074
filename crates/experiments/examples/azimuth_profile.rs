//! How well each way of making the HOG matching map `H` tells a car's
//! azimuth, with every other pose parameter at the truth: on turntable
//! views (the synthetic 3DObject layout, rendered here), the 8-way class
//! of the azimuth (72 steps of 5°) that maximises
//! - `bound`: the shape term's bound over the grid leaf holding the pose
//!   (what the paper's search ranks leaves by),
//! - `shape`: the exact `f_seg` given the true mask,
//! - `volume`: the Volume model's exact score (shape and volume terms with
//!   the model's pose weights),
//! - `grid-vol`: the same at the centre of the grid leaf holding the pose
//!   in `b, d, u, v` (what a search that values leaves at their centres
//!   can reach at best; the azimuth kept; `--grid-divide K`: a grid K
//!   times finer in those four),
//!
//! for `H` plain (the paper's rescaled channels), zero-meaned per cell, and
//! either quantised to 4 levels; then `shape` and `volume` again for a
//! mixture of the four blueprint body types' mean cars (the best model and
//! azimuth) and for the oracle that knows the view's body type, and
//! `gmix-vol`, the mixture at the grid leaves' centres. Also, per map,
//! how many views' true pose the exact `f_seg` and the Volume score put
//! above the same pose turned by 180°.
//!
//! With `--search`, also Table 3's boxed searches (Shape and Volume given
//! the true mask, inside the box prior of the mask's box, `--budget`
//! cells, a leaf worth its bound or its centre's exact score), by the
//! committed wireframe alone and by the mixture (each body searched with
//! its own budget; the bodies compared by the leaf's bound for the
//! paper's search, else by the answer's exact score). For the exact-leaf
//! Volume search also `vol-refined` (its answer refined by
//! `refine_pose`) and `vol-sectors` (`best_pose_by_sectors`, `--sectors`
//! searches sharing the budget, each refined). `--search-on-grid` searches
//! the `--grid-divide` grid; `--centre-bounds`, `--centre-only`,
//! `--single`, `--volume-only` and `--verbose` as their help says.
//!
//! `cargo run --release -p experiments --example azimuth_profile -- [--views N] [--model DIR] [--search]`
//! prints one line per map and last `views=… seconds=…`.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use geometry::{Dim, Pose};
use pipeline::hog3d::{hog, HogParams, MatchMap, MatchNorm};
use pipeline::hog3d::{ExtractParams, Wireframe};
use pipeline::metrics::azimuth8;
use pipeline::{best_pose, best_pose_by_sectors, box_prior, refine_pose, CarModel3d, LeafValue};
use pipeline::{
    Estimator, EstimatorParams, Model, ModelKind, PixelMask, PoseObjective, Weights, MODEL_FILES,
};
use pipeline::{PoseParams, RefineParams};
use synth::{BodyType, CarParams, TurntableParams};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The 8-way azimuth class at the true b, d, u, v, by matching map and
/// model, and (with `--search`) the boxed searches.
#[derive(clap::Parser)]
struct Args {
    /// Turntable views, spread over the set.
    #[arg(long, default_value_t = 48)]
    views: usize,
    /// The model folder (default: the committed model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Other Volume weights: shape.
    #[arg(long)]
    w_shape: Option<f64>,
    /// Other Volume weights: inside.
    #[arg(long)]
    w_in: Option<f64>,
    /// Other Volume weights: outside.
    #[arg(long)]
    w_out: Option<f64>,
    /// Only these matching maps (comma-separated: plain, plain/4,
    /// zero-mean, zero-mean/4).
    #[arg(long, value_delimiter = ',')]
    maps: Option<Vec<String>>,
    /// Also run the boxed searches.
    #[arg(long)]
    search: bool,
    /// The searches' cell budget.
    #[arg(long, default_value_t = 3000)]
    budget: u64,
    /// The second search's leaves are worth their pooled value.
    #[arg(long)]
    pooled: bool,
    /// Search only the Volume rows.
    #[arg(long)]
    volume_only: bool,
    /// Search only the Volume row with exact leaves.
    #[arg(long)]
    centre_only: bool,
    /// Search the single model only (no mixture).
    #[arg(long)]
    single: bool,
    /// The grid of the `grid-vol` columns: the space's leaves in
    /// elevation, depth, `u` and `v` cut into this many along each.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    grid_divide: u32,
    /// Search over the `--grid-divide` grid instead of the space's.
    #[arg(long)]
    search_on_grid: bool,
    /// Bound cells over their leaves' centres (`PoseParams::centre_bounds`).
    #[arg(long)]
    centre_bounds: bool,
    /// Azimuth sectors of the `vol-sectors` column (`RefineParams::sectors`).
    #[arg(long, default_value_t = 8)]
    sectors: usize,
    /// Halvings of the refinement's steps (`RefineParams::rounds`).
    #[arg(long, default_value_t = 4)]
    refine_rounds: usize,
    /// Print each search.
    #[arg(long)]
    verbose: bool,
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = clap::Parser::parse();
    let n = args.views;
    let dir = args.model.clone().unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/default")
    });
    let start = Instant::now();
    let read = |f: &str| std::fs::read_to_string(dir.join(f));
    let [m, w, u, _] = MODEL_FILES;
    let (model, _) = Model::from_files(&read(m)?, &read(w)?, &read(u)?, None)?;
    let est = Estimator::new(model, EstimatorParams::default())?;
    let mut volume_w = est.model().pose_weights(ModelKind::Volume)?.pose_part();
    // `--w-shape A --w-in B --w-out C`: other Volume weights.
    for (v, slot) in [
        (args.w_shape, &mut volume_w.shape),
        (args.w_in, &mut volume_w.volume_in),
        (args.w_out, &mut volume_w.volume_out),
    ] {
        if let Some(v) = v {
            *slot = v;
        }
    }
    let shape_w = Weights { shape: 1.0, ..Weights::default() };
    let maps: [(&str, MatchNorm, Option<u32>); 4] = [
        ("plain", MatchNorm::Plain, None),
        ("plain/4", MatchNorm::Plain, Some(4)),
        ("zero-mean", MatchNorm::ZeroMean, None),
        ("zero-mean/4", MatchNorm::ZeroMean, Some(4)),
    ];
    // `--maps plain,zero-mean`: only these maps.
    let keep = &args.maps;
    if let Some(k) = keep.iter().flatten().find(|k| !maps.iter().any(|m| m.0 == k.as_str())) {
        return Err(format!("--maps: unknown map {k:?}").into());
    }
    let maps: Vec<_> = maps
        .into_iter()
        .filter(|m| keep.as_ref().is_none_or(|k| k.iter().any(|n| n == m.0)))
        .collect();
    let space = est.params().space;
    let mut fine = space.resolution();
    for d in [Dim::Elevation, Dim::Depth, Dim::U, Dim::V] {
        fine[d as usize] /= f64::from(args.grid_divide);
    }
    let grid = geometry::PoseSpace::new(space.root(), fine)?;
    // `--search-on-grid`: the searches' leaves are that grid's.
    let search_space = if args.search_on_grid { &grid } else { &space };
    let t = TurntableParams::default();
    let views = t.views();
    let step = (views.len() / n.max(1)).max(1);
    let mut bodies: Vec<Wireframe> = Vec::new();
    for b in BodyType::ALL {
        let car = CarParams::mean(b).build()?;
        bodies.push(Wireframe::from_mesh(&car.mesh, &ExtractParams::default())?);
    }
    // right[map][bound, shape, volume, mixture shape, mixture volume,
    // oracle shape, oracle volume, volume and mixture volume at the grid
    // leaf's centre in b, d, u, v]
    let mut right = vec![[0usize; 9]; maps.len()];
    let mut flips = vec![[0usize; 9]; maps.len()];
    // halves[map][shape, volume]: views whose true pose scores above the
    // same pose turned by 180° (every other parameter true).
    let mut halves = vec![[0usize; 2]; maps.len()];
    let searching = args.search;
    // found[map][shape bound, shape centre, volume bound, volume centre,
    // volume centre refined, volume by sectors refined]
    // by [single, mixture]
    let mut found = vec![[[0usize; 2]; 6]; maps.len()];
    let mut done = 0;
    for v in views.iter().step_by(step).take(n) {
        let scene = t.render(*v)?;
        let (wd, ht) = scene.image.dimensions();
        let mask = PixelMask::new(wd, ht, scene.mask.clone())?;
        let mut frame = est.frame(scene.image.clone())?;
        let cm = est.car_model(frame.camera)?;
        // The committed model, then every body's mean car, built once.
        let mut models = vec![cm.clone()];
        for wf in &bodies {
            let m = CarModel3d::for_frames(wf, frame.camera, &est.model().frame)?;
            models.push(std::sync::Arc::new(m));
        }
        let labels = frame.majority(&mask)?;
        let features = hog(&frame.image, &HogParams { cell_size: est.model().frame.cell_size })?;
        let truth = azimuth8(scene.pose.azimuth);
        // The centre of the grid leaf holding the true pose: its b, d, u, v
        // (the azimuth is set per step below).
        let near = grid.leaf_containing(&scene.pose).ok_or("pose off the grid")?.centre();
        for (k, &(_, norm, levels)) in maps.iter().enumerate() {
            frame.map = MatchMap::with_norm(&features, norm, levels);
            let pp = &est.params().joint.pose;
            let shape = PoseObjective::new(&frame, &cm, &shape_w, Some(&labels), pp)?;
            let volume = PoseObjective::new(&frame, &cm, &volume_w, Some(&labels), pp)?;
            let turned = Pose {
                azimuth: Pose::wrap_angle(scene.pose.azimuth + std::f64::consts::PI),
                ..scene.pose
            };
            halves[k][0] += usize::from(shape.score(&scene.pose)? > shape.score(&turned)?);
            halves[k][1] += usize::from(volume.score(&scene.pose)? > volume.score(&turned)?);
            let mut best = [(f64::NEG_INFINITY, 0.0f64); 4];
            for s in 0..72 {
                let a = Pose::wrap_angle((s as f64 * 5.0).to_radians());
                let pose = Pose { azimuth: a, ..scene.pose };
                let leaf = est.params().space.leaf_containing(&pose).ok_or("pose off the grid")?;
                let snapped = Pose { azimuth: a, ..near };
                let vals = [
                    shape.bound(&leaf)?,
                    shape.score(&pose)?,
                    volume.score(&pose)?,
                    volume.score(&snapped)?,
                ];
                for (b, x) in best.iter_mut().zip(vals) {
                    if x > b.0 {
                        *b = (x, a);
                    }
                }
            }
            // The mixture: every body's mean car over the azimuths.
            let mut by_body = Vec::new();
            for bm in &models[1..] {
                let sh = PoseObjective::new(&frame, bm, &shape_w, Some(&labels), pp)?;
                let vo = PoseObjective::new(&frame, bm, &volume_w, Some(&labels), pp)?;
                let mut b2 = [(f64::NEG_INFINITY, 0.0f64); 3];
                for s in 0..72 {
                    let a = Pose::wrap_angle((s as f64 * 5.0).to_radians());
                    let pose = Pose { azimuth: a, ..scene.pose };
                    let snapped = Pose { azimuth: a, ..near };
                    let vals = [sh.score(&pose)?, vo.score(&pose)?, vo.score(&snapped)?];
                    for (b, x) in b2.iter_mut().zip(vals) {
                        if x > b.0 {
                            *b = (x, a);
                        }
                    }
                }
                by_body.push(b2);
            }
            let pick = |i: usize| {
                by_body.iter().map(|b| b[i]).max_by(|x, y| x.0.total_cmp(&y.0)).expect("bodies")
            };
            let body = scene.car.as_ref().map(|c| c.body).ok_or("a view without a blueprint")?;
            let oracle = by_body[BodyType::ALL.iter().position(|&b| b == body).expect("a body")];
            let all = [
                best[0],
                best[1],
                best[2],
                pick(0),
                pick(1),
                oracle[0],
                oracle[1],
                best[3],
                pick(2),
            ];
            if searching {
                let bbox = mask.bbox().ok_or("an empty mask")?;
                let budget = args.budget;
                let second =
                    if args.pooled { LeafValue::PooledShape } else { LeafValue::CentreScore };
                for (j, (w, leaf)) in [
                    (&shape_w, LeafValue::Bound),
                    (&shape_w, second),
                    (&volume_w, LeafValue::Bound),
                    (&volume_w, second),
                ]
                .into_iter()
                .enumerate()
                {
                    if (args.volume_only && j < 2) || (args.centre_only && j != 3) {
                        continue;
                    }
                    let pp = PoseParams {
                        leaf_value: leaf,
                        max_expansions: Some(budget),
                        centre_bounds: args.centre_bounds,
                        ..pp.clone()
                    };
                    let mut best = (f64::NEG_INFINITY, 0.0);
                    let mut refined = (f64::NEG_INFINITY, 0.0);
                    let mut sectored = (f64::NEG_INFINITY, 0.0);
                    let single = args.single;
                    for (mi, m) in
                        models.iter().enumerate().take(if single { 1 } else { models.len() })
                    {
                        let restrict =
                            box_prior(m, &est.params().space, bbox, &est.params().box_prior)?;
                        let o = PoseObjective::new(&frame, m, w, Some(&labels), &pp)?;
                        let (pose, score, info) =
                            best_pose(&o, search_space, &pp, Some(restrict), None)?;
                        // What the models are compared by: the leaf's bound for the
                        // paper's search, else the exact score of the answer (the best
                        // centre seen, which may lie on a leaf's side).
                        let value = if leaf == LeafValue::Bound {
                            let cell = search_space.leaf_containing(&pose).ok_or("off the grid")?;
                            o.leaf_value(&cell)?
                        } else {
                            score
                        };
                        if args.verbose {
                            println!(
                                "  view {done} model {mi} {}: {:?} true az {:.0} d {:.1} | found az {:.0} d {:.1} b {:.2} score {score:.4} value {value:.4} (truth {:.4}) {} cells {:?}",
                                maps[k].0,
                                leaf,
                                scene.pose.azimuth.to_degrees(),
                                scene.pose.depth,
                                pose.azimuth.to_degrees(),
                                pose.depth,
                                pose.elevation,
                                o.score(&scene.pose)?,
                                info.expanded,
                                info.stop
                            );
                        }
                        if mi == 0 {
                            found[k][j][0] += usize::from(azimuth8(pose.azimuth) == truth);
                        } else if value > best.0 {
                            best = (value, pose.azimuth);
                        }
                        // The Volume leaf-centre answer refined by pattern
                        // search on the exact score inside the box prior.
                        if j == 3 {
                            let rp = RefineParams { sectors: 1, rounds: args.refine_rounds };
                            let (p, s) =
                                refine_pose(&o, &pose, search_space, Some(&restrict), &rp)?;
                            if mi == 0 {
                                found[k][4][0] += usize::from(azimuth8(p.azimuth) == truth);
                            } else if s > refined.0 {
                                refined = (s, p.azimuth);
                            }
                            // One search per 45° sector, each refined, the
                            // best refined score kept.
                            let rs =
                                RefineParams { sectors: args.sectors, rounds: args.refine_rounds };
                            let space = search_space;
                            let (p, s, _) =
                                best_pose_by_sectors(&o, space, &pp, Some(restrict), &rs)?;
                            if mi == 0 {
                                found[k][5][0] += usize::from(azimuth8(p.azimuth) == truth);
                            } else if s > sectored.0 {
                                sectored = (s, p.azimuth);
                            }
                        }
                    }
                    found[k][j][1] += usize::from(azimuth8(best.1) == truth);
                    if j == 3 {
                        found[k][4][1] += usize::from(azimuth8(refined.1) == truth);
                        found[k][5][1] += usize::from(azimuth8(sectored.1) == truth);
                    }
                }
            }
            for ((r, f), b) in right[k].iter_mut().zip(flips[k].iter_mut()).zip(all) {
                let d = (azimuth8(b.1) + 8 - truth) % 8;
                *r += usize::from(d == 0);
                *f += usize::from(d == 4);
            }
        }
        done += 1;
    }
    println!("8-way right (turned by 180°) of {done} views:");
    println!(
        "{:12} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "map",
        "bound",
        "shape",
        "volume",
        "mix-shape",
        "mix-vol",
        "orc-shape",
        "orc-vol",
        "grid-vol",
        "gmix-vol"
    );
    for (((name, _, _), r), f) in maps.iter().zip(&right).zip(&flips) {
        let cells: Vec<String> = r.iter().zip(f).map(|(r, f)| format!("{r} ({f})")).collect();
        println!("{name:12} {}", cells.iter().map(|c| format!("{c:>9}")).collect::<String>());
    }
    println!("the true pose above its half turn, of {done} views (shape / volume):");
    for ((name, _, _), h) in maps.iter().zip(&halves) {
        println!("{name:12} {:>9} {:>9}", h[0], h[1]);
    }
    if searching {
        println!("Table 3 boxed searches, 8-way right of {done} (committed wireframe / mixture):");
        println!(
            "{:12} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12}",
            "map",
            "shape-bound",
            "shape-centre",
            "vol-bound",
            "vol-centre",
            "vol-refined",
            "vol-sectors"
        );
        for ((name, _, _), f) in maps.iter().zip(&found) {
            let cells: Vec<String> =
                f.iter().map(|x| format!("{:>12}", format!("{} / {}", x[0], x[1]))).collect();
            println!("{name:12} {}", cells.concat());
        }
    }
    println!("views={done} seconds={:.1}", start.elapsed().as_secs_f64());
    Ok(())
}
