"""Starts the mini-decision node beside Mini's drivers.

    ros2 launch launch/mini_decision.launch.py [params_file:=...] [faces_topic:=...]

The node is a plain binary (not an ament package), so it is started with
ExecuteProcess; ROS arguments are passed exactly as `ros2 run` would.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration


def generate_launch_description():
    binary = LaunchConfiguration("binary")
    params = LaunchConfiguration("params_file")
    faces = LaunchConfiguration("faces_topic")
    light = LaunchConfiguration("light_topic")
    return LaunchDescription([
        DeclareLaunchArgument("binary", default_value="/opt/mini-decision/bin/mini-decision"),
        DeclareLaunchArgument("params_file", default_value="/opt/mini-decision/config/node.yaml"),
        DeclareLaunchArgument("faces_topic", default_value="/mini/faces"),
        DeclareLaunchArgument("light_topic", default_value="/mini/light"),
        ExecuteProcess(
            cmd=[
                binary, "node", "--ros-args",
                "--params-file", params,
                "-r", ["/mini/faces:=", faces],
                "-r", ["/mini/light:=", light],
            ],
            output="screen",
            # SIGINT first: the node saves its state and leaves the graph.
            sigterm_timeout="5",
        ),
    ])
