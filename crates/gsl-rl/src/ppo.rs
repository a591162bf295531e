//! PPO with clipped surrogate, GAE, advantage normalisation, value loss, entropy bonus, Adam,
//! global gradient-norm clipping and a target-KL early stop, laid out as CleanRL's
//! `ppo_continuous_action.py`. Defaults are the GSL-PCD paper's appendix.
//!
//! The whole algorithm is in this file, in CleanRL's order:
//!
//! | CleanRL                                   | here                                        |
//! |-------------------------------------------|---------------------------------------------|
//! | `Args`                                    | [`PpoConfig`] (checked by `validate`)       |
//! | the rollout loop, `agent.get_action_and_value` | [`Ppo::collect`] (obs normalisation, the Gaussian sample, truncation bootstrap) |
//! | `# bootstrap value if not done` (GAE)     | the end of [`Ppo::collect`]                 |
//! | `frac = 1.0 - …` (annealing)              | [`Ppo::learning_rate`]                      |
//! | `for epoch …: for start in …` + `target_kl` break | [`Ppo::update`]                     |
//! | `pg_loss`, `v_loss`, `entropy_loss`       | [`Ppo::minibatch_gradient`] → `policy_gradient`, `value_gradient` |
//! | `loss.backward()`                         | the loss's gradient by hand there, then the MLP's backward pass (`gsl_nn::mlp`) |
//! | `clip_grad_norm_`, `optimizer.step()`     | [`Ppo::apply_gradient`] (`gsl_nn::adam`)    |
//!
//! The network (`crate::agent`: mean MLP, state-independent log-std, value MLP) and the
//! training loop's bookkeeping (metrics, checkpoints, stopping rule: `gsl::training`) are
//! outside, as CleanRL's `Agent` class and its logging are outside its update.

use crate::agent::Agent;
use crate::error::{require, Error};
use gsl_env_api::{Env, EpisodeStats, VecEnv};
use gsl_nn::adam::{clip_factor, Adam};
use gsl_nn::kernels::sum_squares;
use gsl_nn::mlp::Cache;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::time::Instant;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Parallel environments.
    pub num_envs: usize,
    /// Samples per collection, over all environments (the paper: 4,000).
    pub steps_per_collect: usize,
    pub minibatch_size: usize,
    /// Passes over each collection (the paper: 20).
    pub epochs: usize,
    pub gamma: f32,
    pub gae_lambda: f32,
    pub clip_coef: f32,
    pub ent_coef: f32,
    pub vf_coef: f32,
    pub max_grad_norm: f32,
    /// Stop an update's epochs once the approximate KL exceeds this (the paper: 0.1).
    pub target_kl: Option<f32>,
    pub learning_rate: f32,
    /// Linearly anneal the learning rate to 0 over `total_steps`.
    pub anneal_lr: bool,
    pub norm_adv: bool,
    /// CleanRL's clipped value loss.
    pub clip_vloss: bool,
    pub hidden: Vec<usize>,
    pub init_log_std: f32,
    pub normalize_obs: bool,
    pub obs_clip: f32,
    /// Rewards are multiplied by this before learning (not in the reported returns).
    pub reward_scale: f32,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            num_envs: 8,
            steps_per_collect: 4000,
            minibatch_size: 400,
            epochs: 20,
            gamma: 0.99,
            gae_lambda: 0.9,
            clip_coef: 0.2,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: Some(0.1),
            learning_rate: 3e-4,
            anneal_lr: false,
            norm_adv: true,
            clip_vloss: false,
            hidden: vec![256, 256],
            init_log_std: 0.0,
            normalize_obs: true,
            obs_clip: 10.0,
            reward_scale: 1.0,
        }
    }
}

impl PpoConfig {
    /// Largest hidden layer accepted, and largest network (parameters): far above any RL
    /// policy, far below an allocation that would take the machine down.
    pub const MAX_HIDDEN: usize = 16_384;
    pub const MAX_PARAMS: usize = 50_000_000;

