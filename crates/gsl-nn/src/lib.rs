//! The numeric kernels under both of gsl's learners — PPO's MLPs (`gsl-rl`; the tanh MLP
//! with its hand-written backward pass is [`mlp`]) and PointNet++
//! (`gsl-pointcloud`, inference and pre-training): matrix products on matrixmultiply's sgemm or
//! register-blocked row loops, the dense layers' element-wise passes, Adam and global-norm
//! clipping. One home, so a kernel is tuned, tested and benchmarked once
//! (`cargo bench -p gsl-nn`).

pub mod adam;
pub mod kernels;
pub mod mlp;

pub use adam::Adam;
pub use kernels::tanh;
