"""A recorded (real) log in memory: :class:`RecordedLog`, what the file readers return.

A :class:`RecordedLog` holds one laser's scans and the odometry at each scan, with the frames of
REP-105: ``odom_poses`` are ``odom_from_base``, ``true_poses`` ``map_from_base`` (NaN where the
log has no ground truth), the scan geometry is the laser's (``base_from_laser`` is its mounting
pose in ``base_link``). It has the attributes :func:`sievemcl.experiments.run_log` reads
(``map``, ``times``, ``odom_poses``, ``true_poses``, ``scan(i)``), as :class:`sievemcl.sim.SimLog`
does; the ranges are one (T, M) float32 array, so ``scan(i)`` builds a
:class:`sievemcl.LaserScan` from a row without parsing anything. A log whose scans have several
geometries (converted ROBOTLASER1 logs alternate 181 beams from −90° with 180 beams from
−89.75°, −89.5° and −89.25°) keeps them in ``scan_geometries``, and each scan carries its own.

Units are SI (m, rad, s) whatever the file's were; angles are wrapped to (−π, π].
"""

from __future__ import annotations

import dataclasses
import gzip
import math
import os
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from sievemcl import _core
from sievemcl.errors import LogError, ScanError
from sievemcl.files import input_file
from sievemcl.maps import OccupancyGrid
from sievemcl.se2 import angle_diff, between, mean_angle, wrap_angle

__all__ = ["RecordedLog", "ScanGeometry"]

_GZIP_MAGIC = b"\x1f\x8b"


class ScanGeometry(NamedTuple):
    """The geometry of a scan: beam ``k`` of ``beams`` along ``angle_min + k·angle_increment``
    [rad], readings in ``[range_min, range_max)`` [m]."""

    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    beams: int


def _empty_index() -> npt.NDArray[np.int64]:
    return np.zeros(0, dtype=np.int64)


def _empty_poses() -> npt.NDArray[np.float64]:
    return np.zeros((0, 3), dtype=np.float64)


