"""Native vectorised ``MiniSocial-v0``: every copy stepped in Rust in one call."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mini_decision_gym import _core
from mini_decision_gym.env import (
    ACTION_NAMES,
    ConfigLike,
    _first_seed,
    _reset_init,
    observation_space,
)

_EPISODE_KEYS = (
    "reward",
    "steps",
    "physiological_wellbeing",
    "social_wellbeing",
    "social_reward",
    "social_available",
    "wasted_actions",
    "changes_per_minute",
    "mean_behaviour_s",
    "median_behaviour_s",
    "one_tick_behaviours",
    "end",
)
_EPISODE_DTYPES = {"steps": np.int64, "end": object}


class MiniSocialVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`MiniSocialEnv` stepped by Rust's ``VecEnv``.

    Made by ``gymnasium.make_vec("MiniSocial-v0", num_envs=n)`` (the registered
    vector entry point) or directly, with the same keyword arguments as
    :class:`~mini_decision_gym.MiniSocialEnv`.

    Autoreset: ``AutoresetMode.SAME_STEP``. In the step that ends copy ``i``'s
    episode, ``obs[i]`` is already the first observation of its next episode
    (its random stream continues), ``rewards[i]``/``terminations[i]``/
    ``truncations[i]`` are the ended step's, and ``info`` carries
    ``final_obs`` (object array, the last observation of the ended episodes)
    and ``final_info["episode"]`` (the episode metrics), each with its ``_``
    mask, as Gymnasium's ``SyncVectorEnv`` does in that mode. Steps that end
    no episode return an empty ``info``.

    ``reset(seed=s)`` seeds copy ``i`` with ``s + i`` (so copy ``i`` follows a
    scalar environment reset with ``s + i``); ``options={"init": ...}``
    applies to this reset and the autoresets after it (a reset without it
    goes back to the constructor's ``init``).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        model: ConfigLike = None,
        sim: ConfigLike = None,
        max_steps: int = 3000,
        init: str = "random",
        render_mode: Optional[str] = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"MiniSocial-v0 does not render, got render_mode={render_mode!r}")
        self.render_mode = render_mode
        self.config = _core.Config(model, sim)
        self._env = _core.VecEnv(self.config, num_envs, max_steps, init)
        self.num_envs = self._env.num_envs
        self._init = init
        self._seeded = False
        self.single_observation_space = observation_space()
        self.single_action_space = spaces.Discrete(len(ACTION_NAMES))
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    @property
    def model_sha256(self) -> str:
        """SHA-256 of the model configuration (for a policy's metadata)."""
        return self.config.model_sha256

    def reset(
        self,
        *,
        seed: Optional[int] = None,
        options: Optional[dict[str, Any]] = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every copy; returns the ``(num_envs, 11)`` observations."""
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise TypeError(
                f"seed must be None or one integer (copy i gets seed + i), got {type(seed).__name__}"
            )
        super().reset(seed=seed)
        init = _reset_init(options) or self._init
        if seed is None and not self._seeded:
            seed = _first_seed(self.np_random)
        self._seeded = True
        return self._env.reset(seed, init), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps copy ``i`` with ``actions[i]`` (integers in [0, 9])."""
        actions = np.asarray(actions)
        if actions.dtype.kind not in "iu":
            raise TypeError(f"actions must be integers, got an array of {actions.dtype}")
        if actions.shape != (self.num_envs,):
            raise ValueError(
                f"actions must have shape ({self.num_envs},), got {actions.shape}"
            )
        obs, rewards, terminated, truncated, ended = self._env.step(
            actions.astype(np.int64, copy=False)
        )
        info: dict[str, Any] = {}
        if ended is not None:
            idx, final_rows, episodes = ended
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[idx] = True
            final_obs = np.full(self.num_envs, None, dtype=object)
            for row, i in zip(final_rows, idx):
                final_obs[i] = row
            episode = {
                k: np.zeros(self.num_envs, dtype=_EPISODE_DTYPES.get(k, np.float64))
                for k in _EPISODE_KEYS
            }
            for i, e in zip(idx, episodes):
                for k in _EPISODE_KEYS:
                    episode[k][i] = e[k]
            info = {
                "final_obs": final_obs,
                "_final_obs": mask,
                "final_info": {"episode": episode, "_episode": mask.copy()},
                "_final_info": mask.copy(),
            }
        return obs, rewards, terminated, truncated, info
