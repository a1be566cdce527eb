"""The numpy ParticleCloud serialisation read back (the comparison with rclpy's bytes is in
tests/ros/live/test_ros_cdr.py, which needs rclpy)."""

from __future__ import annotations

import numpy as np
import pytest

from sievemcl_ros.cdr import particle_cloud_cdr, particle_cloud_from_cdr


@pytest.mark.parametrize(("n", "frame"), [(0, "map"), (1, ""), (7, "mapxy"), (2500, "wörld")])
def test_round_trip(n: int, frame: str) -> None:
    rng = np.random.default_rng(n)
    poses = np.column_stack([rng.normal(size=(n, 2)) * 5, rng.uniform(-3.1, 3.1, n)])
    weights = rng.random(n)
    data = particle_cloud_cdr(12, 345, frame, poses, weights)
    sec, nanosec, f, p, w = particle_cloud_from_cdr(data)
    assert (sec, nanosec, f) == (12, 345, frame)
    assert np.allclose(p, poses, atol=1e-12) and np.array_equal(w, weights)


def test_layout_by_hand() -> None:
    # 4 encapsulation + 8 stamp + 4 length + "map\0" = 20, count at 20 (payload offset 16,
    # 4-aligned), particles 8-aligned in the payload: from 28 (payload 24).
    data = particle_cloud_cdr(1, 2, "map", [[1.0, 2.0, 0.0]], [0.5])
    assert len(data) == 28 + 64
    assert data[16:20] == b"map\x00" and data[20:24] == (1).to_bytes(4, "little")
    body = np.frombuffer(data[28:], "<f8")
    assert body.tolist() == [1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5]


def test_garbage_is_refused() -> None:
    data = particle_cloud_cdr(1, 2, "map", np.zeros((3, 3)), np.ones(3))
    with pytest.raises(ValueError, match="truncated"):
        particle_cloud_from_cdr(data[:-8])
    with pytest.raises(ValueError, match="CDR"):
        particle_cloud_from_cdr(b"\x00\x00" + data[2:])
    with pytest.raises(ValueError, match="weights"):
        particle_cloud_cdr(1, 2, "map", np.zeros((3, 3)), np.ones(2))