    /// Every key's range, so a bad config fails when it is read, not hours into a run.
    pub fn validate(&self) -> Result<(), Error> {
        let positive = |v: f32| v > 0.0 && v.is_finite();
        require(
            self.num_envs > 0 && self.num_envs <= 4096,
            "num_envs",
            self.num_envs,
            "must be between 1 and 4096",
        )?;
        require(
            self.steps_per_collect >= self.num_envs,
            "steps_per_collect",
            self.steps_per_collect,
            &format!("must be at least num_envs = {}", self.num_envs),
        )?;
        require(
            self.steps_per_collect <= 10_000_000,
            "steps_per_collect",
            self.steps_per_collect,
            "must be at most 10,000,000",
        )?;
        require(self.minibatch_size > 0, "minibatch_size", self.minibatch_size, "must be at least 1")?;
        require(
            self.minibatch_size <= self.steps_per_collect,
            "minibatch_size",
            self.minibatch_size,
            &format!("is larger than steps_per_collect = {}", self.steps_per_collect),
        )?;
        require(
            self.epochs > 0 && self.epochs <= 10_000,
            "epochs",
            self.epochs,
            "must be between 1 and 10,000",
        )?;
        require(positive(self.learning_rate), "learning_rate", self.learning_rate, "must be positive")?;
        require((0.0..=1.0).contains(&self.gamma), "gamma", self.gamma, "must lie in [0, 1]")?;
        require((0.0..=1.0).contains(&self.gae_lambda), "gae_lambda", self.gae_lambda, "must lie in [0, 1]")?;
        require(positive(self.clip_coef), "clip_coef", self.clip_coef, "must be positive")?;
        require(self.ent_coef.is_finite(), "ent_coef", self.ent_coef, "must be a finite number")?;
        require(
            self.vf_coef.is_finite() && self.vf_coef >= 0.0,
            "vf_coef",
            self.vf_coef,
            "must be non-negative",
        )?;
        require(positive(self.max_grad_norm), "max_grad_norm", self.max_grad_norm, "must be positive")?;
        require(
            self.target_kl.is_none_or(positive),
            "target_kl",
            self.target_kl.map_or("none".into(), |k| k.to_string()),
            "must be positive (or left out)",
        )?;
        // e^10 is a standard deviation 10^4 times any action's range; e^±44 overflows an f32's
        // variance and the first update is NaN.
        require(
            (-10.0..=10.0).contains(&self.init_log_std),
            "init_log_std",
            self.init_log_std,
            "must lie in [-10, 10]",
        )?;
        require(positive(self.obs_clip), "obs_clip", self.obs_clip, "must be positive")?;
        require(positive(self.reward_scale), "reward_scale", self.reward_scale, "must be positive")?;
        let hidden = format!("{:?}", self.hidden);
        require(
            !self.hidden.is_empty() && self.hidden.iter().all(|&h| h > 0 && h <= Self::MAX_HIDDEN),
            "hidden",
            &hidden,
            &format!("must list layer sizes between 1 and {}", Self::MAX_HIDDEN),
        )?;
        // The weights of one head for 1,000 inputs and 1,000 outputs: a generous bound.
        let widths: Vec<usize> =
            [1000].into_iter().chain(self.hidden.iter().copied()).chain([1000]).collect();
        let params = widths.windows(2).fold(0usize, |n, w| n.saturating_add(w[0].saturating_mul(w[1])));
        require(
            params <= Self::MAX_PARAMS,
            "hidden",
            &hidden,
            &format!("makes a network of about {params} weights, more than the {} allowed", Self::MAX_PARAMS),
        )
    }

    pub fn steps_per_env(&self) -> usize {
        self.steps_per_collect / self.num_envs
    }
}

/// One collection: flat arrays over [steps_per_env × num_envs] samples.
#[derive(Debug, Clone, Default)]
pub struct Rollout {
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub logp: Vec<f32>,
    pub values: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    pub episodes: Vec<EpisodeStats>,
    pub collect_seconds: f64,
}

