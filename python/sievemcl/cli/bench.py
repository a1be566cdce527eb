"""``sievemcl bench``: full-update timings side by side with nav2_amcl (the PyPI ``amcl`` peer,
``pip install 'sievemcl[bench]'``), on the synthetic room and the shared real maps.

See :mod:`sievemcl.bench` for what is measured and how. Prints a Markdown table; ``--json``
writes the raw figures too.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from dataclasses import asdict
from pathlib import Path

from sievemcl.errors import ConfigError
from sievemcl.files import check_outputs, write_text


def run(args: argparse.Namespace) -> int:
    """Runs the ``bench`` subcommand."""
    from sievemcl import __version__
    from sievemcl.bench import (
        DEFAULT_MAPS,
        LF_REFERENCE,
        format_table,
        machine_line,
        run_bench,
        shared_maps_dir,
    )

    check_outputs({"--json": args.json})  # before the work
    cap = os.environ.get("SIEVEMCL_MAX_ISA")
    if cap is not None and cap not in ("avx512f", "avx2", "portable"):
        raise ConfigError(
            f"SIEVEMCL_MAX_ISA={cap!r}: must be 'avx512f', 'avx2' or 'portable' (the widest "
            "instruction set the kernels may use)"
        )
    maps = args.map or (["room"] if args.quick else list(DEFAULT_MAPS))
    if not args.map and shared_maps_dir() is None:
        maps = ["room"]
        print("sievemcl: note: shared maps not found; benchmarking the synthetic room only "
              "(set SIEVEMCL_SHARED_DATA)", file=sys.stderr)  # fmt: skip
    elif not args.map:
        d = shared_maps_dir()
        maps = [m for m in maps if m == "room" or (d is not None and (d / f"{m}.yaml").is_file())]
    kw = dict(
        particles=args.particles,
        lf_particles=args.lf_particles,
        max_beams=args.beams,
        lf_beams=args.lf_beams,
        updates=5 if args.quick else args.updates,
        peer=not args.no_peer,
        threads=not args.no_threads,
    )
    quiet = args.quiet or not sys.stderr.isatty()

    def say(msg: str) -> None:
        if not quiet:
            print(f"  {msg}", file=sys.stderr)

    rows = run_bench(maps, args.models, progress=say, **kw)  # type: ignore[arg-type]
    print(f"sievemcl {__version__} bench on {platform.machine()} ({platform.processor() or '?'}), "
          f"python {platform.python_version()}")  # fmt: skip
    print(machine_line())
    print()
    print(format_table(rows))
    print(f"Likelihood-field reference: {LF_REFERENCE}.")
    if args.json is not None:
        write_text(Path(args.json), json.dumps([asdict(r) for r in rows], indent=1))
    return 0


#: The command's line in ``sievemcl --help``, and the text atop its own ``--help``.
HELP = "full-update benchmark against nav2_amcl"
DESCRIPTION = __doc__


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``sievemcl bench``'s arguments."""
    p.formatter_class = argparse.RawDescriptionHelpFormatter  # DESCRIPTION's lines as they are
    p.add_argument(
        "--map",
        action="append",
        metavar="MAP",
        help="'room', 'big' (a 73 M-cell campus, not in the default set), a shared map name "
        "(turtlebot3_world, willow-full-0.05, warehouse) or a "
        "map_server YAML; repeatable (default: all of them that exist)",
    )
    p.add_argument(
        "--models",
        nargs="+",
        default=["beam", "likelihood_field"],
        choices=["beam", "likelihood_field", "likelihood_field_prob"],
    )
    p.add_argument("--particles", type=int, default=1000, help="beam model (default 1000)")
    p.add_argument("--beams", type=int, default=360, help="beam model max_beams (default 360)")
    p.add_argument(
        "--lf-particles",
        type=int,
        nargs="+",
        default=[5000],
        metavar="N",
        help="likelihood fields: one row per count (default 5000; e.g. 5000 100000 200000)",
    )
    p.add_argument("--lf-beams", type=int, default=60, help="likelihood field max_beams (60)")
    p.add_argument(
        "--updates",
        type=int,
        default=20,
        help="the walk's length: nav2_amcl's timed updates; sievemcl's sides go along it "
        "5 times, back and forth (20)",
    )
    p.add_argument("--quick", action="store_true", help="the room only, 5 updates")
    p.add_argument("--no-peer", action="store_true", help="without nav2_amcl")
    p.add_argument("--no-threads", action="store_true", help="without the 2-thread run")
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
