//! Criterion benchmarks of the branch and bound itself. The objective is a
//! few flops (a Lipschitz function with a loose bound, so many cells are
//! expanded), so the time per expanded cell — reported as throughput in
//! cells — is the search's own overhead: decoding, splitting, queue work
//! and four objective calls of a few nanoseconds each.
//!
//! `bnb/expand/lipschitz` on the paper's space; `bnb/exhaustive/32768`
//! for the oracle. The bytes per queued cell are printed once.
#![allow(missing_docs, clippy::print_stderr)]

use bnb_pose::{exhaustive, search, SearchParams};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use geometry::{Dim, PoseSpace};

// The test suite's toy objectives; the bench uses `Lipschitz`.
#[allow(dead_code, unreachable_pub, clippy::unwrap_used)]
#[path = "../tests/it/toys.rs"]
mod toys;
use toys::Lipschitz;

fn benches(c: &mut Criterion) {
    let space = PoseSpace::default();
    let obj = Lipschitz { c: [0.3, 1.2, 0.0, 20.0, 0.1, -0.1], l: [1.0, 1.0, 1.0, 0.1, 2.0, 2.0] };
    let params = SearchParams { fail_on_unsound_bound: false, ..SearchParams::default() };
    let (_, info) = search(&obj, &space, &params).expect("search runs");
    eprintln!(
        "bnb: expanded {} of {} leaves, queue peak {} cells x {} bytes",
        info.expanded,
        space.leaf_count(),
        info.queue_peak,
        info.queued_cell_bytes
    );
    let mut group = c.benchmark_group("bnb");
    group.sample_size(20);
    group.throughput(Throughput::Elements(info.expanded));
    group.bench_function("expand/lipschitz", |b| b.iter(|| search(&obj, &space, &params)));
    for batch in [4usize, 16] {
        let p = SearchParams { batch, ..params.clone() };
        let (_, i) = search(&obj, &space, &p).expect("search runs");
        group.throughput(Throughput::Elements(i.expanded));
        group.bench_function(format!("expand/lipschitz-batch{batch}"), |b| {
            b.iter(|| search(&obj, &space, &p))
        });
    }
    let mut res = space.resolution();
    res[Dim::Azimuth as usize] = std::f64::consts::TAU / 16.0;
    res[Dim::Depth as usize] = 46.0 / 8.0;
    res[Dim::U as usize] = 55f64.to_radians() / 8.0;
    res[Dim::V as usize] = 55f64.to_radians() / 8.0;
    let small = PoseSpace::new(space.root(), res).expect("valid space");
    group.throughput(Throughput::Elements(small.leaf_count()));
    group.bench_function("exhaustive/32768", |b| b.iter(|| exhaustive(&obj, &small, 1 << 20)));
    group.finish();
}

criterion_group!(bnb_benches, benches);
criterion_main!(bnb_benches);
