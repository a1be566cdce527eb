"""A small transform buffer over ``/tf`` and ``/tf_static``: what tf2_ros's ``Buffer`` does for
the node, without tf2_ros (which is not on PyPI).

Pure Python and math, no ROS import: the node feeds it the transforms of ``tf2_msgs/TFMessage``
messages and looks transforms up in it, and the unit tests drive it directly.

Semantics follow tf2's ``BufferCore``:

- Frames form a tree: each frame has one parent, given by the transforms whose child it is. A
  transform ``parent → child`` at time ``t`` is ``parent_from_child``: it maps points given in
  ``child`` into ``parent``. Frame names lose a leading ``/``.
- :meth:`TransformBuffer.lookup` ``(target, source, t)`` returns ``target_from_source`` at time
  ``t`` [ns], composed along the tree through the frames' closest common ancestor. Each dynamic
  link is interpolated between the two samples around ``t``: linearly in translation, by
  spherical linear interpolation (slerp) in rotation. Static transforms hold at every time.
- ``t = 0`` asks for the latest time at which the whole chain is known: the oldest of the
  newest samples of the chain's dynamic links (0 if the chain is static).
- A time outside a link's samples is never extrapolated: :class:`ExtrapolationError` says
  whether it is in the future or the past, the requested time and the data's time, and the
  link. A link with one sample is known only at that sample's time.
- Each dynamic link keeps the samples of the last ``cache_time`` [s] (tf2's default: 10 s)
  behind its newest one.

Times are integers in nanoseconds (ROS ``builtin_interfaces/Time`` as ``sec·10⁹ + nanosec``), so
that stamps compare exactly.
"""

from __future__ import annotations

import bisect
import math
import threading
import time
from dataclasses import dataclass

from sievemcl import se2
from sievemcl.errors import SievemclError

__all__ = [
    "ConnectivityError",
    "ExtrapolationError",
    "Transform",
    "TransformBuffer",
    "TransformError",
    "UnknownFrameError",
]


class TransformError(SievemclError):
    """A transform cannot be looked up (tf2's ``TransformException``)."""


class UnknownFrameError(TransformError, LookupError):
    """A frame the buffer has never heard of (tf2's ``LookupException``)."""

    def __init__(self, frame: str, what: str = "frame") -> None:
        super().__init__(f'"{frame}" passed to lookup as {what} does not exist')
        self.frame = frame


class ConnectivityError(TransformError):
    """Two frames in different trees (tf2's ``ConnectivityException``)."""

    def __init__(self, target: str, source: str) -> None:
        super().__init__(
            f'could not find a connection between "{target}" and "{source}" because they are '
            "not part of the same tree (tf has two or more unconnected trees)"
        )
        self.target = target
        self.source = source


class ExtrapolationError(TransformError):
    """The requested time lies outside a link's data (tf2's ``ExtrapolationException``).

    ``future``: whether the time is after the newest sample (else before the oldest);
    ``requested_ns``, ``data_ns``: the requested time and the newest (future) or oldest (past)
    sample time [ns]; ``parent``, ``child``: the link.
    """

    def __init__(
        self, future: bool, requested_ns: int, data_ns: int, parent: str, child: str
    ) -> None:
        which = "future" if future else "past"
        edge = "latest" if future else "earliest"
        super().__init__(
            f"lookup would require extrapolation into the {which}: requested time "
            f"{requested_ns * 1e-9:.9f} but the {edge} data is at time {data_ns * 1e-9:.9f}, "
            f"when looking up transform from frame [{child}] to frame [{parent}]"
        )
        self.future = future
        self.requested_ns = requested_ns
        self.data_ns = data_ns
        self.parent = parent
        self.child = child


