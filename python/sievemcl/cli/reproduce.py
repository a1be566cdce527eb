"""``sievemcl reproduce``: the paper's experiments in the built-in simulator, one command.

Writes the CSVs, figures and ``report.md`` into ``--out`` (created; if it exists, it must be an
empty directory, as for ``sievemcl simulate``: the files of two sweeps never mix), all of them
or, when one cannot be written, none.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
from typing import Any

from sievemcl.cli._common import (
    OUT_DIR_HELP,
    add_pool_arguments,
    check_scheduler,
    new_out_dir,
    staged_out_dir,
)
from sievemcl.progress import Progress


def run(args: argparse.Namespace) -> int:
    """Runs the reproduction and prints where the report is."""
    from sievemcl.experiments import paper

    out = new_out_dir(args.out)
    spec = paper.PRESETS["full" if args.full else "quick"]
    over: dict[str, Any] = {}
    if args.seeds is not None:
        if args.seeds < 1:
            raise SystemExit("sievemcl reproduce: error: --seeds must be >= 1")
        over["seeds"] = tuple(range(1, args.seeds + 1))
    if args.duration is not None:
        over["duration"] = args.duration
    if args.d is not None:
        over["d_values"] = tuple(sorted({0.0, *args.d}))
    if args.groups is not None:
        over["groups"] = tuple(args.groups)
    if args.paths is not None:
        over["paths"] = tuple(args.paths)
    if args.no_distance_filter:
        over["distance_filter"] = False
    if args.map is not None:
        over["map"] = args.map
    config = dict(spec.config)
    if args.combine is not None:
        config["combine"] = args.combine
    if args.model != "beam":
        # The sieve feeding the likelihood field: no ray casts, so no distance filter (it casts
        # every beam from every particle) and no caster. The field is the default one, the
        # surface field with its band measured from the scans, right on the SLAM-like map and
        # on `--map exact` alike (docs/config.md, deviation 8).
        config["laser_model_type"] = args.model
        config.pop("raycast_method", None)
        over["distance_filter"] = False
    if config != spec.config:
        over["config"] = config
    spec = dataclasses.replace(spec, **over)
    try:
        spec.validate()
    except ValueError as exc:
        raise SystemExit(f"sievemcl reproduce: error: {exc}") from None
    # The optional extras this sweep needs, before it starts: a missing one costs no run.
    if not args.no_figures:
        from sievemcl.experiments.plots import require_matplotlib

        require_matplotlib()
    check_scheduler(args.scheduler)
    n = len(paper.tasks_of(spec))
    print(
        f"sievemcl reproduce ({spec.name}): {n} runs, {len(spec.groups)} groups × "
        f"{len(spec.paths)} paths × {len(spec.seeds)} seed(s), {spec.duration:g} s each",
        flush=True,
    )

    with Progress(n, desc="reproduce", unit="run", quiet=args.quiet) as bar:

        def progress(i: int, total: int, r: dict[str, Any]) -> None:
            bar.update()
            if not args.quiet:
                bar.write(
                    f"  [{i:3d}/{total}] {r['group']:>6} {r['path']:>8} seed {r['seed']} "
                    f"{r['label']:>15}: trans {r['trans_err_mean']:.3f} m, rot "
                    f"{r['rot_err_mean']:.3f} rad, {r['rays_cast']} ray casts "
                    f"({r['wall_time']:.1f} s)"
                )

        with staged_out_dir(out) as staging:  # every file, or none
            staged = paper.reproduce(
                spec,
                staging,
                workers=args.workers,
                progress=progress,
                scheduler=args.scheduler,
                figures=not args.no_figures,
            )
    files = {k: out / Path(v).relative_to(staging) for k, v in staged.items()}
    print(f"report: {files['report']}" + (" (no figures: --no-figures)" if args.no_figures else ""))
    t1 = Path(files["table1"]).read_text().strip().splitlines()[1:]
    what = "ray casts" if args.model == "beam" else "beam evaluations"
    for line in t1:
        method, ours, theirs = line.split(",")
        if math.isfinite(float(ours)):
            print(f"  {what}, {method}: {float(ours):.3f} (paper {theirs})")
    return 0


#: The command's line in ``sievemcl --help``, and the text atop its own ``--help``.
HELP = "reproduce the paper's experiments in the built-in simulator"
DESCRIPTION = (
    "Runs the paper's sweep (3 obstacle groups × 2 paths × sieve distances, "
    "plus the distance filter) and writes CSVs, figures and report.md."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``sievemcl reproduce``'s arguments."""
    size = p.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="the quick size (default)")
    size.add_argument("--full", action="store_true", help="the full sweep (5 seeds, 16 d values)")
    p.add_argument(
        "--out",
        default="reproduction",
        help=f"output folder (default: %(default)s; {OUT_DIR_HELP})",
    )
    add_pool_arguments(
        p,
        "--workers",
        "run on a Dask cluster: a scheduler address (tcp://host:8786; its workers need "
        "this sievemcl version installed) or `local` for a Dask LocalCluster on this machine "
        "(default: the local process pool; needs `pip install 'sievemcl[dask]'`)",
    )
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (1..N)")
    p.add_argument("--duration", type=float, default=None, help="seconds per run")
    p.add_argument("--d", type=float, nargs="+", default=None, help="sieve distances [m]")
    p.add_argument("--groups", nargs="+", choices=("empty", "static", "moving"), default=None)
    p.add_argument("--paths", nargs="+", choices=("figure8", "c-shape"), default=None)
    p.add_argument("--no-distance-filter", action="store_true", help="skip the distance filter")
    p.add_argument(
        "--map",
        choices=("slam", "exact"),
        default=None,
        help="the localizer's map: SLAM-like (default, as the paper's gmapping map) or exact",
    )
    p.add_argument(
        "--combine",
        choices=("amcl", "product"),
        default=None,
        help="how the beam model combines beams: amcl's 1 + sum p^3 (default, what the paper's "
        "experiments ran in ROS amcl) or the product of the paper's equations",
    )
    p.add_argument(
        "--model",
        choices=("beam", "likelihood_field"),
        default="beam",
        help="the observation model the sieve feeds: the beam model (default, the paper's) or "
        "the likelihood field (no ray casts: no distance filter; the default surface field, its "
        "band measured from the scans)",
    )
    p.add_argument(
        "--no-figures",
        action="store_true",
        help="write the report without figures (no matplotlib needed)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no per-run lines and no progress bar (the bar shows only on a terminal)",
    )
