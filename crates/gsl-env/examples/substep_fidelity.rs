//! Does a cheaper physics step change the task? Runs the scripted expert on every faucet with
//! the same seeds at the defaults (500 Hz: 25 substeps, ManiSkill2's rate; rapier's 4 solver
//! iterations of 1 PGS sweep each) and at each candidate, and compares per-faucet success and
//! the target joint's angle trajectory.
//!
//! `cargo run --release -p gsl-env --example substep_fidelity -- <episodes> <candidate>...`
//! with each candidate `SUBSTEPSxSOLVERxPGS`, e.g. `25x1x25` (500 Hz, one solver iteration of
//! 25 PGS sweeps: the shape of ManiSkill2's PhysX setting, 25 position iterations per 500 Hz
//! step) or `25x8x1` (is the default itself converged?); a `/step` suffix builds the arm's
//! mass matrix once per physics step (`25x4x1/step`, the Panda's default since 2026-12-22). The
//! reference runs once: `25x4x1`, rapier's own schedule, the default every committed table here
//! was measured against (name `25x4x1/step` as a candidate to compare with today's default).
//! Each faucet's row goes to stderr as it finishes, the table and summary to stdout.
//!
//! `-- --plain-v2 <episodes> <candidate>...` asks suite version 2's curation question instead
//! (`docs/suite-v2.md`, rule 2): the plain expert (`STYLES[0]`, no rehearsal) on version 2's
//! 60 faucets, on the curation's episode seeds (`gsl env rollout`'s), every episode run.
//! `--faucets N` (after it, if both) runs the first N faucets only.

use gsl_env::faucet::expert::{Expert, STYLES};
use gsl_env::faucet::{FaucetSuite, SuiteVersion, TaskConfig, TurnFaucet};
use gsl_env::Env;
use rayon::prelude::*;
use std::sync::Arc;

/// Which question: the rehearsing expert on version 1 (seeds 0, 1, …), or version 2's curation.
#[derive(Clone, Copy)]
enum Mode {
    Rehearsing,
    PlainV2,
}

