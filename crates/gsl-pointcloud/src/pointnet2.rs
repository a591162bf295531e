//! PointNet++ SSG encoder (Qi et al. 2017), forward pass, with the parameter names of the
//! popular PyTorch port (yanx27/Pointnet_Pointnet2_pytorch, `pointnet2_cls_ssg`): set abstraction
//! 512/0.2/32 [64,64,128] → 128/0.4/64 [128,128,256] → group-all [256,512,1024], each layer a 1×1
//! convolution, batch norm (inference form) and ReLU, then a max-pool; the feature is the 1024-d
//! output of the last layer. Sampling is deterministic: FPS from index 0, ball query in index order.

use crate::cloud::{ball_query, farthest_point_sample, Point};
use crate::error::GeometryError;
use safetensors::tensor::Dtype;
use safetensors::SafeTensors;
use std::collections::HashMap;
use std::path::Path;

const BN_EPS: f32 = 1e-5;

/// One 1×1 convolution with its batch norm folded in: y = relu(scale ⊙ (W x) + shift).
#[derive(Debug, Clone)]
struct ConvBn {
    inp: usize,
    out: usize,
    w: Vec<f32>, // [out × in]
    scale: Vec<f32>,
    shift: Vec<f32>,
}

/// A 1×1 convolution over rows, borrowed from wherever its parameters live (a loaded network's
/// folded batch norm, or pre-training's flat parameter vector): y = relu(scale ⊙ (X Wᵀ) + shift),
/// no scale meaning 1, relu only where `relu` (pre-training's output layer has none). The one
/// layer forward of inference and pre-training.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Conv<'a> {
    pub inp: usize,
    pub out: usize,
    /// [out × inp]
    pub w: &'a [f32],
    pub scale: Option<&'a [f32]>,
    pub shift: &'a [f32],
    pub relu: bool,
}

impl Conv<'_> {
    /// rows [n × inp] → [n × out].
    pub fn forward(&self, rows: &[f32], n: usize) -> Vec<f32> {
        let mut y = vec![0.0; n * self.out];
        // X [n × inp] (row-major) times Wᵀ [inp × out], read from W [out × inp].
        gsl_nn::kernels::gemm_strided(
            n,
            self.inp,
            self.out,
            rows,
            (self.inp, 1),
            self.w,
            (1, self.inp),
            0.0,
            &mut y,
        );
        for row in y.chunks_exact_mut(self.out) {
            match self.scale {
                Some(scale) => {
                    for ((v, s), t) in row.iter_mut().zip(scale).zip(self.shift) {
                        let y = *v * s + t;
                        *v = if self.relu { y.max(0.0) } else { y };
                    }
                }
                None if self.relu => row.iter_mut().zip(self.shift).for_each(|(v, t)| *v = (*v + t).max(0.0)),
                None => row.iter_mut().zip(self.shift).for_each(|(v, t)| *v += t),
            }
        }
        y
    }
}

/// Where a set-abstraction layer draws its groups.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// Centres by farthest-point sampling; `None` groups all points into one, centred at the
    /// origin (so group-all keeps absolute coordinates).
    pub npoint: Option<usize>,
    pub radius: f32,
    /// Neighbours per centre (ball query, index order, padded with the first).
    pub nsample: usize,
}

/// What one set-abstraction layer computed: the centres, each centre's neighbours, the rows
/// its shared MLP read, and the max-pooled features with the row each maximum came from (the
/// route of max-pool's gradient).
pub(crate) struct SaOutput {
    pub centres: Vec<Point>,
    pub groups: Vec<Vec<usize>>,
    pub rows_per_centre: usize,
    /// [centres × out]
    pub pooled: Vec<f32>,
    /// [centres × out]: the row (of all centres' rows) of each maximum.
    pub argmax: Vec<usize>,
}

