//! The Panda TurnFaucet task: the arm in the simulator agrees with its kinematic model, the
//! drives hold and track, the observation is ManiSkill2's, episodes are reproducible, and bad
//! actions or settings are errors, not NaNs or panics.

use gsl_env::faucet::expert::{Expert, STYLES};
use gsl_env::faucet::task::{AgentKind, ObsMode};
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::panda::{Controller, PandaModel, ARM_DOF};
use gsl_env::{Env, EnvError};
use std::sync::{Arc, OnceLock};

fn suite() -> Arc<FaucetSuite> {
    static SUITE: OnceLock<Arc<FaucetSuite>> = OnceLock::new();
    SUITE.get_or_init(|| Arc::new(FaucetSuite::builtin(60, 0).unwrap())).clone()
}

fn env(cfg: TaskConfig) -> TurnFaucet {
    TurnFaucet::new(suite(), cfg)
}

fn panda() -> TaskConfig {
    TaskConfig::for_agent(AgentKind::Panda)
}

/// Index of an observation slot by name.
fn slot(cfg: &TaskConfig, name: &str) -> usize {
    cfg.obs_names().iter().position(|n| n == name).unwrap_or_else(|| panic!("no slot {name}"))
}

#[test]
fn default_task_is_maniskills_panda_with_a_40_float_observation() {
    let cfg = TaskConfig::default();
    assert_eq!(
        (cfg.agent, cfg.obs, cfg.controller),
        (AgentKind::Panda, ObsMode::Maniskill, Controller::PdEeDeltaPose)
    );
    // ManiSkill2's episode: 200 control steps, then truncated, never terminated on its own.
    let mut e = env(cfg.clone());
    e.reset(3, 0).unwrap();
    for t in 1..=200 {
        let s = e.step(&[0.0; 7]).unwrap();
        assert_eq!((s.truncated, s.terminated), (t == 200, false), "step {t}");
    }
    assert_eq!((e.obs_dim(), e.action_dim()), (40, 7));
    let obs = e.reset(3, 0).unwrap();
    assert_eq!(obs.len(), 40);
    // Base pose: ManiSkill2's (−0.56, 0, 0), identity quaternion (w first).
    let b = slot(&cfg, "base_pose_x");
    assert_eq!(&obs[b..b + 7], &[-0.56, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    // target_angle_diff is the whole way to go; angle_dist equals it at the start.
    let (angle, target) = e.target_joint().unwrap();
    let diff = obs[slot(&cfg, "target_angle_diff")];
    assert!((diff - (target - angle)).abs() < 1e-5);
    assert!((obs[slot(&cfg, "angle_dist")] - (target - angle)).abs() < 1e-5);
    // qpos near ManiSkill2's rest pose (noise 0.02 rad), fingers at 0.
    let q = slot(&cfg, "qpos_1");
    let rest = gsl_env::panda::REST_QPOS;
    for i in 0..ARM_DOF {
        assert!((obs[q + i] as f64 - rest[i]).abs() < 0.1, "joint {i}: {}", obs[q + i]);
    }
    let mut p = TaskConfig { obs: ObsMode::Privileged, ..cfg };
    assert_eq!(env(p.clone()).obs_dim(), 49);
    p.controller = Controller::PdJointDeltaPos;
    assert_eq!(env(p).action_dim(), 8);
}

#[test]
fn simulated_tcp_matches_the_kinematic_model() {
    let cfg = panda();
    let mut e = env(cfg.clone());
    let obs = e.reset(11, 5).unwrap();
    let q: Vec<f64> = obs[..ARM_DOF].iter().map(|&v| v as f64).collect();
    let fk = PandaModel::get().tcp_pose(&q);
    let t = slot(&cfg, "tcp_pose_x");
    let p = fk.translation.vector;
    let expected = [p.x - 0.56, p.y, p.z];
    for k in 0..3 {
        assert!((obs[t + k] as f64 - expected[k]).abs() < 1e-4, "tcp {k}: {} vs {}", obs[t + k], expected[k]);
    }
}

#[test]
fn drives_hold_still_and_track_a_commanded_step() {
    let cfg = panda();
    let t = slot(&cfg, "tcp_pose_x");
    let mut e = env(cfg);
    let start = e.reset(1, 2).unwrap();
    // Zero delta, gripper open: the arm stays within 5 mm of where it started.
    let mut obs = start.clone();
    for _ in 0..10 {
        obs = e.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]).unwrap().obs;
    }
    let moved = (0..3).map(|k| (obs[t + k] - start[t + k]).powi(2)).sum::<f32>().sqrt();
    assert!(moved < 0.005, "drifted {moved} m");
    // Half a step (5 cm) down the TCP's own z each control step (the gripper points down at
    // rest). The drives lag: a joint PD of stiffness 1e3 and damping 1e2 has a time constant of
    // d/k = 0.1 s, so each 50 ms step covers about 1 − e^(−0.5) ≈ 40% of its 5 cm (the next
    // target starts from where the TCP got to): ≈ 10 cm in 5 steps, never the whole 25 cm.
    let before = obs.clone();
    for _ in 0..5 {
        obs = e.step(&[0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0]).unwrap().obs;
    }
    let dz = obs[t + 2] - before[t + 2];
    let dxy = ((obs[t] - before[t]).powi(2) + (obs[t + 1] - before[t + 1]).powi(2)).sqrt();
    assert!(dz < -0.06 && dz > -0.25 && dxy < 0.02, "dz {dz} dxy {dxy}");
}

