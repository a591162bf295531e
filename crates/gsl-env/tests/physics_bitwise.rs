//! Our rapier3d (vendor/rapier3d: upstream 0.36.1 with the arm's mass matrix on each link's
//! leading block of dofs, its LU factored in place, one solve per dof's unit rows, the hulls'
//! AABBs eight points at a time, hulls far from the ground not walked for a contact; see
//! vendor/README.md) simulates the Panda task bit for bit as
//! upstream does, with rapier's mass matrix at every solver iteration
//! (`mass_matrix_per_step = false`; the Panda's default is once per step, its own bits below).
//!
//! The spec is upstream's output: `UPSTREAM_BITS` and `UPSTREAM_LONG_BITS` were recorded by
//! this test with the `[patch.crates-io]` line of the workspace `Cargo.toml` removed (plain
//! rapier3d 0.36.1 from crates.io; the one line of `faucet/task.rs` that sets our rapier's
//! `multibody_mass_matrix_per_step` left out too, as plain rapier has no such field), on x86-64
//! Linux. A different target or libm may change the bits of both builds alike; re-record them
//! the same way then (`GSL_RECORD_BITS=1 cargo test --release -p gsl-env --test physics_bitwise
//! -- --nocapture` prints the long set's bits), never from the patched build.

use gsl_env::faucet::expert::{Expert, STYLES};
use gsl_env::faucet::task::AgentKind;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::Env;
use std::sync::Arc;

/// FNV-1a over the bits of every observation and reward of scripted episodes on four faucets:
/// contact-rich (the fingers close on the handle and turn it), so any change to the arm's
/// dynamics shows within a few steps.
fn trajectory_bits(task: TaskConfig) -> u64 {
    let suite = Arc::new(FaucetSuite::builtin(4, 0).unwrap());
    let mut env = TurnFaucet::new(suite, task);
    let mut bytes = Vec::new();
    let mut eat = |x: f32| bytes.extend_from_slice(&x.to_bits().to_le_bytes());
    for v in 0..4 {
        let mut expert = Expert::with_style(STYLES[0]);
        let obs = env.reset(7, v).unwrap();
        obs.iter().for_each(|&x| eat(x));
        for _ in 0..60 {
            let step = env.step(&expert.act(&env)).unwrap();
            step.obs.iter().for_each(|&x| eat(x));
            eat(step.reward);
        }
    }
    gsl_seed::fingerprint(&bytes)
}

const UPSTREAM_BITS: u64 = 0x8307_f98b_5ecf_c399;

/// Uniform draws in [-1, 1) from a xorshift stream: the same numbers on every machine, unlike
/// a library generator whose algorithm may change between versions.
fn uniform_stream(mut state: u64) -> impl FnMut() -> f32 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    }
}

/// Longer episodes, half of them random actions (every joint driven towards and into its
/// limits, the fingers slammed open and shut), so the limit rows and the pivoting of the arm's
/// LU are exercised too: 6 faucets, 150 control steps each.
fn long_trajectory_bits(task: TaskConfig) -> u64 {
    let suite = Arc::new(FaucetSuite::builtin(6, 0).unwrap());
    let mut env = TurnFaucet::new(suite, task);
    let mut bytes = Vec::new();
    let mut eat = |x: f32| bytes.extend_from_slice(&x.to_bits().to_le_bytes());
    let mut uniform = uniform_stream(0x9e37_79b9_7f4a_7c15);
    for v in 0..6 {
        let mut expert = Expert::with_style(STYLES[0]);
        let obs = env.reset(11, v).unwrap();
        obs.iter().for_each(|&x| eat(x));
        for _ in 0..150 {
            let action = if v % 2 == 0 {
                expert.act(&env)
            } else {
                (0..env.action_dim()).map(|_| uniform()).collect()
            };
            let step = env.step(&action).unwrap();
            step.obs.iter().for_each(|&x| eat(x));
            eat(step.reward);
            if step.terminated || step.truncated {
                break;
            }
        }
    }
    gsl_seed::fingerprint(&bytes)
}

const UPSTREAM_LONG_BITS: u64 = 0x2ef4_13ee_1b4a_55ac;

/// The Panda task with rapier's own mass-matrix schedule: what upstream simulates.
fn rapiers_schedule() -> TaskConfig {
    TaskConfig { mass_matrix_per_step: false, ..TaskConfig::for_agent(AgentKind::Panda) }
}

