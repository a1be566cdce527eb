"""What several commands share."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from sievemcl.errors import ConfigError

#: The ``--help`` words for an ``--out`` folder that :func:`new_out_dir` checks.
OUT_DIR_HELP = "created; if it exists, it must be an empty directory"


def new_out_dir(value: str) -> Path:
    """The ``--out`` folder of a command that writes several files into it: absent (the command
    creates it) or an empty directory.

    Anything else (a folder with files, a file) raises :class:`sievemcl.ConfigError`; commands
    call this before doing any work, so that a refused ``--out`` costs nothing and the outputs
    of two runs never mix in one folder.
    """
    out = Path(value)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"--out: {out} exists and is not an empty directory")
    return out


#: Every negative number that ``float()`` reads: digits with or without a point, an exponent
#: (``-6.286e-05``), ``-inf``, ``-infinity``, ``-nan``, underscores between digits.
NEGATIVE_NUMBER = re.compile(
    r"^-(?:(?:\d(?:_?\d)*(?:\.(?:\d(?:_?\d)*)?)?|\.\d(?:_?\d)*)(?:[eE][-+]?\d(?:_?\d)*)?"
    r"|inf(?:inity)?|nan)$",
    re.IGNORECASE,
)


def accept_negative_numbers(parser: argparse.ArgumentParser) -> None:
    """Makes ``parser`` read every negative number as a value, never as an option.

    argparse (up to Python 3.13) takes an argument starting with ``-`` for an option unless it
    looks like ``-5`` or ``-.5``, so ``--pose 1 2 -6.286e-05`` failed with "expected 3
    arguments". A parser that has no option spelled like a negative number can read them all:
    this replaces argparse's pattern (its ``_negative_number_matcher``, consulted wherever it
    tells values from options) with :data:`NEGATIVE_NUMBER`. Tested in
    ``tests/test_cli_localize_values.py`` on the Python that runs the tests.
    """
    parser._negative_number_matcher = NEGATIVE_NUMBER  # type: ignore[attr-defined]
