//! The dense loops under the MLPs, PointNet++'s shared MLPs, Adam and gradient clipping.
//!
//! Matrix products go to matrixmultiply's sgemm, except thin ones: a batch of a few rows (one
//! action per environment while collecting), a 1-wide value head, the weight gradient of a
//! 3-wide input layer. sgemm packs both operands on every call, which at those shapes costs more
//! than the arithmetic (4×256×256: 24.6 µs in sgemm, 12.3 µs here; `cargo bench -p gsl-nn`), so
//! they run as row loops.
//!
//! Written by hand, not taken from a crate: no maintained crate offers "small GEMM plus Adam"
//! for f32 slices with runtime CPU dispatch. Each loop is compiled twice, once for AVX2+FMA
//! (chosen at run time, as matrixmultiply does) and once for the baseline target, from one
//! generic body; `F` says whether `madd` may fuse.
//!
//! Results depend only on the shapes and the CPU's features, so a seeded run is reproducible
//! on one machine; the two paths round differently, as sgemm's own kernels do.

/// Runs `$imp::<true>` compiled for AVX2+FMA where the CPU has them, else `$imp::<false>`.
macro_rules! dispatch {
    ($(#[$m:meta])* pub fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? => $imp:ident) => {
        $(#[$m])*
        pub fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                    #[target_feature(enable = "avx2,fma")]
                    unsafe fn fast($($arg: $ty),*) $(-> $ret)? {
                        $imp::<true>($($arg),*)
                    }
                    // SAFETY: the features `fast` is compiled for were detected just above.
                    return unsafe { fast($($arg),*) };
                }
            }
            $imp::<false>($($arg),*)
        }
    };
}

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

/// a·b + c, fused where `F` (then an instruction, as the caller is compiled for FMA).
#[inline(always)]
fn madd<const F: bool>(a: f32, b: f32, c: f32) -> f32 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// y += alpha · x
#[inline(always)]
fn axpy<const F: bool>(alpha: f32, x: &[f32], y: &mut [f32]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y = madd::<F>(alpha, x, *y);
    }
}

/// x · y with 32 independent partial sums (a single running sum cannot be vectorised).
#[inline(always)]
fn dot<const F: bool>(x: &[f32], y: &[f32]) -> f32 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [[0.0f32; 8]; 4];
    let (xc, yc) = (x.chunks_exact(32), y.chunks_exact(32));
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        for (q, acc) in acc.iter_mut().enumerate() {
            for j in 0..8 {
                acc[j] = madd::<F>(a[8 * q + j], b[8 * q + j], acc[j]);
            }
        }
    }
    let mut tail = 0.0;
    for (a, b) in xr.iter().zip(yr) {
        tail = madd::<F>(*a, *b, tail);
    }
    let mut s = [0.0f32; 8];
    for j in 0..8 {
        s[j] = (acc[0][j] + acc[1][j]) + (acc[2][j] + acc[3][j]);
    }
    ((s[0] + s[4]) + (s[1] + s[5])) + ((s[2] + s[6]) + (s[3] + s[7])) + tail
}

/// C [m×n] += A [m×k] · B [k×n], all row-major and contiguous.
pub fn gemm_nn(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    check(m * k, a, k * n, b, m * n, c);
    if m <= 16 || n == 1 {
        gemm_nn_small(m, k, n, a, b, c);
    } else {
        sgemm(m, k, n, a, (k, 1), b, (n, 1), 1.0, c);
    }
}

/// C [m×n] += Aᵀ · B with A stored [k×m] and B [k×n] (a weight gradient: inputsᵀ · δ).
pub fn gemm_tn(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    check(k * m, a, k * n, b, m * n, c);
    if m <= 8 || n == 1 {
        gemm_tn_small(m, k, n, a, b, c);
    } else {
        sgemm(m, k, n, a, (1, m), b, (n, 1), 1.0, c);
    }
}

/// C [m×n] += A · Bᵀ with A [m×k] and B stored [n×k] (the δ of a layer's input: δ · Wᵀ).
pub fn gemm_nt(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    check(m * k, a, n * k, b, m * n, c);
    if m <= 16 || k == 1 {
        gemm_nt_small(m, k, n, a, b, c);
    } else {
        sgemm(m, k, n, a, (k, 1), b, (1, k), 1.0, c);
    }
}

