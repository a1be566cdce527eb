"""``sievemcl accuracy``: the accuracy suite on real logs (:mod:`sievemcl.experiments.accuracy`).

Writes ``results.md``, ``results.csv``, ``results.json`` and ``runs/`` (a trajectory and a
picture per run) into ``--out`` (created; if it exists, it must be an empty directory).
"""

from __future__ import annotations

import argparse
from typing import Any

from sievemcl.cli._common import OUT_DIR_HELP, add_pool_arguments, check_scheduler, new_out_dir
from sievemcl.progress import Progress


def run(args: argparse.Namespace) -> int:
    """Runs the suite and prints its table."""
    from sievemcl.experiments import accuracy

    out = new_out_dir(args.out)
    suite = accuracy.load_suite(
        args.suite, data=args.data, quick=args.quick, peer=False if args.no_peer else None
    )
    if not args.no_figures:
        from sievemcl.viz.plots import require_matplotlib

        require_matplotlib()
    check_scheduler(args.scheduler)
    if args.jobs is not None and args.jobs < 1:
        raise SystemExit("sievemcl accuracy: error: --jobs must be >= 1")
    n = len(suite.runs)
    print(
        f"sievemcl accuracy ({suite.name}{', quick' if suite.quick else ''}): {n} runs, data "
        f"under {suite.data_root}",
        flush=True,
    )
    for note in suite.notes:
        print(f"  note: {note}")
    with Progress(n, desc="accuracy", unit="run", quiet=args.quiet) as bar:

        def progress(i: int, total: int, r: dict[str, Any]) -> None:
            bar.update()
            if not args.quiet:
                w = r.get("within")
                score = "" if w is None else f"within {w:.3f}, median {r['median_err']:.3f} m, "
                bar.write(f"  [{i:3d}/{total}] {r['run']}: {score}{r['cpu_s']:.1f} s CPU")

        rows, where = accuracy.run_suite(
            suite, workers=args.jobs, scheduler=args.scheduler, progress=progress
        )
    files = accuracy.write_outputs(suite, rows, out, where=where, pictures=not args.no_figures)
    print(accuracy.markdown_table(rows), end="")
    print(f"table: {files['markdown']}, {files['csv']}, {files['json']}; runs: {out / 'runs'}")
    return 0


#: The command's line in ``sievemcl --help``, and the text atop its own ``--help``.
HELP = "run the accuracy suite: real logs against their reference trajectories"
DESCRIPTION = (
    "Runs every run of a suite file (logs, maps, references, seeds, "
    "configurations) as `sievemcl localize` does, scores each against its reference and "
    "writes a table (Markdown, CSV, JSON) and a picture per run."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``sievemcl accuracy``'s arguments."""
    p.add_argument("suite", help="the suite file (YAML; e.g. suites/real.yaml)")
    p.add_argument(
        "--out", default="accuracy", help=f"output folder (default: %(default)s; {OUT_DIR_HELP})"
    )
    p.add_argument(
        "--data",
        metavar="DIR",
        default=None,
        help="the data root the suite's paths are relative to (default: $SIEVEMCL_DATA, else "
        "the suite's data_root, else ../shared/data beside the repository)",
    )
    add_pool_arguments(
        p,
        "--jobs",
        "run on a Dask cluster, as `sievemcl reproduce --scheduler` (needs the [dask] extra)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="the first seed only and the first scans of each log (the suite's quick_first, "
        "default 600)",
    )
    p.add_argument("--no-peer", action="store_true", help="no amcl peer rows")
    p.add_argument("--no-figures", action="store_true", help="no pictures (no matplotlib needed)")
    p.add_argument("--quiet", action="store_true", help="no per-run lines and no progress bar")
