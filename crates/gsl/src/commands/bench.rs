//! `gsl bench`: wall-clock figures of our hot paths, printed as a table (or JSON).

use anyhow::Result;
use gsl_partition::{synthetic::uniform, Method, Partition};
use serde::Serialize;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub target: BenchTarget,
}

#[derive(Debug, clap::Subcommand)]
pub enum BenchTarget {
    /// Features of the 60 faucets, sampling (10,000 points) included: shape-hist, and PointNet++
    /// when --weights is given (timing does not depend on the weight values).
    Features {
        #[arg(long, value_name = "FILE")]
        weights: Option<std::path::PathBuf>,
    },
    /// One PPO minibatch step on random data (policy obs→256→256→act with log-std, value
    /// obs→256→256→1, batch 400): forward, loss, backward, clip, Adam. Median of 200.
    PpoStep {
        #[arg(long, default_value_t = 40)]
        obs_dim: usize,
        #[arg(long, default_value_t = 8)]
        act_dim: usize,
        #[arg(long)]
        json: bool,
    },
    /// PPO on Pendulum-v1 with the paper's hyper-parameters: end-to-end samples/s, and the time
    /// of one minibatch step (policy + value forward, backward, Adam).
    Ppo {
        /// Environment steps to run.
        #[arg(long, default_value_t = 40_000)]
        steps: u64,
        #[arg(long, default_value_t = 4)]
        num_envs: usize,
        #[arg(long)]
        json: bool,
    },
    /// TurnFaucet control steps per second (random actions over the 60 faucets): one env on one
    /// thread, and a VecEnv over all cores; for the Panda, where one control step's time goes.
    Env {
        /// Control steps to time per configuration.
        #[arg(long, default_value_t = 20_000)]
        steps: usize,
        #[command(flatten)]
        task: super::env::TaskArgs,
        #[arg(long)]
        json: bool,
    },
    /// Every partition method on uniform 2-D points, n = 60, 1,000, 10,000 and k = 4, 16.
    Partition {
        /// Print JSON rows instead of a table.
        #[arg(long)]
        json: bool,
        /// Only n = 60 and 1,000 (a few seconds).
        #[arg(long)]
        quick: bool,
    },
}

#[derive(Debug, Serialize)]
pub struct PartitionBenchRow {
    pub n: usize,
    pub k: usize,
    pub method: Method,
    /// Median wall time of one call, seconds (k-means with n_init = 10).
    pub seconds: f64,
    pub runs: usize,
    /// Cost relative to plain k-means on the same seed (1.0 = k-means' unbalanced optimum).
    pub cost_vs_kmeans: f64,
}

/// Median time of repeated calls: at least 3 runs, more while under half a second in all.
fn time<T>(mut f: impl FnMut() -> T) -> (f64, usize, T) {
    let mut times = Vec::new();
    let mut total = Duration::ZERO;
    let mut last;
    loop {
        let t = Instant::now();
        last = f();
        let dt = t.elapsed();
        total += dt;
        times.push(dt.as_secs_f64());
        if times.len() >= 3 && (total > Duration::from_millis(500) || times.len() >= 50) {
            break;
        }
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], times.len(), last)
}

pub fn partition_rows(quick: bool) -> Result<Vec<PartitionBenchRow>> {
    let sizes: &[usize] = if quick { &[60, 1_000] } else { &[60, 1_000, 10_000] };
    let mut rows = Vec::new();
    for &n in sizes {
        let points = uniform(n, 2, 42);
        for k in [4, 16] {
            let kmeans_cost = Partition::kmeans(&points, k, 0, 10)?.cost;
            for method in Method::ALL {
                let (seconds, runs, p) = time(|| Partition::by_method(method, &points, k, 0, 10));
                let p = p?;
                rows.push(PartitionBenchRow {
                    n,
                    k,
                    method,
                    seconds,
                    runs,
                    cost_vs_kmeans: p.cost / kmeans_cost,
                });
            }
        }
    }
    Ok(rows)
}

#[derive(Debug, Serialize)]
pub struct EnvBenchRow {
    pub config: String,
    pub envs: usize,
    pub threads: usize,
    pub substeps: usize,
    pub steps_per_second: f64,
    /// Share of the time spent inside rapier's `step` (single env only).
    pub physics_fraction: Option<f64>,
    /// Single env only: microseconds per control step in each part.
    pub breakdown: Option<StepBreakdown>,
}

