//! Prints the scripted expert's episode step by step: phase, effector, target angle, IK.
//! `cargo run --release -p gsl-env --example trace_expert -- <faucet index> [seed] [agent]`

use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::task::AgentKind;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::Env;
use std::sync::Arc;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let index: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let agent = if args.get(3).map(String::as_str) == Some("fingertip") {
        AgentKind::Fingertip
    } else {
        AgentKind::Panda
    };
    let suite = Arc::new(FaucetSuite::builtin(60, 0).expect("built-in suite"));
    let mut env = TurnFaucet::new(suite, TaskConfig::for_agent(agent));
    env.reset(seed, index).expect("reset");
    let mut expert = std::env::var("STYLE")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .map_or_else(Expert::default, |k| Expert::with_style(gsl_env::faucet::expert::STYLES[k]));
    for t in 0..200 {
        let a = expert.act(&env);
        let p = env.privileged().expect("episode");
        let s = env.step(&a).expect("step");
        let (angle, target) = env.target_joint().expect("episode");
        println!(
            "{t:>3} {:<12} a {a:.2?} ee [{:+.3} {:+.3} {:+.3}] grasp [{:+.3} {:+.3} {:+.3}] angle {:+.3}/{:+.3} r {:+.3} ik_fail {}",
            format!("{expert:?}").chars().skip(17).take(12).collect::<String>(),
            p.ee.x, p.ee.y, p.ee.z, p.grasp.x, p.grasp.y, p.grasp.z, angle, target, s.reward, env.ik_failures()
        );
        if t == 0 {
            println!(
                "    anchor {:+.3?} axis {:+.3?} radial {:+.3?} tangent {:+.3?} lever_arm {:.3}",
                p.anchor.to_array(),
                p.axis.to_array(),
                p.radial.to_array(),
                p.tangent.to_array(),
                p.lever_arm
            );
        }
        if std::env::var("QPOS").is_ok() {
            let scene = env.scene().expect("episode");
            let arm = scene.arm().expect("a Panda episode");
            let q = arm.qpos(&scene.world);
            let limits = gsl_env::panda::PandaModel::get().arm_limits();
            let margin: Vec<String> = (0..7)
                .map(|i| {
                    format!("{:+.2}({:.2})", q[i], (q[i] as f64 - limits[i].0).min(limits[i].1 - q[i] as f64))
                })
                .collect();
            println!("    qpos(margin) {}", margin.join(" "));
        }
        if std::env::var("CONTACTS").is_ok() {
            let scene = env.scene().expect("episode");
            let name = |c: rapier3d::prelude::ColliderHandle| {
                let parent = scene.world.colliders[c].parent().expect("attached");
                if let Some(i) = scene.bodies.iter().position(|&b| b == parent) {
                    return format!("object{i}");
                }
                if let Some(arm) = scene.arm() {
                    if let Some(i) = arm.bodies.iter().position(|&b| b == parent) {
                        return format!("arm{i}");
                    }
                }
                "other".to_string()
            };
            for pair in scene.world.narrow_phase.contact_pairs() {
                if pair.has_any_active_contact() {
                    print!("    contact {} - {}", name(pair.collider1), name(pair.collider2));
                    let c1 = &scene.world.colliders[pair.collider1];
                    if let Some(m) = pair.manifolds().first() {
                        if let Some(pt) = m.points.first() {
                            let w = c1.position().transform_point(pt.local_p1);
                            let n = m.data.normal;
                            print!(
                                " at [{:+.3} {:+.3} {:+.3}] normal [{:+.2} {:+.2} {:+.2}] impulse {:.3} ({} points)",
                                w.x, w.y, w.z, n.x, n.y, n.z, pt.data.impulse, m.points.len()
                            );
                        }
                    }
                }
            }
            println!();
        }
        if s.info.success {
            println!("success at step {t}");
            break;
        }
    }
}
