//! Pre-training the PointNet++ encoder on the procedural corpus (no ShapeNet here): the SSG
//! network with a small classifier head, softmax cross-entropy, Adam, fresh corpus samples every
//! step. Forward and backward by hand (per-point 1×1 convolutions are GEMMs; max-pool routes the
//! gradient to its argmax; grouped features scatter their gradient back to the points they came
//! from). Batch normalisation is not trained: the exported BN tensors are the identity, so the
//! weights load through the same path as converted PyTorch ones.

use crate::cloud::Point;
use crate::corpus::{self, CLASSES};
use crate::error::GeometryError;
use crate::pointnet2::{set_abstraction, Conv, Sampling};
use gsl_nn::kernels::gemm_strided;
use gsl_nn::Adam;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use safetensors::tensor::{Dtype, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PretrainConfig {
    /// (npoint, radius, nsample, widths) per set-abstraction layer; npoint 0 = group all.
    pub sa: Vec<(usize, f32, usize, Vec<usize>)>,
    /// Hidden widths of the classifier head.
    pub head: Vec<usize>,
    pub input_points: usize,
    pub batch: usize,
    pub steps: usize,
    pub learning_rate: f32,
    pub seed: u64,
    pub holdout: usize,
}

impl Default for PretrainConfig {
    fn default() -> Self {
        // A smaller SSG than the paper's (which is 512/0.2/32 [64,64,128] → 128/0.4/64 [128,128,256]
        // → [256,512,1024]) so pre-training fits about 20 minutes on two cores.
        PretrainConfig {
            sa: vec![
                (256, 0.2, 32, vec![32, 32, 64]),
                (64, 0.4, 32, vec![64, 64, 128]),
                (0, 0.0, 0, vec![128, 256, 512]),
            ],
            head: vec![256],
            input_points: 512,
            batch: 16,
            steps: 1500,
            learning_rate: 1e-3,
            seed: 0,
            holdout: 240,
        }
    }
}

impl PretrainConfig {
    /// Set-abstraction layer `k`'s sampling (npoint 0 in the config, and in the weights'
    /// metadata, is group-all).
    pub fn sampling(&self, k: usize) -> Sampling {
        let (npoint, radius, nsample, _) = &self.sa[k];
        Sampling { npoint: (*npoint > 0).then_some(*npoint), radius: *radius, nsample: *nsample }
    }
}

#[derive(Debug, Clone, Copy)]
struct Dense {
    w: usize, // offset of [out × in]
    b: usize,
    inp: usize,
    out: usize,
}

/// Parameters in one flat vector, described by layer tables.
#[derive(Debug, Clone)]
pub struct Net {
    cfg: PretrainConfig,
    sa: Vec<Vec<Dense>>,
    head: Vec<Dense>,
    pub params: Vec<f32>,
}

impl Dense {
    /// The layer as PointNet++'s 1×1 convolution (batch norm untrained, so no scale): the
    /// forward inference runs; without relu for the classifier's output layer.
    fn conv<'a>(&self, p: &'a [f32], relu: bool) -> Conv<'a> {
        Conv {
            inp: self.inp,
            out: self.out,
            w: &p[self.w..self.w + self.out * self.inp],
            scale: None,
            shift: &p[self.b..self.b + self.out],
            relu,
        }
    }
}

/// X [n × in] → relu?(X Wᵀ + b) [n × out].
fn dense_forward(p: &[f32], d: Dense, x: &[f32], n: usize, relu: bool) -> Vec<f32> {
    d.conv(p, relu).forward(x, n)
}

/// Given dY (already masked by relu'), accumulates dW, db and returns dX.
fn dense_backward(
    p: &[f32],
    g: &mut [f32],
    d: Dense,
    x: &[f32],
    dy: &[f32],
    n: usize,
    need_dx: bool,
) -> Vec<f32> {
    // dW [out × in] += dYᵀ X
    gemm_strided(d.out, n, d.inp, dy, (1, d.out), x, (d.inp, 1), 1.0, &mut g[d.w..d.w + d.out * d.inp]);
    for row in dy.chunks_exact(d.out) {
        g[d.b..d.b + d.out].iter_mut().zip(row).for_each(|(a, b)| *a += b);
    }
    if !need_dx {
        return Vec::new();
    }
    let mut dx = vec![0.0; n * d.inp];
    gemm_strided(n, d.out, d.inp, dy, (d.out, 1), &p[d.w..d.w + d.out * d.inp], (d.inp, 1), 0.0, &mut dx);
    dx
}

struct SaCache {
    groups: Vec<Vec<usize>>,
    acts: Vec<Vec<f32>>, // input rows, then each layer's output
    argmax: Vec<usize>,  // per (centre, channel): row index of the max
    centres: Vec<Point>,
    rows_per_centre: usize,
}

