//! The whole PPO (+DAPG) minibatch gradient — clipped surrogate through the Gaussian log-prob,
//! the entropy bonus, the clipped value loss and the demonstration NLL — against central finite
//! differences of the loss written here independently, in f64, from its definition (CleanRL's
//! `ppo_continuous_action.py`; ManiSkill2-Learn's DAPG term). The MLP's own backward pass has its
//! own test; what this pins is every loss term, its sign, its batch and its scale.

use gsl_nn::mlp::Cache;
use gsl_rl::{DemoBatch, Ppo, PpoConfig, Rollout, Workspace};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const OBS: usize = 3;
const ACT: usize = 2;
const M: usize = 16;
const DEMOS: usize = 6;

struct Case {
    ppo: Ppo,
    ro: Rollout,
    demo_obs: Vec<f32>,
    demo_actions: Vec<f32>,
}

fn case(seed: u64) -> Case {
    let cfg = PpoConfig {
        hidden: vec![8, 8],
        ent_coef: 0.01,
        vf_coef: 0.5,
        clip_coef: 0.2,
        clip_vloss: true,
        norm_adv: true,
        normalize_obs: false,
        init_log_std: -0.3,
        ..PpoConfig::default()
    };
    let ppo = Ppo::new(cfg, OBS, ACT, 1.0, seed).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut u = |lo: f32, hi: f32| rng.random_range(lo..hi);
    let obs: Vec<f32> = (0..M * OBS).map(|_| u(-1.5, 1.5)).collect();
    let actions: Vec<f32> = (0..M * ACT).map(|_| u(-1.0, 1.0)).collect();
    // Old log-probs around the current policy's, so ratios fall on both sides of the clip range.
    let (mean, values) = forward(&ppo, &obs);
    let logp: Vec<f32> = (0..M)
        .map(|i| {
            log_prob(&ppo, &mean[i * ACT..(i + 1) * ACT], &actions[i * ACT..(i + 1) * ACT]) as f32
                + u(-0.4, 0.4)
        })
        .collect();
    let ro = Rollout {
        obs,
        actions,
        logp,
        values: values.iter().map(|&v| v as f32 + u(-0.5, 0.5)).collect(),
        advantages: (0..M).map(|_| u(-2.0, 2.0)).collect(),
        returns: (0..M).map(|_| u(-1.0, 1.0)).collect(),
        ..Rollout::default()
    };
    let demo_obs = (0..DEMOS * OBS).map(|_| u(-1.5, 1.5)).collect();
    let demo_actions = (0..DEMOS * ACT).map(|_| u(-1.0, 1.0)).collect();
    Case { ppo, ro, demo_obs, demo_actions }
}

/// Means and values of the current parameters (the network's own f32 forward).
fn forward(ppo: &Ppo, obs: &[f32]) -> (Vec<f64>, Vec<f64>) {
    let n = obs.len() / OBS;
    let (mut pc, mut vc) = (Cache::default(), Cache::default());
    ppo.agent.mean(obs, n, &mut pc);
    ppo.agent.value(obs, n, &mut vc);
    (pc.output().iter().map(|&v| f64::from(v)).collect(), vc.output().iter().map(|&v| f64::from(v)).collect())
}

fn log_std(ppo: &Ppo) -> Vec<f64> {
    ppo.agent.log_std().iter().map(|&v| f64::from(v)).collect()
}

/// log N(a; μ, σ), summed over action dimensions.
fn log_prob(ppo: &Ppo, mean: &[f64], a: &[f32]) -> f64 {
    let ls = log_std(ppo);
    (0..ACT)
        .map(|j| {
            let z = (f64::from(a[j]) - mean[j]) / ls[j].exp();
            -0.5 * z * z - ls[j] - 0.5 * (2.0 * std::f64::consts::PI).ln()
        })
        .sum()
}

