//! Where the shape bound's slack at leaf size comes from, on the committed
//! synthetic scene (`fixtures/synth/scene.png`, 320×240) with the
//! mean-sedan wireframe: for `--cells` leaf-sized cells within two leaves
//! of the true pose (as the test `sedan::tightness_at_leaf_cells` draws
//! them), bound / best of `--samples` sampled exact scores, as median and
//! p90,
//! - for the leaf as it is, and for the leaf cut into pieces along some
//!   dimensions, the bound being the largest of the pieces' bounds (what a
//!   finer grid in those dimensions would reach);
//! - for cells of the same centres shrunk to a fraction of a leaf in
//!   every dimension, against the score at the centre.
//!
//! ```text
//! cargo run --release -p hog3d --example tightness -- [--cells 60] [--samples 64]
//! ```
//! Last line: `name=tightness value=<median at leaf size> seconds=<time>`.
#![allow(clippy::print_stdout)]

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use geometry::{Camera, Dim, Interval, Pose, PoseCell, PoseSpace, TriMesh};
use hog3d::{hog, ExtractParams, HogParams, MatchMap, ShapeModel, Wireframe};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The shape bound's tightness at leaf size, by way of cutting the leaf.
#[derive(clap::Parser)]
struct Args {
    /// Leaf cells drawn near the true pose.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..))]
    cells: u32,
    /// Exact scores sampled per cell (the first at its centre).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    samples: u32,
}

/// xorshift64, the tests' generator (the same cells for the same seed).
struct Rng(u64);

impl Rng {
    fn f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/synth").join(name)
}

fn read(name: &str) -> Result<String, String> {
    let path = fixture(name);
    std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))
}

/// `cell` cut into `pieces` equal parts along `dim`.
fn cut(cell: &PoseCell, dim: Dim, pieces: usize) -> Result<Vec<PoseCell>, String> {
    let iv = cell.get(dim);
    (0..pieces)
        .map(|k| {
            let at = |k: usize| iv.lo() + iv.width() * k as f64 / pieces as f64;
            Ok(cell.with(dim, Interval::new(at(k), at(k + 1)).map_err(|e| e.to_string())?))
        })
        .collect()
}

fn quantiles(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p) as usize];
    (q(0.5), q(0.9))
}

fn run() -> Result<(), String> {
    let args: Args = clap::Parser::parse();
    let start = Instant::now();
    let img = image::open(fixture("scene.png")).map_err(|e| format!("scene.png: {e}"))?.to_rgb8();
    let map = MatchMap::new(&hog(&img, &HogParams::default()).map_err(|e| e.to_string())?, None);
    let p: Vec<f64> = read("scene_pose.txt")?
        .split_whitespace()
        .map(|s| s.parse::<f64>().map_err(|e| format!("scene_pose.txt: {e}")))
        .collect::<Result<_, _>>()?;
    let pose: [f64; 6] = p.try_into().map_err(|_| "scene_pose.txt: not 6 numbers")?;
    let pose = Pose::from_array(pose);
    let mesh = TriMesh::from_obj_str(&read("mean_sedan.obj")?).map_err(|e| e.to_string())?;
    let wf = Wireframe::from_mesh(&mesh, &ExtractParams::default()).map_err(|e| e.to_string())?;
    let camera = Camera::new(img.width(), img.height()).map_err(|e| e.to_string())?;
    let model = ShapeModel::new(wf, camera, 8);
    let res = PoseSpace::default().resolution();
    let moving = [Dim::Azimuth, Dim::Elevation, Dim::Depth, Dim::U, Dim::V];
    // The leaves, and the best sampled score in each.
    let mut r = Rng(77);
    let mut leaves = Vec::new();
    for _ in 0..args.cells {
        let mut cell = PoseCell::from_pose(&pose);
        for d in moving {
            let w = res[d as usize];
            let c = pose.get(d) + (r.f64() - 0.5) * 4.0 * w;
            cell =
                cell.with(d, Interval::new(c - w / 2.0, c + w / 2.0).map_err(|e| e.to_string())?);
        }
        let best = (0..args.samples)
            .map(|k| {
                let t = std::array::from_fn(|_| if k == 0 { 0.5 } else { r.f64() });
                model.f_det(&map, &cell.lerp(t))
            })
            .fold(0.0f64, f64::max);
        leaves.push((cell, best));
    }
    println!("leaf cut into pieces: median / p90 of (largest piece bound) / (best sampled score)");
    let plans: [(&str, &[(Dim, usize)]); 9] = [
        ("as it is", &[]),
        ("u, v in 2", &[(Dim::U, 2), (Dim::V, 2)]),
        ("u, v in 8", &[(Dim::U, 8), (Dim::V, 8)]),
        ("azimuth in 4", &[(Dim::Azimuth, 4)]),
        ("elevation in 4", &[(Dim::Elevation, 4)]),
        ("depth in 4", &[(Dim::Depth, 4)]),
        ("a, b, d in 2", &[(Dim::Azimuth, 2), (Dim::Elevation, 2), (Dim::Depth, 2)]),
        (
            "every dim in 2",
            &[(Dim::Azimuth, 2), (Dim::Elevation, 2), (Dim::Depth, 2), (Dim::U, 2), (Dim::V, 2)],
        ),
        (
            "a, b, d in 3, u, v in 8",
            &[(Dim::Azimuth, 3), (Dim::Elevation, 3), (Dim::Depth, 3), (Dim::U, 8), (Dim::V, 8)],
        ),
    ];
    let mut at_leaf = f64::NAN;
    for (name, plan) in plans {
        let mut ratios = Vec::new();
        for (cell, best) in &leaves {
            let mut pieces = vec![*cell];
            for &(d, k) in plan {
                pieces =
                    pieces.iter().map(|c| cut(c, d, k)).collect::<Result<Vec<_>, _>>()?.concat();
            }
            let b = pieces.iter().map(|c| model.bound_det(&map, c)).fold(0.0f64, f64::max);
            ratios.push(b / best);
        }
        let (m, p90) = quantiles(ratios);
        if plan.is_empty() {
            at_leaf = m;
        }
        println!("  {name:24} {m:.3} / {p90:.3}");
    }
    println!("cells shrunk about their centres: median / p90 of bound / score at the centre");
    for frac in [0.01, 0.1, 0.25, 0.5, 1.0] {
        let mut ratios = Vec::new();
        for (cell, _) in &leaves {
            let c = cell.centre();
            let mut small = *cell;
            for d in moving {
                let w = res[d as usize] * frac / 2.0;
                let x = c.get(d);
                small = small.with(d, Interval::new(x - w, x + w).map_err(|e| e.to_string())?);
            }
            ratios.push(model.bound_det(&map, &small) / model.f_det(&map, &c));
        }
        let (m, p90) = quantiles(ratios);
        println!("  {:>4.0} % of a leaf          {m:.3} / {p90:.3}", frac * 100.0);
    }
    println!("name=tightness value={at_leaf:.3} seconds={:.1}", start.elapsed().as_secs_f64());
    Ok(())
}
