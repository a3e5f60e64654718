"""``MiniSocial-v0``: one simulated Mini, stepped by the Rust environment."""

from __future__ import annotations

import os
from typing import Any, Mapping, Optional, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mini_decision_gym import _core

#: A configuration: a YAML file's path, a dict of the same keys, or None for
#: the configuration shipped with the project (embedded at build time).
ConfigLike = Union[str, "os.PathLike[str]", Mapping[str, Any], None]

#: The 11 observation variables, in the order of docs/spec.md section 3 (the policy input contract).
OBSERVATION_NAMES = (
    "m_sleep",
    "m_play",
    "m_play_alone",
    "m_socialize",
    "m_affect",
    "m_relax",
    "m_rest",
    "light",
    "user",
    "agenda_ready",
    "agenda_priority",
)
#: The ten actions, in policy-output order.
ACTION_NAMES = tuple(_core.ACTIONS)

# True bounds: motivations are clamped to 0..100; light and user are 0/1;
# agenda kind is 0 none, 1 activity, 2 reminder; priority 0 none .. 3 high.
OBS_LOW = np.zeros(_core.OBS_SIZE, dtype=np.float32)
OBS_HIGH = np.array([100.0] * 7 + [1.0, 1.0, 2.0, 3.0], dtype=np.float32)

INITS = ("random", "ideal")


def observation_space() -> spaces.Box:
    """The observation space of one environment (fresh object each call)."""
    return spaces.Box(OBS_LOW.copy(), OBS_HIGH.copy(), dtype=np.float32)


def _reset_init(options: Optional[Mapping[str, Any]]) -> Optional[str]:
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    unknown = set(options) - {"init"}
    if unknown:
        raise ValueError(f"unknown reset options {sorted(unknown)}; the only one is 'init'")
    init = options.get("init")
    if init is not None and init not in INITS:
        raise ValueError(f"options['init'] must be 'random' or 'ideal', got {init!r}")
    return init


def _first_seed(np_random: np.random.Generator) -> int:
    # An unseeded first reset draws the Rust stream's seed from Gymnasium's
    # entropy-seeded generator, so unseeded environments differ.
    return int(np_random.integers(0, 2**63))


class MiniSocialEnv(gym.Env):
    """Mini's motivational model against the simulated world (docs/spec.md section 2).

    The dynamics, the random world and the reward are the Rust crate's
    ``mini_decision::env::Env``: this class only converts arguments and results.

    Args:
        model: ``config/model.yaml`` as a path or a dict; None for the shipped one.
        sim: ``config/sim.yaml`` as a path or a dict; None for the shipped one.
        max_steps: steps after which an episode is truncated (3000, the article's).
        init: how episodes start unless ``reset(options={"init": ...})`` says
            otherwise: ``"random"`` (each deficit uniform in [0, 40]) or
            ``"ideal"`` (every process at its ideal value, dark, no user).
        render_mode: only None (the environment does not render).

    Observation: ``Box(11,)`` float32 in the order of docs/spec.md section 3 (``OBSERVATION_NAMES``).
    Action: ``Discrete(10)`` in policy-output order (``ACTION_NAMES``).

    ``info`` of a step holds the metric parts of Rust's ``StepInfo``:
    ``phys_wb``, ``social_reward``, ``social_available``, ``dominant``,
    ``effect_applied``, ``dominant_reduced``, ``death`` (the process that
    reached the limit, or None) and, on an episode's last step, ``episode``:
    ``reward``, ``steps``, ``physiological_wellbeing``, ``social_wellbeing``,
    ``social_reward``, ``social_available``, ``wasted_actions``,
    ``changes_per_minute``, ``mean_behaviour_s``, ``median_behaviour_s``,
    ``one_tick_behaviours`` (percent of behaviours), ``end``.

    Seeding: ``reset(seed=s)`` restarts the world's ChaCha8 stream from ``s``
    exactly as the Rust ``sim`` does; ``reset()`` continues it.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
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
        self._env = _core.Env(self.config, max_steps, init)
        self._init = init
        self._seeded = False
        self.observation_space = observation_space()
        self.action_space = spaces.Discrete(len(ACTION_NAMES))

    @property
    def max_steps(self) -> int:
        return self._env.max_steps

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
        """Starts an episode; ``options={"init": "random" | "ideal"}``."""
        super().reset(seed=seed)
        init = _reset_init(options) or self._init
        if seed is None and not self._seeded:
            seed = _first_seed(self.np_random)
        self._seeded = True
        return self._env.reset(seed, init)

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One step of 0.5 s of robot time. ``action`` is an integer in [0, 9]."""
        return self._env.step(action)
