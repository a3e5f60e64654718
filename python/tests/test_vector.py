"""The native vector environment against N scalar environments, step for
step, with Gymnasium's SAME_STEP autoreset."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import mini_decision_gym
from mini_decision_gym import MiniSocialEnv, MiniSocialVectorEnv


def run_both(n, steps, seed, max_steps, init="random", reset_init=None):
    vec = MiniSocialVectorEnv(num_envs=n, max_steps=max_steps, init=init)
    scalars = [MiniSocialEnv(max_steps=max_steps, init=init) for _ in range(n)]
    options = None if reset_init is None else {"init": reset_init}
    obs, info = vec.reset(seed=seed, options=options)
    assert info == {}
    want = np.stack([e.reset(seed=seed + i, options=options)[0] for i, e in enumerate(scalars)])
    np.testing.assert_array_equal(obs, want)
    rng = np.random.default_rng(seed)
    ended = 0
    for t in range(steps):
        actions = rng.integers(0, 10, size=n)
        obs, rewards, terminated, truncated, info = vec.step(actions)
        assert obs.shape == (n, 11) and obs.dtype == np.float32
        for i, env in enumerate(scalars):
            o, r, term, trunc, inf = env.step(int(actions[i]))
            where = f"step {t + 1} copy {i}"
            assert rewards[i] == r, where
            assert (terminated[i], truncated[i]) == (term, trunc), where
            if term or trunc:
                ended += 1
                assert info["_final_obs"][i] and info["_final_info"][i], where
                np.testing.assert_array_equal(info["final_obs"][i], o, err_msg=where)
                episode = info["final_info"]["episode"]
                assert info["final_info"]["_episode"][i], where
                assert {k: episode[k][i] for k in inf["episode"]} == inf["episode"], where
                # SAME_STEP: the next episode's first observation, now; the
                # vector reset's init holds for its autoresets.
                o, _ = env.reset(options=options)
            elif info:
                assert not info["_final_obs"][i], where
            np.testing.assert_array_equal(obs[i], o, err_msg=where)
    return ended


def test_vector_matches_scalars_through_truncation_autoresets():
    # Short episodes: many truncations, at different steps per copy after the
    # first autoreset.
    assert run_both(n=5, steps=200, seed=10, max_steps=17) >= 5 * 11


def test_vector_matches_scalars_through_deaths():
    # Random actions die within a few hundred steps (terminations).
    assert run_both(n=3, steps=1500, seed=20, max_steps=3000) >= 3


def test_reset_init_option_holds_for_the_autoresets():
    assert run_both(n=4, steps=60, seed=30, max_steps=13, reset_init="ideal") >= 4


def test_make_vec_uses_the_native_vector_env():
    envs = gym.make_vec("MiniSocial-v0", num_envs=8, max_steps=50)
    assert isinstance(envs.unwrapped, MiniSocialVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert envs.num_envs == 8
    assert envs.single_observation_space == gym.make("MiniSocial-v0").observation_space
    assert envs.action_space == gym.spaces.MultiDiscrete([10] * 8)
    obs, _ = envs.reset(seed=0)
    assert obs in envs.observation_space
    for _ in range(60):
        obs, *_ = envs.step(envs.action_space.sample())
        assert obs in envs.observation_space
    envs.close()


def test_vector_arrays_are_fresh_each_call():
    envs = MiniSocialVectorEnv(num_envs=2)
    a, _ = envs.reset(seed=1)
    b = envs.step(np.array([1, 1]))[0]
    assert not np.shares_memory(a, b)


@pytest.mark.parametrize("dtype", [np.int8, np.int32, np.uint16, np.int64])
def test_vector_accepts_any_integer_dtype(dtype):
    envs = MiniSocialVectorEnv(num_envs=3)
    envs.reset(seed=2)
    envs.step(np.array([0, 4, 9], dtype=dtype))
    envs.step([1, 2, 3])


def test_sha256_is_shared_with_the_scalar_env():
    assert MiniSocialVectorEnv(num_envs=1).model_sha256 == mini_decision_gym.Config().model_sha256
