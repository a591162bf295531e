//! The Panda as its URDF describes it: the kinematic chain (joint origins, axes, limits), link
//! inertias and collision shapes. Parsed once from the vendored ManiSkill2 model
//! (`assets/panda/`, compiled into the binary so a fresh clone needs no download).

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::sync::OnceLock;

const URDF: &str = include_str!("../../assets/panda/panda_v2.urdf");
/// Collision meshes by the file name the URDF gives.
const MESHES: [(&str, &[u8]); 9] = [
    ("link0.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/link0.stl")),
    ("link1.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/link1.stl")),
    ("link2.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/link2.stl")),
    ("link3.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/link3.stl")),
    ("link4.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/link4.stl")),
    ("link5.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/link5.stl")),
    ("link6.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/link6.stl")),
    ("link7.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/link7.stl")),
    ("hand.stl", include_bytes!("../../assets/panda/franka_description/meshes/collision/hand.stl")),
];

/// Arm joints, gripper joints.
pub const ARM_DOF: usize = 7;
pub const DOF: usize = 9;
/// ManiSkill2's rest pose for TurnFaucet (`_initialize_agent`), fingers open.
pub const REST_QPOS: [f64; DOF] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.57, 0.785, 0.0, 0.0];

/// One collision shape in its link's frame.
#[derive(Debug, Clone)]
pub enum CollisionShape {
    /// Vertices of a mesh; the simulator uses their convex hull (as PhysX does for SAPIEN).
    Hull(Vec<[f32; 3]>),
    /// Half extents.
    Cuboid([f32; 3]),
}

/// Mass, centre of mass and inertia tensor of a link, in its frame.
#[derive(Debug, Clone, Copy)]
pub struct Inertial {
    pub mass: f64,
    pub com: Isometry3<f64>,
    /// Row-major inertia tensor in the `com` frame.
    pub inertia: [[f64; 3]; 3],
}

#[derive(Debug, Clone)]
pub struct LinkModel {
    pub name: String,
    pub inertial: Inertial,
    pub collision: Vec<(Isometry3<f64>, CollisionShape)>,
    /// The same shapes as triangle meshes in the link's frame (the STL itself, not its hull),
    /// for drawing.
    pub meshes: Vec<(Isometry3<f64>, crate::geometry::TriMesh)>,
}

/// A moving joint of the chain: child frame = parent frame · origin · motion(axis, q).
#[derive(Debug, Clone)]
pub struct JointModel {
    pub name: String,
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub lower: f64,
    pub upper: f64,
    pub prismatic: bool,
}

/// The whole robot: base link, seven arm joints with their child links, the hand fixed to
/// link 7, two prismatic fingers, the TCP frame.
#[derive(Debug, Clone)]
pub struct PandaModel {
    /// `links[0]` is the base (link0), `links[i]` the child of `joints[i - 1]` for the arm,
    /// then the hand (fixed to link 7), the left and the right finger.
    pub links: Vec<LinkModel>,
    /// Seven arm joints, then the two finger joints (parents: the hand).
    pub joints: Vec<JointModel>,
    /// Hand frame in link 7's frame (joint8 · hand_joint).
    pub link7_to_hand: Isometry3<f64>,
    /// TCP frame in the hand's frame (0.1034 m along z).
    pub hand_to_tcp: Isometry3<f64>,
}

pub const HAND: usize = 8;
pub const LEFT_FINGER: usize = 9;
pub const RIGHT_FINGER: usize = 10;

fn pose(p: &crate::urdf_xml::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy;
    Isometry3::from_parts(
        Translation3::from(Vector3::from(p.xyz)),
        UnitQuaternion::from_euler_angles(r, pi, y),
    )
}

/// A vendored STL as a triangle mesh.
fn stl_mesh(bytes: &[u8]) -> crate::geometry::TriMesh {
    let mut cursor = std::io::Cursor::new(bytes);
    let mesh = stl_io::read_stl(&mut cursor).expect("vendored STL parses");
    crate::geometry::TriMesh {
        vertices: mesh.vertices.iter().map(|v| v.0).collect(),
        triangles: mesh.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect(),
    }
}