/// One set-abstraction layer, shared by inference and pre-training: group the points (each row
/// the neighbour's offset from its centre, then its features [N × C] if any), run the shared
/// MLP over every row (`mlp`: rows [n × (3 + C)] and n → activations [n × out]; pre-training's
/// keeps its intermediate activations), and max-pool each centre's rows.
pub(crate) fn set_abstraction(
    sampling: Sampling,
    xyz: &[Point],
    feats: Option<(&[f32], usize)>,
    mlp: impl FnOnce(Vec<f32>, usize) -> Vec<f32>,
) -> SaOutput {
    let (centres, groups): (Vec<Point>, Vec<Vec<usize>>) = match sampling.npoint {
        Some(m) => {
            let idx = farthest_point_sample(xyz, m);
            let centres: Vec<Point> = idx.iter().map(|&i| xyz[i]).collect();
            let groups = ball_query(xyz, &centres, sampling.radius, sampling.nsample);
            (centres, groups)
        }
        None => (vec![[0.0; 3]], vec![(0..xyz.len()).collect()]),
    };
    let k = groups[0].len();
    let width = 3 + feats.map_or(0, |f| f.1);
    let mut rows = Vec::with_capacity(centres.len() * k * width);
    for (centre, g) in centres.iter().zip(&groups) {
        for &j in g {
            let p = xyz[j];
            rows.extend_from_slice(&[p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]]);
            if let Some((f, c)) = feats {
                rows.extend_from_slice(&f[j * c..(j + 1) * c]);
            }
        }
    }
    let n = centres.len() * k;
    let acts = mlp(rows, n);
    let out = acts.len() / n.max(1);
    let mut pooled = vec![f32::NEG_INFINITY; centres.len() * out];
    let mut argmax = vec![0usize; centres.len() * out];
    for (s, chunk) in acts.chunks_exact(k * out).enumerate() {
        let (best, arg) = (&mut pooled[s * out..(s + 1) * out], &mut argmax[s * out..(s + 1) * out]);
        arg.fill(s * k);
        for (r, row) in chunk.chunks_exact(out).enumerate() {
            for ch in 0..out {
                if row[ch] > best[ch] {
                    best[ch] = row[ch];
                    arg[ch] = s * k + r;
                }
            }
        }
    }
    SaOutput { centres, groups, rows_per_centre: k, pooled, argmax }
}

#[derive(Debug, Clone)]
pub struct SetAbstraction {
    pub sampling: Sampling,
    layers: Vec<ConvBn>,
}

#[derive(Debug, Clone)]
pub struct PointNet2 {
    pub sa: Vec<SetAbstraction>,
    /// Points the network reads, drawn from the sampled surface by FPS (metadata
    /// `input_points`; 1,024 as the reference).
    pub input_points: usize,
}

pub const DEFAULT_INPUT_POINTS: usize = 1024;

/// Our own pre-trained weights (`gsl pretrain-encoder`, see weights/README.md), built in.
pub const BUILTIN_WEIGHTS: &[u8] = include_bytes!("../../../weights/pointnet2_ssg_corpus.safetensors");

impl PointNet2 {
    pub fn builtin() -> PointNet2 {
        PointNet2::from_bytes(BUILTIN_WEIGHTS, Path::new("<built-in weights>")).expect("shipped weights load")
    }
}

/// Default sampling settings of the three layers (npoint, radius, nsample).
pub const SSG: [(Option<usize>, f32, usize); 3] =
    [(Some(512), 0.2, 32), (Some(128), 0.4, 64), (None, 0.0, 0)];

impl ConvBn {
    fn conv(&self) -> Conv<'_> {
        Conv {
            inp: self.inp,
            out: self.out,
            w: &self.w,
            scale: Some(&self.scale),
            shift: &self.shift,
            relu: true,
        }
    }
}

impl SetAbstraction {
    /// (centres, features [S × out]) from points and their features ([N × C], or none).
    fn forward(&self, xyz: &[Point], feats: Option<(&[f32], usize)>) -> (Vec<Point>, Vec<f32>) {
        let out = set_abstraction(self.sampling, xyz, feats, |rows, n| {
            self.layers.iter().fold(rows, |x, layer| layer.conv().forward(&x, n))
        });
        (out.centres, out.pooled)
    }

    pub fn out_channels(&self) -> usize {
        self.layers.last().map_or(0, |l| l.out)
    }
}

impl PointNet2 {
    /// Loads `sa{1,2,3}.mlp_convs.{i}` and `sa{1,2,3}.mlp_bns.{i}` tensors (f32) from a
    /// safetensors file; the classifier head, if present, is ignored. Layer widths come from the
    /// tensors; sampling settings from metadata keys `sa{k}.npoint|radius|nsample` when given,
    /// else the SSG defaults.
    pub fn load(path: &Path) -> Result<PointNet2, GeometryError> {
        // The shipped network is 1.8 MB; the full-size PointNet++ SSG about 7 MB.
        const MAX_WEIGHTS_BYTES: u64 = 1 << 30;
        let bytes = gsl_io::read_capped(path, MAX_WEIGHTS_BYTES)
            .map_err(|e| GeometryError::WeightsRead { path: path.into(), message: e.to_string() })?;
        PointNet2::from_bytes(&bytes, path)
    }

