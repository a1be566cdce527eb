"""Reading CARMEN log files (``.log`` or ``.log.gz``) into a :class:`~sievemcl.io.RecordedLog`.

A CARMEN log holds one message per line, ``NAME fields… [ipc_timestamp ipc_hostname
logger_timestamp]``, ``#`` comment lines, lengths in metres and angles in radians. This reader
uses the lines below and skips every other message type (``SYNC``, ``TRUEPOS``, ``RAWLASER1``,
``NMEAGGA``, …):

- ``FLASER num_readings r… x y theta odom_x odom_y odom_theta`` (``RLASER`` alike, for the rear
  laser): CARMEN's old-format laser message. ``odom_*`` is the robot's odometry pose at the scan;
  ``x y theta`` is the *laser's* pose, which CARMEN's robot module writes as the odometry pose
  moved ``robot_frontlaser_offset`` along the heading (the rear laser: turned by π), and which
  corrected logs (scan-matched or SLAM output) replace by the corrected laser pose. The beam
  geometry is not in the line; CARMEN's own reader (``carmen_string_to_robot_laser_message_orig``
  in ``readlog.c``) assumes ``start_angle = −π/2`` and guesses the increment from the count:
  181 or 180 beams → 1°, 361 or 360 → 0.5°, 401 or 400 → 0.25°, otherwise π/(n − 1) (a 180°
  scan). So 181 and 361 beams span exactly −90°…+90°, 180 and 360 beams stop one step short of
  +90°, and 400/401 beams span −90°…+10°, CARMEN's guess for a 100° scanner (pass
  ``angle_min=-math.radians(50)`` if yours was centred). The same guess gives ``maximum_range``
  80 m (the SICK LMS's), this reader's default ``range_max`` for these lines.
- ``ROBOTLASER1 laser_type start_angle fov angular_resolution maximum_range accuracy
  remission_mode num_readings r… num_remissions e… laser_x laser_y laser_theta robot_x robot_y
  robot_theta tv rv forward_safety_dist side_safety_dist turn_axis``: the new-format message,
  with its own geometry (lines of several geometries: each scan keeps its own,
  ``RecordedLog.scan_geometries``); ``robot_*`` is the odometry pose, ``laser_*`` the laser's.
- ``ODOM x y theta tv rv accel``: odometry messages, kept as the log's ``odom_stream``.
- ``PARAM name value``: the offsets ``robot_frontlaser_offset`` / ``robot_rearlaser_offset``.

What :func:`read_carmen` makes of them:

- ``odom_poses`` are the odometry poses embedded in the laser lines (``odom_*``, ``robot_*``),
  which CARMEN interpolated to the scan time — not the nearest ``ODOM`` line.
- ``base_from_laser``: the ``base_from_laser`` argument if given; for ``FLASER``
  ``(robot_frontlaser_offset, 0, 0)`` and for ``RLASER`` ``(−robot_rearlaser_offset, 0, π)``
  (zero offsets when the PARAM is absent), as CARMEN's robot module places the lasers; for
  ``ROBOTLASER1`` the laser pose seen from the robot pose, ``robot⁻¹ ∘ laser``, which must be
  the same on every line (within 1 mm and 1 mrad) — a corrected log where it is not must say
  ``base_from_laser=`` itself.
- ``true_poses`` are NaN unless ``truth="laser_pose"``: then the first pose of each line
  (``x y theta`` or ``laser_*``) is taken as the laser's pose in the map frame and
  ``map_from_base = laser_pose ∘ base_from_laser⁻¹``. That is ground truth only in a corrected
  log; in a raw log it is the odometry again.
- ``times`` are the lines' ``ipc_timestamp`` [s] (the time the sensor data was taken). When the
  lines have no time stamps (csm's logs end after ``odom_theta``) or they are all 0, the times
  are synthesised as ``index · period`` (``period`` [s], default 0.1): ``times_synthesized`` is
  set and ``notes`` says so. Only time-based logic (warm-up windows) reads them; the filter's
  motion comes from the odometry poses.
- Range readings are kept as written: ``NaN`` (csm writes it for readings it flagged invalid)
  stays NaN and the core skips it; readings at or above ``range_max`` are max-range.

Every laser line of the chosen type must have the same ``num_readings`` (and, for
``ROBOTLASER1``, the same ``start_angle``, ``angular_resolution`` and ``maximum_range``) and the
same number of trailing fields after the poses (0 to 3: ``ipc_timestamp ipc_hostname
logger_timestamp``), so that a wrong ``num_readings`` or a cut line shows. Bad input raises
:class:`sievemcl.LogError` naming the file, the line and the field.

``meta`` holds ``laser_message`` (the message type read), ``params`` (every ``PARAM``, name →
value string, first occurrence) and ``lines`` ((T,) int64, the file line of each scan).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl.errors import ConfigError, LogError
from sievemcl.io.log import (
    RecordedLog,
    ScanGeometry,
    TextLines,
    check_finite,
    check_first,
    check_not_decreasing,
    check_ranges,
    finite_float,
    geometries_note,
    log_name,
    mounting_pose,
    parse_floats,
    stack_scans,
)
from sievemcl.se2 import compose, inverse

__all__ = [
    "LASER_MESSAGES",
    "OLD_FORMAT_MAX_RANGE",
    "guess_laser_geometry",
    "read_carmen",
]

#: The laser message types :func:`read_carmen` reads, in the order ``laser="auto"`` tries them.
LASER_MESSAGES: tuple[str, ...] = ("ROBOTLASER1", "FLASER", "RLASER")
#: ``maximum_range`` CARMEN assumes for ``FLASER``/``RLASER`` lines [m] (a SICK LMS).
OLD_FORMAT_MAX_RANGE = 80.0
#: Fields that may follow a message's contents.
_TRAILER = ("ipc_timestamp", "ipc_hostname", "logger_timestamp")
_OLD_POSE = ("x", "y", "theta", "odom_x", "odom_y", "odom_theta")
_NEW_HEAD = (
    "laser_type",
    "start_angle",
    "fov",
    "angular_resolution",
    "maximum_range",
    "accuracy",
    "remission_mode",
)
_NEW_POSE = ("laser_x", "laser_y", "laser_theta", "robot_x", "robot_y", "robot_theta")
_NEW_TAIL = ("tv", "rv", "forward_safety_dist", "side_safety_dist", "turn_axis")
_ODOM = ("x", "y", "theta", "tv", "rv", "accel")
_BOM_NOTE = "the file starts with a UTF-8 byte-order mark, skipped (its first line is read)"


def guess_laser_geometry(num_readings: int) -> tuple[float, float]:
    """``(angle_min, angle_increment)`` [rad] of an old-format ``FLASER``/``RLASER`` line.

    CARMEN's guess (``carmen_laser_guess_angle_increment`` in ``readlog.c``): the scan starts at
    −π/2; 180/181 beams are 1° apart, 360/361 beams 0.5°, 400/401 beams 0.25°, any other count
    spans π in ``num_readings − 1`` steps. ``num_readings`` ≥ 2.
    """
    if num_readings in (180, 181):
        inc = math.pi / 180.0
    elif num_readings in (360, 361):
        inc = math.pi / 360.0
    elif num_readings in (400, 401):
        inc = math.pi / 720.0
    elif num_readings >= 2:
        inc = math.pi / (num_readings - 1)
    else:
        raise ConfigError(
            f"num_readings: need at least 2 beams to guess a geometry, got {num_readings}"
        )
    return (-math.pi / 2.0, inc)


@dataclass(slots=True, eq=False)
class _Line:
    """One parsed laser line (poses as (3,) arrays)."""

    lineno: int
    ranges: npt.NDArray[np.float64]
    first_pose: npt.NDArray[np.float64]
    odom: npt.NDArray[np.float64]
    ipc: float
    geometry: tuple[float, ...]


def _count(tok: str, name: str, where: str) -> int:
    try:
        v = int(tok)
    except ValueError:
        raise LogError(f"{where}: field `{name}`: expected a whole number, got {tok!r}") from None
    if v < 0:
        raise LogError(f"{where}: field `{name}`: cannot be negative, got {v}")
    return v


def _trailer(
    tok: Sequence[str], start: int, last_field: str, ref: int | None, ref_line: int, where: str
) -> tuple[int, float]:
    """Checks the fields after a message's contents; returns (their count, ipc_timestamp)."""
    extra = len(tok) - start
    if extra > len(_TRAILER):
        raise LogError(
            f"{where}: {extra} fields after `{last_field}`, at most {len(_TRAILER)} "
            f"({' '.join(_TRAILER)}) — a wrong count field (num_readings?) or a merged line"
        )
    if ref is not None and extra != ref:
        raise LogError(
            f"{where}: {extra} fields after `{last_field}`, but line {ref_line} has {ref} "
            f"({' '.join(_TRAILER[:ref]) or 'none'}) — a wrong count field (num_readings?) "
            "or a truncated line"
        )
    ipc = math.nan
    if extra >= 1:
        ipc = float(parse_floats([tok[start]], ["ipc_timestamp"], where)[0])
    if extra == 3:
        logger = parse_floats([tok[start + 2]], ["logger_timestamp"], where)
        check_finite(logger, ["logger_timestamp"], where)
    if extra >= 1 and not math.isfinite(ipc):
        raise LogError(f"{where}: field `ipc_timestamp`: expected a finite number, got {ipc}")
    return extra, ipc


