#!/usr/bin/env python3
"""Evaluates `sievemcl localize` on the CMU Wean Hall logs, many seeds, and draws the runs.

    python docs/real_data/evaluate_wean.py [--seeds 1-10] [--set KEY=VALUE ...] [--jobs 2]
                                           [--out docs/real_data] [--tag NAME]

For every seed it runs what `sievemcl localize LOG --map wean.dat.gz --seed N` runs (the
default configuration plus the `--set` overrides, one thread per run; `real_time_factor` is
the log's duration over the wall-clock time of the update calls, `real_time_factor_cpu` over
the CPU time of the whole run, which does not depend on what else the machine runs):

- `robotdata1`, global localization, scored against `reference/robotdata1.txt` the way
  `shared/tools/score_reference.py` scores a TUM file (the valid reference rows of the last two
  thirds of the log; a row is right within 0.3 m and 0.1 rad);
- `robotdata1`, tracking from the reference's first pose (`--pose`, the CLI's default
  `--pose-std` 0.5 m, 0.3 rad);
- `robotdata3`, global localization: it has no reference, so the seeds are compared with each
  other (per scan, every seed within 0.3 m of the seeds' median position), and the converged
  flag is checked where they disagree;
- with `--starts 100,200,…`: `robotdata1`, global localization from those scans on (the log cut
  there, scored over the last two thirds of what remains): the same building and reference,
  other starting places, most of them in the aliased corridor.

It prints one table per run kind, writes `wean_<tag>.json` with every figure and draws
`wean_<log>_<tag>.png`: the trajectories of all seeds on the map (the reference in black), the
converged scans drawn solid, the others dotted. Needs numpy and matplotlib.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "cmu_wean_hall"
LOGS = ("robotdata1", "robotdata3")
TOL_XY, TOL_YAW = 0.3, 0.1


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b) + 1) if b else [int(a)])
    return out


def _overrides(items: list[str]) -> dict[str, Any]:
    import yaml

    out: dict[str, Any] = {}
    for item in items:
        k, _, v = item.partition("=")
        out[k.strip()] = yaml.safe_load(v)
    return out


def _start(kind: str) -> int:
    return int(kind.partition("@")[2] or 0)


def run_one(job: tuple[str, str, int, dict[str, Any], str]) -> dict[str, Any]:
    """One localization run; returns per-scan arrays as lists (picklable)."""
    from sievemcl import Config, io
    from sievemcl.experiments import run_log

    log_name, kind, seed, over, data = job
    d = Path(data)
    log = io.read_wean_log(d / f"{log_name}.log.gz")
    if _start(kind):
        log = log.subset(_start(kind), len(log.times))
    grid = io.read_wean_map(d / "wean.dat.gz")
    cfg = Config(**{**over, "seed": seed, "threads": 1})
    init: Any = "global"
    if kind == "tracking":
        ref = np.loadtxt(d / "reference" / f"{log_name}.txt", ndmin=2)
        init = (tuple(ref[0, 1:4]), np.diag([0.5**2, 0.5**2, 0.3**2]))
    t, cpu = time.perf_counter(), time.process_time()
    r = run_log(log, cfg, init=init, grid=grid)
    wall, cpu = time.perf_counter() - t, time.process_time() - cpu
    return {
        "log": log_name,
        "kind": kind,
        "seed": seed,
        "times": r.times.tolist(),
        "poses": r.estimates.tolist(),
        "converged": r.converged.tolist(),
        "fit": r.fit.tolist(),
        "n_particles": r.n_particles.tolist(),
        "update_wall": r.wall_time,
        "wall": wall,
        "cpu": cpu,
    }


def _steps(p: np.ndarray) -> np.ndarray:
    return np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))


def run_metrics(r: dict[str, Any]) -> dict[str, Any]:
    """Figures of one run that need no reference."""
    t = np.asarray(r["times"])
    p = np.asarray(r["poses"])
    c = np.asarray(r["converged"], dtype=bool)
    fit = np.asarray(r["fit"])
    n = len(t)
    steps = _steps(p)
    first = int(np.argmax(c)) if c.any() else None
    after = steps[first:] if first is not None else np.zeros(0)
    return {
        "seed": r["seed"],
        "time_to_converged_s": None if first is None else float(t[first] - t[0]),
        "converged_share": float(c.mean()),
        "converged_share_last_two_thirds": float(c[n // 3 :].mean()),
        "median_fit": float(np.nanmedian(fit)),
        "largest_step_m": float(steps.max()) if len(steps) else 0.0,
        "largest_step_once_converged_m": float(after.max()) if len(after) else 0.0,
        "scans_per_s": n / r["update_wall"],
        "real_time_factor": float(t[-1] - t[0]) / r["update_wall"],
        # CPU time of the whole run (one thread): what one core needs, whatever else the
        # machine runs at the time.
        "real_time_factor_cpu": float(t[-1] - t[0]) / r["cpu"],
        "max_particles_after_start": int(np.max(r["n_particles"][1:])) if n > 1 else 0,
    }


def reference_metrics(r: dict[str, Any], ref: np.ndarray) -> dict[str, Any]:
    """The scorer's figures (one estimate per scan, at the reference's time stamps)."""
    p = np.asarray(r["poses"])
    c = np.asarray(r["converged"], dtype=bool)
    n = len(ref)
    if len(p) != n or np.max(np.abs(np.asarray(r["times"]) - ref[:, 0])) > 0.05:
        raise SystemExit(f"{r['log']}: the estimates do not match the reference rows")
    valid = ref[:, 4] > 0
    scored = (np.arange(n) >= n // 3) & valid
    d = np.hypot(p[:, 0] - ref[:, 1], p[:, 1] - ref[:, 2])
    dyaw = np.abs((p[:, 2] - ref[:, 3] + math.pi) % (2 * math.pi) - math.pi)
    ok = (d <= TOL_XY) & (dyaw <= TOL_YAW)
    good, bad = valid & (d <= TOL_XY), valid & (d > 1.0)
    return {
        "within": float(ok[scored].mean()),
        "median_error_m": float(np.median(d[scored])),
        "p95_error_m": float(np.percentile(d[scored], 95)),
        "converged_where_within_0.3m": float(c[good].mean()) if good.any() else None,
        "scans_within_0.3m": int(good.sum()),
        "not_converged_where_over_1m": float((~c[bad]).mean()) if bad.any() else None,
        "scans_over_1m": int(bad.sum()),
        "_d": d,
    }


def agreement(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Seed agreement over the last two thirds: every seed within 0.3 m of the median position."""
    p = np.stack([np.asarray(r["poses"])[:, :2] for r in runs])
    c = np.stack([np.asarray(r["converged"], dtype=bool) for r in runs])
    n = p.shape[1]
    last = np.arange(n) >= n // 3
    med = np.median(p, axis=0)
    dev = np.hypot(p[..., 0] - med[:, 0], p[..., 1] - med[:, 1])
    agree = dev.max(axis=0) <= TOL_XY
    off = dev > 1.0
    return {
        "agree_last_two_thirds": float(agree[last].mean()),
        "per_seed_within_0.3m_of_median": [float(v) for v in (dev[:, last] <= TOL_XY).mean(1)],
        "not_converged_where_over_1m_from_median": float((~c[off]).mean()) if off.any() else None,
        "scans_over_1m_from_median": int(off.sum()),
    }


