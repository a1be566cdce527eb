"""Running the sweep's tasks: one task (:func:`run_task`), and every task of a spec on a local
process pool or a Dask cluster (:func:`run_sweep`, on :func:`run_calls`, which runs any list of
calls there: ``sievemcl accuracy``'s runs too).

Runs are independent and seeded (see :mod:`sievemcl.experiments.paper`), so the results do not
depend on the executor, the number of workers or the order in which runs finish.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from functools import lru_cache
from typing import Any

import numpy as np

import sievemcl
from sievemcl import sim
from sievemcl.errors import ConfigError
from sievemcl.experiments.runner import run_log
from sievemcl.experiments.spec import GROUPS, LOST_THRESHOLD, PaperSpec, Task, tasks_of

__all__ = ["DASK_TIMEOUT", "run_calls", "run_sweep", "run_sweep_where", "run_task"]


@lru_cache(maxsize=8)
def _log(group: str, path: str, seed: int, duration: float) -> Any:
    return sim.simulate(GROUPS[group], path=path, duration=duration, seed=seed)


#: Offset of the mapping run's seed from the experiment's (the mapping log must differ).
_MAPPING_SEED = 100_000


@lru_cache(maxsize=8)
def _slam_map(path: str, seed: int, duration: float) -> Any:
    """The SLAM-like map of the room with its modeled objects only, mapped along ``path``."""
    mapping_log = sim.simulate(
        "paper-empty", path=path, duration=duration, seed=_MAPPING_SEED + seed
    )
    return sim.slam_map(mapping_log, seed=_MAPPING_SEED + seed)


def run_task(spec: PaperSpec, task: Task) -> dict[str, Any]:
    """Runs one task; returns its summary row plus per-scan error series."""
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
        "beam_evaluations": res.beam_evaluations,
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

    ``progress(done, total, result)`` is called in this process as each run finishes, in
    completion order (on the pool as on a cluster). The numbers are the same whatever the
    number of workers or where they ran: every run is seeded. Raises
    :class:`sievemcl.ConfigError` when Dask is missing, the scheduler cannot be reached or its
    workers lack sievemcl; a run that fails (on the pool or a worker) re-raises its exception
    with the run named.
    """
    return run_sweep_where(spec, workers, progress, scheduler, timeout)[0]


def run_sweep_where(
    spec: PaperSpec,
    workers: int | None,
    progress: Callable[[int, int, dict[str, Any]], None] | None,
    scheduler: str | None,
    timeout: float,
) -> tuple[list[dict[str, Any]], str]:
    """:func:`run_sweep`, plus where it ran (a phrase for the report: "on ...")."""
    spec.validate()
    tasks = tasks_of(spec)
    names = [f"{t.group}/{t.path}/seed{t.seed}/{t.label}" for t in tasks]
    return run_calls(
        run_task,
        [(spec, t) for t in tasks],
        names,
        workers=workers,
        progress=progress,
        scheduler=scheduler,
        timeout=timeout,
    )


