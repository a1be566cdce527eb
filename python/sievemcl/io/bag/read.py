"""Reading ROS 1 bags (``.bag``) and ROS 2 bags (sqlite3 or mcap folders) without ROS.

:func:`read_bag` turns one laser's ``sensor_msgs/msg/LaserScan`` messages, the odometry and
(optionally) a ground-truth topic into a :class:`~sievemcl.io.RecordedLog`. It uses the
optional pure-Python ``rosbags`` package (``pip install 'sievemcl[bag]'``), imported only when
a bag is read, through ``rosbags.highlevel.AnyReader``; message definitions come from the bag
(ROS 1, ROS 2 from Iron on) or rosbags' ROS 2 Humble type store (older ROS 2 bags).

Conventions (REP-103 axes, REP-105 frames, SI units):

- ``times``: each scan's ``header.stamp`` in absolute seconds (float64, seconds since the Unix
  epoch for real bags; not made relative to the bag start). Stamps of 0 in every scan (a
  driver that does not stamp) fall back to the bag's record times, with a note. Scans stored
  out of stamp order are sorted (stable), with a note.
- Scan geometry: ``angle_min``, ``angle_increment``, ``range_min``, ``range_max`` and the beam
  count of each scan. Where they are the same in every scan, the log has one geometry; where
  they differ (a bag converted from a ROBOTLASER1 log alternates 181 beams from −90° with 180
  from −89.75°, −89.5° and −89.25°), each scan keeps its own (``RecordedLog.scan_geometries``,
  with a note listing them). Ranges are kept
  as recorded (float32): NaN, −inf ("too close", REP-117) and readings below ``range_min`` are
  invalid beams, +inf and readings at or above ``range_max`` max-range readings (REP-117); a
  negative finite range is a :class:`sievemcl.LogError` naming the scan and the beam, as in the
  CARMEN and Wean Hall readers (whose formats have no −inf).
- ``odom_poses`` (``odom_from_base``): the ``nav_msgs/msg/Odometry`` pose (x, y and the yaw of
  its quaternion) interpolated at each scan stamp, linearly in x, y and along the shorter arc
  in yaw. Scans outside the odometry's time span are dropped (a note says how many). Without
  an odometry topic the robot is taken as stationary (all-zero poses), with a note. The
  odometry messages themselves become ``odom_times`` / ``odom_stream``.
- ``true_poses`` (``map_from_base``): ``truth_topic`` (``nav_msgs/msg/Odometry``,
  ``geometry_msgs/msg/PoseStamped`` or ``geometry_msgs/msg/PoseWithCovarianceStamped``)
  interpolated the same way; NaN for scans outside its span, and everywhere without it.
- ``base_from_laser``: the argument if given; else (with ``tf=True``) the transform from the
  odometry's ``child_frame_id`` (``base_link`` without odometry) to the scan's
  ``header.frame_id`` in the bag's static transforms: every ``/tf_static`` transform, and the
  ``/tf`` transforms whose value never changes in the bag (ROS 1 ``static_transform_publisher``
  repeats them there). A chain of them is composed in 3D, then projected to the plane
  (translation x, y; yaw of the rotation); a laser tilted out of the plane gets a note. Frame
  ids are compared without a leading ``/`` (ROS 1 tf prefixes). No chain: (0, 0, 0) and a note.

Old ROS 1 bags are read as ROS's own ``rosbag`` reads them: definitions that name
``roslib/Header`` (before ROS Electric) are read as ``std_msgs/Header`` (the same definition),
and an index record whose declared length is not 12 bytes per entry (an early writer's bug; the
shared ``demo.bag`` has it) is read as ``count`` entries of 12 bytes. That tolerance reaches into
rosbags' internals, so it lives apart, in :mod:`sievemcl.io.bag._compat`.

``meta`` holds ``ros_version`` (1 or 2), ``topics`` (topic → message type), ``scan_topic``,
``odom_topic``, ``truth_topic`` (None where unused), ``laser_frame``, ``base_frame`` and
``bag_index`` ((T,) int64, each kept scan's index among the scan topic's messages, in bag
order). A missing, truncated or corrupt bag raises :class:`sievemcl.LogError` naming it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl._format import seconds
from sievemcl.errors import LogError
from sievemcl.files import MAX_TEXT_FILE_BYTES, input_file
from sievemcl.io.bag._compat import open_reader
from sievemcl.io.log import (
    RecordedLog,
    ScanGeometry,
    check_first,
    geometries_note,
    log_name,
    stack_scans,
)
from sievemcl.se2 import interpolate, yaw_from_quaternion

__all__ = ["read_bag", "LASER_SCAN", "ODOMETRY", "POSE_TYPES", "TF_TYPES"]

#: The scan message type (ROS 2 spelling; rosbags spells ROS 1 types the same way).
LASER_SCAN = "sensor_msgs/msg/LaserScan"
#: The odometry message type.
ODOMETRY = "nav_msgs/msg/Odometry"
#: Message types ``truth_topic`` may have.
POSE_TYPES: tuple[str, ...] = (
    ODOMETRY,
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
)
#: Transform message types (tf2, and ROS 1's older tf).
TF_TYPES: tuple[str, ...] = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
#: The odometry topic chosen when several Odometry topics are in the bag (REP-105 / nav2 name).
_DEFAULT_ODOM = "/odom"
#: Base frame when the bag has no odometry.
_DEFAULT_BASE = "base_link"
# A /tf edge counts as static when it never moves by more than this [m] and [quaternion norm].
_STATIC_TOL = 1e-9
# Tilt of the laser's z axis from base_link's beyond which the 2D projection gets a note [rad].
_TILT_NOTE_RAD = 0.02
_GEOMETRY = ("angle_min", "angle_increment", "range_min", "range_max")


def _install_hint() -> str:
    return "reading ROS bags needs the optional 'rosbags' package: pip install 'sievemcl[bag]'"


# --- what is taken out of the bag ------------------------------------------------------------


@dataclass
class _Stream:
    """Stamped planar poses of one topic: stamps and record times [ns], (x, y, yaw), frames."""

    stamps: list[int] = field(default_factory=list)
    record: list[int] = field(default_factory=list)
    poses: list[tuple[float, float, float]] = field(default_factory=list)
    frame_id: str = ""
    child_frame_id: str = ""


@dataclass
class _Scans:
    """The scans: stamps and record times [ns], (M,) float32 ranges, the first's geometry
    (angle_min, angle_increment, range_min, range_max, beams, angle_max)."""

    stamps: list[int] = field(default_factory=list)
    record: list[int] = field(default_factory=list)
    ranges: list[npt.NDArray[np.float32]] = field(default_factory=list)
    geometry: tuple[float, float, float, float, int, float] | None = None
    #: Every distinct geometry, in order of first appearance, and each scan's index into it.
    geometries: list[tuple[float, float, float, float, int, float]] = field(default_factory=list)
    geometry_of: list[int] = field(default_factory=list)
    frame_id: str = ""


@dataclass
class _Edge:
    """One tf edge ``parent_from_child``: translation (3,), unit quaternion (x, y, z, w)."""

    translation: npt.NDArray[np.float64]
    rotation: npt.NDArray[np.float64]
    static: bool = True


def _frame(name: str) -> str:
    return str(name).lstrip("/")


def _nanoseconds(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _quat(q: Any, where: str) -> npt.NDArray[np.float64]:
    v = np.array([q.x, q.y, q.z, q.w], dtype=np.float64)
    n = float(np.linalg.norm(v))
    if not (math.isfinite(n) and n > 1e-6):
        raise LogError(f"{where}: field `orientation`: not a rotation quaternion: {v.tolist()}")
    return v / n


def _rotation_matrix(q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _planar(pose: Any, where: str) -> tuple[float, float, float]:
    """(x, y, yaw) of a ``geometry_msgs/msg/Pose``."""
    p = pose.position
    return (float(p.x), float(p.y), float(yaw_from_quaternion(_quat(pose.orientation, where))))


@dataclass
class _Contents:
    ros_version: int
    topics: dict[str, str]
    scans: _Scans
    odom: _Stream | None
    truth: _Stream | None
    edges: dict[tuple[str, str], _Edge]
    scan_topic: str
    odom_topic: str | None
    truth_topic: str | None
    odom_choice_note: str | None


def _choose(
    src: str,
    topics: dict[str, str],
    wanted: str | None,
    types: Sequence[str],
    what: str,
    *,
    required: bool,
    exclude: Sequence[str | None] = (),
    prefer: str | None = None,
) -> tuple[str | None, str | None]:
    """The topic to read: ``wanted`` (checked), else the only candidate. Returns (topic, note)."""
    listing = ", ".join(f"{t} ({m})" for t, m in sorted(topics.items())) or "none"
    if wanted is not None:
        if wanted not in topics:
            raise LogError(f"{src}: no topic {wanted!r} for {what} in the bag; topics: {listing}")
        if topics[wanted] not in types:
            raise LogError(
                f"{src}: topic {wanted!r} has type {topics[wanted]}; {what} must be "
                f"{' or '.join(types)}"
            )
        return wanted, None
    cands = sorted(t for t, m in topics.items() if m in types and t not in exclude)
    if len(cands) == 1:
        return cands[0], None
    if not cands:
        if required:
            raise LogError(f"{src}: no {' or '.join(types)} topic in the bag; topics: {listing}")
        return None, None
    if prefer in cands:
        return prefer, f"several {what} topics ({', '.join(cands)}): read {prefer}"
    raise LogError(
        f"{src}: several {' or '.join(types)} topics ({', '.join(cands)}); "
        f"pass {what.replace(' ', '_')}_topic= to choose one"
    )


def _read_contents(
    bag: Path,
    reader: Any,
    scan_topic: str | None,
    odom_topic: str | None,
    truth_topic: str | None,
    want_tf: bool,
    first: int | None = None,
) -> _Contents:
    """One pass over the bag; every value taken out of rosbags' messages as plain numbers.
    With ``first``, the pass stops once it has that many scans and the odometry and truth
    streams have reached the last of them (in header stamp and record time): what their
    interpolation needs."""
    src = str(bag)
    topics = {t: info.msgtype for t, info in reader.topics.items() if info.msgtype is not None}
    scan_t, _ = _choose(src, topics, scan_topic, (LASER_SCAN,), "scan", required=True)
    truth_t = None  # never guessed: ground truth only where asked for
    if truth_topic is not None:
        truth_t, _ = _choose(src, topics, truth_topic, POSE_TYPES, "truth", required=False)
    odom_t, odom_note = _choose(
        src,
        topics,
        odom_topic,
        (ODOMETRY,),
        "odom",
        required=False,
        exclude=(truth_t,),
        prefer=_DEFAULT_ODOM,
    )
    assert scan_t is not None
    tf_topics = {t for t, m in topics.items() if m in TF_TYPES and t in ("/tf", "/tf_static")}
    wanted = {scan_t} | ({odom_t} if odom_t else set()) | ({truth_t} if truth_t else set())
    if want_tf:
        wanted |= tf_topics
    conns = [c for c in reader.connections if c.topic in wanted]

    scans = _Scans()
    odom = _Stream() if odom_t else None
    truth = _Stream() if truth_t else None
    edges: dict[tuple[str, str], _Edge] = {}

    def enough() -> bool:
        if first is None or len(scans.stamps) < first:
            return False
        stamp, rec = scans.stamps[first - 1], scans.record[first - 1]
        return all(
            s.stamps and s.stamps[-1] >= stamp and s.record[-1] >= rec
            for s in (odom, truth)
            if s is not None
        )

    for conn, t_ns, raw in reader.messages(connections=conns):
        if enough():
            break
        msg = reader.deserialize(raw, conn.msgtype)
        rec = int(t_ns)
        topic = conn.topic
        if topic == scan_t:
            i = len(scans.ranges)
            geometry = (
                float(msg.angle_min),
                float(msg.angle_increment),
                float(msg.range_min),
                float(msg.range_max),
                len(msg.ranges),
                float(msg.angle_max),
            )
            if scans.geometry is None:
                _check_geometry(geometry, f"{src}: topic {scan_t}: scan message {i}")
                scans.geometry = geometry
                scans.frame_id = _frame(msg.header.frame_id)
            if geometry not in scans.geometries:
                if scans.geometries:
                    _check_geometry(geometry, f"{src}: topic {scan_t}: scan message {i}")
                scans.geometries.append(geometry)
            scans.geometry_of.append(scans.geometries.index(geometry))
            scans.stamps.append(_nanoseconds(msg.header.stamp))
            scans.record.append(rec)
            r = np.asarray(msg.ranges, dtype=np.float32)
            neg = np.flatnonzero(np.isfinite(r) & (r < 0))
            if neg.size:
                k = int(neg[0])
                raise LogError(
                    f"{src}: topic {scan_t}: scan message {i}: field `ranges[{k}]`: a range "
                    f"cannot be negative, got {r[k]}"
                )
            scans.ranges.append(r)
        elif topic in (odom_t, truth_t):
            pose = msg.pose if conn.msgtype == "geometry_msgs/msg/PoseStamped" else msg.pose.pose
            for stream, name_ in ((odom, odom_t), (truth, truth_t)):
                if stream is None or topic != name_:
                    continue  # (one topic may serve as both odometry and truth)
                where = f"{src}: topic {topic}: message {len(stream.poses)}"
                if not stream.poses:
                    stream.frame_id = _frame(msg.header.frame_id)
                    stream.child_frame_id = _frame(getattr(msg, "child_frame_id", ""))
                stream.stamps.append(_nanoseconds(msg.header.stamp))
                stream.record.append(rec)
                stream.poses.append(_planar(pose, where))
        else:  # /tf or /tf_static
            for k, tfm in enumerate(msg.transforms):
                key = (_frame(tfm.header.frame_id), _frame(tfm.child_frame_id))
                tr = tfm.transform.translation
                t = np.array([tr.x, tr.y, tr.z], dtype=np.float64)
                q = _quat(tfm.transform.rotation, f"{src}: topic {topic}: transform {k}")
                if topic == "/tf_static":
                    edges[key] = _Edge(t, q, static=True)
                    continue
                old = edges.get(key)
                if old is None:
                    edges[key] = _Edge(t, q, static=True)
                elif old.static and (
                    np.abs(old.translation - t).max() > _STATIC_TOL
                    or min(np.abs(old.rotation - q).max(), np.abs(old.rotation + q).max())
                    > _STATIC_TOL
                ):
                    old.static = False
    return _Contents(
        ros_version=2 if reader.is2 else 1,
        topics=topics,
        scans=scans,
        odom=odom,
        truth=truth,
        edges=edges,
        scan_topic=scan_t,
        odom_topic=odom_t,
        truth_topic=truth_t,
        odom_choice_note=odom_note,
    )


def _check_geometry(g: tuple[float, float, float, float, int, float], where: str) -> None:
    """The first scan's geometry, as a LaserScan consumer must check it: finite numbers, and
    ``angle_min + (n − 1)·angle_increment`` at ``angle_max`` within one increment (some
    drivers count the end beam apart), so that a reversed sweep or a wrong increment is not
    read as another scan."""
    angle_min, inc, range_min, range_max, n, angle_max = g
    for name, v in zip(
        (*_GEOMETRY, "angle_max"), (angle_min, inc, range_min, range_max, angle_max), strict=True
    ):
        if not math.isfinite(v):
            raise LogError(f"{where}: field `{name}` is {v}; expected a finite number")
    end = angle_min + (n - 1) * inc
    if abs(end - angle_max) > abs(inc) * (1.0 + 1e-6) + 1e-6:
        fit = (
            f"; an angle_increment of {(angle_max - angle_min) / (n - 1):.6g} rad would fit"
            if n > 1
            else ""
        )
        raise LogError(
            f"{where}: field `angle_max` is {angle_max:.6g} rad, but angle_min + (n − 1)·"
            f"angle_increment = {angle_min:.6g} + {n - 1} × {inc:.6g} = {end:.6g} rad ({n} "
            f"beams): the scan's angles disagree{fit}"
        )


#: An odometry (or truth) stream's gap is a hole when longer than this [s] and than
#: :data:`_HOLE_FACTOR` times its median interval: no motion is interpolated across it. Gaps of
#: a few seconds are common in logs of a 10 Hz odometry (the SLAM benchmark's intel log has
#: 268 of 1-3 s), and interpolating across them is what a bag player's tf does: dropping their
#: scans lost 2 % of that log. A gap of tens of seconds (the robot pushed, a driver restarted)
#: is not motion anyone measured.
_HOLE_MIN_S = 5.0
_HOLE_FACTOR = 10.0
#: At most this many holes are listed in a note (the rest counted).
_HOLES_LISTED = 5


def _holes(t_ns: npt.NDArray[np.int64]) -> list[tuple[int, int]]:
    """The holes of a stream of (sorted) stamps: ``(start, end)`` [ns] of each gap longer
    than :data:`_HOLE_MIN_S` and :data:`_HOLE_FACTOR` median intervals."""
    if t_ns.size < 2:
        return []
    dt = np.diff(t_ns)
    limit = max(_HOLE_MIN_S * 1e9, _HOLE_FACTOR * float(np.median(dt)))
    return [(int(t_ns[i]), int(t_ns[i + 1])) for i in np.flatnonzero(dt > limit)]


def _in_holes(times: npt.NDArray[np.int64], holes: list[tuple[int, int]]) -> npt.NDArray[np.bool_]:
    inside = np.zeros(times.shape, dtype=bool)
    for a, b in holes:
        inside |= (times > a) & (times < b)
    return inside


def _hole_words(holes: list[tuple[int, int]]) -> str:
    words = [f"{(b - a) * 1e-9:.1f} s ({a * 1e-9:.3f}..{b * 1e-9:.3f} s)" for a, b in holes]
    more = len(words) - _HOLES_LISTED
    return ", ".join(words[:_HOLES_LISTED]) + (f" and {more} more" if more > 0 else "")


# --- interpolation and tf ---------------------------------------------------------------------


def _stream_arrays(
    stream: _Stream, notes: list[str], label: str
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """(K,) int64 stamps [ns] and (K, 3) poses in stamp order (zero stamps → record times)."""
    t = np.array(stream.stamps, dtype=np.int64)
    if t.size and not t.any():
        t = np.array(stream.record, dtype=np.int64)
        notes.append(f"{label}: every header stamp is 0; used the bag's record times")
    poses = np.array(stream.poses, dtype=np.float64).reshape(-1, 3)
    order = np.argsort(t, kind="stable")
    if (np.diff(t) < 0).any():
        notes.append(f"{label}: messages out of stamp order in the bag; sorted by stamp")
    return t[order], poses[order]


def _span(t_ns: npt.NDArray[np.int64]) -> str:
    return f"{seconds(t_ns[0] * 1e-9)}..{seconds(t_ns[-1] * 1e-9)} s"


def _lookup(
    edges: dict[tuple[str, str], _Edge], target: str, source: str
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None:
    """``target_from_source`` as (rotation 3×3, translation (3,)) through static edges, or None."""
    parent: dict[str, tuple[str, _Edge]] = {}
    for (p, c), e in edges.items():
        if e.static:
            parent.setdefault(c, (p, e))

    def chain(frame: str) -> dict[str, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
        # ancestor → ancestor_from_frame, walking up the tree (a tf tree has one parent each).
        out = {frame: (np.eye(3), np.zeros(3))}
        r, t = np.eye(3), np.zeros(3)
        while frame in parent and len(out) <= len(parent):
            p, e = parent[frame]
            re_ = _rotation_matrix(e.rotation)
            r, t = re_ @ r, re_ @ t + e.translation
            frame = p
            if frame in out:
                break  # a cycle: not a tree
            out[frame] = (r, t)
        return out

    up_src, up_tgt = chain(source), chain(target)
    common = next((f for f in up_src if f in up_tgt), None)
    if common is None:
        return None
    r_cs, t_cs = up_src[common]  # common_from_source
    r_ct, t_ct = up_tgt[common]  # common_from_target
    return r_ct.T @ r_cs, r_ct.T @ (t_cs - t_ct)


# --- the reader -------------------------------------------------------------------------------


def read_bag(
    path: str | os.PathLike[str],
    *,
    scan_topic: str | None = None,
    odom_topic: str | None = None,
    truth_topic: str | None = None,
    base_from_laser: tuple[float, float, float] | None = None,
    tf: bool = True,
    name: str | None = None,
    first: int | None = None,
) -> RecordedLog:
    """Reads a ROS 1 ``.bag`` file or a ROS 2 bag folder into a :class:`~sievemcl.io.RecordedLog`.

    ``scan_topic``: the ``sensor_msgs/msg/LaserScan`` topic (default: the bag's only one).
    ``odom_topic``: the ``nav_msgs/msg/Odometry`` topic giving ``odom_from_base`` (default: the
    only Odometry topic besides ``truth_topic``, or ``/odom`` among several; none: a stationary
    robot). ``truth_topic``: an Odometry, PoseStamped or PoseWithCovarianceStamped topic giving
    ``map_from_base`` (default: no ground truth). ``base_from_laser``: the laser's mounting pose
    in the base frame (x m, y m, yaw rad); default: from the bag's static transforms when
    ``tf`` is true, else (0, 0, 0). ``name``: the log's name (default: the file or folder name
    without ``.bag``). ``first``: only the first ``first`` scans in the bag's order (None:
    all), the bag read no further than they and their odometry and truth need. The
    conventions are in the module docstring.

    Raises :class:`sievemcl.LogError` naming the bag: missing, truncated or corrupt, no or
    several LaserScan topics, an unknown or mistyped topic, no
    scan inside the odometry's time span, or rosbags not installed.
    """
    bag = Path(path)
    src = str(bag)
    check_first(first, src)
    if bag.is_dir():
        _check_bag_folder(bag)
    else:
        input_file(bag, LogError, "bag")  # missing, a FIFO, a device: refused here
    try:
        reader = open_reader(bag)
    except ImportError:
        raise LogError(f"{src}: {_install_hint()}") from None
    except Exception as exc:  # rosbags raises a zoo of types on bad input; none may escape
        raise LogError(f"{src}: not a readable ROS bag: {exc}") from exc
    want_tf = tf and base_from_laser is None
    try:
        with reader:
            contents = _read_contents(
                bag, reader, scan_topic, odom_topic, truth_topic, want_tf, first
            )
    except LogError:
        raise
    except Exception as exc:  # AssertionError, struct.error, sqlite3 errors, ReaderError, ...
        raise LogError(
            f"{src}: cannot read the bag (truncated or corrupt?): {type(exc).__name__}: {exc}"
        ) from exc
    return _assemble(bag, contents, base_from_laser, tf, name, first)


def _check_bag_folder(bag: Path) -> None:
    """A ROS 2 bag folder's files (``metadata.yaml``, the storage files) must be regular files,
    the metadata at most :data:`~sievemcl.files.MAX_TEXT_FILE_BYTES`: rosbags reads the
    metadata whole, so a ``metadata.yaml`` linking to ``/dev/zero`` read until memory ran out,
    as a map YAML did (issue 28, 13)."""
    try:
        entries = sorted(bag.iterdir())
    except OSError as exc:
        raise LogError(f"{bag}: cannot read the bag folder: {exc.strerror or exc}") from None
    for p in entries:
        if not p.is_dir():
            input_file(p, LogError, f"file of the ROS 2 bag {bag}")
    meta = bag / "metadata.yaml"
    if meta.is_file() and meta.stat().st_size > MAX_TEXT_FILE_BYTES:
        raise LogError(
            f"{meta}: larger than {MAX_TEXT_FILE_BYTES} bytes, the most a bag's metadata may be "
            "(it is read whole)"
        )


def _assemble(
    bag: Path,
    c: _Contents,
    base_from_laser: tuple[float, float, float] | None,
    tf: bool,
    name: str | None,
    first: int | None = None,
) -> RecordedLog:
    src = str(bag)
    notes: list[str] = []
    scans = c.scans
    if c.odom_choice_note:
        notes.append(c.odom_choice_note)
    if not scans.ranges or scans.geometry is None:
        raise LogError(f"{src}: topic {c.scan_topic} has no messages")
    times = np.array(scans.stamps, dtype=np.int64)  # [ns] until the log is built
    if not times.any():
        times = np.array(scans.record, dtype=np.int64)
        notes.append(f"{c.scan_topic}: every header stamp is 0; used the bag's record times")
    if first is not None and len(times) > first:  # the pass stops after the scan it needs
        times = times[:first]
        scans.ranges = scans.ranges[:first]
    geometries = [ScanGeometry(*g[:5]) for g in scans.geometries]
    ranges, scan_geometries, geometry_index = stack_scans(
        scans.ranges, scans.geometry_of, geometries
    )
    if scan_geometries:
        notes.append(f"{c.scan_topic}: {geometries_note(scan_geometries, geometry_index)}")
    index = np.arange(len(times), dtype=np.int64)
    back = int((np.diff(times) < 0).sum())
    if back:
        order = np.argsort(times, kind="stable")
        times, ranges, index = times[order], ranges[order], index[order]
        notes.append(
            f"{c.scan_topic}: scans stored out of stamp order ({back} steps back in time); "
            "sorted by header stamp"
        )

    if c.odom is not None and c.odom.poses:
        odom_t, odom_p = _stream_arrays(c.odom, notes, c.odom_topic or "odom")
        inside = (times >= odom_t[0]) & (times <= odom_t[-1])
        dropped = int((~inside).sum())
        if not inside.any():
            raise LogError(
                f"{src}: no scan of {c.scan_topic} ({_span(times)}) lies in the time span of "
                f"{c.odom_topic} ({_span(odom_t)})"
            )
        if dropped:
            notes.append(
                f"dropped {dropped} of {len(times)} scans outside the odometry's time span "
                f"({_span(odom_t)})"
            )
            times, ranges, index = times[inside], ranges[inside], index[inside]
        # A hole in the odometry has no motion to interpolate: its scans are dropped, and the
        # filter takes the motion across it in one step, as from a robot whose odometry stopped.
        odom_holes = _holes(odom_t)
        if odom_holes:
            hole = _in_holes(times, odom_holes)
            notes.append(
                f"{c.odom_topic} has {len(odom_holes)} hole(s) with no message: "
                f"{_hole_words(odom_holes)}; dropped the {int(hole.sum())} scans inside, whose "
                "motion is not known (not interpolated: the filter sees the motion across "
                "each hole as one step)"
            )
            if hole.all():
                raise LogError(f"{src}: every scan lies in a hole of {c.odom_topic}")
            times, ranges, index = times[~hole], ranges[~hole], index[~hole]
        odom_poses = interpolate(odom_t, odom_p, times)
        base_frame = c.odom.child_frame_id or _DEFAULT_BASE
    else:
        if c.odom is not None:
            raise LogError(f"{src}: topic {c.odom_topic} has no messages")
        odom_t, odom_p = np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        odom_holes = []
        odom_poses = np.zeros((len(times), 3))
        base_frame = _DEFAULT_BASE
        notes.append("no odometry topic in the bag: odom_poses are all zero (a stationary robot)")

    true_poses = np.full((len(times), 3), np.nan)
    if c.truth is not None:
        if not c.truth.poses:
            raise LogError(f"{src}: topic {c.truth_topic} has no messages")
        tt, tp = _stream_arrays(c.truth, notes, c.truth_topic or "truth")
        truth_holes = _holes(tt)
        ok = (times >= tt[0]) & (times <= tt[-1]) & ~_in_holes(times, truth_holes)
        if truth_holes:
            notes.append(
                f"{c.truth_topic} has {len(truth_holes)} hole(s) with no message: "
                f"{_hole_words(truth_holes)}; the scans inside have no ground truth (NaN)"
            )
        true_poses[ok] = interpolate(tt, tp, times[ok])
        if not ok.all():
            notes.append(
                f"{int((~ok).sum())} scans outside the time span of {c.truth_topic} have no "
                "ground truth (NaN)"
            )

    laser_frame = scans.frame_id
    if base_from_laser is not None:
        bfl = tuple(float(v) for v in base_from_laser)
    elif not tf:
        bfl = (0.0, 0.0, 0.0)
        notes.append("tf=False: base_from_laser is (0, 0, 0)")
    elif laser_frame == base_frame:
        bfl = (0.0, 0.0, 0.0)
    else:
        found = _lookup(c.edges, base_frame, laser_frame)
        if found is None:
            bfl = (0.0, 0.0, 0.0)
            notes.append(
                f"no static transform from {base_frame!r} to the scan frame {laser_frame!r} in "
                "/tf_static or /tf: base_from_laser is (0, 0, 0)"
            )
        else:
            r, t = found
            bfl = (float(t[0]), float(t[1]), math.atan2(r[1, 0], r[0, 0]))
            tilt = math.acos(max(-1.0, min(1.0, float(r[2, 2]))))
            if tilt > _TILT_NOTE_RAD:
                notes.append(
                    f"the laser frame {laser_frame!r} is tilted {tilt:.3f} rad from "
                    f"{base_frame!r}'s plane; base_from_laser is its 2D projection"
                )

    angle_min, angle_increment, range_min, range_max, _, _ = scans.geometry
    return RecordedLog(
        ranges=ranges,
        times=np.asarray(times * 1e-9, dtype=np.float64),
        odom_poses=odom_poses,
        angle_min=angle_min,
        angle_increment=angle_increment,
        range_min=range_min,
        range_max=range_max,
        base_from_laser=bfl,  # type: ignore[arg-type]
        true_poses=true_poses,
        source=src,
        name=log_name(bag) if name is None else name,
        odom_times=np.asarray(odom_t * 1e-9, dtype=np.float64),
        odom_stream=odom_p,
        notes=tuple(notes),
        scan_geometries=scan_geometries,
        # `index`: each kept scan's message number, after sorting and dropping.
        geometry_index=geometry_index[index] if scan_geometries else geometry_index,
        meta={
            "ros_version": c.ros_version,
            "topics": dict(c.topics),
            "scan_topic": c.scan_topic,
            "odom_topic": c.odom_topic,
            "truth_topic": c.truth_topic,
            "laser_frame": laser_frame,
            "base_frame": base_frame,
            "bag_index": index,
            "odom_gaps": [(a * 1e-9, b * 1e-9) for a, b in odom_holes],
        },
    )
