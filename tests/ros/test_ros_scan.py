"""A scan's beams in the base frame (sievemcl_ros.scan), without ROS.

Cross-check: the end points that the returned LaserScan implies (its angles, ranges and planar
mounting) against the laser-frame end points carried through the full 3D mounting transform.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sievemcl import ScanError
from sievemcl_ros.scan import scan_in_base
from sievemcl_ros.tf_buffer import Transform


def rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def endpoints_of(scan) -> np.ndarray:
    x, y, yaw = scan.base_from_laser
    a = scan.angles + yaw
    r = scan.ranges.astype(np.float64)
    return np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)


def endpoints_direct(ranges, angle_min, inc, mount: Transform) -> np.ndarray:
    out = []
    for k, r in enumerate(ranges):
        a = angle_min + k * inc
        out.append(mount.apply((r * math.cos(a), r * math.sin(a), 0.0))[:2])
    return np.array(out)


@pytest.mark.parametrize(
    ("roll", "yaw", "inc"),
    [
        (0.0, 0.0, 0.01),  # upright, straight ahead
        (0.0, 2.5, 0.01),  # facing backwards-left
        (math.pi, 0.3, 0.01),  # upside down: beams turn clockwise seen from above
        (0.0, -1.0, -0.01),  # a driver scanning with a negative increment
        (math.pi, 1.0, -0.01),  # both
    ],
)
def test_end_points_match_the_3d_mounting(roll: float, yaw: float, inc: float) -> None:
    rng = np.random.default_rng(3)
    n = 121
    ranges = rng.uniform(0.5, 6.0, size=n).astype(np.float32)
    angle_min = -0.6
    mount = Transform((0.2, -0.05, 0.3), rpy(roll, 0.0, yaw))
    scan = scan_in_base(ranges, angle_min, angle_min + (n - 1) * inc, inc, 0.05, 8.0, mount)
    got = endpoints_of(scan)
    want = endpoints_direct(ranges.astype(np.float64), angle_min, inc, mount)
    # Sort both by bearing from the mount: a reversed scan lists the same points backwards.
    assert np.allclose(
        sorted(map(tuple, got.round(9))), sorted(map(tuple, want.round(9))), atol=1e-6
    )
    # The readings are passed as they are: a mirrored or clockwise scan has a negative
    # increment in the core's scan, which takes it as it is.
    assert np.array_equal(scan.ranges, ranges)
    assert scan.angle_increment == (-inc if roll else inc)


def test_angle_max_may_be_rounded_by_one_increment() -> None:
    mount = Transform()
    r = np.full(10, 2.0, dtype=np.float32)
    for angle_max in (0.8, 0.9, 1.0):  # 10 readings by 0.1 from 0.0 end at 0.9
        scan_in_base(r, 0.0, angle_max, 0.1, 0.0, 8.0, mount)
    with pytest.raises(ScanError, match="10 readings") as e:
        scan_in_base(r, 0.0, 1.2, 0.1, 0.0, 8.0, mount)
    assert e.value.field == "ranges"


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        (dict(ranges=np.ones(1, dtype=np.float32)), "ranges"),
        (dict(angle_min=math.nan), "angle_min"),
        (dict(angle_increment=math.inf), "angle_increment"),
        (dict(angle_increment=0.0), "angle_increment"),
        (dict(range_min=5.0, range_max=2.0), "range_max"),
        (dict(range_min=-1.0), "range_min"),
        (dict(range_max=math.nan), "range_max"),
    ],
)
def test_malformed_scans_are_errors_naming_the_field(kw: dict, field: str) -> None:
    args = dict(
        ranges=np.full(11, 2.0, dtype=np.float32),
        angle_min=-0.5,
        angle_max=0.5,
        angle_increment=0.1,
        range_min=0.0,
        range_max=8.0,
    )
    args.update(kw)
    with pytest.raises(ScanError) as e:
        scan_in_base(base_from_laser=Transform(), **args)
    assert e.value.field == field


def test_invalid_readings_stay_invalid() -> None:
    r = np.array([1.0, np.nan, np.inf, 3.0], dtype=np.float32)
    scan = scan_in_base(r, 0.0, 0.3, 0.1, 0.0, 8.0, Transform())
    assert scan.valid.tolist() == [True, False, False, True]
