//! `cargo bench -p gsl-partition`: every method at n = 60, 1,000, 10,000 and k = 4, 16 on
//! uniform 2-D points (the paper's PCA dimension), n_init = 10.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gsl_partition::{synthetic::uniform, Method, Partition};
use std::hint::black_box;
use std::time::Duration;

fn partition_methods(c: &mut Criterion) {
    for n in [60, 1_000, 10_000] {
        let points = uniform(n, 2, 42);
        let mut group = c.benchmark_group(format!("partition/n={n}"));
        group.sample_size(10).warm_up_time(Duration::from_millis(300));
        group.measurement_time(Duration::from_secs(if n >= 10_000 { 4 } else { 2 }));
        for k in [4, 16] {
            for method in Method::ALL {
                group.bench_with_input(BenchmarkId::new(method.name(), format!("k={k}")), &k, |b, &k| {
                    b.iter(|| Partition::by_method(method, black_box(&points), k, 0, 10).unwrap())
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, partition_methods);
criterion_main!(benches);
