//! The scripted expert: reads the true geometry, goes behind the target handle and pushes it
//! the way it turns. It proves every variation solvable and is a demonstration source.
//!
//! The same waypoints drive both agents: the fingertip's centre, or the Panda's TCP with the
//! gripper closed and pointing along the handle's axis into it (turning with the handle), turned
//! into the controller's action (a TCP-frame pose delta, or joint deltas through inverse
//! kinematics).

use super::task::{AgentKind, Privileged, TurnFaucet};
use crate::panda::{self, Controller, PandaModel};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::math::{Rotation, Vector};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Phase {
    /// Straight up to a height above the whole object.
    #[default]
    Rise,
    /// Across at that height to above the pre-contact point.
    Over,
    /// Down (or across) to the pre-contact point, clear of the handle.
    Approach,
    /// Into the slot behind the handle.
    Behind,
    /// Push along the handle's direction of motion.
    Push,
}

/// A stateful controller for one episode at a time (call [`Expert::reset`] per episode).
#[derive(Debug, Clone, Default)]
pub struct Expert {
    phase: Phase,
    /// The Panda's TCP orientation at the handle angle it was chosen at (the first step); it
    /// turns with the handle afterwards, so the pads never slide along it.
    grip: Option<(Rotation, f32)>,
}

/// Half-width of the Panda's closed pads across the handle (the 17.5 mm side faces it), plus a
/// little for the handle's own half-thickness.
const PANDA_CONTACT: f32 = 0.0088 + 0.004;
/// How far ahead of the handle (arc length) the Panda's push aims, per control step.
const PANDA_PUSH_ARC: f32 = 0.02;

/// Gap between the effector surface and the handle's centre line when waiting behind it.
const BEHIND_GAP: f32 = 0.02;
const CLEARANCE: f32 = 0.06;
const FAR_CLEARANCE: f32 = 0.15;

impl Expert {
    pub fn reset(&mut self) {
        self.phase = Phase::Rise;
        self.grip = None;
    }

    /// The expert as a policy for demonstration collection (`gsl_rl::dapg::collect_successes`):
    /// (env, observation, first step of an episode?) → action, resetting itself at each start.
    pub fn policy(&mut self) -> impl FnMut(&TurnFaucet, &[f32], bool) -> Vec<f32> + '_ {
        move |env, _, first| {
            if first {
                self.reset();
            }
            self.act(env)
        }
    }

    /// The action for the current state of `env` (which must have been reset), of the env's
    /// action length.
    pub fn act(&mut self, env: &TurnFaucet) -> Vec<f32> {
        let p = env.privileged().expect("expert needs a running episode");
        let target = self.target(&p, env.config.agent == AgentKind::Panda);
        match env.config.agent {
            AgentKind::Fingertip => {
                let a = (target - p.ee) / env.config.action_scale;
                a.clamp(Vector::splat(-1.0), Vector::splat(1.0)).to_array().to_vec()
            }
            AgentKind::Panda => {
                let (grip0, angle0) = *self.grip.get_or_insert_with(|| (grip_orientation(env, &p), p.angle));
                let grip = Rotation::from_axis_angle(p.axis, p.angle - angle0) * grip0;
                panda_action(env, &p, target, grip)
            }
        }
    }

    fn target(&mut self, p: &Privileged, panda: bool) -> Vector {
        // The arm tracks less tightly than the fingertip, and its pads are wider: arrive closer.
        let tol = if panda { 0.006 } else { 0.015 };
        let behind = p.grasp - p.tangent * (p.ee_radius + BEHIND_GAP);
        // Come in along the handle's own axis, from far enough out to clear what sticks out of
        // the body beside it (a spout under a wall-mounted handle, say).
        let reach = if p.outward.z.abs() > 0.7 { CLEARANCE } else { FAR_CLEARANCE };
        let approach = behind + p.outward * reach;
        let safe_z = approach.z.max(p.object_top + 0.03);
        let over = Vector::new(approach.x, approach.y, safe_z);
        let near = |a: Vector, tol: f32| (p.ee - a).length() < tol;
        loop {
            match self.phase {
                Phase::Rise if p.ee.z >= safe_z - 0.01 => self.phase = Phase::Over,
                Phase::Rise => return Vector::new(p.ee.x, p.ee.y, safe_z + 0.01),
                Phase::Over if near(over, tol) => self.phase = Phase::Approach,
                Phase::Over => return over,
                Phase::Approach if near(approach, tol) => self.phase = Phase::Behind,
                Phase::Approach => return approach,
                Phase::Behind if near(behind, 0.008) => self.phase = Phase::Push,
                Phase::Behind => return behind,
                Phase::Push => {
                    // Lost the handle (slipped off or overtaken): start over from above.
                    let rel = p.ee - p.grasp;
                    let along = rel.dot(p.tangent);
                    let off = (rel - p.tangent * along).length();
                    if along > 0.0 || off > 0.04 {
                        self.phase = Phase::Rise;
                        continue;
                    }
                    if panda {
                        // Aim a little ahead of the pads' contact on the handle's own circle:
                        // the TCP goes round the axis with it, at its height and radius.
                        let contact = p.grasp - p.tangent * PANDA_CONTACT;
                        let turn = (PANDA_PUSH_ARC / p.lever_arm.max(0.01)).min(0.5);
                        let arm = contact - p.anchor;
                        return p.anchor + Rotation::from_axis_angle(p.axis, turn) * arm;
                    }
                    // Push along the direction of motion, and pull hard back onto the grasp
                    // point's radius and height so the fingertip neither rides over the handle
                    // nor slides off its end.
                    let err = p.grasp - p.ee;
                    let perp = err - p.tangent * err.dot(p.tangent);
                    return p.ee + p.tangent * 0.06 + perp * 1.5;
                }
            }
        }
    }
}

