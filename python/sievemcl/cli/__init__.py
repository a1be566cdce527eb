"""The ``sievemcl`` command line.

Each command is one module of this package, ``sievemcl/cli/<name>.py``, exposing ``HELP`` (its
line in ``sievemcl --help``), ``DESCRIPTION`` (the text atop its own ``--help``),
``add_arguments(parser)`` and ``run(args)``, which is called with the parsed arguments and returns
the exit code; :func:`build_parser` makes each command's parser from them. A new command is a new
module plus its entry in :data:`COMMANDS`.

Errors of the :class:`sievemcl.SievemclError` family (and ``OSError``, and ``MemoryError`` for
an input larger than the machine's memory) print one line,
``sievemcl: error: ...``, and exit 2; warnings print one line each, ``sievemcl: warning: ...``;
Ctrl-C prints ``sievemcl: interrupted`` and exits 130. ``--debug`` shows the traceback, and
warnings in Python's own form, instead.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from types import ModuleType
from typing import IO, Any

import sievemcl
from sievemcl.cli import accuracy, bench, localize, reproduce, simulate
from sievemcl.cli import eval as eval_command
from sievemcl.errors import SievemclError
from sievemcl.files import is_broken_pipe

#: The command modules, in the order --help lists them.
COMMANDS: tuple[ModuleType, ...] = (
    reproduce,
    localize,
    simulate,
    eval_command,
    bench,
    accuracy,
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every command registered."""
    parser = argparse.ArgumentParser(
        prog="sievemcl",
        description="Fast 2D Monte Carlo localization with the adaptive beam sieve.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {sievemcl.__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        name = command.__name__.rpartition(".")[2]  # sievemcl.cli.eval: eval
        p = sub.add_parser(name, help=command.HELP, description=command.DESCRIPTION)
        command.add_arguments(p)
        p.set_defaults(func=command.run)
    return parser


def _warning_line(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: IO[str] | None = None,
    line: str | None = None,
) -> None:
    """``warnings.showwarning`` for the command line: one line, no file name or source line."""
    text = " ".join(str(message).split())
    print(f"sievemcl: warning: {text}", file=sys.stderr if file is None else file)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sievemcl`` script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            if not args.debug:
                show: Any = _warning_line
                warnings.showwarning = show
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        if args.debug:
            raise
        # Ctrl-C: one line, and the shell's code for SIGINT (what was being written is
        # dropped: every output is atomic).
        print("sievemcl: interrupted", file=sys.stderr)
        return 130
    except (SievemclError, OSError, MemoryError) as exc:
        if args.debug:
            raise
        if is_broken_pipe(exc):
            # The reader of standard output (or of a pipe named by an output) went away.
            # Python would flush stdout again at exit and print a traceback of that.
            _silence_stdout()
            text = "broken pipe: the program reading the output closed it"
        elif isinstance(exc, MemoryError):
            # An input larger than this machine's memory; numpy says how much it asked for,
            # Python's own says nothing.
            text = f"out of memory: {exc}".strip()
        else:
            text = str(exc)
        print(f"sievemcl: error: {text.rstrip(': ')}", file=sys.stderr)
        return 2


def _silence_stdout() -> None:
    """Points standard output at /dev/null, so that the flush at exit cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass
