"""sievemcl as a ROS 2 node: the ament_python package ``sievemcl_ros``, a drop-in replacement
for nav2_amcl (``docs/ros2.md``). All of sievemcl's ROS code lives in this package; the
``sievemcl`` library, which it uses, knows nothing of ROS.

- :mod:`sievemcl_ros.node`: the ``amcl`` lifecycle node. It imports rclpy and the ROS message
  packages, so it is importable only in a ROS 2 environment (``make ros-env`` builds one from
  PyPI); :mod:`sievemcl_ros.player` (a simulated robot, for the tests) likewise.
- Plain Python, importable anywhere and unit-tested without ROS: :mod:`sievemcl_ros.params`
  (the node's keys, declared once, and the filter's), :mod:`sievemcl_ros.tf_buffer` (the
  transform buffer over ``/tf`` and ``/tf_static``), :mod:`sievemcl_ros.scan` (a scan's beams
  in the base frame), :mod:`sievemcl_ros.bond` (the bond with nav2's lifecycle manager),
  :mod:`sievemcl_ros.diagnostics` (the health on ``/diagnostics``),
  :mod:`sievemcl_ros.saved_pose` (the saved-pose file), :mod:`sievemcl_ros.cdr` (the particle
  cloud's bytes) and :mod:`sievemcl_ros.bringup` (what the launch files start).

:func:`main` is the ``amcl`` executable (``ros2 run sievemcl_ros amcl``), ``sievemcl-ros`` and
``python -m sievemcl_ros``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the node (``sievemcl-ros --ros-args -r __node:=amcl --params-file FILE``).

    Without rclpy it prints one line saying what is missing and returns 2.
    """
    try:
        from sievemcl_ros.node import main as node_main
    except ImportError as e:
        print(
            "sievemcl-ros: error: the node needs ROS 2 Jazzy's rclpy and the tf2_msgs, "
            f"nav2_msgs, bond and diagnostic_msgs packages ({e}); see docs/ros2.md",
            file=sys.stderr,
        )
        return 2
    return node_main(argv)
