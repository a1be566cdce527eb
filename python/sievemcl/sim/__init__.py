"""The Stage-like 2D simulator (Rust core ``sievemcl::sim``): worlds, paths and runs.

>>> from sievemcl import sim
>>> log = sim.simulate("paper-static", path="figure8", duration=5.0, seed=1)
>>> log.ranges.shape                      # (T, M) float32 [m]
(51, 181)
>>> scan = log.scan(10)                   # a sievemcl.LaserScan
>>> log.map.resolution                    # the localizer's map, a sievemcl.OccupancyGrid
0.05

The laser is simulated by exact ray intersection with the world's vector geometry; the map is a
rasterisation of the *modeled* objects only. See ``docs/simulator.md``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl import _core
from sievemcl.errors import ConfigError, WorldError
from sievemcl.maps import OccupancyGrid
from sievemcl.sim import worldfile

SimPath = _core.SimPath

#: Names of the built-in worlds.
BUILTIN_WORLDS: tuple[str, ...] = tuple(_core.SimWorld.builtin_names())
#: Names of the built-in paths.
BUILTIN_PATHS: tuple[str, ...] = tuple(_core.SimPath.builtin_names())

#: Keyword arguments of :func:`simulate` and their defaults (``SimConfig::default()`` in Rust).
CONFIG_DEFAULTS: dict[str, Any] = {
    "speed": 1.0,
    "max_angular_speed": 1.5,
    "lookahead": 0.4,
    "control_rate": 100.0,
    "odom_rate": 10.0,
    "scan_rate": 10.0,
    "odom_alphas": (0.005, 0.001, 0.005, 0.001),
    "robot_radius": 0.2,
    "map_resolution": 0.05,
    "laser_fov": float(np.pi),
    "laser_beams": 181,
    "laser_range_min": 0.0,
    "laser_range_max": 8.0,
    "base_from_laser": (0.1, 0.0, 0.0),
    "laser_sigma": 0.01,
    "laser_p_dropout": 0.0,
    "laser_p_short": 0.0,
    "laser_lambda_short": 0.1,
    "kidnap_time": None,
    "kidnap_pose": None,
}

__all__ = [
    "BUILTIN_PATHS",
    "BUILTIN_WORLDS",
    "CONFIG_DEFAULTS",
    "SimLog",
    "SimPath",
    "World",
    "load_path",
    "load_world",
    "simulate",
    "slam_map",
]


def _as_grid(g: _core.OccupancyGrid) -> OccupancyGrid:
    """The core grid as the Python :class:`sievemcl.OccupancyGrid` (with map_server I/O)."""
    if isinstance(g, OccupancyGrid):
        return g
    return OccupancyGrid(g.data, g.resolution, g.origin)


class World:
    """A simulated world: objects with ``modeled`` flags and motions, optionally on top of the
    occupied cells of an occupancy grid (exact squares).

    ``objects``: list of dicts as in a world file (``type`` 'rectangle' | 'circle' | 'polygon' |
    'wall' | 'person', with the fields :mod:`sievemcl.sim.worldfile` documents). Lengths in
    metres, angles in radians, map frame.
    """

    def __init__(
        self,
        name: str,
        objects: Sequence[dict[str, Any]] = (),
        *,
        base_map: OccupancyGrid | None = None,
        interior_point: tuple[float, float] | None = None,
        home: tuple[float, float, float] | None = None,
        source: str = "<world>",
    ) -> None:
        desc = worldfile.parse_world(
            {
                "name": name,
                "objects": list(objects),
                **({"base_map": "<grid>"} if base_map is not None else {}),
                **({"interior_point": list(interior_point)} if interior_point is not None else {}),
                **({"home": list(home)} if home is not None else {}),
            },
            source,
        )
        self._init(desc, base_map, source, None)

    def _init(
        self,
        desc: dict[str, Any],
        base_map: OccupancyGrid | None,
        source: str,
        base_file: str | None,
    ) -> None:
        try:
            self._core = _core.SimWorld(
                desc["name"],
                desc["objects"],
                base_map=base_map,
                interior_point=desc["interior_point"],
                home=desc["home"],
            )
        except WorldError as exc:
            raise WorldError(f"{source}: {exc}") from None
        self.source = source
        self._base_map_file: str | None = base_file

    @classmethod
    def _wrap(cls, core: _core.SimWorld, source: str) -> World:
        self = cls.__new__(cls)
        self._core = core
        self.source = source
        self._base_map_file = None
        return self

    @classmethod
    def builtin(cls, name: str) -> World:
        """A built-in world: one of :data:`BUILTIN_WORLDS` (the paper's room, docs/simulator.md)."""
        return cls._wrap(_core.SimWorld.builtin(name), f"<builtin {name}>")

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> World:
        """Loads a world file. Errors are :class:`sievemcl.WorldError` naming the file, the object
        index and the field (a bad ``base_map`` raises :class:`sievemcl.MapError`)."""
        desc = worldfile.read_world_file(path)
        base = OccupancyGrid.from_yaml(desc["base_map"]) if desc["base_map"] else None
        self = cls.__new__(cls)
        self._init(desc, base, str(path), desc["base_map"])
        return self

    @classmethod
    def from_grid(
        cls,
        grid: _core.OccupancyGrid,
        objects: Sequence[dict[str, Any]] = (),
        *,
        name: str = "grid",
        interior_point: tuple[float, float] | None = None,
        home: tuple[float, float, float] | None = None,
    ) -> World:
        """A world whose occupied cells (value >= 65) are exact, modeled squares, with
        ``objects`` (unmodeled obstacles, ``type: person`` walkers) on top."""
        return cls(
            name,
            objects,
            base_map=_as_grid(grid),
            interior_point=interior_point,
            home=home,
            source=f"<grid world {name}>",
        )

    @property
    def name(self) -> str:
        """The world's name."""
        return self._core.name

    @property
    def objects(self) -> list[dict[str, Any]]:
        """The objects as plain-geometry dicts, in index order."""
        return self._core.objects()

    @property
    def base_map(self) -> OccupancyGrid | None:
        """The base grid of a world built from one."""
        g = self._core.base_map
        return None if g is None else _as_grid(g)

    @property
    def interior_point(self) -> tuple[float, float] | None:
        """Free point whose connected free region stays free in the raster [m]."""
        return self._core.interior_point

    @property
    def home(self) -> tuple[float, float, float] | None:
        """Pose of the ``static`` path (x m, y m, yaw rad)."""
        return self._core.home

    def rasterize(self, resolution: float = 0.05) -> OccupancyGrid:
        """The modeled geometry as the localizer's map, ``resolution`` [m] per cell."""
        return _as_grid(self._core.rasterize(resolution))

    def cast(
        self,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        theta: npt.ArrayLike,
        max_range: float = 8.0,
        t: float = 0.0,
    ) -> npt.NDArray[np.float64]:
        """Exact ranges [m] from map-frame points along headings [rad] at time ``t`` [s]
        (arrays broadcast to (N,)); NaN where nothing is hit within ``max_range``. An origin
        inside an object raises :class:`sievemcl.WorldError` naming it."""
        xs, ys, ths = np.broadcast_arrays(
            np.asarray(x, dtype=np.float64),
            np.asarray(y, dtype=np.float64),
            np.asarray(theta, dtype=np.float64),
        )
        return self._core.cast(
            np.ascontiguousarray(xs.ravel()),
            np.ascontiguousarray(ys.ravel()),
            np.ascontiguousarray(ths.ravel()),
            float(max_range),
            float(t),
        )

    def object_positions(self, t: float = 0.0) -> npt.NDArray[np.float64]:
        """Reference points of all objects at time ``t`` [s], (N, 2) float64 [m]."""
        return self._core.object_positions(float(t))

    def to_dict(self) -> dict[str, Any]:
        """The world file document (plain YAML types)."""
        return worldfile.dump_world(
            {
                "name": self.name,
                "objects": self.objects,
                "base_map": self._base_map_file,
                "interior_point": self.interior_point,
                "home": self.home,
            }
        )

    def to_yaml(self, path: str | os.PathLike[str]) -> Path:
        """Writes the world as a world file. A world built from a grid also writes that grid
        beside it (``<stem>_base.yaml`` + ``.pgm``) and refers to it."""
        p = Path(path)
        desc = {
            "name": self.name,
            "objects": self.objects,
            "base_map": None,
            "interior_point": self.interior_point,
            "home": self.home,
        }
        base = self.base_map
        if base is not None:
            base_yaml = p.with_name(p.stem + "_base.yaml")
            base.to_yaml(base_yaml)
            desc["base_map"] = base_yaml.name
        return worldfile.write_world_file(desc, p)

    def __repr__(self) -> str:
        return f"World(name={self.name!r}, objects={len(self.objects)}, source={self.source!r})"


def load_world(world: World | str | os.PathLike[str]) -> World:
    """A :class:`World` from itself, a built-in name or a world file path."""
    if isinstance(world, World):
        return world
    if isinstance(world, str) and world in BUILTIN_WORLDS:
        return World.builtin(world)
    p = Path(world)
    if not p.exists():
        raise WorldError(
            f"{world}: no such world file, and not a built-in world {list(BUILTIN_WORLDS)}"
        )
    return World.from_yaml(p)


def _read_waypoint_file(p: Path) -> tuple[list[list[float]], str | None]:
    if p.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            doc = yaml.safe_load(p.read_text(encoding="utf-8"))
        except yaml.YAMLError as exc:
            raise ConfigError(f"{p}: not valid YAML: {exc}") from None
        mode = None
        if isinstance(doc, dict):
            unknown = sorted(set(doc) - {"waypoints", "mode"})
            if unknown:
                raise ConfigError(f"{p}: field `{unknown[0]}`: unknown key")
            mode = doc.get("mode")
            doc = doc.get("waypoints")
        if not isinstance(doc, list):
            raise ConfigError(f"{p}: field `waypoints`: expected a list of [x, y] points")
        pts = []
        for i, q in enumerate(doc):
            if (
                not isinstance(q, (list, tuple))
                or len(q) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in q)
            ):
                raise ConfigError(f"{p}: field `waypoints[{i}]`: expected [x, y], got {q!r}")
            pts.append([float(q[0]), float(q[1])])
        return pts, mode
    pts = []
    for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        try:
            if len(fields) != 2:
                raise ValueError
            pts.append([float(fields[0]), float(fields[1])])
        except ValueError:
            raise ConfigError(f"{p}: line {n}: expected two numbers 'x y', got {line!r}") from None
    return pts, None


