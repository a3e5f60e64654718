#!/usr/bin/env bash
# The frontier of calm against well-being (docs/results/commitment/README.md):
# the shipped policy, the heuristic and the planner (planning for the hold)
# held 1 to 12 ticks, and the policy trained to hold 6, on held-out seeds.
#   docs/results/commitment/frontier.sh OUT_DIR [TRAINED.onnx]
# OUT_DIR gets one `sim --json` file per point, frontier.md and frontier.png.
# About 20 minutes on 2 cores, most of it the planner.
set -euo pipefail
out=${1:?usage: frontier.sh OUT_DIR [TRAINED.onnx]}
trained=${2:-}
bin=${MINI_DECISION:-target/release/mini-decision}
seed=60000 episodes=1000 planner_episodes=200
mkdir -p "$out"
runs=()
for hold in 1 2 4 6 8 12; do
  "$bin" sim --episodes $episodes --seed $seed --hold-steps $hold --json >"$out/rainbow-$hold.json"
  "$bin" sim --baseline heuristic --episodes $episodes --seed $seed --hold-steps $hold --json \
    >"$out/heuristic-$hold.json"
  "$bin" sim --baseline planner --episodes $planner_episodes --seed $seed --hold-steps $hold \
    --json >"$out/planner-$hold.json"
  runs+=("shipped rainbow=$out/rainbow-$hold.json" "heuristic=$out/heuristic-$hold.json"
         "planner (200 episodes)=$out/planner-$hold.json")
done
if [ -n "$trained" ]; then
  "$bin" sim --policy "$trained" --episodes $episodes --seed $seed --json >"$out/trained.json"
  runs+=("trained to hold 6=$out/trained.json")
fi
"$bin" frontier --out "$out/frontier.png" "${runs[@]}" | tee "$out/frontier.md"
