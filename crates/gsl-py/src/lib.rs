//! `gsl._gsl`: the Rust side of the Python package. Thin wrappers over `gsl-env` and
//! `gsl-partition`; the Gymnasium classes are plain Python in `python/gsl/` (a PyO3 class alone
//! fails `isinstance(env, gymnasium.Env)`). Every error from Rust becomes a `ValueError` with
//! the Rust message; stepping runs with the GIL released.

use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::task::AgentKind;
use gsl_env::faucet::{FaucetSuite, SuiteVersion, TaskConfig, TurnFaucet};
use gsl_env::{Env, VecEnv};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The task config from a JSON object of `[task]` keys (Python passes `json.dumps(task)`).
fn task_config(task_json: &str) -> PyResult<TaskConfig> {
    let keys: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(task_json).map_err(|e| value_error(format!("task: {e}")))?;
    TaskConfig::with_overrides(&keys).map_err(|e| value_error(format!("task: {e}")))
}

/// The built-in suite (`suite_version`, else the agent's: `docs/suite-v2.md`), or the objects in
/// a folder (with optional ManiSkill2-style metadata).
fn load_suite(
    suite_size: usize,
    suite_seed: u64,
    objects: Option<&str>,
    objects_meta: Option<&str>,
    suite_version: Option<u32>,
    agent: AgentKind,
) -> PyResult<Arc<FaucetSuite>> {
    let version = match suite_version {
        Some(n) => SuiteVersion::try_from(n).map_err(value_error)?,
        None => agent.default_suite(),
    };
    let suite = match objects {
        Some(dir) => {
            FaucetSuite::from_dir_with(std::path::Path::new(dir), objects_meta.map(std::path::Path::new))
                .map_err(value_error)
        }
        None if objects_meta.is_some() => {
            Err(value_error("objects_meta needs objects (a folder of objects)"))
        }
        None => FaucetSuite::procedural(version, suite_size, suite_seed).map_err(value_error),
    };
    suite.map(Arc::new)
}

fn spec_dict<'py>(py: Python<'py>, task: &TaskConfig, suite: &FaucetSuite) -> PyResult<Bound<'py, PyDict>> {
    let mut spec = task.spec();
    let ids: Vec<String> = suite.variations.iter().map(|v| v.id.clone()).collect();
    spec["variation_ids"] = serde_json::json!(ids);
    let json = py.import("json")?;
    json.call_method1("loads", (spec.to_string(),))?.cast_into::<PyDict>().map_err(PyErr::from)
}

/// One TurnFaucet environment (`gsl.TurnFaucetEnv` wraps it as a `gymnasium.Env`).
#[pyclass(module = "gsl._gsl", unsendable)]
struct FaucetEnv {
    env: TurnFaucet,
    expert: Expert,
}

#[pymethods]
impl FaucetEnv {
    #[new]
    #[pyo3(signature = (task_json = "{}", suite_size = 60, suite_seed = 0, objects = None, objects_meta = None, suite_version = None))]
    fn new(
        task_json: &str,
        suite_size: usize,
        suite_seed: u64,
        objects: Option<&str>,
        objects_meta: Option<&str>,
        suite_version: Option<u32>,
    ) -> PyResult<Self> {
        let task = task_config(task_json)?;
        let suite = load_suite(suite_size, suite_seed, objects, objects_meta, suite_version, task.agent)?;
        Ok(FaucetEnv { env: TurnFaucet::new(suite, task), expert: Expert::default() })
    }

