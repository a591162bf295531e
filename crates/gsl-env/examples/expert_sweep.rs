//! Success of the Panda's scripted expert on chosen faucets, in parallel (for working on the
//! expert; `gsl env rollout all` is the user's command).
//! `cargo run --release -p gsl-env --example expert_sweep -- <episodes> [index ...]`
//! (`STYLE=k`: only style k of `expert::STYLES`, no planning).

use gsl_env::faucet::expert::{Expert, STYLES};
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::Env;
use rayon::prelude::*;
use std::sync::Arc;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let episodes: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(4);
    let style: Option<usize> = std::env::var("STYLE").ok().and_then(|s| s.parse().ok());
    let suite = Arc::new(FaucetSuite::builtin(60, 0).expect("built-in suite"));
    let mut indices: Vec<usize> = args[2.min(args.len())..].iter().filter_map(|s| s.parse().ok()).collect();
    if indices.is_empty() {
        indices = (0..60).collect();
    }
    let results: Vec<(usize, String, f64)> = indices
        .par_iter()
        .map(|&i| {
            let mut env = TurnFaucet::new(suite.clone(), TaskConfig::default());
            let mut wins = 0;
            for seed in 0..episodes {
                env.reset(seed, i).expect("reset");
                let mut expert = style.map_or_else(Expert::default, |k| Expert::with_style(STYLES[k]));
                let mut won = false;
                for _ in 0..200 {
                    let a = expert.act(&env);
                    if env.step(&a).expect("step").info.success {
                        wins += 1;
                        won = true;
                        break;
                    }
                }
                if std::env::var_os("VERBOSE").is_some() {
                    let joint = env.target_body().unwrap_or(0);
                    let progress = env.progress().unwrap_or(0.0);
                    eprintln!(
                        "{i} seed {seed} body {joint} won {won} progress {progress:.2} {:?}",
                        expert.style()
                    );
                }
            }
            (
                i,
                suite.variations[i].info.as_ref().map_or("loaded", |x| x.family.name()).to_string(),
                wins as f64 / episodes as f64,
            )
        })
        .collect();
    let mut by_family = std::collections::BTreeMap::<String, Vec<(usize, f64)>>::new();
    for (i, f, s) in results {
        by_family.entry(f).or_default().push((i, s));
    }
    let mut total = 0;
    for (f, xs) in &by_family {
        let ok = xs.iter().filter(|x| x.1 >= 0.9).count();
        total += ok;
        let list: Vec<String> = xs.iter().map(|(i, s)| format!("{i}:{s:.2}")).collect();
        println!("{f:15} {ok}/{} {}", xs.len(), list.join(" "));
    }
    println!("total >= 90%: {total}");
}