/// Where one control step's time goes (single env, one thread).
#[derive(Debug, Serialize)]
pub struct StepBreakdown {
    /// `substeps` physics steps (contacts, multibody solve, integration).
    pub physics_us: f64,
    /// The controller: inverse kinematics for pd_ee_delta_pose (Panda only).
    pub controller_us: f64,
    /// The reward's finger-to-handle distance.
    pub distance_us: f64,
    /// Everything else: observation, reward terms, bookkeeping.
    pub other_us: f64,
}

pub fn env_rows(steps: usize, cfg: &gsl_env::faucet::TaskConfig) -> Result<Vec<EnvBenchRow>> {
    use gsl_env::faucet::{FaucetSuite, TurnFaucet};
    use gsl_env::{Env, VecEnv};
    use rand::{Rng, SeedableRng};
    let suite = std::sync::Arc::new(
        FaucetSuite::procedural(cfg.agent.default_suite(), 60, 0).map_err(anyhow::Error::msg)?,
    );
    let cfg = cfg.clone();
    let act = cfg.action_dim();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut rows = Vec::new();

    // One environment, one thread; physics timed on its own by stepping a bare scene.
    let mut env = TurnFaucet::new(suite.clone(), cfg.clone());
    let mut variation = 0;
    env.reset(0, variation)?;
    let t = Instant::now();
    for i in 0..steps {
        let a: Vec<f32> = (0..act).map(|_| rng.random_range(-1.0f32..1.0)).collect();
        let s = env.step(&a)?;
        if s.terminated || s.truncated {
            variation = (variation + 1) % suite.len();
            env.reset(i as u64, variation)?;
        }
    }
    let total = t.elapsed().as_secs_f64();
    // The parts on their own, on a fresh episode per faucet, random actions.
    let (mut physics, mut controller, mut distance, mut n) = (0.0, 0.0, 0.0, 0usize);
    let per_faucet = (steps.min(6_000) / suite.len()).max(1);
    for v in 0..suite.len() {
        env.reset(v as u64, v)?;
        for _ in 0..per_faucet {
            let a: Vec<f32> = (0..act).map(|_| rng.random_range(-1.0f32..1.0)).collect();
            let scene = env.scene_mut().expect("reset");
            let t = Instant::now();
            let targets = scene.arm().map(|arm| {
                let q = arm.qpos(&scene.world);
                gsl_env::panda::controller::targets(cfg.controller, &a, &q)
            });
            controller += t.elapsed().as_secs_f64();
            if let (Some(arm), Some(t)) = (scene.arm().cloned(), targets) {
                arm.set_targets(&mut scene.world, &t.qpos);
            }
            let target = scene.effector_state().0;
            let t = Instant::now();
            for _ in 0..cfg.substeps {
                scene.step(target);
            }
            physics += t.elapsed().as_secs_f64();
            let t = Instant::now();
            std::hint::black_box(
                scene.effector_distance_to_body(scene.plan.joints[scene.plan.switches[0]].child_body),
            );
            distance += t.elapsed().as_secs_f64();
            n += 1;
        }
    }
    let per_step = total / steps as f64;
    let us = |x: f64| 1e6 * x / n as f64;
    rows.push(EnvBenchRow {
        config: "single env".into(),
        envs: 1,
        threads: 1,
        substeps: cfg.substeps,
        steps_per_second: steps as f64 / total,
        physics_fraction: Some((physics / n as f64 / per_step).min(1.0)),
        breakdown: Some(StepBreakdown {
            physics_us: us(physics),
            controller_us: us(controller),
            distance_us: us(distance),
            other_us: (1e6 * per_step - us(physics) - us(controller) - us(distance)).max(0.0),
        }),
    });

    let threads = rayon::current_num_threads();
    for envs in [threads, 4 * threads] {
        // Forced serial, forced rayon, and VecEnv's own choice from timing its first steps.
        for mode in [Some(false), Some(true), None] {
            let all: Vec<usize> = (0..suite.len()).collect();
            let list = (0..envs).map(|_| TurnFaucet::new(suite.clone(), cfg.clone())).collect();
            let mut v = VecEnv::new(list, all, 0)?;
            if let Some(parallel) = mode {
                v.set_parallel(parallel);
            }
            let rounds = steps / envs;
            let t = Instant::now();
            for _ in 0..rounds {
                let a: Vec<f32> = (0..envs * act).map(|_| rng.random_range(-1.0f32..1.0)).collect();
                v.step(&a)?;
            }
            let way = |p: Option<bool>| if p == Some(true) { "rayon" } else { "serial" };
            let config = match mode {
                Some(p) => format!("VecEnv x{envs} {}", way(Some(p))),
                None => format!("VecEnv x{envs} auto: {}", way(v.is_parallel())),
            };
            rows.push(EnvBenchRow {
                config,
                envs,
                threads,
                substeps: cfg.substeps,
                steps_per_second: (rounds * envs) as f64 / t.elapsed().as_secs_f64(),
                physics_fraction: None,
                breakdown: None,
            });
        }
    }
    Ok(rows)
}

