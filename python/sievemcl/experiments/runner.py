"""Running a localizer over a recorded or simulated log.

The loop here is over *scans* (one ``Localizer.update`` per scan, in the Rust core); nothing in
Python touches individual beams or particles.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sievemcl import metrics
from sievemcl.config import Config
from sievemcl.files import write_text
from sievemcl.localizer import Estimate, Localizer

#: The header line of :meth:`RunResult.write_csv`.
CSV_HEADER = "time,x,y,yaw,var_x,var_y,var_yaw,converged,particles,fit"


@dataclass
class RunResult:
    """What one localization run produced, per scan (T rows) and in total."""

    #: Scan times [s], (T,).
    times: npt.NDArray[np.float64]
    #: Estimated map_from_base poses after each update call, (T, 3).
    estimates: npt.NDArray[np.float64]
    #: Ground-truth poses, (T, 3) (NaN where the log has none).
    truth: npt.NDArray[np.float64]
    #: Whether the filter ran an update at that scan (False: gated by update_min_d/a), (T,).
    updated: npt.NDArray[np.bool_]
    #: Whether the estimate was flagged converged, (T,).
    converged: npt.NDArray[np.bool_]
    #: Ray casts made by the whole run (the paper's computation metric).
    rays_cast: int
    #: Wall-clock time of the update calls [s].
    wall_time: float
    #: Settings the run used (config fields and run options).
    settings: dict[str, Any] = field(default_factory=dict)
    #: Diagonal of the estimate's covariance (x [m²], y [m²], yaw [rad²]) after each update
    #: call, (T, 3).
    covariance_diag: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    #: Particles after each update call, (T,).
    n_particles: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    #: Scan fit at the estimate (share of valid end points near the map's surfaces, NaN for a
    #: scan without valid readings), (T,).
    fit: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    #: Beam·particle evaluations of the observation model over the run: beams used × particles
    #: at each update (a ray cast each for the beam model, a field lookup each for the
    #: likelihood field): the computation metric of a model that casts no rays.
    beam_evaluations: int = 0

    @property
    def translation_errors(self) -> npt.NDArray[np.float64]:
        """Position error [m] per scan."""
        return metrics.translation_errors(self.estimates, self.truth)

    @property
    def rotation_errors(self) -> npt.NDArray[np.float64]:
        """Heading error [rad] per scan."""
        return metrics.rotation_errors(self.estimates, self.truth)

    def after(self, warmup: float) -> npt.NDArray[np.bool_]:
        """Mask of scans at least ``warmup`` [s] after the first one."""
        return self.times >= self.times[0] + warmup

    def summary(self) -> dict[str, Any]:
        """Figures of the run that need no ground truth: ``scans``, ``updates``,
        ``time_to_converged`` [s] from the first scan to the first converged one (None if
        never), ``converged_share`` of the scans, ``median_fit`` of the scans with a fit (NaN if
        none), ``scans_per_s`` over the update calls' wall-clock time and ``real_time_factor``
        (log duration over that time; NaN for a log of one instant)."""
        n = len(self.times)
        conv = np.flatnonzero(self.converged)
        fit = self.fit[np.isfinite(self.fit)] if len(self.fit) else np.zeros(0)
        span = float(self.times[-1] - self.times[0]) if n else 0.0
        wall = max(self.wall_time, 1e-12)
        return {
            "scans": n,
            "updates": int(self.updated.sum()),
            "time_to_converged": float(self.times[conv[0]] - self.times[0]) if conv.size else None,
            "converged_share": float(self.converged.mean()) if n else 0.0,
            "median_fit": float(np.median(fit)) if fit.size else math.nan,
            "scans_per_s": n / wall,
            "real_time_factor": span / wall if span > 0 else math.nan,
        }

    def write_csv(self, path: str | os.PathLike[str]) -> Path:
        """Writes one row per scan (``time,x,y,yaw,var_x,var_y,var_yaw,converged,particles,fit``:
        [s], [m], [m], [rad], the estimate's covariance diagonal [m², m², rad²], 0/1, the particle
        count, the scan fit or ``nan``) under a header line, atomically; returns the path.

        The time is written in the shortest form that reads back as the same float64 (epoch
        stamps keep their last bit, as a TUM file's 9 decimals keep them); x, y and yaw with 9
        decimals (1 nm, 1 nrad, as the TUM file), the variances with 9 significant digits (a
        relative 1e-9 of a quantity of any size) and the fit, a share of end points, with 4
        decimals.
        """
        p = Path(path)
        rows = [
            f"{float(t)!r},{x:.9f},{y:.9f},{a:.9f},{vx:.9g},{vy:.9g},{va:.9g},"
            f"{int(k)},{int(m)},{f:.4f}"
            for t, (x, y, a), (vx, vy, va), k, m, f in zip(
                self.times,
                self.estimates,
                self.covariance_diag,
                self.converged,
                self.n_particles,
                self.fit,
                strict=True,
            )
        ]
        text = CSV_HEADER + "\n" + "".join(r + "\n" for r in rows)
        write_text(p, text)
        return p


def run_log(
    log: Any,
    config: Config | Mapping[str, Any],
    *,
    init: str | tuple[tuple[float, float, float], npt.ArrayLike] = "global",
    grid: Any = None,
    on_scan: Callable[[int, Any, Estimate, Localizer], None] | None = None,
    on_start: Callable[[Localizer], None] | None = None,
) -> RunResult:
    """Runs a fresh localizer over every scan of ``log``.

    ``log``: anything with ``map`` (a :class:`sievemcl.OccupancyGrid`), ``odom_poses`` (T, 3),
    ``times`` (T,), ``true_poses`` (T, 3) and ``scan(i)`` — a :class:`sievemcl.sim.SimLog`, say.
    ``config``: a :class:`sievemcl.Config` or its keyword fields. ``init``: ``"global"``
    (uniform over free space, the paper's setting) or ``((x, y, yaw), covariance 3×3)``.
    ``grid``: the localizer's map, if not ``log.map`` (an imperfect, SLAM-built map, say).
    ``on_scan(i, scan, estimate, localizer)``: called after the update of scan ``i`` (a
    progress bar's step, a recorder's frame: :class:`sievemcl.progress.Progress`,
    :class:`sievemcl.viz.record.RunRecorder`); its time is not counted in ``wall_time``.
    ``on_start(localizer)``: called once after the initialisation, before the first scan (to
    build the ray caster with :meth:`Localizer.prepare` under a progress bar, say); its time is
    not counted either.
    """
    cfg = config if isinstance(config, Config) else Config(**dict(config))
    loc = Localizer(log.map if grid is None else grid, cfg)
    if init == "global":
        loc.init_global()
    elif isinstance(init, tuple) and len(init) == 2:
        pose, cov = init
        loc.init_pose(tuple(float(v) for v in pose), np.asarray(cov, dtype=np.float64))
    else:
        raise ValueError(f"init: expected 'global' or (pose, covariance), got {init!r}")
    if on_start is not None:
        on_start(loc)
    n = len(log.times)
    estimates = np.empty((n, 3))
    updated = np.zeros(n, dtype=bool)
    converged = np.zeros(n, dtype=bool)
    cov = np.empty((n, 3))
    n_particles = np.empty(n, dtype=np.int64)
    fit = np.empty(n)
    odom = np.asarray(log.odom_poses, dtype=np.float64)
    hooks = 0.0
    evaluations = 0
    start = time.perf_counter()
    for i in range(n):
        scan = log.scan(i)
        est = loc.update((odom[i, 0], odom[i, 1], odom[i, 2]), scan)
        estimates[i] = est.pose
        updated[i] = est.updated
        converged[i] = est.converged
        cov[i] = np.diagonal(est.covariance)
        n_particles[i] = est.n_particles
        fit[i] = est.fit
        if est.updated:
            evaluations += est.beams_used * est.n_particles
        if on_scan is not None:
            hook_start = time.perf_counter()
            on_scan(i, scan, est, loc)
            hooks += time.perf_counter() - hook_start
    wall = time.perf_counter() - start - hooks
    truth = np.asarray(log.true_poses, dtype=np.float64)
    return RunResult(
        times=np.asarray(log.times, dtype=np.float64),
        estimates=estimates,
        truth=truth,
        updated=updated,
        converged=converged,
        rays_cast=int(loc.rays_cast),
        wall_time=wall,
        settings=dict(cfg.to_dict()),
        covariance_diag=cov,
        n_particles=n_particles,
        fit=fit,
        beam_evaluations=evaluations,
    )


__all__ = ["CSV_HEADER", "RunResult", "run_log"]
