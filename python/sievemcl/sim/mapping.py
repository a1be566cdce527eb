"""Imperfect, SLAM-like maps built from a simulator run: :func:`slam_map`."""

from __future__ import annotations

from sievemcl import _core
from sievemcl.maps import OccupancyGrid
from sievemcl.sim.run import SimLog
from sievemcl.sim.world import _as_grid

__all__ = ["MAPPING_DEFAULTS", "slam_map"]


#: Keyword arguments of :func:`slam_map` and their defaults (``MappingConfig::default()``).
MAPPING_DEFAULTS: dict[str, float] = dict(_core.mapping_config_defaults())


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
    full = {**MAPPING_DEFAULTS, **mapping}
    return _as_grid(_core.map_from_log(log._core, int(seed), **full))
