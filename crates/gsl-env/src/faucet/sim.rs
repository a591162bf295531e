//! A rapier3d scene of one articulated object and a floating end-effector.
//!
//! Every revolute joint is a multibody (reduced-coordinate) joint with limits, viscous damping
//! and dry friction on its degree of freedom, so a handle stops where the pusher leaves it.
//! Links joined by fixed joints are merged into one rigid body. There is no gravity: handles
//! hold their angle by friction, and the end-effector floats.

use super::spec::{ArticulatedObject, Geometry, JointKind};
use crate::geometry::TriMesh;
use crate::Error;
use rapier3d::prelude::*;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Collision membership: the object's links, and the end-effector.
const OBJECT: Group = Group::GROUP_1;
const EFFECTOR: Group = Group::GROUP_2;
/// Density of moving parts, kg/m³ (brass-plated plastic).
const HANDLE_DENSITY: f32 = 1_000.0;

/// One rigid body of the object: the merged links, their collision shapes in the body frame.
#[derive(Clone)]
pub struct BodyPlan {
    /// Links merged into this body.
    pub links: Vec<String>,
    /// Pose of the body frame in the object frame at rest (all joints at 0).
    pub rest_pose: Pose,
    pub shapes: Vec<(Pose, SharedShape)>,
    /// Rest-pose surface mesh in the body frame (for grasp points and distances).
    pub mesh: TriMesh,
}

/// A moving joint of the object between two bodies: revolute (limits infinite when continuous)
/// or prismatic.
#[derive(Clone, Debug)]
pub struct JointPlan {
    pub name: String,
    /// Slides along its axis instead of turning about it.
    pub prismatic: bool,
    pub parent_body: usize,
    pub child_body: usize,
    /// Joint frame in each body's frame; the frame's x axis is the rotation axis.
    pub frame_in_parent: Pose,
    pub frame_in_child: Pose,
    /// Range (rad or m); ±infinity for a continuous joint.
    pub lower: f32,
    pub upper: f32,
    pub damping: f32,
    pub friction: f32,
}

/// Everything that does not change between episodes: built once per object (convex
/// decomposition of meshes is costly), shared by every environment that simulates it.
#[derive(Clone)]
pub struct ObjectPlan {
    pub name: String,
    pub bodies: Vec<BodyPlan>,
    pub joints: Vec<JointPlan>,
    /// Index into `joints` of each switch.
    pub switches: Vec<usize>,
}

/// The rotation taking the x axis onto `axis` (shortest arc).
fn x_to(axis: Vector) -> Rotation {
    Rotation::from_rotation_arc(Vector::X, axis.normalize())
}

/// parry's convex decomposition (VHACD), or None where it finds no part with volume (parry's
/// own `SharedShape::convex_decomposition` would panic building an empty compound).
fn convex_parts(vertices: &[Vector], triangles: &[[u32; 3]]) -> Option<SharedShape> {
    use rapier3d::parry::transformation::vhacd::{VHACDParameters, VHACD};
    let decomp = VHACD::decompose(&VHACDParameters::default(), vertices, triangles, true);
    let parts: Vec<(Pose, SharedShape)> = decomp
        .compute_exact_convex_hulls(vertices, triangles)
        .into_iter()
        .filter_map(|(v, i)| SharedShape::convex_mesh(v, &i).map(|c| (Pose::IDENTITY, c)))
        .collect();
    (!parts.is_empty()).then(|| SharedShape::compound(parts))
}