    /// Observation/action spaces, rates and the suite's variation ids, as a dict.
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, &self.env.config, self.env.suite())
    }

    /// Starts episode `episode` of a rollout seeded with `seed` (the episode `gsl env rollout
    /// --seed seed` runs as its `episode`-th) on `variation`; the first observation.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
        episode: u64,
        variation: usize,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let obs = self.env.reset(gsl_seed::rollout_episode(seed, episode), variation).map_err(value_error)?;
        self.expert.reset();
        Ok(PyArray1::from_vec(py, obs))
    }

    /// One control step: (obs, reward, terminated, truncated, success, variation).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f32, bool, bool, bool, usize)> {
        let action = action.as_slice().map_err(value_error)?.to_vec();
        let env = &mut self.env;
        let s = py.detach(|| env.step(&action)).map_err(value_error)?;
        Ok((
            PyArray1::from_vec(py, s.obs),
            s.reward,
            s.terminated,
            s.truncated,
            s.info.success,
            s.info.variation,
        ))
    }

    /// The scene now as an RGB image [size, size, 3] (uint8), from the close-up camera in front
    /// of the faucet ("closeup"), the arm beside it ("scene") or ManiSkill2's render camera
    /// ("overview").
    #[pyo3(signature = (size = 256, camera = "closeup"))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        size: usize,
        camera: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        use gsl_env::render::{faucet_center, faucet_front, Camera};
        if self.env.scene().is_none() {
            return Err(value_error("render() before reset()"));
        }
        if !(16..=2048).contains(&size) {
            return Err(value_error(format!("size = {size} must be between 16 and 2048 pixels")));
        }
        let cam = match camera {
            "closeup" => Camera::closeup(faucet_center(&self.env), faucet_front(&self.env)),
            "scene" => Camera::scene(faucet_center(&self.env)),
            "overview" => Camera::OVERVIEW,
            other => {
                return Err(value_error(format!(
                    "unknown camera '{other}' (valid: closeup, scene, overview)"
                )))
            }
        };
        let frame = gsl_env::render::render(&self.env, &cam, size, size);
        PyArray1::from_vec(py, frame.rgb).reshape([size, size, 3])
    }

    /// The scripted expert's action for the current state (it reads the true geometry: for
    /// demonstrations and baselines, not for a learning agent).
    fn expert_action<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        if self.env.privileged().is_none() {
            return Err(value_error("expert_action() before reset()"));
        }
        Ok(PyArray1::from_vec(py, self.expert.act(&self.env)))
    }

    /// Starts an episode with `Env::reset`'s own seed (what `FaucetVecEnv.episodes` reports).
    fn reset_raw<'py>(
        &mut self,
        py: Python<'py>,
        env_seed: u64,
        variation: usize,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let obs = self.env.reset(env_seed, variation).map_err(value_error)?;
        self.expert.reset();
        Ok(PyArray1::from_vec(py, obs))
    }
}

/// B environments stepped together in Rust, auto-resetting in the same step (Gymnasium's
/// `SAME_STEP` mode); `gsl.TurnFaucetVecEnv` wraps it as a `gymnasium.vector.VectorEnv`.
#[pyclass(module = "gsl._gsl")]
struct FaucetVecEnv {
    envs: VecEnv<TurnFaucet>,
    task: TaskConfig,
    suite: Arc<FaucetSuite>,
}

/// What `FaucetVecEnv.step` returns: obs, rewards, terminated, truncated, final_obs (rows of
/// zeros where no episode ended), ended (which rows of final_obs are real), success, variation.
type VecStepArrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<u64>>,
);

fn rows<'py>(py: Python<'py>, flat: Vec<f32>, b: usize, d: usize) -> PyResult<Bound<'py, PyArray2<f32>>> {
    PyArray1::from_vec(py, flat).reshape([b, d])
}

