"""The Python modules each node needs, checked as its process starts, before it imports or serves
anything.

A module that cannot be found ends the process with exit 1 and one line naming it and how to install
it, e.g. ``skill_server: missing Python module 'sklearn': pip install scikit-learn (a colcon
workspace: rosdep install --from-paths src --ignore-src -y)``, instead of a traceback at import or
an internal error at the first request that needs it. The check looks modules up
(:func:`importlib.util.find_spec`) without importing them (scikit-learn takes seconds to import).
Imports nothing but the standard library.
"""

from __future__ import annotations

import importlib.util
import sys
from typing import Sequence

#: pip's distribution of a module (their rosdep keys are in package.xml)
PIP = {
    "numpy": "numpy",
    "sklearn": "scikit-learn",
    "yaml": "PyYAML",
    "mcap": "mcap",
    "zstandard": "zstandard",
    "rosbags": "rosbags",
}
#: how the ROS modules come
RCLPY = "source /opt/ros/jazzy/setup.bash, or pip install 'ros-jazzy-rclpy[fastrtps]'"
MEP_MSGS = "build the interfaces (scripts/run does it; a workspace: colcon build, then source)"
ROS = {"rclpy": RCLPY, "mep_msgs": MEP_MSGS}

#: what every node imports (ROS: rclpy and the interfaces; the core: numpy, world files: PyYAML)
COMMON = ("rclpy", "mep_msgs", "numpy", "yaml")
#: the modules of each node (``ros2 run mep_ros <node>``), lazy imports included
NEEDS: dict[str, tuple[str, ...]] = {
    "world_sim": COMMON,
    "skill_server": (*COMMON, "sklearn"),
    "goal_executor": COMMON,
    "recorder": (*COMMON, "mcap", "zstandard", "rosbags"),
    "robot_bridge": COMMON,
}

WORKSPACE = "rosdep install --from-paths src --ignore-src -y"


def missing(modules: Sequence[str]) -> str:
    """The first of ``modules`` that cannot be found ('' when all can)."""
    for name in modules:
        try:
            if importlib.util.find_spec(name) is None:
                return name
        except (ImportError, ValueError):
            return name
    return ""


def refusal(node: str, module: str) -> str:
    """The one line of a node started without ``module``."""
    if module in ROS:
        return f"{node}: missing Python module {module!r}: {ROS[module]}"
    how = f"pip install {PIP.get(module, module)}"
    return f"{node}: missing Python module {module!r}: {how} (a colcon workspace: {WORKSPACE})"


def check(node: str) -> None:
    """Exit 1 with :func:`refusal`'s line when a module ``node`` needs cannot be found."""
    module = missing(NEEDS.get(node, COMMON))
    if module:
        print(refusal(node, module), file=sys.stderr, flush=True)
        raise SystemExit(1)