impl Net {
    pub fn new(cfg: PretrainConfig) -> Net {
        let mut at = 0;
        let mut dense = |inp: usize, out: usize| {
            let d = Dense { w: at, b: at + inp * out, inp, out };
            at += inp * out + out;
            d
        };
        let mut sa = Vec::new();
        let mut cin = 3;
        for (_, _, _, widths) in &cfg.sa {
            let mut layers = Vec::new();
            let mut last = cin;
            for &w in widths {
                layers.push(dense(last, w));
                last = w;
            }
            cin = last + 3;
            sa.push(layers);
        }
        let mut head = Vec::new();
        let mut last = cin - 3;
        for &w in cfg.head.iter().chain(std::iter::once(&CLASSES.len())) {
            head.push(dense(last, w));
            last = w;
        }
        // He initialisation for ReLU layers.
        let mut params = vec![0.0f32; at];
        let mut rng = ChaCha8Rng::seed_from_u64(gsl_seed::derive(cfg.seed, "pretrain-init", 0));
        for d in sa.iter().flatten().chain(&head) {
            let normal = Normal::new(0.0, (2.0 / d.inp as f32).sqrt()).expect("valid");
            params[d.w..d.w + d.inp * d.out].iter_mut().for_each(|p| *p = normal.sample(&mut rng));
        }
        Net { cfg, sa, head, params }
    }

    pub fn feature_dim(&self) -> usize {
        self.sa.last().and_then(|l| l.last()).map_or(0, |d| d.out)
    }

    fn sa_forward(&self, k: usize, xyz: &[Point], feats: Option<(&[f32], usize)>) -> (SaCache, Vec<f32>) {
        let mut acts = Vec::new();
        let out = set_abstraction(self.cfg.sampling(k), xyz, feats, |rows, n| {
            acts.push(rows);
            for d in &self.sa[k] {
                let next = d.conv(&self.params, true).forward(acts.last().unwrap(), n);
                acts.push(next);
            }
            acts.last().unwrap().clone()
        });
        let cache = SaCache {
            groups: out.groups,
            acts,
            argmax: out.argmax,
            centres: out.centres,
            rows_per_centre: out.rows_per_centre,
        };
        (cache, out.pooled)
    }

    /// Encoder forward (no caches kept): the global feature.
    pub fn encode(&self, points: &[Point]) -> Vec<f32> {
        self.forward(points).1
    }

    fn forward(&self, points: &[Point]) -> (Vec<SaCache>, Vec<f32>) {
        let (mut xyz, mut feats, mut c) = (points.to_vec(), Vec::new(), 0usize);
        let mut caches = Vec::new();
        for k in 0..self.sa.len() {
            let (cache, f) = self.sa_forward(k, &xyz, (c > 0).then_some((feats.as_slice(), c)));
            c = self.sa[k].last().unwrap().out;
            xyz = cache.centres.clone();
            caches.push(cache);
            feats = f;
        }
        (caches, feats)
    }

    /// Logits of the classifier for one cloud.
    pub fn logits(&self, points: &[Point]) -> Vec<f32> {
        let f = self.encode(points);
        let mut x = f;
        for (i, &d) in self.head.iter().enumerate() {
            x = dense_forward(&self.params, d, &x, 1, i + 1 < self.head.len());
        }
        x
    }

