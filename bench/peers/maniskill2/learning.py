"""Stable-Baselines3 PPO with the paper's hyper-parameters on TurnFaucet, in either simulator of
the same faucets (docs/fidelity.md).

Usage: learning.py ms2|gsl STEPS SEED OUT.json [ASSETS] [faucet indices, comma-separated]
  ms2: ManiSkill2 0.5.3's TurnFaucet-v0 on the converted faucets (ASSETS, default ./ms2assets)
  gsl: gsl's Gymnasium env, terminate_on_success = true (ManiSkill2 ends episodes at success)
EVAL_EPISODES (default 20) evaluation episodes per faucet, in both modes, after training.
GSL_TASK (gsl only): more `[task]` keys as a JSON object, e.g. '{"mass_matrix_per_step": true}'.
"""
import json
import os
import sys
import time

import numpy as np

backend, steps, seed, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
assets = os.path.abspath(sys.argv[5] if len(sys.argv) > 5 else "ms2assets")
faucets = [int(x) for x in (sys.argv[6] if len(sys.argv) > 6 else "0,2,3,4,5,10,13,14").split(",")]
ids = [f"faucet-{i:04d}" for i in faucets]

import torch  # noqa: E402

torch.set_num_threads(1)
import gymnasium as gym  # noqa: E402

if backend == "ms2":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import physics_only  # noqa: F401
    import mani_skill2.envs  # noqa: F401

    def make(names):
        return gym.make("TurnFaucet-v0", obs_mode="state", control_mode="pd_ee_delta_pose",
                        reward_mode="normalized_dense", asset_root=assets,
                        model_json=os.path.join(assets, "models.json"), model_ids=names)

    def options(name):
        return {"model_id": name}
elif backend == "gsl":
    import gsl  # noqa: F401  (registers gsl/TurnFaucet-v0)

    extra_task = json.loads(os.environ.get("GSL_TASK", "{}"))

    def make(names):
        return gym.make("gsl/TurnFaucet-v0", variations=names, task={"terminate_on_success": True, **extra_task})

    def options(name):
        return {"variation": name}
else:
    sys.exit(f"backend {backend!r}: ms2 or gsl")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402


def factory(i):
    def f():
        e = make(ids)
        e.reset(seed=seed * 1000 + i)
        return e
    return f


venv = VecNormalize(DummyVecEnv([factory(i) for i in range(8)]), norm_obs=True, norm_reward=False, clip_obs=10.0)
model = PPO("MlpPolicy", venv, n_steps=500, batch_size=400, n_epochs=20, gamma=0.99, gae_lambda=0.9, clip_range=0.2,
            ent_coef=0.0, vf_coef=0.5, max_grad_norm=0.5, target_kl=0.1, learning_rate=3e-4,
            policy_kwargs=dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=0.0),
            seed=seed, verbose=0, device="cpu")
successes = []


class Successes(BaseCallback):
    def _on_step(self):
        for info, done in zip(self.locals["infos"], self.locals["dones"]):
            if done:
                successes.append(float(bool(info.get("success", False))))
        return True


t0 = time.time()
model.learn(steps, callback=Successes())
train_s = time.time() - t0
venv.training = False
episodes = int(os.environ.get("EVAL_EPISODES", "20"))
evaluation = {}
for mode in ("deterministic", "stochastic"):
    per = {}
    for name in ids:
        env, wins = make([name]), 0
        for ep in range(episodes):
            obs, _ = env.reset(seed=100_000 + ep, options=options(name))
            for _ in range(200):
                a, _ = model.predict(venv.normalize_obs(obs[None].astype(np.float32)), deterministic=mode == "deterministic")
                obs, _, terminated, truncated, info = env.step(a[0])
                if info.get("success") or terminated or truncated:
                    wins += bool(info.get("success"))
                    break
        per[name] = wins / episodes
    evaluation[mode] = {"per_faucet": per, "mean": float(np.mean(list(per.values())))}
tail = successes[-max(1, len(successes) // 10):]
record = {"backend": backend, "task": os.environ.get("GSL_TASK") if backend == "gsl" else None, "steps": steps, "seed": seed, "faucets": ids, "train_s": round(train_s, 1),
          "episodes": len(successes), "train_success_last_10pct": float(np.mean(tail)) if tail else None,
          "curve_per_80_episodes": [float(np.mean(successes[j:j + 80])) for j in range(0, len(successes), 80)],
          "eval": evaluation}
with open(out, "w") as f:
    json.dump(record, f, indent=1)
print(json.dumps({k: record[k] for k in ("backend", "steps", "seed", "train_s", "episodes", "train_success_last_10pct")}
                 | {"eval_mean": {m: evaluation[m]["mean"] for m in evaluation}}))
