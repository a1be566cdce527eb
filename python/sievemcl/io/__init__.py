"""Reading and writing logs: real-data readers in pure Python, and ROS 2 bags.

- :class:`RecordedLog` (:mod:`.log`): a recorded log that
  :func:`sievemcl.experiments.run_log` runs on, as it runs on a simulated
  :class:`sievemcl.sim.SimLog`.
- :func:`read_carmen` (:mod:`.carmen`): CARMEN logs (``FLASER``, ``RLASER``, ``ROBOTLASER1``,
  ``ODOM``).
- :func:`read_wean_map`, :func:`read_wean_log` (:mod:`.wean`): the CMU Wean Hall map and logs.
- :func:`read_bag` (:mod:`.bag.read`): ROS 1 ``.bag`` files and ROS 2 bag folders (the optional
  ``rosbags`` package, imported only when a bag is read).
- :func:`read_log` (:mod:`.detect`): any of these logs, its format sniffed
  (:func:`sniff_format`) or named; :func:`read_map`: a map_server or BeeSoft map.
- :func:`read_tum`, :func:`write_tum` (:mod:`.tum`): 2D trajectories in the TUM RGB-D format.
- :mod:`.bag.write`: writing simulator logs as ROS 2 bags, also importable under its documented
  path ``sievemcl.io.rosbag2`` (it needs the optional ``rosbags`` package, imported only when a
  bag is written).
"""

from __future__ import annotations

from sievemcl.io.bag.read import read_bag
from sievemcl.io.carmen import read_carmen
from sievemcl.io.detect import read_log, read_map, sniff_format
from sievemcl.io.log import RecordedLog, ScanGeometry
from sievemcl.io.tum import read_tum, write_tum
from sievemcl.io.wean import read_wean_log, read_wean_map

__all__ = [
    "RecordedLog",
    "ScanGeometry",
    "read_bag",
    "read_carmen",
    "read_log",
    "read_map",
    "read_tum",
    "read_wean_log",
    "read_wean_map",
    "sniff_format",
    "write_tum",
]
