"""``sievemcl eval EST.tum REF.tum``: absolute and relative pose error of a trajectory.

The definitions are evo's and the TUM benchmark's, on SE(2) (:mod:`sievemcl.evaluation`):
poses associated by time within ``--max-diff``; APE without alignment unless ``--align``
(a localizer's estimate is in the map frame already); RPE over ``--delta`` metres travelled or
seconds elapsed (``--delta-unit``), on evo's pairs. Prints RMSE, mean, median, std, min and max
of the translation [m] and rotation [rad] errors; ``--json`` writes them, ``--plot`` draws them.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from sievemcl.errors import ConfigError
from sievemcl.files import all_or_none, check_outputs, write_text


def run(args: argparse.Namespace) -> int:
    """Evaluates EST against REF; returns the exit code."""
    from sievemcl.evaluation import evaluate_files

    if not (math.isfinite(args.max_diff) and args.max_diff >= 0):
        raise ConfigError(f"--max-diff must be a finite number >= 0 [s], got {args.max_diff}")
    if not (math.isfinite(args.delta) and args.delta > 0):
        raise ConfigError(f"--delta must be a finite number > 0, got {args.delta}")
    check_outputs({"--json": args.json, "--plot": args.plot})  # before the work
    if args.plot is not None:
        # Before the work: a missing matplotlib is one line, not a traceback after it.
        from sievemcl.viz.plots import require_matplotlib

        require_matplotlib()
    ev = evaluate_files(
        args.estimate,
        args.reference,
        max_diff=args.max_diff,
        delta=args.delta,
        delta_unit=args.delta_unit,
        all_pairs=args.all_pairs,
        pairs_from="reference" if args.pairs_from_reference else "estimate",
        align=args.align,
    )
    n_est, n_ref = ev.counts
    if not args.quiet:
        aligned = "aligned in SE(2) (--align)" if ev.alignment is not None else "not aligned"
        print(
            f"{args.estimate} against {args.reference}: {ev.times.size} pose pairs "
            f"({n_est} estimated, {n_ref} reference poses, --max-diff {args.max_diff:g} s), "
            f"{aligned}"
        )
        if ev.alignment is not None:
            a = ev.alignment
            print(f"  ref_from_est: x {a[0]:.4f} m, y {a[1]:.4f} m, yaw {a[2]:.5f} rad")
        along = "the reference" if args.pairs_from_reference else "the estimate"
        kind = "all pairs" if args.all_pairs else "consecutive pairs"
        print(
            f"  RPE over {args.delta:g} {args.delta_unit} along {along}: {ev.pairs.shape[0]} {kind}"
        )
        print(ev.table())
    with all_or_none():  # both outputs, or neither
        if args.json is not None:
            text = json.dumps(ev.as_dict(), indent=2, allow_nan=False) + "\n"
            write_text(Path(args.json), text)
        if args.plot is not None:
            from sievemcl.viz.plots import plot_eval

            title = f"{Path(args.estimate).name} against {Path(args.reference).name}"
            plot_eval(ev, args.plot, title=title)
    if not args.quiet:
        for what, path in (("json", args.json), ("plot", args.plot)):
            if path is not None:
                print(f"{what}: {path}")
    return 0


#: The command's line in ``sievemcl --help``, and the text atop its own ``--help``.
HELP = "absolute and relative pose error of a TUM trajectory against a reference"
DESCRIPTION = (
    "Absolute (APE) and relative (RPE) pose error of the estimated trajectory "
    "EST against the reference REF, both TUM files, with evo's and the TUM benchmark's "
    "definitions on SE(2): translation [m] and rotation [rad], RMSE, mean, median, std, "
    "min, max."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``sievemcl eval``'s arguments."""
    p.add_argument("estimate", metavar="EST.tum", help="the estimated trajectory")
    p.add_argument("reference", metavar="REF.tum", help="the reference (ground truth)")
    p.add_argument(
        "--max-diff",
        type=float,
        default=0.01,
        metavar="S",
        help="largest time difference of an associated pose pair [s] (default: %(default)s)",
    )
    p.add_argument(
        "--delta",
        type=float,
        default=1.0,
        help="RPE pair length, in --delta-unit (default: %(default)s)",
    )
    p.add_argument(
        "--delta-unit",
        choices=("m", "s"),
        default="m",
        help="m: travelled distance; s: elapsed time (default: %(default)s)",
    )
    p.add_argument(
        "--all-pairs",
        action="store_true",
        help="RPE from every pose, not only consecutive pairs (evo's --all_pairs, pairs within "
        "10 %% of delta)",
    )
    p.add_argument(
        "--pairs-from-reference",
        action="store_true",
        help="choose the RPE pairs along the reference, not the estimate (evo's default)",
    )
    p.add_argument(
        "--align",
        action="store_true",
        help="align the estimate to the reference first (rigid SE(2), least squares on the "
        "positions); off by default: a localizer's estimate is in the map frame",
    )
    p.add_argument("--json", metavar="FILE", help="write the statistics as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="draw the trajectories and the errors")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
