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
    workdir = LaunchConfiguration("workdir")
    return LaunchDescription([
        DeclareLaunchArgument("binary", default_value="/opt/mini-decision/bin/mini-decision"),
        DeclareLaunchArgument("params_file", default_value="/opt/mini-decision/config/node.yaml"),
        DeclareLaunchArgument("faces_topic", default_value="/mini/faces"),
        DeclareLaunchArgument("light_topic", default_value="/mini/light"),
        # Relative paths of the parameters (models_dir, policy_path) resolve
        # here, as under the systemd unit, wherever `ros2 launch` was run.
        DeclareLaunchArgument("workdir", default_value="/opt/mini-decision"),
        ExecuteProcess(
            cmd=[
                binary, "node", "--ros-args",
                "--params-file", params,
                "-r", ["/mini/faces:=", faces],
                "-r", ["/mini/light:=", light],
            ],
            cwd=workdir,
            output="screen",
            # SIGINT first: the node saves its state and leaves the graph.
            sigterm_timeout="5",
        ),
    ])