def _truncated(where: str, kind: str, need: int, got: int, what: str) -> LogError:
    return LogError(
        f"{where}: truncated line: {kind} needs at least {need} fields ({what}), got {got}"
    )


def _parse_old(tok: list[str], where: str, ref: int | None, ref_line: int) -> tuple[_Line, int]:
    kind = tok[0]
    if len(tok) < 2:
        raise _truncated(where, kind, 2 + 6, len(tok), "num_readings, ranges, 6 pose values")
    n = _count(tok[1], "num_readings", where)
    if n == 0:
        raise LogError(f"{where}: field `num_readings`: a scan needs at least one reading")
    need = 2 + n + 6
    if len(tok) < need:
        raise _truncated(
            where, kind, need, len(tok), f"num_readings, {n} ranges, {' '.join(_OLD_POSE)}"
        )
    ranges = parse_floats(tok[2 : 2 + n], "range", where)
    check_ranges(ranges, where)
    pose = parse_floats(tok[2 + n : need], _OLD_POSE, where)
    check_finite(pose, _OLD_POSE, where)
    extra, ipc = _trailer(tok, need, "odom_theta", ref, ref_line, where)
    return _Line(0, ranges, pose[:3], pose[3:], ipc, (float(n),)), extra


def _parse_new(tok: list[str], where: str, ref: int | None, ref_line: int) -> tuple[_Line, int]:
    kind = tok[0]
    what = "7 header fields, num_readings, ranges, num_remissions, remissions, 11 pose/tail fields"
    if len(tok) < 9:
        raise _truncated(where, kind, 9 + 1 + 11, len(tok), what)
    head = parse_floats(tok[1:8], _NEW_HEAD, where)
    check_finite(head, _NEW_HEAD, where)
    n = _count(tok[8], "num_readings", where)
    if n == 0:
        raise LogError(f"{where}: field `num_readings`: a scan needs at least one reading")
    if len(tok) < 9 + n + 1:
        raise _truncated(where, kind, 9 + n + 1 + 11, len(tok), what)
    ranges = parse_floats(tok[9 : 9 + n], "range", where)
    check_ranges(ranges, where)
    m = _count(tok[9 + n], "num_remissions", where)
    start = 10 + n + m
    need = start + 6 + 5
    if len(tok) < need:
        raise _truncated(where, kind, need, len(tok), what)
    remissions = parse_floats(tok[10 + n : start], "remission", where)
    del remissions  # validated only: intensities are not used
    pose = parse_floats(tok[start : start + 6], _NEW_POSE, where)
    check_finite(pose, _NEW_POSE, where)
    tail = parse_floats(tok[start + 6 : need], _NEW_TAIL, where)
    del tail
    extra, ipc = _trailer(tok, need, "turn_axis", ref, ref_line, where)
    # start_angle, angular_resolution, maximum_range, num_readings, field_of_view: one geometry
    # per log.
    geometry = (float(head[1]), float(head[3]), float(head[4]), float(n), float(head[2]))
    return _Line(0, ranges, pose[:3], pose[3:], ipc, geometry), extra


