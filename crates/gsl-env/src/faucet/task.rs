//! TurnFaucet: turn the target handle of a faucet past 90% of its range, as ManiSkill2's
//! TurnFaucet-v0 poses it (a Panda arm, its 40-float state observation, its episode and dense
//! reward), or with a floating fingertip and privileged observations as a cheap variant.

use super::error::{SuiteError, TaskError};
use super::generator::{self, FaucetInfo, SuiteVersion};
use super::sim::{EffectorParams, ObjectPlan, Scene};
use super::spec::ArticulatedObject;
use crate::env::{check_action, Env, EnvError, Step, StepInfo};
use crate::panda::{self, ArmColliders, Controller};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Where to push a handle: a point on it, far from the axis, in the child body's frame.
#[derive(Debug, Clone, Copy)]
pub struct HandleGeometry {
    pub joint: usize,
    pub grasp_in_child: Vector,
    /// Distance of the grasp point from the axis.
    pub lever_arm: f32,
}

/// One variation: an object, its simulation plan and its handles.
#[derive(Clone)]
pub struct Variation {
    pub id: String,
    /// Generator record; `None` for objects loaded from a user's folder.
    pub info: Option<FaucetInfo>,
    pub object: Arc<ArticulatedObject>,
    pub plan: Arc<ObjectPlan>,
    pub handles: Vec<HandleGeometry>,
    /// Where a loaded object came from and how it was sized; `None` for the built-in suite.
    pub source: Option<ObjectSource>,
}

/// How an object loaded from a folder was sized and placed, and what the loader found.
#[derive(Debug, Clone, Serialize)]
pub struct ObjectSource {
    pub folder: std::path::PathBuf,
    pub report: super::urdf::LoadReport,
    /// Factor applied to the file's coordinates.
    pub scale: f32,
    /// "metadata", "0.3 m rule" (ManiSkill2's: the largest side of the bounding box becomes
    /// 0.3 m) or "gsl export" (already in metres and placed).
    pub scale_from: String,
    /// How far the object was raised (m): its bottom 1 cm above the ground, or the metadata's
    /// offset plus 1 cm, as ManiSkill2.
    pub lift: f32,
}

/// ManiSkill2's size for a loaded faucet: the largest side of its bounding box (m).
pub const LOADED_SIZE: f32 = 0.3;
/// ManiSkill2's clearance under a loaded faucet (m).
pub const GROUND_CLEARANCE: f32 = 0.01;

impl Variation {
    pub fn new(
        id: String,
        info: Option<FaucetInfo>,
        object: ArticulatedObject,
    ) -> Result<Variation, SuiteError> {
        let plan = ObjectPlan::new(&object).map_err(|error| SuiteError::Object { id: id.clone(), error })?;
        if plan.switches.is_empty() {
            return Err(SuiteError::NoSwitch { id });
        }
        let handles = plan.switches.iter().map(|&j| handle_geometry(&plan, j)).collect();
        Ok(Variation { id, info, object: Arc::new(object), plan: Arc::new(plan), handles, source: None })
    }
}

fn handle_geometry(plan: &ObjectPlan, joint: usize) -> HandleGeometry {
    let jp = &plan.joints[joint];
    let mesh = &plan.bodies[jp.child_body].mesh;
    let axis = jp.frame_in_child.rotation * Vector::X;
    let anchor = jp.frame_in_child.translation;
    let (mut best, mut best_r, mut axial_sum) = (Vector::ZERO, -1.0f32, 0.0f32);
    for &v in &mesh.vertices {
        let rel = Vector::from(v) - anchor;
        let axial = rel.dot(axis);
        axial_sum += axial;
        let radial = rel - axis * axial;
        if radial.length() > best_r {
            best_r = radial.length();
            best = radial;
        }
    }
    let axial_mid = if mesh.vertices.is_empty() { 0.0 } else { axial_sum / mesh.vertices.len() as f32 };
    HandleGeometry {
        joint,
        grasp_in_child: anchor + axis * axial_mid + best * 0.85,
        lever_arm: best_r * 0.85,
    }
}

/// The set of variations an environment can be reset to.
#[derive(Clone)]
pub struct FaucetSuite {
    pub variations: Vec<Variation>,
}

impl FaucetSuite {
    /// The version-1 procedural suite (`count` faucets from `seed`; the default is 60 from
    /// seed 0).
    pub fn builtin(count: usize, seed: u64) -> Result<FaucetSuite, SuiteError> {
        FaucetSuite::procedural(SuiteVersion::V1, count, seed)
    }

