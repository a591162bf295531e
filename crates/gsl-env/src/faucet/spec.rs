//! Articulated objects as URDF describes them: links with shapes, joints between them.
//! The generator produces these, the URDF writer serialises them, the loader parses them back,
//! and the simulator builds a rapier scene from them.

use crate::geometry::TriMesh;
use rapier3d::math::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A pose as URDF writes it: translation, then roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Origin {
    pub xyz: [f32; 3],
    pub rpy: [f32; 3],
}

impl Origin {
    pub fn at(xyz: [f32; 3]) -> Origin {
        Origin { xyz, rpy: [0.0; 3] }
    }
    pub fn rotation(&self) -> Rotation {
        let [r, p, y] = self.rpy;
        Rotation::from_euler(rapier3d::glamx::EulerRot::ZYX, y, p, r)
    }
    pub fn pose(&self) -> Pose {
        Pose::from_parts(Vector::from(self.xyz), self.rotation())
    }
    /// The origin whose rotation takes the z axis to `dir` (for cylinders along a segment).
    pub fn z_towards(xyz: [f32; 3], dir: Vector) -> Origin {
        let d = dir.normalize();
        let yaw = d.y.atan2(d.x);
        let pitch = (d.x * d.x + d.y * d.y).sqrt().atan2(d.z);
        Origin { xyz, rpy: [0.0, pitch, yaw] }
    }
    /// The origin with the given rotation, as roll-pitch-yaw.
    pub fn from_rotation(xyz: [f32; 3], rot: Rotation) -> Origin {
        let (y, p, r) = rot.to_euler(rapier3d::glamx::EulerRot::ZYX);
        Origin { xyz, rpy: [r, p, y] }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Geometry {
    /// Full side lengths.
    Box {
        size: [f32; 3],
    },
    /// Along the local z axis, as URDF.
    Cylinder {
        radius: f32,
        length: f32,
    },
    Sphere {
        radius: f32,
    },
    /// A triangle mesh file, relative to the URDF's folder; as a collision shape, the simulator
    /// decomposes it into convex parts.
    Mesh {
        filename: String,
        scale: [f32; 3],
    },
    /// One convex piece of a convex-decomposed collision mesh (a part of a `mobility_cvx.urdf`
    /// mesh): the simulator takes its convex hull as it is.
    ConvexMesh {
        filename: String,
        scale: [f32; 3],
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    pub origin: Origin,
    pub geometry: Geometry,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Link {
    pub name: String,
    /// Collision shapes; primitives, or meshes that the simulator decomposes into convex parts.
    pub collision: Vec<Shape>,
    /// Visual shapes: what point clouds are sampled from.
    pub visual: Vec<Shape>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum JointKind {
    Fixed,
    /// Turns about the axis within [lower, upper] rad.
    Revolute {
        lower: f32,
        upper: f32,
    },
    /// Turns about the axis without limits.
    Continuous,
    /// Slides along the axis within [lower, upper] m.
    Prismatic {
        lower: f32,
        upper: f32,
    },
}

impl JointKind {
    /// URDF's name for the kind.
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Revolute { .. } => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic { .. } => "prismatic",
        }
    }
    /// Whether the joint turns (a handle on it can be a switch).
    pub fn turns(self) -> bool {
        matches!(self, JointKind::Revolute { .. } | JointKind::Continuous)
    }
    /// The joint's range (infinite for a continuous joint; 0 for a fixed one).
    pub fn range(self) -> (f32, f32) {
        match self {
            JointKind::Fixed => (0.0, 0.0),
            JointKind::Revolute { lower, upper } | JointKind::Prismatic { lower, upper } => (lower, upper),
            JointKind::Continuous => (f32::NEG_INFINITY, f32::INFINITY),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: String,
    pub child: String,
    /// Pose of the child link's frame in the parent link's frame at joint angle 0.
    pub origin: Origin,
    /// Unit rotation axis in the joint (child) frame.
    pub axis: [f32; 3],
    /// Viscous damping, N·m·s/rad.
    pub damping: f32,
    /// Dry friction, N·m: the torque needed to move the joint at all.
    pub friction: f32,
}

/// One articulated object: a tree of links joined by fixed and revolute joints, some of whose
/// revolute joints are switches (the handles a task may ask to turn).
#[derive(Debug, Clone, PartialEq)]
pub struct ArticulatedObject {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    /// Names of the turning joints that are switches, in order.
    pub switches: Vec<String>,
    /// Mesh data for every `Geometry::Mesh` filename used by the links.
    pub meshes: BTreeMap<String, TriMesh>,
}

impl ArticulatedObject {
    /// Scales every shape, mesh and joint origin by `s` (joint dynamics stay as they are).
    pub fn scale_geometry(&mut self, s: f32) {
        let scale_shape = |sh: &mut Shape| {
            sh.origin.xyz = sh.origin.xyz.map(|v| v * s);
            match &mut sh.geometry {
                Geometry::Box { size } => *size = size.map(|v| v * s),
                Geometry::Cylinder { radius, length } => {
                    *radius *= s;
                    *length *= s;
                }
                Geometry::Sphere { radius } => *radius *= s,
                Geometry::Mesh { scale, .. } | Geometry::ConvexMesh { scale, .. } => {
                    *scale = scale.map(|v| v * s)
                }
            }
        };
        for l in &mut self.links {
            l.collision.iter_mut().for_each(scale_shape);
            l.visual.iter_mut().for_each(scale_shape);
        }
        for j in &mut self.joints {
            j.origin.xyz = j.origin.xyz.map(|v| v * s);
            if let JointKind::Prismatic { lower, upper } = &mut j.kind {
                *lower *= s;
                *upper *= s;
            }
        }
    }

    /// Moves the whole object by `by` in its own frame (the root link's shapes and the joints
    /// hanging from it).
    pub fn translate(&mut self, by: [f32; 3]) {
        let root = self.root().name.clone();
        let add = |xyz: &mut [f32; 3]| (0..3).for_each(|k| xyz[k] += by[k]);
        if let Some(l) = self.links.iter_mut().find(|l| l.name == root) {
            l.collision.iter_mut().chain(l.visual.iter_mut()).for_each(|sh| add(&mut sh.origin.xyz));
        }
        for j in self.joints.iter_mut().filter(|j| j.parent == root) {
            add(&mut j.origin.xyz);
        }
    }

    pub fn link(&self, name: &str) -> Option<&Link> {
        self.links.iter().find(|l| l.name == name)
    }
    pub fn joint(&self, name: &str) -> Option<&Joint> {
        self.joints.iter().find(|j| j.name == name)
    }
    /// The link that is nobody's child.
    pub fn root(&self) -> &Link {
        self.links
            .iter()
            .find(|l| !self.joints.iter().any(|j| j.child == l.name))
            .expect("validated objects have a root")
    }
    /// Pose of each link in the object frame with every joint at angle `angle_of(joint)`.
    pub fn link_poses(&self, angle_of: impl Fn(&Joint) -> f32) -> BTreeMap<String, Pose> {
        let mut poses = BTreeMap::new();
        poses.insert(self.root().name.clone(), Pose::IDENTITY);
        // Joints may be listed in any order: sweep until every reachable link is placed.
        let mut progress = true;
        while progress {
            progress = false;
            for j in &self.joints {
                if poses.contains_key(&j.child) {
                    continue;
                }
                if let Some(parent) = poses.get(&j.parent).copied() {
                    let turn = match j.kind {
                        JointKind::Revolute { .. } | JointKind::Continuous => {
                            Pose::from_rotation(Rotation::from_axis_angle(Vector::from(j.axis), angle_of(j)))
                        }
                        JointKind::Prismatic { .. } => {
                            Pose::from_translation(Vector::from(j.axis) * angle_of(j))
                        }
                        JointKind::Fixed => Pose::IDENTITY,
                    };
                    poses.insert(j.child.clone(), parent * j.origin.pose() * turn);
                    progress = true;
                }
            }
        }
        poses
    }
}
