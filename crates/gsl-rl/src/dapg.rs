//! PPO+DAPG (Rajeswaran et al. 2018) as GSL fine-tunes with it: the PPO loss plus a weighted
//! negative log-likelihood of demonstration actions, the weight decaying per update.

use crate::error::{require, Error};
use gsl_env_api::Env;
use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DapgForm {
    /// ManiSkill2-Learn: w_k = λ0 · λ1^k.
    #[default]
    Decay,
    /// The original GSL code: w_k = λ0 · λ1^k · max advantage of the batch.
    MaxAdvantage,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DapgConfig {
    pub lambda0: f32,
    pub lambda1: f32,
    pub form: DapgForm,
}

impl Default for DapgConfig {
    fn default() -> Self {
        DapgConfig { lambda0: 0.1, lambda1: 0.995, form: DapgForm::Decay }
    }
}

impl DapgConfig {
    pub fn validate(&self) -> Result<(), Error> {
        require(
            self.lambda0.is_finite() && self.lambda0 >= 0.0,
            "lambda0",
            self.lambda0,
            "must be a non-negative number",
        )?;
        require(
            self.lambda1.is_finite() && (0.0..=1.0).contains(&self.lambda1),
            "lambda1",
            self.lambda1,
            "must lie in [0, 1]",
        )
    }

    /// The demo weight for fine-tune update `k` (0-based) given that update's advantages.
    pub fn weight(&self, k: u64, advantages: &[f32]) -> f32 {
        let w = self.lambda0 * self.lambda1.powf(k as f32);
        match self.form {
            DapgForm::Decay => w,
            DapgForm::MaxAdvantage => w * advantages.iter().fold(0.0f32, |m, a| m.max(*a)),
        }
    }
}

/// The metadata key of a demo file's CRC-32 (hex) over its tensors' bytes in file order.
const CRC_KEY: &str = "gsl-demos-crc32";

/// Demonstrations: observation/action pairs with the variation and episode they came from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DemoSet {
    pub obs_dim: usize,
    pub act_dim: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub variations: Vec<u32>,
    pub episodes: Vec<u32>,
}

impl DemoSet {
    pub fn len(&self) -> usize {
        self.variations.len()
    }
    pub fn is_empty(&self) -> bool {
        self.variations.is_empty()
    }
    pub fn num_episodes(&self) -> usize {
        let mut ids: Vec<(u32, u32)> =
            self.variations.iter().copied().zip(self.episodes.iter().copied()).collect();
        ids.dedup();
        ids.len()
    }
    pub fn extend(&mut self, other: &DemoSet) {
        self.obs_dim = other.obs_dim;
        self.act_dim = other.act_dim;
        self.obs.extend_from_slice(&other.obs);
        self.actions.extend_from_slice(&other.actions);
        self.variations.extend_from_slice(&other.variations);
        self.episodes.extend_from_slice(&other.episodes);
    }

    /// Written with the tensors' CRC-32 in the metadata, checked on load.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let n = self.len();
        let b32 = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        let bu = |v: &[u32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        let data = [
            ("obs", Dtype::F32, vec![n, self.obs_dim], b32(&self.obs)),
            ("actions", Dtype::F32, vec![n, self.act_dim], b32(&self.actions)),
            ("variations", Dtype::U32, vec![n], bu(&self.variations)),
            ("episodes", Dtype::U32, vec![n], bu(&self.episodes)),
        ];
        let views: Vec<(String, TensorView)> = data
            .iter()
            .map(|(k, dt, sh, d)| (k.to_string(), TensorView::new(*dt, sh.clone(), d).expect("shape")))
            .collect();
        let mut crc = crc32fast::Hasher::new();
        data.iter().for_each(|d| crc.update(&d.3));
        let meta: std::collections::HashMap<String, String> =
            [(CRC_KEY.to_string(), format!("{:08x}", crc.finalize()))].into();
        let bytes = safetensors::serialize(views, &Some(meta))
            .map_err(|e| Error::DemoRead { path: path.into(), message: e.to_string() })?;
        gsl_io::write_atomic(path, &bytes).map_err(|error| Error::Write { path: path.into(), error })
    }

    pub fn load(path: &Path) -> Result<DemoSet, Error> {
        let read = |message: String| Error::DemoRead { path: path.into(), message };
        let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
        let st = SafeTensors::deserialize(&bytes).map_err(|e| read(e.to_string()))?;
        let t = |name: &str| st.tensor(name).map_err(|_| read(format!("missing tensor '{name}'")));
        let (obs, act, var, ep) = (t("obs")?, t("actions")?, t("variations")?, t("episodes")?);
        let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| read(e.to_string()))?;
        if let Some(want) = header.metadata().as_ref().and_then(|m| m.get(CRC_KEY)) {
            let mut crc = crc32fast::Hasher::new();
            [&obs, &act, &var, &ep].iter().for_each(|v| crc.update(v.data()));
            let got = format!("{:08x}", crc.finalize());
            if &got != want {
                return Err(read(format!(
                    "checksum {got} does not match the recorded {want}: the file was damaged"
                )));
            }
        }
        let f32s = |v: &TensorView| -> Vec<f32> {
            v.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect()
        };
        let u32s = |v: &TensorView| -> Vec<u32> {
            v.data().chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect()
        };
        if obs.shape().len() != 2
            || act.shape().len() != 2
            || obs.shape()[0] != act.shape()[0]
            || var.shape() != [obs.shape()[0]]
            || ep.shape() != var.shape()
        {
            return Err(read("inconsistent tensor shapes".into()));
        }
        if obs.dtype() != Dtype::F32
            || act.dtype() != Dtype::F32
            || var.dtype() != Dtype::U32
            || ep.dtype() != Dtype::U32
        {
            return Err(read("unexpected tensor dtypes".into()));
        }
        let set = DemoSet {
            obs_dim: obs.shape()[1],
            act_dim: act.shape()[1],
            obs: f32s(&obs),
            actions: f32s(&act),
            variations: u32s(&var),
            episodes: u32s(&ep),
        };
        if set.is_empty() {
            return Err(Error::NoDemos { path: path.into() });
        }
        Ok(set)
    }
}

/// Successful episodes of a policy on one variation until `want` are collected or
/// `max_episodes` tried; `act` maps (env, observation) to an action.
/// `act` is also told whether the step is an episode's first (a scripted policy resets then).
pub fn collect_successes<E: Env>(
    env: &mut E,
    variation: usize,
    want: usize,
    max_episodes: usize,
    seed: u64,
    mut act: impl FnMut(&E, &[f32], bool) -> Vec<f32>,
) -> Result<DemoSet, Error> {
    let mut set = DemoSet { obs_dim: env.obs_dim(), act_dim: env.action_dim(), ..Default::default() };
    let mut got = 0;
    for e in 0..max_episodes {
        if got >= want {
            break;
        }
        let mut obs = env.reset(gsl_seed::derive(seed, "demo-episode", e as u64), variation)?;
        let mut ep = DemoSet { obs_dim: set.obs_dim, act_dim: set.act_dim, ..Default::default() };
        let mut first = true;
        loop {
            let a = act(env, &obs, first);
            first = false;
            ep.obs.extend_from_slice(&obs);
            ep.actions.extend_from_slice(&a);
            ep.variations.push(variation as u32);
            ep.episodes.push(got as u32);
            let s = env.step(&a)?;
            obs = s.obs;
            // An evaluation (or demo) episode ends at its first success.
            if s.info.success || s.terminated || s.truncated {
                if s.info.success {
                    set.extend(&ep);
                    got += 1;
                }
                break;
            }
        }
    }
    Ok(set)
}
