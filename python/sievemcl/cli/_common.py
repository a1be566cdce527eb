"""What several commands share."""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from sievemcl.errors import ConfigError
from sievemcl.files import in_device_folder

#: The ``--help`` words for an ``--out`` folder that :func:`new_out_dir` checks.
OUT_DIR_HELP = "created; if it exists, it must be an empty directory"


def add_pool_arguments(p: argparse.ArgumentParser, workers: str, scheduler_help: str) -> None:
    """The options of where a command's runs execute (:mod:`sievemcl.experiments.executors`):
    the pool size, under the flag ``workers`` (``--workers``, ``--jobs``), and ``--scheduler``
    (its help words ``scheduler_help``); :func:`check_scheduler` checks the latter."""
    p.add_argument(
        workers,
        type=int,
        default=None,
        help="processes of the local pool, or workers of `--scheduler local` (default: all cores)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS|local", default=None, help=scheduler_help)


def check_scheduler(scheduler: str | None) -> None:
    """``--scheduler``, checked before the work: a Dask cluster needs Dask (the ``[dask]``
    extra); without it, :class:`sievemcl.ConfigError` rather than a failure after the first
    runs."""
    if scheduler is not None and importlib.util.find_spec("distributed") is None:
        raise ConfigError(f"--scheduler {scheduler} needs Dask: pip install 'sievemcl[dask]'")


def new_out_dir(value: str) -> Path:
    """The ``--out`` folder of a command that writes several files into it: absent (the command
    creates it, and the folders above it) or an empty directory, and not in ``/dev``.

    Anything else (a folder with files, a file, a device) raises :class:`sievemcl.ConfigError`;
    commands call this before doing any work, so that a refused ``--out`` costs nothing and the
    outputs of two runs never mix in one folder.
    """
    out = Path(value)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"--out: {out} exists and is not an empty directory")
    above = Path(os.path.abspath(out))
    while not above.exists():
        above = above.parent
    if in_device_folder(above):
        raise ConfigError(f"--out: {out} is in /dev, the folder of devices; refusing to write")
    if not os.access(above, os.W_OK | os.X_OK):
        raise ConfigError(f"--out: cannot create {out}: {above} is not writable")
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


@contextlib.contextmanager
def staged_out_dir(out: Path) -> Iterator[Path]:
    """A hidden folder beside ``out`` (checked by :func:`new_out_dir`) to write the outputs into,
    renamed to ``out`` when the block ends; removed, and ``out`` left as it was, when the block
    raises. So a command writes all its files or none."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        mask = os.umask(0o022)
        os.umask(mask)
        os.chmod(tmp, 0o777 & ~mask)  # as mkdir would make it
        yield tmp
        os.replace(tmp, out)  # onto an empty directory too
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
