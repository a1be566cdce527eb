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
scans/s, the ray caster that ``raycast_method: auto`` chose, and with ground truth
(``--truth-topic``, ``--truth``) the errors over all scans and after convergence); ``--plot``
draws the run on the map, ``--record`` writes an MCAP file for Foxglove, and a progress bar
runs on a terminal; when the scans do not fit the map (median fit below
:data:`MIN_MEDIAN_FIT`) it ends with a warning and exit code 1.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sievemcl._format import seconds
from sievemcl.cli._common import accept_negative_numbers
from sievemcl.errors import ArgumentError, ConfigError
from sievemcl.files import all_or_none, check_outputs, derived_path, input_file
from sievemcl.io.detect import FORMATS

#: Below this median scan fit the run ends with a warning and exit code 1: fewer than half of
#: the end points lie near the map's surfaces (the core's ``CONVERGED_MIN_FIT``), which a right
#: pose in the right map does not give (wrong map, mounting pose, units or frame).
MIN_MEDIAN_FIT = 0.5


def csv_name(out: Path) -> str:
    """The name of the per-scan CSV beside the trajectory ``out``: ``est.tum`` → ``est.csv``
    (``est.csv`` → ``est.estimates.csv``)."""
    return out.stem + (".estimates" if out.suffix == ".csv" else "") + ".csv"


def _read_map(path: str) -> Any:
    from sievemcl.io import read_map

    try:
        return read_map(path)
    except ConfigError as exc:
        raise ConfigError(f"--map {exc}") from None


def _overrides(items: list[str]) -> dict[str, Any]:
    from sievemcl.config import parse_overrides

    return parse_overrides(items, "--set")


def _with_tum_truth(log: Any, path: str, max_diff: float) -> Any:
    """``log`` with ``true_poses`` from the TUM file at ``path``: each scan takes the reference
    pose nearest in time within ``max_diff`` [s] (NaN where none is)."""
    import dataclasses

    from sievemcl.evaluation import associate
    from sievemcl.io import read_tum

    if not (math.isfinite(max_diff) and max_diff >= 0):
        raise ConfigError(f"--truth-max-diff: expected a finite number >= 0 [s], got {max_diff}")
    ref_t, ref_p = read_tum(path)
    i, j = associate(np.asarray(log.times), ref_t, max_diff)
    if i.size == 0:
        raise ConfigError(
            f"--truth {path}: no pose within {max_diff} s of a scan (the log's times "
            f"{seconds(log.times[0])}-{seconds(log.times[-1])} s, the file's "
            f"{seconds(ref_t[0])}-{seconds(ref_t[-1])} s)"
        )
    truth = np.full((len(log.times), 3), np.nan)
    truth[i] = ref_p[j]
    return dataclasses.replace(log, true_poses=truth)


def _reader_options(args: argparse.Namespace) -> tuple[dict[str, Any], str | None]:
    """The log reader's keywords for the truth options, and a TUM file to associate, if any."""
    fmt = args.format
    if args.truth_topic is not None:
        if args.truth is not None:
            raise ConfigError("--truth-topic and --truth: give one of them")
        return {"truth_topic": args.truth_topic}, None
    if args.truth is None:
        return {}, None
    if args.truth == "laser_pose":
        return {"truth": "laser_pose"}, None
    if Path(args.truth).exists():
        try:  # a device, a FIFO or a folder is named for what it is, not "no such file"
            input_file(args.truth, ConfigError, "a TUM trajectory file")
        except ConfigError as exc:
            raise ConfigError(f"--truth {exc}") from None
        return {}, args.truth
    raise ConfigError(
        f"--truth {args.truth}: expected `laser_pose` (a corrected CARMEN log) or a TUM "
        f"trajectory file, and no such file exists (format {fmt})"
    )