impl PandaModel {
    /// The vendored model, parsed once per process.
    pub fn get() -> &'static PandaModel {
        static MODEL: OnceLock<PandaModel> = OnceLock::new();
        MODEL.get_or_init(|| PandaModel::parse(URDF))
    }

    /// The model from the vendored URDF. It is compiled in, not user input, and
    /// `tests/panda.rs` loads it: a missing joint, link or mesh here is a bug in the build, so
    /// it panics naming it instead of returning an error no caller could act on.
    fn parse(text: &str) -> PandaModel {
        use crate::urdf_xml::{self, Geometry, JointType};
        let robot = urdf_xml::read(text).expect("the vendored Panda URDF parses");
        let joint = |name: &str| {
            robot
                .joints
                .iter()
                .find(|j| j.name == name)
                .unwrap_or_else(|| panic!("vendored Panda: no joint {name}"))
        };
        let link = |name: &str| -> LinkModel {
            let l = robot
                .links
                .iter()
                .find(|l| l.name == name)
                .unwrap_or_else(|| panic!("vendored Panda: no link {name}"));
            let li = l.inertial.clone().unwrap_or_default();
            let [ixx, ixy, ixz, iyy, iyz, izz] = li.inertia;
            let inertial = Inertial {
                mass: li.mass,
                com: pose(&li.origin),
                inertia: [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]],
            };
            let (mut collision, mut meshes) = (Vec::new(), Vec::new());
            for c in &l.collisions {
                let (shape, mesh) = match &c.geometry {
                    Geometry::Box { size } => (
                        CollisionShape::Cuboid(size.map(|s| (s / 2.0) as f32)),
                        crate::geometry::TriMesh::cuboid(size.map(|s| s as f32)),
                    ),
                    Geometry::Mesh { filename, .. } => {
                        let file = filename.rsplit('/').next().unwrap_or(filename);
                        let bytes = MESHES
                            .iter()
                            .find(|(n, _)| *n == file)
                            .unwrap_or_else(|| panic!("vendored Panda: mesh {filename} not vendored"))
                            .1;
                        let mesh = stl_mesh(bytes);
                        (CollisionShape::Hull(mesh.vertices.clone()), mesh)
                    }
                    other => panic!("vendored Panda: link {name}: unexpected collision geometry {other:?}"),
                };
                collision.push((pose(&c.origin), shape));
                meshes.push((pose(&c.origin), mesh));
            }
            LinkModel { name: name.into(), inertial, collision, meshes }
        };
        let moving = |name: &str| -> JointModel {
            let j = joint(name);
            JointModel {
                name: name.into(),
                origin: pose(&j.origin),
                axis: Unit::new_normalize(Vector3::from(j.axis)),
                lower: j.limit.map_or(0.0, |l| l.0),
                upper: j.limit.map_or(0.0, |l| l.1),
                prismatic: j.kind == JointType::Prismatic,
            }
        };
        let mut links = vec![link("panda_link0")];
        let mut joints = Vec::new();
        for i in 1..=7 {
            joints.push(moving(&format!("panda_joint{i}")));
            links.push(link(&format!("panda_link{i}")));
        }
        links.push(link("panda_hand"));
        links.push(link("panda_leftfinger"));
        links.push(link("panda_rightfinger"));
        joints.push(moving("panda_finger_joint1"));
        joints.push(moving("panda_finger_joint2"));
        let link7_to_hand = pose(&joint("panda_joint8").origin) * pose(&joint("panda_hand_joint").origin);
        let hand_to_tcp = pose(&joint("panda_hand_tcp_joint").origin);
        PandaModel { links, joints, link7_to_hand, hand_to_tcp }
    }

    pub fn arm_limits(&self) -> [(f64, f64); ARM_DOF] {
        std::array::from_fn(|i| (self.joints[i].lower, self.joints[i].upper))
    }

    /// Poses of link1..link7 in the base frame for arm angles `q`.
    pub fn arm_link_poses(&self, q: &[f64]) -> [Isometry3<f64>; ARM_DOF] {
        let mut t = Isometry3::identity();
        std::array::from_fn(|i| {
            let j = &self.joints[i];
            t = t * j.origin * UnitQuaternion::from_axis_angle(&j.axis, q[i]);
            t
        })
    }

    /// TCP pose in the base frame.
    pub fn tcp_pose(&self, q: &[f64]) -> Isometry3<f64> {
        self.arm_link_poses(q)[ARM_DOF - 1] * self.link7_to_hand * self.hand_to_tcp
    }

    /// TCP pose and the geometric Jacobian (rows: linear velocity, angular velocity, both in
    /// the base frame; columns: the seven arm joints).
    pub fn tcp_jacobian(&self, q: &[f64]) -> (Isometry3<f64>, nalgebra::SMatrix<f64, 6, ARM_DOF>) {
        let links = self.arm_link_poses(q);
        let tcp = links[ARM_DOF - 1] * self.link7_to_hand * self.hand_to_tcp;
        let p = tcp.translation.vector;
        let mut jac = nalgebra::SMatrix::<f64, 6, ARM_DOF>::zeros();
        for (i, l) in links.iter().enumerate() {
            // Joint i turns link i+1 about its own axis, through its own origin.
            let z = l.rotation * self.joints[i].axis.into_inner();
            let lin = z.cross(&(p - l.translation.vector));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        (tcp, jac)
    }

    /// Damped least-squares inverse kinematics of the TCP (Levenberg–Marquardt steps, joint limits
    /// enforced by projection after each step), starting from `q0`. `None` when the pose is not
    /// reached within 0.1 mm and 1 mrad: ManiSkill2's controller then holds the current joints.
    /// Never returns a non-finite angle.
    pub fn inverse_kinematics(&self, target: &Isometry3<f64>, q0: &[f64]) -> Option<[f64; ARM_DOF]> {
        const MAX_ITERATIONS: usize = 100;
        const DAMPING: f64 = 1e-4;
        /// Largest change of one joint per iteration: keeps the linearisation honest.
        const MAX_STEP: f64 = 0.2;
        let limits = self.arm_limits();
        let mut q: [f64; ARM_DOF] = std::array::from_fn(|i| q0[i].clamp(limits[i].0, limits[i].1));
        if !target.translation.vector.iter().all(|v| v.is_finite())
            || !target.rotation.coords.iter().all(|v| v.is_finite())
        {
            return None;
        }
        for _ in 0..MAX_ITERATIONS {
            let (tcp, jac) = self.tcp_jacobian(&q);
            let e_pos = target.translation.vector - tcp.translation.vector;
            let e_rot = (target.rotation * tcp.rotation.inverse()).scaled_axis();
            if e_pos.norm() < 1e-4 && e_rot.norm() < 1e-3 {
                return Some(q);
            }
            let mut e = nalgebra::Vector6::zeros();
            e.fixed_rows_mut::<3>(0).copy_from(&e_pos);
            e.fixed_rows_mut::<3>(3).copy_from(&e_rot);
            let jjt = jac * jac.transpose() + nalgebra::Matrix6::identity() * DAMPING;
            let chol = jjt.cholesky()?;
            let dq = jac.transpose() * chol.solve(&e);
            let biggest = dq.amax();
            let scale = if biggest > MAX_STEP { MAX_STEP / biggest } else { 1.0 };
            for i in 0..ARM_DOF {
                q[i] = (q[i] + dq[i] * scale).clamp(limits[i].0, limits[i].1);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    /// Franka's published kinematics (modified Denavit–Hartenberg, from the Franka Control
    /// Interface documentation): a, d, alpha per joint, then the flange 0.107 m along z,
    /// the hand turned −45° about z, the TCP 0.1034 m further. Independent of the URDF.
    fn dh_tcp(q: &[f64]) -> Isometry3<f64> {
        let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
        let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
        let alpha = [0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2];
        let mut t = Isometry3::identity();
        for i in 0..7 {
            // Modified DH: Rot_x(alpha) Trans_x(a) Rot_z(theta) Trans_z(d).
            t = t
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha[i])
                * Translation3::new(a[i], 0.0, 0.0)
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[i])
                * Translation3::new(0.0, 0.0, d[i]);
        }
        t * Translation3::new(0.0, 0.0, 0.107)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_4)
            * Translation3::new(0.0, 0.0, 0.1034)
    }

    #[test]
    fn urdf_chain_matches_published_kinematics() {
        let m = PandaModel::get();
        let mut rng = 12345u64;
        let mut next = || {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200 {
            let q: Vec<f64> = m.arm_limits().iter().map(|&(lo, hi)| lo + (hi - lo) * next()).collect();
            let (a, b) = (m.tcp_pose(&q), dh_tcp(&q));
            assert!((a.translation.vector - b.translation.vector).norm() < 1e-9, "{q:?}");
            assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
        }
    }

    #[test]
    fn rest_pose_tcp_is_where_maniskill_puts_it() {
        // ManiSkill2's rest pose: the TCP about 0.31 m in front of the base, 0.48 m up, the
        // gripper pointing straight down (computed by the DH table above, not by the URDF).
        let m = PandaModel::get();
        let tcp = m.tcp_pose(&REST_QPOS);
        let p = tcp.translation.vector;
        let expected = dh_tcp(&REST_QPOS).translation.vector;
        assert!((p - expected).norm() < 1e-9);
        assert!((p.x - 0.3069).abs() < 2e-3 && p.y.abs() < 1e-3 && (p.z - 0.4866).abs() < 2e-3, "{p}");
        let down = tcp.rotation * Vector3::z();
        assert!(down.z < -0.999, "gripper z axis {down}");
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let m = PandaModel::get();
        let q = [0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.5];
        let (tcp, jac) = m.tcp_jacobian(&q);
        for i in 0..7 {
            let mut q2 = q;
            q2[i] += 1e-6;
            let t2 = m.tcp_pose(&q2);
            let dv = (t2.translation.vector - tcp.translation.vector) / 1e-6;
            let dw = (t2.rotation * tcp.rotation.inverse()).scaled_axis() / 1e-6;
            assert!((dv - jac.fixed_view::<3, 1>(0, i)).norm() < 1e-4);
            assert!((dw - jac.fixed_view::<3, 1>(3, i)).norm() < 1e-4);
        }
    }

    #[test]
    fn ik_reaches_poses_in_reachable_space_and_respects_limits() {
        let m = PandaModel::get();
        let limits = m.arm_limits();
        let mut seed = 99u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut reached = 0;
        for _ in 0..100 {
            // A reachable target: forward kinematics of a perturbed rest pose.
            let q_goal: Vec<f64> =
                (0..7).map(|i| (REST_QPOS[i] + 0.6 * next()).clamp(limits[i].0, limits[i].1)).collect();
            let target = m.tcp_pose(&q_goal);
            if let Some(q) = m.inverse_kinematics(&target, &REST_QPOS) {
                let got = m.tcp_pose(&q);
                assert!((got.translation.vector - target.translation.vector).norm() < 5e-3);
                assert!(got.rotation.angle_to(&target.rotation) < 0.05);
                for i in 0..7 {
                    assert!(q[i] >= limits[i].0 && q[i] <= limits[i].1);
                }
                reached += 1;
            }
        }
        // Every target here is reachable by construction; a local solver from the rest pose
        // may still miss a few that need a different branch.
        assert!(reached >= 95, "reached {reached} of 100");
    }

    #[test]
    fn ik_out_of_reach_or_nan_gives_none_never_nan() {
        let m = PandaModel::get();
        let far = Isometry3::translation(3.0, 0.0, 0.5);
        assert!(m.inverse_kinematics(&far, &REST_QPOS).is_none());
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.5);
        assert!(m.inverse_kinematics(&nan, &REST_QPOS).is_none());
        // At the straight-up singularity, a small move still gives finite joints.
        let q0 = [0.0; 7];
        let mut straight = q0;
        straight[3] = -0.0698;
        let target = m.tcp_pose(&straight) * Translation3::new(0.01, 0.0, 0.0);
        if let Some(q) = m.inverse_kinematics(&target, &straight) {
            assert!(q.iter().all(|v| v.is_finite()));
        }
    }
}
