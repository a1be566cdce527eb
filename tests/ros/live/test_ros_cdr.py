"""The numpy serialisation of nav2_msgs/ParticleCloud against rclpy's own (needs rclpy, not
DDS): rclpy reads our bytes back to the same message, and every byte but CDR's padding (which
rclpy leaves uninitialised) is the same."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import require_module
from sievemcl_ros.cdr import particle_cloud_cdr

rclpy_serialization = require_module("rclpy.serialization")
nav2_msgs_msg = require_module("nav2_msgs.msg")


def message(sec: int, nanosec: int, frame: str, poses: np.ndarray, weights: np.ndarray):
    m = nav2_msgs_msg.ParticleCloud()
    m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
    m.header.frame_id = frame
    out = []
    for (x, y, yaw), w in zip(poses.tolist(), weights.tolist(), strict=True):
        p = nav2_msgs_msg.Particle()
        p.pose.position.x, p.pose.position.y = x, y
        p.pose.orientation.z, p.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        p.weight = w
        out.append(p)
    m.particles = out
    return m


@pytest.mark.parametrize(
    ("n", "frame"), [(0, "map"), (1, "m"), (5, "map"), (300, "mapxy"), (3, ""), (2, "wörld")]
)
def test_same_message_as_rclpy(n: int, frame: str) -> None:
    rng = np.random.default_rng(n)
    poses = rng.normal(size=(n, 3)) * [5, 5, 3]
    weights = rng.random(n)
    ours = particle_cloud_cdr(1_797_000_000, 123_456_789, frame, poses, weights)
    msg = message(1_797_000_000, 123_456_789, frame, poses, weights)
    theirs = rclpy_serialization.serialize_message(msg)
    assert len(ours) == len(theirs)
    back = rclpy_serialization.deserialize_message(ours, nav2_msgs_msg.ParticleCloud)
    assert back == msg
    # The fields' bytes are equal: the header through the frame name's terminating zero, the
    # particle count and the particles (the padding between them is rclpy's garbage).
    header = 4 + 8 + 4 + len(frame.encode()) + 1
    assert ours[:header] == theirs[:header]
    at = 4 + (header - 4 + 3) // 4 * 4  # the count, 4-aligned after the encapsulation
    count = slice(at, at + 4)
    assert ours[count] == theirs[count] == n.to_bytes(4, "little")
    assert ours[len(ours) - 64 * n :] == theirs[len(theirs) - 64 * n :]
