"""Bad arguments raise clear Python exceptions (never a crash)."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import mini_decision_gym
from mini_decision_gym import MiniSocialEnv, MiniSocialVectorEnv


@pytest.fixture
def env():
    e = MiniSocialEnv()
    e.reset(seed=0)
    return e


@pytest.mark.parametrize("action", [10, -1, 2**70])
def test_out_of_range_action(env, action):
    with pytest.raises(ValueError, match=f"action must be an integer in \\[0, 9\\].*got {action}"):
        env.step(action)


@pytest.mark.parametrize("action", [1.0, "wait", None, True, np.float32(2)])
def test_action_of_the_wrong_type(env, action):
    with pytest.raises(TypeError, match="action must be an integer"):
        env.step(action)


def test_numpy_integer_actions_are_fine(env):
    env.step(np.int64(3))
    env.step(np.uint8(9))


def test_step_before_reset_and_after_the_end():
    e = MiniSocialEnv(max_steps=1)
    with pytest.raises(RuntimeError, match="reset"):
        e.step(0)
    e.reset(seed=0)
    assert e.step(1)[3]  # truncated
    with pytest.raises(RuntimeError, match="reset"):
        e.step(1)
    # Through gym.make, Gymnasium's own wrapper says it first.
    with pytest.raises(gym.error.ResetNeeded):
        gym.make("MiniSocial-v0").step(0)


def test_vector_bad_actions():
    envs = MiniSocialVectorEnv(num_envs=3)
    with pytest.raises(RuntimeError, match="reset"):
        envs.step(np.array([0, 0, 0]))
    envs.reset(seed=0)
    with pytest.raises(TypeError, match="integers"):
        envs.step(np.array([0.0, 1.0, 2.0]))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        envs.step(np.array([0, 1]))
    with pytest.raises(ValueError, match=r"action must be an integer in \[0, 9\].*got 12"):
        envs.step(np.array([0, 12, 1]))
    with pytest.raises(ValueError, match="got -3"):
        envs.step(np.array([-3, 1, 1]))
    with pytest.raises(TypeError, match="one integer"):
        envs.reset(seed=[1, 2, 3])
    # Nothing was stepped by the refused calls: the env still works.
    envs.step(np.array([1, 1, 1]))


def test_bad_constructor_arguments():
    with pytest.raises(ValueError, match="max_steps"):
        MiniSocialEnv(max_steps=0)
    with pytest.raises(ValueError, match="max_steps"):
        MiniSocialEnv(max_steps=-5)
    with pytest.raises(ValueError, match="init"):
        MiniSocialEnv(init="sleepy")
    with pytest.raises(ValueError, match="num_envs"):
        MiniSocialVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="render"):
        MiniSocialEnv(render_mode="human")


def test_bad_reset_arguments(env):
    with pytest.raises(ValueError, match="init"):
        env.reset(options={"init": "dead"})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"int": "ideal"})
    # Gymnasium refuses these before the Rust side sees them...
    with pytest.raises(gym.error.Error, match="Seed"):
        env.reset(seed=-1)
    # ...and the Rust side what does not fit its u64 seed.
    with pytest.raises(ValueError, match=r"seed must be None or an integer in \[0, 2\*\*64\)"):
        env.reset(seed=2**64)


def default_dicts():
    c = mini_decision_gym.Config()
    return json.loads(c.model_json()), json.loads(c.sim_json())


def test_bad_config_values_name_the_key():
    model, sim = default_dicts()
    model["reward"]["death_deficit"] = 300
    with pytest.raises(ValueError, match=r"model dict: reward\.death_deficit: must be a number in \[0.000001, 100\], got 300"):
        MiniSocialEnv(model=model)
    model, sim = default_dicts()
    sim["light"]["dark_intensity"] = [0.0, 90.0]
    with pytest.raises(ValueError, match=r"sim dict: light\.dark_intensity"):
        MiniSocialEnv(sim=sim)


def test_bad_config_shapes():
    model, _ = default_dicts()
    model["reward"]["surprise"] = 1
    with pytest.raises(ValueError, match="unknown field `surprise`"):
        MiniSocialEnv(model=model)
    del model["reward"]
    with pytest.raises(ValueError, match="missing field `reward`"):
        MiniSocialEnv(model=model)
    with pytest.raises(TypeError, match="not plain data"):
        MiniSocialEnv(model={"step_seconds": object()})
    with pytest.raises(TypeError, match="must be a path"):
        MiniSocialEnv(model=42)


def test_bad_config_files(tmp_path):
    with pytest.raises(OSError, match="cannot read"):
        MiniSocialEnv(model=tmp_path / "absent.yaml")
    bad = tmp_path / "model.yaml"
    bad.write_text("step_seconds: [1\n")
    with pytest.raises(ValueError, match="model.yaml"):
        MiniSocialEnv(model=bad)


def test_an_internal_error_is_an_exception_not_a_crash():
    # The worst inputs above in a child interpreter: it must exit normally.
    code = (
        "import numpy as np, mini_decision_gym as m\n"
        "e = m.MiniSocialVectorEnv(num_envs=2); e.reset(seed=0)\n"
        "for a in ([99, 0], [0], [1.5, 2]):\n"
        "    try: e.step(np.array(a))\n"
        "    except (TypeError, ValueError): pass\n"
        "print('alive')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "alive", out.stderr


def test_the_shipped_world_is_checked_against_a_given_model():
    # With dark below 2, the shipped dark periods (light 0..4) are not dark.
    model, _ = default_dicts()
    model["stimuli"]["dark_below"] = 2.0
    with pytest.raises(ValueError, match=r"embedded config/sim.yaml: light\.dark_intensity"):
        MiniSocialEnv(model=model)
