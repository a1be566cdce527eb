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
"""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

#: Group name → built-in world.
GROUPS: dict[str, str] = {
    "empty": "paper-empty",
    "static": "paper-static",
    "moving": "paper-moving",
}
PATHS: tuple[str, ...] = ("figure8", "c-shape")

#: A scan whose translation error exceeds this [m] counts as "lost" (on a wrong mode, or not yet
#: on the right one).
LOST_THRESHOLD = 0.5

#: Table 1 of the paper: ray casts normalised to standard MCL.
PAPER_TABLE1 = {"standard": 1.0, "distance_filter": 1.994, "proposed": 0.12832}


@dataclass(frozen=True)
class PaperSpec:
    """What a reproduction runs. :data:`QUICK` and :data:`FULL` are the two presets."""

    name: str
    #: Sieve distances [m] swept; must contain 0 (the baseline of every normalisation).
    d_values: tuple[float, ...]
    #: Seeds; each gives one simulated log per group and path.
    seeds: tuple[int, ...]
    #: Simulated time per run [s].
    duration: float
    groups: tuple[str, ...] = tuple(GROUPS)
    paths: tuple[str, ...] = PATHS
    #: Fixed particle count (min = max; the paper: 1200).
    particles: int = 1200
    #: The proposed model's d in the trajectory comparison and Table 1 (the paper: 0.7).
    proposed_d: float = 0.7
    #: Seconds excluded from error averages while global localization converges.
    warmup: float = 5.0
    #: Also run the distance filter (trajectory figures, Table 1).
    distance_filter: bool = True
    #: The localizer's map: ``"slam"`` (built from a mapping run in the room without the
    #: unmodeled obstacles, with SLAM-like registration error: the paper used gmapping) or
    #: ``"exact"`` (the rasterised modeled objects).
    map: str = "slam"
    #: Simulated time of the mapping run [s] (``map="slam"``).
    mapping_duration: float = 40.0
    #: Localizer settings shared by every run (nav2 names), on top of the fixed ones.
    config: dict[str, Any] = field(
        default_factory=lambda: {
            "laser_model_type": "beam",
            # What the paper's experiments ran (ROS amcl's 1 + Σ p³); the CLI's
            # `--combine product` gives the product of the paper's equations.
            "combine": "amcl",
            "raycast_method": "bresenham",
            "laser_max_range": 8.0,
            # The filter settings the reproduction was run and recorded with (nav2's gates and
            # resampling, augmented-MCL recovery), not today's defaults (docs/config.md).
            "update_min_d": 0.25,
            "update_min_a": 0.2,
            "selective_resampling": False,
            "recovery_alpha_slow": 0.001,
            "recovery_alpha_fast": 0.1,
            "recovery_fit_threshold": 0.0,
        }
    )

    def validate(self) -> None:
        """Raises ``ValueError`` on an inconsistent spec."""
        if 0.0 not in self.d_values:
            raise ValueError("d_values must contain 0 (the baseline of every normalisation)")
        if any(d < 0 or not math.isfinite(d) for d in self.d_values):
            raise ValueError(f"d_values must be finite and >= 0, got {self.d_values}")
        unknown = [g for g in self.groups if g not in GROUPS]
        if unknown:
            raise ValueError(f"unknown group(s) {unknown}; expected some of {list(GROUPS)}")
        if not self.seeds:
            raise ValueError("at least one seed is needed")
        if self.map not in ("slam", "exact"):
            raise ValueError(f"map must be 'slam' or 'exact', got {self.map!r}")
        if self.duration <= self.warmup:
            raise ValueError(f"duration ({self.duration} s) must exceed warmup ({self.warmup} s)")


QUICK = PaperSpec(name="quick", d_values=(0.0, 0.2, 0.4, 0.7, 1.0, 1.5), seeds=(1,), duration=30.0)
FULL = PaperSpec(
    name="full",
    d_values=tuple(round(0.1 * i, 1) for i in range(16)),
    seeds=(1, 2, 3, 4, 5),
    duration=60.0,
)
PRESETS = {"quick": QUICK, "full": FULL}


@dataclass(frozen=True)
class Task:
    """One localization run of the sweep."""

    group: str
    path: str
    seed: int
    #: ``"sieve"`` (with ``d``; d = 0 is standard MCL) or ``"distance_filter"``.
    variant: str
    d: float

    @property
    def label(self) -> str:
        return "distance_filter" if self.variant == "distance_filter" else f"d={self.d:g}"


def tasks_of(spec: PaperSpec) -> list[Task]:
    """Every run of ``spec``, the most expensive first (better load balance on the pool)."""
    out = []
    for group in spec.groups:
        for path in spec.paths:
            for seed in spec.seeds:
                if spec.distance_filter:
                    out.append(Task(group, path, seed, "distance_filter", 0.0))
                out.extend(Task(group, path, seed, "sieve", d) for d in spec.d_values)
    # Cost falls with d; the distance filter costs about twice d = 0.
    return sorted(out, key=lambda t: (t.variant != "distance_filter", t.d))


@lru_cache(maxsize=8)
def _log(group: str, path: str, seed: int, duration: float) -> Any:
    from sievemcl import sim

    return sim.simulate(GROUPS[group], path=path, duration=duration, seed=seed)


#: Offset of the mapping run's seed from the experiment's (the mapping log must differ).
_MAPPING_SEED = 100_000


@lru_cache(maxsize=8)
def _slam_map(path: str, seed: int, duration: float) -> Any:
    """The SLAM-like map of the room with its modeled objects only, mapped along ``path``."""
    from sievemcl import sim

    mapping_log = sim.simulate(
        "paper-empty", path=path, duration=duration, seed=_MAPPING_SEED + seed
    )
    return sim.slam_map(mapping_log, seed=_MAPPING_SEED + seed)


def run_task(spec: PaperSpec, task: Task) -> dict[str, Any]:
    """Runs one task; returns its summary row plus per-scan error series."""
    from sievemcl.experiments.runner import run_log

    log = _log(task.group, task.path, task.seed, spec.duration)
    grid = _slam_map(task.path, task.seed, spec.mapping_duration) if spec.map == "slam" else None
    cfg = dict(spec.config)
    cfg.update(
        min_particles=spec.particles,
        max_particles=spec.particles,
        seed=task.seed,
        threads=1,
        beam_selection="distance_filter" if task.variant == "distance_filter" else "sieve",
        sieve_distance=task.d,
    )
    res = run_log(log, cfg, init="global", grid=grid)
    te, re = res.translation_errors, res.rotation_errors
    keep = res.after(spec.warmup)
    # Scans where the filter is on the right mode: their error measures tracking accuracy,
    # apart from which mode global localization settled on.
    tracked = keep & (te <= LOST_THRESHOLD)
    nan = float("nan")
    return {
        "group": task.group,
        "path": task.path,
        "seed": task.seed,
        "variant": task.variant,
        "d": task.d,
        "label": task.label,
        "trans_err_mean": float(te[keep].mean()),
        "rot_err_mean": float(re[keep].mean()),
        "trans_err_rmse": float(np.sqrt(np.mean(te[keep] ** 2))),
        "trans_err_final": float(te[-1]),
        "trans_err_all_mean": float(te.mean()),
        "rays_cast": res.rays_cast,
        "updates": int(res.updated.sum()),
        "converged_frac": float(res.converged[keep].mean()),
        "lost_frac": float((te[keep] > LOST_THRESHOLD).mean()),
        "trans_err_tracked": float(te[tracked].mean()) if tracked.any() else nan,
        "rot_err_tracked": float(re[tracked].mean()) if tracked.any() else nan,
        "wall_time": res.wall_time,
        "times": res.times,
        "trans_err": te,
        "rot_err": re,
    }


def _run_packed(args: tuple[PaperSpec, Task]) -> dict[str, Any]:
    return run_task(*args)


#: Seconds allowed to reach a Dask scheduler and to see its first worker.
DASK_TIMEOUT = 10.0


def run_sweep(
    spec: PaperSpec,
    *,
    workers: int | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    scheduler: str | None = None,
    timeout: float = DASK_TIMEOUT,
) -> list[dict[str, Any]]:
    """Runs every task of ``spec``; returns the dicts of :func:`run_task`, in task order.

    ``scheduler``: ``None`` (default) runs on a local process pool of ``workers`` processes
    (default: all cores); a Dask scheduler address (``"tcp://host:8786"``) runs on that
    cluster, whose workers must have the same sievemcl version installed (checked first);
    ``"local"`` starts a ``dask.distributed.LocalCluster`` of ``workers`` single-threaded
    worker processes for this sweep and closes it afterwards. Dask needs the ``dask`` extra.
    ``timeout`` [s]: how long to wait for the scheduler and its first worker.

    ``progress(done, total, result)`` is called as each run finishes (in completion order
    on a cluster). The numbers are the same whatever the number of workers or where they ran:
    every run is seeded. Raises :class:`sievemcl.ConfigError` when Dask is missing, the
    scheduler cannot be reached or its workers lack sievemcl; a run that fails on a worker
    re-raises its exception with the run named.
    """
    return _sweep(spec, workers, progress, scheduler, timeout)[0]


def _sweep(
    spec: PaperSpec,
    workers: int | None,
    progress: Callable[[int, int, dict[str, Any]], None] | None,
    scheduler: str | None,
    timeout: float,
) -> tuple[list[dict[str, Any]], str]:
    """:func:`run_sweep`, plus where it ran (a phrase for the report: "on ...")."""
    spec.validate()
    tasks = tasks_of(spec)
    workers = max(1, min(workers or os.cpu_count() or 1, len(tasks)))
    if scheduler is not None:
        return _run_on_dask(spec, tasks, scheduler, workers, progress, timeout)
    results: list[dict[str, Any]] = []
    if workers == 1:
        for i, t in enumerate(tasks):
            results.append(run_task(spec, t))
            if progress:
                progress(i + 1, len(tasks), results[-1])
        return results, "in one process"
    # `spawn`: the Rust thread pool of a parent must never be forked into a child.
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        for i, r in enumerate(pool.map(_run_packed, [(spec, t) for t in tasks])):
            results.append(r)
            if progress:
                progress(i + 1, len(tasks), r)
    return results, f"on a local pool of {workers} processes"


# --- Dask ----------------------------------------------------------------------------------


def _run_on_dask(
    spec: PaperSpec,
    tasks: Sequence[Task],
    scheduler: str,
    workers: int,
    progress: Callable[[int, int, dict[str, Any]], None] | None,
    timeout: float,
) -> tuple[list[dict[str, Any]], str]:
    from sievemcl.errors import ConfigError

    try:
        import distributed
    except ImportError as exc:
        raise ConfigError(
            f"scheduler={scheduler!r} needs Dask: pip install 'sievemcl[dask]'"
        ) from exc

    cluster = None
    if scheduler == "local":
        # One thread per worker: each run already uses one core (threads=1 in run_task), and
        # several runs in one process would share its lru_caches' memory, not its speed.
        cluster = distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            # The scheduler's HTTP server starts even without a dashboard: any free port, so
            # that a cluster already on the default 8787 does not clash with this one.
            dashboard_address=":0",
        )
        address = cluster.scheduler_address
    else:
        address = scheduler
    try:
        try:
            client = distributed.Client(address, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(
                f"cannot reach the Dask scheduler at {address} within {timeout:g} s ({exc})"
            ) from exc
        with client:
            n_workers = _check_dask_workers(client, address, timeout)
            where = (
                f"on a Dask LocalCluster of {n_workers} worker processes"
                if cluster is not None
                else f"on a Dask cluster at {address} ({n_workers} workers at the start)"
            )
            return _gather_in_order(distributed, client, spec, tasks, progress), where
    finally:
        if cluster is not None:
            cluster.close()


def _check_dask_workers(client: Any, address: str, timeout: float) -> int:
    """Waits for a worker, checks every worker's sievemcl version; returns the worker count."""
    import sievemcl
    from sievemcl.errors import ConfigError

    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError as exc:
        raise ConfigError(
            f"the Dask scheduler at {address} has no workers (waited {timeout:g} s)"
        ) from exc

    # Nested on purpose: a function that cannot be found by its qualified name is pickled by
    # value, so this probe unpickles on a worker where sievemcl itself is missing.
    def probe() -> str | None:
        try:
            import sievemcl
        except ImportError:
            return None
        return str(sievemcl.__version__)

    versions = client.run(probe)
    missing = sorted(w for w, v in versions.items() if v is None)
    if missing:
        raise ConfigError(
            f"sievemcl is not installed on Dask worker(s) {', '.join(missing)} of the scheduler "
            f"at {address}: install sievemcl {sievemcl.__version__} there"
        )
    wrong = sorted(f"{w} ({v})" for w, v in versions.items() if v != sievemcl.__version__)
    if wrong:
        raise ConfigError(
            f"Dask worker(s) {', '.join(wrong)} of the scheduler at {address} run another "
            f"sievemcl version than this client's {sievemcl.__version__}"
        )
    return len(versions)


