//! A tanh MLP with a hand-written forward and backward pass on `kernels` (matrixmultiply's
//! sgemm for the big products, row loops for the thin ones).
//!
//! Written by hand because a general framework's per-op overhead dominates at PPO's sizes
//! (40→256→256→8, batch 400): one fused pass here is three GEMMs forward and five backward,
//! with no graph, no allocation per op, and parameters in one flat buffer that Adam, gradient
//! clipping and checkpoints treat as a single vector. Gradients are checked against finite
//! differences of an independent f64 implementation (tests/mlp_gradients.rs).

use crate::kernels;
use rand::Rng;
use rand_distr::StandardNormal;

/// Layer sizes and where each layer's weights live in the flat parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    pub sizes: Vec<usize>,
    /// Offsets of (weight [in × out], bias [out]) per layer.
    offsets: Vec<(usize, usize)>,
    pub num_params: usize,
}

/// Activations kept from a forward pass for the backward pass.
#[derive(Debug, Clone, Default)]
pub struct Cache {
    pub batch: usize,
    /// a_0 = input, a_l = tanh(z_l) for hidden layers, a_L = output (linear).
    pub acts: Vec<Vec<f32>>,
}

impl Cache {
    pub fn output(&self) -> &[f32] {
        self.acts.last().expect("forward ran")
    }
}

impl Mlp {
    pub fn new(sizes: &[usize]) -> Mlp {
        assert!(sizes.len() >= 2, "an MLP needs input and output sizes");
        let mut offsets = Vec::new();
        let mut at = 0;
        for w in sizes.windows(2) {
            offsets.push((at, at + w[0] * w[1]));
            at += w[0] * w[1] + w[1];
        }
        Mlp { sizes: sizes.to_vec(), offsets, num_params: at }
    }

    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }
    pub fn output_dim(&self) -> usize {
        *self.sizes.last().unwrap()
    }
    pub fn num_layers(&self) -> usize {
        self.offsets.len()
    }
    /// (weight, bias) ranges of layer `l` in the flat vector.
    pub fn layer_ranges(&self, l: usize) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let (w, b) = self.offsets[l];
        let out = self.sizes[l + 1];
        (w..b, b..b + out)
    }

    /// CleanRL's initialisation: orthogonal weights (gain √2 for hidden layers, `out_gain` for
    /// the last), zero biases.
    pub fn init(&self, out_gain: f32, rng: &mut impl Rng) -> Vec<f32> {
        let mut params = vec![0.0; self.num_params];
        for l in 0..self.num_layers() {
            let (inp, out) = (self.sizes[l], self.sizes[l + 1]);
            let gain = if l + 1 == self.num_layers() { out_gain } else { 2f32.sqrt() };
            let q = orthogonal(out, inp, rng); // torch's weight layout [out × in]
            let (w, _) = self.layer_ranges(l);
            for i in 0..inp {
                for o in 0..out {
                    params[w.start + i * out + o] = gain * q[o * inp + i];
                }
            }
        }
        params
    }

    /// Forward pass over a batch (`x`: [batch × input_dim]).
    pub fn forward(&self, params: &[f32], x: &[f32], batch: usize, cache: &mut Cache) {
        assert_eq!(x.len(), batch * self.input_dim(), "input shape");
        cache.batch = batch;
        cache.acts.resize(self.sizes.len(), Vec::new());
        cache.acts[0].clear();
        cache.acts[0].extend_from_slice(x);
        for l in 0..self.num_layers() {
            let (inp, out) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.layer_ranges(l);
            let (prev, rest) = cache.acts.split_at_mut(l + 1);
            let z = &mut rest[0];
            // Same length on every call of a training loop: no fill, the product overwrites.
            z.resize(batch * out, 0.0);
            kernels::gemm_nn_into(batch, inp, out, &prev[l], &params[w], z);
            if l + 1 < self.num_layers() {
                kernels::bias_tanh(z, &params[b]);
            } else {
                kernels::add_bias(z, &params[b]);
            }
        }
    }

    /// Backward pass: accumulates dLoss/dparams into `grads` given dLoss/doutput. `scratch`
    /// holds the two δ buffers between calls (grown once, never cleared).
    pub fn backward(
        &self,
        params: &[f32],
        cache: &Cache,
        grad_out: &[f32],
        grads: &mut [f32],
        scratch: &mut Vec<f32>,
    ) {
        let batch = cache.batch;
        assert_eq!(grad_out.len(), batch * self.output_dim(), "gradient shape");
        let widest = self.sizes[1..self.sizes.len() - 1].iter().copied().max().unwrap_or(0);
        if scratch.len() < 2 * batch * widest {
            scratch.resize(2 * batch * widest, 0.0);
        }
        let (mut free, mut filled) = scratch.split_at_mut(batch * widest);
        let mut first = true;
        for l in (0..self.num_layers()).rev() {
            let (inp, out) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.layer_ranges(l);
            let a_prev = &cache.acts[l];
            let delta: &[f32] = if first { grad_out } else { &filled[..batch * out] };
            // dW [in × out] += a_prevᵀ · δ
            kernels::gemm_tn(inp, batch, out, a_prev, delta, &mut grads[w.clone()]);
            // db += Σ_rows δ
            kernels::add_row_sums(&mut grads[b], delta);
            if l > 0 {
                // δ_prev [batch × in] = δ · Wᵀ, times tanh' = 1 − a².
                let next = &mut free[..batch * inp];
                kernels::gemm_nt_into(batch, out, inp, delta, &params[w], next);
                kernels::tanh_backward(next, a_prev);
                std::mem::swap(&mut free, &mut filled);
                first = false;
            }
        }
    }
}

/// A random matrix [rows × cols] (row-major) with orthonormal rows or columns, whichever is
/// fewer, as torch.nn.init.orthogonal_: QR of a Gaussian matrix, signs fixed by diag(R).
pub fn orthogonal(rows: usize, cols: usize, rng: &mut impl Rng) -> Vec<f32> {
    let (big, small) = (rows.max(cols), rows.min(cols));
    let g = nalgebra::DMatrix::<f64>::from_fn(big, small, |_, _| rng.sample(StandardNormal));
    let qr = g.qr();
    let (mut q, r) = (qr.q(), qr.r());
    for j in 0..small {
        if r[(j, j)] < 0.0 {
            q.column_mut(j).iter_mut().for_each(|v| *v = -*v);
        }
    }
    // q is [big × small] with orthonormal columns.
    let mut out = vec![0.0f32; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            out[i * cols + j] = if rows >= cols { q[(i, j)] } else { q[(j, i)] } as f32;
        }
    }
    out
}
