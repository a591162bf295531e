"""Writes crates/gsl-env/tests/fixtures/pendulum.json: trajectories of Gymnasium's own
Pendulum-v1 (pip install gymnasium), from set states under fixed torque sequences, to check our
Rust port step by step. Run once: python3 scripts/make_pendulum_fixture.py"""
import json
import math
import gymnasium as gym
import numpy as np

env = gym.make("Pendulum-v1").unwrapped
env.reset(seed=0)
cases = []
rng = np.random.default_rng(7)
for case in range(6):
    th, thdot = float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(-1, 1))
    if case == 5:
        th, thdot = 3.0, 7.9  # exercises the speed clip
    env.state = np.array([th, thdot])
    actions = rng.uniform(-3, 3, size=60).tolist()  # beyond ±2 to exercise the torque clip
    obs, rewards = [], []
    for a in actions:
        o, r, term, trunc, _ = env.step(np.array([a], dtype=np.float32))
        obs.append([float(x) for x in o])
        rewards.append(float(r))
    cases.append({"th": th, "thdot": thdot, "actions": actions, "obs": obs, "rewards": rewards})
json.dump({"gymnasium": gym.__version__, "cases": cases}, open("crates/gsl-env/tests/fixtures/pendulum.json", "w"))
