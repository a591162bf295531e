//! Balanced assignment of points to fixed centroids: the paper's greedy rule and an exact
//! minimum-cost assignment, both with group sizes ⌊n/k⌋ or ⌈n/k⌉ and exactly n mod k groups of
//! the larger size.

use crate::error::{PartitionError, Result};
use crate::points::{sq_dist, Points};
use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// Group sizes allowed for n points in k groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capacities {
    /// ⌊n/k⌋: every group gets at least this many.
    pub floor: usize,
    /// n mod k: how many groups get one more.
    pub larger: usize,
}

impl Capacities {
    pub fn new(n: usize, k: usize) -> Self {
        Capacities { floor: n / k, larger: n % k }
    }
    pub fn ceil(&self) -> usize {
        self.floor + usize::from(self.larger > 0)
    }
    /// Whether a group of `size` may take one more point while `n_large` groups already have
    /// the larger size.
    fn has_room(&self, size: usize, n_large: usize) -> bool {
        size < self.floor || (size == self.floor && n_large < self.larger)
    }
}

/// The paper's greedy rule (GSL-PCD §5.2): all n·k (point, centroid) pairs in increasing order of
/// distance; a pair assigns its point if the point is still unassigned and the group not full.
///
/// Ties in distance are broken by point index, then centroid index. Every group may grow to
/// ⌈n/k⌉ until n mod k groups have reached it; from then on the remaining groups are full at
/// ⌊n/k⌋. So the larger groups are the first n mod k to fill in the processing order.
pub fn greedy_assignment(points: &Points, centroids: &[Vec<f64>]) -> Vec<usize> {
    let (n, k) = (points.n(), centroids.len());
    let cap = Capacities::new(n, k);
    let mut pairs: Vec<(f64, u32, u32)> = Vec::with_capacity(n * k);
    for (i, x) in points.rows().enumerate() {
        for (j, c) in centroids.iter().enumerate() {
            pairs.push((sq_dist(x, c), i as u32, j as u32));
        }
    }
    // Squared distance orders pairs exactly as distance does, without the square roots.
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut labels = vec![usize::MAX; n];
    let mut sizes = vec![0usize; k];
    let (mut n_large, mut assigned) = (0, 0);
    for (_, i, j) in pairs {
        let (i, j) = (i as usize, j as usize);
        if labels[i] != usize::MAX || !cap.has_room(sizes[j], n_large) {
            continue;
        }
        labels[i] = j;
        sizes[j] += 1;
        if cap.larger > 0 && sizes[j] == cap.ceil() {
            n_large += 1;
        }
        assigned += 1;
        if assigned == n {
            break;
        }
    }
    labels
}

/// f64 ordered by `total_cmp`, for heap keys.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key(f64);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Key {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The exact minimum of Σ‖x_i − c_label(i)‖² over all assignments with balanced sizes.
///
/// Starts from the greedy assignment and improves it by [`improve_assignment`].
pub fn optimal_assignment(points: &Points, centroids: &[Vec<f64>]) -> Result<Vec<usize>> {
    improve_assignment(points, centroids, greedy_assignment(points, centroids))
}

