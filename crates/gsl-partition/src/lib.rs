//! Task partitioning for Generalist–Specialist Learning (GSL-PCD, §5).
//!
//! The low-performing variations are split among k specialists by their feature vectors:
//! rows are L2-normalised, reduced by PCA (the paper uses 2 dimensions), and grouped by one of
//!
//! * [`Method::Random`] — vanilla GSL: a seeded shuffle cut into k near-equal groups;
//! * [`Method::KMeans`] — the paper's "vanilla clustering": sizes come out as they fall;
//! * [`Method::BalancedGreedy`] — the paper's algorithm: k-means centroids, then the greedy rule
//!   over the sorted (point, centroid) distance table ([`balanced::greedy_assignment`]);
//! * [`Method::BalancedOptimal`] — beyond the paper: balanced k-means, alternating the exact
//!   minimum-cost balanced assignment with centroid updates ([`balanced::optimal_assignment`]).
//!
//! ```
//! use gsl_partition::{partition, Method, PartitionConfig, Points};
//! let feats = Points::from_rows(&[vec![1.0, 0.0], vec![0.9, 0.1], vec![0.0, 1.0], vec![0.1, 0.9]]).unwrap();
//! let cfg = PartitionConfig { method: Method::BalancedGreedy, k: 2, pca_dims: None, ..Default::default() };
//! let out = partition(&feats, &cfg).unwrap();
//! assert_eq!(out.partition.sizes(), vec![2, 2]);
//! assert_eq!(out.partition.labels[0], out.partition.labels[1]);
//! ```

pub mod balanced;
pub mod classes;
pub mod error;
pub mod kmeans;
pub mod metrics;
pub mod pca;
pub mod points;
pub mod rng;
pub mod synthetic;

pub use error::{PartitionError, Result};
pub use pca::Pca;
pub use points::Points;
pub use rng::seeded_rng;

use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    Random,
    #[serde(rename = "kmeans")]
    KMeans,
    #[default]
    BalancedGreedy,
    BalancedOptimal,
}

impl Method {
    pub const ALL: [Method; 4] =
        [Method::Random, Method::KMeans, Method::BalancedGreedy, Method::BalancedOptimal];
    pub fn name(self) -> &'static str {
        match self {
            Method::Random => "random",
            Method::KMeans => "kmeans",
            Method::BalancedGreedy => "balanced-greedy",
            Method::BalancedOptimal => "balanced-optimal",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = PartitionError;
    fn from_str(s: &str) -> Result<Self> {
        Method::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| PartitionError::UnknownMethod(s.into()))
    }
}

/// A split of n rows into k groups, with the centroids the groups were measured against.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Partition {
    pub method: Method,
    pub k: usize,
    /// Group of each row, in 0..k.
    pub labels: Vec<usize>,
    /// One centroid per group in the space the partition was computed in. For `balanced-greedy`
    /// these are the k-means centroids the distance table used; otherwise the group means.
    pub centroids: Vec<Vec<f64>>,
    /// Σ‖x_i − centroid(label_i)‖²: the k-means objective, in which all methods compare.
    pub cost: f64,
}

impl Partition {
    /// Vanilla GSL: shuffle the rows with the seed, cut into k groups; the first n mod k groups
    /// get ⌈n/k⌉ rows. Needs the points only to report centroids and cost.
    pub fn random(points: &Points, k: usize, seed: u64) -> Result<Partition> {
        check_k(points.n(), k)?;
        let n = points.n();
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut seeded_rng(seed, 0));
        let cap = balanced::Capacities::new(n, k);
        let mut labels = vec![0; n];
        let mut next = 0;
        for g in 0..k {
            let size = cap.floor + usize::from(g < cap.larger);
            for &row in &order[next..next + size] {
                labels[row] = g;
            }
            next += size;
        }
        Ok(Partition::with_means(Method::Random, points, k, labels))
    }

    /// Lloyd's k-means, k-means++ seeding, best of `n_init` restarts by inertia.
    pub fn kmeans(points: &Points, k: usize, seed: u64, n_init: usize) -> Result<Partition> {
        check_k(points.n(), k)?;
        check_n_init(n_init)?;
        let fit = kmeans::kmeans(points, k, seed, n_init);
        Ok(Partition {
            method: Method::KMeans,
            k,
            labels: fit.labels,
            centroids: fit.centroids,
            cost: fit.inertia,
        })
    }

    /// The paper's balanced clustering: k-means centroids, then the greedy distance-table rule.
    pub fn balanced_greedy(points: &Points, k: usize, seed: u64, n_init: usize) -> Result<Partition> {
        check_k(points.n(), k)?;
        check_pairs(points.n(), k, Method::BalancedGreedy)?;
        check_n_init(n_init)?;
        let centroids = kmeans::kmeans(points, k, seed, n_init).centroids;
        let labels = balanced::greedy_assignment(points, &centroids);
        let cost = cost(points, &labels, &centroids);
        Ok(Partition { method: Method::BalancedGreedy, k, labels, centroids, cost })
    }

    /// Balanced k-means: from the k-means centroids, alternate the exact minimum-cost balanced
    /// assignment and centroid means until no label changes. Each step can only lower the cost,
    /// so the result never costs more than `balanced_greedy` on the same seed.
    pub fn balanced_optimal(points: &Points, k: usize, seed: u64, n_init: usize) -> Result<Partition> {
        check_k(points.n(), k)?;
        check_pairs(points.n(), k, Method::BalancedOptimal)?;
        check_n_init(n_init)?;
        let mut centroids = kmeans::kmeans(points, k, seed, n_init).centroids;
        let mut labels = balanced::optimal_assignment(points, &centroids)?;
        for _ in 0..kmeans::MAX_ITER {
            centroids = kmeans::means(points, &labels, k);
            let next = balanced::improve_assignment(points, &centroids, labels.clone())?;
            if next == labels {
                break;
            }
            labels = next;
        }
        Ok(Partition::with_means(Method::BalancedOptimal, points, k, labels))
    }

    pub fn by_method(
        method: Method,
        points: &Points,
        k: usize,
        seed: u64,
        n_init: usize,
    ) -> Result<Partition> {
        match method {
            Method::Random => Partition::random(points, k, seed),
            Method::KMeans => Partition::kmeans(points, k, seed, n_init),
            Method::BalancedGreedy => Partition::balanced_greedy(points, k, seed, n_init),
            Method::BalancedOptimal => Partition::balanced_optimal(points, k, seed, n_init),
        }
    }

    fn with_means(method: Method, points: &Points, k: usize, labels: Vec<usize>) -> Partition {
        let centroids = kmeans::means(points, &labels, k);
        let cost = cost(points, &labels, &centroids);
        Partition { method, k, labels, centroids, cost }
    }

    /// Number of rows in each group.
    pub fn sizes(&self) -> Vec<usize> {
        let mut s = vec![0; self.k];
        self.labels.iter().for_each(|&l| s[l] += 1);
        s
    }

    /// Row indices of each group, ascending.
    pub fn groups(&self) -> Vec<Vec<usize>> {
        let mut g = vec![Vec::new(); self.k];
        self.labels.iter().enumerate().for_each(|(i, &l)| g[l].push(i));
        g
    }
}