#[test]
fn panda_trajectories_are_bitwise_upstream_rapiers() {
    let bits = trajectory_bits(rapiers_schedule());
    assert_eq!(bits, UPSTREAM_BITS, "trajectory bits {bits:#018x} differ from upstream rapier3d 0.36.1's");
}

#[test]
fn long_panda_trajectories_are_bitwise_upstream_rapiers() {
    let bits = long_trajectory_bits(rapiers_schedule());
    if std::env::var_os("GSL_RECORD_BITS").is_some() {
        println!("long trajectory bits: {bits:#018x}");
    }
    assert_eq!(
        bits, UPSTREAM_LONG_BITS,
        "long trajectory bits {bits:#018x} differ from upstream rapier3d 0.36.1's"
    );
}

/// The Panda's default physics, the mass matrix once per step (`[task] mass_matrix_per_step`,
/// the one setting of our rapier that changes the dynamics). No outside spec exists for it:
/// these bits were recorded from the build that made it the default (`GSL_RECORD_BITS=1`), so
/// that a later patch cannot change the default's trajectories, and with them every record
/// made on it, without this test saying so.
const PER_STEP_LONG_BITS: u64 = 0x6e96_9f84_d467_80ae;

#[test]
fn the_panda_default_builds_the_mass_matrix_once_per_step() {
    let default = TaskConfig::for_agent(AgentKind::Panda);
    assert!(default.mass_matrix_per_step);
    // The option reaches the solver: the bits move off upstream's.
    assert_ne!(trajectory_bits(default.clone()), UPSTREAM_BITS, "mass_matrix_per_step did not reach rapier");
    let bits = long_trajectory_bits(default);
    if std::env::var_os("GSL_RECORD_BITS").is_some() {
        println!("per-step long trajectory bits: {bits:#018x}");
    }
    assert_eq!(bits, PER_STEP_LONG_BITS, "the default's long trajectory bits {bits:#018x} changed");
}

/// Our rapier's convex-hull AABB (every moving collider's broad-phase box, every step) is
/// parry's `point_cloud_aabb_ref` bit for bit, on hulls of every size around the block of 8 and
/// on poses with every sign of rotation and translation.
#[test]
fn hull_aabbs_are_parrys_bits() {
    use rapier3d::math::{Pose, Rotation, Vector};
    use rapier3d::parry::bounding_volume::details::point_cloud_aabb_ref;
    let same_bits = |pose: &Pose, pts: &[Vector], case: &str| {
        let (ours, parrys) = (rapier3d::geometry::hull_aabb(pose, pts), point_cloud_aabb_ref(pose, pts));
        for (a, b) in [(ours.mins, parrys.mins), (ours.maxs, parrys.maxs)] {
            for k in 0..3 {
                assert_eq!(a[k].to_bits(), b[k].to_bits(), "{case} ({} points), axis {k}", pts.len());
            }
        }
    };
    let mut uniform = uniform_stream(0x2545_f491_4f6c_dd1d);
    for case in 0..400 {
        let n = 1 + case % 41;
        let pts: Vec<Vector> = (0..n).map(|_| Vector::new(uniform(), uniform(), uniform()) * 0.2).collect();
        let axis = Vector::new(uniform(), uniform(), uniform()).normalize();
        let rotation = Rotation::from_axis_angle(axis, uniform() * 3.2);
        let pose = Pose::from_parts(Vector::new(uniform(), uniform(), uniform()), rotation);
        same_bits(&pose, &pts, &format!("case {case}"));
    }
    // A bound where −0 and +0 tie, which the order the points are met in decides: x = +0 at
    // point 2 and −0 at point 9, which one by one is met last and in blocks of 8 shares a lane
    // with nothing after it (parry's bound: −0). The pose is the identity with the signs of
    // zero that carry a −0 through the transform.
    let pose = Pose::from_parts(Vector::new(-0.0, 0.0, 0.0), Rotation::from_xyzw(-0.0, 0.0, 0.0, 1.0));
    let pts: Vec<Vector> = (0..17)
        .map(|i| {
            let x = if i == 2 {
                0.0
            } else if i == 9 {
                -0.0
            } else {
                0.5
            };
            Vector::new(x, 0.01 * (i + 1) as f32, -0.1)
        })
        .collect();
    assert_eq!(point_cloud_aabb_ref(&pose, &pts).mins.x.to_bits(), (-0.0f32).to_bits());
    same_bits(&pose, &pts, "zeros");
}

