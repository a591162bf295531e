use gsl_partition::balanced::{greedy_assignment, optimal_assignment, Capacities};
use gsl_partition::synthetic::{blobs, uniform};
use gsl_partition::{cost, partition, Method, Partition, PartitionConfig, PartitionError, Pca, Points};
use proptest::prelude::*;

fn sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Every labelling of n points into k groups with balanced sizes, by brute force.
fn balanced_labelings(n: usize, k: usize) -> Vec<Vec<usize>> {
    let cap = Capacities::new(n, k);
    let mut out = Vec::new();
    let total = k.pow(n as u32);
    for code in 0..total {
        let mut c = code;
        let labels: Vec<usize> = (0..n)
            .map(|_| {
                let l = c % k;
                c /= k;
                l
            })
            .collect();
        let mut sizes = vec![0; k];
        labels.iter().for_each(|&l| sizes[l] += 1);
        let large = sizes.iter().filter(|&&s| s == cap.floor + 1).count();
        if sizes.iter().all(|&s| s == cap.floor || s == cap.floor + 1)
            && (cap.larger == 0 || large == cap.larger)
        {
            out.push(labels);
        }
    }
    out
}

fn is_balanced(sizes: &[usize], n: usize) {
    let k = sizes.len();
    assert_eq!(sizes.iter().sum::<usize>(), n);
    let floor = n / k;
    assert!(sizes.iter().all(|&s| s == floor || s == floor + 1), "sizes {sizes:?}");
    assert_eq!(sizes.iter().filter(|&&s| s == floor + 1).count(), n % k, "sizes {sizes:?}");
}

/// The greedy rule done the slow, obvious way: repeatedly take the globally closest
/// (unassigned point, group with room) pair, ties by point index then group index.
fn greedy_reference(points: &Points, centroids: &[Vec<f64>]) -> Vec<usize> {
    let (n, k) = (points.n(), centroids.len());
    let (floor, larger) = (n / k, n % k);
    let mut labels = vec![usize::MAX; n];
    let mut sizes = vec![0; k];
    for _ in 0..n {
        let n_large = if larger > 0 { sizes.iter().filter(|&&s| s == floor + 1).count() } else { 0 };
        let room = |s: usize| s < floor || (s == floor && n_large < larger);
        let mut best: Option<(f64, usize, usize)> = None;
        for i in (0..n).filter(|&i| labels[i] == usize::MAX) {
            for j in (0..k).filter(|&j| room(sizes[j])) {
                let d = sq(points.row(i), &centroids[j]).sqrt();
                if best.is_none_or(|(bd, _, _)| d < bd) {
                    best = Some((d, i, j));
                }
            }
        }
        let (_, i, j) = best.unwrap();
        labels[i] = j;
        sizes[j] += 1;
    }
    labels
}

fn small_points() -> impl Strategy<Value = (Points, usize)> {
    (1usize..=14, 1usize..=3).prop_flat_map(|(n, d)| {
        // Integer grid coordinates make distance ties common, which exercises tie-breaking.
        (prop::collection::vec(-3i32..=3, n * d), Just(n), Just(d), 1usize..=n.min(5))
            .prop_map(|(v, n, d, k)| (Points::new(n, d, v.into_iter().map(f64::from).collect()).unwrap(), k))
    })
}

