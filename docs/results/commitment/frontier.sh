#!/usr/bin/env bash
# The frontier of calm against well-being (docs/results/commitment/README.md), on
# held-out seeds: the per-step policy, the heuristic and the planner (planning for the
# hold) held 1 to 12 ticks; a margin on the per-step policy's values (`sim
# --switch-cost`); the shipped policy, trained with a switching cost; and the sawtooth
# estimate through the heuristic per step.
#   docs/results/commitment/frontier.sh OUT_DIR
# OUT_DIR gets one `sim --json` file per point, frontier.md and frontier.png.
# About 15 minutes on 2 cores, most of it the planner.
set -euo pipefail
out=${1:?usage: frontier.sh OUT_DIR}
bin=${MINI_DECISION:-target/release/mini-decision}
seed=60000 episodes=1000 planner_episodes=200
per_step=models/rainbow.onnx
mkdir -p "$out"
runs=()
for hold in 1 2 4 6 8 12; do
  "$bin" sim --policy $per_step --episodes $episodes --seed $seed --hold-steps $hold --json \
    >"$out/per-step-$hold.json"
  "$bin" sim --baseline heuristic --episodes $episodes --seed $seed --hold-steps $hold --json \
    >"$out/heuristic-$hold.json"
  "$bin" sim --baseline planner --episodes $planner_episodes --seed $seed --hold-steps $hold \
    --json >"$out/planner-$hold.json"
  runs+=("per-step rainbow, held=$out/per-step-$hold.json" "heuristic, held=$out/heuristic-$hold.json"
         "planner, held (200 episodes)=$out/planner-$hold.json")
done
for margin in 0.1 0.2 0.3 0.5; do
  "$bin" sim --policy $per_step --episodes $episodes --seed $seed --switch-cost $margin --json \
    >"$out/margin-$margin.json"
  runs+=("per-step rainbow, margin on its values=$out/margin-$margin.json")
done
"$bin" sim --episodes $episodes --seed $seed --json >"$out/shipped.json"
runs+=("shipped: trained with switching cost 1.5=$out/shipped.json")
"$bin" frontier --out "$out/frontier.png" --estimate-from "heuristic, held" "${runs[@]}" \
  | tee "$out/frontier.md"
