"""The library in the life of a process (issue 28, points 2 and 3): it works in a child forked
after the parent used it (Python's default start method on Linux: ``multiprocessing``,
``concurrent.futures``, pytest-xdist, web servers), and a daemon thread inside
``Localizer.update`` when the interpreter exits does not abort the process.

A hang fails the test (every child has a deadline) rather than blocking the suite."""

from __future__ import annotations

import multiprocessing as mp
import os
import subprocess
import sys
import textwrap
from typing import Any

import numpy as np
import pytest

import sievemcl
from conftest import walled_grid
from sievemcl import sim

METHODS = ("exact", "bresenham", "raymarch", "lut", "cddt", "pcddt")
MODELS = ("beam", "likelihood_field", "likelihood_field_prob")
#: Seconds a child may take for everything below (a few on a quiet machine).
DEADLINE = 120.0


def grid() -> sievemcl.OccupancyGrid:
    return walled_grid((60, 80), 0.1, np.s_[20:30, 15:22], np.s_[40:44, 50:70])


def scan_at(g: sievemcl.OccupancyGrid, pose: tuple[float, float, float]) -> sievemcl.LaserScan:
    angles = np.linspace(-np.pi / 2, np.pi / 2, 91)
    ranges = sievemcl.RayCaster(g, "exact", max_range=8.0).cast(np.array([pose]), angles)[0]
    return sievemcl.LaserScan(ranges, -np.pi / 2, np.pi / 90, 0.05, 8.0)


def localizer(g: sievemcl.OccupancyGrid, model: str, threads: int, **kw: Any) -> Any:
    cfg = sievemcl.Config(
        laser_model_type=model, threads=threads, min_particles=200, max_particles=400, **kw
    )
    return sievemcl.Localizer(g, cfg)


def track(loc: Any, g: sievemcl.OccupancyGrid, steps: int = 3) -> tuple[float, float, float]:
    """A few updates along x from (2, 3, 0): the final estimate."""
    est = None
    for k in range(steps):
        pose = (2.0 + 0.1 * k, 3.0, 0.0)
        est = loc.update(pose, scan_at(g, pose))
    assert est is not None
    return tuple(float(v) for v in est.pose)  # type: ignore[return-value]


def exercise(inherited: list[Any]) -> dict[str, Any]:
    """Every constructor and update of the library; the results, for the parent to compare."""
    out: dict[str, Any] = {}
    g = grid()
    poses = np.array([[2.0, 3.0, 0.0], [5.0, 2.0, 1.0], [3.0, 4.5, -2.0]])
    angles = np.linspace(-1.5, 1.5, 31)
    for method in METHODS:
        caster = sievemcl.RayCaster(g, method, max_range=6.0)
        out[f"cast {method}"] = caster.cast(poses, angles)
    scan = scan_at(g, (2.0, 3.0, 0.0))
    models = (sievemcl.BeamModel, sievemcl.LikelihoodFieldModel, sievemcl.LikelihoodFieldProbModel)
    for cls in models:
        out[cls.__name__] = cls().log_likelihood(g, poses, scan)
    for model in MODELS:
        for threads in (1, 2, 0):
            loc = localizer(g, model, threads, seed=3)
            loc.init_pose((2.0, 3.0, 0.0), np.diag([0.01, 0.01, 0.01]))
            out[f"{model} threads={threads}"] = track(loc, g)
    sel = localizer(g, "beam", 2, beam_selection="distance_filter", seed=3)
    sel.init_global()
    out["distance filter"] = track(sel, g, 2)
    for k, loc in enumerate(inherited):
        out[f"inherited {k}"] = track(loc, g)
    log = sim.simulate("paper-static", duration=1.0, seed=1)
    out["sim"] = log.true_poses[-1]
    out["slam map"] = int(np.count_nonzero(np.asarray(sim.slam_map(log).data) == 100))
    return out


def _child(conn: Any, inherited: list[Any]) -> None:
    try:
        conn.send(("ok", exercise(inherited)))
    except BaseException as exc:  # reported to the parent
        conn.send(("error", repr(exc)))
    finally:
        conn.close()


def _in_fork(inherited: list[Any]) -> dict[str, Any]:
    ctx = mp.get_context("fork")
    parent_end, child_end = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_child, args=(child_end, inherited))
    p.start()
    child_end.close()
    if not parent_end.poll(DEADLINE):
        p.kill()
        p.join()
        pytest.fail(f"the forked child hung (nothing after {DEADLINE:.0f} s)")
    status, value = parent_end.recv()
    p.join(30)
    assert status == "ok", value
    assert p.exitcode == 0
    return value  # type: ignore[no-any-return]