fn centroids_for(points: &Points, k: usize, seed: u64) -> Vec<Vec<f64>> {
    uniform(k, points.d(), seed).rows().map(|r| r.iter().map(|v| v * 6.0 - 3.0).collect()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn every_method_partitions_all_rows((points, k) in small_points(), seed in 0u64..1000) {
        for method in Method::ALL {
            let p = Partition::by_method(method, &points, k, seed, 3).unwrap();
            prop_assert_eq!(p.labels.len(), points.n());
            prop_assert!(p.labels.iter().all(|&l| l < k));
            let mut seen: Vec<usize> = p.groups().concat();
            seen.sort_unstable();
            prop_assert_eq!(seen, (0..points.n()).collect::<Vec<_>>());
            prop_assert_eq!(p.centroids.len(), k);
            prop_assert!((p.cost - cost(&points, &p.labels, &p.centroids)).abs() < 1e-9);
            if method != Method::KMeans {
                is_balanced(&p.sizes(), points.n());
            }
        }
    }

    #[test]
    fn greedy_follows_the_papers_rule((points, k) in small_points(), seed in 0u64..1000) {
        let centroids = centroids_for(&points, k, seed);
        prop_assert_eq!(greedy_assignment(&points, &centroids), greedy_reference(&points, &centroids));
        // Also on centroids that coincide with data points (many exact ties).
        let on_points: Vec<Vec<f64>> = (0..k).map(|j| points.row(j).to_vec()).collect();
        prop_assert_eq!(greedy_assignment(&points, &on_points), greedy_reference(&points, &on_points));
    }

    #[test]
    fn optimal_assignment_matches_brute_force(
        n in 1usize..=8, k in 1usize..=3, d in 1usize..=2, seed in 0u64..10_000,
    ) {
        prop_assume!(k <= n);
        let points = uniform(n, d, seed);
        let centroids = centroids_for(&points, k, seed + 1).iter()
            .map(|c| c.iter().map(|v| v / 6.0 + 0.5).collect()).collect::<Vec<_>>();
        let labels = optimal_assignment(&points, &centroids).unwrap();
        let mut sizes = vec![0; k];
        labels.iter().for_each(|&l| sizes[l] += 1);
        is_balanced(&sizes, n);
        let ours = cost(&points, &labels, &centroids);
        let best = balanced_labelings(n, k).iter().map(|l| cost(&points, l, &centroids)).fold(f64::INFINITY, f64::min);
        prop_assert!((ours - best).abs() <= 1e-9 * (1.0 + best), "ours {} brute force {}", ours, best);
        let greedy = cost(&points, &greedy_assignment(&points, &centroids), &centroids);
        prop_assert!(ours <= greedy + 1e-12);
    }

    #[test]
    fn balanced_optimal_never_costs_more_than_greedy(n in 2usize..=60, k in 1usize..=6, seed in 0u64..1000) {
        prop_assume!(k <= n);
        let points = uniform(n, 2, seed);
        let greedy = Partition::balanced_greedy(&points, k, seed, 4).unwrap();
        let optimal = Partition::balanced_optimal(&points, k, seed, 4).unwrap();
        prop_assert!(optimal.cost <= greedy.cost + 1e-9, "optimal {} greedy {}", optimal.cost, greedy.cost);
    }

    #[test]
    fn same_seed_same_result((points, k) in small_points(), seed in 0u64..1000) {
        for method in Method::ALL {
            let a = Partition::by_method(method, &points, k, seed, 3).unwrap();
            let b = Partition::by_method(method, &points, k, seed, 3).unwrap();
            prop_assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
        }
    }
}

#[test]
fn balanced_optimal_reaches_the_global_optimum_on_separated_blobs() {
    // 9 points in 3 tight blobs of 3: the best balanced partition is the blobs themselves.
    let (points, truth) = blobs(9, 2, 3, 0.3, 7);
    let p = Partition::balanced_optimal(&points, 3, 0, 5).unwrap();
    let brute = balanced_labelings(9, 3)
        .iter()
        .map(|l| cost(&points, l, &gsl_partition::kmeans::means(&points, l, 3)))
        .fold(f64::INFINITY, f64::min);
    assert!((p.cost - brute).abs() < 1e-9, "ours {} brute force {}", p.cost, brute);
    assert_same_grouping(&p.labels, &truth);
}

fn assert_same_grouping(a: &[usize], b: &[usize]) {
    for i in 0..a.len() {
        for j in 0..a.len() {
            assert_eq!(a[i] == a[j], b[i] == b[j], "rows {i} and {j} grouped differently");
        }
    }
}

#[test]
fn kmeans_separates_well_separated_blobs_exactly() {
    for (n, d, k) in [(60, 2, 4), (200, 5, 6), (1000, 3, 8)] {
        let (points, truth) = blobs(n, d, k, 0.5, 11);
        let p = Partition::kmeans(&points, k, 3, 10).unwrap();
        assert_same_grouping(&p.labels, &truth);
    }
}

#[test]
fn balanced_methods_recover_equal_sized_blobs() {
    let (points, truth) = blobs(64, 2, 4, 0.5, 5);
    for method in [Method::BalancedGreedy, Method::BalancedOptimal] {
        let p = Partition::by_method(method, &points, 4, 1, 10).unwrap();
        assert_same_grouping(&p.labels, &truth);
    }
}

#[test]
fn twenty_nine_into_four_is_seven_seven_seven_eight() {
    let points = uniform(29, 2, 3);
    for method in [Method::Random, Method::BalancedGreedy, Method::BalancedOptimal] {
        let mut sizes = Partition::by_method(method, &points, 4, 0, 10).unwrap().sizes();
        sizes.sort_unstable();
        assert_eq!(sizes, vec![7, 7, 7, 8], "{method}");
    }
}

#[test]
fn kmeans_on_uneven_blobs_gives_uneven_sizes_and_balanced_does_not() {
    // Blobs of 4, 6, 9 and 10 points, the paper's vanilla-clustering sizes.
    let mut rows = Vec::new();
    let (all, _) = blobs(40, 2, 4, 0.3, 2);
    for (blob, count) in [(0usize, 4usize), (1, 6), (2, 9), (3, 10)] {
        rows.extend(all.rows().skip(blob).step_by(4).take(count).map(<[f64]>::to_vec));
    }
    let points = Points::from_rows(&rows).unwrap();
    let mut km = Partition::kmeans(&points, 4, 0, 10).unwrap().sizes();
    km.sort_unstable();
    assert_eq!(km, vec![4, 6, 9, 10]);
    let mut bal = Partition::balanced_greedy(&points, 4, 0, 10).unwrap().sizes();
    bal.sort_unstable();
    assert_eq!(bal, vec![7, 7, 7, 8]);
}

#[test]
fn random_partition_depends_on_seed() {
    let points = uniform(30, 2, 0);
    let a = Partition::random(&points, 3, 1).unwrap().labels;
    let b = Partition::random(&points, 3, 2).unwrap().labels;
    assert_ne!(a, b);
}

#[derive(serde::Deserialize)]
struct PcaFixture {
    x: Vec<Vec<f64>>,
    dims: usize,
    components: Vec<Vec<f64>>,
    projection: Vec<Vec<f64>>,
    explained_variance_ratio: Vec<f64>,
}

#[test]
fn pca_matches_numpy_reference() {
    let fx: PcaFixture = serde_json::from_str(include_str!("fixtures/pca.json")).unwrap();
    let points = Points::from_rows(&fx.x).unwrap();
    let pca = Pca::fit(&points, fx.dims).unwrap();
    let proj = pca.transform(&points);
    for c in 0..fx.dims {
        assert!((pca.explained_variance_ratio[c] - fx.explained_variance_ratio[c]).abs() < 1e-10);
        // SVD defines each axis up to sign: align ours to the reference first.
        let sign = if pca.components[c].iter().zip(&fx.components[c]).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
            -1.0
        } else {
            1.0
        };
        for (a, b) in pca.components[c].iter().zip(&fx.components[c]) {
            assert!((sign * a - b).abs() < 1e-10, "component {c}: {a} vs {b}");
        }
        for (i, row) in fx.projection.iter().enumerate() {
            assert!((sign * proj.row(i)[c] - row[c]).abs() < 1e-9, "row {i} component {c}");
        }
    }
}

