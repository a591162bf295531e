//! Interval estimates for the experiment: a percentile bootstrap stratified by faucet, as
//! rliable (Agarwal et al. 2021) does for tasks × runs. A score is one cell (one seed's success
//! rate on one faucet, itself an average over that faucet's evaluation episodes); a resample draws
//! faucets with replacement and, within each drawn faucet, its cells (seeds) with replacement.
//! Episodes are never resampled as if they were independent samples.
//!
//! Written here rather than taken from a crate: no maintained Rust crate does a stratified
//! (hierarchical) bootstrap, and the rule is twenty lines.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Resamples per interval (rliable's default is 2,000; more makes the 2.5% tails steadier).
pub const RESAMPLES: usize = 10_000;

/// One score: a seed's success on one faucet.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub faucet: String,
    pub seed: u64,
    pub value: f64,
}

/// What is estimated from a set of cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Statistic {
    Mean,
    /// Interquartile mean: the mean of the middle 50% (scipy's `trim_mean(x, 0.25)`).
    Iqm,
}

impl Statistic {
    pub fn of(self, values: &mut [f64]) -> f64 {
        if values.is_empty() {
            return f64::NAN;
        }
        match self {
            Statistic::Mean => values.iter().sum::<f64>() / values.len() as f64,
            Statistic::Iqm => {
                values.sort_by(f64::total_cmp);
                let cut = values.len() / 4;
                let mid = &values[cut..values.len() - cut];
                mid.iter().sum::<f64>() / mid.len() as f64
            }
        }
    }
}

/// A point estimate with its 95% percentile interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub estimate: f64,
    pub low: f64,
    pub high: f64,
    /// Cells (seed × faucet scores) the estimate is made from.
    pub cells: usize,
    /// Distinct faucets among them.
    pub faucets: usize,
}

