"""The paper's experiments (its section 6; ``NOTES.md`` §5), reproduced in the built-in simulator.

One sweep covers the three groups (no extra obstacles, 8 unmodeled stationary, 8 unmodeled
moving: the worlds ``paper-empty``, ``paper-static``, ``paper-moving``), both paths (``figure8``,
``c-shape``), a range of sieve distances ``d`` and, for the trajectory comparison and Table 1,
the distance filter of Fox, Burgard and Thrun (1999). Every run is global localization with a
fixed number of particles (1200, as in the paper) and the beam model.

Runs are independent and seeded: run ``(group, path, seed, variant)`` simulates the world with
``seed`` and seeds the filter with ``seed`` too, so every variant of one ``(group, path, seed)``
sees the same log and the same filter random streams (common random numbers: the comparison
between variants is not blurred by unrelated noise). They execute on a local process pool, or on
a Dask cluster when asked (``scheduler=``; the ``dask`` extra, and sievemcl installed on every
worker); results do not depend on the number of workers nor on where they ran.

Metrics (documented in the report): the translation error [m] and rotation error [rad] per scan
between the estimate and the ground truth, averaged over the scans after a warm-up (the first
``warmup`` seconds, where global localization is still converging, are excluded), then over
seeds; the computation is the number of ray casts. Figures 5-10 normalise each by its ``d = 0``
value for the same group and path, as the paper does.

The code is split by job: :mod:`.spec` (what runs: :class:`PaperSpec`, the presets, the
tasks), :mod:`.executors` (running tasks on a local process pool or on Dask), :mod:`.analysis`
(normalised summaries, Table 1, the claims) and :mod:`.outputs` (CSVs, figures, report). This
module is the entry point, :func:`reproduce`, and keeps every name importable from here.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sievemcl.experiments import spec as _spec
from sievemcl.experiments.analysis import claims, summarize, table1
from sievemcl.experiments.executors import DASK_TIMEOUT, run_sweep, run_sweep_where, run_task
from sievemcl.experiments.outputs import write_outputs
from sievemcl.experiments.plots import require_matplotlib
from sievemcl.experiments.spec import *  # noqa: F403 (re-exported: __all__ below)
from sievemcl.experiments.spec import PaperSpec


def reproduce(
    spec: PaperSpec,
    out_dir: str | os.PathLike[str],
    *,
    workers: int | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    scheduler: str | None = None,
    timeout: float = DASK_TIMEOUT,
    figures: bool = True,
) -> dict[str, Path]:
    """Runs the sweep and writes every output into ``out_dir``; returns the written files.

    ``workers``, ``progress``, ``scheduler`` and ``timeout`` are those of :func:`run_sweep`.
    ``figures``: draw the figures. They need matplotlib, which is checked before the first
    run (:class:`sievemcl.SievemclError` if it is missing); ``figures=False`` writes the report
    without them, saying so.
    """
    if figures:
        require_matplotlib()
    start = time.perf_counter()
    results, ran_on = run_sweep_where(spec, workers, progress, scheduler, timeout)
    return write_outputs(
        spec,
        results,
        Path(out_dir),
        elapsed=time.perf_counter() - start,
        ran_on=ran_on,
        figures=figures,
    )


__all__ = [
    "DASK_TIMEOUT",
    "claims",
    "reproduce",
    "run_sweep",
    "run_task",
    "summarize",
    "table1",
    "write_outputs",
]
# Every name of :mod:`.spec` too (imported above), listed in one place: its ``__all__``.
__all__ += _spec.__all__
