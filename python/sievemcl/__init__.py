"""sievemcl: fast, accurate 2D Monte Carlo localization with the adaptive beam sieve.

``import sievemcl`` also makes :mod:`sievemcl.io` and :mod:`sievemcl.sim` usable; neither
imports an optional extra (rosbags, matplotlib, dask) before it is needed.
"""

from __future__ import annotations

from sievemcl import _core, io, sim
from sievemcl.config import Config
from sievemcl.errors import (
    ArgumentError,
    ConfigError,
    LogError,
    MapError,
    ScanError,
    SievemclError,
    WorldError,
)
from sievemcl.localizer import Estimate, Hypothesis, Localizer, kld_sample_bound
from sievemcl.maps import OccupancyGrid
from sievemcl.models import (
    BeamModel,
    LikelihoodFieldModel,
    LikelihoodFieldProbModel,
    learn_beam_model,
)

LaserScan = _core.LaserScan
RayCaster = _core.RayCaster
ObservationModel = _core.ObservationModel
select_beams = _core.select_beams
peak_ratio = _core.peak_ratio

__version__: str = _core.__version__

__all__ = [
    "ArgumentError",
    "BeamModel",
    "Config",
    "ConfigError",
    "Estimate",
    "Hypothesis",
    "LaserScan",
    "LikelihoodFieldModel",
    "LikelihoodFieldProbModel",
    "Localizer",
    "LogError",
    "MapError",
    "ObservationModel",
    "OccupancyGrid",
    "RayCaster",
    "ScanError",
    "SievemclError",
    "WorldError",
    "io",
    "kld_sample_bound",
    "learn_beam_model",
    "peak_ratio",
    "select_beams",
    "sim",
    "__version__",
]
