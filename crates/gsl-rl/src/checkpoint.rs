//! PPO checkpoints: weights, optimiser state and observation statistics in safetensors, the
//! run's bookkeeping (config, sizes, counters) as JSON in the safetensors metadata, so one
//! file written to a temporary name and renamed is the whole checkpoint: a kill at any moment
//! leaves the old or the new one. `checkpoint.json` beside it is a readable copy of the
//! bookkeeping, written after; loading never depends on it.

use crate::agent::Agent;
use crate::error::Error;
use crate::normalizer::RunningNorm;
use crate::ppo::{Ppo, PpoConfig};
use gsl_nn::Adam;
use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

pub const TENSORS_FILE: &str = "checkpoint.safetensors";
/// The checkpoint before the newest one, kept so a damaged newest file is not the end.
pub const PREVIOUS_FILE: &str = "checkpoint.prev.safetensors";
pub const SIDECAR_FILE: &str = "checkpoint.json";
const FORMAT: &str = "gsl-ppo-3";
/// The format before the checksum covered the bookkeeping too: read with its tensors-only check.
const FORMAT_TENSORS_ONLY_CRC: &str = "gsl-ppo-2";

/// What the JSON sidecar holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    pub format: String,
    pub config: PpoConfig,
    pub obs_dim: usize,
    pub act_dim: usize,
    pub action_bound: f32,
    pub seed: u64,
    pub update: u64,
    pub global_step: u64,
    pub adam_t: u64,
    /// Free-form description of the task the policy was trained on (env name, variations).
    pub task: serde_json::Value,
    /// CRC-32 (hex) of the tensors' bytes in file order followed by this record's own JSON
    /// with `checksum` null (`checkpoint_crc`): every value a resume reads, the learning rate
    /// as much as the weights. Required on load (`gsl-ppo-2` files: the tensors only).
    #[serde(default)]
    pub checksum: Option<String>,
}

/// CRC-32 of tensors' data, in the order given.
fn tensors_crc<'a>(data: impl IntoIterator<Item = &'a [u8]>) -> String {
    let mut h = crc32fast::Hasher::new();
    for d in data {
        h.update(d);
    }
    format!("{:08x}", h.finalize())
}

/// The checksum a `gsl-ppo-3` checkpoint records: its tensors' bytes, then its sidecar with no
/// checksum as JSON. Serialising the parsed sidecar gives the same text back, so any changed
/// value (a bit flipped in the header's learning rate) changes the CRC.
fn checkpoint_crc<'a>(data: impl IntoIterator<Item = &'a [u8]>, sidecar: &Sidecar) -> String {
    let unsummed = Sidecar { checksum: None, ..sidecar.clone() };
    let json = serde_json::to_string(&unsummed).expect("serialisable");
    let mut h = crc32fast::Hasher::new();
    for d in data {
        h.update(d);
    }
    h.update(json.as_bytes());
    format!("{:08x}", h.finalize())
}

