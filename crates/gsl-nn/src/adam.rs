//! Adam (Kingma & Ba) over one flat parameter vector, with PyTorch's defaults but CleanRL's
//! eps = 1e-5.

use crate::kernels::{adam_update, sum_squares, AdamStep};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    pub m: Vec<f32>,
    pub v: Vec<f32>,
    pub t: u64,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
}

impl Adam {
    /// PyTorch's β's with CleanRL's eps = 1e-5 (PPO's).
    pub fn new(n: usize) -> Adam {
        Adam::with_eps(n, 1e-5)
    }

    pub fn with_eps(n: usize, eps: f32) -> Adam {
        Adam { m: vec![0.0; n], v: vec![0.0; n], t: 0, beta1: 0.9, beta2: 0.999, eps }
    }

    pub fn step(&mut self, params: &mut [f32], grads: &[f32], lr: f32) {
        self.step_scaled(params, grads, lr, 1.0);
    }

    /// A step on `grad_scale · grads` (global-norm clipping folded into the same pass). Large
    /// vectors are split in two halves on rayon: the update is element-wise, so the result does
    /// not depend on the split.
    pub fn step_scaled(&mut self, params: &mut [f32], grads: &[f32], lr: f32, grad_scale: f32) {
        assert!(params.len() == grads.len() && params.len() == self.m.len(), "Adam: vector lengths");
        self.t += 1;
        let s = AdamStep {
            beta1: self.beta1,
            beta2: self.beta2,
            eps: self.eps,
            step: lr / (1.0 - self.beta1.powi(self.t as i32)),
            inv_bc2: 1.0 / (1.0 - self.beta2.powi(self.t as i32)),
            grad_scale,
        };
        let (m, v) = (&mut self.m[..], &mut self.v[..]);
        if params.len() < 1 << 16 {
            return adam_update(params, grads, m, v, s);
        }
        let h = params.len() / 2;
        let (p0, p1) = params.split_at_mut(h);
        let (m0, m1) = m.split_at_mut(h);
        let (v0, v1) = v.split_at_mut(h);
        let (g0, g1) = grads.split_at(h);
        rayon::join(|| adam_update(p0, g0, m0, v0, s), || adam_update(p1, g1, m1, v1, s));
    }
}

/// The factor that brings a gradient of L2 norm `norm` down to `max_norm` (1 if it is within).
pub fn clip_factor(norm: f32, max_norm: f32) -> f32 {
    if norm > max_norm {
        max_norm / (norm + 1e-6)
    } else {
        1.0
    }
}

/// Scales `grads` so their global L2 norm is at most `max_norm`; returns the norm before.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    let norm = sum_squares(grads).sqrt();
    let s = clip_factor(norm, max_norm);
    if s != 1.0 {
        grads.iter_mut().for_each(|g| *g *= s);
    }
    norm
}
