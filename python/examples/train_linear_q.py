"""A small policy trained in Python with numpy alone, exported under the
ONNX contract: linear Q-learning on the native vector environment.

    pip install ./python onnx
    python python/examples/train_linear_q.py --out linear_q.onnx
    mini-decision policy inspect linear_q.onnx
    mini-decision sim --policy linear_q.onnx --episodes 10   # the same means as printed

A linear Q-function is far weaker than the project's networks; the point is
the path (train in Python, export, drop into the robot), which CI runs
(python/tests/test_examples.py). For a neural network, see train_dqn.py.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import mini_decision_gym
from mini_decision_gym import OBS_HIGH, contract


def features(obs: np.ndarray) -> np.ndarray:
    """Raw observations scaled to [0, 1] (the exported graph does the same)."""
    return obs / OBS_HIGH


def q_values(w: np.ndarray, b: np.ndarray, obs: np.ndarray) -> np.ndarray:
    return features(obs) @ w + b


def train(steps: int, num_envs: int, seed: int, gamma: float = 0.9, lr: float = 0.02):
    """Semi-gradient Q-learning with epsilon-greedy exploration. Returns
    ``(w, b, episodes)``; ``steps`` counts environment steps."""
    envs = gym.make_vec("MiniSocial-v0", num_envs=num_envs)
    rng = np.random.default_rng(seed)
    w = np.zeros((11, 10))
    b = np.zeros(10)
    obs, _ = envs.reset(seed=seed)
    episodes = 0
    calls = max(steps // num_envs, 1)
    for t in range(calls):
        eps = max(0.05, 1.0 - t / (0.5 * calls))
        greedy = q_values(w, b, obs).argmax(axis=1)
        explore = rng.random(num_envs) < eps
        actions = np.where(explore, rng.integers(0, 10, num_envs), greedy)
        nxt, rewards, terminated, truncated, info = envs.step(actions)
        # SAME_STEP autoreset: an ended copy's successor state is final_obs.
        succ = nxt.copy()
        if "final_obs" in info:
            for i in np.flatnonzero(info["_final_obs"]):
                succ[i] = info["final_obs"][i]
            episodes += int(info["_final_obs"].sum())
        target = rewards + gamma * (~terminated) * q_values(w, b, succ).max(axis=1)
        rows = np.arange(num_envs)
        error = target - q_values(w, b, obs)[rows, actions]
        phi = features(obs)
        for a in range(10):
            mask = actions == a
            if mask.any():
                w[:, a] += lr * phi[mask].T @ error[mask] / num_envs
                b[a] += lr * error[mask].sum() / num_envs
        obs = nxt
    envs.close()
    return w, b, episodes


def evaluate(act, episodes: int, seed: int) -> dict[str, float]:
    env = gym.make("MiniSocial-v0")
    metrics = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while True:
            obs, _, terminated, truncated, info = env.step(act(obs))
            if terminated or truncated:
                metrics.append(info["episode"])
                break
    return {
        key: float(np.mean([m[key] for m in metrics]))
        for key in ("reward", "steps", "physiological_wellbeing", "social_wellbeing")
    }


def export(w: np.ndarray, b: np.ndarray, path: str, metadata: dict[str, str]) -> None:
    """state -> state / OBS_HIGH -> MatMul -> Add -> action_values, with a
    dynamic batch, as ``torch.onnx.export`` writes a linear layer."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    inits = [
        numpy_helper.from_array((1.0 / OBS_HIGH).astype(np.float32), "inv_scale"),
        numpy_helper.from_array(w.astype(np.float32), "weight"),
        numpy_helper.from_array(b.astype(np.float32), "bias"),
    ]
    nodes = [
        helper.make_node("Mul", [contract.INPUT, "inv_scale"], ["scaled"]),
        helper.make_node("MatMul", ["scaled", "weight"], ["q"]),
        helper.make_node("Add", ["q", "bias"], [contract.OUTPUT]),
    ]
    graph = helper.make_graph(
        nodes,
        "linear_q",
        [helper.make_tensor_value_info(contract.INPUT, TensorProto.FLOAT, ["N", 11])],
        [helper.make_tensor_value_info(contract.OUTPUT, TensorProto.FLOAT, ["N", 10])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, path)
    contract.stamp(path, metadata)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="linear_q.onnx")
    ap.add_argument("--steps", type=int, default=400_000, help="environment steps")
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-episodes", type=int, default=10)
    args = ap.parse_args()
    w, b, episodes = train(args.steps, args.num_envs, args.seed)
    env = gym.make("MiniSocial-v0")
    metadata = contract.policy_metadata(
        env, algorithm="linear-q-numpy", seed=args.seed, episodes=episodes, env_steps=args.steps
    )
    export(w, b, args.out, metadata)
    print(f"wrote {args.out} ({episodes} training episodes, {args.steps} steps)")
    if args.eval_episodes:
        # Seeds 0.. as `sim` uses them: its means are these (to float32
        # rounding in the greedy choice).
        trained = evaluate(lambda o: int(q_values(w, b, o).argmax()), args.eval_episodes, 0)
        rng = np.random.default_rng(args.seed)
        random = evaluate(lambda o: int(rng.integers(10)), args.eval_episodes, 0)
        for name, m in (("linear Q", trained), ("random", random)):
            print(f"{name:9} " + ", ".join(f"{k} {v:.1f}" for k, v in m.items()))
    print(f"check it: mini-decision policy inspect {args.out}")
    print(f"          mini-decision sim --policy {args.out} --episodes {args.eval_episodes}")


if __name__ == "__main__":
    main()
