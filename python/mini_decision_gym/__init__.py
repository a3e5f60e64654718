"""Mini's decision environment for Gymnasium.

The environment is the mini-decision Rust crate's own model and simulated
world (compiled into ``mini_decision_gym._core``), not a reimplementation::

    import gymnasium as gym
    import mini_decision_gym  # registers MiniSocial-v0

    env = gym.make("MiniSocial-v0")
    obs, info = env.reset(seed=42)
    envs = gym.make_vec("MiniSocial-v0", num_envs=64)  # stepped in Rust
"""

from gymnasium.envs.registration import register, registry

from mini_decision_gym import contract
from mini_decision_gym._core import Config
from mini_decision_gym.env import (
    ACTION_NAMES,
    OBS_HIGH,
    OBS_LOW,
    OBSERVATION_NAMES,
    MiniSocialEnv,
)
from mini_decision_gym.vector import MiniSocialVectorEnv

__all__ = [
    "ACTION_NAMES",
    "OBSERVATION_NAMES",
    "OBS_LOW",
    "OBS_HIGH",
    "Config",
    "contract",
    "MiniSocialEnv",
    "MiniSocialVectorEnv",
]

# The episode limit is the environment's own (max_steps), so no TimeLimit
# wrapper: Gymnasium's would count the same steps twice.
if "MiniSocial-v0" not in registry:
    register(
        id="MiniSocial-v0",
        entry_point="mini_decision_gym.env:MiniSocialEnv",
        vector_entry_point="mini_decision_gym.vector:MiniSocialVectorEnv",
    )