    /// The procedural suite of this version (`docs/suite-v2.md`).
    pub fn procedural(version: SuiteVersion, count: usize, seed: u64) -> Result<FaucetSuite, SuiteError> {
        if count == 0 || count > generator::MAX_SUITE_SIZE {
            return Err(SuiteError::Size { count, max: generator::MAX_SUITE_SIZE });
        }
        if version == SuiteVersion::V2 && (seed != generator::V2_SEED || count > generator::V2_COUNT) {
            return Err(SuiteError::NotCurated {
                seed,
                count,
                curated_seed: generator::V2_SEED,
                curated_count: generator::V2_COUNT,
            });
        }
        let variations = (0..count)
            .map(|i| {
                let (info, generated) = match version {
                    SuiteVersion::V1 => generator::generate(i, count, seed),
                    SuiteVersion::V2 => generator::generate_v2(i),
                };
                // Run on exactly what `gsl env export` writes, through the same loader.
                let obj = super::urdf::through_files(&generated)?;
                Variation::new(info.id.clone(), Some(info), obj)
            })
            .collect::<Result<_, _>>()?;
        Ok(FaucetSuite { variations })
    }
    /// Every object folder under `dir` (sorted by name), each in the URDF layout.
    pub fn from_dir(dir: &std::path::Path) -> Result<FaucetSuite, SuiteError> {
        FaucetSuite::from_dir_with(dir, None)
    }

    /// The objects under `dir`; with `meta_file` (ManiSkill2's `info_*_train.json` format),
    /// exactly the objects it lists, with its scales, offsets and semantics. Objects are sized
    /// and placed as ManiSkill2 does (see [`ObjectSource`]).
    pub fn from_dir_with(
        dir: &std::path::Path,
        meta_file: Option<&std::path::Path>,
    ) -> Result<FaucetSuite, SuiteError> {
        use super::urdf::{self, ObjectMeta};
        let folder =
            |path: &std::path::Path, message: String| SuiteError::Folder { path: path.to_owned(), message };
        let meta: Option<BTreeMap<String, ObjectMeta>> = match meta_file {
            None => None,
            Some(f) => {
                // ManiSkill2's info_faucet_train.json is 32 KB.
                let text = gsl_io::read_text_capped(f, 64 << 20).map_err(|e| folder(f, e.to_string()))?;
                Some(serde_json::from_str(&text).map_err(|e| {
                    folder(f, format!("not a metadata file ({{\"<object id>\": {{\"scale\": .., \"offset\": [..], \"semantics\": [..]}}}}): {e}"))
                })?)
            }
        };
        let folders: Vec<std::path::PathBuf> = match &meta {
            Some(m) => {
                // An object id names a folder directly under `dir`: never a path that leaves it.
                let one_name = |id: &str| {
                    let mut parts = std::path::Path::new(id).components();
                    matches!((parts.next(), parts.next()), (Some(std::path::Component::Normal(_)), None))
                        && !id.contains('/')
                        && !id.contains('\\')
                };
                if let Some(bad) = m.keys().find(|id| !one_name(id)) {
                    return Err(folder(
                        meta_file.expect("meta"),
                        format!("object id {bad:?} is not a folder name under {} (no '/', '..' or absolute paths)", dir.display()),
                    ));
                }
                let missing: Vec<&str> = m
                    .keys()
                    .filter(|id| urdf::urdf_path(&dir.join(id)).is_none())
                    .map(String::as_str)
                    .collect();
                if !missing.is_empty() {
                    return Err(folder(
                        dir,
                        format!(
                            "{} of the {} objects in {} have no folder with a {} or {} here: {}",
                            missing.len(),
                            m.len(),
                            meta_file.expect("meta").display(),
                            urdf::CVX_URDF_FILE,
                            urdf::URDF_FILE,
                            missing.join(", ")
                        ),
                    ));
                }
                m.keys().map(|id| dir.join(id)).collect()
            }
            None => {
                let entries = std::fs::read_dir(dir).map_err(|e| folder(dir, format!("cannot read: {e}")))?;
                let mut f: Vec<std::path::PathBuf> = entries
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| urdf::urdf_path(p).is_some())
                    .collect();
                f.sort();
                f
            }
        };
        if folders.is_empty() {
            return Err(folder(
                dir,
                format!("no object folders (each needs a {} or {})", urdf::CVX_URDF_FILE, urdf::URDF_FILE),
            ));
        }
        let variations = folders
            .iter()
            .map(|f| {
                let id = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let m = meta.as_ref().and_then(|m| m.get(&id));
                let (mut obj, report) = urdf::load_with(f, m)?;
                // `gsl env export` writes about 2 KB; anything unreadable is no info.
                let info: Option<FaucetInfo> = gsl_io::read_text_capped(&f.join("info.json"), 1 << 20)
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok());
                let (scale, scale_from) = match (m.and_then(|m| m.scale), &info) {
                    (Some(s), _) => (s, "metadata"),
                    (None, Some(_)) => (1.0, "gsl export"),
                    (None, None) => {
                        let extent = super::generator::rest_extent(&obj);
                        if !(extent.is_finite() && extent > 0.0) {
                            return Err(folder(f, format!("the object has no extent to scale ({extent} m)")));
                        }
                        (LOADED_SIZE / extent, "0.3 m rule")
                    }
                };
                if !(scale.is_finite() && scale > 0.0) {
                    return Err(folder(f, format!("scale {scale} must be a positive number")));
                }
                let mut lift = 0.0;
                if scale_from != "gsl export" {
                    obj.scale_geometry(scale);
                    lift = match m.and_then(|m| m.offset) {
                        Some(o) => o[2] + GROUND_CLEARANCE,
                        None => -super::bounds(&obj).0.z + GROUND_CLEARANCE,
                    };
                    obj.translate([0.0, 0.0, lift]);
                }
                let mut v = Variation::new(id, info, obj)?;
                v.source = Some(ObjectSource {
                    folder: f.clone(),
                    report,
                    scale,
                    scale_from: scale_from.into(),
                    lift,
                });
                Ok(v)
            })
            .collect::<Result<_, SuiteError>>()?;
        Ok(FaucetSuite { variations })
    }

    pub fn len(&self) -> usize {
        self.variations.len()
    }
    pub fn is_empty(&self) -> bool {
        self.variations.is_empty()
    }
    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.variations.iter().position(|v| v.id == id)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RewardMode {
    /// ManiSkill's dense TurnFaucet reward divided by 10 (so success gives 1).
    #[default]
    Dense,
    /// 1 on success, else 0.
    Sparse,
}

