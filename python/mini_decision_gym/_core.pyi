"""Type stubs of the Rust extension (python/src/lib.rs)."""

import os
from typing import Any, Mapping, Optional, Union

import numpy as np
import numpy.typing as npt

_ConfigLike = Union[str, os.PathLike[str], Mapping[str, Any], None]

ACTIONS: list[str]
PROCESSES: list[str]
OBS_SIZE: int

class Config:
    """Model and world configurations, parsed and validated by the Rust crate.

    ``model``/``sim``: a YAML path, a dict of the same keys, or None for the
    shipped configuration. Raises ``OSError`` for an unreadable file,
    ``ValueError`` for a bad one (the Rust validation message), ``TypeError``
    for anything that is neither a path nor a dict.
    """

    def __init__(self, model: _ConfigLike = None, sim: _ConfigLike = None) -> None: ...
    @property
    def model_sha256(self) -> str: ...
    def model_json(self) -> str: ...
    def sim_json(self) -> str: ...

class Env:
    """``mini_decision::env::Env``."""

    def __init__(self, config: Config, max_steps: int = 3000, init: str = "random") -> None: ...
    def reset(
        self, seed: Optional[int] = None, init: Optional[str] = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]: ...
    def step(
        self, action: int
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def steps(self) -> int: ...

class VecEnv:
    """``mini_decision::env::VecEnv`` (autoreset in the ending step)."""

    def __init__(
        self, config: Config, num_envs: int, max_steps: int = 3000, init: str = "random"
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    def reset(
        self, seed: Optional[int] = None, init: Optional[str] = None
    ) -> npt.NDArray[np.float32]: ...
    def step(
        self, actions: npt.NDArray[np.int64]
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        Optional[tuple[list[int], npt.NDArray[np.float32], list[dict[str, Any]]]],
    ]: ...
