//! Groups from known classes (the generator's faucet families): the "oracle" partition an
//! experiment compares the feature-based ones against.

use crate::{PartitionError, Result};

/// The rule [`regroup`] follows, as recorded beside its groups.
pub const REGROUP_RULE: &str = "one group per class; while more than k, merge the two smallest \
(ties: the earlier classes); while fewer than k, split the largest in two (first half of its rows \
in order, then the rest)";

/// Labels in 0..k for rows of the given classes: each class a group, then merged or split to
/// exactly k groups by [`REGROUP_RULE`], as evenly as the class sizes allow. Groups are numbered
/// by their first row.
pub fn regroup(classes: &[usize], k: usize) -> Result<Vec<usize>> {
    let n = classes.len();
    if k == 0 {
        return Err(PartitionError::ZeroK);
    }
    if k > n {
        return Err(PartitionError::KTooLarge { k, n });
    }
    let mut names: Vec<usize> = classes.to_vec();
    names.sort_unstable();
    names.dedup();
    let mut groups: Vec<Vec<usize>> =
        names.iter().map(|c| (0..n).filter(|&i| classes[i] == *c).collect()).collect();
    while groups.len() > k {
        // The two smallest; stable sort keeps earlier classes first among equal sizes.
        let mut order: Vec<usize> = (0..groups.len()).collect();
        order.sort_by_key(|&g| groups[g].len());
        let (a, b) = (order[0].min(order[1]), order[0].max(order[1]));
        let moved = groups.remove(b);
        groups[a].extend(moved);
        groups[a].sort_unstable();
    }
    while groups.len() < k {
        let largest =
            (0..groups.len()).max_by_key(|&g| (groups[g].len(), std::cmp::Reverse(g))).expect("k <= n");
        let g = &mut groups[largest];
        let rest = g.split_off(g.len().div_ceil(2));
        groups.push(rest);
    }
    groups.sort_by_key(|g| g[0]);
    let mut labels = vec![0; n];
    for (l, g) in groups.iter().enumerate() {
        for &i in g {
            labels[i] = l;
        }
    }
    Ok(labels)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sizes(labels: &[usize], k: usize) -> Vec<usize> {
        let mut s = vec![0; k];
        labels.iter().for_each(|&l| s[l] += 1);
        s
    }

    #[test]
    fn five_families_merge_to_four() {
        // Sizes 6, 1, 4, 2, 3: the 1 and the 2 merge.
        let classes: Vec<usize> = [(0, 6), (1, 1), (2, 4), (3, 2), (4, 3)]
            .iter()
            .flat_map(|&(c, m)| std::iter::repeat_n(c, m))
            .collect();
        let l = regroup(&classes, 4).unwrap();
        let mut s = sizes(&l, 4);
        s.sort_unstable();
        assert_eq!(s, vec![3, 3, 4, 6]);
        // Rows of one class stay together when merging only.
        for i in 0..classes.len() {
            for j in 0..classes.len() {
                if classes[i] == classes[j] {
                    assert_eq!(l[i], l[j]);
                }
            }
        }
    }

    #[test]
    fn too_few_classes_split_the_largest() {
        let classes = vec![0, 0, 0, 0, 0, 1, 1];
        let l = regroup(&classes, 4).unwrap();
        assert_eq!(sizes(&l, 4).iter().sum::<usize>(), 7);
        assert!(sizes(&l, 4).iter().all(|s| (1..=3).contains(s)), "{l:?}");
        assert!(regroup(&classes, 8).is_err() && regroup(&classes, 0).is_err());
        assert_eq!(regroup(&[3, 3, 9], 2).unwrap(), vec![0, 0, 1]);
    }
}
