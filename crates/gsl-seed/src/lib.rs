//! Every seed the toolkit derives from another seed, in one place.
//!
//! A run has one root seed (`seed` in the config); every random stream below it (a phase's
//! training, an evaluation episode, a demo episode, a faucet's point sample) gets its seed from
//! one of these functions, so a newcomer can see every derivation on one page and two streams
//! never collide by accident.
//!
//! Each function keeps the exact formula its caller used before this module existed: recorded
//! results (the experiment's records, the shipped weights, the tests' seeded figures) depend on
//! them bit for bit. They differ in shape (an XOR with a golden-ratio multiple, a multiply-add,
//! a SplitMix64 of a name's hash) for that historical reason only. Collapsing them into
//! [`stream`] alone would change every seeded result, so it waits for a release that re-records
//! them.
//!
//! | function | who uses it | for |
//! |---|---|---|
//! | [`stream`] | the pipeline, the experiment's intervals | one independent seed per named phase (`"generalist"`, `"eval"`, `"specialist-3"`) |
//! | [`indexed`] | PPO's generators, the pipeline's demos | the i-th of several streams from one seed |
//! | [`rollout_episode`] | `gsl env rollout`, `gsl render`, Python's `Env.reset` | episode e of a seeded rollout |
//! | [`eval_episode`] | evaluation, the report, `gsl render` | episode e on variation v of an evaluation, the same in both modes |
//! | [`demo_episode`] | demo collection | the e-th episode tried for demos |
//! | [`object_sample`] | feature extraction | object i's surface sample |
//! | [`salted`] | PointNet++ pre-training | a stream kept apart from another by a fixed constant |
//! | [`fingerprint`] | the above, config hashes, file names | FNV-1a of bytes: stable across Rust releases, unlike std's hasher |

/// 2^64 / φ, the odd constant of Fibonacci hashing: multiples of it spread small indices over
/// all 64 bits.
pub const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// FNV-1a, 64-bit: a fixed, dependency-free fingerprint of short bytes (std's hasher may change
/// between Rust releases). Not for security.
pub fn fingerprint(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

/// A named, independent seed derived from a root seed: the name's [`fingerprint`] mixed into
/// the root by SplitMix64's finaliser, so adding a phase never shifts another's stream.
pub fn stream(root: u64, name: &str) -> u64 {
    let mut z = root ^ fingerprint(name.as_bytes());
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The `i`-th of several seeds drawn from one: `seed ^ i·GOLDEN` (`i = 0` is `seed` itself).
pub fn indexed(seed: u64, i: u64) -> u64 {
    seed ^ i.wrapping_mul(GOLDEN)
}

/// The environment seed of episode `episode` (0, 1, …) of a seeded rollout: `gsl env rollout
/// --seed S` runs episodes `rollout_episode(S, 0..)`, and so does Python's `env.reset(seed=S)`
/// followed by unseeded resets.
pub fn rollout_episode(seed: u64, episode: u64) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(episode)
}

/// The environment seed of evaluation episode `e` on variation `v` (both evaluation modes use
/// it; sampled actions draw from stream 1 of a generator seeded with it).
pub fn eval_episode(seed: u64, v: usize, e: u64) -> u64 {
    seed.wrapping_mul(0x100_0000_01B3) ^ ((v as u64) << 32) ^ e
}

/// The environment seed of the `e`-th episode tried when collecting demos from `seed` (a prime
/// stride, so the episodes of one variation's seed do not meet another's nearby).
pub fn demo_episode(seed: u64, e: u64) -> u64 {
    seed.wrapping_add(e.wrapping_mul(7919))
}

/// The seed of object `i`'s surface sample in a feature extraction seeded with `seed`
/// (Knuth's MMIX multiplier, then the index).
pub fn object_sample(seed: u64, i: u64) -> u64 {
    seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(i)
}

/// `seed` with a fixed constant XORed in: a second stream that no draw from `seed` touches
/// (PointNet++ pre-training keeps its initial weights and its held-out set apart this way).
pub fn salted(seed: u64, salt: u64) -> u64 {
    seed ^ salt
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprint_is_fnv1a_64() {
        // Published FNV-1a 64-bit test vectors (the FNV reference's test suite).
        assert_eq!(fingerprint(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fingerprint(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fingerprint(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn stream_mixes_with_splitmix64() {
        // SplitMix64 seeded with 0 first outputs 0xe220a8397b1dcdaf (its state is then GOLDEN):
        // the finaliser applied to GOLDEN. With the empty name, stream(GOLDEN ^ fnv(""), "")
        // finalises exactly GOLDEN.
        assert_eq!(stream(GOLDEN ^ fingerprint(b""), ""), 0xe220_a839_7b1d_cdaf);
    }

    #[test]
    fn named_streams_differ_by_name_and_root() {
        assert_ne!(stream(0, "specialist-0"), stream(0, "specialist-1"));
        assert_ne!(stream(0, "generalist"), stream(1, "generalist"));
        assert_eq!(stream(7, "eval"), stream(7, "eval"));
    }

    #[test]
    fn per_index_seeds_are_distinct_over_a_suite() {
        // 60 variations x 100 episodes, as the paper's evaluation: no two cells share a seed.
        let mut seen = std::collections::HashSet::new();
        for v in 0..60 {
            for e in 0..100 {
                assert!(seen.insert(eval_episode(12345, v, e)), "eval seed repeated at v {v} e {e}");
            }
        }
        let idx: std::collections::HashSet<u64> = (0..10_000).map(|i| indexed(3, i)).collect();
        assert_eq!(idx.len(), 10_000);
        assert_eq!(indexed(3, 0), 3);
    }
}
