//! ManiSkill2's Panda controllers (`mani_skill2/agents/controllers`), normalised actions in
//! [−1, 1] mapped to joint drive targets once per control step.

use super::model::{PandaModel, ARM_DOF, DOF};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// How an action moves the agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Controller {
    /// Panda: a TCP pose delta in the TCP frame (±0.1 m per axis, an axis-angle clipped to
    /// 0.1 rad by its norm), solved by inverse kinematics; plus the gripper. 7 numbers.
    PdEeDeltaPose,
    /// Panda: a delta of each of the seven arm joints' targets (±0.1 rad); plus the gripper.
    /// 8 numbers.
    PdJointDeltaPos,
    /// The fingertip: a delta of its target position (±`action_scale` m). 3 numbers.
    PdEeDeltaPos,
}

impl Controller {
    pub const ALL: [Controller; 3] =
        [Controller::PdEeDeltaPose, Controller::PdJointDeltaPos, Controller::PdEeDeltaPos];
    pub fn name(self) -> &'static str {
        match self {
            Controller::PdEeDeltaPose => "pd_ee_delta_pose",
            Controller::PdJointDeltaPos => "pd_joint_delta_pos",
            Controller::PdEeDeltaPos => "pd_ee_delta_pos",
        }
    }
    pub fn from_name(s: &str) -> Option<Controller> {
        Controller::ALL.into_iter().find(|c| c.name() == s)
    }
    pub fn action_dim(self) -> usize {
        match self {
            Controller::PdEeDeltaPose => 7,
            Controller::PdJointDeltaPos => 8,
            Controller::PdEeDeltaPos => 3,
        }
    }
    /// Names of the action's components.
    pub fn action_names(self) -> Vec<&'static str> {
        match self {
            Controller::PdEeDeltaPose => vec!["dx", "dy", "dz", "drx", "dry", "drz", "gripper"],
            Controller::PdJointDeltaPos => vec!["dq1", "dq2", "dq3", "dq4", "dq5", "dq6", "dq7", "gripper"],
            Controller::PdEeDeltaPos => vec!["dx", "dy", "dz"],
        }
    }
}

/// ManiSkill2's bounds: ±0.1 m and 0.1 rad per control step; finger targets −0.01…0.04 m (below
/// zero so a closed gripper still presses).
pub const POS_BOUND: f64 = 0.1;
pub const ROT_BOUND: f64 = 0.1;
pub const JOINT_DELTA_BOUND: f32 = 0.1;
pub const GRIPPER_LOW: f32 = -0.01;
pub const GRIPPER_HIGH: f32 = 0.04;

/// The result of one control step's action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Targets {
    pub qpos: [f32; DOF],
    /// Inverse kinematics failed (target out of reach): the arm holds its current joints.
    pub ik_failed: bool,
}

fn gripper_target(a: f32) -> f32 {
    GRIPPER_LOW + (a.clamp(-1.0, 1.0) + 1.0) * 0.5 * (GRIPPER_HIGH - GRIPPER_LOW)
}

/// The TCP pose ManiSkill2's `pd_ee_delta_pose` aims for: `tcp · delta`, the delta in the TCP
/// frame, translation clipped per component, rotation clipped by its norm.
pub fn ee_delta_target(tcp: &Isometry3<f64>, action: &[f32]) -> Isometry3<f64> {
    let p = Vector3::from_fn(|i, _| action[i].clamp(-1.0, 1.0) as f64 * POS_BOUND);
    let mut r = Vector3::from_fn(|i, _| action[3 + i] as f64);
    if r.norm() > 1.0 {
        r /= r.norm();
    }
    let delta = Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_scaled_axis(r * ROT_BOUND));
    tcp * delta
}

/// Drive targets for `action` given the current joint positions (base frame = robot base).
/// `action` is finite and has the controller's length (the env checks both).
pub fn targets(controller: Controller, action: &[f32], qpos: &[f32; DOF]) -> Targets {
    let m = PandaModel::get();
    let q: [f64; ARM_DOF] = std::array::from_fn(|i| qpos[i] as f64);
    let mut out = *qpos;
    let mut ik_failed = false;
    match controller {
        Controller::PdEeDeltaPose => {
            let target = ee_delta_target(&m.tcp_pose(&q), action);
            match m.inverse_kinematics(&target, &q) {
                Some(sol) => (0..ARM_DOF).for_each(|i| out[i] = sol[i] as f32),
                None => ik_failed = true,
            }
            out[7] = gripper_target(action[6]);
        }
        Controller::PdJointDeltaPos => {
            for i in 0..ARM_DOF {
                out[i] = qpos[i] + action[i].clamp(-1.0, 1.0) * JOINT_DELTA_BOUND;
            }
            out[7] = gripper_target(action[7]);
        }
        Controller::PdEeDeltaPos => unreachable!("the fingertip's controller does not drive a Panda"),
    }
    out[8] = out[7];
    Targets { qpos: out, ik_failed }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_clipped_by_norm_translation_per_component() {
        let tcp = Isometry3::identity();
        let t = ee_delta_target(&tcp, &[5.0, -0.5, 0.0, 3.0, 4.0, 0.0, 0.0]);
        assert!((t.translation.vector - Vector3::new(0.1, -0.05, 0.0)).norm() < 1e-12);
        let r = t.rotation.scaled_axis();
        assert!((r.norm() - 0.1).abs() < 1e-9 && (r.x / r.y - 0.75).abs() < 1e-9);
    }

    #[test]
    fn delta_is_in_the_tcp_frame() {
        // The TCP turned 90° about z: a +x step in its frame is +y in the base frame.
        let tcp = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.4),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let t = ee_delta_target(&tcp, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((t.translation.vector - Vector3::new(0.3, 0.1, 0.4)).norm() < 1e-12);
    }

    #[test]
    fn gripper_maps_to_maniskill_range() {
        assert_eq!(gripper_target(-1.0), GRIPPER_LOW);
        assert!((gripper_target(1.0) - GRIPPER_HIGH).abs() < 1e-7);
        assert!((gripper_target(0.0) - 0.015).abs() < 1e-7);
    }
}
