"""DQN with PyTorch on MiniSocial-v0, exported with PyTorch's ONNX exporter
under the policy contract ``state11-action10/v1``.

    pip install ./python torch onnx onnxscript
    python python/examples/train_dqn.py --steps 300000 --out dqn.onnx
    mini-decision policy inspect dqn.onnx
    mini-decision sim --policy dqn.onnx --episodes 20

Not run in CI (PyTorch is a heavy install); the same export path, with a
numpy-trained policy, is (train_linear_q.py, python/tests/test_examples.py).
Results of a run are in python/README.md.

The network sees raw observations: the scaling to [0, 1] is its first
layer, so it is inside the exported graph as the contract requires.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
import torch
from torch import nn

import mini_decision_gym  # noqa: F401  (registers MiniSocial-v0)
from mini_decision_gym import OBS_HIGH, contract


class QNetwork(nn.Module):
    def __init__(self, hidden: int = 64):
        super().__init__()
        self.register_buffer("inv_scale", torch.tensor(1.0 / OBS_HIGH, dtype=torch.float32))
        self.body = nn.Sequential(
            nn.Linear(11, hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            nn.Linear(hidden, 10),
        )

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return self.body(state * self.inv_scale)


def train(args) -> tuple[QNetwork, int]:
    # A network this small runs fastest on one thread (measured: 4 ms per
    # update on one, 40 on two cores shared with other work).
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    envs = gym.make_vec("MiniSocial-v0", num_envs=args.num_envs)
    q, target = QNetwork(), QNetwork()
    target.load_state_dict(q.state_dict())
    opt = torch.optim.Adam(q.parameters(), lr=args.lr)

    cap = args.buffer
    s_buf = np.zeros((cap, 11), np.float32)
    s2_buf = np.zeros((cap, 11), np.float32)
    a_buf = np.zeros(cap, np.int64)
    r_buf = np.zeros(cap, np.float32)
    d_buf = np.zeros(cap, np.float32)
    size = pos = 0

    obs, _ = envs.reset(seed=args.seed)
    episodes = 0
    calls = args.steps // args.num_envs
    for t in range(calls):
        eps = max(0.05, 1.0 - t / (0.3 * calls))
        with torch.no_grad():
            greedy = q(torch.from_numpy(obs)).argmax(dim=1).numpy()
        actions = np.where(rng.random(args.num_envs) < eps, rng.integers(0, 10, args.num_envs), greedy)
        nxt, rewards, terminated, truncated, info = envs.step(actions)
        # SAME_STEP autoreset: the successor of an ended episode's last step
        # is in final_obs; nxt already starts the next episode.
        succ = nxt.copy()
        if "final_obs" in info:
            for i in np.flatnonzero(info["_final_obs"]):
                succ[i] = info["final_obs"][i]
            episodes += int(info["_final_obs"].sum())
        rows = (pos + np.arange(args.num_envs)) % cap
        s_buf[rows], s2_buf[rows], a_buf[rows] = obs, succ, actions
        r_buf[rows], d_buf[rows] = rewards, terminated
        pos = (pos + args.num_envs) % cap
        size = min(size + args.num_envs, cap)
        obs = nxt

        if size >= args.batch:
            idx = rng.integers(0, size, args.batch)
            s, s2 = torch.from_numpy(s_buf[idx]), torch.from_numpy(s2_buf[idx])
            a, r, d = torch.from_numpy(a_buf[idx]), torch.from_numpy(r_buf[idx]), torch.from_numpy(d_buf[idx])
            with torch.no_grad():
                y = r + args.gamma * (1.0 - d) * target(s2).max(dim=1).values
            pred = q(s).gather(1, a.unsqueeze(1)).squeeze(1)
            loss = nn.functional.smooth_l1_loss(pred, y)
            opt.zero_grad()
            loss.backward()
            opt.step()
        if t % args.target_every == 0:
            target.load_state_dict(q.state_dict())
        if t % 2000 == 0:
            print(f"step {t * args.num_envs:>9}  episodes {episodes:>6}  epsilon {eps:.2f}")
    envs.close()
    return q, episodes


def export(q: QNetwork, path: str, metadata: dict[str, str]) -> None:
    q.eval()
    # The batch is dynamic (a batch-1 example would be specialised to 1);
    # one file, weights inside, as the robot's loader reads it.
    torch.onnx.export(
        q,
        (torch.zeros(2, 11),),
        path,
        input_names=[contract.INPUT],
        output_names=[contract.OUTPUT],
        dynamic_shapes={"state": {0: torch.export.Dim("N")}},
        opset_version=17,
        external_data=False,
    )
    # The exporter writes no metadata_props: add the contract's.
    contract.stamp(path, metadata)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="dqn.onnx")
    ap.add_argument("--steps", type=int, default=300_000, help="environment steps")
    ap.add_argument("--num-envs", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--lr", type=float, default=1e-3)
    # 0.9 as the project's DQN presets (config/algorithms/dqn.yaml): 0.99
    # did not learn to survive there.
    ap.add_argument("--gamma", type=float, default=0.9)
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--buffer", type=int, default=200_000)
    ap.add_argument("--target-every", type=int, default=250, help="vector steps")
    args = ap.parse_args()
    q, episodes = train(args)
    env = gym.make("MiniSocial-v0")
    meta = contract.policy_metadata(
        env, algorithm="dqn-pytorch", seed=args.seed, episodes=episodes, env_steps=args.steps
    )
    export(q, args.out, meta)
    print(f"wrote {args.out}; check it with: mini-decision policy inspect {args.out}")
    print(f"and run it: mini-decision sim --policy {args.out} --episodes 20")


if __name__ == "__main__":
    main()