impl Rollout {
    pub fn len(&self) -> usize {
        self.logp.len()
    }
    pub fn is_empty(&self) -> bool {
        self.logp.is_empty()
    }
}

/// Numbers from one update: a row of metrics.csv (its columns, by name).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    pub update: u64,
    pub steps: u64,
    pub episodes: usize,
    pub mean_return: Option<f64>,
    pub success_rate: Option<f64>,
    pub pg_loss: f64,
    pub v_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_frac: f64,
    pub explained_variance: f64,
    pub epochs_run: usize,
    pub learning_rate: f64,
    pub samples_per_second: f64,
}

/// Demonstration data for DAPG: normalised at use with the agent's current statistics.
#[derive(Debug, Clone, Default)]
pub struct DemoBatch<'a> {
    pub obs: &'a [f32],
    pub actions: &'a [f32],
    /// Weight of the demo NLL term this update (λ0 λ1^k in ManiSkill2-Learn's DAPG).
    pub weight: f32,
}

pub struct Ppo {
    pub cfg: PpoConfig,
    pub agent: Agent,
    pub adam: Adam,
    pub seed: u64,
    /// Updates done so far.
    pub update: u64,
    /// Environment steps collected so far.
    pub global_step: u64,
}

/// The generator for one purpose (`"ppo-init"`, `"ppo-collect"`, `"ppo-minibatches"`) at one
/// update: a function of (seed, update) only, so a resumed run draws what an unbroken one does.
fn rng_for(seed: u64, update: u64, purpose: &str) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(gsl_seed::derive(seed, purpose, update))
}

impl Ppo {
    pub fn new(
        cfg: PpoConfig,
        obs_dim: usize,
        act_dim: usize,
        action_bound: f32,
        seed: u64,
    ) -> Result<Ppo, Error> {
        cfg.validate().map_err(|e| Error::PpoConfig(Box::new(e)))?;
        let mut rng = rng_for(seed, 0, "ppo-init");
        let agent =
            Agent::new(obs_dim, act_dim, &cfg.hidden, cfg.init_log_std, action_bound, cfg.obs_clip, &mut rng);
        let adam = Adam::new(agent.params.len());
        Ok(Ppo { cfg, agent, adam, seed, update: 0, global_step: 0 })
    }