/// C = A · B (`gemm_nn` without reading C first).
pub fn gemm_nn_into(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    check(m * k, a, k * n, b, m * n, c);
    if m <= 16 || n == 1 {
        c[..m * n].fill(0.0);
        gemm_nn_small(m, k, n, a, b, c);
    } else {
        sgemm(m, k, n, a, (k, 1), b, (n, 1), 0.0, c);
    }
}

/// C = A · Bᵀ (`gemm_nt` without reading C first).
pub fn gemm_nt_into(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    check(m * k, a, n * k, b, m * n, c);
    if m <= 16 || k == 1 {
        c[..m * n].fill(0.0);
        gemm_nt_small(m, k, n, a, b, c);
    } else {
        sgemm(m, k, n, a, (k, 1), b, (1, k), 0.0, c);
    }
}

fn check(a_len: usize, a: &[f32], b_len: usize, b: &[f32], c_len: usize, c: &[f32]) {
    assert!(a.len() >= a_len && b.len() >= b_len && c.len() >= c_len, "matrix shapes");
}

/// C [m×n] = A·B + beta·C through matrixmultiply, A and B read with (row, column) strides (a
/// transposed operand is a swap of its strides), C row-major and contiguous; with beta 0, C is
/// only written. PointNet++'s 1×1 convolutions use it directly.
#[allow(clippy::too_many_arguments)]
pub fn gemm_strided(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    a_strides: (usize, usize),
    b: &[f32],
    b_strides: (usize, usize),
    beta: f32,
    c: &mut [f32],
) {
    let reach = |rows: usize, cols: usize, (rs, cs): (usize, usize)| {
        if rows == 0 || cols == 0 {
            0
        } else {
            (rows - 1) * rs + (cols - 1) * cs + 1
        }
    };
    check(reach(m, k, a_strides), a, reach(k, n, b_strides), b, m * n, c);
    sgemm(m, k, n, a, a_strides, b, b_strides, beta, c);
}

/// `gemm_strided` once the caller has checked the shapes.
#[allow(clippy::too_many_arguments)]
fn sgemm(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    (a_rs, a_cs): (usize, usize),
    b: &[f32],
    (b_rs, b_cs): (usize, usize),
    beta: f32,
    c: &mut [f32],
) {
    // SAFETY: `check` made sure the strided matrices lie inside the slices.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            a_rs as isize,
            a_cs as isize,
            b.as_ptr(),
            b_rs as isize,
            b_cs as isize,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

dispatch!(
    /// `gemm_nn` for few rows or a 1-wide output: a dot per row for the latter, else register
    /// blocks of up to 4 rows × 16 columns accumulated over k.
    pub fn gemm_nn_small(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) => nn_small
);
#[inline(always)]
fn nn_small<const F: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    if n == 1 {
        for r in 0..m {
            c[r] += dot::<F>(&a[r * k..(r + 1) * k], &b[..k]);
        }
        return;
    }
    let mut r = 0;
    while r < m {
        let (a, c) = (&a[r * k..], &mut c[r * n..]);
        match m - r {
            1 => nn_rows::<F, 1>(k, n, a, b, c),
            2 => nn_rows::<F, 2>(k, n, a, b, c),
            3 => nn_rows::<F, 3>(k, n, a, b, c),
            _ => nn_rows::<F, 4>(k, n, a, b, c),
        }
        r += 4;
    }
}

/// R rows of C [R×n] += A [R×k] · B [k×n]: the accumulators of an R×16 block stay in
/// registers over the whole k loop, so B is read once per block of rows.
#[inline(always)]
fn nn_rows<const F: bool, const R: usize>(k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    const W: usize = 16;
    let mut j0 = 0;
    while j0 + W <= n {
        let mut acc = [[0.0f32; W]; R];
        for p in 0..k {
            let bp: &[f32; W] = b[p * n + j0..p * n + j0 + W].try_into().unwrap();
            for (r, acc) in acc.iter_mut().enumerate() {
                let x = a[r * k + p];
                for j in 0..W {
                    acc[j] = madd::<F>(x, bp[j], acc[j]);
                }
            }
        }
        for (r, acc) in acc.iter().enumerate() {
            c[r * n + j0..r * n + j0 + W].iter_mut().zip(acc).for_each(|(c, a)| *c += a);
        }
        j0 += W;
    }
    for r in 0..R {
        for p in 0..k {
            let x = a[r * k + p];
            for j in j0..n {
                c[r * n + j] = madd::<F>(x, b[p * n + j], c[r * n + j]);
            }
        }
    }
}