def draw(
    runs: list[dict[str, Any]], ref: np.ndarray | None, grid: Any, title: str, path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = np.asarray(grid.data)
    res = grid.resolution
    img = np.where(a == 100, 0.0, np.where(a == 0, 1.0, 0.8))
    pts = np.concatenate([np.asarray(r["poses"])[:, :2] for r in runs])
    if ref is not None:
        pts = np.concatenate([pts, ref[:, 1:3]])
    lo, hi = pts.min(0) - 4.0, pts.max(0) + 4.0
    span = hi - lo
    fig, ax = plt.subplots(figsize=(11, max(3.5, 11 * span[1] / span[0] + 1.2)), dpi=110)
    ax.imshow(
        img,
        origin="lower",
        extent=(0, a.shape[1] * res, 0, a.shape[0] * res),
        cmap="gray",
        vmin=0,
        vmax=1,
        interpolation="nearest",
    )
    cmap = plt.get_cmap("tab10")
    for k, r in enumerate(runs):
        p = np.asarray(r["poses"])
        c = np.asarray(r["converged"], dtype=bool)
        col = cmap(k % 10)
        ax.plot(p[:, 0], p[:, 1], ":", color=col, lw=0.7, alpha=0.8)
        pc = np.where(c[:, None], p[:, :2], np.nan)
        ax.plot(pc[:, 0], pc[:, 1], "-", color=col, lw=1.1, label=f"seed {r['seed']}")
    if ref is not None:
        ax.plot(ref[:, 1], ref[:, 2], "k--", lw=0.8, label="reference", zorder=5)
        ax.plot(ref[0, 1], ref[0, 2], "ko", ms=4, zorder=5)
    ax.plot([], [], ":", color="0.4", lw=0.7, label="not converged")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, ncol=6, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def table(rows: list[dict[str, Any]], cols: list[str]) -> str:
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DATA), help="the cmu_wean_hall folder")
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent))
    ap.add_argument("--tag", default="defaults")
    ap.add_argument("--no-tracking", action="store_true")
    ap.add_argument(
        "--starts",
        default="",
        help="robotdata1 scans to start global localization at, e.g. 100,300",
    )
    a = ap.parse_args()
    from sievemcl import io

    seeds = _seeds(a.seeds)
    over = _overrides(a.set)
    data = Path(a.data)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    kinds = [("robotdata1", "global"), ("robotdata3", "global")]
    if not a.no_tracking:
        kinds.insert(1, ("robotdata1", "tracking"))
    kinds += [("robotdata1", f"global@{int(k)}") for k in a.starts.split(",") if k.strip()]
    jobs = [(log, kind, s, over, str(data)) for log, kind in kinds for s in seeds]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        results = list(pool.map(run_one, jobs))
    ref = np.loadtxt(data / "reference" / "robotdata1.txt", ndmin=2)
    grid = io.read_wean_map(data / "wean.dat.gz")
    report: dict[str, Any] = {"overrides": over, "seeds": seeds, "runs": {}}
    print(f"{len(jobs)} runs in {time.perf_counter() - t0:.0f} s; overrides {over or 'none'}\n")
    for log, kind in kinds:
        runs = [r for r in results if r["log"] == log and r["kind"] == kind]
        rows = [run_metrics(r) for r in runs]
        key = f"{log}_{kind}"
        entry: dict[str, Any] = {"per_seed": rows}
        cols = [
            "seed",
            "time_to_converged_s",
            "converged_share",
            "median_fit",
            "largest_step_once_converged_m",
            "scans_per_s",
            "real_time_factor",
            "real_time_factor_cpu",
        ]
        if log == "robotdata1":
            rm = [reference_metrics(r, ref[_start(kind) :]) for r in runs]
            for row, m in zip(rows, rm, strict=True):
                row.update({k: v for k, v in m.items() if not k.startswith("_")})
            good = np.concatenate(
                [
                    np.asarray(r["converged"])[m["_d"] <= TOL_XY]
                    for r, m in zip(runs, rm, strict=True)
                ]
            )
            bad = np.concatenate(
                [np.asarray(r["converged"])[m["_d"] > 1.0] for r, m in zip(runs, rm, strict=True)]
            )
            entry["pooled"] = {
                "converged_where_within_0.3m": float(np.mean(good)) if len(good) else None,
                "not_converged_where_over_1m": float(np.mean(~bad.astype(bool)))
                if len(bad)
                else None,
                "scans_over_1m": int(len(bad)),
                "seeds_with_within_at_least_0.95": int(sum(m["within"] >= 0.95 for m in rm)),
            }
            cols[1:1] = ["within", "median_error_m", "p95_error_m", "largest_step_m"]
            cols += ["converged_where_within_0.3m", "not_converged_where_over_1m"]
        else:
            entry["agreement"] = agreement(runs)
        report["runs"][key] = entry
        print(f"## {key}\n")
        print(table(rows, cols))
        print()
        print(json.dumps({k: v for k, v in entry.items() if k != "per_seed"}, indent=1))
        print()
        if kind.startswith("global"):
            title = f"{log}, global localization, {len(runs)} seeds"
            if _start(kind):
                title += f", from scan {_start(kind)}"
            if over:
                title += f", {over}"
            at = f"_from{_start(kind)}" if _start(kind) else ""
            png = out / f"wean_{log}{at}_{a.tag}.png"
            r_ref = ref[_start(kind) :] if log == "robotdata1" else None
            draw(runs, r_ref, grid, title, png)
            print(f"figure: {png}\n")
    js = out / f"wean_{a.tag}.json"
    js.write_text(json.dumps(report, indent=1))
    print(f"figures in {out}; numbers in {js}")


if __name__ == "__main__":
    main()
