//! The task's settings (`[task]`): the agent, observation, controller, reward, physics and
//! noise, with their validation and `--task KEY=VALUE` overrides.

use super::generator::SuiteVersion;
use crate::panda::Controller;
use crate::Error;
use serde::{Deserialize, Serialize};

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
    /// Build the arm's mass matrix once per physics step instead of at each solver iteration
    /// (our rapier's `multibody_mass_matrix_per_step`). rapier already builds the joint and
    /// contact rows once per step; this makes the later iterations' free motion use that step's
    /// matrix too, about 1.5 times faster (docs/benchmarks.md, its fidelity gate). True for the
    /// Panda; false, rapier's behaviour, for the fingertip, whose records it would change. A
    /// saved config without it was written before it existed and means false (the gsl crate's
    /// `legacy_mass_matrix_per_step`).
    pub mass_matrix_per_step: bool,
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
            mass_matrix_per_step: false,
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
            AgentKind::Panda => TaskConfig { mass_matrix_per_step: true, ..common },
            AgentKind::Fingertip => TaskConfig {
                obs: ObsMode::Privileged,
                controller: Controller::PdEeDeltaPos,
                substeps: 5,
                object_yaw: 0.0,
                ..common
            },
        }
    }

    /// The task suite version 2 was curated on (`docs/suite-v2.md`, rule 2's "default Panda
    /// task"): the Panda's defaults with rapier's mass matrix at every solver iteration, the
    /// default then. The curation's example and its re-check both run it, so the record in
    /// `curated.rs` stays reproducible across that change; a later change to another of the
    /// Panda's defaults must be pinned here too.
    pub fn suite_v2_curation() -> TaskConfig {
        TaskConfig { mass_matrix_per_step: false, ..TaskConfig::for_agent(AgentKind::Panda) }
    }

    /// The agent, observation and controller fit together, and the numbers make sense.
    pub fn validate(&self) -> Result<(), Error> {
        let valid: &[Controller] = match self.agent {
            AgentKind::Panda => &[Controller::PdEeDeltaPose, Controller::PdJointDeltaPos],
            AgentKind::Fingertip => &[Controller::PdEeDeltaPos],
        };
        if !valid.contains(&self.controller) {
            let names: Vec<&str> = valid.iter().map(|c| c.name()).collect();
            return Err(Error::Controller {
                controller: self.controller.name().into(),
                agent: self.agent.name().into(),
                valid: names.join(", "),
            });
        }
        let bad = |key: &'static str, value: &dyn std::fmt::Display, rule: &str| Error::Value {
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
    pub fn with_overrides(keys: &serde_json::Map<String, serde_json::Value>) -> Result<TaskConfig, Error> {
        let agent = match keys.get("agent") {
            None => AgentKind::default(),
            Some(v) => {
                let name = v.as_str().ok_or_else(|| Error::Value {
                    key: "agent",
                    value: v.to_string(),
                    rule: "is not a string".into(),
                })?;
                AgentKind::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
                    let valid: Vec<&str> = AgentKind::ALL.iter().map(|k| k.name()).collect();
                    Error::UnknownAgent { name: name.into(), valid: valid.join(", ") }
                })?
            }
        };
        let mut value = serde_json::to_value(TaskConfig::for_agent(agent)).expect("serialisable");
        let map = value.as_object_mut().expect("a struct");
        for (k, v) in keys {
            map.insert(k.clone(), v.clone());
        }
        let cfg: TaskConfig = serde_json::from_value(value).map_err(|e| Error::Keys(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Physics steps per second, as the commands report it.
    pub fn physics_hz(&self) -> f32 {
        self.control_hz * self.substeps as f32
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
            "physics_hz": self.physics_hz(),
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