dispatch!(
    /// `gemm_tn` as row loops over the k shared rows.
    pub fn gemm_tn_small(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) => tn_small
);
#[inline(always)]
fn tn_small<const F: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    for p in 0..k {
        let (ap, bp) = (&a[p * m..(p + 1) * m], &b[p * n..(p + 1) * n]);
        if n == 1 {
            axpy::<F>(bp[0], ap, &mut c[..m]);
        } else {
            for (i, &x) in ap.iter().enumerate() {
                axpy::<F>(x, bp, &mut c[i * n..(i + 1) * n]);
            }
        }
    }
}

dispatch!(
    /// `gemm_nt` as row loops: axpys of B for a 1-wide k, else dots of rows.
    pub fn gemm_nt_small(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) => nt_small
);
#[inline(always)]
fn nt_small<const F: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    for r in 0..m {
        let (ar, cr) = (&a[r * k..(r + 1) * k], &mut c[r * n..(r + 1) * n]);
        if k == 1 {
            axpy::<F>(ar[0], &b[..n], cr);
        } else {
            for (j, cj) in cr.iter_mut().enumerate() {
                *cj += dot::<F>(ar, &b[j * k..(j + 1) * k]);
            }
        }
    }
}

dispatch!(
    /// Each row of z ← tanh(row + bias): a hidden layer's activation.
    pub fn bias_tanh(z: &mut [f32], bias: &[f32]) => bias_tanh_imp
);
#[inline(always)]
fn bias_tanh_imp<const F: bool>(z: &mut [f32], bias: &[f32]) {
    for row in z.chunks_exact_mut(bias.len()) {
        row.iter_mut().zip(bias).for_each(|(v, b)| *v = tanh(*v + b));
    }
}

dispatch!(
    /// Each row of z ← row + bias: the linear output layer.
    pub fn add_bias(z: &mut [f32], bias: &[f32]) => add_bias_imp
);
#[inline(always)]
fn add_bias_imp<const F: bool>(z: &mut [f32], bias: &[f32]) {
    for row in z.chunks_exact_mut(bias.len()) {
        row.iter_mut().zip(bias).for_each(|(v, b)| *v += b);
    }
}

dispatch!(
    /// δ ← δ · (1 − a²): back through tanh, given its outputs a.
    pub fn tanh_backward(delta: &mut [f32], a: &[f32]) => tanh_back_imp
);
#[inline(always)]
fn tanh_back_imp<const F: bool>(delta: &mut [f32], a: &[f32]) {
    delta.iter_mut().zip(a).for_each(|(d, a)| *d *= 1.0 - a * a);
}

dispatch!(
    /// g [n] += the sum of the rows of δ [rows × n] (a bias gradient).
    pub fn add_row_sums(g: &mut [f32], delta: &[f32]) => row_sums_imp
);
#[inline(always)]
fn row_sums_imp<const F: bool>(g: &mut [f32], delta: &[f32]) {
    for row in delta.chunks_exact(g.len()) {
        g.iter_mut().zip(row).for_each(|(g, d)| *g += d);
    }
}

dispatch!(
    /// Σ x².
    pub fn sum_squares(x: &[f32]) -> f32 => sum_squares_imp
);
#[inline(always)]
fn sum_squares_imp<const F: bool>(x: &[f32]) -> f32 {
    dot::<F>(x, x)
}

/// One Adam step's constants.
#[derive(Debug, Clone, Copy)]
pub struct AdamStep {
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    /// lr / (1 − β1ᵗ)
    pub step: f32,
    /// 1 / (1 − β2ᵗ)
    pub inv_bc2: f32,
    /// Multiplies every gradient first (global-norm clipping folded in).
    pub grad_scale: f32,
}

dispatch!(
    /// Adam's moment and parameter update over equal-length slices.
    pub fn adam_update(params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], s: AdamStep) => adam_imp
);
#[inline(always)]
fn adam_imp<const F: bool>(params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    let n = params.len();
    let (grads, m, v) = (&grads[..n], &mut m[..n], &mut v[..n]);
    for i in 0..n {
        let g = grads[i] * s.grad_scale;
        m[i] = s.beta1 * m[i] + (1.0 - s.beta1) * g;
        v[i] = s.beta2 * v[i] + (1.0 - s.beta2) * g * g;
        params[i] -= s.step * m[i] / ((v[i] * s.inv_bc2).sqrt() + s.eps);
    }
}