_GEOMETRY_FIELDS = {
    "ROBOTLASER1": (
        "start_angle",
        "angular_resolution",
        "maximum_range",
        "num_readings",
        "field_of_view",
    ),
    "FLASER": ("num_readings",),
    "RLASER": ("num_readings",),
}


def _check_sweep(geometry: tuple[float, ...], where: str) -> None:
    """A ROBOTLASER1 line's angles, as a consumer of a scan must check them: ``num_readings −
    1`` steps of ``angular_resolution`` span ``field_of_view`` within one step (some drivers
    count the end beam apart), so that a wrong resolution is not read as another scan (issue
    28)."""
    _, res, _, n, fov = geometry
    if n < 2:
        return
    span = (n - 1) * abs(res)
    if abs(span - abs(fov)) > abs(res) * (1.0 + 1e-6) + 1e-6:
        raise LogError(
            f"{where}: field `field_of_view` is {fov:.6g} rad, but (num_readings − 1)·"
            f"angular_resolution = {int(n) - 1} × {res:.6g} = {span:.6g} rad: the scan's angles "
            f"disagree; an angular_resolution of {fov / (n - 1):.6g} rad would fit (or pass "
            "angle_increment)"
        )


def _pose_arg(value: Any, name: str) -> tuple[float, float, float]:
    try:
        p = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected (x, y, yaw), got {value!r}") from None
    if len(p) != 3 or not all(math.isfinite(v) for v in p):
        raise ConfigError(f"{name}: expected three finite numbers (x, y, yaw), got {value!r}")
    return (p[0], p[1], p[2])


