//! Criterion benchmark `appearance/unaries/500x375`: features and
//! prediction of one 500×375 image with its Quick shift superpixels (the
//! per-image cost of the unaries; target ≤ 150 ms), for a model trained
//! here on two generated images.
#![allow(missing_docs)]

use appearance::{TrainingImage, UnaryModel, UnaryParams};
use criterion::{criterion_group, criterion_main, Criterion};
use image::{Rgb, RgbImage};
use superpixel::{quickshift, QuickshiftParams, RegionGraph};

fn scene(k: u32) -> (RgbImage, Vec<bool>) {
    let (w, h) = (500u32, 375u32);
    let inside = |x: u32, y: u32| {
        let (dx, dy) = ((x as f64 - 250.0 - 20.0 * k as f64) / 150.0, (y as f64 - 200.0) / 70.0);
        dx * dx + dy * dy < 1.0
    };
    let img = RgbImage::from_fn(w, h, |x, y| {
        let f = |a: f64| (127.0 + 100.0 * a.sin()) as u8;
        if inside(x, y) {
            Rgb([f(x as f64 / 3.0) / 2 + 100, 30, f(y as f64 / 4.0) / 3])
        } else {
            Rgb([f(x as f64 / 9.0 + y as f64 / 17.0), f(y as f64 / 5.0), f((x * y) as f64 / 500.0)])
        }
    });
    let mask = (0..w * h).map(|i| inside(i % w, i / w)).collect();
    (img, mask)
}

fn benches(c: &mut Criterion) {
    let prepared: Vec<_> = (0..2)
        .map(|k| {
            let (img, mask) = scene(k);
            let seg = quickshift(&img, &QuickshiftParams::default()).expect("superpixels");
            let graph = RegionGraph::build(&seg, &img).expect("graph");
            (img, mask, seg, graph)
        })
        .collect();
    let train: Vec<TrainingImage<'_>> = prepared
        .iter()
        .map(|(img, mask, seg, graph)| TrainingImage {
            image: img,
            segmentation: seg,
            graph,
            mask,
            void: None,
        })
        .collect();
    let params = UnaryParams { rounds: 200, holdout_fraction: 0.0, ..UnaryParams::default() };
    let (model, _) = UnaryModel::train(&train, &params).expect("train");
    let (img, _, seg, graph) = &prepared[1];
    let mut g = c.benchmark_group("appearance");
    g.sample_size(20);
    g.bench_function("unaries/500x375", |b| {
        b.iter(|| model.unaries(img, seg, graph).map(|u| u.len()))
    });
    g.finish();
}

criterion_group!(appearance_benches, benches);
criterion_main!(appearance_benches);
