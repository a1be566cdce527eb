"""The fuzz targets of issue 15, shared by the property tests (``tests/test_fuzz.py``, hypothesis)
and the long coverage-guided run (``make fuzz``, ``fuzz/run.py``, atheris).

Each :class:`Target` turns bytes into one call of a public entry point and checks **the
property**: the call returns a valid result or raises a :class:`sievemcl.SievemclError` (whose
message, for a file reader, names the file); never another exception, a crash or a hang; and a
result that the localizer can use gives a finite estimate when it is used.

- File targets (``carmen``, ``wean_log``, ``wean_map``, ``read_log``, ``map_yaml``, ``map_pgm``,
  ``map_png``, ``bag``, ``bag2``, ``tum``, ``params``, ``world``): the bytes are a whole file,
  written to a temporary path and read by the reader (``bag2``: a ROS 2 bag folder's
  ``metadata.yaml`` and storage file in one input, :data:`BAG2_SPLIT` between them). Their
  seeds are the real files of the shared data (``../shared/data``), trimmed where a whole file
  would make one example slow (the first lines of a log, a corner of the Wean map, the first
  messages of a bag, of a reference trajectory; see each seed function), and converted where
  the shared data has no file of that format (a PNG of a shared PGM, a ROS 2 bag of a ROS 1
  bag's messages, a TUM trajectory of the CARMEN log's poses; the parameter files are the test
  suite's own, ``tests/data/config``).
- Issue 28's cases (``Target.cases``): inputs made here from what issue 28 found broken (a
  byte-order mark, a gzip stream corrupt after its first records, a key given twice, another
  nav2 node's parameters, a key without a value, a map image at ``/dev/zero`` or a directory,
  scan angles that disagree with ``angle_max``, a NaN scan geometry, a hole in the odometry,
  times that go back or reach 1e300 s), each with whether its reader must refuse it; they join
  the seeds in the corpus (:func:`seeds_of`) of the suite's tests and of ``make fuzz``.
- Structured targets (``config``, ``laser_scan``, ``localizer``): the bytes are decoded by
  :class:`Draw` into arguments (numbers biased to extremes: NaN, ±inf, ±1e308, subnormals, 0).

:func:`mutate` applies a few mutations, chosen by a :class:`Draw`, to a seed: truncation, byte
flips, deleted and inserted bytes, and for text formats deleted, duplicated and swapped lines,
deleted fields and fields replaced by extreme numbers or other record names. The hypothesis tests
mutate seeds with it; atheris mutates the seeds with libFuzzer's own mutator (coverage-guided)
and feeds the bytes to ``Target.run`` directly.

Every call into the package runs under :func:`deadline`: a Python-level hang raises
:class:`Hang` (a ``BaseException``, so that no ``except Exception`` in a reader can swallow it),
and a hang inside native code is ended by ``faulthandler`` (traceback, exit) rather than
blocking the suite.
"""

from __future__ import annotations

import faulthandler
import gzip
import io
import math
import os
import signal
import struct
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import sievemcl
from sievemcl import SievemclError

REPO = Path(__file__).resolve().parents[1]

# --- the guard ----------------------------------------------------------------------------------


class Hang(BaseException):  # noqa: N818 - it is what it says
    """A call into sievemcl did not return within its deadline."""


@contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Raises :class:`Hang` in the calling (main) thread after ``seconds`` of wall time; dumps
    every thread's traceback and exits the process after ``4·seconds + 10`` s (a hang in native
    code, where no Python signal handler can run)."""
    if seconds <= 0:
        yield
        return

    def on_alarm(signum: int, frame: Any) -> None:
        raise Hang(f"no answer within {seconds:g} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    faulthandler.dump_traceback_later(4 * seconds + 10, exit=True)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        faulthandler.cancel_dump_traceback_later()


#: Wall-time limit of one call [s]: about 20 times the slowest seed's time here (the Wean map
#: corner with a localizer run, ~0.1 s), so that only a hang trips it on a loaded machine.
CALL_DEADLINE_S = float(os.environ.get("SIEVEMCL_FUZZ_DEADLINE", "20"))


# --- decoding bytes -----------------------------------------------------------------------------

#: Floats a fuzzer should try: the edges of f64 and of the formats' own limits.
SPECIAL_FLOATS: tuple[float, ...] = (
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1.7976931348623157e308,
    5e-324,
    -5e-324,
    1e-300,
    1e300,
    1e-20,
    1e20,
    1e9,
    -1e9,
    1e6,
    3.4028234663852886e38,
    3.5e38,
    2.0**31,
    2.0**53,
    math.pi,
    -math.pi,
    2 * math.pi,
    1e-3,
    100.0,
)


class Draw:
    """Decodes a fuzzer's bytes into choices; reading past the end gives zeros (so every input
    decodes, and a shorter input means simpler choices)."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def take(self, n: int) -> bytes:
        b = self.data[self.pos : self.pos + n]
        self.pos += n
        return b + bytes(n - len(b))

    def int(self, lo: int, hi: int) -> int:
        """A whole number in [lo, hi]."""
        span = hi - lo + 1
        width = 1 if span <= 256 else 4 if span <= 2**32 else 8
        return lo + int.from_bytes(self.take(width), "little") % span

    def bool(self) -> bool:
        return self.int(0, 1) == 1

    def choice(self, seq: Any) -> Any:
        return seq[self.int(0, len(seq) - 1)]

    def float(self) -> float:
        """A special value half the time, else any f64 bit pattern or a moderate number."""
        k = self.int(0, 255)
        if k < 128:
            return SPECIAL_FLOATS[k % len(SPECIAL_FLOATS)]
        if k < 192:
            return float(struct.unpack("<d", self.take(8))[0])
        return self.moderate(-10.0, 10.0)

    def moderate(self, lo: float, hi: float) -> float:
        """A number in [lo, hi]."""
        return lo + (hi - lo) * self.int(0, 2**32 - 1) / (2**32 - 1)

    def floats(self, n: int) -> list[float]:
        return [self.float() for _ in range(n)]


# --- mutating files -----------------------------------------------------------------------------

