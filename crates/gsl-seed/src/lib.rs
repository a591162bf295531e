//! Every seed the toolkit derives from another, through one function: [`derive()`].
//!
//! A run has one root seed (`seed` in the config); every random stream below it (a phase's
//! training, an evaluation episode, a demo episode, a faucet's point sample) is
//! `derive(parent, name, index)`: the `index`-th output of a SplitMix64 generator whose state
//! starts at `parent ^ fingerprint(name)`. One formula, so a newcomer reads every derivation on
//! one page; streams of different names are unrelated (they share a seed only by a 2^-64
//! chance).
//!
//! The names in use (a new stream takes a new name; reusing one shares its draws):
//!
//! | stream | name, index | who uses it |
//! |---|---|---|
//! | a pipeline phase, the experiment's intervals | [`stream`]: the phase's name (`"generalist"`, `"eval"`, `"specialist-3"`), 0 | the pipeline, `gsl experiment` |
//! | episode e of a seeded rollout | [`rollout_episode`]: `"rollout-episode"`, e | `gsl env rollout`, `gsl render`, Python's `Env.reset` |
//! | episode e on variation v of an evaluation | [`eval_episode`]: `"eval-variation"`, v, then `"eval-episode"`, e | evaluation, the report, `gsl render` |
//! | PPO's generators | `"ppo-init"`, `"ppo-collect"`, `"ppo-minibatches"`, the update | `gsl_rl::Ppo` |
//! | demos of variation v, the e-th episode tried | `"demo-variation"`, v; `"demo-episode"`, e | the pipeline's demo phase, `gsl_rl::dapg` |
//! | object i's surface sample | `"object-sample"`, i | feature extraction |
//! | PointNet++ pre-training's initial weights and held-out set | `"pretrain-init"`, `"pretrain-held-out"` | `gsl pretrain-encoder` |
//!
//! Inside one generator, rand_chacha's streams (`set_stream`) split a seed into independent
//! sequences without deriving new seeds: the faucet generator (faucet i: stream 1 + i), the
//! vector env's environments (environment i: stream i), the pre-training corpus (shape i:
//! stream i), the partition methods (`gsl_partition::seeded_rng`), an evaluation episode's
//! sampled actions (stream 1 of the episode's seed).
//!
//! [`fingerprint`] (FNV-1a) also names config hashes and files: it is stable across Rust
//! releases, unlike std's hasher.
//!
//! The experiment's seed `s` is the root seed `seed + s` (not a derivation): `gsl run` with that
//! seed reproduces the seed's shared phases.

/// 2^64 / φ, SplitMix64's increment: multiples of it spread small indices over all 64 bits.
pub const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// FNV-1a, 64-bit: a fixed, dependency-free fingerprint of short bytes (std's hasher may change
/// between Rust releases). Not for security.
pub fn fingerprint(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

/// The one seed derivation: the `index`-th output of SplitMix64 (Steele, Lea and Flood 2014)
/// started at state `parent ^ fingerprint(name)`, index 0 being its finaliser applied to the
/// start itself. For one parent and name, distinct indices give distinct seeds (the finaliser
/// is a bijection and `index · GOLDEN` is injective modulo 2^64).
///
/// Written by hand: eight lines, and the `rand` crates' seeding (`SeedableRng::seed_from_u64`)
/// derives a generator's state, not a seed to hand on.
pub fn derive(parent: u64, name: &str, index: u64) -> u64 {
    let mut z = (parent ^ fingerprint(name.as_bytes())).wrapping_add(index.wrapping_mul(GOLDEN));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A named, independent seed below a root seed (`derive(root, name, 0)`): adding a phase never
/// shifts another's stream.
pub fn stream(root: u64, name: &str) -> u64 {
    derive(root, name, 0)
}

/// The environment seed of episode `episode` (0, 1, …) of a seeded rollout: `gsl env rollout
/// --seed S` runs episodes `rollout_episode(S, 0..)`, and so does Python's `env.reset(seed=S)`
/// followed by unseeded resets.
pub fn rollout_episode(seed: u64, episode: u64) -> u64 {
    derive(seed, "rollout-episode", episode)
}

/// The environment seed of evaluation episode `e` on variation `v` (both evaluation modes use
/// it; sampled actions draw from stream 1 of a generator seeded with it).
pub fn eval_episode(seed: u64, v: usize, e: u64) -> u64 {
    derive(derive(seed, "eval-variation", v as u64), "eval-episode", e)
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
    fn derive_is_splitmix64() {
        // SplitMix64 seeded with 0 (the reference generator's published first outputs): with
        // the empty name and parent fingerprint("") the start state is 0, and index i is the
        // generator's i-th output.
        let start = fingerprint(b"");
        assert_eq!(derive(start, "", 1), 0xe220_a839_7b1d_cdaf);
        assert_eq!(derive(start, "", 2), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(derive(start, "", 3), 0x06c4_5d18_8009_454f);
        // Index 0 is the finaliser of the start state itself: stream(GOLDEN ^ fnv(""), "") is the
        // generator's first output again.
        assert_eq!(stream(GOLDEN ^ start, ""), 0xe220_a839_7b1d_cdaf);
    }

    #[test]
    fn named_streams_keep_their_values_from_before_derive() {
        // The formula `stream` had before `derive` existed (SplitMix64's finaliser of
        // root ^ FNV-1a(name)), computed independently in Python: the experiment's committed
        // tables rebuild to the same bootstrap intervals only while these hold.
        assert_eq!(stream(0, "generalist"), 0x7024_3ea0_59db_f1a5);
        assert_eq!(stream(0x5EED, "eval"), 0x428d_622c_a05a_45bf);
    }

    #[test]
    fn named_streams_differ_by_name_and_root() {
        assert_ne!(stream(0, "specialist-0"), stream(0, "specialist-1"));
        assert_ne!(stream(0, "generalist"), stream(1, "generalist"));
    }

    #[test]
    fn derive_is_fnv1a_then_splitmix64_as_published() {
        // FNV-1a 64 of "a" (the published test vector) and SplitMix64 seeded with 0, whose first
        // two outputs are e220a8397b1dcdaf and 6e789e6aa1b965f4 (Vigna's splitmix64.c): index i
        // of a parent that cancels the name's fingerprint is SplitMix64(0)'s i-th output.
        assert_eq!(fingerprint(b"a"), 0xaf63_dc4c_8601_ec8c);
        let cancel = fingerprint(b"eval");
        assert_eq!(derive(cancel, "eval", 1), 0xe220_a839_7b1d_cdaf);
        assert_eq!(derive(cancel, "eval", 2), 0x6e78_9e6a_a1b9_65f4);
        // A named stream is index 0 of its name.
        assert_eq!(stream(7, "eval"), derive(7, "eval", 0));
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
        let idx: std::collections::HashSet<u64> =
            (0..10_000).map(|i| derive(3, "object-sample", i)).collect();
        assert_eq!(idx.len(), 10_000);
        let rollouts: std::collections::HashSet<u64> = (0..10_000).map(|e| rollout_episode(3, e)).collect();
        assert_eq!(rollouts.len(), 10_000);
    }
}
