//! The matrix kernels against plain f64 loops, on shapes either side of the thin/sgemm switch,
//! and Adam's fused, split update against the textbook formula.

use gsl_nn::adam::{clip_grad_norm, Adam};
use gsl_nn::kernels::{
    gemm_nn, gemm_nn_into, gemm_nn_small, gemm_nt, gemm_nt_into, gemm_nt_small, gemm_tn, gemm_tn_small,
    sum_squares,
};
use rand::{Rng, SeedableRng};

type Kernel = fn(usize, usize, usize, &[f32], &[f32], &mut [f32]);

fn random(rng: &mut impl Rng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
}

/// C + op(A)·op(B) in f64; `ta`/`tb`: A is stored [k×m] / B is stored [n×k].
#[allow(clippy::too_many_arguments)]
fn reference(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &[f32], ta: bool, tb: bool) -> Vec<f64> {
    let mut out: Vec<f64> = c.iter().map(|&v| f64::from(v)).collect();
    for i in 0..m {
        for j in 0..n {
            for p in 0..k {
                let x = if ta { a[p * m + i] } else { a[i * k + p] };
                let y = if tb { b[j * k + p] } else { b[p * n + j] };
                out[i * n + j] += f64::from(x) * f64::from(y);
            }
        }
    }
    out
}

fn close(name: &str, (m, k, n): (usize, usize, usize), got: &[f32], want: &[f64]) {
    let tol = 4e-5 * (k as f64).sqrt();
    for (i, (got, want)) in got.iter().zip(want).enumerate() {
        assert!((f64::from(*got) - want).abs() < tol, "{name} {m}x{k}x{n} [{i}]: {got} vs {want}");
    }
}

#[test]
fn every_product_path_matches_f64_loops() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let shapes = [
        (1, 5, 3),
        (4, 256, 256),
        (3, 17, 33),
        (7, 3, 40),
        (40, 3, 64),
        (33, 64, 1),
        (64, 1, 48),
        (50, 40, 24),
        (20, 30, 8),
    ];
    let kernels: [(&str, Kernel, bool, bool); 6] = [
        ("gemm_nn", gemm_nn, false, false),
        ("gemm_nn_small", gemm_nn_small, false, false),
        ("gemm_tn", gemm_tn, true, false),
        ("gemm_tn_small", gemm_tn_small, true, false),
        ("gemm_nt", gemm_nt, false, true),
        ("gemm_nt_small", gemm_nt_small, false, true),
    ];
    for &(m, k, n) in &shapes {
        for &(name, f, ta, tb) in &kernels {
            let (a, b, c0) = (random(&mut rng, m * k), random(&mut rng, k * n), random(&mut rng, m * n));
            let mut c = c0.clone();
            f(m, k, n, &a, &b, &mut c);
            let want = reference(m, k, n, &a, &b, &c0, ta, tb);
            close(name, (m, k, n), &c, &want);
        }
        // The overwriting forms ignore what C held (NaN here).
        let (a, b) = (random(&mut rng, m * k), random(&mut rng, k * n));
        let zero = vec![0.0; m * n];
        for (name, f, tb) in
            [("gemm_nn_into", gemm_nn_into as Kernel, false), ("gemm_nt_into", gemm_nt_into, true)]
        {
            let mut c = vec![f32::NAN; m * n];
            f(m, k, n, &a, &b, &mut c);
            close(name, (m, k, n), &c, &reference(m, k, n, &a, &b, &zero, false, tb));
        }
    }
}

#[test]
fn adam_matches_the_textbook_update_and_clipping_scales_to_the_bound() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    // Long enough that the step is split across two threads.
    let n = 70_001;
    let p0 = random(&mut rng, n);
    let mut adam = Adam::new(n);
    let mut p = p0.clone();
    let (mut m, mut v) = (vec![0.0f64; n], vec![0.0f64; n]);
    let mut want: Vec<f64> = p0.iter().map(|&x| f64::from(x)).collect();
    for t in 1..=3 {
        let g = random(&mut rng, n);
        adam.step(&mut p, &g, 1e-3);
        for i in 0..n {
            let g = f64::from(g[i]);
            m[i] = 0.9 * m[i] + 0.1 * g;
            v[i] = 0.999 * v[i] + 0.001 * g * g;
            let (mh, vh) = (m[i] / (1.0 - 0.9f64.powi(t)), v[i] / (1.0 - 0.999f64.powi(t)));
            want[i] -= 1e-3 * mh / (vh.sqrt() + 1e-5);
        }
    }
    for i in 0..n {
        assert!((f64::from(p[i]) - want[i]).abs() < 1e-6, "param {i}: {} vs {}", p[i], want[i]);
    }
    let mut g = random(&mut rng, n);
    let norm = clip_grad_norm(&mut g, 0.5);
    assert!(norm > 100.0);
    assert!((sum_squares(&g).sqrt() - 0.5).abs() < 1e-4);
}
