"""sievemcl: fast, accurate 2D Monte Carlo localization with the adaptive beam sieve."""

from __future__ import annotations

from sievemcl import _core
from sievemcl.errors import (
    ConfigError,
    LogError,
    MapError,
    ScanError,
    SievemclError,
    WorldError,
)
from sievemcl.maps import OccupancyGrid

LaserScan = _core.LaserScan

__version__: str = _core.__version__

__all__ = [
    "ConfigError",
    "LaserScan",
    "LogError",
    "MapError",
    "OccupancyGrid",
    "ScanError",
    "SievemclError",
    "WorldError",
    "__version__",
]
