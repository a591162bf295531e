import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gsl


def test_registered_and_a_real_gymnasium_env():
    env = gym.make(gsl.ENV_ID)
    assert isinstance(env.unwrapped, gym.Env)
    assert env.observation_space.shape == (40,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (7,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert env.unwrapped.task_spec["obs_names"][0] == "qpos_1"


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"controller": "pd_joint_delta_pos"},
        {"agent": "fingertip"},
        {"agent": "fingertip", "obs": "maniskill"},
    ],
)
def test_gymnasium_env_checker_passes(kwargs):
    env = gsl.TurnFaucetEnv(suite_size=6, **kwargs)
    check_env(env, skip_render_check=True)


def test_spaces_follow_the_choices():
    assert gsl.TurnFaucetEnv(agent="fingertip", suite_size=4).action_space.shape == (3,)
    assert gsl.TurnFaucetEnv(obs="privileged", suite_size=4).observation_space.shape == (49,)
    spec = gsl.TurnFaucetEnv(task={"substeps": 10}, suite_size=4).task_spec
    assert spec["physics_hz"] == 200 and spec["control_hz"] == 20


def run_expert(env, seed, variation):
    obs, info = env.reset(seed=seed, options={"variation": variation})
    total, steps, observations = 0.0, 0, [obs]
    while True:
        obs, reward, terminated, truncated, info = env.step(env.expert_action())
        total += reward
        steps += 1
        observations.append(obs)
        if info["success"] or terminated or truncated:
            return total, steps, info["success"], observations


def test_seeded_episodes_equal_the_cli_rollout(gsl_cli):
    env = gsl.TurnFaucetEnv()
    for variation, seed in [(3, 0), (20, 5)]:
        # reset(seed=S), then unseeded resets: the rollout's episodes 0, 1, 2 in order.
        results = [run_expert(env, seed if e == 0 else None, variation) for e in range(3)]
        cli = gsl_cli(
            "env", "rollout", f"faucet-{variation:04d}", "--policy", "expert", "--episodes", "3",
            "--seed", str(seed), "--json",
        )
        assert cli["success_rate"] == pytest.approx(np.mean([r[2] for r in results]))
        assert cli["mean_length"] == pytest.approx(np.mean([r[1] for r in results]))
        # The same f32 rewards summed in the same order in f64.
        assert cli["mean_return"] == pytest.approx(sum(r[0] for r in results) / 3, rel=1e-12)


def test_same_seed_same_episode_and_ids_select_variations():
    a, b = gsl.TurnFaucetEnv(suite_size=6), gsl.TurnFaucetEnv(suite_size=6)
    oa, ia = a.reset(seed=11, options={"variation": "faucet-0002"})
    ob, ib = b.reset(seed=11, options={"variation": 2})
    assert np.array_equal(oa, ob) and ia["variation"] == ib["variation"] == 2
    rng = np.random.default_rng(0)
    for _ in range(5):
        act = rng.uniform(-1, 1, 7).astype(np.float32)
        assert np.array_equal(a.step(act)[0], b.step(act)[0])
    # Unseeded resets draw from the subset given.
    env = gsl.TurnFaucetEnv(suite_size=6, variations=["faucet-0001", 4])
    env.reset(seed=1)
    seen = {env.reset()[1]["variation"] for _ in range(12)}
    assert seen <= {1, 4} and len(seen) == 2


def test_bad_input_is_a_value_error_with_gsls_message():
    with pytest.raises(ValueError, match="unknown agent 'ur5'.*panda"):
        gsl.TurnFaucetEnv(agent="ur5")
    with pytest.raises(ValueError, match="does not drive agent"):
        gsl.TurnFaucetEnv(agent="fingertip", controller="pd_ee_delta_pose")
    with pytest.raises(ValueError, match="unknown field `max_stepz`"):
        gsl.TurnFaucetEnv(task={"max_stepz": 3})
    with pytest.raises(ValueError, match="substeps = 0"):
        gsl.TurnFaucetEnv(task={"substeps": 0})
    with pytest.raises(ValueError, match="no such file|cannot|not"):
        gsl.TurnFaucetEnv(objects="/nonexistent/objects")
    env = gsl.TurnFaucetEnv(suite_size=4)
    with pytest.raises(ValueError, match="variation 9 does not exist"):
        env.reset(seed=0, options={"variation": 9})
    env.reset(seed=0)
    action = np.zeros(7, dtype=np.float32)
    action[2] = np.nan
    with pytest.raises(ValueError, match="action component 2 is NaN"):
        env.step(action)
    with pytest.raises(ValueError, match="7"):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(ValueError, match="before reset"):
        gsl.TurnFaucetEnv(suite_size=4).step(np.zeros(7, dtype=np.float32))


def test_rgb_array_rendering():
    env = gym.make(gsl.ENV_ID, suite_size=4, render_mode="rgb_array", render_size=64)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10  # a scene, not a blank
    check_env(gsl.TurnFaucetEnv(suite_size=4, render_mode="rgb_array", render_size=32))
    with pytest.raises(ValueError, match="unknown camera 'top'"):
        gsl.TurnFaucetEnv(suite_size=4, render_mode="rgb_array", camera="top")
    with pytest.raises(ValueError, match="render_mode 'human'"):
        gsl.TurnFaucetEnv(render_mode="human")
