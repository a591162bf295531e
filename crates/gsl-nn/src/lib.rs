//! The numeric kernels under both of gsl's learners — PPO's MLPs (`gsl-rl`) and PointNet++
//! (`gsl-pointcloud`, inference and pre-training): matrix products on matrixmultiply's sgemm or
//! register-blocked row loops, the dense layers' element-wise passes, Adam and global-norm
//! clipping. One home, so a kernel is tuned, tested and benchmarked once
//! (`cargo bench -p gsl-nn`).

pub mod adam;
pub mod kernels;

pub use adam::Adam;

/// tanh as a rational function (Eigen's `ptanh_float`, max error a few ulp): libm's tanhf
/// does not vectorise and took most of a PPO minibatch step (400 × 512 per forward pass).
#[inline]
pub fn tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.998_811_7;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = x2 * -2.760_768_5e-16 + 2.000_188e-13;
    p = x2 * p + -8.604_672e-11;
    p = x2 * p + 5.122_297e-8;
    p = x2 * p + 1.485_722_4e-5;
    p = x2 * p + 6.372_619_3e-4;
    p = x2 * p + 4.893_524_6e-3;
    p *= x;
    let mut q = x2 * 1.198_258_4e-6 + 1.185_347e-4;
    q = x2 * q + 2.268_434_6e-3;
    q = x2 * q + 4.893_525e-3;
    p / q
}