/// Whether `dir` holds a checkpoint to resume from (the newest, or the one before it).
pub fn has_checkpoint(dir: &Path) -> bool {
    dir.join(TENSORS_FILE).exists() || dir.join(PREVIOUS_FILE).exists()
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    gsl_io::write_atomic(path, bytes).map_err(|error| Error::Write { path: path.to_owned(), error })
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}
fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl Ppo {
    /// Writes `dir/checkpoint.safetensors` and `dir/checkpoint.json`.
    pub fn save(&self, dir: &Path, task: serde_json::Value) -> Result<(), Error> {
        std::fs::create_dir_all(dir).map_err(|error| Error::Write { path: dir.to_owned(), error })?;
        let n = &self.agent.obs_norm;
        let tensors: Vec<(&str, Dtype, Vec<usize>, Vec<u8>)> = vec![
            ("params", Dtype::F32, vec![self.agent.params.len()], f32_bytes(&self.agent.params)),
            ("adam.m", Dtype::F32, vec![self.adam.m.len()], f32_bytes(&self.adam.m)),
            ("adam.v", Dtype::F32, vec![self.adam.v.len()], f32_bytes(&self.adam.v)),
            ("obs_norm.mean", Dtype::F64, vec![n.dim()], f64_bytes(&n.mean)),
            ("obs_norm.var", Dtype::F64, vec![n.dim()], f64_bytes(&n.var)),
            ("obs_norm.count", Dtype::F64, vec![1], f64_bytes(&[n.count])),
        ];
        let views: Vec<(String, TensorView)> = tensors
            .iter()
            .map(|(name, dt, shape, data)| {
                (name.to_string(), TensorView::new(*dt, shape.clone(), data).expect("sizes match"))
            })
            .collect();
        let sidecar = Sidecar {
            format: FORMAT.into(),
            config: self.cfg.clone(),
            obs_dim: self.agent.obs_dim(),
            act_dim: self.agent.act_dim(),
            action_bound: self.agent.action_bound,
            seed: self.seed,
            update: self.update,
            global_step: self.global_step,
            adam_t: self.adam.t,
            task,
            checksum: None,
        };
        let sidecar = Sidecar {
            checksum: Some(checkpoint_crc(tensors.iter().map(|t| t.3.as_slice()), &sidecar)),
            ..sidecar
        };
        let json = serde_json::to_string_pretty(&sidecar).expect("serialisable");
        // One metadata entry: safetensors writes its metadata map in hash order, so two keys would
        // make the bytes of identical checkpoints differ from process to process.
        let meta: HashMap<String, String> = [("gsl".to_string(), json.clone())].into();
        let path = dir.join(TENSORS_FILE);
        let bytes = safetensors::serialize(views, &Some(meta))
            .map_err(|e| Error::Corrupt { path: path.clone(), message: e.to_string() })?;
        // The newest is copied to the previous one (a copy, not a second name: damage to one
        // must not reach the other), then replaced: a kill at any point leaves whole files.
        if path.exists() {
            let err = |error| Error::Write { path: dir.join(PREVIOUS_FILE), error };
            let copy = dir.join(format!(".{PREVIOUS_FILE}.{}.tmp", std::process::id()));
            std::fs::copy(&path, &copy).map_err(err)?;
            std::fs::rename(&copy, dir.join(PREVIOUS_FILE)).map_err(err)?;
        }
        write_atomic(&path, &bytes)?;
        write_atomic(&dir.join(SIDECAR_FILE), json.as_bytes())
    }

    /// Reads the newest checkpoint in `dir` (written by [`Ppo::save`]), checking every
    /// tensor's presence, shape and checksum.
    pub fn load(dir: &Path) -> Result<(Ppo, Sidecar), Error> {
        Ppo::load_file(&dir.join(TENSORS_FILE), dir)
    }

    /// What a resume loads: the newest checkpoint, or, when it is missing or damaged, the one
    /// before it; the newest's error comes back beside the previous one's contents.
    pub fn load_resumable(dir: &Path) -> Result<(Ppo, Sidecar, Option<Error>), Error> {
        match Ppo::load(dir) {
            Ok((p, s)) => Ok((p, s, None)),
            Err(newest) => {
                let prev = dir.join(PREVIOUS_FILE);
                if !prev.exists() {
                    return Err(newest);
                }
                let (p, s) = Ppo::load_file(&prev, dir)?;
                Ok((p, s, Some(newest)))
            }
        }
    }

    fn load_file(path: &Path, dir: &Path) -> Result<(Ppo, Sidecar), Error> {
        let path = path.to_path_buf();
        let sc_path = path.clone();
        let corrupt = |message: String| Error::Corrupt { path: path.clone(), message };
        let bytes = std::fs::read(&path).map_err(|error| Error::Missing { path: path.clone(), error })?;
        let st = SafeTensors::deserialize(&bytes).map_err(|e| corrupt(e.to_string()))?;
        let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| corrupt(e.to_string()))?;
        let meta = header.metadata().clone().unwrap_or_default();
        let tag = meta.get("gsl").cloned().unwrap_or_default();
        let sc: Sidecar = match serde_json::from_str::<Sidecar>(&tag) {
            Ok(sc) if sc.format == FORMAT || sc.format == FORMAT_TENSORS_ONLY_CRC => sc,
            // gsl-ppo-1 kept the bookkeeping in the sidecar only, the update number in the tensors.
            _ if tag.starts_with("gsl-ppo-1 update ") => {
                let sc_path = dir.join(SIDECAR_FILE);
                let text = std::fs::read_to_string(&sc_path)
                    .map_err(|error| Error::Missing { path: sc_path.clone(), error })?;
                let sc: Sidecar = serde_json::from_str(&text)
                    .map_err(|e| Error::Corrupt { path: sc_path.clone(), message: e.to_string() })?;
                if tag != format!("gsl-ppo-1 update {}", sc.update) {
                    return Err(corrupt(format!("tensors ({tag}) and {} disagree", sc_path.display())));
                }
                sc
            }
            _ => return Err(corrupt(format!("not a {FORMAT} checkpoint (no gsl metadata)"))),
        };
        let mut ppo = Ppo::new(sc.config.clone(), sc.obs_dim, sc.act_dim, sc.action_bound, sc.seed)
            .map_err(|e| Error::Corrupt { path: sc_path.clone(), message: e.to_string() })?;
        let get = |name: &str, dtype: Dtype, shape: Vec<usize>| -> Result<Vec<u8>, Error> {
            let t = st.tensor(name).map_err(|_| corrupt(format!("missing tensor '{name}'")))?;
            if t.dtype() != dtype {
                return Err(corrupt(format!("tensor '{name}' is {:?}, expected {dtype:?}", t.dtype())));
            }
            if t.shape() != shape.as_slice() {
                return Err(Error::Shape {
                    path: path.clone(),
                    name: name.into(),
                    got: t.shape().to_vec(),
                    expected: shape,
                });
            }
            Ok(t.data().to_vec())
        };
        let f32s = |b: Vec<u8>| -> Vec<f32> {
            b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect()
        };
        let f64s = |b: Vec<u8>| -> Vec<f64> {
            b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
        };
        let Some(want) = &sc.checksum else {
            return Err(corrupt("records no checksum: damaged, or written by hand".into()));
        };
        let names = ["params", "adam.m", "adam.v", "obs_norm.mean", "obs_norm.var", "obs_norm.count"];
        let views = names
            .iter()
            .map(|n| st.tensor(n).map_err(|_| corrupt(format!("missing tensor '{n}'"))))
            .collect::<Result<Vec<_>, _>>()?;
        let data = views.iter().map(|v| v.data());
        let got = if sc.format == FORMAT { checkpoint_crc(data, &sc) } else { tensors_crc(data) };
        if &got != want {
            return Err(corrupt(format!(
                "checksum {got} does not match the recorded {want}: the file was damaged"
            )));
        }
        let np = ppo.agent.params.len();
        let d = sc.obs_dim;
        ppo.agent.params = f32s(get("params", Dtype::F32, vec![np])?);
        ppo.adam = Adam {
            m: f32s(get("adam.m", Dtype::F32, vec![np])?),
            v: f32s(get("adam.v", Dtype::F32, vec![np])?),
            t: sc.adam_t,
            ..Adam::new(0)
        };
        ppo.agent.obs_norm = RunningNorm {
            mean: f64s(get("obs_norm.mean", Dtype::F64, vec![d])?),
            var: f64s(get("obs_norm.var", Dtype::F64, vec![d])?),
            count: f64s(get("obs_norm.count", Dtype::F64, vec![1])?)[0],
            clip: sc.config.obs_clip,
        };
        if ppo.agent.params.iter().any(|p| !p.is_finite()) {
            return Err(corrupt("parameters contain NaN or infinity".into()));
        }
        ppo.update = sc.update;
        ppo.global_step = sc.global_step;
        Ok((ppo, sc))
    }

    /// Checks that a loaded checkpoint was made by `cfg` and `seed`, the run's own: a resume
    /// trains on with the run's config, and the checkpoint's copy of it must agree (the first
    /// key that differs is named). Without this a checkpoint from another config would resume
    /// silently under its own learning rate, clip or sizes.
    pub fn check_made_by(&self, dir: &Path, cfg: &PpoConfig, seed: u64) -> Result<(), Error> {
        let mismatch = |key: String, checkpoint: String, config: String| Error::NotMadeBy {
            path: dir.to_owned(),
            key,
            checkpoint,
            config,
        };
        if self.seed != seed {
            return Err(mismatch("seed".into(), self.seed.to_string(), seed.to_string()));
        }
        if self.cfg == *cfg {
            return Ok(());
        }
        // Through JSON text, so an f32 shows as written (0.0003), not widened to f64.
        let as_map = |c: &PpoConfig| match serde_json::to_string(c)
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t))
        {
            Ok(serde_json::Value::Object(m)) => m,
            _ => serde_json::Map::new(),
        };
        let (mine, theirs) = (as_map(&self.cfg), as_map(cfg));
        let (key, a, b) = mine
            .iter()
            .find(|(k, v)| theirs.get(*k) != Some(*v))
            .map(|(k, v)| {
                (k.clone(), v.to_string(), theirs.get(k).map_or("nothing".into(), |v| v.to_string()))
            })
            .unwrap_or_else(|| ("[ppo]".into(), format!("{:?}", self.cfg), format!("{cfg:?}")));
        Err(mismatch(key, a, b))
    }

    /// Errors unless this policy fits an environment of these sizes.
    pub fn check_dims(&self, dir: &Path, obs_dim: usize, act_dim: usize) -> Result<(), Error> {
        let (o, a) = (self.agent.obs_dim(), self.agent.act_dim());
        if (o, a) != (obs_dim, act_dim) {
            return Err(Error::Dims {
                path: dir.to_owned(),
                ckpt_obs: o,
                ckpt_act: a,
                env_obs: obs_dim,
                env_act: act_dim,
            });
        }
        Ok(())
    }
}

