//! Step-by-step trace of the expert on one faucet: `--example expert_trace INDEX [SEED]`.
use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::Env;
use std::sync::Arc;

fn main() {
    let v: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let seed: u64 = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(v as u64);
    let suite = Arc::new(FaucetSuite::builtin(60, 0).unwrap());
    println!("{:?}", suite.variations[v].info);
    let mut env = TurnFaucet::new(suite, TaskConfig::default());
    env.reset(seed, v).unwrap();
    let mut ex = Expert::default();
    for t in 0..200 {
        let a = ex.act(&env);
        let p = env.privileged().unwrap();
        if t % 5 == 0 {
            let rel = p.ee - p.anchor;
            let rad = (rel - p.axis * rel.dot(p.axis)).length();
            let gr = p.grasp - p.anchor;
            let grr = (gr - p.axis * gr.dot(p.axis)).length();
            let sc = env.scene().unwrap();
            for pair in sc.world.narrow_phase.contact_pairs_with(
                sc.world.colliders[sc.world.bodies[sc.effector].colliders()[0]]
                    .parent()
                    .map(|_| sc.world.bodies[sc.effector].colliders()[0])
                    .unwrap(),
            ) {
                let other = if pair.collider1 == sc.world.bodies[sc.effector].colliders()[0] {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let ob = sc.world.colliders[other].parent().unwrap();
                let bi = sc.bodies.iter().position(|&b| b == ob);
                if pair.has_any_active_contact() {
                    for m in pair.manifolds() {
                        let c1 = &sc.world.colliders[pair.collider1];
                        let c2 = &sc.world.colliders[pair.collider2];
                        for pt in &m.points {
                            println!("  contact body {bi:?} normal {:.2?} p1 {:.3?} p2 {:.3?} dist {:.4} imp {:.4} timp {:?} shape1 {:?}", m.data.normal.to_array(), c1.position().transform_point(pt.local_p1).to_array(), c2.position().transform_point(pt.local_p2).to_array(), pt.dist, pt.data.impulse, pt.data.tangent_impulse, c1.shape().shape_type());
                        }
                    }
                }
            }
            println!("joint {:?} eevel {:.3?}", sc.joint_state(0), sc.effector_state().1.to_array());
            println!("ee_radius {rad:.3} grasp_radius {grr:.3} along {:.3}", (p.ee - p.grasp).dot(p.tangent));
            println!(
                "t{t:3} {:?} ee {:.3?} grasp {:.3?} tan {:.2?} out {:.2?} ang {:.2}/{:.2} a {:.2?}",
                ex,
                p.ee.to_array(),
                p.grasp.to_array(),
                p.tangent.to_array(),
                p.outward.to_array(),
                p.angle,
                p.target_angle,
                a
            );
        }
        let s = env.step(&a).unwrap();
        if s.terminated || s.truncated {
            println!("end t{t} success {}", s.info.success);
            break;
        }
    }
}
