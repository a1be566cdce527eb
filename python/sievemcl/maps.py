"""Occupancy grid maps: :class:`OccupancyGrid` and ROS map_server files."""

from __future__ import annotations

from sievemcl import _core


class OccupancyGrid(_core.OccupancyGrid):
    """A 2D occupancy grid as ``nav_msgs/OccupancyGrid``."""


__all__ = ["OccupancyGrid"]
