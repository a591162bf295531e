//! Gymnasium's `Pendulum-v1`, exactly: the same constants, dynamics, reward, reset distribution
//! and 200-step limit, so PPO can be checked against Stable-Baselines3 on a task both run.

use crate::env::{check_action, Env, EnvError, Step, StepInfo};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const MAX_SPEED: f64 = 8.0;
pub const MAX_TORQUE: f64 = 2.0;
pub const DT: f64 = 0.05;
pub const G: f64 = 10.0;
pub const M: f64 = 1.0;
pub const L: f64 = 1.0;
pub const MAX_STEPS: usize = 200;

/// Angle wrapped to [-π, π), as Gymnasium's `angle_normalize`.
pub fn angle_normalize(x: f64) -> f64 {
    (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

/// State is kept in f64 like numpy's; observations are f32.
#[derive(Debug, Clone, Default)]
pub struct Pendulum {
    th: f64,
    thdot: f64,
    steps: usize,
    started: bool,
}

impl Pendulum {
    pub fn new() -> Pendulum {
        Pendulum::default()
    }
    /// Sets the state directly (for tests against reference trajectories).
    pub fn set_state(&mut self, th: f64, thdot: f64) {
        self.th = th;
        self.thdot = thdot;
        self.steps = 0;
        self.started = true;
    }
    pub fn state(&self) -> (f64, f64) {
        (self.th, self.thdot)
    }
    fn obs(&self) -> Vec<f32> {
        vec![self.th.cos() as f32, self.th.sin() as f32, self.thdot as f32]
    }
}

impl Env for Pendulum {
    fn obs_dim(&self) -> usize {
        3
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn action_bound(&self) -> f32 {
        MAX_TORQUE as f32
    }
    fn num_variations(&self) -> usize {
        1
    }
    fn reset(&mut self, seed: u64, variation: usize) -> Result<Vec<f32>, EnvError> {
        if variation != 0 {
            return Err(EnvError::UnknownVariation { variation, count: 1 });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let th = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let thdot = rng.random_range(-1.0..1.0);
        self.set_state(th, thdot);
        Ok(self.obs())
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        check_action(action, 1)?;
        if !self.started {
            return Err(EnvError::NotReset);
        }
        let u = f64::from(action[0]).clamp(-MAX_TORQUE, MAX_TORQUE);
        let (th, thdot) = (self.th, self.thdot);
        let costs = angle_normalize(th).powi(2) + 0.1 * thdot.powi(2) + 0.001 * u.powi(2);
        let newthdot = (thdot + (3.0 * G / (2.0 * L) * th.sin() + 3.0 / (M * L * L) * u) * DT)
            .clamp(-MAX_SPEED, MAX_SPEED);
        self.th = th + newthdot * DT;
        self.thdot = newthdot;
        self.steps += 1;
        Ok(Step {
            obs: self.obs(),
            reward: -costs as f32,
            terminated: false,
            truncated: self.steps >= MAX_STEPS,
            info: StepInfo { success: false, variation: 0 },
        })
    }
}