    /// Collects `steps_per_collect` samples. Every collection starts from freshly seeded
    /// episodes (seed, update index), so training depends only on the state saved between
    /// updates and resumes exactly.
    pub fn collect<E: Env + Send>(&mut self, venv: &mut VecEnv<E>) -> Result<Rollout, Error> {
        let t0 = Instant::now();
        let (b, od, ad) = (venv.num_envs(), venv.obs_dim(), venv.action_dim());
        let steps = self.cfg.steps_per_env();
        let n = steps * b;
        let mut rng = rng_for(self.seed, self.update, "ppo-collect");
        let mut raw = venv.reseed(rng.random())?;
        let mut ro = Rollout {
            obs: Vec::with_capacity(n * od),
            actions: Vec::with_capacity(n * ad),
            logp: Vec::with_capacity(n),
            values: Vec::with_capacity(n),
            ..Default::default()
        };
        let mut rewards = Vec::with_capacity(n);
        let mut dones = Vec::with_capacity(n);
        let (mut pc, mut vc) = (Cache::default(), Cache::default());
        let bound = self.agent.action_bound;
        for _ in 0..steps {
            if self.cfg.normalize_obs {
                self.agent.obs_norm.update(&raw);
            }
            let mut obs = raw.clone();
            if self.cfg.normalize_obs {
                self.agent.obs_norm.normalize(&mut obs);
            }
            self.agent.mean(&obs, b, &mut pc);
            self.agent.value(&obs, b, &mut vc);
            let log_std: Vec<f32> = self.agent.log_std().to_vec();
            let mut env_actions = Vec::with_capacity(b * ad);
            for e in 0..b {
                let mean = &pc.output()[e * ad..(e + 1) * ad];
                let action: Vec<f32> = mean
                    .iter()
                    .zip(&log_std)
                    .map(|(m, s)| m + s.exp() * rng.sample::<f32, _>(StandardNormal))
                    .collect();
                ro.logp.push(self.agent.log_prob(mean, &action));
                env_actions.extend(action.iter().map(|a| a.clamp(-bound, bound)));
                ro.actions.extend(action);
            }
            ro.values.extend_from_slice(vc.output());
            ro.obs.extend_from_slice(&obs);
            let s = venv.step(&env_actions)?;
            // A truncated episode is not a terminal state: bootstrap with the value of its
            // last observation, folded into the reward (as SB3 does).
            let mut r: Vec<f32> = s.rewards.iter().map(|r| r * self.cfg.reward_scale).collect();
            for (e, r_e) in r.iter_mut().enumerate() {
                if s.truncated[e] && !s.terminated[e] {
                    let mut fo = s.final_obs[e].clone().expect("final obs on episode end");
                    if self.cfg.normalize_obs {
                        self.agent.obs_norm.normalize(&mut fo);
                    }
                    let mut c = Cache::default();
                    self.agent.value(&fo, 1, &mut c);
                    *r_e += self.cfg.gamma * c.output()[0];
                }
            }
            rewards.extend(r);
            dones.extend((0..b).map(|e| s.terminated[e] || s.truncated[e]));
            ro.episodes.extend(s.finished);
            raw = s.obs;
        }
        // Value of where each environment stands after the last step.
        let mut obs = raw;
        if self.cfg.normalize_obs {
            self.agent.obs_norm.normalize(&mut obs);
        }
        self.agent.value(&obs, b, &mut vc);
        let last_values = vc.output().to_vec();
        // GAE(λ), backwards in time per environment.
        ro.advantages = vec![0.0; n];
        let mut next_adv = vec![0.0f32; b];
        for t in (0..steps).rev() {
            for e in 0..b {
                let i = t * b + e;
                let next_value = if t + 1 == steps { last_values[e] } else { ro.values[i + b] };
                let live = if dones[i] { 0.0 } else { 1.0 };
                let delta = rewards[i] + self.cfg.gamma * next_value * live - ro.values[i];
                next_adv[e] = delta + self.cfg.gamma * self.cfg.gae_lambda * live * next_adv[e];
                ro.advantages[i] = next_adv[e];
            }
        }
        ro.returns = ro.advantages.iter().zip(&ro.values).map(|(a, v)| a + v).collect();
        self.global_step += n as u64;
        ro.collect_seconds = t0.elapsed().as_secs_f64();
        Ok(ro)
    }

    /// The learning rate of the current update (annealed over `total_steps` if configured).
    pub fn learning_rate(&self, total_steps: u64) -> f32 {
        if self.cfg.anneal_lr && total_steps > 0 {
            let frac = 1.0
                - (self.global_step.saturating_sub(self.cfg.steps_per_collect as u64)) as f32
                    / total_steps as f32;
            self.cfg.learning_rate * frac.max(0.0)
        } else {
            self.cfg.learning_rate
        }
    }

