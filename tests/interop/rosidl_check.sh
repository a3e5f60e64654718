#!/usr/bin/env bash
# msg/ through ROS 2's own interface tools, as colcon's rosidl step runs them:
# rosidl translates the .msg files to IDL, its C and C++ generators make the
# code, and C and C++ programs build against it and run. Needs Debian's
# rosidl-core, python3-ament-index and librcutils-dev (ROS 2 Humble's rosidl
# 3.3); .ci/run installs them. Not a whole colcon build: Debian has no
# rosidl_default_generators, std_msgs or Python generator, so std_msgs/Header
# and builtin_interfaces/Time are declared here with their standard fields.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
msg=$(cd "$here/../../msg" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

mkdir -p "$work/dep/builtin_interfaces/msg" "$work/dep/std_msgs/msg"
printf 'int32 sec\nuint32 nanosec\n' >"$work/dep/builtin_interfaces/msg/Time.msg"
printf 'builtin_interfaces/Time stamp\nstring frame_id\n' >"$work/dep/std_msgs/msg/Header.msg"
(cd "$work/dep/builtin_interfaces" && rosidl translate --to idl -o . builtin_interfaces msg/Time.msg >/dev/null)
(cd "$work/dep/std_msgs" && rosidl translate --to idl -o . -I "$work/dep" std_msgs msg/Header.msg >/dev/null)

names=(Touch AgendaEvent ActionCommand DecisionState BehaviourReport)
msgs=() idls=()
for n in "${names[@]}"; do msgs+=("msg/$n.msg") idls+=("msg/$n.idl"); done
(cd "$msg" && rosidl translate --to idl -o "$work/idl" -I "$work/dep" mini_decision_msgs "${msgs[@]}" >/dev/null)

gen() { # package, idl root, idl files...
  local pkg=$1 root=$2; shift 2
  local files=()
  for f in "$@"; do files+=("$root:$f"); done
  rosidl generate -t c -t cpp -I "$work/dep" -o "$work/gen/$pkg" "$pkg" "${files[@]}" >/dev/null
  mkdir -p "$work/c" "$work/cpp"
  ln -s "$work/gen/$pkg/c" "$work/c/$pkg"
  ln -s "$work/gen/$pkg/cpp" "$work/cpp/$pkg"
}
gen builtin_interfaces "$work/dep/builtin_interfaces" msg/Time.idl
gen std_msgs "$work/dep/std_msgs" msg/Header.idl
gen mini_decision_msgs "$work/idl" "${idls[@]}"
for n in "${names[@]}"; do
  test -f "$work/idl/msg/$n.idl" || { echo "rosidl wrote no IDL for $n.msg"; exit 1; }
done

inc=(-I "$work/c" -I /usr/include/rosidl_runtime_c -I /usr/include/rcutils
  -I /usr/include/rosidl_typesupport_interface)
objs=()
for src in $(find "$work/gen" -path '*/c/*' -name '*__functions.c'); do
  obj="$work/$(basename "$src" .c).o"
  gcc -std=c11 -Wall -Wextra -Werror "${inc[@]}" -c "$src" -o "$obj"
  objs+=("$obj")
done
gcc -std=c11 -Wall -Wextra -Werror "${inc[@]}" "$here/rosidl/use_msgs.c" "${objs[@]}" \
  -lrosidl_runtime_c -lrcutils -o "$work/use_c"
"$work/use_c"
g++ -std=c++17 -Wall -Wextra -Werror -I "$work/cpp" -I /usr/include/rosidl_runtime_cpp \
  "${inc[@]}" "$here/rosidl/use_msgs.cpp" -o "$work/use_cpp"
"$work/use_cpp"
echo "msg/: rosidl translated ${#names[@]} messages; the generated C and C++ code built and ran"
