"""Gymnasium classes around the Rust environments (a PyO3 class alone is not a
`gymnasium.Env`, which Stable-Baselines3 and others check with isinstance)."""

from __future__ import annotations

import json
from typing import Any, Optional, Sequence, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from gsl import _gsl


CAMERAS = ("closeup", "scene", "overview")


def _task_json(agent, obs, controller, task) -> str:
    """The `[task]` keys as JSON: `task` (a dict of any `[task]` keys) with the three named
    choices over it."""
    keys = dict(task or {})
    for name, value in (("agent", agent), ("obs", obs), ("controller", controller)):
        if value is not None:
            keys[name] = value
    return json.dumps(keys)


def _spaces(spec: dict) -> tuple[spaces.Box, spaces.Box]:
    observation = spaces.Box(-np.inf, np.inf, shape=(spec["obs_dim"],), dtype=np.float32)
    action = spaces.Box(
        np.float32(spec["action_low"]), np.float32(spec["action_high"]), shape=(spec["action_dim"],), dtype=np.float32
    )
    return observation, action


class TurnFaucetEnv(gym.Env):
    """ManiSkill2's TurnFaucet-v0 over gsl's faucet suite (or a folder of PartNet-Mobility
    objects), simulated in Rust.

    Arguments mirror `gsl env` and the `[task]` config: `agent` ("panda" | "fingertip"), `obs`
    ("maniskill" | "privileged"), `controller` ("pd_ee_delta_pose" | "pd_joint_delta_pos" for the
    Panda, "pd_ee_delta_pos" for the fingertip), `task` (a dict of any other `[task]` keys, e.g.
    `{"max_steps": 100}`), `suite_size`/`suite_seed`/`suite_version` (the built-in suite; the
    version defaults to the agent's, 2 for the Panda and 1 for the fingertip) or `objects` (a folder)
    with `objects_meta` (ManiSkill2's info JSON), and `variations` (ids or indices episodes
    draw from; all by default).

    `reset(seed=s, options={"variation": v})` starts exactly the episode `gsl env rollout v
    --seed s --episodes 1` runs, and each unseeded reset after it the next episode of that
    rollout; without a variation one is drawn from `variations`. `info` has
    `success` (reached the target at this or an earlier step), `variation` and `variation_id`.
    `render_mode="rgb_array"` makes `render()` return the scene as an RGB array (`render_size`,
    `camera`), e.g. for Gymnasium's `RecordVideo`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        agent: Optional[str] = None,
        obs: Optional[str] = None,
        controller: Optional[str] = None,
        task: Optional[dict] = None,
        suite_size: int = 60,
        suite_seed: int = 0,
        objects: Optional[str] = None,
        objects_meta: Optional[str] = None,
        variations: Optional[Sequence[Union[int, str]]] = None,
        render_mode: Optional[str] = None,
        render_size: int = 256,
        camera: str = "closeup",
        suite_version: Optional[int] = None,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r} is not supported (valid: rgb_array)")
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r} (valid: {', '.join(CAMERAS)})")
        self._core = _gsl.FaucetEnv(
            _task_json(agent, obs, controller, task),
            suite_size,
            suite_seed,
            None if objects is None else str(objects),
            None if objects_meta is None else str(objects_meta),
            None if suite_version is None else int(suite_version),
        )
        #: Spaces, rates, obs/action names and the suite's variation ids (`gsl env spec --json`).
        self.task_spec: dict = self._core.spec()
        self.variation_ids: list[str] = self.task_spec["variation_ids"]
        self.observation_space, self.action_space = _spaces(self.task_spec)
        self.variations = [self._index(v) for v in variations] if variations is not None else list(range(len(self.variation_ids)))
        if not self.variations:
            raise ValueError("variations is empty")
        self.render_mode = render_mode
        self.render_size, self.camera = int(render_size), camera
        self.metadata = {**self.metadata, "render_fps": self.task_spec["control_hz"]}
        self._variation = None
        self._rollout_seed: Optional[int] = None
        self._episode = 0

    def _index(self, v: Union[int, str, np.integer]) -> int:
        if isinstance(v, str):
            if v not in self.variation_ids:
                raise ValueError(f"unknown variation {v!r} (this suite has {len(self.variation_ids)}: {', '.join(self.variation_ids[:5])}, ...)")
            return self.variation_ids.index(v)
        i = int(v)
        if not 0 <= i < len(self.variation_ids):
            raise ValueError(f"variation {i} does not exist (this suite has {len(self.variation_ids)})")
        return i

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - {"variation"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)} (valid: variation)")
        if options.get("variation") is not None:
            variation = self._index(options["variation"])
        else:
            variation = self.variations[int(self.np_random.integers(len(self.variations)))]
        # Episodes number from the last seed given, as `gsl env rollout --seed S` numbers its
        # episodes: reset(seed=S) then unseeded resets replay that rollout's episodes in order.
        if seed is not None:
            if not 0 <= seed < 2**64:
                raise ValueError(f"seed {seed} must be between 0 and 2**64 - 1")
            self._rollout_seed, self._episode = int(seed), 0
        elif self._rollout_seed is None:
            self._rollout_seed, self._episode = int(self.np_random.integers(2**63)), 0
        else:
            self._episode += 1
        obs = self._core.reset(self._rollout_seed, self._episode, variation)
        self._variation = variation
        return obs, {"success": False, "variation": variation, "variation_id": self.variation_ids[variation]}

    def reset_episode(self, env_seed: int, variation: Union[int, str]):
        """Starts the episode of an environment seed as `TurnFaucetVecEnv.episodes()` reports it."""
        variation = self._index(variation)
        obs = self._core.reset_raw(int(env_seed), variation)
        self._variation = variation
        return obs, {"success": False, "variation": variation, "variation_id": self.variation_ids[variation]}

    def step(self, action):
        action = np.ascontiguousarray(action, dtype=np.float32).reshape(-1)
        obs, reward, terminated, truncated, success, variation = self._core.step(action)
        info = {"success": success, "variation": variation, "variation_id": self.variation_ids[variation]}
        return obs, float(reward), terminated, truncated, info

    def render(self):
        """With render_mode="rgb_array": the scene now, [render_size, render_size, 3] uint8, from
        `camera` ("closeup" in front of the faucet, "scene" with the arm beside it, "overview":
        ManiSkill2's render camera). Drawn on the CPU, no display needed."""
        if self.render_mode is None:
            return None
        return self._core.render(self.render_size, self.camera)

    def expert_action(self) -> np.ndarray:
        """The scripted expert's action now: it reads the true geometry (demonstrations and
        baselines, not a learner's input)."""
        return self._core.expert_action()


class TurnFaucetVecEnv(VectorEnv):
    """`num_envs` TurnFaucet environments stepped together in Rust with the GIL released.

    Auto-reset is Gymnasium's SAME_STEP mode (declared in `metadata["autoreset_mode"]`): when an
    episode ends, `step` returns the first observation of the next one, and the last
    observation of the ended one is in `info["final_obs"]` (an object array, `None` where no
    episode ended; mask `info["_final_obs"]`), its info in `info["final_info"]`. Environment i
    draws its episodes (variation from `variations`, episode seed) from stream i of the reset
    seed, so results do not depend on the number of threads; `episodes()` tells each one's
    (environment seed, variation): `TurnFaucetEnv.reset_episode(seed, variation)` on a single
    environment starts the same episode. Other arguments as `TurnFaucetEnv`.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 8,
        agent: Optional[str] = None,
        obs: Optional[str] = None,
        controller: Optional[str] = None,
        task: Optional[dict] = None,
        suite_size: int = 60,
        suite_seed: int = 0,
        objects: Optional[str] = None,
        objects_meta: Optional[str] = None,
        variations: Optional[Sequence[Union[int, str]]] = None,
        render_mode: Optional[str] = None,
        suite_version: Optional[int] = None,
    ):
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r} is not supported (this environment has none yet)")
        probe = TurnFaucetEnv(
            agent, obs, controller, task, suite_size, suite_seed, objects, objects_meta, variations, suite_version=suite_version
        )
        self.task_spec = probe.task_spec
        self.variation_ids = probe.variation_ids
        self._core = _gsl.FaucetVecEnv(
            int(num_envs),
            _task_json(agent, obs, controller, task),
            suite_size,
            suite_seed,
            None if objects is None else str(objects),
            None if objects_meta is None else str(objects_meta),
            probe.variations,
            0,
            None if suite_version is None else int(suite_version),
        )
        self.num_envs = int(num_envs)
        self.single_observation_space, self.single_action_space = probe.observation_space, probe.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None

    def episodes(self) -> list[tuple[int, int]]:
        """(episode seed, variation) of every environment's current episode."""
        return self._core.episodes()

    def _infos(self, variation: np.ndarray) -> dict[str, Any]:
        all_ = np.ones(self.num_envs, dtype=bool)
        return {"variation": variation.astype(np.int64), "_variation": all_}

    def reset(self, *, seed: Optional[Union[int, Sequence[int]]] = None, options: Optional[dict] = None):
        if options:
            raise ValueError(f"unknown reset options {sorted(options)} (episodes draw from `variations`)")
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise ValueError("seed must be one int (environment i uses stream i of it), not a list")
        obs = self._core.reset(None if seed is None else int(seed))
        current = np.array([v for _, v in self._core.episodes()], dtype=np.int64)
        return obs, self._infos(current)

    def step(self, actions):
        actions = np.ascontiguousarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        obs, rewards, terminated, truncated, final_obs, ended, success, variation = self._core.step(actions)
        current = np.array([v for _, v in self._core.episodes()], dtype=np.int64)
        infos = self._infos(current)
        infos["success"] = np.where(ended, False, success)
        infos["_success"] = ~ended
        if ended.any():
            fo = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended):
                fo[i] = final_obs[i]
            infos["final_obs"], infos["_final_obs"] = fo, ended.copy()
            infos["final_info"] = {
                "success": success & ended,
                "_success": ended.copy(),
                "variation": variation.astype(np.int64),
                "_variation": ended.copy(),
            }
            infos["_final_info"] = ended.copy()
        return obs, rewards.astype(np.float64), terminated, truncated, infos
