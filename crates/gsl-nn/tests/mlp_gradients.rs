//! The hand-written MLP against an independent f64 implementation: forward values, and
//! backward gradients against central finite differences.

use gsl_nn::mlp::{orthogonal, Cache, Mlp};
use rand::{Rng, SeedableRng};

/// Plain-loop f64 forward pass over the same flat parameter layout ([in × out] weights, then bias).
fn reference_forward(sizes: &[usize], params: &[f64], x: &[f64], batch: usize) -> Vec<f64> {
    let mut a = x.to_vec();
    let mut at = 0;
    for l in 0..sizes.len() - 1 {
        let (inp, out) = (sizes[l], sizes[l + 1]);
        let (w, b) = (&params[at..at + inp * out], &params[at + inp * out..at + inp * out + out]);
        at += inp * out + out;
        let mut z = vec![0.0; batch * out];
        for r in 0..batch {
            for o in 0..out {
                let mut s = b[o];
                for i in 0..inp {
                    s += a[r * inp + i] * w[i * out + o];
                }
                z[r * out + o] = if l + 2 < sizes.len() { s.tanh() } else { s };
            }
        }
        a = z;
    }
    a
}

#[test]
fn forward_and_gradients_match_finite_differences() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // Batch 4 runs the thin-product loops, batch 24 with 20-wide layers runs sgemm.
    for (sizes, batch) in
        [(vec![5, 7, 6, 3], 4), (vec![4, 9, 1], 4), (vec![3, 2], 4), (vec![5, 20, 18, 3], 24)]
    {
        let mlp = Mlp::new(&sizes);
        let params: Vec<f32> = (0..mlp.num_params).map(|_| rng.random_range(-0.8..0.8)).collect();
        let x: Vec<f32> = (0..batch * sizes[0]).map(|_| rng.random_range(-1.5..1.5)).collect();
        let c: Vec<f32> = (0..batch * mlp.output_dim()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut cache = Cache::default();
        mlp.forward(&params, &x, batch, &mut cache);
        let p64: Vec<f64> = params.iter().map(|&v| f64::from(v)).collect();
        let x64: Vec<f64> = x.iter().map(|&v| f64::from(v)).collect();
        let reference = reference_forward(&sizes, &p64, &x64, batch);
        for (a, b) in cache.output().iter().zip(&reference) {
            assert!((f64::from(*a) - b).abs() < 1e-5, "forward {a} vs {b}");
        }
        let mut grads = vec![0.0f32; mlp.num_params];
        mlp.backward(&params, &cache, &c, &mut grads, &mut Vec::new());
        let loss = |p: &[f64]| -> f64 {
            reference_forward(&sizes, p, &x64, batch).iter().zip(&c).map(|(o, c)| o * f64::from(*c)).sum()
        };
        let h = 1e-6;
        for k in 0..mlp.num_params {
            let (mut up, mut down) = (p64.clone(), p64.clone());
            up[k] += h;
            down[k] -= h;
            let numeric = (loss(&up) - loss(&down)) / (2.0 * h);
            let analytic = f64::from(grads[k]);
            assert!(
                (analytic - numeric).abs() < 1e-4 + 1e-3 * numeric.abs(),
                "{sizes:?} param {k}: {analytic} vs {numeric}"
            );
        }
    }
}

#[test]
fn backward_accumulates_and_orthogonal_init_is_orthogonal() {
    let mlp = Mlp::new(&[3, 4, 2]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let params = mlp.init(1.0, &mut rng);
    let x = [0.1, -0.2, 0.3, 0.5, 0.0, -1.0];
    let mut cache = Cache::default();
    mlp.forward(&params, &x, 2, &mut cache);
    let g_out = [1.0, -1.0, 0.5, 0.25];
    let mut once = vec![0.0; mlp.num_params];
    mlp.backward(&params, &cache, &g_out, &mut once, &mut Vec::new());
    let mut twice = vec![0.0; mlp.num_params];
    mlp.backward(&params, &cache, &g_out, &mut twice, &mut Vec::new());
    mlp.backward(&params, &cache, &g_out, &mut twice, &mut Vec::new());
    for (a, b) in once.iter().zip(&twice) {
        assert!((2.0 * a - b).abs() < 1e-6);
    }
    for (rows, cols) in [(6, 3), (3, 6), (5, 5)] {
        let q = orthogonal(rows, cols, &mut rng);
        let small = rows.min(cols);
        for i in 0..small {
            for j in 0..small {
                // Dot products of the orthonormal side.
                let dot: f32 = if rows >= cols {
                    (0..rows).map(|r| q[r * cols + i] * q[r * cols + j]).sum()
                } else {
                    (0..cols).map(|c| q[i * cols + c] * q[j * cols + c]).sum()
                };
                assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-5);
            }
        }
    }
}

#[test]
fn fast_tanh_matches_libm() {
    let mut worst = 0.0f32;
    for i in -200_000..=200_000 {
        let x = i as f32 * 1e-4;
        worst = worst.max((gsl_nn::tanh(x) - x.tanh()).abs());
    }
    for x in [-1e6f32, -30.0, 30.0, 1e6] {
        assert!((gsl_nn::tanh(x) - x.tanh()).abs() < 1e-6);
    }
    assert!(worst < 1e-6, "max |fast tanh − tanh| = {worst}");
}
