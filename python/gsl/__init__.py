"""gsl from Python: the TurnFaucet suite as Gymnasium environments stepped in Rust, and the
task partitioning of Generalist-Specialist Learning.

    import gymnasium as gym, gsl
    env = gym.make("gsl/TurnFaucet-v0")                      # the Panda task, ManiSkill2's obs
    envs = gym.make_vec("gsl/TurnFaucet-v0", num_envs=8, vectorization_mode="vector_entry_point")
    ids, feats = gsl.features(encoder="pointnet2")           # the built-in 60 faucets
    groups = gsl.partition(feats, k=4, ids=ids)["groups"]
"""

import gymnasium as _gym

from gsl._gsl import __version__
from gsl.envs import TurnFaucetEnv, TurnFaucetVecEnv
from gsl.featurize import features
from gsl.partitioning import partition

ENV_ID = "gsl/TurnFaucet-v0"

if ENV_ID not in _gym.registry:
    _gym.register(
        id=ENV_ID,
        entry_point="gsl.envs:TurnFaucetEnv",
        vector_entry_point="gsl.envs:TurnFaucetVecEnv",
        # The environment truncates at its own `max_steps` ([task] max_steps, 200 by default).
        max_episode_steps=None,
        disable_env_checker=False,
    )

__all__ = ["ENV_ID", "TurnFaucetEnv", "TurnFaucetVecEnv", "features", "partition", "__version__"]
