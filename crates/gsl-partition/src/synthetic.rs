//! Seeded synthetic feature sets for tests and benchmarks.

use crate::points::Points;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// `n` points in `d` dimensions around `centres` well-separated Gaussian blob centres (row i
/// belongs to blob i mod centres), with standard deviation `spread`. Centres lie on a grid of
/// spacing 10, so blobs with spread ≤ 1 never overlap in practice.
pub fn blobs(n: usize, d: usize, centres: usize, spread: f64, seed: u64) -> (Points, Vec<usize>) {
    let mut rng = crate::rng::seeded_rng(seed, 0);
    let side = (centres as f64).powf(1.0 / d as f64).ceil().max(2.0) as usize;
    let centre = |c: usize| -> Vec<f64> {
        let mut rest = c;
        (0..d)
            .map(|_| {
                let v = (rest % side) as f64 * 10.0;
                rest /= side;
                v
            })
            .collect()
    };
    let mut data = Vec::with_capacity(n * d);
    let mut truth = Vec::with_capacity(n);
    for i in 0..n {
        let c = i % centres;
        truth.push(c);
        for v in centre(c) {
            let z: f64 = StandardNormal.sample(&mut rng);
            data.push(v + spread * z);
        }
    }
    (Points::new(n, d, data).expect("finite"), truth)
}

/// `n` points uniform in the unit cube of dimension `d`.
pub fn uniform(n: usize, d: usize, seed: u64) -> Points {
    let mut rng = crate::rng::seeded_rng(seed, 0);
    let data = (0..n * d).map(|_| rng.random::<f64>()).collect();
    Points::new(n, d, data).expect("finite")
}