fn trajectory(
    suite: &Arc<FaucetSuite>,
    task: &TaskConfig,
    v: usize,
    episode: u64,
    mode: Mode,
) -> (bool, Vec<f32>) {
    let mut env = TurnFaucet::new(suite.clone(), task.clone());
    let (seed, mut expert) = match mode {
        Mode::Rehearsing => (episode, Expert::default()),
        Mode::PlainV2 => (gsl_seed::rollout_episode(0, episode), Expert::with_style(STYLES[0])),
    };
    env.reset(seed, v).expect("reset");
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

fn parse_candidate(s: &str, reference: &TaskConfig) -> Result<TaskConfig, String> {
    // `/step`: the arm's mass matrix built once per physics step (`mass_matrix_per_step`).
    let (shape, mass_matrix_per_step) = match s.strip_suffix("/step") {
        Some(shape) => (shape, true),
        None => (s, false),
    };
    let parts: Vec<usize> =
        shape.split('x').map(str::parse).collect::<Result<_, _>>().map_err(|e| format!("{s}: {e}"))?;
    match parts[..] {
        [substeps, solver_iterations, pgs_iterations] => {
            let t = TaskConfig {
                substeps,
                solver_iterations,
                pgs_iterations,
                mass_matrix_per_step,
                ..reference.clone()
            };
            t.validate().map_err(|e| format!("{s}: {e}"))?;
            Ok(t)
        }
        _ => Err(format!("{s}: a candidate is SUBSTEPSxSOLVERxPGS[/step], e.g. 25x1x25 or 25x4x1/step")),
    }
}

fn label(t: &TaskConfig) -> String {
    let rate = if t.mass_matrix_per_step { "/step" } else { "" };
    format!("{}x{}x{}{rate}", t.substeps, t.solver_iterations, t.pgs_iterations)
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mode = if args.first().map(String::as_str) == Some("--plain-v2") {
        args.remove(0);
        Mode::PlainV2
    } else {
        Mode::Rehearsing
    };
    let mut faucets = 60;
    if args.first().map(String::as_str) == Some("--faucets") {
        match args.get(1).map(|n| n.parse::<usize>()) {
            Some(Ok(n)) if (1..=60).contains(&n) => faucets = n,
            _ => {
                eprintln!("substep_fidelity: --faucets takes a count from 1 to 60");
                std::process::exit(2);
            }
        }
        args.drain(..2);
    }
    let reference = TaskConfig { mass_matrix_per_step: false, ..TaskConfig::default() };
    let parsed = args.first().map(|s| s.parse::<u64>()).transpose();
    let (episodes, candidates) = match (parsed, args.len()) {
        (Ok(Some(e)), n) if n >= 2 && e > 0 => {
            let c: Result<Vec<TaskConfig>, String> =
                args[1..].iter().map(|s| parse_candidate(s, &reference)).collect();
            match c {
                Ok(c) => (e, c),
                Err(msg) => {
                    eprintln!("substep_fidelity: {msg}");
                    std::process::exit(2);
                }
            }
        }
        _ => {
            eprintln!(
                "usage: substep_fidelity [--plain-v2] [--faucets N] <episodes> <SUBSTEPSxSOLVERxPGS[/step]>...   e.g. 3 25x1x25 25x8x1"
            );
            std::process::exit(2);
        }
    };
    let suite = Arc::new(match mode {
        Mode::Rehearsing => FaucetSuite::builtin(60, 0).expect("suite"),
        Mode::PlainV2 => FaucetSuite::procedural(SuiteVersion::V2, 60, 0).expect("suite"),
    });
    let configs: Vec<TaskConfig> = std::iter::once(reference.clone()).chain(candidates).collect();
    let start = std::time::Instant::now();
    // rows[v][c] = (success rate, largest |angle - reference angle| over the episodes).
    let rows: Vec<Vec<(f64, f32)>> = (0..faucets)
        .into_par_iter()
        .map(|v| {
            let runs: Vec<Vec<(bool, Vec<f32>)>> = configs
                .iter()
                .map(|t| (0..episodes).map(|e| trajectory(&suite, t, v, e, mode)).collect())
                .collect();
            let row: Vec<(f64, f32)> = runs
                .iter()
                .map(|eps| {
                    let ok = eps.iter().filter(|r| r.0).count() as f64 / episodes as f64;
                    // Compare over the steps both ran (an earlier success ends one of them).
                    let worst = eps
                        .iter()
                        .zip(&runs[0])
                        .map(|(c, r)| c.1.iter().zip(&r.1).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max))
                        .fold(0.0f32, f32::max);
                    (ok, worst)
                })
                .collect();
            let cells: Vec<String> =
                row.iter().map(|(ok, d)| format!("{:>5.1}% ({d:.2} rad)", 100.0 * ok)).collect();
            eprintln!(
                "{} {}  [{:.0} s]",
                suite.variations[v].id,
                cells.join("  "),
                start.elapsed().as_secs_f64()
            );
            row
        })
        .collect();
    let names: Vec<String> = configs.iter().map(label).collect();
    println!("faucet  {}", names.iter().map(|n| format!("{n:>18}")).collect::<String>());
    for (v, row) in rows.iter().enumerate() {
        let cells: String = row.iter().map(|(ok, d)| format!("{:>9.1}% {d:>6.2}r", 100.0 * ok)).collect();
        println!("{}  {cells}", suite.variations[v].id);
    }
    let n = rows.len();
    for (c, name) in names.iter().enumerate() {
        let mean = rows.iter().map(|r| r[c].0).sum::<f64>() / n as f64;
        let at90 = rows.iter().filter(|r| r[c].0 >= 0.9).count();
        let same = rows.iter().filter(|r| r[c].0 == r[0].0).count();
        let better = rows.iter().filter(|r| r[c].0 > r[0].0).count();
        let worse = rows.iter().filter(|r| r[c].0 < r[0].0).count();
        let close = rows.iter().filter(|r| r[c].1 < 0.05).count();
        let mut diffs: Vec<f32> = rows.iter().map(|r| r[c].1).collect();
        diffs.sort_by(f32::total_cmp);
        println!(
            "{name}: mean expert success {:.1}%, {at90}/{n} faucets at >= 90%; against {}: same success on {same}, better {better}, worse {worse}; angle within 0.05 rad on {close}, median largest difference {:.2} rad",
            100.0 * mean,
            names[0],
            diffs[n / 2]
        );
    }
    println!("{episodes} episodes per faucet, {:.0} s", start.elapsed().as_secs_f64());
}
