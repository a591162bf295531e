//! The actor-critic: a Gaussian policy (MLP mean, state-independent log-std) and a separate
//! value MLP, with the observation normaliser, all parameters in one flat vector.

use crate::normalizer::RunningNorm;
use gsl_nn::mlp::{Cache, Mlp};
use rand::Rng;

pub const LOG_2PI: f32 = 1.837_877_1;

#[derive(Debug, Clone)]
pub struct Agent {
    pub actor: Mlp,
    pub critic: Mlp,
    /// [actor | log_std | critic]
    pub params: Vec<f32>,
    pub obs_norm: RunningNorm,
    pub action_bound: f32,
}

impl Agent {
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        init_log_std: f32,
        action_bound: f32,
        obs_clip: f32,
        rng: &mut impl Rng,
    ) -> Agent {
        let sizes = |out: usize| [&[obs_dim][..], hidden, &[out]].concat();
        let (actor, critic) = (Mlp::new(&sizes(act_dim)), Mlp::new(&sizes(1)));
        // CleanRL's gains: 0.01 for the policy head (near-zero initial means), 1 for the value.
        let mut params = actor.init(0.01, rng);
        params.extend(std::iter::repeat_n(init_log_std, act_dim));
        params.extend(critic.init(1.0, rng));
        Agent { actor, critic, params, obs_norm: RunningNorm::new(obs_dim, obs_clip), action_bound }
    }

    pub fn obs_dim(&self) -> usize {
        self.actor.input_dim()
    }
    pub fn act_dim(&self) -> usize {
        self.actor.output_dim()
    }
    pub fn actor_range(&self) -> std::ops::Range<usize> {
        0..self.actor.num_params
    }
    pub fn log_std_range(&self) -> std::ops::Range<usize> {
        let a = self.actor.num_params;
        a..a + self.act_dim()
    }
    pub fn critic_range(&self) -> std::ops::Range<usize> {
        let s = self.log_std_range().end;
        s..s + self.critic.num_params
    }
    pub fn log_std(&self) -> &[f32] {
        &self.params[self.log_std_range()]
    }

    /// Means for normalised observations.
    pub fn mean(&self, obs: &[f32], batch: usize, cache: &mut Cache) {
        self.actor.forward(&self.params[self.actor_range()], obs, batch, cache);
    }
    pub fn value(&self, obs: &[f32], batch: usize, cache: &mut Cache) {
        self.critic.forward(&self.params[self.critic_range()], obs, batch, cache);
    }

    /// Deterministic action (the mean, clipped) for raw observations: what evaluation uses.
    pub fn act_deterministic(&self, raw_obs: &[f32]) -> Vec<f32> {
        let mut obs = raw_obs.to_vec();
        self.obs_norm.normalize(&mut obs);
        let mut cache = Cache::default();
        self.mean(&obs, obs.len() / self.obs_dim(), &mut cache);
        cache.output().iter().map(|a| a.clamp(-self.action_bound, self.action_bound)).collect()
    }

    /// A sampled action (mean + σ·N(0, 1), clipped) for raw observations: what training does.
    pub fn act_stochastic(&self, raw_obs: &[f32], rng: &mut impl Rng) -> Vec<f32> {
        let mean = self.act_deterministic(raw_obs);
        mean.iter()
            .zip(self.log_std())
            .map(|(m, s)| {
                let z: f32 = rng.sample(rand_distr::StandardNormal);
                (m + s.exp() * z).clamp(-self.action_bound, self.action_bound)
            })
            .collect()
    }

    /// log N(a; μ, σ) summed over action dimensions.
    pub fn log_prob(&self, mean: &[f32], action: &[f32]) -> f32 {
        let ls = self.log_std();
        mean.iter()
            .zip(action)
            .zip(ls)
            .map(|((m, a), s)| {
                let z = (a - m) / s.exp();
                -0.5 * z * z - s - 0.5 * LOG_2PI
            })
            .sum()
    }

    /// Entropy of the Gaussian (the same for every state).
    pub fn entropy(&self) -> f32 {
        self.log_std().iter().map(|s| s + 0.5 * (LOG_2PI + 1.0)).sum()
    }
}
