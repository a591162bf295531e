//! `gsl bench`: wall-clock figures of our hot paths, printed as a table (or JSON).

use anyhow::Result;
use gsl_partition::{synthetic::uniform, Method, Partition};
use serde::Serialize;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub target: BenchTarget,
}

#[derive(Debug, clap::Subcommand)]
pub enum BenchTarget {
    /// Every partition method on uniform 2-D points, n = 60, 1,000, 10,000 and k = 4, 16.
    Partition {
        /// Print JSON rows instead of a table.
        #[arg(long)]
        json: bool,
        /// Only n = 60 and 1,000 (a few seconds).
        #[arg(long)]
        quick: bool,
    },
}

#[derive(Debug, Serialize)]
pub struct PartitionBenchRow {
    pub n: usize,
    pub k: usize,
    pub method: Method,
    /// Median wall time of one call, seconds (k-means with n_init = 10).
    pub seconds: f64,
    pub runs: usize,
    /// Cost relative to plain k-means on the same seed (1.0 = k-means' unbalanced optimum).
    pub cost_vs_kmeans: f64,
}

/// Median time of repeated calls: at least 3 runs, more while under half a second in all.
fn time<T>(mut f: impl FnMut() -> T) -> (f64, usize, T) {
    let mut times = Vec::new();
    let mut total = Duration::ZERO;
    let mut last;
    loop {
        let t = Instant::now();
        last = f();
        let dt = t.elapsed();
        total += dt;
        times.push(dt.as_secs_f64());
        if times.len() >= 3 && (total > Duration::from_millis(500) || times.len() >= 50) {
            break;
        }
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], times.len(), last)
}

pub fn partition_rows(quick: bool) -> Result<Vec<PartitionBenchRow>> {
    let sizes: &[usize] = if quick { &[60, 1_000] } else { &[60, 1_000, 10_000] };
    let mut rows = Vec::new();
    for &n in sizes {
        let points = uniform(n, 2, 42);
        for k in [4, 16] {
            let kmeans_cost = Partition::kmeans(&points, k, 0, 10)?.cost;
            for method in Method::ALL {
                let (seconds, runs, p) = time(|| Partition::by_method(method, &points, k, 0, 10));
                let p = p?;
                rows.push(PartitionBenchRow {
                    n,
                    k,
                    method,
                    seconds,
                    runs,
                    cost_vs_kmeans: p.cost / kmeans_cost,
                });
            }
        }
    }
    Ok(rows)
}

pub fn run(args: &BenchArgs) -> Result<()> {
    match args.target {
        BenchTarget::Partition { json, quick } => {
            let rows = partition_rows(quick)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                println!(
                    "{:>6} {:>3}  {:<17} {:>12} {:>5}  {:>14}",
                    "n", "k", "method", "time", "runs", "cost/kmeans"
                );
                for r in rows {
                    println!(
                        "{:>6} {:>3}  {:<17} {:>10.3}ms {:>5}  {:>14.3}",
                        r.n,
                        r.k,
                        r.method.name(),
                        r.seconds * 1e3,
                        r.runs,
                        r.cost_vs_kmeans
                    );
                }
            }
        }
    }
    Ok(())
}
