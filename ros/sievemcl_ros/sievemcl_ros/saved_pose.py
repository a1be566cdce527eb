"""The saved-pose file of nav2_amcl (``initialize_at_saved_pose``, ``saved_pose_filepath``).

Pure Python, no ROS import. The format is nav2's, one ``key: value`` a line, ``#`` comments::

    # sievemcl_ros saved pose
    timestamp: 1738678400.123456789
    frame_id: map
    x: 1.5
    y: 2.5
    z: 0.0
    yaw: 1.57

``timestamp`` and ``frame_id`` are optional on reading (nav2's older files have neither).
The file is written atomically (a temporary file beside it, flushed to disk, renamed over it),
so that a crash while saving leaves the previous pose, never half a file.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
from dataclasses import dataclass

__all__ = ["SavedPose", "SavedPoseError", "read_saved_pose", "write_saved_pose"]


class SavedPoseError(ValueError):
    """A saved-pose file that cannot be read or is malformed (the message names the file)."""


@dataclass(frozen=True)
class SavedPose:
    """A saved pose: ``x``, ``y``, ``z`` [m], ``yaw`` [rad] in ``frame_id`` ("" when the file
    has none), saved at ``stamp_ns`` [ns] (0 when the file has none)."""

    x: float
    y: float
    z: float
    yaw: float
    frame_id: str = ""
    stamp_ns: int = 0


def write_saved_pose(path: str | os.PathLike[str], pose: SavedPose) -> None:
    """Writes ``pose`` to ``path`` atomically (see the module docstring). Raises ``OSError``."""
    path = os.fspath(path)
    sec, nsec = divmod(int(pose.stamp_ns), 1_000_000_000)
    text = (
        "# sievemcl_ros saved pose (nav2_amcl's format)\n"
        f"timestamp: {sec}.{nsec:09d}\n"
        f"frame_id: {pose.frame_id}\n"
        f"x: {pose.x!r}\ny: {pose.y!r}\nz: {pose.z!r}\nyaw: {pose.yaw!r}\n"
    )
    # A temporary name of this process and thread: several nodes (or a node's two threads)
    # writing the same file must not rename each other's half-written one.
    tmp = f"{path}.{os.getpid()}.{threading.get_ident()}.tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise


def read_saved_pose(path: str | os.PathLike[str]) -> SavedPose:
    """The pose in ``path``. Raises :class:`SavedPoseError` naming the file and the line for
    a file that is missing, unreadable or malformed (a value that is no finite number, a
    missing ``x``, ``y`` or ``yaw``)."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read(1 << 16).splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise SavedPoseError(f"{path}: cannot read the saved pose: {e}") from e
    values: dict[str, str] = {}
    for n, line in enumerate(lines, 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        key, sep, value = line.partition(":")
        if not sep:
            raise SavedPoseError(f"{path}:{n}: expected `key: value`, got {line!r}")
        values[key.strip()] = value.strip()

    def number(key: str, default: float | None = None) -> float:
        if key not in values:
            if default is None:
                raise SavedPoseError(f"{path}: no `{key}` in the saved pose")
            return default
        try:
            v = float(values[key])
        except ValueError:
            v = math.nan
        if not math.isfinite(v):
            raise SavedPoseError(f"{path}: `{key}`: expected a finite number, got {values[key]!r}")
        return v

    stamp_ns = 0
    if "timestamp" in values:
        sec, _, frac = values["timestamp"].partition(".")
        if not (sec.isdigit() and (frac.isdigit() or not frac)):
            raise SavedPoseError(
                f"{path}: `timestamp`: expected seconds, got {values['timestamp']!r}"
            )
        stamp_ns = int(sec) * 1_000_000_000 + int((frac + "000000000")[:9])
    return SavedPose(
        number("x"),
        number("y"),
        number("z", 0.0),
        number("yaw"),
        values.get("frame_id", "").lstrip("/"),
        stamp_ns,
    )
