"""``sievemcl bench``: a full-update benchmark, side by side in one process, against nav2_amcl.

For each map a scenario is made once: a robot drives a seeded random walk through free space
(steps of ``step`` m with small turns, so that no side's update gate could skip an update), and
its scans are ray cast exactly from the true poses with a little seeded noise. Both sides get the
same map, the same scans, exact odometry and the same initial particle distribution (a Gaussian
around the first pose), with a fixed particle count (``min_particles = max_particles``) and
recovery off, so both do the same work every update. The peer is the optional PyPI ``amcl``
package (nav2_amcl's C core; GPLv3, the ``[bench]`` extra), which offers the beam model only; for
the likelihood field, sievemcl's CPU time per beam·particle is printed against the reference
figures of the README.

Timings are wall-clock medians over the updates after the first (the first one builds the tables
and is reported as the build time). nav2_amcl goes along the walk once (20 updates of 44-190 ms);
sievemcl's sides, whose updates take about a millisecond, go along it :data:`PASSES` times, back
and forth (:func:`walk`), so that their medians span more than the few tens of ms in which a
shared host can slow down. Peak memory is the process's resident-set high-water mark
over building the localizer and running it (reset before each side, Linux only).

The two-thread speed-up comes from a one-thread and a two-thread localizer built alike and fed the
same scans in turns, :data:`TURN_UPDATES` updates at a time (:func:`time_threads`), so that a
change in the machine's speed (a shared host) falls on both alike: timed one after the other, the
two runs of 20 updates could each catch a different load. Within its turn each localizer's updates
follow each other at once, as when a log is replayed, and its helper threads stay awake between
them; turns of one update made every two-thread update start with its helper asleep (it sleeps
after 0.2 ms without work, and the other localizer's update took longer) and pay for waking it.
``docs/benchmarks/idle_gaps.py`` times updates with pauses between them, as on a robot.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl import _core
from sievemcl.config import Config
from sievemcl.errors import ConfigError
from sievemcl.localizer import Localizer
from sievemcl.maps import OccupancyGrid

#: The maps benchmarked by default: the synthetic room and, where the shared data has them,
#: three real ones.
DEFAULT_MAPS: tuple[str, ...] = ("room", "turtlebot3_world", "willow-full-0.05", "warehouse")

#: Reference figures quoted for the likelihood field on this machine (README): ns per
#: beam·particle of beluga and ROS amcl.
LF_REFERENCE = "beluga 3.2–5.0 ns, amcl 26–34 ns per beam·particle"


@dataclass(frozen=True)
class Scenario:
    """One map and the run both sides are fed."""

    name: str
    grid: OccupancyGrid
    #: (K, 3) true poses = exact odometry [m, m, rad].
    poses: npt.NDArray[np.float64]
    #: (K, M) float32 ranges [m].
    ranges: npt.NDArray[np.float32]
    #: (M,) beam angles in the laser frame [rad].
    angles: npt.NDArray[np.float64]
    range_max: float
    base_from_laser: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def scan(self, k: int) -> _core.LaserScan:
        """Scan ``k`` as a :class:`sievemcl.LaserScan`."""
        a = self.angles
        return _core.LaserScan(
            self.ranges[k], float(a[0]), float(a[1] - a[0]), 0.05, self.range_max,
            self.base_from_laser,
        )  # fmt: skip


@dataclass
class Side:
    """One side's measurements on one scenario."""

    label: str
    ms: list[float] = field(default_factory=list)
    build_s: float = math.nan
    peak_mib: float = math.nan
    cpu_ns_per_beam_particle: float = math.nan
    #: Position error at the end of the walk's first pass (the peer's only one) [m].
    final_error_m: float = math.nan
    caster: str = ""
    #: CPU time of the observation model alone per beam·particle [ns] (the kernel figure).
    kernel_ns: float = math.nan

    @property
    def median_ms(self) -> float:
        return float(np.median(self.ms)) if self.ms else math.nan


