//! The Panda in a rapier world: one reduced-coordinate multibody (fixed base, seven revolute
//! arm joints, two prismatic fingers) with joint position drives in force units, as SAPIEN's
//! PhysX articulation drives in ManiSkill2.

use super::model::{CollisionShape, Inertial, PandaModel, ARM_DOF, DOF, HAND, LEFT_FINGER, RIGHT_FINGER};
use nalgebra::Isometry3;
use rapier3d::prelude::*;

/// ManiSkill2's Panda drive settings (`PandaDefaultConfig`): the same for arm and gripper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveParams {
    pub stiffness: f32,
    pub damping: f32,
    pub force_limit: f32,
}

impl Default for DriveParams {
    fn default() -> Self {
        DriveParams { stiffness: 1e3, damping: 1e2, force_limit: 100.0 }
    }
}

/// Which arm links get colliders (the fingers and the hand always do).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmColliders {
    /// Every link, as ManiSkill2.
    All,
    /// Links 5–7, the hand and the fingers: the parts that can reach a faucet from the rest pose.
    Wrist,
}

/// Contact friction of the finger pads (ManiSkill2's "gripper" material) and of the other links
/// (SAPIEN's default material). PhysX averages the two sides' coefficients, as rapier does.
pub const FINGER_FRICTION: f32 = 2.0;
pub const LINK_FRICTION: f32 = 0.3;

pub fn pose_f32(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

pub fn pose_f64(p: &Pose) -> Isometry3<f64> {
    let t = p.translation;
    let q = p.rotation;
    Isometry3::from_parts(
        nalgebra::Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
            q.w as f64, q.x as f64, q.y as f64, q.z as f64,
        )),
    )
}

fn mass_properties(i: &Inertial, frame: &Isometry3<f64>) -> MassProperties {
    let com = frame * i.com;
    let r = com.rotation.to_rotation_matrix();
    let local = nalgebra::Matrix3::from_fn(|a, b| i.inertia[a][b]);
    let world = r.matrix() * local * r.matrix().transpose();
    let m = rapier3d::glamx::Mat3::from_cols_array(&std::array::from_fn(|k| world[(k % 3, k / 3)] as f32));
    let c = com.translation.vector;
    MassProperties::with_inertia_matrix(Vector::new(c.x as f32, c.y as f32, c.z as f32), i.mass as f32, m)
}

/// A Panda living in a world.
#[derive(Debug, Clone)]
pub struct Arm {
    /// link0 (fixed), link1..link7 (link 7 carries the hand), left finger, right finger.
    pub bodies: Vec<RigidBodyHandle>,
    /// The nine joints, in qpos order.
    pub joints: Vec<MultibodyJointHandle>,
    /// Colliders of the two fingers (for the reward's distance).
    pub finger_colliders: [Vec<ColliderHandle>; 2],
    pub drive: DriveParams,
}

/// Body b holds model link b, and body 7 also the hand; bodies 8, 9 the fingers.
const BODY_LINKS: [&[usize]; 10] =
    [&[0], &[1], &[2], &[3], &[4], &[5], &[6], &[7, HAND], &[LEFT_FINGER], &[RIGHT_FINGER]];

impl Arm {
    /// Every model link's world pose now: (link index into `PandaModel::links`, pose).
    pub fn link_poses(&self, world: &PhysicsWorld) -> Vec<(usize, Isometry3<f64>)> {
        let m = PandaModel::get();
        let mut out = Vec::new();
        for (b, links) in BODY_LINKS.iter().enumerate() {
            let body = pose_f64(world.bodies[self.bodies[b]].position());
            for &l in links.iter() {
                out.push((l, if l == HAND { body * m.link7_to_hand } else { body }));
            }
        }
        out
    }

