//! Suite version 2's curation (`docs/suite-v2.md`, rule 2): for each of the 60 indices, the
//! first candidate that the plain scripted expert turns in at least 9 of 10 episodes.
//! `cargo run --release -p gsl-env --example curate_v2 -- OUT.json [max_candidates] [index …]`
//! prints the table for `src/faucet/curated.rs` and writes every candidate tried, with its
//! successes, to OUT.json. One index per core (`RAYON_NUM_THREADS` to share the machine).

use gsl_env::faucet::expert::plain_successes;
use gsl_env::faucet::{generator, urdf, FaucetSuite, TaskConfig, TurnFaucet, Variation};
use rayon::prelude::*;
use std::sync::Arc;

const EPISODES: u64 = 10;
/// An index, the candidate it took (if any within the limit), and every (candidate, successes) tried.
type Curated = (usize, Option<u32>, Vec<(u32, u64)>);
const FAILURES_ALLOWED: u64 = 1;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).expect("usage: curate_v2 OUT.json [max_candidates] [index …]").clone();
    let max_candidates: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(50);
    let mut indices: Vec<usize> = args.iter().skip(3).filter_map(|s| s.parse().ok()).collect();
    if indices.is_empty() {
        indices = (0..generator::V2_COUNT).collect();
    }
    let results: Vec<Curated> = indices
        .par_iter()
        .map(|&i| {
            let mut tried = Vec::new();
            for c in 0..max_candidates {
                let (info, generated) = generator::generate_v2_candidate(i, c);
                let obj = urdf::through_files(&generated).expect("a generated faucet loads");
                let variation = Variation::new(info.id.clone(), Some(info), obj).expect("plans");
                let suite = Arc::new(FaucetSuite { variations: vec![variation] });
                let mut env = TurnFaucet::new(suite, TaskConfig::suite_v2_curation());
                let wins = plain_successes(&mut env, 0, EPISODES, FAILURES_ALLOWED).expect("episode");
                eprintln!("index {i} candidate {c}: {wins}/{EPISODES}");
                tried.push((c, wins));
                if wins + FAILURES_ALLOWED >= EPISODES {
                    return (i, Some(c), tried);
                }
            }
            (i, None, tried)
        })
        .collect();
    let table: Vec<String> =
        results.iter().map(|(_, c, _)| c.map_or("NONE".to_string(), |c| c.to_string())).collect();
    println!("[{}]", table.join(", "));
    let json: Vec<serde_json::Value> = results
        .iter()
        .map(|(i, c, tried)| {
            let family = generator::generate_v2_candidate(*i, 0).0.family;
            serde_json::json!({"index": i, "family": family, "taken": c, "tried": tried})
        })
        .collect();
    std::fs::write(&out, serde_json::to_string_pretty(&json).unwrap()).expect("write OUT.json");
}
