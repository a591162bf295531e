//! Does a coarser physics step change the task? Runs the scripted expert on every faucet with
//! the same seeds at the defaults (500 Hz: 25 substeps, ManiSkill2's rate; 4 solver
//! iterations and 1 PGS sweep, rapier's) and at a candidate rate, solver iteration count and
//! PGS count, and compares per-faucet success and the target joint's angle trajectory.
//! `cargo run --release -p gsl-env --example substep_fidelity -- <substeps> [episodes] [solver_iterations] [pgs_iterations]`

use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::Env;
use rayon::prelude::*;
use std::sync::Arc;

fn trajectory(suite: &Arc<FaucetSuite>, task: &TaskConfig, v: usize, seed: u64) -> (bool, Vec<f32>) {
    let mut env = TurnFaucet::new(suite.clone(), task.clone());
    env.reset(seed, v).expect("reset");
    let mut expert = Expert::default();
    let mut angles = Vec::new();
    for _ in 0..200 {
        let s = env.step(&expert.act(&env)).expect("step");
        angles.push(env.target_joint().expect("episode").0);
        if s.info.success {
            return (true, angles);
        }
    }
    (false, angles)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let candidate: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let episodes: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let reference = TaskConfig::default();
    let solver_iterations = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(reference.solver_iterations);
    let pgs_iterations = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(reference.pgs_iterations);
    let candidate =
        TaskConfig { substeps: candidate, solver_iterations, pgs_iterations, ..reference.clone() };
    let suite = Arc::new(FaucetSuite::builtin(60, 0).expect("suite"));
    let rows: Vec<(usize, f64, f64, f32)> = (0..suite.len())
        .into_par_iter()
        .map(|v| {
            let (mut ok_ref, mut ok_c, mut worst) = (0, 0, 0.0f32);
            for e in 0..episodes {
                let (a, ta) = trajectory(&suite, &reference, v, e);
                let (b, tb) = trajectory(&suite, &candidate, v, e);
                ok_ref += usize::from(a);
                ok_c += usize::from(b);
                // Compare over the steps both ran (an earlier success ends one of them).
                let d = ta.iter().zip(&tb).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
                worst = worst.max(d);
            }
            (v, ok_ref as f64 / episodes as f64, ok_c as f64 / episodes as f64, worst)
        })
        .collect();
    let close = rows.iter().filter(|r| r.3 < 0.05).count();
    let same = rows.iter().filter(|r| r.1 == r.2).count();
    for (v, a, b, d) in &rows {
        println!(
            "{} success 500 Hz {:>5.1}%  candidate {:>5.1}%  max |angle diff| {:.3} rad",
            suite.variations[*v].id,
            100.0 * a,
            100.0 * b,
            d
        );
    }
    let mean = |f: fn(&(usize, f64, f64, f32)) -> f64| rows.iter().map(f).sum::<f64>() / rows.len() as f64;
    println!(
        "{} substeps, {} solver iterations, {} PGS vs {}, {}, {}: mean success {:.1}% vs {:.1}%; same success on {same}/60 faucets; angle within 0.05 rad on {close}/60",
        candidate.substeps,
        candidate.solver_iterations,
        candidate.pgs_iterations,
        reference.substeps,
        reference.solver_iterations,
        reference.pgs_iterations,
        100.0 * mean(|r| r.2),
        100.0 * mean(|r| r.1)
    );
}