    /// PPO update on one collection; with `demos`, adds DAPG's weighted demonstration NLL.
    pub fn update(
        &mut self,
        ro: &Rollout,
        total_steps: u64,
        demos: Option<&DemoBatch>,
    ) -> Result<UpdateStats, Error> {
        let t0 = Instant::now();
        let n = ro.len();
        let mb = self.cfg.minibatch_size.min(n);
        let lr = self.learning_rate(total_steps);
        let mut rng = rng_for(self.seed, self.update, "ppo-minibatches");
        let mut idx: Vec<usize> = (0..n).collect();
        let ad = self.agent.act_dim();
        let mut demo_idx: Vec<usize> = demos.map_or(Vec::new(), |d| (0..d.actions.len() / ad).collect());
        let mut ws = Workspace::default();
        let mut stats = UpdateStats::default();
        // The epochs run inside rayon's pool, so the joins in each minibatch step hand work to
        // the other worker directly instead of waking the pool from outside twice per step.
        let (sum_pg, sum_v, sum_cf, count, approx_kl) = rayon::scope(|_| -> Result<_, Error> {
            let (mut sum_pg, mut sum_v, mut sum_cf, mut count) = (0.0f64, 0.0f64, 0.0f64, 0usize);
            let mut approx_kl = 0.0f64;
            for epoch in 0..self.cfg.epochs {
                idx.shuffle(&mut rng);
                demo_idx.shuffle(&mut rng);
                let (mut kl_sum, mut kl_n, mut demo_at) = (0.0f64, 0usize, 0usize);
                for chunk in idx.chunks(mb) {
                    let m = chunk.len();
                    let demo_rows: Vec<usize> = if demo_idx.is_empty() {
                        Vec::new()
                    } else {
                        (0..m).map(|k| demo_idx[(demo_at + k) % demo_idx.len()]).collect()
                    };
                    demo_at += m;
                    let demo = demos
                        .filter(|d| d.weight > 0.0 && !demo_rows.is_empty())
                        .map(|d| (d, demo_rows.as_slice()));
                    let out = self.minibatch_gradient(ro, chunk, demo, &mut ws)?;
                    self.apply_gradient(&ws.grads, lr);
                    kl_sum += out.kl_sum;
                    kl_n += m;
                    sum_pg += f64::from(out.pg_loss);
                    sum_v += f64::from(out.v_loss);
                    sum_cf += out.clipped as f64 / m as f64;
                    count += 1;
                }
                // CleanRL's early stop: the approximate KL of the epoch just done.
                approx_kl = kl_sum / kl_n.max(1) as f64;
                stats.epochs_run = epoch + 1;
                if self.cfg.target_kl.is_some_and(|t| approx_kl > f64::from(t)) {
                    break;
                }
            }
            Ok((sum_pg, sum_v, sum_cf, count, approx_kl))
        })?;
        self.update += 1;
        let var_y = variance(&ro.returns);
        let resid: Vec<f32> = ro.returns.iter().zip(&ro.values).map(|(r, v)| r - v).collect();
        stats.update = self.update;
        stats.steps = self.global_step;
        stats.episodes = ro.episodes.len();
        if !ro.episodes.is_empty() {
            let k = ro.episodes.len() as f64;
            stats.mean_return =
                Some(ro.episodes.iter().map(|e| f64::from(e.episode_return)).sum::<f64>() / k);
            stats.success_rate = Some(ro.episodes.iter().filter(|e| e.success).count() as f64 / k);
        }
        stats.pg_loss = sum_pg / count.max(1) as f64;
        stats.v_loss = sum_v / count.max(1) as f64;
        stats.entropy = f64::from(self.agent.entropy());
        stats.approx_kl = approx_kl;
        stats.clip_frac = sum_cf / count.max(1) as f64;
        stats.explained_variance = if var_y == 0.0 { f64::NAN } else { 1.0 - variance(&resid) / var_y };
        stats.learning_rate = f64::from(lr);
        stats.samples_per_second = n as f64 / (ro.collect_seconds + t0.elapsed().as_secs_f64());
        Ok(stats)
    }

    /// One optimiser step on a minibatch gradient: global-norm clipping to `max_grad_norm`,
    /// folded into Adam's pass.
    pub fn apply_gradient(&mut self, grads: &[f32], lr: f32) {
        let scale = clip_factor(sum_squares(grads).sqrt(), self.cfg.max_grad_norm);
        self.adam.step_scaled(&mut self.agent.params, grads, lr, scale);
    }

