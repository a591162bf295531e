//! Lloyd's k-means with greedy k-means++ seeding and restarts, as scikit-learn's `KMeans`.

use crate::points::{sq_dist, Points};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Result of one k-means fit.
#[derive(Debug, Clone)]
pub struct KMeansFit {
    pub centroids: Vec<Vec<f64>>,
    pub labels: Vec<usize>,
    /// Sum of squared distances of points to their centroid.
    pub inertia: f64,
    pub iterations: usize,
}

pub const MAX_ITER: usize = 300;
/// Convergence tolerance, as scikit-learn: stop when the centroids' total squared shift is at
/// most TOL times the mean per-feature variance of the data.
pub const TOL: f64 = 1e-4;

fn mean_variance(points: &Points) -> f64 {
    let (n, d) = (points.n() as f64, points.d());
    let mut total = 0.0;
    for j in 0..d {
        let mean = points.rows().map(|r| r[j]).sum::<f64>() / n;
        total += points.rows().map(|r| (r[j] - mean) * (r[j] - mean)).sum::<f64>() / n;
    }
    total / d as f64
}

/// Index of the nearest centroid (lowest index on ties) and its squared distance.
pub fn nearest(x: &[f64], centroids: &[Vec<f64>]) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (j, c) in centroids.iter().enumerate() {
        let d = sq_dist(x, c);
        if d < best.1 {
            best = (j, d);
        }
    }
    best
}

/// Greedy k-means++ (Arthur & Vassilvitskii, with scikit-learn's 2 + ln k local trials per
/// centre): each new centre is the best of a few D²-weighted candidates.
pub fn kmeans_plus_plus(points: &Points, k: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    let n = points.n();
    let trials = 2 + (k as f64).ln().floor() as usize;
    let mut centres = vec![points.row(rng.random_range(0..n)).to_vec()];
    let mut closest: Vec<f64> = points.rows().map(|x| sq_dist(x, &centres[0])).collect();
    while centres.len() < k {
        let potential: f64 = closest.iter().sum();
        let mut best: Option<(f64, usize, Vec<f64>)> = None;
        for _ in 0..trials {
            let cand = if potential > 0.0 {
                sample_weighted(&closest, potential, rng)
            } else {
                rng.random_range(0..n) // all points coincide with centres: any point will do
            };
            let new_closest: Vec<f64> =
                points.rows().zip(&closest).map(|(x, &c)| c.min(sq_dist(x, points.row(cand)))).collect();
            let pot: f64 = new_closest.iter().sum();
            if best.as_ref().is_none_or(|(p, _, _)| pot < *p) {
                best = Some((pot, cand, new_closest));
            }
        }
        let (_, cand, new_closest) = best.expect("at least two trials");
        centres.push(points.row(cand).to_vec());
        closest = new_closest;
    }
    centres
}

fn sample_weighted(weights: &[f64], total: f64, rng: &mut ChaCha8Rng) -> usize {
    let mut target = rng.random::<f64>() * total;
    for (i, &w) in weights.iter().enumerate() {
        if target < w {
            return i;
        }
        target -= w;
    }
    // Rounding left a sliver of mass: take the last point with weight.
    weights.iter().rposition(|&w| w > 0.0).unwrap_or(0)
}

