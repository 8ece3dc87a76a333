"""The twin as three processes: simulator, estimator and controller with their parameter files.

    ros2 launch roller_twin twin.launch.py                       # /roller/..., wall clock
    ros2 launch roller_twin twin.launch.py namespace:=/roller2   # a second twin, no crosstalk
    ros2 launch roller_twin twin.launch.py use_sim_time:=true    # simulated time (/clock)
    ros2 launch roller_twin twin.launch.py foxglove:=true        # + foxglove_bridge if installed

Arguments:
- ``namespace`` (default ``/``): every node and its relative topics move under it
  (``/roller2/roller/vibration``, ...); ``/diagnostics`` and ``/clock`` stay global.
- ``use_sim_time`` (default ``false``): the simulator runs its ``sim_time`` clock and publishes
  ``/clock``; the estimator and controller follow it.
- ``scenario`` (default ``dd138_sand_bed``): a name in share/roller_twin/config/scenarios or a file.
- ``strategy`` (default ``resonance_tracking``): the controller strategy.
- ``foxglove`` (default ``false``): include foxglove_bridge's launch file, when that package is
  installed (``apt install ros-jazzy-foxglove-bridge``); without it the argument is ignored.

Parameter files: share/roller_twin/config/{simulator,estimator,controller}.yaml.
"""
import os

import yaml

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction, IncludeLaunchDescription
from launch.conditions import IfCondition
from launch.launch_description_sources import AnyLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node, PushRosNamespace

PACKAGE = "roller_twin"
NODES = ("simulator", "estimator", "controller")     # executables of setup.py, one process each


def _config(node: str) -> dict:
    """The ``ros__parameters`` of share/roller_twin/config/<node>.yaml, as a dict: launch_ros
    writes it for the node's fully qualified name, so it applies in any namespace (a file's
    ``simulator:`` section would match ``/simulator`` only)."""
    path = os.path.join(get_package_share_directory(PACKAGE), "config", f"{node}.yaml")
    with open(path, encoding="utf-8") as f:
        return (yaml.safe_load(f) or {})[node]["ros__parameters"]


def _foxglove_bridge():
    """foxglove_bridge's launch file, included on ``foxglove:=true``; none if not installed."""
    try:
        share = get_package_share_directory("foxglove_bridge")
    except PackageNotFoundError:
        return []
    source = AnyLaunchDescriptionSource(os.path.join(share, "launch", "foxglove_bridge_launch.xml"))
    return [IncludeLaunchDescription(source, condition=IfCondition(LaunchConfiguration("foxglove")))]


def generate_launch_description() -> LaunchDescription:
    sim_time = LaunchConfiguration("use_sim_time")
    clock = PythonExpression(["'sim_time' if '", sim_time, "'.lower() == 'true' else 'real_time'"])
    nodes = [
        Node(package=PACKAGE, executable="simulator", name="simulator", output="screen",
             parameters=[_config("simulator"),
                         {"scenario": LaunchConfiguration("scenario"), "clock": clock}]),
        Node(package=PACKAGE, executable="estimator", name="estimator", output="screen",
             parameters=[_config("estimator"), {"use_sim_time": sim_time}]),
        Node(package=PACKAGE, executable="controller", name="controller", output="screen",
             parameters=[_config("controller"),
                         {"use_sim_time": sim_time, "strategy": LaunchConfiguration("strategy")}]),
    ]
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="/", description="namespace of the twin"),
        DeclareLaunchArgument("use_sim_time", default_value="false", description="simulated time"),
        DeclareLaunchArgument("scenario", default_value="dd138_sand_bed", description="scenario"),
        DeclareLaunchArgument("strategy", default_value="resonance_tracking",
                              description="controller strategy: fixed, resonance_tracking, decoupling_guard"),
        DeclareLaunchArgument("foxglove", default_value="false", description="start foxglove_bridge"),
        GroupAction([PushRosNamespace(LaunchConfiguration("namespace")), *nodes]),
        *_foxglove_bridge(),
    ])