    /// Loss of one labelled cloud, its gradient added into `g`; returns (loss, correct).
    pub fn loss_and_grad(&self, points: &[Point], label: usize, g: &mut [f32]) -> (f32, bool) {
        let (caches, feature) = self.forward(points);
        let mut hx = vec![feature];
        for (i, &d) in self.head.iter().enumerate() {
            let next = dense_forward(&self.params, d, hx.last().unwrap(), 1, i + 1 < self.head.len());
            hx.push(next);
        }
        let logits = hx.last().unwrap();
        let mx = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let exps: Vec<f32> = logits.iter().map(|l| (l - mx).exp()).collect();
        let sum: f32 = exps.iter().sum();
        let loss = -(exps[label] / sum).ln();
        let correct = logits
            .iter()
            .enumerate()
            .fold((0, f32::NEG_INFINITY), |b, (i, &v)| if v > b.1 { (i, v) } else { b })
            .0
            == label;
        // Backward through the head.
        let mut dy: Vec<f32> = exps.iter().map(|e| e / sum).collect();
        dy[label] -= 1.0;
        for i in (0..self.head.len()).rev() {
            let d = self.head[i];
            if i + 1 < self.head.len() {
                dy.iter_mut().zip(&hx[i + 1]).for_each(|(g, a)| {
                    if *a <= 0.0 {
                        *g = 0.0
                    }
                });
            }
            dy = dense_backward(&self.params, g, d, &hx[i], &dy, 1, true);
        }
        // Backward through the set-abstraction layers, last first.
        let mut d_pooled = dy; // gradient of the last SA's pooled output
        for k in (0..self.sa.len()).rev() {
            let cache = &caches[k];
            let layers = &self.sa[k];
            let out = layers.last().unwrap().out;
            let n = cache.centres.len() * cache.rows_per_centre;
            let mut d_act = vec![0.0f32; n * out];
            for (i, &r) in cache.argmax.iter().enumerate() {
                d_act[r * out + i % out] += d_pooled[i];
            }
            for (l, &d) in layers.iter().enumerate().rev() {
                d_act.iter_mut().zip(&cache.acts[l + 1]).for_each(|(g, a)| {
                    if *a <= 0.0 {
                        *g = 0.0
                    }
                });
                d_act = dense_backward(&self.params, g, d, &cache.acts[l], &d_act, n, l > 0 || k > 0);
            }
            if k == 0 {
                break;
            }
            // Scatter the feature columns' gradient back to the previous layer's pooled outputs.
            let c_prev = self.sa[k - 1].last().unwrap().out;
            let width = 3 + c_prev;
            let mut dp = vec![0.0f32; caches[k - 1].centres.len() * c_prev];
            let mut row = 0;
            for grp in &cache.groups {
                for &j in grp {
                    let src = &d_act[row * width + 3..(row + 1) * width];
                    dp[j * c_prev..(j + 1) * c_prev].iter_mut().zip(src).for_each(|(a, b)| *a += b);
                    row += 1;
                }
            }
            d_pooled = dp;
        }
        (loss, correct)
    }
}

/// Accuracy of the classifier on corpus samples [start, start + count) of `seed`.
pub fn accuracy(net: &Net, seed: u64, start: usize, count: usize) -> f64 {
    let ok: usize = (start..start + count)
        .into_par_iter()
        .map(|i| {
            let (label, pts) = corpus::sample(i, net.cfg.input_points, seed);
            let l = net.logits(&pts);
            let pred = l
                .iter()
                .enumerate()
                .fold((0, f32::NEG_INFINITY), |b, (i, &v)| if v > b.1 { (i, v) } else { b })
                .0;
            usize::from(pred == label)
        })
        .sum();
    ok as f64 / count as f64
}

/// The held-out set: a seed no training step draws from.
pub fn holdout_seed(seed: u64) -> u64 {
    gsl_seed::derive(seed, "pretrain-held-out", 0)
}

/// Trains; calls `progress(step, loss, train_acc)` every 50 steps. Deterministic in the config.
pub fn train(cfg: PretrainConfig, mut progress: impl FnMut(usize, f32, f32)) -> Net {
    let mut net = Net::new(cfg.clone());
    let np = net.params.len();
    // PyTorch's Adam defaults (eps 1e-8), not PPO's 1e-5.
    let mut adam = Adam::with_eps(np, 1e-8);
    let (mut run_loss, mut run_acc) = (0.0f32, 0.0f32);
    for step in 0..cfg.steps {
        let grads: Vec<(Vec<f32>, f32, bool)> = (0..cfg.batch)
            .into_par_iter()
            .map(|i| {
                let (label, pts) = corpus::sample(step * cfg.batch + i, cfg.input_points, cfg.seed);
                let mut g = vec![0.0f32; np];
                let (l, ok) = net.loss_and_grad(&pts, label, &mut g);
                (g, l, ok)
            })
            .collect();
        let mut g = vec![0.0f32; np];
        let (mut loss, mut acc) = (0.0, 0.0);
        for (gi, l, ok) in &grads {
            g.iter_mut().zip(gi).for_each(|(a, b)| *a += b / cfg.batch as f32);
            loss += l / cfg.batch as f32;
            acc += f32::from(u8::from(*ok)) / cfg.batch as f32;
        }
        // Cosine-decayed learning rate.
        let lr =
            cfg.learning_rate * 0.5 * (1.0 + (std::f32::consts::PI * step as f32 / cfg.steps as f32).cos());
        adam.step(&mut net.params, &g, lr);
        run_loss = if step == 0 { loss } else { 0.95 * run_loss + 0.05 * loss };
        run_acc = if step == 0 { acc } else { 0.95 * run_acc + 0.05 * acc };
        if (step + 1) % 50 == 0 || step + 1 == cfg.steps {
            progress(step + 1, run_loss, run_acc);
        }
    }
    net
}

