import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import gsl


def make(n=4, **kw):
    return gym.make_vec(gsl.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", suite_size=8, **kw)


def test_shapes_dtypes_and_declared_mode():
    envs = make(4)
    assert isinstance(envs, gym.vector.VectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    obs, info = envs.reset(seed=0)
    assert obs.shape == (4, 40) and obs.dtype == np.float32
    assert envs.observation_space.shape == (4, 40) and envs.action_space.shape == (4, 7)
    obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
    assert obs.shape == (4, 40) and obs.dtype == np.float32
    assert rew.shape == (4,) and term.dtype == np.bool_ and trunc.dtype == np.bool_
    assert info["variation"].shape == (4,)


def test_trajectories_equal_single_envs():
    envs = make(3)
    envs.reset(seed=5)
    episodes = envs.unwrapped.episodes()
    singles = [gsl.TurnFaucetEnv(suite_size=8) for _ in episodes]
    rows = [s.reset_episode(seed, v)[0] for s, (seed, v) in zip(singles, episodes)]
    obs = envs.reset(seed=5)[0]
    assert np.array_equal(obs, np.stack(rows))
    rng = np.random.default_rng(1)
    for _ in range(6):
        act = rng.uniform(-1, 1, (3, 7)).astype(np.float32)
        obs, rew, *_ = envs.step(act)
        for i, s in enumerate(singles):
            o, r, *_ = s.step(act[i])
            assert np.array_equal(obs[i], o) and rew[i] == r


def test_same_step_autoreset_with_final_observation():
    envs = make(2, task={"max_steps": 4})
    envs.reset(seed=9)
    singles = []
    for seed, v in envs.unwrapped.episodes():
        s = gsl.TurnFaucetEnv(suite_size=8, task={"max_steps": 4})
        s.reset_episode(seed, v)
        singles.append(s)
    act = np.zeros((2, 7), dtype=np.float32)
    for t in range(4):
        obs, rew, term, trunc, info = envs.step(act)
        last = [s.step(act[i]) for i, s in enumerate(singles)]
        if t < 3:
            assert not trunc.any() and "final_obs" not in info
    # Step 4 ended both episodes: the final observation is the ended episode's, the returned one
    # the first of the next episode (drawn in the same step).
    assert trunc.all() and not term.any()
    assert info["_final_obs"].all()
    for i in range(2):
        assert np.array_equal(info["final_obs"][i], last[i][0])
    assert info["final_info"]["_success"].all()
    for i, (seed, v) in enumerate(envs.unwrapped.episodes()):
        fresh = gsl.TurnFaucetEnv(suite_size=8, task={"max_steps": 4}).reset_episode(seed, v)[0]
        assert np.array_equal(obs[i], fresh)


def test_seeding_reproduces_and_differs():
    a, b = make(3), make(3)
    assert np.array_equal(a.reset(seed=7)[0], b.reset(seed=7)[0])
    assert not np.array_equal(a.reset(seed=8)[0], b.reset(seed=7)[0])
    act = np.full((3, 7), 0.3, dtype=np.float32)
    a.reset(seed=7), b.reset(seed=7)
    for _ in range(3):
        assert np.array_equal(a.step(act)[0], b.step(act)[0])


def test_bad_input():
    envs = make(2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        envs.unwrapped._core.step(np.zeros((3, 7), dtype=np.float32))
    bad = np.zeros((2, 7), dtype=np.float32)
    bad[1, 0] = np.inf
    with pytest.raises(ValueError, match="not a finite number"):
        envs.step(bad)
    with pytest.raises(ValueError, match="num_envs = 0"):
        make(0)
    with pytest.raises(ValueError, match="one int"):
        envs.reset(seed=[1, 2])
