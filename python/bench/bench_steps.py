"""Steps per second through Gymnasium: the Rust scalar env, the Rust vector
env, and a pure-Python implementation of the same dynamics (below, for
comparison only: the package itself never uses it).

    python python/bench/bench_steps.py [--seconds 3] [--num-envs 256]

Actions are uniform random (drawn before the timed loops), episodes reset
as they end. The pure-Python model reads the same configuration as the Rust
one and follows SPEC's step order; its random stream is Python's, so it is
the same dynamics in distribution, not step for step: the mean episode
length printed beside each figure is the check.
"""

from __future__ import annotations

import argparse
import json
import random
import time

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import mini_decision_gym
from mini_decision_gym.env import observation_space

PROCESSES = [
    "sleep",
    "social_entertainment",
    "self_entertainment",
    "cognitive_interaction",
    "physical_interaction",
    "stress",
    "energy",
]
ACTIONS = list(mini_decision_gym.ACTION_NAMES)
KIND = {"activity": 1, "reminder": 2}
PRIORITIES = ["low", "moderate", "high"]


class PurePythonEnv(gym.Env):
    """The model (SPEC section 2) and the simulated world in plain Python."""

    metadata = {"render_modes": []}

    def __init__(self, max_steps: int = 3000):
        cfg = mini_decision_gym.Config()
        m = json.loads(cfg.model_json())
        s = json.loads(cfg.sim_json())
        procs = [m["processes"][p] for p in PROCESSES]
        acts = [m["actions"][a] for a in ACTIONS]
        self.drift = [p["variation"] for p in procs]
        self.ideal = [p["ideal"] for p in procs]
        self.alpha = [p["alpha"] for p in procs]
        self.stimulus = [p["stimulus"] for p in procs]
        self.effects = [[a["effects"].get(p, 0.0) for p in PROCESSES] for a in acts]
        self.needs = [a["needs"] for a in acts]
        self.clears = [KIND.get(a["clears"]) if a["clears"] else None for a in acts]
        self.success = [a["success_chance"] for a in acts]
        self.dark_below = m["stimuli"]["dark_below"]
        self.user_step = m["stimuli"]["user_rate_per_second"] * m["step_seconds"]
        r = m["reward"]
        self.w_scale, self.w_offset = (
            (0.01, 0.0) if r["wellbeing_weighting"] == "current_value" else (0.0, 1.0)
        )
        self.bonus, self.penalty, self.death_deficit = (
            r["dominant_bonus"],
            r["death_penalty"],
            r["death_deficit"],
        )
        self.social = [r["social"][p] for p in PRIORITIES]
        self.sim = s
        w = s["agenda"]["priority_weights"]
        self.weights = [w[p] for p in PRIORITIES]
        self.max_steps = max_steps
        self.rng = random.Random(0)
        self.observation_space = observation_space()
        self.action_space = spaces.Discrete(10)

    # -- the world --------------------------------------------------------
    def _start_period(self, lighted, first):
        light = self.sim["light"]
        (lo, hi), (ilo, ihi) = (
            (light["lighted_steps"], light["lighted_intensity"])
            if lighted
            else (light["dark_steps"], light["dark_intensity"])
        )
        self.lighted = lighted
        if first:
            self.period_left = self.rng.randint(1, min(hi, light["first_period_max_steps"]))
        else:
            self.period_left = self.rng.randint(lo, hi)
        self.world_light = self.rng.uniform(ilo, ihi)

    def _needs_hold(self, a):
        need = self.needs[a]
        if need == "user":
            return self.user > 0.0
        if need == "dark":
            return self.light < self.dark_below
        return True

    def _perceive(self, a):
        rng, sim = self.rng, self.sim
        succeeded = True
        p = self.success[a]
        if ACTIONS[a] == "call_user":
            if not self.user_here:
                succeeded = rng.random() < p
                self.user_here = succeeded
        elif p < 1.0 and self._needs_hold(a):
            succeeded = rng.random() < p
        if not succeeded or ACTIONS[a] != "call_user":
            if self.user_here:
                self.user_here = not rng.random() < sim["user"]["leave_chance"]
            else:
                self.user_here = rng.random() < sim["user"]["arrive_chance"]
        self.period_left -= 1
        if self.period_left == 0:
            self._start_period(not self.lighted, False)
        arrival = None
        if self.agenda is None and rng.random() < sim["agenda"]["arrive_chance"]:
            kind = 1 if rng.random() < sim["agenda"]["activity_chance"] else 2
            x = rng.uniform(0.0, sum(self.weights))
            w0, w1 = self.weights[0], self.weights[0] + self.weights[1]
            arrival = (kind, 0 if x < w0 else 1 if x < w1 else 2)
        return succeeded, arrival

    # -- the model --------------------------------------------------------
    def _derive(self):
        light, user = self.light, self.user
        s_of = {
            "none": 0.0,
            "light": light,
            "not_light": 100.0 - light,
            "user": user,
            "not_user": 100.0 - user,
        }
        self.deficits = [abs(i - v) for i, v in zip(self.ideal, self.values)]
        self.motivations = [
            min(max(d + a * s_of[s] * d, 0.0), 100.0)
            for d, a, s in zip(self.deficits, self.alpha, self.stimulus)
        ]
        weighted = sum(
            (self.w_scale * v + self.w_offset) * d for v, d in zip(self.values, self.deficits)
        )
        self.phys_wb = 100.0 - weighted / 7
        m = self.motivations
        self.dominant = max(range(7), key=lambda i: (m[i], -i))

    def _obs(self):
        kind, prio = (0, 0) if self.agenda is None else (self.agenda[0], self.agenda[1] + 1)
        return np.array(
            self.motivations
            + [0.0 if self.light < self.dark_below else 1.0, 1.0 if self.user > 0 else 0.0]
            + [kind, prio],
            dtype=np.float32,
        )

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.rng = random.Random(seed)
        rng = self.rng
        deficits = [rng.uniform(0.0, 40.0) for _ in range(7)]
        self.user_here = rng.random() < self.sim["user"]["initial_present_chance"]
        self._start_period(rng.random() < self.sim["light"]["initial_lighted_chance"], True)
        self.values = [
            min(max(i - d if i >= 50 else i + d, 0.0), 100.0) for i, d in zip(self.ideal, deficits)
        ]
        self.light, self.user, self.agenda = self.world_light, 0.0, None
        self.steps = 0
        self._derive()
        return self._obs(), {}

    def step(self, action):
        a = int(action)
        before_dom, before_wb = self.dominant, self.phys_wb
        before_def = self.deficits[before_dom]
        succeeded, arrival = self._perceive(a)
        applied = succeeded and self._needs_hold(a)
        user_present = self.user > 0.0
        eff = self.effects[a]
        self.values = [
            min(max(v + dr + (e if applied else 0.0), 0.0), 100.0)
            for v, dr, e in zip(self.values, self.drift, eff)
        ]
        social = 0.0
        if self.clears[a] is not None and self.agenda is not None and self.agenda[0] == self.clears[a]:
            if user_present:
                social = self.social[self.agenda[1]]
            self.agenda = None
        du = self.user_step if self.user_here else -self.user_step
        self.user = min(max(self.user + du, 0.0), 100.0)
        self.light = min(max(self.world_light, 0.0), 100.0)
        if self.agenda is None and arrival is not None:
            self.agenda = arrival
        self._derive()
        reduced = self.deficits[before_dom] < before_def
        dead = max(self.deficits) >= self.death_deficit
        bonus = self.penalty if dead else self.bonus if reduced else 0.0
        self.steps += 1
        truncated = not dead and self.steps >= self.max_steps
        return self._obs(), self.phys_wb - before_wb + social + bonus, dead, truncated, {}