def cpu_model(cpuinfo: str = "/proc/cpuinfo") -> str:
    """The CPU's model name (the first processor's ``model name`` in ``cpuinfo``, with its
    ``cpu family`` and ``model`` numbers where it gives them: a VM often shows only "AMD EPYC",
    and the numbers tell its generation apart; without one, what :func:`platform.processor`
    says, or ``"unknown CPU"``)."""
    import platform

    fields: dict[str, str] = {}
    try:
        with open(cpuinfo, encoding="utf-8", errors="replace") as f:
            for line in f:
                key, sep, value = line.partition(":")
                if not sep:
                    if fields:
                        break  # the end of the first processor's block
                    continue
                fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    name = fields.get("model name")
    if not name:
        return platform.processor() or "unknown CPU"
    family, model = fields.get("cpu family"), fields.get("model")
    return f"{name} (family {family}, model {model})" if family and model else name


def machine_line() -> str:
    """One line for a benchmark's header: the CPU, its core count and the instruction set each
    per-beam kernel dispatches to on it (:func:`sievemcl._core.kernel_isas`)."""
    kernels = ", ".join(f"{k} {isa}" for k, isa in _core.kernel_isas())
    return f"CPU: {cpu_model()}, {os.cpu_count()} cores; kernels: {kernels}"


def synthetic_room() -> OccupancyGrid:
    """A 20 × 15 m room at 0.05 m with six rectangular obstacles (no symmetry)."""
    res = 0.05
    w, h = int(20 / res), int(15 / res)
    data = np.zeros((h, w), dtype=np.int8)
    t = int(0.2 / res)
    data[:t, :] = data[-t:, :] = data[:, :t] = data[:, -t:] = 100
    for x0, y0, x1, y1 in [
        (3.0, 3.0, 4.5, 4.0), (8.0, 10.0, 9.0, 13.0), (14.0, 2.0, 17.0, 3.0),
        (12.0, 7.0, 12.6, 9.5), (5.0, 9.0, 6.5, 9.6), (16.5, 11.0, 18.0, 12.5),
    ]:  # fmt: skip
        data[int(y0 / res) : int(y1 / res), int(x0 / res) : int(x1 / res)] = 100
    return OccupancyGrid(data, res, (0.0, 0.0, 0.0))


#: The campus of ``--map big``: 500 m × 365 m at 0.05 m (10 000 × 7300 = 73 M cells).
BIG_SIZE: tuple[int, int] = (10000, 7300)