def load_path(
    path: SimPath | str | os.PathLike[str] | npt.ArrayLike,
    world: World,
    mode: str | None = None,
) -> SimPath:
    """A :class:`SimPath` from itself, a built-in name (:data:`BUILTIN_PATHS`), a waypoint file
    (``.yaml``: a list of [x, y] or ``{waypoints: [...], mode: ...}``; otherwise text with
    'x y' or 'x, y' per line, '#' comments) or an (N, 2) array of waypoints [m]. ``mode``:
    'once' (default), 'loop' or 'back-and-forth' for waypoints."""
    if isinstance(path, _core.SimPath):
        return path
    if isinstance(path, (str, os.PathLike)):
        if isinstance(path, str) and path in BUILTIN_PATHS:
            return _core.SimPath.builtin(path, world._core)
        p = Path(path)
        if not p.exists():
            raise ConfigError(
                f"path: {path!s}: no such waypoint file, and not a built-in path "
                f"{list(BUILTIN_PATHS)}"
            )
        pts, file_mode = _read_waypoint_file(p)
        try:
            return _core.SimPath.waypoints(pts, mode or file_mode or "once")
        except ConfigError as exc:
            raise ConfigError(f"{p}: {exc}") from None
    arr = np.asarray(path, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ConfigError(f"path: waypoints must have shape (N, 2), got {arr.shape}")
    return _core.SimPath.waypoints([(float(a), float(b)) for a, b in arr], mode or "once")


class SimLog:
    """The in-memory record of one run (arrays are numpy, read-only views of one copy).

    Per scan (T rows): ``times`` (T,) [s]; ``true_poses`` (T, 3) ground truth map_from_base
    [x m, y m, yaw rad]; ``odom_poses`` (T, 3) odometry odom_from_base (identity at t = 0);
    ``ranges`` (T, M) float32 [m] (max-range readings are exactly ``range_max``);
    ``object_positions`` (T, N, 2) [m] reference point of every world object. Per odometry
    sample (K ≥ T rows): ``odom_times``, ``odom_stream``, ``true_stream``. Scan metadata:
    ``angle_min``, ``angle_increment``, ``range_min``, ``range_max`` [m, rad],
    ``base_from_laser`` (x, y, yaw). ``map``: the localizer's map (:class:`sievemcl.OccupancyGrid`).
    """

    def __init__(
        self,
        core: _core.SimLog,
        world: World,
        path: SimPath,
        config: dict[str, Any],
        seed: int,
        duration: float,
    ) -> None:
        self._core = core
        self.world = world
        self.path = path
        self.config = config
        self.seed = seed
        self.duration = duration
        self.times = _ro(core.times)
        self.true_poses = _ro(core.true_poses)
        self.odom_poses = _ro(core.odom_poses)
        self.ranges = _ro(core.ranges)
        self.odom_times = _ro(core.odom_times)
        self.odom_stream = _ro(core.odom_stream)
        self.true_stream = _ro(core.true_stream)
        self.object_positions = _ro(core.object_positions)
        self.angle_min: float = core.angle_min
        self.angle_increment: float = core.angle_increment
        self.range_min: float = core.range_min
        self.range_max: float = core.range_max
        self.base_from_laser: tuple[float, float, float] = core.base_from_laser
        self.map = _as_grid(core.map)

    def __len__(self) -> int:
        return len(self.times)

    @property
    def angles(self) -> npt.NDArray[np.float64]:
        """Beam angles in the laser frame [rad], (M,)."""
        k = np.arange(self.ranges.shape[1], dtype=np.float64)
        return np.asarray(self.angle_min + self.angle_increment * k, dtype=np.float64)

    def scan(self, i: int) -> _core.LaserScan:
        """Scan ``i`` as a :class:`sievemcl.LaserScan` (negative indices count from the end)."""
        return self._core.scan(i)

    def scans(self) -> Iterator[_core.LaserScan]:
        """Every scan as a :class:`sievemcl.LaserScan`, in time order."""
        for i in range(len(self)):
            yield self._core.scan(i)

    def __repr__(self) -> str:
        return (
            f"SimLog(world={self.world.name!r}, scans={len(self)}, beams={self.ranges.shape[1]}, "
            f"seed={self.seed})"
        )


def _ro(a: npt.NDArray[Any]) -> npt.NDArray[Any]:
    a.setflags(write=False)
    return a


def simulate(
    world: World | str | os.PathLike[str],
    path: SimPath | str | os.PathLike[str] | npt.ArrayLike = "figure8",
    duration: float = 60.0,
    seed: int = 0,
    *,
    path_mode: str | None = None,
    **config: Any,
) -> SimLog:
    """Simulates ``duration`` [s] of the robot following ``path`` in ``world``.

    ``world``: a :class:`World`, a built-in name (:data:`BUILTIN_WORLDS`) or a world file.
    ``path``: a built-in name (:data:`BUILTIN_PATHS`), a waypoint file, an (N, 2) array of
    waypoints [m] (``path_mode`` 'once' | 'loop' | 'back-and-forth') or a :class:`SimPath`.
    ``seed``: the same seed gives a bit-identical log. ``config`` (defaults in
    :data:`CONFIG_DEFAULTS`): ``speed`` [m/s], ``max_angular_speed`` [rad/s], ``lookahead`` [m],
    ``control_rate``/``odom_rate``/``scan_rate`` [Hz] (whole-number ratios), ``odom_alphas``
    (α1..α4 of the diff motion model), ``robot_radius`` [m], ``map_resolution`` [m],
    ``laser_fov`` [rad], ``laser_beams``, ``laser_range_min``/``laser_range_max`` [m],
    ``base_from_laser`` (x m, y m, yaw rad), ``laser_sigma`` [m], ``laser_p_dropout``,
    ``laser_p_short`` (probabilities), ``laser_lambda_short`` [1/m]; ``kidnap_time`` [s] and
    ``kidnap_pose`` (x m, y m, yaw rad), given together: the kidnapped robot, carried at that
    time to that pose without the odometry seeing it (``true_poses`` jump, ``odom_poses`` do
    not); put it down on or near the path, heading along it.

    Raises :class:`sievemcl.ConfigError` naming a bad key, :class:`sievemcl.WorldError` for a bad
    world or a collision (naming the object and the time).
    """
    unknown = sorted(set(config) - set(CONFIG_DEFAULTS))
    if unknown:
        raise ConfigError(
            f"invalid configuration `{unknown[0]}`: unknown key; expected one of "
            f"{sorted(CONFIG_DEFAULTS)}"
        )
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
        raise ConfigError(
            f"invalid configuration `seed`: expected an integer in [0, 2^64), got {seed!r}"
        )
    w = load_world(world)
    p = load_path(path, w, path_mode)
    full = {**CONFIG_DEFAULTS, **config}
    if full["kidnap_pose"] is not None:
        full["kidnap_pose"] = tuple(float(v) for v in full["kidnap_pose"])
    core = _core.simulate(w._core, p, float(duration), int(seed), **full)
    return SimLog(core, w, p, full, int(seed), float(duration))


#: Keyword arguments of :func:`slam_map` and their defaults (``MappingConfig::default()``).
MAPPING_DEFAULTS: dict[str, float] = {
    "translation_error": 0.02,
    "rotation_error": float(np.deg2rad(0.5)),
    "correlation_length": 2.0,
    "jitter_translation": 0.01,
    "jitter_rotation": float(np.deg2rad(0.2)),
    "occupied_threshold": 0.25,
    "max_range_free": 0.0,
}


def slam_map(log: SimLog, seed: int = 0, **mapping: float) -> OccupancyGrid:
    """An *imperfect* map of the world in ``log``, built the way a SLAM system builds one.

    The log's scans are integrated into an occupancy grid (gmapping's counting model, on the
    geometry of ``log.map``) at poses carrying a bounded, slowly varying registration error plus
    jitter — the residual error of a converged SLAM map, which thickens and doubles walls a
    little. The paper's localizer used a gmapping map; use this map, built from a mapping run
    in the world *without* its unmodeled objects, for the localizer. ``mapping`` (defaults in
    :data:`MAPPING_DEFAULTS`): ``translation_error`` [m] and ``rotation_error`` [rad]
    (stationary std-devs), ``correlation_length`` [m], ``jitter_translation`` [m],
    ``jitter_rotation`` [rad], ``occupied_threshold`` (hits/visits, gmapping's 0.25),
    ``max_range_free`` [m] (max-range beams mark free space up to it; 0 ignores them).
    Seeded: the same seed gives the same map.
    """
    unknown = sorted(set(mapping) - set(MAPPING_DEFAULTS))
    if unknown:
        raise ConfigError(
            f"invalid configuration `{unknown[0]}`: unknown key; expected one of "
            f"{sorted(MAPPING_DEFAULTS)}"
        )
    full = {**MAPPING_DEFAULTS, **mapping}
    return _as_grid(_core.map_from_log(log._core, int(seed), **full))
