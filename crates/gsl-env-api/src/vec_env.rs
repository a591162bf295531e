//! B environments stepped in parallel (rayon), auto-resetting, each drawing its next variation
//! from a given subset (a specialist trains on its group only).

use crate::env::{Env, EnvError, StepInfo};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// One finished episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStats {
    pub env: usize,
    pub variation: usize,
    pub episode_return: f32,
    pub length: usize,
    pub success: bool,
}

/// The result of one vectorised step; arrays are indexed by environment, observations flat.
#[derive(Debug, Clone, Default)]
pub struct VecStep {
    /// [B × obs_dim]: after an episode ends, the first observation of the next one.
    pub obs: Vec<f32>,
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// The last observation of an episode that ended this step (for bootstrapping on
    /// truncation), `None` otherwise.
    pub final_obs: Vec<Option<Vec<f32>>>,
    pub infos: Vec<StepInfo>,
    pub finished: Vec<EpisodeStats>,
}

struct Slot<E> {
    env: E,
    rng: ChaCha8Rng,
    /// (seed, variation) the current episode was reset with.
    episode: (u64, usize),
    obs: Vec<f32>,
    ret: f32,
    len: usize,
}

pub struct VecEnv<E: Env + Send> {
    slots: Vec<Slot<E>>,
    variations: Vec<usize>,
    obs_dim: usize,
    action_dim: usize,
    /// How environments are stepped: decided from the cost of the first steps (see `step`).
    /// Each environment owns its state and random stream, so results do not depend on it.
    schedule: Schedule,
}

/// Stepping on rayon costs ~10-30 µs of thread wake-ups per call: more than a whole Pendulum
/// step, far less than eight physics steps. So the first `PROBE_STEPS` steps run on the calling
/// thread, the next `PROBE_STEPS` on rayon, both timed, and the faster way is kept.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Schedule {
    ProbeSerial { steps: u32, seconds: f64 },
    ProbeParallel { steps: u32, seconds: f64, serial_seconds: f64 },
    Serial,
    Parallel,
}
const PROBE_STEPS: u32 = 8;