@pytest.mark.parametrize("threads", [1, 2])
def test_the_library_works_in_a_forked_child(threads: int) -> None:
    """A process that had built a Localizer and forked hung in the child at its first
    ``Localizer(...)``: the child waited for rayon's global pool, whose threads are not
    forked. Every constructor and update here runs in a child forked after the parent used
    every one of them, and gives the parent's results."""
    g = grid()
    # The parent uses everything first: rayon's pool, the filters' helper threads.
    parents = [localizer(g, m, threads, seed=3) for m in MODELS]
    for loc in parents:
        loc.init_pose((2.0, 3.0, 0.0), np.diag([0.01, 0.01, 0.01]))
        track(loc, g, 1)
    here = exercise([])
    there = _in_fork(parents)
    for key, value in here.items():
        np.testing.assert_array_equal(there[key], value, err_msg=key)
    # The inherited filters go on where they were, as the parent's own do.
    for k, loc in enumerate(parents):
        np.testing.assert_array_equal(there[f"inherited {k}"], track(loc, g), err_msg=str(k))


def test_a_fork_inside_a_process_pool_works() -> None:
    """concurrent.futures' default on Linux: a worker forked after the parent localized."""
    from concurrent.futures import ProcessPoolExecutor

    g = grid()
    loc = localizer(g, "likelihood_field", 2, seed=3)
    loc.init_pose((2.0, 3.0, 0.0), np.diag([0.01, 0.01, 0.01]))
    want = track(loc, g)
    with ProcessPoolExecutor(2, mp_context=mp.get_context("fork")) as pool:
        futures = [pool.submit(_pool_job) for _ in range(2)]
        got = [f.result(timeout=DEADLINE) for f in futures]
    assert got == [want, want]


def _pool_job() -> tuple[float, float, float]:
    g = grid()
    loc = localizer(g, "likelihood_field", 2, seed=3)
    loc.init_pose((2.0, 3.0, 0.0), np.diag([0.01, 0.01, 0.01]))
    return track(loc, g)


_DAEMON = """
import threading, time
import numpy as np
import sievemcl

data = np.zeros((60, 80), dtype=np.int8)
data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
data[20:30, 15:22] = 100
g = sievemcl.OccupancyGrid(data, 0.1)
angles = np.linspace(-np.pi / 2, np.pi / 2, 181)
ranges = sievemcl.RayCaster(g, "exact", max_range=8.0).cast(np.array([[2.0, 3.0, 0.0]]), angles)[0]
scan = sievemcl.LaserScan(ranges, -np.pi / 2, np.pi / 180, 0.05, 8.0)
cfg = sievemcl.Config(threads={threads}, max_particles=20000, min_particles=20000,
                      update_min_d=0.0, update_min_a=0.0)
loc = sievemcl.Localizer(g, cfg)
loc.init_global()
started = threading.Event()

def run():
    k = 0
    while True:
        loc.force_update()
        loc.update((2.0 + 1e-3 * k, 3.0, 0.0), scan)
        started.set()
        k += 1

for _ in range({workers}):
    threading.Thread(target=run, daemon=True).start()
started.wait()
time.sleep({sleep})
print("exiting", flush=True)
"""


@pytest.mark.parametrize("threads,workers", [(1, 1), (2, 1), (1, 3)])
def test_a_daemon_thread_inside_update_at_exit_does_not_abort(threads: int, workers: int) -> None:
    """The interpreter exiting while a daemon thread was inside ``Localizer.update`` killed the
    process with SIGABRT (``FATAL: exception not rethrown``, 3 runs of 3): at exit, Python ends
    such a thread when it takes the GIL back, by unwinding its stack, through the binding's
    Rust frames. Such a thread now waits instead, as Python 3.14 makes it. Three runs each,
    exit code 0 and nothing on stderr."""
    for k in range(3):
        code = _DAEMON.format(threads=threads, workers=workers, sleep=0.05 * (k + 1))
        r = subprocess.run(
            [sys.executable, "-c", textwrap.dedent(code)],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "PYTHONFAULTHANDLER": ""},
        )
        assert (r.returncode, r.stderr) == (0, ""), (k, r.returncode, r.stderr[-2000:])
        assert r.stdout == "exiting\n"
