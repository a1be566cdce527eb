"""The CMU Wean Hall data: the BeeSoft map (``wean.dat``) and the robot logs (``robotdata*.log``).

Both may be gzip-compressed (detected from the bytes, not the name).

**Map** (:func:`read_wean_map`). Header lines ``robot_specifications->key value`` (``resolution``
in cm is required; ``autoshifted_x``/``autoshifted_y`` must be 0), then ``global_map[0]: size_y
size_x`` and ``size_x`` rows of ``size_y`` numbers: row ``x`` of the file holds the cells of
column ``x`` from ``y = 0`` upwards (BeeSoft's ``bee-map.c`` reads ``prob[x][y]`` in this
order). A value in [0, 1] is the probability that the cell is **free** (the file stores
``1 − occupancy``: values near 1 are the corridors, near 0 the walls; BeeSoft's map writer prints
``1 − prob``, the course's reader undoes it), a negative value means unknown. The grid is built
the way map_server builds one: ``occ = 1 − value``, ``occ > occupied_thresh`` → 100,
``occ < free_thresh`` → 0, anything else → −1 (defaults 0.65 and 0.196, map_saver's). Cell
``(col, row)`` is file row ``col``, value ``row``: x runs along the file's rows, y along each
row, with the REP-103 axes (x right, y up when drawn), origin (0, 0, 0) at the corner of cell
(0, 0). Drawn so, the map is the picture shipped with the data (``wean.gif``, a screenshot of
the authors' viewer): the long corridor along x, the room block at large x, above it.

**Log** (:func:`read_wean_log`). Units cm and rad. Lines ``O x y theta ts`` (odometry of the
robot centre) and ``L x y theta xl yl thetal r1 … r180 ts`` (the robot's odometry pose at the
scan, the laser's pose in the same odometry frame, 180 ranges in cm, the time stamp [s] from the
start of the run). The ranges run counter-clockwise ("starting from the right and going left")
over 180°: beam k points at ``−π/2 + k·π/180`` in the laser frame, the same geometry CARMEN's
reader gives 180-beam scans (1° steps, the last reading of a 181-beam sweep dropped). The laser's
mounting pose ``base_from_laser`` is read from the log itself, ``robot⁻¹ ∘ laser`` of the ``L``
lines, which must agree within 1 mm and 1 mrad (the shipped logs give (0.25 m, 0, 0), the "about
25 cm forward" of ``instruct.txt``). Readings of 8183 cm and more (8183, 8187, 8189 and 8191
in the shipped logs) are not distances but the SICK LMS's status codes (no return, or no usable
echo); the default ``range_max`` of 81.83 m makes them all max-range readings. There is no
ground truth (``true_poses`` NaN); the odometry frame is not aligned with the map, so every log
is a global localization problem.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import numpy.typing as npt

from sievemcl.errors import ConfigError, LogError, MapError
from sievemcl.io.log import (
    RecordedLog,
    TextLines,
    check_finite,
    check_first,
    check_not_decreasing,
    check_ranges,
    finite_float,
    log_name,
    mounting_pose,
    parse_floats,
)
from sievemcl.maps import MAX_MAP_CELLS, OccupancyGrid

__all__ = [
    "NO_RETURN_RANGE",
    "WEAN_BEAMS",
    "read_wean_log",
    "read_wean_map",
]

#: Readings per ``L`` line.
WEAN_BEAMS = 180
#: The smallest SICK LMS status code in the Wean logs [m] (8183 cm), the default ``range_max``.
NO_RETURN_RANGE = 81.83
_CM = 0.01
_HEADER_PREFIX = "robot_specifications->"
_MAP_START = "global_map[0]:"
_O_FIELDS = ("x", "y", "theta", "ts")
_L_POSE = ("x", "y", "theta", "xl", "yl", "thetal")


def read_wean_map(
    path: str | os.PathLike[str],
    *,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> OccupancyGrid:
    """Reads a BeeSoft map file (``wean.dat``, plain or gzip) as an :class:`OccupancyGrid`.

    ``occupied_thresh``, ``free_thresh``: map_server's thresholds on ``occ = 1 − value``, in
    [0, 1], ``free_thresh < occupied_thresh``. Returns a grid of ``size_y`` rows by ``size_x``
    columns, resolution from the header [cm → m], origin (0, 0, 0); the module doc gives the
    axes. Raises :class:`sievemcl.MapError` naming the file, the line and the field.
    """
    src = os.fspath(path)
    for key, v in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= v <= 1.0:
            raise MapError(f"{src}: field `{key}`: expected a number in [0, 1], got {v!r}")
    if free_thresh >= occupied_thresh:
        raise MapError(
            f"{src}: field `free_thresh`: must be below occupied_thresh ({occupied_thresh}), "
            f"got {free_thresh}"
        )
    lines = iter(enumerate(TextLines(src, MapError, "map"), start=1))

    header: dict[str, tuple[str, int]] = {}
    start = None
    size_line = ""
    for lineno, line in lines:
        s = line.strip()
        if not s:
            continue
        if s.startswith(_MAP_START):
            start, size_line = lineno, s
            break
        if not s.startswith(_HEADER_PREFIX):
            raise MapError(
                f"{src}: line {lineno}: expected a header line "
                f"'{_HEADER_PREFIX}key value' or '{_MAP_START} size_y size_x', got {s[:60]!r}"
            )
        parts = s[len(_HEADER_PREFIX) :].split()
        if len(parts) != 2:
            raise MapError(f"{src}: line {lineno}: expected '{_HEADER_PREFIX}key value'")
        header[parts[0]] = (parts[1], lineno)
    if start is None:
        raise MapError(f"{src}: no '{_MAP_START} size_y size_x' line (not a BeeSoft map?)")

    def number(key: str, default: float | None) -> float:
        if key not in header:
            if default is None:
                raise MapError(f"{src}: field `{key}`: missing from the header")
            return default
        value, lineno = header[key]
        v = finite_float(value)
        if v is None:
            raise MapError(f"{src}: line {lineno}: field `{key}`: expected a number, got {value!r}")
        return v

    res_cm = number("resolution", None)
    if res_cm <= 0:
        raise MapError(f"{src}: line {header['resolution'][1]}: field `resolution`: must be > 0")
    for key in ("autoshifted_x", "autoshifted_y"):
        if number(key, 0.0) != 0.0:
            raise MapError(
                f"{src}: line {header[key][1]}: field `{key}`: non-zero map shifts are not "
                "supported (their sign convention is undocumented)"
            )
    size = size_line[len(_MAP_START) :].split()
    try:
        if len(size) != 2:
            raise ValueError
        size_y, size_x = int(size[0]), int(size[1])
        if size_y <= 0 or size_x <= 0:
            raise ValueError
    except ValueError:
        raise MapError(
            f"{src}: line {start}: field `global_map[0]`: expected two sizes 'size_y size_x' "
            f"> 0, got {' '.join(size)!r}"
        ) from None

    if size_x * size_y > MAX_MAP_CELLS:
        # Before allocating: the values are float64, 8 bytes a cell (a header of 100000 ×
        # 100000 asked numpy for 75 GiB and raised MemoryError).
        raise MapError(
            f"{src}: line {start}: field `global_map[0]`: {size_y} × {size_x} cells is over the "
            f"limit of {MAX_MAP_CELLS} cells (it would need {8 * size_x * size_y} bytes)"
        )
    values = np.empty((size_x, size_y), dtype=np.float64)
    x = 0
    for lineno, line in lines:
        tok = line.split()
        if not tok:
            continue
        where = f"{src}: line {lineno}"
        if x == size_x:
            raise MapError(f"{where}: more than size_x = {size_x} map rows")
        if len(tok) != size_y:
            raise MapError(
                f"{where}: field `global_map[{x}]`: expected size_y = {size_y} values, got "
                f"{len(tok)} (truncated file?)"
            )
        try:
            row = parse_floats(tok, f"global_map[{x}]", where)
        except LogError as exc:
            raise MapError(str(exc)) from None
        bad = np.isnan(row) | (row > 1.0)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise MapError(
                f"{where}: field `global_map[{x}][{k}]`: expected a probability in [0, 1] or "
                f"a negative number (unknown), got {row[k]}"
            )
        values[x] = row
        x += 1
    if x != size_x:
        raise MapError(f"{src}: {x} map rows, expected size_x = {size_x} (truncated file?)")

    occ = 1.0 - values
    cells = np.full(values.shape, -1, dtype=np.int8)
    known = values >= 0.0
    cells[known & (occ > occupied_thresh)] = 100
    cells[known & (occ < free_thresh)] = 0
    # File row x holds column x: the grid (rows = y, bottom-up) is the transpose.
    data = np.ascontiguousarray(cells.T)
    try:
        return OccupancyGrid(data, res_cm * _CM, (0.0, 0.0, 0.0))
    except MapError as exc:
        raise MapError(f"{src}: {exc}") from None


def read_wean_log(
    path: str | os.PathLike[str],
    *,
    map_path: str | os.PathLike[str] | None = None,
    range_min: float = 0.0,
    range_max: float = NO_RETURN_RANGE,
    base_from_laser: tuple[float, float, float] | None = None,
    name: str | None = None,
    first: int | None = None,
) -> RecordedLog:
    """Reads a Wean Hall robot log (``robotdata*.log``, plain or gzip) as a :class:`RecordedLog`.

    One scan per ``L`` line; ``odom_poses`` are its robot pose (x, y [cm → m], theta [rad]),
    ``times`` its time stamp [s]; the ``O`` lines become ``odom_times``/``odom_stream``.
    ``map_path``: a map file for :func:`read_wean_map` to attach as ``map``. ``range_min``,
    ``range_max`` [m]: the scans' limits. ``base_from_laser`` (x m, y m, yaw rad): overrides the
    mounting pose derived from the log (see the module doc). ``true_poses`` are NaN.
    ``meta["lines"]``: (T,) int64, the file line of each scan. ``first``: read only the first
    ``first`` scans (None: all): the file is read, and decompressed, no further.

    Raises :class:`sievemcl.LogError` naming the file, the line and the field on bad input
    (:class:`sievemcl.MapError` for a bad map).
    """
    src = os.fspath(path)
    check_first(first, src)
    lines = TextLines(src)
    scan_rows: list[npt.NDArray[np.float64]] = []
    scan_lines: list[int] = []
    odom_rows: list[npt.NDArray[np.float64]] = []
    n_l = 1 + len(_L_POSE) + WEAN_BEAMS + 1
    for lineno, line in enumerate(lines, start=1):
        tok = line.split()
        if not tok:
            continue
        where = f"{src}: line {lineno}"
        kind = tok[0]
        if kind == "L":
            if len(tok) != n_l:
                what = "truncated line" if len(tok) < n_l else "too many fields"
                raise LogError(
                    f"{where}: {what}: an L line has {n_l} fields (L, {' '.join(_L_POSE)}, "
                    f"r1..r{WEAN_BEAMS}, ts), got {len(tok)}"
                )
            pose = parse_floats(tok[1:7], _L_POSE, where)
            check_finite(pose, _L_POSE, where)
            ranges = parse_floats(tok[7 : 7 + WEAN_BEAMS], "r", where)
            check_ranges(ranges, where, "r")
            ts = parse_floats(tok[-1:], ["ts"], where)
            check_finite(ts, ["ts"], where)
            scan_rows.append(np.concatenate([pose, ranges, ts]))
            scan_lines.append(lineno)
            if first is not None and len(scan_rows) >= first:
                break  # the rest of the file is not read (nor decompressed)
        elif kind == "O":
            if len(tok) != 1 + len(_O_FIELDS):
                what = "truncated line" if len(tok) < 1 + len(_O_FIELDS) else "too many fields"
                raise LogError(
                    f"{where}: {what}: an O line has 5 fields (O x y theta ts), got {len(tok)}"
                )
            v = parse_floats(tok[1:], _O_FIELDS, where)
            check_finite(v, _O_FIELDS, where)
            odom_rows.append(v)
        else:
            raise LogError(f"{where}: unknown record type {kind!r} (expected 'O' or 'L')")
    if not scan_rows:
        raise LogError(f"{src}: no laser (L) lines in the log")

    a = np.stack(scan_rows)
    lines_of = np.array(scan_lines, dtype=np.int64)
    robot = np.column_stack([a[:, 0] * _CM, a[:, 1] * _CM, a[:, 2]])
    laser_pose = np.column_stack([a[:, 3] * _CM, a[:, 4] * _CM, a[:, 5]])
    ranges = (a[:, 6 : 6 + WEAN_BEAMS] * _CM).astype(np.float32)
    times = a[:, -1]
    check_not_decreasing(times, lines_of, src, "ts", "L")

    notes = [
        f"scan geometry: {WEAN_BEAMS} beams counter-clockwise from −90° in 1° steps "
        "(instruct.txt; CARMEN's 180-beam geometry)",
    ]
    if lines.bom:
        notes.append("the file starts with a UTF-8 byte-order mark, skipped")
    if base_from_laser is None:
        bfl = mounting_pose(robot, laser_pose, lines_of, src, "xl")
        notes.append(
            f"base_from_laser ({bfl[0]:.4f} m, {bfl[1]:.4f} m, {bfl[2]:.4f} rad): the laser "
            "pose seen from the robot pose on the L lines (constant over the log)"
        )
    else:
        try:
            bfl_t = tuple(float(v) for v in base_from_laser)
        except (TypeError, ValueError):
            raise ConfigError(
                f"base_from_laser: expected (x, y, yaw), got {base_from_laser!r}"
            ) from None
        if len(bfl_t) != 3 or not all(math.isfinite(v) for v in bfl_t):
            raise ConfigError(f"base_from_laser: expected three finite numbers, got {bfl_t!r}")
        bfl = (bfl_t[0], bfl_t[1], bfl_t[2])
        notes.append("base_from_laser given by the caller")

    if odom_rows:
        o = np.stack(odom_rows)
        odom_times = o[:, 3]
        odom_stream = np.column_stack([o[:, 0] * _CM, o[:, 1] * _CM, o[:, 2]])
    else:
        odom_times, odom_stream = np.zeros(0), np.zeros((0, 3))

    grid = None if map_path is None else read_wean_map(Path(map_path))
    return RecordedLog(
        ranges=ranges,
        times=times,
        odom_poses=robot,
        angle_min=-math.pi / 2.0,
        angle_increment=math.pi / WEAN_BEAMS,
        range_min=float(range_min),
        range_max=float(range_max),
        base_from_laser=bfl,
        map=grid,
        source=src,
        name=log_name(src) if name is None else name,
        odom_times=odom_times,
        odom_stream=odom_stream,
        notes=tuple(notes),
        meta={"lines": lines_of},
    )
