#!/usr/bin/env bash
# msg/ through a real colcon build, on a machine without a ROS 2 installation:
# Debian 12's ROS 2 build tools (ament_cmake 1.5, rosidl 3.3, colcon) plus the
# upstream packages Debian lacks, cloned at the release of the same period
# (late 2022, between Humble and Iron), built from source by colcon in the same
# workspace. Then a downstream ament_cmake package builds C and C++ programs
# against the installed mini_decision_msgs, and Python imports it.
#
# Needs GitHub (or ROS2_GIT_BASE, a directory or URL holding ros2/<repo>
# clones) and root for apt-get; not part of .ci/run, whose machine reaches no
# git host. Run, as root (sudo drops ROS2_GIT_BASE unless given after it):
#   tests/interop/colcon/colcon_check.sh [WORKDIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
work=${1:-$(mktemp -d)}
mkdir -p "$work" && work=$(cd "$work" && pwd)
base=${ROS2_GIT_BASE:-https://github.com}
case $base in /*) base=file://$base ;; esac

export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq ament-cmake ament-cmake-googletest ament-cmake-pytest rosidl-core \
  python3-ament-index librcutils-dev librcpputils-dev python3-numpy python3-dev \
  colcon python3-colcon-ros python3-colcon-cmake python3-colcon-python-setup-py \
  python3-colcon-recursive-crawl python3-colcon-package-selection \
  python3-colcon-parallel-executor python3-colcon-output python3-colcon-library-path \
  python3-colcon-bash >/dev/null

# repository tag: what rosidl_default_generators and std_msgs need on top of Debian's.
sources=(
  rosidl_defaults 1.4.0
  rosidl_core 0.1.0
  rosidl_typesupport 2.2.0
  rosidl_python 0.16.1
  python_cmake_module 0.10.1
  ament_cmake_ros 0.11.1
  rmw 6.4.0
  rpyutils 0.3.1
  rcl_interfaces 1.3.1
  unique_identifier_msgs 2.3.1
  common_interfaces 4.6.1
)
mkdir -p "$work/src"
for ((i = 0; i < ${#sources[@]}; i += 2)); do
  repo=${sources[i]} tag=${sources[i + 1]}
  if [ -d "$work/src/$repo" ]; then
    have=$(git -C "$work/src/$repo" describe --tags --exact-match 2>/dev/null || echo none)
    [ "$have" = "$tag" ] || { echo "$work/src/$repo is at $have, not $tag"; exit 1; }
  else
    git -c advice.detachedHead=false clone -q --depth 1 --branch "$tag" \
      "$base/ros2/$repo" "$work/src/$repo"
  fi
done
ln -sfn "$root/msg" "$work/src/mini_decision_msgs"
ln -sfn "$here/use_mini_decision_msgs" "$work/src/use_mini_decision_msgs"

# Debian's python3 (its rosidl modules live there), not a virtual environment's.
export PATH=/usr/bin:/bin:/usr/sbin:/sbin
cd "$work"
colcon build --packages-up-to use_mini_decision_msgs --cmake-args -DBUILD_TESTING=OFF \
  >"$work/colcon.log" 2>&1 || { tail -50 "$work/colcon.log"; exit 1; }
grep -E '^Summary' "$work/colcon.log" || true
# colcon's setup scripts are not written for strict mode.
set +euo pipefail
# shellcheck disable=SC1091
. "$work/install/setup.bash"
set -euo pipefail
lib=$work/install/use_mini_decision_msgs/lib/use_mini_decision_msgs
"$lib/use_msgs_c"
"$lib/use_msgs_cpp"
fields=$(sed 's/#.*//' "$root/msg/msg/ActionCommand.msg" | grep -v '=' | awk 'NF {print $2}' | xargs)
"$lib/typesupport" "$fields"
python3 "$here/check_msgs.py" "$root/msg/msg"
echo "msg/: colcon built mini_decision_msgs (C, C++, Python, type supports) and a downstream package"
