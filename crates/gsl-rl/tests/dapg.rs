//! DAPG adds the demonstration term to PPO's loss (it does not replace it), and with expert
//! demonstrations it learns a faucet that plain PPO does not, at the same small budget.

use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::task::AgentKind;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::{Env, VecEnv};
use gsl_rl::dapg::{collect_successes, DapgConfig, DemoSet};
use gsl_rl::{DemoBatch, Ppo, PpoConfig, Workspace};
use std::sync::Arc;

fn suite() -> Arc<FaucetSuite> {
    Arc::new(FaucetSuite::builtin(60, 0).unwrap())
}

fn venv(suite: &Arc<FaucetSuite>, n: usize, variation: usize) -> VecEnv<TurnFaucet> {
    VecEnv::new(
        (0..n).map(|_| TurnFaucet::new(suite.clone(), TaskConfig::for_agent(AgentKind::Fingertip))).collect(),
        vec![variation],
        3,
    )
    .unwrap()
}

#[test]
fn dapg_gradient_is_ppo_gradient_plus_weighted_demo_gradient() {
    let suite = suite();
    let cfg = PpoConfig {
        num_envs: 2,
        steps_per_collect: 200,
        minibatch_size: 100,
        epochs: 1,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg, 22, 3, 1.0, 0).unwrap();
    let mut v = venv(&suite, 2, 3);
    let ro = ppo.collect(&mut v).unwrap();
    let demos =
        expert_demos(&mut TurnFaucet::new(suite, TaskConfig::for_agent(AgentKind::Fingertip)), 3, 2, 0)
            .unwrap();
    assert!(demos.len() > 10);
    let chunk: Vec<usize> = (0..100).collect();
    let rows: Vec<usize> = (0..100).map(|i| i % demos.len()).collect();
    let grad = |w: Option<f32>| {
        let mut ws = Workspace::default();
        let batch = w.map(|weight| DemoBatch { obs: &demos.obs, actions: &demos.actions, weight });
        ppo.minibatch_gradient(&ro, &chunk, batch.as_ref().map(|b| (b, rows.as_slice())), &mut ws).unwrap();
        ws.grads
    };
    let (g0, g1, g2) = (grad(None), grad(Some(1.0)), grad(Some(2.0)));
    let norm = |g: &[f32]| g.iter().map(|x| x * x).sum::<f32>().sqrt();
    let d1: Vec<f32> = g1.iter().zip(&g0).map(|(a, b)| a - b).collect();
    assert!(norm(&g0) > 1e-4, "the PPO part of the gradient vanished");
    assert!(norm(&d1) > 1e-4, "the demo term contributes nothing");
    // g(w) = g_ppo + w · g_demo: linear in w, with the PPO gradient kept as the intercept.
    for ((a, b), d) in g2.iter().zip(&g0).zip(&d1) {
        assert!((a - b - 2.0 * d).abs() < 1e-4 * (1.0 + d.abs()), "{a} {b} {d}");
    }
    // g_demo is the gradient of the demonstrations' mean negative log-likelihood, on the demo
    // rows of this minibatch: checked against central differences of that loss computed from
    // the agent's own log-density, so a wrong sign or a gradient of other rows fails.
    let agent = ppo.agent.clone();
    let od = agent.obs_dim();
    let ad = agent.act_dim();
    let mut obs: Vec<f32> = rows.iter().flat_map(|&i| demos.obs[i * od..(i + 1) * od].to_vec()).collect();
    agent.obs_norm.normalize(&mut obs);
    let nll = |params: &[f32]| -> f64 {
        let mut a = agent.clone();
        a.params.copy_from_slice(params);
        let mut cache = gsl_nn::mlp::Cache::default();
        a.mean(&obs, rows.len(), &mut cache);
        let means = cache.output().to_vec();
        let lp: f64 = rows
            .iter()
            .enumerate()
            .map(|(r, &i)| {
                f64::from(a.log_prob(&means[r * ad..(r + 1) * ad], &demos.actions[i * ad..(i + 1) * ad]))
            })
            .sum();
        -lp / rows.len() as f64
    };
    let n_actor = agent.actor_range().end;
    let mut checked = 0;
    let mut worst = 0.0f64;
    // Every log-std coordinate, and the actor's output-layer weights (the largest gradients).
    let coords: Vec<usize> = agent.log_std_range().chain(n_actor.saturating_sub(3 * 64)..n_actor).collect();
    for &c in &coords {
        let eps = 1e-2f32;
        let (mut up, mut down) = (agent.params.clone(), agent.params.clone());
        up[c] += eps;
        down[c] -= eps;
        let fd = (nll(&up) - nll(&down)) / (2.0 * f64::from(eps));
        let an = f64::from(d1[c]);
        if fd.abs() > 1e-2 {
            assert!(fd.signum() == an.signum(), "coordinate {c}: finite difference {fd}, gradient {an}");
            worst = worst.max((fd - an).abs() / fd.abs());
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} coordinates with a visible gradient");
    assert!(worst < 0.05, "demo gradient off its finite difference by {worst:.3} (relative)");
}

fn train(suite: &Arc<FaucetSuite>, variation: usize, demos: Option<&DemoSet>, steps: u64) -> f64 {
    let cfg = PpoConfig {
        num_envs: 4,
        steps_per_collect: 2000,
        minibatch_size: 200,
        epochs: 10,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg, 22, 3, 1.0, 11).unwrap();
    let mut v = venv(suite, 4, variation);
    // DAPG as the pipeline runs it: λ0 = 0.1, λ1 = 0.995.
    let dapg = DapgConfig::default();
    let mut k = 0;
    while ppo.global_step < steps {
        let ro = ppo.collect(&mut v).unwrap();
        let batch = demos.map(|d| DemoBatch {
            obs: &d.obs,
            actions: &d.actions,
            weight: dapg.weight(k, &ro.advantages),
        });
        ppo.update(&ro, steps, batch.as_ref()).unwrap();
        k += 1;
    }
    // Deterministic success on 10 fresh episodes.
    let mut env = TurnFaucet::new(suite.clone(), TaskConfig::for_agent(AgentKind::Fingertip));
    let mut ok = 0;
    for e in 0..10 {
        let mut obs = env.reset(50_000 + e, variation).unwrap();
        loop {
            let s = env.step(&ppo.agent.act_deterministic(&obs)).unwrap();
            obs = s.obs;
            if s.terminated || s.truncated {
                ok += u32::from(s.info.success);
                break;
            }
        }
    }
    f64::from(ok) / 10.0
}

#[test]
fn dapg_with_expert_demos_beats_ppo_at_the_same_budget() {
    let suite = suite();
    let variation = 3;
    let demos = expert_demos(
        &mut TurnFaucet::new(suite.clone(), TaskConfig::for_agent(AgentKind::Fingertip)),
        variation,
        20,
        1,
    )
    .unwrap();
    let with = train(&suite, variation, Some(&demos), 24_000);
    let without = train(&suite, variation, None, 24_000);
    eprintln!("success: PPO+DAPG {with:.2}, PPO {without:.2}");
    assert!(with > without, "DAPG {with} did not beat PPO {without}");
    assert!(with >= 0.5, "DAPG reached only {with}");
}

#[test]
fn demo_sets_round_trip_and_empty_is_an_error() {
    let suite = suite();
    let demos =
        expert_demos(&mut TurnFaucet::new(suite, TaskConfig::for_agent(AgentKind::Fingertip)), 5, 3, 2)
            .unwrap();
    assert_eq!(demos.num_episodes(), 3);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("demos.safetensors");
    demos.save(&p).unwrap();
    assert_eq!(DemoSet::load(&p).unwrap(), demos);
    let empty = dir.path().join("empty.safetensors");
    DemoSet { obs_dim: 22, act_dim: 3, ..Default::default() }.save(&empty).unwrap();
    assert!(DemoSet::load(&empty).unwrap_err().to_string().contains("empty"));
    std::fs::write(&p, b"garbage").unwrap();
    assert!(DemoSet::load(&p).is_err());
}

/// The scripted expert's successful episodes: `want` of them in at most 5 × `want` tries.
fn expert_demos(
    env: &mut TurnFaucet,
    variation: usize,
    want: usize,
    seed: u64,
) -> Result<DemoSet, gsl_rl::Error> {
    let mut expert = Expert::default();
    collect_successes(env, variation, want, want * 5, seed, expert.policy())
}
