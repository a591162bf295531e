//! The environment interface the RL code sees.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum EnvError {
    #[error("action has {got} components, expected {expected}")]
    ActionLength { got: usize, expected: usize },
    #[error("action component {index} is {value}, not a finite number")]
    ActionNotFinite { index: usize, value: f32 },
    #[error("variation {variation} does not exist (this environment has {count})")]
    UnknownVariation { variation: usize, count: usize },
    #[error("step() called before reset()")]
    NotReset,
    #[error("{0}")]
    Invalid(String),
}

/// What one step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub obs: Vec<f32>,
    pub reward: f32,
    /// The episode ended by the task's own rule (success).
    pub terminated: bool,
    /// The episode hit its time limit.
    pub truncated: bool,
    pub info: StepInfo,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// The episode has succeeded (at this or an earlier step).
    pub success: bool,
    pub variation: usize,
}

/// An episodic task over a fixed set of variations (Gymnasium's reset/step, with the variation
/// chosen by the caller so specialists can train on a subset).
pub trait Env {
    fn obs_dim(&self) -> usize;
    fn action_dim(&self) -> usize;
    /// Actions live in [-bound, bound] per component; policies clip to it.
    fn action_bound(&self) -> f32 {
        1.0
    }
    fn num_variations(&self) -> usize;
    /// Starts an episode of `variation`, all randomness drawn from `seed`.
    fn reset(&mut self, seed: u64, variation: usize) -> Result<Vec<f32>, EnvError>;
    /// Actions are clipped to [-bound, bound] per component; wrong length or NaN is an error.
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError>;
}

/// Checks an action's shape and values.
pub fn check_action(action: &[f32], expected: usize) -> Result<(), EnvError> {
    if action.len() != expected {
        return Err(EnvError::ActionLength { got: action.len(), expected });
    }
    if let Some((index, &value)) = action.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(EnvError::ActionNotFinite { index, value });
    }
    Ok(())
}
