"""cloth_sim.launch.py: ROS 2 launch file for cloth_node (for users with ROS 2 Jazzy installed; the node itself needs no ROS install).

    ros2 launch launch_scripts/cloth_sim.launch.py
    ros2 launch launch_scripts/cloth_sim.launch.py namespace:=dancer1 params_file:=config/cloth_sim.skeleton_topic.yaml \\
        skeleton_topic:=/mocap/skeleton visualise:=true

Launch arguments (`ros2 launch ... --show-args`): namespace, node_name, params_file (default the
demo's config/cloth_sim.demo.yaml), skeleton_source (overrides the file's skeleton.source when
set), skeleton_topic / points_topic / markers_topic (remaps of `skeleton`, `cloth/points`,
`cloth/markers`), log_level, visualise (also start launch_scripts/visualise.py with the
repository's .venv Python and launch_scripts/env.sh's environment).
The executable is the one cargo builds: <repository>/target/release/cloth_node
(`bash launch_scripts/build.sh`). DDS discovery stays as the environment sets it (ROS_DOMAIN_ID,
ROS_AUTOMATIC_DISCOVERY_RANGE).
"""

import os
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, LogInfo
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

REPO = Path(__file__).resolve().parents[1]
EXECUTABLE = REPO / "target" / "release" / "cloth_node"
DEFAULT_PARAMS = REPO / "config" / "cloth_sim.demo.yaml"
VISUALISER = REPO / "launch_scripts" / "visualise.py"
VENV_PYTHON = REPO / ".venv" / "bin" / "python"
FASTDDS_PROFILE = REPO / "config" / "fastdds_large_messages.xml"
INTERFACES = REPO / "build" / "python_interfaces" / "install"


# What the visualiser keeps from the caller's environment. Not PYTHONPATH, LD_LIBRARY_PATH or
# AMENT_PREFIX_PATH: a sourced ROS install (Python 3.12) would shadow the venv's rclpy wheels (3.11).
_KEEP = ("PATH", "HOME", "USER", "LANG", "LC_ALL", "TERM", "DISPLAY", "XAUTHORITY", "WAYLAND_DISPLAY",
         "XDG_RUNTIME_DIR", "MPLBACKEND", "ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY",
         "ROS_STATIC_PEERS")


def _visualiser_env() -> dict:
    """launch_scripts/env.sh's environment for the visualiser: the built message types (and the Fast DDS profile if asked for)."""
    env = {k: os.environ[k] for k in _KEEP if k in os.environ}
    env["PYTHONPATH"] = str(INTERFACES / "lib" / "python3.11" / "site-packages")
    env["LD_LIBRARY_PATH"] = str(INTERFACES / "lib")
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    # Stock Fast DDS, as env.sh: the profile is only an option for messages over 1 MB.
    if os.environ.get("CLOTH_SIM_LARGE_MESSAGES") == "1":
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILE)
    return env


def _node(parameters: list, condition) -> Node:
    return Node(
        executable=str(EXECUTABLE),
        name=LaunchConfiguration("node_name"),
        namespace=LaunchConfiguration("namespace"),
        output="screen",
        parameters=parameters,
        remappings=[
            ("skeleton", LaunchConfiguration("skeleton_topic")),
            ("cloth/points", LaunchConfiguration("points_topic")),
            ("cloth/markers", LaunchConfiguration("markers_topic")),
        ],
        ros_arguments=["--log-level", LaunchConfiguration("log_level")],
        condition=condition,
    )


def generate_launch_description() -> LaunchDescription:
    """The node (with the parameter file, namespace and remaps) and, optionally, the visualiser."""
    source = LaunchConfiguration("skeleton_source")
    given = PythonExpression(["'", source, "' != ''"])
    args = [
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the node and its topics"),
        DeclareLaunchArgument("node_name", default_value="cloth_sim", description="node name"),
        DeclareLaunchArgument("params_file", default_value=str(DEFAULT_PARAMS),
                              description="ROS parameter YAML (see config/)"),
        DeclareLaunchArgument("skeleton_source", default_value="",
                              description="demo, tf or topic; empty keeps the parameter file's"),
        DeclareLaunchArgument("skeleton_topic", default_value="skeleton",
                              description="where cloth_sim/msg/Skeleton comes from (skeleton.source topic)"),
        DeclareLaunchArgument("points_topic", default_value="cloth/points", description="remap of cloth/points"),
        DeclareLaunchArgument("markers_topic", default_value="cloth/markers", description="remap of cloth/markers"),
        DeclareLaunchArgument("log_level", default_value="info", description="debug, info, warn, error"),
        DeclareLaunchArgument("visualise", default_value="false",
                              description="also start visualise.py (it reads the unremapped cloth/ topics)"),
    ]
    params_file = LaunchConfiguration("params_file")
    visualiser = ExecuteProcess(
        cmd=[str(VENV_PYTHON), str(VISUALISER), ["--ns=", LaunchConfiguration("namespace")]],
        env=_visualiser_env(),
        output="screen",
        condition=IfCondition(LaunchConfiguration("visualise")),
    )
    return LaunchDescription(args + [
        LogInfo(msg=["cloth_sim: ", str(EXECUTABLE), " (build it with `bash launch_scripts/build.sh`)"]),
        # skeleton_source given on the command line wins over the file's skeleton.source.
        _node([params_file], UnlessCondition(given)),
        _node([params_file, {"skeleton.source": source}], IfCondition(given)),
        visualiser,
    ])