EXTREME_TOKENS: tuple[bytes, ...] = (
    b"0",
    b"-0",
    b"-1",
    b"1",
    b"1e308",
    b"-1e308",
    b"1e-320",
    b"1e999",
    b"-1e999",
    b"nan",
    b"NaN",
    b"inf",
    b"-inf",
    b"99999999999999999999",
    b"-99999999999999999999",
    b"4294967296",
    b"2147483648",
    b"18446744073709551616",
    b"1" + b"0" * 400,
    b"100000",
    b"1000000",
    b"1000000000",
    b"3.5e38",
    b"0x10",
    b"1_000",
    b"1e3",
    b"5e-2",
    b".",
    b"-",
    b"",
    b"\xff\xfe",
    b"FLASER",
    b"RLASER",
    b"ROBOTLASER1",
    b"ODOM",
    b"PARAM",
    b"L",
    b"O",
    b"[",
    b"]",
    b"{",
    b":",
    b"#",
    b"~",
    b"null",
    b"true",
    b"!!binary",
    b"&a",
    b"*a",
    # issue 28's cases: a byte-order mark, paths that are no regular files, nav2's layout
    b"\xef\xbb\xbf",
    b"/dev/zero",
    b"/dev/stdout",
    b".",
    b"/**",
    b"ros__parameters",
    b"bt_navigator",
    b"amcl",
    b"resolution",
    b"max_particles",
)


def mutate(seed: bytes, d: Draw, *, text: bool) -> bytes:
    """``seed`` with one to four mutations chosen by ``d`` (see the module docstring)."""
    b = bytes(seed)
    for _ in range(d.int(1, 4)):
        b = _mutate_once(b, d, text)
    return b


def _mutate_once(b: bytes, d: Draw, text: bool) -> bytes:
    n = len(b)
    op = d.int(0, 10 if text else 5)
    if op == 0:  # truncate
        return b[: d.int(0, n)]
    if op == 1:  # flip a byte anywhere
        if not n:
            return b
        i = d.int(0, n - 1)
        return b[:i] + bytes([b[i] ^ d.int(1, 255)]) + b[i + 1 :]
    if op == 2:  # flip a byte in the header (where sizes and formats live)
        if not n:
            return b
        i = d.int(0, min(n, 96) - 1)
        return b[:i] + bytes([b[i] ^ d.int(1, 255)]) + b[i + 1 :]
    if op == 3:  # delete a run of bytes
        i = d.int(0, n)
        return b[:i] + b[i + d.int(1, 64) :]
    if op == 4:  # insert bytes
        i = d.int(0, n)
        return b[:i] + d.take(d.int(1, 16)) + b[i:]
    if op == 5:  # overwrite 4 or 8 bytes with an extreme integer (a length or count field)
        i = d.int(0, max(n - 8, 0))
        v = d.choice((0, 1, 0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, 2**32 - 2, 1 << 24))
        return b[:i] + struct.pack("<I", v) + b[i + 4 :]
    lines = b.split(b"\n")
    k = d.int(0, len(lines) - 1)
    if op == 6:  # delete a line
        return b"\n".join(lines[:k] + lines[k + 1 :])
    if op == 7:  # duplicate a line
        return b"\n".join(lines[: k + 1] + lines[k:])
    if op == 8:  # swap two lines
        j = d.int(0, len(lines) - 1)
        lines[k], lines[j] = lines[j], lines[k]
        return b"\n".join(lines)
    tok = lines[k].split(b" ")
    t = d.int(0, len(tok) - 1)
    if op == 9:  # delete a field
        del tok[t]
    else:  # replace a field by an extreme number, a record name or YAML syntax
        tok[t] = d.choice(EXTREME_TOKENS)
    lines[k] = b" ".join(tok)
    return b"\n".join(lines)


# --- checking results ---------------------------------------------------------------------------