/// Turns any balanced assignment into a minimum-cost one for these centroids.
///
/// Written by hand because no crate solves this transportation problem at this size: a general
/// min-cost-flow or Hungarian solver on n × n (repeated centroids) is O(n³), and
/// k-means-constrained takes 30 s at n = 10,000. An assignment is optimal exactly when its
/// residual graph has no negative cycle, and here that graph compresses to the k groups:
/// an edge a → b costs min over points p in a of c(p,b) − c(p,a) (move some point from a to b),
/// kept in one lazy-deletion heap per ordered pair (a, b); and since the n mod k larger sizes are
/// a shared pool, a group at ⌊n/k⌋ may take over the extra slot of a group at ⌈n/k⌉ for free
/// (edge a → b of cost 0), after which b must give up a point. Negative cycles are found by
/// Bellman–Ford over the k nodes and cancelled until none is left (cycle cancelling).
/// Warm-started from the previous round's labels, balanced k-means needs only a few
/// cancellations per round.
pub fn improve_assignment(
    points: &Points,
    centroids: &[Vec<f64>],
    mut labels: Vec<usize>,
) -> Result<Vec<usize>> {
    let (n, k) = (points.n(), centroids.len());
    let cap = Capacities::new(n, k);
    if labels.len() != n || labels.iter().any(|&l| l >= k) {
        return Err(PartitionError::Internal("initial labels do not match the points".into()));
    }
    let mut sizes = vec![0usize; k];
    labels.iter().for_each(|&l| sizes[l] += 1);
    if (0..k).any(|j| sizes[j] < cap.floor || sizes[j] > cap.ceil()) {
        return Err(PartitionError::Internal(format!("initial labels are not balanced: sizes {sizes:?}")));
    }
    if k == 1 {
        return Ok(labels);
    }
    let cost = |p: usize, j: usize| sq_dist(points.row(p), &centroids[j]);
    type Heap = BinaryHeap<Reverse<(Key, usize)>>;
    // heaps[a * k + b]: (c(p,b) - c(p,a), p) for points p that were in a when pushed.
    let mut heaps: Vec<Vec<Reverse<(Key, usize)>>> = vec![Vec::new(); k * k];
    let costs_of = |p: usize| -> Vec<f64> { (0..k).map(|j| cost(p, j)).collect() };
    for (p, &a) in labels.iter().enumerate() {
        let c = costs_of(p);
        for b in (0..k).filter(|&b| b != a) {
            heaps[a * k + b].push(Reverse((Key(c[b] - c[a]), p)));
        }
    }
    let mut heaps: Vec<Heap> = heaps.into_iter().map(BinaryHeap::from).collect();

    #[derive(Clone, Copy)]
    enum Edge {
        Move(usize), // the point that moves
        Token,
    }
    let mut weight = vec![f64::INFINITY; k * k];
    let mut mover = vec![usize::MAX; k * k];
    let mut dist = vec![0.0; k];
    let mut pred: Vec<Option<(usize, Edge)>> = vec![None; k];
    // Each cancellation lowers the cost by a positive amount, so this bound is never reached in
    // exact arithmetic; it only guards against rounding making the loop cycle.
    for _ in 0..100 * n + 100 {
        for a in 0..k {
            for b in 0..k {
                let e = a * k + b;
                weight[e] = f64::INFINITY;
                mover[e] = usize::MAX;
                if a == b {
                    continue;
                }
                while let Some(Reverse((Key(w), p))) = heaps[e].peek().copied() {
                    if labels[p] == a {
                        weight[e] = w;
                        mover[e] = p;
                        break;
                    }
                    heaps[e].pop(); // stale: p has left a
                }
                let token = cap.larger > 0 && sizes[a] == cap.floor && sizes[b] == cap.ceil();
                if token && weight[e] > 0.0 {
                    weight[e] = 0.0;
                    mover[e] = usize::MAX;
                }
            }
        }
        // Bellman–Ford from a virtual source joined to every group: a relaxation in round k
        // proves a negative cycle.
        dist.iter_mut().for_each(|d| *d = 0.0);
        pred.iter_mut().for_each(|p| *p = None);
        let mut last_relaxed = None;
        for _ in 0..k {
            last_relaxed = None;
            for a in 0..k {
                for b in 0..k {
                    let w = weight[a * k + b];
                    let candidate = dist[a] + w;
                    // The tolerance keeps rounding from "improving" around a zero-cost cycle
                    // (two identical points in two groups).
                    if w.is_finite() && candidate < dist[b] - 1e-12 * (1.0 + dist[b].abs()) {
                        dist[b] = candidate;
                        let edge = match mover[a * k + b] {
                            usize::MAX => Edge::Token,
                            p => Edge::Move(p),
                        };
                        pred[b] = Some((a, edge));
                        last_relaxed = Some(b);
                    }
                }
            }
            if last_relaxed.is_none() {
                return Ok(labels); // no negative cycle: optimal
            }
        }
        // Walk back k steps to be sure to stand on the cycle, then collect it.
        let mut on_cycle = last_relaxed.expect("relaxed in the last round");
        for _ in 0..k {
            on_cycle = pred[on_cycle].expect("relaxed nodes have a predecessor").0;
        }
        let mut cycle = Vec::new(); // (from, to, edge)
        let mut at = on_cycle;
        loop {
            let (from, edge) = pred[at].expect("on the cycle");
            cycle.push((from, at, edge));
            at = from;
            if at == on_cycle || cycle.len() > k {
                break;
            }
        }
        let gain: f64 = cycle.iter().map(|&(a, b, _)| weight[a * k + b]).sum();
        if at != on_cycle || gain >= 0.0 {
            return Err(PartitionError::Internal(
                "Bellman-Ford reported a cycle that is not negative".into(),
            ));
        }
        for &(from, to, edge) in &cycle {
            if let Edge::Move(p) = edge {
                labels[p] = to;
                sizes[from] -= 1;
                sizes[to] += 1;
                let c = costs_of(p);
                for b in (0..k).filter(|&b| b != to) {
                    heaps[to * k + b].push(Reverse((Key(c[b] - c[to]), p)));
                }
            }
        }
    }
    Err(PartitionError::Internal("cycle cancelling did not converge".into()))
}
