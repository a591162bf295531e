//! Environments with object variations for Generalist–Specialist Learning.

pub mod env;
pub mod faucet;

pub use env::{Env, EnvError, Step, StepInfo};