impl Net {
    /// Reads weights written by [`save`] (encoder and head), with the training config from the
    /// file's metadata.
    pub fn load(path: &Path) -> Result<(Net, f64), GeometryError> {
        let read = |message: String| GeometryError::WeightsRead { path: path.to_path_buf(), message };
        let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
        let st = safetensors::SafeTensors::deserialize(&bytes).map_err(|e| read(e.to_string()))?;
        let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).map_err(|e| read(e.to_string()))?;
        let meta = header.metadata().clone().unwrap_or_default();
        let config =
            meta.get("training_config").ok_or_else(|| read("no training_config in the metadata".into()))?;
        let cfg: PretrainConfig =
            serde_json::from_str(config).map_err(|e| read(format!("training_config: {e}")))?;
        let acc: f64 = meta
            .get("heldout_accuracy")
            .and_then(|a| a.parse().ok())
            .ok_or_else(|| read("no heldout_accuracy in the metadata".into()))?;
        let mut net = Net::new(cfg);
        let mut fill = |name: String, at: usize, len: usize| -> Result<(), GeometryError> {
            let t = st
                .tensor(&name)
                .map_err(|_| GeometryError::MissingTensor { path: path.to_path_buf(), name: name.clone() })?;
            if t.dtype() != Dtype::F32 || t.data().len() != 4 * len {
                return Err(GeometryError::TensorShape {
                    path: path.to_path_buf(),
                    name,
                    got: t.shape().to_vec(),
                    expected: format!("{len} float32 values"),
                });
            }
            let v = t.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")));
            for (p, x) in net.params[at..at + len].iter_mut().zip(v) {
                *p = x;
            }
            Ok(())
        };
        for (k, layers) in net.sa.clone().iter().enumerate() {
            for (i, d) in layers.iter().enumerate() {
                fill(format!("sa{}.mlp_convs.{i}.weight", k + 1), d.w, d.out * d.inp)?;
                fill(format!("sa{}.mlp_convs.{i}.bias", k + 1), d.b, d.out)?;
            }
        }
        for (i, d) in net.head.clone().iter().enumerate() {
            fill(format!("head.{i}.weight"), d.w, d.out * d.inp)?;
            fill(format!("head.{i}.bias"), d.b, d.out)?;
        }
        Ok((net, acc))
    }
}

/// Writes the encoder (and head) with yanx27's names; BN tensors are the identity.
pub fn save(net: &Net, path: &Path, heldout_accuracy: f64) -> std::io::Result<()> {
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    let bytes = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
    for (k, layers) in net.sa.iter().enumerate() {
        for (i, d) in layers.iter().enumerate() {
            let pre = format!("sa{}.", k + 1);
            tensors.push((
                format!("{pre}mlp_convs.{i}.weight"),
                vec![d.out, d.inp, 1, 1],
                bytes(&net.params[d.w..d.w + d.out * d.inp]),
            ));
            tensors.push((
                format!("{pre}mlp_convs.{i}.bias"),
                vec![d.out],
                bytes(&net.params[d.b..d.b + d.out]),
            ));
            let ones = vec![1.0f32; d.out];
            let zeros = vec![0.0f32; d.out];
            tensors.push((format!("{pre}mlp_bns.{i}.weight"), vec![d.out], bytes(&ones)));
            tensors.push((format!("{pre}mlp_bns.{i}.bias"), vec![d.out], bytes(&zeros)));
            tensors.push((format!("{pre}mlp_bns.{i}.running_mean"), vec![d.out], bytes(&zeros)));
            // var + eps = 1 exactly, so the folded scale is 1.
            tensors.push((
                format!("{pre}mlp_bns.{i}.running_var"),
                vec![d.out],
                bytes(&vec![1.0 - 1e-5; d.out]),
            ));
        }
    }
    for (i, d) in net.head.iter().enumerate() {
        tensors.push((
            format!("head.{i}.weight"),
            vec![d.out, d.inp],
            bytes(&net.params[d.w..d.w + d.out * d.inp]),
        ));
        tensors.push((format!("head.{i}.bias"), vec![d.out], bytes(&net.params[d.b..d.b + d.out])));
    }
    let views: Vec<(String, TensorView)> = tensors
        .iter()
        .map(|(n, s, d)| (n.clone(), TensorView::new(Dtype::F32, s.clone(), d).expect("shape")))
        .collect();
    let mut meta: HashMap<String, String> = HashMap::new();
    for (k, (np, r, ns, _)) in net.cfg.sa.iter().enumerate() {
        meta.insert(format!("sa{}.npoint", k + 1), np.to_string());
        meta.insert(format!("sa{}.radius", k + 1), r.to_string());
        meta.insert(format!("sa{}.nsample", k + 1), ns.to_string());
    }
    meta.insert("training_config".into(), serde_json::to_string(&net.cfg).expect("serialisable"));
    meta.insert("classes".into(), CLASSES.join(","));
    meta.insert("heldout_accuracy".into(), format!("{heldout_accuracy:.4}"));
    meta.insert("input_points".into(), net.cfg.input_points.to_string());
    let data = safetensors::serialize(views, &Some(meta)).map_err(std::io::Error::other)?;
    gsl_io::write_atomic(path, &data)
}
