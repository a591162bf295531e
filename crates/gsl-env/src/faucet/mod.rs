//! The TurnFaucet suite: procedural faucets, their URDF + OBJ form, and the task on rapier3d.

pub mod curated;
pub mod error;
pub mod generator;
pub mod mesh;
pub mod spec;

pub use generator::{faucet_id, generate, Family, FaucetInfo, SuiteVersion};
pub use mesh::ObjError;
pub use spec::{ArticulatedObject, Geometry, Joint, JointKind, Link, Origin, Shape, TriMesh};

use rapier3d::math::Vector;

/// The whole visual surface in the object frame with every joint at angle 0: what point
/// clouds are sampled from.
pub fn surface_mesh(obj: &ArticulatedObject) -> TriMesh {
    let poses = obj.link_poses(|_| 0.0);
    let mut out = TriMesh::default();
    for link in &obj.links {
        let Some(pose) = poses.get(&link.name) else { continue };
        for shape in &link.visual {
            let local = match mesh::primitive_mesh(shape) {
                Some(m) => m,
                None => match &shape.geometry {
                    Geometry::Mesh { filename, scale } | Geometry::ConvexMesh { filename, scale } => {
                        let Some(m) = obj.meshes.get(filename) else { continue };
                        let o = shape.origin.pose();
                        let s = Vector::from(*scale);
                        let mut t = TriMesh::default();
                        t.append(m, |p| o.transform_point(p * s));
                        t
                    }
                    _ => unreachable!("primitive_mesh covers primitives"),
                },
            };
            out.append(&local, |p| pose.transform_point(p));
        }
    }
    out
}

/// Axis-aligned bounds of the rest-pose surface.
pub fn bounds(obj: &ArticulatedObject) -> (Vector, Vector) {
    let m = surface_mesh(obj);
    let mut lo = Vector::splat(f32::INFINITY);
    let mut hi = Vector::splat(f32::NEG_INFINITY);
    for &p in &m.vertices {
        lo = lo.min(Vector::from(p));
        hi = hi.max(Vector::from(p));
    }
    (lo, hi)
}

pub mod config;
pub mod sim;
pub mod suite;
pub mod task;
pub use error::{PlanError, SuiteError, TaskError};
pub use task::{FaucetSuite, TaskConfig, TurnFaucet, Variation};
pub mod expert;
pub mod urdf;
