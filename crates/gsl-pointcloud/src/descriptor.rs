//! A non-learned global shape descriptor: the shape distributions of Osada et al. (2002) —
//! histograms of D1 (distance to the centroid), D2 (distance between two random points),
//! D3 (square root of the area of a random triangle) and A3 (angle at a random vertex triple) —
//! plus the sorted eigenvalue shares of the covariance. A fallback encoder and an ablation for the
//! learned one.

use crate::cloud::{normalize_unit_sphere, Point};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const BINS: usize = 32;
pub const SAMPLES: usize = 20_000;
/// 4 histograms and 3 eigenvalue shares.
pub const DIM: usize = 4 * BINS + 3;

fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn len(a: Point) -> f32 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn histogram(values: impl Iterator<Item = f32>, hi: f32) -> Vec<f32> {
    let mut h = vec![0.0f32; BINS];
    let mut n = 0usize;
    for v in values {
        let b = ((v / hi) * BINS as f32).floor().clamp(0.0, (BINS - 1) as f32) as usize;
        h[b] += 1.0;
        n += 1;
    }
    h.iter_mut().for_each(|x| *x /= n.max(1) as f32);
    h
}

/// The descriptor of a cloud (normalised to the unit sphere first), seeded.
pub fn shape_histogram(points: &[Point], seed: u64) -> Vec<f32> {
    let mut p = points.to_vec();
    normalize_unit_sphere(&mut p);
    let n = p.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pick = |k: usize| -> Vec<usize> { (0..k).map(|_| rng.random_range(0..n)).collect() };
    let (i, j, k) = (pick(SAMPLES), pick(SAMPLES), pick(SAMPLES));
    let d1 = histogram((0..SAMPLES).map(|s| len(p[i[s]])), 1.0);
    let d2 = histogram((0..SAMPLES).map(|s| len(sub(p[i[s]], p[j[s]]))), 2.0);
    let d3 = histogram(
        (0..SAMPLES).map(|s| {
            let (u, v) = (sub(p[j[s]], p[i[s]]), sub(p[k[s]], p[i[s]]));
            let c = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            (0.5 * len(c)).sqrt()
        }),
        1.2,
    );
    let a3 = histogram(
        (0..SAMPLES).filter_map(|s| {
            let (u, v) = (sub(p[j[s]], p[i[s]]), sub(p[k[s]], p[i[s]]));
            let d = len(u) * len(v);
            (d > 0.0).then(|| ((u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / d).clamp(-1.0, 1.0).acos())
        }),
        std::f32::consts::PI,
    );
    // Covariance eigenvalues, largest first, as shares of their sum.
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for q in &p {
        let v = nalgebra::Vector3::new(f64::from(q[0]), f64::from(q[1]), f64::from(q[2]));
        cov += v * v.transpose();
    }
    cov /= n as f64;
    let mut ev: Vec<f64> = cov.symmetric_eigenvalues().iter().map(|e| e.max(0.0)).collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    let total: f64 = ev.iter().sum::<f64>().max(1e-12);
    let mut out = Vec::with_capacity(DIM);
    out.extend(d1);
    out.extend(d2);
    out.extend(d3);
    out.extend(a3);
    out.extend(ev.iter().map(|e| (e / total) as f32));
    out
}