@dataclass(frozen=True)
class Transform:
    """A rigid transform ``a_from_b``: ``translation`` (x, y, z) [m] and unit quaternion
    ``rotation`` (x, y, z, w), scalar last as ROS writes it."""

    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    @staticmethod
    def from_pose2(x: float, y: float, yaw: float) -> Transform:
        """The planar transform (x, y [m], yaw [rad] about z; :func:`sievemcl.se2.
        quaternion_from_yaw`)."""
        qx, qy, qz, qw = se2.quaternion_from_yaw(yaw).tolist()
        return Transform((float(x), float(y), 0.0), (qx, qy, qz, qw))

    def compose(self, other: Transform) -> Transform:
        """``self ∘ other``: ``a_from_b.compose(b_from_c)`` is ``a_from_c``."""
        t = _rotate(self.rotation, other.translation)
        return Transform(
            (
                self.translation[0] + t[0],
                self.translation[1] + t[1],
                self.translation[2] + t[2],
            ),
            _qmul(self.rotation, other.rotation),
        )

    def inverse(self) -> Transform:
        """``b_from_a`` for ``a_from_b``."""
        x, y, z, w = self.rotation
        q = (-x, -y, -z, w)
        t = _rotate(q, self.translation)
        return Transform((-t[0], -t[1], -t[2]), q)

    def apply(self, point: tuple[float, float, float]) -> tuple[float, float, float]:
        """A point given in ``b`` expressed in ``a`` [m]."""
        t = _rotate(self.rotation, point)
        return (
            self.translation[0] + t[0],
            self.translation[1] + t[1],
            self.translation[2] + t[2],
        )

    @property
    def yaw(self) -> float:
        """The heading [rad] in (−π, π] of the rotated x axis projected on the ground plane
        (exact for rotations about z; :func:`sievemcl.se2.yaw_from_quaternion`)."""
        return float(se2.yaw_from_quaternion(self.rotation))

    def pose2(self) -> tuple[float, float, float]:
        """The planar part (x [m], y [m], yaw [rad])."""
        return (self.translation[0], self.translation[1], self.yaw)


def _qmul(
    a: tuple[float, float, float, float], b: tuple[float, float, float, float]
) -> tuple[float, float, float, float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _rotate(
    q: tuple[float, float, float, float], v: tuple[float, float, float]
) -> tuple[float, float, float]:
    # v' = v + 2w (u × v) + 2 u × (u × v), u the vector part: one cross product pair.
    x, y, z, w = q
    vx, vy, vz = v
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    cx, cy, cz = 2.0 * cx, 2.0 * cy, 2.0 * cz
    return (
        vx + w * cx + (y * cz - z * cy),
        vy + w * cy + (z * cx - x * cz),
        vz + w * cz + (x * cy - y * cx),
    )


def _normalized(
    q: tuple[float, float, float, float],
) -> tuple[float, float, float, float]:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"rotation: expected a non-zero finite quaternion, got {q}")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def slerp(
    a: tuple[float, float, float, float], b: tuple[float, float, float, float], w: float
) -> tuple[float, float, float, float]:
    """The rotation a fraction ``w`` in [0, 1] of the way from ``a`` to ``b`` along the shorter
    arc (unit quaternions; ``w = 0`` gives ``a``, ``w = 1`` gives ``b`` up to sign)."""
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    if dot < 0.0:  # q and −q are one rotation: take the shorter way round
        b = (-b[0], -b[1], -b[2], -b[3])
        dot = -dot
    if dot > 0.9995:  # nearly equal: the linear blend is exact to ~1e-7 and stays stable
        q = tuple(a[i] + w * (b[i] - a[i]) for i in range(4))
        return _normalized(q)  # type: ignore[arg-type]
    theta = math.acos(min(1.0, dot))
    s = math.sin(theta)
    fa, fb = math.sin((1.0 - w) * theta) / s, math.sin(w * theta) / s
    return (
        fa * a[0] + fb * b[0],
        fa * a[1] + fb * b[1],
        fa * a[2] + fb * b[2],
        fa * a[3] + fb * b[3],
    )


def _interpolate(a: Transform, b: Transform, w: float) -> Transform:
    ta, tb = a.translation, b.translation
    return Transform(
        (ta[0] + w * (tb[0] - ta[0]), ta[1] + w * (tb[1] - ta[1]), ta[2] + w * (tb[2] - ta[2])),
        slerp(a.rotation, b.rotation, w),
    )


def strip_slash(frame: str) -> str:
    """A frame name without its leading ``/`` (ROS 1 style names), as tf2 compares them."""
    return frame[1:] if frame.startswith("/") else frame


