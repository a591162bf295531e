//! `cargo bench -p gsl-nn`: products of a PPO step at the paper's sizes, each through our row
//! loops and through matrixmultiply's sgemm (why thin shapes take the loops and the big one does
//! not).

use criterion::{criterion_group, criterion_main, Criterion};
use gsl_nn::kernels::{gemm_nn_small, gemm_tn_small};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

fn random(rng: &mut impl Rng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
}

/// C += op(A) · B through sgemm; `ta`: A is stored [k×m].
#[allow(clippy::too_many_arguments)]
fn sgemm(m: usize, k: usize, n: usize, a: &[f32], ta: bool, b: &[f32], c: &mut [f32]) {
    let (rsa, csa) = if ta { (1, m as isize) } else { (k as isize, 1) };
    // SAFETY: the slices hold [m×k] (or [k×m]), [k×n] and [m×n] values.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            rsa,
            csa,
            b.as_ptr(),
            n as isize,
            1,
            1.0,
            c.as_mut_ptr(),
            n as isize,
            1,
        )
    }
}

fn products(c: &mut Criterion) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut group = c.benchmark_group("product");
    group.sample_size(30).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    // (m, k, n): collect's batch of 4 through the hidden layer, the value head, the big layer.
    for (m, k, n) in [(4, 256, 256), (400, 256, 1), (400, 256, 256)] {
        let (a, b, mut out) = (random(&mut rng, m * k), random(&mut rng, k * n), vec![0.0; m * n]);
        group.bench_function(format!("nn {m}x{k}x{n} row loops"), |bench| {
            bench.iter(|| gemm_nn_small(m, k, n, black_box(&a), black_box(&b), &mut out))
        });
        group.bench_function(format!("nn {m}x{k}x{n} sgemm"), |bench| {
            bench.iter(|| sgemm(m, k, n, black_box(&a), false, black_box(&b), &mut out))
        });
    }
    // The input layer's weight gradient: inputsᵀ [3×400] · δ [400×256].
    let (m, k, n) = (3, 400, 256);
    let (a, b, mut out) = (random(&mut rng, k * m), random(&mut rng, k * n), vec![0.0; m * n]);
    group.bench_function("tn 3x400x256 row loops", |bench| {
        bench.iter(|| gemm_tn_small(m, k, n, black_box(&a), black_box(&b), &mut out))
    });
    group.bench_function("tn 3x400x256 sgemm", |bench| {
        bench.iter(|| sgemm(m, k, n, black_box(&a), true, black_box(&b), &mut out))
    });
    group.finish();
}

criterion_group!(benches, products);
criterion_main!(benches);
