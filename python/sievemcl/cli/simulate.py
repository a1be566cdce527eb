"""``sievemcl simulate WORLD --path figure8 --out run``: a simulator run written to disk.

Writes into ``--out`` (created; if it exists, it must be an empty directory, as for
``sievemcl reproduce``; all the files or, when one cannot be written, none): ``map.yaml`` +
``map.pgm`` (the localizer's map), ``world.yaml`` (the world as simulated), ``truth.tum`` (the
true pose at every scan, on the bag's clock: sim time + 1 700 000 000 s), ``bag/`` (a ROS 2 bag
with ``/scan``, ``/odom``, ``/tf``, ``/tf_static``, ``/ground_truth``; needs ``pip install
sievemcl[bag]``) and ``run.png`` (world, map and driven path, with a legend).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sievemcl.cli._common import OUT_DIR_HELP, new_out_dir, staged_out_dir
from sievemcl.errors import ConfigError
from sievemcl.progress import Progress


def run(args: argparse.Namespace) -> int:
    """Runs the ``simulate`` subcommand."""
    from sievemcl.io.bag.write import DEFAULT_START_TIME
    from sievemcl.io.tum import write_tum
    from sievemcl.sim import BUILTIN_WORLDS, simulate

    out = new_out_dir(args.out)
    if not args.no_bag:
        try:
            import rosbags  # noqa: F401
        except ImportError:
            raise ConfigError(
                "--no-bag not given, but writing the bag needs the optional 'rosbags' package: "
                "pip install 'sievemcl[bag]'"
            ) from None
    config = {
        "speed": args.speed,
        "scan_rate": args.scan_rate,
        "odom_rate": args.odom_rate,
        "map_resolution": args.map_resolution,
        "laser_sigma": args.laser_sigma,
        "laser_p_dropout": args.laser_p_dropout,
        "laser_p_short": args.laser_p_short,
        "laser_beams": args.laser_beams,
        "laser_range_max": args.laser_range_max,
    }
    if args.odom_alphas is not None:
        config["odom_alphas"] = tuple(args.odom_alphas)
    log = simulate(
        args.world,
        path=args.path,
        duration=args.duration,
        seed=args.seed,
        path_mode=args.path_mode,
        **config,
    )
    with staged_out_dir(out) as staging:  # every file, or none
        log.map.to_yaml(staging / "map.yaml")
        log.world.to_yaml(staging / "world.yaml")
        # The truth at every scan, on the bag's clock: `sievemcl eval` compares an estimate of
        # `sievemcl localize run/bag` with it directly.
        write_tum(staging / "truth.tum", DEFAULT_START_TIME + log.times, log.true_poses)
        written = ["map.yaml", "map.pgm", "world.yaml", "truth.tum"]
        if not args.no_bag:
            from sievemcl.io.bag.write import write_bag

            with Progress(None, desc="writing the bag", unit="sample", quiet=args.quiet) as bar:
                write_bag(log, staging / "bag", progress=bar.callback())
            written.append("bag/")
        if not args.no_png:
            from sievemcl.sim.render import render_png

            render_png(log, staging / "run.png")
            written.append("run.png")
    name = args.world if args.world in BUILTIN_WORLDS else Path(args.world).name
    if not args.quiet:
        print(
            f"simulated {log.duration:g} s of {name} ({len(log)} scans, seed {log.seed}) "
            f"into {out}: {', '.join(written)}"
        )
    return 0


#: The command's line in ``sievemcl --help``, and the text atop its own ``--help``.
HELP = "simulate a run in a 2D world and write the map, the truth, a ROS 2 bag and a PNG"
DESCRIPTION = (
    "Simulate a differential-drive robot with a laser scanner in WORLD (a built-in world "
    "'paper-empty', 'paper-static', 'paper-moving', 'paper-person', or a world YAML "
    "file) and write the localizer's map, the true trajectory (truth.tum), a ROS 2 bag "
    "and a picture into --out."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``sievemcl simulate``'s arguments."""
    p.add_argument("world", metavar="WORLD", help="built-in world name or world YAML file")
    p.add_argument(
        "--path",
        default="figure8",
        help="figure8, c-shape, static, or a waypoint file (default figure8)",
    )
    p.add_argument(
        "--path-mode",
        choices=("once", "loop", "back-and-forth"),
        default=None,
        help="end behaviour of a waypoint path (default: the file's, else once)",
    )
    p.add_argument("--out", required=True, help=f"output folder ({OUT_DIR_HELP})")
    p.add_argument("--duration", type=float, default=60.0, help="simulated time [s] (60)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--speed", type=float, default=1.0, help="robot speed [m/s] (1.0)")
    p.add_argument("--scan-rate", type=float, default=10.0, help="scan rate [Hz] (10)")
    p.add_argument("--odom-rate", type=float, default=10.0, help="odometry rate [Hz] (10)")
    p.add_argument(
        "--odom-alphas",
        type=float,
        nargs=4,
        metavar=("A1", "A2", "A3", "A4"),
        default=None,
        help="diff motion model noise α1..α4 (0.005 0.001 0.005 0.001)",
    )
    p.add_argument("--map-resolution", type=float, default=0.05, help="map cell [m] (0.05)")
    p.add_argument("--laser-beams", type=int, default=181, help="beams per scan (181)")
    p.add_argument("--laser-range-max", type=float, default=8.0, help="max range [m] (8)")
    p.add_argument("--laser-sigma", type=float, default=0.01, help="range noise σ [m] (0.01)")
    p.add_argument(
        "--laser-p-dropout", type=float, default=0.0, help="max-range dropout probability (0)"
    )
    p.add_argument(
        "--laser-p-short", type=float, default=0.0, help="spurious short reading probability (0)"
    )
    p.add_argument("--no-bag", action="store_true", help="do not write the ROS 2 bag")
    p.add_argument("--no-png", action="store_true", help="do not draw run.png")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="print nothing but errors and warnings (no summary line, no progress bar; the bar "
        "shows only on a terminal)",
    )