/// `stat` of the cells with a 95% interval from `resamples` stratified resamples.
pub fn bootstrap(cells: &[Cell], stat: Statistic, resamples: usize, seed: u64) -> Interval {
    let mut by_faucet: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for c in cells {
        by_faucet.entry(c.faucet.as_str()).or_default().push(c.value);
    }
    let strata: Vec<&Vec<f64>> = by_faucet.values().collect();
    let mut all: Vec<f64> = cells.iter().map(|c| c.value).collect();
    let estimate = stat.of(&mut all);
    if strata.is_empty() {
        return Interval { estimate, low: f64::NAN, high: f64::NAN, cells: 0, faucets: 0 };
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draws = Vec::with_capacity(resamples);
    let mut sample = Vec::with_capacity(cells.len());
    for _ in 0..resamples {
        sample.clear();
        for _ in 0..strata.len() {
            let s = strata[rng.random_range(0..strata.len())];
            for _ in 0..s.len() {
                sample.push(s[rng.random_range(0..s.len())]);
            }
        }
        draws.push(stat.of(&mut sample));
    }
    draws.sort_by(f64::total_cmp);
    let at = |q: f64| draws[((q * (draws.len() - 1) as f64).round() as usize).min(draws.len() - 1)];
    Interval { estimate, low: at(0.025), high: at(0.975), cells: cells.len(), faucets: strata.len() }
}

/// Cells of `a − b` for every (seed, faucet) the two share: a paired design, both arms run from
/// the same generalist and the same selection in each seed.
pub fn paired(a: &[Cell], b: &[Cell]) -> Vec<Cell> {
    let index: BTreeMap<(u64, &str), f64> =
        b.iter().map(|c| ((c.seed, c.faucet.as_str()), c.value)).collect();
    a.iter()
        .filter_map(|c| {
            index.get(&(c.seed, c.faucet.as_str())).map(|v| Cell {
                faucet: c.faucet.clone(),
                seed: c.seed,
                value: c.value - v,
            })
        })
        .collect()
}

/// Pearson's correlation of paired values (NaN for fewer than two pairs or no spread).
/// Written here: ten lines, and the crates that have it (statrs) do not pair it with ranks.
pub fn pearson(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let (mx, my) = (pairs.iter().map(|p| p.0).sum::<f64>() / n, pairs.iter().map(|p| p.1).sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for &(x, y) in pairs {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    if pairs.len() < 2 || sxx == 0.0 || syy == 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

/// Spearman's rank correlation: Pearson's on the ranks, ties given their mean rank (as
/// `scipy.stats.spearmanr`).
pub fn spearman(pairs: &[(f64, f64)]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut order: Vec<usize> = (0..v.len()).collect();
        order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        let mut r = vec![0.0; v.len()];
        let mut i = 0;
        while i < order.len() {
            let mut j = i;
            while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
                j += 1;
            }
            for &k in &order[i..=j] {
                r[k] = (i + j) as f64 / 2.0 + 1.0;
            }
            i = j + 1;
        }
        r
    }
    let rx = ranks(&pairs.iter().map(|p| p.0).collect::<Vec<_>>());
    let ry = ranks(&pairs.iter().map(|p| p.1).collect::<Vec<_>>());
    pearson(&rx.into_iter().zip(ry).collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(values: &[(&str, u64, f64)]) -> Vec<Cell> {
        values.iter().map(|&(f, s, v)| Cell { faucet: f.into(), seed: s, value: v }).collect()
    }

    #[test]
    fn iqm_trims_a_quarter_each_side() {
        assert_eq!(Statistic::Iqm.of(&mut [0.0, 1.0, 1.0, 100.0]), 1.0);
        assert_eq!(Statistic::Iqm.of(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(Statistic::Mean.of(&mut [0.0, 1.0, 2.0, 5.0]), 2.0);
    }

    #[test]
    fn identical_cells_give_a_point_interval() {
        let c = cells(&[("a", 0, 0.5), ("a", 1, 0.5), ("b", 0, 0.5)]);
        let i = bootstrap(&c, Statistic::Mean, 500, 1);
        assert_eq!((i.estimate, i.low, i.high, i.cells, i.faucets), (0.5, 0.5, 0.5, 3, 2));
    }

    #[test]
    fn the_interval_covers_the_estimate_and_narrows_with_more_faucets() {
        // Faucet means spread over [0, 1]; 8 faucets against 64 of the same spread.
        let few: Vec<Cell> = (0..8)
            .flat_map(|f| (0..3).map(move |s| (f, s)))
            .map(|(f, s)| Cell { faucet: format!("f{f}"), seed: s, value: f as f64 / 7.0 })
            .collect();
        let many: Vec<Cell> = (0..64)
            .flat_map(|f| (0..3).map(move |s| (f, s)))
            .map(|(f, s)| Cell { faucet: format!("f{f}"), seed: s, value: (f % 8) as f64 / 7.0 })
            .collect();
        let a = bootstrap(&few, Statistic::Mean, 2000, 3);
        let b = bootstrap(&many, Statistic::Mean, 2000, 3);
        assert!(a.low < a.estimate && a.estimate < a.high, "{a:?}");
        assert!((a.estimate - 0.5).abs() < 1e-12 && (b.estimate - 0.5).abs() < 1e-12);
        assert!(b.high - b.low < 0.6 * (a.high - a.low), "{a:?} {b:?}");
        // Seeds of the same faucet agree, so the spread is the faucets' alone: with 8 faucets the
        // mean's standard error is about sd/sqrt(8) = 0.13, a 95% interval about ±0.25.
        assert!((a.high - a.low) > 0.3 && (a.high - a.low) < 0.7, "{a:?}");
    }

    #[test]
    fn correlations_match_scipy() {
        // scipy.stats.pearsonr / spearmanr of x = [1, 2, 3, 4, 5], y = [2, 1, 4, 3, 5]: 0.8 and
        // 0.8; with a tie, y = [1, 1, 2, 3, 3]: spearmanr 0.9486832980505138.
        let xy = |y: [f64; 5]| [1.0, 2.0, 3.0, 4.0, 5.0].into_iter().zip(y).collect::<Vec<_>>();
        assert!((pearson(&xy([2.0, 1.0, 4.0, 3.0, 5.0])) - 0.8).abs() < 1e-12);
        assert!((spearman(&xy([2.0, 1.0, 4.0, 3.0, 5.0])) - 0.8).abs() < 1e-12);
        assert!((spearman(&xy([1.0, 1.0, 2.0, 3.0, 3.0])) - 0.948_683_298_050_513_8).abs() < 1e-12);
        assert!(pearson(&xy([1.0; 5])).is_nan() && pearson(&[(1.0, 2.0)]).is_nan());
    }

    #[test]
    fn paired_differences_match_seed_and_faucet() {
        let a = cells(&[("x", 0, 0.9), ("y", 0, 0.4), ("x", 1, 0.7)]);
        let b = cells(&[("x", 0, 0.5), ("x", 1, 0.7), ("z", 0, 0.1)]);
        let d = paired(&a, &b);
        assert_eq!(d.len(), 2);
        assert!((d[0].value - 0.4).abs() < 1e-12 && d[1].value == 0.0);
        assert_eq!(bootstrap(&d, Statistic::Mean, 100, 0).faucets, 1);
    }
}
