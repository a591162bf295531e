//! Point-cloud features for GSL-PCD (§5.1): surface sampling, the building blocks of
//! PointNet++ (farthest-point sampling, ball query), and a shape-distribution descriptor.

pub mod cloud;
pub mod corpus;
pub mod descriptor;
pub mod error;
pub mod mesh;
pub mod npy;
pub mod ply;
pub mod pointnet2;
pub mod pretrain;

pub use cloud::{
    ball_query, farthest_point_sample, load_points, normalize_unit_sphere, sample_surface, Point,
};
pub use error::GeometryError;
pub use mesh::Mesh;
