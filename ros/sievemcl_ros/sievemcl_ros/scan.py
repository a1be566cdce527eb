"""A ``sensor_msgs/LaserScan``'s fields as a :class:`sievemcl.LaserScan` in the base frame.

Pure Python and numpy, no ROS import. As nav2_amcl does, the beam angles are expressed in the
robot's base frame through the laser's mounting transform: a laser mounted upside down (rolled
by π: its beams turn clockwise seen from above) has its angles mirrored, which the core's scan
takes as a negative ``angle_increment``, as it does a driver's clockwise scan.

The fields are checked by the core's ``LaserScan`` (``sensor/scan.rs``: readings, finite
angles, a non-zero increment, range limits), which raises :class:`sievemcl.ScanError` naming
the field. Only what the message adds is checked here: its ``angle_max``, redundant with the
other angles, must agree with them.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from sievemcl import LaserScan
from sievemcl.errors import ScanError
from sievemcl_ros.tf_buffer import Transform

__all__ = ["scan_in_base"]


def _scan_error(field: str, why: str) -> ScanError:
    e = ScanError(f"invalid laser scan `{field}`: {why}")
    e.field = field
    return e


def scan_in_base(
    ranges: npt.ArrayLike,
    angle_min: float,
    angle_max: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    base_from_laser: Transform,
) -> LaserScan:
    """The scan with its beams' angles in the base frame.

    ``ranges``: (M,) [m], the message's readings (NaN and ±inf are invalid readings, as in the
    message); ``angle_min``, ``angle_max``, ``angle_increment`` [rad] in the laser frame;
    ``range_min``, ``range_max`` [m]; ``base_from_laser``: the laser's mounting.

    The message's ``angle_max`` must agree with the other two: ``M`` readings from
    ``angle_min`` by ``angle_increment`` end within one increment of it (drivers round it either
    way). Raises :class:`sievemcl.ScanError` naming the field for a malformed scan.
    """
    # Upside down: the laser's z axis points down, and a beam at angle θ in the laser frame
    # points at −θ (plus the mounting's heading) in the base frame.
    z_up = Transform(rotation=base_from_laser.rotation).apply((0.0, 0.0, 1.0))[2]
    sign = -1.0 if z_up < 0.0 else 1.0
    tx, ty, _ = base_from_laser.translation
    scan = LaserScan(
        np.asarray(ranges, dtype=np.float32),
        angle_min=sign * angle_min,
        angle_increment=sign * angle_increment,
        range_min=float(range_min),
        range_max=float(range_max),
        base_from_laser=(tx, ty, base_from_laser.yaw),
    )
    n = len(scan)
    span = (angle_max - angle_min) / angle_increment
    if not math.isfinite(span) or abs(span - (n - 1)) > 1.0 + 1e-6:
        raise _scan_error(
            "ranges",
            f"{n} readings, but angle_min {angle_min:.6f} to angle_max {angle_max:.6f} by "
            f"angle_increment {angle_increment:.6f} make "
            f"{round(span) + 1 if math.isfinite(span) else 'no whole number of'}",
        )
    return scan