def run(args: argparse.Namespace) -> int:
    """Localizes over the log and writes the trajectory; returns the exit code."""
    from sievemcl import Config
    from sievemcl.experiments import run_log
    from sievemcl.io import read_log, write_tum
    from sievemcl.progress import Progress

    # Every output is checked before the log is read, and written only if all can be.
    out = Path(args.out)
    csv_path = derived_path(out, csv_name(out))
    outputs = {"--out": out, "the CSV beside --out": csv_path}
    targets = check_outputs({**outputs, "--plot": args.plot, "--record": args.record})
    if args.plot is not None:
        from sievemcl.viz.plots import require_matplotlib

        require_matplotlib()
    if args.record is not None:
        from sievemcl.viz.record import _modules

        _modules()  # the [viz] extra, checked before the run
    # The configuration before the log: a bad parameter costs no reading.
    if args.params_node is not None and args.params is None:
        raise ConfigError("--params-node: names the node of a --params file; give --params")
    base = (
        Config.from_yaml(args.params, node=args.params_node).to_dict()
        if args.params is not None
        else {}
    )
    over = _overrides(args.set or [])
    if args.seed is not None:
        over["seed"] = args.seed
    cfg = Config(**{**base, **over})
    if args.first is not None and args.first < 1:
        raise ConfigError(f"--first must be >= 1, got {args.first}")
    kwargs, tum_truth = _reader_options(args)
    try:
        # With --first the log is read (and decompressed) only as far as those scans go.
        log = read_log(args.log, args.format, first=args.first, **kwargs)
    except TypeError as e:  # a truth keyword the log's reader does not take
        if not kwargs:
            raise
        what = "--truth-topic" if "truth_topic" in kwargs else "--truth laser_pose"
        raise ConfigError(
            f"{what}: {args.log} is not a log that carries it "
            f"({'ROS bags' if 'truth_topic' in kwargs else 'CARMEN logs'} only): {e}"
        ) from None
    if not args.quiet:
        for note in getattr(log, "notes", ()):
            print(f"{args.log}: note: {note}")
    if args.first is not None:
        log = log.subset(0, args.first)  # the odometry stream cut to the scans' span
    if tum_truth is not None:
        log = _with_tum_truth(log, tum_truth, args.truth_max_diff)
    grid = _read_map(args.map) if args.map is not None else None
    if grid is None and getattr(log, "map", None) is None:
        raise ConfigError(f"{args.log}: the log has no map; pass --map")
    init: Any = "global"
    if args.pose is not None:
        x, y, yaw = args.pose
        sxy, syaw = args.pose_std
        # Products, not **: a float ** that overflows raises OverflowError; this gives inf,
        # which init_pose reports as an ArgumentError naming `cov`.
        init = ((x, y, yaw), np.diag([sxy * sxy, sxy * sxy, syaw * syaw]))
    used_grid = grid if grid is not None else log.map
    n_scans = len(log.times)
    truth_all = np.asarray(log.true_poses, dtype=np.float64)
    has_truth = truth_all.shape == (n_scans, 3)
    choice: list[Any] = []
    localizers: list[Any] = []
    recorder = None
    if args.record is not None:
        from sievemcl.viz.record import RunRecorder

        recorder = RunRecorder(args.record, used_grid)
    try:
        with Progress(n_scans, desc="localize", unit="scan", quiet=args.quiet) as bar:

            def on_start(loc: Any) -> None:
                localizers.append(loc)
                choice.append(_prepare(loc, float(log.range_max), args.quiet))

            def on_scan(i: int, scan: Any, est: Any, loc: Any) -> None:
                if recorder is not None:
                    recorder.add(
                        float(log.times[i]),
                        est.pose,
                        est.covariance,
                        scan=scan,
                        particles=loc.particles,
                        truth=truth_all[i] if has_truth else None,
                        converged=est.converged,
                    )
                bar.update()

            try:
                res = run_log(
                    log,
                    cfg,
                    init=init,
                    grid=grid,
                    on_scan=on_scan,
                    on_start=on_start,
                )
            except ArgumentError as exc:
                # The initial pose is checked against the map as the run starts: say which
                # option it came from.
                flag = {"pose": "--pose", "cov": "--pose-std"}.get(exc.field or "")
                if flag is None or args.pose is None:
                    raise
                given = " ".join(
                    f"{v:g}" for v in (args.pose if flag == "--pose" else args.pose_std)
                )
                raise ConfigError(f"{flag} {given}: {exc}") from None
    except BaseException:
        if recorder is not None:
            recorder.abort()
        raise
    plotted = recorded = None
    with all_or_none():  # every output, or none of them
        recorded = recorder.close() if recorder is not None else None
        write_tum(out, res.times, res.estimates)
        if csv_path is not None:
            res.write_csv(csv_path)
        if args.plot is not None:
            from sievemcl.viz.plots import plot_run

            colour = {"fit": res.fit, "converged": None}[args.plot_colour]
            plotted = plot_run(
                args.plot,
                used_grid,
                res.estimates,
                score=colour,
                converged=res.converged,
                truth=res.truth,
                alternative=res.alternative,
                title=f"sievemcl localize: {'/'.join(Path(args.log).parts[-2:])}",
            )
    csv = (
        csv_path
        if csv_path is not None
        else f"not written (--out is {targets['--out'].describe()}: nothing goes beside it)"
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
        if choice and choice[0] is not None:
            c = choice[0]
            print(f"  ray casting: {c['reason']}")
        learnt = localizers[0].learnt if localizers else {}
        band = learnt.get("likelihood_field_surface_band_m")
        if band is not None:
            print(
                f"  likelihood field: the map's surfaces lie {band:.3f} m behind the obstacle "
                f"faces, as the converged scans measured them"
            )
        cx, cy = learnt.get("odom_centre_x_m", 0.0), learnt.get("odom_centre_y_m", 0.0)
        if cx or cy:
            print(
                f"  odometry: base_link lies {cx:.3f} m, {cy:.3f} m from the point the robot "
                f"turns about, as the turns on the spot measured it (odom_centre_std)"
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
        _print_truth(res, s)
    extra = "".join(
        f", {what}: {p}" for what, p in (("plot", plotted), ("recording", recorded)) if p
    )
    print(f"trajectory: {out}, per-scan estimates: {csv}{extra}")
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


def _prepare(loc: Any, range_max: float, quiet: bool) -> Any:
    """Builds the localizer's ray caster (the beam model's, the distance filter's) before the
    first scan, with a progress bar on a terminal when the build takes more than a second (the
    core reports table rows or orientations done); returns its choice (None: no caster)."""
    import threading

    from sievemcl.progress import Progress

    failure: list[BaseException] = []

    def build() -> None:
        try:
            loc.prepare(range_max)
        except BaseException as e:  # re-raised on the main thread
            failure.append(e)

    worker = threading.Thread(target=build, name="sievemcl-prepare")
    worker.start()
    worker.join(1.0)  # a bar only for a build that takes more than a second
    if worker.is_alive():
        with Progress(None, desc="ray-casting table", unit="row", quiet=quiet) as bar:
            while worker.is_alive():
                done, total = loc.build_progress
                if total:
                    bar.set(done, total)
                worker.join(0.1)
    if failure:
        raise failure[0]
    return loc.raycaster_choice


def _print_truth(res: Any, s: dict[str, Any]) -> None:
    """The errors against the log's ground truth: all scans with truth, and those from the
    first converged scan on."""
    truth = ~np.isnan(res.truth).any(axis=1)
    if not truth.any():
        return
    te, re = res.translation_errors, res.rotation_errors

    def line(mask: Any) -> str:
        t, r = te[mask], re[mask]
        return (
            f"translation {float(t.mean()):.3f} m mean, {float(np.median(t)):.3f} m median, "
            f"{float(t.max()):.3f} m max; rotation {float(r.mean()):.3f} rad mean"
        )

    print(f"  against the ground truth ({int(truth.sum())} scans): {line(truth)}")
    conv = np.flatnonzero(np.asarray(res.converged, dtype=bool))
    if conv.size:
        after = truth.copy()
        after[: conv[0]] = False
        if after.any():
            print(f"  after convergence ({int(after.sum())} scans): {line(after)}")
    else:
        print("  after convergence: never converged")


#: The command's line in ``sievemcl --help``, and the text atop its own ``--help``.
HELP = "run the localizer over a log (CARMEN, Wean Hall, ROS bag) and write a trajectory"
DESCRIPTION = (
    "Runs a fresh localizer over every scan of LOG and writes the estimate "
    "after each scan as a TUM trajectory. Initialisation is global unless --pose is given."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``sievemcl localize``'s arguments."""
    p.add_argument("log", help="the log file (plain or .gz), or a ROS bag (file or folder)")
    p.add_argument("--format", choices=FORMATS, default="auto", help="log format (default: auto)")
    p.add_argument("--map", help="map_server .yaml or BeeSoft .dat[.gz] map (else the log's)")
    p.add_argument("--params", help="amcl / nav2 parameter file (YAML)")
    p.add_argument(
        "--params-node",
        metavar="NAME",
        help="the node whose section of --params to read (default: amcl; with a namespace, "
        "robot1/amcl, to pick one of several)",
    )
    p.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override one parameter (repeatable)"
    )
    p.add_argument("--seed", type=int, default=None, help="the filter's random seed")
    p.add_argument(
        "--pose",
        type=float,
        nargs=3,
        metavar=("X", "Y", "YAW"),
        help="initial pose [m, m, rad] in the map frame (default: global localization); "
        "negative values in any form Python reads (-6.286e-05, -.5, -1E3)",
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
    p.add_argument(
        "--truth-topic",
        metavar="TOPIC",
        help="a bag's ground-truth topic (Odometry, PoseStamped or PoseWithCovarianceStamped "
        "in the map frame; the simulator's bags: /ground_truth)",
    )
    p.add_argument(
        "--truth",
        metavar="laser_pose|FILE.tum",
        help="ground truth: `laser_pose` (a corrected CARMEN log's laser poses) or a TUM "
        "trajectory file in the map frame, each scan taking the pose nearest in time within "
        "--truth-max-diff",
    )
    p.add_argument(
        "--truth-max-diff",
        type=float,
        default=0.02,
        metavar="S",
        help="the most seconds between a scan and its --truth FILE.tum pose (default: 0.02)",
    )
    p.add_argument(
        "--plot",
        metavar="PNG",
        help="draw the estimate on the map (and the truth, if any) into this PNG",
    )
    p.add_argument(
        "--plot-colour",
        choices=("fit", "converged"),
        default="fit",
        help="colour the --plot trajectory by the scan fit or by the converged flag (default: fit)",
    )
    p.add_argument(
        "--record",
        metavar="MCAP",
        help="write an MCAP recording for Foxglove (map, scans, particles, estimate, "
        "trajectory, truth); needs the [viz] extra",
    )
    p.add_argument(
        "--quiet", action="store_true", help="print only the output path; no progress bar"
    )
    accept_negative_numbers(p)  # --pose 1 2 -6.286e-05