class _Link:
    """The samples of one frame's transform to its parent, oldest first."""

    __slots__ = ("parent", "static", "stamps", "transforms")

    def __init__(self, parent: str, static: bool) -> None:
        self.parent = parent
        self.static = static
        self.stamps: list[int] = []
        self.transforms: list[Transform] = []

    def insert(self, stamp: int, tf: Transform, cache_ns: int) -> None:
        if self.static:
            self.stamps, self.transforms = [stamp], [tf]
            return
        if not self.stamps or stamp > self.stamps[-1]:
            self.stamps.append(stamp)
            self.transforms.append(tf)
        else:
            i = bisect.bisect_left(self.stamps, stamp)
            if i < len(self.stamps) and self.stamps[i] == stamp:
                self.transforms[i] = tf  # a repeated stamp replaces the sample
            else:
                self.stamps.insert(i, stamp)
                self.transforms.insert(i, tf)
        cut = bisect.bisect_left(self.stamps, self.stamps[-1] - cache_ns)
        if cut > 0:
            del self.stamps[:cut]
            del self.transforms[:cut]

    def at(self, t: int, child: str) -> Transform:
        if self.static:
            return self.transforms[0]
        stamps = self.stamps
        if t == 0:
            return self.transforms[-1]
        if t > stamps[-1]:
            raise ExtrapolationError(True, t, stamps[-1], self.parent, child)
        if t < stamps[0]:
            raise ExtrapolationError(False, t, stamps[0], self.parent, child)
        i = bisect.bisect_left(stamps, t)
        if stamps[i] == t:
            return self.transforms[i]
        t0, t1 = stamps[i - 1], stamps[i]
        return _interpolate(self.transforms[i - 1], self.transforms[i], (t - t0) / (t1 - t0))


