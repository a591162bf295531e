//! The interface between environments and learners, in a crate of its own so that a learner
//! (`gsl-rl`) depends on it and not on any environment.
//!
//! * [`Env`]: reset to a chosen variation with a seed, step with an action.
//! * [`VecEnv`]: B of them in parallel, auto-resetting, drawing variations from a subset.

pub mod env;
pub mod vec_env;

pub use env::{check_action, Env, EnvError, Step, StepInfo};
pub use vec_env::{EpisodeStats, VecEnv, VecStep};
