//! Criterion benchmarks on a synthetic 500×375 scene with a box wireframe
//! of about 1000 primitives: `hog3d/hog/500x375`, `hog3d/f_det/1000`,
//! `hog3d/bound/1000` (leaf-sized cells); `hog3d/bound_sedan/1485`: the
//! mean-sedan wireframe on its committed scene; `hog3d/bound_sedan_hit/1485`:
//! the same through a filled `BoundCache`.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use geometry::{Camera, Dim, Interval, Pose, PoseCell, PoseSpace, TriMesh};
use glam::DVec3;
use hog3d::{hog, ExtractParams, HogParams, MatchMap, ShapeModel, Wireframe};
use image::{Rgb, RgbImage};

fn benches(c: &mut Criterion) {
    let img = RgbImage::from_fn(500, 375, |x, y| {
        let f = |a: f64| (127.0 + 120.0 * a.sin()) as u8;
        Rgb([f(x as f64 / 3.0 + y as f64 / 7.0), f(y as f64 / 5.0), f((x * y) as f64 / 50.0)])
    });
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
               f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    let cube = TriMesh::from_obj_str(obj).expect("cube");
    let verts: Vec<DVec3> = cube
        .vertices()
        .iter()
        .map(|v| (*v - DVec3::splat(0.5)) * DVec3::new(4.5, 1.8, 1.4))
        .collect();
    let mesh = TriMesh::new(verts, cube.triangles().to_vec()).expect("mesh");
    let wf =
        Wireframe::from_mesh(&mesh, &ExtractParams { spacing: 0.03, ..ExtractParams::default() })
            .expect("wireframe");
    let m = wf.primitives.len();
    let model = ShapeModel::new(wf, Camera::new(500, 375).expect("camera"), 8);
    let map = MatchMap::new(&hog(&img, &HogParams::default()).expect("hog"), None);
    let pose = Pose { azimuth: 0.5, elevation: 1.2, tilt: 0.0, depth: 8.0, u: 0.02, v: 0.01 };
    let res = PoseSpace::default().resolution();
    let mut cell = PoseCell::from_pose(&pose);
    for d in [Dim::Azimuth, Dim::Elevation, Dim::Depth, Dim::U, Dim::V] {
        let w = res[d as usize];
        cell = cell
            .with(d, Interval::new(pose.get(d) - w / 2.0, pose.get(d) + w / 2.0).expect("ordered"));
    }
    let mut g = c.benchmark_group("hog3d");
    g.sample_size(30);
    g.bench_function("hog/500x375", |b| b.iter(|| hog(&img, &HogParams::default())));
    g.bench_function(format!("f_det/{m}"), |b| b.iter(|| model.f_det(&map, &pose)));
    g.bench_function(format!("bound/{m}"), |b| b.iter(|| model.bound_det(&map, &cell)));
    // The mean-sedan wireframe (1 485 primitives in 522 straight runs, most
    // of one to three) on its committed 320×240 scene, leaf-sized cells
    // at its true pose.
    let synth = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/synth");
    let text = std::fs::read_to_string(synth.join("mean_sedan.obj")).expect("mean sedan");
    let sedan = Wireframe::from_mesh(
        &TriMesh::from_obj_str(&text).expect("mesh"),
        &ExtractParams::default(),
    )
    .expect("wireframe");
    let n = sedan.primitives.len();
    let scene = image::open(synth.join("scene.png")).expect("scene").to_rgb8();
    let at: Vec<f64> = std::fs::read_to_string(synth.join("scene_pose.txt"))
        .expect("pose")
        .split_whitespace()
        .map(|s| s.parse().expect("number"))
        .collect();
    let at = Pose::from_array([at[0], at[1], at[2], at[3], at[4], at[5]]);
    let sedan =
        ShapeModel::new(sedan, Camera::new(scene.width(), scene.height()).expect("camera"), 8);
    let scene_map = MatchMap::new(&hog(&scene, &HogParams::default()).expect("hog"), None);
    let mut leaf = PoseCell::from_pose(&at);
    for d in [Dim::Azimuth, Dim::Elevation, Dim::Depth, Dim::U, Dim::V] {
        let w = res[d as usize];
        leaf =
            leaf.with(d, Interval::new(at.get(d) - w / 2.0, at.get(d) + w / 2.0).expect("ordered"));
    }
    g.bench_function(format!("bound_sedan/{n}"), |b| b.iter(|| sedan.bound_det(&scene_map, &leaf)));
    // The same cell through a filled cache (a search's hit: what depends
    // on u, v alone).
    let cache = hog3d::BoundCache::default();
    sedan.bound_det_cached(&scene_map, &leaf, &cache);
    g.bench_function(format!("bound_sedan_hit/{n}"), |b| {
        b.iter(|| sedan.bound_det_cached(&scene_map, &leaf, &cache))
    });
    // Masking: from scratch, and in place after a small change (a disc
    // grown by 4 pixels, as between two alternating-minimisation steps).
    let disc = |r: f64| -> Vec<bool> {
        (0..500 * 375)
            .map(|i| ((i % 500) as f64 - 250.0).hypot((i / 500) as f64 - 190.0) < r)
            .collect()
    };
    let (m0, m1) = (disc(100.0), disc(104.0));
    g.bench_function("masked/500x375", |b| {
        b.iter(|| map.masked(&m0, 500, 375, 8).map(|m| m.width()))
    });
    let mut live = map.masked(&m0, 500, 375, 8).expect("mask");
    let mut flip = false;
    g.bench_function("remask/500x375", |b| {
        b.iter(|| {
            flip = !flip;
            live.remask(&map, if flip { &m1 } else { &m0 }, 500, 375, 8)
        })
    });
    let pts: Vec<DVec3> = model.wireframe().primitives.iter().map(|q| q.p).collect();
    let dirs: Vec<(DVec3, geometry::PolarXY)> = model
        .wireframe()
        .primitives
        .iter()
        .map(|q| (q.e, geometry::PolarXY::new(q.e.x, q.e.y)))
        .collect();
    let proj = geometry::IntervalProjector::new(Camera::new(500, 375).expect("camera"), &pts);
    let mut out = Vec::new();
    g.bench_function(format!("project_edges/{m}"), |b| {
        b.iter(|| {
            proj.project_edges(&cell, &dirs, &mut out);
            out.len()
        })
    });
    g.finish();
}

criterion_group!(hog3d_benches, benches);
criterion_main!(hog3d_benches);
