"""``sievemcl localize``: run the localizer over a recorded log and write its trajectory.

The log is a CARMEN log (``FLASER``/``RLASER``/``ROBOTLASER1`` lines), a CMU Wean Hall robot
log or a ROS 1 / ROS 2 bag (:func:`sievemcl.io.read_bag`, default topics), told apart by
:func:`sievemcl.io.read_log` unless ``--format`` names it; the map is a
map_server YAML or a BeeSoft ``.dat`` map; the filter is configured from an amcl / nav2
parameter file and ``--set`` overrides. The estimate after every scan goes to a TUM
trajectory file (``timestamp x y z qx qy qz qw``), which evo and most SLAM tools read, and
beside it a CSV with every scan's estimate, covariance diagonal, ``converged`` flag, particle
count and scan fit (:meth:`sievemcl.experiments.RunResult.write_csv`). It prints the log
reader's notes and a summary (time to convergence, share of scans converged, median fit,
scans/s); when the scans do not fit the map (median fit below :data:`MIN_MEDIAN_FIT`) it ends
with a warning and exit code 1.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sievemcl.errors import ConfigError
from sievemcl.files import check_output
from sievemcl.io.detect import FORMATS

#: Below this median scan fit the run ends with a warning and exit code 1: fewer than half of
#: the end points lie near the map's surfaces (the core's ``CONVERGED_MIN_FIT``), which a right
#: pose in the right map does not give (wrong map, mounting pose, units or frame).
MIN_MEDIAN_FIT = 0.5


def _read_map(path: str) -> Any:
    from sievemcl import OccupancyGrid, io

    name = path.lower()
    if name.endswith((".yaml", ".yml")):
        return OccupancyGrid.from_yaml(path)
    if name.endswith((".dat", ".dat.gz")):
        return io.read_wean_map(path)
    raise ConfigError(f"--map {path}: expected a map_server .yaml or a BeeSoft .dat[.gz] map")


def _overrides(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except (yaml.YAMLError, RecursionError) as e:
            raise ConfigError(f"--set {item!r}: value is not valid YAML: {e}") from e
    return out


def run(args: argparse.Namespace) -> int:
    """Localizes over the log and writes the trajectory; returns the exit code."""
    from sievemcl import Config
    from sievemcl.experiments import run_log
    from sievemcl.io import read_log, write_tum

    check_output(args.out)  # a refused --out costs nothing
    log = read_log(args.log, args.format)
    if not args.quiet:
        for note in getattr(log, "notes", ()):
            print(f"{args.log}: note: {note}")
    if args.first is not None:
        if args.first < 1:
            raise ConfigError(f"--first must be >= 1, got {args.first}")
        log = log.subset(0, args.first)
    grid = _read_map(args.map) if args.map is not None else None
    if grid is None and getattr(log, "map", None) is None:
        raise ConfigError(f"{args.log}: the log has no map; pass --map")
    base = Config.from_yaml(args.params).to_dict() if args.params is not None else {}
    over = _overrides(args.set or [])
    if args.seed is not None:
        over["seed"] = args.seed
    cfg = Config(**{**base, **over})
    init: Any = "global"
    if args.pose is not None:
        x, y, yaw = args.pose
        sxy, syaw = args.pose_std
        # Products, not **: a float ** that overflows raises OverflowError; this gives inf,
        # which init_pose reports as an ArgumentError naming `cov`.
        init = ((x, y, yaw), np.diag([sxy * sxy, sxy * sxy, syaw * syaw]))
    res = run_log(log, cfg, init=init, grid=grid)
    out = Path(args.out)
    write_tum(out, res.times, res.estimates)
    csv = res.write_csv(
        out.with_name(out.stem + (".estimates" if out.suffix == ".csv" else "") + ".csv")
    )
    n = len(res.times)
    s = res.summary()
    if not args.quiet:
        last = res.estimates[-1]
        print(
            f"{args.log}: {n} scans, {int(res.updated.sum())} updates, "
            f"{res.rays_cast} ray casts, "
            f"{res.wall_time:.2f} s"
        )
        ttc = "never" if s["time_to_converged"] is None else f"{s['time_to_converged']:.1f} s"
        print(
            f"  converged after {ttc}, on {100.0 * s['converged_share']:.0f} % of the scans; "
            f"median fit {s['median_fit']:.2f}; {s['scans_per_s']:.0f} scans/s "
            f"({s['real_time_factor']:.0f}x real time)"
        )
        print(
            f"  final estimate: x {last[0]:.3f} m, y {last[1]:.3f} m, yaw {last[2]:.3f} rad"
            f" ({math.degrees(last[2]):.1f} deg)"
        )
        truth = ~np.isnan(res.truth).any(axis=1)
        if truth.any():
            te = res.translation_errors[truth]
            re = res.rotation_errors[truth]
            print(
                f"  against the log's ground truth ({int(truth.sum())} scans): translation "
                f"{float(te.mean()):.3f} m mean, rotation {float(re.mean()):.3f} rad mean"
            )
    print(f"trajectory: {out}, per-scan estimates: {csv}")
    if not s["median_fit"] >= MIN_MEDIAN_FIT:
        print(
            f"sievemcl: warning: the scans do not fit the map: median fit {s['median_fit']:.2f} "
            f"(share of end points within 0.2 m of the map's surfaces; a localized robot gives "
            f"0.7-1). Check the map, its resolution and origin, the log's units and the laser's "
            f"mounting pose.",
            file=sys.stderr,
        )
        return 1
    if s["time_to_converged"] is None:
        print("sievemcl: warning: the filter never converged on this log", file=sys.stderr)
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds the ``localize`` subcommand."""
    p = sub.add_parser(
        "localize",
        help="run the localizer over a log (CARMEN, Wean Hall, ROS bag) and write a trajectory",
        description="Runs a fresh localizer over every scan of LOG and writes the estimate "
        "after each scan as a TUM trajectory. Initialisation is global unless --pose is given.",
    )
    p.add_argument("log", help="the log file (plain or .gz), or a ROS bag (file or folder)")
    p.add_argument("--format", choices=FORMATS, default="auto", help="log format (default: auto)")
    p.add_argument("--map", help="map_server .yaml or BeeSoft .dat[.gz] map (else the log's)")
    p.add_argument("--params", help="amcl / nav2 parameter file (YAML)")
    p.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override one parameter (repeatable)"
    )
    p.add_argument("--seed", type=int, default=None, help="the filter's random seed")
    p.add_argument(
        "--pose",
        type=float,
        nargs=3,
        metavar=("X", "Y", "YAW"),
        help="initial pose [m, m, rad] in the map frame (default: global localization)",
    )
    p.add_argument(
        "--pose-std",
        type=float,
        nargs=2,
        default=(0.5, 0.3),
        metavar=("XY", "YAW"),
        help="std-devs of the initial pose [m, rad] (default: 0.5 0.3)",
    )
    p.add_argument("--first", type=int, default=None, help="use only the first N scans")
    p.add_argument("--out", default="trajectory.tum", help="output file (default: %(default)s)")
    p.add_argument("--quiet", action="store_true", help="print only the output path")
    p.set_defaults(func=run)
