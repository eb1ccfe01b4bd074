//! Benchmarks of the detector: `detector/detect/320x240` (the whole
//! pyramid of one image with a detector trained on a few synthetic scenes).

#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion};
use detector::{Detector, DetectorImage, DetectorParams};
use synth::SceneParams;

fn bench(c: &mut Criterion) {
    let params = SceneParams { width: 320, height: 240, ..SceneParams::default() };
    let scenes: Vec<_> =
        (0..12u64).map(|k| synth::render_scene(&params, 700 + k).expect("a scene")).collect();
    let imgs: Vec<DetectorImage<'_>> = scenes[..10]
        .iter()
        .map(|s| DetectorImage {
            image: &s.image,
            boxes: s.bbox.map(|b| b.map(f64::from)).into_iter().collect(),
            ignore: vec![],
        })
        .collect();
    let dp = DetectorParams { components: 2, hard_negative_images: 4, ..DetectorParams::default() };
    let det = Detector::train(&imgs, &dp).expect("a detector");
    c.bench_function("detector/detect/320x240", |b| {
        b.iter(|| det.detect(&scenes[11].image).expect("detections"))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
