//! Principal component analysis by a thin SVD of the centred data (nalgebra).

use crate::error::{PartitionError, Result};
use crate::points::Points;
use nalgebra::DMatrix;

/// A fitted PCA: `transform` maps d-dimensional rows onto the first `dims` principal axes.
#[derive(Debug, Clone)]
pub struct Pca {
    pub mean: Vec<f64>,
    /// `dims` unit vectors of length d, in decreasing order of variance. Sign convention: the
    /// entry of largest magnitude in each component is positive (first such entry on ties), so
    /// the projection is deterministic although SVD signs are not.
    pub components: Vec<Vec<f64>>,
    /// Fraction of the total variance along each kept component (sums to <= 1).
    pub explained_variance_ratio: Vec<f64>,
}

impl Pca {
    pub fn fit(points: &Points, dims: usize) -> Result<Pca> {
        let (n, d) = (points.n(), points.d());
        if dims == 0 {
            return Err(PartitionError::ZeroPcaDims);
        }
        if dims > d {
            return Err(PartitionError::PcaExceedsDim { dims, d });
        }
        if dims > n {
            return Err(PartitionError::PcaExceedsRows { dims, n });
        }
        let mut mean = vec![0.0; d];
        for row in points.rows() {
            mean.iter_mut().zip(row).for_each(|(m, v)| *m += v);
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let centred = DMatrix::from_fn(n, d, |i, j| points.row(i)[j] - mean[j]);
        let svd = centred.svd(false, true);
        let v_t = svd.v_t.expect("SVD asked for V^T");
        let s = &svd.singular_values;
        // nalgebra does not promise sorted singular values: sort indices by value, descending.
        let mut order: Vec<usize> = (0..s.len()).collect();
        order.sort_by(|&a, &b| s[b].total_cmp(&s[a]).then(a.cmp(&b)));
        let total: f64 = s.iter().map(|x| x * x).sum();
        let mut components = Vec::with_capacity(dims);
        let mut ratio = Vec::with_capacity(dims);
        for &idx in order.iter().take(dims) {
            let mut c: Vec<f64> = v_t.row(idx).iter().copied().collect();
            let lead =
                c.iter().enumerate().fold(0, |best, (j, v)| if v.abs() > c[best].abs() { j } else { best });
            if c[lead] < 0.0 {
                c.iter_mut().for_each(|v| *v = -*v);
            }
            components.push(c);
            ratio.push(if total > 0.0 { s[idx] * s[idx] / total } else { 0.0 });
        }
        // Fewer singular values than dims happens only when n < d; pad with zero axes is wrong,
        // so the checks above guarantee s.len() = min(n, d) >= dims.
        Ok(Pca { mean, components, explained_variance_ratio: ratio })
    }

    pub fn transform(&self, points: &Points) -> Points {
        let dims = self.components.len();
        let mut data = Vec::with_capacity(points.n() * dims);
        for row in points.rows() {
            for c in &self.components {
                data.push(row.iter().zip(&self.mean).zip(c).map(|((x, m), w)| (x - m) * w).sum());
            }
        }
        Points::new(points.n(), dims, data).expect("projection of finite data is finite")
    }
}