def run_calls(
    fn: Callable[..., dict[str, Any]],
    calls: Sequence[tuple[Any, ...]],
    names: Sequence[str],
    *,
    workers: int | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    scheduler: str | None = None,
    timeout: float = DASK_TIMEOUT,
) -> tuple[list[dict[str, Any]], str]:
    """``fn(*call)`` for every call of ``calls``, on the executor :func:`run_sweep` describes
    (one process, a local pool of ``workers`` spawned processes, or Dask with ``scheduler``);
    returns the results in call order, and where they ran (a phrase: "on ...").

    ``fn`` must be a module-level function (pickled by name) and the calls' arguments
    picklable; ``names[i]`` names call ``i`` in the message of an exception it raises.
    ``progress(done, total, result)`` as for :func:`run_sweep`. :func:`run_sweep` and
    ``sievemcl accuracy`` (:mod:`sievemcl.experiments.accuracy`) run on it.
    """
    if len(names) != len(calls):
        raise ValueError(f"{len(calls)} calls but {len(names)} names")
    workers = max(1, min(workers or os.cpu_count() or 1, len(calls)))
    if scheduler is not None:
        return _run_on_dask(fn, calls, names, scheduler, workers, progress, timeout)
    results: list[dict[str, Any]] = []
    if workers == 1:
        for i, c in enumerate(calls):
            results.append(fn(*c))
            if progress:
                progress(i + 1, len(calls), results[-1])
        return results, "in one process"
    # `spawn`, not Linux's default `fork`: the library works in a forked child (issue 28;
    # tests/test_process.py), but a child forked from a process with threads (the progress
    # bar's, Dask's, a user's) inherits their locks as they were; a fresh interpreter does not.
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = {pool.submit(fn, *c): i for i, c in enumerate(calls)}
        try:
            finished = ((futures[f], f) for f in as_completed(futures))
            results = _in_call_order(finished, names, "in the local pool", progress)
        finally:
            for future in futures:
                future.cancel()
    return results, f"on a local pool of {workers} processes"


# --- Dask ----------------------------------------------------------------------------------


def _run_on_dask(
    fn: Callable[..., dict[str, Any]],
    calls: Sequence[tuple[Any, ...]],
    names: Sequence[str],
    scheduler: str,
    workers: int,
    progress: Callable[[int, int, dict[str, Any]], None] | None,
    timeout: float,
) -> tuple[list[dict[str, Any]], str]:
    try:
        import distributed
    except ImportError as exc:
        raise ConfigError(
            f"scheduler={scheduler!r} needs Dask: pip install 'sievemcl[dask]'"
        ) from exc

    cluster = None
    if scheduler == "local":
        # One thread per worker: each run already uses one core (threads=1 in its config), and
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
            return _gather_in_order(distributed, client, fn, calls, names, progress), where
    finally:
        if cluster is not None:
            cluster.close()


def _check_dask_workers(client: Any, address: str, timeout: float) -> int:
    """Waits for a worker, checks every worker's sievemcl version; returns the worker count."""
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
    fn: Callable[..., dict[str, Any]],
    calls: Sequence[tuple[Any, ...]],
    names: Sequence[str],
    progress: Callable[[int, int, dict[str, Any]], None] | None,
) -> list[dict[str, Any]]:
    """Submits one future per call; reports them as they finish, returns them in call order."""
    columns = [list(c) for c in zip(*calls, strict=True)]
    futures = client.map(fn, *columns, pure=True)
    index = {f.key: i for i, f in enumerate(futures)}
    try:
        finished = ((index[f.key], f) for f in distributed.as_completed(futures))
        return _in_call_order(finished, names, "on a Dask worker", progress)
    finally:
        # On an error, the other runs must not keep a shared cluster busy.
        client.cancel([f for f in futures if not f.done()])


def _in_call_order(
    finished: Iterable[tuple[int, Any]],
    names: Sequence[str],
    where: str,
    progress: Callable[[int, int, dict[str, Any]], None] | None,
) -> list[dict[str, Any]]:
    """The results of the futures ``finished`` yields as ``(call index, future)``, one per call
    of ``names``: reported as they finish (a progress bar then moves with the work, not with
    the slowest early run), returned in call order. A failure names its run and ``where``."""
    done: dict[int, dict[str, Any]] = {}
    for i, future in finished:
        try:
            done[i] = future.result()
        except Exception as exc:
            raise _named(exc, names[i], where) from exc
        if progress:
            progress(len(done), len(names), done[i])
    return [done[i] for i in range(len(names))]


def _named(exc: Exception, name: str, where: str) -> Exception:
    """``exc`` again, its message prefixed with the run that raised it and ``where``."""
    msg = f"run {name} failed {where}: {exc}"
    try:
        return type(exc)(msg)
    except Exception:
        return RuntimeError(msg)
