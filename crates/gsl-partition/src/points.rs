use crate::error::{PartitionError, Result};

/// A dense row-major matrix of feature vectors, one row per environment variation.
///
/// Construction checks the shape and that every value is finite, so the algorithms downstream
/// never see NaN or infinity.
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    n: usize,
    d: usize,
    data: Vec<f64>,
}

impl Points {
    pub fn new(n: usize, d: usize, data: Vec<f64>) -> Result<Self> {
        if n == 0 {
            return Err(PartitionError::Empty);
        }
        if d == 0 {
            return Err(PartitionError::NoColumns);
        }
        if data.len() != n * d {
            return Err(PartitionError::Shape { n, d, len: data.len() });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(PartitionError::NonFinite { row: i / d, col: i % d, value: data[i] });
        }
        Ok(Points { n, d, data })
    }

    /// Builds from rows; all rows must have the same length.
    pub fn from_rows(rows: &[Vec<f64>]) -> Result<Self> {
        let n = rows.len();
        if n == 0 {
            return Err(PartitionError::Empty);
        }
        let d = rows[0].len();
        let mut data = Vec::with_capacity(n * d);
        for r in rows {
            if r.len() != d {
                return Err(PartitionError::Shape { n, d, len: rows.iter().map(Vec::len).sum() });
            }
            data.extend_from_slice(r);
        }
        Points::new(n, d, data)
    }

    pub fn n(&self) -> usize {
        self.n
    }
    pub fn d(&self) -> usize {
        self.d
    }
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.d..(i + 1) * self.d]
    }
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.data.chunks_exact(self.d)
    }
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        self.rows().map(<[f64]>::to_vec).collect()
    }

    /// Each row scaled to unit Euclidean length (the paper's "normalise the features using
    /// Euclidean distance"). A zero row cannot be normalised and is an error naming it.
    pub fn l2_normalized(&self) -> Result<Points> {
        let mut data = self.data.clone();
        for (row, chunk) in data.chunks_exact_mut(self.d).enumerate() {
            let norm = chunk.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm == 0.0 {
                return Err(PartitionError::ZeroNorm { row });
            }
            chunk.iter_mut().for_each(|v| *v /= norm);
        }
        Ok(Points { n: self.n, d: self.d, data })
    }
}

/// Squared Euclidean distance.
#[inline]
pub fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}