def _param_float(params: dict[str, tuple[str, int]], key: str, src: str) -> float | None:
    if key not in params:
        return None
    value, lineno = params[key]
    v = finite_float(value)
    if v is None:
        raise LogError(
            f"{src}: line {lineno}: field `{key}`: expected a finite number, got {value!r}"
        )
    return v


class _Laser:
    """The lines of one laser message type, parsed as they are read."""

    def __init__(self, kind: str, wanted: bool) -> None:
        self.kind = kind
        #: Whether its lines are parsed (else only counted, for messages).
        self.wanted = wanted
        self.parse = _parse_new if kind == "ROBOTLASER1" else _parse_old
        self.parsed: list[_Line] = []
        #: Lines of this type seen (parsed or not).
        self.count = 0
        #: The trailer field count of the first line, and that line.
        self.ref: int | None = None
        self.ref_line = 0
        #: The first error in these lines: raised if this type is the one read.
        self.error: LogError | None = None

    def add(self, lineno: int, tok: list[str], src: str) -> None:
        self.count += 1
        if self.error is not None or not self.wanted:
            return
        where = f"{src}: line {lineno}"
        try:
            rec, extra = self.parse(tok, where, self.ref, self.ref_line)
        except LogError as exc:
            self.error = exc
            return
        rec.lineno = lineno
        if self.ref is None:
            self.ref, self.ref_line = extra, lineno
        elif rec.geometry != self.parsed[0].geometry and self.kind != "ROBOTLASER1":
            fields = _GEOMETRY_FIELDS[self.kind]
            k = int(np.flatnonzero(np.array(rec.geometry) != np.array(self.parsed[0].geometry))[0])
            got, want = rec.geometry[k], self.parsed[0].geometry[k]
            if fields[k].startswith("num"):
                got_s, want_s = str(int(got)), str(int(want))
            else:
                got_s, want_s = repr(got), repr(want)
            self.error = LogError(
                f"{where}: field `{fields[k]}`: {got_s}, but line {self.ref_line} has {want_s} "
                "(one log must keep one scan geometry)"
            )
            return
        self.parsed.append(rec)


