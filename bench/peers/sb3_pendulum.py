"""Peer for `gsl bench ppo`: Stable-Baselines3 PPO on Gymnasium Pendulum-v1 with the GSL-PCD
paper's hyper-parameters (the same as our defaults), printing samples/s and returns.

    bash bench/peers/run_sb3.sh            # makes bench/peers/.venv, installs sb3 + torch, runs this

Settings mirror `gsl bench ppo` / `gsl train --env pendulum`: 4 envs x 1000 steps = 4000 per
collect, minibatch 400, 20 epochs, gamma 0.99, GAE lambda 0.9, lr 3e-4, clip 0.2, entropy 0,
value coefficient 0.5, max grad norm 0.5, target KL 0.1, 2x256 tanh MLPs (separate policy and
value), observation normalisation (VecNormalize, obs only), torch with 2 threads."""
import argparse
import json
import time

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

p = argparse.ArgumentParser()
p.add_argument("--steps", type=int, default=200_000)
p.add_argument("--seed", type=int, default=0)
p.add_argument("--threads", type=int, default=2)
a = p.parse_args()
torch.set_num_threads(a.threads)

env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=4, seed=a.seed), norm_obs=True, norm_reward=False, clip_obs=10.0)
model = PPO(
    "MlpPolicy", env, n_steps=1000, batch_size=400, n_epochs=20, gamma=0.99, gae_lambda=0.9,
    learning_rate=3e-4, clip_range=0.2, ent_coef=0.0, vf_coef=0.5, max_grad_norm=0.5, target_kl=0.1,
    policy_kwargs=dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), activation_fn=torch.nn.Tanh),
    seed=a.seed, verbose=0, device="cpu",
)
t = time.time()
model.learn(total_timesteps=a.steps)
elapsed = time.time() - t
recent = [ep["r"] for ep in list(model.ep_info_buffer)[-20:]]
env.training = False
returns = []
for e in range(10):
    obs = env.reset()
    done, total = np.array([False] * 4), np.zeros(4)
    while not done.all():
        act, _ = model.predict(obs, deterministic=True)
        obs, r, d, _ = env.step(act)
        total += r * ~done
        done |= d
    returns.extend(total.tolist())
print(json.dumps({
    "peer": "stable-baselines3", "steps": a.steps, "samples_per_second": a.steps / elapsed,
    "last_training_returns_mean": float(np.mean(recent)), "deterministic_eval_return": float(np.mean(returns)),
}))
