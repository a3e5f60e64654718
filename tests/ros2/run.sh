#!/usr/bin/env bash
# The node among a real ROS 2 installation: rclpy peers, the ros2 CLI,
# ros2 run and ros2 launch, on rmw_fastrtps_cpp and rmw_cyclonedds_cpp, each
# in a network namespace of its own. Builds only this repository's packages
# (msg/ and ament/) with colcon against the installation; see DEVELOPERS.md.
#
#   tests/ros2/run.sh [SETUP_SCRIPT] [--rmw RMW[,RMW]] [--out FILE]
#
# SETUP_SCRIPT: an installation's or workspace's setup.bash (default: the
# first of /opt/ros/{jazzy,humble}/setup.bash). With none, it says SKIPPED
# and exits 0. Needs root (or user namespaces) for `unshare -n`.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
setup="" rmws="rmw_fastrtps_cpp,rmw_cyclonedds_cpp" out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --rmw) rmws=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) setup=$1; shift ;;
  esac
done
if [ -z "$setup" ]; then
  for d in jazzy humble; do
    [ -f "/opt/ros/$d/setup.bash" ] && { setup=/opt/ros/$d/setup.bash; break; }
  done
fi
if [ -z "$setup" ] || [ ! -f "$setup" ]; then
  echo "################################################################"
  echo "SKIPPED: no ROS 2 installation (no /opt/ros/{jazzy,humble}/setup.bash;"
  echo "give a setup script: tests/ros2/run.sh PATH/setup.bash)"
  echo "################################################################"
  exit 0
fi

work=$(mktemp -d /tmp/mini-ros2-suite.XXXXXX)
trap 'rm -rf "$work"' EXIT
cargo_dir=$(dirname "$(command -v cargo)")
set +eu # setup scripts are not written for strict mode
# shellcheck disable=SC1090
. "$setup"
set -eu
: "${ROS_DISTRO:?the setup script set no ROS_DISTRO}"
export PATH="$PATH:$cargo_dir"

echo "building msg/ and ament/ with colcon for ROS_DISTRO=$ROS_DISTRO (cargo dev profile)"
(cd "$work" && CARGO_TARGET_DIR="$root/target" colcon build \
  --base-paths "$root/msg" "$root/ament" --build-base "$work/build" \
  --install-base "$work/install" \
  --cmake-args -DBUILD_TESTING=OFF -DMINI_DECISION_CARGO_PROFILE=dev \
  >"$work/colcon.log" 2>&1) || { tail -60 "$work/colcon.log"; exit 1; }
set +eu
# shellcheck disable=SC1091
. "$work/install/setup.bash"
set -eu
# The node built for another distribution, to see it say why it is not seen.
case "$ROS_DISTRO" in
  humble) other_features=() ;;                            # the default: jazzy
  *) other_features=(--no-default-features --features humble) ;;
esac
# (The install tree holds its own copy of this distribution's binary.)
(cd "$root" && cargo build --quiet --bin mini-decision --target-dir "$root/target" \
  "${other_features[@]}") || { echo "the other distribution's build failed"; exit 1; }
other_bin="$work/mini-decision-other-distro"
cp "$root/target/debug/mini-decision" "$other_bin"

version() { # a package's version from its package.xml, or from Debian
  ros2 pkg xml "$1" --tag version 2>/dev/null | head -1 ||
    dpkg-query -W -f '${Version} (Debian)' "$2" 2>/dev/null || echo unknown
}
{
  echo "# tests/ros2/run.sh, $(date -u +%Y-%m-%dT%H:%MZ), $(uname -sm)"
  [ -n "${MINI_ROS2_ORIGIN:-}" ] && echo "ROS 2: $MINI_ROS2_ORIGIN"
  echo "ROS_DISTRO=$ROS_DISTRO; python $(python3 -c 'import sys; print(sys.version.split()[0])')"
  for p in rclpy ros2cli launch_ros rmw_fastrtps_cpp rmw_cyclonedds_cpp; do
    echo "$p $(version "$p" none)"
  done
  echo "Fast DDS $(version fastrtps libfastrtps-dev)"
  echo "Cyclone DDS $(version cyclonedds cyclonedds-dev)"
} >"$work/header.txt"
cat "$work/header.txt"

status=0
: >"$work/results.txt"
for rmw in ${rmws//,/ }; do
  echo "== $rmw" | tee -a "$work/results.txt"
  # A network namespace of its own: only its loopback, with multicast for
  # discovery; no ros2 daemon or peer of another run is reachable.
  unshare -n env RMW_IMPLEMENTATION="$rmw" ROS_DOMAIN_ID=7 bash -c '
    ip link set lo up && ip link set lo multicast on &&
    python3 "$1/tests/ros2/suite.py" --models "$1/models" --work "$2" --other-bin "$3"' \
    _ "$root" "$work" "$other_bin" \
    2>&1 | tee -a "$work/results.txt" || status=1
  grep -q "^SUITE $rmw passed" "$work/results.txt" || status=1
done

if [ -n "$out" ]; then
  # The checks only: the peers' own stderr (rcutils' error states when the
  # other distribution's node appears) and the node's log stay in the run.
  { cat "$work/header.txt"
    grep -E '^(== |PASS |FAIL |SKIP |SUITE |  ros2 )' "$work/results.txt"; } >"$out"
  echo "written: $out"
fi
[ "$status" = 0 ] && echo "ROS 2 suite: passed on $rmws" || echo "ROS 2 suite: FAILED"
exit "$status"
