//! Criterion benchmarks of the max-flow on synthetic vision graphs of the
//! sizes of `../shared/peers/gen_inputs.py` (generated here, so the bench
//! needs no files): `maxflow/grid4/500x375`, `maxflow/grid8/500x375`,
//! `maxflow/planar/20000`.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use maxflow::Graph;

/// xorshift64*: deterministic, dependency-free.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A segmentation-like grid: a smooth "object" blob with noise gives the
/// t-links, a contrast-sensitive Potts term the n-links.
fn grid(w: usize, h: usize, eight: bool, lambda: f64, sigma: f64) -> Graph<i64> {
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    let img: Vec<f64> = (0..w * h)
        .map(|k| {
            let (x, y) = ((k % w) as f64, (k / w) as f64);
            let dx = (x - 0.55 * w as f64) / (0.25 * w as f64);
            let dy = (y - 0.6 * h as f64) / (0.18 * h as f64);
            let inside = if dx * dx + dy * dy < 1.0 { 150.0 } else { 90.0 };
            inside + 20.0 * (x / 9.0).sin() + 25.0 * rng.next_f64()
        })
        .collect();
    let mut g = Graph::<i64>::with_capacity(w * h, w * h * if eight { 4 } else { 2 });
    g.add_nodes(w * h);
    for (k, &v) in img.iter().enumerate() {
        let fg = -((v - 150.0) / 30.0).powi(2) / 2.0;
        let bg = -((v - 90.0) / 30.0).powi(2) / 2.0;
        g.add_tweights(k, (-bg * 10.0) as i64, (-fg * 10.0) as i64).expect("valid node");
    }
    let mut edge = |a: usize, b: usize, dist: f64| {
        let d = img[a] - img[b];
        let c = (lambda * (-d * d / (2.0 * sigma * sigma)).exp() / dist).round() as i64;
        g.add_edge(a, b, c, c).expect("valid edge");
    };
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if x + 1 < w {
                edge(k, k + 1, 1.0);
            }
            if y + 1 < h {
                edge(k, k + w, 1.0);
            }
            if eight && y + 1 < h {
                if x + 1 < w {
                    edge(k, k + w + 1, std::f64::consts::SQRT_2);
                }
                if x > 0 {
                    edge(k, k + w - 1, std::f64::consts::SQRT_2);
                }
            }
        }
    }
    g
}

/// A superpixel-like planar graph: a jittered triangulated grid of `n`
/// nodes with random unaries and pairwise weights.
fn planar(n: usize) -> Graph<i64> {
    let side = (n as f64).sqrt().ceil() as usize;
    let mut rng = Rng(0x0ddb_a11c_0ffe_e000);
    let mut g = Graph::<i64>::with_capacity(n, 3 * n);
    g.add_nodes(n);
    for k in 0..n {
        let s = (rng.next_f64() * 100.0) as i64;
        let t = (rng.next_f64() * 100.0) as i64;
        g.add_tweights(k, s, t).expect("valid node");
    }
    for k in 0..n {
        let (x, y) = (k % side, k / side);
        let mut link = |j: usize, rng: &mut Rng| {
            if j < n {
                let c = (rng.next_f64() * 60.0) as i64;
                g.add_edge(k, j, c, c).expect("valid edge");
            }
        };
        if x + 1 < side {
            link(k + 1, &mut rng);
        }
        link(k + side, &mut rng);
        if x + 1 < side && y % 2 == 0 {
            link(k + side + 1, &mut rng);
        }
    }
    g
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("maxflow");
    group.sample_size(20);
    let g4 = grid(500, 375, false, 50.0, 10.0);
    group.bench_function("grid4/500x375", |b| {
        b.iter_batched(|| g4.clone(), |mut g| g.maxflow(), BatchSize::LargeInput)
    });
    let g8 = grid(500, 375, true, 150.0, 20.0);
    group.bench_function("grid8/500x375", |b| {
        b.iter_batched(|| g8.clone(), |mut g| g.maxflow(), BatchSize::LargeInput)
    });
    let p = planar(20_000);
    group.bench_function("planar/20000", |b| {
        b.iter_batched(|| p.clone(), |mut g| g.maxflow(), BatchSize::LargeInput)
    });
    group.finish();
}

criterion_group!(maxflow_benches, benches);
criterion_main!(maxflow_benches);
