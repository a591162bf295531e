use gsl_env::faucet::sim::{EffectorParams, ObjectPlan, Scene};
use gsl_env::faucet::generate;
use rapier3d::prelude::*;
use std::sync::Arc;
fn main() {
    let (_, obj) = generate(2, 60, 0);
    let plan = Arc::new(ObjectPlan::new(&obj).unwrap());
    println!("{:?}", plan.joints);
    let mut s = Scene::new(plan, Pose::IDENTITY, Vector::new(0.0, -0.3, 0.3), EffectorParams::default(), 0.01);
    let child = s.bodies[1];
    for t in 0..300 {
        let b = &mut s.world.bodies[child];
        b.reset_torques(false);
        b.add_torque(Vector::new(0.0, 0.0, -0.2), true);
        s.step(Vector::new(0.0, -0.3, 0.3));
        if t % 30 == 0 { println!("t{t} {:?}", s.joint_state(0)); }
    }
}