impl ObjectPlan {
    pub fn new(obj: &ArticulatedObject) -> Result<ObjectPlan, Error> {
        let rest = obj.link_poses(|_| 0.0);
        // Union-find over fixed joints: each class becomes one body, rooted at its topmost link.
        let mut body_of: BTreeMap<String, usize> = BTreeMap::new();
        let mut bodies: Vec<BodyPlan> = Vec::new();
        let mut order: Vec<String> = vec![obj.root().name.clone()];
        let mut i = 0;
        while i < order.len() {
            let name = order[i].clone();
            for j in obj.joints.iter().filter(|j| j.parent == name) {
                order.push(j.child.clone());
            }
            i += 1;
        }
        for name in &order {
            let parent_joint = obj.joints.iter().find(|j| &j.child == name);
            let merged_into = match parent_joint {
                Some(j) if matches!(j.kind, JointKind::Fixed) => Some(body_of[&j.parent]),
                _ => None,
            };
            let b = match merged_into {
                Some(b) => b,
                None => {
                    bodies.push(BodyPlan {
                        links: Vec::new(),
                        rest_pose: rest[name],
                        shapes: Vec::new(),
                        mesh: TriMesh::default(),
                    });
                    bodies.len() - 1
                }
            };
            body_of.insert(name.clone(), b);
            let link_in_body = bodies[b].rest_pose.inverse() * rest[name];
            let link = obj.link(name).expect("validated");
            let body = &mut bodies[b];
            body.links.push(name.clone());
            for shape in &link.collision {
                let pose = link_in_body * shape.origin.pose();
                let (collider_pose, s) = match &shape.geometry {
                    Geometry::Box { size } => {
                        (pose, SharedShape::cuboid(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0))
                    }
                    // rapier's cylinders run along y, URDF's along z.
                    Geometry::Cylinder { radius, length } => (
                        pose * Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)),
                        SharedShape::cylinder(length / 2.0, *radius),
                    ),
                    Geometry::Sphere { radius } => (pose, SharedShape::ball(*radius)),
                    Geometry::Mesh { filename, scale } | Geometry::ConvexMesh { filename, scale } => {
                        let m = obj
                            .meshes
                            .get(filename)
                            .ok_or_else(|| Error::MeshNotLoaded { mesh: filename.clone() })?;
                        let s = Vector::from(*scale);
                        let verts: Vec<Vector> = m.vertices.iter().map(|&v| Vector::from(v) * s).collect();
                        let shape = if matches!(shape.geometry, Geometry::ConvexMesh { .. }) {
                            SharedShape::convex_hull(&verts)
                        } else {
                            convex_parts(&verts, &m.triangles)
                        };
                        let shape = shape.ok_or_else(|| Error::NoVolume {
                            link: name.to_string(),
                            mesh: filename.clone(),
                        })?;
                        (pose, shape)
                    }
                };
                body.shapes.push((collider_pose, s));
            }
            for shape in &link.visual {
                if let Some(m) = super::mesh::primitive_mesh(shape) {
                    body.mesh.append(&m, |p| link_in_body.transform_point(p));
                } else if let Geometry::Mesh { filename, scale } = &shape.geometry {
                    if let Some(m) = obj.meshes.get(filename) {
                        let (o, s) = (shape.origin.pose(), Vector::from(*scale));
                        body.mesh.append(m, |p| link_in_body.transform_point(o.transform_point(p * s)));
                    }
                }
            }
        }
        let mut joints = Vec::new();
        let mut switches = Vec::new();
        for j in &obj.joints {
            if j.kind == JointKind::Fixed {
                continue;
            }
            let (lower, upper) = j.kind.range();
            let (pb, cb) = (body_of[&j.parent], body_of[&j.child]);
            let parent_link_in_body = bodies[pb].rest_pose.inverse() * rest[&j.parent];
            let child_link_in_body = bodies[cb].rest_pose.inverse() * rest[&j.child];
            let r = Pose::from_rotation(x_to(Vector::from(j.axis)));
            if obj.switches.contains(&j.name) {
                switches.push(joints.len());
            }
            joints.push(JointPlan {
                name: j.name.clone(),
                prismatic: matches!(j.kind, JointKind::Prismatic { .. }),
                parent_body: pb,
                child_body: cb,
                frame_in_parent: parent_link_in_body * j.origin.pose() * r,
                frame_in_child: child_link_in_body * r,
                lower,
                upper,
                damping: j.damping,
                friction: j.friction,
            });
        }
        Ok(ObjectPlan { name: obj.name.clone(), bodies, joints, switches })
    }
}