impl<E: Env + Send> VecEnv<E> {
    /// `variations`: the subset episodes draw from (uniformly). Environment i draws its
    /// variations and episode seeds from ChaCha8 stream i of `seed`, so results do not depend on
    /// the number of threads.
    pub fn new(envs: Vec<E>, variations: Vec<usize>, seed: u64) -> Result<VecEnv<E>, EnvError> {
        let first = envs
            .first()
            .ok_or_else(|| EnvError::Invalid("a VecEnv needs at least one environment".into()))?;
        let (obs_dim, action_dim, count) = (first.obs_dim(), first.action_dim(), first.num_variations());
        if variations.is_empty() {
            return Err(EnvError::Invalid("the variation subset is empty".into()));
        }
        if let Some(&v) = variations.iter().find(|&&v| v >= count) {
            return Err(EnvError::UnknownVariation { variation: v, count });
        }
        let envs_len = envs.len();
        let slots = envs
            .into_iter()
            .enumerate()
            .map(|(i, env)| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(i as u64);
                Slot { env, rng, episode: (0, 0), obs: Vec::new(), ret: 0.0, len: 0 }
            })
            .collect();
        let schedule = if envs_len > 1 && rayon::current_num_threads() > 1 {
            Schedule::ProbeSerial { steps: 0, seconds: 0.0 }
        } else {
            Schedule::Serial
        };
        let mut v = VecEnv { slots, variations, obs_dim, action_dim, schedule };
        v.reset()?;
        Ok(v)
    }

    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }
    /// Steps on rayon (`true`) or on the calling thread from now on, instead of deciding from
    /// the first steps' cost. Results are the same either way.
    pub fn set_parallel(&mut self, parallel: bool) {
        self.schedule = if parallel { Schedule::Parallel } else { Schedule::Serial };
    }
    /// Whether steps run on rayon; `None` while the first steps are being timed.
    pub fn is_parallel(&self) -> Option<bool> {
        match self.schedule {
            Schedule::Serial => Some(false),
            Schedule::Parallel => Some(true),
            _ => None,
        }
    }
    pub fn envs(&self) -> impl Iterator<Item = &E> {
        self.slots.iter().map(|s| &s.env)
    }

    fn reset_slot(slot: &mut Slot<E>, variations: &[usize]) -> Result<(), EnvError> {
        let variation = variations[slot.rng.random_range(0..variations.len())];
        let seed = slot.rng.random::<u64>();
        slot.obs = slot.env.reset(seed, variation)?;
        slot.episode = (seed, variation);
        slot.ret = 0.0;
        slot.len = 0;
        Ok(())
    }

    /// Re-seeds every environment's stream from `seed` (environment i: stream i) and starts
    /// fresh episodes: a trainer that does this at the start of each collection depends only on
    /// (seed, collection index), so it can resume exactly from a checkpoint.
    pub fn reseed(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        for (i, slot) in self.slots.iter_mut().enumerate() {
            slot.rng = ChaCha8Rng::seed_from_u64(seed);
            slot.rng.set_stream(i as u64);
        }
        self.reset()
    }

    /// Starts a fresh episode in every environment; returns [B × obs_dim].
    pub fn reset(&mut self) -> Result<Vec<f32>, EnvError> {
        let variations = &self.variations;
        self.slots.par_iter_mut().try_for_each(|s| Self::reset_slot(s, variations))?;
        Ok(self.observations())
    }

    /// The (seed, variation) each environment's current episode was reset with: the same episode
    /// again is `Env::reset(seed, variation)` on a single environment.
    pub fn episodes(&self) -> Vec<(u64, usize)> {
        self.slots.iter().map(|s| s.episode).collect()
    }

    /// Current observations, [B × obs_dim].
    pub fn observations(&self) -> Vec<f32> {
        self.slots.iter().flat_map(|s| s.obs.iter().copied()).collect()
    }

    /// Steps every environment with its slice of `actions` ([B × action_dim]).
    pub fn step(&mut self, actions: &[f32]) -> Result<VecStep, EnvError> {
        let (b, a) = (self.slots.len(), self.action_dim);
        if actions.len() != b * a {
            return Err(EnvError::ActionLength { got: actions.len(), expected: b * a });
        }
        let variations = &self.variations;
        type Out = (f32, bool, bool, Option<Vec<f32>>, StepInfo, Option<EpisodeStats>);
        let one = |i: usize, slot: &mut Slot<E>, act: &[f32]| -> Result<Out, EnvError> {
            let s = slot.env.step(act)?;
            slot.ret += s.reward;
            slot.len += 1;
            let done = s.terminated || s.truncated;
            let (final_obs, stats) = if done {
                let stats = EpisodeStats {
                    env: i,
                    variation: s.info.variation,
                    episode_return: slot.ret,
                    length: slot.len,
                    success: s.info.success,
                };
                Self::reset_slot(slot, variations)?;
                (Some(s.obs), Some(stats))
            } else {
                slot.obs = s.obs;
                (None, None)
            };
            Ok((s.reward, s.terminated, s.truncated, final_obs, s.info, stats))
        };
        let parallel = matches!(self.schedule, Schedule::Parallel | Schedule::ProbeParallel { .. });
        let t = std::time::Instant::now();
        let outs: Vec<Out> = if parallel {
            self.slots
                .par_iter_mut()
                .zip(actions.par_chunks(a))
                .enumerate()
                .map(|(i, (slot, act))| one(i, slot, act))
                .collect::<Result<_, _>>()?
        } else {
            self.slots
                .iter_mut()
                .zip(actions.chunks(a))
                .enumerate()
                .map(|(i, (slot, act))| one(i, slot, act))
                .collect::<Result<_, _>>()?
        };
        let dt = t.elapsed().as_secs_f64();
        self.schedule = match self.schedule {
            Schedule::ProbeSerial { steps, seconds } if steps + 1 == PROBE_STEPS => {
                Schedule::ProbeParallel { steps: 0, seconds: 0.0, serial_seconds: seconds + dt }
            }
            Schedule::ProbeSerial { steps, seconds } => {
                Schedule::ProbeSerial { steps: steps + 1, seconds: seconds + dt }
            }
            Schedule::ProbeParallel { steps, seconds, serial_seconds } if steps + 1 == PROBE_STEPS => {
                if seconds + dt < serial_seconds {
                    Schedule::Parallel
                } else {
                    Schedule::Serial
                }
            }
            Schedule::ProbeParallel { steps, seconds, serial_seconds } => {
                Schedule::ProbeParallel { steps: steps + 1, seconds: seconds + dt, serial_seconds }
            }
            fixed => fixed,
        };
        let mut step = VecStep { obs: self.observations(), ..Default::default() };
        for (r, term, trunc, fin, info, stats) in outs {
            step.rewards.push(r);
            step.terminated.push(term);
            step.truncated.push(trunc);
            step.final_obs.push(fin);
            step.infos.push(info);
            step.finished.extend(stats);
        }
        Ok(step)
    }
}
