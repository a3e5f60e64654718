# The node as an ament package: `colcon build` runs cargo on the crate two
# levels up and installs the binary where `ros2 run` and launch_ros look.
cmake_minimum_required(VERSION 3.16)
project(mini_decision NONE)

find_package(ament_cmake REQUIRED)

get_filename_component(CRATE "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
set(MINI_DECISION_CARGO_PROFILE "release" CACHE STRING
  "cargo profile: release (the robot), or dev for a quick check")
if(MINI_DECISION_CARGO_PROFILE STREQUAL "dev")
  set(PROFILE_DIR debug)
else()
  set(PROFILE_DIR ${MINI_DECISION_CARGO_PROFILE})
endif()
if(DEFINED ENV{CARGO_TARGET_DIR})
  set(TARGET_DIR "$ENV{CARGO_TARGET_DIR}")
else()
  set(TARGET_DIR "${CMAKE_CURRENT_BINARY_DIR}/cargo")
endif()

# The distribution this workspace builds for decides the node's identifier
# format (ros2-client's features): a node built for another one is invisible
# to `ros2 node list` there.
set(DISTRO "$ENV{ROS_DISTRO}")
if(DISTRO STREQUAL "humble")
  set(FEATURES --no-default-features --features humble)
elseif(DISTRO MATCHES "^(iron|jazzy|kilted|lyrical|rolling)?$")
  # Iron and later share one discovery format: the default build.
  set(FEATURES "")
else()
  message(WARNING "ROS_DISTRO=${DISTRO}: building the default (Iron and later) format")
  set(FEATURES "")
endif()
message(STATUS "mini_decision: cargo profile ${MINI_DECISION_CARGO_PROFILE}, ROS_DISTRO '${DISTRO}', target ${TARGET_DIR}")

add_custom_target(mini_decision_binary ALL
  COMMAND cargo build --locked --bin mini-decision --profile ${MINI_DECISION_CARGO_PROFILE}
          ${FEATURES} --target-dir "${TARGET_DIR}"
  WORKING_DIRECTORY "${CRATE}"
  USES_TERMINAL
  VERBATIM)

install(PROGRAMS "${TARGET_DIR}/${PROFILE_DIR}/mini-decision" mini_decision_node
  DESTINATION lib/${PROJECT_NAME})
install(DIRECTORY launch DESTINATION share/${PROJECT_NAME})
install(FILES "${CRATE}/config/node.yaml" "${CRATE}/config/model.yaml"
  DESTINATION share/${PROJECT_NAME}/config)
install(DIRECTORY "${CRATE}/models/" DESTINATION share/${PROJECT_NAME}/models
  FILES_MATCHING PATTERN "*.onnx" PATTERN "README.md")
# The package's own defaults, under every parameters file a user gives: the
# installed policies as models_dir, wherever the node is run from.
install(CODE "file(WRITE \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/share/${PROJECT_NAME}/config/installed.yaml\"
\"# Written by colcon install: the package's defaults, applied before any
# parameters file given to the node.
/**:
  ros__parameters:
    models_dir: \${CMAKE_INSTALL_PREFIX}/share/${PROJECT_NAME}/models
\")")

ament_package()
