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
/// Written by hand because no crate solves this transportation problem at this size: a general
/// min-cost-flow or Hungarian solver on n × n (repeated centroids) is O(n³) and k-means-constrained
/// takes 30 s at n = 10,000. Here we use successive shortest paths on the residual graph
/// compressed to the k groups: points are inserted one at a time, and each insertion augments
/// along a shortest path "new point → group a → (move a point) → group b → … → group with room".
/// The cost of moving some point from a to b is min over points p in a of c(p,b) − c(p,a), kept
/// in one lazy-deletion heap per ordered pair (a, b). The larger sizes are a shared pool of
/// n mod k tokens: a group at ⌊n/k⌋ may also take the token of a group at ⌈n/k⌉ (cost 0), which
/// must then give up a point. With no negative cycles in the residual graph (the invariant of
/// successive shortest paths), Bellman–Ford over k nodes finds each path: O(n·k³) in all.
pub fn optimal_assignment(points: &Points, centroids: &[Vec<f64>]) -> Result<Vec<usize>> {
    let (n, k) = (points.n(), centroids.len());
    let cap = Capacities::new(n, k);
    let cost = |p: usize, j: usize| sq_dist(points.row(p), &centroids[j]);
    let mut labels = vec![usize::MAX; n];
    let mut sizes = vec![0usize; k];
    // heaps[a * k + b]: (c(p,b) - c(p,a), p) for points p that were in a when pushed.
    let mut heaps: Vec<BinaryHeap<Reverse<(Key, usize)>>> = vec![BinaryHeap::new(); k * k];
    let push = |heaps: &mut Vec<BinaryHeap<Reverse<(Key, usize)>>>, p: usize, a: usize| {
        let ca = cost(p, a);
        for b in (0..k).filter(|&b| b != a) {
            heaps[a * k + b].push(Reverse((Key(cost(p, b) - ca), p)));
        }
    };

    #[derive(Clone, Copy)]
    enum Step {
        Source,
        Move(usize, usize), // from group, moved point
        Token(usize),       // from group
    }
    let mut weight = vec![f64::INFINITY; k * k];
    let mut mover = vec![usize::MAX; k * k];
    let mut dist = vec![0.0; k];
    let mut pred = vec![Step::Source; k];

    for i in 0..n {
        let n_large = if cap.larger > 0 { sizes.iter().filter(|&&s| s == cap.ceil()).count() } else { 0 };
        // Edge weights of the compressed residual graph.
        for a in 0..k {
            for b in 0..k {
                let e = a * k + b;
                weight[e] = f64::INFINITY;
                mover[e] = usize::MAX;
                if a == b {
                    continue;
                }
                let heap = &mut heaps[e];
                while let Some(Reverse((Key(w), p))) = heap.peek().copied() {
                    if labels[p] == a {
                        weight[e] = w;
                        mover[e] = p;
                        break;
                    }
                    heap.pop(); // stale: p has left a
                }
                let token = cap.larger > 0 && sizes[a] == cap.floor && sizes[b] == cap.ceil();
                if token && weight[e] > 0.0 {
                    weight[e] = 0.0;
                    mover[e] = usize::MAX;
                }
            }
        }
        for j in 0..k {
            dist[j] = cost(i, j);
            pred[j] = Step::Source;
        }
        // Bellman–Ford; k-1 rounds suffice without negative cycles, stop early when settled.
        for _ in 0..k {
            let mut changed = false;
            for a in 0..k {
                for b in 0..k {
                    let w = weight[a * k + b];
                    // The tolerance keeps rounding from "improving" around a zero-cost cycle
                    // (two identical points in two groups), which would loop the path.
                    let candidate = dist[a] + w;
                    if w.is_finite() && candidate < dist[b] - 1e-12 * (1.0 + dist[b].abs()) {
                        dist[b] = candidate;
                        pred[b] = match mover[a * k + b] {
                            usize::MAX => Step::Token(a),
                            p => Step::Move(a, p),
                        };
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let end = (0..k)
            .filter(|&j| cap.has_room(sizes[j], n_large))
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]).then(a.cmp(&b)))
            .ok_or_else(|| PartitionError::Internal("no group has room".into()))?;
        // Walk the path back to the source, moving points along it.
        let (mut at, mut steps) = (end, 0);
        loop {
            steps += 1;
            if steps > k + 1 {
                return Err(PartitionError::Internal(
                    "augmenting path does not reach the source (negative cycle from rounding)".into(),
                ));
            }
            match pred[at] {
                Step::Source => break,
                Step::Move(from, p) => {
                    labels[p] = at;
                    sizes[from] -= 1;
                    sizes[at] += 1;
                    push(&mut heaps, p, at);
                    at = from;
                }
                Step::Token(from) => at = from,
            }
        }
        labels[i] = at;
        sizes[at] += 1;
        push(&mut heaps, i, at);
    }
    Ok(labels)
}