def small_grid() -> sievemcl.OccupancyGrid:
    """A 4 m × 3 m room at 0.1 m with a box: the map the log targets localize on."""
    data = np.zeros((30, 40), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[10:16, 12:20] = 100
    return sievemcl.OccupancyGrid(data, 0.1)


def fixed_scan() -> sievemcl.LaserScan:
    return sievemcl.LaserScan(np.linspace(0.5, 2.5, 31), -1.5, 0.1, 0.05, 5.0)


def small_config(**kw: Any) -> sievemcl.Config:
    """Few particles, one thread, every scan an update."""
    base = dict(max_particles=100, min_particles=50, seed=1, threads=1)
    base.update(update_min_d=0.0, update_min_a=0.0)
    base.update(kw)
    return sievemcl.Config(**base)


def check_estimate(est: Any) -> None:
    pose, cov = np.asarray(est.pose), np.asarray(est.covariance)
    assert np.isfinite(pose).all(), f"non-finite pose {pose}"
    assert np.isfinite(cov).all(), f"non-finite covariance {cov}"
    assert -math.pi - 1e-9 <= pose[2] <= math.pi + 1e-9, f"yaw {pose[2]} not wrapped"


#: The outcome of every guarded call since the last :func:`reset_outcomes`: None (a result) or
#: the SievemclError; the seed tests read it to check that the readers accept their seeds.
OUTCOMES: list[SievemclError | None] = []


def reset_outcomes() -> None:
    OUTCOMES.clear()


def guarded(fn: Callable[[], Any], seconds: float = CALL_DEADLINE_S) -> tuple[Any, Any]:
    """``(result, None)`` or ``(None, error)`` for a :class:`SievemclError`; any other exception
    propagates (the property is broken)."""
    with deadline(seconds), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            result = fn()
        except SievemclError as exc:
            assert str(exc).strip(), f"{type(exc).__name__} with an empty message"
            if len(OUTCOMES) < 1000:
                OUTCOMES.append(exc)
            return None, exc
    if len(OUTCOMES) < 1000:
        OUTCOMES.append(None)
    return result, None


#: The particles of :func:`localize_on`'s global start, at most.
GLOBAL_PARTICLES = 2000


def localize_on(grid: sievemcl.OccupancyGrid, steps: list[tuple[Any, Any]], **cfg: Any) -> None:
    """A fresh localizer on ``grid``, globally initialised, updated with ``(odom, scan)`` steps:
    every update returns a finite estimate or raises a SievemclError (after which the filter
    still answers with a finite estimate).

    The global start takes at most :data:`GLOBAL_PARTICLES` particles: by default it takes 200
    per m² of free space, up to 500 000 (20 000 on the shared maps), which costs 0.4 s on a
    map of 5 m cells (a mutation of issue 28's duplicate ``resolution``; 36 s before the
    estimator summed only the clusters each chunk holds): too slow for a fuzz example."""
    loc, err = guarded(
        lambda: sievemcl.Localizer(
            grid, small_config(**{"global_max_particles": GLOBAL_PARTICLES, **cfg})
        )
    )
    if err is not None:
        return
    _, err = guarded(loc.init_global)
    if err is not None:
        return
    for odom, scan in steps:
        est, err = guarded(lambda o=odom, s=scan: loc.update(o, s))
        check_estimate(est if err is None else loc.estimate)


def check_log(log: Any, path: Path) -> None:
    """A log a reader returned: consistent arrays, every scan buildable, a finite estimate."""
    t = len(log)
    assert t >= 1
    assert log.ranges.shape == (t, log.beams)
    assert np.isfinite(log.times).all() and (np.diff(log.times) >= 0).all()
    assert np.isfinite(log.odom_poses).all()
    scans = [log.scan(i) for i in range(t)]
    if log.map is not None:
        check_grid(log.map, path, localize=False)
    steps = [(log.odom_poses[i], scans[i]) for i in range(min(t, 3))]
    localize_on(small_grid(), steps)


def check_grid(grid: Any, path: Path, *, localize: bool = True) -> None:
    """A grid a reader returned: sane geometry, and a finite estimate from a localizer on it."""
    assert grid.width >= 1 and grid.height >= 1
    assert math.isfinite(grid.resolution) and grid.resolution > 0
    assert all(math.isfinite(v) for v in grid.origin)
    data = np.asarray(grid.data)
    assert data.shape == (grid.height, grid.width)
    assert ((data >= -1) & (data <= 100)).all()
    if localize:
        x, y, _ = grid.origin
        scan = fixed_scan()
        steps = [((0.0, 0.0, 0.0), scan), ((0.1, 0.0, 0.05), scan)]
        localize_on(grid, steps)


# --- the targets --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Target:
    """One fuzz target: ``run(data)`` checks the property for one input (raises on a break);
    ``seeds(shared)`` the seed inputs made from the shared data folder; ``text``: whether
    :func:`mutate` may use the line and field mutations; ``suffix`` of the temporary file."""

    name: str
    run_file: Callable[[Path], None] | None
    run_bytes: Callable[[bytes], None] | None
    seeds: Callable[[Path], list[bytes]]
    text: bool = True
    suffix: str = ""
    gzip_seeds: bool = False
    #: Issue 28's cases for this reader, ``[(input, refused)]``: whether the reader must refuse
    #: it (a SievemclError) or read it. Part of the corpus (:func:`seeds_of`) beside the seeds.
    cases: Callable[[], list[tuple[bytes, bool]]] | None = None

    def run(self, data: bytes) -> None:
        """Checks the property for ``data`` (a whole file for file targets)."""
        if self.run_bytes is not None:
            self.run_bytes(data)
            return
        assert self.run_file is not None
        with tempfile.TemporaryDirectory(prefix="sievemcl-fuzz-") as tmp:
            path = Path(tmp) / f"input{self.suffix}"
            path.write_bytes(data)
            self.run_file(path)


def _file_error_names_file(err: SievemclError | None, path: Path) -> None:
    if err is not None:
        assert path.name in str(err), f"error does not name the file: {err}"


def _read_checked(
    read: Callable[[Path], Any], path: Path, check: Callable[[Any, Path], None]
) -> Any:
    """``read(path)`` under :func:`guarded`: an error must name the file, a result must pass
    ``check``. Returns the result, None after an error."""
    out, err = guarded(lambda: read(path))
    _file_error_names_file(err, path)
    if out is not None:
        check(out, path)
    return out


def _run_carmen(path: Path) -> None:
    _read_checked(sievemcl.io.read_carmen, path, check_log)


def _run_wean_log(path: Path) -> None:
    _read_checked(sievemcl.io.read_wean_log, path, check_log)


def _run_wean_map(path: Path) -> None:
    _read_checked(sievemcl.io.read_wean_map, path, check_grid)


def _run_read_log(path: Path) -> None:
    log = _read_checked(sievemcl.io.read_log, path, check_log)
    # Streamed: the first 3 scans, read no further (issue 28). When both reads give the same
    # laser's scans, the first ones are the whole read's first ones.
    part, err = guarded(lambda: sievemcl.io.read_log(path, first=3))
    _file_error_names_file(err, path)
    if part is not None:
        assert 1 <= len(part) <= 3
        same = log is not None and part.meta.get("laser_message") == log.meta.get("laser_message")
        if same:
            n = len(part)
            np.testing.assert_array_equal(part.times, log.times[:n])
            np.testing.assert_array_equal(part.ranges, log.ranges[:n])


def _map_pair(path: Path, image: bytes, ext: str) -> tuple[Path, Path]:
    """Writes a map YAML (tb3_sandbox's keys) and its image beside ``path``; returns both
    paths."""
    folder = path.parent
    yaml_path = folder / "map.yaml"
    img_path = folder / f"map.{ext}"
    yaml_path.write_text(
        f"image: map.{ext}\nresolution: 0.05\norigin: [-10.0, -10.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    img_path.write_bytes(image)
    return yaml_path, img_path


def _run_map(yaml_path: Path, blame: Path) -> None:
    grid, err = guarded(lambda: sievemcl.OccupancyGrid.from_yaml(yaml_path))
    if err is not None:
        msg = str(err)
        assert yaml_path.name in msg or blame.name in msg, f"error names no file: {msg}"
    if grid is not None:
        check_grid(grid, yaml_path)


def _run_map_yaml(path: Path) -> None:
    image = _SEED_CACHE.get("tb3_pgm")
    if image is None:
        image = (_shared_root() / "maps/tb3_sandbox.pgm").read_bytes()
        _SEED_CACHE["tb3_pgm"] = image
    yaml_path = path.parent / "map.yaml"
    yaml_path.write_bytes(path.read_bytes())
    (path.parent / "tb3_sandbox.pgm").write_bytes(image)
    _run_map(yaml_path, yaml_path)


def _run_map_pgm(path: Path) -> None:
    _run_map(*_map_pair(path, path.read_bytes(), "pgm"))


def _run_map_png(path: Path) -> None:
    _run_map(*_map_pair(path, path.read_bytes(), "png"))


def _run_bag(path: Path) -> None:
    _read_checked(sievemcl.io.read_bag, path, check_bag_log)


def _run_tum(path: Path) -> None:
    res, err = guarded(lambda: sievemcl.io.read_tum(path))
    _file_error_names_file(err, path)
    if res is not None:
        times, poses = res
        assert times.shape[0] == poses.shape[0] and poses.shape[1:] == (3,)
        assert np.isfinite(times).all() and (np.diff(times) >= 0).all()
        assert np.isfinite(poses).all()
        assert (np.abs(poses[:, 2]) <= math.pi + 1e-12).all()
        # What `sievemcl eval` does with it: against itself, and against itself shifted.
        if len(times):
            from sievemcl.evaluation import evaluate

            shifted = poses + np.array([0.1, -0.2, 0.05])
            for align in (False, True):
                ev, _ = guarded(lambda a=align: evaluate(times, poses, times, shifted, align=a))
                if ev is not None:
                    assert (
                        np.isfinite(ev.ape_trans).all()
                        or not np.isfinite(poses).all()
                        or (np.abs(poses[:, :2]).max() > 1e150)
                    )


def _run_world(path: Path) -> None:
    world, err = guarded(lambda: sievemcl.sim.load_world(path))
    _file_error_names_file(err, path)
    if world is not None:
        log, err = guarded(lambda: sievemcl.sim.simulate(world, "static", duration=0.2, seed=1))
        if log is not None:
            check_log_arrays(log)


def check_log_arrays(log: Any) -> None:
    """A simulated log: finite arrays of consistent shapes."""
    assert np.isfinite(log.times).all() and np.isfinite(log.true_poses).all()
    assert np.isfinite(log.odom_poses).all() and log.ranges.shape[0] == len(log.times)


def _run_params(path: Path) -> None:
    cfg, err = guarded(lambda: sievemcl.Config.from_yaml(path))
    _file_error_names_file(err, path)
    if cfg is not None:
        _use_config(cfg)


def _use_config(cfg: sievemcl.Config) -> None:
    """A valid configuration: a localizer with it gives finite estimates (skipped above 20 000
    particles, which would make one example take seconds, not milliseconds)."""
    d = cfg.to_dict()
    assert sievemcl.Config(**d) == cfg
    if cfg.max_particles > 20_000:
        return
    d.update(threads=1)
    grid = small_grid()
    loc, err = guarded(lambda: sievemcl.Localizer(grid, sievemcl.Config(**d)))
    if err is not None:
        return
    _, err = guarded(loc.init_global)
    if err is not None:
        return
    scan = fixed_scan()
    for odom in ((0.0, 0.0, 0.0), (0.3, 0.0, 0.25), (0.6, 0.1, 0.5)):
        est, err = guarded(lambda o=odom: loc.update(o, scan))
        check_estimate(est if err is None else loc.estimate)


# Structured targets --------------------------------------------------------------------------

_KEY_VALUES: dict[str, tuple[Any, ...]] = {
    "laser_model_type": ("beam", "likelihood_field", "likelihood_field_prob", "x"),
    "robot_model_type": ("diff", "diff-corrected", "omni", "omni-corrected", "stationary"),
    "beam_selection": ("all", "stride", "stride_ceil", "sieve", "stride_sieve", "sieve_cap"),
    "combine": ("auto", "product", "amcl"),
    "raycast_method": ("exact", "bresenham", "raymarch", "lut"),
}


def _config_kwargs(d: Draw) -> dict[str, Any]:
    keys = sorted(sievemcl.Config().to_dict())
    kw: dict[str, Any] = {}
    for _ in range(d.int(0, 6)):
        key = d.choice(keys)
        kind = d.int(0, 5)
        if key in _KEY_VALUES and kind < 4:
            kw[key] = d.choice(_KEY_VALUES[key])
        elif kind == 0:
            kw[key] = d.int(-(2**65), 2**65)
        elif kind == 1:
            kw[key] = d.choice((True, False, None, "", "1e3", "abc", [1], {"a": 1}))
        else:
            kw[key] = d.float()
    return kw


def _run_config(data: bytes) -> None:
    d = Draw(data)
    kw = _config_kwargs(d)
    if d.bool():  # a small filter, so that a valid result can be run
        kw.setdefault("max_particles", d.int(1, 300))
        kw.setdefault(
            "min_particles",
            d.int(1, kw["max_particles"])
            if isinstance(kw["max_particles"], int) and kw["max_particles"] >= 1
            else 1,
        )
    cfg, _ = guarded(lambda: sievemcl.Config(**kw))
    if cfg is not None:
        _use_config(cfg)


def _draw_scan(d: Draw) -> tuple[Any, Any]:
    n = d.int(1, 40)
    mode = d.int(0, 3)
    if mode == 0:
        ranges = np.array(d.floats(n))
    else:
        ranges = np.array([d.moderate(0.0, 6.0) for _ in range(n)])
        for _ in range(d.int(0, 3)):
            ranges[d.int(0, n - 1)] = d.float()
    geo = [d.float() if d.int(0, 3) == 0 else v for v in (-1.5, 0.1, 0.05, 5.0)]
    bfl = tuple(d.float() if d.int(0, 5) == 0 else 0.0 for _ in range(3))
    return ranges.astype(d.choice((np.float64, np.float32))), (*geo, bfl)


def _run_laser_scan(data: bytes) -> None:
    d = Draw(data)
    ranges, (a0, inc, rmin, rmax, bfl) = _draw_scan(d)
    scan, _ = guarded(lambda: sievemcl.LaserScan(ranges, a0, inc, rmin, rmax, base_from_laser=bfl))
    if scan is None:
        return
    assert len(scan) == len(ranges)
    localize_on(small_grid(), [((0.0, 0.0, 0.0), scan), ((0.05, 0.0, 0.05), scan)])


def _draw_grid(d: Draw) -> Any:
    h, w = d.int(1, 24), d.int(1, 24)
    cells = np.array([d.choice((0, 0, 0, 100, -1, 50)) for _ in range(h * w)], dtype=np.int8)
    res = d.choice((0.05, 0.1, 1.0)) if d.int(0, 3) else d.float()
    origin = tuple(d.float() if d.int(0, 5) == 0 else 0.0 for _ in range(3))
    return guarded(lambda: sievemcl.OccupancyGrid(cells.reshape(h, w), res, origin))[0]


def _run_localizer(data: bytes) -> None:
    d = Draw(data)
    grid = _draw_grid(d) if d.bool() else small_grid()
    if grid is None:
        return
    kw = {k: d.choice(v) for k, v in _KEY_VALUES.items() if k != "laser_model_type" or d.bool()}
    kw["laser_model_type"] = d.choice(_KEY_VALUES["laser_model_type"][:3])
    kw.update(_config_kwargs(d) if d.int(0, 3) == 0 else {})
    kw.setdefault("max_particles", d.int(10, 200))
    try:
        cfg = small_config(**kw)
    except SievemclError:
        return
    loc, err = guarded(lambda: sievemcl.Localizer(grid, cfg))
    if err is not None:
        return
    if d.bool():
        pose = (d.moderate(0, 4) if d.int(0, 3) else d.float(), d.moderate(0, 3), d.float())
        cov = np.diag([abs(d.float()) if d.int(0, 3) == 0 else 0.01 for _ in range(3)])
        _, err = guarded(lambda: loc.init_pose(pose, cov))
        if err is not None:
            _, err = guarded(loc.init_global)
    else:
        _, err = guarded(loc.init_global)
    if err is not None:
        return
    odom = np.zeros(3)
    for _ in range(d.int(1, 6)):
        step = d.int(0, 4)
        if step == 0:
            odom = np.array(d.floats(3))
        else:
            odom = odom + np.array(
                [d.moderate(-0.5, 0.5), d.moderate(-0.5, 0.5), d.moderate(-1, 1)]
            )
        ranges, (a0, inc, rmin, rmax, bfl) = _draw_scan(d)
        scan, err = guarded(
            lambda r=ranges, g=(a0, inc, rmin, rmax, bfl): sievemcl.LaserScan(
                r, g[0], g[1], g[2], g[3], base_from_laser=g[4]
            )
        )
        if scan is None:
            scan = fixed_scan()
        if d.int(0, 7) == 0:
            guarded(loc.force_update)
        est, err = guarded(lambda o=odom, s=scan: loc.update(o, s))
        check_estimate(est if err is None else loc.estimate)
        p = np.asarray(loc.particles)
        assert p.shape == (loc.n_particles, 3) and np.isfinite(p).all()
        w_ = np.asarray(loc.weights)
        assert np.isfinite(w_).all() and (w_ >= 0).all()


# --- seeds --------------------------------------------------------------------------------------

_SEED_CACHE: dict[str, Any] = {}


def _shared_root() -> Path:
    return Path(
        os.environ.get(
            "SIEVEMCL_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"
        )
    )


def _lines(data: bytes, n: int) -> bytes:
    return b"\n".join(data.split(b"\n")[:n]) + b"\n"


def seeds_carmen(shared: Path) -> list[bytes]:
    """The csm CARMEN log's first 12 FLASER lines (its 778 would take 80 ms a parse)."""
    return [_lines((shared / "csm_laserazos/laserazosSM3.log").read_bytes(), 12)]


def seeds_wean_log(shared: Path) -> list[bytes]:
    """The first 40 lines of Wean Hall log 1, plain and gzip-compressed."""
    head = _lines(gzip.decompress((shared / "cmu_wean_hall/robotdata1.log.gz").read_bytes()), 40)
    return [head, gzip.compress(head, mtime=0)]


def seeds_read_log(shared: Path) -> list[bytes]:
    """The CARMEN and Wean Hall seeds, plain and gzip (read_log sniffs the format)."""
    carmen = seeds_carmen(shared)[0]
    return [carmen, gzip.compress(carmen, mtime=0), *seeds_wean_log(shared)]


def seeds_wean_map(shared: Path) -> list[bytes]:
    """A 48 × 48-cell corner of the Wean map (header as in the file, rows cut out of the
    file's own rows, at a wall of the corridor), plain and gzip."""
    text = gzip.decompress((shared / "cmu_wean_hall/wean.dat.gz").read_bytes()).split(b"\n")
    start = next(i for i, line in enumerate(text) if line.startswith(b"global_map[0]:"))
    header = text[:start]
    x0, y0, n = 380, 380, 48
    rows = [b" ".join(text[start + 1 + x0 + i].split()[y0 : y0 + n]) for i in range(n)]
    body = b"\n".join([*header, f"global_map[0]: {n} {n}".encode(), *rows]) + b"\n"
    return [body, gzip.compress(body, mtime=0)]


def seeds_map_yaml(shared: Path) -> list[bytes]:
    """The map YAML files of the shared data (read with tb3_sandbox.pgm as their image)."""
    out = []
    for name in ("tb3_sandbox", "turtlebot3_world", "warehouse"):
        doc = (shared / f"maps/{name}.yaml").read_bytes()
        out.append(doc.replace(f"{name}.pgm".encode(), b"tb3_sandbox.pgm"))
    return out


def seeds_map_pgm(shared: Path) -> list[bytes]:
    """tb3_sandbox.pgm as published (384 × 384)."""
    return [(shared / "maps/tb3_sandbox.pgm").read_bytes()]


def seeds_map_png(shared: Path) -> list[bytes]:
    """tb3_sandbox.pgm converted to PNG here (the shared data has no PNG map): grey, and RGBA."""
    from PIL import Image

    img = Image.open(shared / "maps/tb3_sandbox.pgm")
    out = []
    for mode in ("L", "RGBA"):
        buf = io.BytesIO()
        img.convert(mode).save(buf, format="PNG")
        out.append(buf.getvalue())
    return out


def seeds_bag(shared: Path) -> list[bytes]:
    """The first 8 scan messages of the ccny demo.bag, and the first 60 messages of the
    mit-csail bag (scans, odometry and tf), each rewritten by rosbags' ROS 1 writer with the
    bag's own connections (message definition and MD5); a whole bag takes 1 s to read."""
    return [
        _trim_ros1(shared / "ccny_scan_tools_demo/demo.bag", 8),
        _trim_ros1(shared / "slam2d/mit-csail/mit-csail.sort.bag", 60),
    ]


def _trim_ros1(src: Path, n: int) -> bytes:
    import rosbags.rosbag1 as rosbag1

    from sievemcl.io.bag._compat import _ros1_reader_class

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "small.bag"
        with _ros1_reader_class(rosbag1)(src) as reader, rosbag1.Writer(out) as writer:
            conns: dict[int, Any] = {}
            for k, (c, t, raw) in enumerate(reader.messages()):
                if k >= n:
                    break
                if c.id not in conns:
                    conns[c.id] = writer.add_connection(
                        c.topic, c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest
                    )
                writer.write(conns[c.id], t, raw)
        return out.read_bytes()


def seeds_bag2(shared: Path) -> list[bytes]:
    """The first 60 messages of the mit-csail bag (scans, odometry and tf) converted to ROS 2
    (CDR, rosbags' Humble types; the shared data has no ROS 2 bag), in sqlite3 and in mcap
    storage, each as one input (:func:`bag2_input`)."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    src = shared / "slam2d/mit-csail/mit-csail.sort.bag"
    ts = get_typestore(Stores.ROS2_HUMBLE)
    out = []
    for plugin in (StoragePlugin.SQLITE3, StoragePlugin.MCAP):
        with tempfile.TemporaryDirectory() as tmp:
            bag = Path(tmp) / "bag"
            with AnyReader([src]) as reader, Writer(bag, version=8, storage_plugin=plugin) as w:
                conns: dict[str, Any] = {}
                for k, (c, t, raw) in enumerate(reader.messages()):
                    if k >= 60:
                        break
                    msgtype = c.msgtype.replace("tf/msg/tfMessage", "tf2_msgs/msg/TFMessage")
                    if c.topic not in conns:
                        conns[c.topic] = w.add_connection(c.topic, msgtype, typestore=ts)
                    msg = reader.deserialize(raw, c.msgtype)
                    w.write(conns[c.topic], t, bytes(ts.serialize_cdr(msg, msgtype)))
            out.append(bag2_input(bag))
    return out


def seeds_tum(shared: Path) -> list[bytes]:
    """A TUM trajectory of the csm log's first 30 laser poses (written here by write_tum), and
    the first 30 poses of the intel reference trajectory (``slam2d/intel/reference.tum``, a
    real file of the shared data)."""
    log = sievemcl.io.read_carmen(shared / "csm_laserazos/laserazosSM3.log", truth="laser_pose")
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "t.tum"
        times = np.arange(30) * 0.1
        sievemcl.io.write_tum(p, times, log.true_poses[:30])
        written = p.read_bytes()
    return [written, _lines((shared / "slam2d/intel/reference.tum").read_bytes(), 30)]


def seeds_params(shared: Path) -> list[bytes]:
    """The suite's own valid amcl / nav2 parameter files (tests/data/config, without the
    deliberately bad ones; the shared data has none)."""
    files = sorted((REPO / "tests/data/config").glob("*.yaml"))
    return [p.read_bytes() for p in files if "bad" not in p.name]


def seeds_world(shared: Path) -> list[bytes]:
    """World files of the built-in worlds, written here by ``World.to_yaml`` (neither the shared
    data nor the repository ships one)."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("paper-static", "paper-moving", "paper-person"):
            p = Path(tmp) / f"{name}.yaml"
            sievemcl.sim.load_world(name).to_yaml(p)
            out.append(p.read_bytes())
    return out


def seeds_structured(shared: Path) -> list[bytes]:
    return [bytes(64), bytes(range(256)), b"\xff" * 128]


# --- issue 28's cases ---------------------------------------------------------------------------

_BOM = b"\xef\xbb\xbf"


def _flaser_lines(n: int) -> bytes:
    out = []
    for i in range(n):
        t = 0.1 * i
        ranges = " ".join(f"{1.0 + 0.01 * k:.2f}" for k in range(31))
        pose = f"{1.0 + t:.3f} 1.5 0.0"
        out.append(f"FLASER 31 {ranges} {pose} {pose} {100 + t:.2f} host {t:.2f}")
    return ("\n".join(out) + "\n").encode()


def _wean_lines(n: int) -> bytes:
    ranges = " ".join(["150"] * 180)
    return "".join(
        f"L {10 * i} 0 0 {10 * i + 25} 0 0 {ranges} {0.1 * i:.2f}\n" for i in range(n)
    ).encode()


def _corrupt_tail(data: bytes) -> bytes:
    """``data`` gzip-compressed, then bytes that are no deflate stream: the whole stream is
    refused, its first records can be read (``first=``)."""
    import zlib

    comp = zlib.compressobj(9, zlib.DEFLATED, 31)
    head = comp.compress(data) + comp.flush(zlib.Z_SYNC_FLUSH)
    return head + bytes((k * 97 + 13) % 256 for k in range(512))


def _robotlaser_lines(n: int, fov: float) -> bytes:
    """``n`` ROBOTLASER1 lines of 31 readings 0.1 rad apart (a sweep of 3 rad) and the field of
    view ``fov``."""
    ranges = " ".join(f"{1.0 + 0.01 * k:.2f}" for k in range(31))
    out = []
    for i in range(n):
        t = 0.1 * i
        pose = f"{1.0 + t:.3f} 1.5 0.0"
        out.append(
            f"ROBOTLASER1 0 -1.5 {fov} 0.1 5.0 0.01 0 31 {ranges} 0 {pose} {pose} "
            f"0.1 0.0 0.5 0.3 1000000 {100 + t:.2f} host {t:.2f}"
        )
    return ("\n".join(out) + "\n").encode()


def cases_carmen() -> list[tuple[bytes, bool]]:
    log = _flaser_lines(6)
    return [
        (_BOM + log, False),  # the first record was dropped without a note
        (gzip.compress(_BOM + log, mtime=0), False),
        (log.replace(b"\n", b"\r\n"), False),
        (_corrupt_tail(log), True),
        (_robotlaser_lines(4, 3.0), False),
        (_robotlaser_lines(4, 1.5), True),  # 30 steps of 0.1 rad are no sweep of 1.5 rad
    ]


def cases_wean_log() -> list[tuple[bytes, bool]]:
    log = _wean_lines(4)
    return [(_BOM + log, False), (_corrupt_tail(log), True)]


def cases_wean_map() -> list[tuple[bytes, bool]]:
    """A 4 × 4 BeeSoft map: after a byte-order mark (read), and gzip-compressed with a corrupt
    tail (refused)."""
    rows = "\n".join(" ".join(["0.9"] * 4) for _ in range(4))
    text = f"robot_specifications->resolution 10\nglobal_map[0]: 4 4\n{rows}\n".encode()
    return [(_BOM + text, False), (_corrupt_tail(text), True)]


def cases_read_log() -> list[tuple[bytes, bool]]:
    return [*cases_carmen(), *cases_wean_log()]


_MAP_KEYS = (
    b"image: tb3_sandbox.pgm\nresolution: 0.05\norigin: [-10.0, -10.0, 0.0]\nnegate: 0\n"
    b"occupied_thresh: 0.65\nfree_thresh: 0.196\n"
)


def cases_map_yaml() -> list[tuple[bytes, bool]]:
    return [
        (_MAP_KEYS + b"resolution: 5\n", True),  # a key twice: YAML kept the last
        (_MAP_KEYS.replace(b"tb3_sandbox.pgm", b"/dev/zero"), True),  # read until memory ran out
        (_MAP_KEYS.replace(b"tb3_sandbox.pgm", b"."), True),  # a directory: "not found"
        (_BOM + _MAP_KEYS, False),
    ]


def cases_params() -> list[tuple[bytes, bool]]:
    other = b"bt_navigator:\n  ros__parameters:\n    max_particles: 4000\n"
    amcl = b"amcl:\n  ros__parameters:\n    min_particles: 300\n    max_particles: 900\n"
    return [
        (other, True),  # another node's parameters were applied
        (amcl + b"    max_particles: 90\n", True),  # a key twice
        (b"max_particles:\n", True),  # no value ("NoneType")
        (b"/**:\n  ros__parameters:\n    use_sim_time: true\n" + other + amcl, False),
        (_BOM + amcl, False),
    ]


def cases_tum() -> list[tuple[bytes, bool]]:
    ok = b"0.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n"
    return [
        (ok + b"0.5 1 0 0 0 0 0 1\n", True),  # printed np.float64(...)
        (b"1e300 0 0 0 0 0 0 1\n2e300 1 0 0 0 0 0 1\n", False),  # 300 digits
        (_BOM + ok, False),
    ]


def cases_world() -> list[tuple[bytes, bool]]:
    return [(b"name: dup\nname: again\nobjects: []\n", True)]


def cases_bag() -> list[tuple[bytes, bool]]:
    """ROS 1 bags written here: scan angles that disagree with angle_max, a NaN geometry, and
    a 7 s hole in the odometry (read, with a note, the scans inside dropped)."""
    return _bag_cases(1)


def cases_bag2() -> list[tuple[bytes, bool]]:
    """The same as ROS 2 bags (:func:`bag2_input`), and a metadata file that is no YAML, a
    storage file cut in half and one missing."""
    cases = _bag_cases(2)
    meta, _, storage = _case_bag(2, -math.pi / 2, math.pi / 30, math.pi / 2).partition(BAG2_SPLIT)
    return [
        *cases,
        (b"rosbag2_bagfile_information: [\n" + BAG2_SPLIT + storage, True),
        (meta + BAG2_SPLIT + storage[: len(storage) // 2], True),
        (meta, True),
    ]


def _bag_cases(ros: int) -> list[tuple[bytes, bool]]:
    half, inc = math.pi / 2, math.pi / 30
    return [
        (_case_bag(ros, half, inc, -half), True),  # angle_min +π/2, angle_max −π/2, inc > 0
        (_case_bag(ros, math.nan, inc, half), True),  # "is nan, the first scan's is nan"
        (_case_bag(ros, -half, inc, half, hole=(2.0, 9.0), duration=12.0), False),
    ]


def _case_bag(
    ros: int,
    angle_min: float,
    inc: float,
    angle_max: float,
    hole: tuple[float, float] | None = None,
    duration: float = 8.0,
) -> bytes:
    """A bag of ``duration`` s, /scan (31 beams) and /odom at 10 Hz, no odometry inside
    ``hole``: a ROS 1 file, or a ROS 2 folder in mcap storage as one input (:func:`bag2_input`)."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    T = ts.types
    t0 = 1_700_000_000

    def header(t: float, frame: str) -> Any:
        ns = t0 * 10**9 + int(round(t * 1e9))
        stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        kw = {"seq": 0} if ros == 1 else {}
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame, **kw)

    def odom(t: float) -> Any:
        vec, cov = T["geometry_msgs/msg/Vector3"], np.zeros(36)
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=1.0 + 0.1 * t, y=1.5, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        twist = T["geometry_msgs/msg/Twist"](linear=vec(x=0, y=0, z=0), angular=vec(x=0, y=0, z=0))
        return T["nav_msgs/msg/Odometry"](
            header=header(t, "odom"),
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov),
        )

    def scan(t: float) -> Any:
        return T["sensor_msgs/msg/LaserScan"](
            header=header(t, "base_link"),
            angle_min=angle_min,
            angle_max=angle_max,
            angle_increment=inc,
            time_increment=0.0,
            scan_time=0.1,
            range_min=0.05,
            range_max=5.0,
            ranges=np.linspace(1.0, 2.0, 31, dtype=np.float32),
            intensities=np.zeros(0, dtype=np.float32),
        )

    def serialize(msg: Any, msgtype: str) -> bytes:
        raw = ts.serialize_ros1(msg, msgtype) if ros == 1 else ts.serialize_cdr(msg, msgtype)
        return bytes(raw)

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / ("case.bag" if ros == 1 else "case")
        if ros == 1:
            from rosbags.rosbag1 import Writer as Writer1

            writer: Any = Writer1(out)
        else:
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as Writer2

            writer = Writer2(out, version=8, storage_plugin=StoragePlugin.MCAP)
        scan_t, odom_t = "sensor_msgs/msg/LaserScan", "nav_msgs/msg/Odometry"
        with writer as w:
            c_scan = w.add_connection("/scan", scan_t, typestore=ts)
            c_odom = w.add_connection("/odom", odom_t, typestore=ts)
            for k in range(int(round(10 * duration))):
                t = 0.1 * k
                ns = t0 * 10**9 + int(round(t * 1e9))
                if hole is None or not hole[0] < t < hole[1]:
                    w.write(c_odom, ns, serialize(odom(t), odom_t))
                w.write(c_scan, ns + 1, serialize(scan(t), scan_t))
        return out.read_bytes() if ros == 1 else bag2_input(out)


# --- ROS 2 bags as one input ----------------------------------------------------------------------

#: Between a ROS 2 bag's ``metadata.yaml`` and its storage file in one input of the ``bag2``
#: target (a YAML comment line, so that the metadata stays YAML up to it).
BAG2_SPLIT = b"\n# -- sievemcl fuzz: the storage file follows --\n"
_SQLITE_MAGIC = b"SQLite format 3\x00"


def bag2_input(folder: Path) -> bytes:
    """A ROS 2 bag folder (metadata.yaml and one storage file) as one input: the metadata, with
    its storage file renamed ``input.db3`` or ``input.mcap`` (what :func:`_run_bag2` writes),
    :data:`BAG2_SPLIT`, the storage file."""
    (storage,) = [p for p in folder.iterdir() if p.name != "metadata.yaml"]
    meta = (folder / "metadata.yaml").read_bytes()
    meta = meta.replace(storage.name.encode(), b"input" + storage.suffix.encode())
    return meta + BAG2_SPLIT + storage.read_bytes()


def _run_bag2(path: Path) -> None:
    meta, split, storage = path.read_bytes().partition(BAG2_SPLIT)
    bag = path.with_suffix("")
    bag.mkdir()
    (bag / "metadata.yaml").write_bytes(meta)
    if split:
        suffix = ".db3" if storage.startswith(_SQLITE_MAGIC) else ".mcap"
        (bag / f"input{suffix}").write_bytes(storage)
    log, err = guarded(lambda: sievemcl.io.read_bag(bag))
    _file_error_names_file(err, bag)
    if log is not None:
        check_bag_log(log, bag)


def check_bag_log(log: Any, path: Path) -> None:
    """A log read from a bag (:func:`check_log`), with no scan inside a hole of the odometry:
    there is no motion there to interpolate (issue 28)."""
    check_log(log, path)
    for a, b in log.meta.get("odom_gaps", []):
        assert not ((log.times > a) & (log.times < b)).any(), (a, b)


TARGETS: dict[str, Target] = {
    t.name: t
    for t in (
        Target("carmen", _run_carmen, None, seeds_carmen, suffix=".log", cases=cases_carmen),
        Target(
            "wean_log", _run_wean_log, None, seeds_wean_log, suffix=".log", cases=cases_wean_log
        ),
        Target(
            "wean_map", _run_wean_map, None, seeds_wean_map, suffix=".dat", cases=cases_wean_map
        ),
        Target(
            "read_log", _run_read_log, None, seeds_read_log, suffix=".log", cases=cases_read_log
        ),
        Target(
            "map_yaml", _run_map_yaml, None, seeds_map_yaml, suffix=".yaml", cases=cases_map_yaml
        ),
        Target("map_pgm", _run_map_pgm, None, seeds_map_pgm, text=False, suffix=".pgm"),
        Target("map_png", _run_map_png, None, seeds_map_png, text=False, suffix=".png"),
        Target("bag", _run_bag, None, seeds_bag, text=False, suffix=".bag", cases=cases_bag),
        Target("bag2", _run_bag2, None, seeds_bag2, suffix=".bag2", cases=cases_bag2),
        Target("tum", _run_tum, None, seeds_tum, suffix=".tum", cases=cases_tum),
        Target("params", _run_params, None, seeds_params, suffix=".yaml", cases=cases_params),
        Target("world", _run_world, None, seeds_world, suffix=".yaml", cases=cases_world),
        Target("config", None, _run_config, seeds_structured, text=False),
        Target("laser_scan", None, _run_laser_scan, seeds_structured, text=False),
        Target("localizer", None, _run_localizer, seeds_structured, text=False),
    )
}


def valid_seeds_of(target: Target, shared: Path | None = None) -> list[bytes]:
    """The target's seeds made from the shared data, which its reader accepts (cached)."""
    key = f"seeds:{target.name}"
    if key not in _SEED_CACHE:
        _SEED_CACHE[key] = target.seeds(shared or _shared_root())
    return list(_SEED_CACHE[key])


def cases_of(target: Target) -> list[tuple[bytes, bool]]:
    """Issue 28's cases for the target, ``[(input, refused)]`` (cached)."""
    key = f"cases:{target.name}"
    if key not in _SEED_CACHE:
        _SEED_CACHE[key] = target.cases() if target.cases is not None else []
    return list(_SEED_CACHE[key])


def seeds_of(target: Target, shared: Path | None = None) -> list[bytes]:
    """The target's corpus: its valid seeds, then issue 28's cases (cached per process)."""
    return valid_seeds_of(target, shared) + [data for data, _ in cases_of(target)]


def mutated_input(target: Target, data: bytes) -> bytes:
    """The input of one example: for file targets a seed (chosen by the first byte) mutated by
    :func:`mutate` driven by the rest of ``data``; for structured targets ``data`` itself."""
    if target.run_bytes is not None:
        return data
    d = Draw(data)
    seeds = seeds_of(target)
    seed = seeds[d.int(0, len(seeds) - 1)]
    gz = seed[:2] == b"\x1f\x8b"
    inside = _gunzip(seed) if gz else None
    if inside is not None and d.int(0, 4):  # mostly mutate the text inside, then compress again
        return gzip.compress(mutate(inside, d, text=target.text), mtime=0)
    return mutate(seed, d, text=target.text and not gz)


def _gunzip(data: bytes) -> bytes | None:
    """``data`` decompressed, or None for a stream that is corrupt (issue 28's cases)."""
    import zlib

    try:
        return gzip.decompress(data)
    except (OSError, EOFError, zlib.error):  # gzip.BadGzipFile is an OSError
        return None
