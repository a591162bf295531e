//! Reinforcement learning for GSL: PPO (the generalist and the specialists) and PPO+DAPG (the
//! fine-tune from demonstrations), on a hand-written MLP (its kernels and Adam are `gsl-nn`'s).

pub mod agent;
pub mod checkpoint;
pub mod dapg;
pub mod error;
pub mod normalizer;
pub mod ppo;

pub use agent::Agent;
pub use error::Error;
pub use ppo::{DemoBatch, MinibatchLoss, Ppo, PpoConfig, Rollout, UpdateStats, Workspace};
