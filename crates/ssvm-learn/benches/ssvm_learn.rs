//! Criterion benchmarks of BCFW on a synthetic multiclass problem of the
//! size of `../shared/peers` `ssvm_train.txt` (2000 examples, 64 features,
//! 10 classes): `ssvm/bcfw/5-passes/2000x64x10` (sequential, unconstrained
//! and `w ≥ 0`) and `ssvm/gap/2000x64x10` (one duality-gap pass).
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use ssvm_learn::{bcfw, BcfwParams, Example, Multiclass, Sampling};
use std::ops::ControlFlow;

fn data(n: usize, d: usize, k: usize) -> Vec<Example> {
    let mut s = 0x1234_5678_9abc_def0u64;
    let mut r = move || {
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        (s.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let centres: Vec<Vec<f64>> = (0..k).map(|_| (0..d).map(|_| r()).collect()).collect();
    (0..n).map(|i| (centres[i % k].iter().map(|c| c + 2.0 * r()).collect(), i % k)).collect()
}

fn benches(c: &mut Criterion) {
    let (n, d, k) = (2000, 64, 10);
    let train = data(n, d, k);
    let model = Multiclass::new(k, d).expect("valid shape");
    let mut group = c.benchmark_group("ssvm");
    group.sample_size(10);
    for nonneg in [false, true] {
        let p = BcfwParams {
            max_passes: 5,
            gap_check: 0,
            sampling: Sampling::Permutation,
            nonneg,
            ..BcfwParams::default()
        };
        let name =
            if nonneg { "bcfw/5-passes-nonneg/2000x64x10" } else { "bcfw/5-passes/2000x64x10" };
        group.bench_function(name, |b| {
            b.iter(|| bcfw(&model, &train, &p, |_| ControlFlow::Continue(())).expect("trains"))
        });
    }
    // max_passes = 0: only the final gap pass runs.
    let p = BcfwParams { max_passes: 0, ..BcfwParams::default() };
    group.bench_function("gap/2000x64x10", |b| {
        b.iter(|| bcfw(&model, &train, &p, |_| ControlFlow::Continue(())).expect("trains"))
    });
    group.finish();
}

criterion_group!(ssvm_benches, benches);
criterion_main!(ssvm_benches);
