"""The Python environment replays the trajectory that the Rust env wrote
(tests/it/gym_trajectory.rs) and must agree exactly: observations, rewards,
episode ends and every metric part."""

import json
import pathlib

import gymnasium as gym
import numpy as np
import pytest

import mini_decision_gym  # noqa: F401  (registers MiniSocial-v0)

FIXTURE = pathlib.Path(__file__).parent / "data" / "trajectory-seed7.json"


@pytest.fixture(scope="module")
def trajectory():
    return json.loads(FIXTURE.read_text())


def f32(values):
    # The fixture writes f32 in its shortest round-trip form.
    return np.array(values, dtype=np.float32)


def test_the_fixture_covers_every_start_and_end(trajectory):
    eps = trajectory["episodes"]
    ends = [e["steps"][-1] for e in eps]
    assert {e["init"] for e in eps} == {"random", "ideal"}
    assert any(s["terminated"] for s in ends) and any(s["truncated"] for s in ends)
    assert any(e["seed"] is None for e in eps)


def test_python_replays_the_rust_trajectory_exactly(trajectory):
    envs = [gym.make("MiniSocial-v0", max_steps=e["max_steps"]) for e in trajectory["envs"]]
    steps = 0
    for k, ep in enumerate(trajectory["episodes"]):
        env = envs[ep["env"]]
        obs, _ = env.reset(seed=ep["seed"], options={"init": ep["init"]})
        np.testing.assert_array_equal(obs, f32(ep["reset_observation"]), err_msg=f"episode {k} reset")
        for t, want in enumerate(ep["steps"]):
            obs, reward, terminated, truncated, info = env.step(want["action"])
            where = f"episode {k} step {t + 1}"
            np.testing.assert_array_equal(obs, f32(want["observation"]), err_msg=where)
            assert reward == want["reward"], where
            assert (terminated, truncated) == (want["terminated"], want["truncated"]), where
            expected = dict(want["info"])
            episode = expected.pop("episode")
            got = dict(info)
            assert got.pop("episode", None) == episode, where
            assert got == expected, where
            steps += 1
    assert steps == sum(len(e["steps"]) for e in trajectory["episodes"])
