//! Learning checks: PPO must actually learn, and a seeded run must be reproducible.

use gsl_env::pendulum::Pendulum;
use gsl_env::{Env, VecEnv};
use gsl_rl::{Ppo, PpoConfig};

fn pendulum_venv(n: usize, seed: u64) -> VecEnv<Pendulum> {
    VecEnv::new((0..n).map(|_| Pendulum::new()).collect(), vec![0], seed).unwrap()
}

/// Mean return of the deterministic policy over `episodes` fresh episodes.
fn evaluate(ppo: &Ppo, episodes: u64) -> f64 {
    let mut total = 0.0;
    for e in 0..episodes {
        let mut env = Pendulum::new();
        let mut obs = env.reset(10_000 + e, 0).unwrap();
        loop {
            let s = env.step(&ppo.agent.act_deterministic(&obs)).unwrap();
            total += f64::from(s.reward);
            obs = s.obs;
            if s.truncated || s.terminated {
                break;
            }
        }
    }
    total / episodes as f64
}

fn train(cfg: PpoConfig, steps: u64, seed: u64) -> (Ppo, Vec<f64>) {
    let mut venv = pendulum_venv(cfg.num_envs, seed);
    let mut ppo = Ppo::new(cfg, 3, 1, 2.0, seed).unwrap();
    let mut returns = Vec::new();
    while ppo.global_step < steps {
        let ro = ppo.collect(&mut venv).unwrap();
        let st = ppo.update(&ro, steps, None).unwrap();
        returns.push(st.mean_return.unwrap_or(f64::NAN));
        eprintln!(
            "{} steps: return {:?} kl {:.4} epochs {} sps {:.0}",
            st.steps, st.mean_return, st.approx_kl, st.epochs_run, st.samples_per_second
        );
    }
    (ppo, returns)
}

/// The paper's hyper-parameters (as the SB3 anchor run) on Pendulum, 200k steps.
#[test]
fn ppo_learns_pendulum() {
    let cfg = PpoConfig { num_envs: 4, ..PpoConfig::default() };
    let (ppo, returns) = train(cfg, 200_000, 1);
    let eval = evaluate(&ppo, 10);
    let last: f64 = returns.iter().rev().take(3).sum::<f64>() / 3.0;
    eprintln!("deterministic eval {eval:.1}, last training returns {last:.1}");
    assert!(eval >= -300.0, "deterministic evaluation return {eval:.1} < -300");
}

fn short_run(threads: usize, seed: u64) -> Vec<u32> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let cfg = PpoConfig {
            num_envs: 2,
            steps_per_collect: 800,
            minibatch_size: 200,
            epochs: 3,
            ..PpoConfig::default()
        };
        let (ppo, _) = train(cfg, 2400, seed);
        ppo.agent.params.iter().map(|p| p.to_bits()).chain(ppo.adam.m.iter().map(|p| p.to_bits())).collect()
    })
}

#[test]
fn a_seeded_run_is_reproducible_bit_for_bit_on_any_thread_count() {
    let a = short_run(2, 5);
    assert_eq!(a, short_run(2, 5));
    assert_eq!(a, short_run(1, 5));
    assert_ne!(a, short_run(2, 6));
}

#[test]
fn a_non_finite_loss_stops_the_update_without_touching_the_parameters() {
    let cfg = PpoConfig {
        num_envs: 2,
        steps_per_collect: 400,
        minibatch_size: 200,
        epochs: 2,
        ..PpoConfig::default()
    };
    let mut venv = pendulum_venv(2, 0);
    let mut ppo = Ppo::new(cfg, 3, 1, 2.0, 0).unwrap();
    let mut ro = ppo.collect(&mut venv).unwrap();
    ro.returns[17] = f32::NAN;
    let before = ppo.agent.params.clone();
    let err = ppo.update(&ro, 10_000, None).unwrap_err();
    assert!(err.to_string().contains("update 1"), "{err}");
    assert!(err.to_string().contains("not finite"), "{err}");
    assert_eq!(ppo.agent.params, before);
    assert_eq!(ppo.update, 0);
}
