"""One simulator run: :func:`simulate` and the in-memory record it returns, :class:`SimLog`."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl import _core
from sievemcl.errors import ConfigError
from sievemcl.sim.paths import SimPath, load_path
from sievemcl.sim.world import World, _as_grid, load_world

__all__ = ["CONFIG_DEFAULTS", "SimLog", "simulate"]

#: Keyword arguments of :func:`simulate` and their defaults (``SimConfig::default()`` in Rust).
CONFIG_DEFAULTS: dict[str, Any] = dict(_core.sim_config_defaults())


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
        rec = core.record()
        self.times = _ro(rec["times"])
        self.true_poses = _ro(rec["true_poses"])
        self.odom_poses = _ro(rec["odom_poses"])
        self.ranges = _ro(rec["ranges"])
        self.odom_times = _ro(rec["odom_times"])
        self.odom_stream = _ro(rec["odom_stream"])
        self.true_stream = _ro(rec["true_stream"])
        self.object_positions = _ro(rec["object_positions"])
        self.angle_min: float = rec["angle_min"]
        self.angle_increment: float = rec["angle_increment"]
        self.range_min: float = rec["range_min"]
        self.range_max: float = rec["range_max"]
        self.base_from_laser: tuple[float, float, float] = rec["base_from_laser"]
        self.map = _as_grid(rec["map"])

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