#[test]
fn joint_limits_hold_and_out_of_reach_commands_never_give_nan() {
    let limits = PandaModel::get().arm_limits();
    for controller in [Controller::PdJointDeltaPos, Controller::PdEeDeltaPose] {
        let cfg = TaskConfig { controller, ..panda() };
        let mut e = env(cfg.clone());
        e.reset(4, 7).unwrap();
        // Full push one way, far beyond the arm's reach and every joint's limit.
        let action = vec![1.0; cfg.action_dim()];
        for _ in 0..120 {
            let obs = e.step(&action).unwrap().obs;
            assert!(obs.iter().all(|v| v.is_finite()), "{controller:?}: {obs:?}");
            for i in 0..ARM_DOF {
                let q = obs[i] as f64;
                assert!(
                    q >= limits[i].0 - 0.02 && q <= limits[i].1 + 0.02,
                    "{controller:?} joint {i} at {q}"
                );
            }
        }
        if controller == Controller::PdEeDeltaPose {
            assert!(e.ik_failures() > 0, "a target 12 m away should be out of reach");
        }
    }
}

/// Observations and rewards of 30 seeded control steps with fixed actions, as bits.
fn seeded_trajectory(cfg: TaskConfig) -> Vec<u32> {
    let mut e = env(cfg);
    let mut out = e.reset(42, 9).unwrap();
    for t in 0..30 {
        let a: Vec<f32> = (0..7).map(|i| ((t * 7 + i) as f32 * 0.37).sin()).collect();
        let s = e.step(&a).unwrap();
        out.extend(s.obs);
        out.push(s.reward);
    }
    out.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn seeded_episodes_are_bit_identical() {
    assert_eq!(seeded_trajectory(panda()), seeded_trajectory(panda()));
}

#[test]
fn solver_iterations_reach_the_simulator() {
    let default = seeded_trajectory(panda());
    assert_eq!(panda().solver_iterations, 4, "rapier's default is the task's");
    assert_eq!(seeded_trajectory(TaskConfig { solver_iterations: 4, ..panda() }), default);
    let one = seeded_trajectory(TaskConfig { solver_iterations: 1, ..panda() });
    assert_ne!(one, default, "1 solver iteration simulated the same as 4");
    assert!(one.iter().all(|b| f32::from_bits(*b).is_finite()));
}

#[test]
fn pgs_iterations_reach_the_simulator() {
    let default = seeded_trajectory(panda());
    assert_eq!(panda().pgs_iterations, 1, "rapier's default is the task's");
    assert_eq!(seeded_trajectory(TaskConfig { pgs_iterations: 1, ..panda() }), default);
    let four = seeded_trajectory(TaskConfig { solver_iterations: 1, pgs_iterations: 4, ..panda() });
    let one = seeded_trajectory(TaskConfig { solver_iterations: 1, ..panda() });
    assert_ne!(four, one, "4 PGS iterations simulated the same as 1");
    assert!(four.iter().all(|b| f32::from_bits(*b).is_finite()));
}

#[test]
fn bad_actions_and_settings_are_errors_naming_what_is_wrong() {
    let mut e = env(panda());
    e.reset(0, 0).unwrap();
    let err = e.step(&[0.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("faucet-0000") && msg.contains("step 1") && msg.contains("NaN"), "{msg}");
    assert!(matches!(e.step(&[0.0; 3]), Err(EnvError::ActionLength { got: 3, expected: 7 })));
    let wrong = TaskConfig { controller: Controller::PdEeDeltaPos, ..panda() };
    let msg = wrong.validate().unwrap_err().to_string();
    assert!(msg.contains("pd_ee_delta_pose") && msg.contains("pd_joint_delta_pos"), "{msg}");
    let msg = env(wrong).reset(0, 0).unwrap_err().to_string();
    assert!(msg.contains("does not drive agent 'panda'"), "{msg}");
    let wrong =
        TaskConfig { controller: Controller::PdJointDeltaPos, ..TaskConfig::for_agent(AgentKind::Fingertip) };
    assert!(wrong.validate().unwrap_err().to_string().contains("valid: pd_ee_delta_pos"));
    let bad = TaskConfig { substeps: 0, ..panda() };
    // Typed: the key and its value, for a caller to act on.
    assert!(
        matches!(bad.validate(), Err(gsl_env::Error::Value { key: "substeps", ref value, .. }) if value == "0"),
        "{:?}",
        bad.validate()
    );
    assert_eq!(bad.validate().unwrap_err().to_string(), "substeps = 0 must be between 1 and 1000");
}

/// One episode of `expert` from `reset(seed, v)`: the rewards and whether it succeeded.
fn expert_episode(e: &mut TurnFaucet, expert: &mut Expert, seed: u64, v: usize) -> (Vec<f32>, bool) {
    e.reset(seed, v).unwrap();
    let mut rewards = Vec::new();
    for _ in 0..200 {
        let st = e.step(&expert.act(e)).unwrap();
        rewards.push(st.reward);
        if st.info.success {
            return (rewards, true);
        }
    }
    (rewards, false)
}

/// The expert bar on one faucet of each family in the default run (faucets at ≥ 90% in
/// `gsl env rollout all --episodes 10`; the whole suite is the ignored test below).
#[test]
fn expert_turns_one_faucet_of_each_family_with_the_arm() {
    let s = suite();
    for (id, family) in [
        ("faucet-0002", "lever"),
        ("faucet-0010", "rotating-spout"),
        ("faucet-0043", "two-knob"),
        ("faucet-0030", "wall-mounted"),
        ("faucet-0055", "curved-spout"),
    ] {
        let v = s.index_of(id).unwrap();
        assert_eq!(s.variations[v].info.as_ref().unwrap().family.name(), family);
        let mut e = env(panda());
        let ok = (0..4).filter(|&seed| expert_episode(&mut e, &mut Expert::default(), seed, v).1).count();
        assert!(ok >= 3, "{id} ({family}): expert succeeded {ok}/4");
    }
}

/// The planning expert's premise: a rehearsal is the episode. Following the style it chose,
/// without planning, replays its episode reward for reward; and where its plain script fails,
/// it does at least as well.
#[test]
fn expert_rehearsal_replays_the_episode() {
    let s = suite();
    let v = s.index_of("faucet-0007").unwrap(); // two-knob: the plain script fails here
    let mut e = env(panda());
    for seed in 0..2 {
        let mut planner = Expert::default();
        let (planned, planned_ok) = expert_episode(&mut e, &mut planner, seed, v);
        let (replayed, replayed_ok) =
            expert_episode(&mut e, &mut Expert::with_style(planner.style()), seed, v);
        assert_eq!(planned, replayed, "seed {seed}: style {:?}", planner.style());
        assert_eq!(planned_ok, replayed_ok);
        let (_, plain_ok) = expert_episode(&mut e, &mut Expert::with_style(STYLES[0]), seed, v);
        assert!(planned_ok || !plain_ok, "seed {seed}: the plain script succeeded, the planner not");
    }
}

/// The twisting style: the curved spout's side knob on 0049 (a horizontal axis, a 2.2 rad turn)
/// defeated every pushing style (0 of 10 episodes with the 17 of them); closing the fingers round
/// the knob's body and turning the wrist, a finger's side behind the fin, takes it to its target.
#[test]
fn twisting_turns_a_side_knob_that_pushing_does_not() {
    let s = suite();
    let v = s.index_of("faucet-0049").unwrap();
    let twist = *STYLES.iter().find(|st| st.twist).expect("a twisting style");
    let mut e = env(panda());
    let twisted =
        (0..4).filter(|&seed| expert_episode(&mut e, &mut Expert::with_style(twist), seed, v).1).count();
    let pushed =
        (0..4).filter(|&seed| expert_episode(&mut e, &mut Expert::with_style(STYLES[0]), seed, v).1).count();
    assert!(twisted >= 3, "twist: {twisted}/4");
    assert_eq!(pushed, 0, "the plain push succeeded {pushed}/4: the test no longer shows the twist's use");
}

/// The bar for the arm's expert: ≥ 90% success on at least 54 of the 60 faucets (54 with
/// the 24 styles, see `docs/results.md`; about 20 min on one core):
/// `cargo test -p gsl-env --release --test panda -- --ignored`.
#[test]
#[ignore]
fn expert_masters_the_suite_with_the_arm() {
    let s = suite();
    let mut good = 0;
    let mut failing = Vec::new();
    for v in 0..s.len() {
        let mut e = env(panda());
        let mut ok = 0;
        for seed in 0..10 {
            e.reset(seed, v).unwrap();
            let mut expert = Expert::default();
            for _ in 0..200 {
                if e.step(&expert.act(&e)).unwrap().info.success {
                    ok += 1;
                    break;
                }
            }
        }
        if ok >= 9 {
            good += 1;
        } else {
            failing.push(format!("{} {ok}/10", s.variations[v].id));
        }
    }
    assert!(good >= 54, "{good}/60 at >= 90%; below: {failing:?}");
}
