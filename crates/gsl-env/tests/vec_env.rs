use gsl_env::faucet::task::AgentKind;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::{EnvError, VecEnv};
use std::sync::Arc;

fn vec_env(b: usize, subset: Vec<usize>, seed: u64) -> VecEnv<TurnFaucet> {
    let suite = Arc::new(FaucetSuite::builtin(12, 3).unwrap());
    let cfg = TaskConfig { max_steps: 20, ..TaskConfig::for_agent(AgentKind::Fingertip) };
    let envs = (0..b).map(|_| TurnFaucet::new(suite.clone(), cfg.clone())).collect();
    VecEnv::new(envs, subset, seed).unwrap()
}

fn actions(t: usize, b: usize) -> Vec<f32> {
    (0..b * 3).map(|i| (((t * 31 + i * 17) % 200) as f32 / 100.0) - 1.0).collect()
}

#[test]
fn auto_resets_draw_only_from_the_subset_and_report_episodes() {
    let mut v = vec_env(4, vec![2, 5], 0);
    let mut finished = Vec::new();
    for t in 0..70 {
        let s = v.step(&actions(t, 4)).unwrap();
        assert_eq!(s.obs.len(), 4 * v.obs_dim());
        for (i, info) in s.infos.iter().enumerate() {
            assert!([2, 5].contains(&info.variation));
            assert_eq!(s.final_obs[i].is_some(), s.terminated[i] || s.truncated[i]);
        }
        finished.extend(s.finished);
    }
    // 20-step episodes: each of 4 envs finished 3 in 70 steps.
    assert_eq!(finished.len(), 12);
    assert!(finished.iter().all(|e| e.length == 20 && [2, 5].contains(&e.variation)));
    assert!(finished.iter().any(|e| e.variation == 2) && finished.iter().any(|e| e.variation == 5));
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut v = vec_env(5, (0..12).collect(), 9);
            let mut trace = Vec::new();
            for t in 0..45 {
                let s = v.step(&actions(t, 5)).unwrap();
                trace.extend(s.obs.iter().map(|x| x.to_bits()));
                trace.extend(s.rewards.iter().map(|x| x.to_bits()));
            }
            trace
        })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn serial_and_parallel_stepping_agree() {
    let run = |parallel: bool| {
        let mut v = vec_env(4, (0..12).collect(), 3);
        v.set_parallel(parallel);
        let mut trace = Vec::new();
        // 20-step episodes: three of them end and reset in each environment.
        for t in 0..60 {
            let s = v.step(&actions(t, 4)).unwrap();
            trace.extend(s.obs.iter().map(|x| x.to_bits()));
            trace.extend(s.rewards.iter().map(|x| x.to_bits()));
            trace.extend(s.finished.iter().map(|e| (e.env * 1000 + e.variation) as u32));
        }
        assert_eq!(v.is_parallel(), Some(parallel));
        trace
    };
    assert_eq!(run(false), run(true));
}

#[test]
fn bad_subsets_and_action_lengths_are_errors() {
    let suite = Arc::new(FaucetSuite::builtin(3, 0).unwrap());
    let env = || TurnFaucet::new(suite.clone(), TaskConfig::for_agent(AgentKind::Fingertip));
    assert!(matches!(VecEnv::new(vec![env()], vec![], 0), Err(EnvError::Invalid(_))));
    assert!(matches!(
        VecEnv::new(vec![env()], vec![3], 0),
        Err(EnvError::UnknownVariation { variation: 3, count: 3 })
    ));
    let mut v = VecEnv::new(vec![env(), env()], vec![0, 1, 2], 0).unwrap();
    assert_eq!(v.step(&[0.0; 3]).unwrap_err(), EnvError::ActionLength { got: 3, expected: 6 });
}
