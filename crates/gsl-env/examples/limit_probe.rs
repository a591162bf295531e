use gsl_env::faucet::generate;
use gsl_env::faucet::sim::{EffectorParams, ObjectPlan, Scene};
use rapier3d::prelude::*;
use std::sync::Arc;
fn main() {
    let idx: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let (_, obj) = generate(idx, 60, 0);
    let plan = Arc::new(ObjectPlan::new(&obj).unwrap());
    for j in &plan.joints {
        println!(
            "{} lower {} upper {} friction {} damping {}",
            j.name, j.lower, j.upper, j.friction, j.damping
        );
    }
    for (ji, j) in plan.joints.iter().enumerate() {
        let mut s = Scene::new(
            plan.clone(),
            Pose::IDENTITY,
            Vector::new(0.0, -0.3, 0.3),
            EffectorParams::default(),
            0.01,
        );
        let child = s.bodies[j.child_body];
        let axis = s.joint_frame(ji).rotation * Vector::X;
        for t in 0..200 {
            let b = &mut s.world.bodies[child];
            b.reset_torques(false);
            b.add_torque(axis * 0.1, true);
            s.step(Vector::new(0.0, -0.3, 0.3));
            if t % 40 == 0 {
                println!("{} t{t} {:?} dofs {:?}", j.name, s.joint_state(ji), s.dofs);
            }
        }
    }
}
