"""``sievemcl demo``: a small end-to-end run."""

from __future__ import annotations

import argparse


def run(args: argparse.Namespace) -> int:
    """Runs the demo."""
    import sievemcl

    print(f"sievemcl {sievemcl.__version__}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Adds the ``demo`` subcommand."""
    p = sub.add_parser("demo", help="a small end-to-end demo")
    p.set_defaults(func=run)