/// What turns the faucet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum AgentKind {
    /// ManiSkill2's Franka Panda, base at (−0.56, 0, 0).
    #[default]
    Panda,
    /// A floating ball of 1 cm radius (no arm, no reach limits): the cheap, easy variant.
    Fingertip,
}

impl AgentKind {
    pub const ALL: [AgentKind; 2] = [AgentKind::Panda, AgentKind::Fingertip];
    pub fn name(self) -> &'static str {
        match self {
            AgentKind::Panda => "panda",
            AgentKind::Fingertip => "fingertip",
        }
    }
    /// The procedural suite this agent gets unless one is named (`docs/suite-v2.md`): version
    /// 2 is curated by the Panda's expert; the fingertip keeps version 1, its figures' suite.
    pub fn default_suite(self) -> SuiteVersion {
        match self {
            AgentKind::Panda => SuiteVersion::V2,
            AgentKind::Fingertip => SuiteVersion::V1,
        }
    }
}

/// What the policy sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ObsMode {
    /// ManiSkill2's state observation: the agent's own state, the target joint's axis, the
    /// target link's centre of mass at the start, the angle to go. No handle geometry.
    #[default]
    Maniskill,
    /// Also the point the scripted expert pushes at and a point on the joint axis.
    Privileged,
}

impl ObsMode {
    pub const ALL: [ObsMode; 2] = [ObsMode::Maniskill, ObsMode::Privileged];
    pub fn name(self) -> &'static str {
        match self {
            ObsMode::Maniskill => "maniskill",
            ObsMode::Privileged => "privileged",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskConfig {
    pub agent: AgentKind,
    pub obs: ObsMode,
    pub controller: Controller,
    pub max_steps: usize,
    pub control_hz: f32,
    /// Physics steps per control step (ManiSkill2: 25, i.e. 500 Hz).
    pub substeps: usize,
    /// rapier's solver iterations per physics step (`num_solver_iterations`; each one a
    /// substep that rebuilds the arm's mass matrix). 4, rapier's default, unless a config says
    /// otherwise: 1 runs the Panda about 2.5 times faster, and what it changes in the task is
    /// measured in docs/benchmarks.md.
    pub solver_iterations: usize,
    /// Projected Gauss-Seidel iterations inside each solver iteration
    /// (`num_internal_pgs_iterations`; rapier's default 1). They refine the contact and joint
    /// impulses without rebuilding the mass matrix: the cheaper way to spend solver effort.
    pub pgs_iterations: usize,
    pub reward: RewardMode,
    /// Fingertip only: largest displacement of the effector's target per step, metres.
    pub action_scale: f32,
    pub xy_noise: f32,
    pub yaw_noise: f32,
    /// Yaw of every object before the episode's noise: the generator's faucets face −y, and
    /// the Panda stands at −x, so its task turns them by −π/2 to face it.
    pub object_yaw: f32,
    /// Fingertip only: effector start, and the half-width of its uniform noise.
    pub effector_start: [f32; 3],
    pub effector_noise: f32,
    /// Panda only: standard deviation of the arm joints' noise around the rest pose, rad.
    pub qpos_noise: f32,
    /// Panda only: which links collide ("all" as ManiSkill2, or "wrist": links 5–7, hand, fingers).
    pub arm_colliders: ArmCollidersConfig,
    /// Fraction of the joint range the target angle lies at.
    pub target_fraction: f32,
    /// End the episode when the handle reaches the target. Off by default, as ManiSkill2-Learn
    /// trains TurnFaucet (`ignore_dones=True`): with the success reward paid once and the
    /// episode over, hovering just short of the target earns more (≈0.4 a step for the rest of
    /// the episode) than succeeding, and PPO learns to hover. Episode success is sticky either
    /// way: `info.success` says whether the target has been reached at any step so far.
    pub terminate_on_success: bool,
}

/// `[task] arm_colliders`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ArmCollidersConfig {
    #[default]
    All,
    Wrist,
}

impl Default for TaskConfig {
    fn default() -> Self {
        TaskConfig::for_agent(AgentKind::default())
    }
}

impl TaskConfig {
    /// Every default for one agent: ManiSkill2's TurnFaucet-v0 for the Panda; the floating
    /// fingertip with privileged observations at 100 Hz physics otherwise.
    pub fn for_agent(agent: AgentKind) -> TaskConfig {
        let common = TaskConfig {
            agent,
            obs: ObsMode::Maniskill,
            controller: Controller::PdEeDeltaPose,
            max_steps: 200,
            control_hz: 20.0,
            substeps: 25,
            solver_iterations: 4,
            pgs_iterations: 1,
            reward: RewardMode::Dense,
            action_scale: 0.1,
            xy_noise: 0.05,
            yaw_noise: std::f32::consts::PI / 12.0,
            object_yaw: -std::f32::consts::FRAC_PI_2,
            effector_start: [0.0, -0.22, 0.24],
            effector_noise: 0.02,
            qpos_noise: 0.02,
            arm_colliders: ArmCollidersConfig::All,
            target_fraction: 0.9,
            terminate_on_success: false,
        };
        match agent {
            AgentKind::Panda => common,
            AgentKind::Fingertip => TaskConfig {
                obs: ObsMode::Privileged,
                controller: Controller::PdEeDeltaPos,
                substeps: 5,
                object_yaw: 0.0,
                ..common
            },
        }
    }