/// Lloyd iterations from the given centres until the labels stop changing, the centroids move
/// less than the tolerance, or MAX_ITER; the labels returned are always those of the nearest
/// returned centroid. An emptied cluster takes the point farthest from its own centroid, as
/// scikit-learn does.
pub fn lloyd(points: &Points, mut centroids: Vec<Vec<f64>>) -> KMeansFit {
    let (n, d, k) = (points.n(), points.d(), centroids.len());
    let tol = TOL * mean_variance(points);
    let mut labels = vec![usize::MAX; n];
    let mut iterations = 0;
    let mut settled = false;
    loop {
        let mut changed = false;
        let mut dists = vec![0.0; n];
        for (i, x) in points.rows().enumerate() {
            let (j, dist) = nearest(x, &centroids);
            dists[i] = dist;
            if labels[i] != j {
                labels[i] = j;
                changed = true;
            }
        }
        if !changed || settled || iterations >= MAX_ITER {
            // Nearest-centroid labels can leave a group empty (identical points tie to the
            // first centroid): the groups handed back never are.
            if fill_empty_groups(&mut labels, &mut dists, k) {
                centroids = means(points, &labels, k);
                for (i, x) in points.rows().enumerate() {
                    dists[i] = sq_dist(x, &centroids[labels[i]]);
                }
            }
            let inertia = dists.iter().sum();
            return KMeansFit { centroids, labels, inertia, iterations };
        }
        iterations += 1;
        fill_empty_groups(&mut labels, &mut dists, k);
        let next = means(points, &labels, k);
        debug_assert!(next.iter().all(|c| c.len() == d));
        let shift: f64 = next.iter().zip(&centroids).map(|(a, b)| sq_dist(a, b)).sum();
        settled = shift <= tol;
        centroids = next;
    }
}

/// Gives every empty group the worst-fitting point of a group that can spare one; whether
/// anything moved. `k <= n` guarantees a donor.
fn fill_empty_groups(labels: &mut [usize], dists: &mut [f64], k: usize) -> bool {
    let n = labels.len();
    let mut counts = vec![0usize; k];
    for &l in labels.iter() {
        counts[l] += 1;
    }
    let mut moved = false;
    for j in 0..k {
        if counts[j] == 0 {
            let far = (0..n)
                .filter(|&i| counts[labels[i]] > 1)
                .max_by(|&a, &b| dists[a].total_cmp(&dists[b]).then(b.cmp(&a)))
                .expect("k <= n guarantees a cluster with two points");
            counts[labels[far]] -= 1;
            labels[far] = j;
            counts[j] = 1;
            dists[far] = 0.0;
            moved = true;
        }
    }
    moved
}

/// Mean of each group's rows (a group with no rows gets the zero vector).
pub fn means(points: &Points, labels: &[usize], k: usize) -> Vec<Vec<f64>> {
    let d = points.d();
    let mut sums = vec![vec![0.0; d]; k];
    let mut counts = vec![0usize; k];
    for (x, &l) in points.rows().zip(labels) {
        sums[l].iter_mut().zip(x).for_each(|(s, v)| *s += v);
        counts[l] += 1;
    }
    for (s, &c) in sums.iter_mut().zip(&counts) {
        if c > 0 {
            s.iter_mut().for_each(|v| *v /= c as f64);
        }
    }
    sums
}

/// Best of `n_init` seeded restarts by inertia. Restart `r` draws from ChaCha8 stream `r` of the
/// seed, so results do not depend on thread count or on how many restarts ran before.
///
/// Restarts run in parallel (rayon); the winner is chosen in restart order, so the result is
/// the same on any number of threads.
pub fn kmeans(points: &Points, k: usize, seed: u64, n_init: usize) -> KMeansFit {
    use rayon::prelude::*;
    let fits: Vec<KMeansFit> = (0..n_init)
        .into_par_iter()
        .map(|r| lloyd(points, kmeans_plus_plus(points, k, &mut crate::rng::seeded_rng(seed, r as u64))))
        .collect();
    fits.into_iter()
        .reduce(|best, fit| if fit.inertia < best.inertia { fit } else { best })
        .expect("n_init >= 1 is checked by the caller")
}

#[cfg(test)]
mod empty_group_tests {
    use super::*;

    #[test]
    fn identical_points_still_give_k_non_empty_groups() {
        let points = Points::new(6, 2, vec![0.5; 12]).unwrap();
        for k in 1..=6 {
            let fit = kmeans(&points, k, 0, 3);
            let mut counts = vec![0; k];
            fit.labels.iter().for_each(|&l| counts[l] += 1);
            assert!(counts.iter().all(|&c| c > 0), "k = {k}: {counts:?}");
        }
    }
}
