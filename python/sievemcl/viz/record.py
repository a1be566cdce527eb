"""A recording of a localization run to look at in Foxglove: one MCAP file.

Needs the ``viz`` extra (``pip install 'sievemcl[viz]'``: ``mcap``, ``mcap-protobuf-support``
and ``foxglove-schemas-protobuf``, the Foxglove schemas as published protobuf classes). Every
message is protobuf-encoded with its schema embedded in the file, and logged at the time of
the scan it belongs to (log time = publish time = the message's ``timestamp``, ns since the
epoch of the log's clock). Open the file in Foxglove and add a 3D panel with ``map`` as the
display frame.

=======================  ==========================  ===========================================
topic                    schema                      messages
=======================  ==========================  ===========================================
``/map``                 ``foxglove.Grid``           one, at the first frame's time: field
                                                     ``occupancy`` (int8, the grid's values)
                                                     and ``red``/``green``/``blue``/``alpha``
                                                     (free white, occupied black, unknown grey)
``/tf``                  ``foxglove.FrameTransforms``  per frame: ``map → base_link`` (the
                                                     estimate), ``base_link → laser``
``/scan``                ``foxglove.LaserScan``      per frame with a scan, in ``laser``;
                                                     invalid readings (``LaserScan.valid``
                                                     false: max range, out of range) are NaN
``/particles``           ``foxglove.PosesInFrame``   per frame with particles (at most
                                                     ``max_particles``, an even stride)
``/estimate``            ``foxglove.Odometry``       per frame: the pose and its covariance
                                                     (6×6 row-major, x, y, yaw at 0, 1, 5)
``/estimate/covariance`` ``foxglove.SceneUpdate``    per frame: the 2σ ellipse of the position
``/trajectory``          ``foxglove.SceneUpdate``    per frame: a segment from the previous
                                                     estimate, kept (blue converged, red not)
``/truth``               ``foxglove.PoseInFrame``    per frame with a (finite) truth pose
``/truth/trajectory``    ``foxglove.SceneUpdate``    per frame with truth: a segment, green
=======================  ==========================  ===========================================

A caller hands :meth:`RunRecorder.add` what it has after each update (the hook of
:func:`sievemcl.experiments.run_log` gives the scan, the estimate and the localizer). The file
is written under a temporary name and renamed into place by :meth:`RunRecorder.close`, so an
error never leaves half a recording.
"""

from __future__ import annotations

import importlib
import math
import os
from pathlib import Path
from types import SimpleNamespace, TracebackType
from typing import Any

import numpy as np
import numpy.typing as npt

import sievemcl
from sievemcl import se2
from sievemcl.errors import ConfigError, SievemclError
from sievemcl.files import AtomicFile

__all__ = ["TOPICS", "RunRecorder"]

#: Topic → schema name, in the order the module docstring lists them.
TOPICS: dict[str, str] = {
    "/map": "foxglove.Grid",
    "/tf": "foxglove.FrameTransforms",
    "/scan": "foxglove.LaserScan",
    "/particles": "foxglove.PosesInFrame",
    "/estimate": "foxglove.Odometry",
    "/estimate/covariance": "foxglove.SceneUpdate",
    "/trajectory": "foxglove.SceneUpdate",
    "/truth": "foxglove.PoseInFrame",
    "/truth/trajectory": "foxglove.SceneUpdate",
}

#: RGBA colours (0..1) of what the recording draws.
_CONVERGED = (0.12, 0.47, 0.71, 1.0)
_NOT_CONVERGED = (0.84, 0.15, 0.16, 1.0)
_TRUTH = (0.17, 0.63, 0.17, 1.0)
_ELLIPSE = (0.12, 0.47, 0.71, 0.3)
#: Map cell colours (0..255 RGBA): free, occupied, unknown (the core's classes).
_FREE, _OCCUPIED, _UNKNOWN = (255, 255, 255, 255), (30, 30, 30, 255), (200, 200, 200, 255)
#: Line width of the trajectories [m], and their height above the map [m] (drawn over it).
_LINE_WIDTH = 0.03
_LIFT = 0.01
#: The covariance ellipse spans ±2σ along each principal axis.
_ELLIPSE_SIGMAS = 2.0


#: The Foxglove schemas a recording writes (``foxglove_schemas_protobuf.<name>_pb2.<name>``).
_SCHEMAS = (
    "Color",
    "FrameTransform",
    "FrameTransforms",
    "Grid",
    "LaserScan",
    "LinePrimitive",
    "Odometry",
    "PackedElementField",
    "Point3",
    "Pose",
    "PoseInFrame",
    "PosesInFrame",
    "Quaternion",
    "SceneEntity",
    "SceneUpdate",
    "SpherePrimitive",
    "Vector2",
    "Vector3",
)