    /// As [`PointNet2::load`], from the bytes of a safetensors file (`path` names it in errors).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<PointNet2, GeometryError> {
        let st = SafeTensors::deserialize(bytes)
            .map_err(|e| GeometryError::WeightsRead { path: path.into(), message: e.to_string() })?;
        let meta: HashMap<String, String> = SafeTensors::read_metadata(bytes)
            .ok()
            .and_then(|(_, h)| h.metadata().clone())
            .unwrap_or_default();
        let get = |name: &str| -> Result<(Vec<usize>, Vec<f32>), GeometryError> {
            let t = st
                .tensor(name)
                .map_err(|_| GeometryError::MissingTensor { path: path.into(), name: name.into() })?;
            let data: Vec<f32> = match t.dtype() {
                Dtype::F32 => {
                    t.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect()
                }
                Dtype::F64 => t
                    .data()
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()) as f32)
                    .collect(),
                other => {
                    return Err(GeometryError::WeightsRead {
                        path: path.into(),
                        message: format!("tensor '{name}' is {other:?}, expected F32"),
                    })
                }
            };
            Ok((t.shape().to_vec(), data))
        };
        let shape_err = |name: &str, got: Vec<usize>, expected: String| GeometryError::TensorShape {
            path: path.into(),
            name: name.into(),
            got,
            expected,
        };
        let mut sa = Vec::new();
        let mut in_ch = 3;
        for (k, &(npoint, radius, nsample)) in SSG.iter().enumerate() {
            let key = |s: &str| format!("sa{}.{s}", k + 1);
            let parse = |s: &str| meta.get(&key(s)).and_then(|v| v.parse::<f64>().ok());
            let npoint = match parse("npoint") {
                Some(v) if v > 0.0 => Some(v as usize),
                Some(_) => None,
                None => npoint,
            };
            let radius = parse("radius").map_or(radius, |v| v as f32);
            let nsample = parse("nsample").map_or(nsample, |v| v as usize);
            let mut layers = Vec::new();
            let mut last = in_ch;
            for i in 0.. {
                let wname = key(&format!("mlp_convs.{i}.weight"));
                if st.tensor(&wname).is_err() {
                    if i == 0 {
                        return Err(GeometryError::MissingTensor { path: path.into(), name: wname });
                    }
                    break;
                }
                let (ws, w) = get(&wname)?;
                if ws.len() < 2 || ws[1] != last || ws[2..].iter().any(|&d| d != 1) {
                    return Err(shape_err(&wname, ws, format!("[out, {last}, 1, 1]")));
                }
                let out = ws[0];
                let vec_of = |s: String| -> Result<Vec<f32>, GeometryError> {
                    let (sh, v) = get(&s)?;
                    if sh != [out] {
                        return Err(shape_err(&s, sh, format!("[{out}]")));
                    }
                    Ok(v)
                };
                let bias = vec_of(key(&format!("mlp_convs.{i}.bias")))?;
                let gamma = vec_of(key(&format!("mlp_bns.{i}.weight")))?;
                let beta = vec_of(key(&format!("mlp_bns.{i}.bias")))?;
                let mean = vec_of(key(&format!("mlp_bns.{i}.running_mean")))?;
                let var = vec_of(key(&format!("mlp_bns.{i}.running_var")))?;
                let scale: Vec<f32> = gamma.iter().zip(&var).map(|(g, v)| g / (v + BN_EPS).sqrt()).collect();
                let shift: Vec<f32> = (0..out).map(|o| beta[o] + (bias[o] - mean[o]) * scale[o]).collect();
                layers.push(ConvBn { inp: last, out, w, scale, shift });
                last = out;
            }
            in_ch = last + 3;
            sa.push(SetAbstraction { sampling: Sampling { npoint, radius, nsample }, layers });
        }
        let input_points =
            meta.get("input_points").and_then(|v| v.parse().ok()).unwrap_or(DEFAULT_INPUT_POINTS);
        Ok(PointNet2 { sa, input_points })
    }

    /// Fewest input points the first layer can sample from.
    pub fn min_points(&self) -> usize {
        self.sa.first().and_then(|s| s.sampling.npoint).unwrap_or(1)
    }

    /// The global feature of one cloud (already normalised to the unit sphere).
    pub fn encode(&self, points: &[Point]) -> Result<Vec<f32>, GeometryError> {
        if points.len() < self.min_points() {
            return Err(GeometryError::TooFewPoints {
                what: "PointNet++ input".into(),
                got: points.len(),
                need: self.min_points(),
            });
        }
        let (mut xyz, mut feats, mut c) = (points.to_vec(), Vec::new(), 0usize);
        for layer in &self.sa {
            let (centres, f) = layer.forward(&xyz, (c > 0).then_some((feats.as_slice(), c)));
            c = layer.out_channels();
            xyz = centres;
            feats = f;
        }
        Ok(feats)
    }

    pub fn feature_dim(&self) -> usize {
        self.sa.last().map_or(0, |s| s.out_channels())
    }
}
