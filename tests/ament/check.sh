#!/usr/bin/env bash
# The ament package (ament/mini_decision) through a real colcon build with
# Debian's ament_cmake and colcon (no ROS 2 distribution needed): the install
# tree ros2 run and launch_ros look in, and the installed node run from
# elsewhere, finding the installed policies by itself. Reuses the README's
# release build (cargo build --release), so it costs seconds. `ros2 run` and `ros2 launch`
# themselves are tried by tests/ros2/run.sh against an installed ROS 2.
#   tests/ament/check.sh   (needs: ament-cmake python3-ament-index colcon python3-colcon-ros
#                           python3-colcon-cmake python3-colcon-recursive-crawl ...; see .ci/run)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo_dir=$(dirname "$(command -v cargo)")
# Debian's python3 (ament's modules live there), not a virtual environment's.
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$cargo_dir
cd "$work"
CARGO_TARGET_DIR="$root/target" colcon build --base-paths "$root/ament" \
  --cmake-args -DMINI_DECISION_CARGO_PROFILE=release -DBUILD_TESTING=OFF >"$work/colcon.log" 2>&1 \
  || { tail -40 "$work/colcon.log"; exit 1; }
set +euo pipefail # colcon's setup scripts are not written for strict mode
# shellcheck disable=SC1091
. "$work/install/setup.bash"
set -euo pipefail

# Where `ros2 run mini_decision mini_decision_node` finds the executable.
node=$(python3 - <<'PY'
import os
from ament_index_python.packages import get_package_prefix, get_package_share_directory
prefix = get_package_prefix("mini_decision")
share = get_package_share_directory("mini_decision")
exe = os.path.join(prefix, "lib", "mini_decision", "mini_decision_node")
assert os.access(exe, os.X_OK), exe
for f in ("launch/mini_decision.launch.py", "config/node.yaml", "config/installed.yaml",
          "models/rainbow.onnx"):
    assert os.path.isfile(os.path.join(share, f)), f
print(exe)
PY
)
python3 -m py_compile "$work/install/mini_decision/share/mini_decision/launch/mini_decision.launch.py"

# Run from another directory: a policy named relative to models_dir is the
# installed one, and a caller's -p still wins over the package's defaults.
cd /
ddqn=$("$root/target/release/mini-decision" policy inspect "$root/models/ddqn.onnx" | sed -n '1s/^policy \([0-9a-f]*\) .*/\1/p')
ROS_DOMAIN_ID=93 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "$node" --ticks 2 --ros-args \
  -p policy_path:=ddqn.onnx -p tick_period_s:=0.05 -p "state_file:=$work/state.json" \
  >"$work/node.out" 2>"$work/node.log" || { cat "$work/node.log"; exit 1; }
grep -q "started: policy ${ddqn:-?}" "$work/node.log" || {
  echo "the installed node did not start on the installed ddqn.onnx (${ddqn:-no id})"
  cat "$work/node.log"; exit 1; }
grep -q "refused" "$work/node.log" && { cat "$work/node.log"; exit 1; }
echo "ament package: built by colcon, installed, run from / on the installed ddqn.onnx ($ddqn)"