gym.register(id="PurePythonMiniSocial-v0", entry_point=PurePythonEnv)


def time_scalar(env_id, seconds, seed):
    env = gym.make(env_id)
    actions = np.random.default_rng(seed).integers(0, 10, size=1_000_000).tolist()
    env.reset(seed=seed)
    steps = episodes = 0
    start = time.perf_counter()
    while True:
        for _ in range(1000):
            _, _, terminated, truncated, _ = env.step(actions[steps % len(actions)])
            steps += 1
            if terminated or truncated:
                episodes += 1
                env.reset()
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed, steps / max(episodes, 1)


def time_vector(n, seconds, seed):
    envs = gym.make_vec("MiniSocial-v0", num_envs=n)
    batches = np.random.default_rng(seed).integers(0, 10, size=(1000, n))
    envs.reset(seed=seed)
    calls = episodes = 0
    start = time.perf_counter()
    while True:
        for k in range(100):
            _, _, terminated, truncated, _ = envs.step(batches[(calls + k) % len(batches)])
            episodes += int(np.count_nonzero(terminated | truncated))
        calls += 100
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return calls * n / elapsed, calls * n / max(episodes, 1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="time per measurement")
    ap.add_argument("--num-envs", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rows = [("pure Python (gym.make)", *time_scalar("PurePythonMiniSocial-v0", args.seconds, args.seed))]
    rows.append(("Rust scalar (gym.make)", *time_scalar("MiniSocial-v0", args.seconds, args.seed)))
    for n in args.num_envs:
        rows.append((f"Rust vector x{n} (gym.make_vec)", *time_vector(n, args.seconds, args.seed)))
    base = rows[0][1]
    print(f"{'environment':34} {'steps/s':>12} {'vs pure Python':>15} {'mean episode':>13}")
    for name, rate, ep in rows:
        print(f"{name:34} {rate:12,.0f} {rate / base:14.1f}x {ep:13.0f}")


if __name__ == "__main__":
    main()
