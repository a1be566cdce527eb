"""``make soak``: the localizer for an hour over a looped simulated log, with map changes,
re-initialisations and kidnaps; RSS and update latency sampled every 10 s (issue 15).

The log is one simulated run (``paper-moving``: the room with unmodeled moving obstacles,
figure-8 path, 120 s, seed 1), replayed in a loop. The odometry stays continuous: each update
adds the log's own odometry increment of the scan it replays, so a wrap of the loop, or a kidnap,
moves the truth but never jumps the odometry. Events, scheduled by update count so that every
part of the run sees the same mix:

- every 7000 updates a **kidnap**: the replay jumps to a scan half the log away (the robot is
  carried elsewhere; the filter must notice and recover, augmented MCL);
- every 3000 updates a **re-initialisation**, alternately global (``init_global``) and at the
  true pose (``init_pose``, 0.3 m / 0.2 rad);
- every 11000 updates a **map change**: a new ``Localizer`` on the other map (the simulator's
  exact raster, or a SLAM-like map of the same world, ``sim.slam_map``), started at the current
  estimate: the old filter, its likelihood field and its tables are freed, the new ones built.

Every ``SOAK_INTERVAL`` seconds (10) a row goes to ``soak.csv``: the process's resident set
(``/proc/self/statm``), and per update in the interval the wall time (``time.perf_counter``)
and the CPU time (``time.process_time``: every thread of the process) as p50 / p99, the
particle count and the translation error. At the end ``soak.png`` draws them and
``soak.json`` holds the verdict:

- **memory**: RSS at the end (the largest of the last three samples) within 5 % of RSS after
  warm-up (the largest of the first three samples after ``SOAK_WARMUP``, default a tenth of
  the run, at least one interval): a leak grows without bound, allocator noise does not;
- **latency**: it fails when the p99 of the CPU time per update over the last fifth of the run
  after warm-up is more than 20 % above the first fifth's both raw and divided by the reference
  probe's median in each fifth (a slowdown that the machine's drift, as the probe measures it,
  does not explain). The **probe**: at every sample a fresh ``Localizer`` on the first map
  runs the same 100 updates (the log's first scans) and its median CPU time per update is
  recorded. Its work never changes, so its drift is the machine's (the neighbours' load on the
  shared caches and memory bus, the cores' clock), and the ratio keeps only what grows with the
  run's age (a structure growing, a cache filling). CPU time, not wall time: the machine is
  shared (2 cores, other agents building and testing), and wall time includes the time the
  process waited for a core, which depends on the neighbours; CPU time counts only the cycles
  this process ran. Even so a first hour showed the CPU time itself rise by about a quarter
  with the neighbours' load, the probe's with it: hence the ratio. The raw CPU-time drift and
  the wall-time p99s are recorded and drawn, not judged. The per-update times go into a fixed
  histogram per fifth (log-spaced bins 0.2 % wide, 1 µs to 100 s), not a list: a list of an
  hour's updates would itself grow the resident set by hundreds of MiB. One thread
  (``SOAK_THREADS``, default 1) keeps CPU time free of rayon's idle spinning.

Exit status 0 when both hold, 1 otherwise. ``SOAK_SECONDS`` (default 3600) sets the length;
``SOAK_OUT`` the output folder (default ``soak-out``). Run: ``make soak`` or
``python tools/soak.py``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

import sievemcl
from sievemcl import se2
from sievemcl.files import atomic_write, write_text

KIDNAP_EVERY, REINIT_EVERY, MAP_EVERY = 7000, 3000, 11000
#: Updates of the reference probe run at every sample (see the module docstring).
PROBE_UPDATES = 100
RSS_GROWTH_LIMIT = 0.05
P99_DRIFT_LIMIT = 0.20
COLUMNS = (
    "t_s",
    "updates",
    "rss_mib",
    "cpu_p50_ms",
    "cpu_p99_ms",
    "wall_p50_ms",
    "wall_p99_ms",
    "probe_cpu_p50_ms",
    "particles_mean",
    "error_median_m",
    "kidnaps",
    "reinits",
    "map_changes",
)


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


#: Bin edges of the latency histograms [ms]: 1 µs to 100 s, 0.2 % apart.
EDGES_MS = np.geomspace(1e-3, 1e5, int(math.log(1e8) / math.log(1.002)) + 1)


class Histogram:
    """Counts of per-update times [ms] in :data:`EDGES_MS` bins (fixed memory)."""

    def __init__(self) -> None:
        self.counts = np.zeros(len(EDGES_MS) + 1, dtype=np.int64)

    def add(self, values_ms: list[float]) -> None:
        if values_ms:
            idx = np.searchsorted(EDGES_MS, np.asarray(values_ms))
            self.counts += np.bincount(idx, minlength=len(self.counts))

    @property
    def total(self) -> int:
        return int(self.counts.sum())

    def quantile(self, q: float) -> float:
        """The ``q`` quantile [ms], to the bin (its upper edge; 0.2 %)."""
        n = self.total
        if n == 0:
            return math.nan
        k = int(np.searchsorted(np.cumsum(self.counts), math.ceil(q * n)))
        return float(EDGES_MS[min(k, len(EDGES_MS) - 1)])


@dataclass
class Verdict:
    """The two criteria of the module docstring and their figures."""

    rss_baseline_mib: float
    rss_final_mib: float
    rss_growth: float
    cpu_p99_first_ms: float
    cpu_p99_last_ms: float
    cpu_p99_drift: float
    probe_p50_first_ms: float
    probe_p50_last_ms: float
    normalised_p99_drift: float
    wall_p99_first_ms: float
    wall_p99_last_ms: float
    updates: int
    seconds: float
    memory_ok: bool
    latency_ok: bool

    @property
    def ok(self) -> bool:
        return self.memory_ok and self.latency_ok


def judge(
    rows: list[dict[str, float]],
    cpu: tuple[Histogram, Histogram],
    wall: tuple[Histogram, Histogram],
    warmup_s: float,
    updates: int,
) -> Verdict:
    """The verdict from the sampled rows and the CPU and wall time histograms of the first and
    the last fifth after warm-up (see the module docstring)."""
    after = [r for r in rows if r["t_s"] > warmup_s] or rows[-1:]
    base = max(r["rss_mib"] for r in after[:3])
    final = max(r["rss_mib"] for r in rows[-3:])
    growth = (final - base) / base
    first, last = cpu[0].quantile(0.99), cpu[1].quantile(0.99)
    drift = (last - first) / first if first > 0 else math.nan
    # The probe's median CPU time per update in each fifth: the first and the last fifth of the
    # rows after warm-up (one row per interval, so the same fifths as the histograms').
    fifth = max(len(after) // 5, 1)
    p_first = [r["probe_cpu_p50_ms"] for r in after[:fifth]]
    p_last = [r["probe_cpu_p50_ms"] for r in after[-fifth:]]
    pf = float(np.median(p_first)) if p_first else math.nan
    pl = float(np.median(p_last)) if p_last else math.nan
    norm = (last / pl) / (first / pf) - 1.0 if pf > 0 and pl > 0 and first > 0 else math.nan
    return Verdict(
        rss_baseline_mib=base,
        rss_final_mib=final,
        rss_growth=growth,
        cpu_p99_first_ms=first,
        cpu_p99_last_ms=last,
        cpu_p99_drift=drift,
        probe_p50_first_ms=pf,
        probe_p50_last_ms=pl,
        normalised_p99_drift=norm,
        wall_p99_first_ms=wall[0].quantile(0.99),
        wall_p99_last_ms=wall[1].quantile(0.99),
        updates=updates,
        seconds=float(rows[-1]["t_s"]) if rows else 0.0,
        memory_ok=bool(growth <= RSS_GROWTH_LIMIT),
        # A slowdown with age fails only when it shows both raw and against the probe: the
        # machine's own drift moves the probe (run 2's doubled while the filter's p99 stayed
        # flat), and a real slowdown cannot hide behind a probe that stayed put.
        latency_ok=bool(min(drift, norm) <= P99_DRIFT_LIMIT),
    )


def probe(grid: Any, cfg: Any, scans: list[Any], odom: np.ndarray, start: np.ndarray) -> float:
    """Median CPU time [ms] of :data:`PROBE_UPDATES` updates of a fresh localizer on the first
    scans of the log: the same work every time, so its drift is the machine's, not the run's."""
    loc = sievemcl.Localizer(grid, cfg)
    loc.init_pose(start, np.diag([0.01, 0.01, 0.01]))
    times = []
    for i in range(1, PROBE_UPDATES + 1):
        c0 = time.process_time()
        loc.update(odom[i], scans[i])
        times.append((time.process_time() - c0) * 1e3)
    return float(np.median(times))


def plot(rows: list[dict[str, float]], verdict: Verdict, warmup_s: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([r["t_s"] for r in rows]) / 60.0
    col = {k: np.array([r[k] for r in rows]) for k in COLUMNS}
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True, dpi=110)
    ax = axes[0]
    ax.plot(t, col["rss_mib"], color="tab:blue", label="RSS")
    ax.axhline(verdict.rss_baseline_mib * (1 + RSS_GROWTH_LIMIT), color="tab:red", ls=":",
               label=f"limit: +{RSS_GROWTH_LIMIT:.0%} of RSS after warm-up")  # fmt: skip
    ax.set_ylabel("resident set [MiB]")
    ax.set_title(
        f"soak: {verdict.seconds / 60:.1f} min, {verdict.updates} updates; RSS "
        f"{verdict.rss_growth:+.1%}, CPU p99 {verdict.cpu_p99_drift:+.1%} raw, "
        f"{verdict.normalised_p99_drift:+.1%} against the probe "
        f"({'pass' if verdict.ok else 'FAIL'})",
        fontsize=10,
    )
    ax = axes[1]
    ax.plot(t, col["cpu_p99_ms"], color="tab:orange", label="CPU time p99")
    ax.plot(t, col["cpu_p50_ms"], color="tab:orange", ls="--", lw=0.8, label="CPU time p50")
    ax.plot(t, col["wall_p99_ms"], color="tab:gray", lw=0.8, label="wall time p99")
    ax.plot(t, col["wall_p50_ms"], color="tab:gray", ls="--", lw=0.8, label="wall time p50")
    ax.plot(t, col["probe_cpu_p50_ms"], color="tab:brown", lw=0.8,
            label="reference probe, CPU p50 (a fresh filter)")  # fmt: skip
    ax.set_ylabel("per update [ms]")
    ax.set_yscale("log")
    ax = axes[2]
    ax.plot(t, col["error_median_m"], color="tab:green", label="median translation error")
    ax.set_yscale("log")
    ax.set_ylabel("error [m]")
    ax2 = ax.twinx()
    ax2.plot(t, col["particles_mean"], color="tab:purple", lw=0.8, label="particles (mean)")
    ax2.set_ylabel("particles")
    axes[-1].set_xlabel("time [min]")
    for a in axes:
        a.axvline(warmup_s / 60.0, color="black", lw=0.8, ls=":")
        a.grid(alpha=0.3)
    for a in (axes[0], axes[1]):
        a.legend(fontsize=8, loc="upper left")
    h1, l1 = axes[2].get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    axes[2].legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png"))
    plt.close(fig)


def main() -> int:
    seconds = float(os.environ.get("SOAK_SECONDS", "3600"))
    interval = float(os.environ.get("SOAK_INTERVAL", "10"))
    warmup = float(os.environ.get("SOAK_WARMUP", str(max(seconds / 10.0, interval))))
    threads = int(os.environ.get("SOAK_THREADS", "1"))
    out = Path(os.environ.get("SOAK_OUT", "soak-out"))
    out.mkdir(parents=True, exist_ok=True)

    log = sievemcl.sim.simulate("paper-moving", path="figure8", duration=120.0, seed=1)
    maps = [log.map, sievemcl.sim.slam_map(log, seed=2)]
    cfg = sievemcl.Config(
        max_particles=2000, min_particles=300, seed=5, threads=threads,
        update_min_d=0.05, update_min_a=0.05,
    )  # fmt: skip
    scans = list(log.scans())
    n = len(scans)
    odom_log, truth_log = np.asarray(log.odom_poses), np.asarray(log.true_poses)

    which = 0
    loc = sievemcl.Localizer(maps[which], cfg)
    loc.init_pose(truth_log[0], np.diag([0.01, 0.01, 0.01]))
    idx, odom = 0, odom_log[0].copy()
    counts = {"kidnaps": 0, "reinits": 0, "map_changes": 0}
    # First and last fifth of the time after warm-up.
    span = max(seconds - warmup, interval)
    fifths = ((warmup, warmup + span / 5), (seconds - span / 5, seconds))
    cpu_h, wall_h = (Histogram(), Histogram()), (Histogram(), Histogram())
    updates = 0
    rows: list[dict[str, float]] = []
    window: dict[str, list[float]] = {"cpu": [], "wall": [], "n": [], "err": []}
    csv_path = out / "soak.csv"
    f = open(csv_path, "w", newline="")  # noqa: SIM115 - streamed row by row, closed below
    writer = csv.DictWriter(f, fieldnames=list(COLUMNS))
    writer.writeheader()
    print(f"soak: {seconds:g} s, a row every {interval:g} s, warm-up {warmup:g} s -> {out}/")
    t0 = time.perf_counter()
    next_sample = t0 + interval
    k = 0
    try:
        while True:
            now = time.perf_counter()
            if now >= next_sample:
                probe_ms = probe(maps[0], cfg, scans, odom_log, truth_log[0])
                for j, (a, b) in enumerate(fifths):
                    # A window belongs to a fifth when it ends inside it (windows are short).
                    if a < now - t0 <= b + interval / 2:
                        cpu_h[j].add(window["cpu"])
                        wall_h[j].add(window["wall"])
                updates += len(window["cpu"])
                row = {
                    "t_s": now - t0,
                    "updates": len(window["cpu"]),
                    "rss_mib": _rss_bytes() / 2**20,
                    "cpu_p50_ms": float(np.percentile(window["cpu"], 50)),
                    "cpu_p99_ms": float(np.percentile(window["cpu"], 99)),
                    "wall_p50_ms": float(np.percentile(window["wall"], 50)),
                    "wall_p99_ms": float(np.percentile(window["wall"], 99)),
                    "probe_cpu_p50_ms": probe_ms,
                    "particles_mean": float(np.mean(window["n"])),
                    "error_median_m": float(np.median(window["err"])),
                    **counts,
                }
                rows.append(row)
                writer.writerow(row)
                f.flush()
                window = {key: [] for key in window}
                next_sample += interval
                if next_sample < time.perf_counter():  # the probe took long: skip, not burst
                    next_sample = time.perf_counter() + interval
                if now - t0 >= seconds:
                    break
            # Events, by update count.
            k += 1
            if k % KIDNAP_EVERY == 0:
                idx = (idx + n // 2) % n
                counts["kidnaps"] += 1
            if k % MAP_EVERY == 0:
                which = 1 - which
                est = loc.estimate.pose
                loc = sievemcl.Localizer(maps[which], cfg)
                loc.init_pose(est, np.diag([0.09, 0.09, 0.04]))
                counts["map_changes"] += 1
            elif k % REINIT_EVERY == 0:
                if (k // REINIT_EVERY) % 2:
                    loc.init_global()
                else:
                    loc.init_pose(truth_log[idx], np.diag([0.09, 0.09, 0.04]))
                counts["reinits"] += 1
            prev = idx
            idx = (idx + 1) % n
            # The log's own increment: a continuous odometry across wraps and kidnaps.
            step = se2.between(odom_log[prev], odom_log[idx]) if idx else np.zeros(3)
            odom = se2.compose(odom, step)
            c0, w0 = time.process_time(), time.perf_counter()
            est = loc.update(odom, scans[idx])
            w1, c1 = time.perf_counter(), time.process_time()
            window["cpu"].append((c1 - c0) * 1e3)
            window["wall"].append((w1 - w0) * 1e3)
            window["n"].append(est.n_particles)
            window["err"].append(float(np.hypot(*(np.asarray(est.pose)[:2] - truth_log[idx][:2]))))
    finally:
        f.close()

    verdict = judge(rows, cpu_h, wall_h, warmup, updates)
    write_text(out / "soak.json", json.dumps({**asdict(verdict), "ok": verdict.ok}, indent=2))
    plot(rows, verdict, warmup, out / "soak.png")
    print(
        f"soak: {verdict.updates} updates in {verdict.seconds:.0f} s; RSS "
        f"{verdict.rss_baseline_mib:.1f} -> {verdict.rss_final_mib:.1f} MiB "
        f"({verdict.rss_growth:+.2%}, limit +{RSS_GROWTH_LIMIT:.0%}); CPU p99 per update "
        f"{verdict.cpu_p99_first_ms:.2f} -> {verdict.cpu_p99_last_ms:.2f} ms "
        f"({verdict.cpu_p99_drift:+.1%} raw; the probe {verdict.probe_p50_first_ms:.3f} -> "
        f"{verdict.probe_p50_last_ms:.3f} ms; against it {verdict.normalised_p99_drift:+.1%}, "
        f"fails when both exceed +{P99_DRIFT_LIMIT:.0%}); wall p99 "
        f"{verdict.wall_p99_first_ms:.2f} -> {verdict.wall_p99_last_ms:.2f} ms (not judged); "
        f"{counts['kidnaps']} kidnaps, {counts['reinits']} re-initialisations, "
        f"{counts['map_changes']} map changes"
    )
    print(f"soak: {'PASS' if verdict.ok else 'FAIL'} ({out}/soak.csv, soak.png, soak.json)")
    return 0 if verdict.ok else 1


if __name__ == "__main__":
    sys.exit(main())