/// Σ‖x_i − c_{label_i}‖².
pub fn cost(points: &Points, labels: &[usize], centroids: &[Vec<f64>]) -> f64 {
    points.rows().zip(labels).map(|(x, &l)| points::sq_dist(x, &centroids[l])).sum()
}

fn check_k(n: usize, k: usize) -> Result<()> {
    match k {
        0 => Err(PartitionError::ZeroK),
        k if k > n => Err(PartitionError::KTooLarge { k, n }),
        _ => Ok(()),
    }
}

/// Most (point, group) pairs the balanced methods take: the greedy sorts all n·k of them (16
/// bytes each, so this is 1 GiB), the exact assignment's flow network has as many arcs. The
/// paper's case is 29 × 4; 10,000 points in 16 groups is 160,000.
pub const MAX_BALANCED_PAIRS: usize = 1 << 26;

fn check_pairs(n: usize, k: usize, method: Method) -> Result<()> {
    match n.checked_mul(k) {
        Some(pairs) if pairs <= MAX_BALANCED_PAIRS => Ok(()),
        _ => Err(PartitionError::TooManyPairs { n, k, method: method.name(), max: MAX_BALANCED_PAIRS }),
    }
}

/// Most k-means restarts accepted (each is a full run).
pub const MAX_N_INIT: usize = 10_000;

fn check_n_init(n_init: usize) -> Result<()> {
    if n_init == 0 {
        return Err(PartitionError::ZeroNInit);
    }
    if n_init > MAX_N_INIT {
        return Err(PartitionError::TooManyInits { n_init, max: MAX_N_INIT });
    }
    Ok(())
}

/// Everything `gsl partition` takes, with the paper's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PartitionConfig {
    pub method: Method,
    /// Number of groups (specialists).
    pub k: usize,
    pub seed: u64,
    /// L2-normalise each feature row first (paper: yes).
    pub normalize: bool,
    /// PCA target dimension; `None` keeps the features as they are (paper: 2).
    pub pca_dims: Option<usize>,
    /// k-means restarts (best by inertia).
    pub n_init: usize,
}

impl Default for PartitionConfig {
    fn default() -> Self {
        PartitionConfig {
            method: Method::BalancedGreedy,
            k: 4,
            seed: 0,
            normalize: true,
            pca_dims: Some(2),
            n_init: 10,
        }
    }
}

/// A partition together with the preprocessed features it was computed on.
#[derive(Debug, Clone)]
pub struct Partitioned {
    pub partition: Partition,
    /// The rows after normalisation and PCA: the space of `partition.centroids`.
    pub reduced: Points,
    /// `None` when PCA was off.
    pub explained_variance_ratio: Option<Vec<f64>>,
}

/// The whole recipe: normalise, reduce, partition. Validates every parameter before any work.
pub fn partition(features: &Points, cfg: &PartitionConfig) -> Result<Partitioned> {
    check_k(features.n(), cfg.k)?;
    check_n_init(cfg.n_init)?;
    let normalized = if cfg.normalize { features.l2_normalized()? } else { features.clone() };
    let (reduced, explained_variance_ratio) = match cfg.pca_dims {
        Some(dims) => {
            let pca = Pca::fit(&normalized, dims)?;
            (pca.transform(&normalized), Some(pca.explained_variance_ratio))
        }
        None => (normalized, None),
    };
    let partition = Partition::by_method(cfg.method, &reduced, cfg.k, cfg.seed, cfg.n_init)?;
    Ok(Partitioned { partition, reduced, explained_variance_ratio })
}