def _empty_times() -> npt.NDArray[np.float64]:
    return np.zeros(0, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class RecordedLog:
    """One laser's scans with the odometry at each scan, as read from a log file.

    Per scan (T ≥ 1 rows, in time order):

    - ``ranges``: (T, M) float32 [m], the readings as recorded. NaN marks a reading the log
      flagged invalid (the core skips it), +inf or ``>= range_max`` a max-range reading.
    - ``times``: (T,) float64 [s], non-decreasing (see ``times_synthesized``).
    - ``odom_poses``: (T, 3) float64 ``odom_from_base`` [x m, y m, yaw rad] at each scan.
    - ``true_poses``: (T, 3) float64 ``map_from_base`` ground truth; rows of NaN where there is
      none. The default, an empty (0, 3) array, means "no ground truth at all" (all NaN).

    Scan geometry: ``angle_min`` [rad] (beam 0 in the laser frame), ``angle_increment`` [rad]
    (non-zero; positive is counter-clockwise), ``range_min`` and ``range_max`` [m]
    (``0 <= range_min < range_max``), ``base_from_laser`` (x m, y m, yaw rad). By default every
    scan has this geometry and M beams. A log of several geometries gives them in
    ``scan_geometries``, a tuple of :class:`ScanGeometry`, and ``geometry_index`` (T,), the
    geometry of each scan; a scan of ``beams < M`` readings holds them in the first ``beams``
    columns of its row, NaN after them. The scalar fields are then those of scan 0's geometry
    (``range_max`` the largest of all, what a ray caster must reach). ``scan(i)`` builds each scan
    with its own geometry.

    Other fields: ``map``, the localizer's map if the log comes with one (a
    :class:`sievemcl.OccupancyGrid`; a core grid is wrapped in one) or None; ``source``, the
    file it was read from; ``name``;
    ``odom_times`` (K,) [s] and ``odom_stream`` (K, 3) ``odom_from_base``, the odometry messages
    of the log apart from the scans (K may be 0; ``odom_times`` is NaN where the log has no
    time stamps); ``times_synthesized``, True when the log had no usable time stamps and
    ``times`` were made from the scan index; ``notes``, sentences saying how the reader
    interpreted the file; ``meta``, format-specific extras (documented by each reader).

    Arrays are stored as read-only copies, validated on construction: a bad shape or value
    raises :class:`sievemcl.LogError` naming the field.
    """

    ranges: npt.NDArray[np.float32]
    times: npt.NDArray[np.float64]
    odom_poses: npt.NDArray[np.float64]
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    base_from_laser: tuple[float, float, float] = (0.0, 0.0, 0.0)
    true_poses: npt.NDArray[np.float64] = field(default_factory=_empty_poses)
    map: OccupancyGrid | None = None
    source: str = "<memory>"
    name: str = ""
    odom_times: npt.NDArray[np.float64] = field(default_factory=_empty_times)
    odom_stream: npt.NDArray[np.float64] = field(default_factory=_empty_poses)
    times_synthesized: bool = False
    notes: tuple[str, ...] = ()
    meta: Mapping[str, Any] = field(default_factory=dict)
    scan_geometries: tuple[ScanGeometry, ...] = ()
    geometry_index: npt.NDArray[np.int64] = field(default_factory=_empty_index)

    def __post_init__(self) -> None:
        src = self.source

        def fail(name: str, why: str) -> LogError:
            return LogError(f"{src}: field `{name}`: {why}")

        def setattr_(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        try:
            ranges = np.array(self.ranges, dtype=np.float32)
        except (TypeError, ValueError) as exc:
            raise fail("ranges", f"expected a (T, M) array of numbers: {exc}") from None
        if ranges.ndim != 2 or ranges.shape[0] == 0 or ranges.shape[1] == 0:
            raise fail("ranges", f"expected shape (T, M) with T, M >= 1, got {ranges.shape}")
        t = ranges.shape[0]

        def array(
            name: str, value: Any, shape: tuple[int, ...], label: str
        ) -> npt.NDArray[np.float64]:
            try:
                a = np.array(value, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise fail(name, f"expected an array of numbers: {exc}") from None
            if a.shape != shape:
                raise fail(name, f"expected shape {label} = {shape}, got {a.shape}")
            return a

        times = array("times", self.times, (t,), "(T,)")
        if not np.isfinite(times).all():
            raise fail("times", f"must be finite; scan {_first(~np.isfinite(times))} is not")
        back = np.diff(times) < 0
        if back.any():
            i = _first(back) + 1
            raise fail(
                "times", f"must not decrease: scan {i} at {times[i]} s follows {times[i - 1]} s"
            )
        same = int(np.count_nonzero(np.diff(times) == 0))
        notes = tuple(str(n) for n in self.notes)
        if same:
            notes += (
                f"{same} scan(s) share their timestamp with the previous scan; kept (the "
                "localizer sees no motion between them)",
            )
        odom = array("odom_poses", self.odom_poses, (t, 3), "(T, 3)")
        if not np.isfinite(odom).all():
            raise fail("odom_poses", f"must be finite; row {_first(~np.isfinite(odom).all(1))}")
        odom[:, 2] = wrap_angle(odom[:, 2])

        try:
            truth = np.array(self.true_poses, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise fail("true_poses", f"expected an array of numbers: {exc}") from None
        if truth.shape == (0, 3):
            truth = np.full((t, 3), np.nan)
        else:
            truth = array("true_poses", truth, (t, 3), "(T, 3)")
            fin = np.isfinite(truth)
            nan = np.isnan(truth)
            mixed = ~(fin.all(1) | nan.all(1))
            if mixed.any():
                raise fail(
                    "true_poses",
                    f"each row must be all finite or all NaN; row {_first(mixed)} is "
                    f"{truth[_first(mixed)].tolist()}",
                )
            truth[:, 2] = wrap_angle(truth[:, 2])

        try:
            odom_times = np.array(self.odom_times, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise fail("odom_times", f"expected an array of numbers: {exc}") from None
        if odom_times.ndim != 1:
            raise fail("odom_times", f"expected shape (K,), got {odom_times.shape}")
        k = odom_times.shape[0]
        if np.isinf(odom_times).any():
            raise fail("odom_times", "must be finite or NaN (no time stamp)")
        odom_stream = array("odom_stream", self.odom_stream, (k, 3), "(K, 3)")
        if not np.isfinite(odom_stream).all():
            raise fail(
                "odom_stream", f"must be finite; row {_first(~np.isfinite(odom_stream).all(1))}"
            )
        odom_stream[:, 2] = wrap_angle(odom_stream[:, 2])

        geometry = {}
        for key in ("angle_min", "angle_increment", "range_min", "range_max"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
                raise fail(key, f"expected a number, got {v!r}")
            geometry[key] = float(v)
        b = self.base_from_laser
        try:
            bfl = tuple(float(v) for v in b)
        except (TypeError, ValueError):
            raise fail("base_from_laser", f"expected (x, y, yaw), got {b!r}") from None
        if len(bfl) != 3 or not all(math.isfinite(v) for v in bfl):
            raise fail("base_from_laser", f"expected three finite numbers (x, y, yaw), got {b!r}")
        geometries, index = self._geometries(ranges, fail)
        if geometries:
            g0 = geometries[int(index[0])]
            geometry.update(
                angle_min=g0.angle_min,
                angle_increment=g0.angle_increment,
                range_min=g0.range_min,
                range_max=max(g.range_max for g in geometries),
            )
        checks = geometries or (
            ScanGeometry(
                geometry["angle_min"],
                geometry["angle_increment"],
                geometry["range_min"],
                geometry["range_max"],
                ranges.shape[1],
            ),
        )
        for g in checks:
            try:
                _core.LaserScan(
                    ranges[0, : g.beams],
                    g.angle_min,
                    g.angle_increment,
                    g.range_min,
                    g.range_max,
                    base_from_laser=(bfl[0], bfl[1], bfl[2]),
                )
            except ScanError as exc:
                raise LogError(f"{src}: {exc}") from None
        grid = self.map
        if grid is not None and not isinstance(grid, _core.OccupancyGrid):
            raise fail("map", f"expected an OccupancyGrid or None, got {type(grid).__name__}")
        if grid is not None and not isinstance(grid, OccupancyGrid):
            grid = OccupancyGrid(grid.data, grid.resolution, grid.origin)  # with map_server I/O

        for name, a in (
            ("ranges", ranges),
            ("times", times),
            ("odom_poses", odom),
            ("true_poses", truth),
            ("odom_times", odom_times),
            ("odom_stream", odom_stream),
            ("geometry_index", index),
        ):
            a.setflags(write=False)
            setattr_(name, a)
        for key, v in geometry.items():
            setattr_(key, v)
        setattr_("base_from_laser", (bfl[0], bfl[1], float(wrap_angle(bfl[2]))))
        setattr_("map", grid)
        setattr_("source", str(self.source))
        setattr_("name", str(self.name))
        setattr_("times_synthesized", bool(self.times_synthesized))
        setattr_("notes", notes)
        setattr_("meta", dict(self.meta))
        setattr_("scan_geometries", geometries)

    def _geometries(
        self, ranges: npt.NDArray[np.float32], fail: Any
    ) -> tuple[tuple[ScanGeometry, ...], npt.NDArray[np.int64]]:
        """The validated ``scan_geometries`` and ``geometry_index``; ``()`` and an empty index
        for a log of one geometry."""
        given = tuple(self.scan_geometries)
        if not given:
            if np.asarray(self.geometry_index).size:
                raise fail("geometry_index", "given without scan_geometries")
            return (), _empty_index()
        t, m = ranges.shape
        geometries = []
        for j, g in enumerate(given):
            try:
                a_min, a_inc, r_min, r_max, beams = g
                g = ScanGeometry(float(a_min), float(a_inc), float(r_min), float(r_max), beams)
            except (TypeError, ValueError):
                raise fail(
                    "scan_geometries",
                    f"entry {j}: expected (angle_min, angle_increment, range_min, range_max, "
                    f"beams), got {g!r}",
                ) from None
            if isinstance(g.beams, bool) or not isinstance(g.beams, int | np.integer):
                raise fail("scan_geometries", f"entry {j}: beams must be an integer")
            if not 1 <= g.beams <= m:
                raise fail("scan_geometries", f"entry {j}: beams {g.beams} not in 1..{m} (M)")
            geometries.append(g._replace(beams=int(g.beams)))
        try:
            index = np.array(self.geometry_index, dtype=np.int64)
        except (TypeError, ValueError, OverflowError) as exc:
            raise fail("geometry_index", f"expected (T,) integers: {exc}") from None
        if index.shape != (t,):
            raise fail("geometry_index", f"expected shape (T,) = {(t,)}, got {index.shape}")
        bad = (index < 0) | (index >= len(geometries))
        if bad.any():
            raise fail(
                "geometry_index",
                f"scan {_first(bad)}: {index[_first(bad)]} is not an index of scan_geometries "
                f"(0..{len(geometries) - 1})",
            )
        if max(g.beams for g in geometries) != m:
            raise fail("scan_geometries", f"the most beams of any geometry must be M = {m}")
        counts = np.array([g.beams for g in geometries])[index]
        pad = np.arange(m)[None, :] >= counts[:, None]
        if not np.isnan(ranges[pad]).all():
            i = _first((pad & ~np.isnan(ranges)).any(axis=1))
            raise fail(
                "ranges", f"scan {i} has {counts[i]} beams: the columns after them must be NaN"
            )
        return tuple(geometries), index

    def __len__(self) -> int:
        return int(self.ranges.shape[0])

    @property
    def beams(self) -> int:
        """Beams per scan, M."""
        return int(self.ranges.shape[1])

    @property
    def angles(self) -> npt.NDArray[np.float64]:
        """Beam angles in the laser frame [rad], (M,): ``angle_min + k·angle_increment``
        (scan 0's geometry; :meth:`scan` gives each scan's own)."""
        k = np.arange(self.beams, dtype=np.float64)
        return np.asarray(self.angle_min + self.angle_increment * k, dtype=np.float64)

    @property
    def geometries(self) -> tuple[ScanGeometry, ...]:
        """Every geometry of the log's scans: ``scan_geometries``, or the one of the scalar
        fields."""
        if self.scan_geometries:
            return self.scan_geometries
        return (
            ScanGeometry(
                self.angle_min, self.angle_increment, self.range_min, self.range_max, self.beams
            ),
        )

    @property
    def has_truth(self) -> bool:
        """Whether any scan has a ground-truth pose."""
        return bool(np.isfinite(self.true_poses[:, 0]).any())

    def scan(self, i: int) -> _core.LaserScan:
        """Scan ``i`` as a :class:`sievemcl.LaserScan` with its own geometry (negative indices
        count from the end)."""
        if self.scan_geometries:
            g = self.scan_geometries[int(self.geometry_index[i])]
            return _core.LaserScan(
                self.ranges[i, : g.beams],
                g.angle_min,
                g.angle_increment,
                g.range_min,
                g.range_max,
                base_from_laser=self.base_from_laser,
            )
        return _core.LaserScan(
            self.ranges[i],
            self.angle_min,
            self.angle_increment,
            self.range_min,
            self.range_max,
            base_from_laser=self.base_from_laser,
        )

    def scans(self) -> Iterator[_core.LaserScan]:
        """Every scan as a :class:`sievemcl.LaserScan`, in time order."""
        for i in range(len(self)):
            yield self.scan(i)

    def subset(self, start: int = 0, stop: int | None = None, step: int = 1) -> RecordedLog:
        """The scans ``start:stop:step`` as a new log (same map, each scan its geometry).

        The odometry stream keeps the samples from the first kept scan's time to the last
        one's (all of it where its times are NaN). Raises :class:`sievemcl.LogError` if the
        selection is empty.
        """
        idx = np.arange(len(self))[start:stop:step]
        if idx.size == 0:
            raise LogError(f"{self.source}: subset({start}, {stop}, {step}) selects no scans")
        t0, t1 = self.times[idx].min(), self.times[idx].max()
        keep = np.isnan(self.odom_times) | ((self.odom_times >= t0) & (self.odom_times <= t1))
        return dataclasses.replace(
            self,
            ranges=self.ranges[idx],
            times=self.times[idx],
            odom_poses=self.odom_poses[idx],
            true_poses=self.true_poses[idx],
            odom_times=self.odom_times[keep],
            odom_stream=self.odom_stream[keep],
            geometry_index=self.geometry_index[idx] if self.scan_geometries else _empty_index(),
        )

    def with_map(self, grid: _core.OccupancyGrid | None) -> RecordedLog:
        """The same log with ``map`` set to ``grid``."""
        return dataclasses.replace(self, map=grid)  # type: ignore[arg-type]

    def __repr__(self) -> str:
        return (
            f"RecordedLog(name={self.name!r}, scans={len(self)}, beams={self.beams}, "
            f"map={'yes' if self.map is not None else 'no'}, source={self.source!r})"
        )


def stack_scans(
    ranges: Sequence[npt.NDArray[np.floating[Any]]],
    geometry_of: Sequence[int],
    geometries: Sequence[ScanGeometry],
) -> tuple[npt.NDArray[np.float32], tuple[ScanGeometry, ...], npt.NDArray[np.int64]]:
    """The readers' (T, M) ``ranges``, ``scan_geometries`` and ``geometry_index`` of scans of
    one or several geometries: scan ``i``'s readings ``ranges[i]`` have the geometry
    ``geometries[geometry_of[i]]``. One geometry gives the plain form (``()`` and an empty
    index, every row full); several pad the shorter rows with NaN."""
    if len(geometries) <= 1:
        return np.stack(ranges).astype(np.float32), (), _empty_index()
    m = max(g.beams for g in geometries)
    out = np.full((len(ranges), m), np.nan, dtype=np.float32)
    for i, r in enumerate(ranges):
        out[i, : len(r)] = r
    return out, tuple(geometries), np.asarray(geometry_of, dtype=np.int64)


def geometries_note(geometries: Sequence[ScanGeometry], index: npt.NDArray[np.int64]) -> str:
    """The readers' note on a log of several scan geometries: each one and its scan count."""
    counts = np.bincount(index, minlength=len(geometries))
    parts = [
        f"{g.beams} beams from {math.degrees(g.angle_min):.4g}° by "
        f"{math.degrees(g.angle_increment):.4g}° ({int(n)} scans)"
        for g, n in zip(geometries, counts, strict=True)
    ]
    return f"{len(geometries)} scan geometries, each scan keeps its own: " + "; ".join(parts)


def _first(mask: npt.NDArray[np.bool_]) -> int:
    return int(np.flatnonzero(mask)[0])


# --- helpers shared by the readers of this package ------------------------------------------


#: The longest line a text reader takes [bytes] (16 MiB: a ROBOTLASER1 line of a million
#: readings is 8 MB); a longer one is an error, so that a file without line ends (a gzip bomb
#: of zeros) is never held whole.
MAX_LINE_BYTES = 1 << 24
#: What the readers read at a time [bytes], after decompression.
_CHUNK = 1 << 20
#: The characters ``str.splitlines`` ends a line at, in Latin-1 (every reader splits so).
_BREAKS = "\n\r\v\f\x1c\x1d\x1e\x85"
_BOM = b"\xef\xbb\xbf"


class TextLines:
    """The lines of a text file, read as they are needed: plain, or gunzipped when it starts
    with the gzip magic bytes (whatever its name), so a reader that stops early (``first``
    scans) decompresses only that far.

    Iterating gives each line without its end, split as ``str.splitlines`` splits (``\n``,
    ``\r\n``, a lone ``\r``, ...), decoded as Latin-1 (every byte is a character, so no
    decoding error; the formats read here are ASCII numbers plus host names). A UTF-8
    byte-order mark at the start is dropped (:attr:`bom` says so). Raises ``error`` naming the
    file when it is not a regular file (:func:`sievemcl.files.input_file`), cannot be read, is
    a truncated or corrupt gzip stream (when the reading gets there), or has a line longer than
    :data:`MAX_LINE_BYTES`.
    """

    def __init__(
        self, path: str | os.PathLike[str], error: type[Exception] = LogError, what: str = "log"
    ) -> None:
        self.path = Path(path)
        self.error = error
        #: Whether the text started with a UTF-8 byte-order mark (dropped).
        self.bom = False
        input_file(self.path, error, what)

    def _chunks(self) -> Iterator[bytes]:
        p, error = self.path, self.error
        try:
            raw = open(p, "rb")  # noqa: SIM115 - closed below
        except FileNotFoundError:
            raise error(f"{p}: file not found") from None
        except OSError as exc:
            raise error(f"{p}: cannot read: {exc.strerror or exc}") from None
        with raw:
            head = raw.read(2)
            raw.seek(0)
            stream: Any = gzip.GzipFile(fileobj=raw, mode="rb") if head == _GZIP_MAGIC else raw
            first = True
            while True:
                try:
                    chunk = stream.read(_CHUNK)
                except (EOFError, zlib.error, gzip.BadGzipFile) as exc:
                    raise error(
                        f"{p}: cannot decompress the gzip stream (truncated?): {exc}"
                    ) from None
                except OSError as exc:
                    raise error(f"{p}: cannot read: {exc.strerror or exc}") from None
                if first:
                    first = False
                    if chunk.startswith(_BOM):
                        self.bom = True
                        chunk = chunk[len(_BOM) :]
                if not chunk:
                    return
                yield chunk

    def __iter__(self) -> Iterator[str]:
        rest = ""
        lineno = 0
        for chunk in self._chunks():
            parts = (rest + chunk.decode("latin-1")).splitlines(keepends=True)
            # The last part goes on with the next chunk unless it ended, and a "\r" may be
            # the first half of "\r\n".
            last = parts[-1]
            rest = parts.pop() if last[-1] not in _BREAKS or last[-1] == "\r" else ""
            if len(rest) > MAX_LINE_BYTES:
                raise self.error(
                    f"{self.path}: line {lineno + len(parts) + 1}: longer than "
                    f"{MAX_LINE_BYTES} bytes (not a text log?)"
                )
            for part in parts:
                lineno += 1
                yield part[:-2] if part.endswith("\r\n") else part[:-1]
        if rest:
            yield rest.rstrip(_BREAKS) if rest[-1] == "\r" else rest


def read_text_lines(path: str | os.PathLike[str], error: type[Exception] = LogError) -> list[str]:
    """Every line of a text file (:class:`TextLines`, read whole)."""
    return list(TextLines(path, error))


def check_first(first: int | None, src: str) -> None:
    """``first``, the number of scans a reader stops after: None (all) or an integer >= 1."""
    if first is None:
        return
    if isinstance(first, bool) or not isinstance(first, int | np.integer) or first < 1:
        raise LogError(f"{src}: first: expected None or a number of scans >= 1, got {first!r}")


def log_name(path: str | os.PathLike[str]) -> str:
    """A log's default name: the file name without ``.gz`` and its format suffix."""
    name = Path(path).name
    if name.endswith(".gz"):
        name = name[:-3]
    stem = Path(name).stem
    return stem or name


def parse_floats(
    tokens: Sequence[str], names: Sequence[str] | str, where: str
) -> npt.NDArray[np.float64]:
    """``tokens`` as float64; a non-number raises :class:`sievemcl.LogError` naming its field.

    ``names``: one field name per token, or a prefix (``"range"`` names token k
    ``range[k]``). ``where``: the ``"<file>: line <n>"`` prefix of the message.
    """
    try:
        return np.array(tokens, dtype=np.float64)
    except ValueError:
        pass
    for k, tok in enumerate(tokens):
        try:
            float(tok)
        except ValueError:
            name = f"{names}[{k}]" if isinstance(names, str) else names[k]
            raise LogError(f"{where}: field `{name}`: expected a number, got {tok!r}") from None
    raise LogError(f"{where}: expected numbers")  # pragma: no cover - float() and numpy agree


def finite_float(text: str) -> float | None:
    """``text`` as a finite number; None if it is none (not a number, NaN or infinite)."""
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def check_finite(values: npt.NDArray[np.float64], names: Sequence[str], where: str) -> None:
    """Raises :class:`sievemcl.LogError` naming the first non-finite value's field."""
    bad = ~np.isfinite(values)
    if bad.any():
        k = _first(bad)
        raise LogError(f"{where}: field `{names[k]}`: expected a finite number, got {values[k]}")


def check_ranges(ranges: npt.NDArray[np.float64], where: str, name: str = "range") -> None:
    """Range readings may be NaN (invalid) or +inf (no return), never negative or −inf."""
    bad = ranges < 0  # False for NaN
    if bad.any():
        k = _first(bad)
        raise LogError(f"{where}: field `{name}[{k}]`: a range cannot be negative, got {ranges[k]}")


def check_not_decreasing(
    times: npt.NDArray[np.float64],
    lines: npt.NDArray[np.int64],
    where: str,
    field: str,
    record: str,
) -> None:
    """Raises :class:`sievemcl.LogError` at the first of ``times`` (one per laser line of a text
    log) earlier than the one before it. ``lines``: each time's file line; ``where``: the file;
    ``field``: the time stamp's field; ``record``: the kind of line (``FLASER``, ``L``)."""
    back = np.flatnonzero(np.diff(times) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise LogError(
            f"{where}: line {lines[i]}: field `{field}`: {times[i]} is earlier than the previous "
            f"{record} line's {times[i - 1]} (line {lines[i - 1]})"
        )


#: How far ``robot⁻¹ ∘ laser`` may vary over a log and still be one mounting pose [m], [rad].
MOUNTING_TOL_M, MOUNTING_TOL_RAD = 1e-3, 1e-3


def mounting_pose(
    robot: npt.NDArray[np.float64],
    laser: npt.NDArray[np.float64],
    lines: npt.NDArray[np.int64] | Sequence[int],
    where: str,
    field: str,
) -> tuple[float, float, float]:
    """The constant ``base_from_laser`` of a log that records, per scan, the robot's and the
    laser's poses ((N, 3) each, in one frame): the median of ``robot⁻¹ ∘ laser`` (the circular
    mean for its yaw).

    Raises :class:`sievemcl.LogError` (``where``: the file; ``lines``: each row's file line;
    ``field``: the laser pose's first field) naming the row that strays furthest when any row
    differs by more than :data:`MOUNTING_TOL_M` / :data:`MOUNTING_TOL_RAD`.
    """
    offsets = between(robot, laser)
    bfl = np.median(offsets, axis=0)
    bfl[2] = float(mean_angle(offsets[:, 2]))
    dev = np.hypot(offsets[:, 0] - bfl[0], offsets[:, 1] - bfl[1])
    dyaw = np.abs(angle_diff(offsets[:, 2], bfl[2]))
    worst = int(np.argmax(np.maximum(dev / MOUNTING_TOL_M, dyaw / MOUNTING_TOL_RAD)))
    if dev[worst] > MOUNTING_TOL_M or dyaw[worst] > MOUNTING_TOL_RAD:
        raise LogError(
            f"{where}: line {lines[worst]}: field `{field}`: the laser pose seen from the robot "
            f"pose is {offsets[worst].round(4).tolist()} [m, m, rad] here but "
            f"{bfl.round(4).tolist()} typically (a corrected log?); pass "
            "base_from_laser=(x, y, yaw)"
        )
    return (float(bfl[0]), float(bfl[1]), float(bfl[2]))
