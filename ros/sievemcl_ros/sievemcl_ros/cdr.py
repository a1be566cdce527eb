"""``nav2_msgs/ParticleCloud`` serialised with numpy, for ``Publisher.publish(bytes)``.

rclpy converts a message with 2000 nested ``Particle`` objects element by element in Python
objects: building and serialising one cloud costs 30-140 ms on this project's 2-core machine
(measured 2026-12-15, loaded), which would stall a 10 Hz filter. The cloud's wire format is
simple, so it is written here directly: classic CDR (XCDR1), little endian, as rmw_fastrtps
serialises ROS 2 messages. A test compares the bytes with rclpy's own
``serialize_message`` (tests/ros/live/test_ros_cdr.py).

Pure numpy, no ROS import.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["bounded_cloud", "particle_cloud_cdr", "particle_cloud_from_cdr"]

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian


def particle_cloud_cdr(
    sec: int,
    nanosec: int,
    frame_id: str,
    poses: npt.ArrayLike,
    weights: npt.ArrayLike,
) -> bytes:
    """The serialised ``nav2_msgs/msg/ParticleCloud``.

    ``sec``, ``nanosec``: the header stamp; ``frame_id``: its frame; ``poses``: (N, 3)
    [x m, y m, yaw rad]; ``weights``: (N,). Each particle's pose has z = 0 and the planar
    quaternion ``[0, 0, sin(yaw/2), cos(yaw/2)]``.
    """
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(w) != len(p):
        raise ValueError(f"weights: {len(w)} for {len(p)} poses")
    name = frame_id.encode("utf-8") + b"\x00"
    out = bytearray(_ENCAPSULATION)
    # Alignment counts from the end of the 4-byte encapsulation header.
    out += np.array([sec], dtype="<i4").tobytes() + np.array([nanosec], dtype="<u4").tobytes()
    out += np.array([len(name)], dtype="<u4").tobytes() + name
    out += b"\x00" * (-(len(out) - 4) % 4)
    out += np.array([len(p)], dtype="<u4").tobytes()
    if len(p):
        out += b"\x00" * (-(len(out) - 4) % 8)
        half = p[:, 2] / 2.0
        body = np.zeros((len(p), 8), dtype="<f8")
        body[:, 0], body[:, 1] = p[:, 0], p[:, 1]
        body[:, 5], body[:, 6] = np.sin(half), np.cos(half)
        body[:, 7] = w
        out += body.tobytes()
    return bytes(out)


def bounded_cloud(
    poses: npt.ArrayLike, weights: npt.ArrayLike, max_poses: int
) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_poses`` [>= 1] of the particles, for display: all of them with their
    weights when there are no more than that, else ``max_poses`` drawn by weight with
    systematic (low-variance) resampling at the fixed offset 1/2, each weighing
    ``1 / max_poses``.

    Systematic drawing keeps every particle whose weight is at least ``1 / max_poses`` of the
    total and the particles' order; the fixed offset makes the draw deterministic (no random
    stream: a display must not consume the filter's). ``poses``: (N, 3); ``weights``: (N,),
    >= 0. Returns ``(poses (M, 3), weights (M,))``, M = min(N, max_poses).
    """
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(w) != len(p):
        raise ValueError(f"weights: {len(w)} for {len(p)} poses")
    if max_poses < 1:
        raise ValueError(f"max_poses: expected >= 1, got {max_poses}")
    if len(p) <= max_poses:
        return p, w
    c = np.cumsum(w)
    total = c[-1]
    if not (np.isfinite(total) and total > 0):  # no usable weights: evenly spaced particles
        idx = (np.arange(max_poses) * len(p)) // max_poses
    else:
        u = (np.arange(max_poses) + 0.5) * (total / max_poses)
        idx = np.minimum(np.searchsorted(c, u, side="right"), len(p) - 1)
    return p[idx], np.full(max_poses, 1.0 / max_poses)


def particle_cloud_from_cdr(data: bytes) -> tuple[int, int, str, np.ndarray, np.ndarray]:
    """The inverse of :func:`particle_cloud_cdr`, for any serialised ``ParticleCloud`` (a
    subscriber's ``raw=True`` bytes): ``(sec, nanosec, frame_id, poses (N, 3) [x, y, yaw],
    weights (N,))``, yaw from each quaternion's z and w (planar particles).

    Raises ``ValueError`` for bytes that are not one (wrong encapsulation, truncated).
    """
    buf = memoryview(data)
    if bytes(buf[:4]) != _ENCAPSULATION or len(buf) < 16:
        raise ValueError("not a little-endian CDR ParticleCloud")
    sec = int(np.frombuffer(buf, "<i4", 1, 4)[0])
    nanosec = int(np.frombuffer(buf, "<u4", 1, 8)[0])
    n_name = int(np.frombuffer(buf, "<u4", 1, 12)[0])
    at = 16 + n_name
    if n_name < 1 or at + 4 > len(buf) + 3:
        raise ValueError("truncated ParticleCloud header")
    frame = bytes(buf[16 : at - 1]).decode("utf-8")
    at += -(at - 4) % 4
    count = int(np.frombuffer(buf, "<u4", 1, at)[0])
    at += 4
    if count:
        at += -(at - 4) % 8
    if at + 64 * count > len(buf):
        raise ValueError(f"truncated ParticleCloud: {count} particles in {len(buf)} bytes")
    body = np.frombuffer(buf, "<f8", 8 * count, at).reshape(count, 8)
    yaw = 2.0 * np.arctan2(body[:, 5], body[:, 6])
    poses = np.stack([body[:, 0], body[:, 1], (yaw + np.pi) % (2 * np.pi) - np.pi], axis=1)
    return sec, nanosec, frame, poses, body[:, 7].copy()
