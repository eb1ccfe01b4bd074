//! Criterion benchmarks on a synthetic 500×375 image (smooth regions with
//! texture, generated here): `superpixel/quickshift/k2d10/500x375`,
//! `superpixel/quickshift/k5d20/500x375`, `superpixel/slic/n400/500x375`,
//! `superpixel/graph/500x375`.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use image::{Rgb, RgbImage};
use superpixel::{quickshift, slic, QuickshiftParams, RegionGraph, SlicParams};

fn scene(w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let (xf, yf) = (x as f64, y as f64);
        let sky = yf < 0.5 * h as f64;
        let car = ((xf - 250.0) / 140.0).powi(2) + ((yf - 230.0) / 50.0).powi(2) < 1.0;
        let tex = 18.0 * (xf / 3.1 + 2.0 * (yf / 5.3).sin()).sin();
        let c = if car {
            [160.0, 30.0, 40.0]
        } else if sky {
            [120.0 + 0.2 * yf, 170.0, 235.0]
        } else {
            [70.0 + tex, 120.0 + tex, 50.0]
        };
        Rgb(c.map(|v: f64| v.clamp(0.0, 255.0) as u8))
    })
}

fn benches(c: &mut Criterion) {
    let img = scene(500, 375);
    let mut g = c.benchmark_group("superpixel");
    g.sample_size(10);
    let k2 = QuickshiftParams::default();
    g.bench_function("quickshift/k2d10/500x375", |b| b.iter(|| quickshift(&img, &k2)));
    let k5 = QuickshiftParams { kernel_size: 5.0, max_dist: 20.0, ..QuickshiftParams::default() };
    g.bench_function("quickshift/k5d20/500x375", |b| b.iter(|| quickshift(&img, &k5)));
    g.bench_function("slic/n400/500x375", |b| b.iter(|| slic(&img, &SlicParams::default())));
    let seg = quickshift(&img, &k2).expect("segments");
    g.bench_function("graph/500x375", |b| b.iter(|| RegionGraph::build(&seg, &img)));
    g.finish();
}

criterion_group!(superpixel_benches, benches);
criterion_main!(superpixel_benches);