#[test]
fn pca_sign_convention_is_deterministic() {
    let points = uniform(20, 4, 9);
    let pca = Pca::fit(&points, 2).unwrap();
    for c in &pca.components {
        let lead = c.iter().copied().fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
        assert!(lead > 0.0);
        assert!((c.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn bad_parameters_are_named() {
    let points = uniform(5, 3, 0);
    let cfg = |k, pca_dims| PartitionConfig { k, pca_dims, ..Default::default() };
    assert_eq!(partition(&points, &cfg(0, Some(2))).unwrap_err(), PartitionError::ZeroK);
    assert_eq!(partition(&points, &cfg(6, Some(2))).unwrap_err(), PartitionError::KTooLarge { k: 6, n: 5 });
    assert_eq!(
        partition(&points, &cfg(2, Some(4))).unwrap_err(),
        PartitionError::PcaExceedsDim { dims: 4, d: 3 }
    );
    assert_eq!(partition(&points, &cfg(2, Some(0))).unwrap_err(), PartitionError::ZeroPcaDims);
    let wide = uniform(3, 10, 0);
    assert_eq!(
        partition(&wide, &cfg(2, Some(5))).unwrap_err(),
        PartitionError::PcaExceedsRows { dims: 5, n: 3 }
    );
    let zero_row = Points::new(2, 2, vec![1.0, 2.0, 0.0, 0.0]).unwrap();
    assert_eq!(partition(&zero_row, &cfg(1, None)).unwrap_err(), PartitionError::ZeroNorm { row: 1 });
    let err = Points::new(2, 2, vec![1.0, f64::NAN, 0.0, 0.0]).unwrap_err();
    assert!(matches!(err, PartitionError::NonFinite { row: 0, col: 1, .. }));
    assert_eq!(err.to_string().split_whitespace().take(4).collect::<Vec<_>>(), ["row", "0,", "column", "1:"]);
    assert_eq!(Points::new(0, 2, vec![]).unwrap_err(), PartitionError::Empty);
}

#[test]
fn k_equal_n_and_k_one_are_fine() {
    let points = uniform(6, 2, 4);
    for method in Method::ALL {
        assert_eq!(Partition::by_method(method, &points, 6, 0, 2).unwrap().sizes(), vec![1; 6]);
        assert_eq!(Partition::by_method(method, &points, 1, 0, 2).unwrap().sizes(), vec![6]);
    }
}

/// Independent exact solver for the same problem: the Hungarian algorithm (pathfinding's
/// Kuhn–Munkres) on repeated centroids. Each group gets ⌊n/k⌋ "required" columns, made
/// attractive by a large bonus so all are used, plus one optional column; the optional columns
/// left unused are exactly k − n mod k.
fn hungarian_cost(points: &Points, centroids: &[Vec<f64>]) -> f64 {
    use pathfinding::prelude::{kuhn_munkres_min, Matrix};
    let (n, k) = (points.n(), centroids.len());
    let floor = n / k;
    let scale = 1e9;
    let bonus: i64 = 1 << 50;
    let mut cols = Vec::new();
    for j in 0..k {
        cols.extend(std::iter::repeat_n((j, true), floor));
        cols.push((j, false));
    }
    let weights = Matrix::from_fn(n, cols.len(), |(i, c)| {
        let (j, required) = cols[c];
        let w = (sq(points.row(i), &centroids[j]) * scale).round() as i64;
        if required {
            w - bonus
        } else {
            w
        }
    });
    let (_, assignment) = kuhn_munkres_min(&weights);
    assignment.iter().enumerate().map(|(i, &c)| sq(points.row(i), &centroids[cols[c].0])).sum()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(60))]
    #[test]
    fn optimal_assignment_matches_hungarian(n in 2usize..=45, k in 2usize..=7, seed in 0u64..10_000) {
        prop_assume!(k <= n);
        let points = uniform(n, 2, seed);
        let centroids: Vec<Vec<f64>> = uniform(k, 2, seed + 7).to_rows();
        let ours = cost(&points, &optimal_assignment(&points, &centroids).unwrap(), &centroids);
        let reference = hungarian_cost(&points, &centroids);
        prop_assert!((ours - reference).abs() < 1e-6, "ours {} hungarian {}", ours, reference);
    }
}

/// n × k beyond what the balanced methods take is refused before any work (was: a 9.6 GB
/// allocation and an abort for 30,000 rows and k = 20,000).
#[test]
fn balanced_methods_refuse_more_pairs_than_they_take() {
    let pts = uniform(30_000, 2, 7);
    for method in [Method::BalancedGreedy, Method::BalancedOptimal] {
        let t0 = std::time::Instant::now();
        let e = Partition::by_method(method, &pts, 20_000, 0, 1).unwrap_err();
        assert!(matches!(e, PartitionError::TooManyPairs { n: 30_000, k: 20_000, .. }), "{e}");
        assert!(e.to_string().contains("lower k"), "{e}");
        assert!(t0.elapsed().as_secs() < 5, "it worked before refusing");
    }
    // The paper's scale and far beyond it still run.
    assert!(Partition::balanced_greedy(&uniform(2_000, 2, 7), 16, 0, 1).is_ok());
}