#[pymethods]
impl FaucetVecEnv {
    #[new]
    #[pyo3(signature = (num_envs, task_json = "{}", suite_size = 60, suite_seed = 0, objects = None, objects_meta = None, variations = None, seed = 0, suite_version = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        task_json: &str,
        suite_size: usize,
        suite_seed: u64,
        objects: Option<&str>,
        objects_meta: Option<&str>,
        variations: Option<Vec<usize>>,
        seed: u64,
        suite_version: Option<u32>,
    ) -> PyResult<Self> {
        if num_envs == 0 || num_envs > 4096 {
            return Err(value_error(format!("num_envs = {num_envs} must be between 1 and 4096")));
        }
        let task = task_config(task_json)?;
        let suite = load_suite(suite_size, suite_seed, objects, objects_meta, suite_version, task.agent)?;
        let variations = variations.unwrap_or_else(|| (0..suite.len()).collect());
        let envs = (0..num_envs).map(|_| TurnFaucet::new(suite.clone(), task.clone())).collect();
        let envs = VecEnv::new(envs, variations, seed).map_err(value_error)?;
        Ok(FaucetVecEnv { envs, task, suite })
    }

    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, &self.task, &self.suite)
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.num_envs()
    }

    /// Fresh episodes everywhere (environment i from stream i of `seed`, when given); [B, obs_dim].
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let envs = &mut self.envs;
        let obs = py.detach(|| match seed {
            Some(s) => envs.reseed(s),
            None => envs.reset(),
        });
        let obs = obs.map_err(value_error)?;
        rows(py, obs, self.envs.num_envs(), self.envs.obs_dim())
    }

    /// (environment seed, variation) of every environment's current episode (`Env::reset`'s
    /// arguments, not a rollout seed).
    fn episodes(&self) -> Vec<(u64, usize)> {
        self.envs.episodes()
    }

    /// Steps through every [B, action_dim] slice of `actions` ([T, B, action_dim]) without
    /// returning to Python; the environment steps per second (the Rust figure that `python -m
    /// gsl.bench` sets Python's stepping against).
    fn step_many(&mut self, py: Python<'_>, actions: numpy::PyReadonlyArray3<'_, f32>) -> PyResult<f64> {
        let shape = actions.shape().to_vec();
        if shape[1..] != [self.envs.num_envs(), self.envs.action_dim()] {
            return Err(value_error(format!(
                "actions have shape {shape:?}, expected [T, {}, {}]",
                self.envs.num_envs(),
                self.envs.action_dim()
            )));
        }
        let flat = actions.as_slice().map_err(value_error)?.to_vec();
        let envs = &mut self.envs;
        let per = shape[1] * shape[2];
        py.detach(|| {
            let t = std::time::Instant::now();
            for chunk in flat.chunks(per) {
                envs.step(chunk)?;
            }
            Ok::<f64, gsl_env::EnvError>((shape[0] * shape[1]) as f64 / t.elapsed().as_secs_f64())
        })
        .map_err(value_error)
    }

    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<VecStepArrays<'py>> {
        let (b, d) = (self.envs.num_envs(), self.envs.obs_dim());
        let shape = actions.shape();
        if shape != [b, self.envs.action_dim()] {
            return Err(value_error(format!(
                "actions have shape {shape:?}, expected [{b}, {}]",
                self.envs.action_dim()
            )));
        }
        let actions = actions.as_slice().map_err(value_error)?.to_vec();
        let envs = &mut self.envs;
        let s = py.detach(|| envs.step(&actions)).map_err(value_error)?;
        let ended: Vec<bool> = s.final_obs.iter().map(Option::is_some).collect();
        let mut final_obs = vec![0.0f32; b * d];
        for (i, f) in s.final_obs.iter().enumerate() {
            if let Some(f) = f {
                final_obs[i * d..(i + 1) * d].copy_from_slice(f);
            }
        }
        Ok((
            rows(py, s.obs, b, d)?,
            PyArray1::from_vec(py, s.rewards),
            PyArray1::from_vec(py, s.terminated),
            PyArray1::from_vec(py, s.truncated),
            rows(py, final_obs, b, d)?,
            PyArray1::from_vec(py, ended),
            PyArray1::from_vec(py, s.infos.iter().map(|i| i.success).collect()),
            PyArray1::from_vec(py, s.infos.iter().map(|i| i.variation as u64).collect()),
        ))
    }
}

