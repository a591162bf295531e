//! TurnFaucet: turn the target handle of a faucet past 90% of its range, as ManiSkill2's
//! TurnFaucet-v0 poses it (a Panda arm, its 40-float state observation, its episode and dense
//! reward), or with a floating fingertip and privileged observations as a cheap variant.

use super::sim::{EffectorParams, Scene};
use crate::env::{check_action, Env, EnvError, Step, StepInfo};
use crate::panda::{self, ArmColliders};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use std::sync::Arc;

pub use super::config::*;
pub use super::suite::*;

/// The effector's target never leaves this box (metres, world frame).
const WORKSPACE_LO: Vector = Vector::new(-0.4, -0.45, 0.0);
const WORKSPACE_HI: Vector = Vector::new(0.4, 0.35, 0.5);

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
        scene.world.integration_parameters.multibody_mass_matrix_per_step = c.mass_matrix_per_step;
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