def _gather_in_order(
    distributed: Any,
    client: Any,
    spec: PaperSpec,
    tasks: Sequence[Task],
    progress: Callable[[int, int, dict[str, Any]], None] | None,
) -> list[dict[str, Any]]:
    """Submits one future per task; reports them as they finish, returns them in task order."""
    futures = client.map(run_task, [spec] * len(tasks), list(tasks), pure=True)
    index = {f.key: i for i, f in enumerate(futures)}
    done: dict[int, dict[str, Any]] = {}
    try:
        for future in distributed.as_completed(futures):
            i = index[future.key]
            try:
                done[i] = future.result()
            except Exception as exc:
                raise _named(exc, tasks[i]) from exc
            if progress:
                progress(len(done), len(tasks), done[i])
    finally:
        # On an error, the other runs must not keep a shared cluster busy.
        client.cancel([f for f in futures if not f.done()])
    return [done[i] for i in range(len(tasks))]


def _named(exc: Exception, task: Task) -> Exception:
    """``exc`` again, its message prefixed with the run that raised it."""
    msg = (
        f"run {task.group}/{task.path}/seed{task.seed}/{task.label} failed on a Dask worker: {exc}"
    )
    try:
        return type(exc)(msg)
    except Exception:
        return RuntimeError(msg)