    /// The gradient of one minibatch's loss into `ws.grads`:
    /// clipped surrogate + vf_coef · value loss − ent_coef · entropy, plus, with demonstrations,
    /// w · mean NLL of the demonstration actions (DAPG adds this term; it does not replace PPO's).
    /// The policy's and the value's parts touch disjoint parameters, so each runs forward and
    /// backward on its own thread.
    pub fn minibatch_gradient(
        &self,
        ro: &Rollout,
        chunk: &[usize],
        demo: Option<(&DemoBatch, &[usize])>,
        ws: &mut Workspace,
    ) -> Result<MinibatchLoss, Error> {
        let od = self.agent.obs_dim();
        let Workspace { grads, obs, pc, vc, dc, s1, s2, demo_obs } = ws;
        obs.clear();
        for &i in chunk {
            obs.extend_from_slice(&ro.obs[i * od..(i + 1) * od]);
        }
        grads.clear();
        grads.resize(self.agent.params.len(), 0.0);
        let (policy_grads, value_grads) = grads.split_at_mut(self.agent.critic_range().start);
        let obs = &obs[..];
        let (policy, v_loss) = rayon::join(
            || self.policy_gradient(ro, chunk, obs, demo, policy_grads, pc, dc, s1, demo_obs),
            || self.value_gradient(ro, chunk, obs, value_grads, vc, s2),
        );
        let out = MinibatchLoss { v_loss, ..policy };
        if !out.pg_loss.is_finite() || !out.v_loss.is_finite() {
            let value = if out.pg_loss.is_finite() { out.v_loss } else { out.pg_loss };
            return Err(Error::NonFinite { update: self.update + 1, value });
        }
        Ok(out)
    }

    /// The policy's share of the minibatch gradient (actor weights, then log-std, in `g`).
    #[allow(clippy::too_many_arguments)]
    fn policy_gradient(
        &self,
        ro: &Rollout,
        chunk: &[usize],
        obs: &[f32],
        demo: Option<(&DemoBatch, &[usize])>,
        g: &mut [f32],
        pc: &mut Cache,
        dc: &mut Cache,
        scratch: &mut Vec<f32>,
        demo_obs: &mut Vec<f32>,
    ) -> MinibatchLoss {
        let (od, ad) = (self.agent.obs_dim(), self.agent.act_dim());
        let m = chunk.len();
        let params = &self.agent.params[self.agent.actor_range()];
        let actor = &self.agent.actor;
        let mut adv: Vec<f32> = chunk.iter().map(|&i| ro.advantages[i]).collect();
        if self.cfg.norm_adv && m > 1 {
            let mean = adv.iter().sum::<f32>() / m as f32;
            let std = (adv.iter().map(|a| (a - mean) * (a - mean)).sum::<f32>() / (m - 1) as f32).sqrt();
            adv.iter_mut().for_each(|a| *a = (*a - mean) / (std + 1e-8));
        }
        actor.forward(params, obs, m, pc);
        let log_std: Vec<f32> = self.agent.log_std().to_vec();
        let inv_var: Vec<f32> = log_std.iter().map(|s| (-2.0 * s).exp()).collect();
        let mut g_mean = vec![0.0f32; m * ad];
        let mut g_logstd = vec![0.0f32; ad];
        let mut out = MinibatchLoss::default();
        for (k, &i) in chunk.iter().enumerate() {
            let mean = &pc.output()[k * ad..(k + 1) * ad];
            let a = &ro.actions[i * ad..(i + 1) * ad];
            let logratio = self.agent.log_prob(mean, a) - ro.logp[i];
            let ratio = logratio.exp();
            out.kl_sum += f64::from((ratio - 1.0) - logratio);
            if (ratio - 1.0).abs() > self.cfg.clip_coef {
                out.clipped += 1;
            }
            let unclipped = -adv[k] * ratio;
            let clipped = -adv[k] * ratio.clamp(1.0 - self.cfg.clip_coef, 1.0 + self.cfg.clip_coef);
            out.pg_loss += unclipped.max(clipped);
            // d/dlogp of max(−A r, −A clip(r)) is −A r where the unclipped term is the max, else 0.
            if unclipped >= clipped {
                let dl = -adv[k] * ratio / m as f32;
                for j in 0..ad {
                    let diff = a[j] - mean[j];
                    g_mean[k * ad + j] += dl * diff * inv_var[j];
                    g_logstd[j] += dl * (diff * diff * inv_var[j] - 1.0);
                }
            }
        }
        out.pg_loss /= m as f32;
        if !out.pg_loss.is_finite() {
            return out;
        }
        // Entropy bonus: −ent_coef · H, and dH/dlog_std = 1.
        g_logstd.iter_mut().for_each(|g| *g -= self.cfg.ent_coef);
        let (ga, gl) = g.split_at_mut(actor.num_params);
        gl.iter_mut().zip(&g_logstd).for_each(|(g, d)| *g += d);
        actor.backward(params, pc, &g_mean, ga, scratch);
        if let Some((d, rows)) = demo {
            let k = rows.len();
            demo_obs.clear();
            for &i in rows {
                demo_obs.extend_from_slice(&d.obs[i * od..(i + 1) * od]);
            }
            if self.cfg.normalize_obs {
                self.agent.obs_norm.normalize(demo_obs);
            }
            actor.forward(params, demo_obs, k, dc);
            let mut g_dm = vec![0.0f32; k * ad];
            for (r, &i) in rows.iter().enumerate() {
                for j in 0..ad {
                    // NLL = ½ z² + log σ + const: dNLL/dμ = −(a − μ)/σ², dNLL/dlog σ = 1 − z².
                    let diff = d.actions[i * ad + j] - dc.output()[r * ad + j];
                    let z2 = diff * diff * inv_var[j];
                    out.demo_nll += (0.5 * z2 + log_std[j] + 0.5 * crate::agent::LOG_2PI) / k as f32;
                    g_dm[r * ad + j] = -d.weight * diff * inv_var[j] / k as f32;
                    gl[j] += d.weight * (1.0 - z2) / k as f32;
                }
            }
            actor.backward(params, dc, &g_dm, ga, scratch);
        }
        out
    }