def synthetic_campus(width: int = BIG_SIZE[0], height: int = BIG_SIZE[1]) -> OccupancyGrid:
    """A building-sized floor plan at 0.05 m (``--map big``, the big-map row of issue 26):
    an outer wall 0.3 m thick with 2 m of unknown space around it, rooms of 10 m × 8 m behind
    0.15 m walls with a 1.2 m door in each wall, and three boxes of 0.4-1.6 m a side in every
    room at seeded places (the criterion bench ``field``'s plan, at the size of the issue's
    campus map). 73 MB as int8."""
    res = 0.05

    def c(m: float) -> int:
        return int(round(m / res))

    w, h = width, height
    d = np.full((h, w), -1, np.int8)
    margin, outer, inner = c(2.0), c(0.3), c(0.15)
    d[margin : h - margin, margin : w - margin] = 100
    i0, i1, j0, j1 = margin + outer, w - margin - outer, margin + outer, h - margin - outer
    d[j0:j1, i0:i1] = 0
    rw, rh, door = c(10.0), c(8.0), c(1.2)
    for x in range(i0 + rw, i1 - inner, rw):
        d[j0:j1, x : x + inner] = 100
        for y in range(j0, j1, rh):
            d[y + rh // 2 : y + rh // 2 + door, x : x + inner] = 0
    for y in range(j0 + rh, j1 - inner, rh):
        d[y : y + inner, i0:i1] = 100
        for x in range(i0, i1, rw):
            d[y : y + inner, x + rw // 3 : x + rw // 3 + door] = 0
    rng = np.random.default_rng(0x5EED)
    for y in range(j0, j1 - rh, rh):
        for x in range(i0, i1 - rw, rw):
            for _ in range(3):
                bw, bh = c(0.4 + 1.2 * rng.random()), c(0.4 + 1.2 * rng.random())
                bx = x + c(1.0) + int(rng.random() * (rw - c(2.0) - bw))
                by = y + c(1.0) + int(rng.random() * (rh - c(2.0) - bh))
                d[by : by + bh, bx : bx + bw] = 100
    return OccupancyGrid(d, res, (0.0, 0.0, 0.0))


def shared_maps_dir() -> Path | None:
    """``$SIEVEMCL_SHARED_DATA/maps``, else ``../shared/data/maps`` from the working directory."""
    env = os.environ.get("SIEVEMCL_SHARED_DATA")
    for base in ([Path(env)] if env else []) + [Path.cwd().parent / "shared" / "data"]:
        if (base / "maps").is_dir():
            return base / "maps"
    return None


def load_map(spec: str) -> tuple[str, OccupancyGrid]:
    """``room``, ``big`` (:func:`synthetic_campus`), the name of a shared map
    (``willow-full-0.05``) or a map_server YAML path."""
    if spec == "room":
        return "room", synthetic_room()
    if spec == "big":
        return "big", synthetic_campus()
    p = Path(spec)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p.stem, OccupancyGrid.from_yaml(p)
    d = shared_maps_dir()
    if d is not None and (d / f"{spec}.yaml").is_file():
        return spec, OccupancyGrid.from_yaml(d / f"{spec}.yaml")
    raise ConfigError(
        f"--map {spec!r}: not 'room', 'big', a map_server YAML file, or a map in the shared data "
        f"({d or 'not found: set SIEVEMCL_SHARED_DATA'})"
    )


#: Maps of more than this many cells are walked in a window of CROP_SIDE² cells
#: (:func:`make_scenario`).
CROP_CELLS = 16_000_000
CROP_SIDE = 1000


def make_scenario(
    name: str,
    grid: OccupancyGrid,
    *,
    beams: int = 360,
    range_max: float = 12.0,
    updates: int = 30,
    step: float = 0.3,
    seed: int = 1,
) -> Scenario:
    """The run both sides get on ``grid``: ``updates + 1`` poses of a seeded random walk through
    free space with ``step`` m steps, and exact ranges from them (σ = 0.01 m noise), 360° of
    ``beams`` beams."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    data = np.asarray(grid.data)
    # The walk's clearance from a distance transform of the map, or on a map of more than
    # CROP_CELLS cells (a campus) of a window around a free cell drawn at random, where the
    # walk then stays: the transform of 73 M cells would take longer than the benchmark.
    r0 = c0 = 0
    if data.size > CROP_CELLS:
        half = CROP_SIDE // 2
        for _ in range(10000):
            r, c = int(rng.integers(data.shape[0])), int(rng.integers(data.shape[1]))
            if data[r, c] == 0:
                break
        else:
            raise ConfigError(f"map {name}: no free cell found to walk from")
        r0, c0 = max(0, r - half), max(0, c - half)
        data = data[r0 : r0 + CROP_SIDE, c0 : c0 + CROP_SIDE]
    clearance = ndimage.distance_transform_edt(data == 0) * grid.resolution
    ox, oy, _ = grid.origin
    ox, oy = ox + c0 * grid.resolution, oy + r0 * grid.resolution

    def clear(x: float, y: float, need: float) -> bool:
        c, r = grid.world_to_cell(x, y)
        r, c = r - r0, c - c0
        ok = 0 <= r < data.shape[0] and 0 <= c < data.shape[1]
        return bool(ok and clearance[r, c] >= need)

    # Start 0.8 m clear of obstacles and walk 0.4 m clear, or half the map's largest clearance
    # where it is tighter (turtlebot3_world: its pillars stand about 1 m apart).
    start_clear = min(0.8, 0.5 * float(clearance.max()))
    walk_clear = 0.5 * start_clear
    rows, cols = np.nonzero(clearance >= start_clear)
    if start_clear <= grid.resolution or rows.size == 0:
        raise ConfigError(f"map {name}: no free cell clear of obstacles to start from")
    k = int(rng.integers(rows.size))
    x = ox + (cols[k] + 0.5) * grid.resolution
    y = oy + (rows[k] + 0.5) * grid.resolution
    yaw = float(rng.uniform(-math.pi, math.pi))
    poses = [(x, y, yaw)]
    while len(poses) < updates + 1:
        for _ in range(50):
            nx, ny = x + step * math.cos(yaw), y + step * math.sin(yaw)
            if clear(nx, ny, walk_clear):
                x, y = nx, ny
                yaw = math.remainder(yaw + float(rng.normal(0.0, 0.1)), math.tau)
                break
            yaw = math.remainder(yaw + float(rng.uniform(math.pi / 3, math.pi)), math.tau)
        poses.append((x, y, yaw))
    p = np.array(poses)
    angles = np.linspace(-math.pi, math.pi, beams, endpoint=False)
    caster = _core.RayCaster(grid, "exact", max_range=range_max)
    ranges = caster.cast(p, angles)
    ranges = ranges + rng.normal(0.0, 0.01, ranges.shape).astype(np.float32)
    ranges = np.where(ranges >= range_max - 0.02, range_max, np.clip(ranges, 0.06, None))
    return Scenario(name, grid, p, ranges.astype(np.float32), angles, range_max)


def _reset_peak() -> bool:
    """Resets this process's resident-set high-water mark (Linux ``clear_refs``)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def _peak_mib() -> float:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return math.nan


def _error(a: Sequence[float], b: Sequence[float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def same_work_config(particles: int, **fields: Any) -> Config:
    """The defaults but for ``fields`` and what makes every update do the same work: a fixed
    count of ``particles`` (``min_particles = max_particles``, so KLD-sampling does not change
    it), recovery off (``recovery_alpha_slow = recovery_alpha_fast = 0``, no random particles)
    and a full update on every scan (``update_min_d = update_min_a = 0``)."""
    return Config(
        min_particles=particles,
        max_particles=particles,
        update_min_d=0.0,
        update_min_a=0.0,
        recovery_alpha_slow=0.0,
        recovery_alpha_fast=0.0,
        **fields,
    )


def _config(model: str, particles: int, max_beams: int, threads: int, **extra: Any) -> Config:
    """sievemcl's configuration: :func:`same_work_config` with the model, amcl's stride of the
    beam count (the beams the peer evaluates), ``threads`` and seed 1."""
    return same_work_config(
        particles,
        laser_model_type=model,
        beam_selection="stride",
        max_beams=max_beams,
        threads=threads,
        seed=1,
        **extra,
    )


#: :func:`time_threads`: each localizer's turn, in updates.
TURN_UPDATES = 5

#: sievemcl's sides go along the walk this many times, back and forth (odd: they end where the
#: peer's walk ends).
PASSES = 5


def walk(k: int, passes: int = PASSES) -> list[int]:
    """The scan indices of ``passes`` passes along a walk of ``k`` scans after scan 0: 1 … k−1,
    then k−2 … 0, then 1 … k−1, and so on (each step between neighbouring scans)."""
    there = list(range(1, k))
    back = list(range(k - 2, -1, -1))
    return [i for p in range(passes) for i in (there if p % 2 == 0 else back)]


def time_threads(
    sc: Scenario,
    model: str,
    particles: int,
    max_beams: int,
    threads: int = 2,
    passes: int = PASSES,
    **extra: Any,
) -> tuple[list[float], list[float]]:
    """The ms of each update of a one-thread and a ``threads``-thread localizer, built alike
    and fed the same scans (:func:`walk`, ``passes`` times) in turns of :data:`TURN_UPDATES`
    updates, taking turns to go first (the first update of each, which builds the tables, is not
    timed)."""
    locs = [
        Localizer(sc.grid, _config(model, particles, max_beams, t, **extra)) for t in (1, threads)
    ]
    for loc in locs:
        loc.init_pose(tuple(sc.poses[0]), np.diag([0.05**2, 0.05**2, 0.03**2]))
        loc.update(tuple(sc.poses[0]), sc.scan(0))
    ms: tuple[list[float], list[float]] = ([], [])
    order = walk(len(sc.poses), passes)
    for turn, start in enumerate(range(0, len(order), TURN_UPDATES)):
        ks = order[start : start + TURN_UPDATES]
        scans = [sc.scan(k) for k in ks]
        for j in (0, 1) if turn % 2 == 0 else (1, 0):
            for k, scan in zip(ks, scans, strict=True):
                t = time.perf_counter()
                locs[j].update(tuple(sc.poses[k]), scan)
                ms[j].append((time.perf_counter() - t) * 1e3)
    return ms


def run_sievemcl(
    sc: Scenario,
    model: str,
    particles: int,
    max_beams: int,
    threads: int,
    passes: int = PASSES,
    **extra: Any,
) -> Side:
    """sievemcl's side: default configuration but for the model, the beam count, a fixed
    particle count, recovery off and updates on every scan, along the walk ``passes`` times
    (:func:`walk`)."""
    cfg = _config(model, particles, max_beams, threads, **extra)
    side = Side(f"sievemcl ({threads} thread{'s' if threads > 1 else ''})")
    measured = _reset_peak()
    t0 = time.perf_counter()
    loc = Localizer(sc.grid, cfg)
    loc.init_pose(tuple(sc.poses[0]), np.diag([0.05**2, 0.05**2, 0.03**2]))
    loc.update(tuple(sc.poses[0]), sc.scan(0))
    side.build_s = time.perf_counter() - t0
    cpu = 0.0
    beams = 0
    for j, k in enumerate(walk(len(sc.poses), passes)):
        scan = sc.scan(k)
        c0, t = time.process_time(), time.perf_counter()
        est = loc.update(tuple(sc.poses[k]), scan)
        side.ms.append((time.perf_counter() - t) * 1e3)
        cpu += time.process_time() - c0
        beams += est.beams_used
        if j == len(sc.poses) - 2:
            # The end of the first pass: the peer's final pose, after as many updates.
            side.final_error_m = _error(est.pose, sc.poses[k])
    side.cpu_ns_per_beam_particle = cpu * 1e9 / max(1, beams * particles)
    side.peak_mib = _peak_mib() if measured else math.nan
    choice = loc.raycaster_choice
    # The observation model alone, on the final particles and the same beams.
    models = {"beam": "BeamModel", "likelihood_field": "LikelihoodFieldModel"}
    if model in models and threads == 1:
        import sievemcl

        obs = getattr(sievemcl, models[model])(combine="amcl")
        poses = loc.particles
        scan = sc.scan(len(sc.poses) - 1)
        sel = _core.select_beams(scan, "stride", max_beams=max_beams, keep_max_range=True)
        # The same caster as the filter's (its method and heading bins).
        caster: Any = None
        if choice is not None:
            caster = _core.RayCaster(
                sc.grid, str(choice["method"]), max_range=sc.range_max,
                theta_bins=max(1, int(choice["theta_bins"]) or 360),
            )  # fmt: skip
        obs.log_likelihood(sc.grid, poses, scan, select=sel, raycaster=caster)
        c0 = time.process_time()
        reps = 3
        for _ in range(reps):
            obs.log_likelihood(sc.grid, poses, scan, select=sel, raycaster=caster)
        side.kernel_ns = (time.process_time() - c0) * 1e9 / (reps * len(poses) * len(sel))
    side.caster = loc.raycaster or "none (no ray casting)"
    if choice is not None:
        side.caster = f"{choice['method']} ({choice['theta_bins']} θ bins, " + (
            f"{choice['table_bytes'] / 2**20:.0f} MiB)" if choice["theta_bins"] else "no table)"
        )
    return side


def run_peer(sc: Scenario, particles: int, max_beams: int) -> Side:
    """nav2_amcl's side (beam model), on the same scenario."""
    from sievemcl.bench.peer import AmclPeer

    b = _core.ObservationModel.defaults("beam")
    z = tuple(float(b[k]) for k in ("z_hit", "z_short", "z_max", "z_rand", "sigma_hit"))
    z = (*z, float(b["lambda_short"]))
    side = Side("nav2_amcl (PyPI amcl)")
    measured = _reset_peak()
    t0 = time.perf_counter()
    peer = AmclPeer(
        np.asarray(sc.grid.data), sc.grid.resolution, sc.grid.origin, particles, max_beams,
        sc.base_from_laser, z,  # type: ignore[arg-type]
    )  # fmt: skip
    peer.init_pose(tuple(sc.poses[0]), 0.05, 0.03)
    peer.update(tuple(sc.poses[0]), peer.scan(sc.ranges[0], sc.angles, sc.range_max))
    side.build_s = time.perf_counter() - t0
    pose = tuple(sc.poses[0])
    for k in range(1, len(sc.poses)):
        scan = peer.scan(sc.ranges[k], sc.angles, sc.range_max)
        t = time.perf_counter()
        pose = peer.update(tuple(sc.poses[k]), scan)
        side.ms.append((time.perf_counter() - t) * 1e3)
    side.final_error_m = _error(pose, sc.poses[-1])
    side.peak_mib = _peak_mib() if measured else math.nan
    return side


@dataclass
class Row:
    """One (map, model) line of the table."""

    map: str
    cells: str
    model: str
    particles: int
    beams: int
    ours: Side
    #: The two-thread localizer's update times, from :func:`time_threads`.
    ours_2: Side | None = None
    peer: Side | None = None
    #: The one-thread localizer's update times from the same :func:`time_threads` run.
    ours_1_paired: list[float] = field(default_factory=list)

    @property
    def ratio(self) -> float:
        return self.peer.median_ms / self.ours.median_ms if self.peer else math.nan

    @property
    def thread_speedup(self) -> float:
        """Median one-thread time over median two-thread time, updated in turns."""
        if not (self.ours_2 and self.ours_1_paired):
            return math.nan
        return float(np.median(self.ours_1_paired)) / self.ours_2.median_ms


def run_bench(
    maps: Sequence[str],
    models: Sequence[str] = ("beam", "likelihood_field"),
    *,
    particles: int = 1000,
    lf_particles: int | Sequence[int] = 5000,
    max_beams: int = 360,
    lf_beams: int = 60,
    updates: int = 20,
    peer: bool = True,
    threads: bool = True,
    progress: Any = None,
) -> list[Row]:
    """Every (map, model) pair: sievemcl on one thread (and on two), and the peer for the beam
    model; the likelihood fields once per count of ``lf_particles`` (e.g. ``(5000, 100000,
    200000)``). ``progress(msg)`` is called before each measurement."""
    from sievemcl.bench.peer import available

    if peer and not available():
        raise ConfigError(
            "the amcl peer is not installed: pip install 'sievemcl[bench]', or pass --no-peer"
        )
    rows: list[Row] = []
    for spec in maps:
        name, grid = load_map(spec)
        sc = make_scenario(name, grid, updates=updates)
        cells = f"{grid.width} × {grid.height}"
        counts = [lf_particles] if isinstance(lf_particles, int) else list(lf_particles)
        runs = [(mo, particles, max_beams) if mo == "beam" else (mo, c, lf_beams)
                for mo in models for c in ([particles] if mo == "beam" else counts)]  # fmt: skip
        for model, n, m in runs:
            say = progress or (lambda _msg: None)
            say(f"{name} / {model}: sievemcl, 1 thread")
            row = Row(name, cells, model, n, m, run_sievemcl(sc, model, n, m, 1))
            if threads:
                say(f"{name} / {model}: sievemcl, 1 and 2 threads in turns")
                one, two = time_threads(sc, model, n, m, 2)
                row.ours_1_paired = one
                row.ours_2 = Side("sievemcl (2 threads, in turns with 1)", ms=two)
            if peer and model == "beam":
                say(f"{name} / {model}: nav2_amcl")
                row.peer = run_peer(sc, n, m)
            rows.append(row)
    return rows


def _f(x: float, fmt: str = ".1f") -> str:
    return "—" if not math.isfinite(x) else format(x, fmt)


def format_table(rows: Sequence[Row]) -> str:
    """The results as a Markdown table."""
    head = (
        "| map | cells | model | particles × beams | sievemcl ms/update | nav2_amcl ms/update "
        "| ratio | 2-thread speed-up | model ns/beam·particle | update ns/beam·particle "
        "| caster | build s | peak MiB | final error m (ours / peer) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    out = [head]
    for r in rows:
        o, p = r.ours, r.peer
        n = f"{r.particles} × {r.beams}"
        out.append(
            f"| {r.map} | {r.cells} | {r.model} | {n} | {_f(o.median_ms, '.2f')} "
            f"| {_f(p.median_ms, '.1f') if p else '—'} | {_f(r.ratio, '.1f')}× "
            f"| {_f(r.thread_speedup, '.2f')}× | {_f(o.kernel_ns, '.2f')} "
            f"| {_f(o.cpu_ns_per_beam_particle, '.2f')} "
            f"| {o.caster} | {_f(o.build_s, '.2f')} | {_f(o.peak_mib, '.0f')} "
            f"| {_f(o.final_error_m, '.2f')} / {_f(p.final_error_m, '.2f') if p else '—'} |\n"
        )
    return "".join(out)


__all__ = [
    "DEFAULT_MAPS",
    "machine_line",
    "LF_REFERENCE",
    "PASSES",
    "TURN_UPDATES",
    "Row",
    "Scenario",
    "Side",
    "format_table",
    "load_map",
    "make_scenario",
    "run_bench",
    "run_peer",
    "run_sievemcl",
    "same_work_config",
    "synthetic_campus",
    "synthetic_room",
    "time_threads",
    "walk",
]
