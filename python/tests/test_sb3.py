"""Stable-Baselines3 on the environment. SB3 needs torch, which PyPI ships only with CUDA
(gigabytes), so these run only where SB3 is installed:

    pip install stable-baselines3 && python -m pytest python/tests/test_sb3.py
"""

import pytest

sb3 = pytest.importorskip("stable_baselines3")

import gymnasium as gym  # noqa: E402

import gsl  # noqa: E402


def test_sb3_env_checker_passes():
    from stable_baselines3.common.env_checker import check_env

    check_env(gsl.TurnFaucetEnv(suite_size=6))


def test_sb3_ppo_learns_without_error():
    env = gym.make(gsl.ENV_ID, suite_size=6)
    model = sb3.PPO("MlpPolicy", env, n_steps=1024, batch_size=256, seed=0, verbose=0)
    model.learn(total_timesteps=4096)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
