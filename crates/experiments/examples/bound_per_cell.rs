//! What the shape bound costs per cell inside real searches: on turntable
//! views (the synthetic 3DObject layout, rendered here), the Volume
//! model's pose search given the true mask inside the box prior of the
//! mask's box (Table 3's default protocol: 3 000 cells at most, each leaf
//! worth what the model's Volume search gives it, `Model::pose_search`;
//! `--paper-leaves`: its bound) records every cell it bounds, and the time
//! of the search itself; the cells are then bounded
//! again, in the search's order, by the shape model alone
//! - `uncached`: `ShapeModel::bound_det`, everything per cell (what the
//!   criterion bench `hog3d/bound` times on one cell),
//! - `cached`: `ShapeModel::bound_det_cached` with a fresh `BoundCache`
//!   (the search's own way: the visibility, rectangles and bins of a cell's
//!   azimuth, elevation, tilt and depth kept for its `u`, `v` splits),
//!
//! - `warm`: the same cells again through the filled cache (every cell a
//!   hit: what a cell costs once its box's parts are kept),
//!
//! and the sums are checked equal to the bit.
//!
//! `cargo run --release -p experiments --example bound_per_cell -- [--views N] [--model DIR]
//! [--max-expansions N] [--paper-leaves] [--eager-leaves]` prints one line per view, the
//! cost of a leaf's value and of its bound (`leaves=… leaf_value_us=… leaf_bound_us=…`),
//! and last `cells=… search_us=… uncached_us=… cached_us=… hit_rate=… seconds=…`.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

use geometry::{Pose, PoseCell};
use pipeline::bnb_pose::{CellValue, Objective};
use pipeline::hog3d::BoundCache;
use pipeline::{best_pose, box_prior, Estimator, EstimatorParams, Model, ModelKind, PixelMask};
use pipeline::{PoseObjective, MODEL_FILES};
use synth::TurntableParams;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[derive(clap::Parser)]
struct Args {
    /// Turntable views, spread over the set.
    #[arg(long, default_value_t = 16)]
    views: usize,
    /// The model folder (default: the committed synthetic model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Times each view's cells are bounded again (the smallest time kept).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// A leaf is worth its bound (the paper's search), whatever the
    /// model's Volume search.
    #[arg(long)]
    paper_leaves: bool,
    /// Value every leaf when the search makes it (not only those that reach
    /// the top of its queue).
    #[arg(long)]
    eager_leaves: bool,
    /// Bound cells over their leaves' centres (`PoseParams::centre_bounds`,
    /// with exact leaves), not over the whole cell.
    #[arg(long)]
    centre_bounds: bool,
    /// Dive to a leaf every N expansions (`PoseParams::dive_every`).
    #[arg(long, value_name = "N")]
    dive_every: Option<u64>,
    /// Search the whole pose space, not the box prior of the mask's box.
    #[arg(long)]
    no_prior: bool,
    /// The search's budget (cells expanded).
    #[arg(long, default_value_t = 3000)]
    max_expansions: u64,
}

/// A pose objective that records the cells it is asked to bound.
struct Recording<'a> {
    inner: PoseObjective<'a>,
    cells: Mutex<Vec<PoseCell>>,
    leaves: Mutex<Vec<PoseCell>>,
}

impl Recording<'_> {
    fn record(&self, cell: &PoseCell) {
        self.cells.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(*cell);
    }
}

