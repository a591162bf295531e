//! The faucets' surfaces: the mesh of a primitive shape and the whole object's surface.

use super::spec::{ArticulatedObject, Geometry, Shape};
use crate::geometry::TriMesh;
use rapier3d::math::Vector;

/// The whole visual surface in the object frame with every joint at angle 0: what point
/// clouds are sampled from.
pub fn surface_mesh(obj: &ArticulatedObject) -> TriMesh {
    let poses = obj.link_poses(|_| 0.0);
    let mut out = TriMesh::default();
    for link in &obj.links {
        let Some(pose) = poses.get(&link.name) else { continue };
        for shape in &link.visual {
            let local = match primitive_mesh(shape) {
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
    surface_mesh(obj).bounds()
}

/// The mesh of a primitive shape in its link's frame (meshes are looked up by the caller).
pub fn primitive_mesh(shape: &Shape) -> Option<TriMesh> {
    let local = match &shape.geometry {
        Geometry::Box { size } => TriMesh::cuboid(*size),
        Geometry::Cylinder { radius, length } => TriMesh::cylinder(*radius, *length),
        Geometry::Sphere { radius } => TriMesh::sphere(*radius),
        Geometry::Mesh { .. } | Geometry::ConvexMesh { .. } => return None,
    };
    let pose = shape.origin.pose();
    let mut out = TriMesh::default();
    out.append(&local, |v| pose.transform_point(v));
    Some(out)
}