def read_carmen(
    path: str | os.PathLike[str],
    *,
    laser: str = "auto",
    range_min: float = 0.0,
    range_max: float | None = None,
    angle_min: float | None = None,
    angle_increment: float | None = None,
    base_from_laser: tuple[float, float, float] | None = None,
    truth: str | None = None,
    period: float = 0.1,
    name: str | None = None,
    first: int | None = None,
) -> RecordedLog:
    """Reads the scans of one laser of a CARMEN log (plain or gzip) as a :class:`RecordedLog`.

    ``laser``: ``"FLASER"``, ``"RLASER"``, ``"ROBOTLASER1"`` or ``"auto"`` (the first of
    :data:`LASER_MESSAGES` the log has). ``range_min``, ``range_max`` [m]: the scans' limits
    (``range_max`` defaults to the line's ``maximum_range`` for ``ROBOTLASER1``, else
    :data:`OLD_FORMAT_MAX_RANGE`). ``angle_min``, ``angle_increment`` [rad]: override the beam
    geometry (default: the line's, or :func:`guess_laser_geometry`). ``base_from_laser``
    (x m, y m, yaw rad): overrides the mounting pose. ``truth``: None (no ground truth) or
    ``"laser_pose"``. ``period`` [s] > 0: scan period used when the log has no time stamps.
    ``name``: defaults to the file name without its suffixes. ``first``: read only the first
    ``first`` scans (None: all): the file is read, and decompressed, no further than they go;
    with ``laser="auto"`` the type read is then the best one seen by then, and ``PARAM`` and
    ``ODOM`` lines after it are not seen. The module doc says exactly how each field is
    interpreted.

    Raises :class:`sievemcl.LogError` naming the file, line and field on bad input, and
    :class:`sievemcl.ConfigError` on a bad argument.
    """
    src = os.fspath(path)
    if laser != "auto" and laser not in LASER_MESSAGES:
        raise ConfigError(f"laser: expected 'auto' or one of {list(LASER_MESSAGES)}, got {laser!r}")
    if truth not in (None, "laser_pose"):
        raise ConfigError(f"truth: expected None or 'laser_pose', got {truth!r}")
    if (
        isinstance(period, bool)
        or not isinstance(period, int | float)
        or not (math.isfinite(period) and period > 0)
    ):
        raise ConfigError(f"period: expected a finite number of seconds > 0, got {period!r}")
    bfl_arg = None if base_from_laser is None else _pose_arg(base_from_laser, "base_from_laser")

    check_first(first, src)
    lines = TextLines(src)
    # Each laser type is parsed as its lines come (a line's tokens are not kept: a big log held
    # as tokens took 15 times its size); an error is kept and raised if that type is read.
    by_type = {m: _Laser(m, wanted=laser in ("auto", m)) for m in LASER_MESSAGES}
    odom_lines: list[tuple[int, list[str]]] = []
    params: dict[str, tuple[str, int]] = {}
    for lineno, line in enumerate(lines, start=1):
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        kind = tok[0]
        if kind in by_type:
            state = by_type[kind]
            state.add(lineno, tok, src)
            if first is not None:
                # Done once the best laser type seen has its `first` scans (or has failed).
                best = next(m for m in by_type.values() if m.count and m.wanted)
                if best.error is not None or len(best.parsed) >= first:
                    break
        elif kind == "ODOM":
            odom_lines.append((lineno, tok))
        elif kind == "PARAM":
            if len(tok) < 3:
                raise LogError(f"{src}: line {lineno}: PARAM: expected 'PARAM name value'")
            params.setdefault(tok[1], (tok[2], lineno))

    if laser == "auto":
        found = [m for m in LASER_MESSAGES if by_type[m].count]
        if not found:
            raise LogError(f"{src}: no laser lines ({', '.join(LASER_MESSAGES)}) in the log")
        laser = found[0]
    chosen = by_type[laser]
    if not chosen.count:
        others = ", ".join(f"{m} ×{v.count}" for m, v in by_type.items() if v.count) or "none"
        raise LogError(f"{src}: no {laser} lines in the log (laser lines found: {others})")
    if chosen.error is not None:
        raise chosen.error
    parsed = chosen.parsed[:first]
    ref = chosen.ref

    notes: list[str] = [_BOM_NOTE] if lines.bom else []
    lines_of = np.array([r.lineno for r in parsed], dtype=np.int64)
    # ROBOTLASER1 lines carry their geometry: each line keeps its own.
    distinct = list(dict.fromkeys(r.geometry for r in parsed))
    scan_geometries: tuple[ScanGeometry, ...] = ()
    geometry_index = np.zeros(0, dtype=np.int64)
    if len(distinct) > 1:
        if angle_min is not None or angle_increment is not None:
            raise ConfigError(
                f"{src}: angle_min / angle_increment override one geometry, and the "
                f"ROBOTLASER1 lines have {len(distinct)}"
            )
        where_of = {g: k for k, g in enumerate(distinct)}
        first_line = {}
        for r in parsed:
            first_line.setdefault(r.geometry, r.lineno)
        for g in distinct:
            _check_sweep(g, f"{src}: line {first_line[g]}")
        lo = float(range_min)
        geometries = [
            ScanGeometry(a, inc, lo, g_max if range_max is None else float(range_max), int(n))
            for a, inc, g_max, n, _fov in distinct
        ]
        ranges, scan_geometries, geometry_index = stack_scans(
            [r.ranges for r in parsed], [where_of[r.geometry] for r in parsed], geometries
        )
        notes.append(geometries_note(scan_geometries, geometry_index))
    else:
        ranges = np.stack([r.ranges for r in parsed]).astype(np.float32)
    first_pose = np.stack([r.first_pose for r in parsed])
    odom = np.stack([r.odom for r in parsed])
    n_beams = ranges.shape[1]

    # Geometry.
    if laser == "ROBOTLASER1":
        g_angle_min, g_inc, g_max = parsed[0].geometry[:3]
        if angle_increment is None:
            _check_sweep(parsed[0].geometry, f"{src}: line {lines_of[0]}")
        notes.append(f"scan geometry from the ROBOTLASER1 lines ({n_beams} beams)")
    else:
        if n_beams < 2 and angle_increment is None:
            raise LogError(
                f"{src}: line {lines_of[0]}: field `num_readings`: a 1-beam {laser} line has no "
                "geometry to guess; pass angle_min and angle_increment"
            )
        g_angle_min, g_inc = guess_laser_geometry(max(n_beams, 2))
        g_max = OLD_FORMAT_MAX_RANGE
        notes.append(
            f"scan geometry: CARMEN's guess for {n_beams}-beam {laser} lines, angle_min −90°, "
            f"angle_increment {math.degrees(g_inc):.6g}°, maximum_range {g_max:g} m"
        )
    a_min = g_angle_min if angle_min is None else float(angle_min)
    a_inc = g_inc if angle_increment is None else float(angle_increment)
    r_max = g_max if range_max is None else float(range_max)

    # Mounting pose.
    if bfl_arg is not None:
        bfl = bfl_arg
        notes.append("base_from_laser given by the caller")
    elif laser == "ROBOTLASER1":
        bfl = mounting_pose(odom, first_pose, lines_of, src, "laser_x")
        notes.append("base_from_laser: robot⁻¹ ∘ laser pose of the ROBOTLASER1 lines (constant)")
    else:
        front = laser == "FLASER"
        key = "robot_frontlaser_offset" if front else "robot_rearlaser_offset"
        offset = _param_float(params, key, src)
        if front:
            bfl = (offset or 0.0, 0.0, 0.0)
        else:
            bfl = (-(offset or 0.0), 0.0, math.pi)
        notes.append(
            f"base_from_laser {bfl} from PARAM {key}"
            if offset is not None
            else f"base_from_laser {bfl}: no PARAM {key} in the log, zero offset assumed"
        )
        for extra_key in (
            key.replace("_offset", "_side_offset"),
            key.replace("_offset", "_angular_offset"),
        ):
            v = _param_float(params, extra_key, src)
            if v:
                notes.append(f"PARAM {extra_key} {v:g} is not applied (pass base_from_laser)")

    # Times.
    ipc = np.array([r.ipc for r in parsed])
    synthesized = bool(ref == 0 or np.all(ipc == 0))
    if synthesized:
        times = np.arange(len(parsed), dtype=np.float64) * float(period)
        why = "no time stamps" if ref == 0 else "all time stamps 0"
        notes.append(f"times synthesised as scan index × {float(period):g} s ({why} in the log)")
    else:
        check_not_decreasing(ipc, lines_of, src, "ipc_timestamp", laser)
        times = ipc

    # Ground truth.
    if truth == "laser_pose":
        true_poses = compose(first_pose, inverse(bfl))
        notes.append(
            "true_poses: the lines' laser pose ∘ base_from_laser⁻¹ (ground truth only if the "
            "log is corrected)"
        )
    else:
        true_poses = np.full_like(odom, np.nan)

    odom_times, odom_stream = _odometry(odom_lines, src)

    return RecordedLog(
        ranges=ranges,
        times=times,
        odom_poses=odom,
        true_poses=true_poses,
        angle_min=a_min,
        angle_increment=a_inc,
        range_min=float(range_min),
        range_max=r_max,
        base_from_laser=bfl,
        source=src,
        name=log_name(src) if name is None else name,
        odom_times=odom_times,
        odom_stream=odom_stream,
        times_synthesized=synthesized,
        notes=tuple(notes),
        scan_geometries=scan_geometries,
        geometry_index=geometry_index,
        meta={
            "laser_message": laser,
            "params": {k: v for k, (v, _) in params.items()},
            "lines": lines_of,
        },
    )


def _odometry(
    rows: list[tuple[int, list[str]]], src: str
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The ODOM lines as (times (K,), poses (K, 3)); times NaN where there are none."""
    poses = np.zeros((len(rows), 3))
    times = np.full(len(rows), np.nan)
    ref: int | None = None
    ref_line = 0
    for k, (lineno, tok) in enumerate(rows):
        where = f"{src}: line {lineno}"
        if len(tok) < 1 + len(_ODOM):
            raise _truncated(where, "ODOM", 1 + len(_ODOM), len(tok), " ".join(_ODOM))
        v = parse_floats(tok[1 : 1 + len(_ODOM)], _ODOM, where)
        check_finite(v, _ODOM, where)
        extra, ipc = _trailer(tok, 1 + len(_ODOM), "accel", ref, ref_line, where)
        if ref is None:
            ref, ref_line = extra, lineno
        poses[k] = v[:3]
        times[k] = ipc
    if len(rows) and np.all(np.nan_to_num(times) == 0):
        times[:] = np.nan
    return times, poses
