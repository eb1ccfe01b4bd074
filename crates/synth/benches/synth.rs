//! Criterion benchmarks: `synth/scene/500x375` (one default scene, one
//! thread), `synth/car/build` (a blueprint car's mesh).
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use synth::{render_scene, CarParams, SceneParams};

fn benches(c: &mut Criterion) {
    let params = SceneParams::default();
    let mut g = c.benchmark_group("synth");
    g.sample_size(20);
    let mut seed = 0u64;
    g.bench_function("scene/500x375", |b| {
        b.iter(|| {
            seed += 1;
            render_scene(&params, seed % 16).map(|s| s.car_pixels())
        })
    });
    g.bench_function("car/build", |b| {
        b.iter(|| CarParams::mean_sedan().build().map(|m| m.parts.len()))
    });
    g.finish();
}

criterion_group!(synth_benches, benches);
criterion_main!(synth_benches);
