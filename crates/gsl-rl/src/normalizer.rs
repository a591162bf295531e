//! Running mean and variance of observations (Welford/Chan parallel update in f64), as
//! Gymnasium's NormalizeObservation and SB3's VecNormalize.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningNorm {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
    pub clip: f32,
}

impl RunningNorm {
    pub fn new(dim: usize, clip: f32) -> RunningNorm {
        // count starts at a tiny epsilon as in SB3, so the first batch dominates.
        RunningNorm { mean: vec![0.0; dim], var: vec![1.0; dim], count: 1e-4, clip }
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Adds a batch of rows ([n × dim]).
    pub fn update(&mut self, batch: &[f32]) {
        let d = self.dim();
        let n = (batch.len() / d) as f64;
        if n == 0.0 {
            return;
        }
        for j in 0..d {
            let col = batch.iter().skip(j).step_by(d).map(|&v| f64::from(v));
            let bmean = col.clone().sum::<f64>() / n;
            let bvar = col.map(|v| (v - bmean) * (v - bmean)).sum::<f64>() / n;
            let delta = bmean - self.mean[j];
            let total = self.count + n;
            self.mean[j] += delta * n / total;
            let m2 = self.var[j] * self.count + bvar * n + delta * delta * self.count * n / total;
            self.var[j] = m2 / total;
        }
        self.count += n;
    }

    /// (x − mean) / sqrt(var + 1e-8), clipped to ±clip, in place.
    pub fn normalize(&self, x: &mut [f32]) {
        let d = self.dim();
        for (i, v) in x.iter_mut().enumerate() {
            let j = i % d;
            let z = (f64::from(*v) - self.mean[j]) / (self.var[j] + 1e-8).sqrt();
            *v = (z as f32).clamp(-self.clip, self.clip);
        }
    }
}