/// Fingers pointing along the handle's axis into it (−outward), the fingers' opening direction
/// along the handle's radius, so the closed pads' narrow side meets the handle. The pads look
/// the same turned half a turn about the fingers: of the two, the one whose wrist can follow
/// the handle to its target angle (by inverse kinematics) and keeps farther from joint limits.
fn grip_orientation(env: &TurnFaucet, p: &Privileged) -> Rotation {
    let z = -p.outward;
    let mut y = p.radial - z * p.radial.dot(z);
    if y.length() < 1e-3 {
        y = z.any_orthonormal_vector();
    }
    let y = y.normalize();
    let x = y.cross(z);
    let a = Rotation::from_mat3(&rapier3d::glamx::Mat3::from_cols(x, y, z));
    let b = a * Rotation::from_rotation_z(std::f32::consts::PI);
    let Some(q) = arm_angles(env) else { return a };
    let m = PandaModel::get();
    let limits = m.arm_limits();
    let base = Vector::from(super::task::PANDA_BASE);
    let turn = Rotation::from_axis_angle(p.axis, p.target_angle - p.angle);
    let end_point = p.anchor + turn * (p.grasp - p.tangent * PANDA_CONTACT - p.anchor);
    let margin = |g: Rotation| -> f64 {
        let pose = |at: Vector, r: Rotation| {
            Isometry3::from_parts(nalgebra::Translation3::from(to_na(at - base)), rot_na(r))
        };
        let start = m.inverse_kinematics(&pose(p.grasp - p.tangent * PANDA_CONTACT, g), &q);
        let end = start.and_then(|s| m.inverse_kinematics(&pose(end_point, turn * g), &s));
        match (start, end) {
            (Some(s), Some(e)) => (0..panda::ARM_DOF)
                .flat_map(|i| {
                    [s[i] - limits[i].0, limits[i].1 - s[i], e[i] - limits[i].0, limits[i].1 - e[i]]
                })
                .fold(f64::INFINITY, f64::min),
            (Some(_), None) => -1.0,
            _ => -2.0,
        }
    };
    if margin(b) > margin(a) {
        b
    } else {
        a
    }
}

/// The arm's seven joint angles now, for the kinematic model (None before a Panda episode).
fn arm_angles(env: &TurnFaucet) -> Option<Vec<f64>> {
    let scene = env.scene()?;
    let qpos = scene.arm()?.qpos(&scene.world);
    Some(qpos[..panda::ARM_DOF].iter().map(|&v| v as f64).collect())
}

fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn rot_na(r: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w as f64, r.x as f64, r.y as f64, r.z as f64))
}

/// The controller's action that moves the TCP towards `target` with orientation `grip`, the
/// gripper closed.
fn panda_action(env: &TurnFaucet, p: &Privileged, target: Vector, grip: Rotation) -> Vec<f32> {
    let tcp_rot = rot_na(p.tcp_rotation);
    let goal_rot = rot_na(grip);
    let base = Vector::from(super::task::PANDA_BASE);
    match env.config.controller {
        Controller::PdJointDeltaPos => {
            let q = arm_angles(env).expect("a running Panda episode");
            // One control step's worth of the way (≤ 0.1 m, ≤ 0.1 rad), solved exactly.
            let step = (target - p.ee).clamp_length_max(0.1);
            let rot_err = (goal_rot * tcp_rot.inverse()).scaled_axis();
            let rot_step = if rot_err.norm() > 0.1 { rot_err * (0.1 / rot_err.norm()) } else { rot_err };
            let goal = Isometry3::from_parts(
                nalgebra::Translation3::from(to_na(p.ee + step - base)),
                UnitQuaternion::from_scaled_axis(rot_step) * tcp_rot,
            );
            let m = PandaModel::get();
            let sol = m.inverse_kinematics(&goal, &q);
            let mut a: Vec<f32> = (0..panda::ARM_DOF)
                .map(|i| sol.map_or(0.0, |s| ((s[i] - q[i]) / 0.1).clamp(-1.0, 1.0) as f32))
                .collect();
            a.push(-1.0);
            a
        }
        _ => {
            let inv = tcp_rot.inverse();
            let dp = inv * to_na(target - p.ee) / panda::controller::POS_BOUND;
            let dr = (inv * goal_rot).scaled_axis() / panda::controller::ROT_BOUND;
            let dr = if dr.norm() > 1.0 { dr / dr.norm() } else { dr };
            let full: Vec<f32> = dp
                .iter()
                .map(|v| v.clamp(-1.0, 1.0) as f32)
                .chain(dr.iter().map(|&v| v as f32))
                .chain([-1.0])
                .collect();
            // The controller holds still when its inverse kinematics fails: plan around that
            // (the expert may look ahead), with smaller steps, then without the turn.
            let q = arm_angles(env).expect("a running Panda episode");
            let m = PandaModel::get();
            let tcp = m.tcp_pose(&q);
            let feasible =
                |a: &[f32]| m.inverse_kinematics(&panda::controller::ee_delta_target(&tcp, a), &q).is_some();
            let scaled = |k: f32, turn: bool| -> Vec<f32> {
                full.iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        if i < 3 {
                            v * k
                        } else if i < 6 {
                            if turn {
                                v * k
                            } else {
                                0.0
                            }
                        } else {
                            v
                        }
                    })
                    .collect()
            };
            for candidate in [
                scaled(1.0, true),
                scaled(0.5, true),
                scaled(1.0, false),
                scaled(0.25, true),
                scaled(0.5, false),
            ] {
                if feasible(&candidate) {
                    return candidate;
                }
            }
            full
        }
    }
}
