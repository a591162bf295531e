//! Our Pendulum against trajectories recorded from Gymnasium's Pendulum-v1 itself.

use gsl_env::pendulum::Pendulum;
use gsl_env::Env;

#[derive(serde::Deserialize)]
struct Case {
    th: f64,
    thdot: f64,
    actions: Vec<f64>,
    obs: Vec<[f64; 3]>,
    rewards: Vec<f64>,
}

#[derive(serde::Deserialize)]
struct Fixture {
    cases: Vec<Case>,
}

#[test]
fn matches_gymnasium_step_by_step() {
    let fx: Fixture = serde_json::from_str(include_str!("fixtures/pendulum.json")).unwrap();
    for (ci, c) in fx.cases.iter().enumerate() {
        let mut env = Pendulum::new();
        env.set_state(c.th, c.thdot);
        for (t, &a) in c.actions.iter().enumerate() {
            // Gymnasium casts the action to float32 first, as we do.
            let s = env.step(&[a as f32]).unwrap();
            for k in 0..3 {
                assert!(
                    (f64::from(s.obs[k]) - c.obs[t][k]).abs() < 1e-5,
                    "case {ci} step {t} obs {k}: {} vs {}",
                    s.obs[k],
                    c.obs[t][k]
                );
            }
            assert!(
                (f64::from(s.reward) - c.rewards[t]).abs() < 1e-4 * (1.0 + c.rewards[t].abs()),
                "case {ci} step {t} reward"
            );
        }
    }
}

#[test]
fn episodes_last_200_steps_and_resets_are_seeded() {
    let mut env = Pendulum::new();
    let a = env.reset(3, 0).unwrap();
    assert_eq!(a, env.reset(3, 0).unwrap());
    assert_ne!(a, env.reset(4, 0).unwrap());
    for t in 1..=200 {
        let s = env.step(&[0.5]).unwrap();
        assert_eq!(s.truncated, t == 200);
        assert!(!s.terminated);
    }
    assert!(env.reset(0, 1).is_err());
    assert_eq!(env.action_bound(), 2.0);
}