def _modules() -> Any:
    """The protobuf writer and the Foxglove schema classes, or a one-line error naming the
    extra."""
    try:
        schemas = {
            name: getattr(importlib.import_module(f"foxglove_schemas_protobuf.{name}_pb2"), name)
            for name in _SCHEMAS
        }
        from google.protobuf import timestamp_pb2
        from mcap_protobuf.writer import Writer
    except ImportError as exc:
        raise SievemclError(
            f"recording a run needs the viz extra: pip install 'sievemcl[viz]' ({exc})"
        ) from None
    return SimpleNamespace(**schemas, Timestamp=timestamp_pb2.Timestamp, Writer=Writer)


def _as_pose(a: npt.ArrayLike, name: str) -> npt.NDArray[np.float64]:
    p = np.asarray(a, dtype=np.float64).reshape(-1)
    if p.shape != (3,):
        raise ConfigError(f"{name}: expected [x, y, yaw], got shape {p.shape}")
    return p


class RunRecorder:
    """Writes a run, frame by frame, into an MCAP file at ``path`` for Foxglove.

    ``grid``: the :class:`sievemcl.OccupancyGrid` the run localizes on (the ``/map`` topic).
    ``map_frame``, ``base_frame``, ``laser_frame``: the frame names (REP-105).
    ``max_particles``: the most particles recorded per frame (an even stride through the set;
    None: all; a pose costs about 70 bytes before compression). ``particles_every``: record the
    cloud on every n-th frame only. Use as a context manager, or call :meth:`close`; the file
    appears at ``path`` only then.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        grid: Any,
        *,
        map_frame: str = "map",
        base_frame: str = "base_link",
        laser_frame: str = "laser",
        max_particles: int | None = 1000,
        particles_every: int = 1,
    ) -> None:
        self._m = _modules()
        if max_particles is not None and max_particles < 1:
            raise ConfigError(f"max_particles: expected None or >= 1, got {max_particles}")
        if particles_every < 1:
            raise ConfigError(f"particles_every: expected >= 1, got {particles_every}")
        self.path = Path(path)
        self.grid = grid
        self.frames = (map_frame, base_frame, laser_frame)
        self.max_particles = max_particles
        self.particles_every = particles_every
        #: Frames added so far.
        self.count = 0
        #: Messages written per topic.
        self.messages: dict[str, int] = dict.fromkeys(TOPICS, 0)
        self._last_ns: int | None = None
        self._last_est: npt.NDArray[np.float64] | None = None
        self._last_truth: npt.NDArray[np.float64] | None = None
        # The rules of every output file (sievemcl.files): written beside the target and
        # renamed at close; a symbolic link written through, a descriptor, a FIFO or a device
        # directly, frame by frame (a recording is not held in memory).
        try:
            self._out: AtomicFile | None = AtomicFile(self.path, stream=True)
        except OSError as exc:
            raise SievemclError(
                f"{self.path}: cannot write the recording: {exc.strerror or exc}"
            ) from None
        self._writer: Any = self._m.Writer(self._out.file)
        self._writer.add_metadata(
            "sievemcl",
            {"version": sievemcl.__version__, "map_frame": map_frame, "base_frame": base_frame},
        )

    # --- messages ----------------------------------------------------------------------------

    def _stamp(self, ns: int) -> Any:
        return self._m.Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)

    def _pose(self, x: float, y: float, yaw: float, z: float = 0.0) -> Any:
        m = self._m
        q = se2.quaternion_from_yaw(yaw)
        return m.Pose(
            position=m.Vector3(x=float(x), y=float(y), z=float(z)),
            orientation=m.Quaternion(x=0.0, y=0.0, z=float(q[2]), w=float(q[3])),
        )

    def _transform(self, stamp: Any, parent: str, child: str, pose: npt.ArrayLike) -> Any:
        """The transform ``parent_from_child`` = ``pose`` (x, y, yaw) at ``stamp``."""
        x, y, yaw = (float(v) for v in np.asarray(pose, dtype=np.float64))
        return self._m.FrameTransform(
            timestamp=stamp,
            parent_frame_id=parent,
            child_frame_id=child,
            translation=self._m.Vector3(x=x, y=y, z=0.0),
            rotation=self._pose(0, 0, yaw).orientation,
        )

    def _poses(self, poses: npt.NDArray[np.float64]) -> list[Any]:
        """Pose messages of (N, 3) poses, the quaternions computed at once (a particle cloud)."""
        m = self._m
        q = se2.quaternion_from_yaw(poses[:, 2])
        cols = (poses[:, 0].tolist(), poses[:, 1].tolist(), q[:, 2].tolist(), q[:, 3].tolist())
        return [
            m.Pose(position=m.Vector3(x=x, y=y), orientation=m.Quaternion(z=qz, w=qw))
            for x, y, qz, qw in zip(*cols, strict=True)
        ]

    def _write(self, topic: str, message: Any, ns: int) -> None:
        self._writer.write_message(topic, message, log_time=ns, publish_time=ns)
        self.messages[topic] += 1

    def _map(self, ns: int) -> Any:
        m = self._m
        data = np.asarray(self.grid.data)
        h, w = data.shape
        cells = np.zeros((h, w, 5), dtype=np.uint8)
        cells[..., 0] = data.astype(np.int8).view(np.uint8)
        rgba = np.empty((h, w, 4), dtype=np.uint8)
        rgba[...] = _UNKNOWN
        rgba[(data >= 0) & (data <= 25)] = _FREE
        rgba[data >= 65] = _OCCUPIED
        cells[..., 1:] = rgba
        fields = [m.PackedElementField(name="occupancy", offset=0, type=2)]  # INT8
        fields += [
            m.PackedElementField(name=c, offset=1 + k, type=1)  # UINT8
            for k, c in enumerate(("red", "green", "blue", "alpha"))
        ]
        ox, oy, oyaw = (float(v) for v in self.grid.origin)
        res = float(self.grid.resolution)
        # Row 0 of the grid is its bottom row, at the origin corner: the Grid layout as it is.
        return m.Grid(
            timestamp=self._stamp(ns),
            frame_id=self.frames[0],
            pose=self._pose(ox, oy, oyaw),
            column_count=w,
            cell_size=m.Vector2(x=res, y=res),
            row_stride=5 * w,
            cell_stride=5,
            fields=fields,
            data=cells.tobytes(),
        )

    def _segment(
        self,
        ns: int,
        key: str,
        a: npt.NDArray[np.float64],
        b: npt.NDArray[np.float64],
        colour: tuple[float, ...],
    ) -> Any:
        m = self._m
        line = m.LinePrimitive(
            type=0,  # LINE_STRIP
            pose=self._pose(0.0, 0.0, 0.0),
            thickness=_LINE_WIDTH,
            scale_invariant=False,
            points=[m.Point3(x=float(p[0]), y=float(p[1]), z=_LIFT) for p in (a, b)],
            color=m.Color(r=colour[0], g=colour[1], b=colour[2], a=colour[3]),
        )
        # A new id per segment: Foxglove keeps every entity until it is replaced or deleted.
        entity = m.SceneEntity(
            timestamp=self._stamp(ns),
            frame_id=self.frames[0],
            id=f"{key}/{self.count}",
            lines=[line],
        )
        return m.SceneUpdate(entities=[entity])

    def _ellipse(self, ns: int, pose: npt.NDArray[np.float64], cov: npt.NDArray[np.float64]) -> Any:
        m = self._m
        vals, vecs = np.linalg.eigh(0.5 * (cov[:2, :2] + cov[:2, :2].T))
        vals = np.clip(vals, 0.0, None)
        major = vecs[:, 1]
        yaw = math.atan2(major[1], major[0])
        size = m.Vector3(
            x=2.0 * _ELLIPSE_SIGMAS * math.sqrt(vals[1]),
            y=2.0 * _ELLIPSE_SIGMAS * math.sqrt(vals[0]),
            z=0.005,
        )
        sphere = m.SpherePrimitive(
            pose=self._pose(pose[0], pose[1], yaw, _LIFT),
            size=size,
            color=m.Color(r=_ELLIPSE[0], g=_ELLIPSE[1], b=_ELLIPSE[2], a=_ELLIPSE[3]),
        )
        entity = m.SceneEntity(
            timestamp=self._stamp(ns), frame_id=self.frames[0], id="covariance", spheres=[sphere]
        )
        return m.SceneUpdate(entities=[entity])

    # --- the public interface ------------------------------------------------------------------

    def add(
        self,
        t: float,
        pose: npt.ArrayLike,
        covariance: npt.ArrayLike | None = None,
        *,
        scan: Any = None,
        particles: npt.ArrayLike | None = None,
        truth: npt.ArrayLike | None = None,
        converged: bool | None = None,
    ) -> None:
        """Adds one frame: what the filter had after the update at time ``t``.

        ``t`` [s] >= 0, non-decreasing from frame to frame (the log's clock: the simulator's
        starts at 0, a CARMEN log's at its epoch seconds). ``pose``: the estimated
        ``map_from_base`` ``[x m, y m, yaw rad]``. ``covariance``: its (3, 3) covariance
        [m², m² , rad²] (None: zeros). ``scan``: the :class:`sievemcl.LaserScan` of this
        update. ``particles``: (N, 3) ``map_from_base`` poses. ``truth``: the true pose
        ``[x, y, yaw]`` (None or NaN: none). ``converged``: the filter's flag (colours the
        trajectory; None counts as converged).
        """
        if self._out is None:
            raise SievemclError(f"{self.path}: the recording is already closed")
        if not (math.isfinite(t) and t >= 0):
            raise ConfigError(f"t: expected a finite time >= 0 [s], got {t!r}")
        ns = int(round(t * 1e9))
        if self._last_ns is not None and ns < self._last_ns:
            raise ConfigError(f"t: {t} s is before the previous frame's {self._last_ns / 1e9} s")
        est = _as_pose(pose, "pose")
        cov = np.zeros((3, 3)) if covariance is None else np.asarray(covariance, dtype=np.float64)
        if cov.shape != (3, 3):
            raise ConfigError(f"covariance: expected shape (3, 3), got {cov.shape}")
        m = self._m
        mf, bf, lf = self.frames
        if self._last_ns is None:
            self._write("/map", self._map(ns), ns)
        stamp = self._stamp(ns)
        transforms = [self._transform(stamp, mf, bf, est)]
        if scan is not None:
            transforms.append(self._transform(stamp, bf, lf, scan.base_from_laser))
        self._write("/tf", m.FrameTransforms(transforms=transforms), ns)
        if scan is not None:
            ranges = np.where(scan.valid, np.asarray(scan.ranges, dtype=np.float64), np.nan)
            n = ranges.size
            self._write(
                "/scan",
                m.LaserScan(
                    timestamp=stamp,
                    frame_id=lf,
                    pose=self._pose(0.0, 0.0, 0.0),
                    start_angle=float(scan.angle_min),
                    end_angle=float(scan.angle_min + (n - 1) * scan.angle_increment),
                    ranges=ranges.tolist(),
                ),
                ns,
            )
        if particles is not None and self.count % self.particles_every == 0:
            p = np.asarray(particles, dtype=np.float64)
            if p.ndim != 2 or p.shape[1] != 3:
                raise ConfigError(f"particles: expected shape (N, 3), got {p.shape}")
            if self.max_particles is not None and p.shape[0] > self.max_particles:
                p = p[np.linspace(0, p.shape[0] - 1, self.max_particles).round().astype(int)]
            self._write(
                "/particles",
                m.PosesInFrame(timestamp=stamp, frame_id=mf, poses=self._poses(p)),
                ns,
            )
        full = np.zeros((6, 6))
        idx = (0, 1, 5)
        for a in range(3):
            for b in range(3):
                full[idx[a], idx[b]] = cov[a, b]
        self._write(
            "/estimate",
            m.Odometry(
                timestamp=stamp,
                frame_id=mf,
                body_frame_id=bf,
                pose=self._pose(*est),
                pose_covariance=full.ravel().tolist(),
            ),
            ns,
        )
        self._write("/estimate/covariance", self._ellipse(ns, est, cov), ns)
        colour = _NOT_CONVERGED if converged is False else _CONVERGED
        prev = est if self._last_est is None else self._last_est
        self._write("/trajectory", self._segment(ns, "estimate", prev, est, colour), ns)
        self._last_est = est
        if truth is not None:
            tp = _as_pose(truth, "truth")
            if np.isfinite(tp).all():
                self._write(
                    "/truth", m.PoseInFrame(timestamp=stamp, frame_id=mf, pose=self._pose(*tp)), ns
                )
                prev = tp if self._last_truth is None else self._last_truth
                self._write("/truth/trajectory", self._segment(ns, "truth", prev, tp, _TRUTH), ns)
                self._last_truth = tp
        self._last_ns = ns
        self.count += 1

    def close(self) -> Path:
        """Finishes the file (index, summary) and moves it to ``path``; returns ``path``.

        A recording with no frame still holds the map, at time 0.
        """
        if self._out is None:
            return self.path
        try:
            if self._last_ns is None:
                self._write("/map", self._map(0), 0)
            self._writer.finish()
        except BaseException:
            self.abort()
            raise
        out, self._out = self._out, None
        try:
            out.commit()
        except OSError as exc:
            raise SievemclError(
                f"{self.path}: cannot write the recording: {exc.strerror or exc}"
            ) from None
        return self.path

    def abort(self) -> None:
        """Drops the recording: nothing appears at ``path``."""
        if self._out is not None:
            self._out.abort()
            self._out = None

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
