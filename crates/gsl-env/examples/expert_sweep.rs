//! Expert success per faucet: `cargo run --release -p gsl-env --example expert_sweep [EPISODES]`.
use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::Env;
use std::sync::Arc;

fn main() {
    let episodes: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(10);
    let suite = Arc::new(FaucetSuite::builtin(60, 0).unwrap());
    let mut env = TurnFaucet::new(suite.clone(), TaskConfig::default());
    let t = std::time::Instant::now();
    let mut steps = 0;
    for v in 0..suite.len() {
        let mut ok = 0;
        let mut len = 0;
        for e in 0..episodes {
            env.reset(e * 1000 + v as u64, v).unwrap();
            let mut expert = Expert::default();
            loop {
                let a = expert.act(&env);
                let s = env.step(&a).unwrap();
                steps += 1;
                len += 1;
                if s.terminated || s.truncated {
                    ok += usize::from(s.info.success);
                    break;
                }
            }
        }
        let info = suite.variations[v].info.as_ref().unwrap();
        println!(
            "{} {:<15} {:>3}/{} len {:.0}",
            info.id,
            info.family.name(),
            ok,
            episodes,
            len as f64 / episodes as f64
        );
    }
    println!(
        "{steps} steps in {:.2}s = {:.0} steps/s",
        t.elapsed().as_secs_f64(),
        steps as f64 / t.elapsed().as_secs_f64()
    );
}
