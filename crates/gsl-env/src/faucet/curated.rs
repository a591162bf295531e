//! Version 2's curation (`docs/suite-v2.md`, rule 2): for each index of the 60, the first
//! candidate the plain scripted expert turns in at least 9 of 10 episodes. Written by
//! `cargo run --release -p gsl-env --example curate_v2`; re-checked by the ignored test
//! `cargo test -p gsl-env --release --test suite_v2 -- --ignored`.

/// Candidate taken for each index (0: version 1's own draw, rescaled).
#[rustfmt::skip]
pub const V2_CANDIDATES: [u32; 60] = [0, 6, 0, 0, 0, 0, 1, 1, 2, 0, 0, 7, 1, 0, 0, 0, 1, 1, 0, 2, 0, 7, 0, 0, 0, 1, 1, 3, 0, 2, 0, 1, 4, 0, 0, 0, 0, 0, 0, 0, 0, 1, 2, 0, 1, 0, 0, 0, 0, 3, 2, 2, 0, 2, 0, 0, 0, 0, 0, 1];