/// Loads just the agent (for evaluation).
pub fn load_agent(dir: &Path) -> Result<(Agent, Sidecar), Error> {
    let (ppo, sc) = Ppo::load(dir)?;
    Ok((ppo.agent, sc))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn saved() -> (tempfile::TempDir, std::path::PathBuf, Vec<u8>) {
        let dir = tempfile::tempdir().unwrap();
        let ppo = Ppo::new(PpoConfig { hidden: vec![8], ..PpoConfig::default() }, 3, 2, 1.0, 7).unwrap();
        ppo.save(dir.path(), serde_json::json!({"env": "test"})).unwrap();
        let path = dir.path().join(TENSORS_FILE);
        let bytes = std::fs::read(&path).unwrap();
        (dir, path, bytes)
    }

    fn error_of(dir: &Path) -> String {
        Ppo::load(dir).err().expect("refused").to_string()
    }

    #[test]
    fn one_flipped_bit_in_the_header_s_learning_rate_is_caught() {
        let (dir, path, bytes) = saved();
        assert!(Ppo::load(dir.path()).is_ok());
        // "learning_rate": 0.0003 -> 0.0007 by one bit ('3' 0x33 -> '7' 0x37): still valid JSON.
        let needle = br#"learning_rate\": 0.0003"#;
        let at = find(&bytes, needle).expect("the rate in the header") + needle.len() - 1;
        let mut edited = bytes.clone();
        edited[at] ^= 0x04;
        std::fs::write(&path, &edited).unwrap();
        let e = error_of(dir.path());
        assert!(e.contains("checksum") && e.contains("damaged"), "{e}");
    }

    #[test]
    fn a_checkpoint_without_its_checksum_is_refused() {
        let (dir, path, bytes) = saved();
        let key = br#"\"checksum\": "#;
        let at = find(&bytes, key).expect("a checksum") + key.len();
        // `\"xxxxxxxx\"` (12 bytes) becomes `null` and spaces: the header keeps its length.
        let mut edited = bytes.clone();
        edited.splice(at..at + 12, b"null        ".iter().copied());
        std::fs::write(&path, &edited).unwrap();
        let e = error_of(dir.path());
        assert!(e.contains("no checksum"), "{e}");
    }

    #[test]
    fn a_resume_names_the_first_setting_its_checkpoint_disagrees_with() {
        let (dir, _, _) = saved();
        let (ppo, _) = Ppo::load(dir.path()).unwrap();
        let made = PpoConfig { hidden: vec![8], ..PpoConfig::default() };
        ppo.check_made_by(dir.path(), &made, 7).unwrap();
        let other = PpoConfig { learning_rate: 1e-3, ..made.clone() };
        match ppo.check_made_by(dir.path(), &other, 7) {
            Err(Error::NotMadeBy { key, checkpoint, config, .. }) => {
                assert_eq!(
                    (key.as_str(), checkpoint.as_str(), config.as_str()),
                    ("learning_rate", "0.0003", "0.001")
                )
            }
            other => panic!("not refused by key: {other:?}"),
        }
        let e = ppo.check_made_by(dir.path(), &made, 8).unwrap_err().to_string();
        assert!(e.contains("seed = 7") && e.contains("seed = 8"), "{e}");
    }

    fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
        hay.windows(needle.len()).position(|w| w == needle)
    }
}
