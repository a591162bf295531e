//! Environments with object variations for Generalist–Specialist Learning.
//!
//! * [`Env`]: reset to a chosen variation with a seed, step with an action.
//! * [`VecEnv`]: B of them in parallel, auto-resetting, drawing variations from a subset.
//! * [`faucet`]: the TurnFaucet suite on rapier3d (procedural faucets, URDF + OBJ, expert).
//! * [`pendulum`]: Gymnasium's Pendulum-v1, for checking PPO against peers.

pub mod error;
pub mod faucet;
pub mod geometry;
pub mod panda;
pub mod pendulum;
pub mod render;
pub mod urdf_xml;

// The interface lives in `gsl-env-api` (learners depend on it alone); its paths stay reachable
// from here.
pub use error::Error;
pub use gsl_env_api::{env, vec_env};
pub use gsl_env_api::{Env, EnvError, EpisodeStats, Step, StepInfo, VecEnv, VecStep};
