"""Writing simulator logs as ROS 2 bags (through the optional ``rosbags`` package).

``pip install sievemcl[bag]`` installs it. The bag holds, with REP-105 frame names:

- ``/scan`` (``sensor_msgs/msg/LaserScan``, frame ``laser``) at the scan rate;
- ``/odom`` (``nav_msgs/msg/Odometry``, ``odom`` → ``base_link``) at the odometry rate, with the
  body-frame velocity of each odometry increment as twist;
- ``/tf`` (``tf2_msgs/msg/TFMessage``: ``odom`` → ``base_link``) with every odometry sample;
- ``/tf_static`` (``base_link`` → ``laser``) once, latched (transient-local QoS, as
  ``static_transform_publisher`` offers it);
- ``/ground_truth`` (``nav_msgs/msg/Odometry``, ``map`` → ``base_link``) at the odometry rate.

Stamps are ``start_time + t`` (sim time ``t`` from 0); a non-zero start keeps tf from reading a
zero stamp as "latest". Message types and hashes come from rosbags' ROS 2 Jazzy type store
(the definitions of these messages are the same since Humble).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sievemcl.errors import LogError
from sievemcl.se2 import between, quaternion_from_yaw

if TYPE_CHECKING:
    from sievemcl.sim.run import SimLog

__all__ = ["write_bag", "FRAMES", "TOPICS", "DEFAULT_START_TIME"]

#: REP-105 frame ids used in the bag.
FRAMES = {"map": "map", "odom": "odom", "base": "base_link", "laser": "laser"}
#: Topic → message type.
TOPICS = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/ground_truth": "nav_msgs/msg/Odometry",
}
#: Default bag time of sim time 0 [s] (2023-11-14T22:13:20Z).
DEFAULT_START_TIME = 1_700_000_000.0


def _require_rosbags() -> Any:
    try:
        import rosbags.rosbag2  # noqa: F401
        import rosbags.typesys  # noqa: F401
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "writing ROS 2 bags needs the optional 'rosbags' package: pip install 'sievemcl[bag]'"
        ) from exc
    import rosbags

    return rosbags


def _stamp(ts: Any, t_ns: int) -> Any:
    return ts.types["builtin_interfaces/msg/Time"](
        sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000
    )


def _quat(ts: Any, yaw: float) -> Any:
    x, y, z, w = (float(v) for v in quaternion_from_yaw(yaw))
    return ts.types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def _header(ts: Any, stamp: Any, frame_id: str) -> Any:
    return ts.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def _planar(ts: Any, kind: str, v: np.ndarray) -> Any:
    """The 3-vector message ``kind`` (a Vector3 or a Point) at ``(v[0], v[1], 0)``."""
    return ts.types[f"geometry_msgs/msg/{kind}"](x=float(v[0]), y=float(v[1]), z=0.0)


def _transform(ts: Any, stamp: Any, parent: str, child: str, pose: np.ndarray) -> Any:
    types = ts.types
    return types["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, stamp, parent),
        child_frame_id=child,
        transform=types["geometry_msgs/msg/Transform"](
            translation=_planar(ts, "Vector3", pose),
            rotation=_quat(ts, float(pose[2])),
        ),
    )


def _odometry(
    ts: Any, stamp: Any, parent: str, child: str, pose: np.ndarray, twist: np.ndarray
) -> Any:
    types = ts.types
    return types["nav_msgs/msg/Odometry"](
        header=_header(ts, stamp, parent),
        child_frame_id=child,
        pose=types["geometry_msgs/msg/PoseWithCovariance"](
            pose=types["geometry_msgs/msg/Pose"](
                position=_planar(ts, "Point", pose),
                orientation=_quat(ts, float(pose[2])),
            ),
            covariance=np.zeros(36, dtype=np.float64),
        ),
        twist=types["geometry_msgs/msg/TwistWithCovariance"](
            twist=types["geometry_msgs/msg/Twist"](
                linear=_planar(ts, "Vector3", twist),
                angular=types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=float(twist[2])),
            ),
            covariance=np.zeros(36, dtype=np.float64),
        ),
    )


def body_twists(poses: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Body-frame velocities of a pose sequence, (K, 3) float64 [vx m/s, vy m/s, ω rad/s].

    Entry ``k`` is the increment from pose ``k − 1`` to ``k`` divided by its duration (0 for
    ``k = 0``). ``poses``: (K, 3) [x, y, yaw]; ``times``: (K,) [s], increasing.
    """
    poses = np.asarray(poses, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    out = np.zeros_like(poses)
    if len(poses) < 2:
        return out
    out[1:] = between(poses[:-1], poses[1:]) / np.diff(times)[:, None]
    return out


def write_bag(
    log: SimLog,
    path: str | os.PathLike[str],
    *,
    start_time: float = DEFAULT_START_TIME,
    storage: str = "sqlite3",
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Writes ``log`` as a ROS 2 bag directory at ``path`` (which must not exist); returns it.

    ``start_time``: bag time of sim time 0 [s since the Unix epoch], > 0. ``storage``:
    ``"sqlite3"`` (readable by every ROS 2 release) or ``"mcap"``. ``progress(done, total)``:
    called after each odometry sample (with its scans) is written, ``total`` the number of
    samples (:meth:`sievemcl.progress.Progress.callback`).
    Raises :class:`sievemcl.LogError` if the bag cannot be written (the message names the path).
    """
    _require_rosbags()
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
    from rosbags.typesys import Stores, get_typestore

    if not (np.isfinite(start_time) and start_time > 0):
        raise LogError(f"{path}: start_time must be finite and > 0, got {start_time}")
    plugins = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}
    if storage not in plugins:
        raise LogError(f"{path}: storage must be 'sqlite3' or 'mcap', got {storage!r}")
    ts = get_typestore(Stores.ROS2_JAZZY)
    bag = Path(path)
    zero = QosTime(sec=0, nsec=0)

    def qos(durability: QosDurability, depth: int) -> Qos:
        return Qos(
            history=QosHistory.KEEP_LAST,
            depth=depth,
            reliability=QosReliability.RELIABLE,
            durability=durability,
            deadline=zero,
            lifespan=zero,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False,
        )

    volatile = [qos(QosDurability.VOLATILE, 10)]
    latched = [qos(QosDurability.TRANSIENT_LOCAL, 1)]
    t0_ns = int(round(start_time * 1e9))

    def ns(t: float) -> int:
        return t0_ns + int(round(float(t) * 1e9))

    odom_t = log.odom_times
    odom = log.odom_stream
    truth = log.true_stream
    odom_tw = body_twists(odom, odom_t)
    true_tw = body_twists(truth, odom_t)
    ranges = log.ranges
    m = ranges.shape[1]
    scan_time = float(log.times[1] - log.times[0]) if len(log.times) > 1 else 0.0
    empty = np.zeros(0, dtype=np.float32)
    f = FRAMES
    try:
        with Writer(bag, version=8, storage_plugin=plugins[storage]) as w:
            conns = {
                topic: w.add_connection(
                    topic,
                    msgtype,
                    typestore=ts,
                    offered_qos_profiles=latched if topic == "/tf_static" else volatile,
                )
                for topic, msgtype in TOPICS.items()
            }

            def put(topic: str, t_ns: int, msg: Any) -> None:
                w.write(conns[topic], t_ns, ts.serialize_cdr(msg, TOPICS[topic]))

            tf_msg = ts.types["tf2_msgs/msg/TFMessage"]
            stamp0 = _stamp(ts, ns(0.0))
            put(
                "/tf_static",
                ns(0.0),
                tf_msg(
                    transforms=[
                        _transform(
                            ts, stamp0, f["base"], f["laser"], np.asarray(log.base_from_laser)
                        )
                    ]
                ),
            )
            scan_k = 0
            for k in range(len(odom_t)):
                t_ns = ns(odom_t[k])
                stamp = _stamp(ts, t_ns)
                put(
                    "/odom",
                    t_ns,
                    _odometry(ts, stamp, f["odom"], f["base"], odom[k], odom_tw[k]),
                )
                put(
                    "/tf",
                    t_ns,
                    tf_msg(transforms=[_transform(ts, stamp, f["odom"], f["base"], odom[k])]),
                )
                put(
                    "/ground_truth",
                    t_ns,
                    _odometry(ts, stamp, f["map"], f["base"], truth[k], true_tw[k]),
                )
                # Scans coincide with odometry samples (the simulator guarantees it).
                while scan_k < len(log.times) and ns(log.times[scan_k]) <= t_ns:
                    st = ns(log.times[scan_k])
                    msg = ts.types["sensor_msgs/msg/LaserScan"](
                        header=_header(ts, _stamp(ts, st), f["laser"]),
                        angle_min=float(log.angle_min),
                        angle_max=float(log.angle_min + (m - 1) * log.angle_increment),
                        angle_increment=float(log.angle_increment),
                        time_increment=0.0,
                        scan_time=scan_time,
                        range_min=float(log.range_min),
                        range_max=float(log.range_max),
                        ranges=np.ascontiguousarray(ranges[scan_k], dtype=np.float32),
                        intensities=empty,
                    )
                    put("/scan", st, msg)
                    scan_k += 1
                if progress is not None:
                    progress(k + 1, len(odom_t))
    except WriterError as exc:
        raise LogError(f"{bag}: cannot write the bag: {exc}") from None
    return bag