/// End-effector: a floating ball driven by a force PD controller towards a target point.
#[derive(Debug, Clone, Copy)]
pub struct EffectorParams {
    pub radius: f32,
    pub mass: f32,
    /// PD gains as accelerations: a = kp (target − p) − kd v.
    pub kp: f32,
    pub kd: f32,
    pub max_force: f32,
    pub friction: f32,
}

impl Default for EffectorParams {
    fn default() -> Self {
        EffectorParams { radius: 0.01, mass: 0.3, kp: 400.0, kd: 40.0, max_force: 30.0, friction: 0.2 }
    }
}

/// How the object's parts move: the fingertip task keeps the generator's per-faucet joint
/// dynamics and light handles in zero gravity; the Panda task applies ManiSkill2's settings to
/// every object (`_load_articulations`, `_set_switch_links`) under gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectPhysics {
    /// kg/m³ of every moving part.
    pub density: f32,
    pub gravity: f32,
    /// (friction, damping) of every switch joint; `None` keeps the object's own.
    pub switch_dynamics: Option<(f32, f32)>,
    /// (friction, damping) of every other joint; `None` keeps the object's own.
    pub other_dynamics: Option<(f32, f32)>,
    /// Contact friction of the object's surfaces.
    pub friction: f32,
}

impl ObjectPhysics {
    pub const FINGERTIP: ObjectPhysics = ObjectPhysics {
        density: HANDLE_DENSITY,
        gravity: 0.0,
        switch_dynamics: None,
        other_dynamics: None,
        friction: 0.8,
    };
    /// ManiSkill2 TurnFaucet-v0: density 8,000; every joint friction 1.0 and damping 10, switches
    /// 0.1 and 2; SAPIEN's default material (friction 0.3); gravity 9.81.
    pub const MANISKILL: ObjectPhysics = ObjectPhysics {
        density: 8_000.0,
        gravity: 9.81,
        switch_dynamics: Some((0.1, 2.0)),
        other_dynamics: Some((1.0, 10.0)),
        friction: crate::panda::arm::LINK_FRICTION,
    };
}

/// What acts on the object.
pub enum Agent {
    /// The floating ball and its settings.
    Fingertip { body: RigidBodyHandle, params: EffectorParams },
    /// A Panda arm.
    Panda(Box<crate::panda::Arm>),
}

/// A live scene.
pub struct Scene {
    pub world: PhysicsWorld,
    pub plan: Arc<ObjectPlan>,
    pub bodies: Vec<RigidBodyHandle>,
    pub joints: Vec<MultibodyJointHandle>,
    /// Degree-of-freedom index of each joint in its multibody.
    pub dofs: Vec<usize>,
    pub agent: Agent,
    pub base_pose: Pose,
}

/// Collision membership: the object's links, the agent, the ground.
const GROUND: Group = Group::GROUP_3;

fn new_world(dt: f32, gravity: f32) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -gravity);
    world.integration_parameters.dt = dt;
    // Handles are centimetres across: rapier's defaults are tuned for metre-sized bodies
    // (2 cm speculative margin, contacts recycled until a pair moves 5 cm), which here
    // leave stale "ghost" contacts that stop the fingertip short of the surface.
    // A length unit of 10 cm scales those to 2 mm and 5 mm.
    world.integration_parameters.length_unit = 0.1;
    world
}

