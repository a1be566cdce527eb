"""Trajectory error metrics for localization runs (vectorised numpy; no per-pose Python loops).

Poses are rows ``[x m, y m, yaw rad]`` in the map frame. Errors are computed between an estimated
and a ground-truth trajectory sampled at the same times (use :func:`interpolate_poses` to bring
one onto the other's time stamps).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sievemcl import se2
from sievemcl.evaluation import ErrorStats

#: Angles [rad] wrapped to (−π, π] (:func:`sievemcl.se2.wrap_angle`).
wrap_angle = se2.wrap_angle


def _poses(name: str, a: npt.ArrayLike) -> npt.NDArray[np.float64]:
    p = np.asarray(a, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name}: expected an (N, 3) array of [x, y, yaw], got shape {p.shape}")
    return p


def translation_errors(estimate: npt.ArrayLike, truth: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Euclidean position error [m] per pose: (N, 3), (N, 3) → (N,)."""
    e, t = _poses("estimate", estimate), _poses("truth", truth)
    if e.shape != t.shape:
        raise ValueError(f"estimate {e.shape} and truth {t.shape} differ in shape")
    return np.hypot(e[:, 0] - t[:, 0], e[:, 1] - t[:, 1])


def rotation_errors(estimate: npt.ArrayLike, truth: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Absolute heading error [rad] in [0, π] per pose: (N, 3), (N, 3) → (N,)."""
    e, t = _poses("estimate", estimate), _poses("truth", truth)
    if e.shape != t.shape:
        raise ValueError(f"estimate {e.shape} and truth {t.shape} differ in shape")
    return np.abs(se2.angle_diff(e[:, 2], t[:, 2]))


def interpolate_poses(
    times: npt.ArrayLike, poses: npt.ArrayLike, query: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """Poses linearly interpolated at ``query`` times (yaw along the shorter arc between
    neighbouring samples, :func:`sievemcl.se2.interpolate`).

    ``times`` (N,) strictly increasing [s]; ``poses`` (N, 3); ``query`` (Q,) within
    ``[times[0], times[-1]]`` (outside, the end poses are held). Returns (Q, 3).
    """
    t = np.asarray(times, dtype=np.float64)
    p = _poses("poses", poses)
    q = np.asarray(query, dtype=np.float64)
    if t.ndim != 1 or t.shape[0] != p.shape[0] or t.shape[0] == 0:
        raise ValueError(f"times {t.shape} must be (N,) matching poses {p.shape}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("times must be strictly increasing")
    return se2.interpolate(t, p, q.ravel())


@dataclass(frozen=True)
class ErrorSummary:
    """Statistics of a series of errors (unit as the errors)."""

    mean: float
    rmse: float
    median: float
    max: float
    count: int

    @classmethod
    def of(cls, errors: npt.ArrayLike) -> ErrorSummary:
        """Summary of a 1-D series; NaN entries are ignored. An empty series gives NaNs."""
        s = ErrorStats.of(errors, skip_nan=True)
        return cls(s.mean, s.rmse, s.median, s.max, s.count)


def convergence_index(errors: npt.ArrayLike, threshold: float, hold: int = 10) -> int | None:
    """First index from which the error stays below ``threshold`` for ``hold`` samples.

    Returns None if the error never does (a run that did not converge).
    """
    e = np.asarray(errors, dtype=np.float64).ravel()
    if hold < 1:
        raise ValueError(f"hold must be >= 1, got {hold}")
    below = e < threshold
    if below.size < hold:
        return None
    # Windowed count of samples below the threshold.
    window = np.convolve(below.astype(np.int64), np.ones(hold, dtype=np.int64), mode="valid")
    hits = np.flatnonzero(window == hold)
    return int(hits[0]) if hits.size else None


__all__ = [
    "ErrorSummary",
    "convergence_index",
    "interpolate_poses",
    "rotation_errors",
    "translation_errors",
    "wrap_angle",
]
