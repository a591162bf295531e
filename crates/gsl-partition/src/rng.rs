//! The crate's one source of randomness.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The seeded generator every random choice in this crate draws from: ChaCha8 (portable,
/// reproducible across platforms), seeded by `seed`, on an independent `stream`.
pub fn seeded_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}