# --- aggregation ---------------------------------------------------------------------------


def _mean(rows: Sequence[dict[str, Any]], key: str) -> float:
    """Mean over rows, ignoring NaN (a run never localized has no tracked error)."""
    v = np.array([r[key] for r in rows], dtype=np.float64)
    v = v[~np.isnan(v)]
    return float(v.mean()) if v.size else float("nan")


def summarize(spec: PaperSpec, results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (group, path, variant): seed means and values normalised by d = 0 (Figs 5-10)."""
    out = []
    for group in spec.groups:
        for path in spec.paths:
            rows = [r for r in results if r["group"] == group and r["path"] == path]
            base = [r for r in rows if r["variant"] == "sieve" and r["d"] == 0.0]
            b_te, b_re, b_rc, b_tt = (
                _mean(base, k)
                for k in ("trans_err_mean", "rot_err_mean", "rays_cast", "trans_err_tracked")
            )
            labels = [f"d={d:g}" for d in spec.d_values]
            if spec.distance_filter:
                labels.append("distance_filter")
            for label in labels:
                sel = [r for r in rows if r["label"] == label]
                te, re, rc = (
                    _mean(sel, k) for k in ("trans_err_mean", "rot_err_mean", "rays_cast")
                )
                out.append(
                    {
                        "group": group,
                        "path": path,
                        "label": label,
                        "variant": sel[0]["variant"],
                        "d": sel[0]["d"],
                        "seeds": len(sel),
                        "trans_err_mean": te,
                        "rot_err_mean": re,
                        "rays_cast": rc,
                        "norm_trans_err": te / b_te,
                        "norm_rot_err": re / b_re,
                        "norm_computation": rc / b_rc,
                        "converged_frac": _mean(sel, "converged_frac"),
                        "lost_frac": _mean(sel, "lost_frac"),
                        "trans_err_tracked": _mean(sel, "trans_err_tracked"),
                        "rot_err_tracked": _mean(sel, "rot_err_tracked"),
                        "norm_trans_err_tracked": _mean(sel, "trans_err_tracked") / b_tt,
                    }
                )
    return out


def table1(spec: PaperSpec, summary: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Ray casts normalised to standard MCL, averaged over groups and paths (paper Table 1)."""
    prop = f"d={spec.proposed_d:g}"

    def norm(label: str) -> float:
        v = [s["norm_computation"] for s in summary if s["label"] == label]
        return float(np.mean(v)) if v else float("nan")

    return {"standard": 1.0, "distance_filter": norm("distance_filter"), "proposed": norm(prop)}


def claims(spec: PaperSpec, summary: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The paper's claims (NOTES.md §5), each checked against this sweep's numbers."""
    prop = f"d={spec.proposed_d:g}"
    cells = [(g, p) for g in spec.groups for p in spec.paths]

    def get(g: str, p: str, label: str, key: str) -> float:
        for s in summary:
            if s["group"] == g and s["path"] == p and s["label"] == label:
                return float(s[key])
        return float("nan")

    out = []
    below = [get(g, p, prop, "norm_trans_err") for g, p in cells]
    out.append(
        {
            "claim": f"translation error at d = {spec.proposed_d:g} is below standard MCL's",
            "holds": sum(v < 1.0 for v in below),
            "of": len(cells),
            "detail": ", ".join(
                f"{g}/{p}: {v:.2f}" for (g, p), v in zip(cells, below, strict=True)
            ),
        }
    )
    tracked = [get(g, p, prop, "norm_trans_err_tracked") for g, p in cells]
    out.append(
        {
            "claim": f"on localized scans only, the translation error at d = {spec.proposed_d:g} "
            "is below standard MCL's",
            "holds": sum(v < 1.0 for v in tracked),
            "of": len(cells),
            "detail": ", ".join(
                f"{g}/{p}: {v:.2f}" for (g, p), v in zip(cells, tracked, strict=True)
            ),
        }
    )
    positive = [d for d in spec.d_values if 0.0 < d <= 1.0]
    best = []
    for g, p in cells:
        errs = {d: get(g, p, f"d={d:g}", "norm_trans_err") for d in spec.d_values}
        best.append(min(errs, key=lambda d: errs[d]))
    out.append(
        {
            "claim": "the lowest translation error is reached at some 0 < d <= 1 m",
            "holds": sum(b in positive for b in best),
            "of": len(cells),
            "detail": ", ".join(
                f"{g}/{p}: best d = {b:g}" for (g, p), b in zip(cells, best, strict=True)
            ),
        }
    )
    comp = [get(g, p, prop, "norm_computation") for g, p in cells]
    out.append(
        {
            "claim": f"computation at d = {spec.proposed_d:g} is at most half of standard MCL's",
            "holds": sum(v <= 0.5 for v in comp),
            "of": len(cells),
            "detail": ", ".join(f"{g}/{p}: {v:.3f}" for (g, p), v in zip(cells, comp, strict=True)),
        }
    )
    if spec.distance_filter:
        wins, detail = 0, []
        for g in spec.groups:
            te = {
                lab: float(np.mean([get(g, p, lab, "trans_err_mean") for p in spec.paths]))
                for lab in ("d=0", "distance_filter", prop)
            }
            ok = te[prop] < te["d=0"] and te[prop] < te["distance_filter"]
            wins += ok
            detail.append(
                f"{g}: proposed {te[prop]:.3f} m, standard {te['d=0']:.3f} m, "
                f"distance filter {te['distance_filter']:.3f} m"
            )
        out.append(
            {
                "claim": "the proposed model has a lower trajectory error than standard MCL and "
                "the distance filter",
                "holds": wins,
                "of": len(spec.groups),
                "detail": "; ".join(detail),
            }
        )
    return out


# --- outputs -------------------------------------------------------------------------------

_RUN_COLUMNS = (
    "group",
    "path",
    "seed",
    "variant",
    "d",
    "trans_err_mean",
    "rot_err_mean",
    "trans_err_rmse",
    "trans_err_final",
    "trans_err_all_mean",
    "rays_cast",
    "updates",
    "converged_frac",
    "lost_frac",
    "trans_err_tracked",
    "rot_err_tracked",
    "wall_time",
)


def _write_csv(path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in columns})


def write_outputs(
    spec: PaperSpec,
    results: Sequence[dict[str, Any]],
    out_dir: Path,
    *,
    elapsed: float,
    ran_on: str | None = None,
) -> dict[str, Path]:
    """Writes runs.csv, summary.csv, table1.csv, errors.npz, the figures and report.md.

    ``ran_on``: where the runs executed, for the report header ("on a local pool of 2
    processes"); omitted when unknown.
    """
    from sievemcl.experiments import plots, report

    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize(spec, results)
    t1 = table1(spec, summary)
    checked = claims(spec, summary)
    files = {
        "runs": out_dir / "runs.csv",
        "summary": out_dir / "summary.csv",
        "table1": out_dir / "table1.csv",
        "errors": out_dir / "errors.npz",
        "spec": out_dir / "spec.json",
        "report": out_dir / "report.md",
    }
    _write_csv(files["runs"], results, _RUN_COLUMNS)
    _write_csv(files["summary"], summary, list(summary[0]))
    with open(files["table1"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "normalised_ray_casts", "paper"])
        for k, v in t1.items():
            w.writerow([k, f"{v:.5f}", PAPER_TABLE1[k]])
    series = {}
    for r in results:
        key = f"{r['group']}/{r['path']}/seed{r['seed']}/{r['label']}"
        series[key + "/times"] = r["times"]
        series[key + "/trans_err"] = r["trans_err"]
        series[key + "/rot_err"] = r["rot_err"]
    np.savez_compressed(files["errors"], **series)
    files["spec"].write_text(json.dumps(asdict(spec), indent=2) + "\n")
    figures = plots.write_figures(spec, summary, results, out_dir)
    files.update(figures)
    report.write_report(
        files["report"], spec, summary, t1, checked, figures, elapsed=elapsed, ran_on=ran_on
    )
    return files


def reproduce(
    spec: PaperSpec,
    out_dir: str | os.PathLike[str],
    *,
    workers: int | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    scheduler: str | None = None,
    timeout: float = DASK_TIMEOUT,
) -> dict[str, Path]:
    """Runs the sweep and writes every output into ``out_dir``; returns the written files.

    ``workers``, ``progress``, ``scheduler`` and ``timeout`` are those of :func:`run_sweep`.
    """
    start = time.perf_counter()
    results, ran_on = _sweep(spec, workers, progress, scheduler, timeout)
    return write_outputs(
        spec, results, Path(out_dir), elapsed=time.perf_counter() - start, ran_on=ran_on
    )


__all__ = [
    "DASK_TIMEOUT",
    "FULL",
    "GROUPS",
    "LOST_THRESHOLD",
    "PAPER_TABLE1",
    "PATHS",
    "PRESETS",
    "QUICK",
    "PaperSpec",
    "Task",
    "claims",
    "reproduce",
    "run_sweep",
    "run_task",
    "summarize",
    "table1",
    "tasks_of",
    "write_outputs",
]
