#!/usr/bin/env python3
"""One training run per seed from a recipe, each judged on held-out episodes.

Prints, per seed, whether the run's policy reaches the floors of
models/README.md against the heuristic on the same held-out episodes
(survival and physiological well-being at least the heuristic's, social
well-being at least 99.5, at most 1% wasted greedy actions over states spread
across the observation space, the expected action on every probe state of
`policy inspect`), how many training episodes it took to first
reach them on the run's own validation episodes, and the wall time.

    python3 benches/train_seeds.py --bin target/release/mini-decision \
        --recipe models/rainbow-train.yaml --seeds 0-9 --out runs/seeds

Runs are sequential unless --jobs says otherwise (wall times are then not
those of a run alone). Only the standard library is used.
"""

import argparse
import csv
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

SOCIAL_FLOOR = 99.5
WASTED_CEILING = 1.0


def sim(bin_, args):
    out = subprocess.run([bin_, "sim", "--json", *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def seeds(text):
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def recipe_validation(path):
    """The recipe's `validation: {every, from, episodes, seed}` (flow style)."""
    for line in Path(path).read_text().splitlines():
        if line.startswith("validation:"):
            body = line.split("{", 1)[1].split("}", 1)[0]
            return {k.strip(): int(v) for k, v in (kv.split(":") for kv in body.split(","))}
    return None


def meets(row, ref):
    return (
        row["survived"] >= ref["survived"]
        and row["physiological_wellbeing"] >= ref["physiological_wellbeing"]
        and row["social_wellbeing"] >= SOCIAL_FLOOR
    )


def train(args, seed):
    out = Path(args.out) / f"seed-{seed}"
    start = time.monotonic()
    subprocess.run(
        [args.bin, "train", "--algo", args.algo, "--hyper", args.recipe, "--seed", str(seed),
         "--out", str(out)],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    return out, time.monotonic() - start


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bin", default="target/release/mini-decision")
    p.add_argument("--algo", default="rainbow")
    p.add_argument("--recipe", default="models/rainbow-train.yaml")
    p.add_argument("--seeds", type=seeds, default=seeds("0-9"))
    p.add_argument("--out", default="runs/seeds")
    p.add_argument("--eval-episodes", type=int, default=200)
    p.add_argument("--eval-seed", type=int, default=20000,
                   help="held-out: apart from training, validation and selection seeds")
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--skip-training", action="store_true",
                   help="judge the runs already in --out")
    args = p.parse_args()

    held_out = ["--episodes", str(args.eval_episodes), "--seed", str(args.eval_seed)]
    heuristic = sim(args.bin, ["--baseline", "heuristic", *held_out])
    ref = {"survived": heuristic["survived"], **heuristic["mean"]}
    val = recipe_validation(args.recipe)
    val_ref = None
    if val:
        h = sim(args.bin, ["--baseline", "heuristic", "--episodes", str(val["episodes"]),
                           "--seed", str(val["seed"])])
        val_ref = {"survived": h["survived"], **h["mean"]}

    if args.skip_training:
        runs = [(Path(args.out) / f"seed-{s}", None) for s in args.seeds]
    else:
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            runs = list(pool.map(lambda s: train(args, s), args.seeds))

    print(f"held-out episodes: {args.eval_episodes} from seed {args.eval_seed}; heuristic: "
          f"survived {ref['survived']}, physiological {ref['physiological_wellbeing']:.2f}, "
          f"social {ref['social_wellbeing']:.2f}")
    if args.jobs > 1:
        print(f"(runs {args.jobs} at a time: wall times are not those of a run alone)")
    print("| seed | survived | physiological | social | wasted % | probes | held-out floors met | "
          "all floors met | episodes to floors (validation) | chosen episode | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    met = met_numbers = 0
    for seed, (out, wall) in zip(args.seeds, runs):
        policy = out / "policy.onnx"
        r = sim(args.bin, ["--policy", str(policy), *held_out])
        row = {"survived": r["survived"], **r["mean"]}
        inspect = subprocess.run([args.bin, "policy", "inspect", "--json", str(policy)],
                                 check=True, capture_output=True, text=True)
        inspected = json.loads(inspect.stdout)
        wasted = inspected["wasted_percent"]
        probes = inspected["sense_probes"]
        sensible = sum(p["expected"] for p in probes)
        numbers = meets(row, ref) and wasted <= WASTED_CEILING
        ok = numbers and sensible == len(probes)
        met += ok
        met_numbers += numbers
        first = "-"
        vfile = out / "validation.csv"
        if val_ref and vfile.exists():
            for v in csv.DictReader(vfile.open()):
                v = {k: float(x) for k, x in v.items()}
                if meets(v, val_ref):
                    first = str(int(v["episode"]))
                    break
        summary = json.loads((out / "summary.json").read_text())
        wall = wall if wall is not None else summary["wall_s"]
        print(f"| {seed} | {row['survived']}/{args.eval_episodes} | "
              f"{row['physiological_wellbeing']:.2f} | {row['social_wellbeing']:.2f} | "
              f"{wasted:.2f} | {sensible}/{len(probes)} | {'yes' if numbers else 'no'} | "
              f"{'yes' if ok else 'no'} | {first} | "
              f"{summary.get('selected_episode', '-')} | {wall:.0f} |")
    print(f"{met_numbers} of {len(args.seeds)} seeds reach the held-out floors (survival, "
          f"well-being, wasted); {met} of them also give the expected action on every probe")
    return 0


if __name__ == "__main__":
    sys.exit(main())