    /// The agent, observation and controller fit together, and the numbers make sense.
    pub fn validate(&self) -> Result<(), TaskError> {
        let valid: &[Controller] = match self.agent {
            AgentKind::Panda => &[Controller::PdEeDeltaPose, Controller::PdJointDeltaPos],
            AgentKind::Fingertip => &[Controller::PdEeDeltaPos],
        };
        if !valid.contains(&self.controller) {
            let names: Vec<&str> = valid.iter().map(|c| c.name()).collect();
            return Err(TaskError::Controller {
                controller: self.controller.name().into(),
                agent: self.agent.name().into(),
                valid: names.join(", "),
            });
        }
        let bad = |key: &'static str, value: &dyn std::fmt::Display, rule: &str| TaskError::Value {
            key,
            value: value.to_string(),
            rule: rule.to_string(),
        };
        let finite = [
            ("control_hz", self.control_hz),
            ("action_scale", self.action_scale),
            ("xy_noise", self.xy_noise),
            ("yaw_noise", self.yaw_noise),
            ("object_yaw", self.object_yaw),
            ("effector_noise", self.effector_noise),
            ("qpos_noise", self.qpos_noise),
            ("target_fraction", self.target_fraction),
        ];
        if let Some((k, v)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return Err(bad(k, v, "is not a finite number"));
        }
        if let Some((k, v)) = finite[1..].iter().find(|(k, v)| *k != "object_yaw" && *v < 0.0) {
            return Err(bad(k, v, "must not be negative"));
        }
        if self.control_hz <= 0.0 {
            return Err(bad("control_hz", &self.control_hz, "must be positive"));
        }
        if self.substeps == 0 || self.substeps > 1000 {
            return Err(bad("substeps", &self.substeps, "must be between 1 and 1000"));
        }
        if self.solver_iterations == 0 || self.solver_iterations > 64 {
            return Err(bad("solver_iterations", &self.solver_iterations, "must be between 1 and 64"));
        }
        if self.pgs_iterations == 0 || self.pgs_iterations > 64 {
            return Err(bad("pgs_iterations", &self.pgs_iterations, "must be between 1 and 64"));
        }
        if self.max_steps == 0 || self.max_steps > 1_000_000 {
            return Err(bad("max_steps", &self.max_steps, "must be between 1 and 1,000,000"));
        }
        if !(self.target_fraction > 0.0 && self.target_fraction <= 1.0) {
            return Err(bad(
                "target_fraction",
                &self.target_fraction,
                "must lie in (0, 1]: the share of the joint's range to turn",
            ));
        }
        if self.control_hz > 10_000.0 {
            return Err(bad("control_hz", &self.control_hz, "must be at most 10,000"));
        }
        if self.effector_start.iter().any(|v| !v.is_finite() || v.abs() > 2.0) {
            return Err(bad(
                "effector_start",
                &format!("{:?}", self.effector_start),
                "must be finite and within 2 m of the origin on each axis (the scene is a metre across)",
            ));
        }
        // Noise past these moves the faucet out of any arm's reach or spins it past a full turn.
        let caps = [
            ("xy_noise", self.xy_noise, 0.5, "m"),
            ("effector_noise", self.effector_noise, 0.5, "m"),
            ("yaw_noise", self.yaw_noise, std::f32::consts::PI, "rad (half a turn)"),
            ("qpos_noise", self.qpos_noise, 1.0, "rad"),
        ];
        if let Some((k, v, cap, unit)) = caps.iter().find(|(_, v, cap, _)| v > cap) {
            return Err(bad(k, v, &format!("must be at most {cap} {unit}")));
        }
        Ok(())
    }

    pub fn action_dim(&self) -> usize {
        self.controller.action_dim()
    }

