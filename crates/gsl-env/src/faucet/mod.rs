//! The TurnFaucet suite: procedural faucets, their URDF + OBJ form, and the task on rapier3d.
//! This file is the facade: the modules, and the names most callers want.

pub mod config;
pub mod curated;
pub mod expert;
pub mod generator;
pub mod mesh;
pub mod sim;
pub mod spec;
pub mod suite;
pub mod task;
pub mod urdf;

pub use crate::geometry::TriMesh;
pub use generator::{faucet_id, generate, Family, FaucetInfo, SuiteVersion};
pub use mesh::{bounds, surface_mesh};
pub use spec::{ArticulatedObject, Geometry, Joint, JointKind, Link, Origin, Shape};
pub use task::{FaucetSuite, TaskConfig, TurnFaucet, Variation};
