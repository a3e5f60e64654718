"""Starts the mini-decision node beside Mini's drivers (launch_ros).

    ros2 launch mini_decision mini_decision.launch.py [namespace:=/mini1]
        [params_file:=my.yaml] [faces_topic:=/face_detector/detections]
        [autostart:=false] [use_sim_time:=true]

Launch-level namespaces (PushRosNamespace), remaps and parameters apply, as
for any launch_ros Node.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    share = get_package_share_directory("mini_decision")
    arg = LaunchConfiguration
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value=""),
        DeclareLaunchArgument(
            "params_file", default_value=os.path.join(share, "config", "installed.yaml")),
        DeclareLaunchArgument("faces_topic", default_value="mini/faces"),
        DeclareLaunchArgument("light_topic", default_value="mini/light"),
        # true for systems without a lifecycle manager; false to wait unconfigured.
        DeclareLaunchArgument("autostart", default_value="true"),
        DeclareLaunchArgument("use_sim_time", default_value="false"),
        Node(
            package="mini_decision",
            executable="mini_decision_node",
            name="mini_decision",
            namespace=arg("namespace"),
            parameters=[
                arg("params_file"),
                {
                    "autostart": ParameterValue(arg("autostart"), value_type=bool),
                    "use_sim_time": ParameterValue(arg("use_sim_time"), value_type=bool),
                },
            ],
            remappings=[("mini/faces", arg("faces_topic")), ("mini/light", arg("light_topic"))],
            output="screen",
            # SIGINT first: the node sends ACTION_NONE, saves its state and
            # leaves the graph.
            sigterm_timeout="5",
        ),
    ])
