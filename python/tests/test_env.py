"""Gymnasium's own checker, the spaces, seeding and reset options."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mini_decision_gym
from mini_decision_gym import ACTION_NAMES, OBSERVATION_NAMES


@pytest.mark.parametrize("kwargs", [{}, {"init": "ideal", "max_steps": 5}])
def test_check_env_passes(kwargs):
    env = gym.make("MiniSocial-v0", **kwargs)
    with warnings.catch_warnings():
        # Any warning of the checker is a failure too.
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_spaces_follow_the_spec():
    env = gym.make("MiniSocial-v0")
    space = env.observation_space
    assert isinstance(space, gym.spaces.Box)
    assert space.shape == (11,) and space.dtype == np.float32
    assert space.low.tolist() == [0.0] * 11
    assert space.high.tolist() == [100.0] * 7 + [1.0, 1.0, 2.0, 3.0]
    assert env.action_space == gym.spaces.Discrete(10)
    assert OBSERVATION_NAMES[0] == "m_sleep" and OBSERVATION_NAMES[-1] == "agenda_priority"
    assert ACTION_NAMES[0] == "sleep" and ACTION_NAMES[-1] == "tell_reminder"
    assert len(ACTION_NAMES) == 10


def test_observations_stay_in_their_bounds_over_episodes():
    env = gym.make("MiniSocial-v0")
    env.action_space.seed(3)
    obs, _ = env.reset(seed=3)
    seen_agenda = set()
    for _ in range(5000):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs in env.observation_space
        assert np.isfinite(reward)
        seen_agenda.add((obs[9], obs[10]))
        if terminated or truncated:
            assert info["episode"]["steps"] > 0
            obs, _ = env.reset()
    # Every agenda code occurs (so the bounds are not vacuous).
    assert {k for k, _ in seen_agenda} == {0.0, 1.0, 2.0}
    assert {p for _, p in seen_agenda} == {0.0, 1.0, 2.0, 3.0}


def test_ideal_init_starts_at_the_ideal_state():
    env = gym.make("MiniSocial-v0")
    obs, info = env.reset(seed=1, options={"init": "ideal"})
    # Every process at its ideal: no deficit, so no motivation; dark, no user.
    assert obs.tolist() == [0.0] * 11
    assert info["phys_wb"] == 100.0
    # The option is for that reset; the default (random) comes back.
    obs, _ = env.reset(seed=1)
    assert obs[:7].max() > 0.0


def test_unseeded_environments_differ_and_seeded_ones_agree():
    a = gym.make("MiniSocial-v0")
    b = gym.make("MiniSocial-v0")
    assert not np.array_equal(a.reset()[0], b.reset()[0])
    assert np.array_equal(a.reset(seed=9)[0], b.reset(seed=9)[0])


def test_the_episode_limit_truncates():
    env = gym.make("MiniSocial-v0", max_steps=7, init="ideal")
    env.reset(seed=0)
    for k in range(7):
        _, _, terminated, truncated, info = env.step(1)
        assert not terminated
        assert truncated == (k == 6)
    assert info["episode"]["end"] == "survived" and info["episode"]["steps"] == 7


def test_config_paths_dicts_and_defaults_are_the_same_model(repo):
    default = mini_decision_gym.Config()
    by_path = mini_decision_gym.Config(repo / "config/model.yaml", str(repo / "config/sim.yaml"))
    import json

    model = json.loads(default.model_json())
    sim = json.loads(default.sim_json())
    by_dict = mini_decision_gym.Config(model, sim)
    assert default.model_sha256 == by_path.model_sha256 == by_dict.model_sha256
    assert default.sim_json() == by_path.sim_json() == by_dict.sim_json()
    assert len(default.model_sha256) == 64


def test_a_changed_config_changes_the_dynamics():
    import json

    model = json.loads(mini_decision_gym.Config().model_json())
    sim = json.loads(mini_decision_gym.Config().sim_json())
    model["processes"]["sleep"]["variation"] *= 2
    sim["agenda"]["arrive_chance"] = 1.0
    base = gym.make("MiniSocial-v0")
    changed = gym.make("MiniSocial-v0", model=model, sim=sim)
    assert changed.unwrapped.model_sha256 != base.unwrapped.model_sha256
    base.reset(seed=4, options={"init": "ideal"})
    changed.reset(seed=4, options={"init": "ideal"})
    o1 = base.step(1)[0]
    o2 = changed.step(1)[0]
    assert o2[0] > o1[0]  # sleep drifts faster: more sleep motivation
    assert o2[9] != 0.0  # an agenda event arrived at once