    /// The config for `keys` (`[task]` keys as JSON values): an `agent` among them picks that
    /// agent's defaults, the other keys go over them, and the result is validated. An unknown key
    /// or a wrong type is an error naming it.
    pub fn with_overrides(
        keys: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<TaskConfig, TaskError> {
        let agent = match keys.get("agent") {
            None => AgentKind::default(),
            Some(v) => {
                let name = v.as_str().ok_or_else(|| TaskError::Value {
                    key: "agent",
                    value: v.to_string(),
                    rule: "is not a string".into(),
                })?;
                AgentKind::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
                    let valid: Vec<&str> = AgentKind::ALL.iter().map(|k| k.name()).collect();
                    TaskError::UnknownAgent { name: name.into(), valid: valid.join(", ") }
                })?
            }
        };
        let mut value = serde_json::to_value(TaskConfig::for_agent(agent)).expect("serialisable");
        let map = value.as_object_mut().expect("a struct");
        for (k, v) in keys {
            map.insert(k.clone(), v.clone());
        }
        let cfg: TaskConfig = serde_json::from_value(value).map_err(|e| TaskError::Keys(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The observation and action spaces and the rates (`gsl env spec --json`).
    pub fn spec(&self) -> serde_json::Value {
        let obs = self.obs_names();
        let actions = self.controller.action_names();
        serde_json::json!({
            "agent": self.agent.name(),
            "obs_mode": self.obs.name(),
            "controller": self.controller.name(),
            "obs_dim": obs.len(),
            "obs_names": obs,
            "action_dim": actions.len(),
            "action_names": actions,
            "action_low": -1.0,
            "action_high": 1.0,
            "control_hz": self.control_hz,
            "physics_hz": self.control_hz * self.substeps as f32,
            "substeps": self.substeps,
            "max_episode_steps": self.max_steps,
        })
    }

    /// Names of the observation's components, in order.
    pub fn obs_names(&self) -> Vec<String> {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let xyz = |p: &str| vec![format!("{p}_x"), format!("{p}_y"), format!("{p}_z")];
        match (self.agent, self.obs) {
            (AgentKind::Fingertip, ObsMode::Privileged) => s(&OBS_NAMES),
            (AgentKind::Fingertip, ObsMode::Maniskill) => {
                let mut n = xyz("ee_pos");
                n.extend(xyz("ee_vel"));
                n.push("target_angle_diff".into());
                n.extend(xyz("target_joint_axis"));
                n.extend(xyz("target_link_pos"));
                n.push("angle_dist".into());
                n
            }
            (AgentKind::Panda, obs) => {
                let mut n: Vec<String> = (1..=9).map(|i| format!("qpos_{i}")).collect();
                n.extend((1..=9).map(|i| format!("qvel_{i}")));
                for p in ["base_pose", "tcp_pose"] {
                    n.extend(["x", "y", "z", "qw", "qx", "qy", "qz"].map(|c| format!("{p}_{c}")));
                }
                n.push("target_angle_diff".into());
                n.extend(xyz("target_joint_axis"));
                n.extend(xyz("target_link_pos"));
                n.push("angle_dist".into());
                if obs == ObsMode::Privileged {
                    n.extend(xyz("handle_pos"));
                    n.extend(xyz("tcp_to_handle"));
                    n.extend(xyz("joint_anchor"));
                }
                n
            }
        }
    }
}

/// The effector's target never leaves this box (metres, world frame).
const WORKSPACE_LO: Vector = Vector::new(-0.4, -0.45, 0.0);
const WORKSPACE_HI: Vector = Vector::new(0.4, 0.35, 0.5);

/// ManiSkill2's Panda base position.
pub const PANDA_BASE: [f32; 3] = [-0.56, 0.0, 0.0];

/// Observation size of the fingertip with privileged observations (the pre-Panda task).
pub const OBS_DIM: usize = 22;
/// Names of the fingertip's privileged observation slots, in order.
pub const OBS_NAMES: [&str; OBS_DIM] = [
    "ee_pos_x",
    "ee_pos_y",
    "ee_pos_z",
    "ee_vel_x",
    "ee_vel_y",
    "ee_vel_z",
    "handle_pos_x",
    "handle_pos_y",
    "handle_pos_z",
    "ee_to_handle_x",
    "ee_to_handle_y",
    "ee_to_handle_z",
    "joint_axis_x",
    "joint_axis_y",
    "joint_axis_z",
    "joint_anchor_x",
    "joint_anchor_y",
    "joint_anchor_z",
    "joint_angle",
    "joint_velocity",
    "target_angle_diff",
    "progress",
];

/// Where a switch starts and the angle it must pass, as ManiSkill2 sets them: from the lower
/// limit to `fraction` of the range; a joint without limits (continuous) from 0 (or its finite
/// limit) a quarter turn on.
pub fn switch_range(lower: f32, upper: f32, fraction: f32) -> (f32, f32) {
    if lower.is_finite() && upper.is_finite() {
        (lower, lower + fraction * (upper - lower))
    } else {
        let init = if lower.is_finite() { lower } else { 0.0 };
        (init, init + std::f32::consts::FRAC_PI_2)
    }
}

struct Episode {
    scene: Scene,
    /// What `reset` was called with: the episode is a function of these and the config.
    seed: u64,
    variation: usize,
    handle: HandleGeometry,
    target_angle: f32,
    /// Where the target joint started.
    lower: f32,
    steps: usize,
    last_angle_diff: f32,
    object_top: f32,
    succeeded: bool,
    /// World axis of the target joint and the target link's centre of mass, at the start.
    start_axis: Vector,
    start_link_pos: Vector,
    /// Control steps whose inverse kinematics failed (the arm held its joints).
    ik_failures: usize,
}

/// The TurnFaucet environment over a suite.
pub struct TurnFaucet {
    suite: Arc<FaucetSuite>,
    pub config: TaskConfig,
    episode: Option<Episode>,
}

impl TurnFaucet {
    /// An environment with `config` (check it first with [`TaskConfig::validate`]; an invalid
    /// combination makes `reset` fail with the same message).
    pub fn new(suite: Arc<FaucetSuite>, config: TaskConfig) -> TurnFaucet {
        TurnFaucet { suite, config, episode: None }
    }

    /// The live physics scene, for inspection (None before the first reset).
    pub fn scene(&self) -> Option<&Scene> {
        self.episode.as_ref().map(|e| &e.scene)
    }

    /// Mutable access to the scene (benchmarks, tests); None before the first reset.
    pub fn scene_mut(&mut self) -> Option<&mut Scene> {
        self.episode.as_mut().map(|e| &mut e.scene)
    }

    pub fn suite(&self) -> &Arc<FaucetSuite> {
        &self.suite
    }

    /// Control steps of this episode whose inverse kinematics failed.
    pub fn ik_failures(&self) -> usize {
        self.episode.as_ref().map_or(0, |e| e.ik_failures)
    }

    /// The episode's `(seed, variation)` and its control steps so far (None before the first
    /// reset): a fresh env with the same suite and config, reset with these, replays it.
    pub fn episode_start(&self) -> Option<(u64, usize, usize)> {
        self.episode.as_ref().map(|e| (e.seed, e.variation, e.steps))
    }

    /// The episode's progress: how far the target joint has come from its start towards its
    /// target, 0 at the start and 1 at the target (None before the first reset).
    pub fn progress(&self) -> Option<f32> {
        let ep = self.episode.as_ref()?;
        let (angle, _) = ep.scene.joint_state(ep.handle.joint);
        Some((angle - ep.lower) / (ep.target_angle - ep.lower))
    }

    /// The id of the episode's variation (None before the first reset).
    pub fn variation_id(&self) -> Option<&str> {
        let ep = self.episode.as_ref()?;
        Some(self.suite.variations[ep.variation].id.as_str())
    }

    /// The scene body of the episode's target handle (None before the first reset).
    pub fn target_body(&self) -> Option<usize> {
        let ep = self.episode.as_ref()?;
        Some(ep.scene.plan.joints[ep.handle.joint].child_body)
    }

    /// The current angle of the target joint and its target (None before the first reset).
    pub fn target_joint(&self) -> Option<(f32, f32)> {
        let ep = self.episode.as_ref()?;
        Some((ep.scene.joint_state(ep.handle.joint).0, ep.target_angle))
    }

    /// Privileged view for the scripted expert: world grasp point, tangent of motion
    /// (direction the grasp point moves as the angle increases), axis, anchor.
    pub fn privileged(&self) -> Option<Privileged> {
        let ep = self.episode.as_ref()?;
        let frame = ep.scene.joint_frame(ep.handle.joint);
        let jp = &ep.scene.plan.joints[ep.handle.joint];
        let child = ep.scene.body_pose(jp.child_body);
        let grasp = child.transform_point(ep.handle.grasp_in_child);
        let axis = frame.rotation * Vector::X;
        let anchor = frame.translation;
        let radial = {
            let r = grasp - anchor;
            r - axis * r.dot(axis)
        };
        let (angle, _) = ep.scene.joint_state(ep.handle.joint);
        let (ee, ee_vel) = ep.scene.effector_state();
        let (ee_radius, tcp_rotation) = match &ep.scene.agent {
            super::sim::Agent::Fingertip { params, .. } => (params.radius, Rotation::IDENTITY),
            super::sim::Agent::Panda(arm) => (PANDA_PUSHER_RADIUS, arm.tcp_pose(&ep.scene.world).rotation),
        };
        Some(Privileged {
            grasp,
            axis,
            anchor,
            tangent: axis.cross(radial).normalize_or_zero(),
            radial: radial.normalize_or_zero(),
            lever_arm: ep.handle.lever_arm,
            angle,
            target_angle: ep.target_angle,
            ee,
            ee_vel,
            ee_radius,
            tcp_rotation,
            base_pose: ep.scene.base_pose,
            outward: if (grasp - anchor).dot(axis) >= 0.0 { axis } else { -axis },
            object_top: ep.object_top,
        })
    }

    fn observe(&self) -> Vec<f32> {
        let ep = self.episode.as_ref().expect("observe after reset");
        let p = self.privileged().expect("episode");
        let (angle, vel) = ep.scene.joint_state(ep.handle.joint);
        let diff = ep.target_angle - angle;
        let mut o = Vec::with_capacity(64);
        match (self.config.agent, self.config.obs) {
            (AgentKind::Fingertip, ObsMode::Privileged) => {
                let progress = (angle - ep.lower) / (ep.target_angle - ep.lower);
                o.extend(p.ee.to_array());
                o.extend(p.ee_vel.to_array());
                o.extend(p.grasp.to_array());
                o.extend((p.grasp - p.ee).to_array());
                o.extend(p.axis.to_array());
                o.extend(p.anchor.to_array());
                o.extend([angle, vel, diff, progress]);
            }
            (AgentKind::Fingertip, ObsMode::Maniskill) => {
                o.extend(p.ee.to_array());
                o.extend(p.ee_vel.to_array());
                o.push(ep.target_angle - ep.lower);
                o.extend(ep.start_axis.to_array());
                o.extend(ep.start_link_pos.to_array());
                o.push(diff);
            }
            (AgentKind::Panda, obs) => {
                let arm = ep.scene.arm().expect("a Panda scene");
                let world = &ep.scene.world;
                o.extend(arm.qpos(world));
                o.extend(arm.qvel(world));
                for pose in [arm.base_pose(world), arm.tcp_pose(world)] {
                    let q = pose.rotation;
                    o.extend(pose.translation.to_array());
                    // SAPIEN's quaternion order: w, x, y, z.
                    o.extend([q.w, q.x, q.y, q.z]);
                }
                o.push(ep.target_angle - ep.lower);
                o.extend(ep.start_axis.to_array());
                o.extend(ep.start_link_pos.to_array());
                o.push(diff);
                if obs == ObsMode::Privileged {
                    o.extend(p.grasp.to_array());
                    o.extend((p.grasp - p.ee).to_array());
                    o.extend(p.anchor.to_array());
                }
            }
        }
        o
    }
}

/// Half-width of the Panda's closed finger pads, what the expert pushes with (the pads are
/// 17.5 mm × 2 × 15.2 mm boxes around the TCP).
pub const PANDA_PUSHER_RADIUS: f32 = 0.012;

/// Ground truth for scripted controllers.
#[derive(Debug, Clone, Copy)]
pub struct Privileged {
    pub grasp: Vector,
    pub axis: Vector,
    pub anchor: Vector,
    pub tangent: Vector,
    pub radial: Vector,
    pub lever_arm: f32,
    pub angle: f32,
    pub target_angle: f32,
    /// The fingertip's centre or the Panda's TCP, and its velocity.
    pub ee: Vector,
    pub ee_vel: Vector,
    pub ee_radius: f32,
    /// The TCP's orientation (identity for the fingertip).
    pub tcp_rotation: Rotation,
    pub base_pose: Pose,
    /// Unit direction along the axis from the mount towards the handle (away from the body).
    pub outward: Vector,
    /// Highest point of the object at rest, world z.
    pub object_top: f32,
}

impl Env for TurnFaucet {
    fn obs_dim(&self) -> usize {
        self.config.obs_names().len()
    }
    fn action_dim(&self) -> usize {
        self.config.action_dim()
    }
    fn num_variations(&self) -> usize {
        self.suite.len()
    }

    fn reset(&mut self, seed: u64, variation: usize) -> Result<Vec<f32>, EnvError> {
        self.config.validate().map_err(|e| EnvError::Invalid(format!("[task] {e}")))?;
        let var = self
            .suite
            .variations
            .get(variation)
            .ok_or(EnvError::UnknownVariation { variation, count: self.suite.len() })?;
        let c = &self.config;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dt = 1.0 / c.control_hz / c.substeps as f32;
        let (mut scene, handle, base) = match c.agent {
            AgentKind::Fingertip => {
                let mut noise = |h: f32| if h > 0.0 { rng.random_range(-h..h) } else { 0.0 };
                let (x, y, yaw) = (noise(c.xy_noise), noise(c.xy_noise), noise(c.yaw_noise));
                let ee = Vector::from(c.effector_start)
                    + Vector::new(noise(c.effector_noise), noise(c.effector_noise), noise(c.effector_noise));
                let handle = var.handles[rng.random_range(0..var.handles.len())];
                let base =
                    Pose::from_parts(Vector::new(x, y, 0.0), Rotation::from_rotation_z(c.object_yaw + yaw));
                (Scene::new(var.plan.clone(), base, ee, EffectorParams::default(), dt), handle, base)
            }
            AgentKind::Panda => {
                // ManiSkill2's order: the robot's joint noise, then the object's pose, then the
                // target switch.
                let mut qpos = panda::REST_QPOS;
                for q in qpos.iter_mut().take(panda::ARM_DOF) {
                    let n: f64 = rng.sample(rand_distr::StandardNormal);
                    *q += n * c.qpos_noise as f64;
                }
                let mut noise = |h: f32| if h > 0.0 { rng.random_range(-h..h) } else { 0.0 };
                let (x, y, yaw) = (noise(c.xy_noise), noise(c.xy_noise), noise(c.yaw_noise));
                let handle = var.handles[rng.random_range(0..var.handles.len())];
                let base =
                    Pose::from_parts(Vector::new(x, y, 0.0), Rotation::from_rotation_z(c.object_yaw + yaw));
                let colliders = match c.arm_colliders {
                    ArmCollidersConfig::All => ArmColliders::All,
                    ArmCollidersConfig::Wrist => ArmColliders::Wrist,
                };
                let robot = Pose::from_translation(Vector::from(PANDA_BASE));
                (Scene::with_panda(var.plan.clone(), base, robot, &qpos, colliders, dt), handle, base)
            }
        };
        scene.world.integration_parameters.num_solver_iterations = c.solver_iterations;
        scene.world.integration_parameters.num_internal_pgs_iterations = c.pgs_iterations;
        let jp = &var.plan.joints[handle.joint];
        let (init_angle, target_angle) = switch_range(jp.lower, jp.upper, c.target_fraction);
        let object_top = var
            .plan
            .bodies
            .iter()
            .flat_map(|b| {
                b.mesh.vertices.iter().map(move |&v| (base * b.rest_pose).transform_point(Vector::from(v)).z)
            })
            .fold(0.0f32, f32::max);
        let start_axis = scene.joint_frame(handle.joint).rotation * Vector::X;
        let start_link_pos = scene.body_center_of_mass(jp.child_body);
        self.episode = Some(Episode {
            object_top,
            scene,
            seed,
            variation,
            handle,
            target_angle,
            lower: init_angle,
            steps: 0,
            last_angle_diff: target_angle - init_angle,
            succeeded: false,
            start_axis,
            start_link_pos,
            ik_failures: 0,
        });
        Ok(self.observe())
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        let dim = self.config.action_dim();
        let ep = self.episode.as_mut().ok_or(EnvError::NotReset)?;
        check_action(action, dim).map_err(|e| match e {
            EnvError::ActionNotFinite { index, value } => EnvError::Invalid(format!(
                "TurnFaucet ({}) step {}: action component {index} is {value}, not a finite number",
                self.suite.variations[ep.variation].id,
                ep.steps + 1
            )),
            other => other,
        })?;
        let (scale, substeps, max_steps, mode, terminate) = (
            self.config.action_scale,
            self.config.substeps,
            self.config.max_steps,
            self.config.reward,
            self.config.terminate_on_success,
        );
        match &ep.scene.agent {
            super::sim::Agent::Fingertip { .. } => {
                let a = Vector::new(action[0], action[1], action[2])
                    .clamp(Vector::splat(-1.0), Vector::splat(1.0));
                let (ee, _) = ep.scene.effector_state();
                let target = (ee + a * scale).clamp(WORKSPACE_LO, WORKSPACE_HI);
                for _ in 0..substeps {
                    ep.scene.step(target);
                }
            }
            super::sim::Agent::Panda(_) => {
                // Borrow the arm and the world apart (no clone of the arm's handles per step).
                let Scene { agent: super::sim::Agent::Panda(arm), world, .. } = &mut ep.scene else {
                    unreachable!("matched a Panda scene")
                };
                let qpos = arm.qpos(world);
                let t = panda::controller::targets(self.config.controller, action, &qpos);
                ep.ik_failures += usize::from(t.ik_failed);
                arm.set_targets(world, &t.qpos);
                for _ in 0..substeps {
                    world.step();
                }
            }
        }
        ep.steps += 1;
        let (angle, _) = ep.scene.joint_state(ep.handle.joint);
        let angle_diff = ep.target_angle - angle;
        // The reward follows the current state (ManiSkill's); success is sticky.
        let success = angle_diff < 0.0;
        ep.succeeded |= success;
        let reward = match mode {
            RewardMode::Sparse => f32::from(u8::from(success)),
            RewardMode::Dense if success => 1.0,
            RewardMode::Dense => {
                let jp = &ep.scene.plan.joints[ep.handle.joint];
                let d = ep.scene.effector_distance_to_body(jp.child_body);
                let reach = 1.0 - (5.0 * d).tanh();
                let turn1 = 3.0 * (1.0 - (2.0 * angle_diff.max(0.0)).tanh());
                let delta = angle_diff - ep.last_angle_diff;
                // ManiSkill2's sign: −tanh(2δ) while short of the target, +tanh(2δ) from it on.
                let sign = if angle_diff > 0.0 { -1.0 } else { 1.0 };
                let turn2 = 5.0 * sign * (2.0 * delta).tanh();
                (reach + turn1 + turn2) / 10.0
            }
        };
        ep.last_angle_diff = angle_diff;
        let terminated = terminate && success;
        let truncated = !terminated && ep.steps >= max_steps;
        let (variation, succeeded) = (ep.variation, ep.succeeded);
        Ok(Step {
            obs: self.observe(),
            reward,
            terminated,
            truncated,
            info: StepInfo { success: succeeded, variation },
        })
    }
}
