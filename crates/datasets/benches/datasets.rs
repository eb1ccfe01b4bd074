//! Criterion benchmark `datasets/load_sample/500x375`: decode one sample
//! (the JPEG image, the SBD mask, with the PASCAL3D+ record already read by
//! the join) of a dataset written here; and `datasets/join/1` (the join,
//! which reads the records).
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use datasets::{
    paper_split, write_dataset, ImageEncoding, PoseConversion, Sample, Split, WriteParams,
};
use geometry::Pose;
use image::{Rgb, RgbImage};

fn benches(c: &mut Criterion) {
    let (w, h) = (500u32, 375u32);
    let image = RgbImage::from_fn(w, h, |x, y| {
        let f = |a: f64| (127.0 + 120.0 * a.sin()) as u8;
        Rgb([f(x as f64 / 9.0 + y as f64 / 17.0), f(y as f64 / 5.0), f((x * y) as f64 / 500.0)])
    });
    let mask = (0..(w * h) as usize)
        .map(|i| (100..400).contains(&(i % 500)) && (120..300).contains(&(i / 500)))
        .collect();
    let s = Sample {
        id: "2008_000001".into(),
        image,
        mask,
        pose: Pose { azimuth: 0.5, elevation: 1.0, tilt: 0.0, depth: 8.0, u: 0.0, v: 0.0 },
        bbox: [100.0, 120.0, 399.0, 299.0],
        truncated: false,
        occluded: false,
        difficult: false,
    };
    let dir = std::env::temp_dir().join(format!("datasets-bench-{}", std::process::id()));
    let params = WriteParams { images: ImageEncoding::Jpeg(90), ..WriteParams::default() };
    let roots = write_dataset(&dir, &[s], &[], None, &params).expect("write");
    let conv = PoseConversion::default();
    let (refs, _) = paper_split(&roots, Split::Train, &conv).expect("join");
    let mut g = c.benchmark_group("datasets");
    g.sample_size(30);
    g.bench_function("load_sample/500x375", |b| b.iter(|| refs[0].load().map(|s| s.mask.len())));
    g.bench_function("join/1", |b| {
        b.iter(|| paper_split(&roots, Split::Train, &conv).map(|r| r.0.len()))
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(datasets_benches, benches);
criterion_main!(datasets_benches);