    /// Adds the robot at `base` with joint positions `qpos` (drive targets there too).
    pub fn insert(
        world: &mut PhysicsWorld,
        base: Pose,
        qpos: &[f64; DOF],
        groups: InteractionGroups,
        colliders: ArmColliders,
        drive: DriveParams,
    ) -> Arm {
        let m = PandaModel::get();
        let mut bodies = Vec::new();
        let mut finger_colliders: [Vec<ColliderHandle>; 2] = [Vec::new(), Vec::new()];
        let body_links = BODY_LINKS;
        let rest_links = m.arm_link_poses(&[0.0; ARM_DOF]);
        for (b, links) in body_links.iter().enumerate() {
            let builder = if b == 0 { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::dynamic() };
            // The arm is gravity-compensated in ManiSkill2 (`balance_passive_force`); here it
            // simply feels no gravity, while the faucet does.
            let mut builder = builder.gravity_scale(0.0).can_sleep(false);
            let mut mp: Option<MassProperties> = None;
            for &l in links.iter() {
                let frame = if l == HAND { m.link7_to_hand } else { Isometry3::identity() };
                let lm = &m.links[l];
                let p = mass_properties(&lm.inertial, &frame);
                mp = Some(match mp {
                    Some(acc) => acc + p,
                    None => p,
                });
            }
            if b > 0 {
                builder = builder.additional_mass_properties(mp.expect("every body has a link"));
            }
            // Placed at the zero pose; joint angles are applied once the chain is built.
            let pose_in_base = match b {
                0 => Isometry3::identity(),
                1..=7 => rest_links[b - 1],
                _ => rest_links[6] * m.link7_to_hand * m.joints[b - 1].origin,
            };
            let h = world.insert_body(builder.pose(base * pose_f32(&pose_in_base)));
            let wanted = match colliders {
                ArmColliders::All => true,
                ArmColliders::Wrist => b >= 5,
            };
            for &l in links.iter() {
                if !wanted {
                    break;
                }
                let frame = if l == HAND { m.link7_to_hand } else { Isometry3::identity() };
                let finger = l == LEFT_FINGER || l == RIGHT_FINGER;
                for (origin, shape) in &m.links[l].collision {
                    let s = match shape {
                        CollisionShape::Cuboid(h) => SharedShape::cuboid(h[0], h[1], h[2]),
                        CollisionShape::Hull(v) => {
                            let pts: Vec<Vector> = v.iter().map(|&p| Vector::from(p)).collect();
                            SharedShape::convex_hull(&pts).expect("vendored meshes have volume")
                        }
                    };
                    let c = world.insert_collider(
                        ColliderBuilder::new(s)
                            .position(pose_f32(&(frame * origin)))
                            .density(0.0)
                            .friction(if finger { FINGER_FRICTION } else { LINK_FRICTION })
                            .collision_groups(groups),
                        Some(h),
                    );
                    if l == LEFT_FINGER {
                        finger_colliders[0].push(c);
                    } else if l == RIGHT_FINGER {
                        finger_colliders[1].push(c);
                    }
                }
            }
            bodies.push(h);
        }
        let mut joints = Vec::new();
        for (j, jm) in m.joints.iter().enumerate() {
            let (parent, child) = if j < ARM_DOF { (j, j + 1) } else { (7, j + 1) };
            let parent_frame = if j < ARM_DOF { jm.origin } else { m.link7_to_hand * jm.origin };
            let axis = jm.axis.into_inner();
            let to_axis = Pose::from_rotation(Rotation::from_rotation_arc(
                Vector::X,
                Vector::new(axis.x as f32, axis.y as f32, axis.z as f32),
            ));
            let (mask, dof) = if jm.prismatic {
                (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX)
            } else {
                (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX)
            };
            let target = qpos[j] as f32;
            let joint = GenericJointBuilder::new(mask)
                .local_frame1(pose_f32(&parent_frame) * to_axis)
                .local_frame2(to_axis)
                .limits(dof, [jm.lower as f32, jm.upper as f32])
                .motor_model(dof, MotorModel::ForceBased)
                .motor_position(dof, target, drive.stiffness, drive.damping)
                .motor_max_force(dof, drive.force_limit);
            let h = world
                .multibody_joints
                .insert(bodies[parent], bodies[child], joint, true)
                .expect("the Panda is a tree");
            joints.push(h);
        }
        let arm = Arm { bodies, joints, finger_colliders, drive };
        let (mb, _) = world.multibody_joints.get_mut(arm.joints[0]).expect("inserted");
        mb.forward_kinematics(&world.bodies, true);
        let mut disp = vec![0.0; mb.ndofs()];
        for (j, &h) in arm.joints.iter().enumerate() {
            let (mb, link) = world.multibody_joints.get(h).expect("inserted");
            disp[mb.link(link).expect("link").assembly_id()] = qpos[j] as f32;
        }
        let (mb, _) = world.multibody_joints.get_mut(arm.joints[0]).expect("inserted");
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        arm
    }

    fn dof_value(world: &PhysicsWorld, h: MultibodyJointHandle) -> (f32, f32) {
        let (mb, link) = world.multibody_joints.get(h).expect("arm joint");
        let l = mb.link(link).expect("link");
        let locked = l.joint().data.locked_axes;
        let coord =
            if locked.contains(JointAxesMask::LIN_X) { l.joint().coords()[3] } else { l.joint().coords()[0] };
        (coord, mb.joint_velocity(l)[0])
    }

    pub fn qpos(&self, world: &PhysicsWorld) -> [f32; DOF] {
        std::array::from_fn(|j| Self::dof_value(world, self.joints[j]).0)
    }

    pub fn qvel(&self, world: &PhysicsWorld) -> [f32; DOF] {
        std::array::from_fn(|j| Self::dof_value(world, self.joints[j]).1)
    }

    /// Sets every joint's drive target (arm angles, then the two finger positions).
    pub fn set_targets(&self, world: &mut PhysicsWorld, targets: &[f32; DOF]) {
        for (j, &h) in self.joints.iter().enumerate() {
            let (mb, link) = world.multibody_joints.get_mut(h).expect("arm joint");
            let l = mb.link_mut(link).expect("link");
            let axis = if j < ARM_DOF { JointAxis::AngX } else { JointAxis::LinX };
            l.joint.data.set_motor_position(axis, targets[j], self.drive.stiffness, self.drive.damping);
        }
    }

    /// Drive targets currently set.
    pub fn targets(&self, world: &PhysicsWorld) -> [f32; DOF] {
        std::array::from_fn(|j| {
            let (mb, link) = world.multibody_joints.get(self.joints[j]).expect("arm joint");
            let axis = if j < ARM_DOF { JointAxis::AngX } else { JointAxis::LinX };
            mb.link(link).expect("link").joint().data.motor(axis).map_or(0.0, |m| m.target_pos)
        })
    }

    /// World pose of the TCP (`panda_hand_tcp`).
    pub fn tcp_pose(&self, world: &PhysicsWorld) -> Pose {
        let m = PandaModel::get();
        *world.bodies[self.bodies[7]].position() * pose_f32(&(m.link7_to_hand * m.hand_to_tcp))
    }

    pub fn base_pose(&self, world: &PhysicsWorld) -> Pose {
        *world.bodies[self.bodies[0]].position()
    }
}
