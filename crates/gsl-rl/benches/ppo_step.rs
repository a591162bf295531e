//! `cargo bench -p gsl-rl`: the whole PPO minibatch step (policy and value forward, loss,
//! backward, Adam) for Pendulum and the faucet, at the paper's sizes. The products inside it are
//! benchmarked in `gsl-nn`.

use criterion::{criterion_group, criterion_main, Criterion};
use gsl_rl::{Ppo, PpoConfig, Rollout, Workspace};
use rand::{Rng, SeedableRng};
use std::time::Duration;

fn random(rng: &mut impl Rng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
}

fn minibatch_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("minibatch step");
    group.sample_size(20).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for (name, od, ad) in [("pendulum 3->256->256->1", 3, 1), ("faucet 40->256->256->8", 40, 8)] {
        let n = 400;
        let mut ppo = Ppo::new(PpoConfig::default(), od, ad, 1.0, 0).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let ro = Rollout {
            obs: random(&mut rng, n * od),
            actions: random(&mut rng, n * ad),
            logp: random(&mut rng, n).iter().map(|v| v - 1.0).collect(),
            values: random(&mut rng, n),
            advantages: random(&mut rng, n),
            returns: random(&mut rng, n),
            ..Default::default()
        };
        let chunk: Vec<usize> = (0..n).collect();
        let mut ws = Workspace::default();
        group.bench_function(name, |bench| {
            bench.iter(|| {
                ppo.minibatch_gradient(&ro, &chunk, None, &mut ws).unwrap();
                ppo.apply_gradient(&ws.grads, 1e-6);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, minibatch_step);
criterion_main!(benches);
