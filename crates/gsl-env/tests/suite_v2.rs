//! Suite version 2 (`docs/suite-v2.md`): the real suite's size, version 1's families, and only
//! faucets the plain expert turns.

use gsl_env::faucet::curated::V2_CANDIDATES;
use gsl_env::faucet::expert::plain_successes;
use gsl_env::faucet::generator::{generate, generate_v2_candidate, suite_families, V2_SIZE};
use gsl_env::faucet::{urdf, FaucetSuite, SuiteVersion, TaskConfig, TurnFaucet, Variation};
use gsl_env::Error;
use std::sync::Arc;

#[test]
fn version_2_keeps_version_1s_families_at_the_real_size() {
    let v2 = FaucetSuite::procedural(SuiteVersion::V2, 60, 0).unwrap();
    let families = suite_families(60, 0);
    for (i, v) in v2.variations.iter().enumerate() {
        let info = v.info.as_ref().unwrap();
        assert_eq!(info.family, families[i], "{}", info.id);
        let (lo, hi) = gsl_env::faucet::bounds(&v.object);
        assert!(((hi - lo).max_element() - V2_SIZE).abs() < 1e-3, "{}: {}", info.id, (hi - lo).max_element());
    }
    // A smaller version-2 suite is the first faucets of the 60.
    let small = FaucetSuite::procedural(SuiteVersion::V2, 5, 0).unwrap();
    for (a, b) in small.variations.iter().zip(&v2.variations) {
        assert_eq!(a.object.joints, b.object.joints);
    }
}

#[test]
fn candidate_0_is_version_1s_draw_rescaled() {
    for i in [0, 7, 33] {
        let (v1, _) = generate(i, 60, 0);
        let (v2, _) = generate_v2_candidate(i, 0);
        let shape = |p: &std::collections::BTreeMap<String, f32>| {
            p.iter().filter(|(k, _)| *k != "scale").map(|(k, v)| (k.clone(), *v)).collect::<Vec<_>>()
        };
        assert_eq!(shape(&v1.params), shape(&v2.params), "faucet {i}");
        assert_ne!(
            generate_v2_candidate(i, 1).0.params,
            v2.params,
            "faucet {i}: candidate 1 is another draw"
        );
    }
}

#[test]
fn version_2_exists_only_where_it_was_curated() {
    for (count, seed) in [(61, 0), (20, 1)] {
        let e = FaucetSuite::procedural(SuiteVersion::V2, count, seed).err().expect("refused");
        assert!(matches!(e, Error::NotCurated { .. }), "{e}");
        assert!(e.to_string().contains("version 1"), "{e}");
    }
    assert!(FaucetSuite::procedural(SuiteVersion::V1, 61, 1).is_ok());
}

/// Rule 2 re-checked: each index's candidate passes the plain expert (≥ 9 of 10) and every
/// earlier one fails, on the task the curation ran on (`TaskConfig::suite_v2_curation`;
/// docs/suite-v2.md says what today's default does to it). About 10 minutes on two cores:
/// `cargo test -p gsl-env --release --test suite_v2 -- --ignored`.
#[test]
#[ignore]
fn every_faucet_is_the_first_candidate_the_plain_expert_turns() {
    use rayon::prelude::*;
    (0..V2_CANDIDATES.len()).into_par_iter().for_each(|i| {
        for c in 0..=V2_CANDIDATES[i] {
            let (info, generated) = generate_v2_candidate(i, c);
            let obj = urdf::through_files(&generated).unwrap();
            let suite =
                Arc::new(FaucetSuite { variations: vec![Variation::new(info.id, None, obj).unwrap()] });
            let mut env = TurnFaucet::new(suite, TaskConfig::suite_v2_curation());
            let wins = plain_successes(&mut env, 0, 10, 1).unwrap();
            assert_eq!(wins >= 9, c == V2_CANDIDATES[i], "index {i} candidate {c}: {wins}/10");
        }
    });
}
