//! The Franka Emika Panda of ManiSkill2: its model (kinematics, inverse kinematics), the arm in a
//! rapier world, and ManiSkill2's controllers that turn an action into joint drive targets.

pub mod arm;
pub mod controller;
pub mod model;

pub use arm::{Arm, ArmColliders, DriveParams};
pub use controller::Controller;
pub use model::{PandaModel, ARM_DOF, DOF, REST_QPOS};