    /// The value's share: 0.5 · vf_coef · mean (v − R)² (optionally clipped as CleanRL) into
    /// the critic's gradient `g`; returns the loss without the coefficient.
    fn value_gradient(
        &self,
        ro: &Rollout,
        chunk: &[usize],
        obs: &[f32],
        g: &mut [f32],
        vc: &mut Cache,
        scratch: &mut Vec<f32>,
    ) -> f32 {
        let m = chunk.len();
        let params = &self.agent.params[self.agent.critic_range()];
        let critic = &self.agent.critic;
        critic.forward(params, obs, m, vc);
        let mut g_v = vec![0.0f32; m];
        let mut v_loss = 0.0f32;
        for (k, &i) in chunk.iter().enumerate() {
            let (v, ret) = (vc.output()[k], ro.returns[i]);
            let unclipped = (v - ret) * (v - ret);
            let (loss, active) = if self.cfg.clip_vloss {
                let vclip = ro.values[i] + (v - ro.values[i]).clamp(-self.cfg.clip_coef, self.cfg.clip_coef);
                let c = (vclip - ret) * (vclip - ret);
                (unclipped.max(c), unclipped >= c)
            } else {
                (unclipped, true)
            };
            v_loss += 0.5 * loss / m as f32;
            if active {
                g_v[k] = self.cfg.vf_coef * (v - ret) / m as f32;
            }
        }
        if v_loss.is_finite() {
            critic.backward(params, vc, &g_v, g, scratch);
        }
        v_loss
    }
}

/// Buffers reused across minibatches.
#[derive(Debug, Default)]
pub struct Workspace {
    pub grads: Vec<f32>,
    obs: Vec<f32>,
    pc: Cache,
    vc: Cache,
    dc: Cache,
    s1: Vec<f32>,
    s2: Vec<f32>,
    demo_obs: Vec<f32>,
}

/// Loss terms of one minibatch.
#[derive(Debug, Clone, Copy, Default)]
pub struct MinibatchLoss {
    pub pg_loss: f32,
    pub v_loss: f32,
    pub demo_nll: f32,
    pub kl_sum: f64,
    pub clipped: usize,
}

fn variance(x: &[f32]) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    x.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum::<f64>() / n
}