/// Inserts the object at `base_pose` with every joint at its lower limit.
fn insert_object(
    world: &mut PhysicsWorld,
    plan: &ObjectPlan,
    base_pose: Pose,
    physics: &ObjectPhysics,
) -> (Vec<RigidBodyHandle>, Vec<MultibodyJointHandle>, Vec<usize>) {
    let object_groups = InteractionGroups::new(OBJECT, EFFECTOR, InteractionTestMode::And);
    let mut bodies = Vec::new();
    for (i, b) in plan.bodies.iter().enumerate() {
        let builder =
            if i == 0 { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::dynamic().can_sleep(false) };
        let h = world.insert_body(builder.pose(base_pose * b.rest_pose));
        for (pose, shape) in &b.shapes {
            world.insert_collider(
                ColliderBuilder::new(shape.clone())
                    .position(*pose)
                    .density(physics.density)
                    .friction(physics.friction)
                    .collision_groups(object_groups),
                Some(h),
            );
        }
        bodies.push(h);
    }
    let mut joints = Vec::new();
    for j in &plan.joints {
        let (mask, axis) = if j.prismatic {
            (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX)
        } else {
            (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX)
        };
        let mut joint =
            GenericJointBuilder::new(mask).local_frame1(j.frame_in_parent).local_frame2(j.frame_in_child);
        if j.lower.is_finite() && j.upper.is_finite() {
            joint = joint.limits(axis, [j.lower, j.upper]);
        }
        let h = world
            .multibody_joints
            .insert(bodies[j.parent_body], bodies[j.child_body], joint, true)
            .expect("object joints form a tree");
        joints.push(h);
    }
    // Collapse the fixed root to zero degrees of freedom, then set each joint's state.
    let mut dofs = Vec::new();
    for (i, (j, &h)) in plan.joints.iter().zip(&joints).enumerate() {
        let (mb, link) = world.multibody_joints.get_mut(h).expect("just inserted");
        mb.forward_kinematics(&world.bodies, true);
        let dof = mb.link(link).expect("link").assembly_id();
        let own = (j.friction, j.damping);
        let (friction, damping) = if plan.switches.contains(&i) {
            physics.switch_dynamics.unwrap_or(own)
        } else {
            physics.other_dynamics.unwrap_or(own)
        };
        mb.damping_mut()[dof] = damping;
        mb.frictions_mut()[dof] = friction;
        if j.lower.is_finite() && j.lower != 0.0 {
            let mut disp = vec![0.0; mb.ndofs()];
            disp[dof] = j.lower;
            mb.apply_displacements(&disp);
        }
        dofs.push(dof);
    }
    for &h in &joints {
        let (mb, _) = world.multibody_joints.get_mut(h).expect("inserted");
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
    }
    (bodies, joints, dofs)
}

impl Scene {
    /// Places the object at `base_pose` with every joint at its lower limit, the effector at
    /// `effector_at`. `dt` is the physics step.
    pub fn new(
        plan: Arc<ObjectPlan>,
        base_pose: Pose,
        effector_at: Vector,
        effector: EffectorParams,
        dt: f32,
    ) -> Scene {
        let physics = ObjectPhysics::FINGERTIP;
        let mut world = new_world(dt, physics.gravity);
        let (bodies, joints, dofs) = insert_object(&mut world, &plan, base_pose, &physics);
        let ee = world.insert_body(
            RigidBodyBuilder::dynamic().translation(effector_at).lock_rotations().can_sleep(false),
        );
        world.insert_collider(
            ColliderBuilder::ball(effector.radius)
                .mass(effector.mass)
                .friction(effector.friction)
                // A fingertip slides along a handle: a high friction would wedge it against a
                // rotating bar (the contact cannot slide radially while pushing tangentially).
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(InteractionGroups::new(EFFECTOR, OBJECT, InteractionTestMode::And)),
            Some(ee),
        );
        Scene {
            world,
            plan,
            bodies,
            joints,
            dofs,
            agent: Agent::Fingertip { body: ee, params: effector },
            base_pose,
        }
    }

    /// The object at `base_pose` (lower limits), a Panda with its base at `robot_base` and joint
    /// positions `qpos`, the ground plane under both.
    pub fn with_panda(
        plan: Arc<ObjectPlan>,
        base_pose: Pose,
        robot_base: Pose,
        qpos: &[f64; crate::panda::DOF],
        colliders: crate::panda::ArmColliders,
        dt: f32,
    ) -> Scene {
        let physics = ObjectPhysics::MANISKILL;
        let mut world = new_world(dt, physics.gravity);
        let (bodies, joints, dofs) = insert_object(&mut world, &plan, base_pose, &physics);
        let ground = world.insert_body(RigidBodyBuilder::fixed());
        world.insert_collider(
            ColliderBuilder::new(SharedShape::halfspace(Vector::Z))
                .friction(physics.friction)
                .collision_groups(InteractionGroups::new(GROUND, EFFECTOR, InteractionTestMode::And)),
            Some(ground),
        );
        let arm = crate::panda::Arm::insert(
            &mut world,
            robot_base,
            qpos,
            InteractionGroups::new(EFFECTOR, OBJECT | GROUND, InteractionTestMode::And),
            colliders,
            crate::panda::DriveParams::default(),
        );
        Scene { world, plan, bodies, joints, dofs, agent: Agent::Panda(Box::new(arm)), base_pose }
    }