class TransformBuffer:
    """Transforms over time, looked up along the frame tree (see the module docstring).

    Thread-safe: the node's executor thread adds transforms while its update thread looks them
    up; :meth:`wait_for` blocks until a lookup can succeed or a timeout passes.

    ``cache_time``: how long [s] each dynamic link keeps its samples, > 0.
    """

    def __init__(self, cache_time: float = 10.0) -> None:
        if not (math.isfinite(cache_time) and cache_time > 0):
            raise ValueError(f"cache_time: expected a finite number > 0 [s], got {cache_time}")
        self._cache_ns = int(round(cache_time * 1e9))
        self._links: dict[str, _Link] = {}
        self._frames: set[str] = set()
        self._cond = threading.Condition()

    def set_transform(
        self,
        parent: str,
        child: str,
        stamp_ns: int,
        translation: tuple[float, float, float],
        rotation: tuple[float, float, float, float],
        static: bool = False,
    ) -> None:
        """Adds ``parent_from_child`` at ``stamp_ns`` [ns] (any time, if ``static``).

        A frame that gets a new parent forgets its samples under the old one (tf2 keeps a
        parent per sample; a moving parent is rare enough not to pay for that). Raises
        ``ValueError`` for an empty or self-parented frame, a non-finite translation or a zero
        quaternion (the quaternion is normalised).
        """
        parent, child = strip_slash(parent), strip_slash(child)
        if not parent or not child:
            raise ValueError(f"frame ids must not be empty (parent {parent!r}, child {child!r})")
        if parent == child:
            raise ValueError(f"frame {child!r} cannot be its own parent")
        if not all(math.isfinite(v) for v in translation):
            raise ValueError(f"translation of {parent} -> {child}: not finite: {translation}")
        tf = Transform(
            (float(translation[0]), float(translation[1]), float(translation[2])),
            _normalized(tuple(float(v) for v in rotation)),  # type: ignore[arg-type]
        )
        with self._cond:
            link = self._links.get(child)
            if link is None or link.parent != parent or link.static != static:
                link = _Link(parent, static)
                self._links[child] = link
            link.insert(int(stamp_ns), tf, self._cache_ns)
            self._frames.add(parent)
            self._frames.add(child)
            self._cond.notify_all()

    def clear(self, keep_static: bool = False) -> None:
        """Forgets every transform (the node's cleanup), or with ``keep_static`` only the
        dynamic ones: tf2's ``clear`` on a jump back in time, which keeps ``/tf_static``."""
        with self._cond:
            if keep_static:
                self._links = {c: k for c, k in self._links.items() if k.static}
                self._frames = {f for c, k in self._links.items() for f in (c, k.parent)}
            else:
                self._links.clear()
                self._frames.clear()

    def frames(self) -> set[str]:
        """Every frame named so far, as a parent or a child."""
        with self._cond:
            return set(self._frames)

    def _chain(self, frame: str) -> list[str]:
        out = [frame]
        seen = {frame}
        while frame in self._links:
            frame = self._links[frame].parent
            if frame in seen:  # a loop sent by a broken publisher: stop rather than spin
                break
            out.append(frame)
            seen.add(frame)
        return out

    def _path(self, target: str, source: str) -> tuple[list[str], list[str]]:
        """The frames from ``source`` and from ``target`` up to (not including) their common
        ancestor."""
        for frame, what in ((target, "target_frame"), (source, "source_frame")):
            if frame not in self._frames:
                raise UnknownFrameError(frame, what)
        up_source = self._chain(source)
        up_target = self._chain(target)
        in_target = {f: i for i, f in enumerate(up_target)}
        for i, f in enumerate(up_source):
            if f in in_target:
                return up_source[:i], up_target[: in_target[f]]
        raise ConnectivityError(target, source)

    def _latest(self, frames: list[str]) -> int:
        latest = 0
        for f in frames:
            link = self._links[f]
            if not link.static:
                t = link.stamps[-1]
                latest = t if latest == 0 else min(latest, t)
        return latest

    def _lookup(self, target: str, source: str, t: int) -> tuple[Transform, int]:
        target, source = strip_slash(target), strip_slash(source)
        from_source, from_target = self._path(target, source)
        if t == 0:
            t = self._latest(from_source + from_target)
        ancestor_from_source = Transform()
        for f in from_source:  # source, its parent, ... : prepend each parent_from_child
            ancestor_from_source = self._links[f].at(t, f).compose(ancestor_from_source)
        ancestor_from_target = Transform()
        for f in from_target:
            ancestor_from_target = self._links[f].at(t, f).compose(ancestor_from_target)
        return ancestor_from_target.inverse().compose(ancestor_from_source), t

    def lookup(self, target: str, source: str, time_ns: int = 0) -> Transform:
        """``target_from_source`` at ``time_ns`` [ns] (0: the latest common time).

        Raises :class:`UnknownFrameError`, :class:`ConnectivityError` or
        :class:`ExtrapolationError`.
        """
        with self._cond:
            return self._lookup(target, source, int(time_ns))[0]

    def lookup_stamped(self, target: str, source: str, time_ns: int = 0) -> tuple[Transform, int]:
        """As :meth:`lookup`, with the time the transform holds at (``time_ns``, or the latest
        common time for 0)."""
        with self._cond:
            return self._lookup(target, source, int(time_ns))

    def earliest(self, target: str, source: str) -> int:
        """The earliest time [ns] at which ``target_from_source`` can be looked up: the
        latest of the oldest samples along the path (0: every link on it is static).

        Raises :class:`UnknownFrameError` or :class:`ConnectivityError`.
        """
        with self._cond:
            from_source, from_target = self._path(strip_slash(target), strip_slash(source))
            links = [self._links[f] for f in from_source + from_target]
            return max((link.stamps[0] for link in links if not link.static), default=0)

    def lookup_full(
        self, target: str, target_ns: int, source: str, source_ns: int, fixed: str
    ) -> Transform:
        """tf2's "time travel" lookup: ``target`` at ``target_ns`` from ``source`` at
        ``source_ns``, through ``fixed``, a frame assumed not to move between the two times
        (``odom`` for a robot's motion between two stamps)."""
        with self._cond:
            fixed_from_source = self._lookup(fixed, source, int(source_ns))[0]
            target_from_fixed = self._lookup(target, fixed, int(target_ns))[0]
        return target_from_fixed.compose(fixed_from_source)

    def can_transform(self, target: str, source: str, time_ns: int = 0) -> bool:
        """Whether :meth:`lookup` would succeed now."""
        try:
            self.lookup(target, source, time_ns)
        except TransformError:
            return False
        return True

    def wait_for(self, target: str, source: str, time_ns: int, timeout: float) -> Transform:
        """:meth:`lookup`, waiting up to ``timeout`` [s of wall time] for the data to arrive.

        Only a lookup that fails for want of data in the future is waited for; other errors,
        and the future one once the timeout has passed, are raised.
        """
        deadline = time.monotonic() + max(0.0, timeout)
        with self._cond:
            while True:
                try:
                    return self._lookup(target, source, int(time_ns))[0]
                except ExtrapolationError as e:
                    left = deadline - time.monotonic()
                    if not e.future or left <= 0:
                        raise
                    self._cond.wait(left)
                except UnknownFrameError:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        raise
                    self._cond.wait(left)