/// The loss, from its definition, in f64.
fn loss(c: &Case, ppo: &Ppo, demo_weight: Option<f64>) -> f64 {
    let cfg = &ppo.cfg;
    let (mean, values) = forward(ppo, &c.ro.obs);
    let adv: Vec<f64> = c.ro.advantages.iter().map(|&a| f64::from(a)).collect();
    let mu = adv.iter().sum::<f64>() / M as f64;
    let sd = (adv.iter().map(|a| (a - mu).powi(2)).sum::<f64>() / (M - 1) as f64).sqrt();
    let clip = f64::from(cfg.clip_coef);
    let mut pg = 0.0;
    let mut vl = 0.0;
    for i in 0..M {
        let a = (adv[i] - mu) / (sd + 1e-8);
        let lp = log_prob(ppo, &mean[i * ACT..(i + 1) * ACT], &c.ro.actions[i * ACT..(i + 1) * ACT]);
        let r = (lp - f64::from(c.ro.logp[i])).exp();
        pg += (-a * r).max(-a * r.clamp(1.0 - clip, 1.0 + clip)) / M as f64;
        let (v, ret, old) = (values[i], f64::from(c.ro.returns[i]), f64::from(c.ro.values[i]));
        let vclip = old + (v - old).clamp(-clip, clip);
        vl += 0.5 * ((v - ret).powi(2)).max((vclip - ret).powi(2)) / M as f64;
    }
    let entropy: f64 = log_std(ppo).iter().map(|s| s + 0.5 * (1.0 + (2.0 * std::f64::consts::PI).ln())).sum();
    let mut total = pg - f64::from(cfg.ent_coef) * entropy + f64::from(cfg.vf_coef) * vl;
    if let Some(w) = demo_weight {
        let (dm, _) = forward(ppo, &c.demo_obs);
        let nll: f64 = (0..DEMOS)
            .map(|r| -log_prob(ppo, &dm[r * ACT..(r + 1) * ACT], &c.demo_actions[r * ACT..(r + 1) * ACT]))
            .sum::<f64>()
            / DEMOS as f64;
        total += w * nll;
    }
    total
}

fn analytic(c: &Case, demo_weight: Option<f32>) -> Vec<f32> {
    let chunk: Vec<usize> = (0..M).collect();
    let rows: Vec<usize> = (0..DEMOS).collect();
    let batch = demo_weight.map(|weight| DemoBatch { obs: &c.demo_obs, actions: &c.demo_actions, weight });
    let mut ws = Workspace::default();
    c.ppo.minibatch_gradient(&c.ro, &chunk, batch.as_ref().map(|b| (b, &rows[..])), &mut ws).unwrap();
    ws.grads.clone()
}

fn check(seed: u64, demo_weight: Option<f32>) {
    let c = case(seed);
    let g = analytic(&c, demo_weight);
    let w = demo_weight.map(f64::from);
    let mut p = Ppo::new(c.ppo.cfg.clone(), OBS, ACT, 1.0, seed).unwrap();
    p.agent.params.clone_from(&c.ppo.agent.params);
    let h = 1e-3f32;
    let mut worst = (0.0f64, 0usize);
    for (k, &gk) in g.iter().enumerate() {
        let x = p.agent.params[k];
        p.agent.params[k] = x + h;
        let up = loss(&c, &p, w);
        p.agent.params[k] = x - h;
        let down = loss(&c, &p, w);
        p.agent.params[k] = x;
        let fd = (up - down) / (2.0 * f64::from(h));
        let err = (fd - f64::from(gk)).abs() / (1e-3 + 0.02 * fd.abs());
        if err > worst.0 {
            worst = (err, k);
        }
    }
    let k = worst.1;
    assert!(worst.0 <= 1.0, "seed {seed}, demos {demo_weight:?}: parameter {k}: analytic {} vs finite difference off by {:.2}× the tolerance", g[k], worst.0);
}

#[test]
fn ppo_gradient_matches_finite_differences_of_the_loss() {
    for seed in [1, 2, 3] {
        check(seed, None);
    }
}

#[test]
fn dapg_gradient_matches_finite_differences_at_the_default_and_a_large_demo_weight() {
    // DapgConfig's default λ0 (the demo term's weight at the first update), and a weight ten
    // times the paper's where the demo term dominates the loss.
    let default = gsl_rl::dapg::DapgConfig::default().lambda0;
    for (seed, w) in [(4, default), (5, default), (6, 1.0)] {
        check(seed, Some(w));
    }
}

#[test]
fn the_demo_term_changes_the_gradient_by_its_weight() {
    // Sign and data: the gradient with demos minus the gradient without is w × the gradient of
    // the demo NLL alone, so it scales linearly with w (a wrong-sign or wrong-batch term fails
    // the finite-difference test above; this pins the scale).
    let c = case(6);
    let (g0, g1, g2) = (analytic(&c, None), analytic(&c, Some(0.1)), analytic(&c, Some(0.2)));
    let d1: Vec<f32> = g1.iter().zip(&g0).map(|(a, b)| a - b).collect();
    let d2: Vec<f32> = g2.iter().zip(&g0).map(|(a, b)| a - b).collect();
    assert!(d1.iter().any(|v| v.abs() > 1e-4), "the demo term changed nothing");
    for (a, b) in d1.iter().zip(&d2) {
        assert!((2.0 * a - b).abs() <= 1e-5 + 1e-3 * b.abs(), "{a} {b}");
    }
}