/// `gsl.partition`'s core: labels, centroids, cost and the PCA's explained variance of
/// `features` ([n, d] float64), by the same code as `gsl partition`.
#[pyfunction]
#[pyo3(signature = (features, k, method = "balanced-greedy", pca = Some(2), normalize = true, seed = 0, n_init = 10))]
#[allow(clippy::too_many_arguments)]
fn partition<'py>(
    py: Python<'py>,
    features: PyReadonlyArray2<'py, f64>,
    k: usize,
    method: &str,
    pca: Option<usize>,
    normalize: bool,
    seed: u64,
    n_init: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let method: gsl_partition::Method = method.parse().map_err(value_error)?;
    let (n, d) = (features.shape()[0], features.shape()[1]);
    let data = features.as_array().iter().copied().collect();
    let points = gsl_partition::Points::new(n, d, data).map_err(value_error)?;
    let cfg = gsl_partition::PartitionConfig { method, k, seed, normalize, pca_dims: pca, n_init };
    let out = py.detach(|| gsl_partition::partition(&points, &cfg)).map_err(value_error)?;
    let p = out.partition;
    let dict = PyDict::new(py);
    dict.set_item("labels", PyArray1::from_vec(py, p.labels.iter().map(|&l| l as u64).collect()))?;
    dict.set_item("groups", p.groups())?;
    dict.set_item("sizes", p.sizes())?;
    let c: Vec<f64> = p.centroids.iter().flatten().copied().collect();
    let cd = p.centroids.first().map_or(0, Vec::len);
    dict.set_item("centroids", PyArray1::from_vec(py, c).reshape([p.centroids.len(), cd])?)?;
    dict.set_item("cost", p.cost)?;
    dict.set_item("explained_variance_ratio", out.explained_variance_ratio)?;
    Ok(dict)
}

/// `gsl.features`' core: (ids, [n, d] float64 features) of the built-in suite or a folder's
/// objects, computed as `gsl features` computes them (the same numbers it writes to its .npy).
#[pyfunction]
#[pyo3(signature = (objects = None, objects_meta = None, suite_size = 60, suite_seed = 0, encoder = "pointnet2", weights = None, points = 10_000, seed = 0, suite_version = None))]
#[allow(clippy::too_many_arguments)]
fn features<'py>(
    py: Python<'py>,
    objects: Option<&str>,
    objects_meta: Option<&str>,
    suite_size: usize,
    suite_seed: u64,
    encoder: &str,
    weights: Option<&str>,
    points: usize,
    seed: u64,
    suite_version: Option<u32>,
) -> PyResult<(Vec<String>, Bound<'py, PyArray2<f64>>)> {
    let encoder: gsl_features::Encoder = encoder.parse().map_err(value_error)?;
    // As `gsl features`: a suite (built-in, or a folder read through its metadata) is sampled
    // from its simulated objects; a plain folder may also hold meshes and point clouds.
    let items = match (objects, objects_meta) {
        (Some(dir), None) => {
            gsl_features::objects_in(std::path::Path::new(dir)).map_err(|e| value_error(format!("{e:#}")))?
        }
        // The Panda's suite, as `gsl features --suite faucet`.
        _ => gsl_features::suite_objects(&*load_suite(
            suite_size,
            suite_seed,
            objects,
            objects_meta,
            suite_version,
            AgentKind::Panda,
        )?),
    };
    let weights = weights.map(std::path::PathBuf::from);
    let feats = py
        .detach(|| gsl_features::compute(&items, encoder, weights.as_deref(), points, seed))
        .map_err(|e| value_error(format!("{e:#}")))?;
    let (n, d) = (feats.len(), feats.first().map_or(0, Vec::len));
    let flat: Vec<f64> = feats.iter().flatten().map(|&v| f64::from(v)).collect();
    let ids = items.into_iter().map(|(id, _)| id).collect();
    Ok((ids, PyArray1::from_vec(py, flat).reshape([n, d])?))
}

#[pymodule]
fn _gsl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<FaucetEnv>()?;
    m.add_class::<FaucetVecEnv>()?;
    m.add_function(wrap_pyfunction!(partition, m)?)?;
    m.add_function(wrap_pyfunction!(features, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