impl Objective for Recording<'_> {
    type Error = pipeline::Error;

    fn score(&self, pose: &Pose) -> pipeline::Result<f64> {
        self.inner.score(pose)
    }

    fn bound(&self, cell: &PoseCell) -> pipeline::Result<f64> {
        self.record(cell);
        self.inner.bound(cell)
    }

    fn evaluate(&self, cell: &PoseCell, leaf: bool) -> pipeline::Result<CellValue> {
        self.record(cell);
        if leaf {
            self.leaves.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(*cell);
        }
        Objective::evaluate(&self.inner, cell, leaf)
    }

    fn evaluate_with_centres(
        &self,
        cell: &PoseCell,
        centres: &PoseCell,
        leaf: bool,
    ) -> pipeline::Result<CellValue> {
        self.record(cell);
        if leaf {
            self.leaves.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(*cell);
        }
        self.inner.evaluate_with_centres(cell, centres, leaf)
    }

    fn bound_with_centres(&self, cell: &PoseCell, centres: &PoseCell) -> pipeline::Result<f64> {
        self.record(cell);
        self.inner.bound_with_centres(cell, centres)
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = clap::Parser::parse();
    let dir = args.model.clone().unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/default")
    });
    let start = Instant::now();
    let read = |f: &str| std::fs::read_to_string(dir.join(f));
    let [m, w, u, _] = MODEL_FILES;
    let (model, _) = Model::from_files(&read(m)?, &read(w)?, &read(u)?, None)?;
    let est = Estimator::new(model, EstimatorParams::default())?;
    let weights = est.model().pose_weights(ModelKind::Volume)?;
    let base = pipeline::PoseParams {
        max_expansions: Some(args.max_expansions),
        eager_leaves: args.eager_leaves,
        centre_bounds: args.centre_bounds,
        dive_every: args.dive_every,
        ..est.params().joint.pose.clone()
    };
    let pp =
        &if args.paper_leaves { base } else { est.model().pose_search(ModelKind::Volume, &base) };
    let space = &est.params().space;
    let t = TurntableParams::default();
    let views = t.views();
    let step = (views.len() / args.views.max(1)).max(1);
    let (mut cells_all, mut unc_all, mut cac_all, mut warm_all, mut hits_all) =
        (0usize, 0.0, 0.0, 0.0, 0usize);
    let mut search_all = 0.0;
    let (mut leaves_all, mut leaf_value_all, mut leaf_bound_all) = (0usize, 0.0, 0.0);
    for (i, v) in views.iter().step_by(step).take(args.views).enumerate() {
        let scene = t.render(*v)?;
        let (wd, ht) = scene.image.dimensions();
        let mask = PixelMask::new(wd, ht, scene.mask.clone())?;
        let frame = est.frame(scene.image.clone())?;
        let cm = est.car_model(frame.camera)?;
        let labels = frame.majority(&mask)?;
        let bbox = mask.bbox().ok_or("an empty turntable mask")?;
        let restrict = box_prior(&cm, space, bbox, &est.params().box_prior)?;
        // The grid's leaves inside the prior.
        let prior_leaves: f64 =
            space.halvings_of(&restrict).iter().map(|&k| 2f64.powi(k as i32)).product();
        let obj = Recording {
            inner: PoseObjective::new(&frame, &cm, &weights, Some(&labels), pp)?,
            cells: Mutex::new(Vec::new()),
            leaves: Mutex::new(Vec::new()),
        };
        let t0 = Instant::now();
        let prior = (!args.no_prior).then_some(restrict);
        let (found, score, info) = best_pose(&obj, space, pp, prior, None)?;
        let truth = obj.inner.score(&scene.pose)?;
        let turn = (found.azimuth - scene.pose.azimuth).rem_euclid(std::f64::consts::TAU);
        let err = turn.min(std::f64::consts::TAU - turn).to_degrees();
        println!(
            "view={i} azimuth_error={err:.1} depth={:.2}/{:.2} score={score:.5} truth_score={truth:.5}",
            found.depth, scene.pose.depth
        );
        let search_s = t0.elapsed().as_secs_f64();
        search_all += search_s;
        // What a leaf costs: its value (as the search asks for it) and its
        // interval bound, over the leaves the search valued.
        let leaves = obj.leaves.lock().unwrap_or_else(std::sync::PoisonError::into_inner).clone();
        let t0 = Instant::now();
        for c in &leaves {
            obj.inner.leaf_value(c)?;
        }
        let leaf_value_s = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        for c in &leaves {
            obj.inner.bound(c)?;
        }
        let leaf_bound_s = t0.elapsed().as_secs_f64();
        leaves_all += leaves.len();
        leaf_value_all += leaf_value_s;
        leaf_bound_all += leaf_bound_s;
        let cells = obj.cells.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        let shape = &cm.shape;
        let map = &frame.map;
        let (mut unc, mut cac, mut warm) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let (mut sum_u, mut sum_c, mut held) = (0.0, 0.0, 0);
        for _ in 0..args.repeats.max(1) {
            let t0 = Instant::now();
            sum_u = cells.iter().map(|c| shape.bound_det(map, c)).sum::<f64>();
            unc = unc.min(t0.elapsed().as_secs_f64());
            let cache = BoundCache::new(1 << 20);
            let t0 = Instant::now();
            sum_c = cells.iter().map(|c| shape.bound_det_cached(map, c, &cache)).sum::<f64>();
            cac = cac.min(t0.elapsed().as_secs_f64());
            held = cache.len();
            // Again through the filled cache: every cell a hit.
            let t0 = Instant::now();
            let again = cells.iter().map(|c| shape.bound_det_cached(map, c, &cache)).sum::<f64>();
            warm = warm.min(t0.elapsed().as_secs_f64());
            if again.to_bits() != sum_c.to_bits() {
                return Err(format!("view {i}: a warm cache gave {again}, not {sum_c}").into());
            }
        }
        if sum_u.to_bits() != sum_c.to_bits() {
            return Err(format!("view {i}: cached sum {sum_c} is not the uncached {sum_u}").into());
        }
        let n = cells.len().max(1);
        let hits = cells.len() - held.min(cells.len());
        println!(
            "view={i} cells={} expanded={} valued={} dives={} prior_leaves={prior_leaves} stop={:?} search_s={search_s:.3} uncached_us={:.1} cached_us={:.1} warm_us={:.1} boxes={held} hit_rate={:.3}",
            cells.len(),
            info.expanded,
            info.leaves_resolved,
            info.dives,
            info.stop,
            1e6 * unc / n as f64,
            1e6 * cac / n as f64,
            1e6 * warm / n as f64,
            hits as f64 / n as f64
        );
        cells_all += cells.len();
        unc_all += unc;
        cac_all += cac;
        warm_all += warm;
        hits_all += hits;
    }
    let n = cells_all.max(1) as f64;
    let nl = leaves_all.max(1) as f64;
    println!(
        "leaves={leaves_all} leaf_value_us={:.1} leaf_bound_us={:.1}",
        1e6 * leaf_value_all / nl,
        1e6 * leaf_bound_all / nl
    );
    println!(
        "cells={cells_all} search_us={:.1} uncached_us={:.1} cached_us={:.1} warm_us={:.1} hit_rate={:.3} seconds={:.1}",
        1e6 * search_all / n,
        1e6 * unc_all / n,
        1e6 * cac_all / n,
        1e6 * warm_all / n,
        hits_all as f64 / n,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
