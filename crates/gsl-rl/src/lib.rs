//! Reinforcement learning for GSL: PPO (the generalist and the specialists) and PPO+DAPG (the
//! fine-tune from demonstrations), on a hand-written MLP.

pub mod mlp;