/// Our rapier skips parry's half-space contact for a hull too far from the ground to touch it
/// (`halfspace_gap`, every arm link's ground pair at almost every step), leaving the manifold
/// parry leaves. Hulls dropped and spun onto the ground from just above it move bit for bit as
/// under parry's own code at every step (the reference world's dispatcher is a chain of two
/// default ones, which our rapier never skips), and their pairs hold the same manifolds: the same
/// number of points, the same normals. The drops cover both sides: steps the skip could take and
/// steps in contact, with the ground second in some pairs and first in others.
#[test]
fn hulls_near_the_ground_move_with_parrys_bits() {
    use rapier3d::parry::query::{DefaultQueryDispatcher, QueryDispatcher};
    use rapier3d::prelude::*;
    let mut uniform = uniform_stream(0x9e37_79b9_7f4a_7c15);
    let (mut apart_steps, mut touching_steps) = (0, 0);
    for case in 0..16 {
        let pts: Vec<Vector> =
            (0..10 + 3 * case).map(|_| Vector::new(uniform(), uniform(), uniform() * 0.5) * 0.06).collect();
        let hull = SharedShape::convex_hull(&pts).expect("a hull of random points");
        let axis = Vector::new(uniform(), uniform(), uniform()).normalize();
        let rotation = Rotation::from_axis_angle(axis, uniform() * 3.2);
        let start = Pose::from_parts(Vector::new(uniform(), uniform(), 0.3 + 0.25 * uniform()), rotation);
        let (spin, rise) = (Vector::new(uniform(), uniform(), uniform()) * 4.0, uniform());
        let ground_first = case % 2 == 0;
        let world = |reference: bool| {
            let mut w = PhysicsWorld::new();
            w.gravity = Vector::new(0.0, 0.0, -9.81);
            w.integration_parameters.dt = 0.002;
            if reference {
                w.narrow_phase =
                    NarrowPhase::with_query_dispatcher(DefaultQueryDispatcher.chain(DefaultQueryDispatcher));
            }
            let ground = |w: &mut PhysicsWorld| {
                let g = w.insert_body(RigidBodyBuilder::fixed());
                w.insert_collider(ColliderBuilder::new(SharedShape::halfspace(Vector::Z)), Some(g));
            };
            if ground_first {
                ground(&mut w);
            }
            let b = w.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(start)
                    .angvel(spin)
                    .linvel(Vector::Z * rise)
                    .can_sleep(false),
            );
            w.insert_collider(ColliderBuilder::new(hull.clone()).density(500.0), Some(b));
            if !ground_first {
                ground(&mut w);
            }
            (w, b)
        };
        let ((mut ours, b), (mut parrys, _)) = (world(false), world(true));
        for step in 0..400 {
            ours.step();
            parrys.step();
            let (p, q) = (ours.bodies[b].position(), parrys.bodies[b].position());
            let bits = |p: &Pose| {
                let (t, r) = (p.translation, p.rotation);
                [t.x, t.y, t.z, r.x, r.y, r.z, r.w].map(f32::to_bits)
            };
            assert_eq!(bits(p), bits(q), "case {case}, step {step}: the hull's pose");
            let manifolds = |w: &PhysicsWorld| {
                let pair = w.narrow_phase.contact_pairs().next().expect("the hull's pair with the ground");
                pair.manifolds()
                    .iter()
                    .map(|m| {
                        (
                            m.points.len(),
                            m.local_n1.to_array().map(f32::to_bits),
                            m.local_n2.to_array().map(f32::to_bits),
                        )
                    })
                    .collect::<Vec<_>>()
            };
            let (m, n) = (manifolds(&ours), manifolds(&parrys));
            assert_eq!(m, n, "case {case}, step {step}: the pair's manifolds");
            if m.iter().any(|m| m.0 > 0) {
                touching_steps += 1;
            } else {
                apart_steps += 1;
            }
        }
    }
    assert!(
        apart_steps > 1000 && touching_steps > 1000,
        "{apart_steps} steps apart, {touching_steps} touching"
    );
}