    pub fn arm(&self) -> Option<&crate::panda::Arm> {
        match &self.agent {
            Agent::Panda(a) => Some(a),
            Agent::Fingertip { .. } => None,
        }
    }

    /// Angle and angular velocity of joint `j`.
    pub fn joint_state(&self, j: usize) -> (f32, f32) {
        let (mb, link) = self.world.multibody_joints.get(self.joints[j]).expect("joint");
        let l = mb.link(link).expect("link");
        let angle = l.joint().coords()[3];
        let vel = mb.joint_velocity(l)[0];
        (angle, vel)
    }

    /// World pose of joint `j`'s frame on the child side (x = axis).
    pub fn joint_frame(&self, j: usize) -> Pose {
        let plan = &self.plan.joints[j];
        *self.world.bodies[self.bodies[plan.parent_body]].position() * plan.frame_in_parent
    }

    pub fn body_pose(&self, b: usize) -> Pose {
        *self.world.bodies[self.bodies[b]].position()
    }

    /// The world centre of mass of body `b`.
    pub fn body_center_of_mass(&self, b: usize) -> Vector {
        self.world.bodies[self.bodies[b]].center_of_mass()
    }

    /// Position and velocity of the effector: the fingertip's centre, or the Panda's TCP.
    pub fn effector_state(&self) -> (Vector, Vector) {
        match &self.agent {
            Agent::Fingertip { body, .. } => {
                let b = &self.world.bodies[*body];
                (b.translation(), b.linvel())
            }
            Agent::Panda(arm) => {
                let tcp = arm.tcp_pose(&self.world).translation;
                let b = &self.world.bodies[arm.bodies[7]];
                (tcp, b.velocity_at_point(tcp))
            }
        }
    }

    /// Advances one physics step with the fingertip's PD pulling towards `target` (the Panda's
    /// drives keep the targets last set with [`crate::panda::Arm::set_targets`]).
    pub fn step(&mut self, target: Vector) {
        if let Agent::Fingertip { body, params: p } = &self.agent {
            let b = &mut self.world.bodies[*body];
            let (pos, vel) = (b.translation(), b.linvel());
            let force = ((target - pos) * p.kp - vel * p.kd) * p.mass;
            b.reset_forces(false);
            b.add_force(force.clamp_length_max(p.max_force), true);
        }
        self.world.step();
    }

    /// Distance from the agent's surface to the nearest collider of body `b` (0 in contact):
    /// the fingertip ball's surface, or the nearer of the Panda's two fingers (exact distance
    /// between their collision boxes and the body's convex parts, where ManiSkill2 takes the
    /// nearest pair among 256 points sampled on each).
    pub fn effector_distance_to_body(&self, b: usize) -> f32 {
        let body = &self.world.bodies[self.bodies[b]];
        match &self.agent {
            Agent::Fingertip { params, .. } => {
                let (pos, _) = self.effector_state();
                let d = body
                    .colliders()
                    .iter()
                    .map(|&c| {
                        let col = &self.world.colliders[c];
                        col.shape().distance_to_point(col.position(), pos, true)
                    })
                    .fold(f32::INFINITY, f32::min);
                (d - params.radius).max(0.0)
            }
            Agent::Panda(arm) => {
                let mut best = f32::INFINITY;
                for &fc in arm.finger_colliders.iter().flatten() {
                    let f = &self.world.colliders[fc];
                    for &c in body.colliders() {
                        let col = &self.world.colliders[c];
                        if let Ok(d) = rapier3d::parry::query::distance(
                            f.position(),
                            f.shape(),
                            col.position(),
                            col.shape(),
                        ) {
                            best = best.min(d.distance);
                        }
                    }
                }
                best.max(0.0)
            }
        }
    }
}
