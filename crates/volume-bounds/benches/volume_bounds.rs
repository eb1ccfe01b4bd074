//! Criterion benchmarks on a 500×375 image with a car-like wireframe of
//! about 1000 points: `volume/alpha-shape/1000pts-500x375` (projection not
//! included), `volume/terms/500x375` (project + hull + counts),
//! `volume/bound-certified/500x375`, `volume/bound-paper/500x375` (cache
//! warm: the cells repeat their extreme poses, as in branch and bound).
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use geometry::{Camera, Dim, Interval, Pose, PoseSpace};
use glam::{DVec2, DVec3};
use spade::Triangulation;
use volume_bounds::{alpha_shape, AlphaParams, BoundKind, Mask, Segment, VolumeModel};

/// A curved car: rounded side profiles and cross-sections, so that no
/// three consecutive points are collinear (about 1000 points).
fn curved_points() -> Vec<DVec3> {
    let mut pts = Vec::new();
    for k in 0..8 {
        let y = -0.9 + 1.8 * k as f64 / 7.0;
        for i in 0..120 {
            let t = std::f64::consts::TAU * i as f64 / 120.0;
            let (c, s) = (t.cos(), t.sin());
            let x = 2.3 * c.signum() * c.abs().powf(0.6);
            let z = 0.7 * s.signum() * s.abs().powf(0.8) * (1.0 - 0.2 * (y / 0.9).powi(2));
            pts.push(DVec3::new(x, y * (1.0 - 0.1 * s.max(0.0)), z));
        }
    }
    pts
}

/// Uniform numbers in `[0, 1)` from a seed (xorshift64).
fn uniform(mut st: u64) -> impl FnMut() -> f64 {
    move || {
        st ^= st << 13;
        st ^= st >> 7;
        st ^= st << 17;
        (st >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn benches(c: &mut Criterion) {
    let cam = Camera::new(500, 375).expect("camera");
    let pts = volume_bounds::synthetic::box_car_points(0.05).expect("points");
    let model = VolumeModel::new(pts.clone(), cam, AlphaParams::default()).expect("model");
    let pose = Pose { azimuth: 0.5, elevation: 1.2, tilt: 0.0, depth: 8.0, u: 0.02, v: 0.01 };
    let projected: Vec<DVec2> = pts.iter().filter_map(|&p| cam.project(p, &pose)).collect();
    let seg = Segment::new(model.hull(&pose).expect("hull").mask);
    let mut g = c.benchmark_group("volume");
    g.sample_size(30);
    g.bench_function(format!("alpha-shape/{}pts-500x375", projected.len()), |b| {
        b.iter(|| alpha_shape(&projected, 500, 375, &AlphaParams::default()))
    });
    // 1000 uniform random points, the size the issue states.
    let mut rnd = uniform(0x2545_f491_4f6c_dd1d);
    let random: Vec<DVec2> =
        (0..1000).map(|_| DVec2::new(100.0 + 300.0 * rnd(), 80.0 + 200.0 * rnd())).collect();
    g.bench_function("alpha-shape/1000random-500x375", |b| {
        b.iter(|| alpha_shape(&random, 500, 375, &AlphaParams::default()))
    });
    g.bench_function("terms/500x375", |b| b.iter(|| model.terms(&seg, &pose)));
    // Leaf-sized cells around the pose, as B&B visits them.
    let space = PoseSpace::default();
    let res = space.resolution();
    let cells: Vec<_> = (0..64)
        .map(|k| {
            let mut cell = geometry::PoseCell::from_pose(&pose);
            for d in [Dim::Azimuth, Dim::Elevation, Dim::Depth, Dim::U, Dim::V] {
                let w = res[d as usize];
                let lo = pose.get(d) - w * (0.5 + 0.25 * ((k >> (d as usize)) & 1) as f64);
                cell = cell.with(d, Interval::new(lo, lo + w).expect("ordered"));
            }
            cell
        })
        .collect();
    let mut i = 0;
    g.bench_function("bound-certified/500x375", |b| {
        b.iter(|| {
            i = (i + 1) % cells.len();
            model.bound(&seg, &cells[i], BoundKind::Certified)
        })
    });
    for cell in &cells {
        let _ = model.bound(&seg, cell, BoundKind::Paper);
    }
    g.bench_function("bound-paper/500x375", |b| {
        b.iter(|| {
            i = (i + 1) % cells.len();
            model.bound(&seg, &cells[i], BoundKind::Paper)
        })
    });
    let curved = VolumeModel::new(curved_points(), cam, AlphaParams::default()).expect("model");
    let seg2 = Segment::new(curved.hull(&pose).expect("hull").mask);
    g.bench_function("bound-certified-curved/500x375", |b| {
        b.iter(|| {
            i = (i + 1) % cells.len();
            curved.bound(&seg2, &cells[i], BoundKind::Certified)
        })
    });
    // A convex volume: the outside term's bound certifies the background
    // every pose of the cell covers.
    let convex_params = AlphaParams { alpha: Some(f64::INFINITY), ..AlphaParams::default() };
    for (name, pts) in [("box", pts.clone()), ("curved", curved_points())] {
        let convex = VolumeModel::new(pts, cam, convex_params).expect("model");
        let seg3 = Segment::new(convex.hull(&pose).expect("hull").mask);
        g.bench_function(format!("bound-certified-convex-{name}/500x375"), |b| {
            b.iter(|| {
                i = (i + 1) % cells.len();
                convex.bound(&seg3, &cells[i], BoundKind::Certified)
            })
        });
    }
    let _ = Mask::new(1, 1);
    g.finish();
}

/// Our sweep-hull triangulation against the `delaunator` crate and spade
/// on the same points: the projected curved wireframe (960 points) and
/// uniform random sets of 10k and 100k points.
fn triangulations(c: &mut Criterion) {
    let cam = Camera::new(500, 375).expect("camera");
    let pose = Pose { azimuth: 0.5, elevation: 1.2, tilt: 0.0, depth: 8.0, u: 0.02, v: 0.01 };
    let curved: Vec<DVec2> =
        curved_points().iter().filter_map(|&p| cam.project(p, &pose)).collect();
    let mut rnd = uniform(0x9e37_79b9_7f4a_7c15);
    let mut random = |n: usize| -> Vec<DVec2> {
        (0..n).map(|_| DVec2::new(1000.0 * rnd(), 1000.0 * rnd())).collect()
    };
    let sets = [
        (format!("curved{}", curved.len()), curved),
        ("random10k".into(), random(10_000)),
        ("random100k".into(), random(100_000)),
    ];
    let mut g = c.benchmark_group("delaunay");
    g.sample_size(20);
    for (name, pts) in &sets {
        g.bench_function(format!("ours/{name}"), |b| b.iter(|| volume_bounds::triangulate(pts)));
        let dp: Vec<delaunator::Point> =
            pts.iter().map(|p| delaunator::Point { x: p.x, y: p.y }).collect();
        g.bench_function(format!("delaunator/{name}"), |b| b.iter(|| delaunator::triangulate(&dp)));
        let sp: Vec<spade::Point2<f64>> =
            pts.iter().map(|p| spade::Point2::new(p.x, p.y)).collect();
        g.bench_function(format!("spade/{name}"), |b| {
            b.iter(|| {
                spade::DelaunayTriangulation::<spade::Point2<f64>>::bulk_load(sp.clone())
                    .expect("finite points")
            })
        });
    }
    g.finish();
}

criterion_group!(volume_benches, benches, triangulations);
criterion_main!(volume_benches);