#[derive(Debug, Serialize)]
pub struct PpoBench {
    pub steps: u64,
    pub samples_per_second: f64,
    pub collect_seconds_per_4000: f64,
    pub update_seconds_per_4000: f64,
    pub minibatch_step_ms: f64,
    pub final_mean_return: Option<f64>,
}

pub fn ppo_bench(steps: u64, num_envs: usize) -> Result<PpoBench> {
    use gsl_env::pendulum::Pendulum;
    use gsl_env::VecEnv;
    use gsl_rl::{Ppo, PpoConfig};
    let cfg = PpoConfig { num_envs, ..PpoConfig::default() };
    let mut venv = VecEnv::new((0..num_envs).map(|_| Pendulum::new()).collect(), vec![0], 0)?;
    let mut ppo = Ppo::new(cfg, 3, 1, 2.0, 0)?;
    let (mut collect, mut update, mut minibatches, mut last) = (0.0, 0.0, 0usize, None);
    let t = Instant::now();
    while ppo.global_step < steps {
        let ro = ppo.collect(&mut venv)?;
        collect += ro.collect_seconds;
        let u = Instant::now();
        let st = ppo.update(&ro, steps, None)?;
        update += u.elapsed().as_secs_f64();
        minibatches += st.epochs_run * ro.len().div_ceil(ppo.cfg.minibatch_size);
        last = st.mean_return;
    }
    let total = t.elapsed().as_secs_f64();
    let per = 4000.0 / ppo.global_step as f64;
    Ok(PpoBench {
        steps: ppo.global_step,
        samples_per_second: ppo.global_step as f64 / total,
        collect_seconds_per_4000: collect * per,
        update_seconds_per_4000: update * per,
        minibatch_step_ms: 1e3 * update / minibatches as f64,
        final_mean_return: last,
    })
}

/// Median milliseconds of one minibatch step (policy + value), as `gsl bench ppo-step`.
pub fn ppo_step_ms(obs_dim: usize, act_dim: usize) -> Result<f64> {
    use gsl_rl::{Ppo, PpoConfig, Rollout, Workspace};
    use rand::{Rng, SeedableRng};
    let n = 400;
    let mut ppo = Ppo::new(PpoConfig::default(), obs_dim, act_dim, 1.0, 0)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut gauss = |k: usize| -> Vec<f32> { (0..k).map(|_| rng.random_range(-1.0f32..1.0)).collect() };
    let ro = Rollout {
        obs: gauss(n * obs_dim),
        actions: gauss(n * act_dim),
        logp: gauss(n).iter().map(|v| v - 10.0).collect(),
        values: gauss(n),
        advantages: gauss(n),
        returns: gauss(n),
        ..Default::default()
    };
    let chunk: Vec<usize> = (0..n).collect();
    let mut ws = Workspace::default();
    let mut times = Vec::new();
    for i in 0..220 {
        let t = Instant::now();
        ppo.minibatch_gradient(&ro, &chunk, None, &mut ws)?;
        ppo.apply_gradient(&ws.grads, 3e-4);
        if i >= 20 {
            times.push(t.elapsed().as_secs_f64());
        }
    }
    times.sort_by(f64::total_cmp);
    Ok(1e3 * times[times.len() / 2])
}

pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.target {
        BenchTarget::Features { weights } => {
            use crate::features::{compute, suite_objects, Encoder};
            let suite = gsl_env::faucet::FaucetSuite::builtin(60, 0).map_err(anyhow::Error::msg)?;
            let objects = suite_objects(&suite);
            let mut runs = vec![
                ("shape-hist", Encoder::ShapeHist, None),
                ("pointnet2 (built-in weights)", Encoder::Pointnet2, None),
            ];
            if let Some(w) = weights {
                runs.push(("pointnet2 (--weights)", Encoder::Pointnet2, Some(w.as_path())));
            }
            for (name, enc, w) in runs {
                let t = Instant::now();
                let f = compute(&objects, enc, w, 10_000, 0)?;
                outln!(
                    "{name}: 60 objects x 10,000 points -> {} features in {:.3} s, sampling included ({} threads)",
                    f[0].len(),
                    t.elapsed().as_secs_f64(),
                    rayon::current_num_threads()
                )?;
            }
        }
        &BenchTarget::PpoStep { obs_dim, act_dim, json } => {
            let ms = ppo_step_ms(obs_dim, act_dim)?;
            if json {
                outln!(
                    "{}",
                    serde_json::json!({"obs_dim": obs_dim, "act_dim": act_dim, "batch": 400, "policy_and_value_ms": ms})
                )?;
            } else {
                outln!("one PPO minibatch step, {obs_dim}→256→256→{act_dim} policy + value, batch 400: {ms:.2} ms (median of 200)")?;
            }
        }
        &BenchTarget::Ppo { steps, num_envs, json } => {
            let b = ppo_bench(steps, num_envs)?;
            if json {
                outln!("{}", serde_json::to_string_pretty(&b)?)?;
            } else {
                outln!(
                    "PPO Pendulum-v1, paper hyper-parameters, {} steps: {:.0} samples/s; per 4,000 samples: collect {:.3} s, update {:.3} s; one minibatch step {:.2} ms (policy + value, batch 400); last mean return {:.1}",
                    b.steps,
                    b.samples_per_second,
                    b.collect_seconds_per_4000,
                    b.update_seconds_per_4000,
                    b.minibatch_step_ms,
                    b.final_mean_return.unwrap_or(f64::NAN)
                )?;
            }
        }
        BenchTarget::Env { steps, task, json } => {
            let (steps, json) = (*steps, *json);
            let cfg = task.over(&gsl_env::faucet::TaskConfig::default())?;
            let rows = env_rows(steps, &cfg)?;
            if json {
                outln!("{}", serde_json::to_string_pretty(&rows)?)?;
            } else {
                // The physics settings a figure was measured with, so that it can be compared.
                outln!(
                    "agent {}, controller {}, {} Hz physics, {} solver iterations of {} PGS sweep(s), mass matrix {}",
                    cfg.agent.name(),
                    cfg.controller.name(),
                    cfg.physics_hz(),
                    cfg.solver_iterations,
                    cfg.pgs_iterations,
                    if cfg.mass_matrix_per_step { "once per step" } else { "at every iteration" }
                )?;
                outln!(
                    "{:<24} {:>5} {:>8} {:>9} {:>12} {:>9}",
                    "config",
                    "envs",
                    "threads",
                    "substeps",
                    "steps/s",
                    "physics"
                )?;
                for r in &rows {
                    let phys = r.physics_fraction.map_or("-".into(), |f| format!("{:.0}%", 100.0 * f));
                    outln!(
                        "{:<24} {:>5} {:>8} {:>9} {:>12.0} {:>9}",
                        r.config,
                        r.envs,
                        r.threads,
                        r.substeps,
                        r.steps_per_second,
                        phys
                    )?;
                }
                if let Some(b) = rows.first().and_then(|r| r.breakdown.as_ref()) {
                    outln!(
                        "one control step: physics {:.0} µs, controller {:.0} µs, reward distance {:.0} µs, other {:.0} µs",
                        b.physics_us, b.controller_us, b.distance_us, b.other_us
                    )?;
                }
            }
        }
        &BenchTarget::Partition { json, quick } => {
            let rows = partition_rows(quick)?;
            if json {
                outln!("{}", serde_json::to_string_pretty(&rows)?)?;
            } else {
                outln!(
                    "{:>6} {:>3}  {:<17} {:>12} {:>5}  {:>14}",
                    "n",
                    "k",
                    "method",
                    "time",
                    "runs",
                    "cost/kmeans"
                )?;
                for r in rows {
                    outln!(
                        "{:>6} {:>3}  {:<17} {:>10.3}ms {:>5}  {:>14.3}",
                        r.n,
                        r.k,
                        r.method.name(),
                        r.seconds * 1e3,
                        r.runs,
                        r.cost_vs_kmeans
                    )?;
                }
            }
        }
    }
    Ok(())
}
